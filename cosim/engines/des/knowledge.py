"""Jam knowledge: the points detected so far, and which agent knows which.

A registry of detected points (id = detection order), and per agent the ids
it knows in learning order (``known``: a beacon carries a count into this
append-only list). Per (agent, point) arrays: ``rank`` (position in the
agent's list, -1 unknown; ties in distance go to the earliest learned) and
``hops`` (0: its own detection, -1 unknown). Points given in the config are
known to everyone from the start, ahead of the registry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import chain

import numpy as np
from scipy.spatial import cKDTree

from cosim.engines.des.events import one_by_one

__all__ = ["JamPoint", "JamKnowledge"]


@dataclass
class JamPoint:
    x: float
    y: float
    t_detected: float
    detector: int


class JamKnowledge:
    """Who knows which jam point. ``event`` is the recorder's event sink, ``events(kind, rows)``
    its sink for many rows at once (by default ``event`` for each), and ``position(i, t)``
    where agent i is (the ``jam_learned`` events carry it)."""

    def __init__(self, n: int, config_points, reach_m: float, event: Callable, position: Callable,
                 ttl_s: float | None = None, events: Callable | None = None):
        self.n = n
        self.ttl = np.inf if ttl_s is None else float(ttl_s)  # points older than this are ignored
        self.event = event
        self.events = events or one_by_one(event)
        self.position = position
        self.reach_m = reach_m
        self.config_xy = np.asarray(config_points, dtype=float).reshape(-1, 2)
        self._config_set = {(float(x), float(y)) for x, y in self.config_xy}
        self.k0 = len(self.config_xy)
        self.points: list[JamPoint] = []
        self._xy = np.zeros((16, 2))  # registry positions, first len(points) rows
        self._ids_at: dict[tuple[float, float], list[int]] = {}  # registry ids by exact position
        self.known: list[list[int]] = [[] for _ in range(n)]
        # the same lists as rows of one array (row i's first len(known[i]) entries; columns grown by
        # doubling), so that many agents' slices can be gathered in one call
        self._known_rows = np.zeros((n, 16), dtype=np.int32)
        self.known_len = np.zeros(n, dtype=np.int64)  # len(known[i]), kept as an array
        self.hops = np.full((n, 16), -1, dtype=np.int32)
        self.rank = np.full((n, self.k0 + 16), -1, dtype=np.int32)
        self.rank[:, : self.k0] = np.arange(self.k0)
        self._tree = None
        self._grow_hooks: list[Callable[[int], None]] = []

    # ------------------------------------------------------------ registry
    def add_point(self, x: float, y: float, t: float, detector: int) -> int:
        """Register a newly detected point; returns its id (nobody knows it yet)."""
        pid = len(self.points)
        self.points.append(JamPoint(x, y, t, detector))
        if pid >= len(self._xy):
            self._xy = np.vstack([self._xy, np.zeros_like(self._xy)])
        self._xy[pid] = x, y
        self._ids_at.setdefault((x, y), []).append(pid)
        self._column(pid)
        self._tree = None
        return pid

    def ids_at(self, x: float, y: float) -> list[int]:
        return self._ids_at.get((x, y), [])

    def on_grow(self, hook: Callable[[int], None]) -> None:
        """Call ``hook(columns)`` when the per-point arrays grow (for a sharing rule's own arrays)."""
        self._grow_hooks.append(hook)

    def _column(self, pid: int) -> int:
        """The rank column of registry point pid; the per-point arrays grow on demand."""
        col = self.k0 + pid
        if col >= self.rank.shape[1]:
            self.rank = _grown(self.rank, 2 * col + 16, -1)
        if pid >= self.hops.shape[1]:
            cols = 2 * pid + 16
            self.hops = _grown(self.hops, cols, -1)
            for hook in self._grow_hooks:
                hook(cols)
        return col

    # ------------------------------------------------------------ per agent
    def knows_at(self, i: int, x: float, y: float, t: float = 0.0) -> bool:
        """Agent i knows a jam point at exactly (x, y) that has not expired by t."""
        if (x, y) in self._config_set and t < self.ttl:
            return True
        return any(self.rank[i, self.k0 + pid] >= 0 and t - self.points[pid].t_detected < self.ttl
                   for pid in self._ids_at.get((x, y), ()))

    def n_known(self, i: int) -> int:
        return self.k0 + len(self.known[i])

    def known_counts(self) -> np.ndarray:
        return self.k0 + self.known_len

    def add_known(self, agents, pid: int, hops: int) -> None:
        """``agents`` now know registry point pid, at the end of their lists, over ``hops`` hops."""
        col = self._column(pid)
        for i in np.atleast_1d(agents).tolist():
            self.known[i].append(pid)
            self.known_len[i] += 1
            self.rank[i, col] = self.k0 + len(self.known[i]) - 1
            self.hops[i, pid] = hops
            self._mirror(i, [pid])

    def known_array(self, i: int) -> np.ndarray:
        """Agent i's list of known registry points as an int32 array (a view: read only, and only
        until the agent's next learning)."""
        return self._known_rows[i, : len(self.known[i])]

    def known_rows(self) -> np.ndarray:
        """Every agent's list as the first ``known_len[i]`` entries of row i (read only, and only
        until the next learning)."""
        return self._known_rows

    def _rows_for(self, length: int) -> np.ndarray:
        """The array of lists, with room for a list of ``length`` (columns grown by doubling)."""
        rows = self._known_rows
        if rows.shape[1] < length:
            grown = np.zeros((rows.shape[0], max(2 * rows.shape[1], length)), np.int32)
            grown[:, : rows.shape[1]] = rows
            self._known_rows = rows = grown
        return rows

    def _mirror(self, i: int, pids: list[int]) -> None:
        """Append pids to agent i's array copy of its list (after the list itself)."""
        end = len(self.known[i])
        self._rows_for(end)[i, end - len(pids): end] = pids

    def learn(self, i: int, pid: int, t: float, peer: int, hops: int) -> bool:
        """Agent i learns point pid at time t from ``peer`` after ``hops`` hops (False: known)."""
        if self.hops[i, pid] >= 0:
            return False
        self.learn_many(i, [pid], t, peer, [hops])
        return True

    def learn_many(self, i: int, pids: list[int], t: float, peer: int, hops: list[int]) -> None:
        """``learn(i, pid, t, peer, hop)`` for each (pid, hop) in order: distinct points that i does
        not know yet (one beacon's carried points), with the same lists, arrays and events."""
        if not pids:
            return
        self._column(max(pids))  # the per-point arrays already hold every registered point
        known = self.known[i]
        base = self.k0 + len(known)
        known.extend(pids)
        self._mirror(i, pids)
        self.known_len[i] += len(pids)
        idx = np.asarray(pids, dtype=np.int64)
        self.rank[i, self.k0 + idx] = base + np.arange(len(pids))
        self.hops[i, idx] = hops
        q = self.position(i, t)
        x, y = float(q[0]), float(q[1])
        points = self.points
        self.events("jam_learned", [(t, i, "jam_learned", x, y, p.x, p.y, peer, hop, t - p.t_detected, None)
                                    for p, hop in zip(map(points.__getitem__, pids), hops)])

    def learn_batch(self, agents: np.ndarray, cut: np.ndarray, pids: np.ndarray, ts: np.ndarray,
                    peers: np.ndarray, hops: np.ndarray) -> None:
        """``learn_many(agents[k], pids[cut[k]:cut[k + 1]], ts[k], peers[k], hops[...])`` for each
        k in order, at once (``cut``: the start of each call's points, and their total at the end):
        the same lists, arrays and events, the events in one call to the sink. An agent may come in
        several calls; each call's points are distinct and unknown to its agent, and no two calls
        of an agent share one."""
        if not len(pids):
            return
        self._column(int(pids.max()))
        cnt = np.diff(cut)
        who = np.repeat(agents, cnt)
        # each point's place in its agent's list: after the list as it was, in call order
        o = np.argsort(who, kind="stable")
        sw = who[o]
        start = np.concatenate(([0], np.flatnonzero(sw[1:] != sw[:-1]) + 1))
        within = np.arange(len(sw)) - np.repeat(start, np.diff(np.append(start, len(sw))))
        place = np.empty(len(who), np.int64)
        place[o] = self.known_len[sw] + within
        self._rows_for(int(place.max()) + 1)[who, place] = pids
        self.rank[who, self.k0 + pids] = self.k0 + place
        self.hops[who, pids] = hops
        np.add.at(self.known_len, agents, cnt)
        plist, hlist, points = pids.tolist(), hops.tolist(), self.points
        out = []
        for i, a, b, t, peer in zip(agents.tolist(), cut[:-1].tolist(), cut[1:].tolist(), ts.tolist(), peers.tolist()):
            self.known[i].extend(plist[a:b])
            q = self.position(i, t)
            x, y = float(q[0]), float(q[1])
            out.extend((t, i, "jam_learned", x, y, p.x, p.y, peer, hop, t - p.t_detected, None)
                       for p, hop in zip(map(points.__getitem__, plist[a:b]), hlist[a:b]))
        self.events("jam_learned", out)

    def nearest(self, q: np.ndarray, t: float = 0.0):
        """Each agent's nearest known jam point not expired by t (first in its list on ties) and
        the distance.

        Only points within ``reach_m`` (the reach of the avoidance and edge terms) can
        change the movement term, so a k-d tree over every point finds those; an agent
        with none gets its own position and d_0 = inf, for which f2 = f3 = 0 exactly as
        for a farther point.

        Most agents are answered by the tree's two nearest points: when the nearest is known,
        not expired, clearly inside the reach and clearly nearer than the second (by more than
        a relative 1e-9, far above the rounding by which the tree's distance and ``hypot``
        can differ), no other point can be nearer or tie, and when the nearest is clearly out
        of reach no point is within it. Every other agent (a tie, a nearest it does not know,
        one at the edge of the reach) goes through ``_nearest_in_reach``, which looks at every
        point within reach; both give the same positions and distances
        (tests/unit/engines/des/test_sharing.py).
        """
        n = self.n
        near = q.copy()
        d0 = np.full(n, np.inf)
        if self.k0 + len(self.points) == 0:
            return near, d0
        if self._tree is None:
            self._pts_xy = np.vstack([self.config_xy, self._xy[: len(self.points)]])
            # detection times by point column: the config's points at 0, the registry's as detected
            self._pts_born = np.concatenate([np.zeros(self.k0), [p.t_detected for p in self.points]])
            self._tree = cKDTree(self._pts_xy)
        pts = self._pts_xy
        m = len(pts)
        if m < 2:
            return self._nearest_in_reach(np.arange(n), q, t, near, d0)
        r, tol = self.reach_m, 1e-9
        # (bounded: a point past the bound is not looked for; a missing one has index m, distance inf)
        dk, ik = self._tree.query(q, k=2, distance_upper_bound=r * (1 + 2 * tol))
        i1, i2 = np.minimum(ik[:, 0], m - 1), np.minimum(ik[:, 1], m - 1)
        h1 = np.hypot(q[:, 0] - pts[i1, 0], q[:, 1] - pts[i1, 1])  # as _nearest_in_reach computes it
        h2 = np.where(ik[:, 1] < m, np.hypot(q[:, 0] - pts[i2, 0], q[:, 1] - pts[i2, 1]), np.inf)
        ok = self.rank[np.arange(n), i1] >= 0
        if self.ttl < np.inf:
            ok &= t - self._pts_born[i1] < self.ttl
        clear = ok & (dk[:, 0] < r * (1 - tol)) & (h2 > h1 * (1 + tol))
        out = dk[:, 0] > r * (1 + tol)  # nothing within reach: own position, inf (already set)
        near[clear] = pts[i1[clear]]
        d0[clear] = h1[clear]
        rest = np.flatnonzero(~clear & ~out)
        if len(rest):
            self._nearest_in_reach(rest, q, t, near, d0)
        return near, d0

    def _nearest_in_reach(self, agents: np.ndarray, q: np.ndarray, t: float, near: np.ndarray,
                          d0: np.ndarray):
        """``nearest`` for ``agents`` from every point within reach of each (written into near and
        d0, which are returned)."""
        pts = self._pts_xy
        lists = self._tree.query_ball_point(q[agents], self.reach_m)
        lens = np.fromiter(map(len, lists), dtype=np.int64, count=len(agents))
        if not lens.sum():
            return near, d0
        ag = np.repeat(agents, lens)
        pk = np.fromiter(chain.from_iterable(lists), dtype=np.int64, count=int(lens.sum()))
        rk = self.rank[ag, pk]
        keep = rk >= 0
        if self.ttl < np.inf:
            keep &= t - self._pts_born[pk] < self.ttl
        ag, pk, rk = ag[keep], pk[keep], rk[keep]
        if not len(ag):
            return near, d0
        d = np.hypot(q[ag, 0] - pts[pk, 0], q[ag, 1] - pts[pk, 1])
        order = np.lexsort((rk, d, ag))
        ag, pk, d = ag[order], pk[order], d[order]
        first = np.unique(ag, return_index=True)[1]
        near[ag[first]] = pts[pk[first]]
        d0[ag[first]] = d[first]
        return near, d0


def _grown(a: np.ndarray, cols: int, fill) -> np.ndarray:
    """``a`` with its columns extended to ``cols``, the new ones set to ``fill``."""
    out = np.full((a.shape[0], cols), fill, dtype=a.dtype)
    out[:, : a.shape[1]] = a
    return out
