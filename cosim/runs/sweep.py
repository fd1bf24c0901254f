"""Sweeps: a grid of dotted keys x seeds, run on a Dask cluster (embedded local one by default).

A sweep file (TOML) names a base experiment, fixed overrides, a grid and a
number of seeds per grid point:

    name = "smoke"
    base = "../paper/fig6_cosim.toml"      # relative to the sweep file
    seed = 2024                            # the sweep seed
    seeds = 2                              # runs per grid point
    engine = "des"                         # optional
    [set]                                  # applied to every run
    "time.duration_s" = 30
    [grid]                                 # crossed; lists or ranges
    "beacon.period_s" = [0.2, 0.5]
    "medium.latency_s" = { start = 0.0, stop = 0.02, num = 3 }

Run seeds: replicate k of a grid point gets the first word of
``SeedSequence([sweep seed, k, crc32(point as JSON)])``: independent streams,
reproducible, and unchanged when other points are added to the grid.

Each run writes its own folder ``OUT/key=value/.../seed=N/``; its summary row
is also kept as ``row.json`` there, and ``OUT/summary.parquet`` (one row per
run) is rewritten atomically as runs finish, so a stopped sweep keeps what
it did. ``--resume`` skips runs whose row says complete and reruns the rest.

Execution: Dask's concurrent.futures executor (``Client.get_executor``) on an
embedded ``LocalCluster`` (worker processes, one thread each, loopback only)
or on an existing scheduler (``--scheduler`` / ``DASK_SCHEDULER_ADDRESS``).
A run that raises is recorded as ``failed`` with its error and the others go
on; a run whose worker dies is rescheduled by Dask, and recorded as
``failed`` after ``allowed-failures`` deaths.
"""

from __future__ import annotations

import json
import math
import os
import time
import zlib
from dataclasses import dataclass
from itertools import product
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from pydantic import Field, ValidationError, field_validator

from cosim.config import (ConfigError, _Section, apply_any_overrides, config_to_dict, copy_data, folder_name,
                          given_keys, parse_config, read_toml, set_dotted)
from cosim.config.messages import format_error
from cosim.analysis.load import error_line
from cosim.recording.folders import clear_run_folder, config_sha256
from cosim.recording.sweep_summary import SUMMARY_TYPES, SummaryWriter, grid_dtype  # noqa: F401 (SUMMARY_TYPES, grid_dtype re-exported)

__all__ = ["SweepFile", "RunTask", "load_sweep", "expand", "execute_run", "run_sweep", "SUMMARY_COLUMNS"]


#: the most runs one sweep may have (each is a task in the client's memory and a folder on disk)
MAX_RUNS = 1_000_000


class SweepProblem(ConfigError):
    """A sweep that cannot go on: its folder, its scheduler, or a changed sweep file on resume."""


class RangeSpec(_Section):
    start: float
    stop: float
    step: float | None = Field(None, gt=0)
    num: int | None = Field(None, ge=1)

    def count(self) -> int:
        """How many values, computed without making them."""
        if (self.step is None) == (self.num is None):
            raise ValueError("give exactly one of step or num")
        if self.num is not None:
            return self.num
        return max(int(math.floor((self.stop - self.start) / self.step + 1e-9)) + 1, 0)

    def values(self) -> list[float]:
        n = self.count()
        if n > MAX_RUNS:
            raise ValueError(f"{n:,} values; a sweep has at most {MAX_RUNS:,} runs")
        if self.num is not None:
            return [float(v) for v in np.linspace(self.start, self.stop, self.num)]
        return [float(self.start + k * self.step) for k in range(n)]


class SweepFile(_Section):
    name: str = Field(..., min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""

    _name_is_a_folder = field_validator("name")(lambda cls, v: folder_name(v))
    base: str = Field(..., description="experiment config, relative to the sweep file")
    seed: int = Field(0, ge=0, description="the sweep seed")
    seeds: int = Field(1, ge=1, description="runs per grid point")
    engine: str | None = Field(None, pattern="^(lockstep|des)$")
    set: dict[str, Any] = Field(default_factory=dict, description="overrides applied to every run")
    grid: dict[str, list[Any] | RangeSpec] = Field(default_factory=dict, description="dotted key -> values")
    keep: Literal["all", "summary"] = Field(
        "all", description="what each run folder keeps once its summary row is made: every file ('all'), or "
        "only run.json and row.json, its counters and outcome ('summary': for campaigns of many runs)")


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: what a worker needs, and where the row goes."""

    key: str  # relative run folder, unique
    params: tuple  # ((dotted key, value), ...)
    rep: int
    seed: int
    config: dict  # raw config dict (validated once on the driver)
    out: str  # absolute run folder
    config_sha256: str = ""  # hash of the resolved config (run.json's config_sha256 when it ran)
    keep: str = "all"  # the sweep's keep: "summary" drops the run's tables once its row is made


def _render(v: Any) -> str:
    if isinstance(v, float) and v.is_integer():
        return repr(v)
    if isinstance(v, (int, float, str, bool)):
        return str(v).replace("/", "_")
    return json.dumps(v, separators=(",", ":")).replace("/", "_")


def run_seed(sweep_seed: int, rep: int, params: dict) -> int:
    word = zlib.crc32(json.dumps(params, sort_keys=True).encode())
    return int(np.random.SeedSequence([sweep_seed, rep, word]).generate_state(1)[0])


def load_sweep(path: str | Path) -> tuple[SweepFile, dict, Path]:
    """Read and validate a sweep file; returns (sweep, base config dict, base path)."""
    p = Path(path)
    data = read_toml(p)
    if "base" not in data and "swarm" in data:
        raise ConfigError(f"{p}: is an experiment config, not a sweep file (a sweep file names its base = "
                          f"\"config.toml\" and a [grid]); run it with 'cosim run {p}'")
    try:
        sw = SweepFile.model_validate(data)
    except ValidationError as exc:
        raise ConfigError("\n".join(format_error(str(p), e) for e in exc.errors())) from None
    total = sw.seeds
    for k, spec in sw.grid.items():
        try:
            count = spec.count() if isinstance(spec, RangeSpec) else len(spec)
        except ValueError as exc:
            raise ConfigError(f"{p}: grid.{k}: {exc}") from None
        if not count:
            raise ConfigError(f"{p}: grid.{k}: no values")
        total *= count
        if total > MAX_RUNS:
            break
    if total > MAX_RUNS:
        sizes = " x ".join([f"{s.count() if isinstance(s, RangeSpec) else len(s):,}" for s in sw.grid.values()]
                           + [f"{sw.seeds:,} seeds"])
        raise ConfigError(f"{p}: grid: {sizes} is more than {MAX_RUNS:,} runs, the most one sweep may have")
    base = (p.parent / sw.base).resolve()
    if not base.is_file():
        raise ConfigError(f"{p}: base: no such file {base}")
    return sw, read_toml(base), base


def expand(sw: SweepFile, base: dict, base_path: Path, out: Path, overrides=None) -> list[RunTask]:
    """Every run of the sweep, as a list (``iter_tasks`` makes them one at a time)."""
    return list(iter_tasks(sw, base, base_path, out, overrides))


def iter_tasks(sw: SweepFile, base: dict, base_path: Path, out: Path, overrides=None):
    """Every run of the sweep, one at a time, each config validated here (errors name the sweep key).

    Order: the base config, the sweep's ``[set]``, ``overrides`` (``--set`` on the command line:
    a list of "dotted.key=value" or a dict), then the grid point, then engine and seed."""
    overridden = given_keys(overrides)
    if overrides:

        for k in overridden:
            if k in sw.grid:
                raise ConfigError(f"--set {k}: is a grid key of this sweep; change the grid instead")
    keys = list(sw.grid)
    values = [spec.values() if isinstance(spec, RangeSpec) else list(spec) for spec in sw.grid.values()]
    # a problem in a value the base file does not hold names what gave it (the later wins)
    given = {**{k: f"the sweep's [set] {k}" for k in sw.set}, **overridden}
    for combo in product(*values) if keys else [()]:
        params = dict(zip(keys, combo))
        for rep in range(sw.seeds):
            cfg = copy_data(base)
            # deep copies: a [set] value is one object, and a grid key may write into it
            for k, v in sw.set.items():
                set_dotted(cfg, k, copy_data(v), source=f"{base_path}: set")
            if overrides:
                cfg = apply_any_overrides(cfg, overrides)
            for k, v in params.items():
                set_dotted(cfg, k, copy_data(v), source=f"grid.{k}")
            if sw.engine:
                cfg["engine"] = sw.engine
            seed = run_seed(sw.seed, rep, params)
            cfg["seed"] = seed
            resolved = config_to_dict(parse_config(cfg, f"{base_path} with grid point {params}", given))
            rel = "/".join([f"{k}={_render(v)}" for k, v in params.items()] + [f"seed={seed}"])
            yield RunTask(rel, tuple(params.items()), rep, seed, cfg, str(out / rel), config_sha256(resolved), sw.keep)


SUMMARY_COLUMNS = [
    "run", "rep", "seed", "status", "error", "wall_time_s", "sim_time_s", "stop_rule_s", "reached",
    "detections", "min_J_n", "mean_J_n", "final_J_n", "final_r_n_m", "delivery_ratio", "packets_sent",
    "jam_latency_mean_s", "agents_lost", "detections_outside", "detections_by_lost",
    # with localisation.enabled (null without): the agents' estimates against the truth
    "loc_centre_error_m", "loc_iou", "loc_within_10m_s",
    # the shared channel's (medium.channel = "sinr"; null on the others)
    "packets_generated", "lost_sinr", "lost_half_duplex", "lost_below_sensitivity", "dropped_busy", "dropped_queue",
]


def run_outcomes(folder: Path, cfg) -> dict:
    """What a run's files say about lost agents and false detections.

    ``agents_lost``: agents with no true neighbour (a_ij >= P_T) at the last sample;
    ``detections_outside``: jam detections whose point lies in no jamming area that was on
    at the time of the detection.
    """
    out: dict[str, Any] = {}
    try:
        a = pd.read_parquet(folder / "agents.parquet", columns=["t_s", "agent", "n_neighbors"])
        last = a[a.t_s == a.t_s.max()]
        lost = last.agent[last.n_neighbors == 0]
        if len(a):
            out["agents_lost"] = len(lost)
        ev = pd.read_parquet(folder / "events.parquet", columns=["t_s", "agent", "kind", "jam_x_m", "jam_y_m"])
    except Exception:  # a half-written file of a failed run: no outcome
        return out
    det = ev[ev.kind == "jam_detected"]
    pts = det[["jam_x_m", "jam_y_m"]].to_numpy(float)
    inside = np.zeros(len(det), bool)
    for area in cfg.jamming.areas:
        t0, t1 = area.window()
        on = ((det.t_s >= t0) & (det.t_s < t1)).to_numpy()
        if area.moves:  # where the area was at each detection
            rel = pts - area.offsets(det.t_s.to_numpy(float)).reshape(-1, 2)
            inside |= on & area.shape().contains(rel)
        else:
            inside |= on & area.shape().contains(pts)
    out["detections_outside"] = int((~inside).sum())
    out["detections_by_lost"] = int(det.agent.isin(lost).sum())
    if cfg.localisation.enabled and (folder / "estimates.parquet").exists():
        out.update(localisation_outcomes(folder))
    return out


def localisation_outcomes(folder: Path) -> dict:
    """How well the agents' estimates (estimates.parquet) localise the truth: per agent and sample
    its best cluster (the smallest centre error, the largest IoU); ``loc_centre_error_m`` and
    ``loc_iou`` are the medians over agents at the last sample, ``loc_within_10m_s`` the first
    time the median centre error over the agents with an estimate is 10 m or less."""
    from cosim.analysis.load import load_run
    from cosim.analysis.localisation import localisation_error

    err = localisation_error(load_run(folder)).dropna(subset=["truth"])
    if not len(err):
        return {}
    best = err.groupby(["t_s", "agent"]).agg(e=("centre_error_m", "min"), iou=("iou", "max"))
    med = best.groupby(level="t_s").median()
    end = med.iloc[-1]
    within = med.index[med.e <= 10.0]
    return {"loc_centre_error_m": float(end.e), "loc_iou": None if np.isnan(end.iou) else float(end.iou),
            "loc_within_10m_s": float(within[0]) if len(within) else None}


def _row(task: RunTask, info: dict | None, error: str | None, wall: float, metrics: pd.DataFrame | None,
         events: pd.DataFrame | None) -> dict:
    row: dict[str, Any] = {k: v for k, v in task.params}
    row.update(run=task.key, rep=task.rep, seed=task.seed, error=error, wall_time_s=wall)
    info = info or {}
    row["status"] = info.get("status", "failed")
    row["sim_time_s"] = info.get("sim_time_s")
    row["stop_rule_s"] = info.get("stop_rule_first_met_s")
    row["reached"] = row["stop_rule_s"] is not None
    counts = info.get("event_counts", {})
    row["detections"] = int(counts.get("jam_detected", 0))
    if metrics is not None and len(metrics):
        row["min_J_n"] = float(np.nanmin(metrics.J_n)) if metrics.J_n.notna().any() else None
        row["mean_J_n"] = float(np.nanmean(metrics.J_n)) if metrics.J_n.notna().any() else None
        row["final_J_n"] = float(metrics.J_n.iloc[-1])
        row["final_r_n_m"] = float(metrics.r_n.iloc[-1])
    pc = info.get("packet_counts") or {}
    row["delivery_ratio"] = pc["delivered_in_range"] / pc["candidates_in_range"] if pc.get("candidates_in_range") else None
    row["packets_sent"] = int(pc.get("transmissions", 0))
    if "generated" in pc:
        row.update(packets_generated=pc["generated"], lost_sinr=pc["rx_sinr"], lost_half_duplex=pc["rx_half_duplex"],
                   lost_below_sensitivity=pc["rx_below_sensitivity"], dropped_busy=pc["dropped_busy"],
                   dropped_queue=pc["dropped_queue"])
    if events is not None and len(events):
        lat = events[events.kind == "jam_learned"].latency_s
        row["jam_latency_mean_s"] = float(lat.mean()) if len(lat) else None
    for c in SUMMARY_COLUMNS:
        row.setdefault(c, None)
    return row


def execute_run(task: RunTask) -> dict:
    """Run one task in this process; never raises for a failing run (its row says failed)."""
    from cosim.runs.runner import run_experiment

    out = Path(task.out)
    t0 = time.time()
    info, error = None, None
    try:
        cfg = parse_config(task.config, source=task.key)
        if out.exists():
            clear_run_folder(out)  # a rerun: cosim's files of the old attempt only
        info = run_experiment(cfg, out)
    except Exception as exc:  # recorded, the sweep goes on
        error = f"{type(exc).__name__}: {exc}"
        if (out / "run.json").exists():
            info = json.loads((out / "run.json").read_text())
        if info is not None:
            info["status"] = "failed"
    metrics = events = None
    try:
        if (out / "metrics.parquet").exists():
            metrics = pd.read_parquet(out / "metrics.parquet", columns=["t_s", "J_n", "r_n"])
        if (out / "events.parquet").exists():
            events = pd.read_parquet(out / "events.parquet", columns=["kind", "latency_s"])
    except Exception:  # a half-written file of a failed run: the row still goes in
        pass
    row = _row(task, info, error, time.time() - t0, metrics, events)
    if info is not None:
        try:
            row.update(run_outcomes(out, parse_config(task.config, source=task.key)))
        except Exception:  # the row still goes in
            pass
    out.mkdir(parents=True, exist_ok=True)
    (out / "row.json").write_text(json.dumps(row, default=str))
    if task.keep == "summary" and row["status"] == "complete":  # the sweep asked for counters only
        from cosim.recording.folders import drop_run_tables

        drop_run_tables(out)
    return row


def _finished_row(task: RunTask) -> tuple[dict | None, str]:
    """On resume: the run's row if the run is whole (row.json and run.json say complete, the config
    hash is the sweep's for this point, every Parquet file opens with the rows run.json counts),
    else (None, why it is run again; "" when it never finished)."""
    from cosim.analysis.load import DamagedRun, check_run, read_run_json

    out = Path(task.out)
    try:
        row = json.loads((out / "row.json").read_text())
    except (OSError, ValueError):
        return None, ""
    if not isinstance(row, dict) or row.get("status") != "complete":
        return None, ""
    try:
        info = read_run_json(out)
    except DamagedRun as exc:
        return None, str(exc)
    if info.get("status") != "complete":
        return None, f"{out / 'run.json'}: status {info.get('status')!r}"
    if info.get("config_sha256") != task.config_sha256:
        return None, f"{out / 'run.json'}: its config is not this point's"
    if task.keep == "summary":  # its tables were dropped on purpose: run.json and row.json are the run
        return row, ""
    problems = check_run(out, info)
    if problems:
        return None, problems[0]
    return row, ""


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
        from cosim.recording.folders import clear_sweep_folder

        if not meta_path.exists() and any(out.iterdir()):
            raise SweepProblem(f"--out {out}: holds files but no sweep (no sweep.json); --overwrite removes only "
                               "a sweep's own files, so choose another --out")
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


def run_sweep(
    path: str | Path,
    out: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    overwrite: bool = False,
    quiet: bool = False,
    allowed_failures: int = 2,
    connect_timeout_s: float = 10.0,
    overrides=None,
) -> pd.DataFrame:
    """Run a sweep; returns its summary DataFrame (also in OUT/summary.parquet)."""
    from concurrent.futures import as_completed

    import dask
    from distributed import Client, LocalCluster
    from distributed.scheduler import KilledWorker
    from tqdm import tqdm

    sw, base, base_path = load_sweep(path)
    out = Path(out) if out else Path("runs") / "sweeps" / sw.name
    scheduler = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")
    if not scheduler:  # before anything is written or removed
        from cosim.runs.main_guard import unguarded_call

        where = unguarded_call()
        if where is not None:
            raise SweepProblem(
                f"{where[0]}, line {where[1]}: a local sweep's workers are new processes that run this script's "
                "top level again, so they would each start the sweep; put the call under "
                'if __name__ == "__main__":')
    meta_path = out / "sweep.json"
    if out.exists() and not out.is_dir():
        raise SweepProblem(f"--out {out}: exists and is not a directory")
    if meta_path.exists() and not (resume or overwrite):
        raise SweepProblem(f"--out {out}: already holds a sweep; pass --resume to finish it or --overwrite to start over")
    n_tasks, spec = _spec(iter_tasks(sw, base, base_path, out.resolve(), overrides))
    if resume and meta_path.exists() and not overwrite:
        try:
            old_spec = json.loads(meta_path.read_text()).get("spec_sha256")
        except (OSError, ValueError, AttributeError):
            old_spec = None
        if old_spec != spec:
            raise SweepProblem(
                f"--resume: {path} is not the sweep {out} holds (its grid, [set], seeds, engine or base config "
                "changed since it started, so its runs would mix configurations); pass --overwrite to start "
                "over, or choose another --out")
    client = None
    if scheduler:  # before anything is written or removed: a mistyped address costs no folder
        try:
            client = Client(scheduler, timeout=f"{connect_timeout_s}s")
        except (OSError, ValueError, TypeError) as exc:  # unreachable, or not an address
            raise SweepProblem(f"--scheduler {scheduler}: cannot connect ({error_line(exc)})") from None
    params = list(sw.grid)
    grid = {k: (v.values() if isinstance(v, RangeSpec) else v) for k, v in sw.grid.items()}
    n_workers = workers or os.cpu_count() or 1
    meta = {"name": sw.name, "sweep_file": str(Path(path).resolve()), "base": str(base_path), "status": "running",
            "grid": grid, "seeds": sw.seeds, "seed": sw.seed, "runs": n_tasks, "spec_sha256": spec,
            "keep": sw.keep, "executor": scheduler or f"local:{n_workers}",
            "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    from cosim.recording.signals import held, raise_pending

    try:
        _prepare_folder(out, meta_path, overwrite)
        with held():  # sweep.json says running only inside the try below, which always updates it
            _write_json(meta_path, meta)
            summary = SummaryWriter(out, params, SUMMARY_COLUMNS, grid)
            summary.merge()
    except BaseException:
        if client is not None:  # closed by the run below otherwise
            client.close()
        raise
    skipped, rerun = 0, {}

    def todo():
        """The runs to do, one at a time; on resume, the whole ones' rows go straight to the summary."""
        nonlocal skipped
        for t in iter_tasks(sw, base, base_path, out.resolve(), overrides):
            if resume:
                row, why = _finished_row(t)
                if row is not None:
                    summary.add(row)
                    skipped += 1
                    continue
                if why and len(rerun) < 100:
                    rerun[t.key] = why
            yield t

    t0 = time.time()
    cluster = None
    status = "complete"
    error = None
    with dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures}):
        try:
            raise_pending()
            if client is None:
                from cosim.recording.signals import critical

                # a Ctrl-C waits until the cluster is up (a second or two): a cluster stopped half
                # built cannot be closed, and distributed's exit hook then prints a traceback
                with critical():
                    cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                           host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=50)
                    client = Client(cluster)
            with client:
                ex = client.get_executor(pure=False)
                # a bounded window of runs in flight: the client holds neither every task nor every row
                window = max(8, 4 * (sum(client.nthreads().values()) or n_workers))
                bar = tqdm(total=n_tasks, disable=True if quiet else None, unit="run", desc=sw.name)
                pending: dict = {}
                source = todo()
                try:
                    while True:
                        for t in source:
                            pending[ex.submit(execute_run, t)] = t
                            if len(pending) >= window:
                                break
                        bar.n = summary.rows  # the whole runs found on resume count as done
                        bar.refresh()
                        if not pending:
                            break
                        fut = next(as_completed(list(pending)))
                        t = pending.pop(fut)
                        try:
                            row = fut.result()
                        except KilledWorker as exc:
                            row = _row(t, None, f"worker died running this task ({exc})", 0.0, None, None)
                            Path(t.out).mkdir(parents=True, exist_ok=True)
                            (Path(t.out) / "row.json").write_text(json.dumps(row, default=str))
                        except Exception as exc:
                            row = _row(t, None, f"{type(exc).__name__}: {exc}", 0.0, None, None)
                        summary.add(row)
                finally:
                    bar.close()
        except KeyboardInterrupt:
            status = "interrupted"
            raise
        except SweepProblem:
            raise
        except Exception as exc:  # the sweep.json must not say complete
            status, error = "failed", f"{type(exc).__name__}: {error_line(exc)}"
            raise
        finally:
            if client is not None:  # closed already, unless a Ctrl-C came before its with-block
                client.close()
            if cluster is not None:
                cluster.close()
            summary_path = summary.merge()
            meta.update(status=status, wall_time_s=round(time.time() - t0, 3), finished=summary.rows,
                        failed=summary.failed, skipped_complete=skipped, rerun_not_whole=len(rerun),
                        rerun_reasons=rerun, summary=str(summary_path), error=error)
            _write_json(meta_path, meta)
    return pd.read_parquet(out / "summary.parquet")
