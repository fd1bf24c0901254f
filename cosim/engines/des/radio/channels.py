"""The channel kinds (``medium.channel``), one class each behind one small interface.

A channel says how far a packet can be delivered (its candidate reach), the probability of
each link of a batch, how a delivery is drawn from it, whether deliveries can be delayed, and
whether transmissions share the air (then a link is decided later, by the shared channel's
receivers: cosim/engines/des/radio/sinr.py). ``make_channel`` is the one place that reads the
kind's name; the medium, the capacity estimate and the radios ask the object.
"""

from __future__ import annotations

import numpy as np

from cosim.models.channel import ChannelParams, communication_range, distance_at
from cosim.models.radio import params_from_config, reach_m

__all__ = ["Channel", "PaperChannel", "IdealChannel", "UnitDiskChannel", "SharedChannel", "make_channel"]


class Channel:
    """The interface. ``p``: the paper's channel parameters (a(r), P_T)."""

    name = ""
    #: transmissions share the air: links are decided when their airtime is over, not when drawn
    shared = False
    #: a delivery can take time (latency, airtime, propagation, jitter); the ideal channel's cannot
    delays = True

    def __init__(self, md, p: ChannelParams):
        self.md, self.p = md, p

    def reach_m(self) -> float:
        """How far a packet can be delivered: the medium's candidate reach (m, may be inf)."""
        raise NotImplementedError

    def probability(self, r: np.ndarray, quality: np.ndarray, factor: np.ndarray | None) -> np.ndarray:
        """Each link's delivery probability, from its distance r, its quality a x jamming factor
        and the jamming factor alone (None: 1 everywhere)."""
        raise NotImplementedError

    def delivered(self, p: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Which links deliver: one uniform draw per link against its probability."""
        return rng.random(len(p)) < p


class PaperChannel(Channel):
    """The paper's Bernoulli channel: delivered with probability a(r) x the jamming factor."""

    name = "paper"

    def reach_m(self) -> float:
        return float(distance_at(self.md.candidate_p_min, self.p))  # a(r) >= p_min; inf for a tiny exponent

    def probability(self, r, quality, factor):
        return quality


class IdealChannel(Channel):
    """Every link whose quality reaches P_T delivers, at once."""

    name = "ideal"
    delays = False

    def reach_m(self) -> float:
        return float(communication_range(self.p))

    def probability(self, r, quality, factor):
        return (quality >= self.p.p_t).astype(float)

    def delivered(self, p, rng):
        return p > 0.0


class UnitDiskChannel(Channel):
    """Delivered within ``medium.unit_disk_range_m`` (times the jamming factor), lost beyond."""

    name = "unit_disk"

    def reach_m(self) -> float:
        return float(self.md.unit_disk_range_m)

    def probability(self, r, quality, factor):
        p = (r <= self.md.unit_disk_range_m).astype(float)
        return p if factor is None else p * factor


class SharedChannel(Channel):
    """The shared radio channel (``sinr``): its links are decided by interference over their
    airtime, when it is over; the candidate reach is the interference reach."""

    name = "sinr"
    shared = True

    def reach_m(self) -> float:
        return float(reach_m(params_from_config(self.md.sinr)))

    def probability(self, r, quality, factor):
        return np.full(len(r), np.nan)  # decided when the airtime is over


_KINDS = {c.name: c for c in (PaperChannel, IdealChannel, UnitDiskChannel, SharedChannel)}


def make_channel(md, p: ChannelParams) -> Channel:
    """The channel object of ``medium`` (a MediumConfig) with the paper's parameters ``p``."""
    return _KINDS[md.channel](md, p)
