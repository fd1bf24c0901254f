"""Bodies on trajectories: closest approaches and first contacts between agents flying straight
segments; pure numpy (scipy's k-d tree for the candidate pairs).

Each agent's path over a period is given at the boundaries of its physics steps, positions
(n, k + 1, 2), or (n, k + 1, 3) with altitudes,
at times t0 + j dt, and is straight in between. For a pair (a, b) the relative
position over step j is p(s) = p0 + s d, s in [0, 1], so the closest approach of the step is at
s* = clip(-p0.d / |d|^2, 0, 1) and the first contact (|p| = 2 r) the smaller root of
|d|^2 s^2 + 2 p0.d s + |p0|^2 - (2 r)^2 = 0 in [0, 1]: found between samples, not only at them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["Approaches", "closest_approaches", "segment_closest", "first_contact"]


def segment_closest(p0: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s*, distance at s*) of |p0 + s d| over s in [0, 1], for rows of p0 and d (..., 2)."""
    dd = (d * d).sum(-1)
    s = np.where(dd > 0, np.clip(-(p0 * d).sum(-1) / np.where(dd > 0, dd, 1.0), 0.0, 1.0), 0.0)
    c = p0 + s[..., None] * d
    return s, _norm(c)


def _norm(c: np.ndarray) -> np.ndarray:
    """|c| over the last axis (2 or 3 components)."""
    n = np.hypot(c[..., 0], c[..., 1])
    return n if c.shape[-1] == 2 else np.hypot(n, c[..., 2])


def first_contact(p0: np.ndarray, d: np.ndarray, radius: float) -> np.ndarray:
    """The smallest s in [0, 1] with |p0 + s d| <= radius, NaN where there is none."""
    a = (d * d).sum(-1)
    b = 2.0 * (p0 * d).sum(-1)
    c = (p0 * p0).sum(-1) - radius * radius
    out = np.full(a.shape, np.nan)
    out[c <= 0] = 0.0  # already in contact at the step's start
    disc = b * b - 4 * a * c
    ok = (c > 0) & (a > 0) & (disc >= 0)
    root = np.where(ok, (-b - np.sqrt(np.where(ok, disc, 0.0))) / (2 * np.where(ok, a, 1.0)), np.nan)
    hit = ok & (root >= 0) & (root <= 1)
    out[hit] = root[hit]
    return out


@dataclass
class Approaches:
    """For each candidate pair (i < j) of a period: the closest approach (m) and the first contact
    time (s; NaN: none)."""

    i: np.ndarray
    j: np.ndarray
    closest_m: np.ndarray
    contact_s: np.ndarray


def closest_approaches(paths: np.ndarray, t0: float, dt: float, contact_m: float, watch_m: float) -> Approaches:
    """Every pair of agents that comes within ``watch_m`` of another over the period (paths: (n,
    k + 1, 2), step dt from t0), with its closest approach and its first contact within
    ``contact_m`` (the sum of the two bodies' radii)."""
    n, kp1, _ = paths.shape
    empty = Approaches(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros(0))
    if n < 2:
        return empty
    reach = _norm(paths - paths[:, :1]).max()  # farthest any agent goes
    pairs = cKDTree(paths[:, 0]).query_pairs(max(watch_m, contact_m) + 2.0 * reach, output_type="ndarray")
    if not len(pairs):
        return empty
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    i, j = pairs[:, 0], pairs[:, 1]
    rel = paths[i] - paths[j]  # (P, k + 1, 2)
    p0, d = rel[:, :-1], rel[:, 1:] - rel[:, :-1]
    _, dist = segment_closest(p0, d)
    closest = dist.min(axis=1)
    s = first_contact(p0, d, contact_m)  # (P, k)
    any_hit = ~np.isnan(s).all(axis=1)
    first_step = np.where(any_hit, np.argmax(~np.isnan(s), axis=1), 0)
    contact = np.full(len(i), np.nan)
    rows = np.nonzero(any_hit)[0]
    contact[rows] = t0 + (first_step[rows] + s[rows, first_step[rows]]) * dt
    keep = closest <= max(watch_m, contact_m)
    return Approaches(i[keep], j[keep], closest[keep], contact[keep])
