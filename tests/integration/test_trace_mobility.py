"""mobility.model = "trace": recorded trajectories replayed; the positions the run records are
the trace's straight lines (computed here with numpy.interp), a recorded flight replays to the
same positions, and a bad trace is one line naming the file and what is wrong."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cosim.analysis.load import load_run
from cosim.config import ConfigError, load_config
from cosim.runs.runner import run_experiment

BASE = """name = "replay"
engine = "des"
[time]
duration_s = {duration}
control_period_s = 0.1
[destination]
position_m = [0.0, 0.0]
[mobility]
model = "trace"
trace_path = "{trace}"
[detection]
enabled = false
"""


def write(tmp_path, rows, duration=20.0, name="trace.csv"):
    pd.DataFrame(rows, columns=["t_s", "agent", "x_m", "y_m"]).to_csv(tmp_path / name, index=False)
    f = tmp_path / "replay.toml"
    f.write_text(BASE.format(duration=duration, trace=name))
    return f


def test_agents_follow_the_trace_lines_between_its_rows(tmp_path):
    rows = [(0.0, 0, 0.0, 0.0), (5.0, 0, 50.0, 0.0), (12.0, 0, 50.0, 35.0),  # two legs, then still
            (2.0, 1, 10.0, 10.0), (8.0, 1, 10.0, 70.0),  # starts late, ends early
            (0.0, 2, 30.0, 5.0)]  # one row: never moves
    f = write(tmp_path, rows)
    cfg = load_config(f)
    assert cfg.swarm.positions_m == [(0.0, 0.0), (10.0, 10.0), (30.0, 5.0)]  # from each agent's first row
    run_experiment(cfg, tmp_path / "r")
    a = load_run(tmp_path / "r").agents
    tr = pd.DataFrame(rows, columns=["t_s", "agent", "x_m", "y_m"])
    for i, g in a.groupby("agent"):
        r = tr[tr.agent == i].sort_values("t_s")
        x = np.interp(g.t_s, r.t_s, r.x_m)
        y = np.interp(g.t_s, r.t_s, r.y_m)
        assert np.abs(g.x_m - x).max() < 1e-9 and np.abs(g.y_m - y).max() < 1e-9, i
    at = a[a.t_s == 2.5].set_index("agent")
    assert at.loc[0, "x_m"] == pytest.approx(25.0) and at.loc[1, "y_m"] == pytest.approx(15.0)


def test_a_recorded_flight_replays_to_its_own_positions(tmp_path, paper_run):
    flown = paper_run("fig6_cosim", "time.duration_s=40")
    flown.agents[["t_s", "agent", "x_m", "y_m"]].to_csv(tmp_path / "flight.csv", index=False)
    f = tmp_path / "replay.toml"
    f.write_text(BASE.format(duration=40.0, trace="flight.csv"))
    run_experiment(load_config(f), tmp_path / "r")
    a = load_run(tmp_path / "r").agents.merge(flown.agents, on=["t_s", "agent"], suffixes=("", "_flown"))
    assert len(a) == len(flown.agents)
    assert np.hypot(a.x_m - a.x_m_flown, a.y_m - a.y_m_flown).max() < 1e-9


@pytest.mark.parametrize("rows, needle", [
    ([(0.0, 0, 0.0, 0.0), (0.0, 0, 1.0, 1.0)], "agent 0 has two rows at t_s = 0"),
    ([(0.0, 0, 0.0, 0.0), (0.0, 2, 1.0, 1.0)], "no rows for agent 1"),
    ([(0.0, 0, "east", 0.0)], "column x_m: 'east' is not a finite number"),
])
def test_a_bad_trace_names_the_file_and_the_problem(tmp_path, rows, needle):
    f = write(tmp_path, rows)
    with pytest.raises(ConfigError, match="mobility.trace_path") as e:
        load_config(f)
    assert needle in str(e.value) and "trace.csv" in str(e.value), str(e.value)


def test_a_trace_needs_its_file_the_des_engine_and_a_point_vehicle(tmp_path):
    f = write(tmp_path, [(0.0, 0, 0.0, 0.0), (1.0, 0, 1.0, 0.0)])
    with pytest.raises(ConfigError, match="no such file"):
        load_config(f, ['mobility.trace_path="missing.csv"'])
    with pytest.raises(ConfigError, match="des engine only"):
        load_config(f, ['engine="lockstep"'])
    with pytest.raises(ConfigError, match="the flight itself"):
        load_config(f, ['vehicle.model="multirotor"'])
    with pytest.raises(ConfigError, match="needs the CSV"):
        load_config(f, ["mobility.trace_path=''"])
