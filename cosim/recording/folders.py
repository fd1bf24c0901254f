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
import signal
import socket
import threading
import time
from pathlib import Path

from cosim.errors import CosimError

__all__ = ["RUN_FILES", "FIGURE_FILES", "written_by_cosim", "clear_run_folder", "clear_sweep_folder",
           "foreign_files", "note_written", "file_sizes", "FIGURES_RECORD",
           "FolderBusy", "acquire", "release", "live_writer", "run_state", "HEARTBEAT_S", "config_sha256"]

_TABLES = ("agents", "events", "metrics", "packets", "estimates", "protocol")
RUN_FILES = ("run.json", "run.json.tmp", "row.json", ".cosim-write-test", "run.lock", "run.lock.tmp", ".cosim-reserve",
             *(f"{t}.parquet" for t in _TABLES))
RUN_TABLE_FILES = tuple(f"{t}.parquet" for t in _TABLES)
SWEEP_FILES = ("sweep.json", "sweep.json.tmp", "summary.parquet", "summary.parquet.tmp", "_summary_parts", "sweep.lock",
               "sweep.lock.tmp", ".cosim-reserve")


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
    elif p.exists() or p.is_symlink():
        p.unlink()


#: run.json's note on a run whose tables its sweep dropped (``keep = "summary"``)
TABLES_DROPPED = ('its sweep kept counters only (keep = "summary"): the Parquet tables and figures were '
                  'removed; row.json and the sweep\'s summary.parquet hold its counters and outcome')


def drop_run_tables(path: Path) -> None:
    """Remove a finished run's tables and figures, and say so in its run.json (``tables_dropped``),
    so that reading it tells why they are not there."""
    import json

    from cosim.recording.writer import write_json_atomic

    info = json.loads((path / "run.json").read_text())
    info["tables_dropped"] = TABLES_DROPPED
    write_json_atomic(path / "run.json", info)
    for name in RUN_TABLE_FILES:
        _remove(path / name)
    _remove_figures(path / "figures", path / "run.json")


#: the figure files cosim writes (figures/ of a run, _figures/ of a sweep): only these are removed
FIGURE_FILES = (*(f"{n}.{e}" for n in ("trajectories", "snapshots", "metrics", "delivery", "delivery_by_cause",
                                       "sinr_map", "jam_knowledge", "connectivity", "localisation", "sweep")
                  for e in ("png", "pdf", "svg")), "run.gif", "view.html")


def written_by_cosim(path: Path) -> bool:
    """Whether ``path`` (a run.json or sweep.json) is one cosim wrote: a JSON table with the keys
    cosim puts there (run.json: status, engine, cosim_version; sweep.json: name, spec_sha256)."""
    import json

    keys = ("status", "engine", "cosim_version") if Path(path).name == "run.json" else ("name", "spec_sha256")
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and all(k in data for k in keys)


# ---------------------------------------------------------------- cosim's own record of its files
#: in a figures folder: the files cosim wrote there and their sizes (``note_written``)
FIGURES_RECORD = ".cosim-files.json"


def file_sizes(folder: Path, names) -> dict[str, int]:
    """{name: size} of those of ``names`` that are files in ``folder`` (what run.json's and
    sweep.json's ``files`` record when they are written last)."""
    out = {}
    for name in names:
        f = Path(folder) / name
        if f.is_file() and not f.is_symlink():
            out[name] = f.stat().st_size
    return out


def note_written(path: Path) -> None:
    """Add ``path`` (a figure, the viewer's page) with its size to its folder's record: the file
    ``--overwrite`` may remove because cosim wrote it. Never raises (a figure stays written)."""
    import json

    path = Path(path)
    rec = path.parent / FIGURES_RECORD
    home = path.parent.parent
    if path.parent.name not in ("figures", "_figures") or not (
            (home / "run.json").is_file() or (home / "sweep.json").is_file()):
        return  # a file written elsewhere (compare --out, view --out): no folder of cosim's to record in
    try:
        files = _record(rec) or {}
        files[path.name] = path.stat().st_size
        tmp = rec.with_name(rec.name + ".tmp")
        tmp.write_text(json.dumps(files))
        os.replace(tmp, rec)
    except OSError:
        pass


def _sizes(data) -> dict | None:
    """A record of files ({name: size}) from what a JSON file held, or None if it is not one."""
    return {k: v for k, v in data.items() if isinstance(v, int)} if isinstance(data, dict) else None


def _record(f: Path, key: str | None = None) -> dict | None:
    """The record of files in JSON file ``f`` (a figures folder's own; with ``key``, run.json's or
    sweep.json's ``files``); None when there is none (a run killed before its end) or it is not
    readable."""
    import json

    try:
        data = json.loads(Path(f).read_text())
    except (OSError, ValueError):
        return None
    if key is not None:
        data = data.get(key) if isinstance(data, dict) else None
    return _sizes(data)


def _not_ours(folder: Path, names, record: dict | None) -> dict[str, str]:
    """Those of ``names`` in ``folder`` that are files cosim did not write, by its record (another
    size than the record's, or absent from a record that exists), each with why. Without a record
    (a run killed before its end, a folder of an older cosim) the names are cosim's."""
    if record is None:
        return {}
    out = {}
    for name in names:
        f = folder / name
        if f.is_symlink() or f.exists():
            if name not in record:
                out[name] = f"{f} (cosim's record of what it wrote there does not list it)"
            elif not f.is_file() or f.is_symlink() or f.stat().st_size != record[name]:
                size = f.stat().st_size if f.is_file() else "not a file"
                out[name] = f"{f} (its size is {size}, cosim wrote {record[name]} bytes)"
    return out


def _figures_record(d: Path, owner: Path) -> dict | None:
    """What cosim wrote into figures folder ``d``; ``owner`` (run.json or sweep.json) keeps a record
    of its own files since cosim kept records, so then no figures record means no figure of cosim's."""
    rec = _record(d / FIGURES_RECORD)
    if rec is None and _record(owner, "files") is not None:
        return {}
    return rec


def foreign_files(path: Path, sweep: bool = False) -> list[str]:
    """The files in a run folder (or a sweep folder and its runs) that bear the name of one cosim
    writes but are not the one it wrote, by cosim's own record; ``--overwrite`` refuses them
    (removing them, or writing over them, would lose a file of the user's)."""
    path = Path(path)
    if not sweep:
        figures = _figures_record(path / "figures", path / "run.json")
        return [*_not_ours(path, RUN_TABLE_FILES, _record(path / "run.json", "files")).values(),
                *_not_ours(path / "figures", FIGURE_FILES, figures).values()]
    out = [*_not_ours(path, ("summary.parquet",), _record(path / "sweep.json", "files")).values()]
    for name in ("figures", "_figures"):
        out += _not_ours(path / name, FIGURE_FILES, _figures_record(path / name, path / "sweep.json")).values()
    for run_json in sorted(path.rglob("run.json")):
        if written_by_cosim(run_json) and all("=" in c for c in run_json.parent.relative_to(path).parts):
            out += foreign_files(run_json.parent)
    return out


def _remove_named(folder: Path, names, record: dict | None) -> None:
    """Remove those of ``names`` that cosim wrote into ``folder`` (all of them when it kept no record)."""
    bad = _not_ours(folder, names, record)
    for name in names:
        if name not in bad:
            _remove(folder / name)


def _remove_figures(d: Path, owner: Path) -> None:
    """cosim's figure files in folder d (by its record), then d if nothing else is in it (a
    user's file keeps it)."""
    if not d.is_dir() or d.is_symlink():
        _remove(d) if d.is_symlink() else None
        return
    _remove_named(d, FIGURE_FILES, _figures_record(d, owner))
    for name in (FIGURES_RECORD, FIGURES_RECORD + ".tmp"):
        _remove(d / name)
    if not any(d.iterdir()):
        d.rmdir()


def clear_run_folder(path: Path) -> list[Path]:
    """Remove the files cosim wrote into a run folder (its tables by run.json's record of them,
    its figures by theirs); returns what is left (the user's)."""
    path = Path(path)
    record = _record(path / "run.json", "files")
    _remove_named(path, RUN_TABLE_FILES, record)
    for name in RUN_FILES:
        if name not in RUN_TABLE_FILES and name not in ("run.json", "run.json.tmp"):
            _remove(path / name)
    _remove_figures(path / "figures", path / "run.json")
    for name in ("run.json", "run.json.tmp"):  # last: its record says what else is cosim's
        _remove(path / name)
    return sorted(path.iterdir()) if path.is_dir() else []


def clear_sweep_folder(path: Path) -> list[Path]:
    """Remove a sweep's own files and its run folders; returns what is left (the user's)."""
    path = Path(path)
    _remove_named(path, ("summary.parquet",), _record(path / "sweep.json", "files"))
    for name in ("figures", "_figures"):
        _remove_figures(path / name, path / "sweep.json")
    for child in list(path.iterdir()):
        if child.is_dir() and not child.is_symlink() and "=" in child.name:
            _clear_run_tree(child)
    for name in SWEEP_FILES:  # sweep.json last: its record says what else is cosim's
        if name != "summary.parquet":
            _remove(path / name)
    return sorted(path.iterdir())


def _clear_run_tree(d: Path) -> None:
    """A ``key=value`` folder of a sweep: clear the run folders in it, then drop what is empty."""
    if written_by_cosim(d / "run.json") or ((d / "row.json").exists() and not (d / "run.json").exists()):
        clear_run_folder(d)  # (a run.json of another tool's: its folder is left as it is)
    for child in list(d.iterdir()):
        if child.is_dir() and not child.is_symlink() and "=" in child.name:
            _clear_run_tree(child)
    if not any(d.iterdir()):
        d.rmdir()


# ---------------------------------------------------------------- one writer per run folder
LOCK = "run.lock"
#: a sweep's folder has its own lock: one sweep writes into it at a time
SWEEP_LOCK = "sweep.lock"


class FolderBusy(CosimError):
    """Another live cosim process is writing into this run folder."""


#: a running run rewrites run.json (writer.heartbeat_at, sim_time_s) at least this often (wall s)
HEARTBEAT_S = 10.0
#: a running run on another host whose heartbeat is older than this is taken for dead
STALE_AFTER_S = 6 * HEARTBEAT_S


def now_iso() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def config_sha256(config: dict) -> str:
    """The hash of a resolved config (canonical JSON): equal configs, equal hashes."""
    import hashlib

    return hashlib.sha256(json.dumps(config, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _process_start(pid: int) -> str | None:
    """When process ``pid`` started, as the kernel counts it (Linux: /proc/PID/stat's 22nd field,
    clock ticks since boot), or None where that cannot be read: with the pid it names one process,
    so a pid the system reused for another process is not taken for the writer."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[-1].split()[19]  # after the command name, which may hold spaces


def _this_writer() -> dict:
    t = now_iso()
    return {"pid": os.getpid(), "host": socket.gethostname(), "started_at": t, "heartbeat_at": t,
            "heartbeat_unix": time.time(), "process_start": _process_start(os.getpid())}


def _alive(pid: int, process_start: str | None = None) -> bool:
    """Process ``pid`` exists (and, where its start is known, is the one that started then)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: it exists
        pass
    if process_start is not None:
        now = _process_start(pid)
        if now is not None and now != process_start:  # the pid was reused by another process
            return False
    return True


def heartbeat_age(w: dict) -> float:
    """Seconds since a writer's last heartbeat (its lock's, rewritten every HEARTBEAT_S)."""
    try:
        return time.time() - float(w.get("heartbeat_unix") or 0.0)
    except (TypeError, ValueError):
        return float("inf")


class _Heartbeat:
    """Rewrites a held lock's heartbeat every HEARTBEAT_S from a daemon thread, so a slow step
    (a long sample, a large resolution) does not age it; ``acquire`` starts one, ``release``
    stops it before the lock goes."""

    def __init__(self, lock: Path, writer: dict):
        self.lock, self.writer = lock, dict(writer)
        self.stopped = threading.Event()
        self.thread = threading.Thread(target=self._run, name=f"cosim-heartbeat {lock}", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        from .signals import STOP_SIGNALS

        if hasattr(signal, "pthread_sigmask"):  # a Ctrl-C is the main thread's, never this one's
            signal.pthread_sigmask(signal.SIG_BLOCK, set(STOP_SIGNALS))
        while not self.stopped.wait(HEARTBEAT_S):
            self.beat()

    def beat(self) -> None:
        self.writer.update(heartbeat_at=now_iso(), heartbeat_unix=time.time())
        tmp = self.lock.with_name(self.lock.name + ".tmp")
        try:
            if self.stopped.is_set():
                return
            tmp.write_text(json.dumps(self.writer))
            os.replace(tmp, self.lock)
        except OSError:  # a full disk: the next beat tries again; the lock itself stays
            tmp.unlink(missing_ok=True)

    def stop(self) -> None:
        self.stopped.set()
        if self.thread is not threading.current_thread():
            self.thread.join(timeout=5)


_HEARTBEATS: dict[tuple[str, str], _Heartbeat] = {}


def live_writer(path: Path, lock: str = LOCK) -> dict | None:
    """The process writing into run folder ``path`` (a sweep's folder with ``lock = SWEEP_LOCK``) if
    it still runs (or runs on another host, where this one cannot tell), else None (no lock, or a
    stale one)."""
    try:
        w = json.loads((Path(path) / lock).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(w, dict) or not isinstance(w.get("pid"), int):
        return None
    if w.get("host") != socket.gethostname():  # another host's: alive while its heartbeat is fresh
        return w if heartbeat_age(w) <= STALE_AFTER_S else None
    return w if _alive(w["pid"], w.get("process_start")) else None


def describe(w: dict) -> str:
    return f"pid {w.get('pid')} on {w.get('host')}, started {w.get('started_at')}"


def acquire(path: Path, name: str = LOCK) -> dict:
    """Take the run folder's lock (run.lock, or ``name``: a sweep's SWEEP_LOCK; created
    exclusively); a stale lock (its process is gone) is taken over. FolderBusy if a live process
    holds it."""
    lock = Path(path) / name
    me = _this_writer()
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            w = live_writer(path, name)
            if w is not None and w.get("pid") != me["pid"]:
                raise FolderBusy(f"{path}: another cosim run is writing there ({describe(w)})") from None
            lock.unlink(missing_ok=True)  # stale: its writer is gone
            continue
        try:
            with os.fdopen(fd, "w") as f:
                json.dump(me, f)
        except BaseException:  # a full disk: no empty lock left behind to refuse every later run
            lock.unlink(missing_ok=True)
            raise
        key = (str(Path(path).resolve()), name)
        if key in _HEARTBEATS:
            _HEARTBEATS.pop(key).stop()
        _HEARTBEATS[key] = _Heartbeat(lock, me)
        return me
    raise FolderBusy(f"{path}: could not take the run folder's lock")


def path_too_long(path: Path) -> str | None:
    """Why the file system cannot take ``path`` (a name over NAME_MAX bytes, a path over
    PATH_MAX), or None; said before anything is written, not as a traceback from the first use."""
    path = Path(os.path.abspath(path))
    try:
        name_max = os.pathconf("/", "PC_NAME_MAX")
        path_max = os.pathconf("/", "PC_PATH_MAX")
    except (OSError, ValueError, AttributeError):
        name_max, path_max = 255, 4096
    n = len(os.fsencode(str(path)))
    if n >= path_max:
        return f"the path is {n} bytes long; this system allows {path_max - 1}"
    long = [p for p in path.parts if len(os.fsencode(p)) > name_max]
    if long:
        return f"the name {long[0][:40]!r}... is {len(os.fsencode(long[0]))} bytes long; this system allows {name_max}"
    return None


def drop_leftovers(path: Path) -> None:
    """Remove what a run that never started leaves in a folder with no run.json: its stale or
    empty lock (its process gone), its write probe and its disk reserve (cosim's own names)."""
    path = Path(path)
    if (path / "run.json").exists():
        return
    lock = path / LOCK
    if lock.is_file() and not lock.is_symlink() and live_writer(path) is None:
        try:
            w = json.loads(lock.read_text() or "{}")
        except (OSError, ValueError):
            w = None
        if w == {} or (isinstance(w, dict) and {"pid", "host"} <= set(w)):  # cosim's, or empty
            lock.unlink(missing_ok=True)
    for name in (".cosim-write-test", ".cosim-reserve", "run.json.tmp"):
        f = path / name
        if f.is_file() and not f.is_symlink():
            f.unlink(missing_ok=True)


def release(path: Path, name: str = LOCK) -> None:
    """Drop the lock (run.lock, or ``name``) if this process holds it."""
    lock = Path(path) / name
    beat = _HEARTBEATS.pop((str(Path(path).resolve()), name), None)
    if beat is not None:  # stopped first: it must not write the lock back after it goes
        beat.stop()
    try:
        if json.loads(lock.read_text()).get("pid") == os.getpid():
            lock.unlink()
    except (OSError, ValueError):
        pass


def sweep_state(path: Path, meta: dict) -> tuple[str, str]:
    """(state, sentence) of a sweep folder from its sweep.json ``meta``, as ``run_state`` for a
    run: ``running`` only while a live sweep holds sweep.lock, else ``stale``."""
    status = meta.get("status")
    if status != "running":
        return str(status), f"sweep.json says {status}"
    w = live_writer(path, SWEEP_LOCK)
    if w is not None:
        return "running", f"running ({describe(w)})"
    return "stale", ("stale: the sweep that wrote it is gone (sweep.json says running and no live sweep holds "
                     "sweep.lock); cosim sweep --resume finishes it")


def run_state(path: Path, info: dict) -> tuple[str, str]:
    """(state, sentence) of a run folder from its run.json ``info``: ``complete``, ``failed`` or
    ``interrupted`` as recorded; for ``running``, ``running`` if its writer is alive (same host: its
    pid exists and holds run.lock; another host: a heartbeat within STALE_AFTER_S), else ``stale``:
    the process that wrote it is gone and its Parquet files were never closed."""
    status = info.get("status")
    if status != "running":
        return str(status), f"run.json says {status}"
    w = info.get("writer") if isinstance(info.get("writer"), dict) else {}
    try:  # the lock's heartbeat, rewritten by a timer, is fresher than run.json's (written after samples)
        held = json.loads((Path(path) / LOCK).read_text())
    except (OSError, ValueError):
        held = None
    if isinstance(held, dict) and (held.get("pid"), held.get("host")) == (w.get("pid"), w.get("host")) \
            and heartbeat_age(held) < heartbeat_age(w):
        w = held
    who = f"pid {w.get('pid')} on {w.get('host')}"
    beat = w.get("heartbeat_at") or w.get("started_at")
    if w.get("host") == socket.gethostname():
        holder = live_writer(path)
        if holder is not None and holder.get("pid") == w.get("pid"):
            return "running", f"running ({who}, last heartbeat {beat})"
        return "stale", (f"stale: the process that wrote it is gone ({who}, last heartbeat {beat}); "
                         "run.json says running and its Parquet files were never closed")
    age = heartbeat_age(w)
    if age > STALE_AFTER_S:
        return "stale", (f"stale: no heartbeat from its writer for {age:.0f} s ({who}, last heartbeat {beat}); "
                         "its process is taken to be gone")
    return "running", f"running ({who}, last heartbeat {beat})"
