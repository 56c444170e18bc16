"""The physics world: two quadrotors, two cables, one bar, the floor and the wind.

Frames and conventions (docs/architecture.md): world ENU (z up), body FLU, SI units,
``R = Rz(yaw) Ry(pitch) Rx(roll)`` body -> world, quaternions ``(w, x, y, z)``. Vehicle 0 is
the paper's vehicle 1 (the formation origin).

Layout at start: the bar rests on the floor (its axis at z = radius) centred at
``bar_centre_m`` with yaw ``bar_yaw_rad``; its axis ``a = (cos yaw, sin yaw, 0)`` points from
end 0 to end 1. Vehicle 0 sits on the floor (centre of mass at z = 0) at the horizontal
position of end 0, ``centre - (L/2) a``, vehicle 1 at that of end 1, ``centre + (L/2) a``;
cables slack, motors off.
Positions along the bar (point masses, ``com_offset_m``) are measured from the geometric
centre, positive towards vehicle 0's end.

Models (parameters in :mod:`sitl.params`):

* vehicles: translational rigid bodies. The autopilot's attitude loop is a second-order
  response of roll/pitch to their setpoints, yaw first order; thrust acts along the body z axis
  of the achieved attitude, follows its command with a first-order motor lag and is limited;
  linear drag per body axis against the air-relative velocity; optional drag plate. Climb-rate
  autopilots run their PI vertical-speed loop at the physics rate (see QuadrotorParams).
  While a vehicle rests on the floor its attitude is level.
* cables: massless springs that only pull, attached at the vehicle's centre of mass and at a
  bar end.
* bar: rigid slender body with point masses on its axis; translation of the centre of mass and
  rotation about it (the inertia about any axis normal to the bar is a scalar, the spin about
  the bar's own axis is not modelled and carries no inertia). Cross-flow quadratic drag.
* floor: inelastic constraint with Coulomb friction for vehicles, penalty contact with friction
  at the bar ends.
* wind: constant + Ornstein-Uhlenbeck gusts (seeded), uniform in space.

Integration: fixed step ``dt = 1 / physics_rate_hz``, symplectic (semi-implicit) Euler for the
coupled system: every force from the state at tick k, then velocities, then positions with the
new velocities. It conserves energy of the stiff cable-bar oscillators without drift (the
error oscillates, bounded, of order ``omega dt``); ``WorldParams`` refuses a rate too low for
the stiffness. Time is ``tick * dt`` with an integer tick.

Crashes end the flight: the first one is recorded in :attr:`World.crash`, after which
:meth:`World.step` does nothing (time stops too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .params import AutopilotKind, DragPlateParams, QuadrotorParams, WorldParams
from .rotations import body_rates_from_euler_rates, quat_from_euler

_TAU = 2.0 * math.pi
_PI = math.pi
_DIVERGENCE_CHECK_TICKS = 64
_MAX_POSITION_M = 1.0e4
_MAX_SPEED_M_S = 200.0
_MAX_BAR_RATE_RAD_S = 500.0


@dataclass(frozen=True)
class AttitudeSetpoint:
    """What one autopilot receives (ENU/FLU, the same fields as the core's VehicleCommand).

    Attributes:
        roll_rad, pitch_rad, yaw_rad: desired attitude [rad; ZYX Euler, FLU body in ENU].
        climb_rate_m_s: desired vertical speed [m/s; up] (climb-rate autopilots).
        thrust: normalized collective thrust [0, 1] (thrust autopilots).
    """

    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    climb_rate_m_s: float | None = None
    thrust: float | None = None


@dataclass(frozen=True)
class CrashInfo:
    """Why and when the flight ended.

    Attributes:
        kind: one of ``ground_impact``, ``vehicle_collision``, ``tilt``, ``cable_overload``,
            ``divergence``.
        reason: a sentence for people.
        t_s: simulated time of the crash [s].
        vehicle: the vehicle concerned, if one is (None for the pair or the payload).
    """

    kind: str
    reason: str
    t_s: float
    vehicle: int | None = None


@dataclass(frozen=True)
class VehicleSnapshot:
    """Truth state of one vehicle.

    Attributes:
        pos_m: centre of mass [m; world ENU]; vel_m_s [m/s; world ENU].
        quat_wxyz: attitude, body FLU -> world ENU.
        euler_rad: (roll, pitch, yaw) [rad; ZYX].
        omega_rad_s: angular velocity [rad/s; body FLU].
        thrust_n: collective thrust produced now [N].
        thrust_command: normalized motor command [0, 1] (the autopilot's output, or the
            thrust setpoint of a thrust autopilot); produced thrust follows it with the motor lag.
        on_ground: resting on (or touching) the floor.
        motors_on: a setpoint is active (False after ``set_setpoint(i, None)``).
        held: held by the test rig (``World.hold_vehicle``).
        mass_kg: the vehicle's mass including a drag plate [kg].
    """

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    quat_wxyz: np.ndarray
    euler_rad: np.ndarray
    omega_rad_s: np.ndarray
    thrust_n: float
    thrust_command: float
    on_ground: bool
    motors_on: bool
    held: bool
    mass_kg: float


@dataclass(frozen=True)
class BarSnapshot:
    """Truth state of the payload bar (with its point masses).

    Attributes:
        pos_m, vel_m_s: centre of mass [m, m/s; world ENU].
        centre_m: geometric centre of the bar [m; world ENU] (where mocap markers are centred).
        axis: unit vector from end 0 (vehicle 0's) to end 1.
        quat_wxyz: bar frame -> world: x along ``axis``, y horizontal, no roll (a slender bar
            has none to speak of).
        yaw_rad, pitch_rad: the paper's alpha and beta of the bar (pitch > 0 when end 1 is
            higher).
        omega_rad_s: angular velocity [rad/s; world], normal to the axis.
        end_pos_m: (2, 3) positions of end 0 and end 1 (the cable attachments).
        end_vel_m_s: (2, 3) velocities of the ends.
        mass_kg: bar plus point masses [kg].
        inertia_kg_m2: moment of inertia about an axis through the centre of mass normal to the bar.
        com_offset_m: centre of mass along the bar from the geometric centre, + towards end 0.
        ends_on_ground: (end 0, end 1) touching the floor.
    """

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    centre_m: np.ndarray
    axis: np.ndarray
    quat_wxyz: np.ndarray
    yaw_rad: float
    pitch_rad: float
    omega_rad_s: np.ndarray
    end_pos_m: np.ndarray
    end_vel_m_s: np.ndarray
    mass_kg: float
    inertia_kg_m2: float
    com_offset_m: float
    ends_on_ground: tuple[bool, bool]


@dataclass(frozen=True)
class WorldSnapshot:
    """Everything true about the world at one tick (built only when asked).

    Attributes:
        t_s: simulated time [s] = ``tick / physics_rate_hz``.
        tick: integer physics tick.
        vehicles: (vehicle 0, vehicle 1).
        bar: the payload.
        cable_tension_n: (2,) tension of cable 0 and cable 1 [N] at this state.
        cable_taut: stretched beyond the rest length.
        cable_attached: whether each cable is attached.
        payload_mass_kg: bar plus point masses (drag plates are counted with the vehicles).
        wind_m_s: (3,) wind now, constant + gust [m/s; world ENU].
        crash: the crash, if the flight has ended.
    """

    t_s: float
    tick: int
    vehicles: tuple[VehicleSnapshot, VehicleSnapshot]
    bar: BarSnapshot
    cable_tension_n: np.ndarray
    cable_taut: tuple[bool, bool]
    cable_attached: tuple[bool, bool]
    payload_mass_kg: float
    wind_m_s: np.ndarray
    crash: CrashInfo | None


@dataclass(frozen=True)
class Energy:
    """Mechanical energy of the whole world [J] (gravity potential zero at z = 0)."""

    kinetic_j: float
    potential_j: float
    elastic_j: float

    @property
    def total_j(self) -> float:
        return self.kinetic_j + self.potential_j + self.elastic_j


def _finite_number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name}: must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return value


def _vector3(name: str, value: Any) -> tuple[float, float, float]:
    try:
        items = [float(x) for x in value]
    except TypeError:
        raise ValueError(f"{name}: must be 3 numbers, got {value!r}") from None
    if len(items) != 3 or not all(math.isfinite(x) for x in items):
        raise ValueError(f"{name}: must be 3 finite numbers, got {value!r}")
    return items[0], items[1], items[2]


class _Vehicle:
    """One quadrotor's state, inner loops and constants (hot path: plain floats, slots)."""

    __slots__ = (
        # state
        "px", "py", "pz", "vx", "vy", "vz",
        "roll", "pitch", "yaw", "roll_rate", "pitch_rate", "yaw_rate",
        "thrust", "motor_command", "vz_ref", "integral", "on_ground", "armed", "held", "ctilt", "impact_speed",
        # setpoint
        "sp_roll", "sp_pitch", "sp_yaw", "sp_climb", "sp_thrust",
        # constants
        "params", "index", "dt", "g", "ground", "mu", "climb_mode",
        "mass_own", "mass", "dt_over_m", "wn2", "two_zeta_wn", "alpha_yaw", "alpha_thrust",
        "thrust_gain", "ff_over_max", "inv_tau_z", "kp", "ki_dt", "ilim", "max_climb", "max_tilt",
        "dragx", "dragy", "dragz", "plate", "plate_k", "plate_n",
        "cos_crash_tilt", "crash_speed",
    )

    def __init__(self, index: int, params: QuadrotorParams, world: WorldParams, x: float, y: float):
        env = world.environment
        dt = 1.0 / world.physics_rate_hz
        self.params = params
        self.index = index
        self.dt = dt
        self.g = env.gravity_m_s2
        self.ground = env.ground_enabled
        self.mu = env.ground_friction_coefficient
        self.climb_mode = params.autopilot is AutopilotKind.CLIMB_RATE
        self.mass_own = params.mass_kg
        wn = params.attitude_natural_frequency_rad_s
        self.wn2 = wn * wn
        self.two_zeta_wn = 2.0 * params.attitude_damping_ratio * wn
        self.alpha_yaw = 1.0 - math.exp(-dt / params.yaw_time_constant_s)
        self.alpha_thrust = 1.0 - math.exp(-dt / params.thrust_time_constant_s)
        self.ff_over_max = params.mass_kg / params.max_thrust_n
        self.inv_tau_z = 1.0 / params.climb_rate_time_constant_s
        self.kp = params.climb_rate_kp_1_s
        self.ki_dt = params.climb_rate_ki_1_s2 * dt
        self.ilim = params.climb_rate_integral_limit_m_s2
        self.max_climb = params.max_climb_rate_m_s
        self.max_tilt = math.radians(params.max_tilt_deg)
        self.dragx, self.dragy, self.dragz = params.drag_coefficients_n_s_m
        self.cos_crash_tilt = math.cos(math.radians(params.crash_tilt_deg))
        self.crash_speed = params.crash_impact_speed_m_s
        self.configure_plate(params.drag_plate, env.air_density_kg_m3)

        self.px, self.py, self.pz = x, y, 0.0
        self.vx = self.vy = self.vz = 0.0
        self.roll = self.pitch = self.yaw = 0.0
        self.roll_rate = self.pitch_rate = self.yaw_rate = 0.0
        self.thrust = 0.0
        self.motor_command = 0.0
        self.vz_ref = 0.0
        self.integral = 0.0
        self.on_ground = self.ground
        self.armed = False
        self.held = False
        self.ctilt = 1.0
        self.impact_speed = 0.0
        self.sp_roll = self.sp_pitch = self.sp_yaw = 0.0
        self.sp_climb = 0.0
        self.sp_thrust = 0.0

    def configure_plate(self, plate: DragPlateParams | None, air_density: float) -> None:
        """Mount (or remove) a drag plate; the plate moves with the vehicle (momentum kept)."""
        p = self.params
        self.plate = plate
        loss = 0.0
        if plate is None:
            self.mass = p.mass_kg
            self.plate_k = 0.0
            self.plate_n = None
        else:
            self.mass = p.mass_kg + plate.mass_kg
            self.plate_k = 0.5 * air_density * plate.drag_coefficient * plate.area_m2
            self.plate_n = plate.normal_body
            loss = plate.thrust_loss
        self.dt_over_m = self.dt / self.mass
        self.thrust_gain = p.thrust_scale * p.max_thrust_n * (1.0 - loss)

    def set_setpoint(self, sp: Any | None) -> None:
        if sp is None:
            self.armed = False
            self.sp_roll = self.sp_pitch = 0.0
            return
        p = self.params
        roll = _finite_number("roll_rad", sp.roll_rad)
        pitch = _finite_number("pitch_rad", sp.pitch_rad)
        yaw = _finite_number("yaw_rad", sp.yaw_rad)
        lim = self.max_tilt
        roll = max(-lim, min(lim, roll))
        pitch = max(-lim, min(lim, pitch))
        cos_tilt = math.cos(roll) * math.cos(pitch)
        if cos_tilt < math.cos(lim):
            k = lim / math.acos(cos_tilt)
            roll *= k
            pitch *= k
        if self.climb_mode:
            if getattr(sp, "climb_rate_m_s", None) is None:
                raise ValueError(
                    f"climb_rate_m_s: vehicle {self.index} has a climb-rate autopilot, the setpoint has none"
                )
            climb = _finite_number("climb_rate_m_s", sp.climb_rate_m_s)
            self.sp_climb = max(-self.max_climb, min(self.max_climb, climb))
        else:
            if getattr(sp, "thrust", None) is None:
                raise ValueError(f"thrust: vehicle {self.index} has a thrust autopilot, the setpoint has none")
            thrust = _finite_number("thrust", sp.thrust)
            self.sp_thrust = max(0.0, min(1.0, thrust))
        if not self.armed:
            # Arming resets the vertical-speed loop (reference at the current speed).
            self.vz_ref = self.vz
            self.integral = 0.0
        self.sp_roll, self.sp_pitch, self.sp_yaw = roll, pitch, yaw
        self.armed = True

    def forces(self, wx: float, wy: float, wz: float) -> tuple[float, float, float]:
        """Advance the inner loops by one tick; return the non-cable force at tick k [N]."""
        if self.held:
            return 0.0, 0.0, 0.0
        dt = self.dt
        roll = self.roll
        pitch = self.pitch
        if self.on_ground:
            roll = pitch = rr = pr = 0.0
        else:
            wn2 = self.wn2
            c = self.two_zeta_wn
            rr = self.roll_rate
            pr = self.pitch_rate
            rr += dt * (wn2 * (self.sp_roll - roll) - c * rr)
            pr += dt * (wn2 * (self.sp_pitch - pitch) - c * pr)
            roll += dt * rr
            pitch += dt * pr
        self.roll = roll
        self.pitch = pitch
        self.roll_rate = rr
        self.pitch_rate = pr
        yaw = self.yaw
        e = self.sp_yaw - yaw
        if e > _PI or e < -_PI:
            e = (e + _PI) % _TAU - _PI
        dyaw = self.alpha_yaw * e
        yaw += dyaw
        if yaw > _PI:
            yaw -= _TAU
        elif yaw < -_PI:
            yaw += _TAU
        self.yaw = yaw
        self.yaw_rate = dyaw / dt

        sr = math.sin(roll)
        cr = math.cos(roll)
        sp = math.sin(pitch)
        cp = math.cos(pitch)
        sy = math.sin(yaw)
        cy = math.cos(yaw)
        cc = cp * cr
        self.ctilt = cc

        if self.armed:
            if self.climb_mode:
                vzr = self.vz_ref
                vref_dot = (self.sp_climb - vzr) * self.inv_tau_z
                err = vzr - self.vz
                integral = self.integral
                u = self.ff_over_max * (self.g + vref_dot + self.kp * err + integral) / (cc if cc > 0.5 else 0.5)
                if u >= 1.0:
                    u = 1.0
                    if err < 0.0:
                        integral += self.ki_dt * err
                elif u <= 0.0:
                    u = 0.0
                    if err > 0.0:
                        integral += self.ki_dt * err
                else:
                    integral += self.ki_dt * err
                lim = self.ilim
                if integral > lim:
                    integral = lim
                elif integral < -lim:
                    integral = -lim
                self.integral = integral
                self.vz_ref = vzr + vref_dot * dt
            else:
                u = self.sp_thrust
            self.motor_command = u
            target = self.thrust_gain * u
        else:
            self.motor_command = 0.0
            target = 0.0
        thrust = self.thrust
        thrust += self.alpha_thrust * (target - thrust)
        self.thrust = thrust

        # R = Rz(yaw) Ry(pitch) Rx(roll), body -> world
        r00 = cy * cp
        r10 = sy * cp
        r20 = -sp
        spsr = sp * sr
        spcr = sp * cr
        r01 = cy * spsr - sy * cr
        r11 = sy * spsr + cy * cr
        r21 = cp * sr
        r02 = cy * spcr + sy * sr
        r12 = sy * spcr - cy * sr
        r22 = cc
        # air-relative velocity, body frame; linear drag per body axis
        ux = self.vx - wx
        uy = self.vy - wy
        uz = self.vz - wz
        bx = -self.dragx * (r00 * ux + r10 * uy + r20 * uz)
        by = -self.dragy * (r01 * ux + r11 * uy + r21 * uz)
        bz = -self.dragz * (r02 * ux + r12 * uy + r22 * uz) + thrust
        fx = r00 * bx + r01 * by + r02 * bz
        fy = r10 * bx + r11 * by + r12 * bz
        fz = r20 * bx + r21 * by + r22 * bz - self.mass * self.g
        k = self.plate_k
        if k:
            n = self.plate_n
            if n is None:
                s = -k * math.sqrt(ux * ux + uy * uy + uz * uz)
                fx += s * ux
                fy += s * uy
                fz += s * uz
            else:
                nx = r00 * n[0] + r01 * n[1] + r02 * n[2]
                ny = r10 * n[0] + r11 * n[1] + r12 * n[2]
                nz = r20 * n[0] + r21 * n[1] + r22 * n[2]
                un = ux * nx + uy * ny + uz * nz
                s = -k * un * abs(un)
                fx += s * nx
                fy += s * ny
                fz += s * nz
        return fx, fy, fz

    def integrate(self, fx: float, fy: float, fz: float) -> str | None:
        """Symplectic Euler with the total force; floor contact. Returns a crash kind or None."""
        dt = self.dt
        if self.held:
            self.px += self.vx * dt
            self.py += self.vy * dt
            self.pz += self.vz * dt
            return None
        im = self.dt_over_m
        vx = self.vx + fx * im
        vy = self.vy + fy * im
        vz = self.vz + fz * im
        crash = None
        if self.ground and self.pz + vz * dt <= 0.0:
            # Inelastic contact: the normal impulse cancels the vertical speed; Coulomb friction
            # with that impulse (exact, implicit: sticks when the impulse suffices).
            if self.pz > 0.0 and -vz > self.crash_speed:
                crash = "ground_impact"
                self.impact_speed = -vz
            cap = -self.mu * vz if vz < 0.0 else 0.0
            vh = math.sqrt(vx * vx + vy * vy)
            if vh <= cap:
                vx = vy = 0.0
            else:
                s = 1.0 - cap / vh
                vx *= s
                vy *= s
            self.px += vx * dt
            self.py += vy * dt
            self.pz = 0.0
            vz = 0.0
            self.on_ground = True
        else:
            self.px += vx * dt
            self.py += vy * dt
            self.pz += vz * dt
            self.on_ground = False
        self.vx = vx
        self.vy = vy
        self.vz = vz
        if self.ctilt < self.cos_crash_tilt:
            crash = "tilt"
        return crash

    def hold(self, pos: tuple[float, float, float], vel: tuple[float, float, float]) -> None:
        self.held = True
        self.px, self.py, self.pz = pos
        self.vx, self.vy, self.vz = vel
        self.on_ground = False
        self.roll = self.pitch = 0.0
        self.roll_rate = self.pitch_rate = self.yaw_rate = 0.0
        self.thrust = 0.0

    def release(self) -> None:
        self.held = False
        self.vz_ref = self.vz
        self.integral = 0.0

    def snapshot(self) -> VehicleSnapshot:
        roll, pitch, yaw = self.roll, self.pitch, self.yaw
        # one allocation, five read-only views (cheaper than five arrays)
        a = np.array(
            (self.px, self.py, self.pz, self.vx, self.vy, self.vz)
            + quat_from_euler(roll, pitch, yaw)
            + (roll, pitch, yaw)
            + body_rates_from_euler_rates(roll, pitch, self.roll_rate, self.pitch_rate, self.yaw_rate)
        )
        a.flags.writeable = False
        return VehicleSnapshot(
            pos_m=a[0:3],
            vel_m_s=a[3:6],
            quat_wxyz=a[6:10],
            euler_rad=a[10:13],
            omega_rad_s=a[13:16],
            thrust_n=self.thrust,
            thrust_command=self.motor_command,
            on_ground=self.on_ground,
            motors_on=self.armed,
            held=self.held,
            mass_kg=self.mass,
        )


class World:
    """Two quadrotors, two cables, one bar, the floor and the wind, stepped at a fixed rate.

    Args:
        params: the world's physical parameters.
        seed: seed of the gust generator (the only random source of the physics).
        bar_centre_m: (x, y, 0) centre of the bar resting on the floor [m; world ENU].
        bar_yaw_rad: yaw of the bar axis (end 0 -> end 1) [rad].
    """

    def __init__(
        self,
        params: WorldParams,
        *,
        seed: int,
        bar_centre_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
        bar_yaw_rad: float = 0.0,
    ) -> None:
        if not isinstance(params, WorldParams):
            raise ValueError(f"params: must be WorldParams, got {type(params).__name__}")
        cx, cy, cz = _vector3("bar_centre_m", bar_centre_m)
        if cz != 0.0:
            raise ValueError("bar_centre_m: the bar starts resting on the floor, z must be 0")
        yaw = _finite_number("bar_yaw_rad", bar_yaw_rad)
        self.params = params
        self.dt_s = 1.0 / params.physics_rate_hz
        self._tick = 0
        self._crash: CrashInfo | None = None
        env = params.environment
        bar = params.bar
        self._g = env.gravity_m_s2
        self._ground = env.ground_enabled

        # bar
        half = 0.5 * bar.length_m
        ex, ey = math.cos(yaw), math.sin(yaw)
        self._half = half
        self._radius = bar.radius_m
        self._point_masses: list[tuple[float, float]] = []  # (axis coordinate, mass)
        self._m_bar = bar.mass_kg
        self._update_mass_properties()
        sink = (0.5 * self._mass * self._g / env.ground_stiffness_n_m) if self._ground else 0.0
        self._cx, self._cy, self._cz = cx, cy, bar.radius_m - sink
        self._bvx = self._bvy = self._bvz = 0.0
        self._ex, self._ey, self._ez = ex, ey, 0.0
        self._wx = self._wy = self._wz = 0.0
        self._bar_drag = 0.5 * env.air_density_kg_m3 * bar.drag_coefficient * 2.0 * bar.radius_m * bar.length_m

        # vehicles at the horizontal positions of the ends
        self._vehicles = (
            _Vehicle(0, params.vehicles[0], params, cx - half * ex, cy - half * ey),
            _Vehicle(1, params.vehicles[1], params, cx + half * ex, cy + half * ey),
        )
        self._collision_distance = params.vehicles[0].collision_radius_m + params.vehicles[1].collision_radius_m

        # cables
        self._cable = params.cables
        self._attached = [True, True]

        # wind and gusts
        self._rng = np.random.default_rng(seed)
        self._noise: list[float] = []
        self._noise_i = 0
        self._gust = [0.0, 0.0, 0.0]
        self._gust_tau = env.gust_correlation_time_s
        self._wind0 = env.wind_velocity_m_s
        self._set_gust_std(env.gust_std_m_s)

    # ------------------------------------------------------------------ properties

    @property
    def tick(self) -> int:
        """Integer physics tick; ``t_s == tick / physics_rate_hz``."""
        return self._tick

    @property
    def t_s(self) -> float:
        """Simulated time [s] (integer tick count times dt, never accumulated)."""
        return self._tick / self.params.physics_rate_hz

    @property
    def crash(self) -> CrashInfo | None:
        """The crash that ended the flight, or None."""
        return self._crash

    @property
    def payload_mass_kg(self) -> float:
        return self._mass

    # ------------------------------------------------------------------ inputs

    def set_setpoint(self, i: int, sp: AttitudeSetpoint | None) -> None:
        """Give vehicle ``i``'s autopilot a setpoint (held until the next); None: motors off.

        Any object with the fields of :class:`AttitudeSetpoint` is accepted (e.g. the core's
        ``VehicleCommand``). Roll/pitch are clamped to the vehicle's max tilt, the climb rate to
        its max climb rate, the thrust to [0, 1]. Raises ValueError when the field the vehicle's
        autopilot needs is missing or a value is not finite.
        """
        self._vehicle(i).set_setpoint(sp)

    def add_point_mass(self, offset_m: float, mass_kg: float) -> None:
        """Attach a point mass on the bar, ``offset_m`` from its centre (+ towards vehicle 0's end).

        The mass joins moving with the bar at that point (no impulse): the centre of mass, the
        total mass and the inertia change; the rigid velocity field is kept.
        """
        offset = _finite_number("offset_m", offset_m)
        mass = _finite_number("mass_kg", mass_kg)
        if mass <= 0.0:
            raise ValueError(f"mass_kg: must be > 0, got {mass_kg!r}")
        if abs(offset) > self._half + 1e-9:
            raise ValueError(f"offset_m: must lie on the bar, |offset| <= {self._half}, got {offset_m!r}")
        old = self._s_com
        self._point_masses.append((-offset, mass))
        self._update_mass_properties()
        shift = self._s_com - old
        ex, ey, ez = self._ex, self._ey, self._ez
        wx, wy, wz = self._wx, self._wy, self._wz
        self._cx += shift * ex
        self._cy += shift * ey
        self._cz += shift * ez
        self._bvx += shift * (wy * ez - wz * ey)
        self._bvy += shift * (wz * ex - wx * ez)
        self._bvz += shift * (wx * ey - wy * ex)

    def set_wind(
        self,
        velocity_m_s: tuple[float, float, float],
        gust_std_m_s: float = 0.0,
        gust_correlation_time_s: float | None = None,
    ) -> None:
        """Set the constant wind [m/s; ENU] and the gusts' standard deviation (per axis)."""
        self._wind0 = _vector3("velocity_m_s", velocity_m_s)
        std = _finite_number("gust_std_m_s", gust_std_m_s)
        if std < 0.0:
            raise ValueError(f"gust_std_m_s: must be >= 0, got {gust_std_m_s!r}")
        if gust_correlation_time_s is not None:
            tau = _finite_number("gust_correlation_time_s", gust_correlation_time_s)
            if tau <= 0.0:
                raise ValueError(f"gust_correlation_time_s: must be > 0, got {gust_correlation_time_s!r}")
            self._gust_tau = tau
        self._set_gust_std(std)

    def set_drag_plates(
        self,
        enabled: bool,
        area_m2: float = 0.0625,
        drag_coefficient: float = 1.2,
        mass_kg: float = 0.06,
        *,
        normal_body: tuple[float, float, float] | None = None,
        thrust_loss: float = 0.0,
        vehicles: tuple[int, ...] = (0, 1),
    ) -> None:
        """Mount (``enabled``) or remove drag plates on the given vehicles (model: DragPlateParams)."""
        plate = (
            DragPlateParams(
                area_m2=float(area_m2),
                drag_coefficient=float(drag_coefficient),
                mass_kg=float(mass_kg),
                normal_body=None if normal_body is None else tuple(float(x) for x in normal_body),
                thrust_loss=float(thrust_loss),
            )
            if enabled
            else None
        )
        for i in vehicles:
            self._vehicle(i).configure_plate(plate, self.params.environment.air_density_kg_m3)

    def set_cable_attached(self, i: int, attached: bool) -> None:
        """Detach (release the payload end) or re-attach cable ``i``."""
        self._vehicle(i)
        self._attached[i] = bool(attached)

    def hold_vehicle(
        self,
        i: int,
        pos_m: tuple[float, float, float] | None,
        vel_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Test rig: hold vehicle ``i`` on an ideal mount (None releases it).

        A held vehicle moves from ``pos_m`` at the constant ``vel_m_s`` whatever the forces (an
        infinite mass); its cable still pulls on the bar. Used to check the cable-bar physics
        (pendulum periods, static tensions, energy) apart from the autopilots.
        """
        v = self._vehicle(i)
        if pos_m is None:
            v.release()
            return
        v.hold(_vector3("pos_m", pos_m), _vector3("vel_m_s", vel_m_s))

    # ------------------------------------------------------------------ stepping

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics ticks (nothing happens once crashed)."""
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ValueError(f"n: must be a non-negative int, got {n!r}")
        if self._crash is not None or n == 0:
            return
        dt = self.dt_s
        g = self._g
        v0, v1 = self._vehicles
        f0 = v0.forces
        f1 = v1.forces
        i0 = v0.integrate
        i1 = v1.integrate
        ground = self._ground
        # bar constants
        mass = self._mass
        dt_m = dt / mass
        dt_i = dt / self._inertia
        weight = mass * g
        l0 = self._l0
        l1 = self._l1
        radius = self._radius
        bar_drag = self._bar_drag
        env = self.params.environment
        kg = env.ground_stiffness_n_m
        cg = env.ground_damping_n_s_m
        mu = env.ground_friction_coefficient
        ct = env.ground_friction_damping_n_s_m
        cab = self._cable
        rest = cab.length_m
        rest2 = rest * rest
        kc = cab.stiffness_n_m
        cc = cab.damping_n_s_m
        tmax = cab.max_tension_n
        att0, att1 = self._attached
        coll2 = self._collision_distance ** 2
        # wind
        w0x, w0y, w0z = self._wind0
        gx, gy, gz = self._gust
        ga = self._gust_a
        gb = self._gust_b
        gusting = gb > 0.0
        noise = self._noise
        ni = self._noise_i
        # bar state
        cx, cy, cz = self._cx, self._cy, self._cz
        bvx, bvy, bvz = self._bvx, self._bvy, self._bvz
        ex, ey, ez = self._ex, self._ey, self._ez
        wx, wy, wz = self._wx, self._wy, self._wz
        sqrt = math.sqrt
        tick = self._tick
        crash: tuple[str, str, int | None] | None = None
        t0 = t1 = 0.0

        for _ in range(n):
            # --- wind
            if gusting:
                if ni + 3 > len(noise):
                    noise = self._refill_noise()
                    ni = 0
                gx = ga * gx + gb * noise[ni]
                gy = ga * gy + gb * noise[ni + 1]
                gz = ga * gz + gb * noise[ni + 2]
                ni += 3
            ax = w0x + gx
            ay = w0y + gy
            az = w0z + gz

            # --- vehicles' own forces (inner loops advanced to this tick)
            f0x, f0y, f0z = f0(ax, ay, az)
            f1x, f1y, f1z = f1(ax, ay, az)

            # --- bar kinematics
            oex = wy * ez - wz * ey  # omega x axis
            oey = wz * ex - wx * ez
            oez = wx * ey - wy * ex
            # forces on the bar (at the CoM) and G = sum(l_k F_k) (torque = axis x G)
            fx = 0.0
            fy = 0.0
            fz = -weight
            gxs = gys = gzs = 0.0
            if bar_drag:
                ux = bvx - ax
                uy = bvy - ay
                uz = bvz - az
                ua = ux * ex + uy * ey + uz * ez
                ux -= ua * ex
                uy -= ua * ey
                uz -= ua * ez
                s = -bar_drag * sqrt(ux * ux + uy * uy + uz * uz)
                fx += s * ux
                fy += s * uy
                fz += s * uz

            # --- cable 0 (vehicle 0 -> end 0)
            t0 = 0.0
            if att0:
                dx = v0.px - (cx + l0 * ex)
                dy = v0.py - (cy + l0 * ey)
                dz = v0.pz - (cz + l0 * ez)
                d2 = dx * dx + dy * dy + dz * dz
                if d2 > rest2:
                    d = sqrt(d2)
                    rate = (
                        dx * (v0.vx - bvx - l0 * oex) + dy * (v0.vy - bvy - l0 * oey) + dz * (v0.vz - bvz - l0 * oez)
                    ) / d
                    t0 = kc * (d - rest) + cc * rate
                    if t0 > 0.0:
                        s = t0 / d
                        cfx = s * dx
                        cfy = s * dy
                        cfz = s * dz
                        fx += cfx
                        fy += cfy
                        fz += cfz
                        gxs += l0 * cfx
                        gys += l0 * cfy
                        gzs += l0 * cfz
                        f0x -= cfx
                        f0y -= cfy
                        f0z -= cfz
                    else:
                        t0 = 0.0
            # --- cable 1 (vehicle 1 -> end 1)
            t1 = 0.0
            if att1:
                dx = v1.px - (cx + l1 * ex)
                dy = v1.py - (cy + l1 * ey)
                dz = v1.pz - (cz + l1 * ez)
                d2 = dx * dx + dy * dy + dz * dz
                if d2 > rest2:
                    d = sqrt(d2)
                    rate = (
                        dx * (v1.vx - bvx - l1 * oex) + dy * (v1.vy - bvy - l1 * oey) + dz * (v1.vz - bvz - l1 * oez)
                    ) / d
                    t1 = kc * (d - rest) + cc * rate
                    if t1 > 0.0:
                        s = t1 / d
                        cfx = s * dx
                        cfy = s * dy
                        cfz = s * dz
                        fx += cfx
                        fy += cfy
                        fz += cfz
                        gxs += l1 * cfx
                        gys += l1 * cfy
                        gzs += l1 * cfz
                        f1x -= cfx
                        f1y -= cfy
                        f1z -= cfz
                    else:
                        t1 = 0.0

            # --- floor under the bar ends (penalty + regularized Coulomb friction)
            if ground:
                for lk in (l0, l1):
                    pen = radius - (cz + lk * ez)
                    if pen > 0.0:
                        evx = bvx + lk * oex
                        evy = bvy + lk * oey
                        nrm = kg * pen - cg * (bvz + lk * oez)
                        if nrm > 0.0:
                            vt = sqrt(evx * evx + evy * evy)
                            fr = ct * vt
                            cap = mu * nrm
                            if fr > cap:
                                fr = cap
                            if vt > 0.0:
                                s = -fr / vt
                                cfx = s * evx
                                cfy = s * evy
                            else:
                                cfx = cfy = 0.0
                            fx += cfx
                            fy += cfy
                            fz += nrm
                            gxs += lk * cfx
                            gys += lk * cfy
                            gzs += lk * nrm

            # --- integrate the bar (symplectic Euler)
            bvx += fx * dt_m
            bvy += fy * dt_m
            bvz += fz * dt_m
            cx += bvx * dt
            cy += bvy * dt
            cz += bvz * dt
            wx += (ey * gzs - ez * gys) * dt_i
            wy += (ez * gxs - ex * gzs) * dt_i
            wz += (ex * gys - ey * gxs) * dt_i
            dex = (wy * ez - wz * ey) * dt
            dey = (wz * ex - wx * ez) * dt
            dez = (wx * ey - wy * ex) * dt
            ex += dex
            ey += dey
            ez += dez
            s = 1.0 / sqrt(ex * ex + ey * ey + ez * ez)
            ex *= s
            ey *= s
            ez *= s

            # --- integrate the vehicles, floor, crash checks
            k0 = i0(f0x, f0y, f0z)
            k1 = i1(f1x, f1y, f1z)
            tick += 1
            if k0 is not None:
                crash = (k0, "", 0)
                break
            if k1 is not None:
                crash = (k1, "", 1)
                break
            dx = v0.px - v1.px
            dy = v0.py - v1.py
            dz = v0.pz - v1.pz
            if dx * dx + dy * dy + dz * dz < coll2:
                crash = ("vehicle_collision", "", None)
                break
            if t0 > tmax or t1 > tmax:
                crash = ("cable_overload", f"{max(t0, t1):.1f} N", 0 if t0 > t1 else 1)
                break
            if not tick % _DIVERGENCE_CHECK_TICKS:
                if not self._sane(cx, cy, cz, bvx, bvy, bvz, wx, wy, wz):
                    crash = ("divergence", "", None)
                    break

        # store back
        self._tick = tick
        self._cx, self._cy, self._cz = cx, cy, cz
        self._bvx, self._bvy, self._bvz = bvx, bvy, bvz
        self._ex, self._ey, self._ez = ex, ey, ez
        self._wx, self._wy, self._wz = wx, wy, wz
        self._gust = [gx, gy, gz]
        self._noise_i = ni
        if crash is not None:
            self._record_crash(*crash)

    # ------------------------------------------------------------------ outputs

    def snapshot(self) -> WorldSnapshot:
        """Truth of the world now (allocates; call at the rate you need it).

        The arrays are fresh, read-only views of one buffer per snapshot (copy to modify).
        """
        ex, ey, ez = self._ex, self._ey, self._ez
        oex = self._wy * ez - self._wz * ey
        oey = self._wz * ex - self._wx * ez
        oez = self._wx * ey - self._wy * ex
        ends = []
        end_vels = []
        for lk in (self._l0, self._l1):
            ends.append((self._cx + lk * ex, self._cy + lk * ey, self._cz + lk * ez))
            end_vels.append((self._bvx + lk * oex, self._bvy + lk * oey, self._bvz + lk * oez))
        tensions = []
        taut = []
        for k, v in enumerate(self._vehicles):
            t, d = self._cable_tension(v, ends[k], end_vels[k]) if self._attached[k] else (0.0, 0.0)
            tensions.append(t)
            taut.append(self._attached[k] and d > self._cable.length_m)
        yaw = math.atan2(ey, ex)
        pitch = math.atan2(ez, math.hypot(ex, ey))
        gx, gy, gz = self._gust
        w0 = self._wind0
        sc = self._s_com
        # one allocation, read-only views
        a = np.array(
            (
                self._cx, self._cy, self._cz,
                self._bvx, self._bvy, self._bvz,
                self._cx - sc * ex, self._cy - sc * ey, self._cz - sc * ez,
                ex, ey, ez,
            )
            + quat_from_euler(0.0, -pitch, yaw)
            + (self._wx, self._wy, self._wz)
            + ends[0] + ends[1] + end_vels[0] + end_vels[1]
            + (tensions[0], tensions[1], w0[0] + gx, w0[1] + gy, w0[2] + gz)
        )
        a.flags.writeable = False
        bar = BarSnapshot(
            pos_m=a[0:3],
            vel_m_s=a[3:6],
            centre_m=a[6:9],
            axis=a[9:12],
            quat_wxyz=a[12:16],
            yaw_rad=yaw,
            pitch_rad=pitch,
            omega_rad_s=a[16:19],
            end_pos_m=a[19:25].reshape(2, 3),
            end_vel_m_s=a[25:31].reshape(2, 3),
            mass_kg=self._mass,
            inertia_kg_m2=self._inertia,
            com_offset_m=0.0 - sc,
            ends_on_ground=(self._ground and ends[0][2] < self._radius, self._ground and ends[1][2] < self._radius),
        )
        return WorldSnapshot(
            t_s=self.t_s,
            tick=self._tick,
            vehicles=(self._vehicles[0].snapshot(), self._vehicles[1].snapshot()),
            bar=bar,
            cable_tension_n=a[31:33],
            cable_taut=(taut[0], taut[1]),
            cable_attached=(self._attached[0], self._attached[1]),
            payload_mass_kg=self._mass,
            wind_m_s=a[33:36],
            crash=self._crash,
        )

    def energy(self) -> Energy:
        """Mechanical energy: kinetic (vehicles, bar translation and rotation), gravity, springs.

        Springs are the cables and the floor contact of the bar ends. Held vehicles count with
        their prescribed velocity.
        """
        g = self._g
        ke = 0.5 * self._mass * (self._bvx**2 + self._bvy**2 + self._bvz**2)
        ke += 0.5 * self._inertia * (self._wx**2 + self._wy**2 + self._wz**2)
        pe = self._mass * g * self._cz
        for v in self._vehicles:
            ke += 0.5 * v.mass * (v.vx**2 + v.vy**2 + v.vz**2)
            pe += v.mass * g * v.pz
        el = 0.0
        ex, ey, ez = self._ex, self._ey, self._ez
        for k, (v, lk) in enumerate(zip(self._vehicles, (self._l0, self._l1))):
            d = math.dist((v.px, v.py, v.pz), (self._cx + lk * ex, self._cy + lk * ey, self._cz + lk * ez))
            if self._attached[k] and d > self._cable.length_m:
                el += 0.5 * self._cable.stiffness_n_m * (d - self._cable.length_m) ** 2
            if self._ground:
                pen = self._radius - (self._cz + lk * ez)
                if pen > 0.0:
                    el += 0.5 * self.params.environment.ground_stiffness_n_m * pen * pen
        return Energy(kinetic_j=ke, potential_j=pe, elastic_j=el)

    # ------------------------------------------------------------------ internals

    def _vehicle(self, i: int) -> _Vehicle:
        if i not in (0, 1) or isinstance(i, bool):
            raise ValueError(f"i: vehicle index must be 0 or 1, got {i!r}")
        return self._vehicles[i]

    def _cable_tension(self, v: _Vehicle, end: tuple, end_vel: tuple) -> tuple[float, float]:
        dx, dy, dz = v.px - end[0], v.py - end[1], v.pz - end[2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        if d <= self._cable.length_m:
            return 0.0, d
        rate = (dx * (v.vx - end_vel[0]) + dy * (v.vy - end_vel[1]) + dz * (v.vz - end_vel[2])) / d
        t = self._cable.stiffness_n_m * (d - self._cable.length_m) + self._cable.damping_n_s_m * rate
        return max(0.0, t), d

    def _update_mass_properties(self) -> None:
        """Total mass, CoM axis coordinate, inertia about the CoM normal to the bar, end arms."""
        m = self._m_bar
        ms = 0.0
        for s, mk in self._point_masses:
            m += mk
            ms += mk * s
        s_com = ms / m
        inertia = self._m_bar * (self._half * 2.0) ** 2 / 12.0 + self._m_bar * s_com**2
        for s, mk in self._point_masses:
            inertia += mk * (s - s_com) ** 2
        self._mass = m
        self._s_com = s_com
        self._inertia = inertia
        self._l0 = -self._half - s_com
        self._l1 = self._half - s_com

    def _set_gust_std(self, std: float) -> None:
        old = getattr(self, "_gust_std", 0.0)
        self._gust_std = std
        a = math.exp(-self.dt_s / self._gust_tau)
        self._gust_a = a
        self._gust_b = std * math.sqrt(1.0 - a * a)
        if std == 0.0:
            self._gust = [0.0, 0.0, 0.0]
        elif old == 0.0:
            # start from the stationary distribution
            self._gust = [float(x) * std for x in self._rng.standard_normal(3)]
        else:
            self._gust = [x * std / old for x in self._gust]

    def _refill_noise(self) -> list[float]:
        self._noise = self._rng.standard_normal(3 * 4096).tolist()
        return self._noise

    def _sane(self, *values: float) -> bool:
        for v in self._vehicles:
            values += (v.px, v.py, v.pz, v.vx, v.vy, v.vz)
        if not all(math.isfinite(x) for x in values):
            return False
        cx, cy, cz, bvx, bvy, bvz, wx, wy, wz = values[:9]
        if max(abs(cx), abs(cy), abs(cz)) > _MAX_POSITION_M:
            return False
        if bvx * bvx + bvy * bvy + bvz * bvz > _MAX_SPEED_M_S**2:
            return False
        if wx * wx + wy * wy + wz * wz > _MAX_BAR_RATE_RAD_S**2:
            return False
        for v in self._vehicles:
            if max(abs(v.px), abs(v.py), abs(v.pz)) > _MAX_POSITION_M:
                return False
            if v.vx * v.vx + v.vy * v.vy + v.vz * v.vz > _MAX_SPEED_M_S**2:
                return False
        return True

    def _record_crash(self, kind: str, detail: str, vehicle: int | None) -> None:
        t = self.t_s
        v = self._vehicles[vehicle] if vehicle is not None else None
        if kind == "ground_impact":
            reason = (
                f"vehicle {vehicle} hit the ground at {v.impact_speed:.2f} m/s "
                f"(limit {v.crash_speed:.1f} m/s)"
            )
        elif kind == "tilt":
            reason = f"vehicle {vehicle} tilted beyond {v.params.crash_tilt_deg:.0f} deg"
        elif kind == "vehicle_collision":
            reason = f"vehicles closer than {self._collision_distance:.2f} m (collision)"
        elif kind == "cable_overload":
            reason = f"cable {vehicle} tension {detail} exceeded {self._cable.max_tension_n:.1f} N"
        else:
            reason = "state diverged (non-finite or out of bounds)"
        self._crash = CrashInfo(kind=kind, reason=f"{reason} at t = {t:.3f} s", t_s=t, vehicle=vehicle)


__all__ = [
    "AttitudeSetpoint",
    "BarSnapshot",
    "CrashInfo",
    "Energy",
    "VehicleSnapshot",
    "World",
    "WorldSnapshot",
]
