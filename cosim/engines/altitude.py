"""Each agent's altitude over time, beside its horizontal motion; shared by both engines.

``swarm.altitude_m`` gives the start altitudes. With ``controller.dimensions = 2`` every agent
holds its altitude (the altitude hold of an autopilot, taken as perfect): the altitudes never
change, and they matter only when they differ (altitude layering), through the 3-D distances of
the links, the jammers and the bodies. With ``controller.dimensions = 3`` the controller's
vertical step moves the agent: the point model by the step itself over the period, a vehicle
through its vertical envelope (``vehicle.max_climb_mps``, ``vehicle.max_vertical_accel_mps2``,
the lag ``vehicle.response_time_s``) on the physics step, with the wind's vertical component as
drift.

An agent's altitude over its current control period is kept at the physics steps' boundaries
(one step of h for the point model), straight in between, so anyone's altitude is known at any
instant (the radio asks at each transmission and reception); past the path's end it goes on at
its last vertical speed.
"""

from __future__ import annotations

import numpy as np

from cosim.models.vehicles import fly_vertical

__all__ = ["Altitude"]


class Altitude:
    """The altitudes of n agents (see the module docstring)."""

    def __init__(self, cfg, n: int):
        z0 = np.asarray(cfg.swarm.altitudes(), float).reshape(-1)
        if len(z0) != n:
            z0 = np.full(n, float(z0[0]) if len(z0) else 0.0)
        self.moving = cfg.controller.dimensions == 3
        #: the altitudes enter some distance (they differ, or they move): else every distance is 2-D
        level = n == 0 or bool(np.all(z0 == z0[0]))
        bounded = any(a.z_range_m is not None for a in cfg.jamming.areas)
        jammers_off_level = any(j.altitude_m != (z0[0] if n else 0.0) for j in cfg.jammers)
        self.matters = self.moving or not level or bounded or jammers_off_level
        self.h = cfg.time.control_period_s
        self.vehicle = cfg.vehicle.model != "point"
        if self.vehicle:
            self.k, self.dt = cfg.time.physics_steps()
            e = cfg.vehicle.envelope()
            self.max_climb, self.max_vaccel = e["max_climb_mps"], e["max_vertical_accel_mps2"]
            self.tau = e["response_time_s"]
        else:
            self.k, self.dt = 1, self.h
        w = tuple(cfg.wind.velocity_mps)
        self.wind_z = float(w[2]) if len(w) > 2 and self.vehicle else 0.0
        self.z0 = z0
        self.t0 = np.zeros(n)
        self.path = np.repeat(z0[:, None], self.k + 1, axis=1)
        self.vel = np.zeros((n, self.k + 1))
        self.vz_air = np.zeros(n)
        self.down = np.full(n, np.inf)

    def at(self, idx, ts) -> np.ndarray:
        """Altitude of agent idx[k] at time ts[k] (ts: one time, or one per agent)."""
        idx = np.asarray(idx)
        if not self.moving:
            return self.z0[idx]
        ts = np.broadcast_to(np.asarray(ts, float), idx.shape)
        s = (ts - self.t0[idx]) / self.dt
        j = np.clip(np.floor(s).astype(np.int64), 0, self.k - 1)
        f = np.minimum(s - j, 1.0)
        z0, z1 = self.path[idx, j], self.path[idx, j + 1]
        out = z0 + (z1 - z0) * f
        beyond = s > self.k
        if np.any(beyond):
            extra = ts[beyond] - self.t0[idx][beyond] - self.k * self.dt
            out[beyond] = self.path[idx[beyond], self.k] + self.vel[idx[beyond], self.k] * extra
        return out

    def all_at(self, t: float) -> np.ndarray:
        n = len(self.z0)
        return self.at(np.arange(n), np.full(n, t))

    def speeds_at(self, idx, ts) -> np.ndarray:
        """Vertical ground speed of agent idx[k] at ts[k] (0 while altitudes are held)."""
        idx = np.asarray(idx)
        if not self.moving:
            return np.zeros(len(idx))
        ts = np.broadcast_to(np.asarray(ts, float), idx.shape)
        if not self.vehicle:
            return self.vel[idx, 0]
        s = np.clip((ts - self.t0[idx]) / self.dt, 0, self.k)
        j = np.clip(np.floor(s).astype(np.int64), 0, self.k - 1)
        f = s - j
        return self.vel[idx, j] + (self.vel[idx, j + 1] - self.vel[idx, j]) * f

    def fly(self, idx: np.ndarray, t: float, climbs: np.ndarray) -> None:
        """From t, agents ``idx`` fly the vertical steps ``climbs`` (m over one control period:
        the command climbs / h for a vehicle); a stopped agent stays where it is."""
        if not self.moving or not len(idx):
            return
        idx = np.asarray(idx)
        climbs = np.where(self.down[idx] <= t, 0.0, np.asarray(climbs, float))
        z = self.at(idx, np.full(len(idx), t))
        if self.vehicle:
            air = np.where(self.down[idx] <= t, 0.0, self.vz_air[idx])
            zs, vs, end = fly_vertical(z, air, climbs / self.h, self.dt, self.k, self.max_climb, self.max_vaccel,
                                       self.tau, self.wind_z)
            stopped = self.down[idx] <= t
            zs[stopped], vs[stopped], end[stopped] = z[stopped][:, None], 0.0, 0.0
            self.vz_air[idx] = end
        else:
            zs = np.stack([z, z + climbs], 1)
            vs = np.repeat((climbs / self.h)[:, None], 2, axis=1)
        self.path[idx], self.vel[idx], self.t0[idx] = zs, vs, t

    def stop(self, i: int, t: float) -> None:
        """Agent i stops at t (a crash or a landing): it stays at the altitude it has then."""
        if self.moving:
            z = float(self.at(np.array([i]), np.array([t]))[0])
            s = (t - self.t0[i]) / self.dt
            after = np.arange(self.k + 1) >= s
            self.path[i, after] = z
            self.vel[i, after] = 0.0
            self.vz_air[i] = 0.0
        self.down[i] = min(self.down[i], t)
