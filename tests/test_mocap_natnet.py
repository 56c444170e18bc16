"""NatNet: sitl/natnet_server.py streams, groundstation.mocap.NatNetSource (and natnet's own client) read.

All sockets on 127.0.0.1 with port 0 (kernel-chosen ports).
"""

from __future__ import annotations

import asyncio
import math
import socket
import struct
import time

import numpy as np
import pytest

pytest.importorskip("natnet")  # the optional extra groundstation[mocap]

import natnet
from natnet.packet_buffer import PacketBuffer

from groundstation.core.quaternion import euler_from_quat, quat_from_euler
from groundstation.mocap import (
    MocapConnectError,
    MocapFrameConfig,
    MocapTimestamps,
    NatNetConfig,
    NatNetSource,
    RigidBodyConfig,
)
from sitl.natnet_server import NatNetServer, encode_frame

BODIES = [RigidBodyConfig(1, "vehicle0"), RigidBodyConfig(2, "vehicle1"), RigidBodyConfig(3, "payload")]
YAW = 0.7
KNOWN_POS = np.array([2.0, 1.0, 3.0])
KNOWN_Q = quat_from_euler(0.1, -0.05, YAW)


def _cfg(server: NatNetServer, **kw) -> NatNetConfig:
    return NatNetConfig(
        server_address="127.0.0.1",
        command_port=server.command_port,
        data_port=server.data_port,
        local_address="127.0.0.1",
        connect_timeout_s=2.0,
        **kw,
    )


async def _next(source, timeout_s: float = 2.0):
    return await asyncio.wait_for(source.__anext__(), timeout_s)


def _same_rotation(q1, q2, tol=1e-6) -> bool:
    q1, q2 = np.asarray(q1), np.asarray(q2)
    return min(np.linalg.norm(q1 - q2), np.linalg.norm(q1 + q2)) < tol


def test_server_streams_the_optitrack_yup_convention():
    """Hand-checked wire values: ENU (2, 1, 3) with east = mocap +x is (x, y up, z) = (2, 3, -1)."""
    pkt = encode_frame((4, 1), 5, [(1, (2.0, 3.0, -1.0), (0.0, 0.0, 0.0, 1.0), True)], 1.5, (1, 2, 3))
    buf = PacketBuffer(pkt)
    assert buf.read_uint16() == 7 and buf.read_uint16() == len(pkt) - 4
    frame = natnet.DataFrame.read_from_buffer(buf, natnet.Version(4, 1))
    assert frame.prefix.frame_number == 5 and frame.suffix.timestamp == 1.5
    assert frame.suffix.stamp_camera_mid_exposure == 1 and frame.suffix.stamp_transmit == 3
    rb = frame.rigid_bodies[0]
    assert rb.id_num == 1 and rb.pos == (2.0, 3.0, -1.0) and rb.tracking_valid

    server = NatNetServer("127.0.0.1", 0, 0, up_axis="y", east_axis="+x")
    pos, q_xyzw, valid = server._to_mocap((KNOWN_POS, quat_from_euler(0.0, 0.0, YAW)))
    assert pos == pytest.approx((2.0, 3.0, -1.0)) and valid
    # ENU yaw is a rotation about mocap +y (up): quaternion (0, sin, 0, cos) in NatNet's x y z w order
    assert q_xyzw == pytest.approx((0.0, math.sin(YAW / 2), 0.0, math.cos(YAW / 2)), abs=1e-9)


@pytest.mark.parametrize("east", ["+x", "-z"])
@pytest.mark.parametrize("version", [(3, 0), (3, 1), (4, 0), (4, 1)])
async def test_natnet_source_recovers_a_known_enu_pose(version, east):
    async with NatNetServer(
        "127.0.0.1", 0, 0, protocol_version=version, east_axis=east, body_names={1: "drone_a", 2: "drone_b", 3: "bar"}
    ) as server:
        source = await NatNetSource.connect(_cfg(server), MocapFrameConfig("optitrack_yup", east_axis=east), BODIES)
        try:
            assert source.protocol_version == natnet.Version(*version, 0, 0)
            assert server.clients  # registered as a unicast client
            server.publish(
                time.monotonic(), {1: (KNOWN_POS, KNOWN_Q), 2: None, 9: (np.zeros(3), np.array([1.0, 0, 0, 0]))}
            )
            frame = await _next(source)
            assert set(frame.bodies) == {"vehicle0"} and frame.untracked == ("vehicle1",)
            pose = frame.bodies["vehicle0"]
            np.testing.assert_allclose(pose.pos_m, KNOWN_POS, atol=1e-6)  # float32 on the wire
            assert _same_rotation(pose.quat_wxyz, KNOWN_Q)
            assert euler_from_quat(pose.quat_wxyz) == pytest.approx((0.1, -0.05, YAW), abs=1e-6)
            assert source.stats.unknown_ids == {9}
            await asyncio.sleep(0.05)
            assert source.model_names == {1: "drone_a", 2: "drone_b", 3: "bar", 9: "RigidBody9"}
        finally:
            await source.close()


async def test_wrong_east_axis_gives_a_different_world():
    """The rotation is really applied: a client configured differently from the room disagrees."""
    async with NatNetServer("127.0.0.1", 0, 0, east_axis="+x") as server:
        source = await NatNetSource.connect(_cfg(server), MocapFrameConfig("optitrack_yup", east_axis="-z"), BODIES)
        try:
            server.publish(time.monotonic(), {1: (KNOWN_POS, KNOWN_Q)})
            frame = await _next(source)
            assert not np.allclose(frame.bodies["vehicle0"].pos_m, KNOWN_POS, atol=0.1)
        finally:
            await source.close()


async def test_receive_timestamps_subtract_the_reported_latency():
    async with NatNetServer("127.0.0.1", 0, 0, latency_s=0.05) as server:
        source = await NatNetSource.connect(_cfg(server), MocapFrameConfig("optitrack_yup", east_axis="+x"), BODIES)
        try:
            t_capture = time.monotonic()
            server.publish(t_capture, {1: (KNOWN_POS, KNOWN_Q)})
            frame = await _next(source)
            arrived = time.monotonic()
            assert arrived - t_capture >= 0.049  # the server really delayed it
            assert frame.t_s == pytest.approx(t_capture, abs=0.02)  # and the client took it off again
        finally:
            await source.close()


async def test_server_timestamps_pass_through():
    async with NatNetServer("127.0.0.1", 0, 0) as server:
        source = await NatNetSource.connect(
            _cfg(server, timestamps=MocapTimestamps.SERVER), MocapFrameConfig("optitrack_yup", east_axis="+x"), BODIES
        )
        try:
            server.publish(123.456, {1: (KNOWN_POS, KNOWN_Q)})  # e.g. simulation time
            frame = await _next(source)
            assert frame.t_s == pytest.approx(123.456)
        finally:
            await source.close()


async def test_streaming_rate_and_noise():
    async with NatNetServer("127.0.0.1", 0, 0, rate_hz=100.0, pos_noise_m=0.002, att_noise_rad=0.002, seed=4) as server:
        source = await NatNetSource.connect(_cfg(server), MocapFrameConfig("optitrack_yup", east_axis="+x"), BODIES)
        try:
            server.publish(time.monotonic(), {1: (KNOWN_POS, KNOWN_Q)})
            frames = [await _next(source) for _ in range(30)]
            dt = np.diff([f.t_s for f in frames])
            assert 0.005 < float(np.median(dt)) < 0.02  # ~100 Hz
            pos = np.array([f.bodies["vehicle0"].pos_m for f in frames])
            assert 0.0005 < float(pos.std(axis=0).mean()) < 0.006
            np.testing.assert_allclose(pos.mean(axis=0), KNOWN_POS, atol=0.003)
            numbers = [f.frame_number for f in frames]
            assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers)
        finally:
            await source.close()


async def test_malformed_packets_do_not_stop_the_stream():
    async with NatNetServer("127.0.0.1", 0, 0) as server:
        source = await NatNetSource.connect(_cfg(server), MocapFrameConfig("optitrack_yup", east_axis="+x"), BODIES)
        try:
            addr = source._cmd.get_extra_info("sockname")[:2]
            junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            truncated = encode_frame((4, 1), 1, [(1, (1.0, 2.0, 3.0), (0, 0, 0, 1), True)], 0.0, (0, 0, 0))[:30]
            for pkt in (b"\x07", truncated, struct.pack("<HH", 7, 4) + b"\xff\xff\xff\xff", b"\x05\x00\x10\x00abc"):
                junk.sendto(pkt, addr)
            junk.close()
            await asyncio.sleep(0.05)
            assert source.stats.bad_packets >= 3
            server.publish(time.monotonic(), {1: (KNOWN_POS, KNOWN_Q)})
            frame = await _next(source)
            np.testing.assert_allclose(frame.bodies["vehicle0"].pos_m, KNOWN_POS, atol=1e-6)
        finally:
            await source.close()


async def test_no_server_is_a_clear_error_within_the_timeout():
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    cfg = NatNetConfig(server_address="127.0.0.1", command_port=port, local_address="127.0.0.1", connect_timeout_s=0.3)
    t0 = time.monotonic()
    with pytest.raises(MocapConnectError, match=f"127.0.0.1:{port} did not answer NAT_CONNECT within 0.3 s"):
        await NatNetSource.connect(cfg, MocapFrameConfig("optitrack_yup", east_axis="+x"), BODIES)
    assert time.monotonic() - t0 < 1.5


async def test_latest_and_callback():
    seen = []
    async with NatNetServer("127.0.0.1", 0, 0) as server:
        source = await NatNetSource.connect(
            _cfg(server), MocapFrameConfig("optitrack_yup", east_axis="+x"), BODIES, on_frame=seen.append
        )
        try:
            assert source.latest() is None
            for i in range(3):
                server.publish(float(i), {3: (KNOWN_POS + i, KNOWN_Q)})
                await _next(source)
            assert source.latest().bodies["payload"].pos_m[0] == pytest.approx(4.0)
            assert [f.frame_number for f in seen] == [1, 2, 3]
        finally:
            await source.close()
        assert source.latest() is not None
        with pytest.raises(StopAsyncIteration):
            await source.__anext__()


async def test_the_natnet_package_client_reads_our_server():
    """natnet 0.3.0's own (threaded) NatNetClient against sitl/natnet_server.py, unicast."""
    async with NatNetServer("127.0.0.1", 0, 0, protocol_version=(3, 1)) as server:
        client = natnet.NatNetClient(
            server_ip_address="127.0.0.1",
            local_ip_address="127.0.0.1",
            command_port=server.command_port,
            data_port=server.data_port,
            use_multicast=False,
        )
        got: list = []
        client.on_data_frame_received_event.handlers.append(got.append)
        try:
            await asyncio.to_thread(client.connect, 2.0)
            assert client.server_info.application_name == "Motive"
            client.run_async()
            for _ in range(50):
                server.publish(1.0, {1: (KNOWN_POS, quat_from_euler(0.0, 0.0, YAW))})
                await asyncio.sleep(0.01)
                if got:
                    break
        finally:
            await asyncio.to_thread(client.shutdown)
        assert got, "natnet client received no frame"
        rb = got[0].rigid_bodies[0]
        assert rb.id_num == 1 and rb.tracking_valid
        assert rb.pos == pytest.approx((2.0, 3.0, -1.0))  # y-up, east = +x
        assert rb.rot == pytest.approx((0.0, math.sin(YAW / 2), 0.0, math.cos(YAW / 2)), abs=1e-6)


def _multicast_loopback_works() -> bool:
    try:
        rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        rx.bind(("", 0))
        port = rx.getsockname()[1]
        rx.setsockopt(
            socket.IPPROTO_IP,
            socket.IP_ADD_MEMBERSHIP,
            socket.inet_aton("239.255.42.98") + socket.inet_aton("127.0.0.1"),
        )
        rx.settimeout(0.2)
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
        tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        tx.sendto(b"x", ("239.255.42.98", port))
        ok = rx.recv(10) == b"x"
        rx.close()
        tx.close()
        return ok
    except OSError:
        return False


@pytest.mark.skipif(not _multicast_loopback_works(), reason="no multicast on the loopback interface here")
async def test_multicast():
    group = "239.255.42.97"
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    data_port = probe.getsockname()[1]
    probe.close()
    async with NatNetServer("127.0.0.1", 0, data_port, multicast_address=group) as server:
        cfg = NatNetConfig(
            server_address="127.0.0.1",
            command_port=server.command_port,
            data_port=data_port,
            local_address="127.0.0.1",
            multicast=True,
            multicast_address=group,
            connect_timeout_s=2.0,
        )
        source = await NatNetSource.connect(cfg, MocapFrameConfig("optitrack_yup", east_axis="+x"), BODIES)
        try:
            assert source.server.multicast is True
            server._clients.clear()  # only the group now
            server.publish(time.monotonic(), {1: (KNOWN_POS, KNOWN_Q)})
            frame = await _next(source)
            np.testing.assert_allclose(frame.bodies["vehicle0"].pos_m, KNOWN_POS, atol=1e-6)
        finally:
            await source.close()
