"""The receiver's measurement models, against what the test sets up.

Static agents, so each link has a fixed true quality q, computed here from the
positions (a(r) x the jamming factor); many beacons through the medium.

- exact: the measured quality is q itself;
- rssi: q^(10^(-X/10)) with X ~ N(0, sigma): the test recovers X from each measurement,
  X = 10 log10(ln q / ln q_measured), and checks its mean, standard deviation and normality
  (4.5 sigma); the same check rejects a sigma 10% off;
- prr: each measurement equals the fraction of the sender's last W beacon numbers the
  receiver heard, recounted by the test from the delivered flags in beacon order;
- admission: a packet is admitted exactly when its *measured* quality is >= P_T.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from cosim.config import parse_config
from cosim.engines.des.motion import Motion
from cosim.engines.des.radio.medium import Medium
from cosim.engines.scenario import build_scenario

Z = 4.5
Q = np.array([[0.0, 0.0], [20.0, 0.0], [55.0, 0.0], [0.0, -66.0], [30.0, 30.0]])  # a: 0.998, 0.961, 0.933
AREA = {"kind": "rect", "min_m": [5.0, 20.0], "max_m": [40.0, 40.0]}  # agent 4 inside


def _true_q(i, j):
    r = float(np.hypot(*(Q[i] - Q[j])))
    a = math.exp(-3e-5 * (r / 5.0) ** 3)
    if 4 in (i, j):
        return 0.0
    return a


def _medium(quality, seed=3, **rx):
    cfg = parse_config({"name": "rx", "engine": "des", "seed": seed, "time": {"duration_s": 10.0},
                        "swarm": {"positions_m": Q.tolist()}, "destination": {"position_m": [0, 0]},
                        "jamming": {"areas": [AREA]}, "logging": {"packets": "all"},
                        "receiver": {"quality": quality, "admission": "threshold", **rx}})
    sc = build_scenario(cfg)
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)]
    md = Medium(cfg, sc, Motion(sc.start_positions, 1.0), *rngs, packets=None)
    md.rebuild(0.0)
    return md


def _beacons(md, src, n):
    """n beacons of src, one at a time; per beacon: (dst, delivered, measured, admitted)."""
    out = []
    for k in range(n):
        g = md.links(np.array([src]), np.array([0.01 * k]))
        seqs = md.next_seqs(np.array([src]), beacon=True)
        d = md.draw(g, 0, len(g.dst), "beacon")
        md.account(g, 0, 0, len(g.dst), d, "beacon", seqs)
        meas = np.full(len(g.dst), np.nan)
        meas[d.delivered] = d.measured
        out.append((g.dst.copy(), d.delivered.copy(), meas, d.admitted.copy(), g.quality.copy()))
    return out


def test_exact_measures_the_true_quality():
    md = _medium("exact")
    for dst, dlv, meas, _adm, _q in _beacons(md, 0, 200):
        for j, ok, m in zip(dst, dlv, meas):
            if ok:
                assert m == pytest.approx(_true_q(0, j), rel=1e-12)


def _rssi_errors(n=20_000, sigma=2.0):
    md = _medium("rssi", rssi_error_db=sigma)
    xs = []
    for dst, dlv, meas, _adm, _q in _beacons(md, 0, n):
        for j, ok, m in zip(dst, dlv, meas):
            tq = _true_q(0, j)
            if ok and 0 < tq < 1 and 0 < m < 1:
                xs.append(10 * math.log10(math.log(tq) / math.log(m)))
    return np.asarray(xs)


def _rssi_check(x, sigma):
    n = len(x)
    ok_mean = abs(x.mean()) < Z * sigma / math.sqrt(n)
    ok_sd = abs(x.std(ddof=1) - sigma) < Z * sigma / math.sqrt(2 * (n - 1))
    ok_shape = stats.kstest(x / sigma, "norm").pvalue > 1e-6
    return ok_mean and ok_sd and ok_shape


@pytest.mark.slow
def test_rssi_noise_is_log_normal_with_the_configured_sigma_and_a_wrong_sigma_fails():
    x = _rssi_errors()
    assert len(x) > 30_000
    assert _rssi_check(x, 2.0)
    assert not _rssi_check(x, 2.2) and not _rssi_check(x, 1.8)  # the check has the power to tell


@pytest.mark.slow
def test_rssi_keeps_zero_and_one_and_admits_on_the_measurement():
    md = _medium("rssi", rssi_error_db=3.0)
    below_pt_admitted = above_pt_refused = 0
    for _dst, dlv, meas, adm, q in _beacons(md, 0, 3000):
        np.testing.assert_array_equal(adm, dlv & (np.nan_to_num(meas, nan=-1.0) >= 0.94))
        below_pt_admitted += int((adm & (q < 0.94)).sum())
        above_pt_refused += int((dlv & ~adm & (q >= 0.94)).sum())
        assert (meas[dlv & (q == 0.0)] == 0.0).all()
    # measurement noise: the receiver admits some links it should not and refuses some it should
    assert below_pt_admitted > 0 and above_pt_refused > 0


@pytest.mark.parametrize("window", [1, 5, 20, 64])
def test_prr_is_the_fraction_of_the_last_w_beacon_numbers_heard(window):
    md = _medium("prr", prr_window=window)
    heard = {}  # dst -> delivered flags by beacon number
    for b, (dst, dlv, meas, adm, _q) in enumerate(_beacons(md, 0, 400)):
        for j, ok, m, a in zip(dst.tolist(), dlv, meas, adm):
            h = heard.setdefault(j, {})
            h[b] = bool(ok)
            if not ok:
                continue
            first = min(k for k, v in h.items() if v)
            nums = range(max(first, b - window + 1), b + 1)
            want = (sum(h.get(k, False) for k in nums) + 1.0) / (len(nums) + 2.0)  # the Beta(1, 1) prior
            assert m == pytest.approx(want, abs=1e-15), (j, b)
            assert a == (m >= 0.94)


@pytest.mark.slow
def test_prr_estimates_the_reception_probability():
    md = _medium("prr", prr_window=64)
    est = {}
    for dst, dlv, meas, _adm, _q in _beacons(md, 0, 6000)[100:]:
        for j, ok, m in zip(dst.tolist(), dlv, meas):
            if ok:
                est.setdefault(j, []).append(m)
    for j, ms in est.items():
        p = _true_q(0, j)
        # a measurement is a reception ratio over 64 beacons given that the last one was heard,
        # with the Beta(1, 1) prior: E = (1 + 63 p + 1) / (64 + 2)
        mean_given_heard = (2 + 63 * p) / 66
        # every draw enters 64 windows with weight 1/64: the mean's sd is about that of the draws' mean
        tol = Z * math.sqrt(p * (1 - p) / len(ms))
        assert abs(np.mean(ms) - mean_given_heard) < tol, (j, np.mean(ms), mean_given_heard, tol)


def test_prr_does_not_admit_a_link_on_its_first_packet():
    # Laplace's rule: the first beacon heard measures 2/3, and P_T = 0.94 needs 15 in a row;
    # the plain fraction ([0, 0]) measured 1.0 and admitted every link at once
    for prior, first_value in (((1.0, 1.0), 2 / 3), ((0.0, 0.0), 1.0)):
        md = _medium("prr", prr_window=20, prr_prior=list(prior))
        seen = {}
        for dst, dlv, meas, adm, _q in _beacons(md, 0, 60):
            for j, ok, m, a in zip(dst.tolist(), dlv, meas, adm):
                if ok and j not in seen:
                    seen[j] = (m, a)
        assert seen and all(m == pytest.approx(first_value) for m, _ in seen.values())
        assert all(a == (first_value >= 0.94) for _, a in seen.values())


def test_prr_decays_while_nothing_arrives():
    # agent 1 (a = 0.998) hears agent 0's beacons; read k beacon periods after the last one
    # arrived, the k numbers since count as missed: with W = 20 and the [1, 1] prior, after a run
    # of 20 heard the estimate is (20 - k + 1) / (20 + 2), and 1 / 22 once W numbers are missed
    md = _medium("prr", prr_window=20)
    period = md.receiver.period
    assert period == 1.0  # the config's beacon period
    _beacons(md, 0, 40)
    rx = md.receiver
    row, col = np.array([1]), np.array([0])
    heard = int(np.bitwise_count(rx.bits[row, col])[0])
    now = float(rx.as_read(row, col, np.array([0.5]), np.array([0.3 * period]))[0])
    assert now == 0.5  # within a period: what was measured
    for k in (1, 5, 19, 20, 30):
        got = float(rx.as_read(row, col, np.array([0.5]), np.array([k * period + 0.01]))[0])
        # the last k numbers missed: the bits of the window shifted by k
        left = int(np.bitwise_count(np.left_shift(rx.bits[row, col], np.uint64(k)) & np.uint64((1 << 20) - 1))[0]) \
            if k < 20 else 0
        assert got == pytest.approx((left + 1) / 22), k
        assert left <= max(heard - k, 0) + 1
    # an exact receiver's entries do not age
    ex = _medium("exact").receiver
    assert ex.as_read(row, col, np.array([0.7]), np.array([100.0]))[0] == 0.7
