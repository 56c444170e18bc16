"""VehicleLink against a small fake PX4 (raw pymavlink objects) over real UDP on 127.0.0.1.

Every socket uses port 0 (the kernel picks), so these tests never clash with other suites.
"""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from groundstation import frames
from groundstation.core.quaternion import euler_from_quat, quat_from_euler
from groundstation.core.types import AutopilotKind, VehicleCommand
from groundstation.link import (
    CommandRejected,
    CommandTimeout,
    LandedState,
    MavConnection,
    SetpointError,
    SetpointLimits,
    VehicleLink,
    VehicleLinkConfig,
    VehicleTimeBase,
    VehicleTimeout,
    VisionMessage,
)
from groundstation.link.px4 import px4_custom_mode

pytestmark = pytest.mark.mavlink

NAN = float("nan")


class FakePx4(asyncio.DatagramProtocol):
    """Just enough PX4: heartbeats with custom modes, COMMAND_LONG -> COMMAND_ACK, TIMESYNC answers.

    It answers only commands addressed to its sysid (component 1 or 0), like PX4, and can drop the
    first N commands, reject some, or fall silent.
    """

    def __init__(self, gcs: tuple[str, int], sysid: int = 1, heartbeat_hz: float = 20.0) -> None:
        self.gcs = gcs
        self.sysid = sysid
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.heartbeat_hz = heartbeat_hz
        self.custom_mode = px4_custom_mode("AUTO.LOITER")
        self.armed = False
        self.silent = False
        self.drop_commands = 0
        self.reject: dict[int, tuple[int, str | None]] = {}
        self.in_progress_s: dict[int, float] = {}  # command -> IN_PROGRESS first, final ACK after that delay
        self.received: list = []
        self.boot = time.monotonic()
        self.transport: asyncio.DatagramTransport | None = None
        self._task: asyncio.Task | None = None

    @classmethod
    async def start(cls, gcs: tuple[str, int], **kw) -> FakePx4:
        loop = asyncio.get_running_loop()
        fake = cls(gcs, **kw)
        await loop.create_datagram_endpoint(lambda: fake, local_addr=("127.0.0.1", 0))
        fake._task = loop.create_task(fake._heartbeats())
        return fake

    def connection_made(self, transport) -> None:
        self.transport = transport

    @property
    def address(self) -> tuple[str, int]:
        return self.transport.get_extra_info("sockname")[:2]

    def time_boot_ms(self) -> int:
        return int((time.monotonic() - self.boot) * 1000)

    def time_usec(self) -> int:
        return int((time.monotonic() - self.boot) * 1e6)

    def send(self, msg) -> None:
        if not self.silent:
            self.transport.sendto(msg.pack(self.mav), self.gcs)
            self.mav.seq = (self.mav.seq + 1) % 256

    def heartbeat(self) -> None:
        base = 1 | (128 if self.armed else 0) | 16
        self.send(mavlink.MAVLink_heartbeat_message(2, 12, base, self.custom_mode, 4 if self.armed else 3, 3))

    async def _heartbeats(self) -> None:
        while True:
            self.heartbeat()
            await asyncio.sleep(1.0 / self.heartbeat_hz)

    def close(self) -> None:
        if self._task:
            self._task.cancel()
        self.transport.close()

    def of_type(self, mtype: str) -> list:
        return [m for m in self.received if m.get_type() == mtype]

    def datagram_received(self, data: bytes, addr) -> None:
        for msg in self.parser.parse_buffer(data) or []:
            if isinstance(msg, (mavlink.MAVLink_bad_data, mavlink.MAVLink_unknown)):
                continue
            self.received.append(msg)
            t = msg.get_type()
            if t == "COMMAND_LONG":
                self._on_command(msg)
            elif t == "TIMESYNC" and msg.tc1 == 0:
                self.send(mavlink.MAVLink_timesync_message(self.time_usec() * 1000, msg.ts1))

    def _on_command(self, msg) -> None:
        if msg.target_system != self.sysid or msg.target_component not in (0, 1):
            return
        if self.drop_commands > 0:
            self.drop_commands -= 1
            return
        delay = self.in_progress_s.pop(msg.command, None)
        if delay is not None:
            self.send(
                mavlink.MAVLink_command_ack_message(msg.command, 5, 50, 0, msg.get_srcSystem(), msg.get_srcComponent())
            )
            asyncio.get_running_loop().call_later(delay, self._on_command, msg)
            return
        result, text = self.reject.get(msg.command, (0, None))
        if text:
            self.send(mavlink.MAVLink_statustext_message(4, text.encode(), 0, 0))
        if result == 0:
            if msg.command == 400:
                self.armed = msg.param1 == 1.0
            elif msg.command == 176:
                self.custom_mode = (int(msg.param2) << 16) | (int(msg.param3) << 24)
            elif msg.command == 21:
                self.custom_mode = px4_custom_mode("AUTO.LAND")
        self.send(
            mavlink.MAVLink_command_ack_message(msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
        )
        self.heartbeat()  # PX4 publishes the new state promptly


def fast_config(**kw) -> VehicleLinkConfig:
    base = dict(
        system_id=1,
        name="vehicle0",
        heartbeat_timeout_s=0.5,
        command_timeout_s=0.2,
        command_retries=2,
        confirm_timeout_s=1.0,
        timesync_rate_hz=0.0,
    )
    base.update(kw)
    return VehicleLinkConfig(**base)


@pytest.fixture
async def gcs():
    conn = await MavConnection.open("udpin:127.0.0.1:0")
    yield conn
    await conn.close()


@pytest.fixture
async def px4(gcs):
    fake = await FakePx4.start(gcs.transport.local_address)
    yield fake
    fake.close()


async def wait_for(pred, timeout_s: float = 2.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError("condition not met in time")
        await asyncio.sleep(0.005)


async def test_connects_tracks_mode_and_armed(gcs, px4):
    changes = []
    async with VehicleLink(gcs, fast_config(), on_connection_change=changes.append) as link:
        await link.wait_connected(2.0)
        assert link.connected and link.mode == "AUTO.LOITER" and link.armed is False
        assert link.autopilot == 12 and link.system_status == 3
        await link.set_mode("OFFBOARD")
        assert link.mode == "OFFBOARD" and px4.custom_mode == 393216
        cmd = px4.of_type("COMMAND_LONG")[-1]
        assert (cmd.command, cmd.param1, cmd.param2, cmd.param3) == (176, 1.0, 6.0, 0.0)
        await link.arm()
        assert link.armed is True and px4.armed
        await link.set_mode("AUTO.LAND")
        assert px4.of_type("COMMAND_LONG")[-1].param1 == 129.0  # custom mode + armed, as MAVSDK
        assert link.mode == "AUTO.LAND"
        await link.disarm(force=True)
        assert link.armed is False
        assert px4.of_type("COMMAND_LONG")[-1].param2 == 21196.0
        # GCS heartbeat reaches the vehicle
        assert any(m.type == 6 for m in px4.of_type("HEARTBEAT"))
        assert changes == [True]


async def test_command_ack_after_a_dropped_first_attempt(gcs, px4):
    px4.drop_commands = 1
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        t0 = time.monotonic()
        await link.arm()
        cmds = px4.of_type("COMMAND_LONG")
        assert [c.confirmation for c in cmds] == [0, 1]
        assert link.stats.command_retries == 1 and link.armed
        assert 0.15 < time.monotonic() - t0 < 1.5


async def test_in_progress_ack_waits_without_resending(gcs, px4):
    px4.in_progress_s[400] = 0.5  # longer than command_timeout_s (0.2) times the attempts
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        await link.arm()
        assert len(px4.of_type("COMMAND_LONG")) == 1 and link.stats.command_retries == 0
        assert link.armed


async def test_command_rejected_carries_the_vehicle_reason(gcs, px4):
    px4.reject[400] = (1, "Arming denied: offboard signal lost")
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        with pytest.raises(CommandRejected) as err:
            await link.arm()
        e = err.value
        assert e.result == 1 and e.command == 400
        assert e.reason == "Arming denied: offboard signal lost"
        assert "vehicle0 (sysid 1)" in str(e) and "MAV_CMD_COMPONENT_ARM_DISARM" in str(e)
        assert "TEMPORARILY_REJECTED" in str(e)
        assert len(px4.of_type("COMMAND_LONG")) == 1  # a rejection is final: no retry


async def test_silent_vehicle_times_out_with_a_clear_error(gcs):
    async with VehicleLink(gcs, fast_config(command_timeout_s=0.1, command_retries=1)) as link:
        with pytest.raises(VehicleTimeout, match=r"vehicle0 \(sysid 1\): no HEARTBEAT from sysid 1 compid 1"):
            await link.wait_connected(0.2)
        t0 = time.monotonic()
        with pytest.raises(CommandTimeout) as err:
            await link.arm()
        assert 0.15 < time.monotonic() - t0 < 1.0
        msg = str(err.value)
        assert "no COMMAND_ACK for MAV_CMD_COMPONENT_ARM_DISARM after 2 attempt(s)" in msg
        assert "never had a heartbeat" in msg


async def test_vehicle_that_goes_silent_is_lost(gcs, px4):
    changes = []
    async with VehicleLink(gcs, fast_config(), on_connection_change=changes.append) as link:
        await link.wait_connected(2.0)
        px4.silent = True
        await wait_for(lambda: not link.connected, 2.0)
        await wait_for(lambda: changes == [True, False], 1.0)
        assert link.stats.lost == 1
        with pytest.raises(CommandTimeout, match="last heartbeat"):
            await link.command_long(400, 1.0, retries=0, timeout_s=0.1)
        px4.silent = False
        await link.wait_connected(2.0)
        assert changes == [True, False, True]


async def test_wrong_sysid_is_named_in_the_error(gcs, px4):
    async with VehicleLink(gcs, fast_config(system_id=7, name="vehicle1")) as link:
        with pytest.raises(VehicleTimeout, match=r"hears sysid\(s\) \[1\]"):
            await link.wait_connected(0.3)


def odometry(px4: FakePx4, pos_ned, q_ned, vel=(0.0, 0.0, 0.0), child=mavlink.MAV_FRAME_LOCAL_NED, usec=None):
    return mavlink.MAVLink_odometry_message(
        px4.time_usec() if usec is None else usec,
        mavlink.MAV_FRAME_LOCAL_NED,
        child,
        *pos_ned,
        list(q_ned),
        *vel,
        0.0,
        0.0,
        0.0,
        [NAN] * 21,
        [NAN] * 21,
        0,
        mavlink.MAV_ESTIMATOR_TYPE_AUTOPILOT,
        100,
    )


async def test_odometry_becomes_an_enu_state(gcs, px4):
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        assert link.state() is None
        # vehicle at north 1, east 2, down -3, nose east (PX4 yaw +90 deg), moving north 0.5 m/s
        c = math.sqrt(0.5)
        px4.send(odometry(px4, (1.0, 2.0, -3.0), (c, 0.0, 0.0, c), vel=(0.5, 0.0, -0.2)))
        await wait_for(lambda: link.latest("ODOMETRY") is not None)
        t_rx = link.sample("ODOMETRY").t_rx_s
        st = link.state()
        np.testing.assert_allclose(st.pos_m, [2.0, 1.0, 3.0], atol=1e-6)
        np.testing.assert_allclose(st.vel_m_s, [0.0, 0.5, 0.2], atol=1e-6)
        assert abs(st.yaw_rad) < 1e-6  # nose east is ENU yaw 0
        np.testing.assert_allclose(np.abs(st.quat_wxyz), [1, 0, 0, 0], atol=1e-6)
        # measurement time on our clock: just before it arrived
        assert -0.01 < t_rx - st.t_s < 0.01
        assert link.time_since("ODOMETRY") < 0.5

        # a tilted attitude: PX4 roll 0.2 (right wing down), pitch 0.1 (nose up), yaw 0 (north)
        q_ned = quat_from_euler(0.2, 0.1, 0.0)
        px4.send(odometry(px4, (0.0, 0.0, 0.0), q_ned))
        await wait_for(lambda: link.latest("ODOMETRY").q[1] != 0.0)
        roll, pitch, yaw = euler_from_quat(link.state().quat_wxyz)
        assert roll == pytest.approx(0.2, abs=1e-6)
        assert pitch == pytest.approx(-0.1, abs=1e-6)  # FLU pitch is the negated FRD pitch
        assert yaw == pytest.approx(math.pi / 2, abs=1e-6)  # north is ENU yaw +90 deg
        assert link.state().yaw_rad == pytest.approx(math.pi / 2, abs=1e-6)


async def test_body_frame_odometry_velocity_is_rotated_into_the_world(gcs, px4):
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        c = math.sqrt(0.5)
        # nose east, moving forward 1 m/s in BODY_FRD: that is east in the world
        px4.send(odometry(px4, (0.0, 0.0, 0.0), (c, 0, 0, c), vel=(1.0, 0.0, 0.0), child=mavlink.MAV_FRAME_BODY_FRD))
        await wait_for(lambda: link.latest("ODOMETRY") is not None)
        np.testing.assert_allclose(link.state().vel_m_s, [1.0, 0.0, 0.0], atol=1e-6)


async def test_state_timestamps_keep_the_vehicle_spacing(gcs, px4):
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        base = px4.time_usec()
        px4.send(odometry(px4, (0, 0, 0), (1, 0, 0, 0), usec=base))
        await wait_for(lambda: link.latest("ODOMETRY") is not None)
        t1 = link.state().t_s
        await asyncio.sleep(0.1)
        px4.send(odometry(px4, (0, 0, 0), (1, 0, 0, 0), usec=base + 100_000))
        await wait_for(lambda: link.latest("ODOMETRY").time_usec == base + 100_000)
        t2 = link.state().t_s
        assert t2 - t1 == pytest.approx(0.1, abs=0.02)  # the vehicle's spacing, not the arrival jitter
        assert link.clock_offset_s is not None


async def test_vehicle_time_base_reports_raw_boot_time(gcs, px4):
    async with VehicleLink(gcs, fast_config(time_base=VehicleTimeBase.VEHICLE)) as link:
        await link.wait_connected(2.0)
        px4.send(odometry(px4, (0, 0, 0), (1, 0, 0, 0), usec=12_345_678))
        await wait_for(lambda: link.latest("ODOMETRY") is not None)
        assert link.state().t_s == pytest.approx(12.345678)


async def test_local_position_and_attitude_fallback(gcs, px4):
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        px4.send(mavlink.MAVLink_local_position_ned_message(px4.time_boot_ms(), 1.0, 2.0, -3.0, 0.1, 0.2, -0.3))
        await wait_for(lambda: link.latest("LOCAL_POSITION_NED") is not None)
        st = link.state()
        np.testing.assert_allclose(st.pos_m, [2.0, 1.0, 3.0], atol=1e-6)
        np.testing.assert_allclose(st.vel_m_s, [0.2, 0.1, 0.3], atol=1e-6)
        assert st.quat_wxyz is None
        q = quat_from_euler(0.0, 0.0, 0.0)  # PX4 nose north
        px4.send(mavlink.MAVLink_attitude_quaternion_message(px4.time_boot_ms(), *q, 0, 0, 0, [0, 0, 0, 0]))
        await wait_for(lambda: link.latest("ATTITUDE_QUATERNION") is not None)
        assert link.state().yaw_rad == pytest.approx(math.pi / 2, abs=1e-6)


async def test_landed_state_and_statustext(gcs, px4):
    texts = []
    async with VehicleLink(gcs, fast_config(), on_statustext=texts.append) as link:
        await link.wait_connected(2.0)
        assert link.landed_state is None
        px4.send(mavlink.MAVLink_extended_sys_state_message(0, 2))
        await link.wait_landed_state(LandedState.IN_AIR, 1.0)
        px4.send(mavlink.MAVLink_statustext_message(6, b"Takeoff detected", 0, 0))
        st = await asyncio.wait_for(link.statustexts.get(), 1.0)
        assert st.text == "Takeoff detected" and st.severity == 6 and st.vehicle == "vehicle0 (sysid 1)"
        assert texts == [st] and str(st) == "[vehicle0 (sysid 1)] INFO: Takeoff detected"
        # a long text in two chunks
        long = "x" * 50 + "tail"
        px4.send(mavlink.MAVLink_statustext_message(3, long[:50].encode(), 7, 0))
        px4.send(mavlink.MAVLink_statustext_message(3, long[50:].encode(), 7, 1))
        st2 = await asyncio.wait_for(link.statustexts.get(), 1.0)
        assert st2.text == long


async def test_sends_a_px4_attitude_target(gcs, px4):
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        cmd = VehicleCommand(t_s=0.0, roll_rad=0.1, pitch_rad=0.05, yaw_rad=0.3, thrust=0.62)
        link.send_attitude_setpoint(cmd, AutopilotKind.THRUST)
        await wait_for(lambda: px4.of_type("SET_ATTITUDE_TARGET"))
        sp = px4.of_type("SET_ATTITUDE_TARGET")[0]
        assert (sp.target_system, sp.target_component, sp.type_mask) == (1, 1, 7)
        assert sp.thrust == pytest.approx(0.62, abs=1e-6)
        # Independent check: PX4's NED/FRD Euler angles are (roll, -pitch, pi/2 - yaw)
        expected = quat_from_euler(0.1, -0.05, math.pi / 2 - 0.3)
        q = np.array(sp.q)
        assert min(np.linalg.norm(q - expected), np.linalg.norm(q + expected)) < 1e-6
        # and back through frames to our ENU Euler angles
        r, p, y = euler_from_quat(frames.quat_ned_frd_to_enu_flu(q))
        assert (r, p, y) == pytest.approx((0.1, 0.05, 0.3), abs=1e-6)


async def test_sends_a_climb_rate_attitude_target(gcs, px4):
    async with VehicleLink(gcs, fast_config(limits=SetpointLimits(max_climb_rate_m_s=1.5))) as link:
        await link.wait_connected(2.0)
        for climb, _field in ((0.0, 0.5), (0.75, 0.75), (-1.5, 0.0), (1.5, 1.0)):
            link.send_attitude_setpoint(
                VehicleCommand(0.0, 0.0, 0.0, 0.0, climb_rate_m_s=climb), AutopilotKind.CLIMB_RATE
            )
        await wait_for(lambda: len(px4.of_type("SET_ATTITUDE_TARGET")) == 4)
        assert [round(m.thrust, 6) for m in px4.of_type("SET_ATTITUDE_TARGET")] == [0.5, 0.75, 0.0, 1.0]


@pytest.mark.parametrize(
    "cmd, autopilot, match",
    [
        (VehicleCommand(0.0, NAN, 0.0, 0.0, thrust=0.5), AutopilotKind.THRUST, "roll_rad is not finite"),
        (VehicleCommand(0.0, 0.0, 0.0, math.inf, thrust=0.5), AutopilotKind.THRUST, "yaw_rad is not finite"),
        (VehicleCommand(0.0, 0.0, 0.0, 0.0, thrust=NAN), AutopilotKind.THRUST, "thrust is not finite"),
        (VehicleCommand(0.0, 0.0, 0.0, 0.0, thrust=1.2), AutopilotKind.THRUST, "thrust 1.2000 outside"),
        (VehicleCommand(0.0, 0.0, 0.0, 0.0, thrust=-0.1), AutopilotKind.THRUST, "outside"),
        (VehicleCommand(0.0, 0.0, 0.0, 0.0, climb_rate_m_s=0.2), AutopilotKind.THRUST, "thrust is missing"),
        (VehicleCommand(0.0, 0.0, 0.0, 0.0, thrust=0.5), AutopilotKind.CLIMB_RATE, "climb_rate_m_s is missing"),
        (VehicleCommand(0.0, 0.0, 0.0, 0.0, climb_rate_m_s=2.0), AutopilotKind.CLIMB_RATE, "beyond"),
        (VehicleCommand(0.0, 0.5, 0.5, 0.0, thrust=0.5), AutopilotKind.THRUST, "tilt of"),
    ],
)
async def test_refuses_unsafe_setpoints_and_sends_nothing(gcs, px4, cmd, autopilot, match):
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        with pytest.raises(SetpointError, match=match):
            link.send_attitude_setpoint(cmd, autopilot)
        link.send_attitude_setpoint(VehicleCommand(0.0, 0.0, 0.0, 0.0, thrust=0.5), AutopilotKind.THRUST)
        await wait_for(lambda: px4.of_type("SET_ATTITUDE_TARGET"))
        await asyncio.sleep(0.02)
        assert len(px4.of_type("SET_ATTITUDE_TARGET")) == 1  # only the good one
        assert link.stats.setpoints_refused == 1 and link.stats.setpoints_sent == 1


async def test_malformed_packets_are_ignored(gcs, px4):
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        host, port = gcs.transport.local_address
        hb = mavlink.MAVLink_heartbeat_message(2, 12, 1, px4_custom_mode("POSCTL"), 3, 3).pack(px4.mav)
        broken = bytearray(hb)
        broken[12] ^= 0x55  # payload corrupted: CRC fails
        for junk in (b"\xfe\xff\x00garbage", bytes(broken), b"\xfd" * 40, hb[:7]):
            px4.transport.sendto(junk, (host, port))
        await asyncio.sleep(0.1)
        assert gcs.stats.rx_bad >= 3
        assert link.connected and link.mode == "AUTO.LOITER"  # the corrupted POSCTL heartbeat did not count


async def test_two_vehicles_on_one_port_are_kept_apart(gcs):
    a = await FakePx4.start(gcs.transport.local_address, sysid=1)
    b = await FakePx4.start(gcs.transport.local_address, sysid=2)
    b.custom_mode = px4_custom_mode("POSCTL")
    try:
        async with (
            VehicleLink(gcs, fast_config(system_id=1, name="vehicle0")) as l0,
            VehicleLink(gcs, fast_config(system_id=2, name="vehicle1")) as l1,
        ):
            await l0.wait_connected(2.0)
            await l1.wait_connected(2.0)
            assert (l0.mode, l1.mode) == ("AUTO.LOITER", "POSCTL")
            await l1.arm()
            assert b.armed and not a.armed
            assert l1.armed and not l0.armed
            assert gcs.peer_of(1) == a.address and gcs.peer_of(2) == b.address
            # vehicle 1's commands were routed to vehicle 1's address only
            assert not a.of_type("COMMAND_LONG") and b.of_type("COMMAND_LONG")
            a.send(odometry(a, (1.0, 0.0, 0.0), (1, 0, 0, 0)))
            await wait_for(lambda: l0.latest("ODOMETRY") is not None)
            await asyncio.sleep(0.02)
            assert l1.latest("ODOMETRY") is None
    finally:
        a.close()
        b.close()


async def test_other_components_do_not_count_as_the_autopilot(gcs, px4):
    cam = mavlink.MAVLink(None, srcSystem=1, srcComponent=100)
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        px4.silent = True
        await wait_for(lambda: not link.connected, 2.0)
        for _ in range(5):
            px4.transport.sendto(mavlink.MAVLink_heartbeat_message(30, 0, 0, 0, 4, 3).pack(cam), px4.gcs)
            await asyncio.sleep(0.05)
        assert not link.connected


async def test_timesync_both_ways(gcs, px4):
    async with VehicleLink(gcs, fast_config(timesync_rate_hz=20.0)) as link:
        await link.wait_connected(2.0)
        # the vehicle asks: we answer with our monotonic clock in ns, echoing ts1
        px4.send(mavlink.MAVLink_timesync_message(0, 123456789))
        await wait_for(lambda: any(m.ts1 == 123456789 and m.tc1 > 0 for m in px4.of_type("TIMESYNC")))
        ans = next(m for m in px4.of_type("TIMESYNC") if m.ts1 == 123456789)
        assert abs(ans.tc1 * 1e-9 - time.monotonic()) < 0.5
        # we ask: the round trip is measured and the offset matches the telemetry-based one
        await wait_for(lambda: link.timesync.count >= 2, 2.0)
        assert 0 <= link.timesync.rtt_s < 0.05
        expected_offset = px4.boot  # vehicle time is monotonic - boot
        assert link.timesync.offset_s == pytest.approx(expected_offset, abs=0.01)


async def test_request_message_and_message_interval(gcs, px4):
    async with VehicleLink(gcs, fast_config()) as link:
        await link.wait_connected(2.0)
        await link.request_message("AUTOPILOT_VERSION")
        await link.set_message_interval("ODOMETRY", 50.0)
        await link.set_message_interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, 0)
        await link.set_message_interval("HOME_POSITION", None)
        await link.land()
        cmds = [(c.command, c.param1, c.param2) for c in px4.of_type("COMMAND_LONG")]
        assert cmds[:4] == [(512, 148.0, 0.0), (511, 331.0, 20000.0), (511, 30.0, -1.0), (511, 242.0, 0.0)]
        assert cmds[4][0] == 21 and math.isnan(px4.of_type("COMMAND_LONG")[4].param7)
        with pytest.raises(ValueError, match="unknown MAVLink message"):
            await link.request_message("NO_SUCH_MESSAGE")


@pytest.mark.parametrize("kind", [VisionMessage.VISION_POSITION_ESTIMATE, VisionMessage.ODOMETRY])
async def test_send_vision_pose(gcs, px4, kind):
    async with VehicleLink(gcs, fast_config(vision_message=kind)) as link:
        await link.wait_connected(2.0)
        q_enu = quat_from_euler(0.0, 0.0, 0.0)  # nose east
        link.send_vision_pose(12.5, np.array([2.0, 1.0, 3.0]), q_enu)
        mtype = "VISION_POSITION_ESTIMATE" if kind == VisionMessage.VISION_POSITION_ESTIMATE else "ODOMETRY"
        await wait_for(lambda: px4.of_type(mtype))
        m = px4.of_type(mtype)[0]
        assert (m.x, m.y, m.z) == pytest.approx((1.0, 2.0, -3.0))
        if kind == VisionMessage.ODOMETRY:
            assert m.time_usec == 12_500_000
            assert (m.frame_id, m.child_frame_id, m.estimator_type) == (20, 12, 2)
            c = math.sqrt(0.5)
            np.testing.assert_allclose(m.q, [c, 0, 0, c], atol=1e-6)  # PX4 yaw +90 deg
            assert math.isnan(m.vx) and math.isnan(m.pose_covariance[0])
        else:
            assert m.usec == 12_500_000
            assert (m.roll, m.pitch) == pytest.approx((0.0, 0.0), abs=1e-6)
            assert m.yaw == pytest.approx(math.pi / 2, abs=1e-6)
        with pytest.raises(SetpointError):
            link.send_vision_pose(13.0, np.array([NAN, 0.0, 0.0]), q_enu)
        assert link.stats.vision_sent == 1
