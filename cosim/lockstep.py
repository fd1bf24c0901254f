"""The ``lockstep`` engine: the paper's discrete-time loop with oracle knowledge.

Every agent knows every true position at once and the swarm shares one global
list of jam points, as in the authors' MATLAB code. Every choice of that code
is a config option (MODEL.md section 6):

- ``lockstep.update``: "gauss_seidel" (agents one after another, each seeing
  the already-moved earlier ones: the authors' code) or "synchronous";
- ``controller.movement.repeat``: M_i once per step, or once per other agent
  (n - 1 times: the authors' code);
- ``controller.movement.start_s``: movement acts in steps starting at or after
  this time (iteration 25 = 24 s in the authors' code for Figs 3, 4, 6);
- ``detection.reverse_factor`` and ``detection.isolation_test``.

Iteration k (k = 1..K) moves time from (k - 1) h to k h. An agent whose
isolation test fires does not take the step it computed: it moves back by
reverse_factor times the step it took in the previous iteration, and the step
it computed but did not take becomes "the previous step".
"""

from __future__ import annotations

import numpy as np

from models.controllers import gradient, movement
from models.links import link_state

from .config import RunConfig
from .recorder import Recorder
from .scenario import Scenario

__all__ = ["run_lockstep"]


def _isolated(ls, test: str, p_t: float, n: int) -> np.ndarray:
    """Per row: every link (other than to itself) below P_T, on phi or on a."""
    if n < 2:
        return np.zeros(ls.r_m.shape[0], dtype=bool)
    vals = ls.phi if test == "phi" else ls.a
    return ((vals < p_t) | ~ls.not_self).all(axis=1)


def run_lockstep(cfg: RunConfig, sc: Scenario, rec: Recorder) -> float:
    """Run the discrete-time loop, recording into ``rec``; returns the simulated time reached (s).

    The loop ends after time.steps iterations, or as soon as the stop rule
    holds when time.stop_at_rule is set.
    """
    n = cfg.n_agents
    h = cfg.time.control_period_s
    mv = cfg.controller.movement
    grad = cfg.controller.gradient
    det = cfg.detection
    p = sc.channel
    repeat = (n - 1) if mv.repeat == "per_other_agent" else 1
    gauss_seidel = cfg.lockstep.update == "gauss_seidel"

    q = sc.start_positions.copy()
    prev_step = np.zeros_like(q)
    jams: list[tuple[float, float]] = list(sc.known_jams)

    def step_rows(rows: np.ndarray, q_now: np.ndarray, moving: bool, areas: tuple):
        ls = link_state(q_now[rows], q_now, rows, p, areas, sc.a_factor, sc.g_factor)
        z = gradient(q_now[rows], q_now, ls.rho, grad.gain, grad.direction)
        if moving:
            m, s1, s2, s3 = movement(q_now[rows], sc.destination, jams, sc.movement)
            z = z + repeat * m
        else:
            s1 = s2 = s3 = np.zeros(len(rows))
        iso = _isolated(ls, det.isolation_test, p.p_t, n) if det.enabled else np.zeros(len(rows), bool)
        return z, iso, s1, s2, s3

    t = 0.0
    rec.sample(t, q, np.zeros_like(q), np.zeros(n, bool), np.zeros((3, n)), np.full(n, len(jams)))
    if rec.stop_requested:
        return t
    for k in range(1, cfg.time.steps + 1):
        t_start = (k - 1) * h
        moving = t_start >= mv.start_s - 1e-9 * h
        areas = sc.areas_at(t_start)
        q_old = q.copy()
        iso_all = np.zeros(n, dtype=bool)
        fs = np.zeros((3, n))
        if gauss_seidel:
            for i in range(n):
                rows = np.array([i])
                z, iso, s1, s2, s3 = step_rows(rows, q, moving, areas)
                fs[:, i] = s1[0], s2[0], s3[0]
                step = z[0] * h
                if iso[0]:
                    iso_all[i] = True
                    _detect(i, q[i], jams, rec, t_start)
                    q[i] = q[i] - det.reverse_factor * prev_step[i]
                else:
                    q[i] = q[i] + step
                prev_step[i] = step
        else:
            rows = np.arange(n)
            z, iso, s1, s2, s3 = step_rows(rows, q, moving, areas)
            fs[:] = s1, s2, s3
            step = z * h
            for i in np.nonzero(iso)[0]:
                _detect(int(i), q[i], jams, rec, t_start)
            q = np.where(iso[:, None], q - det.reverse_factor * prev_step, q + step)
            prev_step = step
            iso_all = iso
        t = k * h
        if k % cfg.output.sample_every_steps == 0 or k == cfg.time.steps:
            rec.sample(t, q, (q - q_old) / h, iso_all, fs, np.full(n, len(jams)))
        else:
            rec.check_stop_rule(t, q)
        if rec.stop_requested:
            break
    return t


def _detect(i: int, pos: np.ndarray, jams: list, rec: Recorder, t: float) -> None:
    """An isolated agent: log it, and add its position to the jam list if new."""
    x, y = float(pos[0]), float(pos[1])
    rec.event(t, i, "isolated", x, y, jam=(x, y))
    if (x, y) not in jams:
        jams.append((x, y))
        rec.event(t, i, "jam_detected", x, y, jam=(x, y))
