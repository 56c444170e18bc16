"""The simulator's own ENU/FLU <-> NED/FRD conversion, for every MAVLink message in or out.

Inside the simulator everything is ENU (x east, y north, z up) with FLU body axes; PX4 speaks NED
(x north, y east, z down) with FRD body axes. The ground station has its conversion in
``groundstation/frames.py``; this one is derived separately, from the axes themselves, and is
deliberately not shared: in the loopback tests between the ground station and this simulator each
side converts with its own code, so a sign error on either side shows up instead of cancelling.

Derivation. Each frame change is a proper rotation, written as the matrix whose rows are the new
axes in old coordinates:

* world ``ENU -> NED``: north = ENU y, east = ENU x, down = -(ENU z);
* body ``FLU -> FRD``: front = x, right = -(left), down = -(up).

A vector converts with that matrix. Both matrices are signed permutations, so they are applied as
such (one signed entry per row, never ``0 * x``: a NaN in one axis, meaning "not set" in a
setpoint, stays in that axis). An attitude ``q`` (body FLU -> world ENU) becomes
``q_ned_frd = q(ENU -> NED) * q * q(FRD -> FLU)`` (Hamilton products); both constant rotations
are half-turns (about the bisector of ENU x and y, and about body x), whose quaternions have
``w = 0`` and the unit axis as vector part. Their product with ``q`` is linear in q's four
coefficients; the 4 x 4 matrix of that map is built below from the two constants, and it turns out
to hold exactly two entries ``+-1/sqrt(2)`` per row, which is how it is evaluated. The signs of the
two constants (a quaternion and its negative are the same rotation) are chosen so that the level
east-facing attitude maps to ``w > 0``: heading east is NED yaw +90 deg,
``q = sqrt(1/2) (1, 0, 0, 1)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..rotations import Quat, quat_multiply

Matrix3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]

# rows: the new axes in old coordinates
ENU_TO_NED: Matrix3 = (
    (0.0, 1.0, 0.0),  # north = ENU y
    (1.0, 0.0, 0.0),  # east = ENU x
    (0.0, 0.0, -1.0),  # down = -ENU z
)
FLU_TO_FRD: Matrix3 = (
    (1.0, 0.0, 0.0),  # front = x
    (0.0, -1.0, 0.0),  # right = -left
    (0.0, 0.0, -1.0),  # down = -up
)

_HALF_SQRT2 = math.sqrt(0.5)
Q_ENU_TO_NED: Quat = (0.0, _HALF_SQRT2, _HALF_SQRT2, 0.0)
"""Half-turn about the bisector (1, 1, 0)/sqrt(2) of ENU x and y: swaps x and y, flips z."""
Q_FRD_TO_FLU: Quat = (0.0, -1.0, 0.0, 0.0)
"""Half-turn about body x: flips y and z (sign: see the module docstring)."""


def _signed_permutation(m: Matrix3) -> tuple[tuple[int, float], ...]:
    """(source index, sign) of each row of a signed permutation matrix."""
    rows = []
    for row in m:
        nonzero = [(k, c) for k, c in enumerate(row) if c != 0.0]
        assert len(nonzero) == 1 and abs(nonzero[0][1]) == 1.0, "not a signed permutation"
        rows.append(nonzero[0])
    return tuple(rows)


def _quaternion_map(left: Quat, right: Quat) -> tuple[tuple[tuple[int, float], tuple[int, float]], ...]:
    """``q -> left * q * right`` as, per output coefficient, two (index, +-1) terms and a common
    factor ``1/sqrt(2)`` (the constants are unit quaternions with two non-zero coefficients
    ``+-1/sqrt(2)`` and one ``+-1``, so every entry of the map is 0 or +-1/sqrt(2))."""
    basis = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    columns = [quat_multiply(quat_multiply(left, e), right) for e in basis]
    rows = []
    for i in range(4):
        terms = [(j, columns[j][i] / _HALF_SQRT2) for j in range(4) if abs(columns[j][i]) > 1e-12]
        assert len(terms) == 2 and all(abs(abs(c) - 1.0) < 1e-12 for _, c in terms), "unexpected map"
        (j0, c0), (j1, c1) = terms
        rows.append(((j0, math.copysign(1.0, c0)), (j1, math.copysign(1.0, c1))))
    return tuple(rows)


def _transpose(m: Matrix3) -> Matrix3:
    """The inverse of a rotation matrix."""
    return ((m[0][0], m[1][0], m[2][0]), (m[0][1], m[1][1], m[2][1]), (m[0][2], m[1][2], m[2][2]))


_NED_FROM_ENU = _signed_permutation(ENU_TO_NED)
_ENU_FROM_NED = _signed_permutation(_transpose(ENU_TO_NED))
_FRD_FROM_FLU = _signed_permutation(FLU_TO_FRD)
_FLU_FROM_FRD = _signed_permutation(_transpose(FLU_TO_FRD))
_QUAT_NED_FROM_ENU = _quaternion_map(Q_ENU_TO_NED, Q_FRD_TO_FLU)
# inverse: q = conj(Q_ENU_TO_NED) * q_ned * conj(Q_FRD_TO_FLU)
_QUAT_ENU_FROM_NED = _quaternion_map(
    (Q_ENU_TO_NED[0], -Q_ENU_TO_NED[1], -Q_ENU_TO_NED[2], -Q_ENU_TO_NED[3]),
    (Q_FRD_TO_FLU[0], -Q_FRD_TO_FLU[1], -Q_FRD_TO_FLU[2], -Q_FRD_TO_FLU[3]),
)


def _apply(perm: tuple[tuple[int, float], ...], v: Sequence[float] | np.ndarray) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return np.array([sign * a[k] for k, sign in perm])


def _apply_quat(
    rows: tuple[tuple[tuple[int, float], tuple[int, float]], ...], q: Sequence[float] | np.ndarray
) -> np.ndarray:
    c = [float(x) for x in q]
    q_out: np.ndarray = _HALF_SQRT2 * np.array([s0 * c[j0] + s1 * c[j1] for (j0, s0), (j1, s1) in rows])
    return q_out


def enu_to_ned(vec_enu: Sequence[float] | np.ndarray) -> np.ndarray:
    """World vector (position, velocity, acceleration) ENU -> NED."""
    return _apply(_NED_FROM_ENU, vec_enu)


def ned_to_enu(vec_ned: Sequence[float] | np.ndarray) -> np.ndarray:
    """World vector NED -> ENU."""
    return _apply(_ENU_FROM_NED, vec_ned)


def flu_to_frd(vec_flu: Sequence[float] | np.ndarray) -> np.ndarray:
    """Body vector (or body rates) FLU -> FRD."""
    return _apply(_FRD_FROM_FLU, vec_flu)


def frd_to_flu(vec_frd: Sequence[float] | np.ndarray) -> np.ndarray:
    """Body vector (or body rates) FRD -> FLU."""
    return _apply(_FLU_FROM_FRD, vec_frd)


def quat_enu_flu_to_ned_frd(q_wxyz: Sequence[float] | np.ndarray) -> np.ndarray:
    """Attitude body FLU -> world ENU as body FRD -> world NED (w, x, y, z)."""
    return _apply_quat(_QUAT_NED_FROM_ENU, q_wxyz)


def quat_ned_frd_to_enu_flu(q_wxyz: Sequence[float] | np.ndarray) -> np.ndarray:
    """Attitude body FRD -> world NED as body FLU -> world ENU (inverse of the above)."""
    return _apply_quat(_QUAT_ENU_FROM_NED, q_wxyz)


def yaw_ned_to_enu(yaw_ned_rad: float) -> float:
    """Heading NED (from north, clockwise seen from above) -> ENU (from east, counter-clockwise),
    in [-pi, pi): the two are complementary angles, ``yaw_enu = pi/2 - yaw_ned``."""
    return (math.pi / 2.0 - yaw_ned_rad + math.pi) % (2.0 * math.pi) - math.pi


def yaw_rate_ned_to_enu(yaw_rate_ned_rad_s: float) -> float:
    """Yaw rate about NED down -> about ENU up (opposite axes)."""
    return -yaw_rate_ned_rad_s


def clamp_thrust(thrust: float) -> float:
    """PX4's normalized collective thrust field: clamped to [0, 1], a non-finite value becomes 0.

    The magnitude is the same in both frames (FLU +z up, FRD -z up).
    """
    if not math.isfinite(thrust):
        return 0.0
    return min(1.0, max(0.0, float(thrust)))
