"""VehicleLink against the project's PX4-compatible simulator (sitl/px4), two vehicles, real UDP.

Ports 26580+i (vehicle) -> 26540+i (us), away from PX4's defaults and other suites.
"""

from __future__ import annotations

import asyncio
import contextlib

import numpy as np
import pytest

sitl_px4 = pytest.importorskip("sitl.px4.server")

from groundstation.core.types import AutopilotKind, VehicleCommand  # noqa: E402
from groundstation.link import CommandRejected, MavConnection, VehicleLink, VehicleLinkConfig  # noqa: E402

pytestmark = pytest.mark.mavlink

BIND, REMOTE = 26580, 26540


@contextlib.asynccontextmanager
async def sitl_pair():
    opts = sitl_px4.SitlOptions(
        vehicles=2, api_bind_base_port=BIND, api_remote_base_port=REMOTE, gcs_link=False, physics="point_mass"
    )
    conns = [await MavConnection.open(f"udpin:127.0.0.1:{REMOTE + i}") for i in range(2)]
    links = [
        VehicleLink(c, VehicleLinkConfig(system_id=i + 1, name=f"vehicle{i}", command_timeout_s=0.3))
        for i, c in enumerate(conns)
    ]
    try:
        async with sitl_px4.SitlServer(opts):
            yield links
    finally:
        for link in links:
            await link.close()
        for c in conns:
            await c.close()


async def _stream(link: VehicleLink, thrust: float, stop: asyncio.Event) -> None:
    while not stop.is_set():
        link.send_attitude_setpoint(VehicleCommand(0.0, 0.0, 0.0, 0.0, thrust=thrust), AutopilotKind.THRUST)
        await asyncio.sleep(0.02)


async def test_connect_offboard_arm_climb_land_against_sitl():
    async with sitl_pair() as (l0, l1):
        await asyncio.wait_for(asyncio.gather(l0.wait_connected(5.0), l1.wait_connected(5.0)), 6.0)
        assert (l0.mode, l1.mode) == ("AUTO.LOITER", "AUTO.LOITER")
        assert l0.armed is False and l0.autopilot == 12
        for _ in range(100):
            if l0.state() is not None and l1.state() is not None:
                break
            await asyncio.sleep(0.02)
        s0, s1 = l0.state(), l1.state()
        # as PX4: each local frame starts at its own spawn point; the global positions tell the
        # two ends of the bar apart (vehicle 0 west of vehicle 1)
        assert abs(s0.pos_m[0]) < 0.01 and abs(s1.pos_m[0]) < 0.01
        for _ in range(100):
            g0, g1 = l0.latest("GLOBAL_POSITION_INT"), l1.latest("GLOBAL_POSITION_INT")
            if g0 is not None and g1 is not None:
                break
            await asyncio.sleep(0.02)
        assert g0 is not None and g1 is not None and g0.lon < g1.lon
        assert np.all(np.isfinite(s0.pos_m)) and s0.quat_wxyz is not None

        with pytest.raises(CommandRejected):  # no setpoint stream yet
            await l0.set_mode("OFFBOARD")

        stop = asyncio.Event()
        task = asyncio.create_task(_stream(l0, 0.2, stop))
        try:
            await asyncio.sleep(0.6)
            await l0.set_mode("OFFBOARD")
            await l0.arm()
            z0 = l0.state().pos_m[2]
            stop.set()
            await task
            stop = asyncio.Event()
            task = asyncio.create_task(_stream(l0, 0.7, stop))
            for _ in range(150):
                await asyncio.sleep(0.02)
                if l0.state().pos_m[2] > z0 + 0.2:
                    break
            assert l0.state().pos_m[2] > z0 + 0.2  # it climbs on our thrust
            assert l1.armed is False  # the other vehicle is untouched
        finally:
            stop.set()
            await task
        await l0.land(confirm=True)
        assert l0.mode == "AUTO.LAND"
