"""Static set-ups of the shared-channel radio whose outcome a formula gives.

Agents stand still (no controller motion: zero gains and speeds, detection
off), so every link's geometry is fixed and the test computes what the radio
should do from the positions, the link budget and the traffic it set up
itself, never from the engine's log.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.analysis.load import load_run
from cosim.config import parse_config
from cosim.runs.runner import run_experiment

Z = 4.5  # every statistical check: 4.5 sigma


def radio_config(positions, *, seed=7, duration_s=20.0, sinr=None, medium=None, beacon=None, jammers=(), **extra):
    cfg = {
        "name": "radio",
        "engine": "des",
        "seed": seed,
        "time": {"duration_s": duration_s, "control_period_s": 1.0},
        "swarm": {"positions_m": [list(map(float, p)) for p in positions]},
        "destination": {"position_m": [0.0, 0.0]},
        "controller": {"gradient": {"gain": 0.0}, "movement": {"destination_speed_mps": 0.0}},
        "detection": {"enabled": False},
        # a textbook bench: frames are their bytes (no phy header), at a round 200 kbit/s
        "medium": {"channel": "sinr", "phy": "none", "latency_s": 0.0, "bit_rate_bps": 200e3,
                   "propagation_delay": False,
                   "mac": "none", "sinr": {"reception": "threshold", **(sinr or {})}, **(medium or {})},
        "beacon": {"period_s": 0.1, "size_bytes": 25, "phase": "random", **(beacon or {})},
        "receiver": {"quality": "exact", "admission": "all"},
        "sharing": {"mode": "oracle"},
        "jammers": list(jammers),
        "output": {"sample_every_steps": 10},
    }
    for k, v in extra.items():
        cfg[k] = {**cfg.get(k, {}), **v} if isinstance(v, dict) else v
    return parse_config(cfg)


def packets_of(cfg, tmp_path, name="run"):
    out = tmp_path / name
    run_experiment(cfg, out)
    return load_run(out).packets


def ring(n: int, radius: float) -> list:
    """Agent 0 at the origin, n others evenly on a circle around it."""
    a = 2 * np.pi * np.arange(n) / n
    return [[0.0, 0.0]] + np.stack([radius * np.cos(a), radius * np.sin(a)], 1).tolist()


def zscore(k: float, n: float, p: float) -> float:
    sd = math.sqrt(n * p * (1 - p))
    return (k - n * p) / sd if sd > 0 else (0.0 if k == n * p else math.inf)


# ---- the link budget, written out again here (not imported from the engine)
def rx_dbm(d_m, tx_dbm=0.0, pl0=40.0, n=3.0, d0=1.0):
    return tx_dbm - (pl0 + 10 * n * np.log10(np.maximum(d_m, d0) / d0))


def noise_dbm(bandwidth_hz=2e6, nf_db=10.0):
    return -174 + 10 * math.log10(bandwidth_hz) + nf_db


def mw(dbm):
    return 10 ** (np.asarray(dbm, float) / 10)


def ber_oqpsk(sinr):
    """IEEE 802.15.4-2006 Annex E, 2.4 GHz O-QPSK: 8/15 x 1/16 x sum_k (-1)^k C(16,k) e^{20 SINR (1/k - 1)}."""
    s = sum((-1) ** k * math.comb(16, k) * np.exp(20 * np.asarray(sinr, float) * (1 / k - 1)) for k in range(2, 17))
    return np.clip(8 / 15 / 16 * s, 0, 0.5)
