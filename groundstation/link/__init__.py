"""The ground station's MAVLink link layer (pymavlink's generated MAVLink 2 codec, asyncio).

Typical use::

    conn = await MavConnection.open("udpin:0.0.0.0:14540")
    link = VehicleLink(conn, VehicleLinkConfig(system_id=1, name="vehicle0"))
    await link.wait_connected(10.0)
    await link.set_mode("OFFBOARD"); await link.arm()
    link.send_attitude_setpoint(cmd, AutopilotKind.THRUST)   # every control cycle
    state = link.state()                                     # ENU VehicleState

See docs/link.md.
"""

from .connection import ConnectionStats, MavConnection
from .errors import (
    CommandError,
    CommandRejected,
    CommandTimeout,
    ConnectionStringError,
    LinkError,
    SetpointError,
    TransportClosed,
    VehicleTimeout,
)
from .messages import AttitudeTarget, SetpointLimits, VisionFrame, VisionMessage
from .px4 import LandedState, px4_custom_mode, px4_mode_name
from .transport import ConnectionSpec, Datagram, Transport, open_transport, parse_connection_string
from .vehicle import StatusText, VehicleLink, VehicleLinkConfig, VehicleTimeBase

__all__ = [
    "AttitudeTarget",
    "CommandError",
    "CommandRejected",
    "CommandTimeout",
    "ConnectionSpec",
    "ConnectionStats",
    "ConnectionStringError",
    "Datagram",
    "LandedState",
    "LinkError",
    "MavConnection",
    "SetpointError",
    "SetpointLimits",
    "StatusText",
    "Transport",
    "TransportClosed",
    "VehicleLink",
    "VehicleLinkConfig",
    "VehicleTimeBase",
    "VehicleTimeout",
    "VisionFrame",
    "VisionMessage",
    "open_transport",
    "parse_connection_string",
    "px4_custom_mode",
    "px4_mode_name",
]
