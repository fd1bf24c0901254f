"""What cosim wrote in a folder, and removing only that (``--overwrite``).

A run folder holds run.json (and its .tmp while it is rewritten), the Parquet
tables, figures/ and, in a sweep, row.json; a sweep folder holds sweep.json,
summary.parquet, figures/ and one ``key=value/.../seed=N/`` run folder per run.
Overwriting removes those and nothing else: a user's own files in the same
folder stay where they are.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import time
from pathlib import Path

__all__ = ["RUN_FILES", "clear_run_folder", "clear_sweep_folder", "FolderBusy", "acquire", "release", "live_writer"]

_TABLES = ("agents", "events", "metrics", "packets")
RUN_FILES = ("run.json", "run.json.tmp", "row.json", ".cosim-write-test", "run.lock",
             *(f"{t}.parquet" for t in _TABLES))
SWEEP_FILES = ("sweep.json", "sweep.json.tmp", "summary.parquet", "summary.parquet.tmp")


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
    elif p.exists() or p.is_symlink():
        p.unlink()


def clear_run_folder(path: Path) -> list[Path]:
    """Remove the files cosim writes into a run folder; returns what is left (the user's)."""
    path = Path(path)
    for name in (*RUN_FILES, "figures"):
        _remove(path / name)
    return sorted(path.iterdir()) if path.is_dir() else []


def clear_sweep_folder(path: Path) -> list[Path]:
    """Remove a sweep's own files and its run folders; returns what is left (the user's)."""
    path = Path(path)
    for name in (*SWEEP_FILES, "figures"):
        _remove(path / name)
    for child in list(path.iterdir()):
        if child.is_dir() and not child.is_symlink() and "=" in child.name:
            _clear_run_tree(child)
    return sorted(path.iterdir())


def _clear_run_tree(d: Path) -> None:
    """A ``key=value`` folder of a sweep: clear the run folders in it, then drop what is empty."""
    if (d / "run.json").exists() or (d / "row.json").exists():
        clear_run_folder(d)
    for child in list(d.iterdir()):
        if child.is_dir() and not child.is_symlink() and "=" in child.name:
            _clear_run_tree(child)
    if not any(d.iterdir()):
        d.rmdir()


# ---------------------------------------------------------------- one writer per run folder
LOCK = "run.lock"


class FolderBusy(Exception):
    """Another live cosim process is writing into this run folder."""


def _this_writer() -> dict:
    return {"pid": os.getpid(), "host": socket.gethostname(), "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: it exists
        return True
    return True


def live_writer(path: Path) -> dict | None:
    """The process writing into run folder ``path`` if it still runs (or runs on another host,
    where this one cannot tell), else None (no lock, or a stale one)."""
    try:
        w = json.loads((Path(path) / LOCK).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(w, dict) or not isinstance(w.get("pid"), int):
        return None
    if w.get("host") != socket.gethostname():
        return w
    return w if _alive(w["pid"]) else None


def describe(w: dict) -> str:
    return f"pid {w.get('pid')} on {w.get('host')}, started {w.get('started_at')}"


def acquire(path: Path) -> dict:
    """Take the run folder's lock (run.lock, created exclusively); a stale lock (its process is
    gone) is taken over. FolderBusy if a live process holds it."""
    lock = Path(path) / LOCK
    me = _this_writer()
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            w = live_writer(path)
            if w is not None and w.get("pid") != me["pid"]:
                raise FolderBusy(f"{path}: another cosim run is writing there ({describe(w)})") from None
            lock.unlink(missing_ok=True)  # stale: its writer is gone
            continue
        with os.fdopen(fd, "w") as f:
            json.dump(me, f)
        return me
    raise FolderBusy(f"{path}: could not take the run folder's lock")


def release(path: Path) -> None:
    """Drop the lock if this process holds it."""
    lock = Path(path) / LOCK
    try:
        if json.loads(lock.read_text()).get("pid") == os.getpid():
            lock.unlink()
    except (OSError, ValueError):
        pass
