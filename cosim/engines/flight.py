"""The physical side of a run, shared by both engines: the vehicles that fly the controller's
commands (``Vehicles``: envelope, physics step, wind, energy, battery) and the bodies that can
touch (``Physics``: collisions found between physics steps, near misses, minimum separation,
speed and acceleration percentiles: the run's physical plausibility, in run.json ``physics``).

The controller's step ``s`` over a control period h is a velocity command ``s / h``; a vehicle
model flies it for h on ``time.physics_step_s`` (``cosim.models.vehicles``) and gives the path at
the physics steps' boundaries. The point model (the paper's) is not a ``Vehicles``: the engines
move it by the step itself, and ``Physics`` sees its straight segment per period.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cosim.models.collisions import closest_approaches
from cosim.models.vehicles import Envelope, RotaryWing, VehicleState, fly, gust_step, rotary_wing_power

__all__ = ["Vehicles", "Physics"]


class Vehicles:
    """The vehicles of n agents: their state, the path each flies over its current control period,
    their energy. ``rng``: the run's wind stream (gusts)."""

    def __init__(self, cfg, q0: np.ndarray, destination: np.ndarray, rng: np.random.Generator):
        vc = cfg.vehicle
        e = vc.envelope()
        self.env = Envelope(vc.model, e["max_speed_mps"], e["max_accel_mps2"], e["response_time_s"],
                            e["min_speed_mps"], e["max_bank_deg"])
        self.h = cfg.time.control_period_s
        self.k, self.dt = cfg.time.physics_steps()
        n = len(q0)
        q0 = np.asarray(q0, float)
        heading = np.arctan2(*(np.asarray(destination, float) - q0).T[::-1])  # towards the destination
        v_air = np.zeros((n, 2))
        if vc.model == "fixed_wing":  # it cannot hover: it starts at its smallest speed, heading home
            v_air = e["min_speed_mps"] * np.stack([np.cos(heading), np.sin(heading)], -1)
        w = cfg.wind
        self.wind0 = np.asarray(w.velocity_mps, float)[:2]  # the vertical part: cosim.engines.altitude
        self.gust_sigma, self.gust_tau = w.gust_sigma_mps, w.gust_time_s
        self.gust = np.zeros((n, 2))
        self.rng = rng
        self.state = VehicleState(q0.copy(), v_air + self.wind0, v_air, heading)
        en = cfg.energy
        self.energy_model = en.model
        self.rotor = RotaryWing(en.blade_profile_w, en.induced_w, en.tip_speed_mps, en.induced_velocity_mps,
                                en.fuselage_drag_ratio, en.air_density_kgpm3, en.rotor_solidity, en.rotor_area_m2)
        self.j_per_bit = en.j_per_bit
        self.battery_j = en.battery_j
        self.reserve_j = en.reserve_j
        self.energy_j = np.zeros(n)  # used so far
        self.landed = np.zeros(n, bool)

    @property
    def speed_bound(self) -> float:
        """No ground speed exceeds this: the envelope, the steady wind and 5 gust sigmas."""
        return self.env.max_speed_mps + float(np.hypot(*self.wind0)) + 5.0 * np.sqrt(2.0) * self.gust_sigma

    def _winds(self, rows: np.ndarray) -> np.ndarray | None:
        """The air's ground velocity at each physics step boundary of the period, (k + 1, m, 2)."""
        if self.gust_sigma <= 0:
            if not self.wind0.any():
                return None
            return np.broadcast_to(self.wind0, (self.k + 1, len(rows), 2))
        out = np.empty((self.k + 1, len(rows), 2))
        g = self.gust[rows]
        out[0] = self.wind0 + g
        for j in range(self.k):
            g = gust_step(g, self.dt, self.gust_sigma, self.gust_tau, self.rng.standard_normal((len(rows), 2)))
            out[j + 1] = self.wind0 + g
        self.gust[rows] = g
        return out

    def fly(self, rows: np.ndarray, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fly agents ``rows`` for one control period under the commands ``steps / h``; returns
        their paths (m, k + 1, 2) and ground velocities (m, k + 1, 2) at the physics steps'
        boundaries. A landed agent stays where it is."""
        st = self.state
        sub = VehicleState(st.q[rows], st.v[rows], st.v_air[rows], st.heading[rows])
        cmd = np.asarray(steps, float) / self.h
        winds = self._winds(rows)
        qs, vs, end = fly(sub, cmd, self.dt, self.k, self.env, winds)
        down = self.landed[rows]
        if down.any():
            qs[down] = sub.q[down][:, None, :]
            vs[down] = 0.0
            end.q[down], end.v[down], end.v_air[down] = sub.q[down], 0.0, 0.0
        st.q[rows], st.v[rows], st.v_air[rows], st.heading[rows] = end.q, end.v, end.v_air, end.heading
        if self.energy_model == "rotary_wing":  # P(airspeed) at each step's end, times dt
            air = vs if winds is None else vs - np.transpose(winds, (1, 0, 2))
            p = rotary_wing_power(np.hypot(air[:, 1:, 0], air[:, 1:, 1]), self.rotor)
            self.energy_j[rows] += np.where(down, 0.0, p.sum(axis=1) * self.dt)
        return qs, vs

    def add_transmitted(self, bits: np.ndarray) -> None:
        """Energy of the bits each agent transmitted (J per bit)."""
        if self.j_per_bit:
            self.energy_j += self.j_per_bit * np.asarray(bits, float)

    def newly_empty(self) -> np.ndarray:
        """Agents whose battery reached its reserve since the last call (they land)."""
        if self.battery_j is None:
            return np.zeros(0, np.int64)
        hit = ~self.landed & (self.battery_j - self.energy_j <= self.reserve_j)
        self.landed |= hit
        return np.nonzero(hit)[0]


def _quantiles(hist: np.ndarray, width: float, qs=(0.5, 0.9, 0.99)) -> list[float | None]:
    total = int(hist.sum())
    if not total:
        return [None] * len(qs)
    c = np.cumsum(hist)
    return [round(float((np.searchsorted(c, q * total) + 0.5) * width), 3) for q in qs]


class Physics:
    """Bodies of radius ``vehicle.body_radius_m`` on the flown paths: a ``collision`` event at the
    first contact of each encounter (``collision.response = "crash"``: both stop from then on),
    near misses (a pair closer than ``collision.near_miss_m`` without touching, one per
    encounter), the smallest separation, and histograms of the speeds and accelerations flown."""

    BIN = 0.01  # m/s and m/s^2 per histogram bin
    BINS = 100_000  # up to 1000 m/s (m/s^2); above, counted in the last bin and in the maximum

    def __init__(self, cfg, event: Callable):
        self.contact_m = 2.0 * cfg.vehicle.body_radius_m
        self.near_m = cfg.collision.near_miss_m
        self.crash = cfg.collision.response == "crash"
        self.event = event
        self.collisions = 0
        self.near_misses = 0
        self.min_separation = np.inf
        self.touching: set[tuple[int, int]] = set()
        self.near: set[tuple[int, int]] = set()
        self.crashed: dict[int, float] = {}
        self.speed_hist = np.zeros(self.BINS, np.int64)
        self.accel_hist = np.zeros(self.BINS, np.int64)
        self.speed_max = self.accel_max = self.climb_max = 0.0
        self.v_last: np.ndarray | None = None

    def _tally(self, hist: np.ndarray, x: np.ndarray) -> float:
        x = np.asarray(x, float).ravel()
        if not len(x):
            return 0.0
        np.add.at(hist, np.minimum((x / self.BIN).astype(np.int64), self.BINS - 1), 1)  # (no 100k-bin temporary)
        return float(x.max())

    def period(self, t0: float, dt: float, paths: np.ndarray, vels: np.ndarray,
               jumps: bool = False, alt=None) -> list[tuple[float, int, int]]:
        """One control period of every agent from t0: paths and ground velocities (n, k + 1, 2) at
        steps of dt. ``jumps``: the point model, whose velocity is constant over a period and jumps
        between periods (its acceleration is that jump over h = dt); a vehicle's changes within
        the period. Returns the new contacts (t, i, j), in time order (the caller logs them and, on
        crash, stops the bodies)."""
        self.speed_max = max(self.speed_max, self._tally(self.speed_hist, np.hypot(*vels[:, 1:].transpose(2, 0, 1))))
        if not jumps:
            acc = np.hypot(*(vels[:, 1:] - vels[:, :-1]).transpose(2, 0, 1)) / dt
        elif self.v_last is not None:
            acc = np.hypot(*(vels[:, 0] - self.v_last).T) / dt
        else:
            acc = np.zeros(0)
        self.accel_max = max(self.accel_max, self._tally(self.accel_hist, acc))
        self.v_last = vels[:, -1].copy()
        if alt is not None and alt.matters:  # the bodies in 3-D: the altitudes at the same instants
            if alt.moving:
                self.climb_max = max(self.climb_max, float(np.abs(alt.vel).max()) if alt.vel.size else 0.0)
            zs = alt.path if alt.path.shape[1] == paths.shape[1] else np.repeat(alt.path[:, -1:], paths.shape[1], 1)
            paths = np.concatenate([paths, zs[:, :, None]], axis=2)
        ap = closest_approaches(paths, t0, dt, self.contact_m, self.near_m)
        if len(ap.closest_m):
            self.min_separation = min(self.min_separation, float(ap.closest_m.min()))
        contacts = []
        now_touch, now_near = set(), set()
        for i, j, c, tc in zip(ap.i.tolist(), ap.j.tolist(), ap.closest_m.tolist(), ap.contact_s.tolist()):
            if tc == tc:  # a contact this period
                now_touch.add((i, j))
                if (i, j) not in self.touching and i not in self.crashed and j not in self.crashed:
                    contacts.append((tc, i, j))
            elif c < self.near_m:
                now_near.add((i, j))
                if (i, j) not in self.near and (i, j) not in self.touching:
                    self.near_misses += 1
        self.touching, self.near = now_touch, now_near
        contacts.sort()
        self.collisions += len(contacts)
        return contacts

    def summary(self) -> dict:
        sp = _quantiles(self.speed_hist, self.BIN)
        ac = _quantiles(self.accel_hist, self.BIN)
        return {
            "collisions": self.collisions, "near_misses": self.near_misses,
            "min_separation_m": None if not np.isfinite(self.min_separation) else round(self.min_separation, 4),
            "crashed": sorted(self.crashed), "speed_p50_mps": sp[0], "speed_p90_mps": sp[1], "speed_p99_mps": sp[2],
            "speed_max_mps": round(self.speed_max, 3), "accel_p50_mps2": ac[0], "accel_p90_mps2": ac[1],
            "accel_p99_mps2": ac[2], "accel_max_mps2": round(self.accel_max, 3),
            "climb_max_mps": round(self.climb_max, 3),
        }
