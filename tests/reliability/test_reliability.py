"""Nothing is lost that the user did not ask for: --overwrite removes only what cosim wrote, and
no run or sweep folder can leave its parent. Each case failed before its fix."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import pytest

from tests.conftest import cosim_in_process

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIG6 = ROOT / "experiments" / "paper" / "fig6.toml"


def cosim(*args, cwd=None):
    """``cosim ARGS`` through cosim.cli.main in this process; what a signal or a killed process does
    is tried on real processes below."""
    return cosim_in_process(*args, cwd=cwd or ROOT)


def _user_files(folder: pathlib.Path):
    (folder / "notes.txt").write_text("mine")
    (folder / "data").mkdir()
    (folder / "data" / "keep.csv").write_text("1,2\n")


@pytest.mark.slow
def test_run_overwrite_removes_the_old_run_but_not_the_users_files(tmp_path):
    out = tmp_path / "run"
    assert cosim("run", FIG6, "--out", out, "--set", "time.duration_s=5", "--no-baseline").returncode == 0
    _user_files(out)
    r = cosim("run", FIG6, "--out", out, "--set", "time.duration_s=3", "--no-plot", "--overwrite")
    assert r.returncode == 0, r.stderr
    assert (out / "notes.txt").read_text() == "mine" and (out / "data" / "keep.csv").exists()
    assert not (out / "figures").exists()  # the old run's figures went with it
    import json

    assert json.loads((out / "run.json").read_text())["sim_time_s"] == 3.0


def _sweep(tmp_path, name="rel"):
    f = tmp_path / f"{name}.toml"
    f.write_text(f'name = "{name}"\nbase = "{FIG6}"\nseeds = 2\n[set]\n"time.duration_s" = 3.0\n')
    return f


def test_sweep_overwrite_refuses_a_folder_that_holds_no_sweep(tmp_path):
    out = tmp_path / "precious"
    out.mkdir()
    _user_files(out)
    r = cosim("sweep", _sweep(tmp_path), "--out", out, "--overwrite", "--workers", "1", "--quiet")
    assert r.returncode == 2 and "no sweep.json" in r.stderr and "Traceback" not in r.stderr
    assert (out / "notes.txt").read_text() == "mine" and (out / "data" / "keep.csv").exists()


@pytest.mark.slow
def test_sweep_overwrite_removes_the_sweep_but_not_the_users_files(tmp_path):
    out = tmp_path / "sw"
    f = _sweep(tmp_path)
    assert cosim("sweep", f, "--out", out, "--workers", "1", "--quiet").returncode == 0
    _user_files(out)
    runs_before = sorted(p.relative_to(out) for p in out.rglob("run.json"))
    assert len(runs_before) == 2
    r = cosim("sweep", f, "--out", out, "--overwrite", "--workers", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    assert (out / "notes.txt").read_text() == "mine" and (out / "data" / "keep.csv").exists()
    assert sorted(p.relative_to(out) for p in out.rglob("run.json")) == runs_before


def test_a_name_of_dots_is_refused_for_runs_and_sweeps(tmp_path):
    r = cosim("validate", FIG6, "--set", 'name=".."')
    assert r.returncode == 2 and "name" in r.stderr and "only dots" in r.stderr
    r = cosim("sweep", _sweep(tmp_path, name=".."), "--workers", "1", "--quiet", cwd=tmp_path)
    assert r.returncode == 2 and "only dots" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def _start_long_run(out):
    import time

    p = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", str(ROOT / "experiments/paper/fig6_cosim.toml"),
                          "--out", str(out), "--set", "time.duration_s=3000", "--no-plot", "--no-baseline", "--quiet"],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()  # under way: the lock taken and run.json written (the lock comes first)
    while not ((out / "run.lock").exists() and (out / "run.json").exists()) and time.time() - t0 < 60:
        time.sleep(0.05)
    assert (out / "run.lock").exists() and (out / "run.json").exists()
    return p


@pytest.mark.slow
def test_a_second_writer_is_refused_while_the_first_runs_and_the_first_is_untouched(tmp_path):
    import json
    import signal

    out = tmp_path / "shared"
    first = _start_long_run(out)
    try:
        r = cosim("validate", out)  # a live run is told as such
        assert r.returncode == 0 and f"running (pid {first.pid}" in r.stdout, (r.stdout, r.stderr)
        for extra in ([], ["--overwrite"]):
            r = cosim("run", FIG6, "--out", out, "--no-plot", "--no-baseline", *extra)
            assert r.returncode == 2 and "another cosim run is writing there" in r.stderr, r.stderr
            assert f"pid {first.pid}" in r.stderr and "Traceback" not in r.stderr
        assert json.loads((out / "run.json").read_text())["writer"]["pid"] == first.pid
    finally:
        first.send_signal(signal.SIGINT)
        try:
            first.wait(60)
        except subprocess.TimeoutExpired:
            first.kill()
            raise
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and info["engine"] == "des"  # the first run's own files, intact
    assert not (out / "run.lock").exists()  # released on the way out
    import pandas as pd

    assert len(pd.read_parquet(out / "agents.parquet")) == info["rows"]["agents"]


@pytest.mark.slow
def test_a_killed_writers_lock_is_taken_over(tmp_path):
    import json

    out = tmp_path / "killed"
    first = _start_long_run(out)
    first.kill()  # SIGKILL: no chance to clean up
    first.wait(30)
    assert (out / "run.lock").exists()
    assert json.loads((out / "run.json").read_text())["status"] == "running"
    for cmd in ("validate", "plot"):  # told apart from a live run
        r = cosim(cmd, out)
        assert r.returncode == 2 and "stale: the process that wrote it is gone" in r.stderr, r.stderr
        assert f"pid {first.pid}" in r.stderr and "Traceback" not in r.stderr
    r = cosim("run", FIG6, "--out", out, "--no-plot", "--overwrite", "--set", "time.duration_s=3")
    assert r.returncode == 0, r.stderr
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "complete" and info["writer"]["pid"] != first.pid
    assert not (out / "run.lock").exists()


@pytest.mark.slow
@pytest.mark.parametrize("gap_s", [0.0, 0.002, 0.02])
def test_two_interrupts_in_a_row_still_leave_a_true_run_folder(tmp_path, gap_s):
    """Ctrl-C twice (the second while files close): run.json says interrupted, its row counts
    are what the files hold, every file reads, no lock is left."""
    import json
    import signal
    import time

    import pandas as pd

    out = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", str(ROOT / "experiments/paper/fig6_cosim.toml"),
                          "--out", str(out), "--set", "time.duration_s=20000", "--set", "output.row_group_rows=500",
                          "--no-plot", "--no-baseline"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    t0 = time.time()
    while time.time() - t0 < 60 and not ((out / "agents.parquet").exists()
                                         and (out / "agents.parquet").stat().st_size > 4096):
        time.sleep(0.05)
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    time.sleep(gap_s)
    p.send_signal(signal.SIGINT)
    try:
        _, err = p.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        p.kill()  # a 20000 s run left going would slow every test after this one
        raise
    assert p.returncode == 130 and "Traceback" not in err, err
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted", info["status"]
    for name, rows in info["rows"].items():
        assert len(pd.read_parquet(out / f"{name}.parquet")) == rows, name
    assert info["rows"]["metrics"] > 0 and not (out / "run.lock").exists()


@pytest.mark.slow
def test_ctrl_c_at_random_moments_of_a_sweep_start_never_shows_a_traceback(tmp_path):
    """SIGINT from 0.2 s to 1.8 s after `cosim sweep` starts (imports, expansion, the local cluster's
    start-up, the first runs): exit 130, one line, and sweep.json (if written) not 'running'."""
    import json
    import random
    import signal
    import time

    f = _sweep(tmp_path)
    rnd = random.Random(5)
    for k in range(5):
        out = tmp_path / f"sw{k}"
        p = subprocess.Popen([sys.executable, "-m", "cosim.cli", "sweep", str(f), "--out", str(out), "--workers", "2",
                              "--quiet"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(rnd.uniform(0.2, 1.8))
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
        assert "Traceback" not in err, err
        if p.returncode == 0:  # it finished first
            continue
        assert p.returncode == 130, (p.returncode, err)
        # (the sweep's config warnings, printed before it starts, are lines of their own)
        lines = [x for x in err.strip().splitlines() if not x.startswith("cosim: warning:")]
        assert len(lines) == 1, err
        if (out / "sweep.json").exists():
            assert json.loads((out / "sweep.json").read_text())["status"] == "interrupted"


@pytest.mark.slow
def test_a_signal_while_the_command_starts_is_one_line(tmp_path):
    """`python -m cosim` (the installed command's entry): SIGINT during the imports."""
    import signal
    import time

    for delay in (0.05, 0.15, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3):  # during the imports, the command, its exit
        p = subprocess.Popen([sys.executable, "-m", "cosim", "validate", str(FIG6)], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        if err.startswith(("Fatal Python error: init_", "Could not import runpy module")):
            # it came while CPython itself was starting (a busy machine: its init, or its import of
            # runpy for -m), before any code of ours ran
            # (its traceback may name the editable install's path finder, which site imports)
            continue
        frames = [line for line in err.splitlines() if line.strip().startswith('File "')]
        if err.startswith("Traceback") and err.rstrip().endswith("KeyboardInterrupt") and frames and \
                not any("/cosim/" in line for line in frames):
            # it came while Python's runpy was still finding the package (seen in CI, both cores
            # busy): no frame of ours, no handler of ours could be installed yet
            continue
        assert "Traceback" not in err, err
        assert p.returncode in (0, 130), (p.returncode, err)
        if p.returncode == 130:
            assert len(err.strip().splitlines()) == 1 and "interrupted" in err, err


def test_an_interrupt_a_finalizer_dropped_is_raised_again_without_a_traceback():
    """A signal whose KeyboardInterrupt lands in a finalizer (an object's __del__; in a sweep,
    importlib's module-lock callback while dask is imported) was printed by Python as "Exception
    ignored in ... Traceback ... KeyboardInterrupt: signal 2" and dropped: the sweep went on, a
    traceback on the screen (seen once in 5 Ctrl-C at random moments of a sweep's start). The
    CLI's handlers now deliver it again, to land where it propagates, and print nothing."""
    code = (
        "import signal\n"
        "from cosim.cli import common as cli\n"
        "from cosim.recording.signals import on_interrupt\n"
        "on_interrupt(cli.raise_interrupt)  # as `cosim sweep` arms it\n"
        "class Finalised:\n"
        "    def __del__(self):  # the signal lands while this runs\n"
        "        cli.raise_interrupt(signal.SIGINT, None)\n"
        "try:\n"
        "    Finalised()\n"
        "    for _ in range(10_000_000):\n"
        "        pass\n"
        "    print('went on')\n"
        "except KeyboardInterrupt as exc:\n"
        "    print('interrupted:', exc)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "interrupted: signal 2", (r.stdout, r.stderr)
    assert r.stderr == "", r.stderr


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # the dropped interrupt
def test_an_interrupt_a_finalizer_swallowed_still_stops_the_run(tmp_path, monkeypatch):
    """The handler's KeyboardInterrupt raised while a finalizer runs is printed and dropped by
    Python, and `cosim run` ignores the signals after the first: the run went on to its end (a
    20,000 s run that did not stop for two Ctrl-C). Now it stops at its next sample, marked
    interrupted, its files whole."""
    import json
    import signal

    import pandas as pd

    from cosim.cli import common as cli
    from cosim.config import load_config
    from cosim.recording.signals import CRITICAL
    from cosim.runs.runner import run_experiment

    # the handler as `cosim run` arms it (the first signal raises, the later ones are ignored)
    monkeypatch.setitem(cli.STOPPING, "once", True)
    monkeypatch.setitem(cli.STOPPING, "now", False)
    monkeypatch.setattr(CRITICAL, "requested", False, raising=False)

    class Finalised:
        def __del__(self):  # the signal lands while this runs
            cli.raise_interrupt(signal.SIGINT, None)

    seen = []

    def progress(t):
        seen.append(t)
        if len(seen) == 3:
            Finalised()  # dropped at once: its __del__ raises, Python prints "Exception ignored"

    cfg = load_config(ROOT / "experiments/paper/fig6_cosim.toml", ["time.duration_s=60.0"])
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run_experiment(cfg, out, progress=progress)
    cli.raise_interrupt(signal.SIGINT, None)  # a second signal now is ignored, as in `cosim run`
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and len(seen) == 3 and info["sim_time_s"] < 60.0
    for name, rows in info["rows"].items():
        assert len(pd.read_parquet(out / f"{name}.parquet")) == rows, name
    assert CRITICAL.requested is False  # nothing left to raise in a later run in this process


@pytest.mark.slow
def test_overwrite_removes_only_what_cosim_wrote_and_only_from_its_own_folders(tmp_path):
    """--overwrite removed the user's figures/paper_fig1.pdf, a metrics.parquet of their own and a
    folder lr=0.1/ in folders whose run.json or sweep.json another tool wrote."""
    # a run folder of cosim's, with a figure of the user's in figures/
    out = tmp_path / "r"
    assert cosim("run", FIG6, "--out", out, "--set", "time.duration_s=2", "--quiet").returncode == 0
    (out / "figures" / "paper_fig1.pdf").write_text("mine")
    r = cosim("run", FIG6, "--out", out, "--set", "time.duration_s=2", "--quiet", "--overwrite", "--no-plot")
    assert r.returncode == 0, r.stderr
    assert (out / "figures" / "paper_fig1.pdf").read_text() == "mine"
    assert not (out / "figures" / "metrics.png").exists()  # cosim's figures went (this run drew none)
    # another tool's run.json and metrics.parquet: refused, nothing removed
    other = tmp_path / "theirs"
    other.mkdir()
    (other / "run.json").write_text('{"tool": "someone else", "lr": 0.1}')
    (other / "metrics.parquet").write_text("their data")
    r = cosim("run", FIG6, "--out", other, "--set", "time.duration_s=2", "--quiet", "--overwrite")
    assert r.returncode == 2 and "not written by cosim" in r.stderr and "Traceback" not in r.stderr
    assert (other / "metrics.parquet").read_text() == "their data"
    assert "someone else" in (other / "run.json").read_text()
    # another tool's sweep.json beside a folder lr=0.1/ of theirs: refused, nothing removed
    sw = tmp_path / "sweep_theirs"
    (sw / "lr=0.1").mkdir(parents=True)
    (sw / "sweep.json").write_text('{"experiment": "theirs"}')
    (sw / "lr=0.1" / "run.json").write_text('{"loss": 0.3}')
    r = cosim("sweep", _sweep(tmp_path), "--out", sw, "--overwrite", "--workers", "1", "--quiet")
    assert r.returncode == 2 and "not written by cosim" in r.stderr
    assert (sw / "lr=0.1" / "run.json").read_text() == '{"loss": 0.3}' and (sw / "sweep.json").exists()


@pytest.mark.slow
def test_a_second_sweep_into_a_live_sweep_is_refused_and_the_first_is_untouched(tmp_path):
    """A second `cosim sweep --resume` or `--overwrite` into a sweep still running deleted its runs'
    files (13 of 13 tries); it is refused now, and the first sweep ends complete."""
    import json
    import time

    import pandas as pd

    f = tmp_path / "long.toml"
    f.write_text(f'name = "long"\nbase = "{ROOT / "experiments/paper/fig6_cosim.toml"}"\nseeds = 2\n'
                 '[set]\n"time.duration_s" = 400.0\n"logging.packets" = "counters"\n')
    out = tmp_path / "sw"
    first = subprocess.Popen([sys.executable, "-m", "cosim.cli", "sweep", str(f), "--out", str(out), "--workers", "1",
                              "--quiet"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while not ((out / "sweep.lock").exists() and (out / "sweep.json").exists()) and time.time() - t0 < 60:
        time.sleep(0.05)
    assert (out / "sweep.lock").exists(), first.communicate(timeout=120)
    for flag in ("--resume", "--overwrite"):
        r = cosim("sweep", f, "--out", out, flag, "--workers", "1", "--quiet")
        assert r.returncode == 2 and "another cosim sweep is running there" in r.stderr, (flag, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["status"] == "complete" and meta["finished"] == 2 and not (out / "sweep.lock").exists()
    assert len(pd.read_parquet(out / "summary.parquet")) == 2


@pytest.mark.slow  # (real processes or a full tmpfs: CI runs it; the quick suite skips it)
def test_overwrite_goes_by_cosims_record_of_what_it_wrote(tmp_path):
    """run.json records the tables with their sizes, a figures folder the figures: a file of the
    user's under a name cosim writes (their own trajectories.png, a metrics.parquet put in place
    of the run's) is refused, never removed or written over; what cosim wrote goes."""
    import json

    out = tmp_path / "r"
    assert cosim("run", FIG6, "--out", out, "--set", "time.duration_s=2", "--quiet", "--no-baseline").returncode == 0
    info = json.loads((out / "run.json").read_text())
    assert info["files"]["metrics.parquet"] == (out / "metrics.parquet").stat().st_size > 0
    record = json.loads((out / "figures" / ".cosim-files.json").read_text())
    assert record["trajectories.png"] == (out / "figures" / "trajectories.png").stat().st_size
    again = ("run", FIG6, "--out", out, "--set", "time.duration_s=2", "--quiet", "--overwrite", "--no-baseline")
    # the user's own version of a figure cosim draws
    (out / "figures" / "trajectories.png").write_bytes(b"my edited figure")
    r = cosim(*again)
    assert r.returncode == 2 and "trajectories.png" in r.stderr and "is not the file cosim wrote" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert (out / "figures" / "trajectories.png").read_bytes() == b"my edited figure"
    assert (out / "metrics.parquet").exists() and (out / "run.json").exists()  # nothing removed
    (out / "figures" / "trajectories.png").unlink()
    # a table cosim writes, replaced by the user's
    (out / "metrics.parquet").write_bytes(b"their own metrics")
    r = cosim(*again)
    assert r.returncode == 2 and "metrics.parquet" in r.stderr and "cosim wrote" in r.stderr
    assert (out / "metrics.parquet").read_bytes() == b"their own metrics"
    (out / "metrics.parquet").unlink()
    # a figure name cosim uses but did not write here (this run drew no delivery figure): the user's
    (out / "figures" / "delivery.png").write_bytes(b"mine too")
    r = cosim(*again)
    assert r.returncode == 2 and "delivery.png" in r.stderr and "does not list it" in r.stderr
    (out / "figures" / "delivery.png").unlink()
    # what is left is cosim's own: replaced, and the new run records its own files
    r = cosim(*again)
    assert r.returncode == 0, r.stderr
    new = json.loads((out / "run.json").read_text())
    assert set(new["files"]) >= {"agents.parquet", "events.parquet", "metrics.parquet"}


@pytest.mark.slow
def test_sweep_overwrite_goes_by_the_record_of_the_summary(tmp_path):
    import json

    out = tmp_path / "sw"
    f = _sweep(tmp_path)
    assert cosim("sweep", f, "--out", out, "--workers", "1", "--quiet").returncode == 0
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["files"]["summary.parquet"] == (out / "summary.parquet").stat().st_size
    (out / "summary.parquet").write_bytes(b"my summary")
    r = cosim("sweep", f, "--out", out, "--overwrite", "--workers", "1", "--quiet")
    assert r.returncode == 2 and "summary.parquet" in r.stderr and "is not the file cosim wrote" in r.stderr
    assert (out / "summary.parquet").read_bytes() == b"my summary"
    assert len(list(out.rglob("run.json"))) == 2  # nothing removed
