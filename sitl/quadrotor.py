"""One quadrotor of the physics world: its state, its autopilot's inner loops, its forces.

Model (parameters in :class:`~sitl.params.QuadrotorParams`): a translational rigid body. The
autopilot's attitude loop is a second-order response of roll/pitch to their setpoints, yaw first
order; thrust acts along the body z axis of the achieved attitude, follows its command with a
first-order motor lag and is limited; linear drag per body axis against the air-relative
velocity; optional drag plate. Climb-rate autopilots run their PI vertical-speed loop at the
physics rate. While the vehicle rests on the floor its attitude is level; the floor is an
inelastic constraint with Coulomb friction.

The world drives it once per tick: :meth:`Quadrotor.forces` advances the inner loops and leaves
the vehicle's own (non-cable) force in ``fx, fy, fz``; the world subtracts the cable's pull;
:meth:`Quadrotor.integrate` then moves the vehicle with that total force (symplectic Euler).
Hot path: plain floats in slots, no numpy.

Faults (issue 8, :meth:`Quadrotor.fail_motor`, :meth:`Quadrotor.derate_thrust`). The model has no
motors of its own, only a collective thrust behind the autopilot, so one motor of a PX4 quad-X
losing the fraction ``f`` of its thrust is modelled by what PX4's mixer and rate loop make of it:

* at onset, the lost thrust ``f T / 4`` at the motor's arm is a roll/pitch torque; as an angular
  acceleration ``f (T / 4) * MOTOR_ARM_M / (ROLL_INERTIA_PER_KG * mass)`` it enters the attitude
  loop's second-order response and decays with PX4's rate-loop integrator (``RATE_INTEGRATOR_TIME_S``)
  as the integrator trims it out; the attitude loop fights it meanwhile (a tilt transient the
  position loop of the ground station sees);
* once trimmed, the mixer keeps roll, pitch and yaw balanced: all four motors give the same thrust,
  the weak one at a higher command, so a collective command ``u`` gives ``u * 4 (1 - f) / (4 - 3 f)``
  of the maximum collective thrust, up to ``u_sat = (4 - 3 f) / 4`` where the weak motor saturates;
  above that PX4 gives up yaw and the thrust rises linearly to ``1 - f / 2`` at ``u = 1`` (two
  diagonal motors at ``1 - f``, two at full). The yaw torque left above ``u_sat`` is not modelled.

A battery sag's thrust loss scales the maximum thrust by ``1 - loss``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .params import AutopilotKind, DragPlateParams, QuadrotorParams, WorldParams
from .rotations import body_rates_from_euler_rates, quat_from_euler
from .state import VehicleSnapshot
from .validation import number_arg

_TAU = 2.0 * math.pi
_PI = math.pi

MOTOR_ARM_M = 0.09
"""Distance of each rotor from the roll (and pitch) axis of a small quad-X [m] (Bebop-like)."""
ROLL_INERTIA_PER_KG = 0.0045
"""Roll/pitch moment of inertia per kilogram of vehicle [kg m^2 / kg] (Bebop 2: ~0.0022 for 0.5 kg)."""
RATE_INTEGRATOR_TIME_S = 0.3
"""Time constant with which PX4's rate-loop integrator trims out a steady torque [s]."""
# Sign of the roll and pitch torque (FLU) when motor 1..4 of PX4's quad-X loses thrust:
# 1 front right, 2 rear left, 3 front left, 4 rear right.
_MOTOR_TORQUE_SIGNS = {1: (1.0, 1.0), 2: (-1.0, -1.0), 3: (-1.0, 1.0), 4: (1.0, -1.0)}


class Quadrotor:
    """One quadrotor's state, inner loops and constants (hot path: plain floats, slots).

    Args:
        index: 0 or 1 (vehicle 0 is the paper's vehicle 1).
        params: the airframe and its autopilot.
        world: the world it flies in (rate, gravity, floor, air).
        x, y: start position on the floor [m; world ENU].
    """

    # fmt: off
    __slots__ = (  # noqa: RUF023 - grouped by role, not sorted
        # state
        "px", "py", "pz", "vx", "vy", "vz",
        "roll", "pitch", "yaw", "roll_rate", "pitch_rate", "yaw_rate",
        "thrust", "motor_command", "vz_ref", "integral", "on_ground", "armed", "held", "ctilt", "impact_speed",
        # own (non-cable) force of this tick, then minus the cable's pull [N; world ENU]
        "fx", "fy", "fz",
        # setpoint
        "sp_roll", "sp_pitch", "sp_yaw", "sp_climb", "sp_thrust",
        # constants
        "params", "index", "dt", "g", "ground", "mu", "climb_mode",
        "mass_own", "mass", "dt_over_m", "wn2", "two_zeta_wn", "alpha_yaw", "alpha_thrust",
        "thrust_gain", "ff_over_max", "inv_tau_z", "kp", "ki_dt", "ilim", "max_climb", "max_tilt",
        "dragx", "dragy", "dragz", "plate", "plate_k", "plate_n",
        "cos_crash_tilt", "crash_speed",
        # faults: motor loss fraction, thrust derating, onset torque [rad/s^2] and its decay per tick
        "motor_loss", "motor_k", "motor_u_sat", "derating", "dist_roll", "dist_pitch", "dist_decay",
    )
    # fmt: on

    def __init__(self, index: int, params: QuadrotorParams, world: WorldParams, x: float, y: float) -> None:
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
        self.motor_loss = 0.0
        self.motor_k = 1.0
        self.motor_u_sat = 1.0
        self.derating = 1.0
        self.dist_roll = self.dist_pitch = 0.0
        self.dist_decay = math.exp(-dt / RATE_INTEGRATOR_TIME_S)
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
        self.fx = self.fy = self.fz = 0.0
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
        self.thrust_gain = p.thrust_scale * p.max_thrust_n * (1.0 - loss) * self.derating

    def fail_motor(self, motor: int, thrust_loss: float) -> None:
        """Motor ``motor`` (PX4 quad-X numbering 1..4) loses the fraction ``thrust_loss`` (0, 1] of
        its thrust from now on (model: module docstring). A second failure replaces the first."""
        if motor not in _MOTOR_TORQUE_SIGNS or isinstance(motor, bool):
            raise ValueError(f"motor: must be 1, 2, 3 or 4, got {motor!r}")
        f = number_arg("thrust_loss", thrust_loss, gt=0.0, le=1.0)
        self.motor_loss = f
        self.motor_k = 4.0 * (1.0 - f) / (4.0 - 3.0 * f)
        self.motor_u_sat = (4.0 - 3.0 * f) / 4.0
        if not self.on_ground and not self.held:
            alpha = f * 0.25 * self.thrust * MOTOR_ARM_M / (ROLL_INERTIA_PER_KG * self.mass_own)
            sr, sp = _MOTOR_TORQUE_SIGNS[motor]
            self.dist_roll = sr * alpha
            self.dist_pitch = sp * alpha

    def collective_fraction(self, u: float) -> float:
        """Fraction of the maximum collective thrust a command ``u`` in [0, 1] gives with the
        motor failure (1 for ``u = 1`` without one)."""
        if not self.motor_loss:
            return u
        if u <= self.motor_u_sat:
            return u * self.motor_k
        f = self.motor_loss
        return (1.0 - f) + (u - self.motor_u_sat) / (1.0 - self.motor_u_sat) * 0.5 * f

    def derate_thrust(self, loss: float) -> None:
        """Scale the maximum thrust by ``1 - loss`` (a sagging battery), ``loss`` in [0, 0.5]."""
        loss = number_arg("loss", loss, ge=0.0, le=0.5)
        previous = self.derating  # >= 0.5
        self.derating = 1.0 - loss
        self.thrust_gain *= self.derating / previous

    def set_setpoint(self, sp: Any | None) -> None:
        """Take a setpoint (any object with AttitudeSetpoint's fields); None: motors off."""
        if sp is None:
            self.armed = False
            self.sp_roll = self.sp_pitch = 0.0
            return
        roll = number_arg("roll_rad", sp.roll_rad)
        pitch = number_arg("pitch_rad", sp.pitch_rad)
        yaw = number_arg("yaw_rad", sp.yaw_rad)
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
            climb = number_arg("climb_rate_m_s", sp.climb_rate_m_s)
            self.sp_climb = max(-self.max_climb, min(self.max_climb, climb))
        else:
            if getattr(sp, "thrust", None) is None:
                raise ValueError(f"thrust: vehicle {self.index} has a thrust autopilot, the setpoint has none")
            thrust = number_arg("thrust", sp.thrust)
            self.sp_thrust = max(0.0, min(1.0, thrust))
        if not self.armed:
            # Arming resets the vertical-speed loop (reference at the current speed).
            self.vz_ref = self.vz
            self.integral = 0.0
        self.sp_roll, self.sp_pitch, self.sp_yaw = roll, pitch, yaw
        self.armed = True

    def forces(self, wx: float, wy: float, wz: float) -> None:
        """Advance the inner loops by one tick in the wind ``(wx, wy, wz)`` [m/s; ENU]; leave the
        non-cable force at tick k in ``fx, fy, fz`` [N]."""
        if self.held:
            self.fx = self.fy = self.fz = 0.0
            return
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
            if self.dist_roll or self.dist_pitch:  # a motor failure's torque, until trimmed
                rr += dt * self.dist_roll
                pr += dt * self.dist_pitch
                self.dist_roll *= self.dist_decay
                self.dist_pitch *= self.dist_decay
                if abs(self.dist_roll) + abs(self.dist_pitch) < 1e-6:
                    self.dist_roll = self.dist_pitch = 0.0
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
            target = self.thrust_gain * (self.collective_fraction(u) if self.motor_loss else u)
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
        self.fx = fx
        self.fy = fy
        self.fz = fz

    def integrate(self) -> str | None:
        """Symplectic Euler with the total force ``fx, fy, fz``; floor contact. Returns a crash
        kind (``ground_impact``, ``tilt``) or None."""
        dt = self.dt
        if self.held:
            self.px += self.vx * dt
            self.py += self.vy * dt
            self.pz += self.vz * dt
            return None
        im = self.dt_over_m
        vx = self.vx + self.fx * im
        vy = self.vy + self.fy * im
        vz = self.vz + self.fz * im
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
        """Put the vehicle on the test rig's ideal mount at ``pos`` [m], moving at ``vel`` [m/s]."""
        self.held = True
        self.px, self.py, self.pz = pos
        self.vx, self.vy, self.vz = vel
        self.on_ground = False
        self.roll = self.pitch = 0.0
        self.roll_rate = self.pitch_rate = self.yaw_rate = 0.0
        self.thrust = 0.0

    def release(self) -> None:
        """Leave the test rig (the vertical-speed loop restarts from the current speed)."""
        self.held = False
        self.vz_ref = self.vz
        self.integral = 0.0

    def crash_reason(self, kind: str) -> str:
        """A sentence for people about this vehicle's crash ``ground_impact`` or ``tilt``."""
        if kind == "ground_impact":
            return (
                f"vehicle {self.index} hit the ground at {self.impact_speed:.2f} m/s (limit {self.crash_speed:.1f} m/s)"
            )
        return f"vehicle {self.index} tilted beyond {self.params.crash_tilt_deg:.0f} deg"

    def snapshot(self) -> VehicleSnapshot:
        """Truth of this vehicle now (one allocation)."""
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
