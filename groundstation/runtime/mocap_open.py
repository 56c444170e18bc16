"""Opening the live flight's motion capture (:func:`open_mocap`), apart from the flight itself."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from groundstation.config import PairConfig
from groundstation.link.vehicle import VehicleLink
from groundstation.mocap.types import MocapSource
from groundstation.runtime.options import FlightAborted
from groundstation.runtime.sources import MocapStateSource


async def open_mocap(
    mocap: Any, links: tuple[VehicleLink, VehicleLink], cfg: PairConfig, *, server_clock: bool
) -> MocapStateSource:
    """The live flight's motion-capture state source: NatNet (with the server's clock for a lockstep
    simulator) or a ``motioncapture`` backend; its frames forwarded to the vehicles.

    Raises:
        FlightAborted: the source cannot be opened, or cannot give the clock asked for.
    """
    from groundstation.mocap import LibMocapSource, MocapConnectError, MocapTimestamps, NatNetSource

    system = getattr(mocap, "system", "natnet")
    source: MocapSource
    try:
        if system == "natnet":
            natnet = replace(mocap.natnet, timestamps=MocapTimestamps.SERVER) if server_clock else mocap.natnet
            source = await NatNetSource.connect(natnet, mocap.frame, mocap.bodies)
        else:
            if server_clock:
                raise FlightAborted(
                    f"motion capture: --vehicle-clock needs the mocap server's timestamps, which "
                    f"{system} through motioncapture does not give (use natnet with the simulator)"
                )
            source = await LibMocapSource.connect(mocap.libmocap(), mocap.frame, mocap.bodies)
    except MocapConnectError as exc:
        raise FlightAborted(f"motion capture: {exc}") from exc
    return MocapStateSource(source, links, estimator=cfg.estimator, forward_rate_hz=mocap.forward_rate_hz)
