"""Geometry helpers: angle wrapping, ZYX rotations (quaternions: test_core_quaternion.py)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.core.geometry import (
    angle_diff,
    euler_zyx_from_rot,
    rot_x,
    rot_y,
    rot_z,
    rot_zyx,
    tilt_from_roll_pitch,
    wrap_angle,
)

angles = st.floats(-math.pi + 1e-3, math.pi - 1e-3)
pitches = st.floats(-1.5, 1.5)


def test_wrap_angle_range_and_values() -> None:
    assert wrap_angle(0.0) == 0.0
    assert wrap_angle(math.pi) == -math.pi
    assert math.isclose(wrap_angle(3 * math.pi / 2), -math.pi / 2)
    assert math.isclose(wrap_angle(-3 * math.pi / 2), math.pi / 2)
    assert math.isclose(wrap_angle(7.0), 7.0 - 2 * math.pi)
    for a in np.linspace(-20, 20, 101):
        w = wrap_angle(a)
        assert -math.pi <= w < math.pi
        assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)


def test_angle_diff_across_pi() -> None:
    # 179 deg minus -179 deg is -2 deg on the circle, not 358 deg
    assert math.isclose(angle_diff(math.radians(179), math.radians(-179)), math.radians(-2), abs_tol=1e-12)
    assert math.isclose(angle_diff(math.radians(-179), math.radians(179)), math.radians(2), abs_tol=1e-12)


def test_rot_zyx_is_composition() -> None:
    r, p, y = 0.1, -0.2, 2.5
    np.testing.assert_allclose(rot_zyx(r, p, y), rot_z(y) @ rot_y(p) @ rot_x(r), atol=1e-15)


def test_tilt_directions_match_paper_eq_11() -> None:
    # positive pitch tilts thrust (body +z) towards body +x; positive roll towards body -y
    assert rot_zyx(0.0, 0.2, 0.0)[:, 2][0] > 0.0
    assert rot_zyx(0.2, 0.0, 0.0)[:, 2][1] < 0.0
    # eq. (11a)/(11b) horizontal thrust components
    r, p, y = 0.1, 0.2, 0.7
    n = rot_zyx(r, p, y)[:, 2]
    cy, sy = math.cos(y), math.sin(y)
    expected_x = cy * math.sin(p) * math.cos(r) + sy * math.sin(r)
    expected_y = sy * math.sin(p) * math.cos(r) - cy * math.sin(r)
    assert math.isclose(n[0], expected_x, abs_tol=1e-12)
    assert math.isclose(n[1], expected_y, abs_tol=1e-12)


@settings(max_examples=100, deadline=None)
@given(angles, pitches, angles)
def test_euler_zyx_round_trip(r: float, p: float, y: float) -> None:
    r3, p3, y3 = euler_zyx_from_rot(rot_zyx(r, p, y))
    assert abs(angle_diff(r3, r)) < 1e-9 and abs(p3 - p) < 1e-9 and abs(angle_diff(y3, y)) < 1e-9


def test_euler_zyx_gimbal_lock_puts_all_in_yaw() -> None:
    r3, p3, y3 = euler_zyx_from_rot(rot_zyx(0.3, math.pi / 2, 0.5))
    assert r3 == 0.0 and math.isclose(p3, math.pi / 2)
    # at pitch +pi/2 only yaw - roll is defined
    assert math.isclose(y3, 0.5 - 0.3, abs_tol=1e-9)


def test_tilt_from_roll_pitch() -> None:
    assert math.isclose(tilt_from_roll_pitch(0.0, 0.3), 0.3)
    assert math.isclose(tilt_from_roll_pitch(0.3, 0.0), 0.3)
    assert tilt_from_roll_pitch(0.2, 0.2) > 0.2
