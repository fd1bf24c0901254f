"""Damaged and odd input end in one line and exit 2; every run folder's state is true.

The CLI runs in this process (``cosim.cli.main``) where no signal is involved, so the cases stay
fast; signals and concurrent processes are in test_reliability.py and test_interrupt.py. Each case
failed before its fix (a traceback, a wrong state in run.json, or a silent wrong answer).
"""

from __future__ import annotations

import errno
import json
import os
import pathlib
import shutil
import socket
import subprocess
import sys
import warnings

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from tests.conftest import cli_in_process as cosim

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIG6 = ROOT / "experiments" / "paper" / "fig6.toml"
FIG6_COSIM = ROOT / "experiments" / "paper" / "fig6_cosim.toml"


def one_line_error(code, err, *needles):
    assert code == 2, (code, err)
    lines = [x for x in err.strip().splitlines() if not x.startswith("cosim: warning")]
    assert len(lines) == 1 and lines[0].startswith("cosim: error: "), err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, (n, err)


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    """A short, complete lockstep run of fig6 (3 s)."""
    from cosim.config import load_config
    from cosim.runs.runner import run_experiment

    out = tmp_path_factory.mktemp("good") / "run"
    run_experiment(load_config(FIG6, ["time.duration_s=3"]), out)
    return out


def _copy(good_run, tmp_path, name):
    d = tmp_path / name
    shutil.copytree(good_run, d)
    return d


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _damage(good_run, tmp_path) -> dict[str, tuple[pathlib.Path, str]]:
    """Damaged copies of a good run: name -> (folder, text the message must hold)."""
    cases = {}
    d = _copy(good_run, tmp_path, "missing_parquet")
    (d / "metrics.parquet").unlink()
    cases["missing_parquet"] = (d, "metrics.parquet: missing")
    d = _copy(good_run, tmp_path, "truncated_parquet")
    f = d / "agents.parquet"
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    cases["truncated_parquet"] = (d, "agents.parquet: unreadable")
    d = _copy(good_run, tmp_path, "empty_run_json")
    (d / "run.json").write_text("")
    cases["empty_run_json"] = (d, "run.json: empty")
    d = _copy(good_run, tmp_path, "garbage_run_json")
    (d / "run.json").write_text("{not json")
    cases["garbage_run_json"] = (d, "run.json: not JSON")
    d = _copy(good_run, tmp_path, "list_run_json")
    (d / "run.json").write_text("[1, 2]")
    cases["list_run_json"] = (d, "not a cosim run record")
    d = _copy(good_run, tmp_path, "killed")  # what SIGKILL leaves: running, files without footers
    info = json.loads((d / "run.json").read_text())
    info.update(status="running", rows={}, writer={"pid": _dead_pid(), "host": socket.gethostname(),
                                                  "started_at": "then", "heartbeat_at": "then"})
    (d / "run.json").write_text(json.dumps(info))
    for t in ("agents", "metrics", "events"):
        f = d / f"{t}.parquet"
        f.write_bytes(f.read_bytes()[:-8])
    cases["killed"] = (d, "stale: the process that wrote it is gone")
    d = _copy(good_run, tmp_path, "rows_disagree")
    info = json.loads((d / "run.json").read_text())
    info["rows"]["metrics"] += 5
    (d / "run.json").write_text(json.dumps(info))
    cases["rows_disagree"] = (d, "metrics.parquet: holds 4 rows, run.json counts 9")
    return cases


def test_plot_and_compare_on_damaged_runs_say_one_line_naming_the_file(good_run, tmp_path, capsys):
    for name, (d, needle) in _damage(good_run, tmp_path).items():
        code, _, err = cosim(capsys, "plot", d)
        one_line_error(code, err, needle, str(d))
        code, _, err = cosim(capsys, "compare", good_run, d, "--out", tmp_path / f"{name}.png")
        one_line_error(code, err, needle)  # (compare checks every file's footer, not only those it reads)
        code, _, err = cosim(capsys, "validate", d)
        assert code == 2 and needle in err and "Traceback" not in err, (name, err)
    code, out, err = cosim(capsys, "validate", good_run)
    assert code == 0 and "run.json says complete" in out and "metrics 4" in out, err


def test_plot_of_a_run_that_never_sampled_and_of_paths_that_are_not_runs(good_run, tmp_path, capsys):
    from cosim.recording.run_folder import RunFolder

    empty = tmp_path / "interrupted_at_once"
    from cosim.config import config_to_dict, load_config

    cfg = config_to_dict(load_config(FIG6_COSIM))
    f = RunFolder(empty, cfg, 0, "lockstep", ("agents", "events", "metrics"), 100)
    f.finish("interrupted", 0.0, error="interrupted by signal")
    code, _, err = cosim(capsys, "plot", empty)
    one_line_error(code, err, "holds no samples to plot", "'interrupted'")
    code, _, err = cosim(capsys, "plot", tmp_path / "nope")
    one_line_error(code, err, "no such folder")
    code, _, err = cosim(capsys, "plot", tmp_path)
    one_line_error(code, err, "not a run folder")


def test_load_runs_skips_unreadable_runs_and_says_which(good_run, tmp_path):
    from cosim.analysis.load import load_runs

    tree = tmp_path / "tree"
    tree.mkdir()
    shutil.copytree(good_run, tree / "good")
    cases = _damage(good_run, tree)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        df = load_runs(tree, "metrics")
    # the copy with a truncated agents table has a whole metrics table: it is read
    assert set(df.run.unique()) == {str(tree / "good"), str(cases["truncated_parquet"][0])}
    assert len(df) == 2 * 4
    skipped = df.attrs["skipped"]
    # every damaged copy that has a metrics table, or no readable run.json, is named with its problem
    # (the copy whose metrics file is gone while run.json counts its rows is named too)
    expected = {str(d) for name, (d, _) in cases.items()}
    expected -= {str(cases["truncated_parquet"][0])}  # its metrics table is whole: read
    assert set(skipped) == expected, skipped
    assert any("skipped" in str(w.message) for w in caught)
    with pytest.warns(UserWarning, match="skipped 5 unreadable run"):
        agents = load_runs(tree, "agents")
    assert str(cases["truncated_parquet"][0]) in agents.attrs["skipped"]


def test_run_state_tells_a_live_writer_from_a_dead_one(tmp_path):
    from cosim.recording import folders

    me = socket.gethostname()
    folders.acquire(tmp_path)
    try:
        live = {"status": "running", "writer": {"pid": os.getpid(), "host": me, "heartbeat_at": "now"}}
        assert folders.run_state(tmp_path, live)[0] == "running"
    finally:
        folders.release(tmp_path)
    # the same pid without its lock: the process that held it is gone (or the pid was reused)
    assert folders.run_state(tmp_path, live)[0] == "stale"
    dead = {"status": "running", "writer": {"pid": _dead_pid(), "host": me}}
    state, sentence = folders.run_state(tmp_path, dead)
    assert state == "stale" and "the process that wrote it is gone" in sentence
    import time

    far = {"status": "running", "writer": {"pid": 1, "host": "elsewhere", "heartbeat_unix": time.time() - 3600}}
    assert folders.run_state(tmp_path, far)[0] == "stale"
    far["writer"]["heartbeat_unix"] = time.time() - 1
    assert folders.run_state(tmp_path, far)[0] == "running"
    assert folders.run_state(tmp_path, {"status": "complete"})[0] == "complete"


def test_a_running_run_rewrites_its_heartbeat(tmp_path, monkeypatch):
    from cosim.config import load_config
    from cosim.recording import folders, run_folder
    from cosim.runs.runner import run_experiment

    monkeypatch.setattr(folders, "HEARTBEAT_S", 0.0)
    seen = []
    real = run_folder.write_json_atomic

    def spy(path, data):
        if data.get("status") == "running":
            seen.append((data["writer"]["heartbeat_unix"], data["sim_time_s"]))
        real(path, data)

    monkeypatch.setattr(run_folder, "write_json_atomic", spy)
    run_experiment(load_config(FIG6, ["time.duration_s=5"]), tmp_path / "run")
    # the first write at the start, then one per sample (6 samples), progress going forward
    assert len(seen) == 1 + 6
    assert [s for _, s in seen] == [0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert all(b >= a for (a, _), (b, _) in zip(seen, seen[1:]))


# ---------------------------------------------------------------- disk full
def _check_failed_but_true(out: pathlib.Path, why: str):
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and why in info["error"]
    for t, n in info["rows"].items():
        f = out / f"{t}.parquet"
        assert (len(pd.read_parquet(f)) if f.exists() else 0) == n, t
    assert not (out / "run.json.tmp").exists() and not (out / "run.lock").exists()
    assert not (out / ".cosim-reserve").exists()
    return info


def test_a_full_disk_simulated_leaves_a_failed_run_whose_files_read(tmp_path, monkeypatch):
    """An ENOSPC writer: after the 5th row group every write fails, as on a full disk, until the
    run frees the space it set aside (its reserve file) to close its files."""
    from cosim.config import load_config
    from cosim.recording.writer import TableWriter
    from cosim.runs.runner import run_experiment

    calls = {"n": 0}
    real = TableWriter._write_group
    out = tmp_path / "run"

    def full(self, cols):
        calls["n"] += 1
        if calls["n"] > 5 and (out / ".cosim-reserve").exists():
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(self, cols)

    monkeypatch.setattr(TableWriter, "_write_group", full)
    cfg = load_config(FIG6_COSIM, ["time.duration_s=200", "output.row_group_rows=70"])
    with pytest.raises(OSError):
        run_experiment(cfg, out)
    info = _check_failed_but_true(out, "No space left on device")
    assert 0 < info["rows"]["agents"] < 7 * 201  # what was written before the disk filled is kept


def _mount_tmpfs(where: pathlib.Path, size: str) -> bool:
    where.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True)
    return r.returncode == 0


@pytest.mark.slow
def test_a_full_disk_for_real_leaves_a_failed_run_whose_files_read(tmp_path):
    """A 2 MiB file system (tmpfs; root can make one here and in CI); where none can be made, the
    simulated test above stands alone."""
    mnt = tmp_path / "tiny"
    if not _mount_tmpfs(mnt, "2m"):
        pytest.skip("cannot mount a tmpfs here (not root): test_a_full_disk_simulated covers the case")
    try:
        out = mnt / "run"
        r = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(FIG6_COSIM), "--out", str(out),
                            "--set", "time.duration_s=3000", "--set", "output.row_group_rows=2000",
                            "--no-plot", "--no-baseline"], capture_output=True, text=True, cwd=ROOT)
        assert r.returncode == 1 and "No space left on device" in r.stderr and "Traceback" not in r.stderr
        _check_failed_but_true(out, "No space left on device")
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


# ---------------------------------------------------------------- read-only places
@pytest.fixture
def read_only(tmp_path, good_run):
    """A read-only folder holding a copy of a good run (a tmpfs remounted read-only)."""
    mnt = tmp_path / "ro"
    if not _mount_tmpfs(mnt, "16m"):
        pytest.skip("cannot mount a tmpfs here (not root)")
    shutil.copytree(good_run, mnt / "run")
    subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_writing_into_a_read_only_place_says_one_line(read_only, good_run, capsys, tmp_path):
    code, _, err = cosim(capsys, "plot", read_only / "run")
    one_line_error(code, err, "Read-only file system", "figures")
    code, _, err = cosim(capsys, "compare", good_run, "--out", read_only / "c.png")
    one_line_error(code, err, "Read-only file system")
    code, _, err = cosim(capsys, "run", FIG6, "--out", read_only / "run", "--overwrite", "--no-plot")
    one_line_error(code, err, "Read-only file system")
    code, _, err = cosim(capsys, "run", FIG6, "--out", read_only / "new", "--no-plot")
    one_line_error(code, err, "Read-only file system")
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'name = "s"\nbase = "{FIG6}"\n')
    code, _, err = cosim(capsys, "sweep", sweep, "--out", read_only / "sw", "--quiet")
    one_line_error(code, err, "--out", "Read-only file system")
    assert "scheduler" not in err


# ---------------------------------------------------------------- sweeps
def _sweep_file(tmp_path, extra=""):
    f = tmp_path / "s.toml"
    f.write_text(f'name = "s"\nbase = "{FIG6}"\nseeds = 3\n[set]\n"time.duration_s" = 2.0\n{extra}')
    return f


def test_sweep_out_onto_a_file_and_an_unreachable_scheduler(tmp_path, capsys):
    from cosim.runs.sweep import run_sweep
    from cosim.runs.sweep_file import SweepProblem

    f = _sweep_file(tmp_path)
    code, _, err = cosim(capsys, "sweep", f, "--out", f, "--quiet")
    one_line_error(code, err, "exists and is not a directory")
    code, _, err = cosim(capsys, "sweep", f, "--out", tmp_path / "a", "--scheduler", "notaurl:::", "--quiet")
    one_line_error(code, err, "--scheduler notaurl:::", "cannot connect")
    assert not (tmp_path / "a").exists()  # a mistyped address costs no folder: the next try needs no --resume
    out = tmp_path / "b"
    with pytest.raises(SweepProblem, match="cannot connect"):
        run_sweep(f, out, scheduler="tcp://127.0.0.1:1", quiet=True, connect_timeout_s=0.5)
    assert not out.exists()


def test_sweeps_too_large_to_hold_are_refused_at_once(tmp_path, capsys):
    for extra, needle in (('[grid]\n"medium.latency_s" = { start = 0.0, stop = 1.0, step = 1e-10 }\n',
                           "10,000,000,001 x 3 seeds is more than 1,000,000 runs"),
                          ('[grid]\n"seed" = { start = 0, stop = 1e10, num = 10000000000 }\n', "more than"),):
        code, _, err = cosim(capsys, "sweep", _sweep_file(tmp_path, extra), "--quiet")
        one_line_error(code, err, needle)
    f = tmp_path / "many.toml"
    f.write_text(f'name = "many"\nbase = "{FIG6}"\nseeds = 1000000000\n')
    code, _, err = cosim(capsys, "sweep", f, "--quiet")
    one_line_error(code, err, "1,000,000,000 seeds is more than")


def test_plot_of_a_sweep_with_no_finished_run(tmp_path, capsys):
    from cosim.recording.sweep_summary import SummaryWriter
    from cosim.runs.outcomes import SUMMARY_COLUMNS

    (tmp_path / "sweep.json").write_text(json.dumps({"name": "s", "status": "interrupted", "grid": {}}))
    SummaryWriter(tmp_path, [], SUMMARY_COLUMNS, {}).merge()
    code, _, err = cosim(capsys, "plot", tmp_path)
    one_line_error(code, err, "no finished run to plot yet")
    (tmp_path / "summary.parquet").write_bytes(b"PAR1garbage")
    code, _, err = cosim(capsys, "plot", tmp_path)
    one_line_error(code, err, "summary.parquet: unreadable")


def test_resume_checks_each_finished_run_before_keeping_it(tmp_path, good_run):
    """A finished run is kept only when its files are whole and its config is the point's."""
    from cosim.config import config_to_dict, load_config
    from cosim.recording.folders import config_sha256
    from cosim.runs.outcomes import finished_row as _finished_row
    from cosim.runs.sweep_file import RunTask

    cfg = load_config(FIG6, ["time.duration_s=3"])
    h = config_sha256(config_to_dict(cfg))

    def task(d):
        (d / "row.json").write_text(json.dumps({"status": "complete", "run": d.name}))
        return RunTask(d.name, (), 0, 0, {}, str(d), h)

    assert json.loads((good_run / "run.json").read_text())["config_sha256"] == h
    ok = _copy(good_run, tmp_path, "ok")
    row, why = _finished_row(task(ok))  # derived from the run's files, not copied from row.json
    info = json.loads((ok / "run.json").read_text())
    assert why == "" and row["run"] == "ok" and row["status"] == "complete"
    assert row["sim_time_s"] == info["sim_time_s"]
    assert row["final_J_n"] == pd.read_parquet(ok / "metrics.parquet").J_n.iloc[-1]
    for name, (d, _needle) in _damage(good_run, tmp_path).items():
        row, why = _finished_row(task(d))
        assert row is None and why, name
    # pages that do not decode, with the footer and the row count intact: run again (they were kept)
    bad_pages = _copy(good_run, tmp_path, "bad_pages")
    f = bad_pages / "agents.parquet"
    b = bytearray(f.read_bytes())
    for k in range(4, min(len(b) // 2, 4 + pq.ParquetFile(f).metadata.row_group(0).column(0).total_compressed_size)):
        b[k] ^= 0xFF
    f.write_bytes(bytes(b))
    row, why = _finished_row(task(bad_pages))
    assert row is None and "agents.parquet" in why, why
    other = _copy(good_run, tmp_path, "other_config")
    t = task(other)
    row, why = _finished_row(RunTask(t.key, (), 0, 0, {}, t.out, "0" * 64))
    assert row is None and "its config is not this point's" in why


@pytest.mark.slow
def test_resume_reruns_damaged_runs_and_refuses_a_changed_sweep(tmp_path, capsys):
    f = _sweep_file(tmp_path)
    out = tmp_path / "sw"
    code, _, err = cosim(capsys, "sweep", f, "--out", out, "--workers", "1", "--quiet")
    assert code == 0, err
    runs = sorted(p.parent for p in out.rglob("run.json"))
    assert len(runs) == 3
    whole = runs[2] / "metrics.parquet"
    before = whole.stat().st_mtime_ns
    m = runs[0] / "metrics.parquet"
    m.write_bytes(m.read_bytes()[:100])  # truncated
    (runs[1] / "agents.parquet").unlink()  # deleted
    code, out_text, err = cosim(capsys, "sweep", f, "--out", out, "--workers", "1", "--resume")
    assert code == 0, err
    assert "rerun 2 finished run(s) that were not whole" in out_text
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["skipped_complete"] == 1 and meta["rerun_not_whole"] == 2
    # a row.json that disagrees with its run.json, or holds a value of the wrong type, is run again
    # (it was copied into the summary: 999 detections where run.json counted 9; a traceback)
    for r, key, value in ((runs[0], "detections", 999), (runs[1], "min_J_n", "abc")):
        row = json.loads((r / "row.json").read_text())
        row[key] = value
        (r / "row.json").write_text(json.dumps(row))
    code, out_text, err = cosim(capsys, "sweep", f, "--out", out, "--workers", "1", "--resume")
    assert code == 0 and "Traceback" not in err, err
    assert "rerun 2 finished run(s) that were not whole" in out_text
    summary = pd.read_parquet(out / "summary.parquet")
    counted = {json.loads((r / "run.json").read_text())["seed"]:
               json.loads((r / "run.json").read_text())["event_counts"].get("jam_detected", 0) for r in runs}
    assert {int(s_): int(d) for s_, d in zip(summary.seed, summary.detections)} == counted
    assert whole.stat().st_mtime_ns == before  # the whole run was not touched
    # a kept run's row is derived from its files again: a row.json value no table says is not copied
    row = json.loads((runs[2] / "row.json").read_text())
    row["final_J_n"] = 123.0
    (runs[2] / "row.json").write_text(json.dumps(row))
    code, _, err = cosim(capsys, "sweep", f, "--out", out, "--workers", "1", "--resume", "--quiet")
    assert code == 0, err
    summary = pd.read_parquet(out / "summary.parquet").set_index("seed")
    seed2 = json.loads((runs[2] / "run.json").read_text())["seed"]
    assert summary.final_J_n[seed2] == pd.read_parquet(whole).J_n.iloc[-1] != 123.0
    assert whole.stat().st_mtime_ns == before
    for r in runs:
        assert len(pd.read_parquet(r / "metrics.parquet")) == 3 and len(pd.read_parquet(r / "agents.parquet")) == 21
    f.write_text(f.read_text().replace('"time.duration_s" = 2.0', '"time.duration_s" = 3.0'))
    code, _, err = cosim(capsys, "sweep", f, "--out", out, "--workers", "1", "--resume", "--quiet")
    one_line_error(code, err, "changed since it started", "--overwrite")
    summary = pd.read_parquet(out / "summary.parquet")
    assert (summary.sim_time_s == 2.0).all()  # nothing mixed in
    # an overwrite onto a scheduler that cannot be reached removes nothing: it connects first
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    code, _, err = cosim(capsys, "sweep", f, "--out", out, "--overwrite", "--scheduler", "notaurl:::", "--quiet")
    one_line_error(code, err, "--scheduler notaurl:::", "cannot connect")
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    code, _, err = cosim(capsys, "sweep", f, "--out", out, "--workers", "1", "--overwrite", "--quiet")
    assert code == 0, err
    assert (pd.read_parquet(out / "summary.parquet").sim_time_s == 3.0).all()


@pytest.mark.slow
def test_ctrl_c_while_the_local_cluster_starts_waits_for_it_and_closes_it(tmp_path, monkeypatch):
    """A signal landing inside LocalCluster's start-up (simulated: the CLI's handler marks it
    pending, as it does inside a critical block): the sweep ends interrupted, the cluster closed."""
    import distributed

    from cosim.recording.signals import CRITICAL
    from cosim.runs.sweep import run_sweep

    made = []

    class Cluster(distributed.LocalCluster):
        def __init__(self, *a, **k):
            assert CRITICAL.depth > 0  # the start-up is protected
            CRITICAL.pending = True  # what the handler does when a signal comes now
            super().__init__(*a, **k)
            made.append(self)

    monkeypatch.setattr(distributed, "LocalCluster", Cluster)
    out = tmp_path / "sw"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(_sweep_file(tmp_path), out, workers=1, quiet=True)
    assert made and made[0].status.name == "closed"
    assert json.loads((out / "sweep.json").read_text())["status"] == "interrupted"


# ---------------------------------------------------------------- a signal before the folder is whole
def test_a_signal_while_the_run_folder_opens_ends_in_a_true_interrupted_folder(tmp_path, monkeypatch):
    from cosim.config import load_config
    from cosim.recording.signals import CRITICAL
    from cosim.recording.writer import TableWriter
    from cosim.runs.runner import run_experiment

    real = TableWriter.__init__

    def opening(self, *a, **k):
        assert CRITICAL.depth > 0  # opening is protected
        CRITICAL.pending = True  # a signal arrives now
        real(self, *a, **k)

    monkeypatch.setattr(TableWriter, "__init__", opening)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run_experiment(load_config(FIG6_COSIM, ["time.duration_s=5"]), out)
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted"
    assert set(info["rows"]) == {"agents", "events", "metrics", "packets"}
    for t, n in info["rows"].items():
        assert len(pd.read_parquet(out / f"{t}.parquet")) == n == 0
    assert not (out / "run.lock").exists()


def test_a_signal_before_the_run_folder_exists_leaves_nothing_and_says_so(tmp_path, monkeypatch, capsys):
    from cosim.runs import runner

    def interrupted(cfg):
        raise KeyboardInterrupt("signal")

    monkeypatch.setattr(runner, "build_scenario", interrupted)
    out = tmp_path / "run"
    code, _, err = cosim(capsys, "run", FIG6, "--out", out, "--no-plot")
    assert code == 130 and "before it started; nothing was written" in err and "run.json status" not in err
    assert not out.exists()


# ---------------------------------------------------------------- sizes and lengths
def test_memory_before_the_first_sample_does_not_grow_with_the_run_length():
    import tracemalloc

    from cosim.config import load_config
    from cosim.engines.des.engine import DesEngine
    from cosim.engines.scenario import build_scenario
    from cosim.recording.recorder import Recorder

    class Sink:  # a recorder that keeps nothing
        def __getattr__(self, name):
            return lambda *a, **k: None

    peaks = {}
    for duration in ("10", "1e12"):
        cfg = load_config(FIG6_COSIM, [f"time.duration_s={duration}", 'logging.packets="counters"'])
        sc = build_scenario(cfg)
        rec = Recorder.__new__(Recorder)
        rec.__dict__.update(folder=Sink(), observer=None, localisation=None, progress=None, counts={},
                            last_metrics={}, packets=None, packet_counts=None, radio_counts=None,
                            jammer_summary=None)
        rec.sample = lambda *a, **k: None
        tracemalloc.start()
        eng = DesEngine(cfg, sc, rec)
        eng.start()
        eng.env.run(until=3.0)
        peaks[duration] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peaks["1e12"] < peaks["10"] + 2_000_000, peaks


@pytest.mark.slow
def test_warnings_are_summarised_and_vectorised(capsys):
    from cosim.config import parse_config
    from cosim.config.warnings import coincident_pairs, config_warnings
    from tests.conftest import tiny_config

    cfg = parse_config(tiny_config(swarm={"positions_m": [[5.0, 5.0]] * 500}))
    w = [x for x in config_warnings(cfg) if "same point" in x]
    assert w == ["swarm.positions_m: 124,750 pairs of agents start at the same point (first: 0-1)"]
    # coincident_pairs against the n^2 loop it replaces, on points with many repeats (and -0.0)
    rng = np.random.default_rng(7)
    for _ in range(30):
        q = rng.integers(-2, 3, (rng.integers(2, 40), 2)).astype(float)
        q[q == 0] = rng.choice([0.0, -0.0], (q == 0).sum())
        pairs = [(a, b) for a in range(len(q)) for b in range(a + 1, len(q)) if np.all(q[a] == q[b])]
        assert coincident_pairs(q) == (len(pairs), pairs[0] if pairs else None)
    big = rng.uniform(0, 30000, (100_000, 2))
    big[77] = big[12]
    cfg = parse_config(tiny_config(swarm={"positions_m": big.tolist()}))
    assert [x for x in config_warnings(cfg) if "same point" in x] == [
        "swarm.positions_m[77]: agents 12 and 77 start at the same point"]


@pytest.mark.slow
def test_sizes_that_cannot_fit_are_refused_with_the_estimate(capsys, tmp_path):
    from cosim.config import ConfigError, parse_config
    from cosim.runs.capacity import DES_BYTES_PER_LINK, DES_LINK_SLACK, check_fits, memory_estimate
    from tests.conftest import tiny_config

    # 200,000 agents 1 cm apart on a line: every agent has about 2 x 35 m / 1 cm neighbours within reach
    pos = [[0.01 * i, 0.0] for i in range(200_000)]
    cfg = parse_config(tiny_config(engine="des", swarm={"positions_m": pos}))
    need, what = memory_estimate(cfg)
    assert need > 200_000 * 5000 * DES_BYTES_PER_LINK * DES_LINK_SLACK and "per link" in what
    with pytest.raises(ConfigError, match=r"200,000 agents on the des engine need about \d+\.\d TiB"):
        check_fits(cfg, "x.toml", available=24 * 2**30)
    small = parse_config(tiny_config(engine="des"))
    assert check_fits(small, "x.toml", available=24 * 2**30) < 300 * 2**20
    # memory in proportion to the links: the same agents spread out fit
    spread = parse_config(tiny_config(engine="des", swarm={"positions_m": [[400.0 * i, 0.0] for i in range(200_000)]}))
    assert memory_estimate(spread)[0] < 2**30
    src = tmp_path / "crowd.toml"
    src.write_text('name = "crowd"\nengine = "des"\n[time]\nduration_s = 10.0\n[swarm.formation]\n'
                   'kind = "disc"\nn = 300000\nradius_m = 5.0\n[destination]\nposition_m = [0, 0]\n')
    code, _, err = cosim(capsys, "run", str(src), "--out", str(tmp_path / "run"))
    one_line_error(code, err, "300,000 agents", "available")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("args,needle", [
    (["--set", "x=" + "[" * 1000 + "]" * 1000], "nested deeper than 32 levels"),
    (["--set", "swarm.positions_m.²=1"], "'²' is not an index"),
    (["--set", "time.duration_s=1e-10"], "time.duration_s: must be at least one control period"),
    (["--set", "swarm.positions_m=[[1e308, 0], [0, 0]]"], "swarm.positions_m[0][0]"),
    (["--set", "destination.position_m=[0, -1e300]"], "destination.position_m[1]"),
])
def test_nonsense_values_are_refused_in_one_line(capsys, args, needle):
    code, _, err = cosim(capsys, "validate", FIG6, *args)
    one_line_error(code, err, needle)


def test_a_deeply_nested_toml_file_is_refused_in_one_line(tmp_path, capsys):
    f = tmp_path / "deep.toml"
    f.write_text("x = " + "[" * 1000 + "]" * 1000 + "\n")
    code, _, err = cosim(capsys, "validate", f)
    one_line_error(code, err, str(f), "nested deeper than")
    code, _, err = cosim(capsys, "run", f)
    one_line_error(code, err, "nested deeper than")


def test_pq_footer_reading_is_what_check_run_relies_on(good_run):
    # check_run reads row counts from the footers only; they must be what pandas reads
    for t in ("agents", "events", "metrics"):
        f = good_run / f"{t}.parquet"
        assert pq.ParquetFile(f).metadata.num_rows == len(pd.read_parquet(f))
