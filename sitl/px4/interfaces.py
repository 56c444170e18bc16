"""Types shared by the PX4-compatible endpoint: setpoints to the physics, truth from it, config."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, NamedTuple

import numpy as np

from ..state import AttitudeSetpoint
from ..validation import flag, number, positive, validate_fields

MavMessage = Any
"""A pymavlink message object (pymavlink has no type hints)."""

__all__ = [
    "AttitudeSetpoint",
    "Link",
    "MavMessage",
    "Outgoing",
    "SetpointInput",
    "VehicleConfig",
    "VehicleTruth",
]


class SetpointInput(str, Enum):
    """What the simulated autopilot's inner loop takes besides attitude (as AutopilotKind)."""

    THRUST = "thrust"
    """PX4: SET_ATTITUDE_TARGET ``thrust`` is normalized collective thrust [0, 1]."""
    CLIMB_RATE = "climb_rate"
    """Bebop-like: ``thrust`` carries a climb rate, ``(thrust - 0.5) * 2 * climb_rate_max_m_s``."""


class Link(str, Enum):
    """The two MAVLink links of a PX4 SITL instance."""

    API = "api"  # onboard/offboard link: binds 14580+i, talks to 14540+i, high rates
    GCS = "gcs"  # normal link: binds 18570+i, talks to 14550, lower rates


class Outgoing(NamedTuple):
    """A message the vehicle wants sent on one link."""

    link: Link
    msg: MavMessage


@dataclass(frozen=True)
class VehicleTruth:
    """Physics truth of one vehicle, as the endpoint reads it from the backend.

    Attributes:
        pos_m: centre of mass [m; world ENU].
        vel_m_s: velocity [m/s; world ENU].
        quat_wxyz: attitude, body FLU -> world ENU.
        omega_rad_s: body rates [rad/s; body FLU].
        thrust: applied normalized collective thrust [0, 1] (for the battery model), if known.
        on_ground: the physics reports ground contact, if it knows.
    """

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    quat_wxyz: np.ndarray
    omega_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    thrust: float | None = None
    on_ground: bool | None = None


@dataclass(frozen=True)
class VehicleConfig:
    """Configuration of one simulated PX4 vehicle.

    Attributes:
        instance: PX4 SITL instance i (sysid i + 1, ports 14580+i / 14540+i / 18570+i).
        setpoint_input: thrust (PX4) or climb rate (Bebop-like), see :class:`SetpointInput`.
        climb_rate_max_m_s: climb rate at thrust field 1.0 (climb-rate input only).
        params: parameter overrides, e.g. ``(("COM_OBL_RC_ACT", 5.0),)``.
        home_lat_deg, home_lon_deg, home_alt_m: geodetic position of the world (room) origin, the
            reference every global position is projected from (PX4 SITL's default home).
        origin_at_spawn: the estimator's local origin where the vehicle stood at its first truth
            (PX4: where EKF2 initialised, so each vehicle's local frame starts at its own spawn
            point); False: at the world origin (one frame shared by every vehicle).
        battery_cells, battery_capacity_mah: battery model.
        max_tilt_deg: tilt limit of the airframe's inner loop; the position controller stays within
            it and within MPC_TILTMAX_AIR.
        vision_timeout_s: external vision older than this no longer aids the estimate.
        gcs_link_raised_rates: SITL raises several GCS-link rates to 50 Hz (docs/px4-mavlink.md §5).
    """

    instance: int = number(0, ge=0, le=248)
    setpoint_input: SetpointInput = SetpointInput.THRUST
    climb_rate_max_m_s: float = positive(1.0)
    params: tuple[tuple[str, float], ...] = ()
    home_lat_deg: float = 47.397742
    home_lon_deg: float = 8.545594
    home_alt_m: float = 488.0
    origin_at_spawn: bool = flag(False)
    battery_cells: int = number(4, ge=1)
    battery_capacity_mah: float = positive(5000.0)
    max_tilt_deg: float = number(30.0, ge=1.0, le=89.0)
    vision_timeout_s: float = positive(0.5)
    gcs_link_raised_rates: bool = False

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def sysid(self) -> int:
        """MAVLink system id: PX4 SITL instance i is system i + 1."""
        return self.instance + 1
