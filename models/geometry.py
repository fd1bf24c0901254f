"""Jamming geometry: which agents are inside an area, which links touch one.

Pure numpy, no I/O, no state. Every area is a closed set: its boundary
belongs to it, so a point on an edge is inside and a segment that only grazes
a corner or runs along an edge touches the area (as in the authors'
``lineCrossesSquare``, which counts collinear contact).

A link i-j is jammed when its segment touches an area: an endpoint inside, or
the segment crossing, grazing or lying along the boundary, or lying wholly
inside. ``segments_touch`` answers that for whole arrays of segments at once
(all pairs of a swarm: pass ``P[:, None]`` and ``P[None, :]``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Rect",
    "Disc",
    "Polygon",
    "Prism",
    "z_interval",
    "inside_any",
    "touch_any",
    "pair_touch_matrix",
    "jam_factors",
]


def _xy(a) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(a, dtype=float)
    return a[..., 0], a[..., 1]


@dataclass(frozen=True)
class Rect:
    """Axis-aligned rectangle [xmin, xmax] x [ymin, ymax] in metres (closed)."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    def bbox(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounding box (xmin, ymin, xmax, ymax)."""
        return (self.xmin, self.ymin, self.xmax, self.ymax)

    def shifted(self, dx: float, dy: float) -> Rect:
        return Rect(self.xmin + dx, self.ymin + dy, self.xmax + dx, self.ymax + dy)

    def contains(self, pts) -> np.ndarray:
        """Boolean array: points (..., 2) inside or on the boundary."""
        x, y = _xy(pts)
        return (x >= self.xmin) & (x <= self.xmax) & (y >= self.ymin) & (y <= self.ymax)

    def segments_touch(self, p, q) -> np.ndarray:
        """Boolean array: segments p->q (broadcast, (..., 2)) touch the rectangle.

        Liang-Barsky clipping on the closed box: the segment's parameter
        interval [0, 1] is cut by each slab; it touches iff something is left.
        Written with plain broadcasting (no broadcast_arrays) because the
        medium calls it once per transmission.
        """
        px, py = _xy(p)
        qx, qy = _xy(q)
        t0 = 0.0
        t1 = 1.0
        ok = True
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for s, e, lo, hi in ((px, qx, self.xmin, self.xmax), (py, qy, self.ymin, self.ymax)):
                d = e - s
                flat = d == 0.0
                # A segment parallel to this slab is either within it for all t or never.
                ok = ok & (~flat | ((s >= lo) & (s <= hi)))
                ta = (lo - s) / d
                tb = (hi - s) / d
                t0 = np.maximum(t0, np.where(flat, -np.inf, np.minimum(ta, tb)))
                t1 = np.minimum(t1, np.where(flat, np.inf, np.maximum(ta, tb)))
        return ok & (t0 <= t1)

    def touch_and_inside(self, px, py, qx, qy) -> tuple[np.ndarray, np.ndarray]:
        """(``segments_touch``, an end inside) of the segments (px, py) -> (qx, qy), given as 1-D
        coordinate arrays of one length: the same comparisons and the same clipping arithmetic
        as ``segments_touch`` and ``contains``, so the same booleans, with both axes in one
        (2, k) array (half the numpy calls: the medium tests every beacon window's links). Above
        ``FUSED_MAX`` segments the two tests apart (the (2, k) copies then cost more than the
        calls they save: 14,000 segments took 1.3-2.1 ms fused against 0.8-1.8 ms apart, 42 took
        46 us against 60; the 1000-agent swarm's batches near its area are 700 links at the
        median, 2011 at most)."""
        if len(px) > FUSED_MAX:
            return _touch_and_inside(self, px, py, qx, qy)
        lo = np.array([[self.xmin], [self.ymin]])
        hi = np.array([[self.xmax], [self.ymax]])
        s = np.stack([px, py])
        e = np.stack([qx, qy])
        d = e - s
        flat = d == 0.0
        s_in = (s >= lo) & (s <= hi)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            ta = (lo - s) / d
            tb = (hi - s) / d
        enter = np.minimum(ta, tb)
        leave = np.maximum(ta, tb)
        enter[flat] = -np.inf  # a segment parallel to a slab: within it for all t (``ok``) or never
        leave[flat] = np.inf
        ok = (~flat | s_in).all(axis=0)
        touch = ok & (np.maximum(enter.max(axis=0), 0.0) <= np.minimum(leave.min(axis=0), 1.0))
        return touch, s_in.all(axis=0) | ((e >= lo) & (e <= hi)).all(axis=0)


#: the most segments ``Rect.touch_and_inside`` tests in one (2, k) array
FUSED_MAX = 4096


def _touch_and_inside(area, px, py, qx, qy) -> tuple[np.ndarray, np.ndarray]:
    """``touch_and_inside`` of an area without a faster one of its own."""
    p, q = np.stack([px, py], -1), np.stack([qx, qy], -1)
    return area.segments_touch(p, q), area.contains(q) | area.contains(p)


@dataclass(frozen=True)
class Disc:
    """Closed disc of centre (cx, cy) and radius in metres."""

    cx: float
    cy: float
    radius: float

    def bbox(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounding box (xmin, ymin, xmax, ymax)."""
        return (self.cx - self.radius, self.cy - self.radius, self.cx + self.radius, self.cy + self.radius)

    def shifted(self, dx: float, dy: float) -> Disc:
        return Disc(self.cx + dx, self.cy + dy, self.radius)

    def contains(self, pts) -> np.ndarray:
        x, y = _xy(pts)
        return (x - self.cx) ** 2 + (y - self.cy) ** 2 <= self.radius**2

    def segments_touch(self, p, q) -> np.ndarray:
        """Segments p->q whose closest point to the centre is within the radius."""
        px, py = _xy(p)
        qx, qy = _xy(q)
        px, py, qx, qy = np.broadcast_arrays(px, py, qx, qy)
        dx, dy = qx - px, qy - py
        dd = dx * dx + dy * dy
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((self.cx - px) * dx + (self.cy - py) * dy) / dd
        t = np.clip(np.where(dd == 0.0, 0.0, t), 0.0, 1.0)
        ex = px + t * dx - self.cx
        ey = py + t * dy - self.cy
        return ex * ex + ey * ey <= self.radius**2

    touch_and_inside = _touch_and_inside


def _orient(ax, ay, bx, by, cx, cy):
    """Sign of the cross product (b - a) x (c - a): +1 left turn, -1 right, 0 collinear."""
    return np.sign((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))


def _on_box(ax, ay, bx, by, cx, cy):
    """c lies in the bounding box of segment a-b (used once collinearity is known)."""
    return (
        (cx >= np.minimum(ax, bx))
        & (cx <= np.maximum(ax, bx))
        & (cy >= np.minimum(ay, by))
        & (cy <= np.maximum(ay, by))
    )


def _segments_intersect(ax, ay, bx, by, cx, cy, dx, dy):
    """Closed segments a-b and c-d share a point (collinear overlap included)."""
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)
    return (
        proper
        | ((o1 == 0) & _on_box(ax, ay, bx, by, cx, cy))
        | ((o2 == 0) & _on_box(ax, ay, bx, by, dx, dy))
        | ((o3 == 0) & _on_box(cx, cy, dx, dy, ax, ay))
        | ((o4 == 0) & _on_box(cx, cy, dx, dy, bx, by))
    )


@dataclass(frozen=True)
class Polygon:
    """Closed simple polygon given by its vertices (k, 2) in metres, in order."""

    vertices: tuple[tuple[float, float], ...]

    def _edges(self):
        v = np.asarray(self.vertices, dtype=float)
        w = np.roll(v, -1, axis=0)
        return v[:, 0], v[:, 1], w[:, 0], w[:, 1]

    def bbox(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounding box (xmin, ymin, xmax, ymax)."""
        v = np.asarray(self.vertices, float)
        return (float(v[:, 0].min()), float(v[:, 1].min()), float(v[:, 0].max()), float(v[:, 1].max()))

    def shifted(self, dx: float, dy: float) -> Polygon:
        return Polygon(tuple((x + dx, y + dy) for x, y in self.vertices))

    def contains(self, pts) -> np.ndarray:
        """Even-odd rule, with points on an edge counted as inside."""
        x, y = _xy(pts)
        x = x[..., None]
        y = y[..., None]
        ax, ay, bx, by = self._edges()
        on_edge = ((_orient(ax, ay, bx, by, x, y) == 0) & _on_box(ax, ay, bx, by, x, y)).any(-1)
        straddle = (ay > y) != (by > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xcross = ax + (y - ay) * (bx - ax) / (by - ay)
        crossings = (straddle & (x < xcross)).sum(-1)
        return on_edge | (crossings % 2 == 1)

    def segments_touch(self, p, q) -> np.ndarray:
        px, py = _xy(p)
        qx, qy = _xy(q)
        px, py, qx, qy = np.broadcast_arrays(px, py, qx, qy)
        ax, ay, bx, by = self._edges()
        hit = _segments_intersect(
            px[..., None], py[..., None], qx[..., None], qy[..., None], ax, ay, bx, by
        ).any(-1)
        pp = np.stack([px, py], -1)
        qq = np.stack([qx, qy], -1)
        # No edge crossed: the segment is wholly inside or wholly outside.
        return hit | self.contains(pp) | self.contains(qq)

    touch_and_inside = _touch_and_inside


def z_interval(zp, zq, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """(s0, s1): the part [s0, s1] of each segment p + s (q - p), s in [0, 1], whose altitude
    zp + s (zq - zp) lies in [lo, hi] (closed); s0 > s1 where none does."""
    zp, zq = np.broadcast_arrays(np.asarray(zp, float), np.asarray(zq, float))
    dz = zq - zp
    flat = dz == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        sa, sb = (lo - zp) / dz, (hi - zp) / dz
    inside = (zp >= lo) & (zp <= hi)
    s0 = np.where(flat, np.where(inside, 0.0, 1.0), np.maximum(0.0, np.minimum(sa, sb)))
    s1 = np.where(flat, np.where(inside, 1.0, 0.0), np.minimum(1.0, np.maximum(sa, sb)))
    s0 = np.where(flat & ~inside, 1.0, s0)
    s1 = np.where(flat & ~inside, -1.0, s1)
    return s0, s1


@dataclass(frozen=True)
class Prism:
    """An area between two altitudes (``z_range_m``): a vertical prism over ``base`` (a Rect, Disc
    or Polygon), closed. A point is inside when it is over the base and its altitude is in
    [z_lo, z_hi]; a 3-D segment touches it when the part of the segment inside the altitude band
    (``z_interval``) touches the base. Every test needs the altitudes of the points."""

    base: Rect | Disc | Polygon
    z_lo: float
    z_hi: float

    def bbox(self) -> tuple[float, float, float, float]:
        return self.base.bbox()

    def shifted(self, dx: float, dy: float) -> Prism:
        return Prism(self.base.shifted(dx, dy), self.z_lo, self.z_hi)

    @staticmethod
    def _need(z):
        if z is None:
            raise ValueError("a jamming area with z_range_m needs the agents' altitudes")

    def contains(self, pts, z=None) -> np.ndarray:
        self._need(z)
        z = np.asarray(z, float)
        return self.base.contains(pts) & (z >= self.z_lo) & (z <= self.z_hi)

    def segments_touch(self, p, q, zp=None, zq=None) -> np.ndarray:
        self._need(zp)
        p, q = np.asarray(p, float), np.asarray(q, float)
        s0, s1 = z_interval(zp, zq, self.z_lo, self.z_hi)
        a = p + np.clip(s0, 0, 1)[..., None] * (q - p)
        b = p + np.clip(s1, 0, 1)[..., None] * (q - p)
        return (s0 <= s1) & self.base.segments_touch(a, b)

    def touch_and_inside(self, px, py, qx, qy, zp=None, zq=None) -> tuple[np.ndarray, np.ndarray]:
        self._need(zp)
        p, q = np.stack([px, py], -1), np.stack([qx, qy], -1)
        touch = self.segments_touch(p, q, zp, zq)
        return touch, self.contains(p, zp) | self.contains(q, zq)


Area = Rect | Disc | Polygon | Prism


def inside_any(areas: Sequence[Area], pts, z=None) -> np.ndarray:
    """Boolean (...,): each point inside at least one area (``z``: the points' altitudes, needed by
    prisms only)."""
    pts = np.asarray(pts, dtype=float)
    out = np.zeros(pts.shape[:-1], dtype=bool)
    for area in areas:
        out |= area.contains(pts, z) if isinstance(area, Prism) else area.contains(pts)
    return out


def touch_any(areas: Sequence[Area], p, q, zp=None, zq=None) -> np.ndarray:
    """Boolean (broadcast shape): each segment p->q touches at least one area (``zp``, ``zq``: the
    ends' altitudes, needed by prisms only)."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    out = np.zeros(np.broadcast_shapes(p.shape, q.shape)[:-1], dtype=bool)
    for area in areas:
        out |= area.segments_touch(p, q, zp, zq) if isinstance(area, Prism) else area.segments_touch(p, q)
    return out


def pair_touch_matrix(areas: Sequence[Area], positions) -> np.ndarray:
    """(n, n) symmetric boolean: link i-j touches an area (diagonal: i inside)."""
    q = np.asarray(positions, dtype=float)
    return touch_any(areas, q[:, None, :], q[None, :, :])


def jam_factors(jammed, a_factor: float = 0.5, g_factor: float = 0.5):
    """Multipliers (a_mult, g_mult) for a and g: a_factor/g_factor where jammed, else 1.

    The authors' code halves both (phi x 0.25), so a jammed link has a <= 0.5.
    """
    jammed = np.asarray(jammed, dtype=bool)
    return np.where(jammed, a_factor, 1.0), np.where(jammed, g_factor, 1.0)
