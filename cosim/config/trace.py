"""Recorded trajectories as a mobility model (``mobility.model = "trace"``): a CSV with one row per
(time, agent), columns ``t_s``, ``agent``, ``x_m``, ``y_m`` (agents.parquet's names, so a run's
``cosim export --format csv`` agents.csv replays it); other columns are ignored. Each agent moves
in a straight line at constant speed from one of its rows to the next, stands at its first
position before its first row and at its last after its last."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Trace", "read_trace", "COLUMNS"]

COLUMNS = ("t_s", "agent", "x_m", "y_m")


@dataclass(frozen=True)
class Trace:
    """Per agent (0 .. n-1): its row times (increasing) and positions."""

    times: tuple
    points: tuple

    @property
    def n(self) -> int:
        return len(self.times)

    def starts(self) -> np.ndarray:
        return np.array([p[0] for p in self.points])

    def at(self, i: int, t: float) -> np.ndarray:
        """Agent i's position at t (linear between rows)."""
        ts, ps = self.times[i], self.points[i]
        return np.array([np.interp(t, ts, ps[:, 0]), np.interp(t, ts, ps[:, 1])])

    def max_speed(self) -> float:
        v = [np.hypot(*np.diff(p, axis=0).T) / np.diff(t) for t, p in zip(self.times, self.points) if len(t) > 1]
        return float(max((x.max() for x in v if len(x)), default=0.0))


def read_trace(path: str | Path) -> Trace:
    """The trace in ``path``; ValueError naming the file, the column or row and what is allowed."""
    import pandas as pd

    p = Path(path)
    try:
        df = pd.read_csv(p)
    except FileNotFoundError:
        raise ValueError(f"{p}: no such file") from None
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise ValueError(f"{p}: not a readable CSV ({str(exc).splitlines()[0][:120]})") from None
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{p}: no column {', '.join(missing)} (a trace has {', '.join(COLUMNS)}; found "
                         f"{', '.join(map(str, df.columns[:8]))})")
    for c in COLUMNS:
        v = pd.to_numeric(df[c], errors="coerce")
        bad = np.flatnonzero(~np.isfinite(v.to_numpy(float)))
        if len(bad):
            raise ValueError(f"{p}: row {int(bad[0]) + 2}, column {c}: {df[c].iloc[bad[0]]!r} is not a finite number")
        df[c] = v
    if (df.agent != df.agent.round()).any() or (df.agent < 0).any():
        raise ValueError(f"{p}: column agent: agent ids are whole numbers from 0")
    ids = sorted(df.agent.astype(int).unique())
    if ids != list(range(len(ids))):
        gap = next(k for k, a in enumerate(ids) if a != k)
        raise ValueError(f"{p}: column agent: agents are 0 .. n-1 with none missing (no rows for agent {gap})")
    times, points = [], []
    for _, g in df.assign(agent=df.agent.astype(int)).groupby("agent", sort=True):
        g = g.sort_values("t_s", kind="stable")
        t = g.t_s.to_numpy(float)
        if len(t) > 1 and (np.diff(t) <= 0).any():
            k = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise ValueError(f"{p}: agent {int(g.agent.iloc[0])} has two rows at t_s = {t[k]:g}")
        times.append(t)
        points.append(g[["x_m", "y_m"]].to_numpy(float))
    return Trace(tuple(times), tuple(points))
