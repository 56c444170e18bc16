"""Mission language: payload trajectories, simulation events, mission files and checks.

Public API (see docs/missions.md for the file format)::

    from groundstation.mission import load_mission, check_mission, MissionLimits
    mission = load_mission("missions/paper/task1.yaml")
    ref = mission.trajectory.sample(12.0)          # PayloadReference on the mission clock
    findings = check_mission(mission, MissionLimits())
"""

from groundstation.mission.checks import (
    Finding,
    MissionLimits,
    SimulationOnlyItem,
    TrajectoryStats,
    check_mission,
    max_acceleration,
    simulation_only_items,
    trajectory_stats,
)
from groundstation.mission.events import (
    AddMass,
    DragPlates,
    ModelError,
    PlateSpec,
    PointMass,
    Scenario,
    SetWind,
    SimEvent,
    Wind,
)
from groundstation.mission.loader import Mission, PayloadOverrides, load_mission, load_scenario
from groundstation.mission.trajectories import (
    AngleMode,
    AngleSpec,
    Axis,
    Pose,
    Segment,
    Sequence,
    Trajectory,
    Waypoint,
    circle,
    goto,
    hold,
    lemniscate,
    lemniscate28,
    lissajous,
    waypoints,
)

__all__ = [
    "AddMass",
    "AngleMode",
    "AngleSpec",
    "Axis",
    "DragPlates",
    "Finding",
    "Mission",
    "MissionLimits",
    "ModelError",
    "PayloadOverrides",
    "PlateSpec",
    "PointMass",
    "Pose",
    "Scenario",
    "Segment",
    "Sequence",
    "SetWind",
    "SimEvent",
    "SimulationOnlyItem",
    "Trajectory",
    "TrajectoryStats",
    "Waypoint",
    "Wind",
    "check_mission",
    "circle",
    "goto",
    "hold",
    "lemniscate",
    "lemniscate28",
    "lissajous",
    "load_mission",
    "load_scenario",
    "max_acceleration",
    "simulation_only_items",
    "trajectory_stats",
    "waypoints",
]
