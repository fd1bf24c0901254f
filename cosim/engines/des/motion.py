"""Motion between control ticks: held displacements (the point model), or flown paths (a vehicle).

Agent i decided at its last tick (time t0[i]) to move by disp[i] over one
control period h; at any instant t it is at q0[i] + disp[i] (t - t0[i]) / h.
So the medium can ask where anyone is at the instant of a transmission, and
the position at the next tick equals the discrete-time engine's q + step.
"""

from __future__ import annotations

import numpy as np

from cosim.engines.des.rows import take_rows

__all__ = ["Motion", "VehicleMotion"]


class Motion:
    """Held displacements: agent i is at q0[i] + disp[i] (t - t0[i]) / h."""

    #: the agents' altitudes (``cosim.engines.altitude.Altitude``), set by the engine
    alt = None

    def __init__(self, q: np.ndarray, h: float):
        q = np.asarray(q, dtype=float)
        # one row per agent (x0, y0, dx, dy, t0), so that the positions of many links at their own
        # times (positions_at) gather each agent's state at once; q0, disp and t0 are views into it
        self._state = np.zeros((len(q), 5))
        self.q0 = self._state[:, 0:2]
        self.disp = self._state[:, 2:4]
        self.t0 = self._state[:, 4]
        self.q0[:] = q
        self.h = h

    def positions(self, t: float, idx=None) -> np.ndarray:
        """Positions at t of every agent, or of agents ``idx``."""
        if idx is None:
            return self.q0 + self.disp * ((t - self.t0) / self.h)[:, None]
        return self.q0[idx] + self.disp[idx] * ((t - self.t0[idx]) / self.h)[:, None]

    def positions_at(self, idx: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """Position of agent idx[k] at time ts[k], for each k, shape (k, 2)."""
        return np.stack(self.positions_at_xy(idx, ts), -1)

    def positions_at_xy(self, idx: np.ndarray, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``positions_at`` as its x and y columns (each contiguous: the arithmetic on whole
        columns is three times faster than on the interleaved (k, 2) layout; same numbers)."""
        s = take_rows(self._state, idx)
        f = (ts - s[:, 4]) / self.h
        return s[:, 0] + s[:, 2] * f, s[:, 1] + s[:, 3] * f

    def position(self, i: int, t: float) -> np.ndarray:
        return self.q0[i] + self.disp[i] * ((t - self.t0[i]) / self.h)

    def velocities(self, idx=None, ts=None) -> np.ndarray:
        """The velocity each agent holds (its displacement over one period / h; the same at any
        time ``ts``)."""
        return (self.disp if idx is None else self.disp[idx]) / self.h

    def hold(self, i: int, t: float, step: np.ndarray) -> None:
        """From time t, move by ``step`` over the next control period."""
        self.q0[i] = self.position(i, t)
        self.t0[i] = t
        self.disp[i] = step

    def hold_many(self, idx: np.ndarray, t: float, steps: np.ndarray) -> None:
        """``hold`` for several agents at once (same arithmetic, element by element); a stopped
        agent holds still."""
        if self.down is not None:
            steps = np.where((self.down[idx] <= t)[:, None], 0.0, steps)
        self.q0[idx] = self.positions(t, idx)
        self.t0[idx] = t
        self.disp[idx] = steps

    def speeds(self) -> np.ndarray:
        return np.hypot(self.disp[:, 0], self.disp[:, 1]) / self.h

    def planned_speeds(self, steps: np.ndarray) -> np.ndarray:
        """The speeds the steps ``steps`` make (for the medium's candidate margin)."""
        return np.hypot(steps[:, 0], steps[:, 1]) / self.h

    def period(self, t: float):
        """Every agent's straight path over the period from t: (paths (n, 2, 2), velocities, h)."""
        paths = np.stack([self.q0, self.q0 + self.disp], axis=1)
        v = self.disp / self.h
        return paths, np.stack([v, v], axis=1), self.h

    #: when each agent stopped (a crash), None while none has
    down = None

    def stop(self, i: int, t: float) -> None:
        """Agent i stops at t (a crash): it stays where it is from then on, its radio falls silent."""
        if self.down is None:
            self.down = np.full(len(self.t0), np.inf)
        self.hold(i, t, np.zeros(2))
        self.down[i] = min(self.down[i], t)

    def silent(self, idx: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """Which of agents ``idx`` have stopped (and fallen silent) by ``ts``."""
        if self.down is None:
            return np.zeros(len(idx), bool)
        return self.down[idx] <= ts


class VehicleMotion:
    """Motion on flown paths (``vehicle.model`` other than point): each agent's path over its
    current control period at the physics steps' boundaries (``Vehicles.fly``), straight between
    them, so anyone's position is known at any instant; past the path's end an agent goes on at
    its last velocity. The same interface as ``Motion``."""

    alt = None  # as Motion's

    def __init__(self, vehicles, q: np.ndarray, h: float):
        q = np.asarray(q, dtype=float)
        self.vehicles = vehicles
        self.h = h
        self.k, self.dt = vehicles.k, vehicles.dt
        n = len(q)
        self.q0 = q.copy()  # positions at the start (Control reads its length)
        self.t0 = np.zeros(n)
        self.path = np.repeat(q[:, None, :], self.k + 1, axis=1)
        self.vel = np.repeat(vehicles.state.v[:, None, :], self.k + 1, axis=1)
        self.path[:] += self.vel * (np.arange(self.k + 1) * self.dt)[None, :, None]
        self.down = np.full(n, np.inf)  # when each agent stopped (crashed or landed)

    def _at(self, idx: np.ndarray, ts: np.ndarray) -> np.ndarray:
        s = (np.asarray(ts, float) - self.t0.take(idx)) / self.dt
        j = np.floor(s).astype(np.int64)
        np.clip(j, 0, self.k - 1, out=j)
        f = np.minimum(s - j, 1.0)[:, None]
        # rows of the paths as one (n (k + 1), 2) table: one gather per end, not two index arrays
        flat = idx * (self.k + 1) + j
        rows = self.path.reshape(-1, 2)
        p0, p1 = rows.take(flat, axis=0), rows.take(flat + 1, axis=0)
        out = p0 + (p1 - p0) * f
        beyond = s > self.k
        if beyond.any():  # after the path's end (no tick yet): on at the last velocity
            extra = (np.asarray(ts, float)[beyond] - self.t0[idx][beyond] - self.k * self.dt)[:, None]
            out[beyond] = self.path[idx[beyond], self.k] + self.vel[idx[beyond], self.k] * extra
        return out

    def positions(self, t: float, idx=None) -> np.ndarray:
        idx = np.arange(len(self.t0)) if idx is None else np.asarray(idx)
        return self._at(idx, np.full(len(idx), t))

    def positions_at(self, idx: np.ndarray, ts: np.ndarray) -> np.ndarray:
        return self._at(np.asarray(idx), ts)

    def positions_at_xy(self, idx: np.ndarray, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = self._at(np.asarray(idx), ts)
        return q[:, 0].copy(), q[:, 1].copy()

    def position(self, i: int, t: float) -> np.ndarray:
        return self._at(np.array([i]), np.array([t]))[0]

    def velocities(self, idx=None, ts=None) -> np.ndarray:
        """Ground velocities at ``ts`` (each agent's own time), else at the end of its path."""
        idx = np.arange(len(self.t0)) if idx is None else np.asarray(idx)
        if ts is None:
            return self.vel[idx, self.k]
        s = np.clip((np.asarray(ts, float) - self.t0.take(idx)) / self.dt, 0, self.k)
        j = np.floor(s).astype(np.int64)
        np.clip(j, 0, self.k - 1, out=j)
        f = (s - j)[:, None]
        flat = idx * (self.k + 1) + j
        rows = self.vel.reshape(-1, 2)
        v0 = rows.take(flat, axis=0)
        return v0 + (rows.take(flat + 1, axis=0) - v0) * f

    def hold(self, i: int, t: float, step: np.ndarray) -> None:
        self.hold_many(np.array([i]), t, np.asarray(step, float)[None, :])

    def hold_many(self, idx: np.ndarray, t: float, steps: np.ndarray) -> None:
        """Fly agents ``idx`` from t for one control period under the commands ``steps / h``."""
        idx = np.asarray(idx)
        if not len(idx):
            return
        paths, vels = self.vehicles.fly(idx, steps)
        self.path[idx], self.vel[idx], self.t0[idx] = paths, vels, t

    def planned_speeds(self, steps: np.ndarray) -> np.ndarray:
        """The speeds the commands ``steps`` can make (for the medium's candidate margin)."""
        return np.minimum(np.hypot(steps[:, 0], steps[:, 1]) / self.h, self.vehicles.speed_bound)

    def speeds(self) -> np.ndarray:
        return np.full(len(self.t0), self.vehicles.speed_bound)

    def period(self, t: float):
        """Every agent's path and ground velocities over the period from t, at steps of dt."""
        return self.path, self.vel, self.dt

    def stop(self, i: int, t: float) -> None:
        """Agent i stops at t (a crash or a landing): it stays where it is, its radio falls silent."""
        q = self.position(i, t)
        s = (t - self.t0[i]) / self.dt
        after = np.arange(self.k + 1) >= s
        self.path[i, after] = q
        self.vel[i, after] = 0.0
        self.vehicles.landed[i] = True
        self.vehicles.state.q[i], self.vehicles.state.v[i], self.vehicles.state.v_air[i] = q, 0.0, 0.0
        self.down[i] = min(self.down[i], t)

    def silent(self, idx: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """Which of agents ``idx`` have stopped (and fallen silent) by ``ts``."""
        return self.down[idx] <= ts
