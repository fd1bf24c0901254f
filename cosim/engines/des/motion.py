"""Motion between control ticks: held displacements.

Agent i decided at its last tick (time t0[i]) to move by disp[i] over one
control period h; at any instant t it is at q0[i] + disp[i] (t - t0[i]) / h.
So the medium can ask where anyone is at the instant of a transmission, and
the position at the next tick equals the discrete-time engine's q + step.
"""

from __future__ import annotations

import numpy as np

from cosim.engines.des.rows import take_rows

__all__ = ["Motion"]


class Motion:
    """Held displacements: agent i is at q0[i] + disp[i] (t - t0[i]) / h."""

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

    def velocities(self, idx=None) -> np.ndarray:
        """The velocity each agent holds (its displacement over one period / h)."""
        return (self.disp if idx is None else self.disp[idx]) / self.h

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
