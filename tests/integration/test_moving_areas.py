"""Jamming areas that move: where an area is at time t, and every link judged against the area
where it is at the transmission's instant (des) or at the step's start (lockstep)."""

import math

import numpy as np
import pytest

from cosim.analysis.load import load_run
from cosim.config import parse_config
from cosim.runs.runner import run_experiment

XS = [-30.0, -5.0, 20.0, 45.0, 70.0, 95.0]
R = 10.0


def config(engine, area, **extra):
    cfg = {
        "name": "moving", "engine": engine, "seed": 4,
        "time": {"duration_s": 100.0, "control_period_s": 1.0},
        "swarm": {"positions_m": [[x, 0.0] for x in XS]},
        "destination": {"position_m": [0.0, 0.0]},
        "controller": {"gradient": {"gain": 0.0}, "movement": {"destination_speed_mps": 0.0}},
        "detection": {"enabled": False},
        "jamming": {"areas": [area]},
        "beacon": {"period_s": 0.1},
        "medium": {"latency_s": 0.0, "propagation_delay": False},
        "receiver": {"quality": "exact"},
        **extra,
    }
    return parse_config(cfg)


def test_where_an_area_is():
    c = config("lockstep", {"kind": "disc", "center_m": [0, 0], "radius_m": R, "velocity_mps": [1.0, 0.5]})
    a = c.jamming.areas[0]
    assert np.allclose(a.offsets(10.0), [10.0, 5.0]) and np.allclose(a.offsets(np.array([0.0, 4.0])), [[0, 0], [4, 2]])
    sq = {"kind": "rect", "min_m": [0, 0], "max_m": [2, 2], "path_m": [[1, 1], [11, 1], [11, 11]], "speed_mps": 2.0}
    b = config("lockstep", sq).jamming.areas[0]
    assert np.allclose(b.offsets(3.0), [6.0, 0.0])  # 6 m along the first leg
    assert np.allclose(b.offsets(7.0), [10.0, 4.0])  # 14 m: 4 m up the second leg
    assert np.allclose(b.offsets(100.0), [10.0, 10.0])  # stays at the last point
    looped = config("lockstep", {**sq, "loop": True}).jamming.areas[0]
    total = 10 + 10 + math.hypot(10, 10)
    assert np.allclose(looped.offsets(total / 2.0 + 3.0), looped.offsets(3.0))
    shape = b.shape_at(7.0)
    assert (shape.xmin, shape.ymin, shape.xmax, shape.ymax) == (10.0, 4.0, 12.0, 6.0)


def _segment_disc(p, q, c, r):
    """The segment p-q comes within r of c (computed here, not with the engine's geometry)."""
    d = q - p
    u = np.clip(((c - p) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0, 1)
    closest = p + u[:, None] * d
    return np.hypot(*(closest - c).T) <= r


def test_des_links_meet_the_area_where_it_is_at_each_transmission(tmp_path):
    area = {"kind": "disc", "center_m": [-40.0, 0.0], "radius_m": R, "velocity_mps": [1.5, 0.0]}
    run_experiment(config("des", area), tmp_path / "run")
    pk = load_run(tmp_path / "run").packets
    x = np.asarray(XS)
    ps = np.stack([x[pk.src], np.zeros(len(pk))], 1)
    pd_ = np.stack([x[pk.dst], np.zeros(len(pk))], 1)
    centre = np.stack([-40.0 + 1.5 * pk.t_tx_s.to_numpy(), np.zeros(len(pk))], 1)
    inside = (np.hypot(*(ps - centre).T) <= R) | (np.hypot(*(pd_ - centre).T) <= R)
    touch = _segment_disc(ps, pd_, centre, R)
    assert inside.sum() > 1000 and (touch & ~inside).sum() > 1000
    assert (pk.inside.to_numpy() == inside).all()
    assert (pk.jammed.to_numpy() == (touch | inside)).all()
    assert (pk[pk.inside].p_receive == 0).all()
    # where the area was at t = 0 is not where the links are judged
    still = (np.hypot(*(pd_ - [-40.0, 0]).T) <= R) | (np.hypot(*(ps - [-40.0, 0]).T) <= R)
    assert (pk.inside.to_numpy() != still).sum() > 1000


@pytest.mark.parametrize("update", ["gauss_seidel", "synchronous"])
def test_lockstep_agents_inside_the_moving_area_have_no_link(tmp_path, update):
    area = {"kind": "disc", "center_m": [-40.0, 0.0], "radius_m": R, "velocity_mps": [1.5, 0.0]}
    run_experiment(config("lockstep", area, lockstep={"update": update}), tmp_path / "run")
    a = load_run(tmp_path / "run").agents
    centre_x = -40.0 + 1.5 * a.t_s.to_numpy()
    inside = np.abs(np.asarray(XS)[a.agent] - centre_x) <= R
    assert inside.sum() > 50
    assert (a[inside].n_neighbors == 0).all()
    assert (a[~inside].n_neighbors > 0).any()
