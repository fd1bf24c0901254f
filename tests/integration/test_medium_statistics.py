"""Message-loss statistics of the medium against the model, with the power to catch a wrong p.

Static agents on a line (no controller motion), so every directed pair has a
fixed distance and a fixed reception probability, which the test computes
itself from the positions and the jamming strip it set up (never from the
engine's log): p = a(r) = exp(-beta (r/r0)^v), x 0.5 for a link crossing the
strip, 0 to or from the agent inside it. >= 20,000 seeded transmissions per
pair. Checked: each direction of every link on its own (4.5 sigma), that the
receivers of one beacon draw independently, and that successive beacons on
one link draw independently. The same checks reject a medium that attenuates
only eastward crossing links, and one whose every p is 2% low (both kept as
tests: a check that passes a wrong channel is no check).
"""

import itertools
import math

import numpy as np
import pytest
from scipy import stats

from cosim.analysis.load import load_run
from cosim.config import parse_config
from cosim.engines.des.radio.medium import Medium
from cosim.models.channel import ChannelParams, reception_probability
from cosim.runs.runner import run_experiment

P = ChannelParams()
XS = [0.0, 10.0, 30.0, 60.0, 100.0, 150.0, 42.5]  # the last agent sits inside the strip
STRIP_X = (40.0, 45.0)
STRIP = {"kind": "rect", "min_m": [STRIP_X[0], -1.0], "max_m": [STRIP_X[1], 1.0]}
Z = 4.5


def static_config(**extra):
    cfg = {
        "name": "stats",
        "engine": "des",
        "seed": 2024,
        "time": {"duration_s": 200.0, "control_period_s": 1.0},
        "swarm": {"positions_m": [[x, 0.0] for x in XS]},
        "destination": {"position_m": [0.0, 0.0]},
        "controller": {"gradient": {"gain": 0.0}, "movement": {"destination_speed_mps": 0.0}},
        "detection": {"enabled": False},
        "jamming": {"areas": [STRIP]},
        "beacon": {"period_s": 0.01, "phase": "random"},
        "medium": {"latency_s": 0.0, "bit_rate_bps": 1e9, "propagation_delay": False},
        "receiver": {"quality": "exact"},
        "output": {"sample_every_steps": 50},
    }
    for k, v in extra.items():
        cfg[k] = {**cfg.get(k, {}), **v}
    return parse_config(cfg)


def expected_p(src: int, dst: int) -> float:
    """The model's p for the link src -> dst, from the positions and the strip of this test."""
    xi, xj = XS[src], XS[dst]
    lo, hi = STRIP_X
    if lo <= xi <= hi or lo <= xj <= hi:
        return 0.0
    r = abs(xi - xj)
    a = math.exp(-1e-5 * (2.0**2 - 1.0) * (r / 5.0) ** 3)
    crosses = min(xi, xj) <= hi and max(xi, xj) >= lo
    return a * (0.5 if crosses else 1.0)


def failures(pk, scale: float = 1.0) -> dict:
    """Every check of the module on a packet log; {} when the log agrees with the model x scale."""
    bad = {}
    live = pk[(pk.src != 6) & (pk.dst != 6)]
    # 1. each direction of each link on its own
    g = live.groupby(["src", "dst"]).delivered.agg(["size", "sum"])
    for (i, j), (n, k) in g.iterrows():
        p = scale * expected_p(i, j)
        sd = math.sqrt(n * p * (1 - p))
        z = (k - n * p) / sd if sd > 0 else (0.0 if k == n * p else math.inf)
        if abs(z) >= Z:
            bad[("link", i, j)] = z
    # 2. the receivers of one beacon draw independently: P(both) = p1 p2
    wide = live.pivot_table(index=["src", "seq"], columns="dst", values="delivered", aggfunc="first")
    for src in wide.index.get_level_values(0).unique():
        w = wide.loc[src].dropna(axis=1)
        for d1, d2 in itertools.combinations(w.columns, 2):
            p1, p2 = scale * expected_p(src, d1), scale * expected_p(src, d2)
            if not (0 < p1 < 1 and 0 < p2 < 1):
                continue
            both = (w[d1].astype(bool) & w[d2].astype(bool)).to_numpy()
            n, q = len(both), p1 * p2
            z = (both.sum() - n * q) / math.sqrt(n * q * (1 - q))
            if abs(z) >= Z:
                bad[("receivers", src, d1, d2)] = z
    # 3. successive beacons on one link draw independently: P(d_t and d_t+1) = p^2
    for (i, j), link in live.sort_values("seq").groupby(["src", "dst"]):
        p = scale * expected_p(i, j)
        if not 0 < p < 1:
            continue
        d = link.delivered.to_numpy()
        k, n = int((d[1:] & d[:-1]).sum()), len(d) - 1
        # overlapping pairs share a draw: var = n p^2 (1 - p^2) + 2 (n - 1) (p^3 - p^4)
        var = n * p * p * (1 - p * p) + 2 * (n - 1) * (p**3 - p**4)
        z = (k - n * p * p) / math.sqrt(var)
        if abs(z) >= Z:
            bad[("successive", i, j)] = z
    return bad


def _run(tmp_path_factory, name, mutate=None, **extra):
    out = tmp_path_factory.mktemp(name)
    if mutate is not None:
        real = Medium.links

        def links(self, srcs, ts):
            g = real(self, srcs, ts)
            mutate(g)
            return g

        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(Medium, "links", links)
            run_experiment(static_config(**extra), out)
    else:
        run_experiment(static_config(**extra), out)
    return load_run(out).packets


@pytest.fixture(scope="module")
def packets(tmp_path_factory):
    return _run(tmp_path_factory, "stats")


@pytest.mark.slow
def test_every_link_direction_and_independence_match_the_model(packets):
    live = packets[(packets.src != 6) & (packets.dst != 6)]
    n = live.groupby(["src", "dst"]).size()
    assert (n >= 20_000).all(), n.min()
    crossing = [(i, j) for i, j in n.index if 0 < expected_p(i, j) < reception_probability(abs(XS[i] - XS[j]), P)]
    assert len(crossing) >= 4  # both directions of links across the strip are in the test
    assert failures(packets) == {}
    # exact binomial test per link too
    g = live.groupby(["src", "dst"]).delivered.agg(["size", "sum"])
    pv = [stats.binomtest(int(k), int(m), expected_p(i, j)).pvalue for (i, j), (m, k) in g.iterrows()
          if 0 < expected_p(i, j) < 1]
    assert min(pv) > 1e-4


def _eastward_only(g):
    """A wrong medium: a crossing link is attenuated only when it goes east (src left of dst)."""
    x = np.asarray(XS)
    west = (x[g.src] > x[g.dst]) & g.jammed & ~g.inside
    g.p[west] = g.p[west] / 0.5
    g.quality[west] = g.p[west]


@pytest.mark.slow
def test_a_one_sided_attenuation_fails_the_checks(tmp_path_factory):
    pk = _run(tmp_path_factory, "one_sided", mutate=_eastward_only, time={"duration_s": 40.0})
    bad = failures(pk)
    x = np.asarray(XS)
    west_crossing = [k for k in bad if k[0] == "link" and x[k[1]] > x[k[2]] and expected_p(k[1], k[2]) > 0
                     and expected_p(k[1], k[2]) < reception_probability(abs(x[k[1]] - x[k[2]]), P)]
    assert west_crossing, bad  # each westward crossing link is caught
    assert not [k for k in bad if k[0] == "link" and x[k[1]] < x[k[2]]]  # and no eastward one


@pytest.mark.slow
def test_a_two_percent_bias_fails_the_checks(tmp_path_factory):
    def low(g):
        g.p *= 0.98

    # 50 s (5000 beacons per link): a 2% low p is 14 sigma or more away on the near links
    pk = _run(tmp_path_factory, "biased", mutate=low, time={"duration_s": 50.0})
    bad = failures(pk)
    assert [k for k in bad if k[0] == "link"], "a 2% low channel passed"
    # and the checks accept the same log against the biased model: they measure, not guess
    assert not [k for k in failures(pk, scale=0.98) if k[0] == "link"]


def _correlated(g):
    """A wrong medium: the receivers of one beacon share a draw (p set to 0 or 1 per beacon)."""
    rng = np.random.default_rng(5)
    u = rng.random(len(g.srcs))[g.tx]
    g.p[:] = (u < g.p).astype(float)


@pytest.mark.slow
def test_receivers_that_share_a_draw_fail_the_independence_check(tmp_path_factory):
    pk = _run(tmp_path_factory, "correlated", mutate=_correlated, time={"duration_s": 20.0})
    assert [k for k in failures(pk) if k[0] == "receivers"]


@pytest.mark.slow
def test_agent_inside_an_area_neither_sends_nor_receives(packets):
    inside = packets[(packets.src == 6) | (packets.dst == 6)]
    assert len(inside) >= 20_000
    assert (inside.p_receive == 0).all() and not inside.delivered.any() and inside.jammed.all()


@pytest.mark.slow
def test_far_links_are_candidates_but_not_admitted(packets):
    r_range = 5.0 * (-math.log(0.94) / 3e-5) ** (1 / 3)  # a(R) = P_T
    x = np.asarray(XS)
    dist = np.abs(x[packets.src.to_numpy()] - x[packets.dst.to_numpy()])
    far = packets[(dist > r_range) & ~packets.jammed.to_numpy()]
    assert far.delivered.any()  # the paper channel delivers beyond the range sometimes...
    assert not far.admitted.any()  # ...but the receiver discards them (a < P_T)
    near = packets[(dist < r_range - 0.5) & ~packets.jammed.to_numpy()]
    assert (near.admitted == near.delivered).all()


@pytest.mark.slow
def test_p_zero_never_and_p_one_always(tmp_path):
    # unit disk: p = 1 within range, p = 0 beyond; the strip makes p = 0 for the inside agent
    cfg = static_config(time={"duration_s": 20.0}, medium={"channel": "unit_disk", "unit_disk_range_m": 55.0})
    run_experiment(cfg, tmp_path)
    pk = load_run(tmp_path).packets
    one, zero = pk[pk.p_receive == 1.0], pk[pk.p_receive == 0.0]
    assert len(one) > 10_000 and len(zero) > 10_000
    assert one.delivered.all() and not zero.delivered.any()


@pytest.mark.slow
def test_delays_follow_their_configured_distribution(tmp_path):
    lat, rate, jit, size = 0.003, 250_000.0, 0.004, 30
    cfg = static_config(
        time={"duration_s": 60.0},
        medium={"latency_s": lat, "bit_rate_bps": rate, "propagation_delay": True, "jitter": "uniform",
                "jitter_max_s": jit},
        beacon={"size_bytes": size, "period_s": 0.02},
    )
    run_experiment(cfg, tmp_path)
    pk = load_run(tmp_path).packets
    d = pk[pk.delivered]
    assert d.delay_s.notna().all() and pk[~pk.delivered].delay_s.isna().all()
    np.testing.assert_allclose(d.t_rx_s - d.t_tx_s, d.delay_s, atol=1e-12)
    fixed = lat + size * 8 / rate + d.distance_m / 299_792_458.0
    u = (d.delay_s - fixed).to_numpy()
    assert len(u) >= 20_000
    assert u.min() >= -1e-12 and u.max() < jit
    # mean and quantiles of the jitter: uniform on [0, jit)
    se = jit / np.sqrt(12 * len(u))
    assert abs(u.mean() - jit / 2) < Z * se
    np.testing.assert_allclose(np.quantile(u, [0.1, 0.5, 0.9]), [0.1 * jit, 0.5 * jit, 0.9 * jit], atol=0.02 * jit)
    assert stats.kstest(u / jit, "uniform").pvalue > 1e-3


def test_ideal_channel_delivers_exactly_in_range_without_delay(tmp_path):
    cfg = static_config(time={"duration_s": 5.0}, medium={"channel": "ideal"}, beacon={"period_s": 0.5})
    run_experiment(cfg, tmp_path)
    pk = load_run(tmp_path).packets
    want = np.array([expected_p(i, j) >= P.p_t for i, j in zip(pk.src, pk.dst)])
    assert want.any() and not want.all()
    np.testing.assert_array_equal(pk.delivered.to_numpy(), want)
    assert (pk[pk.delivered].delay_s == 0).all()
