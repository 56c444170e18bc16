"""Formation map eqs. (2), (4)-(6), its Jacobians and the payload -> formation reference."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.core.formation import (
    formation_from_positions,
    formation_rates,
    formation_reference,
    inverse_jacobian,
    inverse_jacobian_dot,
    jacobian,
    payload_from_formation,
    payload_pose_from_formation,
    positions_from_formation,
)
from groundstation.core.geometry import angle_diff
from groundstation.core.params import PayloadGeometry
from groundstation.core.types import PayloadReference


def numerical_jacobian_eq4(x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of eq. (4) at stacked positions x (6,)."""
    jac = np.zeros((6, 6))
    for k in range(6):
        dx = np.zeros(6)
        dx[k] = h
        qp = formation_from_positions((x + dx)[:3], (x + dx)[3:])
        qm = formation_from_positions((x - dx)[:3], (x - dx)[3:])
        d = qp - qm
        d[3] = angle_diff(qp[3], qm[3])
        jac[:, k] = d / (2 * h)
    return jac


# random non-singular configurations: rho in [0.3, 3] m, |beta| < 70 deg
configs = st.tuples(
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.floats(0, 3),
    st.floats(-math.pi + 0.01, math.pi - 0.01),
    st.floats(-1.2, 1.2),
    st.floats(0.3, 3.0),
)


def test_eq4_hand_values() -> None:
    q = formation_from_positions(np.array([1.0, 2.0, 3.0]), np.array([2.0, 3.0, 3.0 + math.sqrt(2.0)]))
    np.testing.assert_allclose(q, [1, 2, 3, math.pi / 4, math.pi / 4, 2.0], atol=1e-12)


def test_eq4_uses_two_argument_atan2() -> None:
    # third quadrant: the one-argument atan((y2-y1)/(x2-x1)) would give +45 deg
    q = formation_from_positions(np.zeros(3), np.array([-1.0, -1.0, 0.0]))
    assert math.isclose(q[3], -3 * math.pi / 4)
    assert math.isclose(q[4], 0.0)
    # vehicle 2 below vehicle 1: beta negative
    q = formation_from_positions(np.zeros(3), np.array([0.0, 1.0, -1.0]))
    assert math.isclose(q[3], math.pi / 2) and math.isclose(q[4], -math.pi / 4)


def test_eq2_hand_values() -> None:
    np.testing.assert_allclose(
        payload_from_formation(np.array([0, 0, 1.0, 0, 0, 1.45]), 0.8), [0.725, 0, 0.2], atol=1e-12
    )
    q = np.array([1.0, 1.0, 2.0, math.pi / 2, math.pi / 6, 2.0])
    np.testing.assert_allclose(
        payload_from_formation(q, 0.8), [1.0, 1.0 + math.sqrt(3) / 2, 2.0 + 0.5 - 0.8], atol=1e-12
    )


def test_eq6_hand_values() -> None:
    jinv = inverse_jacobian(np.array([0, 0, 0, 0.0, 0.0, 2.0]))
    np.testing.assert_allclose(jinv[3:, 3:], [[0, 0, 1], [2, 0, 0], [0, 2, 0]], atol=1e-15)
    np.testing.assert_allclose(jinv[:3, :3], np.eye(3))
    np.testing.assert_allclose(jinv[3:, :3], np.eye(3))
    np.testing.assert_allclose(jinv[:3, 3:], np.zeros((3, 3)))
    # alpha = 90 deg, beta = 30 deg, rho = 1
    jc = inverse_jacobian(np.array([0, 0, 0, math.pi / 2, math.pi / 6, 1.0]))[3:, 3:]
    c30, s30 = math.sqrt(3) / 2, 0.5
    np.testing.assert_allclose(jc, [[-c30, 0, 0], [0, -s30, c30], [0, c30, s30]], atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(configs)
def test_inverse_jacobian_times_numerical_jacobian_is_identity(c: tuple[float, ...]) -> None:
    q = np.array(c)
    x1, x2 = positions_from_formation(q)
    x = np.concatenate((x1, x2))
    jn = numerical_jacobian_eq4(x)
    np.testing.assert_allclose(inverse_jacobian(q) @ jn, np.eye(6), atol=1e-6)
    np.testing.assert_allclose(jacobian(q), jn, atol=1e-6 * max(1.0, float(np.abs(jn).max())))
    np.testing.assert_allclose(jacobian(q) @ inverse_jacobian(q), np.eye(6), atol=1e-10)


@settings(max_examples=200, deadline=None)
@given(configs)
def test_positions_formation_round_trip(c: tuple[float, ...]) -> None:
    q = np.array(c)
    x1, x2 = positions_from_formation(q)
    q2 = formation_from_positions(x1, x2)
    np.testing.assert_allclose(q2[[0, 1, 2, 4, 5]], q[[0, 1, 2, 4, 5]], atol=1e-9)
    assert abs(angle_diff(q2[3], q[3])) < 1e-9
    x1b, x2b = positions_from_formation(q2)
    np.testing.assert_allclose(np.concatenate((x1b, x2b)), np.concatenate((x1, x2)), atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(
    st.floats(-2, 2),
    st.floats(-2, 2),
    st.floats(0, 2),
    st.floats(-math.pi + 0.01, math.pi - 0.01),
    st.floats(-0.6, 0.6),
    st.floats(-0.5, 0.5),
)
def test_payload_pose_round_trip(x: float, y: float, z: float, yaw: float, pitch: float, lift: float) -> None:
    geom = PayloadGeometry(bar_length_m=1.45, cable_length_m=0.8)
    ref = PayloadReference(
        t_s=0.0, pos_m=np.array([x, y, z]), vel_m_s=np.zeros(3), acc_m_s2=np.zeros(3), yaw_rad=yaw, pitch_rad=pitch
    )
    fref = formation_reference(ref, geom)
    assert math.isclose(fref.q_des[5], 1.45)
    pos, yaw2, pitch2 = payload_pose_from_formation(fref.q_des, geom.cable_length_m)
    np.testing.assert_allclose(pos, [x, y, z], atol=1e-12)
    assert abs(angle_diff(yaw2, yaw)) < 1e-12 and math.isclose(pitch2, pitch, abs_tol=1e-12)
    # and through the vehicle positions (eq. (4))
    x1, x2 = positions_from_formation(fref.q_des)
    q = formation_from_positions(x1, x2)
    np.testing.assert_allclose(payload_from_formation(q, 0.8), [x, y, z], atol=1e-9)
    # the lift offset moves the vehicles only vertically
    fl = formation_reference(ref, geom, lift_offset_m=lift)
    np.testing.assert_allclose(fl.q_des - fref.q_des, [0, 0, lift, 0, 0, 0], atol=1e-12)


def _smooth_formation(t: float) -> np.ndarray:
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


def test_inverse_jacobian_dot_matches_numerical_derivative() -> None:
    h = 1e-5
    for t in (0.0, 0.7, 2.1):
        q = _smooth_formation(t)
        q_dot = (_smooth_formation(t + h) - _smooth_formation(t - h)) / (2 * h)
        numeric = (inverse_jacobian(_smooth_formation(t + h)) - inverse_jacobian(_smooth_formation(t - h))) / (2 * h)
        np.testing.assert_allclose(inverse_jacobian_dot(q, q_dot), numeric, atol=1e-7)


def _positions(t: float) -> np.ndarray:
    x1, x2 = positions_from_formation(_smooth_formation(t))
    return np.concatenate((x1, x2))


def test_formation_rates_match_numerical_derivatives() -> None:
    h = 1e-4
    for t in (0.1, 1.0, 3.0):
        x = _positions(t)
        xd = (_positions(t + h) - _positions(t - h)) / (2 * h)
        xdd = (_positions(t + h) - 2 * x + _positions(t - h)) / (h * h)
        q, q_dot, q_ddot = formation_rates(x, xd, xdd)
        qf = _smooth_formation
        np.testing.assert_allclose(q, qf(t), atol=1e-9)
        np.testing.assert_allclose(q_dot, (qf(t + h) - qf(t - h)) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(q_ddot, (qf(t + h) - 2 * qf(t) + qf(t - h)) / (h * h), atol=1e-4)


def payload_ref(t: float) -> PayloadReference:
    """A smooth payload reference with consistent analytic derivatives (yaw, pitch included)."""
    w = 0.9
    pos = np.array([math.cos(w * t), math.sin(2 * w * t), 0.55 + 0.35 * math.sin(2 * w * t)])
    vel = np.array([-w * math.sin(w * t), 2 * w * math.cos(2 * w * t), 0.7 * w * math.cos(2 * w * t)])
    acc = np.array([-w * w * math.cos(w * t), -4 * w * w * math.sin(2 * w * t), -1.4 * w * w * math.sin(2 * w * t)])
    return PayloadReference(
        t_s=t,
        pos_m=pos,
        vel_m_s=vel,
        acc_m_s2=acc,
        yaw_rad=1.0 + 0.5 * math.sin(t),
        yaw_rate_rad_s=0.5 * math.cos(t),
        yaw_acc_rad_s2=-0.5 * math.sin(t),
        pitch_rad=0.3 * math.sin(0.5 * t),
        pitch_rate_rad_s=0.15 * math.cos(0.5 * t),
        pitch_acc_rad_s2=-0.075 * math.sin(0.5 * t),
    )


def test_formation_reference_derivatives_are_consistent() -> None:
    geom = PayloadGeometry()
    h = 1e-4
    for t in (0.0, 1.3, 4.0):
        f0, fp, fm = (formation_reference(payload_ref(s), geom) for s in (t, t + h, t - h))
        np.testing.assert_allclose(f0.q_des_dot, (fp.q_des - fm.q_des) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(f0.q_des_ddot, (fp.q_des_dot - fm.q_des_dot) / (2 * h), atol=1e-6)
