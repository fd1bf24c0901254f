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


def test_shadowing_decorrelates_with_the_distance_moved_not_with_time(tmp_path):
    sigma, d_corr = 6.0, 2.0
    sh = {"shadowing_sigma_db": sigma, "shadowing_decorrelation_m": d_corr}
    # standing still, a link keeps its one value however long it waits
    still = one_link(tmp_path, sh, duration=20.0, name="still")
    x = still.sinr_db.to_numpy() - SNR_DB
    assert len(x) > 500 and np.ptp(x) < 1e-9 and abs(x[0]) > 0
    # one end flying at 0.5 m/s: successive values are an AR(1) in the distance moved, v dt
    pk = one_link(tmp_path, sh, duration=100.0, name="moving",
                  controller={"behaviour": "tests.unit.engines.des.radio.test_propagation_models:Mover"})
    snr = rx_dbm(pk.distance_m.to_numpy()) - noise_dbm()
    x = pk.sinr_db.to_numpy() - snr
    dd = Mover.V * np.diff(pk.t_tx_s.to_numpy())
    n = len(x)
    assert n > 1500 and abs(x.std() / sigma - 1) < 0.25

    def resid(corr):
        r = np.exp(-dd / corr)
        return (x[1:] - r * x[:-1]) / (sigma * np.sqrt(1 - r * r))

    good = resid(d_corr)
    assert abs(good.mean()) < Z / math.sqrt(n) and abs(good.std() - 1) < 0.06
    assert abs(resid(3 * d_corr).std() - 1) > 0.06  # a wrong decorrelation distance fails
