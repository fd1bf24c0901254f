"""Pure ALOHA on the shared channel against its formula.

Agent 0 listens at the centre of a ring of 40 senders (10 m: equal powers, 31
dB above the noise), everyone sends 1 ms packets with Poisson generation of
rate lambda and no medium access (``mac = "none"``: a packet generated while
its sender is on air is dropped), so a packet to the centre is received
exactly when no other transmission overlaps it (one equal-power overlap
leaves SINR <= 0 dB against a 3 dB threshold). Each other sender is on air
(an alternating renewal process: on T, off Exp(lambda)) and overlaps a given
packet with probability 1 - e^{-lambda T} / (1 + lambda T); the 39 other ring
senders are independent, and the centre's own transmissions are half duplex
(excluded). So P(received | not half duplex) = (e^{-lambda T} / (1 + lambda T))^39,
which for large N is the textbook e^{-2G} (offered load G = 41 lambda T).
Checked at four G on both sides of the 0.5 peak (4.5 sigma); slotted ALOHA's
e^{-G} is rejected by the same data.
"""

import math

import pytest

from tests.unit.engines.des.radio.helpers import Z, packets_of, radio_config, ring, zscore

N_RING = 40
T = 25 * 8 / 200e3  # 1 ms


def expected_success(G: float) -> float:
    lam_t = G / (N_RING + 1)
    return (math.exp(-lam_t) / (1 + lam_t)) ** (N_RING - 1)


def aloha_at(G: float, tmp_path):
    lam = G / ((N_RING + 1) * T)
    cfg = radio_config(ring(N_RING, 10.0), seed=11, duration_s=round(6.0 / G), beacon={"timing": "poisson",
                       "period_s": 1.0 / lam}, sinr={"sinr_threshold_db": 3.0})
    pk = packets_of(cfg, tmp_path, f"g{G}")
    to_c = pk[(pk.dst == 0) & (pk.cause != "half_duplex") & (pk.cause != "dropped_busy")]
    return len(to_c), int((to_c.cause == "received").sum()), pk


@pytest.mark.slow
def test_pure_aloha_success_matches_formula_on_both_sides_of_the_peak(tmp_path):
    throughput = {}
    for G in (0.25, 0.5, 1.0, 2.0):
        n, k, pk = aloha_at(G, tmp_path)
        p = expected_success(G)
        # then e^-G is 21 sigma or more from the formula at each G (so rejected), by the z of this check
        assert n > 4500
        assert abs(zscore(k, n, p)) < Z, (G, k / n, p)
        assert abs(zscore(k, n, math.exp(-G))) > Z, f"slotted ALOHA's e^-G not rejected at G = {G}"
        # every failure is a collision with another agent: no noise-limited loss at 31 dB SNR
        lost = pk[(pk.dst == 0) & (pk.cause == "sinr")]
        assert lost.interferer_agent.notna().all() and lost.interferer_jammer.isna().all()
        assert (lost.sinr_db <= 0.0 + 1e-9).all()
        throughput[G] = G * k / n
    assert max(throughput, key=throughput.get) == 0.5  # S = G e^{-2G} peaks at G = 0.5
