"""A sweep stopped from outside says one line and sweep.json says how it ended.

- A terminal's Ctrl-C during a local sweep: SIGINT to the whole process group (the sweep and its
  Dask workers). The workers say nothing (each printed a Dask traceback of its own, 12 to 116
  lines in all, 41 times in 56).
- The scheduler killed mid-sweep: the runs in flight are cancelled, not failed (they were
  recorded as failed "CancelledError: " and sweep.json said complete, after a ClosedClientError
  traceback)."""

import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _sweep_file(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(f'name = "s"\nbase = "{ROOT / "experiments/paper/fig6_cosim.toml"}"\nseeds = 4\n'
                 '[set]\n"time.duration_s" = 400.0\n')
    return f


@pytest.mark.slow
@pytest.mark.parametrize("when", ["as the workers start", "while runs are in flight"])
def test_ctrl_c_to_the_process_group_is_one_line(tmp_path, when):
    out = tmp_path / "o"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim.cli", "sweep", str(_sweep_file(tmp_path)), "--out", str(out), "--workers", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, start_new_session=True)
    deadline = time.time() + 60
    ready = (lambda: (out / "sweep.json").exists()) if when == "as the workers start" else \
        (lambda: any(out.glob("**/agents.parquet")))
    while time.time() < deadline and not ready():
        time.sleep(0.02)
    time.sleep(0.3 if when == "as the workers start" else 1.0)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal does: the whole foreground group
    _, stderr = proc.communicate(timeout=90)
    lines = stderr.strip().splitlines()
    assert proc.returncode == 130, stderr
    assert len(lines) == 1 and lines[0].startswith("cosim: error: sweep interrupted"), stderr
    assert json.loads((out / "sweep.json").read_text())["status"] == "interrupted"


@pytest.mark.slow
def test_the_scheduler_killed_mid_sweep_is_one_line_and_cancels_no_row(tmp_path):
    import pandas as pd

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    address = f"tcp://127.0.0.1:{port}"
    bg = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, cwd=tmp_path)
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--dashboard-address", ":0"], **bg)
    workers = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "2",
                                "--nthreads", "1"], **bg)
    try:
        out = tmp_path / "o"
        proc = subprocess.Popen(
            [sys.executable, "-m", "cosim.cli", "sweep", str(_sweep_file(tmp_path)), "--out", str(out),
             "--scheduler", address],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, start_new_session=True)
        deadline = time.time() + 90
        while time.time() < deadline and not any(out.glob("**/agents.parquet")):
            time.sleep(0.05)
        time.sleep(1.0)
        scheduler.kill()
        _, stderr = proc.communicate(timeout=120)
    finally:
        scheduler.kill()
        os.killpg(workers.pid, signal.SIGKILL)
    lines = stderr.strip().splitlines()
    assert proc.returncode == 1, stderr
    assert len(lines) == 1 and "the scheduler went away" in lines[0] and "--resume" in lines[0], stderr
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["status"] == "failed" and "the scheduler went away" in meta["error"]
    summary = pd.read_parquet(out / "summary.parquet")
    assert len(summary) < 4 and (summary.status == "complete").all(), summary  # nothing cancelled is a row
