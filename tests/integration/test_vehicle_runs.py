"""Vehicles in whole runs, on both engines: every sample within the envelope, bodies that touch
found at the instant worked out by hand, a crash that stops both, the point model unchanged."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cosim.config import load_config
from cosim.models.step import Step
from cosim.runs.runner import run_experiment
from tests.conftest import PAPER


class Crossing:
    """A behaviour that flies agent 0 east and agent 1 west at 10 m/s, whatever it hears (to set a
    collision course the controller would not fly)."""

    def __init__(self, params, config):
        self.h = params.h_s

    def step(self, views):
        ids = np.arange(views.m) if views.agent is None else np.asarray(views.agent)
        v = np.where((ids == 0)[:, None], [10.0, 0.0], [-10.0, 0.0])
        s = v * self.h
        m = views.m
        return Step(computed=s, taken=s, isolated=np.zeros(m, bool), f=np.zeros((3, m)))


def _crossing(engine, *extra):
    return load_config(PAPER / "fig6.toml", [
        f'engine="{engine}"', "swarm.positions_m=[[0.0, 0.0], [21.0, 0.6]]",
        'controller.behaviour="tests.integration.test_vehicle_runs:Crossing"', "time.duration_s=4.0",
        "jamming.areas=[]", "detection.enabled=false", *extra])


@pytest.mark.parametrize("engine", ["lockstep", "des"])
def test_two_bodies_on_a_collision_course_between_two_samples_collide_at_the_time_worked_out(tmp_path, engine):
    # a at (0, 0) east at 10 m/s, b at (21, 0.6) west: centres 1.0 m apart (two 0.5 m bodies) when
    # the x gap is 0.8 m, at (21 - 0.8) / 20 = 1.01 s; the samples are 1 s apart and never see it
    run_experiment(_crossing(engine), tmp_path / "r")
    ev = pd.read_parquet(tmp_path / "r" / "events.parquet")
    hit = ev[ev.kind == "collision"]
    assert hit.t_s.tolist() == pytest.approx([1.01], abs=1e-9)
    assert hit.agent.tolist() == [0] and hit.peer.tolist() == [1]
    a = pd.read_parquet(tmp_path / "r" / "agents.parquet")
    w = a.pivot(index="t_s", columns="agent", values=["x_m", "y_m"])
    gap = np.hypot(w["x_m"][0] - w["x_m"][1], w["y_m"][0] - w["y_m"][1])
    assert gap.min() > 1.0  # no sample shows the contact (1.17 m at t = 1 s)


@pytest.mark.parametrize("engine", ["lockstep", "des"])
def test_a_crash_stops_both_bodies_where_they_touched(tmp_path, engine):
    info = run_experiment(_crossing(engine, 'collision.response="crash"', 'vehicle.model="multirotor"',
                                    "vehicle.response_time_s=0", "vehicle.max_accel_mps2=1000",
                                    "vehicle.max_speed_mps=10"), tmp_path / "r")
    assert info["physics"]["crashed"] == [0, 1] and info["physics"]["collisions"] == 1
    a = pd.read_parquet(tmp_path / "r" / "agents.parquet")
    late = a[a.t_s >= 2.0]
    assert (np.hypot(late.vx_mps, late.vy_mps) == 0).all()
    end = late[late.t_s == late.t_s.max()].sort_values("agent")
    assert np.hypot(np.diff(end.x_m), np.diff(end.y_m))[0] == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("engine, model", [
    ("des", "multirotor"),  # the rest in the full suite: pytest -m "not slow" stays under 90 s
    pytest.param("lockstep", "multirotor", marks=pytest.mark.slow),
    pytest.param("des", "fixed_wing", marks=pytest.mark.slow),
    pytest.param("lockstep", "fixed_wing", marks=pytest.mark.slow)])
def test_every_sample_of_a_vehicle_run_is_within_its_envelope(tmp_path, engine, model):
    cfg = load_config(PAPER / "fig6_cosim.toml", [f'engine="{engine}"', f'vehicle.model="{model}"',
                                                  "time.duration_s=80.0", "time.control_period_s=0.2",
                                                  "beacon.period_s=0.2", "receiver.entry_timeout_s=0.5"])
    info = run_experiment(cfg, tmp_path / "r")
    env = cfg.vehicle.envelope()
    a = pd.read_parquet(tmp_path / "r" / "agents.parquet").sort_values(["agent", "t_s"])
    speed = np.hypot(a.vx_mps, a.vy_mps)
    assert speed.max() <= env["max_speed_mps"] * (1 + 1e-9)
    a["speed"] = speed
    dv = a.groupby("agent")[["vx_mps", "vy_mps", "speed"]].diff().dropna()
    dt = a.groupby("agent").t_s.diff().dropna()
    ph = info["physics"]
    assert ph["speed_max_mps"] <= env["max_speed_mps"] + 1e-6
    if model == "multirotor":
        assert (np.hypot(dv.vx_mps, dv.vy_mps) / dt).max() <= env["max_accel_mps2"] * (1 + 1e-6)
        assert ph["accel_max_mps2"] <= env["max_accel_mps2"] + 0.01
    else:  # along the path within max_accel; across it, the turn's g tan(bank)
        lateral = 9.80665 * np.tan(np.radians(env["max_bank_deg"]))
        assert (dv.speed.abs() / dt).max() <= env["max_accel_mps2"] * (1 + 1e-6)
        assert (np.hypot(dv.vx_mps, dv.vy_mps) / dt).max() <= np.hypot(env["max_accel_mps2"], lateral) * 1.01
        assert speed.min() >= env["min_speed_mps"] * (1 - 1e-9)  # it never hovers


def test_the_point_model_named_explicitly_is_the_paper_model_bit_for_bit(tmp_path):
    a = run_experiment(load_config(PAPER / "fig6_cosim.toml", ["time.duration_s=60.0"]), tmp_path / "a")
    b = run_experiment(load_config(PAPER / "fig6_cosim.toml", ["time.duration_s=60.0", 'vehicle.model="point"',
                                                               "time.physics_step_s=0.05"]), tmp_path / "b")
    assert a["event_counts"] == b["event_counts"] and a["physics"] == b["physics"]
    for t in ("agents", "events", "packets"):
        pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "a" / f"{t}.parquet"),
                                      pd.read_parquet(tmp_path / "b" / f"{t}.parquet"), check_exact=True)


def test_the_point_model_converges_as_the_step_shrinks(tmp_path):
    """The paper's step is explicit Euler: halving h halves the distance to the continuous solution
    (the same equations integrated at h / 16 stand in for it)."""
    def end(h, name):
        cfg = load_config(PAPER / "fig6.toml", [f"time.control_period_s={h}", "time.duration_s=8.0",
                                               "jamming.areas=[]", "detection.enabled=false",
                                               "controller.movement.start_s=0.0", 'lockstep.update="synchronous"',
                                               'controller.movement.repeat="once"'])
        run_experiment(cfg, tmp_path / name)
        a = pd.read_parquet(tmp_path / name / "agents.parquet")
        return a[a.t_s == a.t_s.max()].sort_values("agent")[["x_m", "y_m"]].to_numpy()

    ref = end(1 / 16, "ref")
    errs = [np.abs(end(h, f"h{h}") - ref).max() for h in (1.0, 0.5, 0.25)]
    assert errs[0] > errs[1] > errs[2] > 0
    assert 1.5 < errs[0] / errs[1] < 2.6 and 1.5 < errs[1] / errs[2] < 2.6  # first order
