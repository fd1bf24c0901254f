"""Medium access on the shared channel: CSMA/CA with and without hidden terminals, jammers and
carrier sense, the transmit queue, and a reactive jammer that hits only what it could sense."""


import numpy as np
import pytest

from tests.unit.engines.des.radio.helpers import packets_of, radio_config

POISSON = {"timing": "poisson", "size_bytes": 100}  # 100 bytes at 250 kbit/s: 3.2 ms on air


def collisions(pk, dst=None):
    """Fraction of packets on air that a receiver lost to another frame: to the SINR, or because it
    was locked onto another (half duplex left out)."""
    on_air = pk[pk.cause.isin(["received", "sinr", "receiver_busy"])]
    if dst is not None:
        on_air = on_air[on_air.dst == dst]
    return float((on_air.cause != "received").mean()), len(on_air)


def cluster(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-8, 8, (n, 2)).tolist()  # everyone within 23 m: -81 dBm or more, far above CCA


def load_config_for(mac, positions, period, duration, **kw):
    return radio_config(positions, duration_s=duration, beacon={**POISSON, "period_s": period},
                        medium={"mac": mac, "bit_rate_bps": 250e3, **kw.pop("medium", {})},
                        sinr={"sinr_threshold_db": 3.0}, **kw)


@pytest.mark.slow
def test_csma_with_everyone_in_range_has_almost_no_collisions_aloha_has_many(tmp_path):
    # 20 agents, G = 20 x 3.2 ms / 0.128 s = 0.5
    pos = cluster(20)
    csma = packets_of(load_config_for("csma", pos, 0.128, 30.0), tmp_path, "csma")
    aloha = packets_of(load_config_for("aloha", pos, 0.128, 30.0), tmp_path, "aloha")
    c, n = collisions(csma)
    a, m = collisions(aloha)
    assert n > 50000 and m > 50000
    # pure ALOHA at G = 0.5: 1 - e^{-1} = 63% of packets overlap another (fewer are lost: the
    # nearer sender of two captures a receiver 3 dB closer to it); CSMA only when two channel
    # assessments end within a CCA + turnaround (320 us) of each other (and a receiver locked onto
    # a weaker frame loses the stronger one that follows: 8.2% measured)
    assert a > 0.3, a
    assert c < 0.1 and c < a / 5, (c, a)
    assert not (csma.cause == "dropped_busy").all()


@pytest.mark.slow
@pytest.mark.parametrize("reception", ["threshold", "per"])
def test_csma_hidden_terminals_collide(tmp_path, reception):
    # A and C both reach B (25 m, -82 dBm) but sense each other at -91 dBm, below the -85 dBm
    # CCA threshold: they cannot defer to each other and collide at B; packed closer (10 m
    # apart) they sense each other and do not. Under the packet error curve (per) too: B locks
    # onto the first frame, and the other, starting while B is locked, is lost to it
    duration = 40.0 if reception == "threshold" else 25.0  # (per: the same effect, fewer packets needed)

    def run(d, name):
        cfg = load_config_for("csma", [[-d, 0], [0, 0], [d, 0]], 0.02, duration,
                              medium={"csma": {"cca_threshold_dbm": -85.0, "cca_mode": "energy"}})
        cfg = cfg.with_values({"medium.sinr.reception": reception})
        pk = packets_of(cfg, tmp_path, name)
        return pk[(pk.dst == 1) & (pk.src != 1)]

    hidden = run(25.0, "hidden")
    near = run(5.0, "near")
    h, n = collisions(hidden)
    c, m = collisions(near)
    assert n > 75 * duration and m > 75 * duration
    assert h > 0.15, h  # about 1 - e^{-2 x 0.16}: the other's load over twice the airtime
    assert c < 0.08 and c < h / 4, (c, h)
    assert (hidden[hidden.cause == "sinr"].interferer_agent.isin([0, 2])).all()
    if reception == "per":  # the lock, not the SINR, loses most of them
        assert (hidden.cause == "receiver_busy").sum() > (hidden.cause == "sinr").sum()


def test_constant_jammer_silences_carrier_sensing_senders(tmp_path):
    # a jammer whose power at every agent is above the CCA threshold: every channel assessment
    # finds the channel busy, and each packet is dropped after macMaxCSMABackoffs + 1 of them
    cfg = load_config_for("csma", [[0, 0], [10, 0], [0, 10]], 0.1, 10.0,
                          jammers=[{"position_m": [5, 5], "power_dbm": 10.0}])
    pk = packets_of(cfg, tmp_path)
    sent = pk.drop_duplicates(["src", "seq"])
    assert len(sent) > 200 and (sent.cause == "dropped_busy").all()
    # the same jammer with no medium access control: everything goes on air and is jammed
    cfg = load_config_for("none", [[0, 0], [10, 0], [0, 10]], 0.1, 10.0,
                          jammers=[{"position_m": [5, 5], "power_dbm": 10.0}])
    pk = packets_of(cfg, tmp_path, "none")
    on_air = pk[pk.cause.isin(["received", "sinr"])]
    assert len(on_air) > 400 and (on_air.cause == "sinr").all() and (on_air.interferer_jammer == 0).all()


def test_pulse_jammer_hits_only_while_on(tmp_path):
    cfg = load_config_for("none", [[0, 0], [10, 0]], 0.02, 20.0,
                          jammers=[{"position_m": [5, 5], "power_dbm": 10.0, "behaviour": "pulse",
                                    "on_s": 0.5, "off_s": 1.5}])
    pk = packets_of(cfg, tmp_path)
    on_air = pk[pk.cause.isin(["received", "sinr"])]
    phase = np.mod(on_air.t_tx_s.to_numpy(), 2.0)
    end = phase + 100 * 8 / 250e3
    during = (phase < 0.5) | (end > 2.0)  # overlaps an on period (0-0.5 s of every 2 s)
    assert ((on_air.cause == "sinr") == during).all()
    assert 0.2 < during.mean() < 0.3
    import json

    jam_info = json.loads((tmp_path / "run" / "run.json").read_text())["jammers"][0]
    assert jam_info["emitting_s"] == pytest.approx(10 * 0.5) and jam_info["emitting_fraction"] == pytest.approx(0.25)


@pytest.mark.slow
def test_random_jammer_duty_cycle(tmp_path):
    # exponential on 0.2 s / off 0.6 s: a packet overlaps an emission with probability
    # (on + T) / (on + off) x ... here measured as the fraction of jammed packets, near 0.25
    cfg = load_config_for("none", [[0, 0], [10, 0]], 0.01, 60.0,
                          jammers=[{"position_m": [5, 5], "power_dbm": 10.0, "behaviour": "random",
                                    "mean_on_s": 0.2, "mean_off_s": 0.6}])
    pk = packets_of(cfg, tmp_path)
    on_air = pk[pk.cause.isin(["received", "sinr"])]
    jammed = float((on_air.cause == "sinr").mean())
    T = 100 * 8 / 250e3
    expect = (0.2 + T) / 0.8  # on periods, widened by a packet's airtime at their start
    n = len(on_air)
    # on/off periods are few (75), so the spread is that of the jammer's schedule, not of the packets
    # (about 2% of the 6000 land in a receiver's turnaround after its own frame: half duplex)
    assert n > 4500 and abs(jammed - expect) < 0.1, (jammed, expect)


@pytest.mark.slow
def test_transmit_queue_overflows_when_the_channel_cannot_carry_the_load(tmp_path):
    # one sender generating 4x what the channel carries: the queue fills, and overflow is counted
    cfg = load_config_for("aloha", [[0, 0], [10, 0]], 0.0008, 2.0, medium={"queue_packets": 4})
    pk = packets_of(cfg, tmp_path)
    sent = pk[pk.src == 0].drop_duplicates(["seq"])
    frac = float((sent.cause == "dropped_queue").mean())
    assert 0.6 < frac < 0.85, frac  # about 1 - 0.8 / 3.2 of the packets find the queue full
    waited = sent[sent.cause != "dropped_queue"]
    assert (waited.t_tx_s - waited.t_gen_s).max() > 3 * 100 * 8 / 250e3  # queueing delay


@pytest.mark.slow
def test_reactive_jammer_hits_only_packets_it_could_sense(tmp_path):
    # jammer at the origin, 30 dBm, senses >= -80 dBm. N (20 m: -79 dBm at the jammer) triggers
    # it; F (60 m: -93 dBm) does not. Both their receivers are within the jammer's reach.
    pos = [[20, 0], [25, 0], [0, 60], [0, 55]]  # N, its receiver, F, its receiver
    jam = {"position_m": [0, 0], "power_dbm": 30.0, "behaviour": "reactive", "sense_threshold_dbm": -80.0,
           "sense_time_s": 160e-6, "reaction_delay_s": 50e-6, "burst_s": 4e-3}
    cfg = load_config_for("none", pos, 0.05, 40.0, jammers=[jam])
    pk = packets_of(cfg, tmp_path)
    airtime = 100 * 8 / 250e3
    n_tx = np.sort(pk[pk.src == 0].drop_duplicates("seq").query("cause != 'dropped_busy'").t_tx_s.to_numpy())
    # the bursts the jammer must emit: from each sensed start, unless it is still emitting
    bursts, busy_until = [], -1.0
    for t in n_tx:
        if t >= busy_until:  # it hears 160 us of the frame, then reacts in 50 us
            bursts.append(t + 160e-6 + 50e-6)
            busy_until = t + 160e-6 + 50e-6 + 4e-3
    bursts = np.array(bursts)

    def overlaps_burst(t0):
        return np.array([((bursts < t + airtime) & (bursts + 4e-3 > t)).any() for t in t0])

    n_to_m = pk[(pk.src == 0) & (pk.dst == 1) & pk.cause.isin(["received", "sinr"])]
    assert len(n_to_m) > 500 and (n_to_m.cause == "sinr").all()  # every sensed packet is hit
    f_to_r = pk[(pk.src == 2) & (pk.dst == 3) & pk.cause.isin(["received", "sinr"])]
    hit = overlaps_burst(f_to_r.t_tx_s.to_numpy())
    assert len(f_to_r) > 500 and 0 < hit.sum() < 0.2 * len(f_to_r)
    assert ((f_to_r.cause == "sinr") == hit).all()  # F's packets are hit only inside N's bursts
    assert (f_to_r[hit].interferer_jammer == 0).all()
    import json

    jam_info = json.loads((tmp_path / "run" / "run.json").read_text())["jammers"][0]
    assert jam_info["bursts"] == len(bursts) and jam_info["behaviour"] == "reactive"
    assert jam_info["emitting_s"] == pytest.approx(len(bursts) * 4e-3, rel=1e-6, abs=4e-3)


def test_a_reactive_jammer_needs_to_hear_sense_time_of_a_frame(tmp_path):
    # 3.2 ms frames: a jammer that must hear 4 ms of one never bursts; one that needs 1 ms does
    def bursts(sense):
        jam = {"position_m": [0, 0], "power_dbm": 30.0, "behaviour": "reactive", "sense_threshold_dbm": -80.0,
               "sense_time_s": sense, "burst_s": 1e-3}
        cfg = load_config_for("none", [[20, 0], [25, 0]], 0.05, 5.0, jammers=[jam])
        packets_of(cfg, tmp_path, f"s{sense}")
        import json

        return json.loads((tmp_path / f"s{sense}" / "run.json").read_text())["jammers"][0]["bursts"]

    assert bursts(4e-3) == 0
    assert bursts(1e-3) > 50


@pytest.mark.parametrize("mode, hidden", [("energy", True), ("carrier", False), ("energy_or_carrier", False)])
def test_carrier_sense_finds_a_frame_the_energy_threshold_misses(tmp_path, mode, hidden):
    # A and C 50 m apart hear each other at -91 dBm: below the -85 dBm energy threshold, above the
    # -95 dBm sensitivity, so each can decode (lock onto) the other's frame. Energy detection
    # (CCA mode 1) leaves them hidden and they collide at B; carrier sense (modes 2 and 3) defers
    cfg = load_config_for("csma", [[-25, 0], [0, 0], [25, 0]], 0.02, 12.0,
                          medium={"csma": {"cca_threshold_dbm": -85.0, "cca_mode": mode}})
    pk = packets_of(cfg, tmp_path, mode)
    lost, n = collisions(pk[(pk.dst == 1) & (pk.src != 1)])
    assert n > 900
    assert (lost > 0.15) if hidden else (lost < 0.05), (mode, lost)
