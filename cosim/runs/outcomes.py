"""What a finished run of a sweep says in its summary row: the run's counters from run.json, its
metrics and events, lost agents, false detections and localisation (``run_outcomes``), and the
task that runs one sweep run on a worker and never raises for a failing run (``execute_run``)."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from cosim.config import parse_config
from cosim.recording.folders import clear_run_folder
from cosim.runs.sweep_file import RunTask

__all__ = ["SUMMARY_COLUMNS", "run_outcomes", "execute_run", "finished_row", "failed_row"]


SUMMARY_COLUMNS = [
    "run", "rep", "seed", "status", "error", "warnings", "wall_time_s", "sim_time_s", "stop_rule_s", "reached",
    "detections", "min_J_n", "mean_J_n", "final_J_n", "final_r_n_m", "delivery_ratio", "packets_sent",
    "jam_latency_mean_s", "agents_lost", "detections_outside", "detections_by_lost",
    # with localisation.enabled (null without): the agents' estimates against the truth
    "loc_centre_error_m", "loc_iou", "loc_within_10m_s",
    # the shared channel's (medium.channel = "sinr"; null on the others)
    "packets_generated", "lost_sinr", "lost_half_duplex", "lost_receiver_busy", "lost_below_sensitivity",
    "dropped_busy", "dropped_queue",
    # the run's physical plausibility (run.json physics)
    "collisions", "near_misses", "min_separation_m", "speed_p50_mps", "speed_p99_mps", "speed_max_mps",
    "accel_p50_mps2", "accel_p99_mps2", "accel_max_mps2",
]
#: summary columns copied from run.json ``physics``
PHYSICS_COLUMNS = SUMMARY_COLUMNS[SUMMARY_COLUMNS.index("collisions"):]

#: what each summary column holds (docs/sweeps.md is generated from this, ``python -m cosim.runs.sweep_reference``)
SUMMARY_MEANINGS = {
    "run": "the run's folder name under the sweep (its grid point and replicate)",
    "rep": "the replicate number at its grid point (0 .. seeds - 1)",
    "seed": "the run's seed (from the sweep seed, the replicate and the grid point)",
    "status": "run.json status: complete, failed or interrupted",
    "error": "the error line of a failed run, else null",
    "warnings": "the run's config warnings (run.json warnings), joined by ' | '; null if none",
    "wall_time_s": "wall-clock seconds the run took (s)",
    "sim_time_s": "simulated time reached (s; run.json sim_time_s)",
    "stop_rule_s": "when the stop rule first held (s; run.json stop_rule_first_met_s), null if never",
    "reached": "the stop rule held at some time",
    "detections": "jam_detected events (run.json event_counts)",
    "min_J_n": "the smallest J_n of metrics.parquet",
    "mean_J_n": "the mean J_n of metrics.parquet",
    "final_J_n": "J_n at the last sample",
    "final_r_n_m": "r_n at the last sample (m)",
    "delivery_ratio": "delivered / candidate links within the range R (des; run.json packet_counts)",
    "packets_sent": "transmissions (des)",
    "jam_latency_mean_s": "mean latency of jam_learned events (s; des)",
    "agents_lost": "agents cut off at the last sample: no true neighbour (a_ij >= P_T); on the shared channel "
                   "with jammers, no agent within decodable reach under the jamming (docs/radio.md)",
    "detections_outside": "jam detections in no jamming area on at the time (shared channel with jammers: in no "
                          "jammer's denied region)",
    "detections_by_lost": "of the detections, those made by agents lost at the end",
    "loc_centre_error_m": "localisation: median over agents of the best cluster's centre error at the end (m)",
    "loc_iou": "localisation: median over agents of the best cluster's IoU with the truth at the end",
    "loc_within_10m_s": "localisation: first time the median centre error is 10 m or less (s)",
    "packets_generated": "shared channel: packets generated (run.json packet_counts generated)",
    "lost_sinr": "shared channel: receptions lost to the SINR (rx_sinr)",
    "lost_half_duplex": "shared channel: receptions lost because the receiver transmitted or was turning round",
    "lost_receiver_busy": "shared channel: receptions lost because the receiver was locked onto another frame",
    "lost_below_sensitivity": "shared channel: receptions below the sensitivity",
    "dropped_busy": "shared channel: packets never on air (radio busy, or CSMA/CA gave up)",
    "dropped_queue": "shared channel: packets never on air (transmit queue full)",
    "collisions": "bodies that touched (run.json physics)",
    "near_misses": "pairs closer than collision.near_miss_m without touching, once per encounter",
    "min_separation_m": "the smallest centre-to-centre distance (m)",
    "speed_p50_mps": "median ground speed over every flown sample (m/s)",
    "speed_p99_mps": "99th percentile of the ground speed (m/s)",
    "speed_max_mps": "the largest ground speed (m/s)",
    "accel_p50_mps2": "median acceleration (m/s^2)",
    "accel_p99_mps2": "99th percentile of the acceleration (m/s^2)",
    "accel_max_mps2": "the largest acceleration (m/s^2)",
}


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
        ev = pd.read_parquet(folder / "events.parquet")
    except Exception:  # a half-written file of a failed run: no outcome
        return out
    det = ev[ev.kind == "jam_detected"]
    pts = det[["jam_x_m", "jam_y_m"]].to_numpy(float)
    z = det["z_m"].to_numpy(float) if "z_m" in det.columns else np.zeros(len(det))  # the detector's altitude
    inside = np.zeros(len(det), bool)
    for area in cfg.jamming.areas:
        t0, t1 = area.window()
        on = ((det.t_s >= t0) & (det.t_s < t1)).to_numpy()
        if area.moves:  # where the area was at each detection
            rel = pts - area.offsets(det.t_s.to_numpy(float)).reshape(-1, 2)
        else:
            rel = pts
        hit = on & area.shape().contains(rel)
        if area.z_range_m is not None:  # a prism: at the detector's altitude
            hit &= (z >= area.z_range_m[0]) & (z <= area.z_range_m[1])
        inside |= hit
    if cfg.medium.channel == "sinr" and cfg.engine == "des" and cfg.jammers:  # the radio's own view
        inside |= in_denied_region(cfg, pts, det.t_s.to_numpy(float), z)
        lost = radio_lost(cfg, folder)
        if lost is not None:
            out["agents_lost"] = len(lost)
    out["detections_outside"] = int((~inside).sum())
    out["detections_by_lost"] = int(det.agent.isin(lost).sum())
    if cfg.localisation.enabled and (folder / "estimates.parquet").exists():
        out.update(localisation_outcomes(folder))
    return out


def _admission(cfg):
    """(radio params, the power a neighbour at the paper's best distance r* puts at a receiver
    (mW), the SINR the receiver needs to admit a packet (linear), the noise (mW))."""
    from cosim.models.channel import optimal_distance
    from cosim.models.radio import admission_sinr, dbm_to_mw, mean_rx_dbm, params_from_config, quality_constant

    ch = cfg.channel.params()
    p = params_from_config(cfg.medium.sinr)
    c = quality_constant(ch.beta, p, ch.r0_m)
    thr = admission_sinr(c, ch.p_t) if cfg.receiver.quality != "exact" else float(10 ** (
        cfg.medium.sinr.sinr_threshold_db / 10))
    return p, float(dbm_to_mw(mean_rx_dbm(optimal_distance(ch), p))), thr, float(dbm_to_mw(p.noise_dbm))


def _jammer_mw(cfg, pts: np.ndarray, ts: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Every jammer's mean power (mW) at points pts (altitudes z) at times ts, summed over the
    jammers alive then (``active_s``; a pulsed or random one counted as emitting)."""
    from cosim.models.radio import JammerPath, dbm_to_mw, mean_rx_dbm, params_from_config

    p = params_from_config(cfg.medium.sinr)
    total = np.zeros(len(pts))
    for jc in cfg.jammers:
        q = JammerPath.of(jc).at(ts).reshape(-1, 2)
        d = np.hypot(np.hypot(pts[:, 0] - q[:, 0], pts[:, 1] - q[:, 1]), z - jc.altitude_m)
        alive = (ts >= jc.active_s[0]) & (ts < jc.active_s[1])
        total += np.where(alive, dbm_to_mw(mean_rx_dbm(d, p, jc.power_dbm)), 0.0)
    return total


def in_denied_region(cfg, pts: np.ndarray, ts: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The shared channel's jamming areas: points where the jammers' power alone keeps a receiver
    from admitting a neighbour at the paper's best distance r* (its mean SINR below the
    admission SINR): S(r*) / (N + J) < SINR_adm (docs/radio.md)."""
    if not len(pts):
        return np.zeros(0, bool)
    _, s_best, thr, noise = _admission(cfg)
    return s_best / (noise + _jammer_mw(cfg, pts, ts, z)) < thr


def radio_lost(cfg, folder: Path):
    """Agents with no other agent within decodable reach at the last sample, under the jammers'
    power where they are: no j with S(r_ij) / (N + J_i) >= SINR_adm (the receiver's own view of
    being cut off, not the paper's geometric neighbours). None without agents.parquet."""
    from cosim.models.radio import dbm_to_mw, mean_rx_dbm

    try:
        a = pd.read_parquet(folder / "agents.parquet")
    except Exception:
        return None
    last = a[a.t_s == a.t_s.max()].sort_values("agent")
    if len(last) < 2:
        return last.agent[[]]
    q = last[["x_m", "y_m"]].to_numpy(float)
    z = last["z_m"].to_numpy(float) if "z_m" in last else np.zeros(len(q))
    p, _, thr, noise = _admission(cfg)
    jam = _jammer_mw(cfg, q, np.full(len(q), float(last.t_s.iloc[0])), z)
    r = np.hypot(np.hypot(q[:, None, 0] - q[None, :, 0], q[:, None, 1] - q[None, :, 1]), z[:, None] - z[None, :])
    sinr = dbm_to_mw(mean_rx_dbm(r, p)) / (noise + jam[:, None])
    np.fill_diagonal(sinr, 0.0)
    return last.agent[~(sinr >= thr).any(axis=1)]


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
    row.update(task.fixed)  # what every run set ([set], --set): a column too (a list or table as JSON)
    row.update(run=task.key, rep=task.rep, seed=task.seed, error=error, wall_time_s=wall)
    info = info or {}
    row["status"] = info.get("status", "failed")
    row["warnings"] = " | ".join(info.get("warnings") or []) or None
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
    row["delivery_ratio"] = (
        pc["delivered_in_range"] / pc["candidates_in_range"] if pc.get("candidates_in_range") else None
    )
    row["packets_sent"] = int(pc.get("transmissions", 0))
    ph = info.get("physics") or {}
    for k in PHYSICS_COLUMNS:
        row[k] = ph.get(k)
    if "generated" in pc:
        row.update(
            packets_generated=pc["generated"],
            lost_sinr=pc["rx_sinr"],
            lost_half_duplex=pc["rx_half_duplex"],
            lost_receiver_busy=pc.get("rx_receiver_busy", 0),
            lost_below_sensitivity=pc["rx_below_sensitivity"],
            dropped_busy=pc["dropped_busy"],
            dropped_queue=pc["dropped_queue"],
        )
    if events is not None and len(events):
        lat = events[events.kind == "jam_learned"].latency_s
        row["jam_latency_mean_s"] = float(lat.mean()) if len(lat) else None
    for c in SUMMARY_COLUMNS:
        row.setdefault(c, None)
    return row


def derived_row(task: RunTask, info: dict | None, error: str | None, wall: float) -> dict:
    """A run's summary row from its files: run.json (``info``), its metrics and events tables and
    the outcomes read from its tables (what ``execute_run`` writes to row.json, and what
    ``--resume`` puts in the summary for a run it keeps)."""
    out = Path(task.out)
    metrics = events = None
    try:
        if (out / "metrics.parquet").exists():
            metrics = pd.read_parquet(out / "metrics.parquet", columns=["t_s", "J_n", "r_n"])
        if (out / "events.parquet").exists():
            events = pd.read_parquet(out / "events.parquet", columns=["kind", "latency_s"])
    except Exception:  # a half-written file of a failed run: the row still goes in
        pass
    row = _row(task, info, error, wall, metrics, events)
    if info is not None:
        try:
            row.update(run_outcomes(out, parse_config(task.config, source=task.key)))
        except Exception:  # the row still goes in
            pass
    return row


def execute_run(task: RunTask) -> dict:
    """Run one task in this process; never raises for a failing run (its row says failed)."""
    from cosim.runs.runner import run_experiment

    out = Path(task.out)
    t0 = time.time()
    info, error = None, None
    try:
        from cosim.plugins import trusted

        cfg = parse_config(task.config, source=task.key)
        if out.exists():
            clear_run_folder(out)  # a rerun: cosim's files of the old attempt only
        with trusted(task.plugin_places, task.allow_modules):
            info = run_experiment(cfg, out)
    except Exception as exc:  # recorded, the sweep goes on
        error = f"{type(exc).__name__}: {exc}"
        if (out / "run.json").exists():
            info = json.loads((out / "run.json").read_text())
        if info is not None:
            info["status"] = "failed"
    row = derived_row(task, info, error, time.time() - t0)
    out.mkdir(parents=True, exist_ok=True)
    (out / "row.json").write_text(json.dumps(row, default=str))
    if task.keep == "summary" and row["status"] == "complete":  # the sweep asked for counters only
        from cosim.recording.folders import drop_run_tables

        drop_run_tables(out)
    return row


def finished_row(task: RunTask) -> tuple[dict | None, str]:
    """On resume: the run's row if the run is whole (row.json and run.json say complete and agree,
    the config hash is the sweep's for this point, every Parquet file is cosim's with the rows
    run.json counts and every page decodes to values a run writes), derived again from the run's
    files (row.json is where a run says it finished, not what the summary holds); else (None, why
    it is run again; "" when it never finished)."""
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
    why = _row_disagrees(task, row, info)
    if why:
        return None, f"{out / 'row.json'}: {why}"
    if task.keep == "summary":  # its tables were dropped on purpose: run.json and row.json are the run
        return row, ""
    problems = check_run(out, info, deep=True)
    if problems:
        return None, problems[0]
    return derived_row(task, info, None, float(row.get("wall_time_s") or 0.0)), ""


def _row_disagrees(task: RunTask, row: dict, info: dict) -> str:
    """Why a kept row.json cannot go into the summary as it is: a value run.json gives otherwise,
    or a value of the wrong type (a summary column is a number, a flag or a text); "" if none."""
    from cosim.recording.sweep_summary import SUMMARY_TYPES

    expect = _row(task, info, None, 0.0, None, None)  # what run.json alone gives (the tables' are None)
    for k, v in expect.items():
        if k in ("wall_time_s", "error") or k not in row or (v is None and k not in ("stop_rule_s", "warnings")):
            continue
        got = row[k]
        same = got == v or (got is None and v is None) or (
            isinstance(got, float) and isinstance(v, float) and got != got and v != v)
        if not same:
            return f"{k} = {got!r}, but run.json gives {v!r}"
    for k, t in SUMMARY_TYPES.items():
        v = row.get(k)
        if v is None:
            continue
        ok = isinstance(v, str) if t == "string" else isinstance(v, bool) if t == "boolean" else \
            isinstance(v, (int, float)) and not isinstance(v, bool)
        if not ok:
            return f"{k} = {v!r} is not a {t.lower().replace('64', '')} value"
    return ""


def failed_row(task: RunTask, error: str) -> dict:
    """The row of a run that never gave one (its worker died, or the task could not be run)."""
    return _row(task, None, error, 0.0, None, None)
