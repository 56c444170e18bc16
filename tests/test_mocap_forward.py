"""Mocap forwarding to the vehicles (rate limit, routing by name) and the replay/mock sources."""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from groundstation.core.quaternion import quat_from_euler
from groundstation.link import MavConnection, VehicleLink, VehicleLinkConfig
from groundstation.mocap import BodyPose, MocapFrame, MockSource, ReplaySource
from groundstation.runtime.forward import MocapForwarder
from sitl.natnet_server import NatNetServer

pytestmark = pytest.mark.mavlink


class Receiver(asyncio.DatagramProtocol):
    """A vehicle that only says hello (so the GCS knows its address) and records what it gets."""

    def __init__(self, sysid: int) -> None:
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.got: list = []

    def connection_made(self, transport) -> None:
        self.transport = transport

    def datagram_received(self, data, addr) -> None:
        self.got += [m for m in self.parser.parse_buffer(data) or [] if m.get_type() != "HEARTBEAT"]

    def hello(self, gcs) -> None:
        self.transport.sendto(mavlink.MAVLink_heartbeat_message(2, 12, 1, 0, 3, 3).pack(self.mav), gcs)


@pytest.fixture
async def pair():
    conn = await MavConnection.open("udpin:127.0.0.1:0")
    loop = asyncio.get_running_loop()
    receivers = []
    for sysid in (1, 2):
        r = Receiver(sysid)
        await loop.create_datagram_endpoint(lambda r=r: r, local_addr=("127.0.0.1", 0))
        r.hello(conn.transport.local_address)
        receivers.append(r)
    links = {
        f"vehicle{i}": VehicleLink(conn, VehicleLinkConfig(system_id=i + 1, name=f"vehicle{i}", timesync_rate_hz=0))
        for i in range(2)
    }
    for link in links.values():
        await link.wait_connected(2.0)
    yield links, receivers
    for link in links.values():
        await link.close()
    for r in receivers:
        r.transport.close()
    await conn.close()


def _frame(t: float, n: int) -> MocapFrame:
    q = quat_from_euler(0.0, 0.0, 0.0)
    return MocapFrame(
        t,
        {
            "vehicle0": BodyPose(np.array([1.0, 2.0, 0.5]), q),
            "vehicle1": BodyPose(np.array([-1.0, 2.0, 0.5]), q),
            "payload": BodyPose(np.zeros(3), q),
        },
        n,
    )


async def test_forwarder_rate_limits_on_capture_time_and_routes_by_name(pair):
    links, (rx0, rx1) = pair
    fwd = MocapForwarder(links, rate_hz=30.0)
    for n in range(120):  # one second of 120 Hz mocap
        fwd.on_frame(_frame(100.0 + n / 120.0, n))
    await asyncio.sleep(0.1)
    assert fwd.stats.sent == {"vehicle0": 30, "vehicle1": 30}
    v0 = [m for m in rx0.got if m.get_type() == "VISION_POSITION_ESTIMATE"]
    v1 = [m for m in rx1.got if m.get_type() == "VISION_POSITION_ESTIMATE"]
    assert len(v0) == len(v1) == 30
    assert (v0[0].x, v0[0].y, v0[0].z) == pytest.approx((2.0, 1.0, -0.5))  # NED of ENU (1, 2, 0.5)
    assert (v1[0].x, v1[0].y) == pytest.approx((2.0, -1.0))
    dt = np.diff([m.usec for m in v0]) * 1e-6
    assert np.all(np.abs(dt - 1 / 30) < 1 / 120 + 1e-6)


async def test_forwarder_skips_missing_and_bad_bodies(pair):
    links, _ = pair
    fwd = MocapForwarder(links, rate_hz=50.0)
    q = quat_from_euler(0.0, 0.0, 0.0)
    fwd.on_frame(MocapFrame(1.0, {"vehicle0": BodyPose(np.array([math.nan, 0.0, 0.0]), q)}))
    assert fwd.stats.refused == 1 and fwd.stats.missing == 1 and fwd.stats.sent == {"vehicle0": 0, "vehicle1": 0}
    with pytest.raises(ValueError, match="rate_hz"):
        MocapForwarder(links, rate_hz=0.0)


async def test_forwarder_runs_from_a_natnet_stream(pair):
    """sitl NatNet server -> NatNetSource -> MocapForwarder -> VISION_POSITION_ESTIMATE at the vehicle."""
    pytest.importorskip("natnet")  # the optional extra groundstation[mocap]
    from groundstation.mocap import MocapFrameConfig, NatNetConfig, NatNetSource, RigidBodyConfig

    links, (rx0, _) = pair
    async with NatNetServer("127.0.0.1", 0, 0, rate_hz=120.0) as server:
        cfg = NatNetConfig(
            server_address="127.0.0.1",
            command_port=server.command_port,
            data_port=server.data_port,
            local_address="127.0.0.1",
            connect_timeout_s=2.0,
        )
        source = await NatNetSource.connect(
            cfg,
            MocapFrameConfig("optitrack_yup", east_axis="+x"),
            [RigidBodyConfig(1, "vehicle0"), RigidBodyConfig(2, "vehicle1")],
        )
        fwd = MocapForwarder(links, rate_hz=40.0)
        task = asyncio.create_task(fwd.run(source))
        try:
            server.publish(
                time.monotonic(),
                {
                    1: (np.array([2.0, 1.0, 3.0]), quat_from_euler(0, 0, 0)),
                    2: (np.array([0.0, 1.0, 3.0]), quat_from_euler(0, 0, 0)),
                },
            )
            await asyncio.sleep(0.5)
        finally:
            task.cancel()
            await source.close()
    v0 = [m for m in rx0.got if m.get_type() == "VISION_POSITION_ESTIMATE"]
    assert 8 <= len(v0) <= 26  # ~40 Hz for 0.5 s
    assert (v0[-1].x, v0[-1].y, v0[-1].z) == pytest.approx((1.0, 2.0, -3.0), abs=1e-5)
    assert abs(v0[-1].usec * 1e-6 - time.monotonic()) < 1.0  # stamped on our monotonic clock


async def test_replay_source_paces_and_restamps():
    frames = [_frame(50.0 + 0.01 * i, i) for i in range(10)]
    src = ReplaySource(frames, realtime=True)
    t0 = time.monotonic()
    got = [f async for f in _take(src, 10)]
    elapsed = time.monotonic() - t0
    await src.close()
    assert 0.07 < elapsed < 0.5
    assert [f.frame_number for f in got] == list(range(10))
    np.testing.assert_allclose(np.diff([f.t_s for f in got]), 0.01, atol=1e-9)
    assert abs(got[0].t_s - t0) < 0.05  # restamped on our clock

    raw = ReplaySource(frames, realtime=False, restamp=False)
    got = [f async for f in _take(raw, 10)]
    await raw.close()
    assert [f.t_s for f in got] == [f.t_s for f in frames]


async def test_mock_source_runs_a_function_of_time():
    def poses(t: float):
        return {"vehicle0": BodyPose(np.array([math.cos(t), math.sin(t), 1.0]), np.array([1.0, 0, 0, 0]))}

    src = MockSource(poses, rate_hz=200.0)
    got = [f async for f in _take(src, 5)]
    await src.close()
    np.testing.assert_allclose(np.diff([f.t_s for f in got]), 1 / 200, atol=1e-9)
    assert got[0].bodies["vehicle0"].pos_m[2] == 1.0 and src.latest() is got[-1]


async def _take(source, n: int):
    for _ in range(n):
        yield await asyncio.wait_for(source.__anext__(), 2.0)


async def test_every_source_satisfies_the_protocol():
    from groundstation.mocap import MocapFrameConfig, MocapSource, NatNetConfig, NatNetSource

    replay = ReplaySource([], realtime=False)
    mock = MockSource(lambda t: {}, rate_hz=10.0)
    natnet_source = NatNetSource(NatNetConfig(), MocapFrameConfig("zup", east_axis="+x"), [])
    try:
        for s in (replay, mock, natnet_source):
            assert isinstance(s, MocapSource)
    finally:
        for s in (replay, mock, natnet_source):
            await s.close()
