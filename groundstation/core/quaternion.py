"""Quaternions and their rotation matrices (numpy + math only): the ground station's one implementation.

Quaternions are ``(w, x, y, z)`` Hamilton quaternions named ``quat_wxyz``; ``q`` rotates vectors of the
body frame into the reference frame (``v_ref = R(q) v_body``). Euler angles are ZYX:
``R = Rz(yaw) Ry(pitch) Rx(roll)``. The functions are frame-agnostic: in the control core the frames
are body FLU -> world ENU (docs/architecture.md); the link uses the same functions on NED/FRD
quaternions, and converting between the conventions is done only by :mod:`groundstation.frames`.

Every function that reads a quaternion normalizes it first (``quat_multiply`` and ``quat_conjugate``
excepted: they are exact algebra), so a quaternion that drifted from unit norm still gives a proper
rotation; a zero or non-finite quaternion raises ``ValueError``. Quaternions returned are unit
with ``w >= 0`` (``q`` and ``-q`` are the same rotation), except from ``quat_multiply`` and
``quat_conjugate``.
"""

from __future__ import annotations

import math

import numpy as np

_MIN_NORM = 1e-9
"""Below this norm a quaternion has no usable direction."""

_GIMBAL_LOCK_SIN_PITCH = 1.0 - 1e-12
"""``|sin(pitch)|`` above which roll and yaw are not separable (roll is reported as 0)."""


def quat_normalize(quat_wxyz: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` with ``w >= 0`` (the same rotation).

    Raises:
        ValueError: for a zero (norm < 1e-9) or non-finite input.
    """
    q = np.asarray(quat_wxyz, dtype=float).reshape(4)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or n < _MIN_NORM:
        raise ValueError(f"quat_wxyz: {q.tolist()} must be finite and non-zero")
    q = q / n
    out: np.ndarray = -q if q[0] < 0.0 else q
    return out


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)``, ``w >= 0``, of the ZYX Euler angles: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = math.cos(roll_rad / 2.0), math.sin(roll_rad / 2.0)
    cp, sp = math.cos(pitch_rad / 2.0), math.sin(pitch_rad / 2.0)
    cy, sy = math.cos(yaw_rad / 2.0), math.sin(yaw_rad / 2.0)
    q = np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )
    return -q if q[0] < 0.0 else q


def euler_from_quat(quat_wxyz: np.ndarray) -> tuple[float, float, float]:
    """ZYX Euler ``(roll, pitch, yaw)`` [rad] of a quaternion (normalized first).

    Pitch is in ``[-pi/2, pi/2]``; at the gimbal lock (``|sin(pitch)| > 1 - 1e-12``) only yaw -/+ roll
    is defined: roll is returned as 0 and the whole angle as yaw.
    """
    w, x, y, z = (float(c) for c in quat_normalize(quat_wxyz))
    sp = 2.0 * (w * y - x * z)  # -R[2, 0]
    sp = min(1.0, max(-1.0, sp))
    pitch = math.asin(sp)
    if abs(sp) > _GIMBAL_LOCK_SIN_PITCH:
        roll = 0.0
        yaw = math.atan2(-(2.0 * (x * y - w * z)), 1.0 - 2.0 * (x * x + z * z))  # atan2(-R[0, 1], R[1, 1])
    else:
        roll = math.atan2(2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))  # atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))  # atan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def yaw_from_quat(quat_wxyz: np.ndarray) -> float:
    """Heading [rad] of a quaternion (normalized first): the angle of the body x axis projected on the
    reference xy plane, counter-clockwise about the reference z axis (the ZYX yaw away from gimbal lock)."""
    w, x, y, z = (float(c) for c in quat_normalize(quat_wxyz))
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (rotate by ``b`` first, then by ``a``); not normalized."""
    aw, ax, ay, az = (float(c) for c in a)
    bw, bx, by, bz = (float(c) for c in b)
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate ``(w, -x, -y, -z)``: the inverse rotation of a unit quaternion."""
    q = np.asarray(q, dtype=float)
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_to_matrix(quat_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R`` (3x3) with ``v_ref = R @ v_body`` of a quaternion (normalized first)."""
    w, x, y, z = (float(c) for c in quat_normalize(quat_wxyz))
    return np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )


def quat_from_matrix(r: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)``, ``w >= 0``, of a rotation matrix (Shepperd's method)."""
    m = np.asarray(r, dtype=float)
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    return quat_normalize(np.array(q, dtype=float))


def rotate(quat_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R(q) @ v``: a body vector expressed in the reference frame."""
    v_ref: np.ndarray = quat_to_matrix(quat_wxyz) @ np.asarray(v, dtype=float)
    return v_ref


def is_rotation_matrix(r: np.ndarray, tol: float = 1e-6) -> bool:
    """True for a proper rotation matrix: 3x3, orthonormal and determinant +1, each to ``tol``."""
    m = np.asarray(r, dtype=float)
    return (
        m.shape == (3, 3)
        and bool(np.allclose(m @ m.T, np.eye(3), atol=tol))
        and abs(float(np.linalg.det(m)) - 1.0) < tol
    )


rot_from_quat = quat_to_matrix
"""The control core's name for :func:`quat_to_matrix`."""

quat_from_rot = quat_from_matrix
"""The control core's name for :func:`quat_from_matrix`."""
