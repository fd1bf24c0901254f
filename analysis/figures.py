"""Figures of one run (matplotlib, Agg): trajectories (paper Fig 6) and J_n/r_n (Fig 7)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.patches as mpatches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .load import Run, load_run  # noqa: E402

__all__ = ["plot_run", "plot_trajectories", "plot_metrics"]


def _draw_areas(ax, cfg: dict) -> None:
    for k, a in enumerate(cfg.get("jamming", {}).get("areas", [])):
        label = "jamming area" if k == 0 else None
        style = dict(facecolor=(1, 0, 0, 0.18), edgecolor="red", lw=1.2, label=label)
        if a["kind"] == "rect":
            (x0, y0), (x1, y1) = a["min_m"], a["max_m"]
            ax.add_patch(mpatches.Rectangle((x0, y0), x1 - x0, y1 - y0, **style))
        elif a["kind"] == "disc":
            ax.add_patch(mpatches.Circle(a["center_m"], a["radius_m"], **style))
        else:
            ax.add_patch(mpatches.Polygon(a["vertices_m"], closed=True, **style))
    known = cfg.get("jamming", {}).get("known_points_m", [])
    if known:
        k = np.asarray(known)
        ax.plot(k[:, 0], k[:, 1], "x", color="darkred", ms=6, label="known jam points")


def plot_trajectories(run: Run, out: Path) -> Path:
    """Agents' paths with the jamming area, the destination square and jam detections."""
    cfg = run.config
    ag = run.agents
    fig, ax = plt.subplots(figsize=(7, 6))
    _draw_areas(ax, cfg)
    dest = cfg["destination"]["position_m"]
    s = cfg["destination"]["square_side_m"]
    ax.add_patch(mpatches.Rectangle((dest[0] - s / 2, dest[1] - s / 2), s, s, fill=False, lw=2,
                                    edgecolor="black", label="destination square"))
    for a, g in ag.groupby("agent"):
        line, = ax.plot(g.x_m, g.y_m, lw=1.2, label=f"agent {a}")
        ax.plot(g.x_m.iloc[0], g.y_m.iloc[0], "o", color=line.get_color(), ms=5)
        ax.plot(g.x_m.iloc[-1], g.y_m.iloc[-1], "s", color=line.get_color(), ms=6)
    ev = run.tables.get("events")
    if ev is not None and len(ev):
        det = ev[ev.kind == "jam_detected"]
        if len(det):
            ax.plot(det.jam_x_m, det.jam_y_m, "*", color="red", ms=11, mec="black", label="jam detections")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{cfg.get('name', '')}: trajectories (o start, square end)")
    ax.legend(fontsize=7, loc="upper left", ncol=2)
    ax.grid(alpha=0.3)
    path = out / "trajectories.png"
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_metrics(run: Run, out: Path) -> Path:
    """J_n and r_n over time (paper Fig 7), with the stop rule's first time marked."""
    m = run.metrics
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    a1.plot(m.t_s, m.J_n, color="tab:blue", label="J_n (mean phi over neighbour pairs)")
    a1.set_xlabel("t (s)")
    a1.set_ylabel("J_n")
    a1.set_title("Average communication quality J_n")
    a2.plot(m.t_s, m.r_n, color="tab:green", label="r_n (mean distance over neighbour pairs)")
    a2.set_xlabel("t (s)")
    a2.set_ylabel("r_n (m)")
    a2.set_title("Average neighbour distance r_n")
    t_stop = run.info.get("stop_rule_first_met_s")
    for ax in (a1, a2):
        if t_stop is not None:
            ax.axvline(t_stop, color="gray", ls="--", lw=1, label=f"stop rule first met ({t_stop:g} s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "metrics.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_run(run_dir: str | Path) -> list[Path]:
    """Write the run's figures into RUN/figures/ and return their paths."""
    run = load_run(run_dir)
    out = Path(run_dir) / "figures"
    out.mkdir(exist_ok=True)
    return [plot_trajectories(run, out), plot_metrics(run, out)]
