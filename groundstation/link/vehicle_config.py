"""The plain data of one vehicle link: its configuration, its timeline choice and its counters.

Kept apart from :mod:`groundstation.link.vehicle` so that the parts of a
:class:`~groundstation.link.vehicle.VehicleLink` (telemetry, status, commands, streams) can take
the configuration without importing the link itself. All three names are re-exported by
:mod:`groundstation.link.vehicle` and :mod:`groundstation.link`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from groundstation.core.validation import non_negative, number, positive, validate_fields

from .messages import SetpointLimits, VisionFrame, VisionMessage


class VehicleTimeBase(str, Enum):
    """Which timeline ``state().t_s`` is on."""

    GROUND = "ground"
    """Vehicle stamps mapped onto the ground station's monotonic clock (live flight, real-time SITL)."""
    VEHICLE = "vehicle"
    """The vehicle's own time since boot [s], unmapped (lockstep simulation, where sim time is the clock)."""


@dataclass(frozen=True)
class VehicleLinkConfig:
    """How to talk to one vehicle.

    Attributes:
        system_id: the vehicle's MAV_SYS_ID, 1..255 (required; never learnt from the first heartbeat).
        component_id: the autopilot's component id, 0..255 (PX4: 1).
        name: shown in messages and errors, e.g. ``"vehicle0"``.
        heartbeat_timeout_s: the vehicle is "lost" when its last HEARTBEAT is older [s] (MAVSDK: 3 s).
        command_timeout_s: wait for a COMMAND_ACK per attempt [s].
        command_retries: resends after the first attempt (``confirmation`` 1, 2, ...).
        command_in_progress_timeout_s: how long an IN_PROGRESS ack may keep a command pending [s].
        confirm_timeout_s: arm/disarm/set_mode wait this long for the heartbeat to show the change [s].
        time_base: timeline of ``state().t_s`` (see :class:`VehicleTimeBase`).
        clock_window_s: window of the vehicle-clock offset estimate [s].
        state_max_age_s: ODOMETRY older than this [s] gives way to a fresher LOCAL_POSITION_NED.
        limits: what ``send_attitude_setpoint`` refuses.
        vision_message, vision_frame: how ``send_vision_pose`` encodes mocap.
        vision_pos_var_m2, vision_att_var_rad2: vision covariance [m^2, rad^2] (None: unknown, PX4
            uses its EKF2_EV* noise).
        timesync_rate_hz: our TIMESYNC requests [Hz] (0: none). PX4's requests are always answered.
        statustext_queue_size: bounded queue of operator messages (oldest dropped).
    """

    system_id: int = number(ge=1, le=255)
    component_id: int = number(1, ge=0, le=255)
    name: str = ""
    heartbeat_timeout_s: float = positive(3.0)
    command_timeout_s: float = positive(0.5)
    command_retries: int = non_negative(3)
    command_in_progress_timeout_s: float = positive(10.0)
    confirm_timeout_s: float = positive(3.0)
    time_base: VehicleTimeBase = VehicleTimeBase.GROUND
    clock_window_s: float = positive(10.0)
    state_max_age_s: float = positive(0.5)
    limits: SetpointLimits = field(default_factory=SetpointLimits)
    vision_message: VisionMessage = VisionMessage.VISION_POSITION_ESTIMATE
    vision_frame: VisionFrame = VisionFrame.LOCAL_FRD
    vision_pos_var_m2: float | None = None
    vision_att_var_rad2: float | None = None
    timesync_rate_hz: float = non_negative(1.0)
    statustext_queue_size: int = number(100, ge=1)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass
class VehicleLinkStats:
    """Counters of one vehicle link (since it was created)."""

    heartbeats: int = 0
    lost: int = 0
    commands: int = 0
    command_retries: int = 0
    setpoints_sent: int = 0
    setpoints_refused: int = 0
    vision_sent: int = 0
    timesync_answered: int = 0


__all__ = ["VehicleLinkConfig", "VehicleLinkStats", "VehicleTimeBase"]
