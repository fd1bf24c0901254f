"""How well the swarm localises the jammers: estimates.parquet against the truth.

Each estimate (agent, t, cluster) is matched to the nearest true jamming area on at t (where it is
at t, for a moving one) or jammer; its errors are the distance between the centres and, for an
area, the intersection over union of the estimated disc (centre, radius) and the area
(``cosim.models.localise.disc_iou``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from cosim.models.localise import disc_iou
from cosim.models.radio import JammerPath

from .load import Run
from .metrics import areas_at

__all__ = ["localisation_error", "plot_localisation"]


def _centre(shape) -> np.ndarray:
    if hasattr(shape, "radius"):
        return np.array([shape.cx, shape.cy])
    if hasattr(shape, "vertices"):
        return np.asarray(shape.vertices, float).mean(axis=0)
    return np.array([(shape.xmin + shape.xmax) / 2, (shape.ymin + shape.ymax) / 2])


def localisation_error(run: Run) -> pd.DataFrame:
    """estimates.parquet with, per row, the matched truth (``truth``: "area k" or "jammer k"), the
    centre error (m) and the IoU (areas only, else NaN)."""
    est = run.estimates.copy()
    cfg = run.config
    rows = []
    memo: dict = {}  # (x, y, radius, truth, t for a moving area) -> IoU: many estimates repeat
    for t, g in est.groupby("t_s", sort=True):
        truths = [(f"area {k}", _centre(s), s) for k, s in enumerate(areas_at(cfg, float(t)))]
        truths += [(f"jammer {k}", JammerPath.of(j).at(float(t)), None) for k, j in enumerate(cfg.get("jammers", []))]
        for idx, e in g.iterrows():
            if not truths:
                rows.append((idx, None, np.nan, np.nan))
                continue
            c = np.array([e.x_m, e.y_m])
            d = [float(np.hypot(*(c - tc))) for _, tc, _ in truths]
            k = int(np.argmin(d))
            name, _, shape = truths[k]
            key = (e.x_m, e.y_m, e.radius_m, name, repr(shape))
            if shape is None:
                iou = np.nan
            elif key in memo:
                iou = memo[key]
            else:
                iou = memo[key] = disc_iou(e.x_m, e.y_m, e.radius_m, shape)
            rows.append((idx, name, d[k], iou))
    m = pd.DataFrame(rows, columns=["i", "truth", "centre_error_m", "iou"]).set_index("i")
    return est.join(m)


def plot_localisation(run: Run, out: Path | None = None, *, fig=None, ax=None):
    """Centre error and IoU of the agents' estimates over time (median, and the range over agents)."""

    from .plotting import figure_file, save, subplots

    err = localisation_error(run)
    fig, (a1, a2) = subplots(2, 1, fig=fig, ax=ax, figsize=(7.5, 6.0), sharex=True, layout="constrained")
    for name, g in err.dropna(subset=["truth"]).groupby("truth"):
        s = g.groupby("t_s")
        a1.plot(s.centre_error_m.median(), label=f"{name}: median over estimates")
        a1.fill_between(s.centre_error_m.min().index, s.centre_error_m.min(), s.centre_error_m.max(), alpha=0.2)
        if g.iou.notna().any():
            a2.plot(s.iou.median(), label=name)
            a2.fill_between(s.iou.min().index, s.iou.min(), s.iou.max(), alpha=0.2)
    a1.set_ylabel("centre error (m)")
    a1.set_title("How well the agents localise the jamming (estimates.parquet against the truth)")
    a1.legend(fontsize=7)
    a1.grid(alpha=0.3)
    a2.set_ylabel("IoU of the estimated disc")
    a2.set_xlabel("t (s)")
    a2.set_ylim(0, 1)
    a2.grid(alpha=0.3)
    return save(fig, figure_file(out, "localisation"), tight=False), err
