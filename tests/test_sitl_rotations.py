"""The simulator's one rotation module (sitl/rotations.py) against scipy's Rotation.

Convention: ZYX Euler, ``R = Rz(yaw) Ry(pitch) Rx(roll)`` body -> world, quaternions (w, x, y, z).
scipy's intrinsic ``"ZYX"`` sequence is the same composition (angles given yaw first).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from sitl.rotations import (
    body_rates_from_euler_rates,
    euler_from_quat,
    quat_from_euler,
    quat_from_rotation_vector,
    quat_multiply,
    rotation_matrix_from_euler,
)

angles = st.floats(-math.pi, math.pi)
pitches = st.floats(-1.5, 1.5)  # away from the ZYX singularity at +-90 deg
rates = st.floats(-10.0, 10.0)


def _wxyz(r: Rotation) -> np.ndarray:
    x, y, z, w = r.as_quat()
    return np.array([w, x, y, z])


def _same_rotation(q: np.ndarray | tuple[float, ...], r: Rotation) -> bool:
    """Equal up to the sign of the quaternion."""
    a = np.array(q, dtype=float)
    b = _wxyz(r)
    return bool(np.allclose(a, b, atol=1e-12) or np.allclose(a, -b, atol=1e-12))


@settings(max_examples=300, deadline=None)
@given(angles, pitches, angles)
def test_quat_and_matrix_from_euler(roll: float, pitch: float, yaw: float) -> None:
    r = Rotation.from_euler("ZYX", [yaw, pitch, roll])
    q = quat_from_euler(roll, pitch, yaw)
    assert _same_rotation(q, r)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
    assert np.array(rotation_matrix_from_euler(roll, pitch, yaw)) == pytest.approx(r.as_matrix(), abs=1e-12)


def _same_angles(a: tuple[float, float, float], b: tuple[float, ...]) -> bool:
    """Equal to 1e-9, roll and yaw modulo 2 pi (-pi and pi are the same angle)."""
    return all(abs(math.remainder(x - y, 2.0 * math.pi)) < 1e-9 for x, y in zip(a, b))


@settings(max_examples=300, deadline=None)
@given(angles, pitches, angles, st.floats(0.1, 10.0))
def test_euler_from_quat_inverts_and_normalizes(roll: float, pitch: float, yaw: float, scale: float) -> None:
    r = Rotation.from_euler("ZYX", [yaw, pitch, roll])
    expected = tuple(r.as_euler("ZYX")[::-1])  # (roll, pitch, yaw)
    q = np.array(quat_from_euler(roll, pitch, yaw))
    assert _same_angles(euler_from_quat(q), expected)
    assert _same_angles(euler_from_quat(scale * q), expected)  # not unit: normalized
    assert _same_angles(euler_from_quat(tuple(-q)), expected)  # either sign
    assert _same_angles(euler_from_quat(q), (roll, pitch, yaw))


@pytest.mark.parametrize("q", [(0.0, 0.0, 0.0, 0.0), (math.nan, 1.0, 0.0, 0.0), (math.inf, 0.0, 0.0, 0.0)])
def test_euler_from_quat_refuses_a_degenerate_quaternion(q: tuple[float, ...]) -> None:
    with pytest.raises(ValueError, match="quaternion"):
        euler_from_quat(q)


@settings(max_examples=300, deadline=None)
@given(angles, pitches, angles, angles, pitches, angles)
def test_quat_multiply_composes(r1: float, p1: float, y1: float, r2: float, p2: float, y2: float) -> None:
    a = Rotation.from_euler("ZYX", [y1, p1, r1])
    b = Rotation.from_euler("ZYX", [y2, p2, r2])
    q = quat_multiply(quat_from_euler(r1, p1, y1), quat_from_euler(r2, p2, y2))
    assert _same_rotation(q, a * b)  # a * b: first b, then a (body -> world of a chain)


@settings(max_examples=300, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))
def test_quat_from_rotation_vector(rx: float, ry: float, rz: float) -> None:
    assert _same_rotation(quat_from_rotation_vector(rx, ry, rz), Rotation.from_rotvec([rx, ry, rz]))


def test_tiny_rotation_vector_is_first_order() -> None:
    q = quat_from_rotation_vector(1e-13, -2e-13, 0.0)
    assert q == pytest.approx((1.0, 0.5e-13, -1e-13, 0.0), abs=1e-20)


@settings(max_examples=200, deadline=None)
@given(angles, pitches, angles, rates, rates, rates)
def test_body_rates_from_euler_rates(roll: float, pitch: float, yaw: float, dr: float, dp: float, dy: float) -> None:
    """omega_body from the rotation over a short step: R(t)^T R(t + h) = exp(h [omega]x)."""
    h = 1e-6
    r0 = Rotation.from_euler("ZYX", [yaw - 0.5 * h * dy, pitch - 0.5 * h * dp, roll - 0.5 * h * dr])
    r1 = Rotation.from_euler("ZYX", [yaw + 0.5 * h * dy, pitch + 0.5 * h * dp, roll + 0.5 * h * dr])
    omega = (r0.inv() * r1).as_rotvec() / h
    assert body_rates_from_euler_rates(roll, pitch, dr, dp, dy) == pytest.approx(tuple(omega), abs=1e-5)
