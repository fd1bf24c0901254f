"""Shadowing, fading and a moving jammer, read back from the SINR each packet was logged with.

On a single noise-limited link the logged SINR is the mean SNR (computed here from the
link budget) plus the link's shadowing in dB, times its fading draw."""

import math

import numpy as np
import pytest

from tests.unit.engines.des.radio.helpers import Z, mw, noise_dbm, packets_of, radio_config, rx_dbm

D = 20.0
SNR_DB = rx_dbm(D) - noise_dbm()


def one_link(tmp_path, sinr, duration=200.0, period=0.05, name="run", **kw):
    cfg = radio_config([[0, 0], [D, 0]], duration_s=duration, beacon={"period_s": period, "timing": "poisson"},
                       sinr={"sensitivity_dbm": -200.0, **sinr}, **kw)
    pk = packets_of(cfg, tmp_path, name)
    return pk[pk.cause.isin(["received", "sinr"])].sort_values("t_tx_s")


@pytest.mark.slow
def test_shadowing_is_log_normal_symmetric_and_correlated_in_time(tmp_path):
    tau, sigma = 0.5, 6.0
    pk = one_link(tmp_path, {"shadowing_sigma_db": sigma, "shadowing_correlation_s": tau,
                             "shadowing_decorrelation_m": None})
    x = pk.sinr_db.to_numpy() - SNR_DB
    t = pk.t_tx_s.to_numpy()
    n = len(x)
    assert n > 5000
    assert abs(x.mean()) < Z * sigma / math.sqrt(n / 20)  # correlated samples: fewer independent ones
    assert abs(x.std() / sigma - 1) < 0.1
    # successive uses of the link (either direction: one value per link) are an AR(1) in time
    dt = np.diff(t)
    pred = np.exp(-dt / tau) * x[:-1]
    resid = (x[1:] - pred) / (sigma * np.sqrt(1 - np.exp(-2 * dt / tau)))
    assert abs(resid.mean()) < Z / math.sqrt(n) and abs(resid.std() - 1) < 0.05
    # a shadowing with the wrong correlation time fails the same check
    wrong = (x[1:] - np.exp(-dt / (3 * tau)) * x[:-1]) / (sigma * np.sqrt(1 - np.exp(-2 * dt / (3 * tau))))
    assert abs(wrong.std() - 1) > 0.05


@pytest.mark.slow
def test_nakagami_fading_has_unit_mean_and_variance_one_over_m(tmp_path):
    m = 2.0
    pk = one_link(tmp_path, {"fading": "nakagami", "nakagami_m": m}, duration=100.0)
    g = 10 ** ((pk.sinr_db.to_numpy() - SNR_DB) / 10)
    n = len(g)
    assert n > 3000
    assert abs(g.mean() - 1) < Z * math.sqrt(1 / m / n)
    assert abs(g.var() - 1 / m) < 0.1
    assert abs(g.var() - 1.0) > 0.3  # not Rayleigh (m = 1)


def test_a_moving_jammer_is_where_its_waypoints_put_it(tmp_path):
    # jammer flies from (-100, 30) to (100, 30) at 10 m/s and back (loop); the link's SINR at each
    # packet is the one of the jammer's position at the packet's start
    jam = {"waypoints_m": [[-100, 30], [100, 30]], "speed_mps": 10.0, "loop": True, "power_dbm": 0.0}
    pk = one_link(tmp_path, {}, duration=60.0, period=0.1, jammers=[jam])
    t = pk.t_tx_s.to_numpy()
    s = np.mod(10.0 * t, 400.0)
    jx = np.where(s <= 200, -100 + s, 300 - s)
    rx = np.where(pk.dst.to_numpy() == 0, 0.0, D)
    d_j = np.hypot(rx - jx, 30.0)
    expect = 10 * np.log10(mw(rx_dbm(D)) / (mw(noise_dbm()) + mw(rx_dbm(d_j))))
    assert len(pk) > 500
    assert np.allclose(pk.sinr_db.to_numpy(), expect, atol=1e-6)


class Mover:
    """Agent 1 flies +y at V m/s, whatever it hears; the others stand still."""

    V = 0.5

    def __init__(self, params, config):
        self.h = params.h_s

    def step(self, views):
        from cosim.models.step import Step

        ids = np.arange(views.m) if views.agent is None else np.asarray(views.agent)
        s = np.where((ids == 1)[:, None], [0.0, self.V * self.h], [0.0, 0.0])
        return Step(computed=s, taken=s, isolated=np.zeros(views.m, bool), f=np.zeros((3, views.m)))


def test_a_static_link_keeps_its_shadowing_however_long_it_waits(tmp_path):
    sh = {"shadowing_sigma_db": 6.0, "shadowing_decorrelation_m": 2.0}
    still = one_link(tmp_path, sh, duration=20.0, name="still")
    x = still.sinr_db.to_numpy() - SNR_DB
    assert len(x) > 500 and np.ptp(x) < 1e-9 and abs(x[0]) > 0


def shadowing_of(pk):
    """Each logged packet's shadowing (dB): its SINR less the mean SNR of its distance (the runs
    below are noise-limited: their agents' beacons almost never overlap)."""
    return pk.sinr_db.to_numpy() - (rx_dbm(pk.distance_m.to_numpy()) - noise_dbm())


@pytest.mark.slow
def test_shadowing_decorrelates_with_the_distance_moved(tmp_path):
    # agent 1 flies +y at 0.5 m/s from the centre of a ring of 16 static agents (30 m); each of
    # its 16 links is sampled once per metre it moved: successive samples correlate
    # exp(-1 / d_corr), 0.61, averaged over the links (their far ends are 12 m apart: independent)
    sigma, d_corr, duration = 6.0, 2.0, 200.0
    ring_ = np.stack([30 * np.cos(np.arange(16) * np.pi / 8), 30 * np.sin(np.arange(16) * np.pi / 8)], 1)
    positions = [[0.0, 0.0], [0.0, 0.0], *ring_.tolist()]  # agent 0 stands still beside the mover
    cfg = radio_config(positions[1:2] + positions[2:], duration_s=duration,
                       beacon={"period_s": 0.5, "timing": "poisson"},
                       sinr={"sensitivity_dbm": -200.0, "shadowing_sigma_db": sigma,
                             "shadowing_decorrelation_m": d_corr},
                       controller={"behaviour": "tests.unit.engines.des.radio.test_propagation_models:Mover0"})
    pk = packets_of(cfg, tmp_path)
    pk = pk[pk.cause.isin(["received", "sinr"]) & ((pk.src == 0) | (pk.dst == 0))]
    grid = np.arange(1.0, duration - 1.0, 1.0 / Mover0.V)  # a sample per metre moved
    r, n = [], len(grid)
    for j in range(1, 17):
        link = pk[(pk.src == j) | (pk.dst == j)].sort_values("t_tx_s")
        t = link.t_tx_s.to_numpy()
        k = np.clip(np.searchsorted(t, grid), 1, len(t) - 1)
        k = np.where(np.abs(t[k - 1] - grid) < np.abs(t[k] - grid), k - 1, k)  # the nearest packet
        x = shadowing_of(link)[k]
        assert abs(x.std() / sigma - 1) < 0.5
        r.append(np.corrcoef(x[:-1], x[1:])[0, 1])
    rho, r1 = math.exp(-1 / d_corr), math.exp(-1 / d_corr)
    # Bartlett's variance of an AR(1)'s lag-1 autocorrelation, over 16 links; plus the field's own
    # error within one realisation (cosim.models.shadowing: an average over 2M sinusoids)
    from cosim.models.shadowing import SHADOWING_TERMS
    var = (1 - r1**2) / n / 16 + (1 - rho**2) / 2 / (2 * SHADOWING_TERMS)
    assert abs(np.mean(r) - rho) < Z * math.sqrt(var)
    assert abs(np.mean(r) - math.exp(-1 / (3 * d_corr))) > Z * math.sqrt(var)  # a wrong d_corr fails
    assert abs(np.mean(r)) > Z * math.sqrt(var)  # the values move with the agent, not with time alone


class Mover0(Mover):
    """Agent 0 flies +y at V m/s; the others stand still."""

    def step(self, views):
        from cosim.models.step import Step

        ids = np.arange(views.m) if views.agent is None else np.asarray(views.agent)
        s = np.where((ids == 0)[:, None], [0.0, self.V * self.h], [0.0, 0.0])
        return Step(computed=s, taken=s, isolated=np.zeros(views.m, bool), f=np.zeros((3, views.m)))


@pytest.mark.slow
def test_receivers_a_metre_apart_hear_one_sender_through_nearly_the_same_shadowing(tmp_path):
    # 80 triples 1 km apart (beyond each other's reach): a sender and two receivers 40 m from it,
    # 1 m apart. The two links' shadowing correlates as exp(-1 / d_corr) (0.951 at 20 m); an
    # independent value per link (the model before) gave 0
    sigma, d_corr, k = 6.0, 20.0, 80
    pos = []
    for i in range(k):
        x0 = 1000.0 * i
        pos += [[x0, 0.0], [x0 + 40.0, 0.0], [x0 + 40.0, 1.0]]
    # a sensitivity that keeps the triples out of each other's reach (the interference reach
    # follows it), low enough for a 40 m link 3 sigma into its shadowing
    cfg = radio_config(pos, duration_s=5.0, beacon={"period_s": 0.5, "timing": "poisson"},
                       sinr={"sensitivity_dbm": -115.0, "shadowing_sigma_db": sigma,
                             "shadowing_decorrelation_m": d_corr})
    pk = packets_of(cfg, tmp_path)
    pk = pk[pk.cause.isin(["received", "sinr"]) & (pk.src % 3 == 0) & (pk.dst == pk.src + 1)
            | pk.cause.isin(["received", "sinr"]) & (pk.src % 3 == 0) & (pk.dst == pk.src + 2)]
    pk = pk.assign(x=shadowing_of(pk))
    med = pk.groupby(["src", "dst"]).x.max().unstack()  # a static link's value (interference only lowers it)
    a = np.array([med.loc[s, s + 1] for s in med.index])
    b = np.array([med.loc[s, s + 2] for s in med.index])
    assert len(a) == k and abs(np.concatenate([a, b]).std() / sigma - 1) < 0.3
    rr = np.corrcoef(a, b)[0, 1]
    h = Z / math.sqrt(k - 3)
    lo, hi = math.tanh(math.atanh(rr) - h), math.tanh(math.atanh(rr) + h)
    k1, k40 = math.exp(-1 / d_corr), math.exp(-40 / d_corr)
    expect = (k1 + k40 * math.exp(-math.hypot(40, 1) / d_corr)) / math.sqrt(
        (1 + k40**2) * (1 + math.exp(-2 * math.hypot(40, 1) / d_corr)))
    assert lo < expect < hi and not lo < 0.0 < hi
