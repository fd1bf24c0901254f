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
    'lockstep.update="synchronous"',
)


@pytest.mark.parametrize("name", ["fig2", "fig3", "fig4", "fig6"])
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
