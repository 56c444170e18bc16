"""Segments as written in a mission file (``segments:``, ``start:``) -> a trajectory.

The dataclasses here are the YAML schema of one segment and of its ``yaw:`` / ``pitch:`` profiles
(degrees, as operators write them); :func:`build_trajectory` turns them into
:mod:`groundstation.mission.trajectories` segments (radians), inserts the ``transition_s`` moves
asked for, and reports a segment that does not start where the previous one ends. Every error is
an :class:`~groundstation.errors.InputError` ``file:line: segments[i].key: what is wrong``. The
file-level keys (``payload``, ``evaluation``, events, scenario) are read by ``loader.py``.
"""

from __future__ import annotations

import math
import typing
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Literal

from yaml.nodes import Node

from groundstation import schema
from groundstation.core.validation import non_negative, number, positive, validate_fields
from groundstation.errors import InputError
from groundstation.mission import trajectories as tr
from groundstation.mission.trajectories import AngleMode, AngleSpec, Pose, Segment, Sequence

if TYPE_CHECKING:
    pass

__all__ = [
    "SEGMENT_TYPES",
    "AngleYaml",
    "AxisYaml",
    "CircleYaml",
    "GotoYaml",
    "HoldYaml",
    "Lemniscate28Yaml",
    "LemniscateYaml",
    "LissajousYaml",
    "SegmentYaml",
    "StartYaml",
    "WaypointYaml",
    "WaypointsYaml",
    "build_trajectory",
]


def _radians(v: float | None) -> float | None:
    return None if v is None else math.radians(v)


@dataclass(frozen=True)
class AngleYaml:
    """``yaw:`` / ``pitch:`` of a segment, in degrees (``centre_m``: [m])."""

    mode: AngleMode = AngleMode.CONSTANT
    value_deg: float | None = None
    from_deg: float | None = None
    to_deg: float | None = None
    by_deg: float | None = None
    offset_deg: float | None = None
    centre_m: tuple[float, float] | None = None

    _ALLOWED: ClassVar[dict[AngleMode, tuple[str, ...]]] = {
        AngleMode.CONSTANT: ("value_deg",),
        AngleMode.RAMP: ("from_deg", "to_deg", "by_deg"),
        AngleMode.TANGENT: ("offset_deg",),
        AngleMode.RADIAL: ("offset_deg", "centre_m"),
    }

    def __post_init__(self) -> None:
        allowed = self._ALLOWED[self.mode]
        for name in ("value_deg", "from_deg", "to_deg", "by_deg", "offset_deg", "centre_m"):
            if getattr(self, name) is not None and name not in allowed:
                raise ValueError(f"{name}: not used by mode {self.mode.value!r} (it takes {', '.join(allowed)})")
        if self.mode is AngleMode.RAMP and (self.to_deg is None) == (self.by_deg is None):
            raise ValueError("mode: 'ramp' needs exactly one of to_deg (end value) or by_deg (signed change)")

    def to_spec(self) -> AngleSpec:
        return AngleSpec(
            self.mode,
            value_rad=_radians(self.value_deg),
            from_rad=_radians(self.from_deg),
            to_rad=_radians(self.to_deg),
            by_rad=_radians(self.by_deg),
            offset_rad=math.radians(self.offset_deg or 0.0),
            centre_xy_m=self.centre_m,
        )


@dataclass(frozen=True)
class HoldYaml:
    """Stay at a position (default: where the previous segment ends)."""

    yaml_type: ClassVar[str] = "hold"
    duration_s: float = positive()
    position_m: tuple[float, float, float] | None = None
    yaw: AngleYaml | None = None
    pitch: AngleYaml | None = None
    transition_s: float | None = positive(None)
    name: str | None = None

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class GotoYaml:
    """Smooth rest-to-rest move to a position and/or yaw/pitch."""

    yaml_type: ClassVar[str] = "goto"
    position_m: tuple[float, float, float] | None = None
    yaw_deg: float | None = None
    pitch_deg: float | None = None
    duration_s: float | None = positive(None)
    max_speed_m_s: float | None = positive(None)
    max_acc_m_s2: float | None = positive(None)
    max_angular_rate_deg_s: float | None = positive(None)
    yaw: AngleYaml | None = None
    pitch: AngleYaml | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.duration_s is not None:
            for name in ("max_speed_m_s", "max_acc_m_s2", "max_angular_rate_deg_s"):
                if getattr(self, name) is not None:
                    raise ValueError(f"{name}: give either duration_s or max_* limits, not both")
        if self.yaw_deg is not None and self.yaw is not None:
            raise ValueError("yaw_deg: give either yaw_deg (target) or a yaw profile, not both")
        if self.pitch_deg is not None and self.pitch is not None:
            raise ValueError("pitch_deg: give either pitch_deg (target) or a pitch profile, not both")
        if (
            self.position_m is None
            and self.yaw_deg is None
            and self.pitch_deg is None
            and self.yaw is None
            and self.pitch is None
        ):
            raise ValueError("position_m: a goto needs a target (position_m, yaw_deg or pitch_deg)")


@dataclass(frozen=True)
class WaypointYaml:
    """One point of a ``waypoints`` segment: position [m], leg duration [s], targets [deg]."""

    position_m: tuple[float, float, float]
    duration_s: float | None = positive(None)
    yaw_deg: float | None = None
    pitch_deg: float | None = None

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class WaypointsYaml:
    """Legs through points: stop at each (default) or pass through smoothly."""

    yaml_type: ClassVar[str] = "waypoints"
    points: tuple[WaypointYaml, ...]
    pass_through: bool = False
    max_speed_m_s: float | None = positive(None)
    max_acc_m_s2: float | None = positive(None)
    max_angular_rate_deg_s: float | None = positive(None)
    yaw: AngleYaml | None = None
    pitch: AngleYaml | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        validate_fields(self)
        if not self.points:
            raise ValueError("points: give at least one point")


@dataclass(frozen=True)
class AxisYaml:
    """One Lissajous axis: ``centre_m + amplitude_m * function(harmonic * phase + phase_deg)``."""

    amplitude_m: float = 0.0
    harmonic: int = number(1, ge=1)
    phase_deg: float = 0.0
    function: Literal["sin", "cos"] = "sin"
    centre_m: float = 0.0

    def __post_init__(self) -> None:
        validate_fields(self)

    def to_axis(self) -> tr.Axis:
        return tr.Axis(self.amplitude_m, self.harmonic, math.radians(self.phase_deg), self.function, self.centre_m)


# The periodic curves share their timing keys (declared on each class, since dataclass fields
# cannot be shared): period_s, cycles or full_speed_s, ramp_in_s, ramp_out_s, start_phase_deg and
# transition_s; see _check_timing and _timing.


def _check_timing(spec: _PeriodicYaml) -> None:
    validate_fields(spec)
    if spec.cycles is not None and spec.full_speed_s is not None:
        raise ValueError("full_speed_s: give either cycles or full_speed_s, not both")


def _timing(spec: LissajousYaml | LemniscateYaml | CircleYaml) -> dict[str, Any]:
    """The keyword arguments of :func:`trajectories.lissajous` that set the phase profile."""
    return dict(
        cycles=spec.cycles,
        full_speed_s=spec.full_speed_s,
        ramp_in_s=spec.ramp_in_s,
        ramp_out_s=spec.ramp_out_s,
        start_phase_rad=math.radians(spec.start_phase_deg),
    )


@dataclass(frozen=True, kw_only=True)
class _PeriodicYaml:
    """What every periodic segment (Lissajous, lemniscates, circle) takes besides its shape:
    how long it runs, its frequency ramps, where its phase starts, its yaw and pitch."""

    cycles: float | None = non_negative(None)
    full_speed_s: float | None = non_negative(None)
    ramp_in_s: float = non_negative(0.0)
    ramp_out_s: float = non_negative(0.0)
    start_phase_deg: float = 0.0
    transition_s: float | None = positive(None)
    yaw: AngleYaml | None = None
    pitch: AngleYaml | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        _check_timing(self)


@dataclass(frozen=True, kw_only=True)
class LissajousYaml(_PeriodicYaml):
    """``x_i = centre + amplitude * function(harmonic * phase + phase_deg)`` per axis."""

    yaml_type: ClassVar[str] = "lissajous"
    period_s: float = positive()
    z: AxisYaml
    x: AxisYaml = AxisYaml()
    y: AxisYaml = AxisYaml()


@dataclass(frozen=True, kw_only=True)
class LemniscateYaml(_PeriodicYaml):
    """Paper eq. (26): x = rx cos(2 pi t/T), y = ry sin(4 pi t/T), z = z0 + rz sin(4 pi t/T)."""

    yaml_type: ClassVar[str] = "lemniscate"
    period_s: float = positive()
    z0_m: float = number()
    rx_m: float = 1.0
    ry_m: float = 1.0
    rz_m: float = 0.0
    centre_xy_m: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True, kw_only=True)
class Lemniscate28Yaml(LemniscateYaml):
    """Paper eq. (28): x = rx sin(4 pi t/T), y = ry cos(2 pi t/T), z = z0 + rz sin(4 pi t/T)."""

    yaml_type: ClassVar[str] = "lemniscate28"


@dataclass(frozen=True, kw_only=True)
class CircleYaml(_PeriodicYaml):
    """Paper eq. (27): x = rx sin(2 pi t/T), y = ry cos(2 pi t/T), z = z0."""

    yaml_type: ClassVar[str] = "circle"
    period_s: float = positive()
    z0_m: float = number()
    rx_m: float = 1.0
    ry_m: float = 1.0
    centre_xy_m: tuple[float, float] = (0.0, 0.0)


SegmentYaml = HoldYaml | GotoYaml | WaypointsYaml | LissajousYaml | LemniscateYaml | Lemniscate28Yaml | CircleYaml
SEGMENT_TYPES: tuple[str, ...] = tuple(c.yaml_type for c in typing.get_args(SegmentYaml))


@dataclass(frozen=True)
class StartYaml:
    """Initial payload pose, needed when the first segment is a goto or waypoints."""

    position_m: tuple[float, float, float]
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0


# ----------------------------------------------------------------------------------------------
# segments -> trajectory


def _fmt(v: tuple[float, ...]) -> str:
    return "[" + ", ".join(f"{x:.3f}" for x in v) + "]"


def build_trajectory(
    segment_specs: tuple[SegmentYaml, ...], start_spec: StartYaml | None, root: Node, source: str
) -> Sequence:
    """The mission's segments in sequence (mission clock), with the transitions asked for.

    Args:
        segment_specs: the file's ``segments:``; ``start_spec``: its ``start:`` or None.
        root: the file's top-level node (for lines); ``source``: the file name for messages.

    Raises:
        InputError: ``file:line: segments[i].key: what is wrong``.
    """
    previous: Pose | None = None
    if start_spec is not None:
        s = start_spec
        previous = Pose(s.position_m, math.radians(s.yaw_deg), math.radians(s.pitch_deg))
    segments: list[Segment] = []
    for i, seg_spec in enumerate(segment_specs):
        path = f"segments[{i}]"
        label = seg_spec.name or f"{path} ({seg_spec.yaml_type})"
        try:
            seg = _segment(seg_spec, previous, label)
        except _NeedsStart as exc:
            raise _segment_error(
                i,
                root,
                source,
                f"a {seg_spec.yaml_type} cannot be the first segment without a start pose: add "
                f"'start: {{position_m: [x, y, z]}}' at the top level{exc.hint}",
            ) from None
        except ValueError as exc:
            key, _, rest = str(exc).partition(":")
            key = key.strip()
            if rest and key and " " not in key:
                raise InputError(
                    f"{path}.{key}: {rest.strip()}", source, schema.locate(root, "segments", i, *_split_path(key))
                ) from None
            raise _segment_error(i, root, source, str(exc)) from None

        # the state the trajectory so far ends in (at rest at the start pose before any segment)
        before = segments[-1].sample(segments[-1].duration_s) if segments else None
        if previous is not None:
            start = seg.start_pose
            dp, dy, dpi = tr.pose_gap(previous, start)
            if dp > tr.POSITION_TOL_M or dy > tr.ANGLE_TOL_RAD or dpi > tr.ANGLE_TOL_RAD:
                transition = getattr(seg_spec, "transition_s", None)
                if transition is None:
                    what = []
                    if dp > tr.POSITION_TOL_M:
                        what.append(f"position {_fmt(start.position_m)} m vs {_fmt(previous.position_m)} m")
                    if dy > tr.ANGLE_TOL_RAD:
                        what.append(
                            f"yaw {math.degrees(start.yaw_rad):.1f} vs {math.degrees(previous.yaw_rad):.1f} deg"
                        )
                    if dpi > tr.ANGLE_TOL_RAD:
                        what.append(
                            f"pitch {math.degrees(start.pitch_rad):.1f} vs {math.degrees(previous.pitch_rad):.1f} deg"
                        )
                    hint = (
                        "; add 'transition_s: <seconds>' for an automatic smooth move"
                        if hasattr(seg_spec, "transition_s")
                        else "; insert a goto or change the start of this segment"
                    )
                    raise _segment_error(
                        i,
                        root,
                        source,
                        "does not start where the previous segment ends (" + "; ".join(what) + ")" + hint,
                    )
                # to the state this segment starts in: a moving end is joined, not stopped
                after = seg.sample(0.0)
                if (before is not None and tr.moving(before)) or tr.moving(after):
                    goto = tr.join(
                        before if before is not None else tr.rest_reference(previous),
                        after,
                        duration_s=transition,
                        label=f"{path} transition",
                    )
                else:
                    goto = tr.goto(
                        start.position_m,
                        previous=previous,
                        duration_s=transition,
                        yaw_rad=start.yaw_rad,
                        pitch_rad=start.pitch_rad,
                        label=f"{path} transition",
                    )
                segments.append(goto)
                previous = goto.end_pose
                # Rebuild against the transition's end so angle branches follow it exactly.
                seg = _segment(seg_spec, previous, label)
        if isinstance(seg_spec, GotoYaml) and before is not None and tr.moving(before):
            # a goto (never a transition's target: it starts where the previous segment ends)
            # right after a moving end starts from that motion, its own yaw or pitch profile, if
            # it has one, on the joined path
            seg = tr.join(
                before,
                tr.rest_reference(seg.end_pose),
                duration_s=seg.duration_s,
                yaw=_angle(seg_spec.yaw),
                pitch=_angle(seg_spec.pitch),
                label=seg.label,
            )
        segments.append(seg)
        previous = seg.end_pose
    try:
        return Sequence(tuple(segments))
    except ValueError as exc:  # pragma: no cover - joins are checked above
        raise InputError(str(exc), source, schema.locate(root, "segments")) from None


def _segment_error(i: int, root: Node, source: str, message: str) -> InputError:
    return InputError(f"segments[{i}]: {message}", source, schema.locate(root, "segments", i))


def _split_path(key: str) -> list[str | int]:
    """``"points[0].duration_s"`` -> ``["points", 0, "duration_s"]``."""
    parts: list[str | int] = []
    for chunk in key.split("."):
        name, *indices = chunk.replace("]", "").split("[")
        if name:
            parts.append(name)
        parts.extend(int(i) for i in indices if i.isdigit())
    return parts


class _NeedsStart(Exception):
    def __init__(self, hint: str = "") -> None:
        super().__init__(hint)
        self.hint = hint


def _angle(spec: AngleYaml | None) -> AngleSpec | None:
    return None if spec is None else spec.to_spec()


def _segment(spec: SegmentYaml, previous: Pose | None, label: str) -> Segment:
    if isinstance(spec, HoldYaml):
        if previous is None and spec.position_m is None:
            raise _NeedsStart(", or give this hold a position_m")
        # A given position_m that differs from the previous end is reported (or bridged with
        # transition_s) by the caller.
        return tr.hold(
            spec.duration_s,
            previous=previous,
            position_m=spec.position_m,
            yaw=_angle(spec.yaw),
            pitch=_angle(spec.pitch),
            label=label,
        )
    if isinstance(spec, GotoYaml):
        if previous is None:
            raise _NeedsStart()
        return tr.goto(
            spec.position_m,
            previous=previous,
            duration_s=spec.duration_s,
            max_speed_m_s=spec.max_speed_m_s,
            max_acc_m_s2=spec.max_acc_m_s2,
            max_angular_rate_rad_s=_radians(spec.max_angular_rate_deg_s),
            yaw_rad=_radians(spec.yaw_deg),
            pitch_rad=_radians(spec.pitch_deg),
            yaw=_angle(spec.yaw),
            pitch=_angle(spec.pitch),
            label=label,
        )
    if isinstance(spec, WaypointsYaml):
        if previous is None:
            raise _NeedsStart()
        points = [
            tr.Waypoint(p.position_m, p.duration_s, _radians(p.yaw_deg), _radians(p.pitch_deg)) for p in spec.points
        ]
        return tr.waypoints(
            points,
            previous=previous,
            pass_through=spec.pass_through,
            max_speed_m_s=spec.max_speed_m_s,
            max_acc_m_s2=spec.max_acc_m_s2,
            max_angular_rate_rad_s=_radians(spec.max_angular_rate_deg_s),
            yaw=_angle(spec.yaw),
            pitch=_angle(spec.pitch),
            label=label,
        )
    common: dict[str, Any] = dict(previous=previous, yaw=_angle(spec.yaw), pitch=_angle(spec.pitch), label=label)
    common.update(_timing(spec))
    if isinstance(spec, LissajousYaml):
        axes = (spec.x.to_axis(), spec.y.to_axis(), spec.z.to_axis())
        return tr.lissajous(axes, spec.period_s, **common)
    if isinstance(spec, Lemniscate28Yaml):
        return tr.lemniscate28(
            spec.period_s,
            rx_m=spec.rx_m,
            ry_m=spec.ry_m,
            rz_m=spec.rz_m,
            z0_m=spec.z0_m,
            centre_xy_m=spec.centre_xy_m,
            **common,
        )
    if isinstance(spec, LemniscateYaml):
        return tr.lemniscate(
            spec.period_s,
            rx_m=spec.rx_m,
            ry_m=spec.ry_m,
            rz_m=spec.rz_m,
            z0_m=spec.z0_m,
            centre_xy_m=spec.centre_xy_m,
            **common,
        )
    if isinstance(spec, CircleYaml):
        return tr.circle(
            spec.period_s,
            rx_m=spec.rx_m,
            ry_m=spec.ry_m,
            z0_m=spec.z0_m,
            centre_xy_m=spec.centre_xy_m,
            **common,
        )
    raise TypeError(f"unknown segment spec {spec!r}")  # pragma: no cover
