"""Angles, rotations and quaternions (numpy + math only).

Conventions (docs/architecture.md): world ENU, body FLU, ZYX Euler angles with
``R = Rz(yaw) Ry(pitch) Rx(roll)`` mapping body -> world, quaternions ``(w, x, y, z)``
body -> world. A positive pitch tilts the thrust axis (body +z) towards body +x, a positive
roll tilts it towards body -y, as in the paper's eq. (11).
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle [rad] to ``[-pi, pi)``."""
    return (float(angle_rad) + math.pi) % TWO_PI - math.pi


def angle_diff(a_rad: float, b_rad: float) -> float:
    """Circular difference ``a - b`` [rad] in ``[-pi, pi)`` (the shortest signed rotation b -> a)."""
    return wrap_angle(float(a_rad) - float(b_rad))


def rot_x(angle_rad: float) -> np.ndarray:
    """Rotation about x by ``angle_rad`` (3x3)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle_rad: float) -> np.ndarray:
    """Rotation about y by ``angle_rad`` (3x3)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle_rad: float) -> np.ndarray:
    """Rotation about z by ``angle_rad`` (3x3)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_zyx(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Body -> world rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` (3x3)."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def euler_zyx_from_rot(rot: np.ndarray) -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` [rad] of a body -> world rotation ``Rz(yaw) Ry(pitch) Rx(roll)``.

    Pitch is in ``[-pi/2, pi/2]``; at the gimbal lock (|pitch| = pi/2) roll is returned as 0.
    """
    r = np.asarray(rot, dtype=float)
    sp = -float(r[2, 0])
    sp = min(1.0, max(-1.0, sp))
    pitch = math.asin(sp)
    if abs(sp) > 1.0 - 1e-12:
        # Gimbal lock: only yaw -/+ roll is defined; put it all in yaw.
        roll = 0.0
        yaw = math.atan2(-float(r[0, 1]), float(r[1, 1]))
    else:
        roll = math.atan2(float(r[2, 1]), float(r[2, 2]))
        yaw = math.atan2(float(r[1, 0]), float(r[0, 0]))
    return roll, pitch, yaw


def quat_normalize(quat_wxyz: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` with ``w >= 0``; raises ValueError for a zero or non-finite input."""
    q = np.asarray(quat_wxyz, dtype=float).reshape(4)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or n < 1e-12:
        raise ValueError("quat_wxyz: must be finite and non-zero")
    q = q / n
    return -q if q[0] < 0.0 else q


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Quaternion ``(w, x, y, z)`` of ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    q = np.array(
        [
            cy * cp * cr + sy * sp * sr,
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
        ]
    )
    return -q if q[0] < 0.0 else q


def rot_from_quat(quat_wxyz: np.ndarray) -> np.ndarray:
    """Body -> world rotation matrix of a quaternion ``(w, x, y, z)`` (normalized first)."""
    w, x, y, z = quat_normalize(quat_wxyz)
    return np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )


def quat_from_rot(rot: np.ndarray) -> np.ndarray:
    """Quaternion ``(w, x, y, z)``, ``w >= 0``, of a rotation matrix (Shepperd's method)."""
    m = np.asarray(rot, dtype=float)
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s])
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    return quat_normalize(q)


def euler_from_quat(quat_wxyz: np.ndarray) -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` [rad] (ZYX) of a quaternion ``(w, x, y, z)``."""
    return euler_zyx_from_rot(rot_from_quat(quat_wxyz))


def yaw_from_quat(quat_wxyz: np.ndarray) -> float:
    """Heading [rad, ENU, counter-clockwise from world x] of a quaternion ``(w, x, y, z)``.

    This is the ZYX yaw: the angle of the body x axis projected on the world xy plane.
    """
    w, x, y, z = quat_normalize(quat_wxyz)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def tilt_from_roll_pitch(roll_rad: float, pitch_rad: float) -> float:
    """Angle [rad] between the body z axis and world z for ZYX roll/pitch: ``acos(cos r cos p)``."""
    c = math.cos(roll_rad) * math.cos(pitch_rad)
    return math.acos(min(1.0, max(-1.0, c)))
