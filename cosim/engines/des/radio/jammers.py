"""Jammers that emit power (``[[jammers]]``, ``medium.channel = "sinr"``).

A jammer stands at ``position_m`` or flies through ``waypoints_m`` at ``speed_mps``
(at the first waypoint at t = 0; ``loop`` closes the path, else it stays at the
last point). While it emits, its power, through the same mean path loss as an
agent's (no shadowing, no fading), is interference at every receiver and
energy every CSMA sender senses. When it emits, within ``active_s``:

- ``constant``: always;
- ``pulse``: ``on_s`` on, ``off_s`` off, from the start of ``active_s``;
- ``random``: exponential on and off durations (means ``mean_on_s``,
  ``mean_off_s``), starting with an on period, drawn from the run's jammer
  stream (one child per jammer);
- ``reactive``: silent until it senses a transmission whose power at the
  jammer is >= ``sense_threshold_dbm``; it then emits for ``burst_s`` from
  ``reaction_delay_s`` after that transmission's start. It senses nothing
  while it emits.

The position used for a packet is the jammer's position at the packet's
start (airtimes are milliseconds).
"""

from __future__ import annotations

import bisect

import numpy as np

from cosim.models.radio import JammerPath, RadioParams, dbm_to_mw, mean_rx_dbm

__all__ = ["Jammers"]


class Jammers:
    """Every jammer's position, emission intervals and power (see the module docstring)."""

    def __init__(self, cfgs, params: RadioParams, seed_seq: np.random.SeedSequence):
        self.cfgs = list(cfgs)
        self.params = params
        self.m = len(self.cfgs)
        self.paths = [JammerPath.of(c) for c in self.cfgs]
        self.power_mw = np.array([float(dbm_to_mw(c.power_dbm)) for c in self.cfgs])
        kids = seed_seq.spawn(self.m) if self.m else []
        self.rngs = [np.random.default_rng(k) for k in kids]
        # random and reactive: emission intervals as sorted lists of starts and ends
        self.starts: list[list[float]] = [[] for _ in self.cfgs]
        self.ends: list[list[float]] = [[] for _ in self.cfgs]
        self.generated_to = [c.active_s[0] for c in self.cfgs]  # random: intervals drawn up to here
        self.bursts = np.zeros(self.m, dtype=np.int64)  # reactive: bursts emitted
        self.reactive = [j for j, c in enumerate(self.cfgs) if c.behaviour == "reactive"]

    # ------------------------------------------------------------ where
    def position(self, j: int, t: float) -> np.ndarray:
        return self.paths[j].at(t)

    def positions(self, t: float) -> np.ndarray:
        return np.array([p.at(t) for p in self.paths]).reshape(-1, 2)

    def power_at(self, j: int, pts: np.ndarray, t: float, z=None) -> np.ndarray:
        """Jammer j's power (mW) at points pts (altitudes ``z``; None: the jammer's) while it emits at t."""
        q = self.position(j, t)
        d = np.hypot(pts[:, 0] - q[0], pts[:, 1] - q[1])
        if z is not None:  # 3-D: the height between the jammer and each point
            d = np.hypot(d, np.asarray(z, float) - self.cfgs[j].altitude_m)
        return dbm_to_mw(mean_rx_dbm(d, self.params, self.cfgs[j].power_dbm))

    # ------------------------------------------------------------ when
    def intervals(self, j: int, a: float, b: float) -> list[tuple[float, float]]:
        """Jammer j's emission intervals overlapping [a, b), clipped to it."""
        c = self.cfgs[j]
        w0, w1 = c.active_s
        lo, hi = max(a, w0), min(b, w1)
        if lo >= hi:
            return []
        if c.behaviour == "constant":
            return [(lo, hi)]
        if c.behaviour == "pulse":
            cyc = c.on_s + c.off_s
            k = int(np.floor((lo - w0) / cyc))
            out = []
            while True:
                s = w0 + k * cyc
                if s >= hi:
                    return out
                e = s + c.on_s
                if e > lo:
                    out.append((max(s, lo), min(e, hi)))
                k += 1
        if c.behaviour == "random":
            self._draw_random(j, hi)
        starts, ends = self.starts[j], self.ends[j]
        k = bisect.bisect_right(ends, lo)
        out = []
        while k < len(starts) and starts[k] < hi:
            out.append((max(starts[k], lo), min(ends[k], hi)))
            k += 1
        return out

    def emitting(self, j: int, t: float) -> bool:
        return bool(self.intervals(j, t, np.nextafter(t, np.inf)))

    def _draw_random(self, j: int, upto: float) -> None:
        c, rng = self.cfgs[j], self.rngs[j]
        t = self.generated_to[j]
        while t < upto and t < c.active_s[1]:
            on = rng.exponential(c.mean_on_s)
            off = rng.exponential(c.mean_off_s)
            self.starts[j].append(t)
            self.ends[j].append(min(t + on, c.active_s[1]))
            t = t + on + off
        self.generated_to[j] = t

    def sense(self, t0: float, src_q: np.ndarray, tx_dbm: float, z: float | None = None,
              t1: float | None = None) -> None:
        """A transmission on air over [t0, t1) from src_q (at altitude z; None: the jammer's):
        reactive jammers that hear sense_time_s of it burst reaction_delay_s later."""
        for j in self.reactive:
            c = self.cfgs[j]
            if not c.active_s[0] <= t0 < c.active_s[1]:
                continue
            if self.ends[j] and self.ends[j][-1] > t0:  # emitting (or about to): it senses nothing
                continue
            if t1 is not None and t1 - t0 < c.sense_time_s:  # over before it could tell it is a frame
                continue
            q = self.position(j, t0)
            d = float(np.hypot(src_q[0] - q[0], src_q[1] - q[1]))
            if z is not None:
                d = float(np.hypot(d, z - c.altitude_m))
            if float(mean_rx_dbm(d, self.params, tx_dbm)) >= c.sense_threshold_dbm:
                s = t0 + c.sense_time_s + c.reaction_delay_s
                self.starts[j].append(s)
                self.ends[j].append(min(s + c.burst_s, c.active_s[1]))
                self.bursts[j] += 1

    def summary(self, t_end: float) -> list[dict]:
        """Per jammer, for run.json: behaviour, time spent emitting in [0, t_end], bursts (reactive)."""
        out = []
        for j, c in enumerate(self.cfgs):
            on = sum(b - a for a, b in self.intervals(j, 0.0, t_end)) if t_end > 0 else 0.0
            row = {"behaviour": c.behaviour, "power_dbm": c.power_dbm, "emitting_s": round(float(on), 6),
                   "emitting_fraction": round(float(on / t_end), 6) if t_end > 0 else None}
            if c.behaviour == "reactive":
                row["bursts"] = int(self.bursts[j])
            out.append(row)
        return out
