"""The lockstep engine on tiny scenarios: exact steps, update orders, back-off, options."""

import numpy as np
import pytest

from cosim.analysis.load import load_run
from cosim.config import parse_config
from cosim.models.channel import ChannelParams, rho_printed
from cosim.runs.runner import run_experiment
from tests.conftest import tiny_config

P = ChannelParams()


def run(tmp_path, **sections):
    cfg = parse_config(tiny_config(**sections))
    run_experiment(cfg, tmp_path)
    return load_run(tmp_path)


def positions(r, t):
    a = r.agents
    return a[a.t_s == t].sort_values("agent")[["x_m", "y_m"]].to_numpy()


NO_MOVE = {"destination_speed_mps": 0.0}


def test_two_agents_one_synchronous_step_exact(tmp_path):
    r = run(
        tmp_path,
        time={"duration_s": 1.0},
        swarm={"positions_m": [[0, 0], [20, 0]]},
        controller={"gradient": {"gain": 0.5}, "movement": NO_MOVE},
        detection={"enabled": False},
    )
    step = 0.5 * float(rho_printed(20.0, P)) * 20 / np.sqrt(21)
    np.testing.assert_allclose(positions(r, 1.0), [[-step, 0], [20 + step, 0]], rtol=0, atol=1e-12)
    assert step > 0  # 20 m < r*: pushed apart


def test_gauss_seidel_sees_moved_agents(tmp_path):
    base = dict(
        time={"duration_s": 1.0},
        swarm={"positions_m": [[0, 0], [20, 0]]},
        controller={"movement": NO_MOVE},
        detection={"enabled": False},
    )
    gs = run(tmp_path / "gs", lockstep={"update": "gauss_seidel"}, **base)
    q = positions(gs, 1.0)
    s0 = float(rho_printed(20.0, P)) * 20 / np.sqrt(21)
    # agent 0 moved first; agent 1 then sees it at distance 20 + s0
    r1 = 20 + s0
    s1 = float(rho_printed(r1, P)) * r1 / np.sqrt(1 + r1)
    np.testing.assert_allclose(q, [[-s0, 0], [20 + s1, 0]], atol=1e-12)
    sync = run(tmp_path / "sync", lockstep={"update": "synchronous"}, **base)
    assert not np.allclose(positions(sync, 1.0), q)


def test_movement_repeat_and_start(tmp_path):
    far = {"positions_m": [[0, 0], [500, 0], [0, 500]]}  # no neighbours: only movement acts
    mv = {"destination_speed_mps": 0.2, "start_s": 2.0}
    once = run(
        tmp_path / "once",
        swarm=far,
        controller={"movement": {**mv, "repeat": "once"}},
        detection={"enabled": False},
        destination={"position_m": [0, -1000]},
    )
    rep = run(
        tmp_path / "rep",
        swarm=far,
        controller={"movement": {**mv, "repeat": "per_other_agent"}},
        detection={"enabled": False},
        destination={"position_m": [0, -1000]},
    )
    a0 = once.agents[once.agents.agent == 0].set_index("t_s")
    a1 = rep.agents[rep.agents.agent == 0].set_index("t_s")
    # steps starting at t = 0 and 1 have no movement; from t = 2 on: 0.2 m (once) or 2 x 0.2 m (n - 1 = 2)
    assert a0.loc[2.0, "y_m"] == 0.0 and a0.loc[1.0, "f1"] == 0.0
    assert a0.loc[3.0, "y_m"] == pytest.approx(-0.2) and a0.loc[3.0, "f1"] == pytest.approx(0.2)
    assert a1.loc[3.0, "y_m"] == pytest.approx(-0.4)
    assert a0.loc[10.0, "y_m"] == pytest.approx(-0.2 * 8)


def test_isolation_backs_off_previous_step_and_dedups_jam_points(tmp_path):
    # both agents inside a jamming area from the start: isolated at every step
    r = run(
        tmp_path,
        time={"duration_s": 3.0},
        swarm={"positions_m": [[0, 0], [30, 0]]},
        destination={"position_m": [0, 100]},
        controller={"movement": {"destination_speed_mps": 0.2, "repeat": "once"}},
        jamming={"areas": [{"kind": "rect", "min_m": [-50, -50], "max_m": [50, 50]}]},
        detection={"reverse_factor": 1.2},
    )
    q0 = np.array([[0.0, 0], [30, 0]])
    u = np.array([0.0, 100]) - q0
    z = 0.2 * u / np.hypot(*u.T)[:, None]  # the step each agent computes at q0
    q1, q2, q3 = positions(r, 1.0), positions(r, 2.0), positions(r, 3.0)
    # step 1: the previous step is zero -> stays; remembers the computed step z
    np.testing.assert_allclose(q1, q0, atol=1e-15)
    # step 2: backs off 1.2 z (and computes z again, at the same q0)
    np.testing.assert_allclose(q2, q0 - 1.2 * z, atol=1e-15)
    # step 3: backs off 1.2 x the step computed (not taken) in step 2
    np.testing.assert_allclose(q3, q0 - 2.4 * z, atol=1e-15)
    ev = r.events
    iso = ev[ev.kind == "isolated"]
    det = ev[ev.kind == "jam_detected"]
    assert len(iso) == 6  # 2 agents x 3 steps
    # agent 0 was at (0, 0) in steps 1 and 2: one jam point; then (0, -0.24)
    assert sorted(det[det.agent == 0].jam_y_m.tolist()) == [-0.24, 0.0]
    assert det.t_s.tolist() == sorted(det.t_s.tolist())
    assert r.agents.isolated[r.agents.t_s > 0].all()


def test_isolation_test_phi_versus_a(tmp_path):
    # 10 m apart: a ~ 0.998 >= P_T (neighbours), but phi = g a ~ 0.89 < P_T
    common = dict(time={"duration_s": 1.0}, swarm={"positions_m": [[0, 0], [10, 0]]}, controller={"movement": NO_MOVE})
    phi = run(tmp_path / "phi", detection={"isolation_test": "phi"}, **common)
    a = run(tmp_path / "a", detection={"isolation_test": "a"}, **common)
    assert (phi.events.kind == "isolated").sum() == 2
    assert (a.events.kind == "isolated").sum() == 0


def test_detection_disabled(tmp_path):
    r = run(tmp_path, swarm={"positions_m": [[0, 0], [10, 0]]}, detection={"enabled": False})
    assert not (r.events.kind == "isolated").any()


def test_metrics_rows_match_models(tmp_path):
    from cosim.models.links import link_state
    from cosim.models.metrics import graph_measures, jn_rn

    r = run(tmp_path)
    for t in (0.0, 5.0, 10.0):
        q = positions(r, t)
        ls = link_state(q, q, np.arange(3), P)
        jn, rn = jn_rn(ls.phi, ls.r_m, ls.neighbor)
        row = r.metrics.set_index("t_s").loc[t]
        assert row.J_n == pytest.approx(jn, abs=1e-15) and row.r_n == pytest.approx(rn, abs=1e-12)
        assert row.n_links == graph_measures(ls.neighbor)[0]


def test_sampling_every_k_steps(tmp_path):
    r = run(tmp_path, time={"duration_s": 10.0}, output={"sample_every_steps": 4})
    assert r.metrics.t_s.tolist() == [0.0, 4.0, 8.0, 10.0]
