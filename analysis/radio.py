"""Analysis and figures of runs on the shared channel (``medium.channel = "sinr"``).

- ``cause_by_distance``: what happened at each candidate receiver (packets.parquet ``cause``),
  by distance at transmission, as counts and fractions;
- ``sinr_map``: the SINR a receiver at each point of a grid would have for a beacon from a
  neighbour at distance r_ref, against the noise and the jammers emitting (``cosim.models.radio``,
  from the run's config: the same link budget the engine uses);
- ``plot_delivery_by_cause`` (delivery_by_cause.png) and ``plot_sinr_map`` (sinr_map.png).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from cosim.config import parse_config
from cosim.config.radio import CAUSES
from cosim.models.channel import optimal_distance
from cosim.models.radio import (
    JammerPath,
    admission_sinr,
    dbm_to_mw,
    mean_rx_dbm,
    params_from_config,
    quality_constant,
    success_probability,
)

from .load import Run

__all__ = ["cause_by_distance", "sinr_map", "plot_delivery_by_cause", "plot_sinr_map", "is_sinr"]

CAUSE_COLORS = {"received": "tab:green", "sinr": "tab:red", "below_sensitivity": "tab:gray",
                "half_duplex": "tab:orange", "dropped_busy": "tab:purple", "dropped_queue": "tab:brown",
                "lost": "black", "receiver_busy": "tab:pink"}


def is_sinr(run: Run) -> bool:
    return run.config.get("medium", {}).get("channel") == "sinr"


def cause_by_distance(run: Run, bin_m: float = 10.0) -> pd.DataFrame:
    """Per distance bin and cause: n and the fraction of the bin's candidate receivers."""
    pk = run.packets
    lo = np.floor(pk.distance_m.to_numpy() / bin_m) * bin_m
    g = pd.DataFrame({"distance_lo_m": lo, "cause": pk.cause.astype(str).to_numpy()})
    c = g.groupby(["distance_lo_m", "cause"]).size().rename("n").reset_index()
    c["fraction"] = c.n / c.groupby("distance_lo_m").n.transform("sum")
    c["distance_mid_m"] = c.distance_lo_m + bin_m / 2
    return c


def _jammers_emitting(cfg: dict, t: float) -> list[int]:
    """Jammers that emit at t for sure (constant and pulse by their schedule); random and reactive
    ones are drawn as if emitting (their schedule is the run's, not the config's)."""
    out = []
    for j, jc in enumerate(cfg.get("jammers", [])):
        w0, w1 = jc.get("active_s", (0.0, 1e300))
        if not w0 <= t < w1:
            continue
        if jc.get("behaviour", "constant") == "pulse":
            cyc = jc.get("on_s", 1.0) + jc.get("off_s", 1.0)
            if (t - w0) % cyc >= jc.get("on_s", 1.0):
                continue
        out.append(j)
    return out


def sinr_map(cfg: dict, t: float, extent, r_ref_m: float | None = None, step_m: float = 1.0):
    """(xs, ys, sinr_db grid, threshold_db): the SINR at each grid point of a beacon from a
    neighbour r_ref_m away (default the formation distance r*), with the noise and every jammer
    emitting at t; threshold_db is the SINR at which the measured quality reaches P_T."""
    rc = parse_config(cfg)
    p = params_from_config(rc.medium.sinr)
    ch = rc.channel.params()
    r_ref = optimal_distance(ch) if r_ref_m is None else r_ref_m
    (x0, x1), (y0, y1) = extent
    xs = np.arange(x0, x1 + step_m / 2, step_m)
    ys = np.arange(y0, y1 + step_m / 2, step_m)
    gx, gy = np.meshgrid(xs, ys)
    interference = np.full(gx.shape, float(dbm_to_mw(p.noise_dbm)))
    for j in _jammers_emitting(cfg, t):
        jc = rc.jammers[j]
        q = JammerPath.of(jc).at(t)
        interference += dbm_to_mw(mean_rx_dbm(np.hypot(gx - q[0], gy - q[1]), p, jc.power_dbm))
    sig = float(dbm_to_mw(mean_rx_dbm(r_ref, p)))
    c = quality_constant(ch.beta, p, ch.r0_m)
    return xs, ys, 10 * np.log10(sig / interference), float(10 * np.log10(admission_sinr(c, ch.p_t))), r_ref


def plot_delivery_by_cause(run: Run, out: Path | None = None, bin_m: float = 10.0, *, fig=None, ax=None):
    """The fate of every (packet, candidate receiver) pair against distance, by cause, stacked;
    with the noise-limited delivery the link budget predicts (no interference, no jammer)."""

    from .plotting import figure_file, save, subplots

    d = cause_by_distance(run, bin_m)
    cfg = parse_config(run.config)
    s = cfg.medium.sinr
    p = params_from_config(s)
    wide = d.pivot(index="distance_mid_m", columns="cause", values="fraction").fillna(0.0)
    fig, ax = subplots(fig=fig, ax=ax, figsize=(8.0, 5.6))
    bottom = np.zeros(len(wide))
    for cause in CAUSES:
        if cause in wide:
            ax.bar(wide.index, wide[cause], width=bin_m * 0.9, bottom=bottom, color=CAUSE_COLORS[cause],
                   label=cause.replace("_", " "))
            bottom += wide[cause].to_numpy()
    r = np.linspace(max(p.d0_m, 0.5), float(wide.index.max()) + bin_m / 2, 300)
    snr = dbm_to_mw(mean_rx_dbm(r, p) - p.noise_dbm)
    bits = (cfg.beacon.size_bytes + cfg.medium.overhead_bytes) * 8  # a bare beacon's bits on air
    if s.reception == "per":
        model = success_probability(snr[:, None], np.array([[bits]]), s.modulation)
    else:
        model = (10 * np.log10(snr) >= s.sinr_threshold_db).astype(float)
    model = np.where(mean_rx_dbm(r, p) >= p.sensitivity_dbm, model, 0.0)
    ax.plot(r, model, color="black", lw=1.4, label="noise-limited model (no interference, no jammer)")
    ax.set_xlabel("distance at transmission (m)")
    ax.set_ylabel("fraction of (packet, candidate receiver) pairs")
    ax.set_ylim(0, 1.12)
    n = int(d.n.sum())
    per_bin = d.groupby("distance_mid_m").n.sum()
    for x, k in per_bin.items():  # how many pairs each bar stands for
        ax.text(x, 1.01, f"{int(k)}", ha="center", va="bottom", fontsize=6, rotation=90, color="dimgray")
    ax.set_title(f"What happened to each packet at each candidate receiver ({n} pairs, {bin_m:g} m bins; "
                 "pairs per bin above each bar)", fontsize=9)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=4)
    ax.grid(alpha=0.3)
    return save(fig, figure_file(out, "delivery_by_cause")), d


def plot_sinr_map(run: Run, out: Path | None = None, t: float | None = None, *, fig=None, ax=None):
    """The SINR map at t (default: the first jam detection, else the middle of the run), the
    agents there and then, the jammers, and the admission contour."""

    from .plotting import draw_destination, figure_file, save, subplots

    cfg = run.config
    ag = run.agents
    ev = run.events
    if t is None:
        det = ev[ev.kind == "jam_detected"] if len(ev) else ev
        t = float(det.t_s.min()) if len(det) else float(ag.t_s.median())
    times = np.sort(ag.t_s.unique())
    t = float(times[np.argmin(np.abs(times - t))])
    now = ag[ag.t_s == t]
    jq = [JammerPath.of(j).at(t) for j in cfg.get("jammers", [])]
    pts = np.vstack([now[["x_m", "y_m"]].to_numpy()] + [np.asarray(jq).reshape(-1, 2)])
    lo, hi = pts.min(axis=0) - 40, pts.max(axis=0) + 40
    side = max(hi - lo)
    xs, ys, m, thr, r_ref = sinr_map(cfg, t, ((lo[0], lo[0] + side), (lo[1], lo[1] + side)), step_m=side / 300)
    fig, ax = subplots(fig=fig, ax=ax, figsize=(7.4, 6.4), layout="constrained")
    im = ax.pcolormesh(xs, ys, m, cmap="RdYlGn", vmin=thr - 20, vmax=thr + 20, shading="auto")
    ax.contour(xs, ys, m, levels=[thr], colors="black", linewidths=1.2)
    fig.colorbar(im, ax=ax, label=f"SINR of a beacon from {r_ref:.1f} m away (dB)")
    ax.plot(now.x_m, now.y_m, "o", color="navy", ms=5, label=f"agents at t = {t:g} s")
    for j, q in enumerate(jq):
        ax.plot(q[0], q[1], "*", color="black", ms=14, label="jammer" if j == 0 else None)
    det = ev[(ev.kind == "jam_detected") & (ev.t_s <= t)] if len(ev) else ev
    if len(det):
        ax.plot(det.x_m, det.y_m, "x", color="darkred", ms=6, label="jam points detected so far")
    draw_destination(ax, cfg)
    ax.plot([], [], color="black", lw=1.2, label=f"admission contour ({thr:.1f} dB: measured quality = P_T)")
    ax.set_aspect("equal")
    ax.set_xlim(xs[0], xs[-1])
    ax.set_ylim(ys[0], ys[-1])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"SINR map with the jammers emitting, t = {t:g} s")
    ax.legend(fontsize=7, loc="lower left")
    return save(fig, figure_file(out, "sinr_map"), tight=False), (xs, ys, m)
