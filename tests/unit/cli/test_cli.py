"""The cosim CLI as a user runs it: exit codes, one-line errors, what it prints. The main paths run
in a real subprocess (``cosim_subprocess``); the rest through ``cosim.cli.main`` in this process,
which is the same code without the interpreter's start-up (about a second of imports a call)."""

import json
import pathlib
import subprocess
import sys

import pytest

from tests.conftest import cosim_in_process

ROOT = pathlib.Path(__file__).resolve().parents[3]
FIG6 = ROOT / "experiments" / "paper" / "fig6.toml"


def cosim_subprocess(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "cosim.cli", *map(str, args)], capture_output=True, text=True, cwd=cwd or ROOT
    )


def cosim(*args, cwd=None):
    return cosim_in_process(*args, cwd=cwd or ROOT)


@pytest.mark.slow
def test_run_prints_folder_and_summary(tmp_path):
    out = tmp_path / "run"
    r = cosim_subprocess("run", FIG6, "--out", out, "--no-plot")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == str(out)
    text = r.stdout
    assert "first held at: 156 s" in text
    assert "jam detections: 8" in text
    assert "J_n = 0.9720" in text and "r_n = 26.144 m" in text
    assert {"run.json", "agents.parquet", "events.parquet", "metrics.parquet"} <= {p.name for p in out.iterdir()}


@pytest.mark.slow
def test_run_writes_figures_and_seed_and_set(tmp_path):
    out = tmp_path / "run"
    r = cosim("run", FIG6, "--out", out, "--seed", 5, "--set", "time.duration_s=40", "--quiet")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(out)
    info = json.loads((out / "run.json").read_text())
    assert info["seed"] == 5 and info["sim_time_s"] == 40.0
    for png in ("trajectories.png", "metrics.png"):
        data = (out / "figures" / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_default_run_folder_under_runs(tmp_path):
    r = cosim("run", FIG6, "--set", "time.duration_s=5", "--no-plot", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    path = pathlib.Path(r.stdout.strip())
    assert path.parts[:2] == ("runs", "fig6") and path.name.endswith("-seed0")
    assert (tmp_path / path / "run.json").exists()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["run", "nope.toml"], "nope.toml: no such file"),
        (["run", FIG6, "--engine", "des", "--set", "beacon.period_s=0.000001"], "beacon.period_s"),
        (["run", FIG6, "--set", "controller.movement.turnn=1"], "did you mean 'turn'"),
        (["run", FIG6, "--seed", "abc"], "--seed"),
        (["run", FIG6, "--seed", "-4"], "--seed"),
        (["run", FIG6, "--set", "noequals"], "dotted.key=value"),
        (["run", FIG6, "--set", "time.duration_s=-1"], "time.duration_s"),
        (["run", FIG6, "--engine", "ns3"], "--engine"),
        (["run"], "CONFIG"),
        (["bogus"], "bogus"),
        (["validate", FIG6, "--set", "lockstep.update=jacobi"], "lockstep.update"),
    ],
)
def test_bad_input_one_line_exit_2(args, needle):
    r = cosim(*args) if args != ["run", "nope.toml"] else cosim_subprocess(*args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    err = r.stderr.strip().splitlines()
    assert len(err) == 1, r.stderr
    assert needle in err[0]
    assert "Traceback" not in r.stderr


@pytest.mark.slow
def test_out_folder_holding_a_run_needs_overwrite(tmp_path):
    out = tmp_path / "run"
    assert cosim("run", FIG6, "--out", out, "--set", "time.duration_s=3", "--no-plot").returncode == 0
    r = cosim("run", FIG6, "--out", out, "--set", "time.duration_s=3", "--no-plot")
    assert r.returncode == 2 and "--overwrite" in r.stderr
    r = cosim("run", FIG6, "--out", out, "--set", "time.duration_s=4", "--no-plot", "--overwrite")
    assert r.returncode == 0
    assert json.loads((out / "run.json").read_text())["sim_time_s"] == 4.0


def test_validate_prints_resolved_config():
    r = cosim("validate", FIG6)
    assert r.returncode == 0
    cfg = json.loads(r.stdout)
    assert cfg["lockstep"]["update"] == "gauss_seidel" and cfg["output"]["row_group_rows"] == 65536


def test_debug_shows_traceback():
    r = cosim_subprocess("--debug", "run", "nope.toml")
    assert r.returncode != 0 and "Traceback" in r.stderr


FIG6C = ROOT / "experiments" / "paper" / "fig6_cosim.toml"


@pytest.mark.slow
@pytest.mark.parametrize(
    "sets, oracles",
    [
        ([], []),  # the shipped co-simulation: no oracle
        (['receiver.quality="exact"'], ["receiver.quality"]),
        (['sharing.mode="oracle"', 'receiver.quality="exact"'], ["receiver.quality", "sharing.mode"]),
        (['engine="lockstep"'], ["engine"]),
    ],
)
def test_validate_and_the_run_summary_say_when_a_run_uses_an_oracle(tmp_path, sets, oracles):
    args = [x for s in sets for x in ("--set", s)]
    v = cosim("validate", FIG6C, *args)
    assert v.returncode == 0, v.stderr
    said = [line for line in v.stderr.splitlines() if line.startswith("cosim: oracle:")]
    assert [o for o in oracles if any(f": {o} = " in line for line in said)] == oracles and len(said) == len(oracles)
    out = tmp_path / "run"
    r = cosim("run", FIG6C, "--out", out, "--no-plot", "--no-baseline", "--set", "time.duration_s=5", *args)
    assert r.returncode == 0, r.stderr
    info = json.loads((out / "run.json").read_text())
    assert [o.split(" = ")[0] for o in info["oracles"]] == oracles
    summary = [line.strip() for line in r.stdout.splitlines()]
    assert len([line for line in summary if line.startswith("oracle:")]) == len(oracles)
    if not oracles:
        assert "no oracle: every agent knows only what its radio received and measured" in summary
