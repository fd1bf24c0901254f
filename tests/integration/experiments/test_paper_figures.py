"""The published figures reproduced by the lockstep engine, asserted from the Parquet files."""

import numpy as np
import pytest


def final_positions(run):
    a = run.agents
    last = a[a.t_s == a.t_s.max()].sort_values("agent")
    return last[["x_m", "y_m"]].to_numpy()


def pair_distances(q):
    i, j = np.triu_indices(len(q), 1)
    return np.sort(np.hypot(*(q[i] - q[j]).T))


def assert_regular_hexagon(q):
    """7 agents: one in the middle, six around: 12 equal shortest pairs, then sqrt(3) and 2 times."""
    d = pair_distances(q)
    assert len(d) == 21
    short = d[:12]
    assert (short.max() - short.min()) / short.mean() < 1e-3, short
    np.testing.assert_allclose(d[12:18] / short.mean(), np.sqrt(3), rtol=2e-3)
    np.testing.assert_allclose(d[18:] / short.mean(), 2.0, rtol=2e-3)


@pytest.mark.slow
def test_fig6_published_numbers(paper_run):
    run = paper_run("fig6")
    m = run.metrics
    assert m.t_s.max() == 500.0 and len(m) == 501  # t = 0 and 500 iterations
    last = m.iloc[-1]
    assert last.J_n == pytest.approx(0.9720, abs=5e-4)
    assert last.r_n == pytest.approx(26.144, abs=0.01)
    ev = run.events
    det = ev[ev.kind == "jam_detected"]
    assert len(det) == 8
    assert det.agent.nunique() == 2
    # every detection lies in (or on) the jamming square [25, 75]^2
    assert det.jam_x_m.between(25, 75).all() and det.jam_y_m.between(25, 75).all()
    assert_regular_hexagon(final_positions(run))
    assert run.info["status"] == "complete"


def test_fig6_reaches_destination_and_records_stop_rule(paper_run):
    run = paper_run("fig6")
    ev = run.events
    stop = ev[ev.kind == "stop_rule_met"]
    assert len(stop) == 1
    t = stop.t_s.iloc[0]
    assert run.info["stop_rule_first_met_s"] == t
    m = run.metrics.set_index("t_s")
    assert abs(m.loc[t, "centroid_x_m"] - 130) <= 2 and abs(m.loc[t, "centroid_y_m"] - 100) <= 2
    before = m.loc[: t - 1]
    assert ((before.centroid_x_m - 130).abs().gt(2) | (before.centroid_y_m - 100).abs().gt(2)).all()


def test_fig6_stop_at_rule_ends_the_run_there(paper_run):
    full = paper_run("fig6")
    stopped = paper_run("fig6", "time.stop_at_rule=true")
    t = full.info["stop_rule_first_met_s"]
    assert stopped.metrics.t_s.max() == t
    assert stopped.info["sim_time_s"] == t
    # same trajectory up to there
    a = full.agents[full.agents.t_s <= t].reset_index(drop=True)
    np.testing.assert_array_equal(a[["x_m", "y_m"]].to_numpy(), stopped.agents[["x_m", "y_m"]].to_numpy())


@pytest.mark.slow
def test_fig2_reaches_destination_square_in_hexagon(paper_run):
    run = paper_run("fig2")
    m = run.metrics
    last = m.iloc[-1]
    assert abs(last.centroid_x_m - 35) <= 2 and abs(last.centroid_y_m - 60) <= 2
    assert run.info["stop_rule_first_met_s"] is not None
    assert_regular_hexagon(final_positions(run))
    assert (run.events.kind == "jam_detected").sum() == 0


JAM3 = np.array(
    [
        [50 + 10 * np.cos(np.radians(t)), 50 + 10 * np.sin(np.radians(t))]
        for t in (0, 60, 120, 180, 240, 300, 90, 270, 45, 330, 30)
    ]
)


@pytest.mark.slow
def test_fig3_avoids_known_jam_points(paper_run):
    run = paper_run("fig3")
    off = paper_run("fig3", "controller.movement.avoid_speed_mps=0")
    a, a_off = run.agents, off.agents
    centre = np.hypot(a.x_m - 50, a.y_m - 50).min()
    centre_off = np.hypot(a_off.x_m - 50, a_off.y_m - 50).min()
    assert centre > 10.0, "an agent entered the circle of jam points"
    assert centre_off < 10.0, "without avoidance the swarm should cut through the circle"
    assert (a.f2 > 0).any()
    last = run.metrics.iloc[-1]
    assert abs(last.centroid_x_m - 130) <= 2 and abs(last.centroid_y_m - 100) <= 2


def wall_crossings(agents, y=50.0, x0=10.0, x1=40.0):
    n = 0
    for _, g in agents.sort_values("t_s").groupby("agent"):
        xs, ys = g.x_m.to_numpy(), g.y_m.to_numpy()
        k = np.nonzero((ys[:-1] - y) * (ys[1:] - y) < 0)[0]
        xc = xs[k] + (y - ys[k]) * (xs[k + 1] - xs[k]) / (ys[k + 1] - ys[k])
        n += int(((xc >= x0) & (xc <= x1)).sum())
    return n


@pytest.mark.slow
def test_fig4_follows_the_edge(paper_run):
    run = paper_run("fig4")
    off = paper_run("fig4", "controller.movement.edge_speed_mps=0")
    assert wall_crossings(run.agents) == 0
    assert (run.agents.f3 > 0).any()
    assert wall_crossings(off.agents) > 0, "without edge following some agent should cross the edge"
    last = run.metrics.iloc[-1]
    assert abs(last.centroid_x_m - 30) <= 2 and abs(last.centroid_y_m - 100) <= 2


def test_fig6_as_written_runs_and_differs(paper_run):
    run = paper_run("fig6_as_written")
    assert run.info["status"] == "complete"
    assert len(run.metrics) == 501
    # the paper's text values do not reproduce the published figure (README)
    assert run.info["stop_rule_first_met_s"] is None
    assert (run.events.kind == "jam_detected").sum() > 8
