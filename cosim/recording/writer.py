"""Writing files so that a reader never sees half of one: a Parquet table in row groups of a
fixed size (``TableWriter``), and a JSON file through a temporary file and a rename
(``write_json_atomic``).

Rows are appended as columns (numpy arrays or lists: samples, packets) or as tuples (events,
one or a list at a time) and written in row groups of exactly ``row_group_rows`` rows (the last
one shorter), so a long run holds little in memory and a file's layout depends on its rows only,
not on how many rows each append brought (the radio's batching of beacons changes no byte).
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from cosim.recording.signals import CRITICAL, _leave, critical

__all__ = ["TableWriter", "NoRoom", "BrokenFile", "write_json_atomic"]


class NoRoom(OSError):
    """Rows the disk has no room for, found before any of them were written: the file stays
    whole (its footer can still be written) and the rows stay buffered."""


#: bytes a row group may need beyond its rows' Arrow size (page headers, column chunk metadata),
#: per column and per group
GROUP_OVERHEAD_PER_COLUMN = 256
GROUP_OVERHEAD = 4096
#: bytes every write leaves free: the footers of a run's files and its run.json (the run folder's
#: 1 MiB reserve, freed before they are closed, is on top of this)
KEEP_FREE = 256 * 1024


class TableWriter:
    """Buffered column writer for one Parquet file with a fixed schema.

    Rows come as columns (``append``: the sampled tables) or as tuples (``append_row``,
    ``append_rows``: the tables logged a row at a time, events). At a flush each kind of buffer
    becomes one Arrow table (tuples in one call, as a struct array), the rows left over from the
    last flush go first, and full row groups are written; what is left waits as Arrow data.
    """

    def __init__(self, path: Path, schema: pa.Schema, metadata: dict[str, str], row_group_rows: int = 65536):
        self.path = Path(path)
        self.schema = schema.with_metadata({**(schema.metadata or {}), **metadata})
        self.row_group_rows = row_group_rows
        # the buffered Arrow data's types: dictionary columns as plain strings, encoded per row group
        self._plain = pa.schema([pa.field(f.name, f.type.value_type if pa.types.is_dictionary(f.type) else f.type)
                                 for f in schema])
        self._struct = pa.struct(list(self._plain))
        self._cols: dict[str, list] = {f.name: [] for f in schema}
        self._rows: list[tuple] = []  # counted by its length (a list's append is one step: no guard)
        self._left: pa.Table | None = None  # rows flushed but not yet a full row group
        self._buffered = 0  # rows in _cols and _left
        self.rows = 0
        self._writer = pq.ParquetWriter(self.path, self.schema, compression="zstd")
        self._broken = False  # a write failed part way: the file cannot be completed

    def append(self, **columns: Any) -> None:
        """Append rows: every schema column as an equal-length array or list."""
        lengths = {len(v) for v in columns.values()}
        if set(columns) != set(self._cols) or len(lengths) != 1:
            missing = set(self._cols) - set(columns)
            extra = set(columns) - set(self._cols)
            raise ValueError(f"{self.path.name}: bad columns (missing {missing}, extra {extra}, lengths {lengths})")
        CRITICAL.depth += 1  # all columns and the count change together (see critical())
        try:
            for k, v in columns.items():
                self._cols[k].append(v)
            self._buffered += lengths.pop()
        finally:
            _leave()
        if self._buffered + len(self._rows) >= self.row_group_rows:
            self.flush(whole=True)

    def append_row(self, *values: Any) -> None:
        """Append one row as values in schema order (None for null); cheaper than ``append``
        for tables written a row at a time (events)."""
        rows = self._rows
        rows.append(values)
        if len(rows) + self._buffered >= self.row_group_rows:
            self.flush(whole=True)

    def append_rows(self, rows: list[tuple]) -> None:
        """Append rows, each a tuple as ``append_row`` takes (a list: extended in one step)."""
        self._rows.extend(rows)
        if len(self._rows) + self._buffered >= self.row_group_rows:
            self.flush(whole=True)

    def flush(self, whole: bool = False) -> None:
        """Write the buffered rows as row groups of ``row_group_rows`` rows (with ``whole``, only
        full ones: the rest stays buffered for the next).

        Appends and flushes hold back an interrupting signal (``critical``), so a row
        group is never written without being forgotten, nor an append left half done;
        as a second guard only batches every column received are written, and the row
        count is taken from what is written, so run.json always matches the file.
        """
        with critical():  # a signal must not land between writing a row group and forgetting it
            self._flush(whole)

    def _flush(self, whole: bool = False) -> None:
        pieces = [] if self._left is None else [self._left]
        complete = min(len(self._cols[f.name]) for f in self.schema)
        if complete:
            pieces.append(self._from_columns(
                {f.name: np.concatenate([np.asarray(p) for p in self._cols[f.name][:complete]]) for f in self.schema}))
        self._cols = {f.name: [] for f in self.schema}
        if self._rows:
            rows, self._rows = self._rows, []
            pieces.append(self._from_rows(rows))
        if not pieces:
            self._left, self._buffered = None, 0
            return
        table = pieces[0] if len(pieces) == 1 else pa.concat_tables(pieces)
        n = table.num_rows
        size = self.row_group_rows
        upto = n - n % size if whole else n
        for a in range(0, upto, size):  # each row group's arrays from its own rows only
            group = table.slice(a, size)
            fit = self._rows_with_room(group)
            if fit < group.num_rows:  # near a full disk: what fits, the rest stays buffered
                if fit:
                    self._write_group(group.slice(0, fit))
                self._left, self._buffered = table.take(np.arange(a + fit, n)), n - a - fit
                raise NoRoom(errno.ENOSPC, f"{os.strerror(errno.ENOSPC)} (a row group of {group.num_rows} rows "
                             f"did not fit; {fit} written)", str(self.path))
            self._write_group(group)
        # the rest copied out (a slice would keep every flushed row's buffers)
        self._left = table.take(np.arange(upto, n)) if upto < n else None
        self._buffered = n - upto

    def _from_columns(self, cols: dict) -> pa.Table:
        arrays = []
        for f in self.schema:
            vals = cols[f.name]
            if pa.types.is_dictionary(f.type):
                arrays.append(pa.array(vals.astype(str)))
            elif vals.dtype == object:
                # nullable columns given with None for null
                mask = np.array([x is None for x in vals], dtype=bool)
                filled = np.array([0 if x is None else x for x in vals])
                arrays.append(pa.array(filled, type=f.type, mask=mask))
            elif f.nullable and vals.dtype.kind == "f":
                arrays.append(pa.array(vals, type=f.type, from_pandas=True))  # NaN -> null
            else:
                arrays.append(pa.array(vals, type=f.type))
        return pa.Table.from_arrays(arrays, schema=self._plain)

    def _from_rows(self, rows: list[tuple]) -> pa.Table:
        """Tuples in schema order as a table (None is null, NaN stays NaN): in one call when
        every value has its column's type, else through the columns' numpy conversion."""
        try:
            return pa.Table.from_struct_array(pa.array(rows, type=self._struct))
        except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, OverflowError):
            cols = zip(*rows)
            return self._from_columns({f.name: np.array(c, dtype=object) if f.nullable else np.asarray(list(c))
                                       for f, c in zip(self.schema, cols)})

    def _rows_with_room(self, group: pa.Table) -> int:
        """How many of the group's rows the file system has room for, keeping ``KEEP_FREE`` bytes
        for the footers and run.json: all of them, or (near a full disk) a shorter group. A
        Parquet file whose write fails part way has no footer and cannot be read, so a group is
        sized before any of it is written, by its rows' Arrow size (an upper bound of what it
        takes encoded and compressed) plus the metadata."""
        try:
            st = os.statvfs(self.path.parent)
        except (OSError, AttributeError):  # no statvfs (Windows): the write itself finds out
            return group.num_rows
        room = st.f_bavail * st.f_frsize - KEEP_FREE - GROUP_OVERHEAD - GROUP_OVERHEAD_PER_COLUMN * group.num_columns
        if room >= group.nbytes:
            return group.num_rows
        per_row = group.nbytes / max(group.num_rows, 1)
        return max(0, min(group.num_rows, int(room // per_row))) if room > 0 else 0

    def _write_group(self, group: pa.Table) -> None:
        arrays = []
        for f, col in zip(self.schema, group.columns):
            a = col.combine_chunks()
            arrays.append(a.dictionary_encode().cast(f.type) if pa.types.is_dictionary(f.type) else a)
        table = pa.Table.from_arrays(arrays, schema=self.schema)
        try:
            self._writer.write_table(table)
        except BaseException:
            self._broken = True
            raise
        self.rows += table.num_rows

    def close(self) -> None:
        """Flush and write the footer; the file is then complete and readable.

        If the disk has no room for the last rows (``NoRoom``), the footer is still written over
        the row groups written so far and NoRoom raised (``rows`` counts what the file holds).
        If a write failed part way, the file cannot be completed: ``BrokenFile`` is raised and
        the caller removes it."""
        if self._writer is None:
            return
        short = None
        try:
            if not self._broken:
                self.flush()
        except NoRoom as exc:
            short = exc
        finally:
            writer, self._writer = self._writer, None
            if self._broken:
                try:
                    writer.close()
                except Exception:  # noqa: S110 (the file is removed by the caller either way)
                    pass
            else:
                writer.close()
        if self._broken:
            raise BrokenFile(f"a write to {self.path.name} failed part way; it has no footer")
        if short is not None:
            raise short


class BrokenFile(OSError):
    """A Parquet file whose write failed part way (it has no footer and cannot be read)."""


def write_json_atomic(path: Path, data: dict) -> None:
    """Write ``path`` through a .tmp file and a rename: readers see the old or the new file,
    never half of one; a failed write (disk full) leaves the old file and no .tmp behind."""
    tmp = path.with_suffix(".json.tmp")
    try:
        with open(tmp, "w") as f:
            f.write(json.dumps(data, indent=2, sort_keys=False) + "\n")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
