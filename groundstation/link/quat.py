"""Small quaternion / rotation helpers (numpy only, no frame conventions).

Quaternions are ``(w, x, y, z)`` Hamilton quaternions; ``q`` rotates vectors of the body frame into
the reference frame (``v_ref = R(q) v_body``). Euler angles are ZYX: ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
Which frames these are (ENU/FLU or NED/FRD) is decided by the caller; converting between
conventions is done only by :mod:`groundstation.frames`.
"""

from __future__ import annotations

import math

import numpy as np


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """ZYX Euler angles -> unit quaternion ``(w, x, y, z)``."""
    cr, sr = math.cos(roll_rad / 2.0), math.sin(roll_rad / 2.0)
    cp, sp = math.cos(pitch_rad / 2.0), math.sin(pitch_rad / 2.0)
    cy, sy = math.cos(yaw_rad / 2.0), math.sin(yaw_rad / 2.0)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def euler_from_quat(q_wxyz: np.ndarray) -> tuple[float, float, float]:
    """Unit quaternion -> ZYX Euler ``(roll, pitch, yaw)`` [rad]; pitch clamped at +-pi/2."""
    w, x, y, z = (float(c) for c in q_wxyz)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def yaw_from_quat(q_wxyz: np.ndarray) -> float:
    """Heading of the body x axis about the reference z axis [rad]."""
    return euler_from_quat(q_wxyz)[2]


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``)."""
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
    """Inverse of a unit quaternion."""
    q = np.asarray(q, dtype=float)
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion with non-negative w (the same rotation); raises ValueError on a zero/non-finite input."""
    q = np.asarray(q, dtype=float)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError(f"quaternion {q.tolist()} has no direction")
    q = q / n
    return -q if q[0] < 0.0 else q


def quat_to_matrix(q_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R`` with ``v_ref = R @ v_body``."""
    w, x, y, z = (float(c) for c in q_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_from_matrix(r: np.ndarray) -> np.ndarray:
    """Rotation matrix -> unit quaternion (Shepperd's method), w >= 0."""
    m = np.asarray(r, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2.0
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2.0
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2.0
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    return quat_normalize(np.array(q))


def rotate(q_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R(q) @ v``: a body vector expressed in the reference frame."""
    return quat_to_matrix(q_wxyz) @ np.asarray(v, dtype=float)


def is_rotation_matrix(r: np.ndarray, tol: float = 1e-6) -> bool:
    """True for a proper rotation (orthonormal, determinant +1)."""
    m = np.asarray(r, dtype=float)
    return m.shape == (3, 3) and bool(np.allclose(m @ m.T, np.eye(3), atol=tol)) and abs(np.linalg.det(m) - 1.0) < tol
