"""The des engine as users run it: Fig 6 co-simulated, logging modes, receivers, seeds."""

import json
import pathlib
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from cosim.analysis.load import load_run
from cosim.config import parse_config
from cosim.engines.scenario import build_scenario
from cosim.recording.observer import Observer
from cosim.recording.recorder import Recorder
from cosim.recording.run_folder import RunFolder
from cosim.runs.runner import TABLES, run_experiment

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_fig6_cosim_detects_avoids_and_arrives(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(ROOT / "experiments/paper/fig6_cosim.toml"),
                        "--out", str(out), "--no-plot"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert re.search(r"stop rule met (\d+ s (later|earlier) than|at the same time as) lockstep", r.stdout)
    assert "delivery ratio" in r.stdout and "jam detections" in r.stdout
    run = load_run(out)
    ev = run.events
    assert (ev.kind == "jam_detected").sum() >= 1
    assert (ev.kind == "jam_learned").sum() >= 1
    t_stop = run.info["stop_rule_first_met_s"]
    assert t_stop is not None and t_stop < 500
    base = run.info["lockstep_baseline"]
    assert base["stop_rule_first_met_s"] is not None and base["update"] == "synchronous"
    # at the end nobody is inside the jamming square and the formation is whole
    last = run.agents[run.agents.t_s == 500.0]
    inside = last.x_m.between(25, 75) & last.y_m.between(25, 75)
    assert not inside.any()
    assert run.metrics.iloc[-1].n_components == 1
    pc = run.info["packet_counts"]
    assert 0.9 < pc["delivered_in_range"] / pc["candidates_in_range"] < 1.0
    assert len(run.packets) == pc["candidates"]


def small(**extra):
    cfg = {
        "name": "small",
        "engine": "des",
        "seed": 3,
        "time": {"duration_s": 20.0},
        "swarm": {"positions_m": [[0, 0], [30, 0], [15, 25], [45, 25], [200, 0]]},
        "destination": {"position_m": [60, 60]},
        "controller": {"movement": {"destination_speed_mps": 0.5, "repeat": "once"}},
        "beacon": {"period_s": 0.1},
        "medium": {"latency_s": 0.001, "jitter": "uniform", "jitter_max_s": 0.002},
    }
    for k, v in extra.items():
        cfg[k] = {**cfg.get(k, {}), **v} if isinstance(v, dict) else v
    return parse_config(cfg)


def test_logging_modes_do_not_change_the_run(tmp_path):
    runs = {}
    for mode in ("all", "sampled", "counters"):
        run_experiment(small(logging={"packets": mode, "packet_sample_fraction": 0.25}), tmp_path / mode)
        runs[mode] = load_run(tmp_path / mode)
    a = runs["all"]
    for mode in ("sampled", "counters"):
        pd.testing.assert_frame_equal(runs[mode].agents, a.agents)
        assert runs[mode].info["packet_counts"] == a.info["packet_counts"]
    assert "packets" not in runs["counters"].tables
    n_all, n_s = len(a.packets), len(runs["sampled"].packets)
    assert n_all == a.info["packet_counts"]["candidates"]
    sd = np.sqrt(n_all * 0.25 * 0.75)
    assert abs(n_s - 0.25 * n_all) < 4.5 * sd
    # a sampled row is the same row as in the full log
    key = ["t_tx_s", "src", "dst"]
    merged = runs["sampled"].packets.merge(a.packets, on=key, suffixes=("", "_all"))
    assert len(merged) == n_s and (merged.delivered == merged.delivered_all).all()


def test_same_seed_same_files_different_seed_differs(tmp_path):
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        run_experiment(small(seed=seed), tmp_path / name)
    a, b, c = (load_run(tmp_path / n) for n in "abc")
    for t in ("agents", "events", "metrics", "packets"):
        pd.testing.assert_frame_equal(a.tables[t], b.tables[t])
    assert not a.packets.delivered.equals(c.packets.delivered)
    assert not np.allclose(a.agents.x_m, c.agents.x_m)


def test_receiver_admission_all_takes_far_packets(tmp_path):
    run_experiment(small(receiver={"admission": "all"}), tmp_path / "all")
    run_experiment(small(), tmp_path / "thr")
    far_all = load_run(tmp_path / "all").packets
    far_thr = load_run(tmp_path / "thr").packets
    far = lambda p: p[p.distance_m > 70]  # noqa: E731
    assert (far(far_all).admitted == far(far_all).delivered).all() and far(far_all).admitted.any()
    assert not far(far_thr).admitted.any()


def engine_after_run(tmp_path, cfg):
    sc = build_scenario(cfg)
    folder = RunFolder(tmp_path, {}, cfg.seed, "des", TABLES["des"], 65536)
    rec = Recorder(folder, Observer(sc))
    from cosim.engines.des import DesEngine

    eng = DesEngine(cfg, sc, rec)
    eng.run()
    folder.finish("complete", eng.t_reached)
    return eng


@pytest.mark.parametrize("extrapolate", [False, True])
def test_table_positions_as_sent_or_extrapolated(tmp_path, extrapolate):
    # agent 1 flies east at 0.5 m/s alone (no neighbours pull it); agent 0 listens
    cfg = small(
        swarm={"positions_m": [[0, 0], [30, 0]]},
        destination={"position_m": [1000, 0]},
        controller={"gradient": {"gain": 0.0}, "movement": {"destination_speed_mps": 0.5, "repeat": "once"}},
        receiver={"extrapolate": extrapolate},
        medium={"jitter": "none", "latency_s": 0.0, "propagation_delay": False},
        detection={"enabled": False},
        time={"duration_s": 5.0},
    )
    eng = engine_after_run(tmp_path, cfg)
    t = 5.05  # after the last beacon; agent 1 keeps its held velocity
    views = eng.control.views(t)
    mine = views.links_of(0)
    js, qh = views.link_peer[mine], views.link_position[mine]
    assert list(js) == [1]
    sent_x = eng.tables.entry_x[0, 1]
    t_tx = eng.tables.entry_t_tx[0, 1]
    true_x = eng.motion.position(1, t)[0]
    if extrapolate:
        assert qh[0, 0] == pytest.approx(sent_x + 0.5 * (t - t_tx))
        assert qh[0, 0] == pytest.approx(true_x)
    else:
        assert qh[0, 0] == sent_x and sent_x < true_x


def test_table_entries_expire(tmp_path):
    cfg = small(
        swarm={"positions_m": [[0, 0], [30, 0]]},
        controller={"gradient": {"gain": 0.0}, "movement": {"destination_speed_mps": 0.0}},
        jamming={"areas": [{"kind": "rect", "min_m": [10, -5], "max_m": [12, 5], "active_s": [5.0, 100.0]}]},
        receiver={"entry_timeout_s": 0.5},
        detection={"enabled": False},
    )
    run_experiment(cfg, tmp_path)
    a = load_run(tmp_path).agents.set_index(["t_s", "agent"])
    assert a.loc[(4.0, 0), "n_table"] == 1  # before the jammer
    assert a.loc[(6.0, 0), "n_table"] == 0  # 0.5 s after the last admitted beacon, gone
    assert a.loc[(6.0, 0), "n_neighbors"] == 0


def test_run_json_records_packet_counts(tmp_path):
    info = run_experiment(small(), tmp_path)
    assert info["engine"] == "des" and info["status"] == "complete"
    pc = info["packet_counts"]
    assert pc["transmissions"] > 0 and pc["delivered"] <= pc["candidates"]
    assert json.loads((tmp_path / "run.json").read_text())["packet_counts"] == pc


def test_candidate_graph_holds_every_pair_within_reach(tmp_path):
    cfg = small(medium={"candidate_p_min": 0.5})
    eng = engine_after_run(tmp_path, cfg)
    eng.medium.rebuild(eng.t_reached)
    g = eng.medium.candidate_graph()
    q = eng.motion.positions(eng.t_reached)
    d = np.hypot(*(q[:, None] - q[None]).transpose(2, 0, 1))
    reach = eng.medium.reach
    for i in range(eng.n):
        for j in range(i + 1, eng.n):
            if d[i, j] <= reach:
                assert g.has_edge(i, j), (i, j, d[i, j])
    assert g.number_of_nodes() == eng.n


def test_a_path_loss_exponent_so_small_that_every_pair_is_a_candidate_runs_without_warnings(tmp_path):
    """v = 0.0125: a(r) stays above medium.candidate_p_min at any distance a float holds, so the
    candidate reach is infinite: every pair is a candidate, said without numpy's overflow warnings."""
    import warnings

    from cosim.config import load_config

    cfg = load_config(ROOT / "experiments/paper/fig6_cosim.toml",
                      ["time.duration_s=2.0", "channel.path_loss_exponent=0.0125"])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        info = run_experiment(cfg, tmp_path / "run")
    pc = info["packet_counts"]
    n = cfg.n_agents
    assert pc["candidates"] == pc["transmissions"] * (n - 1)  # every other agent, every beacon
