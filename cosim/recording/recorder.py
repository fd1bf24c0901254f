"""The recorder: what an engine calls to write its run, and nothing else.

Samples (the observer's true measures beside what the agents perceive, one agents row per agent
and one metrics row), events (one at a time, or a list of rows of one kind), the agents'
localisation estimates, and the counters that go into run.json. The recorder is a sink: it
decides nothing about the run (the stop rule and a mission's waypoints are the engine's,
``cosim.engines.mission``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cosim.recording.observer import Observer
from cosim.recording.run_folder import RunFolder
from cosim.recording.signals import critical, poll

__all__ = ["Recorder"]


class Recorder:
    """The sinks of one run folder.

    ``localisation``: the run's LocalisationConfig when estimates.parquet is written, else None;
    ``progress``: called with the simulated time of every sample (the CLI's progress bar), or None.
    An engine hands over its counters once, with ``count_from``.
    """

    def __init__(self, folder: RunFolder, observer: Observer, localisation=None,
                 progress: Callable[[float], None] | None = None):
        self.folder = folder
        self.observer = observer
        self.localisation = localisation
        self.progress = progress
        self.counts: dict[str, int] = {}
        self.last_metrics: dict[str, float] = {}
        #: the packet log's writer (des with a packet log), else None
        self.packets = folder.tables.get("packets")
        #: the medium's packet counters (des), kept also when a run fails or is interrupted
        self.packet_counts: dict[str, int] | None = None
        #: the des radio's windows, groups and beacons sent alone (the channels without a MAC)
        self.radio_counts: dict[str, int] | None = None
        #: the shared channel's jammers: a callable giving their summary for run.json, or None
        self.jammer_summary: Callable[[], list] | None = None
        #: the bodies' collisions, near misses, separation, speeds and accelerations, or None
        self.physics_summary: Callable[[], dict] | None = None
        #: the agents' altitudes (``cosim.engines.altitude.Altitude``), set by the engine; events
        #: take their agent's altitude from it
        self.altitude = None

    def count_from(self, packets: dict | None = None, radio: dict | None = None,
                   jammers: Callable[[], list] | None = None, physics: Callable[[], dict] | None = None) -> None:
        """The counters an engine keeps (live dicts, or callables giving a summary, read when the run
        ends, whatever way it ends)."""
        self.packet_counts = packets
        self.radio_counts = radio
        self.jammer_summary = jammers
        self.physics_summary = physics

    def event(self, t: float, agent: int, kind: str, x: float, y: float, jam=None, peer=None, hops=None, latency_s=None,
              waypoint=None):
        self.counts[kind] = self.counts.get(kind, 0) + 1
        jx, jy = (None, None) if jam is None else jam
        self.folder.tables["events"].append_row(t, agent, kind, x, y, jx, jy, peer, hops, latency_s, waypoint,
                                                self._z(t, agent))

    def _z(self, t: float, agent: int) -> float:
        """The altitude of ``agent`` at t (agent -1: the swarm's mean altitude)."""
        alt = self.altitude
        if alt is None:
            return 0.0
        if not alt.moving:  # held altitudes: a look-up (events are many; no array per row)
            return float(alt.z0[agent]) if agent >= 0 else (float(alt.z0.mean()) if len(alt.z0) else 0.0)
        if agent < 0:
            return float(alt.all_at(t).mean()) if len(alt.z0) else 0.0
        return float(alt.at(np.array([agent]), np.array([t]))[0])

    def events(self, kind: str, rows: list[tuple]) -> None:
        """Many events of one kind at once (a beacon's learned points): each row the tuple
        ``event`` writes but the altitude, (t, agent, kind, x, y, jam x, jam y, peer, hops,
        latency_s, waypoint)."""
        if rows:
            self.counts[kind] = self.counts.get(kind, 0) + len(rows)
            self.folder.tables["events"].append_rows([r + (self._z(r[0], r[1]),) for r in rows])

    def estimates(self, t: float, agent: int, points: np.ndarray, detected_s: np.ndarray) -> None:
        """Write agent's estimate of the jamming areas at t from the points it knows (localisation)."""
        from cosim.models.localise import estimate

        w = self.folder.tables.get("estimates")
        if w is None or not len(points):
            return
        loc = self.localisation
        for e in estimate(points, detected_s, t, loc.cluster_distance_m, loc.half_life_s):
            w.append_row(t, agent, e["cluster"], e["x_m"], e["y_m"], e["radius_m"], e["hull_area_m2"],
                         e["n_points"], e["mean_age_s"])

    def sample(self, t: float, q, v, isolated, fs, known_jams, perceived=None, energy=None) -> None:
        """One sample at time t (``Observer.measure`` has the arguments; the altitudes come from
        ``altitude``): both tables get their rows together, with a signal held back in between, so
        an interrupted run never has an agents sample without its metrics row (or the reverse)."""
        z = vz = None
        if self.altitude is not None:
            n = len(q)
            z = self.altitude.all_at(t)
            vz = self.altitude.speeds_at(np.arange(n), np.full(n, t))
        agents_cols, row = self.observer.measure(t, q, v, isolated, fs, known_jams, perceived, energy, z, vz,
                                                 self.altitude is not None and self.altitude.matters)
        with critical():
            self.folder.tables["agents"].append(**agents_cols)
            self.folder.tables["metrics"].append(**{k: [v_] for k, v_ in row.items()})
            self.last_metrics = row

    def sampled(self, t: float) -> None:
        """After a sample and the engine's mission check: the heartbeat, the progress bar, and an
        interrupt a finalizer swallowed (cosim.recording.signals)."""
        self.folder.heartbeat(t)
        if self.progress is not None:
            self.progress(t)
        poll()
