"""The scenario library's measured claims (README, "Scenario library"; docs/findings.md), each on
the engines where it is made: who arrives, how many detections fall outside every area, who is
lost, which way the U-trap leads. Fixed seeds (the scenarios' own)."""

import pathlib

import pytest

from cosim.analysis.load import load_run
from cosim.config import load_config
from cosim.runs.outcomes import run_outcomes
from cosim.runs.runner import run_experiment

SCEN = pathlib.Path(__file__).resolve().parents[3] / "experiments" / "scenarios"
pytestmark = pytest.mark.slow


def _run(tmp_path, name, *overrides):
    # stopped at the stop rule: what the claims look at happens before it (and it halves the time)
    cfg = load_config(SCEN / f"{name}.toml", ["localisation.enabled=false", "time.stop_at_rule=true", *overrides])
    folder = tmp_path / "-".join([name, *[o.split("=")[-1].strip('"') for o in overrides]])
    info = run_experiment(cfg, folder)
    return info, run_outcomes(folder, cfg), load_run(folder)


def _plausible(info):
    """Every sample within the multirotor's envelope (10 m/s, 2.5 m/s^2), and the bodies counted."""
    ph = info["physics"]
    assert ph["speed_max_mps"] <= 10.0 + 1e-9 and ph["accel_max_mps2"] <= 2.5 + 1e-9
    assert ph["collisions"] >= 0 and ph["near_misses"] >= 0
    return ph


@pytest.mark.parametrize("engine", ["des", "lockstep"])
def test_swarm20_arrives_with_no_agent_lost_within_the_envelope(tmp_path, engine):
    info, out, _ = _run(tmp_path, "swarm20_hex", f'engine="{engine}"')
    # des meets the stop rule at its last instant (500.0 s of 500): asserted on lockstep only
    assert out["agents_lost"] == 0 and (engine == "des" or info["stop_rule_first_met_s"] is not None)
    assert out["detections_outside"] <= 3  # of 54-60 detections, one per agent per encounter
    assert 30 <= info["event_counts"]["jam_detected"] <= 100
    _plausible(info)


@pytest.mark.parametrize("engine", ["des", "lockstep"])
def test_corridor_passes_between_two_areas_undetected(tmp_path, engine):
    info, out, _ = _run(tmp_path, "corridor", f'engine="{engine}"')
    assert info["stop_rule_first_met_s"] is not None
    assert info["event_counts"].get("jam_detected", 0) == 0 and out["agents_lost"] == 0
    assert _plausible(info)["collisions"] == 0


@pytest.mark.parametrize("engine", ["des", "lockstep"])
def test_moving_disc_is_met_and_no_agent_is_lost(tmp_path, engine):
    # its 75-84 detections all fall by 278 s (seed 1): 300 s of the 500 are enough for the claim
    info, out, _ = _run(tmp_path, "moving_area_crossing", f'engine="{engine}"', "time.duration_s=300.0")
    assert out["agents_lost"] == 0
    assert info["event_counts"]["jam_detected"] > 50 and out["detections_outside"] <= 6  # it met the disc
    _plausible(info)


@pytest.mark.parametrize("engine", ["des", "lockstep"])
def test_u_trap_clockwise_goes_round_the_base_and_arrives(tmp_path, engine):
    info, out, r = _run(tmp_path, "u_trap", f'engine="{engine}"')  # clockwise: south round the base
    a = r.agents
    assert info["stop_rule_first_met_s"] is not None and out["agents_lost"] == 0 and out["detections_outside"] == 0
    assert int(((a.x_m > 190) & (a.x_m < 250) & (a.y_m > -20) & (a.y_m < 100)).sum()) == 0  # never in the U
    _plausible(info)
