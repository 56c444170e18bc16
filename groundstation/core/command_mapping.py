"""Normalized command ``u = [u_theta, u_phi, u_z]`` -> :class:`VehicleCommand` (paper Section V).

* ``u`` is clipped to [-1, 1] per component; ``pitch = u_theta max_tilt``, ``roll = u_phi max_tilt``
  (the paper's per-axis limits, ``tilt_limit: per_axis``); with ``tilt_limit: combined`` (the
  default) the combined tilt ``acos(cos(roll) cos(pitch))`` is then limited to ``max_tilt``
  keeping the direction of the horizontal thrust component. Yaw is the configured heading.
* CLIMB_RATE autopilots (Bebop-like): ``climb_rate = u_z max_climb_rate``.
* THRUST autopilots (PX4 OFFBOARD, collective thrust): the ground station emulates the Bebop's
  climb-rate loop so that the paper's ``A``, ``B`` still describe the vehicle:
  ``c = u_z max_climb_rate``, ``a_z = (c - z_dot) / tau_z`` (bounded),
  ``thrust = T_hover_hat (g + a_z) / (g cos(roll) cos(pitch))`` clipped to
  ``[min_thrust, max_thrust]``; ``T_hover_hat`` is adapted online by an integral on the
  climb-rate error, ``d T_hover_hat/dt = k_T (c - z_dot)``, bounded, with conditional integration
  while the thrust is saturated, so that the payload weight and its changes are absorbed.

Every output is finite and within its limits; a non-finite input raises
:class:`NonFiniteInputError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groundstation.core.params import ThrustEmulation, TiltLimit, VehicleModel
from groundstation.core.types import GRAVITY_M_S2, AutopilotKind, NonFiniteInputError, VehicleCommand, record

_TILT_MARGIN = 1.0 - 1e-12


@dataclass(frozen=True)
class MappedCommand:
    """Result of :func:`map_command`.

    Attributes:
        command: what to send.
        saturated_axes: per world axis (x, y, z) whether the command hit a limit (x and y share
            the tilt limits; z is the u_z clip or, for thrust autopilots, the thrust clip).
        thrust_saturation: +1 thrust at ``max_thrust``, -1 at ``min_thrust``, 0 otherwise.
        hover_thrust: updated hover-thrust estimate (unchanged for climb-rate autopilots).
    """

    command: VehicleCommand
    saturated_axes: tuple[bool, bool, bool]
    thrust_saturation: int
    hover_thrust: float


def _mapped(
    command: VehicleCommand, saturated_axes: tuple[bool, bool, bool], thrust_saturation: int, hover_thrust: float
) -> MappedCommand:
    return record(
        MappedCommand,
        {
            "command": command,
            "saturated_axes": saturated_axes,
            "thrust_saturation": thrust_saturation,
            "hover_thrust": hover_thrust,
        },
    )


def limit_tilt(roll_rad: float, pitch_rad: float, max_tilt_rad: float) -> tuple[float, float, bool]:
    """Limit the combined tilt of ZYX ``(roll, pitch)`` to ``max_tilt_rad``.

    The thrust axis in the yaw frame is ``n = [s_p c_r, -s_r, c_p c_r]``; if its angle to the
    vertical exceeds the limit, its horizontal part is scaled down to ``sin(max_tilt)`` and the
    angles are recovered (``roll = asin(-n_y)``, ``pitch = atan2(n_x, n_z)``).

    Returns:
        ``(roll, pitch, limited)``.
    """
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    nz = cp * cr
    if nz >= math.cos(max_tilt_rad):
        return roll_rad, pitch_rad, False
    nx, ny = sp * cr, -sr
    h = math.hypot(nx, ny)
    scale = math.sin(max_tilt_rad) * _TILT_MARGIN / h
    nx, ny = nx * scale, ny * scale
    nz = math.cos(max_tilt_rad)
    return math.asin(-ny), math.atan2(nx, nz), True


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def update_hover_thrust(
    hover_thrust: float,
    climb_error_m_s: float,
    dt_s: float,
    params: ThrustEmulation,
    previous_thrust_saturation: int = 0,
) -> float:
    """Integral on the climb-rate error: ``T += k_T (c - z_dot) dt``, bounded.

    Not integrated while the thrust was saturated in the direction the error pushes.
    """
    if dt_s <= 0.0:
        return hover_thrust
    if previous_thrust_saturation > 0 and climb_error_m_s > 0.0:
        return hover_thrust
    if previous_thrust_saturation < 0 and climb_error_m_s < 0.0:
        return hover_thrust
    new = hover_thrust + params.hover_thrust_gain * climb_error_m_s * dt_s
    return _clip(new, params.hover_thrust_min, params.hover_thrust_max)


def map_command(
    u_raw: np.ndarray,
    vehicle: VehicleModel,
    thrust_params: ThrustEmulation,
    *,
    t_s: float,
    yaw_cmd_rad: float,
    z_dot_m_s: float = 0.0,
    hover_thrust: float | None = None,
    dt_s: float = 0.0,
    previous_thrust_saturation: int = 0,
    gravity_m_s2: float = GRAVITY_M_S2,
    tilt_limit: TiltLimit = TiltLimit.COMBINED,
) -> MappedCommand:
    """Map a normalized body command to a vehicle command.

    Args:
        u_raw: ``[u_theta, u_phi, u_z]`` before clipping (body axes, eq. (16)).
        vehicle: limits and autopilot kind.
        thrust_params: climb-rate emulation (thrust autopilots only).
        t_s: measurement time [s], copied into the command.
        yaw_cmd_rad: commanded heading [rad].
        z_dot_m_s: measured vertical velocity [m/s] (thrust autopilots).
        hover_thrust: current hover-thrust estimate (default: ``vehicle.hover_thrust``).
        dt_s: time since the previous cycle [s] (hover-thrust adaptation).
        previous_thrust_saturation: last cycle's ``thrust_saturation`` (anti-windup).
        gravity_m_s2: gravity [m/s^2].
        tilt_limit: per-axis limits only, or also the combined tilt (:class:`TiltLimit`).
    """
    u = np.asarray(u_raw, dtype=float)
    if u.shape != (3,):
        raise NonFiniteInputError("u is not finite")
    u0, u1, u2 = u.tolist()
    if not (math.isfinite(u0) and math.isfinite(u1) and math.isfinite(u2)):
        raise NonFiniteInputError("u is not finite")
    for name, value in (("t_s", t_s), ("yaw_cmd_rad", yaw_cmd_rad), ("z_dot_m_s", z_dot_m_s), ("dt_s", dt_s)):
        if not math.isfinite(value):
            raise NonFiniteInputError(f"{name} is not finite")
    t_hover = vehicle.hover_thrust if hover_thrust is None else float(hover_thrust)
    yaw = math.atan2(math.sin(yaw_cmd_rad), math.cos(yaw_cmd_rad))
    return map_command_f(
        u0,
        u1,
        u2,
        vehicle,
        thrust_params,
        t_s=float(t_s),
        yaw_wrapped_rad=yaw,
        max_tilt_rad=vehicle.max_tilt_rad,
        z_dot_m_s=float(z_dot_m_s),
        hover_thrust=t_hover,
        dt_s=dt_s,
        previous_thrust_saturation=previous_thrust_saturation,
        gravity_m_s2=gravity_m_s2,
        tilt_limit=tilt_limit,
    )


def map_command_f(
    u0: float,
    u1: float,
    u2: float,
    vehicle: VehicleModel,
    thrust_params: ThrustEmulation,
    *,
    t_s: float,
    yaw_wrapped_rad: float,
    max_tilt_rad: float,
    z_dot_m_s: float,
    hover_thrust: float,
    dt_s: float,
    previous_thrust_saturation: int,
    gravity_m_s2: float,
    tilt_limit: TiltLimit,
) -> MappedCommand:
    """:func:`map_command` on plain floats, for callers that have checked the inputs already.

    ``u0, u1, u2`` are ``[u_theta, u_phi, u_z]`` before clipping (checked finite here: they come
    from adapted parameters); ``yaw_wrapped_rad`` is the commanded heading already wrapped to
    ``[-pi, pi]``; ``max_tilt_rad`` is ``vehicle.max_tilt_rad``; the other inputs must be finite
    floats.
    """
    if not (math.isfinite(u0) and math.isfinite(u1) and math.isfinite(u2)):
        raise NonFiniteInputError("u is not finite")
    t_hover = hover_thrust
    if not math.isfinite(t_hover):
        raise NonFiniteInputError("hover_thrust is not finite")
    u_theta = _clip(u0, -1.0, 1.0)
    u_phi = _clip(u1, -1.0, 1.0)
    u_z = _clip(u2, -1.0, 1.0)
    sat_xy = u_theta != u0 or u_phi != u1
    sat_z = u_z != u2
    max_tilt = max_tilt_rad
    if tilt_limit is TiltLimit.COMBINED:
        roll, pitch, limited = limit_tilt(u_phi * max_tilt, u_theta * max_tilt, max_tilt)
        sat_xy = sat_xy or limited
    else:
        roll, pitch = u_phi * max_tilt, u_theta * max_tilt
    u_eff = np.array([pitch / max_tilt, roll / max_tilt, u_z])
    yaw = yaw_wrapped_rad
    climb = u_z * vehicle.max_climb_rate_m_s

    climb_sent: float | None = climb
    thrust: float | None = None
    t_sat = 0
    if vehicle.autopilot is not AutopilotKind.CLIMB_RATE:
        # THRUST autopilot: ground-station climb-rate loop with adapted hover thrust.
        err = climb - z_dot_m_s
        t_hover = update_hover_thrust(t_hover, err, dt_s, thrust_params, previous_thrust_saturation)
        a_max = thrust_params.max_vertical_acc_m_s2
        a_z = _clip(err / thrust_params.tau_z_s, -a_max, a_max)
        tilt_cos = math.cos(roll) * math.cos(pitch)
        thrust_raw = t_hover * (gravity_m_s2 + a_z) / (gravity_m_s2 * tilt_cos)
        thrust = _clip(thrust_raw, vehicle.min_thrust, vehicle.max_thrust)
        t_sat = 1 if thrust_raw > vehicle.max_thrust else -1 if thrust_raw < vehicle.min_thrust else 0
        climb_sent = None
    cmd = record(
        VehicleCommand,
        {
            "t_s": t_s,
            "roll_rad": roll,
            "pitch_rad": pitch,
            "yaw_rad": yaw,
            "climb_rate_m_s": climb_sent,
            "thrust": thrust,
            "u_normalized": u_eff,
        },
    )
    return _mapped(cmd, (sat_xy, sat_xy, sat_z or t_sat != 0), t_sat, t_hover)
