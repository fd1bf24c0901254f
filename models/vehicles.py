"""Vehicles under the controller: the controller's output is a velocity command, a vehicle with
limits flies it; pure numpy.

Every function works on all agents at once (arrays of shape (n, 2) for velocities, (n,) for
headings and speeds), one physics step ``dt`` at a time. Velocities are ground velocities; the
vehicle flies its command relative to the air, so a wind ``w`` adds to what it achieves (the
controller sees the drift and must fight it).

- ``multirotor``: the air velocity tracks the command through a first-order lag of
  ``response_time_s`` (0: at once), its change limited to ``max_accel_mps2`` per second and its
  magnitude to ``max_speed_mps``. A multirotor can hover and reverse.
- ``fixed_wing``: a speed and a heading. The speed tracks the command's magnitude, clipped to
  [``min_speed_mps``, ``max_speed_mps``], at most ``max_accel_mps2``; the heading turns towards the
  command's direction at most at the coordinated-turn rate g tan(bank) / V (turn radius
  V^2 / (g tan(bank))). It cannot hover or reverse: a command behind it is flown as a turn.
- ``point``: not here; the paper's single integrator is the engines' own motion.

Positions integrate the velocity with the trapezoid rule over each step (exact when the
acceleration is constant over the step, as the multirotor's is; the fixed wing's arc is taken
as its chord at the mean heading, good to V dt (omega dt)^2 / 24).

Also: the Ornstein-Uhlenbeck gust (``gust_step``) and the rotary-wing propulsion power of Zeng,
Xu and Zhang (2019), ``rotary_wing_power``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Envelope", "VehicleState", "step_multirotor", "step_fixed_wing", "fly", "step_vertical", "fly_vertical",
           "gust_step",
           "rotary_wing_power", "RotaryWing", "G_MPS2"]

G_MPS2 = 9.80665


@dataclass(frozen=True)
class Envelope:
    """What a vehicle can do (SI units). ``max_bank_deg`` and ``min_speed_mps`` are the fixed
    wing's."""

    model: str
    max_speed_mps: float
    max_accel_mps2: float
    response_time_s: float = 0.0
    min_speed_mps: float = 0.0
    max_bank_deg: float = 45.0

    @property
    def max_turn_rate(self):
        """The fixed wing's coordinated-turn rate at speed V: g tan(bank) / V (rad/s), as a function."""
        k = G_MPS2 * np.tan(np.radians(self.max_bank_deg))
        return lambda v: k / np.maximum(v, 1e-9)


@dataclass
class VehicleState:
    """Positions (n, 2), ground velocities (n, 2), air velocities (n, 2) and, for the fixed wing,
    headings (n,) in radians."""

    q: np.ndarray
    v: np.ndarray
    v_air: np.ndarray
    heading: np.ndarray


def _clip_norm(x: np.ndarray, limit: float) -> np.ndarray:
    n = np.hypot(x[:, 0], x[:, 1])
    scale = np.where(n > limit, limit / np.maximum(n, 1e-300), 1.0)
    return x * scale[:, None]


def step_multirotor(v_air: np.ndarray, cmd: np.ndarray, dt: float, env: Envelope) -> np.ndarray:
    """The air velocity after one step: towards the command (within the speed limit) through the
    lag, with an acceleration of at most max_accel_mps2."""
    target = _clip_norm(cmd, env.max_speed_mps)
    gain = 1.0 if env.response_time_s <= 0 else min(1.0, dt / env.response_time_s)
    want = (target - v_air) * gain / dt  # the acceleration the lag asks for
    return _clip_norm(v_air + _clip_norm(want, env.max_accel_mps2) * dt, env.max_speed_mps)


def step_fixed_wing(speed: np.ndarray, heading: np.ndarray, cmd: np.ndarray, dt: float,
                    env: Envelope) -> tuple[np.ndarray, np.ndarray]:
    """(speed, heading) after one step: the speed towards the command's magnitude within
    [min, max] and the acceleration limit, the heading towards the command's direction at most at
    the coordinated-turn rate of the larger of the two speeds (so the flown radius, mean speed /
    turn rate, is never below V^2 / (g tan(bank)) at the step's mean speed)."""
    mag = np.hypot(cmd[:, 0], cmd[:, 1])
    want_v = np.clip(mag, env.min_speed_mps, env.max_speed_mps)
    gain = 1.0 if env.response_time_s <= 0 else min(1.0, dt / env.response_time_s)
    dv = np.clip((want_v - speed) * gain, -env.max_accel_mps2 * dt, env.max_accel_mps2 * dt)
    speed2 = np.clip(speed + dv, env.min_speed_mps, env.max_speed_mps)
    want_h = np.where(mag <= 1e-12, heading, np.arctan2(cmd[:, 1], cmd[:, 0]))  # none asked: hold it
    err = (want_h - heading + np.pi) % (2 * np.pi) - np.pi
    turn = env.max_turn_rate(np.maximum(speed, speed2)) * dt
    return speed2, heading + np.clip(err * gain, -turn, turn)


def fly(state: VehicleState, cmd: np.ndarray, dt: float, steps: int, env: Envelope,
        wind: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, VehicleState]:
    """Fly ``steps`` physics steps of ``dt`` under a constant command (air-relative velocities, (n,
    2)); ``wind``: (steps + 1, n, 2) ground velocity of the air at the steps' boundaries, or None.

    Returns (positions (n, steps + 1, 2) at the steps' boundaries, ground velocities (n, steps + 1,
    2) there, the state at the end)."""
    n = len(state.q)
    ws = np.zeros((steps + 1, n, 2)) if wind is None else np.asarray(wind, float)
    qs = np.empty((n, steps + 1, 2))
    vs = np.empty((n, steps + 1, 2))
    q, v_air, hd = state.q.copy(), state.v_air.copy(), state.heading.copy()
    qs[:, 0], vs[:, 0] = q, v_air + ws[0]
    for k in range(steps):
        if env.model == "fixed_wing":
            speed = np.hypot(v_air[:, 0], v_air[:, 1])
            speed2, hd2 = step_fixed_wing(speed, hd, cmd, dt, env)
            mid, sbar = 0.5 * (hd + hd2), 0.5 * (speed + speed2)
            v_air2 = np.stack([speed2 * np.cos(hd2), speed2 * np.sin(hd2)], -1)
            q = q + (np.stack([sbar * np.cos(mid), sbar * np.sin(mid)], -1) + 0.5 * (ws[k] + ws[k + 1])) * dt
            hd = hd2
        else:
            v_air2 = step_multirotor(v_air, cmd, dt, env)
            q = q + 0.5 * ((v_air + ws[k]) + (v_air2 + ws[k + 1])) * dt
        v_air = v_air2
        qs[:, k + 1], vs[:, k + 1] = q, v_air + ws[k + 1]
    return qs, vs, VehicleState(q, vs[:, -1].copy(), v_air, hd)


def step_vertical(vz: np.ndarray, cmd: np.ndarray, dt: float, max_climb: float, max_vaccel: float,
                  response_time_s: float = 0.0) -> np.ndarray:
    """The vertical air speed after one step (both vehicle models, ``controller.dimensions = 3``):
    towards the commanded climb rate (within +-max_climb) through the lag, its change at most
    max_vaccel per second (ArduCopter limits the vertical apart from the horizontal: WPNAV_SPEED_UP,
    WPNAV_ACCEL_Z)."""
    target = np.clip(cmd, -max_climb, max_climb)
    gain = 1.0 if response_time_s <= 0 else min(1.0, dt / response_time_s)
    want = np.clip((target - vz) * gain, -max_vaccel * dt, max_vaccel * dt)
    return np.clip(vz + want, -max_climb, max_climb)


def fly_vertical(z: np.ndarray, vz: np.ndarray, cmd: np.ndarray, dt: float, steps: int, max_climb: float,
                 max_vaccel: float, response_time_s: float = 0.0, wind_z: float = 0.0):
    """Fly ``steps`` vertical physics steps under the constant climb command ``cmd`` (n,): returns
    (altitudes (n, steps + 1), vertical ground speeds (n, steps + 1), the air's vertical speed at
    the end). Trapezoid rule, as ``fly``."""
    n = len(z)
    zs, vs = np.empty((n, steps + 1)), np.empty((n, steps + 1))
    zs[:, 0], vs[:, 0] = z, vz + wind_z
    for k in range(steps):
        vz2 = step_vertical(vz, cmd, dt, max_climb, max_vaccel, response_time_s)
        z = z + (0.5 * (vz + vz2) + wind_z) * dt
        vz = vz2
        zs[:, k + 1], vs[:, k + 1] = z, vz + wind_z
    return zs, vs, vz


def gust_step(g: np.ndarray, dt: float, sigma_mps: float, tau_s: float, normal: np.ndarray) -> np.ndarray:
    """One exact step of an Ornstein-Uhlenbeck gust per agent (stationary standard deviation
    sigma, correlation time tau): g' = g e^{-dt/tau} + sigma sqrt(1 - e^{-2 dt/tau}) N(0, 1)."""
    a = np.exp(-dt / tau_s)
    return g * a + sigma_mps * np.sqrt(1.0 - a * a) * normal


@dataclass(frozen=True)
class RotaryWing:
    """The parameters of the rotary-wing propulsion power of Zeng, Xu and Zhang (2019, "Energy
    minimization for wireless communication with rotary-wing UAV", IEEE Trans. Wireless Commun.
    18(4), Table I): blade profile power P0 and induced power Pi in hover (W), tip speed U_tip
    (m/s), mean induced velocity in hover v0 (m/s), fuselage drag ratio d0, air density rho
    (kg/m^3), rotor solidity s and rotor disc area A (m^2)."""

    P0_w: float = 79.8563
    Pi_w: float = 88.6279
    U_tip_mps: float = 120.0
    v0_mps: float = 4.03
    d0: float = 0.6
    rho_kgpm3: float = 1.225
    s: float = 0.05
    A_m2: float = 0.503


def rotary_wing_power(v: np.ndarray, p: RotaryWing = RotaryWing()) -> np.ndarray:
    """P(V) in W at horizontal airspeed V (m/s), eq. (12) of Zeng, Xu and Zhang (2019):
    P0 (1 + 3 V^2 / U_tip^2) + Pi (sqrt(1 + V^4 / (4 v0^4)) - V^2 / (2 v0^2))^(1/2)
    + d0 rho s A V^3 / 2. P(0) = P0 + Pi (hover)."""
    v = np.asarray(v, float)
    blade = p.P0_w * (1.0 + 3.0 * v**2 / p.U_tip_mps**2)
    induced = p.Pi_w * np.sqrt(np.sqrt(1.0 + v**4 / (4.0 * p.v0_mps**4)) - v**2 / (2.0 * p.v0_mps**2))
    parasite = 0.5 * p.d0 * p.rho_kgpm3 * p.s * p.A_m2 * v**3
    return blade + induced + parasite
