"""PX4-SITL-compatible MAVLink endpoints around the physics (``groundstation sitl``).

* :class:`Px4Vehicle` - the pure protocol state machine of one PX4 instance.
* :class:`SitlOptions`, :class:`SitlServer`, :func:`serve`, :func:`run_sitl` - the runnable simulator.
* :class:`PhysicsBackend`, :class:`PointMassBackend`, :class:`WorldBackend` - physics behind it.

See docs/sitl.md for what behaves like PX4 and what is simplified.
"""

from .backend import BackendSnapshot, PhysicsBackend, PointMassBackend, PointMassParams, WorldBackend
from .interfaces import AttitudeSetpoint, Link, Outgoing, SetpointInput, VehicleConfig, VehicleTruth
from .modes import FlightMode
from .server import SitlOptions, SitlServer, main, run_sitl, serve
from .vehicle import Estimate, Px4Vehicle

__all__ = [
    "AttitudeSetpoint",
    "BackendSnapshot",
    "Estimate",
    "FlightMode",
    "Link",
    "Outgoing",
    "PhysicsBackend",
    "PointMassBackend",
    "PointMassParams",
    "Px4Vehicle",
    "SetpointInput",
    "SitlOptions",
    "SitlServer",
    "VehicleConfig",
    "VehicleTruth",
    "WorldBackend",
    "main",
    "run_sitl",
    "serve",
]
