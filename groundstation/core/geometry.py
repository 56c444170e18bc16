"""Angles and rotation matrices (numpy + math only); quaternions are in :mod:`groundstation.core.quaternion`.

Conventions (docs/architecture.md): world ENU, body FLU, ZYX Euler angles with
``R = Rz(yaw) Ry(pitch) Rx(roll)`` mapping body -> world, quaternions ``(w, x, y, z)``
body -> world. A positive pitch tilts the thrust axis (body +z) towards body +x, a positive
roll tilts it towards body -y, as in the paper's eq. (11).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "TWO_PI",
    "angle_diff",
    "euler_zyx_from_rot",
    "rot_x",
    "rot_y",
    "rot_z",
    "rot_zyx",
    "tilt_from_roll_pitch",
    "wrap_angle",
]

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


def tilt_from_roll_pitch(roll_rad: float, pitch_rad: float) -> float:
    """Angle [rad] between the body z axis and world z for ZYX roll/pitch: ``acos(cos r cos p)``."""
    c = math.cos(roll_rad) * math.cos(pitch_rad)
    return math.acos(min(1.0, max(-1.0, c)))
