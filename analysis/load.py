"""Load a run folder into pandas DataFrames plus its config as a dict."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

__all__ = ["Run", "load_run"]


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
        raise AttributeError(name)


def load_run(path: str | Path) -> Run:
    """Read run.json and every Parquet file present in a run folder."""
    p = Path(path)
    info_path = p / "run.json"
    if not info_path.is_file():
        raise FileNotFoundError(f"{p}: not a run folder (no run.json)")
    info = json.loads(info_path.read_text())
    tables = {f.stem: pd.read_parquet(f) for f in sorted(p.glob("*.parquet"))}
    return Run(p, info, tables)
