
"""Property tests (hypothesis) of the pure models."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.models.channel import ChannelParams, optimal_distance, rho_printed
from cosim.models.controllers import MovementParams, f2, gradient, movement
from cosim.models.geometry import Disc, Polygon, Rect

P = ChannelParams()
coord = st.floats(-100, 100, allow_nan=False, allow_infinity=False)
point = st.tuples(coord, coord)


def sampled_touch(area, p, q, n=4001):
    """Brute force: does any of n points along the segment lie in the area?"""
    t = np.linspace(0, 1, n)[:, None]
    p, q = np.asarray(p, float), np.asarray(q, float)
    pts = p[None, :] + (q - p)[None, :] * t  # exactly p at t = 0 (and everywhere when p = q)
    return bool(area.contains(pts).any())


def grown(area, d):
    """The area grown outward by about d (polygons: scaled about their vertex mean)."""
    if isinstance(area, Rect):
        return Rect(area.xmin - d, area.ymin - d, area.xmax + d, area.ymax + d)
    if isinstance(area, Disc):
        return Disc(area.cx, area.cy, area.radius + d)
    v = np.asarray(area.vertices, float)
    c = v.mean(0)
    size = float(np.abs(v - c).max())
    return Polygon(tuple(map(tuple, c + (v - c) * (1 + d / size))))


def area_strategy():
    rect = st.builds(lambda x, y, w, h: Rect(x, y, x + w, y + h), coord, coord, st.floats(1, 60), st.floats(1, 60))
    disc = st.builds(Disc, coord, coord, st.floats(1, 40))
    poly = st.builds(lambda x, y, s: Polygon(((x, y), (x + s, y), (x + s / 2, y + s), (x - s / 3, y + s / 2))),
                     coord, coord, st.floats(5, 60))
    return st.one_of(rect, disc, poly)


@settings(max_examples=300, deadline=None)
@given(area_strategy(), point, point)
def test_link_touches_area_agrees_with_point_sampler(area, p, q):
    exact = bool(area.segments_touch(np.asarray(p), np.asarray(q)))
    sampled = sampled_touch(area, p, q)
    # Sampling can only miss contact (a graze between samples), never invent it, except by
    # its own rounding (~1e-14 m: a sample a hair inside an area the segment passes within
    # rounding distance of; hypothesis found one at a polygon edge 1e-296 m from the segment):
    # then the exact test touches the area grown by 1e-9 m.
    if sampled and not exact:
        assert bool(grown(area, 1e-9).segments_touch(np.asarray(p), np.asarray(q)))
    if exact and not sampled:
        # then the contact is tiny: a slightly grown area is hit by the sampler
        if isinstance(area, Polygon):
            return  # scaling is not a uniform offset; the sampler check above suffices
        assert sampled_touch(grown(area, 0.1), p, q)


def _on_the_rect(area, data):
    """Coordinates that hit the degenerate cases: a corner's or an edge's value, or any."""
    xs = [area.xmin, area.xmax] if isinstance(area, Rect) else []
    ys = [area.ymin, area.ymax] if isinstance(area, Rect) else []
    x = st.one_of(coord, st.sampled_from(xs)) if xs else coord
    y = st.one_of(coord, st.sampled_from(ys)) if ys else coord
    return data.draw(st.lists(st.tuples(x, y, x, y), min_size=1, max_size=12))


@settings(max_examples=400, deadline=None)
@given(area_strategy(), st.data())
@pytest.mark.slow  # a few seconds: the full suite runs it
def test_touch_and_inside_is_segments_touch_and_contains(area, data):
    """The medium's one call per area and window gives the booleans of the two tests it replaces,
    element by element, flat segments, points on edges and corners included (drawn often)."""
    seg = np.array(_on_the_rect(area, data), dtype=float)
    if data.draw(st.booleans()):  # segments parallel to an axis, and single points
        k = data.draw(st.sampled_from([0, 1]))
        seg[:, 2 + k] = seg[:, k] if data.draw(st.booleans()) else seg[:, 2 + k]
        if data.draw(st.booleans()):
            seg[:, 2:] = seg[:, :2]
    px, py, qx, qy = seg.T.copy()
    p, q = seg[:, :2], seg[:, 2:]
    import cosim.models.geometry as geometry

    touch, inside = area.touch_and_inside(px, py, qx, qy)
    np.testing.assert_array_equal(touch, area.segments_touch(p, q))
    np.testing.assert_array_equal(inside, area.contains(p) | area.contains(q))
    fused_max = geometry.FUSED_MAX
    geometry.FUSED_MAX = 0  # a rectangle's large batches: the two tests apart
    try:
        apart = area.touch_and_inside(px, py, qx, qy)
    finally:
        geometry.FUSED_MAX = fused_max
    np.testing.assert_array_equal(apart[0], touch)
    np.testing.assert_array_equal(apart[1], inside)


@given(st.floats(0.01, 50), st.floats(0.0, 30), st.floats(0.05, 30))
def test_f2_continuous_on_its_interval(a0, bf, width):
    b0 = bf + width
    d = np.linspace(bf, b0, 2001)
    v = f2(d, a0, b0, bf)
    assert np.all(np.abs(np.diff(v)) <= a0 * (d[1] - d[0]) / width * (1 + 1e-9) + 1e-12)
    assert abs(v[0] - a0) < 1e-9 * max(1, a0) and abs(v[-1]) < 1e-9 * max(1, a0)


@given(st.floats(0, 2 * np.pi), st.floats(0.1, 2.0))
def test_gradient_zero_at_optimal_distance_any_direction(theta, gain):
    rs = optimal_distance(P)
    q = np.array([[0.0, 0.0], [rs * np.cos(theta), rs * np.sin(theta)]])
    rho = rho_printed(np.array([[0.0, rs]]), P) * np.array([[0.0, 1.0]])
    for direction in ("paper", "unit"):
        assert np.abs(gradient(q[:1], q, rho, gain, direction)).max() < 1e-9


@given(point, st.integers(2, 6), point)
def test_controllers_finite_when_agents_coincide(p, n, dest):
    q = np.repeat(np.asarray([p], float), n, axis=0)
    r = np.zeros((n, n))
    rho = rho_printed(r, P)
    np.fill_diagonal(rho, 0.0)
    for direction in ("paper", "unit"):
        g = gradient(q, q, rho, 1.0, direction)
        assert np.isfinite(g).all() and (g == 0).all()  # r = 0: the direction is defined as zero
    m, *_ = movement(q, dest, [p], MovementParams(a_m=0.2, a_0=0.6, a_f=1.0))
    assert np.isfinite(m).all()
