"""Mission files (YAML) -> :class:`Mission`; scenario files -> :class:`Scenario`.

The format is documented for operators in ``docs/missions.md``. Every rejected file raises
:class:`~groundstation.errors.InputError` whose ``str()`` is one line
``file:line: path.to.key: what is wrong``.

This module reads the file level (payload overrides, evaluation window, events, scenario inline or
as a file of its own); the ``segments:`` and ``start:`` keys are read and turned into the
trajectory by :mod:`groundstation.mission.segment_yaml`. Reading the file itself (size, nesting
and YAML tag limits, syntax errors) is :func:`groundstation.schema.load_yaml_file`'s.

Mission clock: 0 is the start of the first segment. The flight plan adds take-off and lift before
it and set-down and landing after it.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from yaml.nodes import Node

from groundstation import schema
from groundstation.core.validation import non_negative, positive, validate_fields
from groundstation.errors import InputError
from groundstation.mission.events import (
    ModelError,
    PayloadTruth,
    PlateSpec,
    PointMass,
    Scenario,
    SimEvent,
    Wind,
    sort_events,
)
from groundstation.mission.segment_yaml import (
    SEGMENT_TYPES,
    SegmentYaml,
    StartYaml,
    build_trajectory,
)
from groundstation.mission.trajectories import Sequence

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

    _Geometry = TypeVar("_Geometry", bound=DataclassInstance)

__all__ = [
    "SEGMENT_TYPES",
    "Mission",
    "PayloadOverrides",
    "load_mission",
    "load_scenario",
    "mission_from_node",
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

    bar_length_m: float | None = positive(None)
    cable_length_m: float | None = positive(None)
    bar_mass_kg: float | None = positive(None)

    def __post_init__(self) -> None:
        validate_fields(self)

    def apply(self, geometry: _Geometry) -> _Geometry:
        """``dataclasses.replace(geometry, **given fields)`` (e.g. a ``PayloadGeometry``)."""
        given = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if getattr(self, f.name) is not None}
        return dataclasses.replace(geometry, **given)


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
# YAML schema of the file level (segments: see segment_yaml.py)


@dataclass(frozen=True)
class EvaluationYaml:
    """Metrics window on the mission clock [s]; default the whole mission."""

    start_s: float = non_negative(0.0)
    end_s: float | None = None

    def __post_init__(self) -> None:
        validate_fields(self)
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
    truth: PayloadTruth | None = None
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
    trajectory = build_trajectory(spec.segments, spec.start, root, source)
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
        _check_event_times(
            scenario.events, scenario.event_lines, duration, scenario.source, _events_path(scenario, source)
        )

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
        raise InputError(
            f"scenario: file not found: {rel} (looked for {path}; paths are relative to this file)", source, line
        )
    return load_scenario(path)


def _scenario(spec: ScenarioYaml, node: Node | None, source: str, *, default_name: str, base_path: str) -> Scenario:
    given = spec.drag_plates
    plates = PlateSpec() if given is True else given if isinstance(given, PlateSpec) else None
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
        drag_plates=plates,
        model_error=spec.model_error,
        truth=spec.truth,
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
                f"{path}[{i}].t_s: {type(ev).yaml_type} at t={ev.t_s:g} s is after the mission ends ({duration:g} s)",
                source,
                line,
            )
