"""Virtual-structure formation of two vehicles (paper Section II, eqs. (1)-(6)).

Formation variables, eq. (1): ``q = [x_F, y_F, z_F, alpha_F, beta_F, rho_F]`` where
``q_p = (x_F, y_F, z_F)`` is the position of vehicle 1 (index 0) [m], ``alpha_F`` the angle of
the projection of the line vehicle 1 -> vehicle 2 on the xy plane from world x [rad],
``beta_F`` the elevation of that line above the xy plane [rad] (positive: vehicle 2 higher),
``rho_F`` the distance between the two vehicles [m].

Robot-space vectors are stacked ``x = [x_1, y_1, z_1, x_2, y_2, z_2]`` (index 0 first).

The unit vector along the structure is ``u(alpha, beta) = [c_a c_b, s_a c_b, s_b]``; with
``e_alpha = [-s_a, c_a, 0]`` and ``e_beta = [-c_a s_b, -s_a s_b, c_b]`` the three vectors
``(e_alpha, e_beta, u)`` are orthonormal, so ``J_c^{-1} = [rho c_b e_alpha, rho e_beta, u]``
(eq. (6)) inverts in closed form: ``J_c = diag(1/(rho c_b), 1/rho, 1) [e_alpha e_beta u]^T``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from groundstation.core.types import PayloadReference

if TYPE_CHECKING:  # pragma: no cover
    from groundstation.core.params import PayloadGeometry

Row3 = tuple[float, float, float]
"""One row of a 3x3 matrix of plain floats (the control step's fast path)."""

MIN_RHO_M = 1e-3
"""Floor on ``rho`` [m] and on ``rho cos(beta)`` [m] in :func:`jacobian` (keeps it finite when
the vehicles coincide or are vertically above each other; eq. (4) is singular there)."""


@dataclass(frozen=True)
class FormationReference:
    """Desired formation state and its time derivatives (input of the kinematic law eq. (3)).

    Attributes:
        q_des: ``[x_F, y_F, z_F, alpha_F, beta_F, rho_F]`` [m, m, m, rad, rad, m], shape (6,).
        q_des_dot: time derivative [per s], shape (6,).
        q_des_ddot: second time derivative [per s^2], shape (6,).
    """

    q_des: np.ndarray
    q_des_dot: np.ndarray
    q_des_ddot: np.ndarray


def bar_direction(alpha_rad: float, beta_rad: float) -> np.ndarray:
    """Unit vector ``u = [c_a c_b, s_a c_b, s_b]`` from vehicle 1 towards vehicle 2."""
    ca, sa = math.cos(alpha_rad), math.sin(alpha_rad)
    cb, sb = math.cos(beta_rad), math.sin(beta_rad)
    return np.array([ca * cb, sa * cb, sb])


def formation_from_positions(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Forward map eq. (4): vehicle positions [m] -> formation variables ``q`` (6,).

    Uses the two-argument ``atan2`` (the paper's ``atan2(a / b)`` is a typo, docs/design.md).
    ``alpha`` is in ``[-pi, pi]``, ``beta`` in ``[-pi/2, pi/2]``.
    """
    p1 = np.asarray(x1, dtype=float).tolist()
    p2 = np.asarray(x2, dtype=float).tolist()
    return np.array(formation_from_positions_f(p1, p2))


def formation_from_positions_f(x1: list[float], x2: list[float]) -> list[float]:
    """:func:`formation_from_positions` on plain floats (3 each in, 6 out; the control step's fast path)."""
    dx = x2[0] - x1[0]
    dy = x2[1] - x1[1]
    dz = x2[2] - x1[2]
    horiz = math.hypot(dx, dy)
    return [
        x1[0],
        x1[1],
        x1[2],
        math.atan2(dy, dx),  # eq. (4)
        math.atan2(dz, horiz),  # eq. (4)
        math.sqrt(horiz * horiz + dz * dz),  # eq. (4)
    ]


def positions_from_formation(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of eq. (4): ``x_1 = q_p``, ``x_2 = q_p + rho u(alpha, beta)`` [m]."""
    q = np.asarray(q, dtype=float)
    x1 = q[0:3].copy()
    x2 = x1 + float(q[5]) * bar_direction(float(q[3]), float(q[4]))
    return x1, x2


def inverse_jacobian_c(q: np.ndarray) -> np.ndarray:
    """``J_c^{-1}(q)`` of eq. (6) (3x3): ``d(x_2 - x_1) / d(alpha, beta, rho)``."""
    return np.array(inverse_jacobian_c_f(float(q[3]), float(q[4]), float(q[5])))


def inverse_jacobian_c_f(a: float, b: float, r: float) -> tuple[Row3, Row3, Row3]:
    """:func:`inverse_jacobian_c` of ``(alpha, beta, rho)`` as three row tuples (plain floats)."""
    ca, sa = math.cos(a), math.sin(a)
    cb, sb = math.cos(b), math.sin(b)
    return (  # eq. (6)
        (-r * sa * cb, -r * ca * sb, ca * cb),
        (r * ca * cb, -r * sa * sb, sa * cb),
        (0.0, r * cb, sb),
    )


def inverse_jacobian(q: np.ndarray) -> np.ndarray:
    """``J^{-1}(q)`` of eq. (5) (6x6): ``x_dot = J^{-1}(q) q_dot``."""
    jinv = np.zeros((6, 6))
    jinv[0:3, 0:3] = np.eye(3)  # eq. (5)
    jinv[3:6, 0:3] = np.eye(3)
    jinv[3:6, 3:6] = inverse_jacobian_c(q)  # eq. (6)
    return jinv


def jacobian_c(q: np.ndarray) -> np.ndarray:
    """``J_c(q) = (J_c^{-1})^{-1}`` in closed form (3x3): ``d(alpha, beta, rho) / d(x_2 - x_1)``.

    Near the singularities (``rho -> 0`` or ``|beta| -> pi/2``) ``rho`` and ``rho cos(beta)``
    are floored at :data:`MIN_RHO_M` so that the result stays finite (the formation is then
    ill defined anyway).
    """
    return np.array(jacobian_c_f(float(q[3]), float(q[4]), float(q[5])))


def jacobian_c_f(a: float, b: float, r: float) -> tuple[Row3, Row3, Row3]:
    """:func:`jacobian_c` of ``(alpha, beta, rho)`` as three row tuples (plain floats)."""
    ca, sa = math.cos(a), math.sin(a)
    cb, sb = math.cos(b), math.sin(b)
    r = max(r, MIN_RHO_M)
    rcb = r * cb
    if abs(rcb) < MIN_RHO_M:
        rcb = MIN_RHO_M if rcb >= 0.0 else -MIN_RHO_M
    return (
        (-sa / rcb, ca / rcb, 0.0),
        (-ca * sb / r, -sa * sb / r, cb / r),
        (ca * cb, sa * cb, sb),
    )


def jacobian(q: np.ndarray) -> np.ndarray:
    """Analytic Jacobian of eq. (4) (6x6): ``q_dot = J(q) x_dot``; ``J = [[I, 0], [-J_c, J_c]]``."""
    jc = jacobian_c(q)
    jac = np.zeros((6, 6))
    jac[0:3, 0:3] = np.eye(3)
    jac[3:6, 0:3] = -jc
    jac[3:6, 3:6] = jc
    return jac


def inverse_jacobian_c_dot(q: np.ndarray, q_dot: np.ndarray) -> np.ndarray:
    """Time derivative of ``J_c^{-1}(q)`` (eq. (6)) along ``q_dot`` (3x3)."""
    rows = inverse_jacobian_c_dot_f(
        float(q[3]), float(q[4]), float(q[5]), float(q_dot[3]), float(q_dot[4]), float(q_dot[5])
    )
    return np.array(rows)


def inverse_jacobian_c_dot_f(a: float, b: float, r: float, ad: float, bd: float, rd: float) -> tuple[Row3, Row3, Row3]:
    """:func:`inverse_jacobian_c_dot` of ``(alpha, beta, rho)`` and their rates, as row tuples."""
    ca, sa = math.cos(a), math.sin(a)
    cb, sb = math.cos(b), math.sin(b)
    # column 1: r cb [-sa, ca, 0]
    k1 = rd * cb - r * sb * bd
    c1 = (-k1 * sa - r * cb * ad * ca, k1 * ca - r * cb * ad * sa, 0.0)
    # column 2: r [-ca sb, -sa sb, cb]
    c2 = (
        -rd * ca * sb + r * (ad * sa * sb - bd * ca * cb),
        -rd * sa * sb + r * (-ad * ca * sb - bd * sa * cb),
        rd * cb - r * bd * sb,
    )
    # column 3: [ca cb, sa cb, sb]
    c3 = (-ad * sa * cb - bd * ca * sb, ad * ca * cb - bd * sa * sb, bd * cb)
    return ((c1[0], c2[0], c3[0]), (c1[1], c2[1], c3[1]), (c1[2], c2[2], c3[2]))


def matvec3(m: tuple[Row3, Row3, Row3], v: list[float]) -> list[float]:
    """``m @ v`` for a 3x3 matrix of row tuples and a 3-vector (plain floats)."""
    v0, v1, v2 = v[0], v[1], v[2]
    r0, r1, r2 = m
    return [
        r0[0] * v0 + r0[1] * v1 + r0[2] * v2,
        r1[0] * v0 + r1[1] * v1 + r1[2] * v2,
        r2[0] * v0 + r2[1] * v1 + r2[2] * v2,
    ]


def inverse_jacobian_dot(q: np.ndarray, q_dot: np.ndarray) -> np.ndarray:
    """``d/dt J^{-1}(q)`` along ``q_dot`` (6x6): only the ``J_c^{-1}`` block moves."""
    out = np.zeros((6, 6))
    out[3:6, 3:6] = inverse_jacobian_c_dot(q, q_dot)
    return out


def formation_rates(x: np.ndarray, x_dot: np.ndarray, x_ddot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Formation variables and derivatives of a robot-space trajectory (all (6,)).

    ``q = f(x)`` (eq. (4)), ``q_dot = J(q) x_dot``, and from
    ``x_ddot = J^{-1} q_ddot + (d/dt J^{-1}) q_dot``:
    ``q_c_ddot = J_c (d_ddot - (d/dt J_c^{-1}) q_c_dot)`` with ``d = x_2 - x_1``.
    """
    q, q_dot, q_ddot = formation_rates_f(
        np.asarray(x, dtype=float).tolist(),
        np.asarray(x_dot, dtype=float).tolist(),
        np.asarray(x_ddot, dtype=float).tolist(),
    )
    return np.array(q), np.array(q_dot), np.array(q_ddot)


def formation_rates_f(
    x: list[float], x_dot: list[float], x_ddot: list[float]
) -> tuple[list[float], list[float], list[float]]:
    """:func:`formation_rates` on plain floats (6 each in and out)."""
    q = formation_from_positions_f(x[0:3], x[3:6])
    jc = jacobian_c_f(q[3], q[4], q[5])
    d_dot = [x_dot[3] - x_dot[0], x_dot[4] - x_dot[1], x_dot[5] - x_dot[2]]
    d_ddot = [x_ddot[3] - x_ddot[0], x_ddot[4] - x_ddot[1], x_ddot[5] - x_ddot[2]]
    qc_dot = matvec3(jc, d_dot)
    q_dot = [x_dot[0], x_dot[1], x_dot[2], *qc_dot]
    corr = matvec3(inverse_jacobian_c_dot_f(q[3], q[4], q[5], qc_dot[0], qc_dot[1], qc_dot[2]), qc_dot)
    qc_ddot = matvec3(jc, [d_ddot[k] - corr[k] for k in range(3)])
    q_ddot = [x_ddot[0], x_ddot[1], x_ddot[2], *qc_ddot]
    return q, q_dot, q_ddot


def payload_offset(alpha_rad: float, beta_rad: float, rho_m: float, cable_length_m: float) -> np.ndarray:
    """``x_bar/q`` of eq. (2) [m]: from vehicle 1 to the payload centre, cables vertical."""
    ca, sa = math.cos(alpha_rad), math.sin(alpha_rad)
    cb, sb = math.cos(beta_rad), math.sin(beta_rad)
    h = 0.5 * rho_m
    return np.array([h * ca * cb, h * sa * cb, h * sb - cable_length_m])  # eq. (2)


def payload_from_formation_f(q: list[float], cable_length_m: float) -> list[float]:
    """:func:`payload_from_formation` on plain floats (the same operations)."""
    ca, sa = math.cos(q[3]), math.sin(q[3])
    cb, sb = math.cos(q[4]), math.sin(q[4])
    h = 0.5 * q[5]
    return [q[0] + h * ca * cb, q[1] + h * sa * cb, q[2] + (h * sb - cable_length_m)]  # eq. (2)


def payload_from_formation(q: np.ndarray, cable_length_m: float) -> np.ndarray:
    """Payload centre eq. (2) [m]: ``x_bar = q_p + x_bar/q`` (internal equilibrium assumed)."""
    q = np.asarray(q, dtype=float)
    centre: np.ndarray = q[0:3] + payload_offset(float(q[3]), float(q[4]), float(q[5]), cable_length_m)
    return centre


def payload_pose_from_formation(q: np.ndarray, cable_length_m: float) -> tuple[np.ndarray, float, float]:
    """``(pos_m, yaw_rad, pitch_rad)`` of the payload implied by ``q`` (eq. (2), Section VI)."""
    q = np.asarray(q, dtype=float)
    return payload_from_formation(q, cable_length_m), float(q[3]), float(q[4])


def formation_reference(
    ref: PayloadReference,
    geometry: PayloadGeometry,
    lift_offset_m: float = 0.0,
    lift_offset_rate_m_s: float = 0.0,
) -> FormationReference:
    """Desired formation from a payload reference (paper Section VI, inverse of eq. (2)).

    ``q_c,des = [yaw, pitch, bar_length]`` and ``q_p,des = x_bar,des - x_bar/q(q_c,des)
    + lift_offset e_z``. Derivatives are analytic: with ``d(q_c) = rho u(alpha, beta)``,
    ``x_bar/q = d/2 - l e_z``, so ``d/dt x_bar/q = J_c^{-1} q_c_dot / 2`` and
    ``d2/dt2 x_bar/q = (J_c^{-1} q_c_ddot + (d/dt J_c^{-1}) q_c_dot) / 2``.

    Args:
        ref: payload pose and derivatives (position, velocity, acceleration; yaw, pitch and
            their rates and accelerations).
        geometry: bar length (``rho_des``) and cable length ``l``.
        lift_offset_m: vertical offset [m] of the vehicles above the taut-cable position.
        lift_offset_rate_m_s: its time derivative [m/s] (feed-forward; 0 if constant).
    """
    rho = float(geometry.bar_length_m)
    ell = float(geometry.cable_length_m)
    a, b = float(ref.yaw_rad), float(ref.pitch_rad)
    ad, bd = float(ref.yaw_rate_rad_s), float(ref.pitch_rate_rad_s)
    add, bdd = float(ref.yaw_acc_rad_s2), float(ref.pitch_acc_rad_s2)
    ca, sa = math.cos(a), math.sin(a)
    cb, sb = math.cos(b), math.sin(b)
    h = 0.5 * rho
    # x_bar/q = (rho/2) u(alpha, beta) - l e_z (eq. (2)) and its first two derivatives
    off = np.array([h * ca * cb, h * sa * cb, h * sb - ell])
    off_dot = h * np.array([-sa * cb * ad - ca * sb * bd, ca * cb * ad - sa * sb * bd, cb * bd])
    ad2, bd2, abd = ad * ad, bd * bd, 2.0 * ad * bd
    off_ddot = h * np.array(
        [
            -sa * cb * add - ca * sb * bdd - ca * cb * (ad2 + bd2) + sa * sb * abd,
            ca * cb * add - sa * sb * bdd - sa * cb * (ad2 + bd2) - ca * sb * abd,
            cb * bdd - sb * bd2,
        ]
    )
    qc = np.array([a, b, rho])
    qc_dot = np.array([ad, bd, 0.0])
    qc_ddot = np.array([add, bdd, 0.0])
    qp = np.asarray(ref.pos_m, dtype=float) - off  # eq. (2) inverted
    qp[2] += lift_offset_m
    qp_dot = np.asarray(ref.vel_m_s, dtype=float) - off_dot
    qp_dot[2] += lift_offset_rate_m_s
    qp_ddot = np.asarray(ref.acc_m_s2, dtype=float) - off_ddot
    return FormationReference(
        q_des=np.concatenate((qp, qc)),
        q_des_dot=np.concatenate((qp_dot, qc_dot)),
        q_des_ddot=np.concatenate((qp_ddot, qc_ddot)),
    )
