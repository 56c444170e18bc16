"""Kinematic law eq. (3), its analytic derivative, and the stability property of eqs. (8)-(10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groundstation.core.formation import (
    FormationReference,
    formation_from_positions,
    formation_reference,
    inverse_jacobian,
    positions_from_formation,
)
from groundstation.core.kinematic import (
    DifferenceFilterState,
    filtered_difference,
    formation_error,
    kinematic_law,
    kinematic_reference,
)
from groundstation.core.params import PAPER_KAPPA_1, PAPER_KAPPA_2, PayloadGeometry
from groundstation.core.types import PayloadReference

K1 = np.array(PAPER_KAPPA_1)
K2 = np.array(PAPER_KAPPA_2)


def test_eq3_hand_values() -> None:
    q_tilde = np.array([1.0, -1.0, 0.0, 0.5, 0.0, 0.0])
    out = kinematic_law(q_tilde, np.zeros(6), K1, K2)
    t1, th = math.tanh(1.0), math.tanh(0.5)
    np.testing.assert_allclose(out, [2.5 * t1, -2.5 * t1, 0, 2.0 * th, 0, 0], atol=1e-15)
    assert math.isclose(out[0], 1.903985, rel_tol=1e-6)
    # the feed-forward adds up, kappa_2 scales inside tanh
    out2 = kinematic_law(np.array([0.1, 0, 0, 0, 0, 0.0]), np.ones(6), K1, 2.0 * K2)
    assert math.isclose(out2[0], 1.0 + 2.5 * math.tanh(0.2))
    assert math.isclose(out2[5], 1.0)


def test_angle_error_is_taken_on_the_circle() -> None:
    q_des = np.array([0, 0, 0, 3.1, 0.0, 1.0])
    q = np.array([0, 0, 0, -3.1, 0.0, 1.0])
    e = formation_error(q_des, q)
    assert math.isclose(e[3], 6.2 - 2 * math.pi, abs_tol=1e-12)  # -0.083 rad, not 6.2 rad
    e = formation_error(q, q_des)
    assert math.isclose(e[3], 2 * math.pi - 6.2, abs_tol=1e-12)
    # the law then turns the short way round
    assert kinematic_law(formation_error(q_des, q), np.zeros(6), K1, K2)[3] < 0.0


def _q(t: float) -> np.ndarray:
    return np.array(
        [
            0.3 * math.sin(t),
            0.2 * math.cos(1.3 * t),
            1.0 + 0.1 * t,
            0.5 + 0.8 * math.sin(0.7 * t),
            0.3 * math.cos(t),
            1.4 + 0.2 * math.sin(2 * t),
        ]
    )


def _q_dot(t: float) -> np.ndarray:
    return np.array(
        [
            0.3 * math.cos(t),
            -0.26 * math.sin(1.3 * t),
            0.1,
            0.56 * math.cos(0.7 * t),
            -0.3 * math.sin(t),
            0.4 * math.cos(2 * t),
        ]
    )


def _payload_ref(t: float) -> PayloadReference:
    w = 0.9
    return PayloadReference(
        t_s=t,
        pos_m=np.array([math.cos(w * t), math.sin(2 * w * t), 0.55 + 0.35 * math.sin(2 * w * t)]),
        vel_m_s=np.array([-w * math.sin(w * t), 2 * w * math.cos(2 * w * t), 0.7 * w * math.cos(2 * w * t)]),
        acc_m_s2=np.array(
            [-w * w * math.cos(w * t), -4 * w * w * math.sin(2 * w * t), -1.4 * w * w * math.sin(2 * w * t)]
        ),
        yaw_rad=1.0 + 0.5 * math.sin(t),
        yaw_rate_rad_s=0.5 * math.cos(t),
        yaw_acc_rad_s2=-0.5 * math.sin(t),
        pitch_rad=0.3 * math.sin(0.5 * t),
        pitch_rate_rad_s=0.15 * math.cos(0.5 * t),
        pitch_acc_rad_s2=-0.075 * math.sin(0.5 * t),
    )


def _kin(t: float, share: float = 0.0, alpha_rate_extra: float = 0.0):
    q = _q(t)
    x_dot = inverse_jacobian(q) @ _q_dot(t)  # measured velocities consistent with q(t)
    fref = formation_reference(_payload_ref(t), PayloadGeometry())
    return kinematic_reference(q, x_dot, fref, K1, K2, origin_share=share, alpha_rate_extra=alpha_rate_extra)


@pytest.mark.parametrize("share", [0.0, 0.5, 0.8])
def test_analytic_x_ddot_ref_matches_numerical_differentiation(share: float) -> None:
    h = 1e-5
    for t in (0.0, 0.8, 2.5, 5.0):
        out = _kin(t, share)
        numeric = (_kin(t + h, share).x_ref_dot - _kin(t - h, share).x_ref_dot) / (2 * h)
        np.testing.assert_allclose(out.x_ddot_ref, numeric, atol=1e-6)
        numeric_q = (_kin(t + h, share).q_ref_dot - _kin(t - h, share).q_ref_dot) / (2 * h)
        np.testing.assert_allclose(out.q_ref_ddot, numeric_q, atol=1e-6)
        # q_dot = J(q) x_dot recovers the formation rate
        np.testing.assert_allclose(out.q_dot, _q_dot(t), atol=1e-12)


def test_perfect_velocity_tracking_formation_error_decays() -> None:
    """Eqs. (7)-(10): with q_dot = q_ref_dot, V = q_tilde^T q_tilde / 2 never increases and -> 0."""
    geom = PayloadGeometry()
    fref0 = formation_reference(_payload_ref(0.0), geom)
    # start far off, with the alpha error close to pi (takes the circle)
    q = fref0.q_des + np.array([0.8, -0.6, 0.4, 3.0, -0.4, 0.5])

    def q_ref_dot(t: float, qq: np.ndarray) -> np.ndarray:
        f = formation_reference(_payload_ref(t), geom)
        return kinematic_law(formation_error(f.q_des, qq), f.q_des_dot, K1, K2)

    dt = 2e-3
    values = []
    t = 0.0
    for _ in range(int(8.0 / dt)):
        f = formation_reference(_payload_ref(t), geom)
        e = formation_error(f.q_des, q)
        values.append(0.5 * float(e @ e))
        # RK4 of q_dot = q_ref_dot (eq. (7))
        k1 = q_ref_dot(t, q)
        k2 = q_ref_dot(t + dt / 2, q + dt / 2 * k1)
        k3 = q_ref_dot(t + dt / 2, q + dt / 2 * k2)
        k4 = q_ref_dot(t + dt, q + dt * k3)
        q = q + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
    v = np.array(values)
    assert np.all(np.diff(v) <= 1e-12), float(np.diff(v).max())
    assert v[-1] < 1e-6 * v[0]
    # eq. (10): V_dot = -q_tilde^T kappa_1 tanh(kappa_2 q_tilde) < 0 (checked at the start)
    e0 = formation_error(fref0.q_des, fref0.q_des + np.array([0.8, -0.6, 0.4, 3.0, -0.4, 0.5]))
    assert -float(e0 @ (K1 * np.tanh(K2 * e0))) < 0.0


@pytest.mark.parametrize("share", [0.0, 0.5])
def test_x_ref_dot_is_inverse_jacobian_of_q_ref_dot(share: float) -> None:
    out = _kin(1.0, share)
    np.testing.assert_allclose(out.x_ref_dot, inverse_jacobian(_q(1.0)) @ out.q_ref_dot, atol=1e-12)  # eq. (5)


def test_the_fed_back_point_follows_eq3_and_the_line_is_unchanged() -> None:
    """With ``origin_share`` s the point ``x_1 + s (x_2 - x_1)`` gets eq. (3)'s law that x_F gets
    at 0; alpha, beta, rho are eq. (3) as published."""
    t, s = 1.3, 0.5
    q = _q(t)
    x_dot = inverse_jacobian(q) @ _q_dot(t)
    fref = formation_reference(_payload_ref(t), PayloadGeometry())
    out = kinematic_reference(q, x_dot, fref, K1, K2, origin_share=s)
    x1, x2 = positions_from_formation(q)
    x1_des, x2_des = positions_from_formation(fref.q_des)
    point, point_des = x1 + s * (x2 - x1), x1_des + s * (x2_des - x1_des)
    v_des = inverse_jacobian(fref.q_des) @ fref.q_des_dot
    point_des_dot = v_des[0:3] + s * (v_des[3:6] - v_des[0:3])
    expected = point_des_dot + K1[0:3] * np.tanh(K2[0:3] * (point_des - point))  # eq. (3) on p
    v = out.x_ref_dot
    np.testing.assert_allclose(v[0:3] + s * (v[3:6] - v[0:3]), expected, atol=1e-12)
    paper = kinematic_reference(q, x_dot, fref, K1, K2)
    np.testing.assert_allclose(out.q_ref_dot[3:6], paper.q_ref_dot[3:6], atol=1e-15)
    np.testing.assert_allclose(out.q_tilde, paper.q_tilde, atol=1e-15)  # x_F's error, as logged


def test_origin_share_1_is_the_paper_law_with_the_vehicles_swapped() -> None:
    t = 2.1
    q = _q(t)
    x_dot = inverse_jacobian(q) @ _q_dot(t)
    fref = formation_reference(_payload_ref(t), PayloadGeometry())
    out = kinematic_reference(q, x_dot, fref, K1, K2, origin_share=1.0)

    def swapped(qq: np.ndarray) -> np.ndarray:
        x1, x2 = positions_from_formation(qq)
        return formation_from_positions(x2, x1)

    h = 1e-5  # the swapped reference's derivatives by central differences of the swap
    f_plus = formation_reference(_payload_ref(t + h), PayloadGeometry())
    f_minus = formation_reference(_payload_ref(t - h), PayloadGeometry())
    qs, qs_p, qs_m = swapped(fref.q_des), swapped(f_plus.q_des), swapped(f_minus.q_des)
    qs_p[3] = qs[3] + math.remainder(qs_p[3] - qs[3], 2 * math.pi)  # alpha + pi may wrap: unwrap it
    qs_m[3] = qs[3] + math.remainder(qs_m[3] - qs[3], 2 * math.pi)
    f_swapped = FormationReference(
        q_des=qs, q_des_dot=(qs_p - qs_m) / (2 * h), q_des_ddot=(qs_p - 2 * qs + qs_m) / h**2
    )
    mirror = kinematic_reference(swapped(q), np.concatenate((x_dot[3:6], x_dot[0:3])), f_swapped, K1, K2)
    np.testing.assert_allclose(out.x_ref_dot, np.concatenate((mirror.x_ref_dot[3:6], mirror.x_ref_dot[0:3])), atol=1e-6)
    np.testing.assert_allclose(
        out.x_ddot_ref, np.concatenate((mirror.x_ddot_ref[3:6], mirror.x_ddot_ref[0:3])), atol=2e-3
    )


def test_alpha_rate_extra_turns_the_line_about_the_fed_back_point() -> None:
    """A second feedback on alpha_F's rate (not a planned turn) leaves the fed-back point's
    reference alone and turns the line about it."""
    for s in (0.0, 0.5):
        base, turned = _kin(0.7, s), _kin(0.7, s, alpha_rate_extra=0.2)
        d = turned.x_ref_dot - base.x_ref_dot
        np.testing.assert_allclose(d[0:3] + s * (d[3:6] - d[0:3]), 0.0, atol=1e-12)
        assert turned.q_ref_dot[3] - base.q_ref_dot[3] == pytest.approx(0.2)
    # at share 0 it is the desired rate of alpha_F raised (the paper's x_F is fed back)
    q = _q(0.7)
    fref = formation_reference(_payload_ref(0.7), PayloadGeometry())
    raised = FormationReference(fref.q_des, fref.q_des_dot + np.array([0, 0, 0, 0.2, 0, 0]), fref.q_des_ddot)
    x_dot = inverse_jacobian(q) @ _q_dot(0.7)
    np.testing.assert_array_equal(
        kinematic_reference(q, x_dot, raised, K1, K2).x_ddot_ref,
        kinematic_reference(q, x_dot, fref, K1, K2, alpha_rate_extra=0.2).x_ddot_ref,
    )


def test_on_reference_x_ref_dot_is_the_reference_velocity() -> None:
    geom = PayloadGeometry()
    ref = _payload_ref(0.4)
    f = formation_reference(ref, geom)
    x1, x2 = positions_from_formation(f.q_des)
    q = formation_from_positions(x1, x2)
    x_dot_des = inverse_jacobian(q) @ f.q_des_dot
    out = kinematic_reference(q, x_dot_des, f, K1, K2)
    np.testing.assert_allclose(out.q_tilde, 0.0, atol=1e-12)
    np.testing.assert_allclose(out.x_ref_dot, x_dot_des, atol=1e-12)


def test_filtered_difference() -> None:
    st = DifferenceFilterState.initial(2)
    slope = np.array([1.0, -2.0])
    t = 0.0
    val = None
    rng = np.random.default_rng(0)
    for _ in range(400):
        t += 0.005 + 0.01 * rng.random()  # irregular dt
        val, st = filtered_difference(st, slope * t, t, tau_s=0.05)
    np.testing.assert_allclose(val, slope, atol=1e-6)
    # duplicate or older timestamps change nothing
    v2, st2 = filtered_difference(st, np.array([100.0, 100.0]), t, tau_s=0.05)
    assert st2 is st and np.array_equal(v2, val)
    _v3, st3 = filtered_difference(st, np.array([100.0, 100.0]), t - 1.0, tau_s=0.05)
    assert st3 is st
    # a gap re-seeds without a jump
    v4, st4 = filtered_difference(st, np.array([100.0, 100.0]), t + 5.0, tau_s=0.05, max_dt_s=0.2)
    np.testing.assert_allclose(v4, val)
    assert st4.t_s == t + 5.0
    # tau = 0: the raw difference quotient
    s = DifferenceFilterState.initial(1)
    _, s = filtered_difference(s, np.array([0.0]), 0.0, 0.0)
    v, s = filtered_difference(s, np.array([3.0]), 0.5, 0.0)
    assert v[0] == 6.0


def test_formation_reference_is_a_formation_reference() -> None:
    f = formation_reference(_payload_ref(0.0), PayloadGeometry())
    assert isinstance(f, FormationReference)
    assert f.q_des.shape == f.q_des_dot.shape == f.q_des_ddot.shape == (6,)
