"""Jammer localisation from known jam points; pure numpy and scipy.

An agent's estimate of the jamming areas from the jam points it knows: the points are grouped into
clusters by distance (single linkage: two points within ``link_m`` are in one cluster, so separate
jammers stay separate), and each cluster gives a centre (the mean of its points, each weighted by
how recently it was detected: 2^(-age / half_life), or equally with no half-life), a radius (the
largest distance from the centre to a point) and the area of the points' convex hull (0 for fewer
than three points or collinear ones).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree

__all__ = ["clusters", "estimate", "disc_iou"]


def clusters(points: np.ndarray, link_m: float) -> np.ndarray:
    """A cluster label per point (0, 1, ... in order of each cluster's first point)."""
    pts = np.asarray(points, float).reshape(-1, 2)
    k = len(pts)
    if k == 0:
        return np.zeros(0, np.int64)
    pairs = cKDTree(pts).query_pairs(link_m, output_type="ndarray")
    g = (
        coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(k, k))
        if len(pairs)
        else coo_matrix((k, k))
    )
    _, lab = connected_components(g, directed=False)
    # relabel in order of first appearance
    _, first = np.unique(lab, return_index=True)
    order = np.argsort(first)
    remap = np.empty_like(order)
    remap[order] = np.arange(len(order))
    return remap[lab]


def estimate(
    points: np.ndarray, detected_s: np.ndarray, t: float, link_m: float, half_life_s: float | None = None
) -> list[dict]:
    """One dict per cluster: cluster, x_m, y_m, radius_m, hull_area_m2, n_points, mean_age_s."""
    pts = np.asarray(points, float).reshape(-1, 2)
    if not len(pts):
        return []
    det = np.asarray(detected_s, float)
    lab = clusters(pts, link_m)
    age = t - det
    w = np.ones(len(pts)) if half_life_s is None else 2.0 ** (-np.maximum(age, 0.0) / half_life_s)
    out = []
    for c in range(int(lab.max()) + 1):
        m = lab == c
        p, wc = pts[m], w[m]
        centre = (p * wc[:, None]).sum(0) / wc.sum()
        area = 0.0
        if m.sum() >= 3:
            try:
                area = float(ConvexHull(p).volume)
            except QhullError:  # collinear or coincident points span no area
                area = 0.0
        out.append(
            {
                "cluster": c,
                "x_m": float(centre[0]),
                "y_m": float(centre[1]),
                "radius_m": float(np.hypot(*(p - centre).T).max()),
                "hull_area_m2": area,
                "n_points": int(m.sum()),
                "mean_age_s": float(age[m].mean()),
            }
        )
    return out


def disc_iou(cx: float, cy: float, r: float, shape, step_m: float = 0.25) -> float:
    """Intersection over union of the disc (cx, cy, r) and a ``cosim.models.geometry`` shape.

    The intersection and the shape's area are counted on a grid over the shape's bounding box
    (cells of ``step_m``, coarser for a shape wider than 512 cells), the disc's area is pi r^2: the
    cost does not grow with the disc, however large an estimate's radius."""
    x0, y0, x1, y1 = shape.bbox()
    step = max(step_m, (x1 - x0) / 512, (y1 - y0) / 512)
    xs = np.arange(x0 + step / 2, x1, step)
    ys = np.arange(y0 + step / 2, y1, step)
    gx, gy = np.meshgrid(xs, ys)
    g = np.stack([gx.ravel(), gy.ravel()], -1)
    b = shape.contains(g)
    inter = np.count_nonzero(b & (np.hypot(g[:, 0] - cx, g[:, 1] - cy) <= r)) * step * step
    union = math.pi * r * r + np.count_nonzero(b) * step * step - inter
    return float(min(inter / union, 1.0)) if union > 0 else 0.0
