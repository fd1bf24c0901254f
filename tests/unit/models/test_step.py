"""cosim.models.step: the controller step over an edge list equals the dense formulas of the paper."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.models.channel import ChannelParams
from cosim.models.controllers import MovementParams, gradient, movement, nearest_points
from cosim.models.geometry import Rect
from cosim.models.links import link_state
from cosim.models.step import AgentViews, StepParams, gradient_over_links, isolated_over_links, paper_step

P = ChannelParams()
MV = MovementParams(a_m=0.1, a_0=0.3, b_0=20.0, a_f=0.2, e_f=5.0)


def _views(q, prev, jams, areas, t=30.0, rows=None):
    rows = np.arange(len(q)) if rows is None else rows
    ls = link_state(q[rows], q, rows, P, areas, 0.5, 0.5)
    ri, cj = np.nonzero(ls.neighbor)
    near, d0 = nearest_points(q[rows], jams)
    m = len(rows)
    return ls, AgentViews(
        t_s=t,
        position=q[rows],
        velocity=np.zeros((m, 2)),
        prev_step=prev[rows],
        link_agent=ri,
        link_peer=cj,
        link_position=q[cj],
        link_velocity=np.zeros((len(ri), 2)),
        link_age_s=np.zeros(len(ri)),
        link_quality=ls.a[ri, cj],
        link_phi=ls.phi[ri, cj],
        nearest_jam=near,
        nearest_jam_distance_m=d0,
        known_jams=np.full(m, len(jams)),
        destination=np.array([300.0, 300.0]),
        may_isolate=np.ones(m, bool),
    )


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("direction", ["paper", "unit"])
@pytest.mark.parametrize("test", ["phi", "a"])
def test_edge_list_step_is_the_dense_step_bit_for_bit(seed, direction, test):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 40))
    q = rng.uniform(0, 120, (n, 2))
    prev = rng.normal(size=(n, 2))
    jams = [tuple(p) for p in rng.uniform(0, 120, (3, 2))]
    areas = (Rect(40.0, 40.0, 60.0, 70.0),)
    p = StepParams(
        channel=P,
        movement=MV,
        h_s=1.0,
        gain=0.5,
        direction=direction,
        repeat=n - 1,
        isolation_test=test,
        reverse_factor=1.5,
    )
    ls, views = _views(q, prev, jams, areas)
    st = paper_step(views, p)
    # the dense formulas, written out
    z = gradient(q, q, ls.rho, 0.5, direction)
    m, s1, s2, s3 = movement(q, views.destination, jams, MV)
    z = z + (n - 1) * m
    vals = ls.phi if test == "phi" else ls.a
    iso = ((vals < P.p_t) | ~ls.not_self).all(axis=1)
    step = z * 1.0
    np.testing.assert_array_equal(st.computed, step)
    np.testing.assert_array_equal(st.isolated, iso)
    np.testing.assert_array_equal(st.taken, np.where(iso[:, None], -1.5 * prev, step))
    np.testing.assert_array_equal(st.f, np.stack([s1, s2, s3]))


def test_an_agent_with_no_link_backs_off_unless_it_may_not_be_isolated():
    q = np.array([[0.0, 0.0], [500.0, 0.0]])  # far apart: no links
    prev = np.array([[1.0, 2.0], [0.0, -1.0]])
    p = StepParams(channel=P, movement=MV, h_s=2.0, reverse_factor=1.0, movement_start_s=100.0)
    _, views = _views(q, prev, [], ())
    st = paper_step(views, p)
    assert st.isolated.tolist() == [True, True]
    np.testing.assert_array_equal(st.taken, -prev)
    np.testing.assert_array_equal(st.computed, np.zeros((2, 2)))  # no links, movement not started
    assert (st.f == 0).all()
    held = paper_step(AgentViews(**{**views.__dict__, "may_isolate": np.array([False, True])}), p)
    assert held.isolated.tolist() == [False, True]
    off = paper_step(views, StepParams(channel=P, movement=MV, h_s=2.0, detection=False))
    assert not off.isolated.any()


def test_the_step_of_one_row_is_that_rows_part_of_the_step_of_all():
    rng = np.random.default_rng(7)
    q = rng.uniform(0, 80, (9, 2))
    prev = rng.normal(size=(9, 2))
    p = StepParams(channel=P, movement=MV, h_s=1.0)
    _, all_views = _views(q, prev, [(40.0, 40.0)], ())
    whole = paper_step(all_views, p)
    for i in range(9):
        _, v = _views(q, prev, [(40.0, 40.0)], (), rows=np.array([i]))
        np.testing.assert_array_equal(paper_step(v, p).taken[0], whole.taken[i])


def test_without_an_oracle_phi_the_phi_test_uses_the_measured_quality_and_the_known_distance():
    # agent 0 with one link, 20 m away as it believes: phi = measured quality x g(20 m)
    g20 = 20.0 / np.sqrt(20.0**2 + 5.0**2)
    for quality, isolated in [(0.99, False), (0.94 / g20 * 0.999, True), (0.5, True)]:
        views = AgentViews(
            t_s=0.0,
            position=np.zeros((1, 2)),
            velocity=np.zeros((1, 2)),
            prev_step=np.ones((1, 2)),
            link_agent=np.array([0]),
            link_peer=np.array([1]),
            link_position=np.array([[20.0, 0.0]]),
            link_velocity=np.zeros((1, 2)),
            link_age_s=np.array([0.5]),
            link_quality=np.array([quality]),
            nearest_jam=np.zeros((1, 2)),
            nearest_jam_distance_m=np.array([np.inf]),
            known_jams=np.zeros(1),
            destination=np.array([100.0, 0.0]),
            may_isolate=np.array([True]),
        )
        p = StepParams(channel=P, movement=MV, h_s=1.0, isolation_test="phi")
        assert paper_step(views, p).isolated[0] == isolated
        # a neighbour only if the measured quality >= P_T: the gradient ignores the others
        grad = gradient_over_links(views, p)[0]
        assert (grad != 0).any() if quality >= 0.94 else (grad == 0).all()
    # evidence: a link older than the window does not count against isolation
    old = AgentViews(**{**views.__dict__, "link_quality": np.array([0.99]), "link_age_s": np.array([1.5])})
    assert paper_step(old, StepParams(channel=P, movement=MV, h_s=1.0, evidence_window_s=1.0)).isolated[0]
    assert not paper_step(old, StepParams(channel=P, movement=MV, h_s=1.0)).isolated[0]


@pytest.mark.parametrize("seed", range(4))
def test_the_step_takes_each_links_distance_once_for_gradient_and_isolation_with_the_same_bits(seed):
    # the engine's views: no oracle phi, measured qualities on both sides of P_T, believed
    # positions off the true ones; paper_step computes the distances once for both terms
    rng = np.random.default_rng(seed)
    m, k = 30, 400
    ri = np.sort(rng.integers(0, m, k))
    q = rng.uniform(0, 100, (m, 2))
    quality = rng.uniform(0.85, 1.0, k)
    quality[ri < 5] = 0.5  # agents 0-4 hear no one well: isolated
    assert (quality < P.p_t).any() and (quality >= P.p_t).any()
    views = AgentViews(
        t_s=30.0,
        position=q,
        velocity=np.zeros((m, 2)),
        prev_step=rng.normal(size=(m, 2)),
        link_agent=ri,
        link_peer=rng.integers(0, m, k),
        link_position=q[ri] + rng.normal(0, 25, (k, 2)),
        link_velocity=np.zeros((k, 2)),
        link_age_s=rng.uniform(0, 0.4, k),
        link_quality=quality,
        nearest_jam=np.zeros((m, 2)),
        nearest_jam_distance_m=np.full(m, np.inf),
        known_jams=np.zeros(m),
        destination=np.array([300.0, 300.0]),
        may_isolate=np.ones(m, bool),
    )
    p = StepParams(channel=P, movement=MV, h_s=0.1, gain=0.5, movement_start_s=1e9, evidence_window_s=0.3)
    st = paper_step(views, p)
    alone = gradient_over_links(views, p)
    np.testing.assert_array_equal(st.computed, alone * 0.1)
    np.testing.assert_array_equal(st.isolated, isolated_over_links(views, p))
    assert st.isolated.any() and not st.isolated.all()


def test_unknown_choices_are_refused():
    _, views = _views(np.zeros((2, 2)) + [[0, 0], [10, 0]], np.zeros((2, 2)), [], ())
    with pytest.raises(ValueError, match="direction"):
        paper_step(views, StepParams(channel=P, movement=MV, h_s=1.0, direction="sideways"))
    with pytest.raises(ValueError, match="isolation_test"):
        paper_step(views, StepParams(channel=P, movement=MV, h_s=1.0, isolation_test="b"))


def test_retrace_backs_off_the_way_it_came():
    q = np.array([[0.0, 0.0], [500.0, 0.0]])  # no links: both isolated
    prev = np.array([[1.0, 2.0], [0.0, -1.0]])
    last_step = np.array([[1.0, 0.0], [np.nan, np.nan]])  # agent 1 was never linked
    _, views = _views(q, prev, [], ())
    views = AgentViews(**{**views.__dict__, "last_linked_step": last_step})
    paper = paper_step(views, StepParams(channel=P, movement=MV, h_s=1.0, reverse_factor=1.2))
    np.testing.assert_array_equal(paper.taken, -1.2 * prev)
    back = paper_step(views, StepParams(channel=P, movement=MV, h_s=1.0, reverse_factor=1.2, backoff="retrace"))
    np.testing.assert_array_equal(back.taken[0], [-1.2, 0.0])  # the way it came in
    np.testing.assert_array_equal(back.taken[1], -1.2 * prev[1])  # never linked: the paper's rule
    with pytest.raises(ValueError, match="backoff"):
        paper_step(views, StepParams(channel=P, movement=MV, h_s=1.0, backoff="sideways"))


def test_rejoin_flies_to_where_its_neighbours_were_and_waits_there():
    q = np.array([[0.0, 0.0], [500.0, 0.0], [1000.0, 0.0], [2000.0, 0.0]])  # no links: all isolated
    prev = np.array([[1.0, 2.0], [0.0, -1.0], [3.0, 3.0], [0.0, 0.0]])
    last_step = np.array([[2.0, 0.0], [0.0, 1.0], [np.nan, np.nan], [0.0, 0.0]])
    peers = np.array([[0.0, 30.0], [501.0, 0.0], [0.0, 0.0], [2000.0, 0.0]])  # agent 2 never linked
    _, views = _views(q, prev, [], ())
    views = AgentViews(**{**views.__dict__, "last_linked_step": last_step, "last_linked_peers": peers})
    p = StepParams(channel=P, movement=MV, h_s=1.0, reverse_factor=1.2, backoff="rejoin", min_backoff_m=0.5)
    st = paper_step(views, p)
    assert st.isolated.all()
    np.testing.assert_allclose(st.taken[0], [0.0, 2.4])  # towards the peers, 1.2 x the last linked step
    np.testing.assert_allclose(st.taken[1], [1.0, 0.0])  # closer than a step: exactly there
    np.testing.assert_array_equal(st.taken[2], -1.2 * prev[2])  # never linked: the paper's rule
    np.testing.assert_array_equal(st.taken[3], [0.0, 0.0])  # there already: waits
    slow = AgentViews(**{**views.__dict__, "last_linked_step": np.zeros((4, 2))})
    np.testing.assert_allclose(paper_step(slow, p).taken[0], [0.0, 0.5])  # at least min_backoff_m
    # a linked agent is not touched by the back-off rule
    q2 = np.array([[0.0, 0.0], [20.0, 0.0]])
    _, linked = _views(q2, np.zeros((2, 2)), [], ())
    linked = AgentViews(
        **{**linked.__dict__, "last_linked_step": np.ones((2, 2)), "last_linked_peers": np.ones((2, 2))}
    )
    a, b = paper_step(linked, p), paper_step(linked, StepParams(channel=P, movement=MV, h_s=1.0))
    assert not a.isolated.any()
    np.testing.assert_array_equal(a.taken, b.taken)
