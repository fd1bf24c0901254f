"""Waypoint missions: the swarm visits destination.waypoints_m in order, then the destination.

lockstep steers every agent to the first waypoint the true centroid has not reached; des agents
each go on when their own estimate of the centroid (own position and table) is in the square.
run.json and events.parquet record every arrival; the stop rule is the last square's."""

import json

import numpy as np
import pytest

from cosim.analysis.load import load_run
from cosim.config import load_config
from cosim.runs.runner import run_experiment
from tests.conftest import PAPER

WAYPOINTS = ["destination.waypoints_m=[[60.0, -40.0], [100.0, 20.0]]", "destination.waypoint_square_side_m=10.0",
             "jamming.areas=[]", "time.duration_s=400.0"]


def in_square(c, w, side):
    return bool(np.all(np.abs(np.asarray(c) - np.asarray(w)) <= side / 2))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig6", "fig6_cosim"])
def test_the_swarm_visits_every_waypoint_in_order_then_stops_at_the_destination(tmp_path, name):
    cfg = load_config(PAPER / f"{name}.toml", WAYPOINTS)
    info = run_experiment(cfg, tmp_path / "run")
    r = load_run(tmp_path / "run")
    reached = info["waypoints_reached_s"]
    assert len(reached) == 2 and reached[0] < reached[1] < info["stop_rule_first_met_s"]
    ev = r.events
    swarm = ev[(ev.kind == "waypoint_reached") & (ev.agent == -1)]
    assert swarm.waypoint.tolist() == [0, 1] and swarm.t_s.tolist() == reached
    # each arrival is the first sample after the previous one with the centroid in that square
    c = r.agents.groupby("t_s")[["x_m", "y_m"]].mean()
    wps, prev = [(60.0, -40.0), (100.0, 20.0)], -1.0
    for k, t in enumerate(reached):
        inside = [tt for tt, row in c.iterrows() if tt > prev and in_square(row, wps[k], 10.0)]
        assert inside and inside[0] == t, (k, t, inside[:3])
        prev = t
    assert in_square(c.loc[info["stop_rule_first_met_s"]], (130.0, 100.0), 4.0)
    if name == "fig6_cosim":  # every agent went on by itself, in order
        mine = ev[(ev.kind == "waypoint_reached") & (ev.agent >= 0)]
        for _agent, g in mine.groupby("agent"):
            assert g.waypoint.tolist() == [0, 1]
        assert mine.agent.nunique() == cfg.n_agents
    cfg1 = json.loads((tmp_path / "run" / "run.json").read_text())["config"]["destination"]
    assert cfg1["waypoints_m"] == [[60.0, -40.0], [100.0, 20.0]]


def test_a_des_agent_goes_on_by_its_own_estimate_only(tmp_path):
    from cosim.config import config_to_dict
    from cosim.engines.des.engine import DesEngine
    from cosim.engines.scenario import build_scenario
    from cosim.recording.observer import Observer
    from cosim.recording.recorder import Recorder
    from cosim.recording.run_folder import RunFolder
    from cosim.recording.schema import SCHEMAS

    cfg = load_config(PAPER / "fig6_cosim.toml", WAYPOINTS)
    sc = build_scenario(cfg)
    folder = RunFolder(tmp_path / "f", config_to_dict(cfg), cfg.seed, "des", dict(SCHEMAS), 1000)
    eng = DesEngine(cfg, sc, Recorder(folder, Observer(sc)))
    ctl = eng.control
    q = np.tile([60.0, -40.0], (7, 1))  # everyone stands on waypoint 0
    q[1] = [0.0, 0.0]
    # agent 0's table says its neighbours are far away: its estimate is not in the square
    ri = np.array([0, 0, 2])
    x, y = np.array([0.0, 0.0, 61.0]), np.array([0.0, 0.0, -41.0])
    dest = ctl.destinations(10.0, q, ri, x, y)
    assert ctl.target.tolist() == [0, 0, 1, 1, 1, 1, 1]  # 0: its table, 1: itself, far; others: alone, there
    assert np.allclose(dest[2], [100.0, 20.0]) and np.allclose(dest[0], [60.0, -40.0])
    folder.finish("complete", 0.0)
