"""The ``des`` engine: the paper's controller, but every agent knows only what its radio received.

SimPy processes: one control process ticking every agent at each control instant,
one radio process sending every agent's beacons (every beacon period, first at a
random phase from the run's seed), one sampler writing agents/metrics rows, one
topology process rebuilding the candidate graph (random-waypoint runs have one
mobility process per agent instead of the control process). Between control
ticks an agent follows its held displacement exactly, so the medium can ask
where anyone is at any instant.

The radio process handles the beacons that fall before the next other event
in SimPy's queue as one window (``DesEngine.radio``, ``Medium.beacon_window``):
the same results, bit for bit, as one SimPy event per beacon
(``DesEngine.beacon``, kept as the reference and selected by
``DesEngine.batch_beacons = False``), with numpy calls per window instead of
per beacon.

The medium (``Medium``) owns loss, jamming and delay. At each transmission it
computes, for every candidate receiver at once (numpy), the distance, a(r),
the jamming factor (a x a_factor for a link touching an area, 0 to or from an
agent inside one), draws one Bernoulli each, and gives every delivered packet
a delay (latency + airtime + distance / c + jitter).

Why beacons create no SimPy events of their own: a delivered beacon is written
into the receiver's *pending* slot for that sender with its arrival time, and
becomes part of the neighbour table the first time the receiver reads its
table at or after that time (``Tables.promote``, called before every control
tick, transmission and sample). This is exact as long as a beacon arrives
before the same sender's next one, which the config validation guarantees,
and it keeps the per-delivery cost to a few numpy element writes. Flooded jam
reports, which must be relayed the moment they arrive, are SimPy events.

Ordering of simultaneous events (SimPy orders by time, then priority, then
insertion): topology rebuild, then transmissions and arrivals, then samples
(so a sample shows the tables the controllers are about to use), then
control ticks, then commits to the oracle jam list. So with an ideal
channel and beacons at the control instants, every control tick at t sees
the beacons sent at t, exactly as the lockstep engine's synchronous update
sees the positions at t (docs/architecture.md, "time lines").
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
import simpy
from scipy.spatial import cKDTree

from models.channel import link_quality, near_field, reception_probability, rho_printed
from models.controllers import movement_to
from models.geometry import Disc, Rect, inside_any, touch_any

from .config import SPEED_OF_LIGHT_MPS, RunConfig
from .recorder import Recorder
from .scenario import Scenario

__all__ = ["run_des", "DesEngine"]

P_TOPOLOGY, P_RADIO, P_SAMPLE, P_CONTROL, P_COMMIT = -1, 0, 1, 2, 3


@dataclass
class JamPoint:
    x: float
    y: float
    t_detected: float
    detector: int


class Motion:
    """Held displacements: agent i is at q0[i] + disp[i] (t - t0[i]) / h."""

    def __init__(self, q: np.ndarray, h: float):
        self.q0 = q.astype(float).copy()
        self.disp = np.zeros_like(self.q0)
        self.t0 = np.zeros(len(q))
        self.h = h

    def positions(self, t: float, idx=None) -> np.ndarray:
        if idx is None:
            return self.q0 + self.disp * ((t - self.t0) / self.h)[:, None]
        return self.q0[idx] + self.disp[idx] * ((t - self.t0[idx]) / self.h)[:, None]

    def position(self, i: int, t: float) -> np.ndarray:
        return self.q0[i] + self.disp[i] * ((t - self.t0[i]) / self.h)

    def hold(self, i: int, t: float, step: np.ndarray) -> None:
        """From time t, move by ``step`` over the next control period."""
        self.q0[i] = self.position(i, t)
        self.t0[i] = t
        self.disp[i] = step

    def hold_many(self, idx: np.ndarray, t: float, steps: np.ndarray) -> None:
        """``hold`` for several agents at once (same arithmetic, element by element)."""
        self.q0[idx] = self.positions(t, idx)
        self.t0[idx] = t
        self.disp[idx] = steps

    def speeds(self) -> np.ndarray:
        return np.hypot(self.disp[:, 0], self.disp[:, 1]) / self.h


class Tables:
    """Every agent's neighbour table as dense (n, n) arrays: row = receiver, column = sender.

    ``c`` holds the current entry of each link (what the controller uses),
    ``p`` the one pending beacon per link that has been delivered but not yet
    arrived; both packed as (n, n, k) so that moving entries is one array
    operation (the named attributes are views into them).

    Every write goes through ``set_c`` / ``set_p``, which remember the links
    written, so that finding the arrived pending beacons (``due``) and the
    valid entries (``valid``) costs in proportion to the links in use, not to
    n^2: both keep a sorted list of link keys (row x n + column) that can
    still qualify, and return their links in row-major order, as
    ``np.nonzero`` over the dense arrays would.
    """

    C_FIELDS = ("rx", "tx", "x", "y", "vx", "vy", "jam")

    def __init__(self, n: int):
        # Entries are read only for listed links (``valid``), so the never-written ones need no
        # sentinel and the array's pages stay untouched until used (np.zeros is lazy).
        self.c = np.zeros((n, n, 7))
        self.p = np.zeros((n, n, 8))  # the C_FIELDS, then the known-jam count carried (piggyback)
        self.p[..., 0] = np.inf
        for k, name in enumerate(self.C_FIELDS):
            setattr(self, f"c_{name}", self.c[..., k])
            setattr(self, f"p_{name}", self.p[..., k])
        self.p_cnt = self.p[..., 7]
        # piggyback: how many of sender j's known points receiver i has already looked at
        self.seen = np.zeros((n, n), dtype=np.int64)
        self.n = n
        # per table: the sorted keys listed, a flag per link that is listed (or about to be),
        # and the keys written since the last look that were not listed yet
        self._keys = {"c": np.zeros(0, np.int64), "p": np.zeros(0, np.int64)}
        self._listed = {"c": np.zeros((n, n), bool), "p": np.zeros((n, n), bool)}
        self._new: dict[str, list] = {"c": [], "p": []}

    def _note(self, which: str, r: np.ndarray, c) -> None:
        listed = self._listed[which]
        fresh = ~listed[r, c]
        if fresh.any():
            r = r[fresh]
            c = c[fresh] if np.ndim(c) else c
            listed[r, c] = True
            self._new[which].append(r * self.n + c)

    def set_c(self, r: np.ndarray, c, values) -> None:
        self.c[r, c] = values
        self._note("c", r, c)

    def set_p(self, r: np.ndarray, c, block) -> None:
        self.p[r, c] = block
        self._note("p", r, c)

    def move_pending(self, r: np.ndarray, c: np.ndarray) -> None:
        self.set_c(r, c, self.p[r, c, :7])
        self.p_rx[r, c] = np.inf

    def _links(self, which: str):
        new = self._new[which]
        if new:
            self._keys[which] = np.sort(np.concatenate([self._keys[which], *new]))
            self._new[which] = []
        keys = self._keys[which]
        return keys, keys // self.n, keys % self.n

    def _keep(self, which: str, keys, r, c, keep) -> None:
        self._keys[which] = keys[keep]
        drop = ~keep
        self._listed[which][r[drop], c[drop]] = False

    def due(self, t: float):
        """(rows, cols) of the pending beacons that have arrived by t, row-major."""
        keys, r, c = self._links("p")
        rx = self.p_rx[r, c]
        due = rx <= t
        self._keep("p", keys, r, c, ~due & (rx < np.inf))  # still pending
        return r[due], c[due]

    def valid(self, t: float, timeout: float):
        """(rows, cols) of the entries younger than timeout at t, row-major (times only grow:
        an entry too old now stays too old until it is written again)."""
        keys, r, c = self._links("c")
        ok = (t - self.c_rx[r, c] < timeout) & (r != c)
        self._keep("c", keys, r, c, ok)
        return r[ok], c[ok]


class DesEngine:
    """One co-simulation run. ``run()`` returns the simulated time reached."""

    #: handle beacons a window at a time (``radio``); False: one SimPy event per beacon
    #: (``beacon``), the reference the batched path is tested against
    batch_beacons = True
    #: most (beacon, candidate) links in one window: bounds its arrays (about 40 of them)
    WINDOW_LINKS = 1 << 16

    def __init__(self, cfg: RunConfig, sc: Scenario, rec: Recorder):
        self.cfg, self.sc, self.rec = cfg, sc, rec
        self.n = n = cfg.n_agents
        self.h = cfg.time.control_period_s
        self.end = cfg.time.steps * self.h
        self.env = simpy.Environment()
        streams = np.random.SeedSequence(cfg.seed).spawn(5)
        # Named child streams, in this fixed order (docs/architecture.md, "randomness"):
        # phases, channel, delays, packet-log sampling, random-waypoint mobility.
        self.rng_phase = np.random.default_rng(streams[0])
        self.rng_channel = np.random.default_rng(streams[1])
        self.rng_delay = np.random.default_rng(streams[2])
        self.rng_log = np.random.default_rng(streams[3])
        self.rng_mobility = np.random.default_rng(streams[4])
        self.motion = Motion(sc.start_positions, self.h)
        self.tables = Tables(n)
        self.prev_step = np.zeros((n, 2))
        self.fs = np.zeros((3, n))
        self.isolated = np.zeros(n, bool)  # the isolation test fired at the last tick
        self.in_isolation = np.zeros(n, bool)  # isolated since the last reconnection
        self.had_neighbors = np.zeros(n, bool)
        self.seq = np.zeros(n, dtype=np.int64)
        self.pending_info = np.full(n, np.inf)
        # Jam knowledge: a registry of detected points; per agent the ids it knows, in learning order.
        self.points: list[JamPoint] = []
        self.known: list[list[int]] = [[] for _ in range(n)]
        # hops[i, pid]: hops over which agent i learned registry point pid (0: its own), -1 unknown
        self.hops = np.full((n, 16), -1, dtype=np.int32)
        self._base_xy = np.asarray(sc.known_jams, dtype=float).reshape(-1, 2)
        self._base_set = {(float(x), float(y)) for x, y in self._base_xy}
        self._xy = np.zeros((16, 2))  # registry positions, first len(points) rows
        self._pid_at: dict[tuple[float, float], list[int]] = {}  # registry ids by exact position
        # rank[i, k]: position of point k (config-known first, then the registry) in agent i's
        # list of known points, -1 if unknown; ties between equally near points go to the lowest
        self.rank = np.full((n, len(self._base_xy) + 16), -1, dtype=np.int32)
        self.rank[:, : len(self._base_xy)] = np.arange(len(self._base_xy))
        self._pts_tree = None
        self.announced = np.zeros(n, dtype=np.int64)  # piggyback: known points already logged as sent
        self.unsent: list[list[int]] = [[] for _ in range(n)]  # flood: own detections not yet reported
        self.oracle: list[int] = []
        self._oracle_pending: list[int] = []
        self.flood_seen = np.zeros((n, 16), dtype=bool)  # flood: agent i has handled a report of pid
        self.medium = Medium(self)
        self._phases = self.rng_phase.uniform(0.0, cfg.beacon.period_s, n)  # used when beacon.phase = "random"
        self.stop = self.env.event()
        self.t_reached = 0.0

    # ------------------------------------------------------------ helpers
    def at(self, t: float, priority: int) -> simpy.Event:
        """An event at absolute time t with the given priority (SimPy Timeout is always NORMAL)."""
        ev = simpy.Event(self.env)
        ev._ok = True
        ev._value = None
        self.env.schedule(ev, priority, max(0.0, t - self.env.now))
        return ev

    def knows_point_at(self, i: int, x: float, y: float) -> bool:
        """Agent i knows a jam point at exactly (x, y) (oracle: also one detected this instant)."""
        if (x, y) in self._base_set:
            return True
        k0 = len(self._base_xy)
        for pid in self._pid_at.get((x, y), ()):
            if self.rank[i, k0 + pid] >= 0 or pid in self._oracle_pending:
                return True
        return False

    def _rank_column(self, pid: int) -> int:
        """The rank column of registry point pid; the per-point arrays grow on demand."""
        col = len(self._base_xy) + pid
        if col >= self.rank.shape[1]:
            self.rank = _grown(self.rank, 2 * col + 16, -1)
        if pid >= self.hops.shape[1]:
            self.hops = _grown(self.hops, 2 * pid + 16, -1)
            self.flood_seen = _grown(self.flood_seen, 2 * pid + 16, False)
        return col

    def _know(self, agents, pid: int) -> None:
        """Record that ``agents`` now know registry point pid, at the end of their lists."""
        col = self._rank_column(pid)
        for i in np.atleast_1d(agents).tolist():
            self.rank[i, col] = self.n_known(i) - 1

    def n_known(self, i: int) -> int:
        extra = len(self.oracle) if self.cfg.sharing.mode == "oracle" else len(self.known[i])
        return len(self.sc.known_jams) + extra

    # ------------------------------------------------------------ knowledge
    def learn(self, i: int, pid: int, t: float, peer: int, hops: int) -> bool:
        """Agent i learns jam point pid at time t from ``peer`` after ``hops`` hops."""
        if self.hops[i, pid] >= 0:
            return False
        self.known[i].append(pid)
        self.hops[i, pid] = hops
        self._know(i, pid)
        p = self.points[pid]
        q = self.motion.position(i, t)
        self.rec.event(t, i, "jam_learned", float(q[0]), float(q[1]), jam=(p.x, p.y), peer=peer, hops=hops,
                       latency_s=t - p.t_detected)
        return True

    def promote(self, rows, t: float, cols=None) -> None:
        """Move arrived beacons into the tables and learn the jam points they carried.

        ``rows=None`` means every agent (cheaper than passing them all).
        """
        tb = self.tables
        if rows is None:
            r, c = tb.due(t)
        else:
            rows = np.atleast_1d(np.asarray(rows))
            if cols is None:
                r, c = np.nonzero(tb.p_rx[rows] <= t)
                r = rows[r]
            else:
                r = rows[tb.p_rx[rows, cols] <= t]
                c = np.full(len(r), cols)
        if not len(r):
            return
        if self.cfg.sharing.mode != "piggyback":  # nothing to learn: just move what has arrived
            tb.move_pending(r, c)
            return
        cnt = tb.p_cnt[r, c].astype(np.int64)
        t_rx = tb.p_rx[r, c].copy()
        tb.move_pending(r, c)
        # Only links carrying points the receiver has not looked at yet (the sender's list is
        # append-only, so a count says which) need the Python loop, earliest arrival first.
        new = np.nonzero(cnt > tb.seen[r, c])[0]
        if len(new) > 1:
            new = new[np.lexsort((c[new], t_rx[new]))]
        for k in new:
            i, j = int(r[k]), int(c[k])
            for pid in self.known[j][tb.seen[i, j]: cnt[k]]:
                if self.hops[i, pid] < 0:
                    self.learn(i, pid, float(t_rx[k]), j, int(self.hops[j, pid]) + 1)
            tb.seen[i, j] = cnt[k]

    def table_view(self, i: int, t: float):
        """Valid entries of agent i's table at t: (columns, positions (k, 2), jammed, ages)."""
        self.promote(None, t)
        ri, cj, x, y, jam, age = self.table_entries(t)
        m = ri == i
        return cj[m], np.stack([x[m], y[m]], -1), jam[m], age[m]

    def table_entries(self, t: float):
        """Valid entries of every table at t, row-major: (rows, cols, x, y, jammed, ages)."""
        tb = self.tables
        ri, cj = tb.valid(t, self.cfg.receiver.entry_timeout_s)
        x, y = tb.c_x[ri, cj], tb.c_y[ri, cj]
        if self.cfg.receiver.extrapolate:
            dt = t - tb.c_tx[ri, cj]
            x = x + tb.c_vx[ri, cj] * dt
            y = y + tb.c_vy[ri, cj] * dt
        return ri, cj, x, y, tb.c_jam[ri, cj] > 0, t - tb.c_rx[ri, cj]

    # ------------------------------------------------------------ processes
    def control_loop(self):
        """All agents' control ticks at k h, computed at once (DESIGN.md: no per-agent event on a
        global tick). Each agent uses only its own table, position and jam knowledge; the
        per-agent parts (events, holds, rebuilds) run in agent order, so the result is the same
        as one SimPy process per agent ticking in agent order."""
        for k in range(self.cfg.time.steps):
            t = k * self.h
            yield self.at(t, P_CONTROL)
            self.tick_all(t)

    def nearest_known(self, q: np.ndarray):
        """Each agent's nearest known jam point (first in its list on ties) and the distance.

        Only points within the reach of f2 and f3 (max(b_0, e_f)) can change the movement
        term, so a k-d tree over every point finds those; an agent with none gets d_0 = inf,
        for which f2 = f3 = 0 exactly as for a farther point.
        """
        n = self.n
        near = q.copy()
        d0 = np.full(n, np.inf)
        k0 = len(self._base_xy)
        total = k0 + len(self.points)
        if total == 0:
            return near, d0
        if self._pts_tree is None:
            self._pts_xy = np.vstack([self._base_xy, self._xy[: len(self.points)]])
            self._pts_tree = cKDTree(self._pts_xy)
        pts = self._pts_xy
        mp = self.sc.movement
        reach = max(mp.b_0, mp.e_f) * (1 + 1e-6) + 1e-6
        lists = self._pts_tree.query_ball_point(q, reach)
        lens = np.fromiter((len(x) for x in lists), dtype=np.int64, count=n)
        if not lens.sum():
            return near, d0
        ag = np.repeat(np.arange(n), lens)
        pk = np.fromiter((k for x in lists for k in x), dtype=np.int64, count=int(lens.sum()))
        rk = self.rank[ag, pk]
        keep = rk >= 0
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

    def tick_all(self, t: float) -> None:
        cfg, sc = self.cfg, self.sc
        mv = cfg.controller.movement
        grad = cfg.controller.gradient
        det = cfg.detection
        p = sc.channel
        n = self.n
        self.promote(None, t)
        q = self.motion.positions(t)
        ri, cj, x, y, jam, _ = self.table_entries(t)
        dx = q[ri, 0] - x
        dy = q[ri, 1] - y
        r = np.hypot(dx, dy)
        rho = rho_printed(r, p)
        if grad.direction == "paper":
            s_ = np.sqrt(1.0 + r)
            ex, ey = dx / s_, dy / s_
        else:
            safe = np.where(r > 0, r, 1.0)
            ex, ey = np.where(r > 0, dx / safe, 0.0), np.where(r > 0, dy / safe, 0.0)
        # per row, in column order: the same sums as models.controllers.gradient row by row
        z = np.zeros((n, 2))
        if len(ri):
            z[:, 0] = np.bincount(ri, rho * ex, n)
            z[:, 1] = np.bincount(ri, rho * ey, n)
        z = grad.gain * z
        if t >= mv.start_s - 1e-9 * self.h:
            near, d0 = self.nearest_known(q)
            m, s1, s2, s3 = movement_to(q, sc.destination, near, d0, sc.movement)
            repeat = (n - 1) if mv.repeat == "per_other_agent" else 1
            z = z + repeat * m
            self.fs[:] = s1, s2, s3
        else:
            self.fs[:] = 0.0
        n_entries = np.bincount(ri, minlength=n)
        if det.isolation_test == "a":
            linked = n_entries > 0
        else:
            a = reception_probability(r, p) * np.where(jam, sc.a_factor, 1.0)
            g = near_field(r, p) * np.where(jam, sc.g_factor, 1.0)
            linked = np.bincount(ri, (a * g >= p.p_t).astype(float), n) > 0
        iso = (det.enabled & self.had_neighbors & ~linked) if det.enabled else np.zeros(n, bool)
        self.had_neighbors |= n_entries > 0
        step = z * self.h
        taken = np.where(iso[:, None], -det.reverse_factor * self.prev_step, step)
        speeds = np.hypot(taken[:, 0], taken[:, 1]) / self.h
        special = np.nonzero(iso | (~iso & self.in_isolation) | (~iso & self._has_unsent))[0]
        pos = 0
        for i in special.tolist():
            self._hold_range(pos, i, t, taken, speeds)
            if iso[i]:
                self.detect(i, t, q[i])
            else:
                if self.in_isolation[i]:
                    self.in_isolation[i] = False
                    self.rec.event(t, i, "reconnected", float(q[i, 0]), float(q[i, 1]))
                if self.unsent[i]:
                    self.send_reports(i, t)
            self._hold_range(i, i + 1, t, taken, speeds)
            pos = i + 1
        self._hold_range(pos, n, t, taken, speeds)
        self.isolated[:] = iso
        self.prev_step = step

    def _hold_range(self, a: int, b: int, t: float, taken: np.ndarray, speeds: np.ndarray) -> None:
        """Hold agents a..b-1 in order; rebuild the candidates where one speeds past the bound."""
        while a < b:
            over = np.nonzero(speeds[a:b] > self.medium.speed_bound)[0]
            end = a + int(over[0]) + 1 if len(over) else b
            idx = np.arange(a, end)
            self.motion.hold_many(idx, t, taken[a:end])
            if len(over):
                self.medium.rebuild(t)
            a = end

    @property
    def _has_unsent(self) -> np.ndarray:
        return np.array([bool(u) for u in self.unsent]) if self.cfg.sharing.mode == "flood" else np.zeros(self.n, bool)

    def waypoints(self, i: int):
        """Random waypoint mobility for agent i (communication-only workloads)."""
        mob = self.cfg.mobility
        arena = np.asarray(mob.arena_m, float)
        t = 0.0
        while t < self.end:
            q = self.motion.position(i, t)
            target = self.rng_mobility.uniform(0.0, 1.0, 2) * arena
            dist = float(np.hypot(*(target - q)))
            dt = dist / mob.speed_mps
            v = (target - q) / dt if dt > 0 else np.zeros(2)
            self.motion.hold(i, t, v * self.h)
            t = t + dt
            yield self.at(t, P_CONTROL)

    def detect(self, i: int, t: float, q_i: np.ndarray) -> None:
        x, y = float(q_i[0]), float(q_i[1])
        self.rec.event(t, i, "isolated", x, y, jam=(x, y))
        self.in_isolation[i] = True
        if self.knows_point_at(i, x, y):
            return
        pid = len(self.points)
        self.points.append(JamPoint(x, y, t, i))
        if pid >= len(self._xy):
            self._xy = np.vstack([self._xy, np.zeros_like(self._xy)])
        self._xy[pid] = x, y
        self._pid_at.setdefault((x, y), []).append(pid)
        self._rank_column(pid)
        self._pts_tree = None
        self.rec.event(t, i, "jam_detected", x, y, jam=(x, y), hops=0)
        mode = self.cfg.sharing.mode
        if mode == "oracle":
            self._oracle_pending.append(pid)
            ev = self.at(t, P_COMMIT)
            ev.callbacks.append(lambda _ev, pid=pid: self.commit(pid, t))
        else:
            self.known[i].append(pid)
            self.hops[i, pid] = 0
            self._know(i, pid)
            if mode == "flood":
                self.unsent[i].append(pid)

    def commit(self, pid: int, t: float) -> None:
        """Oracle sharing: the point joins the one global list at the end of the instant."""
        self._oracle_pending.remove(pid)
        self.oracle.append(pid)
        self._know(np.arange(self.n), pid)
        p = self.points[pid]
        q = self.motion.positions(t)
        for i in range(self.n):
            if i != p.detector:
                self.rec.event(t, i, "jam_learned", float(q[i, 0]), float(q[i, 1]), jam=(p.x, p.y),
                               peer=p.detector, latency_s=0.0)

    def send_reports(self, i: int, t: float) -> None:
        """Flood: once reconnected, report each own detection not reported yet."""
        for pid in self.unsent[i]:
            self.flood_seen[i, pid] = True
            self.medium.transmit(i, t, "jam", report=(pid, 0, self.cfg.sharing.flood_ttl))
        self.unsent[i] = []

    def on_report(self, i: int, j: int, t: float, report) -> None:
        """A flooded jam report from j arrives at i: learn it and relay it once."""
        pid, hops, ttl = report
        if self.flood_seen[i, pid]:
            return
        self.flood_seen[i, pid] = True
        self.learn(i, pid, t, j, hops + 1)
        if ttl > 1:
            self.medium.transmit(i, t, "jam", report=(pid, hops + 1, ttl - 1))

    def beacon(self, i: int):
        """Agent i's beacons, one SimPy event each (the reference for ``radio``; used when
        ``batch_beacons`` is off)."""
        period = self.cfg.beacon.period_s
        phase = 0.0 if self.cfg.beacon.phase == "zero" else float(self._phases[i])
        m = 0
        t = phase
        while t <= self.end:  # a beacon at the end instant still reaches the final sample
            yield self.at(t, P_RADIO)
            self.send_beacon(i, t)
            m += 1
            t = phase + m * period

    def send_beacon(self, i: int, t: float) -> None:
        """Agent i's beacon at t, on its own."""
        # The beacon carries what the sender knows. Only a pending beacon that carries jam
        # points new to it can change that (pending_info: a lower bound of their arrival).
        if self.cfg.sharing.mode == "piggyback" and self.pending_info[i] <= t:
            self.promote(i, t)
            tb = self.tables
            informative = tb.p_cnt[i] > tb.seen[i]
            self.pending_info[i] = tb.p_rx[i][informative].min() if informative.any() else np.inf
        self.medium.transmit(i, t, "beacon")

    def radio(self):
        """Every agent's beacons, handled a window at a time (``Medium.beacon_window``).

        The result is the one ``beacon`` gives (one SimPy event per beacon), bit for bit:

        - a window holds the beacons that the per-beacon events would have run before the
          next other event in SimPy's queue (time, then priority; a beacon goes before a
          packet arrival at the same instant, which was always scheduled after the beacon
          was, since every delay is shorter than the beacon period) and within half a
          beacon period, so each agent sends at most once in it;
        - nothing but beacons happens in a window, and a beacon changes no position, so each
          is computed at its own time from the same state it would have seen alone;
        - the event times are SimPy's own (``now + (t - now)`` as ``at`` computes them), so
          the order against other events is the one the heap gave;
        - the draws are taken in the same order from the same streams.
        """
        period = self.cfg.beacon.period_s
        phase = np.zeros(self.n) if self.cfg.beacon.phase == "zero" else self._phases.astype(float)
        m = np.zeros(self.n, dtype=np.int64)
        exact = phase.copy()  # the beacon's own time, phase + m x period
        sim = phase.copy()  # its SimPy event time: at() from the agent's previous beacon
        queue = self.env._queue  # simpy >= 4: a heap of (time, priority, id, event)
        half = period / 2.0
        while True:
            live = exact <= self.end
            if not live.any():
                return
            t_min = float(sim[live].min())
            yield self._at_exact(t_min, P_RADIO - 0.5)
            limit, upto = t_min + half, np.inf
            if queue:
                tq, pq_ = queue[0][0], queue[0][1]
                upto = tq if pq_ >= P_RADIO else np.nextafter(tq, -np.inf)
            sel = live & (sim < limit) & (sim <= upto)
            if not sel.any():  # cannot happen (nothing before a beacon is left at t_min); never stall
                sel = live & (sim == t_min)
            idx = np.nonzero(sel)[0]
            idx = idx[np.lexsort((idx, sim[idx]))]  # time order; simultaneous beacons in agent order
            # at most WINDOW_LINKS links per window (memory); the rest go in the next one
            links = np.cumsum(self.medium.cand_len[idx])
            idx = idx[: max(1, int(np.searchsorted(links, self.WINDOW_LINKS, side="right")))]
            self.medium.beacon_window(idx, exact[idx])
            m[idx] += 1
            nxt = phase[idx] + m[idx] * period
            sim[idx] = sim[idx] + np.maximum(0.0, nxt - sim[idx])
            exact[idx] = nxt

    def _at_exact(self, t: float, priority: float) -> simpy.Event:
        """An event at exactly time t (``at`` adds a delay to now, which can round)."""
        ev = simpy.Event(self.env)
        ev._ok = True
        ev._value = None
        heapq.heappush(self.env._queue, (t, priority, next(self.env._eid), ev))
        return ev

    def sampler(self):
        every = self.cfg.output.sample_every_steps
        steps = self.cfg.time.steps
        ks = list(range(0, steps + 1, every))
        if ks[-1] != steps:
            ks.append(steps)
        for k in ks:
            t = k * self.h
            yield self.at(t, P_SAMPLE)
            self.sample(t)
            self.t_reached = t
            if self.rec.stop_requested or k == steps:
                self.stop.succeed()
                return

    def sample(self, t: float) -> None:
        n = self.n
        self.promote(None, t)
        q = self.motion.positions(t)
        ri, cj, x, y, jam, age = self.table_entries(t)
        n_table = np.bincount(ri, minlength=n).astype(np.int32)
        if len(ri):
            r = np.hypot(q[ri, 0] - x, q[ri, 1] - y)
            fa = np.where(jam, self.sc.a_factor, 1.0)
            fg = np.where(jam, self.sc.g_factor, 1.0)
            phi = link_quality(r, self.sc.channel) * fa * fg
            jn, rn, mean_age = float(phi.mean()), float(r.mean()), float(age.mean())
        else:
            jn = rn = mean_age = float("nan")
        perceived = dict(n_table=n_table, J_n_perceived=jn, r_n_perceived=rn,
                         n_table_entries=int(n_table.sum()), mean_entry_age_s=mean_age)
        known = np.array([self.n_known(i) for i in range(n)])
        self.rec.sample(t, q, self.motion.disp / self.h, self.isolated.copy(), self.fs.copy(), known, perceived)

    def topology(self):
        period = self.cfg.medium.topology_period_s
        k = 1
        while k * period < self.end:
            yield self.at(k * period, P_TOPOLOGY)
            self.medium.rebuild(k * period)
            k += 1

    # ------------------------------------------------------------ run
    def run(self) -> float:
        env = self.env
        self.medium.rebuild(0.0)
        env.process(self.sampler())
        env.process(self.topology())
        if not self.batch_beacons:
            for i in range(self.n):
                env.process(self.beacon(i))
        if self.cfg.mobility.model == "controller":
            env.process(self.control_loop())
        else:
            for i in range(self.n):
                env.process(self.waypoints(i))
        if self.batch_beacons:
            env.process(self.radio())
        env.run(until=self.stop)
        return self.t_reached


class Medium:
    """Loss, jamming and delay of every packet; candidates from the candidate graph."""

    def __init__(self, eng: DesEngine):
        self.eng = eng
        cfg = eng.cfg
        self.md = cfg.medium
        p = eng.sc.channel
        if self.md.channel == "paper":
            # a(r) >= p_min: farther receivers cannot matter
            self.reach = p.r0_m * (-np.log(self.md.candidate_p_min) / p.beta) ** (1.0 / p.v)
        elif self.md.channel == "ideal":
            self.reach = p.r0_m * (-np.log(p.p_t) / p.beta) ** (1.0 / p.v)
        else:
            self.reach = self.md.unit_disk_range_m
        self.cand: list[np.ndarray] = []
        self.speed_bound = np.inf
        self.counts = {"transmissions": 0, "candidates": 0, "delivered": 0, "admitted": 0,
                       "candidates_in_range": 0, "delivered_in_range": 0}
        self.log_mode = cfg.logging.packets
        self.fraction = cfg.logging.packet_sample_fraction
        # constants of the hot path, looked up once
        self.channel = self.md.channel
        self.any_areas = bool(eng.sc.areas)
        self.piggyback = cfg.sharing.mode == "piggyback"
        self.threshold = cfg.receiver.admission == "threshold"
        self.jitter = self.md.jitter == "uniform" and self.md.jitter_max_s > 0
        def fixed(size: int) -> float:
            if not self.md.airtime:
                return self.md.latency_s
            return self.md.latency_s + size * 8.0 / self.md.bit_rate_bps

        self.fixed_delay = {"beacon": fixed(cfg.beacon.size_bytes), "jam": fixed(cfg.sharing.report_bytes)}
        self._zeros = np.zeros(0, bool)
        self.boxes = [_bbox(a) for a in eng.sc.areas]
        # every delay is exactly 0 (ideal channel, or no latency, airtime, propagation, jitter),
        # and no piggybacked knowledge needs processing at arrival
        no_delay = self.channel == "ideal" or (
            self.fixed_delay["beacon"] == 0.0 and not self.md.propagation_delay and not self.jitter)
        self.zero_delay = no_delay and not self.piggyback
        self.p_t = p.p_t
        self.comm_range = p.r0_m * (-np.log(p.p_t) / p.beta) ** (1.0 / p.v)

    def rebuild(self, t: float) -> None:
        """Candidate lists: every agent that can come within reach before the next rebuild.

        Built with a margin of 2 x speed bound x topology period; an agent that
        speeds up past the bound triggers an immediate rebuild (DesEngine.control).
        """
        eng = self.eng
        q = eng.motion.positions(t)
        vmax = float(eng.motion.speeds().max()) if eng.n else 0.0
        self.speed_bound = max(2.0 * vmax, 1.0)
        radius = self.reach + 2.0 * self.speed_bound * self.md.topology_period_s
        # every pair within radius (the same squared-distance test as a ball query per agent)
        pairs = cKDTree(q).query_pairs(radius, output_type="ndarray").astype(np.int64).reshape(-1, 2)
        # as CSR (ptr, idx): agent i's candidates, ascending, are idx[ptr[i]:ptr[i + 1]]
        key = np.sort(np.concatenate([pairs[:, 0] * eng.n + pairs[:, 1], pairs[:, 1] * eng.n + pairs[:, 0]]))
        self.cand_idx = key % eng.n
        self.cand_len = np.bincount(key // eng.n, minlength=eng.n)
        self.cand_ptr = np.concatenate([[0], np.cumsum(self.cand_len)])
        self.cand = np.split(self.cand_idx, self.cand_ptr[1:-1])

    def candidate_graph(self):
        """The candidate graph as networkx (for inspection and tests)."""
        import networkx as nx

        g = nx.Graph()
        g.add_nodes_from(range(self.eng.n))
        for i, js in enumerate(self.cand):
            g.add_edges_from((i, int(j)) for j in js if j > i)
        return g

    def transmit(self, src: int, t: float, kind: str, report=None) -> None:
        eng = self.eng
        sc = eng.sc
        md = self.md
        seq = int(eng.seq[src])
        eng.seq[src] += 1
        c = self.counts
        c["transmissions"] += 1
        cand = self.cand[src]
        if kind == "beacon" and self.piggyback:
            self._log_announcements(src, t)
        if kind == "jam":
            p_ = eng.points[report[0]]
            qs = eng.motion.position(src, t)
            eng.rec.event(t, src, "jam_sent", float(qs[0]), float(qs[1]), jam=(p_.x, p_.y), hops=report[1])
        k = len(cand)
        if not k:
            return
        mo = eng.motion
        q_src = mo.position(src, t)
        q_c = mo.positions(t, cand)
        dx = q_c[:, 0] - q_src[0]
        dy = q_c[:, 1] - q_src[1]
        r = np.hypot(dx, dy)
        areas = self._areas_near(q_src, float(r.max()), t) if self.any_areas else ()
        a = reception_probability(r, sc.channel)
        if areas:
            touch = touch_any(areas, q_src[None, :], q_c)
            inside = inside_any(areas, q_c) | bool(inside_any(areas, q_src))
            factor = np.where(touch, sc.a_factor, 1.0)
            factor[inside] = 0.0
            jammed = touch | inside
            lq = a * factor
        else:
            factor = None
            jammed = inside = self._false(k)
            lq = a
        if self.channel == "paper":
            p = lq
            delivered = eng.rng_channel.random(k) < p
        elif self.channel == "ideal":
            delivered = lq >= self.p_t
            p = delivered.astype(float)
        else:
            p = (r <= md.unit_disk_range_m).astype(float)
            if factor is not None:
                p = p * factor
            delivered = eng.rng_channel.random(k) < p
        nd = int(np.count_nonzero(delivered))
        delay = None
        if nd:
            if self.channel == "ideal":
                dl = np.zeros(nd)
            else:
                dl = np.full(nd, self.fixed_delay[kind])
                if md.propagation_delay:
                    dl = dl + r[delivered] / SPEED_OF_LIGHT_MPS
                if self.jitter:
                    dl = dl + eng.rng_delay.uniform(0.0, md.jitter_max_s, nd)
        if self.threshold:
            admitted = delivered & (lq >= self.p_t)
        else:
            admitted = delivered
        in_range = r <= self.comm_range
        c["candidates"] += k
        c["delivered"] += nd
        na = int(np.count_nonzero(admitted))
        c["admitted"] += na
        c["candidates_in_range"] += int(np.count_nonzero(in_range))
        c["delivered_in_range"] += int(np.count_nonzero(delivered & in_range))
        if self.log_mode != "counters":
            delay = np.full(k, np.nan)
            if nd:
                delay[delivered] = dl
            self._log(t, src, cand, kind, seq, r, p, jammed, inside, delivered, admitted, delay)
        if not na:
            return
        dsts = cand[admitted]
        if nd == na:
            t_rx = t + dl
        else:
            full = np.full(k, np.nan)
            full[delivered] = dl
            t_rx = t + full[admitted]
        if kind == "beacon":
            tb = eng.tables
            v = mo.disp[src] / eng.h
            block = np.empty((na, 8))  # the Tables fields: rx, tx, x, y, vx, vy, jam, then the count
            block[:, 0] = t_rx
            block[:, 1] = t
            block[:, 2] = q_src[0]
            block[:, 3] = q_src[1]
            block[:, 4] = v[0]
            block[:, 5] = v[1]
            block[:, 6] = jammed[admitted]
            block[:, 7] = len(eng.known[src]) if self.piggyback else 0
            if self.zero_delay:
                # Nothing is ever pending when no packet is delayed: write the entry itself
                # (what promote would do at the next read, which cannot come before t).
                tb.set_c(dsts, src, block[:, :7])
                return
            # The previous beacon on each of these links has arrived (every delay is shorter
            # than the beacon period): it becomes the table entry before the new one is pending.
            prev = tb.p[dsts, src]
            arrived = prev[:, 0] <= t
            if self.piggyback and (arrived & (prev[:, 7] > tb.seen[dsts, src])).any():
                eng.promote(dsts, t, cols=src)  # it carries jam points: learn them in order
            elif arrived.all():
                tb.set_c(dsts, src, prev[:, :7])
            else:
                tb.set_c(dsts[arrived], src, prev[arrived, :7])
            tb.set_p(dsts, src, block)
            if self.piggyback:
                informative = block[:, 7] > tb.seen[dsts, src]
                if informative.any():
                    d_i = dsts[informative]
                    eng.pending_info[d_i] = np.minimum(eng.pending_info[d_i], t_rx[informative])
        else:
            for dst, tr in zip(dsts.tolist(), t_rx.tolist()):
                ev = eng.at(tr, P_RADIO)
                ev.callbacks.append(lambda _e, dst=dst, tr=tr: eng.on_report(dst, src, tr, report))

    # ------------------------------------------------------------ beacons a window at a time
    def beacon_window(self, srcs: np.ndarray, ts: np.ndarray) -> None:
        """Beacons of agents ``srcs`` at times ``ts`` (time order, each agent at most once,
        nothing else happening in between): the effects of ``DesEngine.send_beacon`` for each
        in turn, bit for bit, with one set of numpy calls for many beacons.

        Distances, jamming and reception probabilities depend only on positions, which
        beacons do not change, so they are computed for the whole window at once
        (``_window_geometry``). With piggybacked jam points a beacon can depend on the ones
        before it; a beacon that must first learn (its sender has a pending beacon with new
        points that has arrived), or that may make receivers learn (a link whose pending
        beacon with new points has arrived), is sent on its own, and the window goes on
        after it (``_send_plain``).
        """
        if not len(srcs):
            return
        g = self._window_geometry(srcs, ts)
        b0, nb = 0, len(srcs)
        while b0 < nb:
            b = self._send_plain(g, b0)
            if b < nb:
                self.eng.send_beacon(int(srcs[b]), float(ts[b]))
                b += 1
            b0 = b

    def _window_geometry(self, srcs: np.ndarray, ts: np.ndarray) -> _Window:
        """Every (beacon, candidate) link of a window, beacon by beacon, candidates ascending:
        the arrays ``transmit`` computes per beacon, by the same arithmetic."""
        eng, sc = self.eng, self.eng.sc
        mo = eng.motion
        g = _Window()
        nb = len(srcs)
        g.srcs, g.ts = srcs, ts
        lens = self.cand_len[srcs]
        g.off = off = np.zeros(nb + 1, dtype=np.int64)
        np.cumsum(lens, out=off[1:])
        k = int(off[-1])
        g.bid = bid = np.repeat(np.arange(nb), lens)
        g.dst = self.cand_idx[np.repeat(self.cand_ptr[srcs] - off[:-1], lens) + np.arange(k)]
        g.src = srcs[bid]
        g.t = ts[bid]
        g.qs = qs = mo.q0[srcs] + mo.disp[srcs] * ((ts - mo.t0[srcs]) / mo.h)[:, None]
        qc = mo.q0[g.dst] + mo.disp[g.dst] * ((g.t - mo.t0[g.dst]) / mo.h)[:, None]
        g.v = mo.disp[srcs] / eng.h
        g.r = r = np.hypot(qc[:, 0] - qs[bid, 0], qc[:, 1] - qs[bid, 1])
        a = reception_probability(r, sc.channel)
        touch = np.zeros(k, bool)
        inside = np.zeros(k, bool)
        if self.any_areas and k:
            full = lens > 0
            rmax = np.full(nb, -np.inf)
            rmax[full] = np.maximum.reduceat(r, off[:-1][full])
            windows = sc.windows or [(-np.inf, np.inf)] * len(sc.areas)
            for area, (x0, y0, x1, y1), (w0, w1) in zip(sc.areas, self.boxes, windows):
                near = (full & (w0 <= ts) & (ts < w1) & (x0 - rmax <= qs[:, 0]) & (qs[:, 0] <= x1 + rmax)
                        & (y0 - rmax <= qs[:, 1]) & (qs[:, 1] <= y1 + rmax))
                if not near.any():
                    continue
                m = near[bid]
                ps, pc = qs[bid[m]], qc[m]
                touch[m] |= area.segments_touch(ps, pc)
                inside[m] |= area.contains(pc) | area.contains(ps)
        factor = np.where(touch, sc.a_factor, 1.0)
        factor[inside] = 0.0
        g.jammed, g.inside = touch | inside, inside
        g.lq = lq = a * factor
        if self.channel == "paper":
            g.p = lq
        elif self.channel == "ideal":
            g.p = (lq >= self.p_t).astype(float)
        else:
            g.p = (r <= self.md.unit_disk_range_m).astype(float) * factor
        g.in_range = r <= self.comm_range
        g.pos = np.full(eng.n, -1, dtype=np.int64)
        g.pos[srcs] = np.arange(nb)
        return g

    def _draws(self, g: _Window, l0: int, l1: int):
        """Reception, delays, log sampling and admission of links l0..l1-1, drawn in the order
        ``transmit`` draws them (each stream's draws of successive beacons are one sequence)."""
        eng, md = self.eng, self.md
        p = g.p[l0:l1]
        if self.channel == "ideal":
            delivered = p > 0.0
        else:
            delivered = eng.rng_channel.random(l1 - l0) < p
        nd = int(np.count_nonzero(delivered))
        dl = np.zeros(nd)
        if nd and self.channel != "ideal":
            dl = np.full(nd, self.fixed_delay["beacon"])
            if md.propagation_delay:
                dl = dl + g.r[l0:l1][delivered] / SPEED_OF_LIGHT_MPS
            if self.jitter:
                dl = dl + eng.rng_delay.uniform(0.0, md.jitter_max_s, nd)
        keep = None
        if self.log_mode == "sampled":
            keep = eng.rng_log.random(l1 - l0) < self.fraction
        admitted = delivered & (g.lq[l0:l1] >= self.p_t) if self.threshold else delivered
        return delivered, dl, keep, admitted

    def _send_plain(self, g: _Window, b0: int) -> int:
        """Send beacons b0, b0+1, ... of the window up to the first that must go on its own;
        returns its index (len(window) when all went)."""
        eng = self.eng
        tb = eng.tables
        nb = len(g.srcs)
        b1 = nb
        if self.piggyback:
            late = np.nonzero(eng.pending_info[g.srcs[b0:]] <= g.ts[b0:])[0]
            if len(late):
                b1 = b0 + int(late[0])
            l0, l1 = g.off[b0], g.off[b1]
            d, s_ = g.dst[l0:l1], g.src[l0:l1]
            prev = tb.p[d, s_]
            hit = np.nonzero((prev[:, 0] <= g.t[l0:l1]) & (prev[:, 7] > tb.seen[d, s_]))[0]
            if len(hit):
                b1 = min(b1, int(g.bid[l0 + hit[0]]))
            if b1 == b0:
                return b0
            states = [r.bit_generator.state for r in (eng.rng_channel, eng.rng_delay, eng.rng_log)]
        l0, l1 = int(g.off[b0]), int(g.off[b1])
        delivered, dl, keep, admitted = self._draws(g, l0, l1)
        cnt = None
        if self.piggyback:
            cnt = np.fromiter((len(eng.known[i]) for i in g.srcs[b0:b1].tolist()), dtype=np.int64, count=b1 - b0)
            # A receiver that beacons later in the window and whose new pending beacon (with
            # points new to it) has arrived by then must learn first: it goes on its own.
            d = g.dst[l0:l1]
            new = admitted & (cnt[g.bid[l0:l1] - b0] > tb.seen[d, g.src[l0:l1]])
            if new.any():
                full = np.full(l1 - l0, np.nan)
                full[delivered] = dl
                t_rx = g.t[l0:l1] + full
                at = g.pos[d]
                first = at > g.bid[l0:l1]
                first &= new
                if first.any():
                    w = np.nonzero(first)[0]
                    arrived = t_rx[w] <= g.ts[at[w]]
                    if arrived.any():
                        cut = int(at[w][arrived].min())
                        if cut < b1:
                            b1 = cut
                            for r, st in zip((eng.rng_channel, eng.rng_delay, eng.rng_log), states):
                                r.bit_generator.state = st
                            l1 = int(g.off[b1])
                            delivered, dl, keep, admitted = self._draws(g, l0, l1)
                            cnt = cnt[: b1 - b0]
        self._commit(g, b0, b1, l0, l1, delivered, dl, keep, admitted, cnt)
        return b1

    def _commit(self, g, b0, b1, l0, l1, delivered, dl, keep, admitted, cnt) -> None:
        """The effects of beacons b0..b1-1 (links l0..l1-1) in ``transmit``'s order."""
        eng = self.eng
        tb = eng.tables
        c = self.counts
        srcs = g.srcs[b0:b1]
        seqs = eng.seq[srcs].copy()
        eng.seq[srcs] += 1
        c["transmissions"] += b1 - b0
        if self.piggyback:
            for k in np.nonzero(eng.announced[srcs] < cnt)[0].tolist():
                self._log_announcements(int(srcs[k]), float(g.ts[b0 + k]))
        if l1 == l0:
            return
        nd = len(dl)
        na = int(np.count_nonzero(admitted))
        in_range = g.in_range[l0:l1]
        c["candidates"] += l1 - l0
        c["delivered"] += nd
        c["admitted"] += na
        c["candidates_in_range"] += int(np.count_nonzero(in_range))
        c["delivered_in_range"] += int(np.count_nonzero(delivered & in_range))
        full = None
        if self.log_mode != "counters" or na != nd:
            full = np.full(l1 - l0, np.nan)
            full[delivered] = dl
        if self.log_mode != "counters":
            sl = slice(l0, l1) if keep is None else np.nonzero(keep)[0] + l0
            d = full if keep is None else full[keep]
            t = g.t[sl]
            m = len(d)
            if m:
                eng.rec.folder.tables["packets"].append(
                    t_tx_s=t, t_rx_s=np.where(np.isnan(d), np.nan, t + d), src=g.src[sl].astype(np.int32),
                    dst=g.dst[sl].astype(np.int32), kind=["beacon"] * m, seq=seqs[g.bid[sl] - b0],
                    distance_m=g.r[sl], p_receive=g.p[sl], jammed=g.jammed[sl], inside=g.inside[sl],
                    delivered=delivered if keep is None else delivered[keep],
                    admitted=admitted if keep is None else admitted[keep], delay_s=d,
                )
        if not na:
            return
        sel = np.nonzero(admitted)[0] + l0
        dsts, src, bid = g.dst[sel], g.src[sel], g.bid[sel]
        t_rx = g.t[sel] + (dl if na == nd else full[admitted])
        block = np.empty((na, 8))
        block[:, 0] = t_rx
        block[:, 1] = g.t[sel]
        block[:, 2:4] = g.qs[bid]
        block[:, 4:6] = g.v[bid]
        block[:, 6] = g.jammed[sel]
        block[:, 7] = cnt[bid - b0] if self.piggyback else 0
        if self.zero_delay:
            tb.set_c(dsts, src, block[:, :7])
            return
        prev = tb.p[dsts, src]
        arrived = prev[:, 0] <= g.t[sel]
        tb.set_c(dsts[arrived], src[arrived], prev[arrived, :7])
        tb.set_p(dsts, src, block)
        if self.piggyback:
            new = block[:, 7] > tb.seen[dsts, src]
            if new.any():
                np.minimum.at(eng.pending_info, dsts[new], t_rx[new])

    def _areas_near(self, q_src: np.ndarray, rad: float, t: float) -> tuple:
        """Active areas that a link from the sender to one of its candidates could touch: those
        whose bounding box comes within ``rad`` (the longest of these links) of the sender."""
        out = []
        x, y = float(q_src[0]), float(q_src[1])
        for area, (x0, y0, x1, y1) in zip(self.eng.sc.areas_at(t), self._boxes_at(t)):
            if x0 - rad <= x <= x1 + rad and y0 - rad <= y <= y1 + rad:
                out.append(area)
        return tuple(out)

    def _boxes_at(self, t: float):
        sc = self.eng.sc
        if not sc.windows:
            return self.boxes
        return [b for b, (t0, t1) in zip(self.boxes, sc.windows) if t0 <= t < t1]

    def _false(self, k: int) -> np.ndarray:
        if len(self._zeros) < k:
            self._zeros = np.zeros(k, bool)
        return self._zeros[:k]

    def _log_announcements(self, src: int, t: float) -> None:
        eng = self.eng
        k0 = int(eng.announced[src])
        if k0 < len(eng.known[src]):
            q = eng.motion.position(src, t)
            for pid in eng.known[src][k0:]:
                p_ = eng.points[pid]
                eng.rec.event(t, src, "jam_sent", float(q[0]), float(q[1]), jam=(p_.x, p_.y),
                              hops=int(eng.hops[src, pid]))
            eng.announced[src] = len(eng.known[src])

    def _log(self, t, src, cand, kind, seq, r, p, jammed, inside, delivered, admitted, delay) -> None:
        if self.log_mode == "counters":
            return
        keep = slice(None)
        if self.log_mode == "sampled":
            keep = self.eng.rng_log.random(len(cand)) < self.fraction
            if not keep.any():
                return
        m = len(cand) if isinstance(keep, slice) else int(keep.sum())
        d = delay[keep]
        t_rx = np.where(np.isnan(d), np.nan, t + d)
        self.eng.rec.folder.tables["packets"].append(
            t_tx_s=np.full(m, t), t_rx_s=t_rx, src=np.full(m, src, np.int32),
            dst=cand[keep].astype(np.int32), kind=[kind] * m, seq=np.full(m, seq, np.int64),
            distance_m=r[keep], p_receive=p[keep], jammed=jammed[keep], inside=inside[keep], delivered=delivered[keep],
            admitted=admitted[keep], delay_s=d,
        )


def _grown(a: np.ndarray, cols: int, fill) -> np.ndarray:
    """``a`` with its columns extended to ``cols``, the new ones set to ``fill``."""
    out = np.full((a.shape[0], cols), fill, dtype=a.dtype)
    out[:, : a.shape[1]] = a
    return out


class _Window:
    """The links of a window of beacons (``Medium._window_geometry``)."""


def _bbox(area) -> tuple[float, float, float, float]:
    """Axis-aligned bounding box of a jamming area."""
    if isinstance(area, Rect):
        return (area.xmin, area.ymin, area.xmax, area.ymax)
    if isinstance(area, Disc):
        return (area.cx - area.radius, area.cy - area.radius, area.cx + area.radius, area.cy + area.radius)
    v = np.asarray(area.vertices, float)
    return (float(v[:, 0].min()), float(v[:, 1].min()), float(v[:, 0].max()), float(v[:, 1].max()))


def run_des(cfg: RunConfig, sc: Scenario, rec: Recorder) -> float:
    """Run the co-simulation, recording into ``rec``; returns the simulated time reached (s).

    The packet counters reach run.json through ``rec.engine`` (also when the
    run fails or is interrupted).
    """
    eng = DesEngine(cfg, sc, rec)
    rec.engine = eng
    return eng.run()
