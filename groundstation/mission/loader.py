"""Mission files (YAML) -> :class:`Mission`; scenario files -> :class:`Scenario`.

The format is documented for operators in ``docs/missions.md``. Every rejected file raises
:class:`~groundstation.errors.InputError` whose ``str()`` is one line
``file:line: path.to.key: what is wrong``.

Mission clock: 0 is the start of the first segment. The flight plan adds take-off and lift before
it and set-down and landing after it.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, Literal, Union

from yaml.nodes import Node

from groundstation import schema
from groundstation.errors import InputError
from groundstation.mission import trajectories as tr
from groundstation.mission.events import (
    ModelError,
    PlateSpec,
    PointMass,
    Scenario,
    SimEvent,
    Wind,
    sort_events,
)
from groundstation.mission.trajectories import AngleMode, AngleSpec, Pose, Segment, Sequence

__all__ = [
    "Mission",
    "PayloadOverrides",
    "load_mission",
    "load_scenario",
    "mission_from_node",
    "SEGMENT_TYPES",
]


# ----------------------------------------------------------------------------------------------
# the result


@dataclass(frozen=True)
class PayloadOverrides:
    """Mission-specific payload geometry; ``None`` fields keep the vehicle-pair config's value.

    Attributes:
        bar_length_m: bar length = desired formation distance rho [m].
        cable_length_m: cable length l of eq. (2) [m] (task 5: 1.15).
        bar_mass_kg: nominal bar mass [kg] (reporting / feed-forward; extra masses are scenario).
    """

    bar_length_m: float | None = None
    cable_length_m: float | None = None
    bar_mass_kg: float | None = None

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is not None and not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{f.name}: must be > 0, got {v:g}")

    def apply(self, geometry: object) -> object:
        """``dataclasses.replace(geometry, **given fields)`` (e.g. a ``PayloadGeometry``)."""
        given = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if getattr(self, f.name) is not None}
        return dataclasses.replace(geometry, **given)  # type: ignore[type-var]


@dataclass(frozen=True)
class Mission:
    """A loaded, validated mission.

    Attributes:
        name: mission name (the file's ``name:``, or its file stem).
        source: the mission file path as given.
        trajectory: the payload trajectory, segments in sequence (mission clock).
        payload: geometry overrides, or None to use the vehicle-pair config as is.
        evaluation_start_s, evaluation_end_s: window for metrics [s; mission clock].
        events: every timed simulation event (mission file and scenario), sorted by time.
        scenario: simulation truth at start (extra masses, wind, plates, model error) and its
            events, or None.
        description: free text from the file.
        mission_events: the events written in the mission file itself (kept when the scenario is
            replaced with :meth:`with_scenario`), sorted by time.
        mission_event_lines: their lines in ``source`` (for messages).
    """

    name: str
    source: str
    trajectory: Sequence
    payload: PayloadOverrides | None
    evaluation_start_s: float
    evaluation_end_s: float
    events: tuple[SimEvent, ...]
    scenario: Scenario | None
    description: str = ""
    mission_events: tuple[SimEvent, ...] = ()
    mission_event_lines: tuple[int | None, ...] = field(default=(), compare=False, repr=False)

    @property
    def duration_s(self) -> float:
        return self.trajectory.duration_s

    def with_scenario(self, scenario: Scenario | None) -> Mission:
        """This mission with another scenario (the CLI's ``--scenario FILE``).

        The mission file's own events stay; the old scenario's events go.

        Raises:
            InputError: an event of ``scenario`` lies after the end of this mission.
        """
        if scenario is not None:
            _check_event_times(scenario.events, scenario.event_lines, self.duration_s, scenario.source, "events")
        events = self.mission_events + (scenario.events if scenario is not None else ())
        return dataclasses.replace(self, scenario=scenario, events=sort_events(events))


# ----------------------------------------------------------------------------------------------
# YAML schema (what operators write)


@dataclass(frozen=True)
class AngleYaml:
    """``yaw:`` / ``pitch:`` of a segment, in degrees."""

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
                raise ValueError(
                    f"{name}: not used by mode {self.mode.value!r} (it takes {', '.join(allowed)})"
                )
        if self.mode is AngleMode.RAMP:
            if (self.to_deg is None) == (self.by_deg is None):
                raise ValueError("mode: 'ramp' needs exactly one of to_deg (end value) or by_deg (signed change)")

    def to_spec(self) -> AngleSpec:
        r = lambda v: None if v is None else math.radians(v)  # noqa: E731
        return AngleSpec(
            self.mode,
            value_rad=r(self.value_deg),
            from_rad=r(self.from_deg),
            to_rad=r(self.to_deg),
            by_rad=r(self.by_deg),
            offset_rad=math.radians(self.offset_deg or 0.0),
            centre_xy_m=self.centre_m,
        )


def _require_positive(obj: object, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if v is not None and not v > 0.0:
            raise ValueError(f"{name}: must be > 0, got {v:g}")


def _require_nonnegative(obj: object, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if v is not None and not v >= 0.0:
            raise ValueError(f"{name}: must be >= 0, got {v:g}")


@dataclass(frozen=True)
class HoldYaml:
    """Stay at a position (default: where the previous segment ends)."""

    yaml_type: ClassVar[str] = "hold"
    duration_s: float
    position_m: tuple[float, float, float] | None = None
    yaw: AngleYaml | None = None
    pitch: AngleYaml | None = None
    transition_s: float | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        _require_positive(self, "duration_s", "transition_s")


@dataclass(frozen=True)
class GotoYaml:
    """Smooth rest-to-rest move to a position and/or yaw/pitch."""

    yaml_type: ClassVar[str] = "goto"
    position_m: tuple[float, float, float] | None = None
    yaw_deg: float | None = None
    pitch_deg: float | None = None
    duration_s: float | None = None
    max_speed_m_s: float | None = None
    max_acc_m_s2: float | None = None
    max_angular_rate_deg_s: float | None = None
    yaw: AngleYaml | None = None
    pitch: AngleYaml | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        _require_positive(self, "duration_s", "max_speed_m_s", "max_acc_m_s2", "max_angular_rate_deg_s")
        if self.duration_s is not None:
            for name in ("max_speed_m_s", "max_acc_m_s2", "max_angular_rate_deg_s"):
                if getattr(self, name) is not None:
                    raise ValueError(f"{name}: give either duration_s or max_* limits, not both")
        if self.yaw_deg is not None and self.yaw is not None:
            raise ValueError("yaw_deg: give either yaw_deg (target) or a yaw profile, not both")
        if self.pitch_deg is not None and self.pitch is not None:
            raise ValueError("pitch_deg: give either pitch_deg (target) or a pitch profile, not both")
        if self.position_m is None and self.yaw_deg is None and self.pitch_deg is None and self.yaw is None and self.pitch is None:
            raise ValueError("position_m: a goto needs a target (position_m, yaw_deg or pitch_deg)")


@dataclass(frozen=True)
class WaypointYaml:
    position_m: tuple[float, float, float]
    duration_s: float | None = None
    yaw_deg: float | None = None
    pitch_deg: float | None = None

    def __post_init__(self) -> None:
        _require_positive(self, "duration_s")


@dataclass(frozen=True)
class WaypointsYaml:
    """Legs through points: stop at each (default) or pass through smoothly."""

    yaml_type: ClassVar[str] = "waypoints"
    points: tuple[WaypointYaml, ...]
    pass_through: bool = False
    max_speed_m_s: float | None = None
    max_acc_m_s2: float | None = None
    max_angular_rate_deg_s: float | None = None
    yaw: AngleYaml | None = None
    pitch: AngleYaml | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        _require_positive(self, "max_speed_m_s", "max_acc_m_s2", "max_angular_rate_deg_s")
        if not self.points:
            raise ValueError("points: give at least one point")


@dataclass(frozen=True)
class _CurveYaml:
    """Fields common to the periodic curves."""

    def _check_curve(self) -> None:
        _require_positive(self, "period_s", "transition_s")
        _require_nonnegative(self, "ramp_in_s", "ramp_out_s", "cycles", "full_speed_s")
        if getattr(self, "cycles") is not None and getattr(self, "full_speed_s") is not None:
            raise ValueError("full_speed_s: give either cycles or full_speed_s, not both")

    def curve_kwargs(self) -> dict[str, object]:
        return dict(
            cycles=getattr(self, "cycles"),
            full_speed_s=getattr(self, "full_speed_s"),
            ramp_in_s=getattr(self, "ramp_in_s"),
            ramp_out_s=getattr(self, "ramp_out_s"),
            start_phase_rad=math.radians(getattr(self, "start_phase_deg")),
        )


@dataclass(frozen=True)
class AxisYaml:
    """One Lissajous axis: ``centre_m + amplitude_m * function(harmonic * phase + phase_deg)``."""

    amplitude_m: float = 0.0
    harmonic: int = 1
    phase_deg: float = 0.0
    function: Literal["sin", "cos"] = "sin"
    centre_m: float = 0.0

    def __post_init__(self) -> None:
        if self.harmonic < 1:
            raise ValueError(f"harmonic: must be a positive integer, got {self.harmonic}")

    def to_axis(self) -> tr.Axis:
        return tr.Axis(self.amplitude_m, self.harmonic, math.radians(self.phase_deg), self.function, self.centre_m)


@dataclass(frozen=True)
class LissajousYaml(_CurveYaml):
    yaml_type: ClassVar[str] = "lissajous"
    period_s: float
    z: AxisYaml
    x: AxisYaml = AxisYaml()
    y: AxisYaml = AxisYaml()
    cycles: float | None = None
    full_speed_s: float | None = None
    ramp_in_s: float = 0.0
    ramp_out_s: float = 0.0
    start_phase_deg: float = 0.0
    transition_s: float | None = None
    yaw: AngleYaml | None = None
    pitch: AngleYaml | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        self._check_curve()


@dataclass(frozen=True)
class LemniscateYaml(_CurveYaml):
    """Paper eq. (26): x = rx cos(2 pi t/T), y = ry sin(4 pi t/T), z = z0 + rz sin(4 pi t/T)."""

    yaml_type: ClassVar[str] = "lemniscate"
    period_s: float
    z0_m: float
    rx_m: float = 1.0
    ry_m: float = 1.0
    rz_m: float = 0.0
    centre_xy_m: tuple[float, float] = (0.0, 0.0)
    cycles: float | None = None
    full_speed_s: float | None = None
    ramp_in_s: float = 0.0
    ramp_out_s: float = 0.0
    start_phase_deg: float = 0.0
    transition_s: float | None = None
    yaw: AngleYaml | None = None
    pitch: AngleYaml | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        self._check_curve()


@dataclass(frozen=True)
class Lemniscate28Yaml(LemniscateYaml):
    """Paper eq. (28): x = rx sin(4 pi t/T), y = ry cos(2 pi t/T), z = z0 + rz sin(4 pi t/T)."""

    yaml_type: ClassVar[str] = "lemniscate28"


@dataclass(frozen=True)
class CircleYaml(_CurveYaml):
    """Paper eq. (27): x = rx sin(2 pi t/T), y = ry cos(2 pi t/T), z = z0."""

    yaml_type: ClassVar[str] = "circle"
    period_s: float
    z0_m: float
    rx_m: float = 1.0
    ry_m: float = 1.0
    centre_xy_m: tuple[float, float] = (0.0, 0.0)
    cycles: float | None = None
    full_speed_s: float | None = None
    ramp_in_s: float = 0.0
    ramp_out_s: float = 0.0
    start_phase_deg: float = 0.0
    transition_s: float | None = None
    yaw: AngleYaml | None = None
    pitch: AngleYaml | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        self._check_curve()


SegmentYaml = Union[HoldYaml, GotoYaml, WaypointsYaml, LissajousYaml, LemniscateYaml, Lemniscate28Yaml, CircleYaml]
SEGMENT_TYPES: tuple[str, ...] = tuple(c.yaml_type for c in SegmentYaml.__args__)  # type: ignore[attr-defined]


@dataclass(frozen=True)
class StartYaml:
    """Initial payload pose, needed when the first segment is a goto or waypoints."""

    position_m: tuple[float, float, float]
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0


@dataclass(frozen=True)
class EvaluationYaml:
    """Metrics window on the mission clock [s]; default the whole mission."""

    start_s: float = 0.0
    end_s: float | None = None

    def __post_init__(self) -> None:
        _require_nonnegative(self, "start_s")
        if self.end_s is not None and self.end_s <= self.start_s:
            raise ValueError(f"end_s: must be after start_s ({self.start_s:g} s), got {self.end_s:g}")


@dataclass(frozen=True)
class ScenarioYaml:
    """A scenario (inline under ``scenario:`` or as its own file)."""

    name: str | None = None
    description: str = ""
    extra_masses: tuple[PointMass, ...] = ()
    wind: Wind | None = None
    drag_plates: PlateSpec | bool | None = None
    model_error: ModelError | None = None
    events: tuple[SimEvent, ...] = ()


@dataclass(frozen=True)
class MissionYaml:
    segments: tuple[SegmentYaml, ...]
    name: str | None = None
    description: str = ""
    start: StartYaml | None = None
    payload: PayloadOverrides | None = None
    evaluation: EvaluationYaml | None = None
    scenario: str | ScenarioYaml | None = None
    events: tuple[SimEvent, ...] = ()

    def __post_init__(self) -> None:
        if not self.segments:
            raise ValueError("segments: give at least one segment")


# ----------------------------------------------------------------------------------------------
# loading


def load_mission(path: str | Path) -> Mission:
    """Load and validate a mission file (and the scenario file it names).

    Raises:
        InputError: one line ``file:line: key: what is wrong``.
    """
    source = str(path)
    root = schema.load_yaml_file(path)
    return mission_from_node(root, source)


def load_scenario(path: str | Path) -> Scenario:
    """Load a scenario file on its own (CLI ``--scenario FILE``).

    Event times are checked against a mission only by :meth:`Mission.with_scenario`.
    """
    source = str(path)
    root = schema.load_yaml_file(path)
    spec = schema.build(ScenarioYaml, root, source)
    return _scenario(spec, root, source, default_name=Path(path).stem, base_path="")


def mission_from_node(root: Node, source: str) -> Mission:
    """Build a :class:`Mission` from an already parsed top-level node (``source`` for messages)."""
    spec = schema.build(MissionYaml, root, source)
    trajectory = _trajectory(spec, root, source)
    duration = trajectory.duration_s

    # evaluation window
    ev_start, ev_end = 0.0, duration
    if spec.evaluation is not None:
        ev_start = spec.evaluation.start_s
        ev_end = duration if spec.evaluation.end_s is None else spec.evaluation.end_s
        if ev_start >= duration:
            raise InputError(
                f"evaluation.start_s: {ev_start:g} s is not inside the mission (0 to {duration:g} s)",
                source,
                schema.locate(root, "evaluation", "start_s"),
            )
        if ev_end > duration + 1e-9:
            raise InputError(
                f"evaluation.end_s: {ev_end:g} s is after the mission ends ({duration:g} s)",
                source,
                schema.locate(root, "evaluation", "end_s"),
            )
        ev_end = min(ev_end, duration)

    # events and scenario
    event_lines = tuple(schema.locate(root, "events", i, "t_s") for i in range(len(spec.events)))
    _check_event_times(spec.events, event_lines, duration, source, "events")
    order = sorted(range(len(spec.events)), key=lambda i: spec.events[i].t_s)
    mission_events = tuple(spec.events[i] for i in order)
    mission_event_lines = tuple(event_lines[i] for i in order)
    scenario: Scenario | None = None
    if isinstance(spec.scenario, str):
        scenario = _scenario_file(spec.scenario, root, source)
    elif spec.scenario is not None:
        scenario = _scenario(
            spec.scenario, schema.find_node(root, "scenario"), source, default_name="inline", base_path="scenario"
        )
    if scenario is not None:
        _check_event_times(scenario.events, scenario.event_lines, duration, scenario.source, _events_path(scenario, source))

    events = mission_events + (scenario.events if scenario else ())
    return Mission(
        name=spec.name or Path(source).stem,
        source=source,
        trajectory=trajectory,
        payload=spec.payload,
        evaluation_start_s=ev_start,
        evaluation_end_s=ev_end,
        events=sort_events(events),
        scenario=scenario,
        description=spec.description.strip(),
        mission_events=mission_events,
        mission_event_lines=mission_event_lines,
    )


def _events_path(scenario: Scenario, mission_source: str) -> str:
    return "scenario.events" if scenario.source == mission_source else "events"


def _scenario_file(rel: str, root: Node, source: str) -> Scenario:
    line = schema.locate(root, "scenario")
    if not rel.strip():
        raise InputError("scenario: empty file name", source, line)
    base = os.path.dirname(source)
    path = os.path.normpath(os.path.join(base, rel)) if not os.path.isabs(rel) else rel
    if not os.path.exists(path):
        raise InputError(f"scenario: file not found: {rel} (looked for {path}; paths are relative to this file)", source, line)
    return load_scenario(path)


def _scenario(spec: ScenarioYaml, node: Node | None, source: str, *, default_name: str, base_path: str) -> Scenario:
    plates = spec.drag_plates
    if plates is True:
        plates = PlateSpec()
    elif plates is False:
        plates = None
    lines = tuple(
        schema.locate(node, "events", i, "t_s") if node is not None else None for i in range(len(spec.events))
    )
    order = sorted(range(len(spec.events)), key=lambda i: spec.events[i].t_s)
    return Scenario(
        name=spec.name or default_name,
        source=source,
        description=spec.description.strip(),
        extra_masses=spec.extra_masses,
        wind=spec.wind,
        drag_plates=plates,  # type: ignore[arg-type]
        model_error=spec.model_error,
        events=tuple(spec.events[i] for i in order),
        event_lines=tuple(lines[i] for i in order),
    )


def _check_event_times(
    events: tuple[SimEvent, ...], lines: tuple[int | None, ...], duration: float, source: str | None, path: str
) -> None:
    for i, ev in enumerate(events):
        if ev.t_s > duration + 1e-9:
            line = lines[i] if i < len(lines) else None
            raise InputError(
                f"{path}[{i}].t_s: {type(ev).yaml_type} at t={ev.t_s:g} s is after the mission ends ({duration:g} s)",  # type: ignore[union-attr]
                source,
                line,
            )


# ----------------------------------------------------------------------------------------------
# segments -> trajectory


def _fmt(v: tuple[float, ...]) -> str:
    return "[" + ", ".join(f"{x:.3f}" for x in v) + "]"


def _trajectory(spec: MissionYaml, root: Node, source: str) -> Sequence:
    previous: Pose | None = None
    if spec.start is not None:
        s = spec.start
        previous = Pose(s.position_m, math.radians(s.yaw_deg), math.radians(s.pitch_deg))
    segments: list[Segment] = []
    for i, seg_spec in enumerate(spec.segments):
        path = f"segments[{i}]"
        line = schema.locate(root, "segments", i)

        def fail(message: str, key: str | None = None) -> InputError:
            where = schema.locate(root, "segments", i, key) if key else line
            return InputError(f"{path}{'.' + key if key else ''}: {message}", source, where)

        label = seg_spec.name or f"{path} ({seg_spec.yaml_type})"  # type: ignore[union-attr]
        try:
            seg = _segment(seg_spec, previous, label)
        except _NeedsStart as exc:
            raise fail(
                f"a {seg_spec.yaml_type} cannot be the first segment without a start pose: add "  # type: ignore[union-attr]
                f"'start: {{position_m: [x, y, z]}}' at the top level{exc.hint}"
            ) from None
        except ValueError as exc:
            key, _, rest = str(exc).partition(":")
            key = key.strip()
            if rest and key and " " not in key:
                raise InputError(f"{path}.{key}: {rest.strip()}", source, schema.locate(root, "segments", i, *_split_path(key))) from None
            raise fail(str(exc)) from None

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
                        what.append(f"yaw {math.degrees(start.yaw_rad):.1f} vs {math.degrees(previous.yaw_rad):.1f} deg")
                    if dpi > tr.ANGLE_TOL_RAD:
                        what.append(f"pitch {math.degrees(start.pitch_rad):.1f} vs {math.degrees(previous.pitch_rad):.1f} deg")
                    hint = (
                        "; add 'transition_s: <seconds>' for an automatic smooth move"
                        if hasattr(seg_spec, "transition_s")
                        else "; insert a goto or change the start of this segment"
                    )
                    raise fail(
                        "does not start where the previous segment ends (" + "; ".join(what) + ")" + hint
                    )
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
        segments.append(seg)
        previous = seg.end_pose
    try:
        return Sequence(tuple(segments))
    except ValueError as exc:  # pragma: no cover - joins are checked above
        raise InputError(str(exc), source, schema.locate(root, "segments")) from None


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


def _deg(v: float | None) -> float | None:
    return None if v is None else math.radians(v)


def _segment(spec: object, previous: Pose | None, label: str) -> Segment:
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
            max_angular_rate_rad_s=_deg(spec.max_angular_rate_deg_s),
            yaw_rad=_deg(spec.yaw_deg),
            pitch_rad=_deg(spec.pitch_deg),
            yaw=_angle(spec.yaw),
            pitch=_angle(spec.pitch),
            label=label,
        )
    if isinstance(spec, WaypointsYaml):
        if previous is None:
            raise _NeedsStart()
        points = [tr.Waypoint(p.position_m, p.duration_s, _deg(p.yaw_deg), _deg(p.pitch_deg)) for p in spec.points]
        return tr.waypoints(
            points,
            previous=previous,
            pass_through=spec.pass_through,
            max_speed_m_s=spec.max_speed_m_s,
            max_acc_m_s2=spec.max_acc_m_s2,
            max_angular_rate_rad_s=_deg(spec.max_angular_rate_deg_s),
            yaw=_angle(spec.yaw),
            pitch=_angle(spec.pitch),
            label=label,
        )
    common = dict(previous=previous, yaw=_angle(spec.yaw), pitch=_angle(spec.pitch), label=label)  # type: ignore[attr-defined]
    if isinstance(spec, LissajousYaml):
        axes = (spec.x.to_axis(), spec.y.to_axis(), spec.z.to_axis())
        return tr.lissajous(axes, spec.period_s, **spec.curve_kwargs(), **common)  # type: ignore[arg-type]
    if isinstance(spec, Lemniscate28Yaml):
        return tr.lemniscate28(
            spec.period_s, rx_m=spec.rx_m, ry_m=spec.ry_m, rz_m=spec.rz_m, z0_m=spec.z0_m,
            centre_xy_m=spec.centre_xy_m, **spec.curve_kwargs(), **common,
        )
    if isinstance(spec, LemniscateYaml):
        return tr.lemniscate(
            spec.period_s, rx_m=spec.rx_m, ry_m=spec.ry_m, rz_m=spec.rz_m, z0_m=spec.z0_m,
            centre_xy_m=spec.centre_xy_m, **spec.curve_kwargs(), **common,
        )
    if isinstance(spec, CircleYaml):
        return tr.circle(
            spec.period_s, rx_m=spec.rx_m, ry_m=spec.ry_m, z0_m=spec.z0_m,
            centre_xy_m=spec.centre_xy_m, **spec.curve_kwargs(), **common,
        )
    raise TypeError(f"unknown segment spec {spec!r}")  # pragma: no cover
