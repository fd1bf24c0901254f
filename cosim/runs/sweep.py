"""Sweeps: a sweep file's runs on a Dask cluster (an embedded local one by default), one
``Sweep`` whose phases are named methods.

Each run writes its own folder ``OUT/key=value/.../seed=N/``; its summary row is also kept as
``row.json`` there, and ``OUT/summary.parquet`` (one row per run) is rewritten atomically as runs
finish, so a stopped sweep keeps what it did. ``--resume`` skips runs whose row says complete and
reruns the rest. The sweep file and its expansion are ``cosim.runs.sweep_file``; what a run's row
says is ``cosim.runs.outcomes``.

Execution: Dask's concurrent.futures executor (``Client.get_executor``) on an embedded
``LocalCluster`` (worker processes, one thread each, loopback only) or on an existing scheduler
(``--scheduler`` / ``DASK_SCHEDULER_ADDRESS``). A run that raises is recorded as ``failed`` with its
error and the others go on; a run whose worker dies is rescheduled by Dask, and recorded as
``failed`` after ``allowed-failures`` deaths. The local workers are forked from a fork server
that ignores SIGINT (a terminal's Ctrl-C is the sweep's, which closes them); a scheduler that goes
away is ``SchedulerLost``, its runs in flight cancelled, not failed.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

import pandas as pd

from cosim.analysis.load import error_line
from cosim.errors import CosimError
from cosim.recording.folders import (
    SWEEP_LOCK,
    FolderBusy,
    acquire,
    clear_sweep_folder,
    describe,
    file_sizes,
    foreign_files,
    live_writer,
    path_too_long,
    release,
    written_by_cosim,
)
from cosim.recording.run_folder import RESERVE, RESERVE_BYTES
from cosim.recording.signals import critical, held, raise_pending
from cosim.recording.sweep_summary import SummaryWriter
from cosim.runs.outcomes import SUMMARY_COLUMNS, execute_run, failed_row, finished_row
from cosim.runs.sweep_file import SweepProblem, iter_tasks, load_sweep, point_values, sweep_columns, warning_lines

__all__ = ["Sweep", "SweepCutShort", "SweepNotWritten", "SchedulerLost", "run_sweep"]


#: run in each local worker as it starts (distributed's preload): SIGINT ignored there
WORKER_PRELOAD = "cosim.runs.worker_setup"


class SweepCutShort(CosimError):
    """A sweep that ended before its last run for a reason outside it; its finished runs are kept."""


class SweepNotWritten(SweepCutShort):
    """The sweep's summary or sweep.json could not be written (a full disk); its runs are kept."""


class SchedulerLost(SweepCutShort):
    """The Dask scheduler went away mid-sweep: the runs in flight were cancelled, not failed."""


class Sweep:
    """One sweep into its folder. ``run()`` goes through the phases in order: ``check`` (refuse
    before anything is written: an unguarded main script, a folder that holds another sweep, a
    changed sweep file on resume), ``connect`` (a remote scheduler, before any folder is made),
    ``open`` (the folder, sweep.json saying running, the summary), ``execute`` (a bounded window of
    runs on the executor), ``close`` (the summary merged, sweep.json saying how it ended)."""

    def __init__(self, path, out=None, workers: int | None = None, scheduler: str | None = None,
                 resume: bool = False, overwrite: bool = False, quiet: bool = False, allowed_failures: int = 2,
                 connect_timeout_s: float = 10.0, overrides=None, allow_modules=(), on_warning=None,
                 progress: bool | None = None):
        #: what hears the grid points' config warnings (one line each): a ConfigWarning by default
        self.on_warning = on_warning or _config_warning
        #: the bar of finished runs: in a notebook or on a terminal (None), always (True), never (False)
        self.progress = progress
        #: a sweep given as a dict is a sweep file in the current folder (its base is relative to it)
        self.path = path if not isinstance(path, Mapping) else "<sweep dict>"
        self.sw, self.base, self.base_path = load_sweep(path)
        where = Path.cwd() if isinstance(path, Mapping) else Path(path).resolve().parent
        self.out = Path(out) if out else Path("runs") / "sweeps" / self.sw.name
        self.meta_path = self.out / "sweep.json"
        self.scheduler = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")
        self.workers, self.resume, self.overwrite, self.quiet = workers, resume, overwrite, quiet
        self.allowed_failures, self.connect_timeout_s, self.overrides = allowed_failures, connect_timeout_s, overrides
        #: where a plug-in may come from: next to the base config and the sweep file (and each
        #: worker's current folder), and the modules allowed by name
        self.plugin_places = tuple(str(p) for p in {self.base_path.parent, where})
        self.allow_modules = tuple(allow_modules)
        self.client = None
        self.cluster = None
        self.skipped = 0
        self.rerun: dict[str, str] = {}
        self.not_written: str | None = None  # the summary or sweep.json could not be written (a full disk)

    def tasks(self):
        return iter_tasks(self.sw, self.base, self.base_path, self.out.resolve(), self.overrides)

    def check(self) -> None:
        out = self.out
        if not self.scheduler:  # before anything is written or removed
            from cosim.runs.main_guard import unguarded_call

            where = unguarded_call()
            if where is not None:
                raise SweepProblem(
                    f"{where[0]}, line {where[1]}: a local sweep's workers are new processes that run this "
                    "script's top level again, so they would each start the sweep; put the call under "
                    'if __name__ == "__main__":')
        too_long = path_too_long(out)
        if too_long:
            raise SweepProblem(f"--out {str(out)[:60]}...: {too_long}")
        if out.exists() and not out.is_dir():
            raise SweepProblem(f"--out {out}: exists and is not a directory")
        w = live_writer(out, SWEEP_LOCK) if out.is_dir() else None
        if w is not None and w.get("pid") != os.getpid():  # before anything is read, removed or written
            raise SweepProblem(f"--out {out}: another cosim sweep is running there ({describe(w)}); wait for it "
                               "to end, or stop it, before --resume or --overwrite")
        if self.meta_path.exists() and not (self.resume or self.overwrite):
            raise SweepProblem(f"--out {out}: already holds a sweep; pass --resume to finish it or --overwrite to "
                               "start over")
        first: dict = {}  # the first run of each behaviour the sweep names (collected in the same pass)

        warned, points = [], 0

        def noting(tasks):
            nonlocal points
            for t in tasks:
                first.setdefault((t.config.get("controller") or {}).get("behaviour", "paper"), t)
                if t.rep == 0:
                    points += 1
                    if t.warnings:
                        warned.append(t)
                yield t

        self.n_tasks, self.spec = _spec(noting(self.tasks()))
        for line in warning_lines(warned, points):  # before any run: the CLI prints them, Python warns
            self.on_warning(f"{self.path}: {line}")
        self._check_plugins(first.values())
        if self.resume and self.meta_path.exists() and not self.overwrite:
            try:
                old_spec = json.loads(self.meta_path.read_text()).get("spec_sha256")
            except (OSError, ValueError, AttributeError) as exc:
                why = exc.strerror if isinstance(exc, OSError) and exc.strerror else "not a JSON object"
                raise SweepProblem(
                    f"--resume: {self.meta_path} is damaged ({why}), so the sweep it started cannot be told; its "
                    "finished runs are untouched. Remove that sweep.json (or put back a good copy) and --resume "
                    "again: every finished run is checked against its own run.json before it is kept. (--overwrite "
                    "would delete them all.)") from None
            if old_spec != self.spec:
                raise SweepProblem(
                    f"--resume: {self.path} is not the sweep {out} holds (its grid, [set], seeds, engine or base "
                    "config changed since it started, so its runs would mix configurations); pass --overwrite to "
                    "start over, or choose another --out")

    def _check_plugins(self, tasks) -> None:
        """Every plug-in the runs name (one run of each), imported here from a trusted place before
        anything is written, so that a refused one is one line, not a failed run per task."""
        from cosim.config import parse_config
        from cosim.plugins import trusted
        from cosim.runs.runner import check_plugins

        with trusted(self.plugin_places, self.allow_modules):
            for t in tasks:
                check_plugins(parse_config(t.config, source=t.key))

    def connect(self) -> None:
        """A remote scheduler, before anything is written or removed: a mistyped address costs no folder."""
        if not self.scheduler:
            return
        from distributed import Client

        try:
            self.client = Client(self.scheduler, timeout=f"{self.connect_timeout_s}s")
        except (OSError, ValueError, TypeError) as exc:  # unreachable, or not an address
            raise SweepProblem(f"--scheduler {self.scheduler}: cannot connect ({error_line(exc)})") from None

    def open(self) -> None:
        sw = self.sw
        grid = point_values(sw)  # (a case's keys too: every key a run's folder path names)
        columns = sweep_columns(sw, self.overrides)
        self.n_workers = self.workers or os.cpu_count() or 1
        given = str(self.path) if str(self.path).startswith("<") else str(Path(self.path).resolve())
        self.meta = {"name": sw.name, "sweep_file": given, "base": str(self.base_path),
                     "status": "running", "grid": grid, "cases": sw.cases, "seeds": sw.seeds, "seed": sw.seed,
                     "runs": self.n_tasks,
                     "spec_sha256": self.spec, "keep": sw.keep,
                     "executor": self.scheduler or f"local:{self.n_workers}",
                     "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        try:
            _prepare_folder(self.out, self.meta_path, self.overwrite)
            try:
                acquire(self.out, SWEEP_LOCK)  # (one sweep at a time; released by close)
            except FolderBusy as exc:
                raise SweepProblem(f"--out {exc}") from None
            self._set_aside()
            with held():  # sweep.json says running only inside run()'s try, which always updates it
                _write_json(self.meta_path, self.meta)
                self.summary = SummaryWriter(self.out, list(columns), SUMMARY_COLUMNS, columns)
                self.summary.merge()
        except BaseException:
            if self.client is not None:  # closed by close() otherwise
                self.client.close()
            raise

    def _set_aside(self) -> None:
        """The sweep's disk reserve (as a run's), freed by close() so that a full disk still
        leaves room for the summary or, failing that, for sweep.json to say how it ended."""
        try:
            with open(self.out / RESERVE, "wb") as f:
                f.write(b"\0" * RESERVE_BYTES)
        except OSError as exc:
            (self.out / RESERVE).unlink(missing_ok=True)
            release(self.out, SWEEP_LOCK)
            raise SweepNotWritten(f"--out {self.out}: no room to start a sweep ({exc.strerror or exc})") from None

    def todo(self):
        """The runs to do, one at a time; on resume, the whole ones' rows go straight to the summary."""
        for t in self.tasks():
            if self.resume:
                row, why = finished_row(t)
                if row is not None:
                    self.summary.add(row)
                    self.skipped += 1
                    continue
                if why and len(self.rerun) < 100:
                    self.rerun[t.key] = why
            yield t

    def start_cluster(self) -> None:
        """The embedded local cluster, when no scheduler was given."""
        if self.client is not None:
            return
        from distributed import Client, LocalCluster

        # a Ctrl-C waits until the cluster is up (a second or two): a cluster stopped half built
        # cannot be closed, and distributed's exit hook then prints a traceback
        with critical():
            _forkserver_ignoring_sigint()
            self.cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=50,
                                        preload=[WORKER_PRELOAD])
            self.client = Client(self.cluster)

    def execute(self) -> None:
        """Every run to do, through a bounded window of runs in flight (the client holds neither
        every task nor every row); each finished run's row goes into the summary."""
        from concurrent.futures import CancelledError

        from distributed.scheduler import KilledWorker

        from cosim.runs.progress import progress_bar

        client, summary = self.client, self.summary
        ex = client.get_executor(pure=False)
        window = max(8, 4 * (sum(client.nthreads().values()) or self.n_workers))
        bar = progress_bar(self.n_tasks, self.progress, "run", self.sw.name, delay_s=0.0)
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=self.n_tasks, disable=True)
        pending: dict = {}
        source = self.todo()
        try:
            while True:
                for t in source:
                    task = replace(t, plugin_places=self.plugin_places, allow_modules=self.allow_modules)
                    try:
                        pending[ex.submit(execute_run, task)] = t
                    except Exception:
                        if client.status == "running":
                            raise
                        raise SchedulerLost(self._lost(len(pending))) from None
                    if len(pending) >= window:
                        break
                bar.n = summary.rows  # the whole runs found on resume count as done
                bar.refresh()
                if not pending:
                    break
                fut = _next_done(list(pending))
                t = pending.pop(fut)
                try:
                    row = fut.result()
                except CancelledError:  # cosim cancels nothing: the client lost its scheduler
                    raise SchedulerLost(self._lost(len(pending) + 1)) from None
                except KilledWorker as exc:
                    row = failed_row(t, f"worker died running this task ({exc})")
                    Path(t.out).mkdir(parents=True, exist_ok=True)
                    (Path(t.out) / "row.json").write_text(json.dumps(row, default=str))
                except Exception as exc:
                    row = failed_row(t, f"{type(exc).__name__}: {exc}")
                summary.add(row)
        finally:
            bar.close()

    def _lost(self, in_flight: int) -> str:
        where = f"--scheduler {self.scheduler}" if self.scheduler else "the local cluster"
        return (f"{where}: the scheduler went away after {self.summary.rows} of {self.n_tasks} runs; "
                f"{in_flight} in flight were cancelled, not failed; the finished ones are in "
                f"{self.out / 'summary.parquet'} (cosim sweep --resume runs the rest)")

    def close(self, status: str, error: str | None, wall_time_s: float) -> None:
        """Stop the cluster, merge the summary and write sweep.json's final state. A full disk
        here is recorded (``self.not_written``), never raised over the sweep's own ending."""
        with contextlib.suppress(Exception):  # (a client whose scheduler is gone may say so again)
            if self.client is not None:  # closed already, unless a Ctrl-C came before its with-block
                self.client.close(timeout=10)
        if self.cluster is not None:
            self.cluster.close()
        (self.out / RESERVE).unlink(missing_ok=True)
        summary_path = self.out / "summary.parquet"
        try:
            summary_path = self.summary.merge()
        except OSError as exc:
            self.not_written = f"cannot write {summary_path}: {exc.strerror or exc}"
            status, error = "failed", self.not_written
        self.meta["files"] = file_sizes(self.out, ("summary.parquet",))  # (what --overwrite may remove)
        self.meta.update(status=status, wall_time_s=round(wall_time_s, 3), finished=self.summary.rows,
                         failed=self.summary.failed, skipped_complete=self.skipped,
                         rerun_not_whole=len(self.rerun), rerun_reasons=self.rerun, summary=str(summary_path),
                         error=error)
        try:
            _write_json(self.meta_path, self.meta)
        except OSError as exc:  # sweep.json keeps its last state; the lock's release makes it stale
            self.not_written = self.not_written or f"cannot write {self.meta_path}: {exc.strerror or exc}"
        finally:
            release(self.out, SWEEP_LOCK)

    def run(self) -> pd.DataFrame:
        """Every phase; returns the summary DataFrame (also in OUT/summary.parquet)."""
        import dask
        import distributed  # noqa: F401  its config defaults first: dask.config.set's exit would drop them

        self.check()
        self.connect()
        self.open()
        t0 = time.time()
        status, error = "complete", None
        with dask.config.set({"distributed.scheduler.allowed-failures": self.allowed_failures,
                              "distributed.worker.multiprocessing-method": "forkserver"}), _client_logs_quiet():
            try:
                raise_pending()
                self.start_cluster()
                self.execute()
            except KeyboardInterrupt:
                status = "interrupted"
                raise
            except SweepProblem:
                raise
            except SchedulerLost as exc:
                status, error = "failed", str(exc)
                raise
            except Exception as exc:  # the sweep.json must not say complete
                status, error = "failed", f"{type(exc).__name__}: {error_line(exc)}"
                raise
            finally:
                self.close(status, error, time.time() - t0)
        if self.not_written:
            raise SweepNotWritten(f"{self.not_written}; the finished runs are kept in their folders "
                                  "(cosim sweep --resume makes the summary once there is room)")
        return pd.read_parquet(self.out / "summary.parquet")


def run_sweep(path, out=None, workers: int | None = None, scheduler: str | None = None, resume: bool = False,
              overwrite: bool = False, quiet: bool = False, allowed_failures: int = 2,
              connect_timeout_s: float = 10.0, overrides=None, allow_modules=(), on_warning=None,
              progress: bool | None = None) -> pd.DataFrame:
    """Run a sweep; returns its summary DataFrame (also in OUT/summary.parquet). ``on_warning``
    hears each config warning line of its grid points (default: ``warnings.warn`` a ConfigWarning)."""
    return Sweep(path, out, workers, scheduler, resume, overwrite, quiet, allowed_failures, connect_timeout_s,
                 overrides, allow_modules, on_warning, progress).run()


def _next_done(futures, poll_s: float = 0.5):
    """The first of ``futures`` to finish, waiting in slices of ``poll_s``: a wait without a timeout
    blocks the main thread in the kernel, and a signal that another thread took (a dying worker's
    pipe, distributed's own threads) would then never run its Python handler: one Ctrl-C hung the
    sweep with sweep.json 'running'."""
    from concurrent.futures import FIRST_COMPLETED, wait

    while True:
        done, _ = wait(futures, timeout=poll_s, return_when=FIRST_COMPLETED)
        if done:
            return next(f for f in futures if f in done)  # (the first in submission order among them)


def _forkserver_ignoring_sigint() -> None:
    """Start multiprocessing's fork server with SIGINT ignored, for the local cluster's workers
    to be forked from (distributed's ``multiprocessing-method = "forkserver"``). The server
    hands its own disposition on to every worker it forks, now and when the nanny restarts one,
    and Python and asyncio leave an ignored SIGINT alone: a terminal's Ctrl-C, sent to the whole
    process group, then stops only this process, whose main thread closes the workers (each
    printed a traceback of its own before). SIGINT is ignored here only while the server's
    process is made (a fork and an exec), so a Ctrl-C meant for the sweep is not lost."""
    import multiprocessing.forkserver
    import signal

    if not hasattr(signal, "pthread_sigmask"):  # (POSIX only; Windows has no process groups)
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        multiprocessing.forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, old)


@contextlib.contextmanager
def _client_logs_quiet():
    """distributed's client logs a lost scheduler as an ERROR with two tracebacks on every try to
    reconnect; the sweep says it once, as SchedulerLost."""
    import logging

    log = logging.getLogger("distributed.client")
    old = log.level
    log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        log.setLevel(old)


def _config_warning(line: str) -> None:
    import warnings

    from cosim.errors import ConfigWarning

    warnings.warn(line, ConfigWarning, stacklevel=4)


def _spec(tasks) -> tuple[int, str]:
    """(how many runs, the hash of their keys and configs), streamed: the same hash as
    ``config_sha256({"runs": [[key, config hash], ...]})`` of the whole list."""
    import hashlib

    h = hashlib.sha256(b'{"runs":[')
    n = 0
    for t in tasks:
        h.update((b"," if n else b"") + json.dumps([t.key, t.config_sha256], separators=(",", ":")).encode())
        n += 1
    h.update(b"]}")
    return n, h.hexdigest()


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_suffix(".json.tmp")
    try:
        tmp.write_text(json.dumps(data, indent=2, default=str) + "\n")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _prepare_folder(out: Path, meta_path: Path, overwrite: bool) -> None:
    """``out`` made ready for a sweep: with ``overwrite``, its old sweep's own files removed (the
    user's stay); then made and tested writable."""
    if overwrite and out.exists():
        if not meta_path.exists() and any(out.iterdir()):
            raise SweepProblem(f"--out {out}: holds files but no sweep (no sweep.json); --overwrite removes only "
                               "a sweep's own files, so choose another --out")
        if meta_path.exists() and not written_by_cosim(meta_path):
            raise SweepProblem(f"--out {out}: its sweep.json was not written by cosim; --overwrite removes only a "
                               "cosim sweep's files, so choose another --out")
        foreign = foreign_files(out, sweep=True)
        if foreign:
            raise SweepProblem(f"--out {out}: {foreign[0]} is not the file cosim wrote there; --overwrite removes "
                               "only what cosim wrote and would write over it, so move it or choose another --out")
        try:
            clear_sweep_folder(out)  # a sweep's own files only: the user's stay
        except OSError as exc:
            raise SweepProblem(f"--out {out}: cannot remove the old sweep ({exc.strerror or exc})") from None
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / ".cosim-write-test").write_text("")
        (out / ".cosim-write-test").unlink()
    except OSError as exc:
        raise SweepProblem(f"--out {out}: cannot write there ({exc.strerror or exc})") from None
