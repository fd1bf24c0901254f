"""Closed-form values of the paper's channel (eqs. 4-10)."""

import numpy as np
import pytest

from cosim.models.channel import (
    ChannelParams,
    communication_range,
    dphi_dr,
    link_quality,
    near_field,
    optimal_distance,
    quality_interval,
    reception_probability,
    rho_printed,
)

P = ChannelParams()


def test_beta():
    assert P.beta == pytest.approx(3e-5, rel=1e-12)


def test_optimal_distance_and_peak_quality():
    rs = optimal_distance(P)
    assert rs == pytest.approx(32.065, abs=5e-4)
    assert float(link_quality(rs, P)) == pytest.approx(0.98027, abs=5e-6)
    # it is the maximum: phi is lower a little to either side
    assert link_quality(rs - 0.01, P) < link_quality(rs, P) > link_quality(rs + 0.01, P)


def test_communication_range():
    r = communication_range(P)
    assert r == pytest.approx(63.646, abs=5e-4)
    assert reception_probability(63.645, P) >= P.p_t
    assert reception_probability(63.647, P) < P.p_t


def test_quality_interval():
    lo, hi = quality_interval(P)
    assert lo == pytest.approx(13.852, abs=5e-4)
    assert hi == pytest.approx(62.534, abs=5e-4)
    r = np.linspace(0, 100, 100001)
    above = link_quality(r, P) >= P.p_t
    assert r[above].min() == pytest.approx(lo, abs=2e-3)
    assert r[above].max() == pytest.approx(hi, abs=2e-3)
    assert link_quality(13.851, P) < P.p_t <= link_quality(13.853, P)
    assert link_quality(62.533, P) >= P.p_t > link_quality(62.535, P)


def test_quality_interval_empty_when_threshold_unreachable():
    assert quality_interval(ChannelParams(p_t=0.99)) is None


def test_rho_is_r0_to_the_v_times_numerical_derivative():
    r = np.linspace(0.5, 90, 400)
    h = 1e-5
    numeric = (link_quality(r + h, P) - link_quality(r - h, P)) / (2 * h)
    np.testing.assert_allclose(rho_printed(r, P), P.r0_m**P.v * numeric, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(dphi_dr(r, P), numeric, rtol=1e-6, atol=1e-11)
    assert P.r0_m**P.v == 125.0


def test_rho_sign_and_zero():
    rs = optimal_distance(P)
    assert abs(float(rho_printed(rs, P))) < 1e-9
    assert rho_printed(rs - 1, P) > 0 > rho_printed(rs + 1, P)


def test_values_at_zero_distance_are_finite():
    assert near_field(0.0, P) == 0.0
    assert reception_probability(0.0, P) == 1.0
    assert float(rho_printed(0.0, P)) == pytest.approx(P.r0_m ** (P.v - 1))


def test_vectorised_shapes():
    r = np.ones((3, 4)) * 20
    assert link_quality(r, P).shape == (3, 4)
    assert rho_printed(r, P).shape == (3, 4)
