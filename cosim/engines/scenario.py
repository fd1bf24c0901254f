"""A config turned into the model objects the engines use (parameters, areas).

Built once per run; both engines read the same Scenario so they call
``models`` with the same numbers. The config sections own their conversion
(``ChannelConfig.params``, each area's ``shape`` and ``window``), so the
engines, the config warnings and ``analysis`` turn a config into model
objects through the same code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.config import RunConfig
from cosim.models.channel import ChannelParams
from cosim.models.controllers import MovementParams

__all__ = ["Scenario", "build_scenario"]


@dataclass(frozen=True)
class Scenario:
    channel: ChannelParams
    movement: MovementParams
    areas: tuple
    a_factor: float
    g_factor: float
    start_positions: np.ndarray
    destination: np.ndarray
    square_side_m: float
    known_jams: tuple
    windows: tuple = ()  # (start_s, end_s) of each area
    motions: tuple = ()  # per area: its config entry when it moves (offsets(t)), else None
    waypoints: np.ndarray | None = None  # (k, 2): the mission, the destination last
    waypoint_sides: np.ndarray | None = None  # (k,): each one's square side

    def mission(self) -> tuple[np.ndarray, np.ndarray]:
        if self.waypoints is None:
            return self.destination[None, :], np.array([self.square_side_m])
        return self.waypoints, self.waypoint_sides

    @staticmethod
    def in_square(c: np.ndarray, centre: np.ndarray, side) -> np.ndarray:
        """Points c (..., 2) inside the closed squares of ``side`` around ``centre``."""
        return np.all(np.abs(np.asarray(c) - centre) <= np.asarray(side)[..., None] / 2.0, axis=-1)

    def areas_at(self, t: float) -> tuple:
        """The jamming areas switched on at time t (an area is on for start_s <= t < end_s), each
        where it is at t."""
        motions = self.motions or (None,) * len(self.areas)
        windows = self.windows or ((-np.inf, np.inf),) * len(self.areas)
        out = []
        for a, (t0, t1), m in zip(self.areas, windows, motions):
            if t0 <= t < t1:
                out.append(a if m is None else a.shifted(*map(float, m.offsets(float(t)))))
        return tuple(out)

    def stop_rule(self, q: np.ndarray) -> bool:
        """The paper's stop rule: the centroid is inside the destination square (closed)."""
        c = q.mean(axis=0)
        half = self.square_side_m / 2.0
        return bool(np.all(np.abs(c - self.destination) <= half))


def build_scenario(cfg: RunConfig) -> Scenario:
    mv = cfg.controller.movement
    return Scenario(
        channel=cfg.channel.params(),
        movement=MovementParams(
            a_m=mv.destination_speed_mps,
            b_m=mv.slowdown_radius_m,
            a_0=mv.avoid_speed_mps,
            b_0=mv.avoid_outer_m,
            b_f=mv.avoid_inner_m,
            a_f=mv.edge_speed_mps,
            e_f=mv.edge_radius_m,
            turn=mv.turn,
        ),
        areas=tuple(a.solid() for a in cfg.jamming.areas),
        a_factor=cfg.jamming.a_factor,
        g_factor=cfg.jamming.g_factor,
        start_positions=np.array(cfg.swarm.positions_m, dtype=float).reshape(-1, 2),
        destination=np.array(cfg.destination.position_m, dtype=float),
        square_side_m=cfg.destination.square_side_m,
        known_jams=tuple(tuple(map(float, p)) for p in cfg.jamming.known_points_m),
        windows=tuple(a.window() for a in cfg.jamming.areas),
        motions=tuple(a if a.moves else None for a in cfg.jamming.areas),
        waypoints=cfg.destination.mission()[0], waypoint_sides=cfg.destination.mission()[1],
    )
