"""The tutorial's Python blocks run, in order, in one fresh process, from a folder laid out as the
repository is (its experiments/ folder), as a reader would run them."""

import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.mark.slow
def test_tutorial_blocks_run(tmp_path):
    text = (ROOT / "docs/tutorial.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 3
    assert len(blocks[1].strip().splitlines()) <= 20
    (tmp_path / "experiments").symlink_to(ROOT / "experiments")
    r = subprocess.run([sys.executable, "-c", "\n".join(blocks)], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "beacons every 0.2 s: mean J_n" in out and "beacons every 0.8 s: mean J_n" in out
    assert "delivery_ratio" in out and "metrics.png" in out
    assert "stop rule first held at" in out and "latency_s" in out and "ratio" in out
    assert (tmp_path / "runs/tutorial/base/figures/metrics.png").is_file()
    assert (tmp_path / "runs/tutorial/beacon_0.8/run.json").is_file()
    assert "delivery_ratio" in out and (tmp_path / "runs/tutorial/smoke/summary.parquet").is_file()
    assert "duckdb" in out or "avg(J_n)" in out
