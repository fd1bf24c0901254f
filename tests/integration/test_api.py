"""The Python API (cosim.load_config / run / load / sweep), the run-folder rules it shares with
the CLI, provenance, and the analysis helpers a notebook user reaches for first."""

from __future__ import annotations

import json
import pathlib

import pytest

from tests.conftest import cli_in_process as cosim_cli

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIG6 = ROOT / "experiments" / "paper" / "fig6.toml"


def test_load_config_from_a_path_a_dict_or_a_config_with_dict_or_list_overrides():
    import cosim

    a = cosim.load_config(FIG6, {"time.duration_s": 3, "jamming.areas.0.active_s": [0, 2]})
    assert a.time.duration_s == 3.0 and a.jamming.areas[0].active_s == (0.0, 2.0)
    b = cosim.load_config(FIG6, ["time.duration_s=3", "jamming.areas.0.active_s=[0, 2]"])
    assert a == b
    c = cosim.load_config(a, {"seed": 5})
    assert c.seed == 5 and a.seed == 0  # frozen: a new config
    from cosim.config import config_to_dict

    assert cosim.load_config(config_to_dict(c)) == c
    assert a.with_values({"seed": 5}) == c
    with pytest.raises(cosim.ConfigError, match="time.duration_s"):
        a.with_values({"time.duration_s": -1})
    with pytest.raises(cosim.ConfigError, match="not an index of a list of 1"):
        a.with_values({"jamming.areas.3.radius_m": 1})


@pytest.mark.slow
def test_run_and_load_return_a_run_with_lazy_tables(tmp_path):
    import cosim

    run = cosim.run(FIG6, out=tmp_path / "a", overrides={"time.duration_s": 3}, seed=2)
    assert isinstance(run, cosim.Run) and run.status == "complete" and run.info["seed"] == 2
    assert run.tables == {}  # nothing read yet
    assert len(run.metrics) == 4 and set(run.tables) == {"metrics"}
    assert len(run.agents) == 7 * 4 and (run.events.kind == "stop_rule_met").sum() == 0
    with pytest.raises(AttributeError, match="no packets.parquet"):
        _ = run.packets
    again = cosim.load(tmp_path / "a")
    assert again.info == run.info and again.metrics.equals(run.metrics)
    made = again.plot()
    assert made["metrics"].is_file()
    # a folder holding a run is refused without overwrite (it once was written over silently)
    with pytest.raises(cosim.ConfigError, match="already holds a run"):
        cosim.run(FIG6, out=tmp_path / "a", overrides={"time.duration_s": 3})
    from cosim.runs.runner import run_experiment

    with pytest.raises(cosim.ConfigError, match="already holds a run"):
        run_experiment(cosim.load_config(FIG6, {"time.duration_s": 3}), tmp_path / "a")
    third = cosim.run(FIG6, out=tmp_path / "a", overrides={"time.duration_s": 2}, overwrite=True, engine="des")
    assert third.info["engine"] == "des" and third.info["sim_time_s"] == 2.0


@pytest.mark.parametrize("case,needle", [
    ("a folder of other files", "it holds other files"),
    ("inside a run", "is inside the run folder"),
    ("inside a sweep", "is inside the sweep folder"),
    ("a sweep folder", "holds a sweep"),
    ("a parent of runs", "runs are inside it"),
])
def test_out_takes_only_a_new_empty_or_run_folder(tmp_path, capsys, good_run_dir, case, needle):
    import shutil

    if case == "a folder of other files":
        out = ROOT / "docs"  # what `--out docs` once filled with Parquet files
    elif case == "inside a run":
        out = good_run_dir / "nested"
    elif case == "inside a sweep":
        (tmp_path / "sw").mkdir()
        (tmp_path / "sw" / "sweep.json").write_text("{}")
        out = tmp_path / "sw" / "x=1"
    elif case == "a sweep folder":
        (tmp_path / "sw2").mkdir()
        (tmp_path / "sw2" / "sweep.json").write_text("{}")
        out = tmp_path / "sw2"
    else:  # the tutorial's old --out runs/fig6_cosim, the parent of default run folders
        shutil.copytree(good_run_dir, tmp_path / "runs" / "fig6_cosim" / "20260101-000000-seed0")
        out = tmp_path / "runs" / "fig6_cosim"
    before = sorted(p.name for p in out.iterdir()) if out.is_dir() else None
    code, _, err = cosim_cli(capsys, "run", FIG6, "--out", out, "--no-plot", "--set", "time.duration_s=2")
    assert code == 2 and needle in err and "Traceback" not in err, err
    assert len([x for x in err.strip().splitlines() if "warning" not in x]) == 1
    assert (sorted(p.name for p in out.iterdir()) if out.is_dir() else None) == before
    assert not (ROOT / "docs" / "run.json").exists()


@pytest.fixture(scope="module")
def good_run_dir(tmp_path_factory):
    import cosim

    return cosim.run(FIG6, out=tmp_path_factory.mktemp("g") / "run", overrides={"time.duration_s": 2}).path


def test_run_json_and_parquet_metadata_record_provenance(good_run_dir):
    import pyarrow.parquet as pq

    info = json.loads((good_run_dir / "run.json").read_text())
    prov = info["provenance"]
    assert set(prov["libraries"]) >= {"simpy", "numpy", "pandas", "pyarrow", "networkx"}
    import numpy
    import simpy

    assert prov["libraries"]["numpy"] == numpy.__version__ and prov["libraries"]["simpy"] == simpy.__version__
    assert prov["platform"] and prov["python"]
    simd = numpy.show_config(mode="dicts")["SIMD Extensions"]  # the CPU's vector sets numpy uses
    assert prov["numpy_simd"] == {"baseline": list(simd["baseline"]), "found": list(simd["found"])}
    if (ROOT / ".git").exists():  # run from a checkout: the commit it was
        import subprocess

        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True).stdout
        assert prov["git_commit"] == head.strip() and isinstance(prov["git_dirty"], bool)
    meta = pq.read_schema(good_run_dir / "metrics.parquet").metadata
    assert json.loads(meta[b"cosim.provenance"]) == prov


def test_load_runs_reads_list_index_keys_and_refuses_unknown_ones_with_a_hint(tmp_path, good_run_dir):
    import shutil

    from cosim.analysis.load import load_runs

    shutil.copytree(good_run_dir, tmp_path / "r1")
    df = load_runs(tmp_path, "metrics", params=["jamming.areas.0.max_m", "seed"],
                   where={"jamming.areas.0.kind": "rect"})
    assert len(df) == 3 and (df["jamming.areas.0.max_m"].map(tuple) == (75, 75)).all()
    assert df.attrs["skipped"] == {}
    with pytest.raises(KeyError, match="did you mean 'time.duration_s'"):
        load_runs(tmp_path, "metrics", where={"time.duraton_s": 2.0})
    with pytest.raises(KeyError, match="'jamming.areas.1.radius_m': no run's config has it"):
        load_runs(tmp_path, "metrics", params=["jamming.areas.1.radius_m"])


@pytest.mark.slow
def test_compare_labels_runs_apart_and_writes_next_to_the_first(tmp_path, capsys):
    import cosim

    a = cosim.run(FIG6, out=tmp_path / "s1", overrides={"time.duration_s": 2}, seed=1)
    b = cosim.run(FIG6, out=tmp_path / "s2", overrides={"time.duration_s": 2}, seed=2)
    c = cosim.run(FIG6, out=tmp_path / "s2b", overrides={"time.duration_s": 2}, seed=2)
    code, out, err = cosim_cli(capsys, "compare", a.path, b.path, c.path)
    assert code == 0, err
    assert "fig6 [lockstep, seed 1]" in out and "fig6 [lockstep, seed 2] s2 " in out and "seed 2] s2b" in out
    assert (tmp_path / "compare.png").is_file()
    code, out, err = cosim_cli(capsys, "compare", a.path, b.path, "--label", "first", "--label", "second",
                               "--out", tmp_path / "x.png")
    assert code == 0 and "first" in out and "second" in out and (tmp_path / "x.png").is_file()
    code, _, err = cosim_cli(capsys, "compare", a.path, b.path, "--label", "only one")
    assert code == 2 and "--label" in err


def test_validate_checks_a_sweep_file_and_sweep_refuses_a_run_config(tmp_path, capsys):
    code, out, err = cosim_cli(capsys, "validate", ROOT / "experiments/sweeps/smoke.toml")
    assert code == 0, err
    assert json.loads(out)["runs"] == 4 and "every config valid" in err
    # each grid point's config warnings, once per text, naming how many points and the first
    warned = tmp_path / "warned.toml"
    warned.write_text(f'name = "w"\nbase = "{FIG6.parent / "fig6_cosim.toml"}"\nseeds = 2\n'
                      '[grid]\n"beacon.period_s" = [0.1, 1.0]\n')
    code, out, err = cosim_cli(capsys, "validate", warned)
    assert code == 0 and "at 1 of 2 grid points (beacon.period_s=1.0): receiver.entry_timeout_s" in err, err
    assert "beacon.period_s=0.1): receiver" not in err
    bad = tmp_path / "bad.toml"
    bad.write_text(f'name = "bad"\nbase = "{FIG6}"\n[grid]\n"time.duration_s" = [3.0, -1.0]\n')
    code, _, err = cosim_cli(capsys, "validate", bad)
    assert code == 2 and "time.duration_s" in err and "-1" in err
    code, _, err = cosim_cli(capsys, "sweep", FIG6, "--quiet")
    assert code == 2 and "is an experiment config, not a sweep file" in err and "cosim run" in err
    assert len(err.strip().splitlines()) == 1


def test_sweep_set_applies_to_every_run_and_refuses_a_grid_key(tmp_path):
    from cosim.runs.sweep_file import expand, load_sweep

    f = tmp_path / "s.toml"
    f.write_text(f'name = "s"\nbase = "{FIG6}"\nseeds = 2\n[set]\n"time.duration_s" = 3.0\n'
                 '[grid]\n"gradient_gain" = [0.5]\n'.replace('"gradient_gain"', '"controller.gradient.gain"'))
    sw, base, bp = load_sweep(f)
    tasks = expand(sw, base, bp, tmp_path / "o", ["time.duration_s=5", "seed=1"])
    assert all(t.config["time"]["duration_s"] == 5 for t in tasks)
    assert {t.config["seed"] for t in tasks} == {t.seed for t in tasks}  # the run seeds still win
    plain = expand(sw, base, bp, tmp_path / "o")
    assert {t.key for t in plain} == {t.key for t in tasks} and plain[0].config_sha256 != tasks[0].config_sha256
    from cosim.config import ConfigError

    with pytest.raises(ConfigError, match="is a grid key of this sweep"):
        expand(sw, base, bp, tmp_path / "o", ["controller.gradient.gain=1"])


def test_python_m_cosim_is_the_command():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "cosim", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and "cosim, version" in r.stdout


@pytest.mark.slow
def test_the_readmes_python_block_runs(tmp_path):
    import re
    import subprocess
    import sys

    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Quickstart.*?```python\n(.*?)```", text, re.S).group(1)
    (tmp_path / "experiments").symlink_to(ROOT / "experiments")
    r = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "runs/try/base/figures/metrics.png").is_file()
    assert (tmp_path / "runs/sweeps/smoke/summary.parquet").is_file()


def _run_in_a_terminal(args, env):
    """Run a command with stdout and stderr on a pseudo-terminal; (exit status, what it printed)."""
    import fcntl
    import os
    import pty
    import struct
    import subprocess
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # as a terminal window has
    p = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=slave, stderr=slave, env=env, cwd=ROOT)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # the terminal closed: the process is gone
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return p.wait(), b"".join(chunks).decode(errors="replace")


@pytest.mark.slow
def test_a_progress_bar_on_a_terminal_only(tmp_path):
    import os
    import subprocess
    import sys

    env = {**os.environ, "COSIM_PROGRESS_DELAY_S": "0"}
    args = [sys.executable, "-m", "cosim", "run", str(FIG6), "--no-plot", "--set", "time.duration_s=60"]
    code, shown = _run_in_a_terminal(args + ["--out", str(tmp_path / "tty")], env)
    assert code == 0, shown
    assert "/60 sim s" in shown  # the bar, drawn on the terminal (and cleared when the run ends)
    r = subprocess.run(args + ["--out", str(tmp_path / "pipe")], env=env, capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and "sim s" not in r.stderr + r.stdout
    code, shown = _run_in_a_terminal(args + ["--out", str(tmp_path / "q"), "--quiet"], env)
    assert code == 0 and "sim s" not in shown


def test_a_sweep_that_cannot_start_leaves_no_empty_folder(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(f'name = "bad"\nbase = "{FIG6}"\n[grid]\n"time.duration_s" = [3.0, -1.0]\n')
    out = tmp_path / "out" / "sw"
    code, _, err = cosim_cli(capsys, "sweep", bad, "--out", out, "--quiet")
    assert code == 2 and "time.duration_s" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow  # two runs
def test_config_warnings_reach_python_and_run_json(tmp_path):
    """Config warnings reached only `cosim run`: load_config and cosim.run were silent
    (warnings.catch_warnings(record=True) around cosim.run: [])."""
    import warnings

    import cosim
    from cosim.errors import ConfigWarning

    # beacons every 1 s with the 0.3 s entry timeout: a warning the config gives (the short duration,
    # set on purpose, is not warned about: the run is not told it cannot arrive)
    short = {"time.duration_s": 5.0, "beacon.period_s": 1.0}
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        cosim.load_config(ROOT / "experiments/paper/fig6_cosim.toml", short)
    mine = [w for w in seen if issubclass(w.category, ConfigWarning)]
    assert any("receiver.entry_timeout_s" in str(w.message) for w in mine)
    assert not any("cannot arrive" in str(w.message) for w in mine)
    assert all(w.filename == __file__ for w in mine)  # the caller's line
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        run = cosim.run(ROOT / "experiments/paper/fig6_cosim.toml", out=tmp_path / "r", overrides=short)
    said = [str(w.message) for w in seen if issubclass(w.category, ConfigWarning)]
    assert len(said) == 1 and "receiver.entry_timeout_s" in said[0]  # once, not once per load
    assert any("receiver.entry_timeout_s" in w for w in run.info["warnings"])


def test_the_python_api_shows_progress_when_asked_and_in_a_notebook(tmp_path, capsys, monkeypatch):
    import cosim
    import cosim.runs.progress as api

    cosim.run(FIG6, out=tmp_path / "on", overrides={"time.duration_s": 4}, progress=True)
    err = capsys.readouterr().err
    assert "4/4" in err and "sim s" in err, err
    cosim.run(FIG6, out=tmp_path / "off", overrides={"time.duration_s": 4}, progress=False)
    assert "sim s" not in capsys.readouterr().err
    # by default: nothing here (not a terminal, not a notebook) for a short run, a bar in a kernel
    assert api.progress_bar(10, None, "sim s").disable
    monkeypatch.setattr(api, "in_notebook", lambda: True)
    bar = api.progress_bar(10, None, "sim s")
    assert not bar.disable and bar.delay == 3.0
    bar.close()
    assert api.progress_bar(10, False, "run") is None
