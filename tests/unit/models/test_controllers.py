"""Controllers: f1, f2, f3, turn sign, gradient term, movement, r = 0 behaviour."""

import numpy as np
import pytest

from cosim.models.channel import ChannelParams, optimal_distance, rho_printed
from cosim.models.controllers import (
    MovementParams,
    f1,
    f2,
    f3,
    gradient,
    movement,
    nearest_points,
    turn_vectors,
)

P = ChannelParams()


def test_f1():
    np.testing.assert_allclose(f1([5.0, 1.0, 0.5, 0.0], 0.2, 1.0), [0.2, 0.2, 0.1, 0.0])


def test_f2_linear_ramp_and_outside():
    # Fig 6: a_0 0.6, b_0 20, b_f 0 -> 0.6 (1 - d/20)
    np.testing.assert_allclose(f2([0, 10, 20, 20.01, np.inf], 0.6, 20, 0), [0.6, 0.3, 0.0, 0.0, 0.0])
    # Fig 4: b_f 5: a_0 at 5, zero below 5
    np.testing.assert_allclose(f2([4.99, 5, 12.5, 20], 0.6, 20, 5), [0.0, 0.6, 0.3, 0.0])


def test_f3():
    np.testing.assert_allclose(f3([0, 5, 5.01, np.inf], 1.0, 5.0), [1.0, 1.0, 0.0, 0.0])


def test_turn_sign_clockwise_matches_authors_code():
    q = np.array([[0.0, 0.0]])
    jam = np.array([[10.0, 0.0]])  # jam to the east
    cw, d = turn_vectors(q, jam, "clockwise")
    ccw, _ = turn_vectors(q, jam, "counterclockwise")
    # authors' code: [y_jam - y_i, -(x_jam - x_i)] / d = [0, -1]: turn right (south)
    np.testing.assert_allclose(cw, [[0.0, -1.0]])
    np.testing.assert_allclose(ccw, [[0.0, 1.0]])
    assert d[0] == 10.0
    with pytest.raises(ValueError):
        turn_vectors(q, jam, "left")


def test_nearest_points_first_on_ties_and_empty():
    q = np.array([[0.0, 0.0]])
    pts, d = nearest_points(q, [(1.0, 0.0), (0.0, 1.0), (5, 5)])
    np.testing.assert_allclose(pts, [[1.0, 0.0]])  # tie: the first
    assert d[0] == 1.0
    pts, d = nearest_points(q, [])
    assert np.isinf(d[0])


def test_gradient_zero_at_optimal_distance_and_signs():
    rs = optimal_distance(P)
    q = np.array([[0.0, 0.0], [rs, 0.0]])
    rho = rho_printed(np.array([[0.0, rs]]), P) * np.array([[0, 1]])
    assert np.abs(gradient(q[:1], q, rho)).max() < 1e-9
    # too close: pushed apart (away from j, i.e. -x); too far: pulled together
    for r, sign in ((20.0, -1), (50.0, +1)):
        q = np.array([[0.0, 0.0], [r, 0.0]])
        rho = rho_printed(np.array([[0.0, r]]), P) * np.array([[0, 1]])
        g = gradient(q[:1], q, rho)
        assert np.sign(g[0, 0]) == sign and g[0, 1] == 0


def test_gradient_paper_vs_unit_direction_and_gain():
    q = np.array([[0.0, 0.0], [20.0, 0.0]])
    rho = np.array([[0.0, 2.0]])
    g_paper = gradient(q[:1], q, rho, gain=0.5, direction="paper")
    g_unit = gradient(q[:1], q, rho, gain=0.5, direction="unit")
    # paper: (q_i - q_j)/sqrt(1 + r) = (-20)/sqrt(21); unit: -1
    np.testing.assert_allclose(g_paper, [[0.5 * 2 * -20 / np.sqrt(21), 0]])
    np.testing.assert_allclose(g_unit, [[0.5 * 2 * -1.0, 0]])
    with pytest.raises(ValueError):
        gradient(q[:1], q, rho, direction="bogus")


def test_gradient_finite_when_agents_coincide():
    q = np.array([[3.0, 4.0], [3.0, 4.0]])
    rho = rho_printed(np.zeros((2, 2)), P)
    for direction in ("paper", "unit"):
        g = gradient(q, q, rho, direction=direction)
        assert np.isfinite(g).all() and (g == 0).all()


def test_movement_sums_behaviours():
    p = MovementParams(a_m=0.2, b_m=1, a_0=0.6, b_0=20, b_f=0, a_f=1, e_f=5)
    q = np.array([[0.0, 0.0], [100.0, 100.0]])
    m, s1, s2, s3 = movement(q, (0.0, 10.0), [(4.0, 0.0)], p)
    # agent 0: dest north (0.2), jam 4 m east: f2 = 0.6 (1 - 4/20) = 0.48, f3 = 1, turn south
    np.testing.assert_allclose(m[0], [0.0, 0.2 - 0.48 - 1.0])
    np.testing.assert_allclose([s1[0], s2[0], s3[0]], [0.2, 0.48, 1.0])
    # agent 1 is far from the jam: only f1
    assert s2[1] == 0 and s3[1] == 0 and np.hypot(*m[1]) == pytest.approx(0.2)


def test_movement_at_destination_and_on_jam_point_is_zero():
    p = MovementParams(a_m=0.2, a_0=0.6, a_f=1)
    q = np.array([[5.0, 5.0]])
    m, *_ = movement(q, (5.0, 5.0), [(5.0, 5.0)], p)
    assert np.isfinite(m).all() and (m == 0).all()
