"""groundstation.core.quaternion against scipy's Rotation (scipy is a test-only dependency)."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from groundstation.core import geometry, quaternion
from groundstation.core.geometry import angle_diff, rot_zyx
from groundstation.core.quaternion import (
    euler_from_quat,
    is_rotation_matrix,
    quat_conjugate,
    quat_from_euler,
    quat_from_matrix,
    quat_from_rot,
    quat_multiply,
    quat_normalize,
    quat_to_matrix,
    rot_from_quat,
    rotate,
    yaw_from_quat,
)

angles = st.floats(-math.pi + 1e-3, math.pi - 1e-3)
pitches = st.floats(-1.5, 1.5)
components = st.floats(-1.0, 1.0, allow_nan=False)
raw_quats = st.tuples(components, components, components, components).map(lambda c: np.array(c, dtype=float))
vectors = st.tuples(*(st.floats(-10.0, 10.0, allow_nan=False) for _ in range(3))).map(np.array)


def _usable(q: np.ndarray) -> np.ndarray:
    assume(float(np.linalg.norm(q)) > 0.1)
    return q


def _scipy(q_wxyz: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.asarray(q_wxyz, dtype=float), scalar_first=True)


def _same_rotation(a: np.ndarray, b: np.ndarray, atol: float = 1e-12) -> bool:
    return bool(np.allclose(a, b, atol=atol) or np.allclose(a, -b, atol=atol))


# --- the names the link and mocap packages use ---------------------------------------------------

LINK_NAMES = {  # name -> positional parameters (what groundstation/link/quat.py offered)
    "quat_from_euler": 3,
    "euler_from_quat": 1,
    "yaw_from_quat": 1,
    "quat_multiply": 2,
    "quat_conjugate": 1,
    "quat_normalize": 1,
    "quat_to_matrix": 1,
    "quat_from_matrix": 1,
    "rotate": 2,
    "is_rotation_matrix": 2,
}


@pytest.mark.parametrize("name", sorted(LINK_NAMES))
def test_link_names_exist_with_their_arity(name: str) -> None:
    params = inspect.signature(getattr(quaternion, name)).parameters
    assert len(params) == LINK_NAMES[name]


def test_core_names_are_the_same_implementation() -> None:
    assert rot_from_quat is quat_to_matrix and quat_from_rot is quat_from_matrix
    for name in ("euler_from_quat", "yaw_from_quat", "quat_from_euler", "rot_from_quat"):
        assert not hasattr(geometry, name), f"{name}: one quaternion module, core.quaternion"


# --- known values ---------------------------------------------------------------------------------


def test_known_values() -> None:
    h = math.sqrt(0.5)
    np.testing.assert_allclose(quat_from_euler(0.0, 0.0, 0.0), [1.0, 0.0, 0.0, 0.0], atol=0.0)
    np.testing.assert_allclose(quat_from_euler(0.0, 0.0, math.pi / 2), [h, 0.0, 0.0, h], atol=1e-15)
    np.testing.assert_allclose(quat_from_euler(math.pi / 2, 0.0, 0.0), [h, h, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(quat_from_euler(0.0, math.pi / 2, 0.0), [h, 0.0, h, 0.0], atol=1e-15)
    # 90 deg yaw turns body x into world y
    np.testing.assert_allclose(
        rotate(np.array([h, 0.0, 0.0, h]), np.array([1.0, 0.0, 0.0])), [0.0, 1.0, 0.0], atol=1e-15
    )
    # 180 deg about x: y -> -y, z -> -z
    np.testing.assert_allclose(quat_to_matrix(np.array([0.0, 1.0, 0.0, 0.0])), np.diag([1.0, -1.0, -1.0]), atol=0.0)
    assert yaw_from_quat(np.array([h, 0.0, 0.0, -h])) == pytest.approx(-math.pi / 2, abs=1e-15)
    r, p, y = euler_from_quat(np.array([2.0, 0.0, 0.0, 0.0]))  # not unit: normalized first
    assert (r, p, y) == (0.0, 0.0, 0.0)


def test_quat_from_euler_has_non_negative_w() -> None:
    # yaw = 3 rad past pi: the raw half-angle formula gives w < 0
    q = quat_from_euler(0.0, 0.0, 1.5 * math.pi)
    assert q[0] >= 0.0
    assert _same_rotation(q, _scipy_euler(0.0, 0.0, 1.5 * math.pi))


def test_gimbal_lock_puts_the_angle_in_yaw() -> None:
    q = quat_from_euler(0.3, math.pi / 2, 0.5)
    r, p, y = euler_from_quat(q)
    assert r == 0.0 and p == pytest.approx(math.pi / 2, abs=1e-7)
    assert y == pytest.approx(0.5 - 0.3, abs=1e-6)  # at pitch +pi/2 only yaw - roll is defined
    np.testing.assert_allclose(quat_to_matrix(quat_from_euler(r, p, y)), quat_to_matrix(q), atol=1e-6)


@pytest.mark.parametrize(
    "bad", [[0.0, 0.0, 0.0, 0.0], [1e-10, 0.0, 0.0, 0.0], [float("nan"), 0, 0, 1], [float("inf"), 0, 0, 0]]
)
def test_normalize_rejects_quaternions_without_direction(bad: list[float]) -> None:
    with pytest.raises(ValueError, match="quat_wxyz"):
        quat_normalize(np.array(bad))
    with pytest.raises(ValueError, match="quat_wxyz"):
        quat_to_matrix(np.array(bad))
    with pytest.raises(ValueError, match="quat_wxyz"):
        euler_from_quat(np.array(bad))


def test_is_rotation_matrix() -> None:
    assert is_rotation_matrix(np.eye(3))
    assert is_rotation_matrix(rot_zyx(0.1, 0.2, 0.3))
    assert not is_rotation_matrix(np.diag([1.0, 1.0, -1.0]))  # a reflection
    assert not is_rotation_matrix(2.0 * np.eye(3))
    assert not is_rotation_matrix(np.eye(4))
    assert is_rotation_matrix(np.eye(3) + 1e-5, tol=1e-4)
    assert not is_rotation_matrix(np.eye(3) + 1e-5)


# --- properties against scipy ---------------------------------------------------------------------


def _scipy_euler(r: float, p: float, y: float) -> np.ndarray:
    q: np.ndarray = Rotation.from_euler("ZYX", [y, p, r]).as_quat(scalar_first=True)
    return q


@settings(max_examples=200, deadline=None)
@given(angles, pitches, angles)
def test_from_euler_matches_scipy_and_rot_zyx(r: float, p: float, y: float) -> None:
    q = quat_from_euler(r, p, y)
    assert math.isclose(float(np.linalg.norm(q)), 1.0, abs_tol=1e-12) and q[0] >= 0.0
    assert _same_rotation(q, _scipy_euler(r, p, y))
    np.testing.assert_allclose(quat_to_matrix(q), rot_zyx(r, p, y), atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(angles, pitches, angles)
def test_euler_round_trip(r: float, p: float, y: float) -> None:
    q = quat_from_euler(r, p, y)
    r2, p2, y2 = euler_from_quat(q)
    assert abs(angle_diff(r2, r)) < 1e-9 and abs(p2 - p) < 1e-9 and abs(angle_diff(y2, y)) < 1e-9
    assert abs(angle_diff(yaw_from_quat(q), y)) < 1e-9


@settings(max_examples=200, deadline=None)
@given(raw_quats)
def test_any_quaternion_matches_scipy(raw: np.ndarray) -> None:
    q = _usable(raw)
    ref = _scipy(q)  # scipy normalizes too
    n = quat_normalize(q)
    assert math.isclose(float(np.linalg.norm(n)), 1.0, abs_tol=1e-12) and n[0] >= 0.0
    assert _same_rotation(n, q / np.linalg.norm(q))
    m = quat_to_matrix(q)
    np.testing.assert_allclose(m, ref.as_matrix(), atol=1e-12)
    assert is_rotation_matrix(m)
    assert _same_rotation(quat_from_matrix(m), n, atol=1e-9)
    assert _same_rotation(quat_from_matrix(m), ref.as_quat(scalar_first=True), atol=1e-9)
    assume(abs(m[2, 0]) < 0.99)  # away from the gimbal lock, where the split of yaw and roll is arbitrary
    yaw, pitch, roll = ref.as_euler("ZYX")
    r2, p2, y2 = euler_from_quat(q)
    assert abs(angle_diff(r2, roll)) < 1e-9 and abs(p2 - pitch) < 1e-9 and abs(angle_diff(y2, yaw)) < 1e-9
    assert abs(angle_diff(yaw_from_quat(q), yaw)) < 1e-9


@settings(max_examples=200, deadline=None)
@given(raw_quats, raw_quats)
def test_composition_matches_scipy(raw_a: np.ndarray, raw_b: np.ndarray) -> None:
    a, b = quat_normalize(_usable(raw_a)), quat_normalize(_usable(raw_b))
    ab = quat_multiply(a, b)
    assert math.isclose(float(np.linalg.norm(ab)), 1.0, abs_tol=1e-12)
    assert _same_rotation(ab, (_scipy(a) * _scipy(b)).as_quat(scalar_first=True))
    np.testing.assert_allclose(quat_to_matrix(ab), quat_to_matrix(a) @ quat_to_matrix(b), atol=1e-12)
    inv = quat_conjugate(a)
    assert _same_rotation(inv, _scipy(a).inv().as_quat(scalar_first=True))
    np.testing.assert_allclose(quat_multiply(a, inv), [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(inv), quat_to_matrix(a).T, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(raw_quats, vectors)
def test_rotate_is_the_matrix_product(raw: np.ndarray, v: np.ndarray) -> None:
    q = _usable(raw)
    out = rotate(q, v)
    np.testing.assert_allclose(out, quat_to_matrix(q) @ v, atol=0.0)
    np.testing.assert_allclose(out, _scipy(q).apply(v), atol=1e-11)
    assert math.isclose(float(np.linalg.norm(out)), float(np.linalg.norm(v)), abs_tol=1e-11)
    # q and -q are the same rotation
    np.testing.assert_allclose(rotate(-q, v), out, atol=1e-12)
