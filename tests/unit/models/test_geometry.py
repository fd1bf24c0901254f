"""Jamming geometry edge cases: inside, touching, tangent, along an edge, wholly inside."""

import numpy as np
import pytest

from cosim.models.geometry import Disc, Polygon, Rect, inside_any, jam_factors, pair_touch_matrix, touch_any

SQ = Rect(25, 25, 75, 75)
DISC = Disc(50, 50, 10)
POLY = Polygon(((25, 25), (75, 25), (75, 75), (25, 75)))  # the same square as a polygon


def seg(p, q):
    return np.array(p, float), np.array(q, float)


@pytest.mark.parametrize("area", [SQ, POLY], ids=["rect", "polygon"])
@pytest.mark.parametrize(
    "p,q,expected",
    [
        ((0, 0), (10, 10), False),  # well outside
        ((0, 50), (100, 50), True),  # crosses through
        ((30, 30), (40, 40), True),  # wholly inside
        ((30, 30), (100, 30), True),  # one endpoint inside
        ((25, 10), (25, 100), True),  # along the left edge
        ((0, 75), (100, 75), True),  # along the top edge, past both corners
        ((20, 30), (30, 20), True),  # grazes the corner (25, 25)
        ((20, 29.999), (29.999, 20), False),  # passes just outside that corner
        ((20, 30.001), (30.001, 20), True),  # cuts just inside that corner
        ((0, 24.999), (100, 24.999), False),  # parallel just below the bottom edge
        ((75, 75), (90, 90), True),  # endpoint exactly on a corner
        ((76, 0), (76, 100), False),  # vertical just right of the area
        ((50, 50), (50, 50), True),  # zero-length segment inside
        ((0, 0), (0, 0), False),  # zero-length segment outside
    ],
)
def test_square_segments(area, p, q, expected):
    assert bool(area.segments_touch(*seg(p, q))) is expected


@pytest.mark.parametrize(
    "p,q,expected",
    [
        ((0, 60), (100, 60), True),  # tangent at (50, 60)
        ((0, 60.0001), (100, 60.0001), False),  # just above the tangent
        ((45, 45), (55, 55), True),  # wholly inside
        ((0, 0), (30, 30), False),  # stops before the disc
        ((0, 0), (100, 100), True),  # through the centre
        ((0, 50), (39.9, 50), False),  # ends just before the boundary
        ((0, 50), (40, 50), True),  # ends on the boundary
    ],
)
def test_disc_segments(p, q, expected):
    assert bool(DISC.segments_touch(*seg(p, q))) is expected


def test_contains_boundary_and_outside():
    pts = np.array([[25, 25], [50, 50], [75, 60], [24.999, 50], [80, 80]])
    np.testing.assert_array_equal(SQ.contains(pts), [True, True, True, False, False])
    np.testing.assert_array_equal(POLY.contains(pts), [True, True, True, False, False])
    np.testing.assert_array_equal(DISC.contains(np.array([[60, 50], [60.001, 50], [50, 50]])), [True, False, True])


def test_concave_polygon():
    # an L shape: the notch (60, 60) is outside; a segment across the notch touches
    L = Polygon(((0, 0), (100, 0), (100, 50), (50, 50), (50, 100), (0, 100)))
    assert not L.contains(np.array([60.0, 60.0]))
    assert L.contains(np.array([25.0, 75.0]))
    assert not L.segments_touch(np.array([60.0, 60]), np.array([90.0, 90]))
    assert L.segments_touch(np.array([60.0, 60]), np.array([40.0, 60]))


def test_pair_matrix_all_pairs_at_once():
    q = np.array([[0, 0], [100, 0], [0, 100], [50, 50]], float)
    m = pair_touch_matrix([SQ], q)
    assert m.shape == (4, 4)
    assert (m == m.T).all()
    assert not m[0, 1]  # along y = 0, below the square
    assert m[1, 2]  # the anti-diagonal crosses the square
    assert m[3].all()  # agent 3 is inside: every link of it touches
    brute = np.array([[bool(SQ.segments_touch(q[i], q[j])) for j in range(4)] for i in range(4)])
    np.testing.assert_array_equal(m, brute)


def test_any_of_several_areas_and_none():
    q1, q2 = np.array([0.0, 50]), np.array([100.0, 50])
    assert touch_any([DISC], q1, q2) and touch_any([Rect(200, 200, 300, 300), DISC], q1, q2)
    assert not touch_any([], q1, q2)
    assert not inside_any([], np.zeros((3, 2))).any()


def test_jam_factors():
    a, g = jam_factors(np.array([True, False]))
    np.testing.assert_array_equal(a, [0.5, 1.0])
    np.testing.assert_array_equal(g, [0.5, 1.0])
    a, g = jam_factors(np.array([True]), 0.1, 0.9)
    assert a[0] == 0.1 and g[0] == 0.9


def test_u_polygon_touching_segments_and_the_cavity():
    # u_trap's U (mouth to +y): the cavity x 190-250, y -20-100 is outside the area
    U = Polygon(((150, -60), (290, -60), (290, 100), (250, 100), (250, -20), (190, -20), (190, 100), (150, 100)))
    inside_cavity = np.array([[220.0, 40.0], [200.0, 90.0]])
    assert not U.contains(inside_cavity).any()
    assert U.contains(np.array([[170.0, 40.0], [270.0, 0.0], [220.0, -40.0]])).all()
    p, q = np.array([[200.0, 0.0], [220.0, 140.0], [140.0, 100.0], [170.0, 120.0], [100.0, 100.0]]), \
        np.array([[240.0, 90.0], [220.0, 110.0], [150.0, 100.0], [190.0, 100.0], [149.0, 100.0]])
    # within the cavity; above the mouth; ending on a vertex; along the top edge of an arm (touching
    # segments); stopping 1 m short of a vertex
    np.testing.assert_array_equal(U.segments_touch(p, q), [False, False, True, True, False])
    # a segment across the cavity from one arm's inner face to the other's touches both
    assert U.segments_touch(np.array([189.0, 50.0]), np.array([251.0, 50.0]))
    assert not U.segments_touch(np.array([191.0, 50.0]), np.array([249.0, 50.0]))


# ------------------------------------------------------------ prisms (jamming.areas[*].z_range_m)
def test_a_prism_jams_a_segment_only_through_its_altitude_band():
    from cosim.models.geometry import Prism, Rect, touch_any

    pr = Prism(Rect(0.0, 0.0, 10.0, 10.0), 0.0, 50.0)
    p, q = np.array([[-5.0, 5.0]]), np.array([[15.0, 5.0]])
    z = lambda a, b: (np.array([a]), np.array([b]))  # noqa: E731
    assert not pr.segments_touch(p, q, *z(60.0, 60.0))[0]  # over the top
    assert pr.segments_touch(p, q, *z(10.0, 10.0))[0]  # through it
    assert pr.segments_touch(p, q, *z(60.0, 40.0))[0]  # descends into the band over the area
    assert pr.segments_touch(p, q, *z(50.0, 50.0))[0]  # along its top face: closed
    # enters the band only beyond the area: x = -20 + 60 s, z = 200 - 300 s; z = 50 at x = 10 (the
    # edge: touches), and shifted 1 m east it no longer does (the band is then over x in [11, 21])
    assert pr.segments_touch(np.array([[-20.0, 5.0]]), np.array([[40.0, 5.0]]), *z(200.0, -100.0))[0]
    assert not pr.segments_touch(np.array([[-19.0, 5.0]]), np.array([[41.0, 5.0]]), *z(200.0, -100.0))[0]
    # touch_any passes altitudes to prisms only; a prism without them is an error, not a guess
    assert touch_any([pr, Rect(100, 100, 110, 110)], p, q, *z(60.0, 60.0)).tolist() == [False]
    with pytest.raises(ValueError, match="altitudes"):
        touch_any([pr], p, q)


def test_a_prism_contains_a_point_over_its_base_within_its_band():
    from cosim.models.geometry import Prism, Rect

    pr = Prism(Rect(0.0, 0.0, 10.0, 10.0), 5.0, 20.0)
    pts = np.array([[5.0, 5.0]] * 4 + [[15.0, 5.0]])
    assert pr.contains(pts, np.array([4.9, 5.0, 20.0, 20.1, 10.0])).tolist() == [False, True, True, False, False]
    assert pr.shifted(10.0, 0.0).contains(pts[-1:], np.array([10.0])).tolist() == [True]
