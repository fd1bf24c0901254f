"""The physical side of an experiment config: the vehicle under the controller, what happens when
bodies touch, the wind and the energy on board (docs/config.md has every key; docs/model.md the
models and the source of every default)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from cosim.config.base import Point, Point3, _Section

__all__ = ["VEHICLE_DEFAULTS", "VehicleConfig", "CollisionConfig", "WindConfig", "EnergyConfig"]


#: each vehicle model's envelope when its keys are not set, with the source of each value
#: (docs/model.md): ArduCopter's AC_WPNav defaults (WPNAV_SPEED 1000 cm/s, WPNAV_ACCEL 250 cm/s^2,
#: WPNAV_SPEED_UP 250 cm/s, WPNAV_ACCEL_Z 100 cm/s^2) for the multirotor; ArduPlane's (AIRSPEED_MIN 9 m/s, AIRSPEED_MAX
#: 22 m/s, ROLL_LIMIT_DEG 45) for the fixed wing
VEHICLE_DEFAULTS = {
    "multirotor": {"max_speed_mps": 10.0, "max_accel_mps2": 2.5, "max_climb_mps": 2.5, "response_time_s": 0.2,
                   "min_speed_mps": 0.0, "max_bank_deg": 45.0, "max_vertical_accel_mps2": 1.0},
    "fixed_wing": {"max_speed_mps": 22.0, "max_accel_mps2": 2.5, "max_climb_mps": 2.5, "response_time_s": 0.5,
                   "min_speed_mps": 9.0, "max_bank_deg": 45.0, "max_vertical_accel_mps2": 1.0},
}


class VehicleConfig(_Section):
    """What flies the controller's command. ``point``: the paper's single integrator (a position
    moved by the controller's step once per control period, no limits); ``multirotor`` and
    ``fixed_wing``: the command is a velocity the vehicle tracks within its envelope on the
    physics step (cosim.models.vehicles). An envelope key left out takes the model's default."""

    model: Literal["point", "multirotor", "fixed_wing"] = Field(
        "point", description="point (the paper's model), multirotor or fixed_wing")
    max_speed_mps: float | None = Field(None, gt=0, description="largest airspeed (m/s; multirotor 10, fixed wing 22)")
    max_accel_mps2: float | None = Field(None, gt=0, description="largest acceleration (m/s^2; 2.5)")
    max_climb_mps: float | None = Field(None, gt=0, description="largest climb or descent rate (m/s; 2.5; "
                                         "controller.dimensions = 3)")
    max_vertical_accel_mps2: float | None = Field(
        None, gt=0, description="largest vertical acceleration (m/s^2; 1.0; controller.dimensions = 3)")
    response_time_s: float | None = Field(
        None, ge=0, description="first-order lag of the velocity behind the command (s; 0: none; multirotor 0.2, "
        "fixed wing 0.5)")
    min_speed_mps: float | None = Field(None, ge=0, description="fixed wing: smallest airspeed (m/s; 9)")
    max_bank_deg: float | None = Field(
        None, gt=0, lt=90, description="fixed wing: largest bank angle (deg; 45): turn radius V^2 / (g tan(bank))")
    body_radius_m: float = Field(0.5, ge=0, description="radius of each agent's body (m): two bodies touch at twice it")

    def envelope(self) -> dict:
        """Every envelope key with its value (the model's default where not set)."""
        base = VEHICLE_DEFAULTS.get(self.model, VEHICLE_DEFAULTS["multirotor"])
        return {k: (getattr(self, k) if getattr(self, k) is not None else v) for k, v in base.items()}

    @model_validator(mode="after")
    def _speeds(self):
        if self.model == "fixed_wing":
            e = self.envelope()
            if e["min_speed_mps"] >= e["max_speed_mps"]:
                raise ValueError(f"min_speed_mps: must be below max_speed_mps ({e['max_speed_mps']:g}), got "
                                 f"{e['min_speed_mps']:g}")
        return self


class CollisionConfig(_Section):
    """What happens when two bodies overlap (found between physics steps, at the closest approach of
    their straight segments)."""

    response: Literal["record", "crash"] = Field(
        "record", description="record: a collision event, both fly on; crash: both stop moving and transmitting "
        "from the contact on, and count as lost")
    near_miss_m: float = Field(2.0, ge=0, description="a pair closer than this (centre to centre) without touching "
                               "is a near miss (m)")


class WindConfig(_Section):
    """The air's ground velocity: a steady wind plus an Ornstein-Uhlenbeck gust per agent, drawn from
    the run's seed. The vehicle flies its command relative to the air (the point model is not
    blown)."""

    velocity_mps: Point | Point3 = Field(
        (0.0, 0.0), description="steady wind [vx, vy] or [vx, vy, vz] (m/s; vz moves altitude only with "
        "controller.dimensions = 3: in 2 the altitude is held)")
    gust_sigma_mps: float = Field(0.0, ge=0, description="standard deviation of each gust component (m/s; 0: none)")
    gust_time_s: float = Field(2.0, gt=0, description="correlation time of the gust (s)")


class EnergyConfig(_Section):
    """Energy on board: the rotary-wing propulsion power P(V) of Zeng, Xu and Zhang (2019) over the
    flown airspeed, plus an energy per transmitted bit; a battery whose reserve ends the flight."""

    model: Literal["none", "rotary_wing"] = Field("none", description="none, or rotary_wing (agents.parquet energy_j)")
    blade_profile_w: float = Field(79.8563, gt=0, description="P0, blade profile power in hover (W)")
    induced_w: float = Field(88.6279, gt=0, description="Pi, induced power in hover (W)")
    tip_speed_mps: float = Field(120.0, gt=0, description="U_tip, rotor blade tip speed (m/s)")
    induced_velocity_mps: float = Field(4.03, gt=0, description="v0, mean rotor induced velocity in hover (m/s)")
    fuselage_drag_ratio: float = Field(0.6, ge=0, description="d0, fuselage drag ratio")
    air_density_kgpm3: float = Field(1.225, gt=0, description="rho, air density (kg/m^3)")
    rotor_solidity: float = Field(0.05, gt=0, description="s, rotor solidity")
    rotor_area_m2: float = Field(0.503, gt=0, description="A, rotor disc area (m^2)")
    j_per_bit: float = Field(0.0, ge=0, description="energy per transmitted bit (J)")
    battery_j: float | None = Field(None, gt=0, description="battery energy at the start (J; none: unlimited)")
    reserve_j: float = Field(0.0, ge=0, description="at this energy left the agent lands: it stops moving and "
                             "transmitting (a battery_reserve event)")
