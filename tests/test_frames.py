"""The one ENU/FLU <-> NED/FRD conversion module (docs/design.md section 2, docs/px4-mavlink.md section 4)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation import frames
from groundstation.core.quaternion import quat_from_euler, rot_from_quat

# Fixed axis permutations: ENU -> NED world, FLU -> FRD body.
P_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
P_FLU_FRD = np.diag([1.0, -1.0, -1.0])

finite = st.floats(-50.0, 50.0, allow_nan=False)
angles = st.floats(-math.pi, math.pi, allow_nan=False)


def unit_quats():
    return (
        st.tuples(finite, finite, finite, finite)
        .filter(lambda q: np.linalg.norm(q) > 1e-3)
        .map(lambda q: np.array(q) / np.linalg.norm(q))
    )


def test_position_known_values() -> None:
    # PX4 vehicle at north 1, east 2, down -3 is at ENU (2, 1, 3).
    assert np.allclose(frames.ned_to_enu([1.0, 2.0, -3.0]), [2.0, 1.0, 3.0])
    assert np.allclose(frames.enu_to_ned([2.0, 1.0, 3.0]), [1.0, 2.0, -3.0])
    assert np.allclose(frames.flu_to_frd([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])


@given(st.tuples(finite, finite, finite))
def test_vector_round_trips(v: tuple[float, float, float]) -> None:
    assert np.allclose(frames.ned_to_enu(frames.enu_to_ned(v)), v)
    assert np.allclose(frames.frd_to_flu(frames.flu_to_frd(v)), v)
    assert np.allclose(frames.enu_to_ned(v), P_NED_ENU @ np.array(v))


@settings(max_examples=200)
@given(unit_quats())
def test_quaternion_conversion_matches_the_rotation_matrices(q: np.ndarray) -> None:
    """R_ned_frd = P_ned_enu R_enu_flu P_flu_frd, for any attitude."""
    q_ned = frames.quat_enu_flu_to_ned_frd(q)
    assert math.isclose(float(np.linalg.norm(q_ned)), 1.0, rel_tol=1e-9)
    assert np.allclose(rot_from_quat(q_ned), P_NED_ENU @ rot_from_quat(q) @ P_FLU_FRD, atol=1e-9)
    back = frames.quat_ned_frd_to_enu_flu(q_ned)
    assert np.allclose(back, q) or np.allclose(back, -q)


def test_known_px4_attitudes() -> None:
    s = math.sqrt(0.5)
    # Level, nose east (ENU yaw 0) is PX4 yaw +90 deg: q_ned = (cos 45, 0, 0, sin 45).
    assert np.allclose(frames.quat_enu_flu_to_ned_frd([1.0, 0.0, 0.0, 0.0]), [s, 0.0, 0.0, s])
    # Level, nose north (ENU yaw 90 deg) is PX4's identity attitude.
    q_north = quat_from_euler(0.0, 0.0, math.pi / 2)
    assert np.allclose(np.abs(frames.quat_enu_flu_to_ned_frd(q_north)), [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    # Nose north, pitched nose-up by 10 deg: FLU pitch -10 deg (positive pitch tilts thrust forward,
    # i.e. nose down), PX4 pitch +10 deg; the FRD quaternion is a rotation about +y (east axis).
    q = quat_from_euler(0.0, math.radians(-10.0), math.pi / 2)
    q_ned = frames.quat_enu_flu_to_ned_frd(q)
    q_ned = q_ned * np.sign(q_ned[0])
    assert np.allclose(q_ned, [math.cos(math.radians(5.0)), 0.0, math.sin(math.radians(5.0)), 0.0], atol=1e-12)


@given(angles, st.floats(-1.4, 1.4), angles)
def test_euler_conversion_agrees_with_the_quaternion_one(roll: float, pitch: float, yaw: float) -> None:
    r_n, p_n, y_n = frames.euler_enu_flu_to_ned_frd(roll, pitch, yaw)
    q_ned_from_euler = _quat_zyx(r_n, p_n, y_n)
    q_ned = frames.quat_enu_flu_to_ned_frd(quat_from_euler(roll, pitch, yaw))
    assert np.allclose(rot_from_quat(q_ned_from_euler), rot_from_quat(q_ned), atol=1e-9)
    back = frames.euler_ned_frd_to_enu_flu(r_n, p_n, y_n)
    assert np.allclose([back[0], back[1]], [roll, pitch])
    assert math.isclose(frames.wrap_pi(back[2] - yaw), 0.0, abs_tol=1e-9)


def _quat_zyx(roll: float, pitch: float, yaw: float) -> np.ndarray:
    return quat_from_euler(roll, pitch, yaw)


def test_thrust_is_clamped_and_never_nan() -> None:
    assert frames.thrust_to_px4(0.4) == 0.4
    assert frames.thrust_to_px4(1.7) == 1.0
    assert frames.thrust_to_px4(-0.2) == 0.0
    assert frames.thrust_to_px4(float("nan")) == 0.0
    assert frames.thrust_to_px4(float("inf")) == 0.0


def test_wrap_pi() -> None:
    assert math.isclose(frames.wrap_pi(3 * math.pi / 2), -math.pi / 2)
    assert -math.pi <= frames.wrap_pi(math.pi) < math.pi
