"""Live or dead: a writer is its pid *and* the process that pid named when it started, another
host's writer is alive while its heartbeat is fresh, and the heartbeat comes from a timer, not
from the run's progress. Each case failed before its fix: a reused pid kept a dead run
`running` forever, another host's dead lock was never taken over although validate called it
stale, and a slow step left the heartbeat 25 s and 175 s old."""

from __future__ import annotations

import json
import os
import socket
import time

import pytest

from tests.conftest import cli_in_process as cosim
from tests.reliability.test_damage import FIG6


@pytest.fixture
def dead_run(tmp_path):
    """A run folder as a killed writer leaves it: run.json `running` and its run.lock."""
    from cosim.config import load_config
    from cosim.runs.runner import run_experiment

    out = tmp_path / "run"
    run_experiment(load_config(FIG6, ["time.duration_s=3"]), out)
    info = json.loads((out / "run.json").read_text())

    def leave(writer: dict) -> None:
        (out / "run.json").write_text(json.dumps({**info, "status": "running", "writer": writer}))
        (out / "run.lock").write_text(json.dumps(writer))

    return out, leave


def test_a_pid_reused_by_another_process_is_not_the_writer(dead_run, capsys):
    out, leave = dead_run
    # pid 1 always exists; the writer recorded another start, as a pid the system gave again
    # to a new process does
    now = time.time()
    leave({"pid": 1, "host": socket.gethostname(), "started_at": "then", "heartbeat_at": "then",
           "heartbeat_unix": now, "process_start": "1"})
    code, o, e = cosim(capsys, "validate", out)
    o = o + e
    assert "stale: the process that wrote it is gone" in o, o
    # and the folder can be taken: --overwrite replaces the dead run
    code, _, err = cosim(capsys, "run", FIG6, "--out", out, "--overwrite", "--no-plot", "--quiet",
                         "--set", "time.duration_s=3")
    assert code == 0, err


def test_another_hosts_lock_with_an_old_heartbeat_is_taken_over(dead_run, capsys):
    from cosim.recording.folders import STALE_AFTER_S

    out, leave = dead_run
    old = time.time() - 2 * STALE_AFTER_S
    leave({"pid": 4242, "host": "elsewhere.example", "started_at": "then", "heartbeat_at": "then",
           "heartbeat_unix": old})
    code, o, e = cosim(capsys, "validate", out)
    o = o + e
    assert "stale: no heartbeat from its writer" in o
    code, _, err = cosim(capsys, "run", FIG6, "--out", out, "--overwrite", "--no-plot", "--quiet",
                         "--set", "time.duration_s=3")
    assert code == 0, err
    # a fresh one is still respected
    leave({"pid": 4242, "host": "elsewhere.example", "started_at": "now", "heartbeat_at": "now",
           "heartbeat_unix": time.time()})
    code, _, err = cosim(capsys, "run", FIG6, "--out", out, "--overwrite", "--no-plot", "--quiet")
    assert code == 2 and "another cosim run is writing there" in err


@pytest.mark.slow
def test_the_heartbeat_comes_from_a_timer_not_from_the_next_sample(tmp_path, monkeypatch):
    """A step that takes 1.5 s (a slow resolution, a large sample) with heartbeats due every
    0.2 s: the lock's heartbeat is fresh while the step still runs."""
    import cosim.engines.lockstep as lockstep
    from cosim.config import load_config
    from cosim.recording import folders
    from cosim.runs.runner import run_experiment

    monkeypatch.setattr(folders, "HEARTBEAT_S", 0.2)
    out = tmp_path / "run"
    seen, seen_threads = [], []
    real = lockstep.oracle_views
    calls = {"n": 0}

    def slow(*a, **k):
        calls["n"] += 1
        if calls["n"] == 30:  # one slow step, mid-run
            t0 = time.time()
            time.sleep(1.5)
            w = json.loads((out / "run.lock").read_text())
            seen.append(w["heartbeat_unix"] - t0)
            from cosim.recording.folders import run_state

            seen.append(run_state(out, json.loads((out / "run.json").read_text()))[1])
            seen_threads.extend(t for t in __import__("threading").enumerate()
                                if t.name == f"cosim-heartbeat {out / 'run.lock'}")
        return real(*a, **k)

    monkeypatch.setattr(lockstep, "oracle_views", slow)
    run_experiment(load_config(FIG6, ["time.duration_s=10"]), out)
    assert seen and seen[0] > 1.0, seen  # beaten during the step's last half second
    assert seen[1].startswith("running")
    assert not (out / "run.lock").exists() and not (out / "run.lock.tmp").exists()  # stopped, then released
    # (this run's heartbeat: other tests in this process may hold locks of their own)
    assert not [t for t in __import__("threading").enumerate() if t.name == f"cosim-heartbeat {out / 'run.lock'}"]
    assert any(t.name.startswith("cosim-heartbeat") for t in seen_threads)  # (the name the check looks for)


def test_the_process_start_names_this_process():
    from cosim.recording.folders import _alive, _process_start

    mine = _process_start(os.getpid())
    if mine is None:
        pytest.skip("no /proc here: the pid alone names the writer")
    assert _alive(os.getpid(), mine) and not _alive(os.getpid(), str(int(mine) + 1))
