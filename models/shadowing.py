"""Log-normal shadowing as a field over both ends of a link; pure numpy.

A link's shadowing X(a, b) (dB) is a Gaussian field of its two ends' horizontal
positions, with mean 0, standard deviation sigma and the covariance

    Cov(X(a, b), X(a', b')) = sigma^2 rho(|a - a'|) rho(|b - b'|),   rho(d) = exp(-d / d_corr)

for ends well apart: Gudmundson's exponential (1991) at each end, the two ends
acting independently and equally (Wang, Tameh and Nix's joint shadowing of
peer-to-peer links, 2004/2008). So a link whose ends moved d_a and d_b keeps the
correlation exp(-(d_a + d_b) / d_corr) with its old value, and two receivers 1 m
apart hear one sender through shadowing correlated exp(-1 / d_corr) (0.95 at
20 m). A static link keeps its value.

The field is made by a sum of M sinusoids (the spectral method):

    F(a, b) = sigma sqrt(2 / M) sum_m cos(w_m . a + v_m . b + phi_m)

with w_m, v_m independent draws from the spectral density of exp(-|d| / d_corr)
in the plane, an isotropic bivariate Cauchy of scale 1 / d_corr (a normal vector
divided by d_corr |N(0, 1)|: its characteristic function is exactly
exp(-|d| / d_corr)), and phi_m uniform. Over realisations (seeds) F is Gaussian in
the limit of many terms with exactly the covariance above; within one
realisation the covariance at a lag is an average of M cosines (its error is
about 1 / sqrt(2M) at lags past d_corr, far less near 0).

A link has no direction, so X is made symmetric:

    X(a, b) = (F(a, b) + F(b, a)) / sqrt(2 (1 + rho(|a - b|)^2))

which keeps the variance sigma^2 for every pair (F(a, b) and F(b, a) are
correlated rho(|a - b|)^2) and gives links sharing an end, with the other ends
b and c, the correlation

    (rho(|b - c|) + rho(|a - b|) rho(|a - c|)) / sqrt((1 + rho(|a - b|)^2) (1 + rho(|a - c|)^2)),

which is rho(|b - c|) when the link is longer than a few d_corr.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ShadowingField", "SHADOWING_TERMS", "link_correlation"]

#: sinusoids in the field: a Gaussian marginal (excess kurtosis -1.5 / M) and, within one
#: realisation, a covariance within about 0.05 of its formula past d_corr
SHADOWING_TERMS = 256
_TWO_PI = 2.0 * np.pi


class ShadowingField:
    """One realisation of the link shadowing field (dB), drawn once from ``rng``."""

    def __init__(self, sigma_db: float, d_corr_m: float, rng: np.random.Generator, terms: int = SHADOWING_TERMS):
        self.sigma, self.d_corr = float(sigma_db), float(d_corr_m)
        m = int(terms)
        # bivariate Cauchy of scale 1 / d_corr: N(0, I) / (d_corr |N(0, 1)|)
        self.w = rng.standard_normal((m, 2)) / (self.d_corr * np.abs(rng.standard_normal((m, 1))))
        self.v = rng.standard_normal((m, 2)) / (self.d_corr * np.abs(rng.standard_normal((m, 1))))
        self.phi = rng.uniform(0.0, 2.0 * np.pi, m)
        self.scale = self.sigma * np.sqrt(2.0 / m)

    def _f(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """F(a, b) for rows of end positions a, b (k x 2). The phases are reduced to [0, 2 pi) in
        float64 and their cosines taken in float32 (8x faster here than float64's, which has no
        vector path; each term within 3e-7, the sum within about 1e-5 dB)."""
        x = a @ self.w.T + b @ self.v.T + self.phi
        x -= _TWO_PI * np.floor(x / _TWO_PI)
        return self.scale * np.cos(x.astype(np.float32)).sum(axis=1, dtype=np.float64)

    def at(self, a, b) -> np.ndarray:
        """X(a, b) (dB) for links whose ends are at the rows of a and b (k x 2; either may be one
        row, broadcast); X(a, b) = X(b, a)."""
        a = np.atleast_2d(np.asarray(a, float))
        b = np.atleast_2d(np.asarray(b, float))
        a, b = np.broadcast_arrays(a, b)
        rho = np.exp(-np.hypot(*(a - b).T) / self.d_corr)
        return (self._f(a, b) + self._f(b, a)) / np.sqrt(2.0 * (1.0 + rho * rho))


def link_correlation(a, b, a2, b2, d_corr_m: float) -> np.ndarray:
    """The correlation of X(a, b) with X(a2, b2) under the field's covariance (for checking it):
    each term of X's symmetric form paired with each of the other's."""
    def k(p, q):
        return np.exp(-np.hypot(*(np.asarray(p, float) - np.asarray(q, float)).T) / d_corr_m)

    num = k(a, a2) * k(b, b2) + k(a, b2) * k(b, a2) + k(b, a2) * k(a, b2) + k(b, b2) * k(a, a2)
    return num / (2.0 * np.sqrt((1.0 + k(a, b) ** 2) * (1.0 + k(a2, b2) ** 2)))
