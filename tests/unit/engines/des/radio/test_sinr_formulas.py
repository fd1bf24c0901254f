"""One link, a constant jammer, half duplex: the shared channel against the formulas.

Each expectation is computed here from the link budget written out in
helpers.py (log-distance path loss, thermal noise, the 802.15.4 O-QPSK bit
error rate), never from the engine's log; 4.5 sigma, and a wrong model (BPSK's
curve, or a 1 dB error in the budget) rejected by the same data.
"""

import math

import numpy as np
import pytest
from scipy import integrate
from scipy.special import erfc

from tests.unit.engines.des.radio.helpers import Z, ber_oqpsk, mw, noise_dbm, packets_of, radio_config, rx_dbm, zscore

BITS = 25 * 8
SNRS_DB = [-3.0, -2.0, -1.0, 0.0, 1.0]


def distance_for_snr(snr_db):
    """Where a 0 dBm sender's mean power is snr_db above the noise (40 dB at 1 m, exponent 3)."""
    return 10 ** ((0 - 40 - (noise_dbm() + snr_db)) / 30)


def per_success(snr_lin):
    return (1 - ber_oqpsk(snr_lin)) ** BITS


def rayleigh_success(snr_lin):
    return integrate.quad(lambda x: per_success(snr_lin * x) * math.exp(-x), 0, 60, limit=200)[0]


def pairs_config(seed, fading="none", reception="per"):
    # one pair per SNR, 2 km apart (the other pairs are 38 dB below the noise: neglected); Poisson
    # beacons, so that a pair's own packets overlap at random (half duplex, left out), not always
    pos = []
    for k, s in enumerate(SNRS_DB):
        pos += [[2000.0 * k, 0.0], [2000.0 * k, distance_for_snr(s)]]
    return radio_config(pos, seed=seed, duration_s=12.0, beacon={"period_s": 0.01, "timing": "poisson"},
                        sinr={"reception": reception, "sensitivity_dbm": -130.0, "fading": fading,
                              "sinr_threshold_db": -1.0})


def received_by_pair(pk):
    ok = pk[~pk.cause.isin(["half_duplex", "dropped_busy"])]
    g = ok.assign(pair=ok.src // 2).groupby("pair").cause.agg(n="size", k=lambda c: (c == "received").sum())
    return g


@pytest.mark.parametrize("fading", ["none", pytest.param("rayleigh", marks=pytest.mark.slow)])
def test_single_link_delivery_against_the_per_curve(tmp_path, fading):
    pk = packets_of(pairs_config(3, fading), tmp_path)
    g = received_by_pair(pk)
    expect = per_success if fading == "none" else rayleigh_success
    wrong_bpsk = lambda s: (1 - 0.5 * erfc(np.sqrt(s))) ** BITS  # noqa: E731
    rejected = bpsk_rejected = 0
    for pair, (n, k) in g.iterrows():
        snr = 10 ** (SNRS_DB[pair] / 10)
        assert n > 1500
        assert abs(zscore(k, n, float(expect(snr)))) < Z, (fading, SNRS_DB[pair], k / n, expect(snr))
        off = 10 ** ((SNRS_DB[pair] - 1.0) / 10)  # a budget 1 dB wrong
        rejected += abs(zscore(k, n, float(expect(off)))) > Z
        bpsk_rejected += abs(zscore(k, n, float(wrong_bpsk(snr)))) > Z
    assert rejected >= 3, "a 1 dB error in the link budget goes unnoticed"
    if fading == "none":
        assert bpsk_rejected >= 3, "the BPSK curve in place of O-QPSK goes unnoticed"


@pytest.mark.slow
def test_threshold_reception_with_rayleigh_fading(tmp_path):
    # received when SNR x |h|^2 >= threshold: P = exp(-thr / SNR)
    pk = packets_of(pairs_config(4, "rayleigh", "threshold"), tmp_path)
    thr = 10 ** (-1.0 / 10)
    for pair, (n, k) in received_by_pair(pk).iterrows():
        snr = 10 ** (SNRS_DB[pair] / 10)
        assert abs(zscore(k, n, math.exp(-thr / snr))) < Z


def test_below_sensitivity_is_never_received(tmp_path):
    d = 10 ** ((0 - 40 - (-95.5)) / 30)  # 0.5 dB below a -95 dBm sensitivity (SNR 5.5 dB: the curve delivers)
    cfg = radio_config([[0, 0], [d, 0]], duration_s=5.0, sinr={"reception": "per", "sensitivity_dbm": -95.0})
    pk = packets_of(cfg, tmp_path)
    assert len(pk) > 50 and set(pk.cause) <= {"below_sensitivity", "half_duplex"}
    assert (pk.cause == "below_sensitivity").sum() > 0.9 * len(pk)


JAM_DBM = 20.0
SEP = 5.0  # each pair's two agents, 5 m apart, either side of the jammer's axis


def jammer_sinr(x):
    """SINR of a pair member at (x, +-2.5) from its partner, jammer at the origin."""
    d_j = math.hypot(x, SEP / 2)
    return mw(rx_dbm(SEP)) / (mw(noise_dbm()) + mw(rx_dbm(d_j, JAM_DBM)))


@pytest.mark.slow
@pytest.mark.parametrize("x", [18.0, 22.0, 26.0, 34.0])
def test_constant_jammer_at_distance_against_the_formula(tmp_path, x):
    cfg = radio_config(
        [[x, -SEP / 2], [x, SEP / 2]],
        seed=int(x),
        duration_s=15.0,
        beacon={"period_s": 0.01, "timing": "poisson"},
        sinr={"reception": "per"},
        jammers=[{"position_m": [0.0, 0.0], "power_dbm": JAM_DBM}],
    )
    pk = packets_of(cfg, tmp_path)
    ok = pk[~pk.cause.isin(["half_duplex", "dropped_busy"])]
    n, k = len(ok), int((ok.cause == "received").sum())
    assert n > 2000
    s = jammer_sinr(x)
    p = float(per_success(s))
    assert abs(zscore(k, n, p)) < Z, (x, k / n, p)
    assert np.allclose(ok.sinr_db, 10 * math.log10(s), atol=1e-6)
    lost = ok[ok.cause == "sinr"]
    assert (lost.interferer_jammer == 0).all() and lost.interferer_agent.isna().all()
    if 0.02 < p < 0.98:  # the same data reject a jammer 1 dB weaker than configured
        weaker = mw(rx_dbm(SEP)) / (mw(noise_dbm()) + mw(rx_dbm(math.hypot(x, SEP / 2), JAM_DBM - 1)))
        assert abs(zscore(k, n, float(per_success(weaker)))) > Z


@pytest.mark.slow
def test_half_duplex_same_instants_and_poisson(tmp_path):
    # periodic beacons at the same instants: each agent is on air whenever the other sends
    same = radio_config([[0, 0], [10, 0]], duration_s=5.0, beacon={"phase": "zero"})
    pk = packets_of(same, tmp_path, "same")
    assert len(pk) > 90 and (pk.cause == "half_duplex").all() and not pk.delivered.any()
    # Poisson generation, no MAC: the receiver's own airtime overlaps a packet with probability
    # 1 - e^{-lambda T} / (1 + lambda T); nothing else is lost (31 dB SNR, no one else)
    lam, T = 50.0, 25 * 8 / 200e3
    cfg = radio_config([[0, 0], [10, 0]], duration_s=60.0, beacon={"timing": "poisson", "period_s": 1 / lam})
    pk = packets_of(cfg, tmp_path, "poisson")
    pk = pk[pk.cause != "dropped_busy"]
    p_hd = 1 - math.exp(-lam * T) / (1 + lam * T)
    assert abs(zscore(int((pk.cause == "half_duplex").sum()), len(pk), p_hd)) < Z
    assert set(pk.cause) == {"half_duplex", "received"}
    assert abs(zscore(int((pk.cause == "half_duplex").sum()), len(pk), 2 * p_hd)) > Z  # a wrong rate is caught


def test_poisson_gaps_are_exponential(tmp_path):
    from scipy import stats

    cfg = radio_config([[0, 0], [100, 0], [0, 100]], duration_s=200.0, beacon={"timing": "poisson", "period_s": 0.2})
    pk = packets_of(cfg, tmp_path)
    gaps = []
    for _src, g in pk.drop_duplicates(["src", "seq"]).groupby("src"):
        gaps += np.diff(np.sort(g.t_gen_s.to_numpy())).tolist()
    gaps = np.array(gaps)
    assert len(gaps) > 2500
    assert stats.kstest(gaps, "expon", args=(0, 0.2)).pvalue > 1e-4
    assert stats.kstest(gaps, "expon", args=(0, 0.22)).pvalue < 1e-4  # 10% wrong mean rejected


def test_with_the_default_sensitivity_a_link_fades_along_the_curve(tmp_path):
    # the default (-106.58 dBm, ns-3's) lies below the curve: at -96 dBm (SNR 5 dB), where a
    # -95 dBm cut would deliver nothing, the packet error curve delivers almost everything
    d = 10 ** ((0 - 40 - (-96.0)) / 30)
    cfg = radio_config([[0, 0], [d, 0]], duration_s=5.0, sinr={"reception": "per"})
    pk = packets_of(cfg, tmp_path)
    on_air = pk[pk.cause != "half_duplex"]
    assert len(on_air) > 50 and (on_air.cause == "received").mean() > 0.9
