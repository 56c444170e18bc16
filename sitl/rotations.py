"""Rotations within one frame: ZYX Euler angles, quaternions, matrices (the simulator's only copy).

Convention (docs/architecture.md): ZYX Euler, ``R = Rz(yaw) Ry(pitch) Rx(roll)`` maps body to
world; quaternions ``(w, x, y, z)`` rotate body vectors into the world frame. The formulas hold in
ENU/FLU and in NED/FRD alike; converting between the two is :mod:`sitl.frames`.

The physics' hot paths work on plain floats, so these functions take any sequence and return
tuples; wrap a result in ``np.array`` where an array is needed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Quat = tuple[float, float, float, float]
"""A quaternion ``(w, x, y, z)``."""


def quat_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """Unit quaternion (w, x, y, z) of ``Rz(yaw) Ry(pitch) Rx(roll)`` [rad]."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quat(q_wxyz: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad] of a quaternion (w, x, y, z), normalized here first.

    Inverse of :func:`quat_from_euler` (pitch in [-pi/2, pi/2], roll and yaw in [-pi, pi]).

    Raises:
        ValueError: ``"quaternion: ..."`` for a zero or non-finite quaternion.
    """
    w, x, y, z = (float(c) for c in q_wxyz)  # on floats: a call per telemetry message and setpoint
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError("quaternion: zero or not finite")
    w, x, y, z = w / n, x / n, y / n, z / n
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def quat_multiply(a: Sequence[float], b: Sequence[float]) -> Quat:
    """Hamilton product ``a * b`` of two quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_from_rotation_vector(rx: float, ry: float, rz: float) -> Quat:
    """Quaternion of a rotation by ``|r|`` [rad] about ``r / |r|`` (first order below 1e-12 rad)."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        return (1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz)
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), rx * s, ry * s, rz * s)


def rotation_matrix_from_euler(roll: float, pitch: float, yaw: float) -> tuple[tuple[float, ...], ...]:
    """Rows of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (body -> world)."""
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    sy, cy = math.sin(yaw), math.cos(yaw)
    return (
        (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        (-sp, cp * sr, cp * cr),
    )


def body_rates_from_euler_rates(
    roll: float, pitch: float, roll_rate: float, pitch_rate: float, yaw_rate: float
) -> tuple[float, float, float]:
    """Body angular velocity (p, q, r) [rad/s] from ZYX Euler angle rates [rad/s]."""
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    return (
        roll_rate - yaw_rate * sp,
        pitch_rate * cr + yaw_rate * cp * sr,
        -pitch_rate * sr + yaw_rate * cp * cr,
    )
