"""Message-loss statistics of the medium against the model, with the power to catch a wrong p.

Static agents on a line (no controller motion), so every directed pair has a
fixed distance and a fixed reception probability; >= 20,000 seeded
transmissions per pair. A pair's delivered count must lie within 4.5 sigma
of n p (p = a(r), or a(r) x 0.5 for a link crossing the jamming strip); the
same test with p x 0.98 must fail for every pair where that is detectable.
"""

import numpy as np
import pytest
from scipy import stats

from analysis.load import load_run
from cosim.config import parse_config
from cosim.runner import run_experiment
from models.channel import ChannelParams, reception_probability

P = ChannelParams()
XS = [0.0, 10.0, 30.0, 60.0, 100.0, 150.0, 42.5]  # the last agent sits inside the strip
STRIP = {"kind": "rect", "min_m": [40.0, -1.0], "max_m": [45.0, 1.0]}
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
        "output": {"sample_every_steps": 50},
    }
    for k, v in extra.items():
        cfg[k] = {**cfg.get(k, {}), **v}
    return parse_config(cfg)


@pytest.fixture(scope="module")
def packets(tmp_path_factory):
    out = tmp_path_factory.mktemp("stats")
    run_experiment(static_config(), out)
    return load_run(out).packets


def z_scores(df, p_model):
    g = df.groupby(["src", "dst"]).agg(n=("delivered", "size"), k=("delivered", "sum"), r=("distance_m", "first"),
                                        jammed=("jammed", "first"))
    p = p_model(g)
    sd = np.sqrt(g.n * p * (1 - p))
    return g, p, (g.k - g.n * p) / np.where(sd > 0, sd, 1.0)


def model_p(g):
    return reception_probability(g.r.to_numpy(), P) * np.where(g.jammed, 0.5, 1.0)


@pytest.mark.slow
def test_delivered_fraction_matches_model_per_pair(packets):
    live = packets[(packets.src != 6) & (packets.dst != 6)]
    g, p, z = z_scores(live, model_p)
    assert (g.n >= 20_000).all(), g.n.min()
    assert g.jammed.any() and (~g.jammed).any()
    assert (np.abs(z) < Z).all(), g.assign(p=p, z=z)[np.abs(z) >= Z]
    # and the recorded p_receive is the model's
    np.testing.assert_allclose(live.groupby(["src", "dst"]).p_receive.first().to_numpy(), p, rtol=1e-12)
    # exact binomial test too
    pv = [stats.binomtest(int(k), int(n), float(pp)).pvalue for k, n, pp in zip(g.k, g.n, p) if 0 < pp < 1]
    assert min(pv) > 1e-3


@pytest.mark.slow
def test_the_same_test_catches_a_two_percent_error(packets):
    live = packets[(packets.src != 6) & (packets.dst != 6)]
    g, p, z = z_scores(live, lambda g: 0.98 * model_p(g))
    # the test as a whole rejects the wrong model...
    assert (np.abs(z) >= Z).any()
    # ...and so does every pair where the 2% error shifts the count by 9 sigma or more
    # (4.5 sigma beyond the band: missing it would take a 4.5-sigma fluctuation)
    true_p = model_p(g)
    shift = 0.02 * true_p * g.n / np.sqrt(g.n * p * (1 - p))
    strong = shift >= 2 * Z
    assert strong.sum() >= 5
    assert (np.abs(z[strong]) >= Z).all(), g.assign(z=z, shift=shift)[strong & (np.abs(z) < Z)]


@pytest.mark.slow
def test_agent_inside_an_area_neither_sends_nor_receives(packets):
    inside = packets[(packets.src == 6) | (packets.dst == 6)]
    assert len(inside) >= 20_000
    assert (inside.p_receive == 0).all() and not inside.delivered.any() and inside.jammed.all()


@pytest.mark.slow
def test_far_links_are_candidates_but_not_admitted(packets):
    far = packets[(packets.distance_m > 63.646) & ~packets.jammed]
    assert far.delivered.any()  # the paper channel delivers beyond the range sometimes...
    assert not far.admitted.any()  # ...but the receiver discards them (a < P_T)
    near = packets[(packets.distance_m < 63.0) & ~packets.jammed]
    assert (near.admitted == near.delivered).all()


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
    a = reception_probability(pk.distance_m.to_numpy(), P) * np.where(pk.jammed, 0.5, 1.0)
    a[(pk.src == 6) | (pk.dst == 6)] = 0.0
    np.testing.assert_array_equal(pk.delivered.to_numpy(), a >= P.p_t)
    assert (pk[pk.delivered].delay_s == 0).all()
