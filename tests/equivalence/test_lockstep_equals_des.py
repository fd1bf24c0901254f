"""With an ideal channel and a beacon at every control instant, des = lockstep (synchronous)."""

import numpy as np
import pytest

IDEAL = (
    'engine="des"',
    'medium.channel="ideal"',
    "beacon.period_s=1.0",
    'beacon.phase="zero"',
    "receiver.entry_timeout_s=1.0",
    'sharing.mode="oracle"',
    'receiver.quality="exact"',
    'lockstep.update="synchronous"',
)


@pytest.mark.parametrize("name", [  # fig6 on every edit; the others in the full suite (-m "not slow" < 90 s)
    pytest.param("fig2", marks=pytest.mark.slow), pytest.param("fig3", marks=pytest.mark.slow),
    pytest.param("fig4", marks=pytest.mark.slow), "fig6"])
def test_des_ideal_equals_lockstep_synchronous(paper_run, name):
    des = paper_run(name, *IDEAL)
    ls = paper_run(name, 'lockstep.update="synchronous"')
    a, b = des.agents, ls.agents
    assert len(a) == len(b) == 501 * 7
    np.testing.assert_array_equal(a[["t_s", "agent"]].to_numpy(), b[["t_s", "agent"]].to_numpy())
    diff = np.abs(a[["x_m", "y_m"]].to_numpy() - b[["x_m", "y_m"]].to_numpy()).max()
    assert diff <= 1e-9
    ev_d = des.events[des.events.kind.isin(["isolated", "jam_detected", "stop_rule_met"])]
    ev_l = ls.events
    assert ev_d.kind.astype(str).value_counts().to_dict() == ev_l.kind.astype(str).value_counts().to_dict()
    np.testing.assert_allclose(np.sort(ev_d.t_s), np.sort(ev_l.t_s))
    # the perceived measures equal the true ones when nothing is lost or late
    m = des.metrics
    np.testing.assert_allclose(m.J_n_perceived, m.J_n, rtol=0, atol=1e-12)
    assert (m.n_table_entries == 2 * m.n_links).all()


def test_fig6_detects_in_both(paper_run):
    des = paper_run("fig6", *IDEAL)
    assert (des.events.kind == "jam_detected").sum() > 0
    learned = des.events[des.events.kind == "jam_learned"]
    # oracle sharing: every other agent learns each point at once
    assert len(learned) == 6 * (des.events.kind == "jam_detected").sum()
    assert (learned.latency_s == 0).all()


DISC40 = 'jamming.areas=[{ kind = "disc", center_m = [50.0, 50.0], radius_m = 40.0 }]'
STARTS_INSIDE = "swarm.positions_m=[[7, 0], [7, -20], [0, -10], [35, -20], [58, 0], [52, 13], [40, 30]]"


@pytest.mark.parametrize("case, sets", [
    ("disc_40m", [DISC40]),  # agent 5 at (52, 13) starts inside the disc
    ("starts_inside_the_square", [STARTS_INSIDE]),  # agent 6 starts at (40, 30)
])
@pytest.mark.slow
def test_an_agent_that_starts_inside_an_area_is_isolated_on_both_engines(paper_run, case, sets):
    """No des-only guard: an agent that has never had a link may be isolated from its first
    tick, as in lockstep, and the trajectories stay equal."""
    des = paper_run("fig6", *IDEAL, *sets)
    ls = paper_run("fig6", 'lockstep.update="synchronous"', *sets)
    diff = np.abs(des.agents[["x_m", "y_m"]].to_numpy() - ls.agents[["x_m", "y_m"]].to_numpy()).max()
    assert diff <= 1e-9
    first = ls.events[ls.events.kind == "isolated"].t_s.min()
    assert first == 0.0  # the agent inside is isolated at once
    assert des.events[des.events.kind == "isolated"].t_s.min() == 0.0
    assert ls.info["stop_rule_first_met_s"] == des.info["stop_rule_first_met_s"] is not None
