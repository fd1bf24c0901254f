"""The behaviour extension point: a user's controller, named in the config, runs on both engines."""

from __future__ import annotations

import re
import sys

import numpy as np
import pandas as pd
import pytest

from cosim.config import ConfigError, load_config
from cosim.runs.runner import run_experiment
from tests.conftest import PAPER, ROOT


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """docs/behaviours.md's example, saved as the user would save it (my_behaviours.py)."""
    doc = (ROOT / "docs" / "behaviours.md").read_text()
    code = re.search(r"```python\n(.*?)```", doc, re.S).group(1)
    (tmp_path / "my_behaviours.py").write_text(code)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    sys.modules.pop("my_behaviours", None)


def _max_speed(folder) -> float:
    a = pd.read_parquet(folder / "agents.parquet")
    return float(np.hypot(a.vx_mps, a.vy_mps).max())


@pytest.mark.slow
@pytest.mark.parametrize("name, extra", [("fig6", []), ("fig6_cosim", ["time.duration_s=150.0"])])
def test_the_documented_speed_limit_runs_on_both_engines(user_module, tmp_path, name, extra):
    base = run_experiment(load_config(PAPER / f"{name}.toml", extra), tmp_path / "paper")
    cfg = load_config(PAPER / f"{name}.toml", [*extra, 'controller.behaviour="my_behaviours:SpeedLimit"',
                                               "controller.behaviour_options.top_speed_mps=0.3"])
    info = run_experiment(cfg, tmp_path / "limited")
    assert base["status"] == info["status"] == "complete"
    assert _max_speed(tmp_path / "paper") > 0.6  # the paper's controller does fly faster
    assert _max_speed(tmp_path / "limited") <= 0.3 * (1 + 1e-9)
    assert info["config"]["controller"]["behaviour"] == "my_behaviours:SpeedLimit"


def test_the_paper_behaviour_named_explicitly_changes_nothing(tmp_path):
    a = run_experiment(load_config(PAPER / "fig6_cosim.toml", ["time.duration_s=60.0"]), tmp_path / "a")
    b = run_experiment(load_config(PAPER / "fig6_cosim.toml", ["time.duration_s=60.0",
                                                               'controller.behaviour="cosim.behaviour:PaperBehaviour"']),
                       tmp_path / "b")
    assert a["event_counts"] == b["event_counts"]
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "a" / "agents.parquet"),
                                  pd.read_parquet(tmp_path / "b" / "agents.parquet"), check_exact=True)


@pytest.mark.parametrize("spec, says", [
    ("nosuchmodule_xyz:Thing", "cannot import module 'nosuchmodule_xyz'"),
    ("cosim.behaviour:Nope", "has no 'Nope'"),
    ("cosim.behaviour:step_params", "not a class with a step(views) method"),
    ("justaword", "neither a built-in behaviour"),
])
def test_a_bad_behaviour_is_one_config_error_naming_the_field(spec, says):
    with pytest.raises(ConfigError) as e:
        load_config(PAPER / "fig6.toml", [f'controller.behaviour="{spec}"'])
    msg = str(e.value)
    assert "controller.behaviour" in msg and says in msg


def test_cli_validate_refuses_a_bad_behaviour_with_exit_2():
    import subprocess

    r = subprocess.run([sys.executable, "-m", "cosim.cli", "validate", str(PAPER / "fig6.toml"), "--set",
                        'controller.behaviour="nosuch_mod_q:X"'], capture_output=True, text=True, cwd=ROOT)
    out = r.stdout + r.stderr
    assert r.returncode == 2 and "controller.behaviour" in out and "Traceback" not in out, out
