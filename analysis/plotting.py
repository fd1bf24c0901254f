"""What every figure of cosim shares: matplotlib (on the Agg backend, except in a Jupyter kernel,
whose inline backend is left alone), the agents' colours, the jamming areas, jammers and
destination drawn into an axes, the figure a function draws into (its own, or the user's
``fig=`` / ``ax=``), and where and how a figure file is written (format and resolution,
``plot_run(fmt=..., dpi=...)`` sets them); without a file the Figure itself is returned. Imports
nothing of the analysis, so every figure module may import it."""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

from cosim.recording.folders import note_written


def _in_kernel() -> bool:
    ip = sys.modules.get("IPython")
    shell = ip.get_ipython() if ip is not None and hasattr(ip, "get_ipython") else None
    return shell is not None and type(shell).__name__ == "ZMQInteractiveShell"


if not _in_kernel():  # files only: no display needed (a notebook keeps its inline backend)
    matplotlib.use("Agg")
import matplotlib.patches as mpatches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cosim.models.radio import JammerPath  # noqa: E402

__all__ = ["COLORS", "FORMATS", "color", "draw_areas", "draw_destination", "figure_file", "lay_out_tight", "save",
           "subplots"]


COLORS = plt.get_cmap("tab10").colors


def color(a: int):
    return COLORS[int(a) % len(COLORS)]


def draw_areas(ax, cfg: dict, t: float | None = None) -> None:
    for k, a in enumerate(cfg.get("jamming", {}).get("areas", [])):
        w = a.get("active_s")
        on = w is None or t is None or (w[0] <= t < w[1])
        label = "jamming area" if k == 0 else None
        if w is not None and t is None:
            label = f"jamming area (on {w[0]:g}-{w[1]:g} s)"
        style = dict(facecolor=(1, 0, 0, 0.18 if on else 0.04), edgecolor="red", lw=1.2, label=label,
                     ls="-" if on else ":")
        from cosim.config import JammingConfig

        area = JammingConfig.model_validate({"areas": [a]}).areas[0]
        dx, dy = area.offsets(0.0 if t is None else float(t))  # a moving area where it is at t
        if area.moves and t is None and area.path_m:
            pth = np.asarray(area.path_m, float)
            ax.plot(pth[:, 0], pth[:, 1], ":", color="red", lw=0.8)
        if a["kind"] == "rect":
            (x0, y0), (x1, y1) = a["min_m"], a["max_m"]
            ax.add_patch(mpatches.Rectangle((x0 + dx, y0 + dy), x1 - x0, y1 - y0, **style))
        elif a["kind"] == "disc":
            ax.add_patch(mpatches.Circle((a["center_m"][0] + dx, a["center_m"][1] + dy), a["radius_m"], **style))
        else:
            ax.add_patch(mpatches.Polygon(np.asarray(a["vertices_m"], float) + [dx, dy], closed=True, **style))
    for k, jc in enumerate(cfg.get("jammers", [])):  # emitters (sinr channel): position, or path and position at t
        path = JammerPath.of(jc)
        if len(path.pts) > 1:
            ax.plot(path.pts[:, 0], path.pts[:, 1], ":", color="black", lw=1, label="jammer path" if k == 0 else None)
        q = path.at(0.0 if t is None else t)
        ax.plot(
            q[0],
            q[1],
            "*",
            color="black",
            ms=13,
            label=f"jammer ({jc.get('behaviour', 'constant')})" if k == 0 else None,
        )
    known = cfg.get("jamming", {}).get("known_points_m", [])
    if known:
        k = np.asarray(known)
        ax.plot(k[:, 0], k[:, 1], "x", color="darkred", ms=6, label="known jam points")


def draw_destination(ax, cfg: dict) -> None:
    dest = cfg["destination"]["position_m"]
    s = cfg["destination"]["square_side_m"]
    wps = cfg["destination"].get("waypoints_m") or []
    side = cfg["destination"].get("waypoint_square_side_m") or s
    for k, w in enumerate(wps):  # a mission's waypoints, in order, before the destination
        ax.add_patch(
            mpatches.Rectangle(
                (w[0] - side / 2, w[1] - side / 2),
                side,
                side,
                fill=False,
                lw=1.5,
                edgecolor="dimgray",
                ls="--",
                label="waypoints" if k == 0 else None,
            )
        )
        ax.annotate(str(k), (w[0], w[1]), textcoords="offset points", xytext=(4, 4), fontsize=8, color="dimgray")
    if wps:
        path = np.array(list(wps) + [dest])
        ax.plot(path[:, 0], path[:, 1], ":", color="dimgray", lw=0.8)
    ax.add_patch(
        mpatches.Rectangle(
            (dest[0] - s / 2, dest[1] - s / 2), s, s, fill=False, lw=2, edgecolor="black", label="destination square"
        )
    )


#: the format and resolution of the figures being written (``plot_run(fmt=..., dpi=...)`` sets them)
FORMATS = ("png", "pdf", "svg")
_OPTS = {"fmt": "png", "dpi": 150}


def figure_file(out: Path | None, name: str) -> Path | None:
    """Where figure ``name`` goes in folder ``out`` (None: nowhere, the Figure is returned)."""
    return None if out is None else Path(out) / f"{name}.{_OPTS['fmt']}"


def subplots(nrows: int = 1, ncols: int = 1, *, fig=None, ax=None, **kw):
    """(figure, axes) to draw into: the user's axes ``ax`` (a one-panel figure only), the user's
    figure ``fig`` (cleared, its panels made as ``plt.subplots`` would), or a new figure."""
    if ax is not None:
        if (nrows, ncols) != (1, 1):
            raise ValueError(f"this figure has {nrows} x {ncols} panels: pass fig= (a Figure to draw into), not ax=")
        return ax.figure, ax
    kw.pop("figsize", None) if fig is not None else None
    if fig is not None:
        layout = kw.pop("layout", None)
        fig.clear()
        if layout is not None:
            fig.set_layout_engine(layout)
        return fig, fig.subplots(nrows, ncols, **kw)
    made, axes = plt.subplots(nrows, ncols, **kw)
    made._cosim_own = True  # (a figure of ours: closed once saved)
    return made, axes


def save_atomic(write, path) -> Path:
    """``write(tmp)`` into a hidden file beside ``path`` (same suffix: the format), then renamed
    over it: a signal or a full disk mid-write leaves the previous good file, never half of one."""
    import os

    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    note_written(path)  # (in a run's or a sweep's figures folder: cosim's record of what it wrote)
    return path


def lay_out_tight(fig) -> None:
    """``fig.tight_layout()``, once: without the engine's reset, the placeholder engine that
    tight_layout leaves makes ``savefig`` lay out and draw the whole figure once more before it
    renders (the same pixels; a run's six figures took a quarter longer)."""
    fig.tight_layout()
    fig.set_layout_engine(None)


def save(fig, path: Path | None, tight: bool = True):
    """Write ``fig`` to ``path`` and return the path; without a path return the Figure."""
    own = getattr(fig, "_cosim_own", False)
    if tight and own:
        lay_out_tight(fig)
    if path is None:
        return fig
    save_atomic(lambda tmp: fig.savefig(tmp, dpi=_OPTS["dpi"], format=Path(path).suffix[1:] or None), path)
    if own:
        plt.close(fig)
    return path
