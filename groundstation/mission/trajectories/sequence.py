"""Segments and their sequence: what the flight plan and the controller sample.

A :class:`Segment` is a path with a yaw and a pitch profile over ``[0, duration_s]``; a
:class:`Sequence` puts segments back to back and checks that position, yaw (unwrapped) and pitch
are continuous at every join. ``sample(t_s)`` clamps ``t_s`` to ``[0, duration_s]``; the returned
reference carries the clamped time (on the trajectory's own clock).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from groundstation.core.types import PayloadReference, record
from groundstation.mission.trajectories.angles import AngleProfile
from groundstation.mission.trajectories.paths import Derivatives, PayloadPath

__all__ = [
    "ANGLE_TOL_RAD",
    "POSITION_TOL_M",
    "Pose",
    "Segment",
    "Sequence",
    "Trajectory",
    "pose_gap",
]

POSITION_TOL_M = 1e-6
"""Largest position jump accepted at a segment join [m]."""
ANGLE_TOL_RAD = 1e-6
"""Largest yaw/pitch jump accepted at a segment join [rad]."""


@runtime_checkable
class Trajectory(Protocol):
    """What the flight plan and the controller need from a mission's trajectory."""

    @property
    def duration_s(self) -> float: ...

    def sample(self, t_s: float) -> PayloadReference: ...


@dataclass(frozen=True)
class Pose:
    """Payload pose: centre position [m; ENU], yaw and pitch [rad] (yaw unwrapped)."""

    position_m: tuple[float, float, float]
    yaw_rad: float = 0.0
    pitch_rad: float = 0.0

    @staticmethod
    def of(ref: PayloadReference) -> Pose:
        p = ref.pos_m
        return Pose((float(p[0]), float(p[1]), float(p[2])), float(ref.yaw_rad), float(ref.pitch_rad))


def _reference(
    t: float, p: Derivatives, yaw: tuple[float, float, float], pitch: tuple[float, float, float]
) -> PayloadReference:
    arr = np.array(p, dtype=float)
    # every field given, no __post_init__: the record without the frozen __init__ (a sample per
    # control cycle)
    return record(
        PayloadReference,
        {
            "t_s": t,
            "pos_m": arr[0],
            "vel_m_s": arr[1],
            "acc_m_s2": arr[2],
            "jerk_m_s3": arr[3],
            "snap_m_s4": arr[4],
            "yaw_rad": yaw[0],
            "yaw_rate_rad_s": yaw[1],
            "yaw_acc_rad_s2": yaw[2],
            "pitch_rad": pitch[0],
            "pitch_rate_rad_s": pitch[1],
            "pitch_acc_rad_s2": pitch[2],
        },
    )


@dataclass(frozen=True)
class Segment:
    """One piece of a mission: a path with yaw and pitch profiles over ``[0, duration_s]``.

    Attributes:
        kind: segment type as written in the mission file (``hold``, ``goto``, ``lemniscate``...).
        label: human-readable name for messages.
        path: the position curve (see ``paths.py``).
        yaw, pitch: the angle profiles (see ``angles.py``).
        info: read-only facts for people and checks (e.g. period, ramps, cycles).
        duration_s: [s] (the path's).
    """

    kind: str
    label: str
    path: PayloadPath = field(repr=False)
    yaw: AngleProfile = field(repr=False)
    pitch: AngleProfile = field(repr=False)
    info: tuple[tuple[str, float], ...] = ()

    @property
    def duration_s(self) -> float:
        return self.path.duration_s

    def sample(self, t_s: float) -> PayloadReference:
        t = min(max(float(t_s), 0.0), self.duration_s)
        pe = self.path.eval(t)
        return _reference(t, pe[0], self.yaw.eval(t, pe), self.pitch.eval(t, pe))

    @property
    def start_pose(self) -> Pose:
        return Pose.of(self.sample(0.0))

    @property
    def end_pose(self) -> Pose:
        return Pose.of(self.sample(self.duration_s))


def pose_gap(a: Pose, b: Pose) -> tuple[float, float, float]:
    """(position distance [m], yaw difference [rad], pitch difference [rad]) between poses."""
    dp = math.dist(a.position_m, b.position_m)
    return dp, abs(a.yaw_rad - b.yaw_rad), abs(a.pitch_rad - b.pitch_rad)


@dataclass(frozen=True)
class Sequence:
    """Segments back to back. Position, yaw (unwrapped) and pitch are continuous at every join.

    Attributes:
        segments: the segments in order.
        start_times_s: when each segment starts [s; this sequence's clock].
        duration_s: total [s].

    Raises:
        ValueError: ``"segments[i]: ..."`` when a segment does not start where the previous ended.
    """

    segments: tuple[Segment, ...]
    start_times_s: tuple[float, ...] = field(init=False)
    duration_s: float = field(init=False)

    def __post_init__(self) -> None:
        if not self.segments:
            raise ValueError("segments: a trajectory needs at least one segment")
        starts = []
        t = 0.0
        for i, seg in enumerate(self.segments):
            if i > 0:
                prev_end = self.segments[i - 1].end_pose
                start = seg.start_pose
                dp, dy, dpi = pose_gap(prev_end, start)
                if dp > POSITION_TOL_M or dy > ANGLE_TOL_RAD or dpi > ANGLE_TOL_RAD:
                    raise ValueError(
                        f"segments[{i}]: starts at {_fmt_pose(start)} but segments[{i - 1}] ends at {_fmt_pose(prev_end)}"
                    )
            starts.append(t)
            t += seg.duration_s
        object.__setattr__(self, "segments", tuple(self.segments))
        object.__setattr__(self, "start_times_s", tuple(starts))
        object.__setattr__(self, "duration_s", t)

    def index_at(self, t_s: float) -> int:
        """Index of the segment active at ``t_s`` (the later one at a join)."""
        t = min(max(t_s, 0.0), self.duration_s)
        return min(max(bisect.bisect_right(self.start_times_s, t) - 1, 0), len(self.segments) - 1)

    def sample(self, t_s: float) -> PayloadReference:
        t = min(max(float(t_s), 0.0), self.duration_s)
        i = self.index_at(t)
        seg = self.segments[i]
        local = min(t - self.start_times_s[i], seg.duration_s)
        pe = seg.path.eval(local)
        return _reference(t, pe[0], seg.yaw.eval(local, pe), seg.pitch.eval(local, pe))

    @property
    def end_times_s(self) -> tuple[float, ...]:
        return tuple(s + seg.duration_s for s, seg in zip(self.start_times_s, self.segments))


def _fmt_pose(p: Pose) -> str:
    pos = ", ".join(f"{v:.3f}" for v in p.position_m)
    return f"[{pos}] m, yaw {math.degrees(p.yaw_rad):.1f} deg, pitch {math.degrees(p.pitch_rad):.1f} deg"
