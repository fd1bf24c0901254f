"""The scenario library's measured claims (README, "Scenario library" and its findings), each on
the engines where it is made: who arrives, how many detections fall outside every area, who is
lost, which way the U-trap leads. Fixed seeds (the scenarios' own)."""

import pathlib

import numpy as np
import pytest

from cosim.analysis.load import load_run
from cosim.config import load_config
from cosim.runs.outcomes import run_outcomes
from cosim.runs.runner import run_experiment

SCEN = pathlib.Path(__file__).resolve().parents[3] / "experiments" / "scenarios"
pytestmark = pytest.mark.slow


def _run(tmp_path, name, *overrides):
    cfg = load_config(SCEN / f"{name}.toml", ["localisation.enabled=false", *overrides])
    folder = tmp_path / "-".join([name, *[o.split("=")[-1].strip('"') for o in overrides]])
    info = run_experiment(cfg, folder)
    return info, run_outcomes(folder, cfg), load_run(folder)


def test_swarm20_rejoin_arrives_where_retrace_loses_an_agent(tmp_path):
    info, out, _ = _run(tmp_path, "swarm20_hex")  # as shipped: des, backoff = "rejoin"
    assert info["stop_rule_first_met_s"] is not None and out["agents_lost"] == 0
    assert out["detections_outside"] <= 20  # of about 130 detections
    info, out, _ = _run(tmp_path, "swarm20_hex", 'detection.backoff="retrace"')
    assert info["stop_rule_first_met_s"] is None and out["agents_lost"] >= 1
    # the detections outside every area are the lost agent's, made along its straight retrace
    assert out["detections_outside"] >= 100 and out["detections_by_lost"] >= 0.9 * out["detections_outside"]
    info, out, _ = _run(tmp_path, "swarm20_hex", 'engine="lockstep"')
    assert info["stop_rule_first_met_s"] is not None and out["agents_lost"] == 0 and out["detections_outside"] == 0


@pytest.mark.parametrize("engine", ["des", "lockstep"])
def test_corridor_passes_between_two_areas_undetected(tmp_path, engine):
    info, out, _ = _run(tmp_path, "corridor", f'engine="{engine}"')
    assert info["stop_rule_first_met_s"] is not None
    assert info["event_counts"].get("jam_detected", 0) == 0 and out["agents_lost"] == 0


@pytest.mark.parametrize("engine", ["des", "lockstep"])
def test_moving_disc_is_survived_with_unit_gradient_directions(tmp_path, engine):
    info, out, _ = _run(tmp_path, "moving_area_crossing", f'engine="{engine}"', 'controller.gradient.direction="unit"')
    assert info["stop_rule_first_met_s"] is not None and out["agents_lost"] == 0
    assert info["event_counts"]["jam_detected"] > 50 and out["detections_outside"] <= 10  # it met the disc


def test_u_trap_one_fixed_direction_leads_into_the_u(tmp_path):
    def in_u(r):
        a = r.agents
        return int(((a.x_m > 190) & (a.x_m < 250) & (a.y_m > -20) & (a.y_m < 100)).sum())

    cw, _, r_cw = _run(tmp_path, "u_trap", 'engine="lockstep"')  # clockwise: south round the base
    ccw, _, r_ccw = _run(tmp_path, "u_trap", 'engine="lockstep"', 'controller.movement.turn="counterclockwise"')
    assert cw["stop_rule_first_met_s"] is not None and in_u(r_cw) == 0
    assert np.all(r_cw.agents.y_m < 100)  # never above the arms' tips
    # counterclockwise goes into the U (agent-samples inside) and, if it gets out at all, arrives
    # well after clockwise (whether lockstep's centroid ends inside the stop square differs with the CPU or
    # the numpy release: never where the README's table came from, 534 s on an AVX2-only AMD EPYC)
    assert in_u(r_ccw) > 500
    assert ccw["stop_rule_first_met_s"] is None or ccw["stop_rule_first_met_s"] > cw["stop_rule_first_met_s"] + 30
