"""Helpers for loopback flights: the ground station (``fly``) against the software vehicles
(``groundstation sitl``) over real UDP on 127.0.0.1. Each test module picks its own ports, so
that modules never share a socket."""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

from groundstation.runtime.flight import FlyOptions
from groundstation.setup import FlightSetup
from groundstation.sim.sitl_service import SitlServiceOptions, serve_sitl


@dataclasses.dataclass(frozen=True)
class Ports:
    """The UDP ports of one module's simulator: API link bind/remote, GCS link bind/remote, NatNet
    (command port; data is the next one)."""

    api_bind: int
    api_remote: int
    gcs_bind: int
    gcs_remote: int
    natnet: int = 0

    @property
    def urls(self) -> tuple[str, str]:
        """The ground station's connection strings for vehicles 0 and 1."""
        return (f"udpin:127.0.0.1:{self.api_remote}", f"udpin:127.0.0.1:{self.api_remote + 1}")


def natnet_mocap(setup: FlightSetup, ports: Ports) -> Any:
    """The config's motion-capture input pointed at the simulator's NatNet server."""
    mocap = setup.pair.links.mocap
    natnet = dataclasses.replace(
        mocap.natnet, server_address="127.0.0.1", command_port=ports.natnet, data_port=ports.natnet + 1
    )
    return dataclasses.replace(mocap, natnet=natnet)


@contextlib.asynccontextmanager
async def lockstep_sitl(
    setup: FlightSetup, ports: Ports, *, lockstep: bool = True, natnet: bool = True, **service: Any
) -> AsyncIterator[Any]:
    """The simulator serving ``setup`` until the block ends; yields its ``SitlServer``.
    ``service``: further :class:`SitlServiceOptions` fields (e.g. ``local_frames="shared"``)."""
    opts = SitlServiceOptions(
        setup=setup,
        lockstep=lockstep,
        natnet=natnet,
        natnet_ports=(ports.natnet, ports.natnet + 1),
        api_base_port=ports.api_bind,
        api_remote_base_port=ports.api_remote,
        gcs_base_port=ports.gcs_bind,
        gcs_remote_port=ports.gcs_remote,
        **service,
    )
    servers: list[Any] = []
    sim = asyncio.create_task(serve_sitl(opts, on_ready=servers.append))
    try:
        while not servers:
            if sim.done():
                sim.result()  # e.g. a port in use: raise it here
            await asyncio.sleep(0.01)
        yield servers[0]
    finally:
        sim.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await sim


def fly_options(setup: FlightSetup, ports: Ports, log_dir: Path | None, **overrides: Any) -> FlyOptions:
    """``fly`` against the lockstep simulator on ``ports`` (the vehicles' clock, short timeouts)."""
    base: dict[str, Any] = dict(
        setup=setup,
        vehicle_urls=ports.urls,
        log_dir=log_dir,
        vehicle_clock=True,
        connect_timeout_s=8.0,
        state_timeout_s=0.5,
        landing_timeout_s=20.0,
    )
    base.update(overrides)
    return FlyOptions(**base)


def run_bounded(coro: Any, timeout_s: float) -> Any:
    """Run ``coro`` in a new event loop, failing after ``timeout_s``."""

    async def bounded() -> Any:
        return await asyncio.wait_for(coro, timeout_s)

    return asyncio.run(bounded())
