"""The vehicle models (cosim.models.vehicles) and the bodies' closest approaches
(cosim.models.collisions), against limits and solutions worked out here."""

import numpy as np
import pytest

from cosim.models.collisions import closest_approaches, first_contact, segment_closest
from cosim.models.vehicles import G_MPS2, Envelope, RotaryWing, VehicleState, fly, gust_step, rotary_wing_power

MR = Envelope("multirotor", max_speed_mps=10.0, max_accel_mps2=2.5, response_time_s=0.2)
FW = Envelope("fixed_wing", max_speed_mps=22.0, max_accel_mps2=2.5, response_time_s=0.5, min_speed_mps=9.0,
              max_bank_deg=45.0)


def _state(n, v=None, heading=None):
    v = np.zeros((n, 2)) if v is None else np.asarray(v, float)
    hd = np.zeros(n) if heading is None else np.asarray(heading, float)
    return VehicleState(np.zeros((n, 2)), v.copy(), v.copy(), hd)


def _random_flight(env, seed, periods=40, k=4, dt=0.05, start_speed=0.0):
    rng = np.random.default_rng(seed)
    n = 50
    hd = rng.uniform(-np.pi, np.pi, n)
    st = _state(n, start_speed * np.stack([np.cos(hd), np.sin(hd)], -1), hd)
    vs = [st.v[:, None]]
    for m in range(periods):
        if m % 20 == 0:  # held for 20 periods (4 s), then a new one: calm to wild commands
            cmd = rng.normal(0, 15, (n, 2)) * rng.choice([0.0, 0.1, 1.0, 5.0], (n, 1))
        _, v, st = fly(st, cmd, dt, k, env)
        vs.append(v[:, 1:])
    return np.concatenate(vs, axis=1)


@pytest.mark.parametrize("seed", range(5))
def test_a_multirotor_never_flies_faster_or_accelerates_harder_than_its_envelope(seed):
    v = _random_flight(MR, seed)
    speed = np.hypot(v[..., 0], v[..., 1])
    acc = np.hypot(*(np.diff(v, axis=1)).transpose(2, 0, 1)) / 0.05
    assert speed.max() <= MR.max_speed_mps * (1 + 1e-12)
    assert acc.max() <= MR.max_accel_mps2 * (1 + 1e-9)
    assert speed.max() > 0.9 * MR.max_speed_mps and acc.max() > 0.99 * MR.max_accel_mps2  # the limits bite


@pytest.mark.parametrize("seed", range(5))
def test_a_fixed_wing_keeps_its_speeds_and_never_turns_tighter_than_its_bank_allows(seed):
    rng = np.random.default_rng(seed)
    n, dt = 40, 0.05
    hd = rng.uniform(-np.pi, np.pi, n)
    st = _state(n, 9.0 * np.stack([np.cos(hd), np.sin(hd)], -1), hd)
    k_turn = G_MPS2 * np.tan(np.radians(FW.max_bank_deg))
    for _ in range(60):
        cmd = rng.normal(0, 20, (n, 2))  # often behind the aircraft: flown as a turn
        h0, s0 = st.heading.copy(), np.hypot(*st.v_air.T)
        _, v, st = fly(st, cmd, dt, 1, FW)
        s1 = np.hypot(*st.v_air.T)
        assert (s1 >= FW.min_speed_mps - 1e-9).all() and (s1 <= FW.max_speed_mps + 1e-9).all()
        turn = np.abs(st.heading - h0) / dt  # rad/s this step
        mean_v = 0.5 * (s0 + s1)
        radius = np.where(turn > 0, mean_v / np.maximum(turn, 1e-300), np.inf)
        assert (radius >= mean_v**2 / k_turn * (1 - 1e-9)).all()  # R >= V^2 / (g tan(bank))
    assert turn.max() > 0.9 * k_turn / FW.max_speed_mps  # it does turn at the limit


def test_a_multirotor_without_limits_reached_reaches_its_command_through_the_lag():
    st = _state(1)
    env = Envelope("multirotor", 100.0, 1e9, response_time_s=0.2)
    _, v, _ = fly(st, np.array([[3.0, 0.0]]), 0.01, 200, env)  # 2 s, ten time constants
    # first order with tau = 0.2 s, discretised at 0.01 s: v_k = 3 (1 - (1 - 0.05)^k)
    want = 3.0 * (1 - (1 - 0.05) ** np.arange(201))
    assert np.allclose(v[0, :, 0], want, rtol=0, atol=1e-9)


def test_wind_drift_of_a_vehicle_holding_still_is_the_wind_times_the_time():
    st = _state(3)
    wind = np.broadcast_to(np.array([2.0, -1.0]), (101, 3, 2))
    q, _, _ = fly(st, np.zeros((3, 2)), 0.05, 100, MR, wind)  # 5 s, command 0 relative to the air
    assert np.allclose(q[:, -1], [[10.0, -5.0]] * 3, atol=1e-12)


def test_energy_of_a_straight_flight_at_constant_speed_is_the_power_times_the_time():
    from cosim.config import load_config
    from cosim.engines.flight import Vehicles

    cfg = load_config("experiments/paper/fig6.toml", {"vehicle.model": "multirotor", "energy.model": "rotary_wing"})
    veh = Vehicles(cfg, np.zeros((2, 2)), np.array([100.0, 0.0]), np.random.default_rng(0))
    veh.state.v_air[:] = veh.state.v[:] = [[8.0, 0.0], [0.0, 0.0]]  # one cruising at 8 m/s, one hovering
    for _ in range(10):
        veh.fly(np.arange(2), np.array([[8.0, 0.0], [0.0, 0.0]]) * veh.h)
    T = 10 * veh.h
    assert veh.energy_j == pytest.approx([rotary_wing_power(8.0) * T, rotary_wing_power(0.0) * T], rel=1e-12)


def test_rotary_wing_power_at_hover_and_its_minimum():
    p = RotaryWing()
    assert rotary_wing_power(0.0) == pytest.approx(p.P0_w + p.Pi_w)  # 168.48 W in the paper
    v = np.linspace(0, 40, 4001)
    P = rotary_wing_power(v)
    # the paper's Fig. 2: the power falls to a minimum near 10 m/s, then rises with the parasite term
    assert 8.0 < v[np.argmin(P)] < 12.0 and P[-1] > P[0]


def test_the_gust_has_the_stationary_spread_and_correlation_it_was_given():
    rng = np.random.default_rng(3)
    g = np.zeros((20000, 2))
    dt, sigma, tau = 0.1, 1.5, 2.0
    for _ in range(200):  # 10 correlation times: stationary
        g = gust_step(g, dt, sigma, tau, rng.standard_normal(g.shape))
    g1 = gust_step(g, dt, sigma, tau, rng.standard_normal(g.shape))
    assert g.std() == pytest.approx(sigma, rel=0.02)
    assert np.corrcoef(g[:, 0], g1[:, 0])[0, 1] == pytest.approx(np.exp(-dt / tau), abs=0.01)


def test_two_bodies_on_a_collision_course_touch_at_the_time_worked_out_by_hand():
    # a at (0, 0) flying +x at 10 m/s, b at (20, 0.6) flying -x at 10 m/s; bodies of 0.5 m: contact at
    # centre distance 1.0 m, when the x gap is sqrt(1 - 0.36) = 0.8 m: (20 - 0.8) / 20 = 0.96 s
    t = np.arange(0, 21) * 0.1  # two samples 2 s apart, straight in between (20 physics steps)
    a = np.stack([10 * t, 0 * t], -1)
    b = np.stack([20 - 10 * t, 0.6 + 0 * t], -1)
    ap = closest_approaches(np.stack([a, b]), 0.0, 0.1, contact_m=1.0, watch_m=2.0)
    assert ap.contact_s.tolist() == pytest.approx([0.96], abs=1e-12)
    assert ap.closest_m.tolist() == pytest.approx([0.6], abs=1e-12)
    # the same paths sampled only at their ends: found between the samples too
    ap2 = closest_approaches(np.stack([a[[0, -1]], b[[0, -1]]]), 0.0, 2.0, contact_m=1.0, watch_m=2.0)
    assert ap2.contact_s.tolist() == pytest.approx([0.96], abs=1e-12)


def test_closest_approach_and_contact_of_one_segment():
    s, d = segment_closest(np.array([[3.0, 4.0]]), np.array([[-6.0, 0.0]]))
    assert s.tolist() == [0.5] and d.tolist() == [4.0]
    assert np.isnan(first_contact(np.array([[3.0, 4.0]]), np.array([[-6.0, 0.0]]), 3.9))[0]
    assert first_contact(np.array([[0.5, 0.0]]), np.array([[5.0, 0.0]]), 1.0)[0] == 0.0  # touching at the start


def test_the_vertical_flight_never_exceeds_its_climb_rate_or_vertical_acceleration():
    from cosim.models.vehicles import fly_vertical

    rng = np.random.default_rng(3)
    z = np.zeros(50)
    vz = rng.uniform(-2.0, 2.0, 50)
    for _ in range(20):
        cmd = rng.uniform(-10.0, 10.0, 50)
        zs, vs, vz = fly_vertical(z, vz, cmd, 0.05, 4, 2.0, 1.0, 0.2)
        assert np.abs(vs).max() <= 2.0 + 1e-12
        assert np.abs(np.diff(vs, axis=1)).max() <= 1.0 * 0.05 + 1e-12
        # trapezoid: the altitude moves by the mean speed of each step
        assert np.allclose(np.diff(zs, axis=1), 0.5 * (vs[:, 1:] + vs[:, :-1]) * 0.05, atol=1e-12)
        z = zs[:, -1]


def test_vertical_wind_drifts_a_vehicle_holding_its_altitude_by_the_wind_times_the_time():
    from cosim.models.vehicles import fly_vertical

    zs, vs, _ = fly_vertical(np.array([10.0]), np.array([0.0]), np.array([0.0]), 0.05, 200, 2.5, 1.0, 0.0, 0.3)
    assert zs[0, -1] == pytest.approx(10.0 + 0.3 * 10.0, abs=1e-9)
