"""Rotation helpers within one frame (no frame conversion here: that is groundstation.frames).

ZYX Euler angles, ``R = Rz(yaw) Ry(pitch) Rx(roll)`` body -> world, quaternions ``(w, x, y, z)``.
The same formulas hold in ENU/FLU and in NED/FRD.
"""

from __future__ import annotations

import math

import numpy as np


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    cr, sr = math.cos(roll_rad / 2.0), math.sin(roll_rad / 2.0)
    cp, sp = math.cos(pitch_rad / 2.0), math.sin(pitch_rad / 2.0)
    cy, sy = math.cos(yaw_rad / 2.0), math.sin(yaw_rad / 2.0)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def euler_from_quat(q_wxyz: np.ndarray) -> tuple[float, float, float]:
    """ZYX Euler angles (roll, pitch, yaw) of a unit quaternion (normalized here)."""
    q = np.asarray(q_wxyz, dtype=float)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError("quaternion: zero or not finite")
    w, x, y, z = q / n
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def rotation_matrix(q_wxyz: np.ndarray) -> np.ndarray:
    """Body -> world rotation matrix of a unit quaternion."""
    w, x, y, z = np.asarray(q_wxyz, dtype=float) / float(np.linalg.norm(q_wxyz))
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def finite(x: float) -> bool:
    """True for a finite real number (NaN and inf are False, and so is anything not a number)."""
    try:
        return math.isfinite(x)
    except TypeError:
        return False
