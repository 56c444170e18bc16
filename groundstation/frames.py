"""The one place where the ENU/FLU world meets PX4's NED/FRD (docs/design.md section 2).

Inside the project everything is ENU (x east, y north, z up) with FLU body axes. PX4 and
MAVLink speak NED (x north, y east, z down) with FRD body axes. Every MAVLink message in or
out goes through these functions; nothing else converts frames.

Quaternions are ``(w, x, y, z)`` and rotate body vectors into the world frame.
"""

from __future__ import annotations

import math

import numpy as np

_SQRT_HALF = math.sqrt(0.5)


def enu_to_ned(vec_enu: np.ndarray) -> np.ndarray:
    """Position/velocity/acceleration ENU -> NED: ``(x, y, z) -> (y, x, -z)``."""
    v = np.asarray(vec_enu, dtype=float)
    return np.array([v[1], v[0], -v[2]])


def ned_to_enu(vec_ned: np.ndarray) -> np.ndarray:
    """Position/velocity/acceleration NED -> ENU: ``(n, e, d) -> (e, n, -d)``."""
    v = np.asarray(vec_ned, dtype=float)
    return np.array([v[1], v[0], -v[2]])


def flu_to_frd(vec_flu: np.ndarray) -> np.ndarray:
    """Body vector (or body rates) FLU -> FRD: ``(x, y, z) -> (x, -y, -z)``."""
    v = np.asarray(vec_flu, dtype=float)
    return np.array([v[0], -v[1], -v[2]])


frd_to_flu = flu_to_frd  # the map is its own inverse


def quat_enu_flu_to_ned_frd(q_wxyz: np.ndarray) -> np.ndarray:
    """Attitude body FLU -> world ENU as body FRD -> world NED.

    ``q_ned_frd = q(ENU->NED) * q_enu_flu * q(FRD->FLU)``, which works out to
    ``sqrt(1/2) * (w + z, x + y, x - y, w - z)`` (docs/px4-mavlink.md section 4).
    """
    w, x, y, z = (float(c) for c in q_wxyz)
    q_ned_frd: np.ndarray = _SQRT_HALF * np.array([w + z, x + y, x - y, w - z])
    return q_ned_frd


def quat_ned_frd_to_enu_flu(q_wxyz: np.ndarray) -> np.ndarray:
    """Inverse of :func:`quat_enu_flu_to_ned_frd` (the map is an involution: same formula)."""
    return quat_enu_flu_to_ned_frd(q_wxyz)


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def euler_enu_flu_to_ned_frd(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, float, float]:
    """ZYX Euler angles FLU/ENU -> FRD/NED: roll kept, pitch negated, ``yaw_ned = pi/2 - yaw_enu``."""
    return roll_rad, -pitch_rad, wrap_pi(math.pi / 2.0 - yaw_rad)


def euler_ned_frd_to_enu_flu(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, float, float]:
    """ZYX Euler angles FRD/NED -> FLU/ENU (inverse of :func:`euler_enu_flu_to_ned_frd`)."""
    return roll_rad, -pitch_rad, wrap_pi(math.pi / 2.0 - yaw_rad)


def thrust_to_px4(thrust_normalized: float) -> float:
    """Normalized collective thrust [0, 1] along body +z (FLU, up) as PX4's ``thrust`` field.

    PX4's SET_ATTITUDE_TARGET ``thrust`` is the same magnitude (``thrust_body z = -thrust`` in FRD);
    it is clamped to [0, 1] and a non-finite value becomes 0 so that nothing unsafe is ever sent.
    """
    if not math.isfinite(thrust_normalized):
        return 0.0
    return min(1.0, max(0.0, float(thrust_normalized)))
