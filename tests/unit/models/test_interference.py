"""Each step of the shared channel's batch arithmetic (cosim.models.interference) against a direct
computation, one transmission and one link at a time, written here from the definitions."""

import numpy as np
import pytest

from cosim.models.interference import (
    constant_pieces,
    interference_on_pieces,
    link_pieces,
    lowest_sinr,
    overlapping_pairs,
    ragged,
    strongest_interferers,
    success_probability_on_pieces,
)
from cosim.models.radio import success_probability

MAX_AIR = 1.0


def _on_air(rng, n):
    """n transmissions on air: sorted starts on a coarse grid (so that instants coincide), airtimes
    up to MAX_AIR."""
    t0 = np.sort(rng.integers(0, 40, n) * 0.25)
    t1 = t0 + rng.integers(1, 5, n) * 0.25
    return t0, t1


def _batch(rng):
    n_air = int(rng.integers(1, 12))
    a_t0, a_t1 = _on_air(rng, n_air)
    K = int(rng.integers(1, n_air + 1))
    slot = np.sort(rng.choice(n_air, K, replace=False))
    return a_t0, a_t1, slot


def _pairs_direct(t0, t1, slot, a_t0, a_t1):
    return [(k, m) for k in range(len(t0)) for m in range(len(a_t0))
            if m != slot[k] and a_t0[m] < t1[k] and a_t1[m] > t0[k]]


@pytest.mark.parametrize("seed", range(40))
def test_overlapping_pairs_are_every_other_transmission_on_air_during_the_airtime(seed):
    rng = np.random.default_rng(seed)
    a_t0, a_t1, slot = _batch(rng)
    t0, t1 = a_t0[slot], a_t1[slot]
    p_k, p_m = overlapping_pairs(t0, t1, slot, a_t0, a_t1, MAX_AIR)
    assert list(zip(p_k.tolist(), p_m.tolist())) == _pairs_direct(t0, t1, slot, a_t0, a_t1)


def _jams(rng, K, t0, t1):
    j_k = np.sort(rng.integers(0, K, int(rng.integers(0, 4))))
    j_a = t0[j_k] + rng.integers(-2, 4, len(j_k)) * 0.25
    j_b = j_a + rng.integers(1, 4, len(j_k)) * 0.25
    return j_k, j_a, j_b


def _case(seed):
    rng = np.random.default_rng(seed)
    a_t0, a_t1, slot = _batch(rng)
    t0, t1 = a_t0[slot], a_t1[slot]
    p_k, p_m = overlapping_pairs(t0, t1, slot, a_t0, a_t1, MAX_AIR)
    j_k, j_a, j_b = _jams(rng, len(t0), t0, t1)
    pieces = constant_pieces(t0, t1, p_k, a_t0[p_m], a_t1[p_m], j_k, j_a, j_b)
    return rng, t0, t1, p_k, a_t0[p_m], a_t1[p_m], j_k, j_a, j_b, pieces


def _cuts(k, t0, t1, p_k, pa, pb, j_k, ja, jb):
    inst = [t0[k], t1[k]]
    for kk, a, b in [*zip(p_k, pa, pb), *zip(j_k, ja, jb)]:
        if kk == k:
            inst += [min(max(a, t0[k]), t1[k]), min(max(b, t0[k]), t1[k])]
    return sorted(set(inst))


@pytest.mark.parametrize("seed", range(40))
def test_pieces_cut_each_airtime_at_every_overlap_and_say_where_each_is_active(seed):
    _, t0, t1, p_k, pa, pb, j_k, ja, jb, pc = _case(seed)
    for k in range(len(t0)):
        cuts = _cuts(k, t0, t1, p_k, pa, pb, j_k, ja, jb)
        mine = slice(int(pc.offset[k]), int(pc.offset[k + 1]))
        assert (pc.k[mine] == k).all()
        assert pc.duration_s[mine].tolist() == pytest.approx(np.diff(cuts).tolist(), abs=0)
        for kind, ks, a_, b_, first, last in (("pair", p_k, pa, pb, pc.pair_first, pc.pair_last),
                                             ("jam", j_k, ja, jb, pc.jam_first, pc.jam_last)):
            for e in np.nonzero(ks == k)[0]:
                lo, hi = min(max(a_[e], t0[k]), t1[k]), min(max(b_[e], t0[k]), t1[k])
                active = [i for i in range(len(cuts) - 1) if lo <= cuts[i] and cuts[i + 1] <= hi]
                assert list(range(first[e] - pc.offset[k], last[e] - pc.offset[k])) == active, (kind, k, e)


def _links(rng, pieces, K):
    dk = rng.integers(0, 4, K)
    l_k = np.repeat(np.arange(K), dk)
    return l_k


@pytest.mark.parametrize("seed", range(40))
def test_interference_on_each_piece_is_noise_plus_what_is_active_there(seed):
    rng, t0, *_, pc = _case(seed)
    l_k = _links(rng, pc, len(t0))
    if not len(l_k):
        return
    lp_off, lp_link, lp_piece = link_pieces(l_k, pc)
    for link in range(len(l_k)):  # the grid: one entry per piece of the link's transmission
        ents = range(lp_off[link], lp_off[link + 1])
        assert [lp_piece[e] for e in ents] == list(range(pc.offset[l_k[link]], pc.offset[l_k[link] + 1]))
        assert all(lp_link[e] == link for e in ents)
    # interferers: random links, powers and active ranges within the link's pieces
    m = int(rng.integers(0, 10))
    src_link = rng.integers(0, len(l_k), m)
    n_p = pc.count[l_k[src_link]]
    local_first = np.array([rng.integers(0, c + 1) for c in n_p], np.int64)
    local_last = np.array([rng.integers(f, c + 1) for f, c in zip(local_first, n_p)], np.int64)
    base = pc.offset[l_k[src_link]]
    first, last = base + local_first, base + local_last  # global piece indices, as Pieces gives them
    mw = rng.uniform(0, 1e-6, m)
    noise = 1e-9
    total, x_src, x_lp = interference_on_pieces(noise, src_link, mw, first, last, l_k, pc, lp_off)
    for link in range(len(l_k)):
        for i, e in enumerate(range(lp_off[link], lp_off[link + 1])):
            want = noise + sum(mw[j] for j in range(m) if src_link[j] == link and local_first[j] <= i < local_last[j])
            assert total[e] == pytest.approx(want, rel=1e-12)
    # lowest SINR and where
    sig = rng.uniform(1e-8, 1e-6, len(l_k))
    sinr = sig[lp_link] / total
    sinr_min, worst = lowest_sinr(sinr, lp_link, lp_off)
    for link in range(len(l_k)):
        vals = sinr[lp_off[link]:lp_off[link + 1]]
        assert sinr_min[link] == vals.min() and worst[link] == lp_off[link] + int(np.argmin(vals))
    # success over the pieces, the model's own formula per link
    live = rng.random(len(l_k)) < 0.7
    p = success_probability_on_pieces(sinr, pc.duration_s, lp_link, lp_piece, live, 2000.0, "oqpsk")
    for link in range(len(l_k)):
        ents = slice(lp_off[link], lp_off[link + 1])
        want = success_probability(sinr[ents], pc.duration_s[lp_piece[ents]] * 2000.0, "oqpsk") if live[link] else 0.0
        assert p[link] == pytest.approx(want, rel=1e-9, abs=1e-300)  # exp of a sum of ~100s: rounding x 100s
    # the strongest interferer where the SINR was lowest, for failed links
    failed = rng.random(len(l_k)) < 0.5
    agent = rng.integers(0, 50, m).astype(float)
    jammer = np.full(m, np.nan)
    ia, ij = strongest_interferers(failed, src_link, mw, agent, jammer, x_src, x_lp, worst)
    for link in range(len(l_k)):
        i_worst = worst[link] - lp_off[link]
        on = [j for j in range(m) if src_link[j] == link and local_first[j] <= i_worst < local_last[j] and mw[j] > 0]
        if not failed[link] or not on:
            assert np.isnan(ia[link]) and np.isnan(ij[link])
        else:
            assert ia[link] == agent[max(on, key=lambda j: (mw[j], -j))]


def test_ragged_is_a_concatenation_of_ranges():
    assert ragged(np.array([3, 0, 7]), np.array([2, 0, 3])).tolist() == [3, 4, 7, 8, 9]
    assert ragged(np.array([], np.int64), np.array([], np.int64)).tolist() == []


def test_a_wrong_cut_is_caught():
    """Power of the piece test: pieces that ignore the jammers' emissions differ from the direct cut."""
    for seed in range(40):
        _, t0, t1, p_k, pa, pb, j_k, ja, jb, pc = _case(seed)
        if not len(j_k):
            continue
        wrong = constant_pieces(t0, t1, p_k, pa, pb, j_k[:0], ja[:0], jb[:0])
        cuts = [_cuts(k, t0, t1, p_k, pa, pb, j_k, ja, jb) for k in range(len(t0))]
        if any(len(c) - 1 != wrong.count[k] for k, c in enumerate(cuts)):
            return
    raise AssertionError("no case where the jammers add a cut: the test has no power")
