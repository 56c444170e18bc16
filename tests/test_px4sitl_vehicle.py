"""Unit tests of the pure PX4 state machine (sitl/px4/vehicle.py): no sockets, simulated time."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from sitl.px4 import FlightMode, Link, PointMassBackend, SetpointInput, VehicleConfig
from sitl.px4.testing import GcsCodec, VehicleHarness, acks, of_type, texts

HOLD = 50593792
OFFBOARD = 393216
LAND = 100925440
TAKEOFF = 33816576
RTL = 84148224
ARM, SET_MODE, NAV_LAND, NAV_TAKEOFF = 400, 176, 21, 22
REQUEST_MESSAGE, SET_MESSAGE_INTERVAL = 512, 511
ACCEPTED, TEMP_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4

gcs = GcsCodec()


def hb(outs, link=Link.API):
    return of_type(outs, "HEARTBEAT", link)


def attitude_stream(thrust=0.5, every_s=0.02, vehicle=0, **kw):
    """A setpoint stream (50 Hz by default) for VehicleHarness.run."""
    state = {"next": -1.0}

    def stream(t):
        if t + 1e-9 >= state["next"]:
            state["next"] = t + every_s
            return [(vehicle, gcs.attitude_target(thrust=thrust, target_system=vehicle + 1, **kw))]
        return []

    return stream


def armed_in_offboard(h: VehicleHarness, thrust=0.5):
    h.run(0.5, attitude_stream(thrust))
    assert acks(h.send(gcs.command_long(SET_MODE, 1, 6, 0))) == [ACCEPTED]
    assert acks(h.send(gcs.command_long(ARM, 1))) == [ACCEPTED]


# ------------------------------------------------------------------------------------ heartbeat, modes
def test_heartbeat_at_boot_and_rate():
    h = VehicleHarness()
    outs = h.run(3.0)
    beats = hb(outs)
    assert 3 <= len(beats) <= 4  # 1 Hz (the boot tick sent one before)
    m = beats[-1]
    assert (m.type, m.autopilot) == (mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4)
    assert m.custom_mode == HOLD  # boots in Hold
    assert m.base_mode == 1 | 4 | 8 | 16  # custom + auto + guided + stabilize, not armed
    assert m.system_status == mavlink.MAV_STATE_STANDBY
    assert len(hb(outs, Link.GCS)) == len(beats)  # on every link


def test_heartbeat_keeps_wall_rate_when_sim_is_slow():
    h = VehicleHarness()
    v = h.vehicle
    v.tick(h.t_s, wall_s=100.0)
    assert hb(v.tick(h.t_s + 0.01, wall_s=101.5))  # 1.5 s of wall time, 0.01 s of sim time


@pytest.mark.parametrize("main,sub,custom", [(4, 3, HOLD), (4, 6, LAND), (4, 2, TAKEOFF), (4, 5, RTL)])
def test_set_mode_custom_modes(main, sub, custom):
    h = VehicleHarness()
    assert acks(h.send(gcs.command_long(SET_MODE, 1, main, sub))) == [ACCEPTED]
    outs = h.run(1.01)
    assert hb(outs)[-1].custom_mode == custom


def test_set_mode_refusals_and_nan():
    h = VehicleHarness()
    outs = h.send(gcs.command_long(SET_MODE, 1, 3, math.nan))  # POSCTL needs RC: refused
    assert acks(outs) == [TEMP_REJECTED] and texts(outs)
    assert acks(h.send(gcs.command_long(SET_MODE, 1, 4, 4))) == [TEMP_REJECTED]  # mission: none
    assert acks(h.send(gcs.command_long(SET_MODE, 1, 42, 0))) == [DENIED]  # no such mode
    assert acks(h.send(gcs.command_long(SET_MODE, math.nan, math.nan, math.nan))) == [DENIED]
    assert acks(h.send(gcs.command_long(SET_MODE, 0, 4, 3))) == [DENIED]  # base mode only
    assert h.vehicle.nav_mode is FlightMode.AUTO_LOITER
    # every NaN-laden command is answered, none raises
    for cmd in (ARM, SET_MODE, NAV_LAND, NAV_TAKEOFF, REQUEST_MESSAGE, SET_MESSAGE_INTERVAL, 510, 246, 31000):
        assert len(acks(h.send(gcs.command_long(cmd)))) == 1


def test_command_target_filtering_and_ack_addressing():
    h = VehicleHarness()
    assert h.send(gcs.command_long(ARM, 1, target_system=2)) == []  # other vehicle: no ack
    assert h.send(gcs.command_long(ARM, 1, target_component=190)) == []  # other component
    assert h.send(gcs.command_long(ARM, 1, target_system=0)) == []  # broadcast: not for 400
    outs = h.send(gcs.command_long(SET_MODE, 1, 4, 3, target_component=0))  # all components: ok
    ack = of_type(outs, "COMMAND_ACK")[0]
    assert (ack.command, ack.result, ack.target_system, ack.target_component) == (SET_MODE, ACCEPTED, 245, 190)
    # REQUEST_AUTOPILOT_CAPABILITIES is accepted as broadcast (PX4's evaluate_target_ok)
    outs = h.send(gcs.command_long(520, 1, target_system=0, target_component=0))
    assert of_type(outs, "AUTOPILOT_VERSION") and acks(outs) == [ACCEPTED]
    assert h.send(gcs.command_long(520, 1, target_system=7)) == []


def test_unknown_command_unsupported_and_int32max_in_long_denied():
    h = VehicleHarness()
    assert acks(h.send(gcs.command_long(31000))) == [UNSUPPORTED]
    big = float(2**31 - 1)
    assert acks(h.send(gcs.command_long(NAV_LAND, math.nan, math.nan, math.nan, math.nan, big, big))) == [DENIED]


def test_command_int_and_set_mode_message():
    h = VehicleHarness()
    msg = gcs.wire(mavlink.MAVLink_command_int_message(1, 1, 0, SET_MODE, 0, 0, 1, 4, 6, 0, 0, 0, 0))
    assert acks(h.send(msg)) == [ACCEPTED] and h.vehicle.nav_mode is FlightMode.AUTO_LAND
    msg = gcs.wire(mavlink.MAVLink_set_mode_message(1, 1, HOLD))
    outs = h.send(msg)
    assert acks(outs, SET_MODE) == [ACCEPTED] and h.vehicle.nav_mode is FlightMode.AUTO_LOITER


# ------------------------------------------------------------------------------------ arming
def test_arm_disarm_acks():
    h = VehicleHarness()
    outs = h.send(gcs.command_long(ARM, 1, math.nan))
    assert acks(outs) == [ACCEPTED] and h.vehicle.armed
    assert acks(h.send(gcs.command_long(ARM, 1))) == [ACCEPTED]  # already armed
    outs = h.run(1.01)
    assert hb(outs)[-1].base_mode & 128 and hb(outs)[-1].system_status == mavlink.MAV_STATE_ACTIVE
    assert acks(h.send(gcs.command_long(ARM, 0))) == [ACCEPTED] and not h.vehicle.armed  # on the ground
    assert acks(h.send(gcs.command_long(ARM, 0))) == [ACCEPTED]  # already disarmed
    assert acks(h.send(gcs.command_long(ARM, math.nan))) == [DENIED]
    assert acks(h.send(gcs.command_long(ARM, 3))) == [DENIED]


def test_disarm_in_air_needs_force():
    h = VehicleHarness()
    armed_in_offboard(h, thrust=0.62)
    h.run(1.5, attitude_stream(0.62))
    assert h.truth().pos_m[2] > 0.5 and h.vehicle.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR
    outs = h.send(gcs.command_long(ARM, 0))
    assert acks(outs) == [TEMP_REJECTED] and any("not landed" in t for t in texts(outs))
    assert h.vehicle.armed
    assert acks(h.send(gcs.command_long(ARM, 0, 21196))) == [ACCEPTED] and not h.vehicle.armed
    assert h.vehicle.setpoint is None  # motors off: it falls
    h.run(2.0)
    assert h.truth().pos_m[2] == pytest.approx(0.0, abs=1e-6)


def test_auto_disarm_without_takeoff_and_back_to_hold():
    h = VehicleHarness()
    armed_in_offboard(h, thrust=0.2)  # armed in OFFBOARD but never lifts off
    h.run(9.0, attitude_stream(0.2))
    assert h.vehicle.armed
    outs = h.run(1.6, attitude_stream(0.2))
    assert not h.vehicle.armed and texts(outs)
    assert h.vehicle.nav_mode is FlightMode.AUTO_LOITER  # PX4 returns to Hold after disarming


# ------------------------------------------------------------------------------------ offboard rules
def test_offboard_refused_without_stream():
    h = VehicleHarness()
    outs = h.send(gcs.command_long(SET_MODE, 1, 6, 0))
    assert acks(outs) == [TEMP_REJECTED] and any("Offboard" in t for t in texts(outs))
    h.run(0.5, attitude_stream())
    assert acks(h.send(gcs.command_long(SET_MODE, 1, 6, 0))) == [ACCEPTED]
    # disarmed, stream stopped: stays in OFFBOARD (no failsafe while disarmed) but cannot arm
    h.run(1.5)
    assert h.vehicle.nav_mode is FlightMode.OFFBOARD
    outs = h.send(gcs.command_long(ARM, 1))
    assert acks(outs) == [TEMP_REJECTED] and any("offboard" in t.lower() for t in texts(outs))
    # a stale stream no longer allows the switch either
    assert acks(h.send(gcs.command_long(SET_MODE, 1, 4, 3))) == [ACCEPTED]
    assert acks(h.send(gcs.command_long(SET_MODE, 1, 6, 0))) == [TEMP_REJECTED]


def test_proof_of_life_needs_our_address():
    h = VehicleHarness()
    h.run(0.5, lambda t: [(0, gcs.attitude_target(target_system=2))])  # for the other vehicle
    assert acks(h.send(gcs.command_long(SET_MODE, 1, 6, 0))) == [TEMP_REJECTED]
    h.run(0.2, lambda t: [(0, gcs.attitude_target(target_system=0, target_component=0))])  # broadcast
    assert acks(h.send(gcs.command_long(SET_MODE, 1, 6, 0))) == [ACCEPTED]


def test_heartbeats_do_not_keep_offboard_alive():
    h = VehicleHarness()
    armed_in_offboard(h, thrust=0.62)
    gcs_hb = gcs.wire(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    h.run(1.5, lambda t: [(0, gcs_hb)])
    assert h.vehicle.nav_mode is not FlightMode.OFFBOARD


@pytest.mark.parametrize(
    "action,expected",
    [
        (0, FlightMode.AUTO_LOITER),
        (1, FlightMode.AUTO_LOITER),
        (2, FlightMode.AUTO_LOITER),
        (3, FlightMode.AUTO_RTL),
        (4, FlightMode.AUTO_LAND),
        (5, FlightMode.AUTO_LOITER),
    ],
)
def test_offboard_loss_fallback(action, expected):
    h = VehicleHarness([VehicleConfig(0, params=(("COM_OBL_RC_ACT", action),))])
    armed_in_offboard(h, thrust=0.58)
    h.run(1.0, attitude_stream(0.58))
    h.run(0.9)  # stream stops; COM_OF_LOSS_T = 1 s
    assert h.vehicle.nav_mode is FlightMode.OFFBOARD
    outs = h.run(1.2)
    assert h.vehicle.nav_mode is expected and h.vehicle.armed
    assert any("Failsafe" in t for t in texts(outs))
    assert hb(outs)[-1].system_status == mavlink.MAV_STATE_CRITICAL
    assert hb(outs)[-1].custom_mode == expected.custom_mode
    # the fallback clears when the stream comes back (PX4: ClearCondition::WhenConditionClears)
    h.run(0.1, attitude_stream(0.5))
    assert h.vehicle.nav_mode is FlightMode.OFFBOARD and not h.vehicle.failsafe_active


def test_offboard_loss_disarm_and_terminate():
    h = VehicleHarness([VehicleConfig(0, params=(("COM_OBL_RC_ACT", 7),))])
    armed_in_offboard(h, thrust=0.58)
    h.run(1.0, attitude_stream(0.58))
    h.run(1.2)
    assert not h.vehicle.armed and h.vehicle.nav_mode is FlightMode.AUTO_LOITER
    h = VehicleHarness([VehicleConfig(0, params=(("COM_OBL_RC_ACT", 6),))])
    armed_in_offboard(h, thrust=0.58)
    h.run(1.0, attitude_stream(0.58))
    h.run(1.2)
    assert h.vehicle.terminated and h.vehicle.setpoint is None
    outs = h.run(1.05)
    assert hb(outs)[-1].system_status == mavlink.MAV_STATE_FLIGHT_TERMINATION
    assert acks(h.send(gcs.command_long(ARM, 1))) == [TEMP_REJECTED]


# ------------------------------------------------------------------------------------ setpoints
def test_attitude_target_converted_to_enu():
    h = VehicleHarness()
    armed_in_offboard(h, thrust=0.5)
    # a NED/FRD quaternion of roll 0.1, pitch 0.2, yaw 0 (north), written out by hand
    cr, sr = math.cos(0.05), math.sin(0.05)
    cp, sp = math.cos(0.1), math.sin(0.1)
    q_ned = [cr * cp, sr * cp, cr * sp, -sr * sp]
    h.send(gcs.wire(mavlink.MAVLink_set_attitude_target_message(0, 1, 1, 7, q_ned, 0, 0, 0, 0.42)))
    sp_ = h.vehicle.setpoint
    assert sp_.roll_rad == pytest.approx(0.1, abs=1e-6)
    assert sp_.pitch_rad == pytest.approx(-0.2, abs=1e-6)  # pitch negated (FRD -> FLU)
    assert sp_.yaw_rad == pytest.approx(math.pi / 2, abs=1e-6)  # north = ENU +90 deg
    assert sp_.thrust == pytest.approx(0.42, abs=1e-6) and sp_.climb_rate_m_s is None
    # ignore-thrust bit keeps the last thrust; NaN thrust is not a setpoint
    h.send(gcs.attitude_target(thrust=0.9, type_mask=7 | 64))
    assert h.vehicle.setpoint.thrust == pytest.approx(0.42, abs=1e-6)
    h.send(gcs.attitude_target(thrust=math.nan))
    assert h.vehicle.setpoint.thrust == pytest.approx(0.42, abs=1e-6)


def test_climb_rate_encoding():
    cfg = VehicleConfig(0, setpoint_input=SetpointInput.CLIMB_RATE, climb_rate_max_m_s=1.2)
    h = VehicleHarness([cfg])
    armed_in_offboard(h, thrust=0.5)
    for thrust, rate in ((0.5, 0.0), (1.0, 1.2), (0.0, -1.2), (0.75, 0.6), (1.7, 1.2)):
        h.send(gcs.attitude_target(thrust=thrust))
        assert h.vehicle.setpoint.climb_rate_m_s == pytest.approx(rate, abs=1e-6)
        assert h.vehicle.setpoint.thrust is None
    h.run(2.0, attitude_stream(0.75))
    assert h.truth().vel_m_s[2] == pytest.approx(0.6, abs=0.1)


def test_position_target_local_ned():
    h = VehicleHarness()
    pos_sp = gcs.wire(
        mavlink.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, 0b0000_1111_1111_1000, 2.0, 1.0, -1.5, 0, 0, 0, 0, 0, 0, 0, 0
        )
    )
    h.run(0.5, lambda t: [(0, pos_sp)])
    assert acks(h.send(gcs.command_long(SET_MODE, 1, 6, 0))) == [ACCEPTED]
    assert acks(h.send(gcs.command_long(ARM, 1))) == [ACCEPTED]
    h.run(8.0, lambda t: [(0, pos_sp)])
    np.testing.assert_allclose(h.truth().pos_m, [1.0, 2.0, 1.5], atol=0.1)  # NED (2, 1, -1.5) in ENU
    lpos = of_type(h.run(0.1, lambda t: [(0, pos_sp)]), "LOCAL_POSITION_NED")[-1]
    assert (lpos.x, lpos.y, lpos.z) == pytest.approx((2.0, 1.0, -1.5), abs=0.1)


# ------------------------------------------------------------------------------------ auto modes
def test_takeoff_hold_land_disarm():
    h = VehicleHarness()
    assert acks(h.send(gcs.command_long(ARM, 1))) == [ACCEPTED]
    assert acks(h.send(gcs.command_long(NAV_TAKEOFF))) == [ACCEPTED]
    h.run(6.0)
    assert h.vehicle.nav_mode is FlightMode.AUTO_LOITER
    assert h.truth().pos_m[2] == pytest.approx(2.5, abs=0.15)  # MIS_TAKEOFF_ALT
    assert acks(h.send(gcs.command_long(NAV_LAND))) == [ACCEPTED]
    outs = h.run(2.0)
    assert h.vehicle.landed_state == mavlink.MAV_LANDED_STATE_LANDING
    assert -h.truth().vel_m_s[2] == pytest.approx(0.7, abs=0.1)  # MPC_LAND_SPEED
    assert of_type(outs, "EXTENDED_SYS_STATE")[-1].landed_state == mavlink.MAV_LANDED_STATE_LANDING
    h.run(12.0, until=lambda: not h.vehicle.armed)
    assert not h.vehicle.armed and h.vehicle.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND
    assert h.vehicle.nav_mode is FlightMode.AUTO_LOITER


def test_arming_in_land_refused():
    h = VehicleHarness()
    h.send(gcs.command_long(NAV_LAND))
    assert acks(h.send(gcs.command_long(ARM, 1))) == [TEMP_REJECTED]


# ------------------------------------------------------------------------------------ parameters
def _param_values(outs):
    return of_type(outs, "PARAM_VALUE", Link.API)


def test_param_list_count_and_index():
    h = VehicleHarness([VehicleConfig(1)])
    outs = h.send(gcs.wire(mavlink.MAVLink_param_request_list_message(2, 1)))
    vals = _param_values(outs)
    n = len(vals)
    assert n >= 10
    assert [m.param_index for m in vals] == list(range(n)) and {m.param_count for m in vals} == {n}
    by_name = {m.param_id: m for m in vals}
    for name in (
        "COM_OF_LOSS_T",
        "COM_OBL_RC_ACT",
        "MAV_SYS_ID",
        "COM_DISARM_LAND",
        "COM_DISARM_PRFLT",
        "MIS_TAKEOFF_ALT",
        "MPC_LAND_SPEED",
        "EKF2_EV_CTRL",
        "EKF2_HGT_REF",
        "MPC_THR_HOVER",
    ):
        assert name in by_name
    sysid = by_name["MAV_SYS_ID"]
    assert sysid.param_type == mavlink.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", sysid.param_value))[0] == 2  # bytewise INT32
    assert by_name["COM_OF_LOSS_T"].param_value == pytest.approx(1.0)
    assert h.send(gcs.wire(mavlink.MAVLink_param_request_list_message(1, 1))) == []  # not for us


def test_param_read_and_set():
    h = VehicleHarness()
    outs = h.send(gcs.wire(mavlink.MAVLink_param_request_read_message(1, 1, b"COM_OF_LOSS_T", -1)))
    (m,) = _param_values(outs)
    idx = m.param_index
    (m2,) = _param_values(h.send(gcs.wire(mavlink.MAVLink_param_request_read_message(1, 1, b"", idx))))
    assert m2.param_id == "COM_OF_LOSS_T"
    assert h.send(gcs.wire(mavlink.MAVLink_param_request_read_message(1, 1, b"NO_SUCH", -1))) == []
    outs = h.send(gcs.wire(mavlink.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 0.5, 9)))
    assert _param_values(outs)[0].param_value == pytest.approx(0.5)
    assert len(of_type(outs, "PARAM_VALUE")) == 2  # announced on both links
    raw = struct.unpack("<f", struct.pack("<i", 4))[0]
    outs = h.send(gcs.wire(mavlink.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", raw, 6)))
    assert struct.unpack("<i", struct.pack("<f", _param_values(outs)[0].param_value))[0] == 4
    assert h.vehicle.params.int("COM_OBL_RC_ACT") == 4
    outs = h.send(gcs.wire(mavlink.MAVLink_param_set_message(1, 1, b"NOPE", 1.0, 9)))
    assert not _param_values(outs) and texts(outs)


# ------------------------------------------------------------------------------------ messages, streams
def test_request_message_and_intervals():
    h = VehicleHarness()
    outs = h.send(gcs.command_long(REQUEST_MESSAGE, 148))
    assert of_type(outs, "AUTOPILOT_VERSION") and acks(outs) == [ACCEPTED]
    assert of_type(outs, "AUTOPILOT_VERSION")[0].capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    outs = h.send(gcs.command_long(REQUEST_MESSAGE, 242))
    assert of_type(outs, "HOME_POSITION") and acks(outs) == [ACCEPTED]
    assert acks(h.send(gcs.command_long(REQUEST_MESSAGE, 264))) == [DENIED]  # FLIGHT_INFORMATION
    assert acks(h.send(gcs.command_long(REQUEST_MESSAGE, math.nan))) == [DENIED]
    assert acks(h.send(gcs.command_long(SET_MESSAGE_INTERVAL, 0, 1e6))) == [FAILED]  # heartbeat
    assert acks(h.send(gcs.command_long(SET_MESSAGE_INTERVAL, 9999, 1e6))) == [FAILED]
    assert acks(h.send(gcs.command_long(SET_MESSAGE_INTERVAL, 30, 50000))) == [ACCEPTED]  # ATTITUDE 20 Hz
    assert acks(h.send(gcs.command_long(SET_MESSAGE_INTERVAL, 32, -1))) == [ACCEPTED]  # LPOS off
    outs = h.run(1.0)
    assert 19 <= len(of_type(outs, "ATTITUDE", Link.API)) <= 21
    assert of_type(outs, "LOCAL_POSITION_NED", Link.API) == []
    assert 14 <= len(of_type(outs, "ATTITUDE", Link.GCS)) <= 16  # other link unchanged
    assert acks(h.send(gcs.command_long(SET_MESSAGE_INTERVAL, 30, 0))) == [ACCEPTED]  # default again
    assert acks(h.send(gcs.command_long(SET_MESSAGE_INTERVAL, 32, 0))) == [ACCEPTED]
    outs = h.run(1.0)
    assert 98 <= len(of_type(outs, "ATTITUDE", Link.API)) <= 101
    assert 29 <= len(of_type(outs, "LOCAL_POSITION_NED", Link.API)) <= 31


def test_default_rates_per_link():
    h = VehicleHarness()
    outs = h.run(2.0)
    api = {
        k: len(of_type(outs, k, Link.API)) / 2.0
        for k in (
            "ATTITUDE",
            "ATTITUDE_QUATERNION",
            "LOCAL_POSITION_NED",
            "ODOMETRY",
            "SYS_STATUS",
            "EXTENDED_SYS_STATE",
            "TIMESYNC",
            "BATTERY_STATUS",
            "HOME_POSITION",
        )
    }
    assert api["ATTITUDE"] == pytest.approx(100, abs=1) and api["ATTITUDE_QUATERNION"] == pytest.approx(50, abs=1)
    assert api["LOCAL_POSITION_NED"] == pytest.approx(30, abs=1) and api["ODOMETRY"] == pytest.approx(30, abs=1)
    assert api["SYS_STATUS"] == pytest.approx(5, abs=0.5) and api["TIMESYNC"] == pytest.approx(10, abs=0.5)
    assert 0.5 <= api["BATTERY_STATUS"] <= 1.0 and 0.5 <= api["HOME_POSITION"] <= 1.0
    assert len(of_type(outs, "ATTITUDE", Link.GCS)) / 2 == pytest.approx(15, abs=1)
    assert not of_type(outs, "ODOMETRY", Link.GCS)
    odo = of_type(outs, "ODOMETRY", Link.API)[-1]
    assert odo.frame_id == mavlink.MAV_FRAME_LOCAL_NED and odo.estimator_type == mavlink.MAV_ESTIMATOR_TYPE_AUTOPILOT


def test_telemetry_frames():
    be = PointMassBackend([(1.0, 2.0, 0.0)], start_yaws_rad=[0.0])  # east 1, north 2, facing east
    h = VehicleHarness(backend=be)
    outs = h.run(0.1)
    lpos = of_type(outs, "LOCAL_POSITION_NED")[-1]
    assert (lpos.x, lpos.y, lpos.z) == pytest.approx((2.0, 1.0, 0.0))
    att = of_type(outs, "ATTITUDE")[-1]
    assert att.yaw == pytest.approx(math.pi / 2)  # facing east = NED yaw +90 deg
    q = of_type(outs, "ATTITUDE_QUATERNION")[-1]
    assert (q.q1, q.q2, q.q3, q.q4) == pytest.approx((math.sqrt(0.5), 0, 0, math.sqrt(0.5)), abs=1e-6)


def test_mission_timesync_ping():
    h = VehicleHarness()
    outs = h.send(gcs.wire(mavlink.MAVLink_mission_request_list_message(1, 1, 0)))
    (mc,) = of_type(outs, "MISSION_COUNT")
    assert (mc.count, mc.target_system, mc.target_component) == (0, 245, 190)
    h.run(0.5)
    (ts,) = of_type(h.send(gcs.wire(mavlink.MAVLink_timesync_message(0, 123456))), "TIMESYNC")
    assert ts.ts1 == 123456 and ts.tc1 == pytest.approx(h.t_s * 1e9, rel=1e-3)
    assert of_type(h.send(gcs.wire(mavlink.MAVLink_ping_message(5, 7, 1, 1))), "PING")[0].target_system == 245


def test_malformed_and_unknown_messages_do_not_raise():
    h = VehicleHarness()
    bad = gcs.decode(b"\xfd\x09\x00\x00\x00\x01\x01\x00\x00\x00" + b"\x00" * 11)
    for m in bad:
        assert h.send(m) == []
    assert h.vehicle.handle_message(object(), h.t_s) == []


# ------------------------------------------------------------------------------------ external vision
def test_vision_required_when_configured():
    cfg = VehicleConfig(0, params=(("EKF2_GPS_CTRL", 0), ("EKF2_EV_CTRL", 15), ("EKF2_HGT_REF", 3)))
    h = VehicleHarness([cfg])
    outs = h.run(0.5)
    assert of_type(outs, "LOCAL_POSITION_NED") == [] and of_type(outs, "ODOMETRY") == []
    assert acks(h.send(gcs.command_long(ARM, 1))) == [TEMP_REJECTED]  # Hold needs a position
    assert acks(h.send(gcs.command_long(NAV_TAKEOFF))) == [TEMP_REJECTED]
    # mocap odometry with estimator MOCAP is not fused
    mocap = gcs.wire(
        mavlink.MAVLink_odometry_message(
            0,
            mavlink.MAV_FRAME_LOCAL_NED,
            mavlink.MAV_FRAME_BODY_FRD,
            0.5,
            0.25,
            -0.1,
            [1, 0, 0, 0],
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            [math.nan] * 21,
            [math.nan] * 21,
            0,
            mavlink.MAV_ESTIMATOR_TYPE_MOCAP,
        )
    )
    h.run(0.2, lambda t: [(0, mocap)])
    assert not h.vehicle.estimate(h.t_s).xy_valid
    # VISION_POSITION_ESTIMATE with an offset of the vision frame: the estimate follows it
    vpe = gcs.wire(mavlink.MAVLink_vision_position_estimate_message(0, 0.5, 0.25, -0.1, 0, 0, 0))
    outs = h.run(0.3, lambda t: [(0, vpe)])
    lpos = of_type(outs, "LOCAL_POSITION_NED")[-1]
    assert (lpos.x, lpos.y, lpos.z) == pytest.approx((0.5, 0.25, -0.1))
    assert acks(h.send(gcs.command_long(ARM, 1))) == [ACCEPTED]
    # vision ODOMETRY (estimator VISION) is fused too; then it times out
    vis = gcs.wire(
        mavlink.MAVLink_odometry_message(
            0,
            mavlink.MAV_FRAME_LOCAL_NED,
            mavlink.MAV_FRAME_BODY_FRD,
            1.0,
            0.0,
            0.0,
            [1, 0, 0, 0],
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            [math.nan] * 21,
            [math.nan] * 21,
            0,
            mavlink.MAV_ESTIMATOR_TYPE_VISION,
        )
    )
    h.run(0.1, lambda t: [(0, vis)])
    assert h.vehicle.estimate(h.t_s).pos_m[1] == pytest.approx(1.0)  # NED x = ENU y
    h.send(gcs.command_long(ARM, 0))
    h.run(1.0)
    assert not h.vehicle.estimate(h.t_s).xy_valid


# ------------------------------------------------------------------------------------ the physics world
def world_harness(**options):
    from sitl.px4.server import SitlOptions, make_backend, vehicle_configs_for

    opts = SitlOptions(**options)
    backend = make_backend(opts)
    return VehicleHarness(vehicle_configs_for(opts, backend), backend=backend)


def test_world_takeoff_lifts_the_bar_hold_and_land():
    h = world_harness()
    assert [v.config.setpoint_input for v in h.vehicles] == [SetpointInput.THRUST] * 2
    for i in range(2):
        assert acks(h.send(gcs.command_long(ARM, 1, target_system=i + 1), i)) == [ACCEPTED]
        assert acks(h.send(gcs.command_long(NAV_TAKEOFF, target_system=i + 1), i)) == [ACCEPTED]
    h.run(8.0)
    world = h.backend.world.snapshot()
    assert world.crash is None and all(world.cable_taut)
    for i, v in enumerate(h.vehicles):
        assert v.nav_mode is FlightMode.AUTO_LOITER
        assert h.truth(i).pos_m[2] == pytest.approx(2.5, abs=0.1)
    assert world.bar.pos_m[2] == pytest.approx(2.5 - 0.8, abs=0.1)  # hanging 0.8 m below
    assert h.vehicle.hover_thrust_estimate > h.vehicle.params["MPC_THR_HOVER"] + 0.03  # learned the load
    for i in range(2):
        h.send(gcs.command_long(NAV_LAND, target_system=i + 1), i)
    h.run(15.0, until=lambda: not any(v.armed for v in h.vehicles))
    world = h.backend.world.snapshot()
    assert world.crash is None and not any(v.armed for v in h.vehicles)
    assert world.bar.ends_on_ground == (True, True)


def test_world_without_payload():
    h = world_harness(no_payload=True)
    h.send(gcs.command_long(ARM, 1))
    h.send(gcs.command_long(NAV_TAKEOFF))
    h.run(6.0)
    world = h.backend.world.snapshot()
    assert h.truth(0).pos_m[2] == pytest.approx(2.5, abs=0.1) and world.cable_tension_n[0] == 0.0
    assert world.bar.ends_on_ground == (True, True) and world.crash is None


def test_world_climb_rate_vehicles():
    h = world_harness(setpoint_input=SetpointInput.CLIMB_RATE)  # the paper's Bebop-like pair
    v = h.vehicle
    assert v.config.setpoint_input is SetpointInput.CLIMB_RATE and v.config.climb_rate_max_m_s == 1.0
    armed_in_offboard(h, thrust=0.5)
    h.run(3.0, attitude_stream(0.75))  # +0.5 m/s
    assert h.truth().vel_m_s[2] == pytest.approx(0.5, abs=0.05)
    h.send(gcs.command_long(SET_MODE, 1, 4, 3))  # Hold, flown with climb-rate outputs
    z = h.truth().pos_m[2]
    h.run(3.0)
    assert h.truth().pos_m[2] == pytest.approx(z + 0.1, abs=0.2) and abs(h.truth().vel_m_s[2]) < 0.05
    assert h.backend.world.snapshot().crash is None
