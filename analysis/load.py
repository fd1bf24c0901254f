"""Load run folders into pandas: one run whole, or many runs filtered through pyarrow.dataset.

Knows the files of a run folder (docs/schema.md), not the engines. Every
loader works with whichever Parquet files are present.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.dataset as ds

from .checks import (
    DamagedRun,
    NotARunFolder,
    TablesDropped,
    check_run,
    checked_columns,
    error_line,
    n_agents,
    nullable_ints,
    read_checked,
    read_run_json,
    value_problem,
)

__all__ = [
    "Run",
    "load_run",
    "find_runs",
    "config_value",
    "load_runs",
    "TABLES",
    "DamagedRun",
    "TablesDropped",
    "NotARunFolder",
    "read_run_json",
    "check_run",
    "error_line",
]

TABLES = ("agents", "events", "metrics", "packets", "estimates", "protocol")


def read_table(path: str | Path, columns: list[str] | None = None) -> pd.DataFrame:
    """One Parquet file of a run folder as a DataFrame (categories for dictionary columns,
    nullable integers where the schema allows nulls)."""
    import pyarrow.parquet as pq

    t = pq.read_table(path, columns=columns)
    return nullable_ints(t.to_pandas(), t.schema)


@dataclass
class Run:
    """A run folder's contents: run.json as ``info``; ``run.agents``, ``.events``, ``.metrics``,
    ``.packets`` are its Parquet files as DataFrames, read on first use (``tables`` holds those
    read so far); ``plot()`` writes its figures."""

    path: Path
    info: dict
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)

    @property
    def config(self) -> dict:
        return self.info.get("config", {})

    @property
    def status(self) -> str:
        return self.info.get("status")

    def __getattr__(self, name: str) -> pd.DataFrame:
        tables = self.__dict__.get("tables", {})
        if name in tables:
            return tables[name]
        if name in TABLES:
            f = Path(self.__dict__["path"]) / f"{name}.parquet"
            if f.is_file():  # its data pages and values checked as it is read (cosim.analysis.checks)
                if "_n" not in self.__dict__:
                    self.__dict__["_n"] = n_agents(self.__dict__["info"])
                tables[name] = read_checked(f, name, self.__dict__["_n"])
                return tables[name]
            raise AttributeError(f"this run has no {name}.parquet")
        raise AttributeError(name)

    def plot(self, at: list[float] | None = None, animate: bool = False) -> dict[str, Path]:
        """Write the run's figures into RUN/figures/; returns name -> path (a dict that a notebook
        shows as the images themselves). One figure into your own axes: cosim.analysis.figures'
        ``plot_*(run, ax=...)`` or ``fig=...``, which return the Figure without ``out``."""
        return FigureFiles(_upper("figures").plot_run(self.path, at=at, animate_gif=animate))

    def graph(self, t: float, kind: str = "true", agent: int | None = None):
        """Who hears whom at t as a networkx graph: the true links, or (``kind="perceived"``) what
        the neighbour tables held (cosim.analysis.graphs)."""
        return _upper("graphs").graph(self, t, kind, agent)

    def graphs(self, every_s: float, kind: str = "true") -> list:
        """``graph`` every ``every_s`` seconds of the run."""
        return _upper("graphs").graphs(self, every_s, kind)

    def view(self, out: str | Path | None = None) -> Path:
        """Write the run's viewer, one self-contained HTML file (default RUN/figures/view.html)."""
        return _upper("view").render(self.path, out)[0]

    def _repr_html_(self) -> str:
        """A run in a notebook: what it is, what it did, its files."""
        from html import escape

        i, cfg = self.info, self.config
        stop = i.get("stop_rule_first_met_s")
        ev = i.get("event_counts") or {}
        ph = i.get("physics") or {}
        rows = [("folder", str(self.path)), ("config", f"{cfg.get('name', '?')} ({cfg.get('description', '')})"),
                ("engine, seed", f"{i.get('engine')}, {i.get('seed')}"), ("status", str(self.status)),
                ("simulated", f"{i.get('sim_time_s')} of {(cfg.get('time') or {}).get('duration_s')} s "
                              f"in {i.get('wall_time_s', float('nan')):.1f} s wall"),
                ("outcome", (f"stop rule met at {stop:g} s" if stop is not None else "stop rule never met")
                 + f"; {ev.get('jam_detected', 0)} detections; {ph.get('collisions', 0) or 0} collisions"),
                ("files", ", ".join(f"{k}.parquet ({v:,} rows)" for k, v in (i.get("rows") or {}).items()))]
        if i.get("oracles"):
            rows.append(("oracles", ", ".join(map(str, i["oracles"]))))
        if i.get("warnings"):
            rows.append(("warnings", "; ".join(map(str, i["warnings"]))))
        if i.get("error"):
            rows.append(("error", str(i["error"])))
        body = "".join(f"<tr><th style='text-align:left'>{escape(k)}</th><td style='text-align:left'>{escape(v)}"
                       "</td></tr>" for k, v in rows)
        return f"<table><caption style='text-align:left'><b>cosim run</b></caption>{body}</table>"

    def __repr__(self) -> str:
        return (
            f"Run({str(self.path)!r}, {self.info.get('engine')}, seed {self.info.get('seed')}, "
            f"{self.status}, {self.info.get('sim_time_s')} s)"
        )


class FigureFiles(dict):
    """name -> figure file, shown in a notebook as the images (PNG and GIF inline, others linked)."""

    def _repr_html_(self) -> str:
        import base64
        from html import escape

        parts = []
        for name, p in self.items():
            p = Path(p)
            kind = {".png": "png", ".gif": "gif"}.get(p.suffix.lower())
            if kind and p.is_file():
                data = base64.b64encode(p.read_bytes()).decode()
                parts.append(f"<figure style='display:inline-block;margin:4px'><img style='max-width:480px' "
                             f"src='data:image/{kind};base64,{data}'/><figcaption>{escape(name)}: "
                             f"{escape(str(p))}</figcaption></figure>")
            else:
                parts.append(f"<div>{escape(name)}: <a href='{escape(str(p))}'>{escape(str(p))}</a></div>")
        return "".join(parts)


def _upper(module: str):
    """A module of the analysis that reads runs through this one (figures, view): ``Run.plot`` and
    ``Run.view`` are conveniences of the run object, so they reach up to the modules that draw a
    run. Imported by name when called, the one place this module looks upward: a plain import
    would make the figures and this loader import each other (and cost matplotlib's start-up,
    about 0.4 s, to every reader of a run)."""
    import importlib

    return importlib.import_module(f"cosim.analysis.{module}")


def load_run(path: str | Path, tables: Iterable[str] = TABLES, check: bool = True) -> Run:
    """Read run.json and each Parquet file present in a run folder (categorical columns as pandas
    categories). With ``check`` (the default) a damaged folder (see ``check_run``: run.json, and
    every table's footer and schema) raises DamagedRun naming the file and what is wrong; each
    table read, now or later through ``run.<table>``, also has its pages and values checked."""
    p = Path(path)
    info = read_run_json(p)
    tables = tuple(tables)
    if info.get("tables_dropped") and tables:
        raise TablesDropped(f"{p}: no tables to load: {info['tables_dropped']}")
    if check:  # every table's footer and schema (cheap), whether it is read now or later
        problems = check_run(p, info)
        if problems:
            more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
            raise DamagedRun(problems[0] + more)
    n = n_agents(info)
    out = {t: read_checked(p / f"{t}.parquet", t, n) for t in tables if (p / f"{t}.parquet").is_file()}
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
    """The value at a dotted key of a config dict, a number indexing a list
    ("jamming.areas.0.radius_m"); KeyError if absent."""
    node: Any = cfg
    for part in dotted.split("."):
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise KeyError(dotted)
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            raise KeyError(dotted)
    return node


def _dotted_keys(node: Any, prefix: str = "") -> list[str]:
    if isinstance(node, dict):
        return [k for key, v in node.items() for k in _dotted_keys(v, f"{prefix}{key}.")] or [prefix[:-1]]
    if isinstance(node, list) and node and isinstance(node[0], dict):
        return [k for i, v in enumerate(node) for k in _dotted_keys(v, f"{prefix}{i}.")]
    return [prefix[:-1]]


def _check_keys(keys: Iterable[str], configs: list[dict], what: str) -> None:
    """KeyError with a suggestion for a key that no run's config has (a misspelling would
    otherwise select nothing, or give a column of None)."""
    import difflib

    for k in keys:
        if any(_has(c, k) for c in configs):
            continue
        known = sorted({d for c in configs[:20] for d in _dotted_keys(c)})
        near = difflib.get_close_matches(k, known, n=1, cutoff=0.6)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        raise KeyError(
            f"{what} key '{k}': no run's config has it{hint} (list entries are numbered: 'jamming.areas.0.radius_m')"
        )


def _has(cfg: dict, key: str) -> bool:
    try:
        config_value(cfg, key)
        return True
    except KeyError:
        return False


def load_runs(root, table: str = "metrics", where: dict[str, Any] | None = None, params: Iterable[str] = (),
              columns: list[str] | None = None, filter: ds.Expression | None = None, t_min: float | None = None,
              t_max: float | None = None, agents: Iterable[int] | None = None) -> pd.DataFrame:
    """One table of many runs as one DataFrame, reading only what the filters keep.

    ``where`` selects runs by config values ({"seed": 3, "medium.latency_s": 0.01}:
    read from run.json, so other runs' files are never opened); ``params`` adds
    those config values as columns; ``t_min``/``t_max``/``agents``/``filter``
    become a pyarrow expression pushed down to the row groups. Columns added:
    ``run`` (the folder) and ``status``.

    A run that cannot be read (``check_run``: killed, truncated, damaged run.json) is skipped,
    not fatal: a warning names how many and the first, and ``df.attrs["skipped"]`` maps each
    skipped folder to what is wrong with it.
    """
    import warnings

    expr = _row_filter(table, filter, t_min, t_max, agents)
    params = list(params)
    parts = []
    skipped: dict[str, str] = {}
    infos = []
    for run_dir in find_runs(root):
        try:
            infos.append((run_dir, read_run_json(run_dir)))
        except DamagedRun as exc:
            skipped[str(run_dir)] = str(exc)
    configs = [i.get("config", {}) for _, i in infos]
    if configs:
        _check_keys(where or {}, configs, "where")
        _check_keys(params, configs, "params")
    for run_dir, info in infos:
        cfg = info.get("config", {})
        if where and any(_get(cfg, k) != v for k, v in where.items()):
            continue
        tbl, why = _run_table(run_dir, info, table, columns, expr)
        if why:
            skipped[str(run_dir)] = why
        if tbl is None:
            continue
        n = tbl.num_rows
        tbl = tbl.append_column("run", pa.array([str(run_dir)] * n, pa.string()).dictionary_encode())
        tbl = tbl.append_column("status", pa.array([info.get("status")] * n, pa.string()).dictionary_encode())
        for k in params:
            tbl = tbl.append_column(k, pa.array([_get(cfg, k)] * n))
        parts.append(tbl)
    if skipped:
        first = next(iter(skipped.values()))
        warnings.warn(f"load_runs: skipped {len(skipped)} unreadable run(s); first: {first}", stacklevel=2)
    df = pd.DataFrame()
    if parts:
        t = pa.concat_tables(parts, promote_options="default")
        df = nullable_ints(t.to_pandas(), t.schema)
    df.attrs["skipped"] = skipped
    return df


def _row_filter(table: str, expr, t_min, t_max, agents):
    """The pyarrow expression of ``load_runs``'s row filters (None: every row)."""
    time_col = "t_tx_s" if table == "packets" else "t_s"
    terms = [] if expr is None else [expr]
    if t_min is not None:
        terms.append(ds.field(time_col) >= t_min)
    if t_max is not None:
        terms.append(ds.field(time_col) <= t_max)
    if agents is not None:
        terms.append(ds.field("src" if table == "packets" else "agent").isin(list(agents)))
    out = None
    for e in terms:
        out = e if out is None else out & e
    return out


def _run_table(run_dir: Path, info: dict, table: str, columns, expr):
    """(one run's table read through the filter or None, why it was skipped or "")."""
    if info.get("tables_dropped"):  # its sweep kept counters only
        return None, f"{run_dir}: {info['tables_dropped']}"
    f = run_dir / f"{table}.parquet"
    problems = check_run(run_dir, info, (table,))  # also a file run.json counts that is gone, or a folder
    if problems:
        return None, problems[0]
    if not f.is_file():
        return None, ""
    try:
        tbl = ds.dataset(f, format="parquet").to_table(columns=columns, filter=expr)
    except (OSError, pa.ArrowException, ValueError) as exc:  # corrupt data pages
        return None, f"{f}: unreadable ({error_line(exc)})"
    looked_at = [c for c in checked_columns(table) if c in tbl.column_names]  # (not the whole table twice)
    why = value_problem(f, table, tbl.select(looked_at).to_pandas(), n_agents(info)) if looked_at else None
    return (None, why) if why else (tbl, "")


def _get(cfg: dict, key: str):
    try:
        return config_value(cfg, key)
    except KeyError:
        return None
