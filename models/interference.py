"""The shared channel's reception arithmetic on a batch of transmissions; pure numpy.

A batch is K transmissions (k = 0 .. K-1, each with an airtime [t0_k, t1_k)) and their L links
(transmission, receiver), in order of transmission. Each step below takes and returns flat arrays,
so that a whole batch is a handful of vectorised calls, and each is tested alone against a
direct per-transmission computation (tests/unit/models/test_interference.py):

1. ``overlapping_pairs``: the pairs (k, m) with m on air during k's airtime;
2. ``constant_pieces``: each airtime cut at every overlapping start and end (of another
   transmission or a jammer's emission) into pieces of constant interference;
3. ``link_pieces``: the (link, piece) grid;
4. ``interference_on_pieces``: noise plus the summed power of everything on air, per (link,
   piece);
5. ``lowest_sinr``: each link's lowest SINR and the first piece where it was lowest;
6. ``success_probability_on_pieces``: prod over pieces of (1 - BER(SINR))^bits;
7. ``strongest_interferers``: for the links that failed, the strongest interferer where the SINR
   was lowest.

Every sum runs in the same order whichever batch a transmission is in, so a batch gives the
bits that one transmission at a time gives (the des engine's batching depends on it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .radio import ber

__all__ = ["ragged", "overlapping_pairs", "Pieces", "constant_pieces", "link_pieces", "interference_on_pieces",
           "lowest_sinr", "success_probability_on_pieces", "strongest_interferers"]


def ragged(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """concatenate(arange(s, s + c) for s, c in zip(starts, counts)), without a loop."""
    counts = np.asarray(counts, np.int64)
    total = int(counts.sum())
    if not total:
        return np.zeros(0, np.int64)
    ends = np.cumsum(counts)
    base = np.repeat(np.asarray(starts, np.int64) - (ends - counts), counts)
    return base + np.arange(total)


def overlapping_pairs(t0: np.ndarray, t1: np.ndarray, slot: np.ndarray, on_t0: np.ndarray, on_t1: np.ndarray,
                      max_air_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(k, m): transmission m of those on air (starts ``on_t0`` sorted, ends ``on_t1``) is on air
    at some instant of transmission k's airtime [t0_k, t1_k), and m is not k itself (``slot``:
    k's index among those on air). No airtime is longer than ``max_air_s``. Pairs in order of k,
    then m."""
    lo = np.searchsorted(on_t0, t0 - max_air_s, side="right")
    hi = np.searchsorted(on_t0, t1, side="left")
    cnt = np.maximum(hi - lo, 0)
    p_k = np.repeat(np.arange(len(t0)), cnt)
    p_m = ragged(lo, cnt)
    keep = (on_t1[p_m] > t0[p_k]) & (p_m != slot[p_k])
    return p_k[keep], p_m[keep]


@dataclass
class Pieces:
    """The airtimes of a batch cut into pieces of constant interference.

    Piece i (global index, pieces of transmission k are ``offset[k] .. offset[k + 1]``) belongs to
    transmission ``k[i]`` and lasts ``duration_s[i]``. An overlap (a pair, or a jammer's emission)
    is active on the pieces ``first[j] .. last[j] - 1`` (global indices, within its transmission's)."""

    k: np.ndarray
    duration_s: np.ndarray
    count: np.ndarray  # pieces per transmission
    offset: np.ndarray  # (K + 1,)
    pair_first: np.ndarray
    pair_last: np.ndarray
    jam_first: np.ndarray
    jam_last: np.ndarray


def constant_pieces(t0: np.ndarray, t1: np.ndarray, pair_k: np.ndarray, pair_a: np.ndarray, pair_b: np.ndarray,
                    jam_k: np.ndarray, jam_a: np.ndarray, jam_b: np.ndarray) -> Pieces:
    """Cut each airtime [t0_k, t1_k) at the start and end (clipped to the airtime) of every overlap:
    the pairs' other transmissions on air over [pair_a, pair_b) and the jammers' emissions over
    [jam_a, jam_b), each of transmission ``pair_k`` / ``jam_k``. Equal instants make one cut."""
    K = len(t0)
    e_k = np.concatenate([np.arange(K), np.arange(K), pair_k, pair_k, jam_k, jam_k])
    e_t = np.concatenate([t0, t1, np.clip(pair_a, t0[pair_k], t1[pair_k]), np.clip(pair_b, t0[pair_k], t1[pair_k]),
                          np.clip(np.asarray(jam_a, float), t0[jam_k], t1[jam_k]),
                          np.clip(np.asarray(jam_b, float), t0[jam_k], t1[jam_k])])
    order = np.lexsort((e_t, e_k))
    sk, st = e_k[order], e_t[order]
    new = np.concatenate([[True], (sk[1:] != sk[:-1]) | (st[1:] != st[:-1])])
    cut_of = np.empty(len(e_k), np.int64)
    cut_of[order] = np.cumsum(new) - 1  # each entry's cut index
    ck, ct = sk[new], st[new]
    piece = np.nonzero(ck[1:] == ck[:-1])[0]  # piece i runs from cut i to cut i + 1
    s_k = ck[piece]
    dur = ct[piece + 1] - ct[piece]
    n_pieces = np.bincount(s_k, minlength=K)
    poff = np.concatenate([[0], np.cumsum(n_pieces)])
    n_p, n_j = len(pair_k), len(jam_k)
    e0 = len(e_k) - 2 * n_j - 2 * n_p  # where the pairs' entries start
    pair_s0 = cut_of[2 * K + np.arange(n_p)] - pair_k  # first active piece (global index)
    pair_s1 = cut_of[2 * K + n_p + np.arange(n_p)] - pair_k
    jam_s0 = cut_of[e0 + 2 * n_p + np.arange(n_j)] - jam_k if n_j else np.zeros(0, np.int64)
    jam_s1 = cut_of[e0 + 2 * n_p + n_j + np.arange(n_j)] - jam_k if n_j else np.zeros(0, np.int64)
    return Pieces(s_k, dur, n_pieces, poff, pair_s0, pair_s1, jam_s0, jam_s1)


def link_pieces(link_k: np.ndarray, pieces: Pieces) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (link, piece) grid: (offsets (L + 1,), each entry's link, each entry's piece); link l's
    entries are ``offsets[l] .. offsets[l + 1]``, one per piece of its transmission."""
    l_np = pieces.count[link_k]
    lp_off = np.concatenate([[0], np.cumsum(l_np)])
    lp_link = np.repeat(np.arange(len(link_k)), l_np)
    lp_piece = ragged(pieces.offset[link_k], l_np)
    return lp_off, lp_link, lp_piece


def interference_on_pieces(noise_mw: float, src_link: np.ndarray, src_mw: np.ndarray, src_first: np.ndarray,
                           src_last: np.ndarray, link_k: np.ndarray, pieces: Pieces,
                           lp_off: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Noise plus every interferer's power, per (link, piece): interferer e adds ``src_mw[e]`` to
    link ``src_link[e]`` over the pieces ``src_first[e] .. src_last[e] - 1`` (global piece indices,
    as ``Pieces`` gives them). Returns (the sums,
    and for each (interferer, piece) entry: its interferer and its (link, piece) index)."""
    span = src_last - src_first
    x_src = np.repeat(np.arange(len(src_link)), span)
    x_lp = lp_off[src_link][x_src] + (ragged(src_first, span) - pieces.offset[link_k[src_link]][x_src])
    total = noise_mw + np.bincount(x_lp, weights=src_mw[x_src], minlength=int(lp_off[-1]))
    return total, x_src, x_lp


def lowest_sinr(sinr: np.ndarray, lp_link: np.ndarray, lp_off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each link's lowest SINR over its pieces, and the first (link, piece) entry where it was."""
    sinr_min = np.minimum.reduceat(sinr, lp_off[:-1])
    is_min = sinr == sinr_min[lp_link]
    worst = lp_off[:-1].copy()
    hits = np.nonzero(is_min)[0]
    firsts = np.unique(lp_link[hits], return_index=True)[1]
    worst[lp_link[hits[firsts]]] = hits[firsts]
    return sinr_min, worst


def success_probability_on_pieces(sinr: np.ndarray, duration_s: np.ndarray, lp_link: np.ndarray,
                                  lp_piece: np.ndarray, live: np.ndarray, bit_rate_bps: float,
                                  modulation: str) -> np.ndarray:
    """prod over each live link's pieces of (1 - BER(SINR))^(bits of the piece); 0 where not live."""
    L = len(live)
    p = np.zeros(L)
    if live.any():
        lpl = live[lp_link]
        bits = duration_s[lp_piece[lpl]] * bit_rate_bps
        logs = bits * np.log1p(-ber(sinr[lpl], modulation))
        p[live] = np.exp(np.bincount(lp_link[lpl], weights=logs, minlength=L)[live])
    return p


def strongest_interferers(failed: np.ndarray, src_link: np.ndarray, src_mw: np.ndarray, src_agent: np.ndarray,
                          src_jammer: np.ndarray, x_src: np.ndarray, x_lp: np.ndarray,
                          worst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each failed link, the strongest interferer on the piece where its SINR was lowest: (the
    agent, the jammer), one of them NaN; both NaN for links that did not fail or met noise only."""
    L = len(failed)
    ia = np.full(L, np.nan)
    ij = np.full(L, np.nan)
    if failed.any() and len(x_src):
        sel = failed[src_link[x_src]] & (x_lp == worst[src_link[x_src]]) & (src_mw[x_src] > 0)
        cand, vals = x_src[sel], src_mw[x_src[sel]]
        o = np.lexsort((-vals, src_link[cand]))
        cand = cand[o]
        lk, fi = np.unique(src_link[cand], return_index=True)
        best = cand[fi]
        ia[lk] = src_agent[best]
        ij[lk] = src_jammer[best]
    return ia, ij
