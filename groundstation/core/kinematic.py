"""Formation kinematic controller, eq. (3), and the robot-space references eq. (5).

``q_ref_dot = q_des_dot + kappa_1 tanh(kappa_2 q_tilde)`` (eq. (3)) with
``q_tilde = q_des - q`` where the angle components (alpha, beta) are taken on the circle.

Its time derivative is analytic:
``q_ref_ddot = q_des_ddot + kappa_1 kappa_2 sech^2(kappa_2 q_tilde) q_tilde_dot`` with
``q_tilde_dot = q_des_dot - q_dot`` and ``q_dot = J(q) x_dot`` from the measured velocities.
Then ``x_ref_dot = J^{-1}(q) q_ref_dot`` (eq. (5)) and
``x_ddot_ref = (d/dt J^{-1}(q)) q_ref_dot + J^{-1}(q) q_ref_ddot``, where ``d/dt J^{-1}`` is
taken along the measured ``q_dot``. No measured signal is differentiated numerically: noise
enters ``x_ddot_ref`` only through the measured velocities, multiplied by gains.

With ``origin_share`` s > 0 (not in the paper) the position part of eq. (3) acts on the point
``p = x_1 + s (x_2 - x_1)`` instead of ``x_F`` (s = 0.5: the vehicles' midpoint, above the
planned payload); ``q`` and eq. (5) are unchanged (:func:`kinematic_reference`).

The filtered finite difference (:func:`filtered_difference`) is the fallback the paper
describes ("obtained by differentiating"): a first-order low-pass on the difference quotient of
``x_ref_dot`` over measurement time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groundstation.core.formation import (
    FormationReference,
    inverse_jacobian_c_dot_f,
    inverse_jacobian_c_f,
    jacobian_c_f,
    matvec3,
)
from groundstation.core.geometry import angle_diff
from groundstation.core.types import floats, record

ANGLE_INDICES = (3, 4)
"""Components of ``q`` that are angles (alpha_F, beta_F): errors are wrapped to [-pi, pi)."""


@dataclass(frozen=True)
class KinematicOutput:
    """One evaluation of the kinematic layer (all shape (6,)).

    Attributes:
        q_tilde: formation error ``q_des - q`` [m, m, m, rad, rad, m] (angles on the circle).
        q_dot: measured formation rate ``J(q) x_dot``.
        q_ref_dot: eq. (3).
        q_ref_ddot: time derivative of eq. (3).
        x_ref_dot: vehicle velocity references ``J^{-1}(q) q_ref_dot`` [m/s] (eq. (5)).
        x_ddot_ref: vehicle acceleration references [m/s^2] (analytic).
    """

    q_tilde: np.ndarray
    q_dot: np.ndarray
    q_ref_dot: np.ndarray
    q_ref_ddot: np.ndarray
    x_ref_dot: np.ndarray
    x_ddot_ref: np.ndarray


def formation_error(q_des: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``q_tilde = q_des - q`` (6,) with alpha and beta differences wrapped to [-pi, pi)."""
    e: np.ndarray = np.asarray(q_des, dtype=float) - np.asarray(q, dtype=float)
    for i in ANGLE_INDICES:
        e[i] = angle_diff(float(q_des[i]), float(q[i]))
    return e


def kinematic_law(q_tilde: np.ndarray, q_des_dot: np.ndarray, kappa_1: np.ndarray, kappa_2: np.ndarray) -> np.ndarray:
    """Eq. (3): ``q_ref_dot = q_des_dot + kappa_1 tanh(kappa_2 q_tilde)``; kappas are diagonals (6,)."""
    q_ref_dot: np.ndarray = np.asarray(q_des_dot, dtype=float) + kappa_1 * np.tanh(kappa_2 * q_tilde)  # eq. (3)
    return q_ref_dot


def kinematic_law_dot(
    q_tilde: np.ndarray,
    q_tilde_dot: np.ndarray,
    q_des_ddot: np.ndarray,
    kappa_1: np.ndarray,
    kappa_2: np.ndarray,
) -> np.ndarray:
    """Time derivative of eq. (3): ``q_des_ddot + kappa_1 kappa_2 sech^2(kappa_2 q_tilde) q_tilde_dot``."""
    t = np.tanh(kappa_2 * q_tilde)
    q_ref_ddot: np.ndarray = np.asarray(q_des_ddot, dtype=float) + kappa_1 * kappa_2 * (1.0 - t * t) * q_tilde_dot
    return q_ref_ddot


def kinematic_reference(
    q: np.ndarray | list[float],
    x_dot: np.ndarray | list[float],
    reference: FormationReference,
    kappa_1: np.ndarray | list[float],
    kappa_2: np.ndarray | list[float],
    *,
    origin_share: float = 0.0,
    alpha_rate_extra: float = 0.0,
) -> KinematicOutput:
    """Evaluate eq. (3), its derivative and the robot-space references eq. (5).

    Args:
        q: measured formation variables (6,), eq. (4) of the measured positions.
        x_dot: measured vehicle velocities stacked (6,) [m/s].
        reference: ``q_des`` and its first two derivatives.
        kappa_1, kappa_2: diagonals (6,) of the positive-definite gains of eq. (3).
        origin_share: where on the line eq. (3)'s position feedback acts, as a share of
            ``rho`` from vehicle 1: 0 is vehicle 1 (the paper, ``x_F``), 0.5 the midpoint,
            1 vehicle 2. The point ``p = x_1 + s (x_2 - x_1)`` is fed back as eq. (3) feeds
            back ``x_F``; the line's components are eq. (3) as published, and ``q_ref_dot``'s
            position part is vehicle 1's ``p_ref_dot - s d/dt(x_2 - x_1)_ref`` (at 0 exactly
            eq. (3)), so that eq. (5) maps it unchanged. Not in the paper (docs/tuning.md).
        alpha_rate_extra: added to alpha_F's desired rate in the line's law only (a second
            feedback, not a planned turn: it turns the line about the fed-back point) [rad/s].
    """
    # Plain floats (six-element numpy arrays cost more in overhead than in arithmetic).
    qm = floats(q)
    xd = floats(x_dot)
    q_des = floats(reference.q_des)
    q_des_dot = floats(reference.q_des_dot)
    q_des_ddot = floats(reference.q_des_ddot)
    k1 = floats(kappa_1)
    k2 = floats(kappa_2)
    a, b, r = qm[3], qm[4], qm[5]
    jc = jacobian_c_f(a, b, r)
    jc_inv = inverse_jacobian_c_f(a, b, r)
    q_dot = xd[0:3] + matvec3(jc, [xd[3] - xd[0], xd[4] - xd[1], xd[5] - xd[2]])  # q_dot = J(q) x_dot
    q_tilde = [q_des[i] - qm[i] for i in range(6)]
    for i in ANGLE_INDICES:
        q_tilde[i] = angle_diff(q_des[i], qm[i])
    plan_rates = q_des_dot  # the plan's, before a second feedback's rate is added
    if alpha_rate_extra != 0.0:
        q_des_dot = q_des_dot[0:3] + [q_des_dot[3] + alpha_rate_extra] + q_des_dot[4:6]
    s = origin_share
    fed_back, fed_back_dot, fed_back_des_dot, fed_back_des_ddot = q_tilde, q_dot, q_des_dot, q_des_ddot
    if s != 0.0:
        plan = _point_on_line(q_des, plan_rates, q_des_ddot, s)
        pd = [s * r * row[2] for row in jc_inv]  # s (x_2 - x_1): J_c^-1's third column is u
        fed_back = [q_des[k] + plan[0][k] - qm[k] - pd[k] for k in range(3)]
        fed_back_dot = [xd[k] + s * (xd[k + 3] - xd[k]) for k in range(3)]
        fed_back_des_dot = [q_des_dot[k] + plan[1][k] for k in range(3)]
        fed_back_des_ddot = [q_des_ddot[k] + plan[2][k] for k in range(3)]
    tanh = math.tanh
    th = [tanh(k2[i] * (fed_back[i] if i < 3 else q_tilde[i])) for i in range(6)]
    des_dot = fed_back_des_dot[0:3] + q_des_dot[3:6]
    q_ref_dot = [des_dot[i] + k1[i] * th[i] for i in range(6)]  # eq. (3)
    # time derivative of eq. (3): q_des_ddot + kappa_1 kappa_2 sech^2(kappa_2 q_tilde) q_tilde_dot
    des_ddot = fed_back_des_ddot[0:3] + q_des_ddot[3:6]
    rate = fed_back_dot[0:3] + q_dot[3:6]
    q_ref_ddot = [des_ddot[i] + k1[i] * k2[i] * (1.0 - th[i] * th[i]) * (des_dot[i] - rate[i]) for i in range(6)]
    line_ref_dot = matvec3(jc_inv, q_ref_dot[3:6])  # d/dt (x_2 - x_1), eq. (6)
    jc_inv_dot = inverse_jacobian_c_dot_f(a, b, r, q_dot[3], q_dot[4], q_dot[5])
    m1 = matvec3(jc_inv, q_ref_ddot[3:6])
    m2 = matvec3(jc_inv_dot, q_ref_dot[3:6])
    if s != 0.0:  # the fed-back point's reference back to vehicle 1's (x_F's)
        q_ref_dot = [q_ref_dot[k] - s * line_ref_dot[k] for k in range(3)] + q_ref_dot[3:6]
        q_ref_ddot = [q_ref_ddot[k] - s * (m1[k] + m2[k]) for k in range(3)] + q_ref_ddot[3:6]
    x_ref_dot = q_ref_dot[0:3] + [q_ref_dot[k] + line_ref_dot[k] for k in range(3)]  # eqs. (5), (6)
    x_ddot_ref = q_ref_ddot[0:3] + [q_ref_ddot[k] + m1[k] + m2[k] for k in range(3)]
    return record(
        KinematicOutput,
        {
            "q_tilde": np.array(q_tilde),
            "q_dot": np.array(q_dot),
            "q_ref_dot": np.array(q_ref_dot),
            "q_ref_ddot": np.array(q_ref_ddot),
            "x_ref_dot": np.array(x_ref_dot),
            "x_ddot_ref": np.array(x_ddot_ref),
        },
    )


def _point_on_line(
    q: list[float], q_dot: list[float], q_ddot: list[float], share: float
) -> tuple[list[float], list[float], list[float]]:
    """``s (x_2 - x_1)`` of a formation ``q`` and its first two time derivatives (eq. (6)) [m, m/s, m/s^2]."""
    a, b, r = q[3], q[4], q[5]
    j_inv = inverse_jacobian_c_f(a, b, r)
    j_inv_dot = inverse_jacobian_c_dot_f(a, b, r, q_dot[3], q_dot[4], q_dot[5])
    offset = [share * r * row[2] for row in j_inv]  # J_c^-1's third column is u(alpha, beta)
    rate = [share * c for c in matvec3(j_inv, q_dot[3:6])]
    m1 = matvec3(j_inv, q_ddot[3:6])
    m2 = matvec3(j_inv_dot, q_dot[3:6])
    return offset, rate, [share * (m1[k] + m2[k]) for k in range(3)]


@dataclass(frozen=True)
class DifferenceFilterState:
    """Memory of :func:`filtered_difference`.

    Attributes:
        t_s: time of the last accepted sample [s], or None before the first one.
        previous: last accepted signal value, or None.
        value: current filtered derivative [signal unit / s].
    """

    t_s: float | None
    previous: np.ndarray | None
    value: np.ndarray

    @staticmethod
    def initial(size: int) -> DifferenceFilterState:
        """Empty state for a signal of ``size`` components (derivative starts at 0)."""
        return DifferenceFilterState(t_s=None, previous=None, value=np.zeros(size))


def filtered_difference(
    state: DifferenceFilterState,
    signal: np.ndarray,
    t_s: float,
    tau_s: float,
    max_dt_s: float = math.inf,
) -> tuple[np.ndarray, DifferenceFilterState]:
    """First-order low-pass of the difference quotient of ``signal`` over measurement time.

    ``raw = (signal - previous) / dt``; ``value += dt / (tau + dt) (raw - value)``.
    A sample with ``dt <= 0`` (duplicate or out-of-order timestamp) changes nothing and returns
    the held value. After a gap longer than ``max_dt_s`` the filter is re-seeded (the held value
    is kept, the difference across the gap is discarded).

    Returns:
        ``(derivative, new_state)``.
    """
    sig = np.array(signal, dtype=float)
    if state.t_s is None or state.previous is None:
        return state.value, DifferenceFilterState(t_s=float(t_s), previous=sig, value=state.value)
    dt = float(t_s) - state.t_s
    if dt <= 0.0:
        return state.value, state
    if dt > max_dt_s:
        return state.value, DifferenceFilterState(t_s=float(t_s), previous=sig, value=state.value)
    raw = (sig - state.previous) / dt
    k = dt / (tau_s + dt) if tau_s > 0.0 else 1.0
    value = state.value + k * (raw - state.value)
    return value, DifferenceFilterState(t_s=float(t_s), previous=sig, value=value)
