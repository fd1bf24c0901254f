"""The ``lockstep`` engine: the paper's discrete-time loop with oracle knowledge.

Every agent knows every true position at once and the swarm shares one global
list of jam points, as in the authors' MATLAB code. Every choice of that code
is a config option (docs/config.md):

- ``lockstep.update``: "gauss_seidel" (agents one after another, each seeing
  the already-moved earlier ones: the authors' code) or "synchronous";
- ``controller.movement.repeat``: M_i once per step, or once per other agent
  (n - 1 times: the authors' code);
- ``controller.movement.start_s``: movement acts in steps starting at or after
  this time (iteration 25 = 24 s in the authors' code for Figs 3, 4, 6);
- ``detection.reverse_factor`` and ``detection.isolation_test``.

With ``destination.waypoints_m`` every agent steers to the first waypoint the
swarm's true centroid has not reached yet (``cosim.engines.mission``).

Iteration k (k = 1..K) moves time from (k - 1) h to k h. An agent whose
isolation test fires does not take the step it computed: it moves back by
reverse_factor times the step it took in the previous iteration, and the step
it computed but did not take becomes "the previous step".
"""

from __future__ import annotations

import numpy as np

from cosim.behaviour import make_behaviour
from cosim.config import RunConfig
from cosim.engines.altitude import Altitude
from cosim.engines.flight import Physics, Vehicles
from cosim.engines.mission import Mission
from cosim.engines.scenario import Scenario
from cosim.models.controllers import nearest_points
from cosim.models.links import link_state
from cosim.models.step import AgentViews, link_centroids
from cosim.recording.recorder import Recorder

__all__ = ["LockstepEngine", "run_lockstep"]


class LockstepEngine:
    """One lockstep run: the loop's state under the names the des engine gives the same things
    (``mission``, ``behaviour``, ``prev_step``, ``last_linked``, ``last_peers``). ``run()``
    returns the simulated time reached (s): after time.steps iterations, or as soon as the stop
    rule holds when time.stop_at_rule is set."""

    def __init__(self, cfg: RunConfig, sc: Scenario, rec: Recorder, mission: Mission | None = None):
        self.cfg, self.sc, self.rec = cfg, sc, rec
        self.mission = mission if mission is not None else Mission(sc, cfg.time.stop_at_rule, rec.event)
        self.n = cfg.n_agents
        self.h = cfg.time.control_period_s
        self.gauss_seidel = cfg.lockstep.update == "gauss_seidel"
        self.behaviour = make_behaviour(cfg, sc)
        self.q = sc.start_positions.copy()
        self.prev_step = np.zeros_like(self.q)
        self.last_linked = np.full_like(self.q, np.nan)  # the last step taken while linked (NaN: never)
        # where its neighbours were at that tick (kept for the rejoin back-off only)
        self.last_peers = np.full_like(self.q, np.nan) if cfg.detection.backoff == "rejoin" else None
        self.jams: list[tuple[float, float]] = list(sc.known_jams)
        self.born: list[float] = [0.0] * len(self.jams)  # each point's detection time (the config's: 0)
        self.ttl = cfg.detection.jam_point_ttl_s
        self.waypoints, _ = sc.mission()
        self.vehicles = None
        if cfg.vehicle.model != "point":  # the gusts' stream: lockstep draws nothing else
            rng = np.random.default_rng(np.random.SeedSequence(cfg.seed).spawn(1)[0])
            self.vehicles = Vehicles(cfg, self.q, sc.destination, rng)
            self._paths = np.zeros((self.n, self.vehicles.k + 1, 2))
            self._vels = np.zeros((self.n, self.vehicles.k + 1, 2))
        self.stopped = np.zeros(self.n, bool)  # crashed or landed: moves no more
        # detection.per_encounter: isolated at the last step and not linked since (no new point)
        self.per_encounter = cfg.detection.per_encounter
        self.in_isolation = np.zeros(self.n, bool)
        self.physics = Physics(cfg, rec.event)
        rec.count_from(physics=self.physics.summary)
        self.alt = Altitude(cfg, self.n)
        rec.altitude = self.alt
        self.z = self.alt.z0.copy()  # each agent's altitude now (Gauss-Seidel: the moved ones' new one)

    def live_jams(self, t: float) -> list:
        """The global list, without the points older than detection.jam_point_ttl_s at t."""
        if self.ttl is None:
            return self.jams
        return [p for p, b in zip(self.jams, self.born) if t - b < self.ttl]

    def step_rows(self, rows: np.ndarray, q_now: np.ndarray, t: float, areas: tuple, v_now: np.ndarray):
        """The behaviour's step of agents ``rows`` on oracle views, and those views."""
        # the current waypoint: the next one the true centroid has not reached (an oracle, like the rest)
        target = self.waypoints[self.mission.next_waypoint]
        views = oracle_views(rows, q_now, t, areas, v_now, self.prev_step[rows], self.live_jams(t), self.sc,
                             self.last_linked[rows], target,
                             None if self.last_peers is None else self.last_peers[rows],
                             self.z if self.alt.matters else None, self.alt.moving)
        return self.behaviour.step(views), views

    def climb(self, rows: np.ndarray, t: float, st) -> None:
        """Agents ``rows`` fly their vertical steps from t (controller.dimensions = 3)."""
        if self.alt.moving:
            c = np.zeros(len(rows)) if st.climb is None else np.asarray(st.climb, float)
            self.alt.fly(rows, t, np.where(self.stopped[rows], 0.0, c))
            self.z[rows] = self.alt.path[rows, -1]

    def sample(self, t: float, v: np.ndarray, isolated: np.ndarray, fs: np.ndarray) -> None:
        n, q = self.n, self.q
        energy = None if self.vehicles is None or self.vehicles.energy_model == "none" else self.vehicles.energy_j
        self.rec.sample(t, q, v, isolated, fs, np.full(n, len(self.jams)), energy=energy)
        self.mission.check(t, q)
        self.rec.sampled(t)
        if self.rec.localisation is not None:  # the one global list: agent -1
            live = [(p, b) for p, b in zip(self.jams, self.born) if self.ttl is None or t - b < self.ttl]
            self.rec.estimates(t, -1, np.array([p for p, _ in live], float).reshape(-1, 2),
                               np.array([b for _, b in live], float))

    def run(self) -> float:
        n, h, cfg = self.n, self.h, self.cfg
        t = 0.0
        v0 = np.zeros_like(self.q) if self.vehicles is None else self.vehicles.state.v.copy()
        self.sample(t, v0, np.zeros(n, bool), np.zeros((3, n)))
        if self.mission.stop_requested:
            return t
        v = np.zeros_like(self.q)  # the step each agent flew last, per second
        for k in range(1, cfg.time.steps + 1):
            t_start = (k - 1) * h
            q_old = self.q.copy()
            if self.gauss_seidel:
                iso_all, fs = self.one_after_another(t_start, v)
            else:
                iso_all, fs = self.all_at_once(t_start, v)
            self.fly_period(t_start, q_old, (self.q - q_old) / h)
            v = (self.q - q_old) / h if self.vehicles is None else self.vehicles.state.v.copy()
            t = k * h
            if k % cfg.output.sample_every_steps == 0 or k == cfg.time.steps:
                self.sample(t, (self.q - q_old) / h if self.vehicles is None else v, iso_all, fs)
            else:
                self.mission.check(t, self.q)
            if self.mission.stop_requested:
                break
        return t

    def move(self, rows: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Where agents ``rows`` are after the period: at q + step (the point model), or where their
        vehicles flew the commands step / h (the paths kept for ``fly_period``)."""
        if self.vehicles is None:
            return self.q[rows] + steps
        paths, vels = self.vehicles.fly(rows, steps)
        self._paths[rows], self._vels[rows] = paths, vels
        return paths[:, -1]

    def fly_period(self, t0: float, q_old: np.ndarray, v: np.ndarray) -> None:
        """The bodies on the period's paths (collisions are logged at their instants; a crash stops
        both bodies from the next period on); a battery at its reserve lands its agent."""
        if self.vehicles is None:
            paths, vels, dt = np.stack([q_old, self.q], 1), np.stack([v, v], 1), self.h
        else:
            paths, vels, dt = self._paths, self._vels, self.vehicles.dt
        for tc, i, j in self.physics.period(t0, dt, paths, vels, jumps=self.vehicles is None, alt=self.alt):
            s = min(int((tc - t0) / dt), paths.shape[1] - 2)
            for a in (i, j):
                q = paths[a, s] + (paths[a, s + 1] - paths[a, s]) * ((tc - t0) / dt - s)
                if a == i:
                    self.rec.event(tc, i, "collision", float(q[0]), float(q[1]), peer=j)
                if self.physics.crash and a not in self.physics.crashed:
                    self.physics.crashed[a] = tc
                    self.q[a] = q
                    self.alt.stop(a, tc)
                    self.z[a] = self.alt.at(np.array([a]), np.array([tc]))[0]
                    self.stopped[a] = True
                    if self.vehicles is not None:
                        self.vehicles.landed[a] = True
                        self.vehicles.state.q[a], self.vehicles.state.v[a], self.vehicles.state.v_air[a] = q, 0, 0
        if self.vehicles is not None:
            for i in self.vehicles.newly_empty().tolist():
                self.rec.event(t0 + self.h, i, "battery_reserve", float(self.q[i, 0]), float(self.q[i, 1]))
                self.stopped[i] = True
                self.alt.stop(i, t0 + self.h)

    def one_after_another(self, t_start: float, v: np.ndarray):
        """The authors' Gauss-Seidel update: each agent sees the already-moved earlier ones."""
        n, q = self.n, self.q
        areas = self.sc.areas_at(t_start)
        iso_all = np.zeros(n, dtype=bool)
        fs = np.zeros((3, n))
        for i in range(n):
            st, views = self.step_rows(np.array([i]), q, t_start, areas, v)
            if self.stopped[i]:  # a crashed or landed agent neither moves nor detects
                st.taken[:] = 0.0
                st.isolated[:] = False
            fs[:, i] = st.f[:, 0]
            if st.isolated[0]:
                iso_all[i] = True
                _detect(i, q[i], self.jams, self.rec, t_start, self.born, self.live_jams(t_start),
                        self.per_encounter and self.in_isolation[i])
                self.in_isolation[i] = True
            else:
                self.in_isolation[i] = False
                self.last_linked[i] = st.taken[0]
                if self.last_peers is not None:
                    self.last_peers[i] = link_centroids(views)[0]
            q[i] = q[i] + st.taken[0] if self.vehicles is None else self.move(np.array([i]), st.taken)[0]
            self.climb(np.array([i]), t_start, st)
            self.prev_step[i] = st.computed[0]
        return iso_all, fs

    def all_at_once(self, t_start: float, v: np.ndarray):
        """The synchronous update: every agent steps on the same positions."""
        n = self.n
        areas = self.sc.areas_at(t_start)
        fs = np.zeros((3, n))
        st, views = self.step_rows(np.arange(n), self.q, t_start, areas, v)
        if self.stopped.any():  # a crashed or landed agent neither moves nor detects
            st.taken[self.stopped] = 0.0
            st.isolated[self.stopped] = False
        fs[:] = st.f
        for i in np.nonzero(st.isolated)[0]:
            _detect(int(i), self.q[i], self.jams, self.rec, t_start, self.born, self.live_jams(t_start),
                    self.per_encounter and self.in_isolation[i])
        self.in_isolation = st.isolated.copy()
        self.last_linked = np.where(st.isolated[:, None], self.last_linked, st.taken)
        if self.last_peers is not None:
            self.last_peers = np.where(st.isolated[:, None], self.last_peers, link_centroids(views))
        self.q = self.q + st.taken if self.vehicles is None else self.move(np.arange(n), st.taken)
        self.climb(np.arange(n), t_start, st)
        self.prev_step = st.computed
        return st.isolated, fs


def run_lockstep(cfg: RunConfig, sc: Scenario, rec: Recorder, mission: Mission | None = None) -> float:
    """Run the discrete-time loop, recording into ``rec``; returns the simulated time reached (s)."""
    return LockstepEngine(cfg, sc, rec, mission).run()


def oracle_views(rows: np.ndarray, q: np.ndarray, t: float, areas: tuple, v: np.ndarray, prev_step: np.ndarray,
                 jams: list, sc: Scenario, last_linked: np.ndarray | None = None,
                 destination: np.ndarray | None = None, last_peers: np.ndarray | None = None,
                 z: np.ndarray | None = None, vertical: bool = False) -> AgentViews:
    """The views of agents ``rows`` with oracle knowledge: every true neighbour (a_ij >= P_T
    after jamming) at its true position (and altitude ``z``, when the altitudes matter) with its
    true a_ij and phi_ij, the one global jam list."""
    ls = link_state(q[rows], q, rows, sc.channel, areas, sc.a_factor, sc.g_factor, z)
    ri, cj = np.nonzero(ls.neighbor)
    near, d0 = nearest_points(q[rows], jams)
    m = len(rows)
    return AgentViews(
        t_s=t, position=q[rows], velocity=v[rows], prev_step=prev_step, link_agent=ri, link_peer=cj,
        link_position=q[cj], link_velocity=v[cj], link_age_s=np.zeros(len(ri)), link_quality=ls.a[ri, cj],
        link_phi=ls.phi[ri, cj],
        nearest_jam=near, nearest_jam_distance_m=d0, known_jams=np.full(m, len(jams)),
        destination=sc.destination if destination is None else destination,
        may_isolate=np.full(m, len(q) >= 2), last_linked_step=last_linked, agent=np.asarray(rows),
        last_linked_peers=last_peers, altitude=None if z is None else z[rows],
        link_altitude=None if z is None else z[cj], vertical=vertical,
    )


def _detect(i: int, pos: np.ndarray, jams: list, rec: Recorder, t: float, born: list, live: list,
            again: bool = False) -> None:
    """An isolated agent: log it, and add its position to the jam list if new (or known only as
    an expired point), unless ``again`` (detection.per_encounter: still in the same encounter)."""
    x, y = float(pos[0]), float(pos[1])
    rec.event(t, i, "isolated", x, y, jam=(x, y))
    if not again and (x, y) not in live:
        jams.append((x, y))
        born.append(t)
        rec.event(t, i, "jam_detected", x, y, jam=(x, y))
