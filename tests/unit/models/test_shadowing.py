"""The shadowing field: Gaussian, symmetric, and correlated as Gudmundson's exponential at each
end of a link, checked over independent realisations (one per seed) against the covariance
written out here, and within one realisation along the way a link moves."""

import math

import numpy as np
import pytest
from scipy import stats

from cosim.models.shadowing import SHADOWING_TERMS, ShadowingField

Z = 4.5
SIGMA, D_CORR = 6.0, 20.0
SEEDS = 3000


def fields(n=SEEDS, sigma=SIGMA, d_corr=D_CORR):
    for k in range(n):
        yield ShadowingField(sigma, d_corr, np.random.default_rng(np.random.SeedSequence([2026, k])))


def k_exp(p, q, d=D_CORR):
    return math.exp(-math.dist(p, q) / d)


def expected_corr(a, b, a2, b2, d=D_CORR):
    """Corr(X(a, b), X(a2, b2)) for X = (F(a, b) + F(b, a)) / sqrt(2 (1 + k(a, b)^2)) with
    Cov(F(a, b), F(a2, b2)) = sigma^2 k(a, a2) k(b, b2), written out from the definition."""
    cov = 2 * (k_exp(a, a2, d) * k_exp(b, b2, d) + k_exp(a, b2, d) * k_exp(b, a2, d))
    return cov / math.sqrt(2 * (1 + k_exp(a, b, d) ** 2) * 2 * (1 + k_exp(a2, b2, d) ** 2))


def corr_interval(x, y):
    r = np.corrcoef(x, y)[0, 1]
    h = Z / math.sqrt(len(x) - 3)
    return math.tanh(math.atanh(r) - h), math.tanh(math.atanh(r) + h)


@pytest.mark.slow
def test_a_link_is_log_normal_with_sigma_and_the_same_both_ways():
    rng = np.random.default_rng(1)
    x = []
    for f in fields():
        a, b = rng.uniform(-500, 500, (2, 2))
        xab = f.at(a, b)[0]
        assert xab == f.at(b, a)[0]
        x.append(xab)
    x = np.array(x)
    assert stats.kstest(x / SIGMA, "norm").pvalue > 1e-5
    assert stats.kstest(x / (1.2 * SIGMA), "norm").pvalue < 1e-5  # a 20 % wrong sigma fails
    # a close pair too (the symmetric form keeps the variance where F(a, b) and F(b, a) correlate)
    close = np.array([f.at([0.0, 0.0], [5.0, 0.0])[0] for f in fields(2000)])
    assert abs(close.std() / SIGMA - 1) < Z * math.sqrt(0.5 / len(close))


@pytest.mark.parametrize("gap", [1.0, 5.0, 20.0, 60.0])
def test_receivers_near_each_other_hear_one_sender_through_correlated_shadowing(gap):
    a, b, c = (0.0, 0.0), (150.0, 0.0), (150.0, gap)
    pairs = np.array([f.at(np.array([a, a]), np.array([b, c])) for f in fields()])
    lo, hi = corr_interval(pairs[:, 0], pairs[:, 1])
    expect = expected_corr(a, b, a, c)
    assert lo < expect < hi
    assert not lo < 0.0 < hi or gap >= 60.0  # independent receivers (the old model) fail
    assert not lo < 0.5 < hi  # a shared-site model (0.5 for any two links from one sender) fails


def test_a_link_whose_two_ends_moved_keeps_the_product_of_their_correlations():
    a, b = (0.0, 0.0), (100.0, 0.0)
    a2, b2 = (0.0, 8.0), (106.0, 0.0)  # 8 m and 6 m moved
    v = np.array([np.concatenate([f.at(a, b), f.at(a2, b2)]) for f in fields()])
    lo, hi = corr_interval(v[:, 0], v[:, 1])
    assert lo < expected_corr(a, b, a2, b2) < hi
    assert abs(expected_corr(a, b, a2, b2) - math.exp(-14 / D_CORR)) < 0.01  # Gudmundson per end
    assert not lo < math.exp(-8 / D_CORR) < hi  # only one end counted: rejected


def test_within_one_realisation_a_moving_link_keeps_the_exponential_correlation():
    # one field per seed; a receiver walks 0.5 m a step from a fixed sender 300 m away. Within a
    # realisation the covariance at lag d is an average over the 2M sinusoids of X's two halves,
    # of cos(w . d) with mean rho(d) and variance (1 - rho(2d)) / 2: its error is that over 2M,
    # and the walk's own sampling error (Bartlett's variance of an AR(1)'s lag-k autocorrelation)
    step, d_corr, n = 0.5, 2.0, 8000
    b = np.stack([np.full(n, 300.0), step * np.arange(n)], 1)
    for f in fields(8, d_corr=d_corr):
        x = f.at(np.zeros((1, 2)), b)
        for lag in (1, 2, 4):
            rho = math.exp(-lag * step / d_corr)
            r1 = math.exp(-step / d_corr)
            bartlett = ((1 + r1**2) * (1 - rho**2) / (1 - r1**2) - 2 * lag * rho**2) / n
            tol = Z * math.sqrt((1 - rho * rho) / 2 / (2 * SHADOWING_TERMS) + bartlett)
            r = np.corrcoef(x[:-lag], x[lag:])[0, 1]
            assert abs(r - rho) < tol
            wrong = math.exp(-lag * step / (3 * d_corr))  # a decorrelation distance 3x too long
            assert abs(r - wrong) > tol


def test_the_float32_cosines_keep_the_field_within_1e_5_db_of_float64():
    f = ShadowingField(SIGMA, D_CORR, np.random.default_rng(4))
    a, b = np.random.default_rng(5).uniform(-5000, 5000, (2, 3000, 2))

    def f64(p, q):
        return SIGMA * math.sqrt(2 / SHADOWING_TERMS) * np.cos(p @ f.w.T + q @ f.v.T + f.phi).sum(axis=1)

    rho = np.exp(-np.hypot(*(a - b).T) / D_CORR)
    exact = (f64(a, b) + f64(b, a)) / np.sqrt(2 * (1 + rho**2))
    assert np.abs(f.at(a, b) - exact).max() < 1e-5
