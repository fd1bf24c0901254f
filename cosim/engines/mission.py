"""The mission a run flies, owned by the engine loop: a mission's waypoints in order, then the
paper's stop rule (every agent inside the destination square). Checked on the true positions
at every sample (and, on lockstep, at every step between samples); it logs
``waypoint_reached`` and ``stop_rule_met`` and tells the loop when to stop."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["Mission"]


class Mission:
    """Progress through the scenario's mission (``Scenario.mission``: waypoints and their squares)."""

    def __init__(self, scenario, stop_at_rule: bool, event: Callable[..., None]):
        self.sc = scenario
        self.stop_at_rule = stop_at_rule
        self.event = event
        self.stop_rule_first_met_s: float | None = None
        #: when the true centroid reached each waypoint before the last
        self.waypoints_reached_s: list[float] = []
        self.stop_requested = False

    @property
    def next_waypoint(self) -> int:
        """The index of the waypoint the swarm flies to now."""
        return len(self.waypoints_reached_s)

    def check(self, t: float, q: np.ndarray) -> None:
        """Advance on the true positions q at time t: a waypoint reached, or the stop rule held."""
        pts, sides = self.sc.mission()
        k = len(self.waypoints_reached_s)
        if k < len(pts) - 1 and self.sc.in_square(q.mean(axis=0), pts[k], sides[k]):
            # the swarm's true centroid reached waypoint k (the last one is the stop rule's)
            self.waypoints_reached_s.append(float(t))
            c = q.mean(axis=0)
            self.event(t, -1, "waypoint_reached", float(c[0]), float(c[1]), waypoint=k)
            return
        if self.stop_rule_first_met_s is None and k == len(pts) - 1 and self.sc.stop_rule(q):
            self.stop_rule_first_met_s = float(t)
            c = q.mean(axis=0)
            self.event(t, -1, "stop_rule_met", float(c[0]), float(c[1]))
            if self.stop_at_rule:
                self.stop_requested = True
