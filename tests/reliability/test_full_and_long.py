"""Full disks, full temporary folders, names too long for the file system, damaged and stale
sweep records, and signals after a run completed: each ends in one line that says what is
left, and every file left reads. Each case failed before its fix (a traceback, an unreadable
Parquet file, a folder no later run could use, or advice that would delete finished runs).

Full disks are real: a small tmpfs (root can mount one here and in CI). Where none can be
mounted the cases are skipped, as test_damage.py's real full-disk case is; its simulated one
stands for the recorder there.
"""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import pandas as pd
import pytest

from tests.conftest import cli_in_process as cosim
from tests.reliability.test_damage import FIG6, FIG6_COSIM, _mount_tmpfs, one_line_error

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def tiny(tmp_path):
    """A 2 MiB file system, and a way to leave only ``kib`` KiB of it free."""
    mnt = tmp_path / "tiny"
    if not _mount_tmpfs(mnt, "2m"):
        pytest.skip("cannot mount a tmpfs here (not root)")

    def leave(kib: int) -> None:
        fill = mnt / "fill"
        fill.unlink(missing_ok=True)
        import os

        st = os.statvfs(mnt)
        free = st.f_bavail * st.f_frsize
        fill.write_bytes(b"\0" * max(0, free - kib * 1024))

    try:
        yield mnt, leave
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def _cosim_cmd(*args, env=None, timeout=300):
    import os

    return subprocess.run([sys.executable, "-m", "cosim.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, timeout=timeout, env={**os.environ, **(env or {})})


def _tables_read_as_run_json_says(out: pathlib.Path) -> dict:
    info = json.loads((out / "run.json").read_text())
    for t, n in info["rows"].items():
        f = out / f"{t}.parquet"
        assert (len(pd.read_parquet(f)) if f.exists() else 0) == n, t
    return info


@pytest.mark.slow  # (real processes or a full tmpfs: CI runs it; the quick suite skips it)
def test_a_full_disk_with_the_default_row_groups_leaves_every_file_readable(tiny):
    # 65,536-row packet groups (several MB as Arrow data) on a 2 MiB disk: before, the group's
    # write failed part way and packets.parquet had no footer (unreadable, 0 rows in run.json)
    mnt, _ = tiny
    out = mnt / "run"
    r = _cosim_cmd("run", FIG6_COSIM, "--out", out, "--set", "time.duration_s=3000", "--no-plot", "--no-baseline")
    assert r.returncode == 1 and "No space left on device" in r.stderr and "Traceback" not in r.stderr
    info = _tables_read_as_run_json_says(out)
    assert info["status"] == "failed"
    assert info["rows"]["packets"] > 0  # the groups that fitted, written shorter near the full disk
    assert not (out / "run.lock").exists() and not (out / ".cosim-reserve").exists()


@pytest.mark.slow  # (real processes or a full tmpfs: CI runs it; the quick suite skips it)
def test_a_run_refused_on_a_full_disk_leaves_a_folder_the_next_run_can_use(tiny, tmp_path):
    mnt, leave = tiny
    leave(0)
    out = mnt / "run"
    r = _cosim_cmd("run", FIG6, "--out", out, "--no-plot", "--quiet")
    assert r.returncode == 1 and "No space left on device" in r.stderr and "Traceback" not in r.stderr
    assert not (out / "run.lock").exists()
    leave(1500)
    r = _cosim_cmd("run", FIG6, "--out", out, "--no-plot", "--quiet", "--set", "time.duration_s=5")
    assert r.returncode == 0, r.stderr
    # an empty lock as a disk that filled between creating and writing it left one (no process
    # holds it): the next run takes the folder
    other = tmp_path / "left"
    other.mkdir()
    (other / "run.lock").write_text("")
    (other / ".cosim-reserve").write_bytes(b"\0" * 10)
    r = _cosim_cmd("run", FIG6, "--out", other, "--no-plot", "--quiet", "--set", "time.duration_s=5")
    assert r.returncode == 0, r.stderr


@pytest.mark.slow  # (real processes or a full tmpfs: CI runs it; the quick suite skips it)
def test_a_full_temporary_folder_costs_the_baseline_not_the_run(tiny, tmp_path):
    mnt, leave = tiny
    (mnt / "tmp").mkdir()
    leave(24)  # room for tempfile's probe, not for a lockstep run's files
    out = tmp_path / "run"
    r = _cosim_cmd("run", FIG6_COSIM, "--out", out, "--set", "time.duration_s=20", env={"TMPDIR": str(mnt / "tmp")})
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "no lockstep baseline" in r.stderr and "is complete" in r.stderr
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    assert (out / "figures" / "trajectories.png").is_file()


@pytest.mark.slow  # (real processes or a full tmpfs: CI runs it; the quick suite skips it)
def test_a_sweep_on_a_nearly_full_disk_ends_in_one_line_and_a_true_sweep_json(tiny, tmp_path):
    mnt, leave = tiny
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'name = "s"\nbase = "{FIG6_COSIM}"\nseeds = 3\n[set]\n"time.duration_s" = 200.0\n')
    for kib in (40, 1100):
        leave(kib)
        out = mnt / f"sw{kib}"
        r = _cosim_cmd("sweep", sweep, "--out", out, "--quiet")
        assert "Traceback" not in r.stderr, r.stderr
        if r.returncode:
            lines = [x for x in r.stderr.strip().splitlines() if not x.startswith("cosim: warning")]
            assert len(lines) == 1 and "No space left on device" in lines[0], r.stderr
        if (out / "sweep.json").exists():
            assert json.loads((out / "sweep.json").read_text())["status"] != "running"
        assert not (out / "sweep.lock").exists()


@pytest.mark.slow
def test_a_bench_out_that_cannot_be_written_is_refused_before_it_measures(capsys, tmp_path):
    (tmp_path / "ro").mkdir()
    (tmp_path / "ro").chmod(0o500)
    try:
        code, _, err = cosim(capsys, "bench", "--workload", "comm-unit-disk", "--agents", "10",
                             "--duration-s", "2", "--out", tmp_path / "ro" / "b.parquet")
    finally:
        (tmp_path / "ro").chmod(0o700)
    import os

    if os.geteuid() == 0:  # root writes anywhere: a folder named like the file instead
        (tmp_path / "b.parquet").mkdir()
        code, _, err = cosim(capsys, "bench", "--workload", "comm-unit-disk", "--agents", "10",
                             "--duration-s", "2", "--out", tmp_path / "b.parquet")
        one_line_error(code, err, "is a directory")
    else:
        one_line_error(code, err, "cannot write there")
    assert "wall for" not in err  # nothing was measured


def test_an_out_longer_than_the_system_takes_is_one_line(capsys, tmp_path):
    deep = tmp_path / "/".join(["d" * 200] * 25)  # over PATH_MAX (4096)
    code, _, err = cosim(capsys, "run", FIG6, "--out", deep, "--no-plot")
    one_line_error(code, err, "this system allows")
    code, _, err = cosim(capsys, "run", FIG6, "--out", tmp_path / ("n" * 300), "--no-plot")
    one_line_error(code, err, "300 bytes long")
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'name = "s"\nbase = "{FIG6}"\n')
    code, _, err = cosim(capsys, "sweep", sweep, "--out", deep, "--quiet")
    one_line_error(code, err, "this system allows")


def test_validate_refuses_what_run_refuses_names_and_grid_values(capsys, tmp_path):
    long_name = tmp_path / "long.toml"
    long_name.write_text(FIG6.read_text().replace('name = "fig6"', 'name = "' + "x" * 300 + '"', 1))
    assert 'name = "xxx' in long_name.read_text()
    code, _, err = cosim(capsys, "validate", long_name)
    one_line_error(code, err, "name", "at most 200")
    for value, needle in (('"' + "v" * 300 + '"', "file systems take 255"), ('"a\\u0000b"', "NUL")):
        sweep = tmp_path / "s.toml"
        sweep.write_text(f'name = "s"\nbase = "{FIG6}"\n[grid]\n"description" = [{value}]\n')
        code, _, err = cosim(capsys, "validate", sweep)
        one_line_error(code, err, "grid.description", needle)
        code, _, err = cosim(capsys, "sweep", sweep, "--out", tmp_path / "sw", "--quiet")
        one_line_error(code, err, "grid.description", needle)
        assert not (tmp_path / "sw").exists()


def _small_sweep(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'name = "s"\nbase = "{FIG6}"\nseeds = 2\n[set]\n"time.duration_s" = 3.0\n')
    out = tmp_path / "sw"
    code = cosim(None, "sweep", sweep, "--out", out, "--quiet")[0]
    assert code == 0
    return sweep, out


@pytest.mark.slow  # (real processes or a full tmpfs: CI runs it; the quick suite skips it)
def test_a_damaged_sweep_json_on_resume_never_advises_overwrite(capsys, tmp_path):
    sweep, out = _small_sweep(tmp_path)
    capsys.readouterr()
    (out / "sweep.json").write_text("garbage{")
    code, _, err = cosim(capsys, "sweep", sweep, "--out", out, "--resume", "--quiet")
    one_line_error(code, err, "sweep.json is damaged", "Remove that sweep.json", "would delete them all")
    assert "pass --overwrite" not in err
    (out / "sweep.json").unlink()  # as the message says: the finished runs are kept
    code, _, err = cosim(capsys, "sweep", sweep, "--out", out, "--resume", "--quiet")
    assert code == 0, err
    assert json.loads((out / "sweep.json").read_text())["skipped_complete"] == 2


@pytest.mark.slow  # (real processes or a full tmpfs: CI runs it; the quick suite skips it)
def test_a_sweep_json_left_running_by_a_dead_sweep_is_called_stale(capsys, tmp_path):
    _, out = _small_sweep(tmp_path)
    capsys.readouterr()
    code, o, _ = cosim(capsys, "validate", out)
    assert code == 0 and "sweep.json says complete" in o and "2 of 2 runs" in o
    meta = json.loads((out / "sweep.json").read_text())
    (out / "sweep.json").write_text(json.dumps({**meta, "status": "running"}))  # as a kill -9 leaves it
    code, o, _ = cosim(capsys, "validate", out)
    assert code == 2 and "stale: the sweep that wrote it is gone" in o and "--resume" in o
    code, _, err = cosim(capsys, "plot", out)
    assert code == 0 and "stale" in err


@pytest.mark.slow
def test_a_signal_after_the_run_completed_prints_its_path(tmp_path):
    """A Ctrl-C during the lockstep baseline (after the run's files are complete): the path and
    what is there, exit 130 (before: "interrupted" alone)."""
    out = tmp_path / "run"
    code = (
        "import os, signal, cosim.runs.runner as r\n"
        "def late(cfg):\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "    import time; time.sleep(5)\n"
        "r.lockstep_baseline = late\n"
        "from cosim.cli.commands import main\n"
        f"main(['run', {str(FIG6_COSIM)!r}, '--out', {str(out)!r}, '--set', 'time.duration_s=5'])\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert p.returncode == 130, p.stderr
    assert str(out) in p.stdout and "interrupted after the run completed" in p.stderr and "Traceback" not in p.stderr
    assert json.loads((out / "run.json").read_text())["status"] == "complete"


def test_plot_at_is_bounded(capsys, tmp_path):
    from cosim.cli.common import MAX_AT

    times = ",".join(str(float(t)) for t in range(MAX_AT + 1))
    code, _, err = cosim(capsys, "plot", tmp_path, "--at", times)
    one_line_error(code, err, f"{MAX_AT + 1} times given", f"at most {MAX_AT}")


def test_row_groups_are_bounded_and_counted_in_the_memory_estimate(capsys):
    from cosim.config import load_config
    from cosim.runs.capacity import ROW_BUFFER_BYTES, memory_estimate

    code, _, err = cosim(capsys, "validate", FIG6, "--set", "output.row_group_rows=1000000000000")
    one_line_error(code, err, "output.row_group_rows", "16777216")
    base = memory_estimate(load_config(FIG6))[0]
    big, what = memory_estimate(load_config(FIG6, [f"output.row_group_rows={2**24}"]))
    assert big - base == 4 * ROW_BUFFER_BYTES * (2**24 - 65536) and "row group" in what


@pytest.mark.slow
def test_validating_a_sweep_holds_one_task_at_a_time(tmp_path):
    """Before, `cosim validate SWEEP` built every task first (about 4 kB each: a million runs,
    4 GB); its peak memory now does not grow with the number of runs."""
    import tracemalloc

    from tests.conftest import cosim_in_process

    def peak(seeds: int) -> int:
        f = tmp_path / f"s{seeds}.toml"
        f.write_text(f'name = "s"\nbase = "{FIG6}"\nseeds = {seeds}\n')
        tracemalloc.start()
        try:
            assert cosim_in_process("validate", f).returncode == 0
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    peak(10)  # imports and caches first
    assert peak(700) - peak(100) < 600 * 1000  # 600 tasks more: under 1 kB each (about 4 kB before)
