"""The agents' control ticks in the co-simulation: each agent's view, the behaviour's step, its effects.

All agents tick at the same instants k h, so their ticks are computed at
once: ``views`` builds every agent's ``AgentViews`` from its own table
(positions as the beacons carried them), its own position and previous step
and the jam points it knows, and nothing else; the behaviour (the paper's
controller by default, ``cosim.models.step.paper_step``) returns the steps. The
parts with side effects (holds, detections, reconnections, flooded reports,
candidate rebuilds when an agent speeds past the bound) then run agent by
agent in index order, so the result is the one a SimPy process per agent,
ticking in index order, gives.

Any agent may be declared isolated at any tick from the warm-up on
(``detection.warmup_s``: by default the time by which every agent's first
beacon could have arrived, 0 with zero phases on the ideal channel): the
same rule as lockstep, where an agent that starts inside a jamming area has
no link and is isolated at once; before the warm-up an empty table means
only that nobody has spoken yet. Which links the isolation test looks at is
``detection.evidence``: every valid entry of the table, or only the beacons
that arrived since the agent's last tick. An isolated agent records its
position as a jam point (unless it knows one there), backs off, and stays
``in_isolation`` until a tick finds it linked again (``reconnected``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from cosim.engines.des.knowledge import JamKnowledge
from cosim.engines.des.motion import Motion
from cosim.engines.des.radio.medium import Medium
from cosim.engines.des.sharing import Sharing
from cosim.engines.des.tables import NeighbourTables, table_altitudes, table_links
from cosim.models.step import AgentViews, Step, link_centroids

__all__ = ["Control"]


class Control:
    """The batched control tick of every agent (see the module docstring)."""

    def __init__(self, behaviour, tables: NeighbourTables, sharing: Sharing, knowledge: JamKnowledge,
                 motion: Motion, medium: Medium, event: Callable, *, destination: np.ndarray,
                 entry_timeout_s: float, extrapolate: bool, warmup_s: float = 0.0, waypoints=None,
                 track_peers: bool = False, per_encounter: bool = False):
        self.behaviour = behaviour
        self.tables, self.sharing, self.knowledge = tables, sharing, knowledge
        self.motion, self.medium, self.event = motion, medium, event
        self.destination = destination
        #: waypoint missions: each agent's own progress (the index of the waypoint it steers to)
        self.waypoints, self.waypoint_sides = (None, None) if waypoints is None else waypoints
        self.target = np.zeros(len(motion.q0), dtype=np.int64)
        self.timeout = entry_timeout_s
        self.extrapolate = extrapolate
        n = len(motion.q0)
        self.n = n
        self.prev_step = np.zeros((n, 2))
        self.last_linked_step = np.full((n, 2), np.nan)  # the last step taken while linked (NaN: never)
        # where its links were then, as it knew them (kept for the rejoin back-off only)
        self.last_linked_peers = np.full((n, 2), np.nan) if track_peers else None
        self.f_terms = np.zeros((3, n))  # f1, f2, f3 of the last tick (for the log)
        self.isolated = np.zeros(n, bool)  # the isolation test fired at the last tick
        self.in_isolation = np.zeros(n, bool)  # isolated since the last reconnection
        self.warmup_s = warmup_s
        self.per_encounter = per_encounter
        #: (n,) the turn senses the agents' protocols set (ProtocolHost.turn), or None
        self.turn_hint = None
        #: the run's ProtocolHost (told of detections and reconnections), or None
        self.protocols = None

    def views(self, t: float) -> AgentViews:
        """What every agent knows at t (its table is brought up to date first)."""
        self.sharing.read_arrived_beacons(None, t)
        if self.protocols is not None:
            self.protocols.hand_up_all(t)
        q = self.motion.positions(t)
        ri, cj, pos, vel, quality, age = table_links(self.tables, t, self.timeout, self.extrapolate)
        quality = self.medium.receiver.as_read(ri, cj, quality, age)  # prr: decays while nothing arrives
        near, d0 = self.knowledge.nearest(q, t)
        alt = self.motion.alt
        z_own = z_links = None
        if alt is not None and alt.matters:  # its own altitude, and its peers' as their beacons carried them
            z_own = alt.all_at(t)
            z_links = table_altitudes(self.tables, t, self.timeout, self.extrapolate)
        return AgentViews(
            t_s=t, position=q, velocity=self.motion.velocities(), prev_step=self.prev_step,
            last_linked_step=self.last_linked_step, last_linked_peers=self.last_linked_peers,
            link_agent=ri, link_peer=cj, link_position=pos, link_velocity=vel,
            link_age_s=age, link_quality=quality, nearest_jam=near, nearest_jam_distance_m=d0,
            known_jams=self.knowledge.known_counts(), destination=self.destinations(t, q, ri, pos[:, 0], pos[:, 1]),
            may_isolate=np.full(self.n, self.n >= 2 and t >= self.warmup_s), jam_reach_m=self.knowledge.reach_m,
            altitude=z_own, link_altitude=z_links, vertical=alt is not None and alt.moving,
            turn_hint=None if self.turn_hint is None else self.turn_hint.copy(),
        )

    def destinations_now(self, i: int) -> tuple[float, float]:
        """Where agent i steers to now (its current waypoint, or the destination)."""
        d = self.destination if self.waypoints is None or len(self.waypoints) < 2 else self.waypoints[self.target]
        d = np.asarray(d, float)
        q = d[i] if d.ndim == 2 else d
        return float(q[0]), float(q[1])

    def destinations(self, t: float, q: np.ndarray, ri: np.ndarray, x: np.ndarray, y: np.ndarray):
        """Each agent's waypoint. An agent goes on to the next when its own estimate of the swarm's
        centroid (the mean of its position and the positions its valid table entries hold) is in
        the current one's square: it knows no other agent's position or progress."""
        if self.waypoints is None or len(self.waypoints) < 2:
            return self.destination
        n = self.n
        cnt = np.bincount(ri, minlength=n) + 1.0
        est = np.stack([(np.bincount(ri, weights=x, minlength=n) + q[:, 0]) / cnt,
                        (np.bincount(ri, weights=y, minlength=n) + q[:, 1]) / cnt], axis=1)
        last = len(self.waypoints) - 1
        while True:
            k = self.target
            hit = (k < last) & np.all(np.abs(est - self.waypoints[k]) <= self.waypoint_sides[k][:, None] / 2.0, axis=1)
            if not hit.any():
                break
            for i in np.nonzero(hit)[0].tolist():
                self.event(t, i, "waypoint_reached", float(q[i, 0]), float(q[i, 1]), waypoint=int(k[i]))
            self.target = k + hit
        return self.waypoints[self.target]

    def tick(self, t: float) -> None:
        views = self.views(t)
        host = self.protocols
        if host is not None:  # the protocols' ticks; a detector's verdict replaces the isolation test
            host.tick(t, views)
            if host.jammed is not None:
                views = replace(views, detector_verdict=host.jammed.copy())
        step: Step = self.behaviour.step(views)
        q = views.position
        n = self.n
        iso = np.asarray(step.isolated, bool)
        self.f_terms[:] = step.f
        taken = step.taken
        # the speeds the steps make: a vehicle flies no faster than its bound, whatever it is commanded
        speeds = self.motion.planned_speeds(taken)
        # agents whose tick has effects beyond a hold, in index order
        eventful = np.nonzero(iso | (~iso & self.in_isolation) | (~iso & self.sharing.has_work()))[0]
        pos = 0
        for i in eventful.tolist():
            self._hold_range(pos, i, t, taken, speeds)
            if iso[i]:
                self.detect(i, t, q[i])
            else:
                if self.in_isolation[i]:
                    self.in_isolation[i] = False
                    self.event(t, i, "reconnected", float(q[i, 0]), float(q[i, 1]))
                    if self.protocols is not None:
                        self.protocols.reconnected(i)
                self.sharing.after_tick(i, t)
            self._hold_range(i, i + 1, t, taken, speeds)
            pos = i + 1
        self._hold_range(pos, n, t, taken, speeds)
        if step.climb is not None and self.motion.alt is not None:
            self.motion.alt.fly(np.arange(n), t, step.climb)
        self.isolated[:] = iso
        self.prev_step = step.computed
        linked = ~iso & views.may_isolate  # tested and linked (not merely before the warm-up)
        self.last_linked_step = np.where(linked[:, None], taken, self.last_linked_step)
        if self.last_linked_peers is not None:
            self.last_linked_peers = np.where(linked[:, None], link_centroids(views), self.last_linked_peers)

    def _hold_range(self, a: int, b: int, t: float, taken: np.ndarray, speeds: np.ndarray) -> None:
        """Hold agents a..b-1 in order; rebuild the candidates where one speeds past the bound."""
        while a < b:
            over = np.nonzero(speeds[a:b] > self.medium.speed_bound)[0]
            end = a + int(over[0]) + 1 if len(over) else b
            self.motion.hold_many(np.arange(a, end), t, taken[a:end])
            if len(over):
                self.medium.rebuild(t)
            a = end

    def detect(self, i: int, t: float, q_i: np.ndarray) -> None:
        """Agent i is isolated at t at q_i: a jam point there, unless it knows one."""
        x, y = float(q_i[0]), float(q_i[1])
        self.event(t, i, "isolated", x, y, jam=(x, y))
        again = self.in_isolation[i]  # isolated since its last detection, not reconnected
        self.in_isolation[i] = True
        if (self.per_encounter and again) or self.sharing.knows_point_at(i, x, y, t):
            return
        pid = self.knowledge.add_point(x, y, t, i)
        self.event(t, i, "jam_detected", x, y, jam=(x, y), hops=0)
        self.sharing.detected(i, pid, t)
        if self.protocols is not None:
            self.protocols.detected(i, pid)
