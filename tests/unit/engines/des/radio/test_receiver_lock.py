"""One radio hears one frame at a time: the receiver's lock, against an expectation this test
computes itself.

The ALOHA ring of test_aloha.py (agent 0 at the centre of 40 senders 10 m away, equal powers, 1 ms
frames, Poisson generation, no MAC) with the default reception (``per``: the O-QPSK packet error
curve). From the frames' start times alone (the Poisson process's instants, set up by the run,
not its verdicts), the powers of the link budget and the PER curve (``cosim.models.radio``), the
test replays the receiver at the centre: a frame that starts while the centre transmits is half
duplex; one that starts while it is locked onto another is lost (``receiver_busy``), whatever
its SINR; an idle receiver locks onto a frame whose SINR at its start reaches the sync
threshold, and that frame survives with probability prod over its pieces of
(1 - BER(SINR))^bits, the interference of every frame overlapping it counted. The engine's
received count at the centre must fall within 4.5 sigma of the sum of those probabilities, at
light and heavy load; the old receiver that judged every frame on its own SINR (no lock) must
fall outside.
"""

import math

import numpy as np
import pytest

from cosim.models.radio import dbm_to_mw, mean_rx_dbm, params_from_config, success_probability
from tests.unit.engines.des.radio.helpers import Z, packets_of, radio_config, ring

N_RING = 40
T = 25 * 8 / 200e3  # 1 ms


def _run(G, tmp_path):
    lam = G / ((N_RING + 1) * T)
    cfg = radio_config(ring(N_RING, 10.0), seed=11, duration_s=round(3.0 / G),
                       beacon={"timing": "poisson", "period_s": 1.0 / lam}, sinr={"reception": "per"})
    return cfg, packets_of(cfg, tmp_path, f"g{G}")


def _expected(cfg, pk, lock: bool):
    """Per frame to the centre (not half duplex): (its start, P(received)) under the receiver
    model the test replays (``lock``: one frame at a time; else every frame on its own)."""
    s = cfg.medium.sinr
    p = params_from_config(s)
    sig = float(dbm_to_mw(mean_rx_dbm(np.array([10.0]), p)[0]))  # every ring sender at the centre
    noise = float(dbm_to_mw(s.noise_dbm))
    sync = 10 ** (s.sync_sinr_db / 10)
    on_air = pk[pk.cause != "dropped_busy"].drop_duplicates(["src", "seq"])
    frames = on_air.sort_values(["t_tx_s", "src"])[["t_tx_s", "src"]].to_numpy()
    t0s, srcs = frames[:, 0], frames[:, 1].astype(int)
    out = {}
    busy_until, own_until = -math.inf, -math.inf
    bits = T * cfg.medium.bit_rate_bps
    own = t0s[srcs == 0]
    for t0, src in zip(t0s, srcs):
        if src == 0:  # the centre transmits: it drops what it was receiving
            own_until, busy_until = t0 + T, -math.inf
            continue
        if own_until + cfg.medium.csma.turnaround_s > t0 or np.any((own < t0 + T) & (own + T > t0)):
            continue  # half duplex: it transmitted during the frame, or was turning round at its start
        others = (srcs != src) & (srcs != 0) & (t0s < t0 + T) & (t0s + T > t0)
        if lock:
            if busy_until > t0:
                out[(src, t0)] = 0.0
                continue
            at_start = np.count_nonzero(others & (t0s <= t0) & (t0s + T > t0))
            if sig < sync * (noise + at_start * sig):
                out[(src, t0)] = 0.0
                continue
            busy_until = t0 + T
        # the airtime cut at every start and end of an overlapping frame: its interference count
        cuts = np.unique(np.clip(np.concatenate([[t0, t0 + T], t0s[others], t0s[others] + T]), t0, t0 + T))
        mids = 0.5 * (cuts[1:] + cuts[:-1])
        count = ((t0s[others][None, :] <= mids[:, None]) & (t0s[others][None, :] + T > mids[:, None])).sum(1)
        sinr = sig / (noise + count * sig)
        out[(src, t0)] = float(success_probability(sinr, np.diff(cuts) / T * bits, s.modulation))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("G", [0.25, 2.0])
def test_the_centre_receives_one_frame_at_a_time_as_the_replayed_receiver_says(tmp_path, G):
    cfg, pk = _run(G, tmp_path)
    to_c = pk[(pk.dst == 0) & ~pk.cause.isin(["half_duplex", "dropped_busy"])]
    got = {(int(s), float(t)): c for s, t, c in zip(to_c.src, to_c.t_tx_s, to_c.cause)}
    exp = _expected(cfg, pk, lock=True)
    assert set(exp) == set(got) and len(exp) > 2000
    probs = np.array([exp[k] for k in got])
    received = np.array([got[k] == "received" for k in got])
    # a frame that starts while the receiver is locked onto another is never received
    busy = np.array([got[k] == "receiver_busy" for k in got])
    assert busy.sum() > 0.1 * len(busy) and not received[probs == 0.0].any()
    mean, var = probs.sum(), (probs * (1 - probs)).sum()
    z = (received.sum() - mean) / math.sqrt(var)
    assert abs(z) < Z, (G, received.mean(), mean / len(probs), z)
    # power: the receiver without a lock (every frame on its own SINR) is rejected by the same data
    free = _expected(cfg, pk, lock=False)
    pf = np.array([free[k] for k in got])
    z_free = (received.sum() - pf.sum()) / math.sqrt((pf * (1 - pf)).sum())
    assert abs(z_free) > Z, (G, z_free)


@pytest.mark.slow
def test_threshold_reception_keeps_the_textbook_aloha_curve_with_the_lock(tmp_path):
    # equal powers: any overlap leaves SINR <= 0 dB against 3 dB, lock or not, so the lock changes
    # nothing: P = (e^{-lambda T} / (1 + lambda T))^39 (test_aloha.py has the whole curve)
    G = 1.0
    lam = G / ((N_RING + 1) * T)
    cfg = radio_config(ring(N_RING, 10.0), seed=11, duration_s=6, beacon={"timing": "poisson", "period_s": 1 / lam},
                       sinr={"sinr_threshold_db": 3.0})
    pk = packets_of(cfg, tmp_path, "thr")
    to_c = pk[(pk.dst == 0) & ~pk.cause.isin(["half_duplex", "dropped_busy"])]
    lt = G / (N_RING + 1)
    p = (math.exp(-lt) / (1 + lt)) ** (N_RING - 1)
    k, n = int((to_c.cause == "received").sum()), len(to_c)
    assert abs((k - n * p) / math.sqrt(n * p * (1 - p))) < Z
    assert (to_c.cause == "receiver_busy").any()


@pytest.mark.slow
@pytest.mark.parametrize("capture", ["none", "preamble"])
def test_a_stronger_frame_in_the_locked_frames_preamble_takes_the_lock_only_with_capture(tmp_path, capture):
    # the listener at 0; A 5 m away, B 20 m away (18 dB weaker); Poisson frames, no MAC, threshold
    # reception: an A frame that starts within 160 us after a B frame is captured by A with
    # capture = "preamble" (A received: SINR about 18 dB; B receiver_busy), never without it
    cfg = radio_config([[0, 0], [5, 0], [-20, 0]], seed=4, duration_s=10.0,
                       beacon={"timing": "poisson", "period_s": 0.004}, sinr={"capture": capture})
    pk = packets_of(cfg, tmp_path, capture)
    to_c = pk[(pk.dst == 0) & ~pk.cause.isin(["half_duplex", "dropped_busy"])]
    a = to_c[to_c.src == 1].t_tx_s.to_numpy()
    b = to_c[to_c.src == 2].t_tx_s.to_numpy()
    cause = {(int(s), float(t)): c for s, t, c in zip(to_c.src, to_c.t_tx_s, to_c.cause)}
    # B frames each with an A frame starting in its preamble (and nothing else near)
    pre = cfg.medium.sinr.preamble_s
    pairs = [(tb, ta) for tb in b for ta in a[(a > tb) & (a < tb + pre)]
             if not np.any((a > tb - T) & (a < tb)) and not np.any((b > tb) & (b < ta + T))]
    assert len(pairs) > 10
    for tb, ta in pairs:
        if capture == "preamble":
            assert (cause[(1, ta)], cause[(2, tb)]) == ("received", "receiver_busy")
        else:
            assert cause[(1, ta)] == "receiver_busy" and cause[(2, tb)] == "sinr"
