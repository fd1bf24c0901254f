"""Small-scale fading of the shared channel (``medium.sinr.fading``), one class each: a power gain
per (packet, receiver), drawn when the packet goes on air from the run's fading stream.

- ``NoFading``: gain 1 (no draw);
- ``Rayleigh``: Exp(1) (the power of a circular complex Gaussian with unit mean);
- ``Nakagami``: Gamma(m, 1/m), mean 1, variance 1/m (``medium.sinr.nakagami_m``).

``make_fading`` is the one place that reads the kind's name.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Fading", "NoFading", "Rayleigh", "Nakagami", "make_fading"]


class Fading:
    """The interface: ``apply(power_mw, rng)`` returns the faded powers (a new array, or the same
    one when nothing fades)."""

    name = ""

    def __init__(self, sinr_cfg):
        self.s = sinr_cfg

    def apply(self, power: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError


class NoFading(Fading):
    name = "none"

    def apply(self, power, rng):
        return power


class Rayleigh(Fading):
    name = "rayleigh"

    def apply(self, power, rng):
        return power * rng.exponential(1.0, len(power))


class Nakagami(Fading):
    name = "nakagami"

    def apply(self, power, rng):
        m = self.s.nakagami_m
        return power * rng.gamma(m, 1.0 / m, len(power))


_KINDS = {c.name: c for c in (NoFading, Rayleigh, Nakagami)}


def make_fading(sinr_cfg) -> Fading:
    """The fading of ``medium.sinr`` (a SinrConfig)."""
    return _KINDS[sinr_cfg.fading](sinr_cfg)
