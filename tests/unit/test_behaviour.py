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
    monkeypatch.chdir(tmp_path)  # in the folder cosim runs from: a trusted place (cosim/plugins.py)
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
    ("nosuchmodule_xyz:Thing", "is not a file next to the config or in the current folder"),
    ("cosim.behaviour:Nope", "has no 'Nope'"),
    ("cosim.behaviour:step_params", "not a class with a step(views) method"),
])
def test_a_bad_behaviour_is_one_config_error_naming_the_field_when_a_run_starts(tmp_path, spec, says):
    from cosim.runs.runner import check_plugins

    cfg = load_config(PAPER / "fig6.toml", [f'controller.behaviour="{spec}"'])  # the name's form is fine
    with pytest.raises(ConfigError) as e:
        check_plugins(cfg)
    msg = str(e.value)
    assert "controller.behaviour" in msg and says in msg
    with pytest.raises(ConfigError):
        run_experiment(cfg, tmp_path / "r")
    assert not (tmp_path / "r").exists()  # refused before any file is written


def test_a_behaviour_name_of_the_wrong_form_is_refused_by_the_config():
    with pytest.raises(ConfigError, match="neither a built-in behaviour"):
        load_config(PAPER / "fig6.toml", ['controller.behaviour="justaword"'])


def test_cli_validate_refuses_a_bad_behaviour_with_exit_2():
    import subprocess

    r = subprocess.run([sys.executable, "-m", "cosim.cli", "validate", str(PAPER / "fig6.toml"), "--set",
                        'controller.behaviour="justaword"'], capture_output=True, text=True, cwd=ROOT)
    out = r.stdout + r.stderr
    assert r.returncode == 2 and "controller.behaviour" in out and "Traceback" not in out, out

def test_validate_and_view_never_import_a_plug_in(tmp_path):
    """'this:X' printed the Zen of Python on validate: importing a module runs its code."""
    import subprocess

    r = subprocess.run([sys.executable, "-m", "cosim.cli", "validate", str(PAPER / "fig6.toml"), "--set",
                        'controller.behaviour="this:X"'], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0 and "Beautiful is better than ugly" not in r.stdout + r.stderr
    assert "validate does not import it" in r.stderr


@pytest.mark.slow  # two real commands in subprocesses
def test_a_run_imports_a_plug_in_only_from_a_trusted_place(tmp_path):
    """A module that is importable but neither next to the config, in the current folder, nor an
    entry point is refused with one line naming --allow-module; allowed by name, it runs."""
    import subprocess

    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "far_behaviours.py").write_text(
        "from cosim.behaviour import PaperBehaviour\n\nclass Same(PaperBehaviour):\n    pass\n")
    env = {**__import__("os").environ, "PYTHONPATH": str(tmp_path / "elsewhere")}  # importable, not trusted
    cmd = [sys.executable, "-m", "cosim", "run", str(PAPER / "fig6.toml"), "--set", "time.duration_s=3",
           "--set", 'controller.behaviour="far_behaviours:Same"', "--no-plot", "--out"]
    r = subprocess.run([*cmd, str(tmp_path / "refused")], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == 2 and "--allow-module far_behaviours" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "refused").exists()
    r = subprocess.run([*cmd, str(tmp_path / "allowed"), "--allow-module", "far_behaviours"], capture_output=True,
                       text=True, cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr


@pytest.mark.slow  # two real commands in subprocesses
def test_the_installed_command_runs_a_behaviour_from_the_current_folder(tmp_path):
    """docs/behaviours.md says to save my_behaviours.py in the folder cosim runs from: the installed
    console script (not python -m, not PYTHONPATH) finds it there."""
    import shutil
    import subprocess

    exe = shutil.which("cosim")
    if exe is None:
        pytest.fail("the cosim console script is not installed: pip install -e '.[test]'")
    doc = (ROOT / "docs" / "behaviours.md").read_text()
    (tmp_path / "my_behaviours.py").write_text(re.search(r"```python\n(.*?)```", doc, re.S).group(1))
    r = subprocess.run([exe, "run", str(PAPER / "fig6.toml"), "--set", "time.duration_s=5", "--no-plot",
                        "--set", 'controller.behaviour="my_behaviours:SpeedLimit"', "--out", str(tmp_path / "r")],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
