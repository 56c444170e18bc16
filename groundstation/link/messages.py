"""Pure translations between our ENU/FLU types and PX4's MAVLink messages (no I/O, no clock).

Every frame change goes through :mod:`groundstation.frames`; this module only picks fields,
checks ranges and builds pymavlink message objects. Times are passed in explicitly.

Climb-rate autopilots (Bebop-like, :attr:`AutopilotKind.CLIMB_RATE`) receive the same
SET_ATTITUDE_TARGET, with the climb rate encoded in the ``thrust`` field::

    thrust_field = 0.5 + 0.5 * climb_rate_m_s / max_climb_rate_m_s      (0.5 = hold altitude,
    climb_rate_m_s = (thrust_field - 0.5) * 2 * max_climb_rate_m_s        1 = +max up, 0 = max down)

``max_climb_rate_m_s`` must be the same number on both sides (vehicle config and
:class:`SetpointLimits`); see docs/link.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from pymavlink.dialects.v20 import common as mavlink

from groundstation import frames
from groundstation.core.quaternion import euler_from_quat, quat_from_euler, quat_normalize, rotate, yaw_from_quat
from groundstation.core.types import AutopilotKind, VehicleCommand, VehicleState
from groundstation.core.validation import fraction, number, positive, validate_fields

from .errors import SetpointError

if TYPE_CHECKING:
    from .connection import Message

ATTITUDE_TARGET_IGNORE_BODY_RATES = 1 | 2 | 4
"""SET_ATTITUDE_TARGET type_mask: attitude + thrust, body rates ignored (as MAVSDK's set_attitude)."""

MAV_FRAME_LOCAL_NED = mavlink.MAV_FRAME_LOCAL_NED  # 1
MAV_FRAME_BODY_NED = mavlink.MAV_FRAME_BODY_NED  # 8 (older PX4: body-frame velocity)
MAV_FRAME_BODY_FRD = mavlink.MAV_FRAME_BODY_FRD  # 12
MAV_FRAME_LOCAL_FRD = mavlink.MAV_FRAME_LOCAL_FRD  # 20
MAV_ESTIMATOR_TYPE_VISION = mavlink.MAV_ESTIMATOR_TYPE_VISION  # 2

_WORLD_FRAMES = (MAV_FRAME_LOCAL_NED, MAV_FRAME_LOCAL_FRD)
_BODY_FRAMES = (MAV_FRAME_BODY_FRD, MAV_FRAME_BODY_NED)


@dataclass(frozen=True)
class SetpointLimits:
    """What the link refuses to send (a last line of defence behind the controller's own limits).

    Attributes:
        max_tilt_deg: largest combined tilt ``acos(cos(roll) cos(pitch))`` accepted [deg].
        max_climb_rate_m_s: climb-rate autopilots: the rate encoded by thrust field 1.0 (and
            -rate by 0.0); commands beyond it are refused. Must match the vehicle's setting.
        min_thrust, max_thrust: accepted normalized thrust range (thrust autopilots), within [0, 1],
            ``min_thrust < max_thrust``.
    """

    max_tilt_deg: float = number(35.0, gt=0.0, lt=90.0)
    max_climb_rate_m_s: float = positive(1.0)
    min_thrust: float = fraction(0.0)
    max_thrust: float = fraction(1.0)

    def __post_init__(self) -> None:
        validate_fields(self)
        if not self.min_thrust < self.max_thrust:
            raise ValueError(
                f"min_thrust/max_thrust: need 0 <= min < max <= 1, got {self.min_thrust}/{self.max_thrust}"
            )


@dataclass(frozen=True)
class AttitudeTarget:
    """The fields of one SET_ATTITUDE_TARGET (NED/FRD)."""

    q_wxyz: tuple[float, float, float, float]
    thrust: float
    type_mask: int = ATTITUDE_TARGET_IGNORE_BODY_RATES


def climb_rate_to_thrust_field(climb_rate_m_s: float, max_climb_rate_m_s: float) -> float:
    """Climb-rate encoding for Bebop-like autopilots (module docstring)."""
    return 0.5 + 0.5 * climb_rate_m_s / max_climb_rate_m_s


def thrust_field_to_climb_rate(thrust_field: float, max_climb_rate_m_s: float) -> float:
    """Inverse of :func:`climb_rate_to_thrust_field` (what the vehicle side decodes)."""
    return (thrust_field - 0.5) * 2.0 * max_climb_rate_m_s


def _finite(name: str, value: Any, who: str) -> float:
    """``value`` as a finite float, else :class:`SetpointError` (the one check of outgoing numbers).

    Not :func:`groundstation.core.validation.check_number`: values on their way to the wire may be
    any numpy scalar (``float32`` is no ``float``), and the refusal is a :class:`SetpointError`
    saying the field ``is missing`` / ``is not a number`` / ``is not finite``.
    """
    if value is None:
        raise SetpointError(f"{who}: {name} is missing")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SetpointError(f"{who}: {name} is not a number: {value!r}") from None
    if not math.isfinite(v):
        raise SetpointError(f"{who}: {name} is not finite ({v}); nothing sent")
    return v


def attitude_target(
    cmd: VehicleCommand, autopilot: AutopilotKind, limits: SetpointLimits, who: str = "setpoint"
) -> AttitudeTarget:
    """Check ``cmd`` and turn it into SET_ATTITUDE_TARGET fields; :class:`SetpointError` if unsafe."""
    roll = _finite("roll_rad", cmd.roll_rad, who)
    pitch = _finite("pitch_rad", cmd.pitch_rad, who)
    yaw = _finite("yaw_rad", cmd.yaw_rad, who)
    tilt = math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))
    if tilt > math.radians(limits.max_tilt_deg) + 1e-9:
        raise SetpointError(
            f"{who}: roll {roll:.3f} rad, pitch {pitch:.3f} rad is a tilt of {math.degrees(tilt):.1f} deg "
            f"> max_tilt_deg {limits.max_tilt_deg:g}; nothing sent"
        )
    if autopilot == AutopilotKind.THRUST:
        thrust = _finite("thrust", cmd.thrust, who)
        if not limits.min_thrust - 1e-9 <= thrust <= limits.max_thrust + 1e-9:
            raise SetpointError(
                f"{who}: thrust {thrust:.4f} outside [{limits.min_thrust:g}, {limits.max_thrust:g}]; nothing sent"
            )
        field = frames.thrust_to_px4(thrust)
    elif autopilot == AutopilotKind.CLIMB_RATE:
        climb = _finite("climb_rate_m_s", cmd.climb_rate_m_s, who)
        if abs(climb) > limits.max_climb_rate_m_s + 1e-9:
            raise SetpointError(
                f"{who}: climb_rate_m_s {climb:.3f} beyond +-{limits.max_climb_rate_m_s:g} m/s; nothing sent"
            )
        field = min(1.0, max(0.0, climb_rate_to_thrust_field(climb, limits.max_climb_rate_m_s)))
    else:  # pragma: no cover - enum is closed
        raise SetpointError(f"{who}: unknown autopilot kind {autopilot!r}")
    return AttitudeTarget(q_wxyz=attitude_quat_ned_frd(roll, pitch, yaw), thrust=float(field))


def attitude_quat_ned_frd(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, float, float, float]:
    """The SET_ATTITUDE_TARGET quaternion ``(w, x, y, z)`` (body FRD -> world NED) of ENU/FLU
    Euler angles [rad]: ``quat_normalize(quat_enu_flu_to_ned_frd(quat_from_euler(...)))`` on
    plain floats, the same operations in the same order (the same numbers; tested)."""
    cr, sr = math.cos(roll_rad / 2.0), math.sin(roll_rad / 2.0)
    cp, sp = math.cos(pitch_rad / 2.0), math.sin(pitch_rad / 2.0)
    cy, sy = math.cos(yaw_rad / 2.0), math.sin(yaw_rad / 2.0)
    w = cr * cp * cy + sr * sp * sy
    x = sr * cp * cy - cr * sp * sy
    y = cr * sp * cy + sr * cp * sy
    z = cr * cp * sy - sr * sp * cy
    if w < 0.0:  # quat_from_euler: w >= 0
        w, x, y, z = -w, -x, -y, -z
    h = _SQRT_HALF
    w, x, y, z = h * (w + z), h * (x + y), h * (x - y), h * (w - z)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n) or n < 1e-9:  # cannot happen for finite angles; as quat_normalize
        raise ValueError(f"quat_wxyz: {[w, x, y, z]} must be finite and non-zero")
    w, x, y, z = w / n, x / n, y / n, z / n
    return (-w, -x, -y, -z) if w < 0.0 else (w, x, y, z)


_SQRT_HALF = math.sqrt(0.5)


def set_attitude_target_msg(
    target: AttitudeTarget, time_boot_ms: int, target_system: int, target_component: int
) -> mavlink.MAVLink_set_attitude_target_message:
    return mavlink.MAVLink_set_attitude_target_message(
        int(time_boot_ms) & 0xFFFFFFFF,
        target_system,
        target_component,
        target.type_mask,
        list(target.q_wxyz),
        0.0,
        0.0,
        0.0,
        target.thrust,
    )


# -- telemetry in ------------------------------------------------------------------------------


def _vec(*values: float) -> np.ndarray:
    return np.array([float(v) for v in values])


def _valid_quat(q: ArrayLike) -> np.ndarray | None:
    arr = np.asarray(q, dtype=float)
    if arr.shape != (4,) or not np.all(np.isfinite(arr)) or np.linalg.norm(arr) < 0.5:
        return None
    return quat_normalize(arr)


def odometry_to_state(msg: Message, t_s: float) -> VehicleState | None:
    """ODOMETRY (pose frame LOCAL_NED or LOCAL_FRD) -> ENU :class:`VehicleState` at ``t_s``.

    Velocity in a world frame (child_frame_id LOCAL_NED/LOCAL_FRD, PX4's EKF2) is converted
    directly; in a body frame (BODY_FRD, or BODY_NED from older PX4) it is rotated into the world
    with the message's attitude. Unknown velocity becomes NaN. Returns None for other pose frames
    or a non-finite position.
    """
    if msg.frame_id not in _WORLD_FRAMES:
        return None
    pos = frames.ned_to_enu(_vec(msg.x, msg.y, msg.z))
    if not np.all(np.isfinite(pos)):
        return None
    q_ned = _valid_quat(msg.q)
    q_enu = None if q_ned is None else quat_normalize(frames.quat_ned_frd_to_enu_flu(q_ned))
    v = _vec(msg.vx, msg.vy, msg.vz)
    if msg.child_frame_id in _WORLD_FRAMES:
        vel = frames.ned_to_enu(v)
    elif msg.child_frame_id in _BODY_FRAMES and q_enu is not None:
        vel = rotate(q_enu, frames.frd_to_flu(v))
    else:
        vel = np.full(3, np.nan)
    return VehicleState(
        t_s=t_s,
        pos_m=pos,
        vel_m_s=vel,
        yaw_rad=yaw_from_quat(q_enu) if q_enu is not None else float("nan"),
        quat_wxyz=q_enu,
    )


def attitude_enu(attitude_quaternion: Message | None = None, attitude: Message | None = None) -> np.ndarray | None:
    """Body FLU -> ENU quaternion from ATTITUDE_QUATERNION (preferred) or ATTITUDE; None if neither is usable."""
    if attitude_quaternion is not None:
        q_ned = _valid_quat(
            [attitude_quaternion.q1, attitude_quaternion.q2, attitude_quaternion.q3, attitude_quaternion.q4]
        )
        if q_ned is not None:
            return quat_normalize(frames.quat_ned_frd_to_enu_flu(q_ned))
    if attitude is not None and all(math.isfinite(v) for v in (attitude.roll, attitude.pitch, attitude.yaw)):
        r, p, y = frames.euler_ned_frd_to_enu_flu(attitude.roll, attitude.pitch, attitude.yaw)
        return quat_from_euler(r, p, y)
    return None


def local_position_to_state(
    lpos: Message, t_s: float, attitude_quaternion: Message | None = None, attitude: Message | None = None
) -> VehicleState:
    """LOCAL_POSITION_NED (+ ATTITUDE_QUATERNION, else ATTITUDE) -> ENU :class:`VehicleState`."""
    pos = frames.ned_to_enu(_vec(lpos.x, lpos.y, lpos.z))
    vel = frames.ned_to_enu(_vec(lpos.vx, lpos.vy, lpos.vz))
    q_enu = attitude_enu(attitude_quaternion, attitude)
    yaw = yaw_from_quat(q_enu) if q_enu is not None else float("nan")
    return VehicleState(t_s=t_s, pos_m=pos, vel_m_s=vel, yaw_rad=yaw, quat_wxyz=q_enu)


# -- vision out --------------------------------------------------------------------------------


class VisionMessage(str, Enum):
    """How mocap poses are sent to the vehicle."""

    VISION_POSITION_ESTIMATE = "vision_position_estimate"
    ODOMETRY = "odometry"


class VisionFrame(str, Enum):
    """ODOMETRY frame_id for vision: LOCAL_FRD (world z down, heading arbitrary: mocap rooms) or LOCAL_NED."""

    LOCAL_FRD = "local_frd"
    LOCAL_NED = "local_ned"


def _check_pose(
    t_s: float, pos_enu: ArrayLike, quat_enu_flu: ArrayLike, who: str
) -> tuple[int, np.ndarray, np.ndarray]:
    t = _finite("t_s", t_s, who)
    if t < 0:
        raise SetpointError(f"{who}: t_s {t} is negative; nothing sent")
    pos = np.asarray(pos_enu, dtype=float)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise SetpointError(f"{who}: position {pos.tolist()} is not a finite 3-vector; nothing sent")
    q = np.asarray(quat_enu_flu, dtype=float)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1.0) > 0.1:
        raise SetpointError(f"{who}: quaternion {q.tolist()} is not a finite unit quaternion; nothing sent")
    return (
        int(round(t * 1e6)),
        frames.enu_to_ned(pos),
        quat_normalize(frames.quat_enu_flu_to_ned_frd(quat_normalize(q))),
    )


def _covariance(pos_var_m2: float | None, att_var_rad2: float | None) -> list[float]:
    cov = [0.0] * 21
    if pos_var_m2 is None or att_var_rad2 is None:
        cov[0] = float("nan")  # unknown: the vehicle uses its own noise parameters (EKF2_EVP_NOISE ...)
        return cov
    for i in (0, 6, 11):
        cov[i] = float(pos_var_m2)
    for i in (15, 18, 20):
        cov[i] = float(att_var_rad2)
    return cov


def vision_position_estimate_msg(
    t_s: float,
    pos_enu: ArrayLike,
    quat_enu_flu: ArrayLike,
    *,
    reset_counter: int = 0,
    pos_var_m2: float | None = None,
    att_var_rad2: float | None = None,
    who: str = "vision",
) -> mavlink.MAVLink_vision_position_estimate_message:
    """VISION_POSITION_ESTIMATE: ``usec`` = ``t_s`` in microseconds (our clock), NED position, NED/FRD Euler."""
    usec, pos_ned, q_ned = _check_pose(t_s, pos_enu, quat_enu_flu, who)
    roll, pitch, yaw = euler_from_quat(q_ned)
    return mavlink.MAVLink_vision_position_estimate_message(
        usec,
        *(float(c) for c in pos_ned),
        roll,
        pitch,
        yaw,
        _covariance(pos_var_m2, att_var_rad2),
        reset_counter & 0xFF,
    )


def vision_odometry_msg(
    t_s: float,
    pos_enu: ArrayLike,
    quat_enu_flu: ArrayLike,
    *,
    vel_enu: ArrayLike | None = None,
    frame: VisionFrame = VisionFrame.LOCAL_FRD,
    reset_counter: int = 0,
    pos_var_m2: float | None = None,
    att_var_rad2: float | None = None,
    quality: int = 100,
    who: str = "vision",
) -> mavlink.MAVLink_odometry_message:
    """ODOMETRY with estimator VISION: NED/FRD pose; velocity (world) only if given, else NaN (BODY_FRD)."""
    usec, pos_ned, q_ned = _check_pose(t_s, pos_enu, quat_enu_flu, who)
    frame_id = MAV_FRAME_LOCAL_FRD if VisionFrame(frame) == VisionFrame.LOCAL_FRD else MAV_FRAME_LOCAL_NED
    nan = float("nan")
    if vel_enu is not None:
        v = np.asarray(vel_enu, dtype=float)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise SetpointError(f"{who}: velocity {v.tolist()} is not a finite 3-vector; nothing sent")
        vel = [float(c) for c in frames.enu_to_ned(v)]
        child = frame_id
        vel_cov = [0.0] * 21
        vel_cov[0] = nan
    else:
        vel = [nan, nan, nan]
        child = MAV_FRAME_BODY_FRD
        vel_cov = [nan] * 21
    return mavlink.MAVLink_odometry_message(
        usec,
        frame_id,
        child,
        *(float(c) for c in pos_ned),
        [float(c) for c in q_ned],
        *vel,
        nan,
        nan,
        nan,
        _covariance(pos_var_m2, att_var_rad2),
        vel_cov,
        reset_counter & 0xFF,
        MAV_ESTIMATOR_TYPE_VISION,
        max(-1, min(100, int(quality))),
    )
