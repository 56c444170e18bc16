"""Parameters of the software vehicle model (the truth side of the simulation).

Every class is a frozen dataclass whose fields use only the types a generic YAML ->
dataclass builder understands (``float``, ``int``, ``bool``, ``str``, ``tuple[float, ...]``,
``tuple[float, float, float]``, str-Enums, nested frozen dataclasses, ``X | None``). Units are
in the field names; degrees appear only in ``*_deg`` fields (files meant for people), the
physics converts them once. Each field declares what it accepts (:mod:`sitl.validation`);
``__post_init__`` checks them, then the cross-field rules, raising ``ValueError("field: reason")``.

The defaults represent the paper's setup (Section VI): two Parrot Bebop 2 (0.5 kg each),
an aluminium bar of 1.45 m and 0.155 kg, cables of 0.8 m. The two default vehicles differ a
little (thrust scale, drag, attitude bandwidth), as two real vehicles do.

Calibration of the Bebop-like defaults against the paper's identified model
(``u = A x_dd + B x_d`` per axis, ``u_theta = pitch / max_tilt``, ``u_z = climb / max_climb``):

* ``a1 = 1 / (g * max_tilt)``: max tilt 15 deg = 0.2618 rad gives 0.389 (paper 0.39).
* ``b1 / a1 = drag_x / mass``: 0.21 / 0.39 * 0.5 kg = 0.27 N/(m/s) (paper b1 = 0.21);
  ``b2 = 0.20`` gives ``drag_y`` = 0.255 N/(m/s).
* ``a3 = tau_z / max_climb``: 0.25 s / 1 m/s; ``b3 = 1 / max_climb`` = 1.0 (paper 1.01).

A least-squares identification on the simulator itself (``sitl.identification``) checks these;
the attitude lag (about 0.15 s) biases the identified ``a1``, ``a2`` upward by about
``drag/mass * lag`` (~8 %), see that module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

from .validation import choice, flag, instance, nested, non_negative, number, positive, validate_fields, vector

GRAVITY_M_S2 = 9.81
"""Gravity [m/s^2]; same value as the control core (``groundstation.core.types``)."""


class AutopilotKind(str, Enum):
    """What the vehicle's own autopilot takes besides roll/pitch/yaw (values as in the core)."""

    CLIMB_RATE = "climb_rate"
    """Bebop-like: attitude + climb rate [m/s]; an internal PI loop holds the rate against load."""
    THRUST = "thrust"
    """PX4-like OFFBOARD attitude setpoint: attitude + normalized collective thrust [0, 1]."""


@dataclass(frozen=True)
class DragPlateParams:
    """A flat foam plate mounted on top of a vehicle (the paper's task 3: 25 x 25 cm).

    Model (documented choice):

    * mass: ``mass_kg`` is added to the vehicle's translational mass. The autopilot does not
      know it (its hover feed-forward uses the vehicle's own mass); its integrator carries it.
    * drag: quadratic pressure drag ``F = -1/2 rho Cd A |v_n| v_n`` against the velocity of the
      vehicle relative to the air (wind and gusts included).

      - ``normal_body is None`` (default): direction-independent bluff-body drag, ``v_n`` is the
        whole relative velocity. It stands for a plate whose attitude to the flow is not known
        (the paper does not give the mounting); it is the upper bound of a flat plate's drag.
      - ``normal_body = (nx, ny, nz)``: a flat plate with that unit normal in the body FLU frame
        (e.g. ``(1, 0, 0)`` a plate standing upright facing forward, ``(0, 0, 1)`` a plate lying
        flat). Only the normal component of the relative velocity makes pressure drag, so a
        plate meets an edge-on flow with no drag (skin friction is neglected).

      The force acts at the vehicle's centre of mass; its moment is absorbed by the attitude
      loop (not modelled).
    * inflow blockage: a plate lying flat over the rotors obstructs their inflow; the thrust the
      rotors produce is multiplied by ``1 - thrust_loss`` (0 = none). A plate well above the
      rotor plane costs a few per cent; the paper's vehicles flew with theirs, so keep it small.

    Attributes:
        area_m2: plate area [m^2] (25 x 25 cm = 0.0625).
        drag_coefficient: pressure-drag coefficient (square flat plate normal to flow: ~1.2).
        mass_kg: plate mass [kg] (the paper: 275 g of plates + bar -> 60 g per plate).
        normal_body: unit plate normal in body FLU, or None for direction-independent drag.
        thrust_loss: fraction of rotor thrust lost to inflow blockage, in [0, 0.5].
    """

    area_m2: float = non_negative(0.0625)
    drag_coefficient: float = non_negative(1.2)
    mass_kg: float = non_negative(0.06)
    normal_body: tuple[float, float, float] | None = vector(None, optional=True)
    thrust_loss: float = number(0.0, ge=0.0, le=0.5)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.normal_body is not None:
            n = math.sqrt(sum(x * x for x in self.normal_body))
            if abs(n - 1.0) > 1e-6:
                raise ValueError(f"normal_body: must be a unit vector, |n| = {n:.6f}")


@dataclass(frozen=True)
class QuadrotorParams:
    """One quadrotor with its own autopilot's inner loops.

    Translational rigid body (thrust along body z of the achieved attitude, linear drag),
    attitude as the closed-loop response of the vehicle's attitude controller:

    * roll, pitch: second order, ``phi_dd = wn^2 (phi_sp - phi) - 2 zeta wn phi_d``; its
      low-frequency lag is ``2 zeta / wn`` (0.147 s with the defaults, the ~0.15 s effective
      lag of docs/design.md section 7). Setpoints are clamped to ``max_tilt_deg`` per axis and the
      combined tilt ``acos(cos(roll) cos(pitch))`` is scaled back to ``max_tilt_deg``.
    * yaw: first order with ``yaw_time_constant_s``.
    * thrust: first-order motor lag ``thrust_time_constant_s`` towards the commanded thrust;
      produced thrust = ``thrust_scale * max_thrust_n * command`` with ``command`` in [0, 1]
      (linear: normalized thrust is taken to be proportional to force, as PX4 does with
      ``THR_MDL_FAC = 0``). ``thrust_scale`` < 1 models a weaker vehicle: the autopilot does not
      know it.
    * autopilot ``THRUST`` (PX4-like): the setpoint's normalized thrust is the command, no tilt
      compensation. Hover command = ``m g / (thrust_scale * max_thrust_n)``.
    * autopilot ``CLIMB_RATE`` (Bebop-like), run at the physics rate: a first-order reference
      model ``vz_ref_dot = (vz_sp - vz_ref) / climb_rate_time_constant_s`` (vz_sp clamped to
      +-``max_climb_rate_m_s``), and a PI on ``vz_ref - vz`` with feed-forward:
      ``a = vz_ref_dot + kp (vz_ref - vz) + integral``,
      ``thrust = mass_kg (g + a) / (cos(roll) cos(pitch))``. The hover feed-forward uses the
      vehicle's OWN mass only; the integral (limited to +-``climb_rate_integral_limit_m_s2``,
      with anti-windup at thrust saturation) carries the payload, as the real autopilot must
      for the paper's task 5. Without load the climb rate follows a first-order lag of
      ``climb_rate_time_constant_s`` (the paper's ``tau_z``).

    Attributes (units in names; body frame FLU):
        mass_kg: vehicle mass [kg].
        autopilot: climb-rate (Bebop-like) or thrust (PX4-like) setpoints.
        max_tilt_deg: roll/pitch setpoint limit [deg]; the paper's normalization u = 1.
        attitude_natural_frequency_rad_s, attitude_damping_ratio: roll/pitch response.
        yaw_time_constant_s: yaw response time constant [s].
        max_thrust_n: nominal maximum collective thrust [N] (scaled by thrust_scale).
        thrust_time_constant_s: motor/thrust first-order lag [s].
        thrust_scale: actual / nominal thrust (vehicle differences, battery, props).
        drag_coefficients_n_s_m: linear drag per body axis [N/(m/s)], against air-relative velocity.
        max_climb_rate_m_s: climb-rate setpoint limit [m/s]; the paper's u_z = 1.
        climb_rate_time_constant_s: reference-model time constant of the climb-rate loop [s].
        climb_rate_kp_1_s: proportional gain of the vertical-speed loop [1/s].
        climb_rate_ki_1_s2: integral gain of the vertical-speed loop [1/s^2].
        climb_rate_integral_limit_m_s2: limit of the integral term [m/s^2].
        collision_radius_m: radius of the sphere that must not touch the other vehicle's [m].
        crash_impact_speed_m_s: vertical speed at touchdown above which the landing is a crash.
        crash_tilt_deg: tilt beyond which the vehicle is lost [deg].
        drag_plate: a plate mounted at start (None: none); see also ``World.set_drag_plates``.
    """

    mass_kg: float = positive(0.5)
    autopilot: AutopilotKind = choice(AutopilotKind, AutopilotKind.CLIMB_RATE)
    max_tilt_deg: float = number(15.0, ge=1.0, le=45.0)
    attitude_natural_frequency_rad_s: float = positive(9.5)
    attitude_damping_ratio: float = positive(0.7)
    yaw_time_constant_s: float = positive(0.25)
    max_thrust_n: float = positive(11.0)
    thrust_time_constant_s: float = positive(0.03)
    thrust_scale: float = positive(1.0)
    drag_coefficients_n_s_m: tuple[float, float, float] = vector((0.27, 0.255, 0.10), ge=0.0)
    max_climb_rate_m_s: float = positive(1.0)
    climb_rate_time_constant_s: float = positive(0.25)
    climb_rate_kp_1_s: float = non_negative(8.0)
    climb_rate_ki_1_s2: float = non_negative(16.0)
    climb_rate_integral_limit_m_s2: float = non_negative(10.0)
    collision_radius_m: float = positive(0.2)
    crash_impact_speed_m_s: float = positive(1.5)
    crash_tilt_deg: float = number(60.0)
    drag_plate: DragPlateParams | None = instance(DragPlateParams, None, optional=True)

    def __post_init__(self) -> None:
        validate_fields(self)
        if not self.max_tilt_deg < self.crash_tilt_deg <= 180.0:
            raise ValueError(f"crash_tilt_deg: must be in (max_tilt_deg, 180], got {self.crash_tilt_deg!r}")
        if self.max_thrust_n * self.thrust_scale <= self.mass_kg * GRAVITY_M_S2:
            raise ValueError(
                "max_thrust_n: thrust_scale * max_thrust_n must exceed the vehicle's weight "
                f"({self.max_thrust_n * self.thrust_scale:.3f} N <= {self.mass_kg * GRAVITY_M_S2:.3f} N)"
            )

    @property
    def hover_thrust(self) -> float:
        """Normalized thrust command that holds the vehicle alone (no payload, no plate)."""
        return self.mass_kg * GRAVITY_M_S2 / (self.thrust_scale * self.max_thrust_n)


@dataclass(frozen=True)
class BarParams:
    """The payload: a rigid slender bar (aluminium tube), cables attached at its two ends.

    Attributes:
        length_m: distance between the cable attachments (the bar ends) [m].
        mass_kg: mass of the bar alone, uniform along its length [kg].
        radius_m: outer radius [m]; the bar rests on the floor with its axis at this height.
        drag_coefficient: cross-flow drag coefficient of the cylinder (applied to the velocity
            component normal to the bar, on the frontal area 2 r L, at the centre of mass).
    """

    length_m: float = positive(1.45)
    mass_kg: float = positive(0.155)
    radius_m: float = positive(0.006)
    drag_coefficient: float = non_negative(1.2)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.radius_m > 0.1 * self.length_m:
            raise ValueError(f"radius_m: a slender bar needs radius <= length / 10, got {self.radius_m!r}")


@dataclass(frozen=True)
class CableParams:
    """Both cables: massless, tension only, stiff but finite.

    Tension ``T = stiffness * (d - length) + damping * d_dot`` when the distance ``d`` between
    the vehicle's centre of mass and the bar end exceeds the rest length, clipped at 0 (a cable
    only pulls); 0 when slack. With the defaults the static stretch under the task-5 load is
    about 1.5 mm (0.2 %): the stiffness is that of a thin polymer cord (EA ~ 1.6 kN), not of
    a steel wire, and keeps the stiffest mode (~36 Hz, bar end on one cable) well inside what
    a 1 kHz symplectic step integrates accurately.

    Attributes:
        length_m: rest length [m] (0.8 m for tasks 1-4, 1.15 m for task 5).
        stiffness_n_m: axial stiffness of one cable [N/m].
        damping_n_s_m: axial damping of one cable [N s/m] (only while taut).
        max_tension_n: tension at which the cable or its attachment fails (a crash).
    """

    length_m: float = positive(0.8)
    stiffness_n_m: float = positive(2000.0)
    damping_n_s_m: float = non_negative(1.0)
    max_tension_n: float = positive(60.0)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class EnvironmentParams:
    """Gravity, air, wind and floor.

    Wind is uniform in space: a constant ``wind_velocity_m_s`` plus gusts, each component an
    Ornstein-Uhlenbeck process with standard deviation ``gust_std_m_s`` and correlation time
    ``gust_correlation_time_s`` (exact discretization, seeded). It acts through drag only.

    The floor is the plane z = 0. Vehicles meet it as an inelastic unilateral constraint (the
    centre of mass stays at z >= 0; touchdown removes the vertical speed) with regularized
    Coulomb friction. The bar meets it at its two ends with a penalty contact (spring-damper
    on the penetration of the bar's surface, ``ground_*``) and the same friction.

    Attributes:
        gravity_m_s2: gravity [m/s^2].
        air_density_kg_m3: air density for quadratic drag (plates, bar) [kg/m^3].
        wind_velocity_m_s: constant wind [m/s; world ENU].
        gust_std_m_s: gust standard deviation per axis [m/s].
        gust_correlation_time_s: gust correlation time [s].
        ground_enabled: False removes the floor (for energy checks).
        ground_stiffness_n_m, ground_damping_n_s_m: bar-end contact spring and damper.
        ground_friction_coefficient: Coulomb friction coefficient (vehicles and bar).
        ground_friction_damping_n_s_m: slope of the regularized friction at low sliding speed
            [N s/m]; friction = -min(this * |v|, mu N) along the sliding direction.
    """

    gravity_m_s2: float = positive(GRAVITY_M_S2)
    air_density_kg_m3: float = non_negative(1.2)
    wind_velocity_m_s: tuple[float, float, float] = vector((0.0, 0.0, 0.0))
    gust_std_m_s: float = non_negative(0.0)
    gust_correlation_time_s: float = positive(2.0)
    ground_enabled: bool = flag(True)
    ground_stiffness_n_m: float = positive(5000.0)
    ground_damping_n_s_m: float = non_negative(20.0)
    ground_friction_coefficient: float = non_negative(0.5)
    ground_friction_damping_n_s_m: float = non_negative(20.0)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class RoomParams:
    """The room a simulated flight happens in: walls and a ceiling that end it when touched.

    The floor is the physics' own plane z = 0 (:class:`EnvironmentParams`): vehicles and bar meet
    it through contact, and a hard landing is a ground impact; the room adds what the floor does
    not. A vehicle touches a wall or the ceiling when its centre comes within its
    ``collision_radius_m`` of it (the sphere of frame and propellers that also decides vehicle
    collisions), the bar when one of its ends comes within the bar's radius. ``World(room=None)``
    is an open world (no walls), as the physics tests want it; ``groundstation sim`` always passes
    the room of the flight setup's ``limits``.

    Attributes:
        x_m, y_m: (min, max) positions of the walls [m; world ENU].
        ceiling_z_m: height of the ceiling above the floor [m; world z].
    """

    x_m: tuple[float, float] = vector((-3.0, 3.0), length=2)
    y_m: tuple[float, float] = vector((-3.0, 3.0), length=2)
    ceiling_z_m: float = positive(3.0)

    def __post_init__(self) -> None:
        validate_fields(self)
        for name in ("x_m", "y_m"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"{name}: (min, max) with min < max, got {(lo, hi)!r}")


BEBOP_VEHICLE_0 = QuadrotorParams()
"""Bebop-like vehicle 0 (the paper's vehicle 1): nominal thrust, drag, attitude bandwidth."""

BEBOP_VEHICLE_1 = QuadrotorParams(
    thrust_scale=0.97,
    drag_coefficients_n_s_m=(0.28, 0.265, 0.105),
    attitude_natural_frequency_rad_s=9.0,
    attitude_damping_ratio=0.72,
)
"""Bebop-like vehicle 1: 3 % less thrust, ~4 % more drag, a slightly slower attitude loop."""


def px4_like(vehicle: QuadrotorParams) -> QuadrotorParams:
    """The same airframe flown by a PX4-like autopilot (attitude + collective thrust)."""
    return replace(vehicle, autopilot=AutopilotKind.THRUST)


@dataclass(frozen=True)
class WorldParams:
    """Everything the physics world needs.

    Attributes:
        vehicles: (vehicle 0, vehicle 1); vehicle 0 is the paper's vehicle 1.
        bar: the payload bar.
        cables: both cables (same length and material).
        environment: gravity, air, wind, floor.
        physics_rate_hz: fixed integration rate [Hz]; time is ``tick / physics_rate_hz``.
    """

    vehicles: tuple[QuadrotorParams, QuadrotorParams] = (BEBOP_VEHICLE_0, BEBOP_VEHICLE_1)
    bar: BarParams = nested(BarParams)
    cables: CableParams = nested(CableParams)
    environment: EnvironmentParams = nested(EnvironmentParams)
    physics_rate_hz: float = positive(1000.0)

    def __post_init__(self) -> None:
        if (
            not isinstance(self.vehicles, tuple)
            or len(self.vehicles) != 2
            or not all(isinstance(v, QuadrotorParams) for v in self.vehicles)
        ):
            raise ValueError("vehicles: must be a tuple of exactly two QuadrotorParams")
        validate_fields(self)
        dt = 1.0 / self.physics_rate_hz
        # Stiffest modes: a bar end on one cable or on the floor (effective mass m/4 of a
        # uniform bar; added point masses only make it heavier). A symplectic Euler step is
        # stable below omega*dt = 2 and accurate (period error < 1 %) below about 0.5; an
        # explicit damper is stable below c*dt/m = 2.
        m_end = self.bar.mass_kg / 4.0
        env = self.environment
        omega_dt = (
            max(
                math.sqrt(self.cables.stiffness_n_m / m_end),
                math.sqrt(env.ground_stiffness_n_m / m_end),
            )
            * dt
        )
        damping_dt = (
            max(self.cables.damping_n_s_m, env.ground_damping_n_s_m, env.ground_friction_damping_n_s_m) * dt / m_end
        )
        if omega_dt > 0.5 or damping_dt > 1.0:
            raise ValueError(
                f"physics_rate_hz: {self.physics_rate_hz:g} Hz is too low for the cable/ground "
                f"stiffness and damping (omega*dt = {omega_dt:.2f} > 0.5 or c*dt/m = "
                f"{damping_dt:.2f} > 1); raise the rate or soften the contact"
            )
