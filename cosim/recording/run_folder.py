"""A run folder: run.json (status, counters, the writer's heartbeat) and one ``TableWriter`` per
Parquet file. Writers are opened when the run starts and closed in ``RunFolder.finish`` on every
way out (complete, failed, interrupted), so every file left reads in pandas. Each file carries the
resolved config and seed in its metadata."""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path
from typing import Any

from cosim import __version__
from cosim.recording import folders
from cosim.recording.folders import RUN_TABLE_FILES, acquire, config_sha256, file_sizes, now_iso, release
from cosim.recording.provenance import provenance
from cosim.recording.schema import SCHEMAS
from cosim.recording.signals import critical, held
from cosim.recording.writer import NoRoom, TableWriter, write_json_atomic

__all__ = ["RunFolder", "update_run_json", "RESERVE"]


RESERVE = ".cosim-reserve"
#: bytes set aside while a run writes, freed before its files are closed: a full disk still
#: leaves room for the Parquet footers and the final run.json
RESERVE_BYTES = 1 << 20


def update_run_json(path: Path, **fields: Any) -> dict:
    """Add fields to a finished run's run.json (atomically)."""
    p = Path(path) / "run.json"
    info = json.loads(p.read_text())
    info.update(fields)
    write_json_atomic(p, info)
    return info


class RunFolder:
    """A run folder: run.json plus one TableWriter per Parquet file."""

    def __init__(self, path: Path, config: dict, seed: int, engine: str, tables: tuple[str, ...], row_group_rows: int,
                 oracles: list[str] | None = None, warnings: list[str] | None = None, schemas: dict | None = None):
        with held():  # an interrupt now waits until the folder is whole, so finish() can close it
            self._open(path, config, seed, engine, tables, row_group_rows, oracles, warnings, schemas)

    def _open(self, path, config, seed, engine, tables, row_group_rows, oracles, warnings=None,
              schemas=None) -> None:
        """(``schemas``: of tables whose columns the run decides, protocol.parquet's)"""
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.writer = acquire(self.path)  # one writer per run folder (FolderBusy otherwise)
        self._last_beat = time.time()
        self.config = config
        self.seed = seed
        self.engine = engine
        self.t0 = time.time()
        self.info: dict[str, Any] = {
            "status": "running",
            "engine": engine,
            "seed": seed,
            "cosim_version": __version__,
            "python": platform.python_version(),
            "provenance": provenance(),
            "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "wall_time_s": None,
            "sim_time_s": 0.0,
            "stop_rule_first_met_s": None,
            "oracles": list(oracles or []),
            "warnings": list(warnings or []),
            "writer": self.writer,
            "config_sha256": config_sha256(config),
            "rows": {},
            "error": None,
            "config": config,
        }
        try:
            with open(self.path / RESERVE, "wb") as f:
                f.truncate(0)
                f.write(b"\0" * RESERVE_BYTES)
            write_json_atomic(self.path / "run.json", self.info)
        except BaseException:
            (self.path / RESERVE).unlink(missing_ok=True)
            release(self.path)
            raise
        meta = {
            "cosim.config": json.dumps(config, sort_keys=True),
            "cosim.seed": str(seed),
            "cosim.engine": engine,
            "cosim.version": __version__,
            "cosim.provenance": json.dumps(provenance(), sort_keys=True),
        }
        self.tables: dict[str, TableWriter] = {}
        try:
            for name in tables:
                schema = (schemas or {}).get(name) or SCHEMAS[name]
                self.tables[name] = TableWriter(self.path / f"{name}.parquet", schema, meta, row_group_rows)
        except Exception as exc:  # cannot even open the files: the folder says so
            self._finish("failed", 0.0, error=f"{type(exc).__name__}: {exc}")
            raise

    def heartbeat(self, sim_time_s: float) -> None:
        """Rewrite run.json with the writer's heartbeat and the progress, at most every
        ``folders.HEARTBEAT_S`` of wall time (a dead run is told from a live one by it)."""
        now = time.time()
        if now - self._last_beat < folders.HEARTBEAT_S:
            return
        self._last_beat = now
        self.writer.update(heartbeat_at=now_iso(), heartbeat_unix=now)
        self.info["sim_time_s"] = float(sim_time_s)
        with critical():
            write_json_atomic(self.path / "run.json", self.info)

    def finish(self, status: str, sim_time_s: float, error: str | None = None, **extra: Any) -> dict:
        """Close every writer and write the final run.json; returns it.

        Runs with interrupting signals held back (``critical``: a second Ctrl-C waits until
        every file is closed and run.json is written); an interrupt that still lands here (no
        cosim signal handler installed) is recorded, the other files are closed, run.json says
        ``interrupted``, and the interrupt is raised again afterwards.
        """
        with critical():
            return self._finish(status, sim_time_s, error, **extra)

    def _finish(self, status: str, sim_time_s: float, error: str | None = None, **extra: Any) -> dict:
        close_errors = []
        interrupted = None
        (self.path / RESERVE).unlink(missing_ok=True)  # room for the footers and run.json
        for name, w in self.tables.items():
            try:
                w.close()
            except KeyboardInterrupt as exc:  # keep closing the others, then say so
                interrupted = exc
                close_errors.append(f"{name}: interrupted while closing")
            except NoRoom as exc:  # whole, with the rows that fitted
                close_errors.append(f"{name}.parquet: its last rows did not fit ({_reason(exc)}); it holds "
                                    f"{w.rows} rows")
            except Exception as exc:  # keep closing the others; a file that cannot be completed goes
                w.rows = 0
                close_errors.append(f"{name}.parquet: could not be completed ({_reason(exc)}); removed")
                try:
                    w.path.unlink(missing_ok=True)
                except OSError:
                    pass
        if interrupted is not None:
            status, close_errors = "interrupted", [e for e in close_errors if "interrupted" not in e]
            error = error or "interrupted by signal"
        self.info.update(extra)
        self.info["status"] = status if not close_errors else "failed"
        self.info["sim_time_s"] = float(sim_time_s)
        self.info["wall_time_s"] = round(time.time() - self.t0, 6)
        self.info["rows"] = {name: w.rows for name, w in self.tables.items()}
        errs = [e for e in [error, *close_errors] if e]
        self.info["error"] = "; ".join(errs) if errs else None
        # what this run wrote, with sizes: --overwrite removes these and nothing else of that name
        self.info["files"] = file_sizes(self.path, RUN_TABLE_FILES)
        try:
            write_json_atomic(self.path / "run.json", self.info)
        finally:
            release(self.path)
        if interrupted is not None:
            raise interrupted
        return self.info


def _reason(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return f"{type(exc).__name__}: {exc}"
