"""OFFBOARD setpoints in: SET_ATTITUDE_TARGET and SET_POSITION_TARGET_LOCAL_NED.

Each accepted setpoint is decoded into ENU/FLU (:mod:`sitl.px4.frames`) and kept in the vehicle's
:class:`OffboardInput`, whose arrival times are PX4's "offboard signal" (``COM_OF_LOSS_T``); the
commander checks them, the navigator flies them. An attitude setpoint is applied at once while the
vehicle flies OFFBOARD, as PX4's attitude controller does.
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from ..rotations import euler_from_quat
from ..validation import is_finite
from . import frames
from .autopilot import MotionTarget
from .interfaces import AttitudeSetpoint, Link, MavMessage, Outgoing, SetpointInput
from .modes import FlightMode

if TYPE_CHECKING:
    from .vehicle import Px4Vehicle


class OffboardInput:
    """The last OFFBOARD setpoints and when the last one arrived."""

    def __init__(self) -> None:
        self.last_proof_s = -math.inf
        """Arrival of the last setpoint of either kind [s; simulated]."""
        self.proof_kind: str | None = None
        """``"attitude"`` or ``"position"``: the kind of the last setpoint (PX4's control level)."""
        self.attitude: AttitudeSetpoint | None = None
        self.target: MotionTarget | None = None

    def signal_fresh(self, now_s: float, timeout_s: float) -> bool:
        """A setpoint arrived within ``timeout_s`` (COM_OF_LOSS_T)."""
        return now_s - self.last_proof_s <= timeout_s

    def record(self, now_s: float, kind: str) -> None:
        self.last_proof_s = now_s
        self.proof_kind = kind


def on_set_attitude_target(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    """SET_ATTITUDE_TARGET: attitude (NED/FRD quaternion) and thrust (or, Bebop-like, climb rate)."""
    if not v.setpoint_target_ok(msg.target_system, msg.target_component):
        v.counters["ignored_wrong_target"] += 1
        return []
    offboard = v.offboard
    mask = int(msg.type_mask)
    prev = offboard.attitude
    truth = v.estimator.truth
    if mask & 128:  # attitude ignored: keep the last attitude setpoint (rate control simplified)
        if prev is not None:
            roll, pitch, yaw = prev.roll_rad, prev.pitch_rad, prev.yaw_rad
        elif truth is not None:
            roll, pitch, yaw = euler_from_quat(truth.quat_wxyz)
        else:
            roll = pitch = yaw = 0.0
    else:
        q = np.array(msg.q, dtype=float)
        if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-6:
            return []
        roll, pitch, yaw = euler_from_quat(frames.quat_ned_frd_to_enu_flu(q / np.linalg.norm(q)))
    sp_thrust: float | None
    sp_climb: float | None
    climb_input = v.config.setpoint_input is SetpointInput.CLIMB_RATE
    if mask & 64:  # thrust ignored: keep the last one
        if prev is not None:
            sp_thrust, sp_climb = prev.thrust, prev.climb_rate_m_s
        elif climb_input:
            sp_thrust, sp_climb = None, 0.0
        else:
            sp_thrust, sp_climb = v.params["MPC_THR_HOVER"], None
    else:
        if not is_finite(msg.thrust):
            return []
        t = frames.clamp_thrust(msg.thrust)
        if climb_input:
            sp_thrust, sp_climb = None, (t - 0.5) * 2.0 * v.config.climb_rate_max_m_s
        else:
            sp_thrust, sp_climb = t, None
    offboard.attitude = AttitudeSetpoint(roll, pitch, yaw, climb_rate_m_s=sp_climb, thrust=sp_thrust)
    offboard.record(now_s, "attitude")
    v.counters["setpoints_in"] += 1
    if v.nav_mode is FlightMode.OFFBOARD and v.armed:
        v.navigator.setpoint = offboard.attitude  # applied at once, as PX4's attitude controller does
    return []


def _masked(values: tuple[float, float, float], bits: tuple[int, int, int], mask: int) -> np.ndarray:
    """The entries whose ``type_mask`` bit is clear and that are finite; NaN for the others."""
    return np.array([x if not (mask & b) and is_finite(x) else np.nan for x, b in zip(values, bits)])


def on_set_position_target_local_ned(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    """SET_POSITION_TARGET_LOCAL_NED (LOCAL_NED or BODY_NED): position / velocity / acceleration /
    yaw / yaw rate, each axis optional (``type_mask``)."""
    if not v.setpoint_target_ok(msg.target_system, msg.target_component):
        v.counters["ignored_wrong_target"] += 1
        return []
    frame = int(msg.coordinate_frame)
    if frame not in (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_NED):
        return []  # PX4 supports LOCAL_NED and BODY_NED only
    mask = int(msg.type_mask)
    pos = _masked((msg.x, msg.y, msg.z), (1, 2, 4), mask)
    vel = _masked((msg.vx, msg.vy, msg.vz), (8, 16, 32), mask)
    acc = _masked((msg.afx, msg.afy, msg.afz), (64, 128, 256), mask)
    yaw_ned = msg.yaw if not (mask & 1024) and is_finite(msg.yaw) else math.nan
    yaw_rate_ned = msg.yaw_rate if not (mask & 2048) and is_finite(msg.yaw_rate) else math.nan
    if not (np.isfinite(pos).any() or np.isfinite(vel).any() or np.isfinite(acc).any()):
        return []
    if frame == mavlink.MAV_FRAME_BODY_NED:
        # axes rotated by the current heading, position relative to the vehicle
        est = v.estimate(now_s)
        psi = euler_from_quat(frames.quat_enu_flu_to_ned_frd(est.quat_wxyz))[2]
        c, s = math.cos(psi), math.sin(psi)

        def rot(u: np.ndarray) -> np.ndarray:
            return np.array([c * u[0] - s * u[1], s * u[0] + c * u[1], u[2]])

        pos = rot(pos) + frames.enu_to_ned(est.pos_m)
        vel, acc = rot(vel), rot(acc)
    yaw_enu = frames.yaw_ned_to_enu(yaw_ned) if is_finite(yaw_ned) else math.nan
    v.offboard.target = MotionTarget(
        frames.ned_to_enu(pos),
        frames.ned_to_enu(vel),
        frames.ned_to_enu(acc),
        yaw_enu,
        frames.yaw_rate_ned_to_enu(yaw_rate_ned) if is_finite(yaw_rate_ned) else math.nan,
    )
    v.offboard.record(now_s, "position")
    v.counters["setpoints_in"] += 1
    return []
