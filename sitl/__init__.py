"""Software vehicle model: the truth side of the simulation (numpy + stdlib only).

Two quadrotors with their autopilots' inner loops, two tension-only cables, one rigid bar with
point masses, the floor, wind and gusts (:mod:`sitl.world`, parameters in :mod:`sitl.params`),
and the measurement/link models (:mod:`sitl.sensors`). Never imports ``groundstation.core``:
the model is independent of the controller it tests.
"""

from .params import (
    BEBOP_VEHICLE_0,
    BEBOP_VEHICLE_1,
    GRAVITY_M_S2,
    AutopilotKind,
    BarParams,
    CableParams,
    DragPlateParams,
    EnvironmentParams,
    QuadrotorParams,
    WorldParams,
    px4_like,
)
from .sensors import (
    BodyOdometry,
    BodyPose,
    DelayLine,
    MocapFrame,
    MocapModel,
    OdometryFrame,
    OdometryModel,
)
from .world import (
    AttitudeSetpoint,
    BarSnapshot,
    CrashInfo,
    Energy,
    VehicleSnapshot,
    World,
    WorldSnapshot,
)

__all__ = [
    "AttitudeSetpoint",
    "AutopilotKind",
    "BEBOP_VEHICLE_0",
    "BEBOP_VEHICLE_1",
    "BarParams",
    "BarSnapshot",
    "BodyOdometry",
    "BodyPose",
    "CableParams",
    "CrashInfo",
    "DelayLine",
    "DragPlateParams",
    "Energy",
    "EnvironmentParams",
    "GRAVITY_M_S2",
    "MocapFrame",
    "MocapModel",
    "OdometryFrame",
    "OdometryModel",
    "QuadrotorParams",
    "VehicleSnapshot",
    "World",
    "WorldParams",
    "WorldSnapshot",
    "px4_like",
]
