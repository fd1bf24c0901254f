"""Jam points travel hop by hop in real packets: a chain, a jammer at one end, a far group."""

import numpy as np
import pytest

from cosim.analysis.load import load_run
from cosim.config import parse_config
from cosim.runs.runner import run_experiment

CHAIN = [[40.0 * k, 0.0] for k in range(6)]  # neighbours only of the next one (80 m: a < P_T)
FAR = [[450.0, 0.0], [490.0, 0.0]]  # another component: 250 m on, delivered sometimes, never admitted


def chain_run(tmp_path, mode):
    cfg = parse_config({
        "name": "chain",
        "engine": "des",
        "seed": 7,
        "time": {"duration_s": 30.0, "control_period_s": 1.0},
        "swarm": {"positions_m": CHAIN + FAR},
        "destination": {"position_m": [0.0, 0.0]},
        "controller": {"gradient": {"gain": 0.0}, "movement": {"destination_speed_mps": 0.0}},
        # a jammer over agent 0 switched on from t = 2 s to t = 6 s
        "jamming": {"areas": [{"kind": "disc", "center_m": [0.0, 0.0], "radius_m": 5.0, "active_s": [2.0, 6.0]}]},
        "detection": {"isolation_test": "a"},
        "medium": {"latency_s": 0.002, "bit_rate_bps": 250000.0, "jitter": "uniform", "jitter_max_s": 0.005},
        "beacon": {"period_s": 0.2},
        "receiver": {"entry_timeout_s": 1.0},
        "sharing": {"mode": mode},
    })
    run_experiment(cfg, tmp_path)
    return load_run(tmp_path)


@pytest.mark.parametrize("mode", ["piggyback", "flood"])
def test_chain_hop_by_hop(tmp_path, mode):
    run = chain_run(tmp_path, mode)
    ev, pk = run.events, run.packets
    det = ev[ev.kind == "jam_detected"]
    assert det.agent.tolist() == [0]
    t_det = det.t_s.iloc[0]
    assert 2.0 <= t_det <= 4.0  # the table empties within the 1 s timeout after the jammer starts
    learned = ev[ev.kind == "jam_learned"].set_index("agent")
    assert sorted(learned.index) == [1, 2, 3, 4, 5]  # every chain agent, no far one
    t_prev = t_det
    for k in range(1, 6):
        row = learned.loc[k]
        assert row.hops == k and row.peer == k - 1
        assert row.latency_s == pytest.approx(row.t_s - t_det)
        assert row.t_s > t_prev
        # it came in a real packet from k-1, admitted at exactly that time, sent after k-1 knew
        kind = "beacon" if mode == "piggyback" else "jam"
        carrier = pk[(pk.src == k - 1) & (pk.dst == k) & pk.admitted & (pk.kind == kind)
                     & np.isclose(pk.t_rx_s, row.t_s, rtol=0, atol=1e-12)]
        assert len(carrier) == 1
        assert carrier.t_tx_s.iloc[0] >= t_prev
        assert carrier.delay_s.iloc[0] >= 0.002
        t_prev = row.t_s
    assert learned.loc[1].t_s >= 6.0  # not before the jammer let agent 0 speak again
    # the far group heard the chain now and then, but never admitted a packet from it
    cross = pk[(pk.src < 6) & (pk.dst >= 6)]
    assert cross.delivered.any() and not cross.admitted.any()
    assert not (ev[ev.kind == "jam_learned"].agent >= 6).any()
    # isolation and reconnection of agent 0 are logged
    assert (ev[ev.kind == "isolated"].agent == 0).all()
    rec = ev[ev.kind == "reconnected"]
    assert rec.agent.tolist() == [0] and rec.t_s.iloc[0] >= 6.0
    assert (ev[ev.kind == "jam_sent"].agent == 0).any()


def test_chain_oracle_knows_at_once(tmp_path):
    run = chain_run(tmp_path, "oracle")
    ev = run.events
    t_det = ev[ev.kind == "jam_detected"].t_s.iloc[0]
    learned = ev[ev.kind == "jam_learned"]
    assert sorted(learned.agent) == [1, 2, 3, 4, 5, 6, 7]  # the global list reaches every agent
    assert (learned.t_s == t_det).all() and (learned.latency_s == 0).all()
