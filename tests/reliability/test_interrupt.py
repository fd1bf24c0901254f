"""A real `cosim run` stopped by SIGINT, SIGTERM or SIGHUP leaves readable files marked interrupted."""

import json
import pathlib
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=["SIGINT", "SIGTERM", "SIGHUP"])
def test_signal_mid_run(tmp_path, sig):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim.cli", "run", str(ROOT / "experiments/paper/fig6_cosim.toml"),
         "--set", "time.duration_s=20000", "--set", "output.row_group_rows=2000", "--out", str(out), "--no-plot"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
    )
    # wait until the run is under way (a first row group of agents written), then stop it
    deadline = time.time() + 60
    while time.time() < deadline:
        info = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
        if info.get("status") == "running" and (out / "agents.parquet").exists() and \
                (out / "agents.parquet").stat().st_size > 4096:
            break
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted"
    reached = info["sim_time_s"]
    assert 0 < reached < 20000
    frames = {t: pd.read_parquet(out / f"{t}.parquet") for t in ("agents", "events", "metrics", "packets")}
    assert frames["metrics"].t_s.max() == reached
    assert len(frames["agents"]) == 7 * len(frames["metrics"])
    assert len(frames["packets"]) > 0
    assert info["rows"]["packets"] == len(frames["packets"])
    # no row group written twice (a signal between writing and forgetting it once did that)
    assert not frames["packets"].duplicated(["src", "seq", "dst"]).any()
    assert not frames["agents"].duplicated(["t_s", "agent"]).any()
    assert all(info["rows"][t] == len(frames[t]) for t in frames)
    assert info["packet_counts"]["candidates"] >= len(frames["packets"])


@pytest.mark.slow
def test_exception_inside_a_run_marks_failed_and_exits_nonzero(tmp_path):
    out = tmp_path / "run"
    code = (
        "import sys, cosim.engines.lockstep as l\n"
        "n = {'k': 0}\n"
        "real = l.oracle_views\n"
        "def boom(*a, **k):\n"
        "    n['k'] += 1\n"
        "    if n['k'] > 700: raise FloatingPointError('injected in step 101')\n"
        "    return real(*a, **k)\n"
        "l.oracle_views = boom\n"
        "from cosim.cli.commands import main\n"
        f"main(['run', {str(ROOT / 'experiments/paper/fig6.toml')!r}, '--out', {str(out)!r}, '--no-plot'])\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 1
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "run failed: FloatingPointError: injected in step 101" in err[0]
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and "injected in step 101" in info["error"]
    m = pd.read_parquet(out / "metrics.parquet")
    assert m.t_s.max() == 100.0 and info["sim_time_s"] == 100.0  # 100 steps of 7 calls, then the 701st fails
    assert len(pd.read_parquet(out / "agents.parquet")) == 7 * 101


def test_a_signal_inside_a_command_says_interrupted(monkeypatch, capsys):
    """click turns a KeyboardInterrupt raised inside a command into Abort; the command line said
    "aborted" for a Ctrl-C that landed there (seen when SIGINT came during `cosim validate`)."""
    import click

    from cosim.cli import commands as cli

    @click.command("interrupted-here")
    def command():
        raise KeyboardInterrupt("signal 2")  # what the handler raises when SIGINT lands here

    monkeypatch.setitem(cli.cli.commands, "interrupted-here", command)
    with pytest.raises(SystemExit) as exc:
        cli._main(["interrupted-here"], False)
    err = capsys.readouterr().err
    assert exc.value.code == 130 and err.strip() == "cosim: error: interrupted", err


@pytest.mark.slow
@pytest.mark.parametrize("command", ["validate", "sweep"])
def test_an_interrupt_caught_after_it_left_string_code_still_exits_130(tmp_path, command):
    """CPython marks a KeyboardInterrupt that leaves code run by exec or eval of a string (the
    namedtuple and dataclass classes that dask, psutil and others build while they are imported),
    even when it is caught, and a `python -m` process then kills itself with SIGINT at exit
    (status -2 to its parent) instead of exiting with the status it asked for. A signal that lands
    there is what this test makes happen every time: `python -m` as a user runs it."""
    fig6 = ROOT / "experiments" / "paper" / "fig6.toml"
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'name = "s"\nbase = "{fig6}"\nseeds = 1\n')
    argv = ["validate", str(fig6)] if command == "validate" else ["sweep", str(sweep), "--out", str(tmp_path / "o"),
                                                                  "--workers", "1", "--quiet"]
    target = "cosim.cli.inspect.load_config" if command == "validate" else "cosim.runs.sweep.iter_tasks"
    mod, name = target.rsplit(".", 1)
    (tmp_path / "probe.py").write_text(
        "import importlib, sys\n"
        f"m = importlib.import_module({mod!r})\n"
        "def interrupted(*a, **k):\n"
        "    exec('raise KeyboardInterrupt')\n"
        f"setattr(m, {name!r}, interrupted)\n"
        f"sys.argv = ['cosim', *{argv!r}]\n"
        "from cosim.cli.commands import main\n"
        "if __name__ == '__main__':  # (a local sweep refuses an unguarded top-level call)\n"
        "    main()\n")
    r = subprocess.run([sys.executable, "-m", "probe"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 130, (r.returncode, r.stderr)
    assert len(r.stderr.strip().splitlines()) == 1 and "interrupted" in r.stderr, r.stderr


def test_waiting_for_runs_hears_a_signal_that_another_thread_took():
    """The sweep's wait for its next finished run: a SIGINT delivered to another thread (the main
    thread has it blocked, as when a dying worker's pipe wakes one of distributed's threads) ends
    the wait within a poll, not never (one Ctrl-C hung a sweep with sweep.json 'running')."""
    import os
    import signal
    import threading
    import time
    from concurrent.futures import Future

    from cosim.runs.sweep import _next_done

    never = Future()

    def other_thread():
        time.sleep(0.3)
        os.kill(os.getpid(), signal.SIGINT)  # the main thread blocks it: this thread takes it
        time.sleep(5.0)
        if not never.done():
            never.set_result(None)  # a wait that heard nothing ends here, and the test fails

    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    th = threading.Thread(target=other_thread, daemon=True)
    th.start()  # (before the mask: the thread keeps SIGINT unblocked)
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    t0 = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            _next_done([never], poll_s=0.2)
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        signal.signal(signal.SIGINT, old)
    assert time.monotonic() - t0 < 2.0
