"""Pure parts of the link layer: PX4 mode table, message encoding/decoding, clocks, config checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from groundstation.core.quaternion import (
    euler_from_quat,
    quat_from_euler,
    quat_from_matrix,
    quat_multiply,
    quat_normalize,
    quat_to_matrix,
    rotate,
)
from groundstation.core.types import AutopilotKind, VehicleCommand
from groundstation.link.clock import ClockMapper, TimesyncEstimator
from groundstation.link.errors import SetpointError
from groundstation.link.messages import (
    SetpointLimits,
    VisionFrame,
    attitude_quat_ned_frd,
    attitude_target,
    climb_rate_to_thrust_field,
    odometry_to_state,
    thrust_field_to_climb_rate,
    vision_odometry_msg,
    vision_position_estimate_msg,
)
from groundstation.link.px4 import (
    PX4_MODES,
    canonical_mode,
    command_name,
    enum_name,
    is_armed,
    message_id,
    px4_custom_mode,
    px4_main_sub,
    px4_mode_name,
)
from groundstation.link.vehicle import VehicleLinkConfig

NAN = float("nan")


# values from docs/px4-mavlink.md section 1 (commander/px4_custom_mode.h)
@pytest.mark.parametrize(
    "mode, custom_mode",
    [
        ("MANUAL", 65536),
        ("ALTCTL", 131072),
        ("POSCTL", 196608),
        ("AUTO.TAKEOFF", 33816576),
        ("AUTO.LOITER", 50593792),
        ("AUTO.RTL", 84148224),
        ("AUTO.LAND", 100925440),
        ("OFFBOARD", 393216),
        ("STABILIZED", 458752),
    ],
)
def test_px4_mode_table_both_ways(mode, custom_mode):
    assert px4_custom_mode(mode) == custom_mode
    assert px4_mode_name(custom_mode) == mode


def test_every_mode_round_trips_and_aliases_work():
    for name in PX4_MODES:
        assert px4_mode_name(px4_custom_mode(name)) == name
    assert canonical_mode("hold") == "AUTO.LOITER" and canonical_mode("land") == "AUTO.LAND"
    assert px4_main_sub("offboard") == (6, 0)
    assert px4_mode_name(6 << 16 | 9 << 24) == "OFFBOARD"  # unknown sub of a non-AUTO mode
    assert px4_mode_name(4 << 16 | 42 << 24) == "UNKNOWN(4,42)"
    with pytest.raises(ValueError, match="unknown PX4 mode 'FLY'"):
        px4_main_sub("FLY")


def test_armed_bit_and_enum_names():
    assert is_armed(129) and not is_armed(1)
    assert enum_name("MAV_RESULT", 4) == "FAILED"
    assert command_name(400) == "MAV_CMD_COMPONENT_ARM_DISARM"
    assert message_id("odometry") == 331 and message_id(30) == 30


def test_quaternion_helpers_agree_with_matrices():
    rng = np.random.default_rng(1)
    for _ in range(50):
        r, p, y = rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(-3, 3)
        q = quat_from_euler(r, p, y)
        assert euler_from_quat(q) == pytest.approx((r, p, y), abs=1e-9)
        m = quat_to_matrix(q)
        rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
        ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
        rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
        np.testing.assert_allclose(m, rz @ ry @ rx, atol=1e-12)
        q2 = quat_from_matrix(m)
        assert min(np.linalg.norm(q2 - q), np.linalg.norm(q2 + q)) < 1e-9
        v = rng.normal(size=3)
        np.testing.assert_allclose(rotate(q, v), m @ v, atol=1e-12)
        qb = quat_from_euler(0.3, -0.2, 1.0)
        np.testing.assert_allclose(quat_to_matrix(quat_multiply(q, qb)), m @ quat_to_matrix(qb), atol=1e-12)


def test_attitude_target_quaternion_is_ned_frd():
    lim = SetpointLimits()
    for r, p, y in ((0.0, 0.0, 0.0), (0.1, 0.05, 0.3), (-0.2, 0.3, -2.5), (0.0, 0.0, math.pi)):
        t = attitude_target(VehicleCommand(0.0, r, p, y, thrust=0.4), AutopilotKind.THRUST, lim)
        expected = quat_from_euler(r, -p, math.pi / 2 - y)
        q = np.array(t.q_wxyz)
        assert min(np.linalg.norm(q - expected), np.linalg.norm(q + expected)) < 1e-9
        assert t.thrust == 0.4 and t.type_mask == 7
    # ENU yaw 0 (nose east) is PX4 yaw +90 deg
    t = attitude_target(VehicleCommand(0.0, 0.0, 0.0, 0.0, thrust=0.5), AutopilotKind.THRUST, lim)
    np.testing.assert_allclose(t.q_wxyz, [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], atol=1e-12)


def test_the_setpoint_quaternion_on_floats_is_the_numpy_one_exactly():
    """``attitude_quat_ned_frd`` (what every setpoint sends) against the composition of the array
    functions it replaces: bit for bit."""
    from groundstation import frames

    rng = np.random.default_rng(3)
    for _ in range(3000):
        roll, pitch, yaw = rng.uniform(-0.7, 0.7), rng.uniform(-0.7, 0.7), rng.uniform(-7.0, 7.0)
        want = quat_normalize(frames.quat_enu_flu_to_ned_frd(quat_from_euler(roll, pitch, yaw)))
        assert attitude_quat_ned_frd(roll, pitch, yaw) == tuple(want.tolist())


def test_climb_rate_encoding_matches_the_vehicle_side():
    for v in (-1.0, -0.3, 0.0, 0.25, 1.0):
        f = climb_rate_to_thrust_field(v, 1.0)
        assert 0.0 <= f <= 1.0
        assert thrust_field_to_climb_rate(f, 1.0) == pytest.approx(v)
    assert climb_rate_to_thrust_field(0.0, 2.0) == 0.5
    assert climb_rate_to_thrust_field(2.0, 2.0) == 1.0
    # sitl/px4/interfaces.py documents the same decoding: (thrust - 0.5) * 2 * climb_rate_max_m_s
    assert thrust_field_to_climb_rate(0.8, 1.5) == pytest.approx((0.8 - 0.5) * 2 * 1.5)


def test_attitude_target_limits():
    lim = SetpointLimits(max_tilt_deg=20.0, max_climb_rate_m_s=0.5, min_thrust=0.1, max_thrust=0.9)
    ok = attitude_target(VehicleCommand(0.0, math.radians(19.9), 0.0, 0.0, thrust=0.9), AutopilotKind.THRUST, lim)
    assert ok.thrust == 0.9
    with pytest.raises(SetpointError, match=r"tilt of 20\.4 deg > max_tilt_deg 20"):
        attitude_target(
            VehicleCommand(0.0, math.radians(14.5), math.radians(14.5), 0.0, thrust=0.5), AutopilotKind.THRUST, lim
        )
    with pytest.raises(SetpointError, match="outside"):
        attitude_target(VehicleCommand(0.0, 0.0, 0.0, 0.0, thrust=0.05), AutopilotKind.THRUST, lim)
    with pytest.raises(SetpointError, match="beyond"):
        attitude_target(VehicleCommand(0.0, 0.0, 0.0, 0.0, climb_rate_m_s=-0.6), AutopilotKind.CLIMB_RATE, lim)
    with pytest.raises(SetpointError, match="not a number"):
        attitude_target(VehicleCommand(0.0, "x", 0.0, 0.0, thrust=0.5), AutopilotKind.THRUST, lim)  # type: ignore[arg-type]  # a str on purpose
    with pytest.raises(ValueError, match="max_tilt_deg"):
        SetpointLimits(max_tilt_deg=95.0)
    with pytest.raises(ValueError, match="min_thrust/max_thrust"):
        SetpointLimits(min_thrust=0.6, max_thrust=0.5)


def _odo(frame_id, child, pos, q, vel):
    return mavlink.MAVLink_odometry_message(
        1, frame_id, child, *pos, list(q), *vel, 0, 0, 0, [NAN] * 21, [NAN] * 21, 0, 1, 100
    )


def test_odometry_decoding_frames():
    c = math.sqrt(0.5)
    st = odometry_to_state(_odo(1, 1, (1.0, 2.0, -3.0), (c, 0, 0, c), (0.5, 0.0, 0.0)), 7.0)
    np.testing.assert_allclose(st.pos_m, [2.0, 1.0, 3.0])
    np.testing.assert_allclose(st.vel_m_s, [0.0, 0.5, 0.0], atol=1e-12)
    assert st.t_s == 7.0 and abs(st.yaw_rad) < 1e-12
    # body velocity, vehicle pitched nose down 30 deg (FRD pitch -30) heading north, flying forward
    q = quat_from_euler(0.0, math.radians(-30), 0.0)
    st = odometry_to_state(_odo(1, 12, (0, 0, 0), q, (1.0, 0.0, 0.0)), 0.0)
    np.testing.assert_allclose(st.vel_m_s, [0.0, math.cos(math.radians(30)), -0.5], atol=1e-9)
    # unknown velocity and attitude
    st = odometry_to_state(_odo(20, 12, (0, 0, 0), (NAN, 0, 0, 0), (NAN, NAN, NAN)), 0.0)
    assert st.quat_wxyz is None and np.all(np.isnan(st.vel_m_s)) and math.isnan(st.yaw_rad)
    assert odometry_to_state(_odo(0, 1, (0, 0, 0), (1, 0, 0, 0), (0, 0, 0)), 0.0) is None  # global frame
    assert odometry_to_state(_odo(1, 1, (NAN, 0, 0), (1, 0, 0, 0), (0, 0, 0)), 0.0) is None


def test_vision_messages_fields():
    q = quat_from_euler(0.1, 0.2, 0.3)  # ENU/FLU
    v = vision_position_estimate_msg(1.25, (2.0, 1.0, 3.0), q, reset_counter=3, pos_var_m2=1e-4, att_var_rad2=1e-3)
    assert v.usec == 1_250_000 and (v.x, v.y, v.z) == (1.0, 2.0, -3.0) and v.reset_counter == 3
    assert (v.roll, v.pitch, v.yaw) == pytest.approx((0.1, -0.2, math.pi / 2 - 0.3))
    assert v.covariance[0] == 1e-4 and v.covariance[15] == 1e-3 and v.covariance[1] == 0.0
    o = vision_odometry_msg(1.25, (2.0, 1.0, 3.0), q, vel_enu=(0.1, 0.2, 0.3), frame=VisionFrame.LOCAL_NED)
    assert (o.frame_id, o.child_frame_id, o.estimator_type, o.quality) == (1, 1, 2, 100)
    assert (o.vx, o.vy, o.vz) == pytest.approx((0.2, 0.1, -0.3))
    expected = quat_from_euler(0.1, -0.2, math.pi / 2 - 0.3)
    assert min(np.linalg.norm(np.array(o.q) - expected), np.linalg.norm(np.array(o.q) + expected)) < 1e-9
    for bad in ((NAN, 0, 0), (0, 0)):
        with pytest.raises(SetpointError, match="position"):
            vision_position_estimate_msg(1.0, bad, q)
    with pytest.raises(SetpointError, match="quaternion"):
        vision_odometry_msg(1.0, (0, 0, 0), (0.0, 0.0, 0.0, 0.0))
    with pytest.raises(SetpointError, match="negative"):
        vision_odometry_msg(-1.0, (0, 0, 0), (1.0, 0.0, 0.0, 0.0))


def test_clock_mapper_takes_the_least_delayed_sample_and_survives_a_reboot():
    m = ClockMapper(window_s=5.0, jump_s=1.0)
    assert m.offset_s is None and m.to_local(1.0) is None
    offset = 100.0
    for i, delay in enumerate([0.004, 0.001, 0.010, 0.002]):
        t_v = 1.0 + 0.1 * i
        m.observe(t_v, t_v + offset + delay)
    assert m.offset_s == pytest.approx(offset + 0.001)
    assert m.to_local(2.0) == pytest.approx(102.001)
    # window: after 5 s the 1 ms sample expires and the best recent one is used
    for i in range(60):
        t_v = 2.0 + 0.1 * i
        m.observe(t_v, t_v + offset + 0.003)
    assert m.offset_s == pytest.approx(offset + 0.003)
    # reboot: vehicle time restarts at 0
    m.observe(0.05, 200.0)
    assert m.resets == 1 and m.offset_s == pytest.approx(199.95)


def test_timesync_estimator():
    e = TimesyncEstimator()
    e.observe(10.0, 3.0015, 10.004)  # rtt 4 ms
    e.observe(11.0, 4.0005, 11.001)  # rtt 1 ms: the best
    assert e.rtt_s == pytest.approx(0.001) and e.offset_s == pytest.approx(7.0)


def test_vehicle_link_config_checks():
    with pytest.raises(ValueError, match="system_id"):
        VehicleLinkConfig(system_id=0)
    with pytest.raises(ValueError, match="heartbeat_timeout_s"):
        VehicleLinkConfig(system_id=1, heartbeat_timeout_s=0.0)
    with pytest.raises(ValueError, match="command_retries"):
        VehicleLinkConfig(system_id=1, command_retries=-1)
