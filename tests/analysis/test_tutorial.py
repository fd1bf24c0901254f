"""The tutorial's pandas block runs on a real run folder."""

import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_tutorial_block_runs(tmp_path):
    text = (ROOT / "docs/tutorial.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert len(code.strip().splitlines()) <= 20
    r = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(ROOT / "experiments/paper/fig6_cosim.toml"),
                        "--out", "runs/fig6_cosim", "--set", "time.duration_s=120", "--no-plot", "--no-baseline"],
                       cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "stop rule first held at" in r.stdout and "latency_s" in r.stdout and "ratio" in r.stdout
