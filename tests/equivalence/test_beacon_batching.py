"""Beacons handled a window at a time (Radio.process) give the files one SimPy event per
beacon (tests/equivalence/per_beacon_engine.py) gives, bit for bit.

The cases cover every branch of the window code: piggyback sharing with jam points spreading
(beacons that must go on their own), flood sharing with reports arriving between beacons,
zero phases (simultaneous beacons) without jitter, oracle sharing, the ideal channel (zero
delay), the unit-disk channel with random-waypoint mobility, sampled and full packet logs,
and a jammer that switches off during the run.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from cosim.config import config_to_dict, load_config, parse_config
from cosim.engines.des.engine import DesEngine
from cosim.engines.des.radio.beacons import Radio
from cosim.runs.bench import POINT, workload_config
from cosim.runs.runner import run_experiment
from tests.conftest import PAPER
from tests.equivalence.per_beacon_engine import PerBeaconEngine

IDEAL = ['medium.channel="ideal"', "beacon.period_s=1.0", 'beacon.phase="zero"',
         "receiver.entry_timeout_s=1.0", 'sharing.mode="oracle"', 'receiver.quality="exact"']


def _bench(workload, n, duration_s, *sets):
    return workload_config(workload, n, duration_s, sets=POINT + tuple(sets))


# The fig6 cases end at 120 s, after the jamming area is met and left (about 38-91 s) but before
# the arrival; the first one runs to the stop rule (170 s). The swarm, sent on at 6 m/s (the
# workload's 2 m/s would meet its jamming square 11.4 s in), meets it 4 s in: by 12 s 273 agents
# were isolated and 19,417 points learned, 116 beacons went on their own and 2581 of 4430
# senders read early (at 10 s the news_unseen rule below went unnoticed).
CASES = {
    "fig6_cosim_piggyback": lambda: load_config(PAPER / "fig6_cosim.toml", ["time.duration_s=200.0"]),
    "fig6_cosim_flood": lambda: load_config(PAPER / "fig6_cosim.toml", [
        "seed=4", 'sharing.mode="flood"', "time.duration_s=120.0", 'logging.packets="sampled"']),
    "fig6_cosim_flood_zero_phase_no_jitter": lambda: load_config(PAPER / "fig6_cosim.toml", [
        "seed=2", 'sharing.mode="flood"', 'beacon.phase="zero"', 'medium.jitter="none"', "time.duration_s=120.0"]),
    "fig6_cosim_oracle_jammer_off_at_90s": lambda: load_config(PAPER / "fig6_cosim.toml", [
        "seed=5", 'sharing.mode="oracle"', "jamming.areas.0.active_s=[0.0, 90.0]", "time.duration_s=120.0"]),
    "fig6_ideal_zero_delay": lambda: load_config(PAPER / "fig6.toml", ['engine="des"', *IDEAL]),
    "swarm_100_piggyback_all_packets": lambda: _bench("swarm", 100, 12.0, 'logging.packets="all"',
                                                      "controller.movement.destination_speed_mps=6.0"),
    "comm_unit_disk_50_random_waypoint": lambda: _bench("comm-unit-disk", 50, 5.0, 'logging.packets="sampled"'),
    # beacons at the instants of candidate-graph rebuilds (which go first)
    "comm_unit_disk_50_zero_phase": lambda: _bench("comm-unit-disk", 50, 5.0, 'beacon.phase="zero"'),
}


_SEND_ALONE = Radio._send_alone  # the unwrapped method (a second _run must not wrap the first's wrapper)


def _run(cfg, out, batch: bool, monkeypatch, calls: list, engine=None):
    alone = _SEND_ALONE

    def counted(self, g, b):
        calls.append(int(g.srcs[b]))
        return alone(self, g, b)

    monkeypatch.setattr(Radio, "_send_alone", counted)
    return run_experiment(cfg, out, engine=engine or (DesEngine if batch else PerBeaconEngine))


def _cached(tmp_path_factory, batch: bool):
    """A case's run, made once per module (several tests compare against the same runs): returns
    get(case) -> (run info, run folder, the senders of the beacons sent on their own)."""
    done = {}

    def get(case):
        if case not in done:
            mp = pytest.MonkeyPatch()
            calls = []
            out = tmp_path_factory.mktemp(case) / ("windows" if batch else "per_beacon")
            try:
                info = _run(CASES[case](), out, batch, mp, calls)
            finally:
                mp.undo()
            done[case] = (info, out, calls)
        return done[case]

    return get


@pytest.fixture(scope="module")
def per_beacon(tmp_path_factory):
    """Each case with one SimPy event per beacon (the reference)."""
    return _cached(tmp_path_factory, False)


@pytest.fixture(scope="module")
def windows(tmp_path_factory):
    """Each case as the engine runs it (beacons in windows)."""
    return _cached(tmp_path_factory, True)


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_windows_give_the_files_of_one_event_per_beacon(case, per_beacon, windows):
    ref, ref_dir, alone = per_beacon(case)
    new, new_dir, windowed = windows(case)
    assert ref["status"] == new["status"] == "complete"
    for key in ("packet_counts", "event_counts", "final", "sim_time_s", "stop_rule_first_met_s"):
        assert new[key] == ref[key], key
    files = sorted(p.name for p in ref_dir.glob("*.parquet"))
    assert files == sorted(p.name for p in new_dir.glob("*.parquet"))
    assert "agents.parquet" in files and "events.parquet" in files
    for name in files:
        a = pd.read_parquet(ref_dir / name)
        b = pd.read_parquet(new_dir / name)
        pd.testing.assert_frame_equal(a, b, check_exact=True)
    # the reference sent every beacon on its own; the windows sent (almost) none that way
    n_beacons = len(alone)
    assert n_beacons > 1000
    assert len(windowed) < n_beacons / 4
    run = json.loads((new_dir / "run.json").read_text())
    assert run["status"] == "complete"
    # run.json's radio counters agree with the beacons counted here
    assert ref["radio_counts"]["alone"] == ref["radio_counts"]["groups"] == n_beacons
    assert new["radio_counts"]["alone"] == len(windowed) and run["radio_counts"] == new["radio_counts"]
    assert new["radio_counts"]["windows"] <= new["radio_counts"]["groups"] < n_beacons


@pytest.mark.slow
def test_piggyback_windows_do_send_beacons_on_their_own(windows):
    """The jam-point spreading case really takes the on-its-own branch, and still matches."""
    info, _, windowed = windows("swarm_100_piggyback_all_packets")
    assert info["event_counts"]["jam_learned"] > 1000
    assert 0 < len(windowed) < info["packet_counts"]["transmissions"]
    rc = info["radio_counts"]
    assert rc["alone"] == len(windowed)
    assert rc["groups"] > rc["windows"]  # windows cut by the jam points they spread
    # senders read their tables before beaconing, some of them early (at the start of a run):
    # the comparison with one event per beacon above covers both ways
    assert 0 < rc["early"] < rc["reads"]


def _careless(self, g, b0, pos):  # every later sender that must read, reads early
    k = b0 + 1 + np.flatnonzero(self.sharing.must_read_first(g.srcs[b0 + 1:], g.ts[b0 + 1:]))
    return len(g.srcs), k


def _news_unseen(self, g, links):  # links into the reader checked, but not for news
    return np.zeros(len(links), bool)


@pytest.mark.slow
@pytest.mark.parametrize("wrong", ["careless", "news_unseen"])
def test_reading_early_by_a_wrong_rule_breaks_the_files(wrong, per_beacon, tmp_path, monkeypatch):
    """The power of the comparison: a sender that reads early although an earlier beacon of the
    run has a link to it (careless), or although such a beacon carries points new to it
    (news_unseen), gives other files than one event per beacon."""
    cfg = CASES["swarm_100_piggyback_all_packets"]()
    _, ref_dir, _ = per_beacon("swarm_100_piggyback_all_packets")
    if wrong == "careless":
        monkeypatch.setattr(Radio, "_readers", _careless)
    else:
        monkeypatch.setattr(Radio, "_news", _news_unseen)
    new = _run(cfg, tmp_path / "careless", True, monkeypatch, [])
    assert new["radio_counts"]["early"] > 0
    differ = [name for name in ("agents", "events", "packets")
              if not pd.read_parquet(ref_dir / f"{name}.parquet").equals(
                  pd.read_parquet(tmp_path / "careless" / f"{name}.parquet"))]
    assert differ, "the wrong rule went unnoticed"


def test_radio_counts_without_jam_points_on_beacons(tmp_path, monkeypatch):
    """Nothing to learn from a beacon (oracle sharing): every window is one group, none alone."""
    windowed = []
    info = _run(_bench("comm-unit-disk", 50, 2.0), tmp_path / "w", True, monkeypatch, windowed)
    rc = info["radio_counts"]
    assert rc["alone"] == len(windowed) == 0 and rc["groups"] == rc["windows"] > 10


def test_a_beacon_at_the_instant_of_a_rebuild_goes_after_it(tmp_path, monkeypatch):
    """Beacons inside a window that fall exactly on a candidate-graph rebuild wait for it, as
    their own events would have (the rebuild has the higher priority). Phases are chosen so
    that this happens at every rebuild: half the agents beacon at k/8 s, the others 1/32 s
    earlier, rebuilds every 1/4 s; the candidate lists change as the nodes move."""
    cfg = _bench("comm-unit-disk", 50, 5.0, "beacon.period_s=0.125")

    def phased(cls):
        class Phased(cls):
            def __init__(self, *a, **k):
                super().__init__(*a, **k)
                self.radio.phases = (0.125 - 1 / 32) * (self.n // 2 <= np.arange(self.n))
        return Phased

    alone, windowed = [], []
    ref = _run(cfg, tmp_path / "a", False, monkeypatch, alone, phased(PerBeaconEngine))
    new = _run(cfg, tmp_path / "b", True, monkeypatch, windowed, phased(DesEngine))
    assert new["packet_counts"] == ref["packet_counts"]
    for name in ("agents", "metrics"):
        pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "a" / f"{name}.parquet"),
                                      pd.read_parquet(tmp_path / "b" / f"{name}.parquet"), check_exact=True)


def _engine(tmp_path, cfg):
    from cosim.engines.scenario import build_scenario
    from cosim.recording.observer import Observer
    from cosim.recording.recorder import Recorder
    from cosim.recording.run_folder import RunFolder

    sc = build_scenario(cfg)
    folder = RunFolder(tmp_path, config_to_dict(cfg), cfg.seed, "des", ("agents", "events", "metrics"), 1000)
    rec = Recorder(folder, Observer(sc, False))
    eng = DesEngine(cfg, sc, rec)
    eng.medium.rebuild(0.0)
    return eng


def test_a_link_that_delivers_new_points_makes_the_beacon_go_on_its_own(tmp_path):
    """Agent 1 knows a jam point and beacons at 0 s; its beacon has arrived at 0 and 2 but
    neither has read its table when agent 1 beacons again at 0.05 s: that beacon makes them
    learn the point (at the first beacon's arrival), in a window as on its own."""
    cfg = parse_config({
        "name": "learn", "engine": "des", "seed": 3,
        "time": {"duration_s": 1.0, "control_period_s": 0.1},
        "swarm": {"positions_m": [[0, 0], [10, 0], [0, 10]]},
        "destination": {"position_m": [100, 100]},
        "medium": {"channel": "unit_disk", "unit_disk_range_m": 100.0, "latency_s": 0.002},
        "beacon": {"period_s": 0.1},
        "receiver": {"entry_timeout_s": 0.35},
        "sharing": {"mode": "piggyback"},
        "logging": {"packets": "counters"},
    })
    engines = []
    for _k, how in enumerate(("alone", "window")):
        eng = _engine(tmp_path / how, cfg)
        kn = eng.knowledge
        pid = kn.add_point(50.0, 50.0, 0.0, 1)
        kn.add_known(1, pid, 0)
        eng.radio.send_one(1, 0.0)
        assert eng.tables.pending_carried[0, 1] == 1 and eng.tables.pending_t_rx[0, 1] <= 0.05
        if how == "alone":
            eng.radio.send_one(1, 0.05)
        else:
            eng.radio.send_window(np.array([1]), np.array([0.05]))
        engines.append(eng)
    a, b = engines
    assert a.knowledge.known == b.knowledge.known == [[0], [0], [0]]
    np.testing.assert_array_equal(a.knowledge.hops, b.knowledge.hops)
    np.testing.assert_array_equal(a.tables.entry.dense(), b.tables.entry.dense())
    np.testing.assert_array_equal(a.tables.pending.dense(), b.tables.pending.dense())
    np.testing.assert_array_equal(a.tables.jams_read.dense(), b.tables.jams_read.dense())
    np.testing.assert_array_equal(a.sharing.earliest_news_s, b.sharing.earliest_news_s)
    rows_a, rows_b = a.rec.folder.tables["events"]._rows, b.rec.folder.tables["events"]._rows
    assert rows_a == rows_b and [r[2] for r in rows_a].count("jam_learned") == 2


@pytest.mark.parametrize("case, links", [("fig6_cosim_flood_zero_phase_no_jitter", 13),
                                         ("comm_unit_disk_50_zero_phase", 200)])
@pytest.mark.slow
def test_windows_cut_by_the_link_cap_give_the_same_files(case, links, per_beacon, tmp_path, monkeypatch):
    """A window is cut after WINDOW_LINKS links (memory); the rest, simultaneous beacons
    included, go in the next one: the files do not change."""
    cfg = CASES[case]()
    ref, ref_dir, _ = per_beacon(case)
    monkeypatch.setattr(Radio, "WINDOW_LINKS", links)
    windows = []
    orig = Radio.send_window

    def counted(self, srcs, ts):
        windows.append(len(srcs))
        return orig(self, srcs, ts)

    monkeypatch.setattr(Radio, "send_window", counted)
    new = _run(cfg, tmp_path / "windows", True, monkeypatch, [])
    assert new["packet_counts"] == ref["packet_counts"] and new["event_counts"] == ref["event_counts"]
    for p in sorted(ref_dir.glob("*.parquet")):
        pd.testing.assert_frame_equal(pd.read_parquet(p), pd.read_parquet(tmp_path / "windows" / p.name),
                                      check_exact=True)
    assert max(windows) < cfg.n_agents  # the cap did cut windows of simultaneous beacons
