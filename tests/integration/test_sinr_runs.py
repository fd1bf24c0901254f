"""The sinr channel on the paper's configs, its counters against its log, and reproducibility."""

import json

import pandas as pd
import pytest

from cosim.analysis.load import load_run
from cosim.config import load_config
from cosim.runs.runner import run_experiment
from tests.conftest import PAPER, ROOT

ROOT_RADIO = ROOT / "experiments" / "radio"


def run(tmp_path, name, *sets):
    cfg = load_config(PAPER / f"{name}.toml", list(sets))
    out = tmp_path / "_".join([name, *sets]).replace(".", "_").replace('"', "").replace("=", "-")
    run_experiment(cfg, out)
    return load_run(out)


@pytest.mark.parametrize("name", sorted(p.stem for p in PAPER.glob("*.toml")))
def test_every_paper_config_takes_the_sinr_channel(name):
    cfg = load_config(PAPER / f"{name}.toml", ['medium.channel="sinr"'])
    assert cfg.medium.channel == "sinr"


@pytest.mark.slow
def test_fig6_cosim_on_the_sinr_channel_detects_the_area_and_counts_add_up(tmp_path):
    r = run(tmp_path, "fig6_cosim", 'medium.channel="sinr"', "time.duration_s=120.0")
    info = r.info
    assert info["status"] == "complete"
    pc = info["packet_counts"]
    pk = r.packets
    assert pc["candidates"] == len(pk)
    causes = pk.cause.value_counts()
    for c in ("below_sensitivity", "sinr", "half_duplex"):
        assert pc["rx_" + c] == causes.get(c, 0)
    assert pc["delivered"] == causes.get("received", 0) == int(pk.delivered.sum())
    assert pc["admitted"] == int(pk.admitted.sum())
    sent = pk.drop_duplicates(["src", "seq"])
    assert pc["dropped_busy"] + pc["dropped_queue"] == int(sent.cause.isin(["dropped_busy", "dropped_queue"]).sum())
    assert pc["generated"] >= pc["transmissions"] + pc["dropped_busy"] + pc["dropped_queue"]
    assert (pk.t_tx_s >= pk.t_gen_s).all()
    assert info["event_counts"].get("jam_detected", 0) > 0  # the paper's area cuts links under sinr too
    assert pk[pk.inside].cause.isin(["below_sensitivity", "half_duplex"]).all()


def test_paper_channel_fills_the_radio_columns_from_its_draw(tmp_path):
    pk = run(tmp_path, "fig6_cosim", "time.duration_s=30.0").packets
    assert set(pk.cause) == {"received", "lost"}
    assert ((pk.cause == "received") == pk.delivered).all()
    assert (pk.t_gen_s == pk.t_tx_s).all()
    assert pk.sinr_db.isna().all() and pk.interferer_agent.isna().all() and pk.interferer_jammer.isna().all()


@pytest.mark.slow
def test_sinr_runs_are_reproducible_from_their_seed(tmp_path):
    sets = ['medium.channel="sinr"', "time.duration_s=40.0", 'medium.sinr.fading="rayleigh"',
            "medium.sinr.shadowing_sigma_db=4.0", 'beacon.timing="poisson"']
    a = run(tmp_path / "a", "fig6_cosim", *sets)
    b = run(tmp_path / "b", "fig6_cosim", *sets)
    c = run(tmp_path / "c", "fig6_cosim", *sets, "seed=9")
    for t in ("packets", "agents", "events"):
        pd.testing.assert_frame_equal(getattr(a, t), getattr(b, t))
    assert not a.packets.equals(c.packets)
    assert json.dumps(a.info["packet_counts"]) == json.dumps(b.info["packet_counts"])


def test_memory_estimate_counts_the_shared_channel():
    from cosim.runs.bench import workload_config
    from cosim.runs.capacity import (
        BASE_BYTES,
        SINR_BYTES_PER_LINK,
        SINR_HELD_TRANSMISSIONS,
        _sinr_bytes,
        memory_estimate,
    )

    cfg = workload_config("comm-sinr", 200, 10.0)
    sinr = memory_estimate(cfg)[0]
    # every other agent of the 300 m arena is within the 232 m reach for most agents: about 190 links
    held = _sinr_bytes(cfg)
    assert (
        150 * SINR_HELD_TRANSMISSIONS * SINR_BYTES_PER_LINK < held < 200 * SINR_HELD_TRANSMISSIONS * SINR_BYTES_PER_LINK
    )
    in_space = memory_estimate(cfg.with_values({"medium.sinr.shadowing_sigma_db": 4.0}))[0]
    assert in_space == sinr  # the field of the ends' positions: a few kB, not per link
    shadowed = memory_estimate(cfg.with_values({"medium.sinr.shadowing_sigma_db": 4.0,
                                                "medium.sinr.shadowing_decorrelation_m": None}))[0]
    from cosim.models.radio import params_from_config, reach_m
    from cosim.runs.capacity import DES_LINK_SLACK, _start_links

    links = _start_links(cfg, reach_m(params_from_config(cfg.medium.sinr)))
    assert 150 * 200 < links < 200 * 200
    assert abs((shadowed - sinr) - 100 * DES_LINK_SLACK * links) <= 1  # per link drawn, not per pair
    assert sinr > BASE_BYTES


@pytest.mark.slow
def test_flooded_reports_travel_as_packets_on_the_shared_channel(tmp_path):
    cfg = load_config(ROOT_RADIO / "fig6_sinr.toml", ['sharing.mode="flood"', "time.duration_s=150.0"])
    run_experiment(cfg, tmp_path / "run")
    r = load_run(tmp_path / "run")
    learned = r.events[r.events.kind == "jam_learned"]
    jam = r.packets[(r.packets.kind == "jam") & r.packets.admitted]
    assert len(learned) > 0 and len(jam) >= len(learned)
    for _, e in learned.iterrows():  # each learning is an admitted report that arrived then
        hit = jam[(jam.src == e.peer) & (jam.dst == e.agent) & ((jam.t_rx_s - e.t_s).abs() < 1e-9)]
        assert len(hit) == 1, e
        assert hit.t_rx_s.iloc[0] >= hit.t_tx_s.iloc[0] + 40 * 8 / 250e3  # after the report's airtime


def test_radio_energy_is_the_bits_each_agent_put_on_air(tmp_path):
    # energy per bit on the shared channel counts every frame's bytes on air (its phy header and the
    # jam points it carried included): the difference from the same run without it is j x 8 x bytes
    j = 1e-6
    sets = ['medium.channel="sinr"', "time.duration_s=20.0", 'vehicle.model="multirotor"',
            'energy.model="rotary_wing"', 'logging.packets="all"']
    with_bits = run(tmp_path, "fig6_cosim", *sets, f"energy.j_per_bit={j}")
    without = run(tmp_path, "fig6_cosim", *sets, "energy.j_per_bit=0.0")
    a, b = with_bits.agents, without.agents
    t_last = float(a.t_s.max())
    got = (a[a.t_s == t_last].set_index("agent").energy_j - b[b.t_s == t_last].set_index("agent").energy_j)
    frames = with_bits.packets.drop_duplicates(["src", "seq"])
    sent = frames[frames.t_tx_s <= t_last].groupby("src").bytes_on_air.sum().reindex(got.index, fill_value=0)
    assert sent.min() > 0
    assert (got - j * 8 * sent).abs().max() < 1e-9 * got.abs().max(), (got - j * 8 * sent).abs().max()
