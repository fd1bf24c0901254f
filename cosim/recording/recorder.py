"""The recorder: buffered columns streamed to Parquet row groups, and run.json.

Rows are appended as columns (numpy arrays or lists: samples, packets) or as
tuples (events, one or a list at a time) and written in row groups
of exactly ``row_group_rows`` rows (the last one shorter), so a long run holds
little in memory and a file's layout depends on its rows only, not on how many
rows each append brought (the radio's batching of beacons changes no byte).
Writers are opened when the run starts and closed in ``RunFolder.finish`` on
every way out (complete, failed, interrupted), so every file left reads in
pandas. Each file carries the resolved config and seed in its metadata.
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from cosim.models.channel import communication_range
from cosim.models.links import pair_links
from cosim.models.metrics import centroid, graph_measures_edges

from cosim import __version__
from cosim.recording.provenance import provenance
from cosim.recording.schema import SCHEMAS
from cosim.recording.signals import CRITICAL, _leave, critical, held, poll

__all__ = ["TableWriter", "RunFolder", "Recorder"]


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
            self._write_group(table.slice(a, size))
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

    def _write_group(self, group: pa.Table) -> None:
        arrays = []
        for f, col in zip(self.schema, group.columns):
            a = col.combine_chunks()
            arrays.append(a.dictionary_encode().cast(f.type) if pa.types.is_dictionary(f.type) else a)
        table = pa.Table.from_arrays(arrays, schema=self.schema)
        self._writer.write_table(table)
        self.rows += table.num_rows

    def close(self) -> None:
        """Flush and write the footer; the file is then complete and readable."""
        if self._writer is None:
            return
        try:
            self.flush()
        finally:
            self._writer.close()
            self._writer = None


def _write_json_atomic(path: Path, data: dict) -> None:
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


RESERVE = ".cosim-reserve"
#: bytes set aside while a run writes, freed before its files are closed: a full disk still
#: leaves room for the Parquet footers and the final run.json
RESERVE_BYTES = 1 << 20


def update_run_json(path: Path, **fields: Any) -> dict:
    """Add fields to a finished run's run.json (atomically)."""
    p = Path(path) / "run.json"
    info = json.loads(p.read_text())
    info.update(fields)
    _write_json_atomic(p, info)
    return info


class RunFolder:
    """A run folder: run.json plus one TableWriter per Parquet file."""

    def __init__(self, path: Path, config: dict, seed: int, engine: str, tables: tuple[str, ...], row_group_rows: int,
                 oracles: list[str] | None = None):
        with held():  # an interrupt now waits until the folder is whole, so finish() can close it
            self._open(path, config, seed, engine, tables, row_group_rows, oracles)

    def _open(self, path, config, seed, engine, tables, row_group_rows, oracles) -> None:
        from cosim.recording.folders import acquire, config_sha256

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
            _write_json_atomic(self.path / "run.json", self.info)
        except BaseException:
            (self.path / RESERVE).unlink(missing_ok=True)
            from cosim.recording.folders import release

            release(self.path)
            raise
        meta = {
            "cosim.config": json.dumps(config, sort_keys=True),
            "cosim.seed": str(seed),
            "cosim.engine": engine,
            "cosim.version": __version__,
            "cosim.recording.provenance": json.dumps(provenance(), sort_keys=True),
        }
        self.tables: dict[str, TableWriter] = {}
        try:
            for name in tables:
                self.tables[name] = TableWriter(self.path / f"{name}.parquet", SCHEMAS[name], meta, row_group_rows)
        except Exception as exc:  # cannot even open the files: the folder says so
            self._finish("failed", 0.0, error=f"{type(exc).__name__}: {exc}")
            raise

    def heartbeat(self, sim_time_s: float) -> None:
        """Rewrite run.json with the writer's heartbeat and the progress, at most every
        ``folders.HEARTBEAT_S`` of wall time (a dead run is told from a live one by it)."""
        from cosim.recording.folders import HEARTBEAT_S, now_iso

        now = time.time()
        if now - self._last_beat < HEARTBEAT_S:
            return
        self._last_beat = now
        self.writer.update(heartbeat_at=now_iso(), heartbeat_unix=now)
        self.info["sim_time_s"] = float(sim_time_s)
        with critical():
            _write_json_atomic(self.path / "run.json", self.info)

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
        from cosim.recording.folders import release

        try:
            _write_json_atomic(self.path / "run.json", self.info)
        finally:
            release(self.path)
        if interrupted is not None:
            raise interrupted
        return self.info


def _reason(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return f"{type(exc).__name__}: {exc}"


class Recorder:
    """What an engine sees of the run folder: samples, events, the stop rule.

    ``sample`` computes the true measures (cosim.models.links / cosim.models.metrics) from
    the positions and appends one agents row per agent and one metrics row.
    The first time the stop rule holds it logs ``stop_rule_met``; with
    ``stop_at_rule`` it then sets ``stop_requested``. The des engine's medium
    writes the packet log through ``packets`` and counts into ``packet_counts``.
    """

    #: the run's LocalisationConfig when estimates.parquet is written (the runner sets it), else None
    localisation = None
    #: the sinr channel's jammers: a callable giving their summary for run.json (des engine)
    jammer_summary = None

    def __init__(self, folder: RunFolder, scenario, stop_at_rule: bool, algebraic: bool = True):
        self.folder = folder
        self.algebraic = algebraic
        self.sc = scenario
        self.stop_at_rule = stop_at_rule
        self.stop_rule_first_met_s: float | None = None
        self.waypoints_reached_s: list[float] = []  # when the true centroid reached each waypoint before the last
        self.stop_requested = False
        self.counts: dict[str, int] = {}
        self.last_metrics: dict[str, float] = {}
        #: the packet log's writer (des with a packet log), else None
        self.packets = folder.tables.get("packets")
        #: the medium's packet counters (des), kept also when a run fails or is interrupted
        self.packet_counts: dict[str, int] | None = None
        #: the des radio's windows, groups and beacons sent alone (the channels without a MAC)
        self.radio_counts: dict[str, int] | None = None
        #: called with the simulated time of every sample (the CLI's progress bar), or None
        self.progress = None

    def event(self, t: float, agent: int, kind: str, x: float, y: float, jam=None, peer=None, hops=None, latency_s=None,
              waypoint=None):
        self.counts[kind] = self.counts.get(kind, 0) + 1
        jx, jy = (None, None) if jam is None else jam
        self.folder.tables["events"].append_row(t, agent, kind, x, y, jx, jy, peer, hops, latency_s, waypoint)

    def events(self, kind: str, rows: list[tuple]) -> None:
        """Many events of one kind at once (a beacon's learned points): each row the tuple
        ``event`` writes, (t, agent, kind, x, y, jam x, jam y, peer, hops, latency_s, waypoint)."""
        if rows:
            self.counts[kind] = self.counts.get(kind, 0) + len(rows)
            self.folder.tables["events"].append_rows(rows)

    def estimates(self, t: float, agent: int, points: np.ndarray, detected_s: np.ndarray) -> None:
        """Write agent's estimate of the jamming areas at t from the points it knows (localisation)."""
        from cosim.models.localise import estimate

        w = self.folder.tables.get("estimates")
        if w is None or not len(points):
            return
        loc = self.localisation
        for e in estimate(points, detected_s, t, loc.cluster_distance_m, loc.half_life_s):
            w.append_row(t, agent, e["cluster"], e["x_m"], e["y_m"], e["radius_m"], e["hull_area_m2"],
                         e["n_points"], e["mean_age_s"])

    def check_stop_rule(self, t: float, q: np.ndarray) -> None:
        pts, sides = self.sc.mission()
        k = len(self.waypoints_reached_s)
        if k < len(pts) - 1 and self.sc.in_square(q.mean(axis=0), pts[k], sides[k]):
            # the swarm's true centroid reached waypoint k (the last one is the stop rule's)
            self.waypoints_reached_s.append(float(t))
            c = q.mean(axis=0)
            self.event(t, -1, "waypoint_reached", float(c[0]), float(c[1]), waypoint=k)
            return
        if self.stop_rule_first_met_s is None and k == len(pts) - 1 and self.sc.stop_rule(q):
            self.stop_rule_first_met_s = float(t)
            c = q.mean(axis=0)
            self.event(t, -1, "stop_rule_met", float(c[0]), float(c[1]))
            if self.stop_at_rule:
                self.stop_requested = True

    def _neighbour_pairs(self, q: np.ndarray, t: float):
        """Pairs i < j within the range R (row-major order), with phi, r and the neighbour flag.

        Only pairs with a(r) >= P_T can be neighbours, so a k-d tree finds them instead
        of testing all n^2; the per-pair arithmetic and the order of the pairs are those
        of the dense ``cosim.models.links.link_state`` (so the means come out bit for bit).
        """
        from scipy.spatial import cKDTree

        p = self.sc.channel
        rng = communication_range(p) * (1 + 1e-9)
        pairs = cKDTree(q).query_pairs(rng, output_type="ndarray") if len(q) > 1 else np.zeros((0, 2), int)
        if len(pairs):
            pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
        pi, pj = pairs[:, 0], pairs[:, 1]
        r, _, _, _, phi, nb = pair_links(q, pi, pj, p, self.sc.areas_at(t), self.sc.a_factor, self.sc.g_factor)
        return pi, pj, phi, r, nb

    def sample(self, t: float, q, v, isolated, fs, known_jams, perceived=None) -> None:
        """One sample at time t: positions q (n, 2), velocities v, flags, f1/f2/f3 (3, n).

        ``perceived`` (des) is a dict with per-agent ``n_table`` and the swarm's
        ``J_n_perceived``, ``r_n_perceived``, ``n_table_entries``,
        ``mean_entry_age_s``; without it (lockstep, oracle knowledge) the
        perceived measures are the true ones.
        """
        n = len(q)
        idx = np.arange(n)
        pi, pj, phi, r, nb = self._neighbour_pairs(q, t)
        n_nb = (np.bincount(pi[nb], minlength=n) + np.bincount(pj[nb], minlength=n)).astype(np.int32)
        jn = float(phi[nb].mean()) if nb.any() else float("nan")
        rn = float(r[nb].mean()) if nb.any() else float("nan")
        if perceived is None:
            perceived = dict(n_table=n_nb, J_n_perceived=jn, r_n_perceived=rn,
                             n_table_entries=int(n_nb.sum()), mean_entry_age_s=0.0)
        agents_cols = dict(
            t_s=np.full(n, t), agent=idx.astype(np.int32), x_m=q[:, 0].copy(), y_m=q[:, 1].copy(),
            vx_mps=v[:, 0].copy(), vy_mps=v[:, 1].copy(), n_neighbors=n_nb,
            isolated=np.asarray(isolated, bool).copy(), f1=fs[0].copy(), f2=fs[1].copy(), f3=fs[2].copy(),
            known_jams=np.asarray(known_jams, dtype=np.int32),
            n_table=np.asarray(perceived["n_table"], dtype=np.int32),
        )
        jl, rl = _literal(n, pi[nb], pj[nb], phi[nb], r[nb])
        n_links, n_comp, ac = graph_measures_edges(n, pi[nb], pj[nb], self.algebraic)
        c = centroid(q)
        row = dict(
            t_s=t, J_n=jn, r_n=rn, J_n_literal=jl, r_n_literal=rl, n_links=n_links, n_components=n_comp,
            algebraic_connectivity=ac, centroid_x_m=float(c[0]), centroid_y_m=float(c[1]),
            min_pair_distance_m=_closest_pair(q),
            J_n_perceived=float(perceived["J_n_perceived"]), r_n_perceived=float(perceived["r_n_perceived"]),
            n_table_entries=int(perceived["n_table_entries"]), mean_entry_age_s=float(perceived["mean_entry_age_s"]),
            known_jams_mean=float(np.mean(known_jams)),
        )
        # Both tables get their sample together, with a signal held back in between, so an
        # interrupted run never has an agents sample without its metrics row (or the reverse).
        with critical():
            self.folder.tables["agents"].append(**agents_cols)
            self.folder.tables["metrics"].append(**{k: [v_] for k, v_ in row.items()})
            self.last_metrics = row
        self.check_stop_rule(t, q)
        self.folder.heartbeat(t)
        if self.progress is not None:
            self.progress(t)
        poll()  # an interrupt a finalizer swallowed (cosim.recording.signals)


def _literal(n: int, i, j, phi, r) -> tuple[float, float]:
    """Eq. (22)/(23) with the printed 2 n |N_i| denominator, from the neighbour pairs.

    Up to 300 agents through the dense ``cosim.models.metrics.jn_rn_literal`` (bit for bit what it
    gives); beyond, the same sum taken pair by pair (equal up to rounding), to stay O(pairs).
    """
    from cosim.models.metrics import jn_rn_literal

    if n > 300:
        deg = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
        w = 1.0 / (2 * n * np.maximum(deg, 1))
        return float((phi * (w[i] + w[j])).sum()), float((r * (w[i] + w[j])).sum())
    nb = np.zeros((n, n), dtype=bool)
    P = np.zeros((n, n))
    R = np.zeros((n, n))
    nb[i, j] = nb[j, i] = True
    P[i, j] = P[j, i] = phi
    R[i, j] = R[j, i] = r
    return jn_rn_literal(P, R, nb)


def _closest_pair(q: np.ndarray) -> float:
    """Smallest inter-agent distance, np.hypot of the closest pair found by a k-d tree."""
    if len(q) < 2:
        return float("nan")
    from scipy.spatial import cKDTree

    _, k = cKDTree(q).query(q, k=2)
    other = k[:, 1]
    return float(np.hypot(q[:, 0] - q[other, 0], q[:, 1] - q[other, 1]).min())
