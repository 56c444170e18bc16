"""The simulator's own ENU/FLU <-> NED/FRD conversion (sitl/px4/frames.py).

It is written independently of the ground station's (groundstation/frames.py) so that the
loopback tests between the two cross-check them. Here both are compared on random inputs, and
the simulator's is checked against attitudes PX4 reports for known poses and against scipy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from groundstation import frames as gs_frames
from sitl.px4 import frames
from sitl.rotations import euler_from_quat, quat_from_euler

S = math.sqrt(0.5)
# NED axes in ENU coordinates (rows): north = y, east = x, down = -z; FRD = FLU with y, z flipped.
M_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
F_FRD_FLU = np.diag([1.0, -1.0, -1.0])

finite = st.floats(-1e3, 1e3, allow_nan=False)
angles = st.floats(-math.pi, math.pi)


def unit_quats() -> st.SearchStrategy[np.ndarray]:
    return (
        st.tuples(finite, finite, finite, finite)
        .filter(lambda q: np.linalg.norm(q) > 1e-3)
        .map(lambda q: np.array(q) / np.linalg.norm(q))
    )


def _scipy(q_wxyz: np.ndarray) -> Rotation:
    w, x, y, z = q_wxyz
    return Rotation.from_quat([x, y, z, w])  # scipy: scalar last


# ---------------------------------------------------------------------------------------- known poses
@pytest.mark.parametrize(
    "euler_enu, q_ned_expected",
    [
        # level, facing east (ENU yaw 0): PX4 reports yaw +90 deg
        ((0.0, 0.0, 0.0), (S, 0.0, 0.0, S)),
        # level, facing north (ENU yaw +90 deg): PX4 yaw 0, the identity
        ((0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0, 0.0)),
        # facing west (ENU yaw 180 deg): PX4 yaw -90 deg
        ((0.0, 0.0, math.pi), (S, 0.0, 0.0, -S)),
        # facing north, rolled right 90 deg (FLU roll +90: left side up): FRD roll +90 deg
        ((math.pi / 2, 0.0, math.pi / 2), (S, S, 0.0, 0.0)),
    ],
)
def test_known_px4_attitudes(euler_enu: tuple[float, float, float], q_ned_expected: tuple[float, ...]) -> None:
    q_ned = frames.quat_enu_flu_to_ned_frd(quat_from_euler(*euler_enu))
    assert q_ned == pytest.approx(q_ned_expected, abs=1e-12)
    assert frames.quat_ned_frd_to_enu_flu(q_ned) == pytest.approx(quat_from_euler(*euler_enu), abs=1e-12)


def test_heading_east_is_ned_yaw_plus_90_deg() -> None:
    roll, pitch, yaw = euler_from_quat(frames.quat_enu_flu_to_ned_frd((1.0, 0.0, 0.0, 0.0)))
    assert (roll, pitch) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert yaw == pytest.approx(math.pi / 2, abs=1e-12)


def test_nose_down_pitch_facing_north() -> None:
    """FLU pitch > 0 tilts the nose down (thrust to body +x); in FRD nose down is pitch < 0."""
    q_ned = frames.quat_enu_flu_to_ned_frd(quat_from_euler(0.1, 0.2, math.pi / 2))
    assert euler_from_quat(q_ned) == pytest.approx((0.1, -0.2, 0.0), abs=1e-12)


def test_known_vectors() -> None:
    # PX4 vehicle at north 1, east 2, down -3 is at ENU (2, 1, 3)
    assert list(frames.ned_to_enu([1.0, 2.0, -3.0])) == [2.0, 1.0, 3.0]
    assert list(frames.enu_to_ned([2.0, 1.0, 3.0])) == [1.0, 2.0, -3.0]
    assert list(frames.flu_to_frd([1.0, 2.0, 3.0])) == [1.0, -2.0, -3.0]
    assert list(frames.frd_to_flu([1.0, -2.0, -3.0])) == [1.0, 2.0, 3.0]


def test_nan_stays_in_its_axis() -> None:
    """A NaN component means "not set" in a setpoint: it must not leak into other axes."""
    out = frames.ned_to_enu([math.nan, math.nan, -0.7])
    assert math.isnan(out[0]) and math.isnan(out[1]) and out[2] == 0.7


def test_yaw_and_thrust_helpers() -> None:
    assert frames.yaw_ned_to_enu(0.0) == pytest.approx(math.pi / 2)  # north
    assert frames.yaw_ned_to_enu(math.pi / 2) == pytest.approx(0.0)  # east
    assert frames.yaw_ned_to_enu(math.pi) == pytest.approx(-math.pi / 2)  # south
    assert frames.yaw_rate_ned_to_enu(0.3) == -0.3
    assert [frames.clamp_thrust(t) for t in (-1.0, 0.4, 2.0, math.nan, math.inf)] == [0.0, 0.4, 1.0, 0.0, 0.0]


def test_constants_are_the_axis_matrices() -> None:
    """The constant quaternions of the derivation are the rotations of the axis matrices."""
    r_enu_to_ned = _scipy(np.array(frames.Q_ENU_TO_NED)).as_matrix()  # rotates NED axes onto ENU ones
    assert pytest.approx(M_NED_ENU, abs=1e-15) == r_enu_to_ned.T
    assert _scipy(np.array(frames.Q_FRD_TO_FLU)).as_matrix() == pytest.approx(F_FRD_FLU, abs=1e-15)
    assert np.array(frames.ENU_TO_NED) == pytest.approx(M_NED_ENU)
    assert np.array(frames.FLU_TO_FRD) == pytest.approx(F_FRD_FLU)


# ---------------------------------------------------------------------------------------- vs scipy
@settings(max_examples=300, deadline=None)
@given(unit_quats(), st.tuples(finite, finite, finite))
def test_attitude_matches_scipy(q_enu: np.ndarray, v_body: tuple[float, float, float]) -> None:
    """A body vector mapped to the world gives the same world vector in both frame pairs."""
    q_ned = frames.quat_enu_flu_to_ned_frd(q_enu)
    assert np.linalg.norm(q_ned) == pytest.approx(1.0, abs=1e-12)
    r_enu = _scipy(q_enu).as_matrix()
    r_ned = _scipy(q_ned).as_matrix()
    assert r_ned == pytest.approx(M_NED_ENU @ r_enu @ F_FRD_FLU, abs=1e-12)
    world_ned = r_ned @ frames.flu_to_frd(v_body)
    assert frames.ned_to_enu(world_ned) == pytest.approx(r_enu @ np.array(v_body), abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.tuples(finite, finite, finite))
def test_vectors_match_the_matrices(v: tuple[float, float, float]) -> None:
    assert frames.enu_to_ned(v) == pytest.approx(M_NED_ENU @ np.array(v), abs=0.0)
    assert frames.flu_to_frd(v) == pytest.approx(F_FRD_FLU @ np.array(v), abs=0.0)
    assert list(frames.ned_to_enu(frames.enu_to_ned(v))) == list(v)
    assert list(frames.frd_to_flu(frames.flu_to_frd(v))) == list(v)


# ---------------------------------------------------------------------------------------- vs groundstation
@settings(max_examples=300, deadline=None)
@given(unit_quats())
def test_quaternions_agree_with_the_ground_station(q: np.ndarray) -> None:
    assert frames.quat_enu_flu_to_ned_frd(q) == pytest.approx(gs_frames.quat_enu_flu_to_ned_frd(q), abs=1e-12)
    assert frames.quat_ned_frd_to_enu_flu(q) == pytest.approx(gs_frames.quat_ned_frd_to_enu_flu(q), abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.tuples(finite, finite, finite), angles)
def test_vectors_and_yaw_agree_with_the_ground_station(v: tuple[float, float, float], yaw: float) -> None:
    assert list(frames.enu_to_ned(v)) == list(gs_frames.enu_to_ned(v))
    assert list(frames.ned_to_enu(v)) == list(gs_frames.ned_to_enu(v))
    assert list(frames.flu_to_frd(v)) == list(gs_frames.flu_to_frd(v))
    assert list(frames.frd_to_flu(v)) == list(gs_frames.frd_to_flu(v))
    assert frames.yaw_ned_to_enu(yaw) == pytest.approx(gs_frames.euler_ned_frd_to_enu_flu(0.0, 0.0, yaw)[2], abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(angles, st.floats(-1.5, 1.5), angles)
def test_euler_angles_agree_with_the_ground_station(roll: float, pitch: float, yaw: float) -> None:
    """Converting the attitude gives PX4's Euler angles as the ground station computes them."""
    r, p, y = euler_from_quat(frames.quat_enu_flu_to_ned_frd(quat_from_euler(roll, pitch, yaw)))
    er, ep, ey = gs_frames.euler_enu_flu_to_ned_frd(roll, pitch, yaw)
    assert p == pytest.approx(ep, abs=1e-9)
    for x, ex in ((r, er), (y, ey)):  # -pi and pi are the same angle
        assert math.remainder(x - ex, 2.0 * math.pi) == pytest.approx(0.0, abs=1e-9)
