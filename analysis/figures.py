"""Figures of one run (matplotlib: Agg, except in a Jupyter kernel), written into RUN/figures/ or
returned as Figures.

Each ``plot_*`` function returns (path, data): ``data`` is the DataFrame it
drew, so tests can check that what is plotted equals what the logs say.

- trajectories.png   paths, jamming areas, destination square, jam detections (paper Fig 6)
- snapshots.png      formation at chosen times, links coloured by quality phi
- metrics.png        J_n and r_n over time, true and as the agents perceive them (paper Fig 7)
- delivery.png       delivered fraction against distance, model a(r), binomial bands (des)
- delivery_by_cause.png, sinr_map.png   the shared channel's (analysis/radio.py)
- localisation.png   the agents' estimates of the jamming against the truth (analysis/localisation.py)
- jam_knowledge.png  when each agent learned each jam point, after how many hops (des)
- connectivity.png   links, connected components, algebraic connectivity over time
- run.gif            an animation of the run (``--animate``)
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from cosim.models.channel import communication_range, reception_probability  # noqa: E402
from cosim.models.links import link_state  # noqa: E402

from . import plotting as _backend  # noqa: F401  (Agg, except in a Jupyter kernel)
from .load import Run, load_run  # noqa: E402
from .metrics import altitudes, areas_at, channel_params, delivery_by_distance, jam_learning  # noqa: E402
from .plotting import (  # noqa: E402, F401
    _OPTS,
    COLORS,
    FORMATS,
    color,
    draw_areas,
    draw_destination,
    figure_file,
    save,
    save_atomic,
    subplots,
)

__all__ = [
    "plot_run",
    "plot_trajectories",
    "plot_snapshots",
    "plot_metrics",
    "plot_delivery",
    "plot_jam_knowledge",
    "plot_connectivity",
    "animate",
]

def plot_trajectories(run: Run, out: Path | None = None, *, fig=None, ax=None):
    """Agents' paths with the jamming areas, the destination square and jam detections (paper Fig 6)."""
    cfg = run.config
    ag = run.agents.sort_values(["agent", "t_s"])
    fig, ax = subplots(fig=fig, ax=ax, figsize=(7, 6))
    draw_areas(ax, cfg)
    draw_destination(ax, cfg)
    n = int(ag.agent.max()) + 1 if len(ag) else 0
    many = n > len(COLORS)  # more agents than distinct colours: a continuous map and a colour bar
    cmap = plt.get_cmap("viridis")

    def col(a):
        return cmap(a / max(n - 1, 1)) if many else color(a)

    for a, g in ag.groupby("agent"):
        ax.plot(g.x_m, g.y_m, lw=1.2, color=col(a), label=None if many else f"agent {a}")
        ax.plot(g.x_m.iloc[0], g.y_m.iloc[0], "o", color=col(a), ms=5)
        ax.plot(g.x_m.iloc[-1], g.y_m.iloc[-1], "s", color=col(a), ms=6)
    if many:
        sm = plt.cm.ScalarMappable(norm=plt.Normalize(0, n - 1), cmap=cmap)
        fig.colorbar(sm, ax=ax, label="agent", shrink=0.8)
    det = pd.DataFrame()
    ev = run.tables.get("events")
    if ev is not None and len(ev):
        det = ev[ev.kind == "jam_detected"]
        if len(det):
            ax.plot(det.jam_x_m, det.jam_y_m, "*", color="red", ms=11, mec="black", label="jam detections")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{cfg.get('name', '')} ({run.info.get('engine')}): trajectories, o start, square end")
    ax.legend(fontsize=7, loc="upper left", ncol=2)
    ax.grid(alpha=0.3)
    return save(fig, figure_file(out, "trajectories")), ag[["t_s", "agent", "x_m", "y_m"]]


def _links_at(run: Run, t: float):
    """Positions and true links (with phi) at sample time t, from agents.parquet and the config."""
    cfg = run.config
    g = run.agents[run.agents.t_s == t].sort_values("agent")
    q = g[["x_m", "y_m"]].to_numpy()
    ls = link_state(q, q, np.arange(len(q)), channel_params(cfg), areas_at(cfg, t),
                    cfg["jamming"]["a_factor"], cfg["jamming"]["g_factor"], altitudes(g))
    i, j = np.nonzero(np.triu(ls.neighbor, 1))
    return q, pd.DataFrame({"t_s": t, "i": i, "j": j, "phi": ls.phi[i, j], "r_m": ls.r_m[i, j]})


def default_times(run: Run) -> list[tuple[float, str]]:
    """The moments worth a snapshot, from the run's own events: the first jam detection, the moment
    the most agents were isolated, the last detection, the arrival (stop rule) and the end; each
    snapped to the nearest sample, repeats dropped, in time order. With fewer than three of them
    (no jamming met), the start and the middle are added."""
    ts = np.sort(run.agents.t_s.unique())

    def snap(t: float) -> float:
        return float(ts[np.argmin(np.abs(ts - t))])

    picks: list[tuple[float, str]] = []
    ev = run.tables.get("events")
    if ev is None:
        ev = run.events if (Path(run.path) / "events.parquet").is_file() else pd.DataFrame(columns=["kind", "t_s"])
    det = ev[ev.kind == "jam_detected"]
    if len(det):
        picks.append((snap(det.t_s.min()), "first jam detection"))
    iso = run.agents.groupby("t_s").isolated.sum()
    if len(iso) and iso.max() > 0:
        k = int(iso.max())
        picks.append((snap(float(iso.idxmax())),
                      f"most isolated by their own test ({k} agent{'s' if k > 1 else ''}, ringed)"))
    if len(det) > 1:
        picks.append((snap(det.t_s.max()), "last jam detection"))
    t_stop = run.info.get("stop_rule_first_met_s")
    if t_stop is not None:
        picks.append((snap(t_stop), "arrival (stop rule)"))
    picks.append((float(ts[-1]), "end"))
    if len({t for t, _ in picks}) < 3:
        picks += [(float(ts[0]), "start"), (snap(ts[-1] / 2), "middle")]
    seen: dict[float, str] = {}
    for t, label in picks:
        seen.setdefault(t, label)
    return sorted(seen.items())


def plot_snapshots(run: Run, out: Path | None = None, at: list[float] | None = None, *, fig=None,
                   ax=None):
    """The formation at chosen sample times, each link drawn and coloured by its quality phi."""
    cfg = run.config
    ts_all = np.sort(run.agents.t_s.unique())
    if at:
        chosen = [(float(ts_all[np.argmin(np.abs(ts_all - t))]), "") for t in at]
    else:
        chosen = default_times(run)
    times = [t for t, _ in chosen]
    labels = dict(chosen)
    n = len(times)
    rows = int(np.ceil(n / 3))
    cols = int(np.ceil(n / rows))  # 4 panels: 2 x 2; 5: 3 + 2; 6: 3 x 2
    fig, axes = subplots(rows, cols, fig=fig, ax=ax, figsize=(4.4 * cols + 1.0, 4.1 * rows), squeeze=False,
                         layout="constrained")
    p_t = cfg["channel"]["reception_threshold"]
    norm = plt.Normalize(p_t, 1.0)
    cmap = plt.get_cmap("viridis")
    all_links = []
    xs, ys = run.agents.x_m, run.agents.y_m
    pad = 10
    for ax, t in zip(axes.flat, times):
        q, links = _links_at(run, t)
        all_links.append(links)
        draw_areas(ax, cfg, t)
        draw_destination(ax, cfg)
        if len(links):
            segs = [[q[a], q[b]] for a, b in zip(links.i, links.j)]
            ax.add_collection(LineCollection(segs, colors=cmap(norm(links.phi.to_numpy())), lw=1.6))
        ax.scatter(q[:, 0], q[:, 1], c=[color(a) for a in range(len(q))], s=28, zorder=3, edgecolors="black", lw=0.5)
        iso = run.agents[run.agents.t_s == t].sort_values("agent").isolated.to_numpy(bool)
        if iso.any():  # by the agent's own test (what it perceived), whatever the true links
            ax.scatter(q[iso, 0], q[iso, 1], s=150, facecolors="none", edgecolors="red", lw=1.4, zorder=4,
                       label="isolated (its own test)")
        ax.set_xlim(xs.min() - pad, xs.max() + pad)
        ax.set_ylim(ys.min() - pad, ys.max() + pad)
        ax.set_aspect("equal")
        what = f"{labels[t]}\n" if labels.get(t) else ""
        ax.set_title(f"{what}t = {t:g} s, {len(links)} links", fontsize=10)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(
        sm, ax=axes.ravel().tolist(), shrink=0.8, label=r"link quality $\phi_{ij}$ (links have $a_{ij} \geq P_T$)"
    )
    for ax in axes.flat[:n]:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper left")
    return save(fig, figure_file(out, "snapshots"), tight=False), pd.concat(all_links, ignore_index=True)


def plot_metrics(run: Run, out: Path | None = None, *, fig=None, ax=None):
    """J_n and r_n over time (paper Fig 7): true, and as the agents perceive them from their tables."""
    m = run.metrics
    fig, (a1, a2) = subplots(1, 2, fig=fig, ax=ax, figsize=(11, 4))
    a1.plot(m.t_s, m.J_n, color="tab:blue", lw=1.4, label=r"$J_n$, true positions")
    a2.plot(m.t_s, m.r_n, color="tab:green", lw=1.4, label=r"$r_n$, true positions")
    if run.info.get("engine") == "des":
        a1.plot(m.t_s, m.J_n_perceived, color="tab:orange", lw=1.0, ls="--", label=r"$J_n$ as perceived (tables)")
        a2.plot(m.t_s, m.r_n_perceived, color="tab:red", lw=1.0, ls="--", label=r"$r_n$ as perceived (tables)")
    a1.set_ylabel(r"$J_n$ (mean $\phi_{ij}$ over neighbour pairs)")
    a2.set_ylabel(r"$r_n$ (m, mean distance over neighbour pairs)")
    a1.set_title(r"Average communication quality $J_n$")
    a2.set_title(r"Average neighbour distance $r_n$")
    t_stop = run.info.get("stop_rule_first_met_s")
    for ax in (a1, a2):
        ax.set_xlabel("t (s)")
        if t_stop is not None:
            ax.axvline(t_stop, color="gray", ls=":", lw=1, label=f"stop rule first met ({t_stop:g} s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    cols = ["t_s", "J_n", "r_n", "J_n_perceived", "r_n_perceived"]
    return save(fig, figure_file(out, "metrics")), m[cols]


def plot_delivery(run: Run, out: Path | None = None, bin_m: float = 10.0, *, fig=None, ax=None):
    """Delivered fraction against distance, jammed and unjammed links apart, with the model curve."""
    cfg = run.config
    p = channel_params(cfg)
    d = delivery_by_distance(run, bin_m)
    fig, ax = subplots(fig=fig, ax=ax, figsize=(7.5, 5.6))
    r = np.linspace(0, max(d.distance_lo_m.max() + bin_m, 10), 400)
    a = reception_probability(r, p)
    af = cfg["jamming"]["a_factor"]
    channel = cfg.get("medium", {}).get("channel", "paper")
    ax.plot(
        r, a, color="black", lw=1.2, label=r"model $a(r)$" + ("" if channel == "paper" else f" (channel is {channel})")
    )
    ax.plot(r, af * a, color="gray", lw=1.2, ls="--", label=f"model {af:g} $a(r)$, jammed")
    classes = (
        ("unjammed", "tab:blue", "unjammed links"),
        ("jammed", "tab:red", "jammed links (ends outside)"),
        ("inside", "tab:purple", "an end inside an area (model 0)"),
    )
    for cls, cls_color, label in classes:
        g = d[d.link == cls]
        if len(g):
            ax.errorbar(
                g.distance_mid_m,
                g.ratio,
                yerr=[g.ratio - g.ci_low, g.ci_high - g.ratio],
                fmt="o",
                ms=4,
                color=cls_color,
                capsize=3,
                label=f"{label}: delivered fraction, 95% binomial interval",
            )
    ax.axvline(
        communication_range(p), color="green", ls=":", label=f"range $R$ = {communication_range(p):.1f} m ($a = P_T$)"
    )
    ax.set_xlabel("distance at transmission (m)")
    ax.set_ylabel("delivered fraction")
    ax.set_ylim(-0.02, 1.05)
    ax.set_title(f"Packet delivery against distance ({int(d.n.sum())} transmission x receiver pairs, {bin_m:g} m bins)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    return save(fig, figure_file(out, "delivery")), d


def plot_jam_knowledge(run: Run, out: Path | None = None, *, fig=None, ax=None):
    """For each agent, when it detected or learned each jam point, and after how many hops."""
    ev = run.events
    det = ev[ev.kind == "jam_detected"].reset_index(drop=True)
    learned = jam_learning(run)
    key = {xy: k for k, xy in enumerate(zip(det.jam_x_m, det.jam_y_m))}
    fig, ax = subplots(fig=fig, ax=ax, figsize=(8, 4.6))
    if len(learned):
        pid = np.array([key.get(xy, -1) for xy in zip(learned.jam_x_m, learned.jam_y_m)])
        hops = learned.hops.fillna(0).to_numpy()
        top = int(max(1, hops.max()))
        disc = plt.get_cmap("viridis", top + 1)
        sc = ax.scatter(
            learned.t_learned_s,
            learned.agent,
            c=hops,
            cmap=disc,
            s=18,
            marker="o",
            label="learned (colour: hops)",
            vmin=-0.5,
            vmax=top + 0.5,
        )
        cb = fig.colorbar(sc, ax=ax, label="hops from the detector", ticks=range(top + 1))
        cb.ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        learned = learned.assign(point=pid)
    if len(det):
        ax.scatter(det.t_s, det.agent, marker="*", s=140, color="red", edgecolors="black", label="detected", zorder=3)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("agent")
    n = len(run.config["swarm"]["positions_m"])
    ax.set_yticks(range(n))
    ax.set_title(
        f"Jam knowledge spreading: {len(det)} points detected, {len(learned)} learnings "
        f"({_sharing_words(run)})"
    )
    ax.grid(alpha=0.3)
    if len(det) or len(learned):
        ax.legend(fontsize=8, loc="upper left")
    else:
        ax.text(0.5, 0.5, "no jam point detected in this run", transform=ax.transAxes, ha="center")
    return save(fig, figure_file(out, "jam_knowledge")), learned


def _sharing_words(run: Run) -> str:
    """How this run's agents shared jam points, in words for a title."""
    if run.info.get("engine") == "lockstep":
        return "lockstep: one list shared by all at once, the authors' global list"
    return f"{run.config.get('sharing', {}).get('mode', 'piggyback')} sharing"


def plot_connectivity(run: Run, out: Path | None = None, *, fig=None, ax=None):
    """Links, connected components and algebraic connectivity of the true link graph over time."""
    m = run.metrics
    fig, (a1, a3, a2) = subplots(3, 1, fig=fig, ax=ax, figsize=(8, 7.2), sharex=True)
    a1.plot(m.t_s, m.n_links, color="tab:blue", label=r"true links ($a_{ij} \geq P_T$)")
    if run.info.get("engine") == "des":
        filled = m.n_table_entries.to_numpy() > 0
        first = int(np.argmax(filled)) if filled.any() else len(m)
        a1.plot(m.t_s.iloc[first:], m.n_table_entries.iloc[first:] / 2, color="tab:orange", ls="--", lw=1,
                label="table entries / 2 (perceived; from the first beacons on)")
    a1.set_ylabel("links")
    a1.legend(fontsize=8, loc="lower right")
    a3.step(m.t_s, m.n_components, color="tab:red", where="post", label="connected components")
    a3.set_ylabel("components")
    a3.yaxis.set_major_locator(MaxNLocator(integer=True))
    a3.set_ylim(0.5, max(2, int(m.n_components.max())) + 0.5)
    a3.legend(fontsize=8, loc="upper right")
    a2.plot(m.t_s, m.algebraic_connectivity, color="tab:purple", label="algebraic connectivity")
    a2.set_ylabel(r"$\lambda_2$ of the Laplacian")
    a2.set_xlabel("t (s)")
    a2.legend(fontsize=8)
    for ax in (a1, a3, a2):
        ax.grid(alpha=0.3)
    a1.set_title("Connectivity of the true link graph")
    return save(fig, figure_file(out, "connectivity")), m[["t_s", "n_links", "n_components", "algebraic_connectivity"]]


def animate(run: Run, out: Path, max_frames: int = 120, fps: int = 12):
    """An animated GIF of the run (subsampled to at most max_frames frames)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    cfg = run.config
    ts = np.sort(run.agents.t_s.unique())
    frames = ts[np.unique(np.linspace(0, len(ts) - 1, min(max_frames, len(ts))).round().astype(int))]
    fig, ax = plt.subplots(figsize=(6, 5.2))
    xs, ys = run.agents.x_m, run.agents.y_m
    ax.set_xlim(xs.min() - 10, xs.max() + 10)
    ax.set_ylim(ys.min() - 10, ys.max() + 10)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    draw_areas(ax, cfg)
    draw_destination(ax, cfg)
    n = len(cfg["swarm"]["positions_m"])
    dots = ax.scatter(
        np.zeros(n), np.zeros(n), c=[color(a) for a in range(n)], s=30, zorder=3, edgecolors="black", lw=0.5
    )
    lines = LineCollection([], colors="tab:gray", lw=1.0)
    ax.add_collection(lines)
    title = ax.set_title("")

    def draw(t):
        q, links = _links_at(run, float(t))
        dots.set_offsets(q)
        lines.set_segments([[q[a], q[b]] for a, b in zip(links.i, links.j)])
        title.set_text(f"{cfg.get('name', '')}: t = {t:g} s, {len(links)} links")
        return dots, lines, title

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    path = out / "run.gif"
    save_atomic(lambda tmp: anim.save(tmp, writer=PillowWriter(fps=fps), dpi=80), path)
    plt.close(fig)
    return path, pd.DataFrame({"t_s": frames})


def plot_run(
    run_dir: str | Path, at: list[float] | None = None, animate_gif: bool = False, fmt: str = "png", dpi: int = 150
) -> dict[str, Path]:
    """Write every figure the run's files allow into RUN/figures/ as ``fmt`` (png, pdf or svg) at
    ``dpi``; returns name -> path. Snapshots default to the moments ``default_times`` picks.

    DamagedRun (from cosim.analysis.load) when the folder cannot be read, or holds no sample to draw."""
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}: expected one of {', '.join(FORMATS)}")
    old = dict(_OPTS)
    _OPTS.update(fmt=fmt, dpi=int(dpi))
    try:
        return _plot_run(run_dir, at, animate_gif)
    finally:
        _OPTS.update(old)


def _plot_run(run_dir, at, animate_gif) -> dict[str, Path]:
    from .load import DamagedRun

    run = load_run(run_dir)
    if "metrics" not in run.tables or not len(run.metrics) or "agents" not in run.tables or not len(run.agents):
        raise DamagedRun(
            f"{run_dir}: holds no samples to plot (run.json status {run.info.get('status')!r}, "
            f"rows {run.info.get('rows')})"
        )
    out = Path(run_dir) / "figures"
    out.mkdir(exist_ok=True)
    made = {
        "trajectories": plot_trajectories(run, out)[0],
        "snapshots": plot_snapshots(run, out, at)[0],
        "metrics": plot_metrics(run, out)[0],
        "connectivity": plot_connectivity(run, out)[0],
    }
    from .radio import is_sinr, plot_delivery_by_cause, plot_sinr_map

    if "packets" in run.tables and len(run.packets):
        if is_sinr(run):  # the paper's a(r) is not this channel's model: the causes instead
            made["delivery_by_cause"] = plot_delivery_by_cause(run, out)[0]
        else:
            made["delivery"] = plot_delivery(run, out)[0]
    if is_sinr(run) and run.config.get("jammers"):
        made["sinr_map"] = plot_sinr_map(run, out)[0]
    if run.info.get("engine") == "des" or (len(run.events) and (run.events.kind == "jam_detected").any()):
        made["jam_knowledge"] = plot_jam_knowledge(run, out)[0]
    if "estimates" in run.tables and len(run.estimates):
        from .localisation import plot_localisation

        made["localisation"] = plot_localisation(run, out)[0]
    if animate_gif:
        made["animation"] = animate(run, out)[0]
    return made
