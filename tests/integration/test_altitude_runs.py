"""Altitude in whole runs, on both engines: a level swarm is the planar one bit for bit, layers
keep their 3-D distance through what the beacons carry, bodies at different altitudes pass, the
climb stays within the envelope, and jammers and prisms use the third dimension."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cosim.config import load_config
from cosim.models.channel import optimal_distance
from cosim.runs.runner import run_experiment
from tests.conftest import PAPER
from tests.integration.test_vehicle_runs import _crossing

ENGINES = ["lockstep", "des"]


def _agents(folder):
    return pd.read_parquet(folder / "agents.parquet")


@pytest.mark.parametrize("engine", ENGINES)
def test_a_level_swarm_in_three_dimensions_flies_the_planar_run_bit_for_bit(tmp_path, engine):
    base = [f'engine="{engine}"', "time.duration_s=40.0"]
    run_experiment(load_config(PAPER / "fig6.toml", base), tmp_path / "flat")
    run_experiment(load_config(PAPER / "fig6.toml", [*base, "swarm.altitude_m=50.0", "controller.dimensions=3"]),
                   tmp_path / "level")
    a, b = _agents(tmp_path / "flat"), _agents(tmp_path / "level")
    cols = [c for c in a.columns if c not in ("z_m", "vz_mps")]
    pd.testing.assert_frame_equal(a[cols], b[cols], check_exact=True)
    assert (b.z_m == 50.0).all() and (b.vz_mps == 0.0).all()
    assert (a.z_m == 0.0).all()
    ea, eb = (pd.read_parquet(f / "events.parquet") for f in (tmp_path / "flat", tmp_path / "level"))
    pd.testing.assert_frame_equal(ea.drop(columns="z_m"), eb.drop(columns="z_m"), check_exact=True)
    assert (eb.z_m == 50.0).all()


def _pair(engine, dz, *extra):
    # two agents 20 m apart horizontally, dz apart in altitude, nothing but the gradient
    return load_config(PAPER / "fig6.toml", [
        f'engine="{engine}"', "swarm.positions_m=[[0.0, 0.0], [20.0, 0.0]]", f"swarm.altitude_m=[0.0, {dz}]",
        "jamming.areas=[]", "detection.enabled=false", "controller.movement.destination_speed_mps=0.0",
        "time.duration_s=1500.0", "time.stop_at_rule=false", *extra])


@pytest.mark.slow
@pytest.mark.parametrize("engine", ENGINES)
def test_layered_agents_hold_the_best_link_distance_in_three_dimensions(tmp_path, engine):
    # the gradient holds the 3-D distance of best link quality r*: 30 m apart in altitude, the
    # horizontal gap settles at sqrt(r*^2 - 30^2) (not at r*, as a planar distance would make it)
    cfg = _pair(engine, 30.0)
    run_experiment(cfg, tmp_path / "r")
    a = _agents(tmp_path / "r")
    last = a[a.t_s == a.t_s.max()].sort_values("agent")
    gap = float(np.hypot(*(last[["x_m", "y_m"]].to_numpy()[0] - last[["x_m", "y_m"]].to_numpy()[1])))
    r_star = optimal_distance(cfg.channel.params())
    assert gap == pytest.approx(np.sqrt(r_star**2 - 30.0**2), abs=0.05)
    assert last.z_m.tolist() == [0.0, 30.0]  # dimensions = 2: each holds its altitude


@pytest.mark.parametrize("engine", ENGINES)
def test_in_three_dimensions_the_gradient_moves_agents_vertically_to_the_best_distance(tmp_path, engine):
    # one above the other, 10 m apart: only the vertical gradient can separate them
    cfg = load_config(PAPER / "fig6.toml", [
        f'engine="{engine}"', "swarm.positions_m=[[0.0, 0.0], [0.0, 0.0]]", "swarm.altitude_m=[0.0, 10.0]",
        "jamming.areas=[]", "detection.enabled=false", "controller.movement.destination_speed_mps=0.0",
        "time.duration_s=300.0", "time.stop_at_rule=false", "controller.dimensions=3"])
    run_experiment(cfg, tmp_path / "r")
    last = _agents(tmp_path / "r").query("t_s == t_s.max()").sort_values("agent")
    assert last.x_m.abs().max() < 1e-9 and last.y_m.abs().max() < 1e-9
    dz = float(last.z_m.iloc[1] - last.z_m.iloc[0])
    assert dz == pytest.approx(optimal_distance(cfg.channel.params()), abs=0.05)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("dz, hits", [(0.0, 1), (1.5, 0)])
def test_bodies_at_different_altitudes_pass_over_each_other(tmp_path, engine, dz, hits):
    info = run_experiment(_crossing(engine, f"swarm.altitude_m=[0.0, {dz}]"), tmp_path / "r")
    assert info["physics"]["collisions"] == hits
    if hits == 0:  # closest: 1.5 m vertically over the 0.6 m horizontal offset
        assert info["physics"]["min_separation_m"] == pytest.approx(np.hypot(0.6, 1.5), abs=1e-4)  # rounded to 0.1 mm


@pytest.mark.parametrize("engine", ENGINES)
def test_a_climbing_multirotor_stays_within_its_vertical_envelope(tmp_path, engine):
    cfg = load_config(PAPER / "fig6.toml", [
        f'engine="{engine}"', "swarm.positions_m=[[0.0, 0.0], [0.0, 0.0]]", "swarm.altitude_m=[0.0, 1.0]",
        "jamming.areas=[]", "detection.enabled=false", "controller.dimensions=3", 'vehicle.model="multirotor"',
        "vehicle.max_climb_mps=0.8", "vehicle.max_vertical_accel_mps2=0.5", "controller.gradient.gain=50.0",
        "time.control_period_s=0.1", "time.duration_s=20.0", "time.stop_at_rule=false"])
    info = run_experiment(cfg, tmp_path / "r")
    a = _agents(tmp_path / "r").sort_values(["agent", "t_s"])
    assert a.vz_mps.abs().max() <= 0.8 + 1e-9
    assert a.vz_mps.abs().max() > 0.79  # the gain asks for more than the limit
    acc = a.groupby("agent").vz_mps.diff().abs() / 0.1
    assert acc.max() <= 0.5 + 1e-9
    assert info["physics"]["climb_max_mps"] <= 0.8 + 1e-9


def test_a_jammer_overhead_reaches_an_agent_through_the_height_between_them():
    from cosim.engines.des.radio.jammers import Jammers
    from cosim.models.radio import mean_rx_dbm, params_from_config

    cfg = load_config(PAPER / "fig6.toml", [
        'medium.channel="sinr"', 'jammers=[{position_m=[0.0, 0.0], altitude_m=40.0, power_dbm=10.0}]'])
    p = params_from_config(cfg.medium.sinr)
    jm = Jammers(cfg.jammers, p, np.random.SeedSequence(1))
    got = jm.power_at(0, np.array([[30.0, 0.0]]), 0.0, np.array([0.0]))
    want = 10 ** (mean_rx_dbm(np.array([50.0]), p, 10.0) / 10)  # sqrt(30^2 + 40^2)
    assert got == pytest.approx(want, rel=1e-12)
    flat = jm.power_at(0, np.array([[30.0, 0.0]]), 0.0)
    assert flat == pytest.approx(10 ** (mean_rx_dbm(np.array([30.0]), p, 10.0) / 10), rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("engine", ENGINES)
def test_a_jamming_prism_jams_only_links_through_its_altitude_band(tmp_path, engine):
    # a swarm at 100 m over a jamming area 0..50 m high: no link jammed, no detection, as if no area;
    # lowered to 20 m, the same swarm is jammed as under an unbounded area
    base = [f'engine="{engine}"', "time.duration_s=120.0"]
    area = ('jamming.areas=[{kind="rect", min_m=[25.0, 25.0], max_m=[75.0, 75.0], '
            'z_range_m=[0.0, 50.0]}]')
    unb = 'jamming.areas=[{kind="rect", min_m=[25.0, 25.0], max_m=[75.0, 75.0]}]'
    out = {}
    for name, sets in {"high": [area, "swarm.altitude_m=100.0"], "low": [area, "swarm.altitude_m=20.0"],
                       "none": ["jamming.areas=[]", "swarm.altitude_m=100.0"], "plain": [unb]}.items():
        run_experiment(load_config(PAPER / "fig6.toml", [*base, *sets]), tmp_path / name)
        out[name] = _agents(tmp_path / name)
    cols = ["x_m", "y_m", "n_neighbors"]
    pd.testing.assert_frame_equal(out["high"][cols], out["none"][cols], check_exact=True)
    pd.testing.assert_frame_equal(out["low"][cols], out["plain"][cols], check_exact=True)
    assert not out["low"][cols].equals(out["high"][cols])
