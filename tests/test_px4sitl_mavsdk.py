"""Conformance of the simulator with the real MAVSDK library (mavsdk 4.1.0, native binding).

MAVSDK connects to both simulated vehicles, sees them as PX4 autopilots, reads their telemetry,
arms, flies OFFBOARD with attitude setpoints, stops offboard and lands; and the simulator refuses
OFFBOARD without a setpoint stream and falls back (COM_OBL_RC_ACT) when the stream stops.
"""

from __future__ import annotations

import asyncio
import errno
import json
import math
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import Autopilot  # noqa: E402
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import OffboardAsync  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.mavlink_direct import MavlinkMessage  # noqa: E402
from mavsdk.plugins.offboard import Attitude  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, LandedState  # noqa: E402

from sitl.px4 import FlightMode as Px4Mode  # noqa: E402
from sitl.px4 import SitlOptions, SitlServer  # noqa: E402
from sitl.px4.testing import GcsCodec  # noqa: E402

pytestmark = pytest.mark.mavlink


async def eventually(fn, pred, timeout_s: float, what: str):
    """Poll ``await fn()`` until ``pred(value)``; return the value or fail saying ``what``."""
    t_end = time.monotonic() + timeout_s
    value = None
    while time.monotonic() < t_end:
        value = await fn()
        if pred(value):
            return value
        await asyncio.sleep(0.05)
    raise AssertionError(f"timed out: {what} (last value {value})")


async def start_sim(opts: SitlOptions) -> SitlServer:
    sim = SitlServer(opts)
    try:
        await sim.start()
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            pytest.skip(f"ports in use by another process: {exc}")
        raise
    return sim


class Listener(asyncio.DatagramProtocol):
    """Raw pymavlink listener (a second ground station on the GCS link)."""

    def __init__(self) -> None:
        self.codec = GcsCodec()
        self.heartbeats: list = []

    def datagram_received(self, data, addr) -> None:
        for m in self.codec.decode(data):
            if m.get_type() == "HEARTBEAT":
                self.heartbeats.append(m)


async def listen(port: int):
    loop = asyncio.get_running_loop()
    try:
        transport, proto = await loop.create_datagram_endpoint(Listener, local_addr=("127.0.0.1", port))
    except OSError:
        return None, None
    return transport, proto


async def systems_by_id(m: Mavsdk, ids: set[int], timeout_s: float = 5.0) -> dict:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        found = {}
        for s in await m.get_systems():
            if await s.has_autopilot() and await s.autopilot_type() == Autopilot.PX4:
                found[await s.get_system_id()] = s
        if set(found) >= ids:
            return found
        await asyncio.sleep(0.1)
    raise AssertionError(f"MAVSDK did not find PX4 autopilots {ids}")


async def test_mavsdk_flies_both_vehicles_on_default_ports():
    sim = await start_sim(SitlOptions())  # the physics world with the bar; PX4 SITL's ports: 14580+i -> 14540+i
    gcs_transport, gcs = await listen(14550)  # and 18570+i -> 14550
    try:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as m:
            await m.add_any_connection("udpin://127.0.0.1:14540")
            await m.add_any_connection("udpin://127.0.0.1:14541")
            systems = await systems_by_id(m, {1, 2})
            vehicles = []
            for sysid in (1, 2):
                s = systems[sysid]
                vehicles.append((TelemetryAsync(s), ActionAsync(s), OffboardAsync(s)))
            # telemetry as MAVSDK decodes it (NED): as PX4, each local frame starts where its vehicle
            # spawned (both at 0); the global positions are the two bar ends, east -/+0.725 m of home
            for (tel, _, _), east in zip(vehicles, (-0.725, 0.725)):
                pv = await eventually(
                    tel.position_velocity_ned, lambda v: math.isfinite(v.position.north_m), 3, "position_velocity_ned"
                )
                assert (pv.position.north_m, pv.position.east_m, pv.position.down_m) == pytest.approx(
                    (0.0, 0.0, 0.0), abs=1e-3
                )
                pos = await eventually(tel.position, lambda p: math.isfinite(p.longitude_deg), 3, "position")
                metres_per_deg = 6371000.0 * math.pi / 180.0
                assert (pos.latitude_deg - 47.397742) * metres_per_deg == pytest.approx(0.0, abs=0.02)
                assert (pos.longitude_deg - 8.545594) * metres_per_deg * math.cos(math.radians(47.397742)) == (
                    pytest.approx(east, abs=0.02)
                )
                att = await tel.attitude_euler()
                assert att.yaw_deg == pytest.approx(90.0, abs=0.5)  # facing east
                assert not await tel.armed()
                await eventually(tel.flight_mode, lambda f: f == FlightMode.HOLD, 3, "boots in Hold")
                await eventually(tel.landed_state, lambda s: s == LandedState.ON_GROUND, 3, "on ground")
            # OFFBOARD with attitude setpoints: stream first, then start offboard, then arm
            for _, _, off in vehicles:
                await off.set_attitude(Attitude(0.0, 0.0, 90.0, 0.58))
            await asyncio.sleep(0.6)
            for _, action, off in vehicles:
                await off.start()
                await action.arm()
            for tel, _, _ in vehicles:
                await eventually(tel.armed, bool, 2, "armed")
                await eventually(tel.flight_mode, lambda f: f == FlightMode.OFFBOARD, 2, "OFFBOARD")
                await eventually(tel.position_velocity_ned, lambda v: v.position.down_m < -1.3, 6, "climbed 1.3 m")
                await eventually(tel.landed_state, lambda s: s == LandedState.IN_AIR, 2, "in air")
            world = sim.backend.world.snapshot()  # the physics behind: both vehicles carry the bar
            assert world.crash is None and world.bar.pos_m[2] > 0.2  # the bar is off the floor
            for _, _, off in vehicles:
                await off.stop()  # MAVSDK switches to Hold
            for tel, action, _ in vehicles:
                await eventually(tel.flight_mode, lambda f: f == FlightMode.HOLD, 2, "Hold after offboard.stop")
                await action.land()
            for tel, _, _ in vehicles:
                await eventually(tel.flight_mode, lambda f: f == FlightMode.LAND, 2, "Land")
            for tel, _, _ in vehicles:
                await eventually(tel.armed, lambda a: not a, 25, "disarmed after landing")
                assert await tel.landed_state() == LandedState.ON_GROUND
                assert (await tel.position_velocity_ned()).position.down_m == pytest.approx(0.0, abs=0.05)
                await eventually(tel.flight_mode, lambda f: f == FlightMode.HOLD, 2, "Hold after disarm")
            assert sim.backend.world.snapshot().crash is None
        if gcs is not None:  # GCS link on PX4's default port 14550, unless another process holds it
            assert {hb.get_srcSystem() for hb in gcs.heartbeats} == {1, 2}
    finally:
        if gcs_transport is not None:
            gcs_transport.close()
        await sim.stop()


async def test_mavsdk_offboard_refused_without_stream_then_fallback_when_stream_stops():
    base = 44500
    opts = SitlOptions(
        vehicles=1,
        physics="point_mass",
        api_bind_base_port=base + 80,
        api_remote_base_port=base + 40,
        gcs_bind_base_port=base + 70,
        gcs_remote_port=base + 50,
    )
    sim = await start_sim(opts)
    gcs_transport, gcs = await listen(base + 50)
    assert gcs is not None
    try:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        m = Mavsdk(config)
        try:
            await m.add_any_connection(f"udpin://127.0.0.1:{base + 40}")
            s = (await systems_by_id(m, {1}))[1]
            tel, action, off, param = TelemetryAsync(s), ActionAsync(s), OffboardAsync(s), ParamAsync(s)
            direct = MavlinkDirectAsync(s)
            # parameters through MAVSDK's param plugin (PX4 bytewise INT32 encoding)
            await param.set_param_int("COM_OBL_RC_ACT", 4)  # offboard loss -> Land
            assert await param.get_param_int("COM_OBL_RC_ACT") == 4
            assert await param.get_param_float("COM_OF_LOSS_T") == pytest.approx(1.0)
            await param.set_param_float("MPC_LAND_SPEED", 1.5)
            await param.set_param_float("COM_DISARM_LAND", 0.5)
            # OFFBOARD requested with no setpoint stream: PX4 refuses (TEMPORARILY_REJECTED)
            ack = await direct.send_command(
                MavlinkMessage(
                    "COMMAND_LONG",
                    0,
                    0,
                    1,
                    1,
                    json.dumps(
                        {
                            "target_system": 1,
                            "target_component": 1,
                            "command": 176,
                            "confirmation": 0,
                            "param1": 1,
                            "param2": 6,
                            "param3": 0,
                            "param4": 0,
                            "param5": 0,
                            "param6": 0,
                            "param7": 0,
                        }
                    ),
                )
            )
            assert json.loads(ack.fields_json)["result"] == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
            assert await tel.flight_mode() != FlightMode.OFFBOARD
            assert sim.vehicles[0].nav_mode is Px4Mode.AUTO_LOITER
            # with MAVSDK's stream (20 Hz) it is accepted
            await off.set_attitude(Attitude(0.0, 0.0, 90.0, 0.57))
            await asyncio.sleep(0.6)
            await off.start()
            await action.arm()
            await eventually(tel.position_velocity_ned, lambda v: v.position.down_m < -0.8, 6, "climbed")
        finally:
            m.destroy()  # the ground station dies: its setpoint stream stops without offboard.stop()
        vehicle = sim.vehicles[0]
        assert vehicle.nav_mode is Px4Mode.OFFBOARD
        t_stop = time.monotonic()
        while vehicle.nav_mode is Px4Mode.OFFBOARD and time.monotonic() - t_stop < 3:
            await asyncio.sleep(0.02)
        fallback_after = time.monotonic() - t_stop
        assert vehicle.nav_mode is Px4Mode.AUTO_LAND
        assert 0.8 <= fallback_after <= 1.6  # COM_OF_LOSS_T = 1 s
        await asyncio.sleep(1.1)  # next heartbeat on the GCS link shows it
        last = gcs.heartbeats[-1]
        assert last.custom_mode == Px4Mode.AUTO_LAND.custom_mode
        assert last.system_status == mavlink.MAV_STATE_CRITICAL
        t_end = time.monotonic() + 15
        while vehicle.armed and time.monotonic() < t_end:
            await asyncio.sleep(0.05)
        assert not vehicle.armed and sim.backend.snapshot().vehicles[0].pos_m[2] == pytest.approx(0.0, abs=0.02)
    finally:
        gcs_transport.close()
        await sim.stop()
