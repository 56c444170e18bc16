"""A small PX4-like multicopter position/velocity controller for Hold, Take-off, Land, RTL and
OFFBOARD position/velocity/acceleration setpoints.

It turns a motion target into the same attitude + thrust (or climb-rate) setpoint that OFFBOARD
attitude control sends, so the physics always sees one kind of input. Structure as PX4's
``mc_pos_control`` (P position loop -> PID velocity loop -> acceleration -> tilt + collective
thrust with a hover-thrust term), with simplified, conservative gains. Everything is ENU here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import GRAVITY_M_S2
from .interfaces import AttitudeSetpoint, SetpointInput


@dataclass(frozen=True)
class MotionTarget:
    """Target of the position controller [world ENU]; NaN entries are not controlled.

    An axis with a finite position is position-controlled (the velocity, if finite, is a
    feed-forward); with only a velocity, velocity-controlled; with only an acceleration, that
    acceleration is commanded directly.
    """

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    acc_m_s2: np.ndarray
    yaw_rad: float  # NaN: keep the current heading setpoint
    yaw_rate_rad_s: float = math.nan

    @staticmethod
    def hold(pos_m: np.ndarray, yaw_rad: float) -> MotionTarget:
        nan3 = np.full(3, np.nan)
        return MotionTarget(np.array(pos_m, dtype=float), nan3, nan3.copy(), yaw_rad)


@dataclass(frozen=True)
class ControllerGains:
    pos_p_xy: float = 0.95
    pos_p_z: float = 1.0
    vel_p_xy: float = 1.8
    vel_i_xy: float = 0.4
    vel_d_xy: float = 0.2
    vel_p_z: float = 4.0
    vel_i_z: float = 2.0
    integrator_limit_m_s2: float = 4.0


@dataclass(frozen=True)
class ControllerLimits:
    vel_xy_max_m_s: float = 2.0
    vel_up_max_m_s: float = 1.5
    vel_down_max_m_s: float = 1.0
    tilt_max_rad: float = math.radians(30.0)
    hover_thrust: float = 0.5
    thrust_min: float = 0.12
    thrust_max: float = 1.0


class PositionController:
    """PX4-style cascaded controller; call :meth:`reset` on every mode change or arming."""

    def __init__(self, kind: SetpointInput, gains: ControllerGains = ControllerGains()) -> None:
        self.kind = kind
        self.gains = gains
        self._int = np.zeros(3)
        self._prev_vel_err_xy: np.ndarray | None = None
        self._yaw_sp: float | None = None

    def reset(self) -> None:
        self._int = np.zeros(3)
        self._prev_vel_err_xy = None
        self._yaw_sp = None

    def update(
        self,
        dt_s: float,
        pos_m: np.ndarray,
        vel_m_s: np.ndarray,
        yaw_rad: float,
        target: MotionTarget,
        limits: ControllerLimits,
    ) -> AttitudeSetpoint:
        g = self.gains
        dt = max(1e-4, float(dt_s))
        # yaw setpoint
        if math.isfinite(target.yaw_rad):
            self._yaw_sp = float(target.yaw_rad)
        elif self._yaw_sp is None:
            self._yaw_sp = float(yaw_rad)
        if math.isfinite(target.yaw_rate_rad_s):
            self._yaw_sp = _wrap(self._yaw_sp + target.yaw_rate_rad_s * dt)
        yaw_sp = self._yaw_sp

        # position loop -> velocity setpoint (NaN = axis not velocity-controlled)
        kp = np.array([g.pos_p_xy, g.pos_p_xy, g.pos_p_z])
        vel_sp = np.full(3, np.nan)
        for k in range(3):
            ff = target.vel_m_s[k] if math.isfinite(target.vel_m_s[k]) else 0.0
            if math.isfinite(target.pos_m[k]):
                vel_sp[k] = kp[k] * (target.pos_m[k] - pos_m[k]) + ff
            elif math.isfinite(target.vel_m_s[k]):
                vel_sp[k] = target.vel_m_s[k]
        if math.isfinite(vel_sp[0]) and math.isfinite(vel_sp[1]):
            n = math.hypot(vel_sp[0], vel_sp[1])
            if n > limits.vel_xy_max_m_s:
                vel_sp[:2] *= limits.vel_xy_max_m_s / n
        if math.isfinite(vel_sp[2]):
            vel_sp[2] = min(limits.vel_up_max_m_s, max(-limits.vel_down_max_m_s, vel_sp[2]))

        # velocity loop -> acceleration setpoint
        acc_sp = np.zeros(3)
        kv = np.array([g.vel_p_xy, g.vel_p_xy, g.vel_p_z])
        ki = np.array([g.vel_i_xy, g.vel_i_xy, g.vel_i_z])
        err = np.where(np.isfinite(vel_sp), vel_sp - vel_m_s, 0.0)
        d_xy = np.zeros(2)
        if self._prev_vel_err_xy is not None:
            d_xy = (err[:2] - self._prev_vel_err_xy) / dt
        self._prev_vel_err_xy = err[:2].copy()
        for k in range(3):
            ff = target.acc_m_s2[k] if math.isfinite(target.acc_m_s2[k]) else 0.0
            if math.isfinite(vel_sp[k]):
                self._int[k] = float(
                    np.clip(self._int[k] + ki[k] * err[k] * dt, -g.integrator_limit_m_s2, g.integrator_limit_m_s2)
                )
                acc_sp[k] = kv[k] * err[k] + self._int[k] + ff
                if k < 2:
                    acc_sp[k] += g.vel_d_xy * d_xy[k]
            else:
                acc_sp[k] = ff
        if self.kind is SetpointInput.CLIMB_RATE:
            climb = float(vel_sp[2]) if math.isfinite(vel_sp[2]) else 0.0
            return self._attitude(acc_sp, yaw_sp, limits, climb_rate=climb)
        return self._attitude(acc_sp, yaw_sp, limits)

    def idle(self, yaw_rad: float, limits: ControllerLimits) -> AttitudeSetpoint:
        """Armed on the ground: level, motors at idle (or sinking climb rate)."""
        self.reset()
        if self.kind is SetpointInput.CLIMB_RATE:
            return AttitudeSetpoint(0.0, 0.0, float(yaw_rad), climb_rate_m_s=-0.5)
        return AttitudeSetpoint(0.0, 0.0, float(yaw_rad), thrust=0.0)

    def _attitude(
        self, acc_sp: np.ndarray, yaw_sp: float, limits: ControllerLimits, *, climb_rate: float | None = None
    ) -> AttitudeSetpoint:
        # specific force the rotors must produce [m/s^2, ENU]
        if climb_rate is not None:
            f = np.array([acc_sp[0], acc_sp[1], GRAVITY_M_S2])
        else:
            f = np.array([acc_sp[0], acc_sp[1], max(0.2 * GRAVITY_M_S2, acc_sp[2] + GRAVITY_M_S2)])
        # tilt limit: keep the vertical part, shorten the horizontal one
        max_h = f[2] * math.tan(limits.tilt_max_rad)
        h = math.hypot(f[0], f[1])
        if h > max_h:
            f[:2] *= max_h / h
        # into the heading frame: roll/pitch from the thrust direction d = Ry(p) Rx(r) e_z
        c, s = math.cos(yaw_sp), math.sin(yaw_sp)
        fx = c * f[0] + s * f[1]
        fy = -s * f[0] + c * f[1]
        norm = math.sqrt(fx * fx + fy * fy + f[2] * f[2])
        roll = math.asin(max(-1.0, min(1.0, -fy / norm)))
        pitch = math.atan2(fx, f[2])
        if climb_rate is not None:
            return AttitudeSetpoint(roll, pitch, yaw_sp, climb_rate_m_s=climb_rate)
        thrust = limits.hover_thrust * norm / GRAVITY_M_S2
        thrust = min(limits.thrust_max, max(limits.thrust_min, thrust))
        return AttitudeSetpoint(roll, pitch, yaw_sp, thrust=thrust)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi
