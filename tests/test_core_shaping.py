"""Cable-flatness reference shaping: equal to eq. (2) at rest, vehicles lead by l a / g."""

from __future__ import annotations

import math

import numpy as np

from groundstation.core.formation import formation_reference, positions_from_formation
from groundstation.core.geometry import angle_diff
from groundstation.core.params import PayloadGeometry
from groundstation.core.shaping import (
    bar_direction_derivatives,
    cable_direction,
    shaped_formation_reference,
    shaped_vehicle_references,
)
from groundstation.core.types import GRAVITY_M_S2, PayloadReference

GEOM = PayloadGeometry(bar_length_m=1.45, cable_length_m=0.8)


def _assert_same_formation(a, b) -> None:  # type: ignore[no-untyped-def]  # parametrized test
    da = a.q_des - b.q_des
    da[3] = angle_diff(a.q_des[3], b.q_des[3])
    np.testing.assert_allclose(da, 0.0, atol=1e-12)
    np.testing.assert_allclose(a.q_des_dot, b.q_des_dot, atol=1e-12)
    np.testing.assert_allclose(a.q_des_ddot, b.q_des_ddot, atol=1e-12)


def test_constant_velocity_equals_unshaped_reference() -> None:
    for yaw, pitch, lift in ((0.0, 0.0, 0.0), (2.0, 0.35, -0.3), (-2.9, -0.2, 0.1)):
        ref = PayloadReference(
            t_s=0.0,
            pos_m=np.array([0.3, -0.2, 0.6]),
            vel_m_s=np.array([0.8, -0.4, 0.2]),
            acc_m_s2=np.zeros(3),
            yaw_rad=yaw,
            pitch_rad=pitch,
        )
        _assert_same_formation(shaped_formation_reference(ref, GEOM, lift), formation_reference(ref, GEOM, lift))


def test_constant_acceleration_vehicles_lead_by_l_a_over_g() -> None:
    a = 1.6  # the paper's highest acceleration
    ref = PayloadReference(
        t_s=0.0,
        pos_m=np.array([0.0, 0.0, 0.5]),
        vel_m_s=np.array([0.5, 0.0, 0.0]),
        acc_m_s2=np.array([a, 0.0, 0.0]),
        yaw_rad=math.pi / 2,
    )  # bar across the motion
    x, x_dot, x_ddot = shaped_vehicle_references(ref, GEOM)
    x1u, x2u = positions_from_formation(formation_reference(ref, GEOM).q_des)
    lead = x[[0, 3]] - np.array([x1u[0], x2u[0]])
    exact = GEOM.cable_length_m * a / math.hypot(a, GRAVITY_M_S2)
    np.testing.assert_allclose(lead, exact, rtol=1e-12)
    np.testing.assert_allclose(lead, GEOM.cable_length_m * a / GRAVITY_M_S2, rtol=0.02)  # ~ l a / g
    # vehicles accelerate with the bar, no relative velocity (constant cable angle)
    np.testing.assert_allclose(x_ddot, [a, 0, 0, a, 0, 0], atol=1e-12)
    np.testing.assert_allclose(x_dot, [0.5, 0, 0, 0.5, 0, 0], atol=1e-12)
    # the cable is still of length l from each bar end
    ends = np.array(
        [
            ref.pos_m - 0.5 * GEOM.bar_length_m * np.array([0, 1, 0]),
            ref.pos_m + 0.5 * GEOM.bar_length_m * np.array([0, 1, 0]),
        ]
    )
    np.testing.assert_allclose(np.linalg.norm(x.reshape(2, 3) - ends, axis=1), GEOM.cable_length_m)


def _ref(t: float) -> PayloadReference:
    """Smooth reference with exact jerk/snap; yaw and pitch quadratic (third derivative zero)."""
    w = 1.1
    s1, c1, s2, c2 = math.sin(w * t), math.cos(w * t), math.sin(2 * w * t), math.cos(2 * w * t)
    pos = np.array([c1, s2, 0.55 + 0.35 * s2])
    vel = np.array([-w * s1, 2 * w * c2, 0.7 * w * c2])
    acc = np.array([-(w**2) * c1, -4 * w**2 * s2, -1.4 * w**2 * s2])
    jerk = np.array([w**3 * s1, -8 * w**3 * c2, -2.8 * w**3 * c2])
    snap = np.array([w**4 * c1, 16 * w**4 * s2, 5.6 * w**4 * s2])
    return PayloadReference(
        t_s=t,
        pos_m=pos,
        vel_m_s=vel,
        acc_m_s2=acc,
        jerk_m_s3=jerk,
        snap_m_s4=snap,
        yaw_rad=0.3 + 0.4 * t + 0.05 * t * t,
        yaw_rate_rad_s=0.4 + 0.1 * t,
        yaw_acc_rad_s2=0.1,
        pitch_rad=0.1 - 0.05 * t + 0.02 * t * t,
        pitch_rate_rad_s=-0.05 + 0.04 * t,
        pitch_acc_rad_s2=0.04,
    )


def test_shaped_derivatives_match_numerical_differentiation() -> None:
    h = 1e-4
    for t in (0.0, 0.9, 2.3):
        _x0, xd0, xdd0 = shaped_vehicle_references(_ref(t), GEOM)
        xp, xdp, _ = shaped_vehicle_references(_ref(t + h), GEOM)
        xm, xdm, _ = shaped_vehicle_references(_ref(t - h), GEOM)
        np.testing.assert_allclose(xd0, (xp - xm) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(xdd0, (xdp - xdm) / (2 * h), atol=1e-6)
        f0 = shaped_formation_reference(_ref(t), GEOM)
        fp = shaped_formation_reference(_ref(t + h), GEOM)
        fm = shaped_formation_reference(_ref(t - h), GEOM)
        dq = fp.q_des - fm.q_des
        dq[3] = angle_diff(fp.q_des[3], fm.q_des[3])
        np.testing.assert_allclose(f0.q_des_dot, dq / (2 * h), atol=1e-6)
        np.testing.assert_allclose(f0.q_des_ddot, (fp.q_des_dot - fm.q_des_dot) / (2 * h), atol=1e-5)


def test_bar_direction_derivatives_quadratic_angles() -> None:
    def u(t: float) -> np.ndarray:
        a, b = 0.3 + 0.4 * t + 0.05 * t * t, 0.1 - 0.05 * t + 0.02 * t * t
        return np.array([math.cos(a) * math.cos(b), math.sin(a) * math.cos(b), math.sin(b)])

    t, h = 0.7, 1e-2
    d = bar_direction_derivatives(
        0.3 + 0.4 * t + 0.05 * t * t, 0.4 + 0.1 * t, 0.1, 0.1 - 0.05 * t + 0.02 * t * t, -0.05 + 0.04 * t, 0.04
    )
    np.testing.assert_allclose(d[0], u(t), atol=1e-15)
    np.testing.assert_allclose(d[1], (u(t + h) - u(t - h)) / (2 * h), atol=1e-4)
    np.testing.assert_allclose(d[2], (u(t + h) - 2 * u(t) + u(t - h)) / h**2, atol=1e-4)
    # 5-point stencils for orders 3 and 4
    up2, up1, u0, um1, um2 = u(t + 2 * h), u(t + h), u(t), u(t - h), u(t - 2 * h)
    np.testing.assert_allclose(d[3], (up2 - 2 * up1 + 2 * um1 - um2) / (2 * h**3), atol=1e-3)
    np.testing.assert_allclose(d[4], (up2 - 4 * up1 + 6 * u0 - 4 * um1 + um2) / h**4, atol=1e-2)


def test_cable_direction_properties() -> None:
    n, n1, n2 = cable_direction(np.array([1.0, -0.5, 0.3]), np.array([0.2, 0.1, -0.4]), np.array([0.5, 0.0, 0.1]))
    assert math.isclose(float(np.linalg.norm(n)), 1.0)
    assert abs(float(n @ n1)) < 1e-15  # a unit vector's derivative is orthogonal to it
    assert math.isclose(float(n @ n2), -float(n1 @ n1), abs_tol=1e-15)
    # free fall has no cable direction: floored, finite
    n, n1, n2 = cable_direction(np.array([0.0, 0.0, -GRAVITY_M_S2]), np.ones(3), np.ones(3))
    assert np.all(np.isfinite(np.concatenate((n, n1, n2))))


def test_a_yaw_acceleration_leans_the_cables_by_the_bars_inertia_not_its_ends_point_masses() -> None:
    """A rigid bar turning about its centre needs a torque I psi'' from its cables, not the point
    masses' M/2 (L/2) psi'' at each end: the tangential lean is gamma = I / (M (L/2)^2) (1/3 for a
    uniform bar) times the point-mass one."""
    from groundstation.core.shaping import ROTATIONAL_INERTIA_RATIO

    assert ROTATIONAL_INERTIA_RATIO == 1.0 / 3.0
    psi_dd = 0.8
    zero = np.zeros(3)
    ref = PayloadReference(0.0, np.array([0.0, 0.0, 1.0]), zero, zero, yaw_rad=0.0, yaw_acc_rad_s2=psi_dd)
    x, _, _ = shaped_vehicle_references(ref, GEOM)
    half, ell = 0.5 * GEOM.bar_length_m, GEOM.cable_length_m
    lean = math.atan2(ROTATIONAL_INERTIA_RATIO * half * psi_dd, GRAVITY_M_S2)
    # vehicle 1 above the minus end (-L/2, 0): its end accelerates along -y for psi'' > 0
    np.testing.assert_allclose(x[:3], [-half, -ell * math.sin(lean), 1.0 + ell * math.cos(lean)], atol=1e-12)
    np.testing.assert_allclose(x[3:], [half, ell * math.sin(lean), 1.0 + ell * math.cos(lean)], atol=1e-12)
