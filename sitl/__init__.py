"""Software vehicle model: the truth side of the simulation (numpy + stdlib only).

Two quadrotors with their autopilots' inner loops, two tension-only cables, one rigid bar with
point masses, the floor, wind and gusts (:mod:`sitl.world`, parameters in :mod:`sitl.params`),
and the measurement/link models (:mod:`sitl.sensors`); the PX4-compatible MAVLink endpoint
around it is :mod:`sitl.px4`. Never imports anything of ``groundstation``: the model is
independent of the ground station and the controller it tests (tests/test_sitl_imports.py).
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
    RoomParams,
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
from .state import (
    AttitudeSetpoint,
    BarSnapshot,
    CrashInfo,
    Energy,
    VehicleSnapshot,
    WorldSnapshot,
)
from .world import BarTruth, PoseSnapshot, StepMark, World

__all__ = [
    "BEBOP_VEHICLE_0",
    "BEBOP_VEHICLE_1",
    "GRAVITY_M_S2",
    "AttitudeSetpoint",
    "AutopilotKind",
    "BarParams",
    "BarSnapshot",
    "BarTruth",
    "BodyOdometry",
    "BodyPose",
    "CableParams",
    "CrashInfo",
    "DelayLine",
    "DragPlateParams",
    "Energy",
    "EnvironmentParams",
    "MocapFrame",
    "MocapModel",
    "OdometryFrame",
    "OdometryModel",
    "PoseSnapshot",
    "QuadrotorParams",
    "RoomParams",
    "StepMark",
    "VehicleSnapshot",
    "World",
    "WorldParams",
    "WorldSnapshot",
    "px4_like",
]
