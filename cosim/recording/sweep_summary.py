"""A sweep's summary, streamed: rows go to disk as runs finish, the client keeps none of them.

Rows are buffered (at most ``flush_rows``, or ``flush_s`` seconds) and written as one Parquet part
each into ``OUT/_summary_parts/``, atomically. Every ``merge_s`` seconds and when the sweep ends or
stops, the parts written since the last merge become one chunk (``chunk-*.parquet``, the parts
removed), and ``OUT/summary.parquet`` is made from the chunks, one chunk at a time
(``pyarrow.parquet.ParquetWriter``: the client holds one merge interval's rows, never the sweep)
and replaced atomically, so an interrupted sweep keeps a readable summary of what it did; a merge
opens one file per earlier merge, not one per part. Rows are in the order the runs
finished (sort by ``run`` for the grid's order). Every part has the same column types
(``SUMMARY_TYPES`` and the grid keys' types from their values), so the parts concatenate.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

__all__ = ["SummaryWriter", "SUMMARY_TYPES", "grid_dtype", "summary_frame"]

#: summary.parquet's column types, the same whether or not any run finished (pandas nullable
#: integers and booleans, so a missing value does not turn a column into floats or objects)
SUMMARY_TYPES = {
    "run": "string", "rep": "Int64", "seed": "Int64", "status": "string", "error": "string", "warnings": "string",
    "wall_time_s": "float64", "sim_time_s": "float64", "stop_rule_s": "float64", "reached": "boolean",
    "detections": "Int64", "min_J_n": "float64", "mean_J_n": "float64", "final_J_n": "float64",
    "final_r_n_m": "float64", "delivery_ratio": "float64", "packets_sent": "Int64",
    "jam_latency_mean_s": "float64", "agents_lost": "Int64", "detections_outside": "Int64",
    "detections_by_lost": "Int64", "loc_centre_error_m": "float64", "loc_iou": "float64", "loc_within_10m_s": "float64",
    "packets_generated": "Int64", "lost_sinr": "Int64", "lost_half_duplex": "Int64", "lost_receiver_busy": "Int64",
    "lost_below_sensitivity": "Int64",
    "dropped_busy": "Int64", "dropped_queue": "Int64",
    "collisions": "Int64", "near_misses": "Int64", "min_separation_m": "float64", "speed_p50_mps": "float64",
    "speed_p99_mps": "float64", "speed_max_mps": "float64", "accel_p50_mps2": "float64", "accel_p99_mps2": "float64",
    "accel_max_mps2": "float64",
}


def grid_dtype(values: list) -> str:
    """The pandas type of a grid key's column (and hive partition) from its values."""
    if values and all(isinstance(v, bool) for v in values):
        return "boolean"
    if values and all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "Int64"
    if values and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return "float64"
    return "string"  # strings, and lists or tables as JSON


def summary_frame(rows: list[dict], params: list[str], columns: list[str], grid: dict | None = None) -> pd.DataFrame:
    """Rows as a frame with the summary's column types."""
    df = pd.DataFrame(rows, columns=params + columns) if rows else pd.DataFrame(columns=params + columns)
    for c in params:
        if df[c].map(lambda v: isinstance(v, (list, dict))).any():
            df[c] = df[c].map(lambda v: json.dumps(v))
        df[c] = df[c].astype(grid_dtype(list((grid or {}).get(c, df[c].tolist()))))
    for c, t in SUMMARY_TYPES.items():
        df[c] = df[c].astype(t)
    return df


class SummaryWriter:
    """Streams a sweep's rows into parts and merges them into summary.parquet (see the module)."""

    def __init__(self, out: Path, params: list[str], columns: list[str], grid: dict, flush_rows: int = 256,
                 flush_s: float = 5.0, merge_s: float = 30.0):
        self.out = Path(out)
        self.parts = self.out / "_summary_parts"
        self.params, self.columns, self.grid = params, columns, grid
        self.flush_rows, self.flush_s, self.merge_s = flush_rows, flush_s, merge_s
        if self.parts.exists():  # a previous invocation's: its rows come back from the runs' row.json
            shutil.rmtree(self.parts)
        self.parts.mkdir(parents=True)
        self.buffer: list[dict] = []
        self.n_parts = 0  # parts written
        self.n_merged = 0  # parts already in chunks
        self.n_chunks = 0
        self.rows = 0
        self.failed = 0
        self._flushed = self._merged = time.time()

    def add(self, row: dict) -> None:
        self.buffer.append(row)
        self.rows += 1
        self.failed += row.get("status") != "complete"
        now = time.time()
        if len(self.buffer) >= self.flush_rows or now - self._flushed >= self.flush_s:
            self.flush()
        if now - self._merged >= self.merge_s:
            self.merge()

    def flush(self) -> None:
        """Write the buffered rows as one part."""
        self._flushed = time.time()
        if not self.buffer:
            return
        df = summary_frame(self.buffer, self.params, self.columns, self.grid)
        path = self.parts / f"part-{self.n_parts:06d}.parquet"
        tmp = path.with_name(path.name + ".tmp")
        df.to_parquet(tmp, index=False)
        os.replace(tmp, path)
        self.n_parts += 1
        self.buffer = []

    def merge(self) -> Path:
        """The new parts into one chunk, summary.parquet from every chunk, one in memory at a time; atomic."""
        self.flush()
        self._merged = time.time()
        empty = pa.Table.from_pandas(summary_frame([], self.params, self.columns, self.grid), preserve_index=False)
        if self.n_merged < self.n_parts:
            new = [self.parts / f"part-{k:06d}.parquet" for k in range(self.n_merged, self.n_parts)]
            chunk = pa.concat_tables([pq.read_table(f).cast(empty.schema) for f in new])
            path = self.parts / f"chunk-{self.n_chunks:06d}.parquet"
            tmp = path.with_name(path.name + ".tmp")
            pq.write_table(chunk, tmp)
            os.replace(tmp, path)
            for f in new:
                f.unlink()
            self.n_chunks += 1
            self.n_merged = self.n_parts
        target = self.out / "summary.parquet"
        tmp = self.out / "summary.parquet.tmp"
        try:
            with pq.ParquetWriter(tmp, empty.schema) as w:
                for k in range(self.n_chunks):
                    w.write_table(pq.read_table(self.parts / f"chunk-{k:06d}.parquet"))
                if not self.n_chunks:
                    w.write_table(empty)
            os.replace(tmp, target)
        except BaseException:  # the old summary stays; no half file behind
            tmp.unlink(missing_ok=True)
            raise
        return target
