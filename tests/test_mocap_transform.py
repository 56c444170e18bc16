"""Mocap frame -> ENU world: presets, explicit rotations, body axes, config errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groundstation.core.quaternion import euler_from_quat, quat_from_euler, quat_to_matrix
from groundstation.mocap import FramePreset, MocapFrameConfig, MocapTransform, RigidBodyConfig
from groundstation.mocap.transform import world_from_mocap_matrix


def _same_rotation(q1, q2, tol=1e-9) -> bool:
    q1, q2 = np.asarray(q1), np.asarray(q2)
    return min(np.linalg.norm(q1 - q2), np.linalg.norm(q1 + q2)) < tol


def _axis_quat(axis, angle):
    axis = np.asarray(axis, dtype=float)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


# OptiTrack y-up (x, y up, z). For each choice of east: where our ENU point (2, 1, 3) is in mocap.
@pytest.mark.parametrize(
    "east, mocap_point",
    [
        ("+x", (2.0, 3.0, -1.0)),  # east = x, north = -z
        ("-x", (-2.0, 3.0, 1.0)),  # east = -x, north = +z
        ("+z", (1.0, 3.0, 2.0)),  # east = z, north = up x east = y x z = +x
        ("-z", (-1.0, 3.0, -2.0)),  # east = -z, north = -x
    ],
)
def test_optitrack_yup_positions(east, mocap_point):
    t = MocapTransform.from_config(MocapFrameConfig(FramePreset.OPTITRACK_YUP, east_axis=east))
    np.testing.assert_allclose(t.position(mocap_point), [2.0, 1.0, 3.0], atol=1e-12)
    assert np.linalg.det(t.matrix) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "east, mocap_point",
    [
        ("+x", (2.0, 1.0, 3.0)),
        ("-x", (-2.0, -1.0, 3.0)),
        ("+y", (-1.0, 2.0, 3.0)),
        ("-y", (1.0, -2.0, 3.0)),
    ],
)
def test_zup_positions(east, mocap_point):
    t = MocapTransform.from_config(MocapFrameConfig("zup", east_axis=east))
    np.testing.assert_allclose(t.position(mocap_point), [2.0, 1.0, 3.0], atol=1e-12)


def test_yaw_about_the_mocap_up_axis_is_enu_yaw():
    t = MocapTransform.from_config(MocapFrameConfig("optitrack_yup", east_axis="+x"))
    for yaw in (0.0, 0.4, -2.0, math.pi):
        q_mocap = _axis_quat((0, 1, 0), yaw)  # rotation about mocap +y (up)
        assert _same_rotation(t.orientation(q_mocap), quat_from_euler(0.0, 0.0, yaw))


def test_tilt_about_a_mocap_horizontal_axis():
    t = MocapTransform.from_config(MocapFrameConfig("optitrack_yup", east_axis="+x"))
    # rotation about mocap +x = ENU +x (east): for a body created nose-east that is a roll
    q = t.orientation(_axis_quat((1, 0, 0), 0.3))
    assert euler_from_quat(q) == pytest.approx((0.3, 0.0, 0.0), abs=1e-9)
    # rotation about mocap -z = ENU +y (north): pitch (nose down for positive, as Ry)
    q = t.orientation(_axis_quat((0, 0, -1), 0.2))
    assert euler_from_quat(q) == pytest.approx((0.0, 0.2, 0.0), abs=1e-9)
    # body axes follow: the body's forward (FLU x) after the pitch points east and down
    fwd = quat_to_matrix(q) @ np.array([1.0, 0, 0])
    np.testing.assert_allclose(fwd, [math.cos(0.2), 0.0, -math.sin(0.2)], atol=1e-9)


def test_body_yaw_offset():
    t = MocapTransform.from_config(MocapFrameConfig("optitrack_yup", east_axis="+x"))
    # rigid body created while the vehicle pointed north (ENU yaw +90 deg): identity in the mocap
    q = t.orientation(np.array([1.0, 0, 0, 0]), math.radians(90.0))
    assert euler_from_quat(q)[2] == pytest.approx(math.pi / 2)


def test_matrix_and_quaternion_presets_match_the_named_one():
    named = MocapFrameConfig("optitrack_yup", east_axis="-z")
    m = world_from_mocap_matrix(named)
    t_named = MocapTransform.from_config(named)
    t_matrix = MocapTransform.from_config(MocapFrameConfig("matrix", matrix=tuple(m.ravel())))
    q = t_named._q
    t_quat = MocapTransform.from_config(MocapFrameConfig("quaternion", quat_wxyz=tuple(q)))
    rng = np.random.default_rng(3)
    for _ in range(20):
        p = rng.normal(size=3)
        qm = rng.normal(size=4)
        qm /= np.linalg.norm(qm)
        for t in (t_matrix, t_quat):
            np.testing.assert_allclose(t.position(p), t_named.position(p), atol=1e-9)
            assert _same_rotation(t.orientation(qm), t_named.orientation(qm), 1e-9)


def test_origin_offset():
    t = MocapTransform.from_config(MocapFrameConfig("zup", east_axis="+x", origin_offset_m=(1.0, -2.0, 0.5)))
    np.testing.assert_allclose(t.position([0.0, 0.0, 0.0]), [1.0, -2.0, 0.5])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(preset="optitrack_yup"), "east_axis: required for preset optitrack_yup"),
        (dict(preset="optitrack_yup", east_axis="+y"), "one of"),
        (dict(preset="zup", east_axis="+z"), "one of"),
        (dict(preset="matrix", matrix=(1, 0, 0)), "9 finite numbers"),
        (dict(preset="matrix", matrix=(1, 0, 0, 0, 1, 0, 0, 0, -1)), "not a rotation"),
        (dict(preset="quaternion", quat_wxyz=(1, 1, 0, 0)), "unit quaternion"),
        (dict(preset="zup", east_axis="+x", origin_offset_m=(0, 0)), "origin_offset_m"),
    ],
)
def test_frame_config_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MocapFrameConfig(**kwargs)


def test_unknown_preset_and_body_config_errors():
    with pytest.raises(ValueError):
        MocapFrameConfig("yup_guess", east_axis="+x")
    with pytest.raises(ValueError, match="name"):
        RigidBodyConfig(1, "")
    with pytest.raises(ValueError, match="id"):
        RigidBodyConfig(-1, "vehicle0")


@pytest.mark.parametrize(
    "config, exact",
    [
        (MocapFrameConfig("optitrack_yup", east_axis="+x"), True),
        (MocapFrameConfig("zup", east_axis="-y", origin_offset_m=(0.5, -1.0, 0.25)), True),
        (
            MocapFrameConfig("quaternion", quat_wxyz=(0.8, 0.1, 0.5, -0.3) / np.linalg.norm((0.8, 0.1, 0.5, -0.3))),
            False,
        ),
    ],
)
def test_the_float_pose_is_the_array_pose(config, exact):
    """``pose`` / ``pose_f`` (plain floats, what the NatNet reader calls) against ``position`` and
    ``orientation`` (numpy): the same numbers for the axis presets; within 2 ulp-ish for a general
    rotation (numpy's matrix product sums in another order)."""
    t = MocapTransform.from_config(config)
    rng = np.random.default_rng(7)
    for _ in range(500):
        p = rng.normal(size=3) * 3.0
        q = rng.normal(size=4)
        yaw = float(rng.choice([0.0, 0.3, -2.5]))
        pose = t.pose_f(*p.tolist(), *q.tolist(), yaw)
        want_p, want_q = t.position(p), t.orientation(q, yaw)
        assert isinstance(pose.pos_m, np.ndarray) and pose.quat_wxyz.shape == (4,)
        if exact:
            assert pose.pos_m.tolist() == want_p.tolist() and pose.quat_wxyz.tolist() == want_q.tolist()
        else:
            np.testing.assert_allclose(pose.pos_m, want_p, rtol=0, atol=1e-14)
            np.testing.assert_allclose(pose.quat_wxyz, want_q, rtol=0, atol=4e-15)
        assert t.pose(p, q, yaw).pos_m.tolist() == pose.pos_m.tolist()
    with pytest.raises(ValueError, match="finite and non-zero"):
        t.pose_f(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="finite and non-zero"):
        t.pose_f(0.0, 0.0, 0.0, math.nan, 0.0, 0.0, 1.0)
