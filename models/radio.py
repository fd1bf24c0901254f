"""The link budget and reception curves of the shared-channel (``sinr``) radio; pure numpy.

Powers are in dBm where named ``_dbm`` and in milliwatts (linear) otherwise.

- log-distance path loss: PL(d) = PL0 + 10 n log10(max(d, d0) / d0) dB;
- thermal noise: -174 dBm/Hz + 10 log10(B) + NF;
- bit error rate of a piece of airtime at a constant SINR (linear):
  ``oqpsk``: IEEE 802.15.4's 2.4 GHz O-QPSK with 16-ary DSSS (its Annex E; the
  curve ns-3's LrWpanErrorModel uses),
  BER = 8/15 x 1/16 x sum_{k=2}^{16} (-1)^k C(16, k) exp(20 SINR (1/k - 1));
  ``bpsk``: Q(sqrt(2 SINR)) = erfc(sqrt(SINR)) / 2 (SINR as Eb/N0);
- a packet whose airtime is cut into pieces of constant interference is
  received with probability prod_s (1 - BER(SINR_s))^(bits_s).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np
from scipy.special import erfc

__all__ = [
    "RadioParams",
    "JammerPath",
    "admission_sinr",
    "params_from_config",
    "dbm_to_mw",
    "mw_to_dbm",
    "path_loss_db",
    "mean_rx_dbm",
    "distance_at_dbm",
    "reach_m",
    "ber",
    "success_probability",
    "quality_constant",
]

_K = np.arange(2, 17)
_OQPSK_C = np.array([(-1.0) ** k * comb(16, k) for k in range(2, 17)]) * (8.0 / 15.0) / 16.0


@dataclass(frozen=True)
class RadioParams:
    tx_power_dbm: float
    pl0_db: float
    d0_m: float
    exponent: float
    noise_dbm: float
    sensitivity_dbm: float
    floor_db: float


def params_from_config(s) -> RadioParams:
    """RadioParams of a ``[medium.sinr]`` section."""
    return RadioParams(
        s.tx_power_dbm,
        s.reference_loss_db,
        s.reference_distance_m,
        s.path_loss_exponent,
        s.noise_dbm,
        s.sensitivity_dbm,
        s.interference_floor_db,
    )


def dbm_to_mw(dbm):
    return 10.0 ** (np.asarray(dbm, float) / 10.0)


def mw_to_dbm(mw):
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(np.asarray(mw, float))


def path_loss_db(d_m, p: RadioParams):
    d = np.maximum(np.asarray(d_m, float), p.d0_m)
    return p.pl0_db + 10.0 * p.exponent * np.log10(d / p.d0_m)


def mean_rx_dbm(d_m, p: RadioParams, tx_dbm: float | None = None):
    """Mean received power at distance d (no shadowing, no fading)."""
    return (p.tx_power_dbm if tx_dbm is None else tx_dbm) - path_loss_db(d_m, p)


def distance_at_dbm(level_dbm: float, p: RadioParams, tx_dbm: float | None = None) -> float:
    """The distance at which the mean received power falls to level_dbm."""
    tx = p.tx_power_dbm if tx_dbm is None else tx_dbm
    try:
        return float(p.d0_m * 10.0 ** (max(tx - p.pl0_db - level_dbm, 0.0) / (10.0 * p.exponent)))
    except OverflowError:  # an exponent near 0: no distance a float holds attenuates it that much
        return float("inf")


def reach_m(p: RadioParams) -> float:
    """Where an agent's mean power falls to the interference floor (noise - floor_db): farther
    receivers neither receive nor are disturbed by it."""
    return distance_at_dbm(min(p.noise_dbm - p.floor_db, p.sensitivity_dbm), p)


def ber(sinr, modulation: str):
    """Bit error rate at a linear SINR."""
    x = np.asarray(sinr, float)
    if modulation == "oqpsk":
        e = np.exp(20.0 * x[..., None] * (1.0 / _K - 1.0)) @ _OQPSK_C
        return np.clip(e, 0.0, 0.5)
    if modulation == "bpsk":
        return 0.5 * erfc(np.sqrt(np.maximum(x, 0.0)))
    raise ValueError(f"modulation must be oqpsk or bpsk, not {modulation!r}")


def success_probability(sinr_pieces, bits_pieces, modulation: str):
    """prod over pieces of (1 - BER)^bits; pieces along the last axis."""
    b = ber(sinr_pieces, modulation)
    return np.exp(np.sum(np.asarray(bits_pieces, float) * np.log1p(-b), axis=-1))


def quality_constant(beta: float, p: RadioParams, r0_m: float) -> float:
    """c in q = exp(-c / SNR): the paper's a(r) = exp(-beta (r/r0)^v) is exp(-c / SNR(r)) for an SNR
    falling as r^-v; c = beta SNR(r0) with this radio's mean SNR at r0."""
    snr_r0 = float(dbm_to_mw(mean_rx_dbm(r0_m, p) - p.noise_dbm))
    return beta * snr_r0


def admission_sinr(c: float, p_t: float) -> float:
    """The SINR (linear) at which the measured quality exp(-c / SINR) reaches P_T."""
    return c / -np.log(p_t)


class JammerPath:
    """Where a jammer is at time t: fixed, or along waypoints at a speed (at the first at t = 0;
    ``loop`` closes the path, else it stays at the last point)."""

    def __init__(self, points, speed_mps: float = 0.0, loop: bool = False):
        pts = [tuple(map(float, q)) for q in points]
        if loop and len(pts) > 1:
            pts = pts + [pts[0]]
        self.pts = np.asarray(pts, float).reshape(-1, 2)
        seg = np.hypot(*np.diff(self.pts, axis=0).T) if len(self.pts) > 1 else np.zeros(0)
        self.cum = np.concatenate([[0.0], np.cumsum(seg)])
        self.total = float(self.cum[-1])
        self.speed = float(speed_mps)
        self.loop = loop

    @classmethod
    def of(cls, cfg) -> JammerPath:
        """The path of a ``[[jammers]]`` entry (a config object or its dict)."""
        get = cfg.get if isinstance(cfg, dict) else (lambda k, d=None: getattr(cfg, k, d))
        pos = get("position_m")
        if pos is not None:
            return cls([pos])
        return cls(get("waypoints_m"), get("speed_mps", 0.0), bool(get("loop", False)))

    def at(self, t):
        """Position(s) at time(s) t: (2,) for a number, (k, 2) for an array."""
        ts = np.atleast_1d(np.asarray(t, float))
        if self.total <= 0 or self.speed <= 0:
            out = np.repeat(self.pts[:1], len(ts), axis=0)
        else:
            s = self.speed * np.maximum(ts, 0.0)
            s = np.mod(s, self.total) if self.loop else np.minimum(s, self.total)
            k = np.minimum(np.searchsorted(self.cum, s, side="right") - 1, len(self.pts) - 2)
            f = (s - self.cum[k]) / np.maximum(self.cum[k + 1] - self.cum[k], 1e-300)
            out = self.pts[k] + f[:, None] * (self.pts[k + 1] - self.pts[k])
        return out[0] if np.ndim(t) == 0 else out
