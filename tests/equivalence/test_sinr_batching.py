"""The shared channel resolves transmissions in batches; the result is that of resolving each on
its own (reference_sinr.py, the per-transmission code), and does not depend on how the engine
groups them (resolving at every transmission's start instead of at reads)."""

import numpy as np
import pandas as pd
import pytest

from cosim.analysis.load import load_run
from cosim.runs.runner import run_experiment
from tests.equivalence.one_at_a_time_sinr import OneAtATimeEngine
from tests.unit.engines.des.radio.helpers import radio_config

JAMMERS = [{"position_m": [5, 5], "power_dbm": -10.0, "behaviour": "random", "mean_on_s": 0.05, "mean_off_s": 0.2},
           {"position_m": [-20, 0], "power_dbm": 0.0, "behaviour": "reactive", "sense_threshold_dbm": -75.0,
            "burst_s": 1e-3}]


def busy_config(mac, reception, packets="all"):
    pos = np.random.default_rng(5).uniform(-30, 30, (30, 2))
    return radio_config(pos, seed=3, duration_s=1.0, beacon={"timing": "poisson", "period_s": 0.02, "size_bytes": 60},
                        medium={"mac": mac, "bit_rate_bps": 250e3},
                        sinr={"reception": reception, "fading": "rayleigh", "shadowing_sigma_db": 4.0},
                        jammers=JAMMERS, receiver={"quality": "rssi", "admission": "threshold"},
                        sharing={"mode": "piggyback"},
                        logging={"packets": packets, "packet_sample_fraction": 0.5})


def run(cfg, out, engine=None):
    run_experiment(cfg, out, engine=engine)
    return load_run(out)


@pytest.mark.slow
@pytest.mark.parametrize("mac,reception,packets", [("csma", "per", "all"), ("aloha", "threshold", "all"),
                                                   ("none", "per", "sampled")])
def test_batched_resolution_equals_one_at_a_time(tmp_path, monkeypatch, mac, reception, packets):
    """A batch is counted and logged at once, the reference one transmission at a time; with a
    sampled log both keep the same links."""
    cfg = busy_config(mac, reception, packets)
    batched = run(cfg, tmp_path / "batched")
    single = run(cfg, tmp_path / "single", OneAtATimeEngine)
    a, b = batched.packets, single.packets
    assert len(a) > 10000 and set(a.cause) >= {"received", "sinr", "half_duplex"}
    assert (a.cause == "sinr").sum() > 500 and a.interferer_jammer.notna().sum() > 50
    for col in ("t_tx_s", "src", "dst", "seq", "cause", "delivered", "admitted", "interferer_agent",
                "interferer_jammer"):
        pd.testing.assert_series_equal(a[col], b[col])
    np.testing.assert_allclose(a.sinr_db, b.sinr_db, rtol=1e-9, atol=1e-9)
    pd.testing.assert_frame_equal(batched.agents, single.agents)


@pytest.mark.slow
def test_resolution_does_not_depend_on_when_the_engine_resolves(tmp_path, monkeypatch):
    import cosim.engines.des.radio.mac as mac

    cfg = busy_config("csma", "per")
    a = run(cfg, tmp_path / "at_reads")
    monkeypatch.setattr(mac, "MAX_WAITING", 0)  # resolve at every transmission's start
    b = run(cfg, tmp_path / "at_starts")
    # the log is written as packets are resolved (dropped ones at once): the same rows, in an order
    # that follows the resolutions
    key = ["src", "seq", "dst"]
    pa_, pb_ = (x.packets.sort_values(key, kind="stable").reset_index(drop=True) for x in (a, b))
    assert len(pa_) > 10000
    pd.testing.assert_frame_equal(pa_, pb_, check_categorical=False)
    pd.testing.assert_frame_equal(a.agents, b.agents)
    pd.testing.assert_frame_equal(a.events, b.events)
