"""The medium on its own: geometry, jamming, probabilities, draws, delays, counters, packet log.

Static agents at positions the test chooses; every expectation is computed here from those
positions and the area, with the paper's formulas written out, not read from the medium.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.config import parse_config
from cosim.engines.des.motion import Motion
from cosim.engines.des.radio.medium import Medium
from cosim.engines.scenario import build_scenario

Q = np.array([[0.0, 0.0], [30.0, 0.0], [0.0, 40.0], [60.0, 0.0], [200.0, 200.0], [0.0, -25.0]])
AREA = {"kind": "rect", "min_m": [10.0, -5.0], "max_m": [20.0, 5.0]}  # between agent 0 and 1 (and 3)


class Sink:
    def __init__(self):
        self.rows = []

    def append(self, **cols):
        self.rows.append(cols)

    def column(self, name):
        return np.concatenate([np.asarray(r[name]) for r in self.rows])


def _medium(seed=0, **sections):
    data = {"name": "m", "engine": "des", "seed": seed, "time": {"duration_s": 10.0},
            "swarm": {"positions_m": Q.tolist()}, "destination": {"position_m": [0, 0]},
            "jamming": {"areas": [AREA]},
            "medium": {"latency_s": 0.002, "bit_rate_bps": 250_000.0, "jitter": "none"},
            "logging": {"packets": "all"}, "receiver": {"quality": "exact"}}
    for k, v in sections.items():
        data[k] = {**data.get(k, {}), **v}
    cfg = parse_config(data)
    sc = build_scenario(cfg)
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)]
    sink = Sink()
    md = Medium(cfg, sc, Motion(sc.start_positions, 1.0), *rngs, packets=sink)
    md.rebuild(0.0)
    return md, sink, cfg


def _a(r):  # a(r) = exp(-beta (r/r0)^v), paper constants
    beta = 1e-5 * (2.0**2 - 1.0)
    return math.exp(-beta * (r / 5.0) ** 3)


def test_candidates_are_every_agent_within_reach_plus_margin():
    md, _, _ = _medium()
    reach = 5.0 * (-math.log(1e-9) / 3e-5) ** (1 / 3)  # where a(r) = candidate_p_min
    assert md.reach == pytest.approx(reach)
    radius = reach + 2.0 * md.speed_bound * 1.0
    for i in range(len(Q)):
        want = [j for j in range(len(Q)) if j != i and np.hypot(*(Q[i] - Q[j])) <= radius]
        assert md.candidates(i).tolist() == want
    g = md.candidate_graph()
    assert g.number_of_edges() == sum(len(md.candidates(i)) for i in range(len(Q))) // 2


def test_link_geometry_jamming_and_probability_from_first_principles():
    md, _, _ = _medium()
    g = md.links(np.array([0]), np.array([0.0]))
    for k, j in enumerate(g.dst.tolist()):
        r = float(np.hypot(*(Q[j] - Q[0])))
        crosses = j in (1, 3)  # the segment 0 -> j passes through the area
        assert g.r[k] == pytest.approx(r)
        assert bool(g.jammed[k]) == crosses and not g.inside[k]
        assert g.p[k] == pytest.approx(_a(r) * (0.5 if crosses else 1.0))
        assert bool(g.in_range[k]) == (_a(r) >= 0.94)


def test_both_directions_of_a_crossing_link_are_attenuated_alike():
    md, _, _ = _medium()
    fwd = md.links(np.array([0]), np.array([0.0]))
    back = md.links(np.array([1]), np.array([0.0]))
    assert fwd.p[fwd.dst == 1][0] == back.p[back.dst == 0][0] == pytest.approx(0.5 * _a(30.0))


def test_an_end_inside_an_area_gets_nothing_and_an_inactive_area_nothing_either():
    md, _, _ = _medium(swarm={"positions_m": [[15.0, 0.0], [50.0, 0.0]]})
    g = md.links(np.array([0]), np.array([0.0]))
    assert g.inside.tolist() == [True] and g.p.tolist() == [0.0]
    md2, _, _ = _medium(jamming={"areas": [{**AREA, "active_s": [5.0, 9.0]}]})
    before = md2.links(np.array([0]), np.array([1.0]))
    during = md2.links(np.array([0]), np.array([6.0]))
    assert not before.jammed.any() and during.jammed[during.dst == 1].all()


def test_a_batch_draws_what_its_transmissions_draw_one_by_one():
    srcs, ts = np.array([0, 1, 2, 5]), np.array([0.0, 0.1, 0.2, 0.3])
    md, _, _ = _medium(seed=4, medium={"jitter": "uniform", "jitter_max_s": 0.01})
    whole = md.links(srcs, ts)
    d = md.draw(whole, 0, len(whole.dst), "beacon")
    md1, _, _ = _medium(seed=4, medium={"jitter": "uniform", "jitter_max_s": 0.01})
    parts = [md1.draw(md1.links(srcs[b:b + 1], ts[b:b + 1]), 0, int(whole.off[b + 1] - whole.off[b]), "beacon")
             for b in range(len(srcs))]
    np.testing.assert_array_equal(d.delivered, np.concatenate([p.delivered for p in parts]))
    np.testing.assert_array_equal(d.delay, np.concatenate([p.delay for p in parts]))


def test_delays_are_latency_airtime_and_distance_over_c():
    md, _, cfg = _medium(channel={"reception_threshold": 0.5}, medium={"latency_s": 0.002, "bit_rate_bps": 250_000.0})
    g = md.links(np.array([0]), np.array([0.0]))
    d = md.draw(g, 0, len(g.dst), "beacon")
    r = g.r[d.delivered]
    want = 0.002 + cfg.beacon.size_bytes * 8 / 250_000.0 + r / 299_792_458.0
    np.testing.assert_allclose(d.delay, want, rtol=0, atol=1e-15)


def test_ideal_channel_delivers_exactly_the_links_above_the_threshold_with_no_delay():
    md, _, _ = _medium(medium={"channel": "ideal"})
    g = md.links(np.arange(len(Q)), np.zeros(len(Q)))
    d = md.draw(g, 0, len(g.dst), "beacon")
    want = np.array([_a(r) * (0.5 if j else 1.0) >= 0.94 for r, j in zip(g.r, g.jammed)]) & ~g.inside
    np.testing.assert_array_equal(d.delivered, want)
    assert (d.delay == 0).all()


def test_threshold_admission_keeps_delivered_packets_of_quality_at_least_p_t():
    md, _, _ = _medium(seed=2, receiver={"admission": "threshold"})
    g = md.links(np.arange(len(Q)), np.zeros(len(Q)))
    d = md.draw(g, 0, len(g.dst), "beacon")
    np.testing.assert_array_equal(d.admitted, d.delivered & (g.quality >= 0.94))
    md2, _, _ = _medium(seed=2, receiver={"admission": "all"})
    g2 = md2.links(np.arange(len(Q)), np.zeros(len(Q)))
    d2 = md2.draw(g2, 0, len(g2.dst), "beacon")
    np.testing.assert_array_equal(d2.admitted, d2.delivered)


def test_counters_and_packet_log_agree_with_the_draws():
    md, sink, _ = _medium(seed=3)
    srcs, ts = np.array([0, 1]), np.array([0.0, 0.5])
    g = md.links(srcs, ts)
    seqs = md.next_seqs(srcs)
    d = md.draw(g, 0, len(g.dst), "beacon")
    t_rx, measured = md.account(g, 0, 0, len(g.dst), d, "beacon", seqs)
    c = md.counts
    assert c["transmissions"] == 2 and c["candidates"] == len(g.dst)
    assert c["delivered"] == int(d.delivered.sum()) and c["admitted"] == len(t_rx)
    assert sink.column("dst").tolist() == g.dst.tolist()
    assert sink.column("delivered").tolist() == d.delivered.tolist()
    assert sink.column("seq").tolist() == [0] * int(g.off[1]) + [0] * int(g.off[2] - g.off[1])
    np.testing.assert_array_equal(t_rx, g.t[d.admitted] + d.delay[d.admitted[d.delivered]])
    np.testing.assert_array_equal(measured, g.quality[d.admitted])  # exact: the true quality
    assert md.next_seqs(np.array([0])).tolist() == [1]
