"""Load run folders into pandas: one run whole, or many runs filtered through pyarrow.dataset.

Knows the files of a run folder (docs/schema.md), not the engines. Every
loader works with whichever Parquet files are present.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import pandas as pd
import pyarrow as pa
import pyarrow.dataset as ds

__all__ = ["Run", "load_run", "find_runs", "config_value", "load_runs", "TABLES"]

TABLES = ("agents", "events", "metrics", "packets")


@dataclass
class Run:
    """A run folder's contents: run.json as ``info``, each Parquet file as a DataFrame."""

    path: Path
    info: dict
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)

    @property
    def config(self) -> dict:
        return self.info.get("config", {})

    def __getattr__(self, name: str) -> pd.DataFrame:
        tables = self.__dict__.get("tables", {})
        if name in tables:
            return tables[name]
        raise AttributeError(f"this run has no {name}.parquet" if name in TABLES else name)


def load_run(path: str | Path, tables: Iterable[str] = TABLES) -> Run:
    """Read run.json and each Parquet file present in a run folder (categorical columns as pandas categories)."""
    p = Path(path)
    info_path = p / "run.json"
    if not info_path.is_file():
        raise FileNotFoundError(f"{p}: not a run folder (no run.json)")
    info = json.loads(info_path.read_text())
    out = {t: pd.read_parquet(p / f"{t}.parquet") for t in tables if (p / f"{t}.parquet").is_file()}
    return Run(p, info, out)


def find_runs(root: str | Path | Iterable[str | Path]) -> list[Path]:
    """Every run folder (a folder with run.json) at or below ``root`` (or each of several roots)."""
    roots = [root] if isinstance(root, (str, Path)) else list(root)
    found: list[Path] = []
    for r in roots:
        r = Path(r)
        if (r / "run.json").is_file():
            found.append(r)
        else:
            found.extend(sorted(p.parent for p in r.rglob("run.json")))
    return found


def config_value(cfg: dict, dotted: str) -> Any:
    """The value at a dotted key of a config dict (KeyError if absent)."""
    node: Any = cfg
    for part in dotted.split("."):
        node = node[part]
    return node


def load_runs(
    root,
    table: str = "metrics",
    where: dict[str, Any] | None = None,
    params: Iterable[str] = (),
    columns: list[str] | None = None,
    filter: ds.Expression | None = None,
    t_min: float | None = None,
    t_max: float | None = None,
    agents: Iterable[int] | None = None,
) -> pd.DataFrame:
    """One table of many runs as one DataFrame, reading only what the filters keep.

    ``where`` selects runs by config values ({"seed": 3, "medium.latency_s": 0.01}:
    read from run.json, so other runs' files are never opened); ``params`` adds
    those config values as columns; ``t_min``/``t_max``/``agents``/``filter``
    become a pyarrow expression pushed down to the row groups. Columns added:
    ``run`` (the folder) and ``status``.
    """
    expr = filter
    time_col = "t_tx_s" if table == "packets" else "t_s"

    def _and(e, f):
        return f if e is None else e & f

    if t_min is not None:
        expr = _and(expr, ds.field(time_col) >= t_min)
    if t_max is not None:
        expr = _and(expr, ds.field(time_col) <= t_max)
    if agents is not None:
        col = "src" if table == "packets" else "agent"
        expr = _and(expr, ds.field(col).isin(list(agents)))
    params = list(params)
    parts = []
    for run_dir in find_runs(root):
        info = json.loads((run_dir / "run.json").read_text())
        cfg = info.get("config", {})
        if where and any(_get(cfg, k) != v for k, v in where.items()):
            continue
        f = run_dir / f"{table}.parquet"
        if not f.is_file():
            continue
        tbl = ds.dataset(f, format="parquet").to_table(columns=columns, filter=expr)
        n = tbl.num_rows
        tbl = tbl.append_column("run", pa.array([str(run_dir)] * n, pa.string()).dictionary_encode())
        tbl = tbl.append_column("status", pa.array([info.get("status")] * n, pa.string()).dictionary_encode())
        for k in params:
            v = _get(cfg, k)
            tbl = tbl.append_column(k, pa.array([v] * n))
        parts.append(tbl)
    if not parts:
        return pd.DataFrame()
    return pa.concat_tables(parts, promote_options="default").to_pandas()


def _get(cfg: dict, key: str):
    try:
        return config_value(cfg, key)
    except (KeyError, TypeError):
        return None
