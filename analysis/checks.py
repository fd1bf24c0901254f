"""What can be wrong with a run folder, said in one sentence that names the file.

Every reader of a run (``cosim validate``, ``plot``, ``view``, ``compare``, ``export``,
``load_run`` and ``load_runs``, a sweep's ``--resume``) goes through these checks, so a damaged
folder is one line, never a traceback three functions into a figure:

- run.json: readable, a run record (a status cosim writes, counters as tables), and a config
  that validates (the one the run was made from);
- each Parquet file: it opens, holds the rows run.json counts, and its schema is cosim's for
  that table (every column, of its type; read from the footer);
- ``deep`` (``cosim validate RUN``; the readers do the same on each table they read): every data
  page decodes, and the values are ones a run writes: finite times and positions, agent ids
  that exist, every agent at every sample.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from cosim.errors import CosimError

__all__ = ["DamagedRun", "TablesDropped", "NotARunFolder", "read_run_json", "check_run", "error_line",
           "config_problem", "schema_problem", "value_problem", "read_checked", "nullable_ints", "n_agents",
           "checked_columns", "STATUSES"]

TABLES = ("agents", "events", "metrics", "packets", "estimates", "protocol")
#: the states run.json can say
STATUSES = ("running", "complete", "failed", "interrupted")


class DamagedRun(CosimError, ValueError):
    """A run folder that cannot be read as it says: the message names the file and what is wrong."""


class TablesDropped(DamagedRun):
    """A run whose sweep kept its counters only (``keep = "summary"``): its tables are gone on purpose."""


class NotARunFolder(DamagedRun, FileNotFoundError):
    """The path is no run folder at all (no such folder, or no run.json in it)."""


def error_line(exc: BaseException) -> str:
    """The first line of an exception's message (at most 200 characters), or its type's name."""
    text = str(exc).strip().splitlines()
    return (text[0][:200] if text else "") or type(exc).__name__


def read_run_json(path: str | Path) -> dict:
    """A run folder's run.json as a dict; DamagedRun (one line) when it is missing, empty, not
    JSON or not a run's record."""
    p = Path(path)
    f = p / "run.json"
    if not p.exists():
        raise NotARunFolder(f"{p}: no such folder")
    if not p.is_dir():
        raise NotARunFolder(f"{p}: not a folder")
    if not f.is_file():
        raise NotARunFolder(f"{p}: not a run folder (no run.json)")
    try:
        text = f.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise DamagedRun(f"{f}: cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    if not text.strip():
        raise DamagedRun(f"{f}: empty")
    try:
        info = json.loads(text)
    except ValueError as exc:
        raise DamagedRun(f"{f}: not JSON ({exc})") from None
    if not isinstance(info, dict) or not isinstance(info.get("status"), str):
        raise DamagedRun(f"{f}: not a cosim run record (no 'status')")
    if info["status"] not in STATUSES:
        raise DamagedRun(f"{f}: status {info['status'][:40]!r} is none of cosim's ({', '.join(STATUSES)})")
    if "rows" in info and not isinstance(info["rows"], dict):
        raise DamagedRun(f"{f}: 'rows' is not a table of row counts")
    if info["status"] == "running" and not isinstance(info.get("writer"), dict):
        raise DamagedRun(f"{f}: says running but names no writer")
    return info


def config_problem(path: Path, info: dict) -> str | None:
    """Why run.json's config is not one a run can be made from, or None."""
    from cosim.config import ConfigError, parse_config

    f = Path(path) / "run.json"
    cfg = info.get("config")
    if not isinstance(cfg, dict):
        return f"{f}: holds no config (its 'config' is {type(cfg).__name__})"
    try:
        parse_config(cfg, str(f))
    except ConfigError as exc:
        return f"{f}: its config is not valid: {error_line(exc).removeprefix(str(f) + ': ')}"
    return None


def n_agents(info: dict) -> int | None:
    """How many agents the run's config has (its swarm's positions: run.json keeps the resolved
    config), None if it cannot be told; read from the dict, not parsed again."""
    cfg = info.get("config")
    swarm = cfg.get("swarm") if isinstance(cfg, dict) else None
    pos = swarm.get("positions_m") if isinstance(swarm, dict) else None
    return len(pos) if isinstance(pos, list) else None


def nullable_ints(df: pd.DataFrame, schema: pa.Schema) -> pd.DataFrame:
    """Integer columns that may hold nulls (events.peer, events.hops) as pandas nullable integers
    (Int32), not float64; always, so a column's type does not depend on whether a null occurred."""
    for f in schema:
        if f.nullable and pa.types.is_integer(f.type) and f.name in df.columns:
            df[f.name] = df[f.name].astype(f"Int{f.type.bit_width}")
    return df


def checked_columns(table: str) -> list[str]:
    """The columns ``value_problem`` looks at in ``table``."""
    return [*_FINITE.get(table, ()), *_IDS.get(table, ())]


def _type_fits(want: pa.DataType, got: pa.DataType) -> bool:
    if pa.types.is_dictionary(want):
        got = got.value_type if pa.types.is_dictionary(got) else got
        return got in (want.value_type, pa.large_string())
    return got == want


def schema_problem(f: Path, table: str, schema: pa.Schema) -> str | None:
    """Why a file's schema is not cosim's for ``table`` (a column missing, or of another type)."""
    from cosim.recording.schema import SCHEMAS

    want = SCHEMAS.get(table)
    if want is None:
        return None
    names = set(schema.names)
    missing = [w.name for w in want if w.name not in names]
    if missing:
        return f"{f}: not cosim's {table} table: no column {', '.join(missing[:3])}" + (
            f" (and {len(missing) - 3} more)" if len(missing) > 3 else "")
    for w in want:
        got = schema.field(w.name).type
        if not _type_fits(w.type, got):
            return f"{f}: not cosim's {table} table: column {w.name} is {got}, not {w.type}"
    return None


#: columns whose values must be finite, and agent-id columns, per table
_FINITE = {"agents": ("t_s", "x_m", "y_m"), "events": ("t_s",), "metrics": ("t_s",),
           "packets": ("t_tx_s",), "estimates": ("t_s",)}
#: tables whose agent -1 is the swarm (events) or lockstep's one global list (estimates)
_SWARM_ROWS = ("events", "estimates")
_IDS = {"agents": ("agent",), "events": ("agent",), "packets": ("src", "dst"), "estimates": ("agent",)}


def value_problem(f: Path, table: str, df: pd.DataFrame, n: int | None) -> str | None:
    """Why a table's values are not ones a run writes (non-finite times or positions, agent ids
    outside the swarm, a sample without every agent), or None."""
    for c in _FINITE.get(table, ()):
        if c in df.columns:
            bad = ~np.isfinite(df[c].to_numpy(float))
            if bad.any():
                return f"{f}: {int(bad.sum())} rows whose {c} is not a finite number (first: row {int(np.argmax(bad))})"
    if n is not None:
        for c in _IDS.get(table, ()):
            if c in df.columns and len(df):
                v = df[c].to_numpy()
                low = -1 if table in _SWARM_ROWS else 0  # (-1: the swarm, or lockstep's one global list)
                bad = (v < low) | (v >= n)
                if bad.any():
                    return f"{f}: {c} {int(v[bad][0])} names no agent (the run has {n}: 0 to {n - 1})"
        if table == "agents" and len(df):
            per = df.groupby("t_s", sort=False).size().to_numpy()
            if (per != n).any():
                return f"{f}: a sample without every agent ({int(per[per != n][0])} rows at one time, {n} agents)"
    return None


def read_checked(f: Path, table: str, n: int | None, columns: list[str] | None = None) -> pd.DataFrame:
    """A run's table as a DataFrame, its data pages decoded and its values checked; DamagedRun
    naming the file otherwise (a read error is never taken for a write error)."""
    import pyarrow.parquet as pq

    try:
        t = pq.read_table(f, columns=columns)
        df = nullable_ints(t.to_pandas(), t.schema)
    except (OSError, pa.ArrowException, ValueError) as exc:
        raise DamagedRun(f"{f}: unreadable ({error_line(exc)})") from None
    why = value_problem(f, table, df, n)
    if why:
        raise DamagedRun(why)
    return df


def check_run(path: str | Path, info: dict | None = None, tables: Iterable[str] = TABLES,
              deep: bool = False) -> list[str]:
    """What is wrong with a run folder, one sentence per problem naming the file (empty: nothing).

    run.json (readable, a run record, a valid config), whether its writer is gone while it says
    running (stale), and each Parquet file: it opens, its schema is cosim's, it holds the rows
    run.json counts; with ``deep``, its data pages decode and its values are a run's.
    """
    import pyarrow.parquet as pq

    from cosim.recording.folders import run_state

    p = Path(path)
    try:
        info = read_run_json(p) if info is None else info
    except DamagedRun as exc:
        return [str(exc)]
    problems = []
    why = config_problem(p, info)
    if why:
        problems.append(why)
    state, sentence = run_state(p, info)
    if state == "stale":
        problems.append(f"{p}: {sentence}")
    if state == "running":
        return problems  # files still being written: their footers are not there yet
    rows = info.get("rows") if isinstance(info.get("rows"), dict) else {}
    if info.get("tables_dropped"):  # removed on purpose by its sweep: none is expected
        rows = {}
    n = n_agents(info) if not why else None
    for t in tables:
        f = p / f"{t}.parquet"
        if f.is_dir():
            problems.append(f"{f}: a folder, not a Parquet file")
            continue
        if not f.is_file():
            if rows.get(t):
                problems.append(f"{f}: missing, run.json counts {rows[t]} rows")
            continue
        try:
            pf = pq.ParquetFile(f)
            count, schema = pf.metadata.num_rows, pf.schema_arrow
        except Exception as exc:  # pyarrow raises several kinds for a damaged file
            problems.append(f"{f}: unreadable ({error_line(exc)})")
            continue
        if t in rows and rows[t] != count:
            problems.append(f"{f}: holds {count} rows, run.json counts {rows[t]}")
            continue
        bad = schema_problem(f, t, schema)
        if bad:
            problems.append(bad)
            continue
        if deep:
            try:
                read_checked(f, t, n)
            except DamagedRun as exc:
                problems.append(str(exc))
    return problems
