"""Simulation-only items of a mission: timed events and the scenario (truth at the start).

Everything here describes the *simulated world* or deliberately degrades the ground station's
model; none of it can be commanded on real vehicles, so ``fly`` rejects a mission that carries any
(see :func:`groundstation.mission.checks.simulation_only_items`).

Times ``t_s`` are on the mission clock (0 = start of the first segment; the flight plan's take-off
and lift happen before). Scenario items (``extra_masses``, ``wind``, ``drag_plates``,
``model_error``) hold from the very start of the simulation, before take-off.

Bar offsets ``offset_m`` are measured along the bar from its centre, positive towards the end of
vehicle index 0 (the paper's vehicle 1, ``x_1``, the formation origin), negative towards vehicle 1.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar, Protocol, TypeVar

from groundstation.core.validation import flag, non_negative, number, numbers, positive, validate_fields

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

    G = TypeVar("G", bound=DataclassInstance)


class SimulatedWorld(Protocol):
    """What an event acts on: the software vehicle model (``sitl.World``), duck-typed so that the
    mission layer does not import the simulator."""

    def add_point_mass(self, offset_m: float, mass_kg: float) -> None: ...

    def set_wind(self, velocity_m_s: tuple[float, float, float], gust_std_m_s: float = 0.0) -> None: ...

    def set_drag_plates(
        self, enabled: bool, area_m2: float = ..., drag_coefficient: float = ..., mass_kg: float = ...
    ) -> None: ...


@dataclass(frozen=True)
class AddMass:
    """Attach a point mass to the bar at mission time ``t_s``.

    Attributes:
        t_s: when [s; mission clock].
        offset_m: position along the bar from its centre [m], + towards vehicle index 0's end.
        mass_kg: the added mass [kg] (> 0).
    """

    yaml_type: ClassVar[str] = "add_mass"

    t_s: float = non_negative()
    offset_m: float = number()
    mass_kg: float = positive()

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        return f"add {self.mass_kg * 1000:.0f} g at {self.offset_m:+.3f} m on the bar at t={self.t_s:g} s"

    def apply(self, world: SimulatedWorld) -> None:
        world.add_point_mass(self.offset_m, self.mass_kg)


@dataclass(frozen=True)
class SetWind:
    """Set the ambient wind from mission time ``t_s`` on.

    Attributes:
        t_s: when [s; mission clock].
        velocity_m_s: mean wind velocity [m/s; world ENU] (air moving towards +x for (1, 0, 0)).
        gust_std_m_s: standard deviation of the gusts about the mean [m/s] (>= 0).
    """

    yaml_type: ClassVar[str] = "set_wind"

    t_s: float = non_negative()
    velocity_m_s: tuple[float, float, float] = numbers(length=3)
    gust_std_m_s: float = non_negative(0.0)

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        v = ", ".join(f"{c:g}" for c in self.velocity_m_s)
        return f"wind ({v}) m/s, gusts {self.gust_std_m_s:g} m/s from t={self.t_s:g} s"

    def apply(self, world: SimulatedWorld) -> None:
        world.set_wind(self.velocity_m_s, self.gust_std_m_s)


@dataclass(frozen=True)
class DragPlates:
    """Mount (``enabled``) or remove the foam drag plates on both vehicles at ``t_s``.

    Defaults are the paper's task 3: a 25 x 25 cm plate (0.0625 m^2), flat-plate drag
    coefficient 1.2, 60 g each (bar 155 g + two plates = the paper's 275 g).
    """

    yaml_type: ClassVar[str] = "drag_plates"

    t_s: float = non_negative()
    enabled: bool = flag(True)
    area_m2: float = non_negative(0.0625)
    drag_coefficient: float = non_negative(1.2)
    mass_kg: float = non_negative(0.06)

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        if not self.enabled:
            return f"remove drag plates at t={self.t_s:g} s"
        return f"drag plates {self.area_m2:g} m^2 (Cd {self.drag_coefficient:g}, {self.mass_kg * 1000:.0f} g each) at t={self.t_s:g} s"

    def apply(self, world: SimulatedWorld) -> None:
        world.set_drag_plates(
            self.enabled, area_m2=self.area_m2, drag_coefficient=self.drag_coefficient, mass_kg=self.mass_kg
        )


SimEvent = AddMass | SetWind | DragPlates
"""A timed simulation event (tagged by ``type:`` in YAML)."""

EVENT_TYPES: tuple[type, ...] = (AddMass, SetWind, DragPlates)


@dataclass(frozen=True)
class PointMass:
    """An extra mass on the bar from the start (task 1: 180 g near the centre).

    Attributes:
        offset_m: along the bar from its centre [m], + towards vehicle index 0's end.
        mass_kg: [kg] (> 0).
    """

    offset_m: float = number()
    mass_kg: float = positive()

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class Wind:
    """Wind from the start: mean velocity [m/s; ENU] and gust standard deviation [m/s]."""

    velocity_m_s: tuple[float, float, float] = numbers((0.0, 0.0, 0.0), length=3)
    gust_std_m_s: float = non_negative(0.0)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class PlateSpec:
    """Drag plates mounted on both vehicles from the start (paper task 3 defaults)."""

    area_m2: float = non_negative(0.0625)
    drag_coefficient: float = non_negative(1.2)
    mass_kg: float = non_negative(0.06)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class ModelError:
    """Scale the ground station's identified model ``A``, ``B`` (paper Section VI) at start.

    The controller starts from ``A_hat = diag(a) * a_scale`` and ``B_hat = diag(b) * b_scale``
    (element-wise) while the simulated vehicles keep their true dynamics: paper task 2's "error of
    around 20 % in the identified values". Scales must be > 0.
    """

    a_scale: tuple[float, float, float] = numbers((1.0, 1.0, 1.0), length=3, gt=0.0)
    b_scale: tuple[float, float, float] = numbers((1.0, 1.0, 1.0), length=3, gt=0.0)

    def __post_init__(self) -> None:
        validate_fields(self)

    def apply(self, a: tuple[float, ...], b: tuple[float, ...]) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The degraded ``(a, b)`` diagonals."""
        return (
            tuple(x * s for x, s in zip(a, self.a_scale, strict=True)),
            tuple(x * s for x, s in zip(b, self.b_scale, strict=True)),
        )

    @property
    def is_identity(self) -> bool:
        return all(s == 1.0 for s in self.a_scale + self.b_scale)


@dataclass(frozen=True)
class PayloadTruth:
    """A simulated payload that differs from the one the ground station is configured with.

    ``None`` fields keep the configured value. The controller, the flight plan and the checks keep
    the configured geometry; only the simulated bar and cables change (a cable cut 5 cm longer
    than stated, a heavier bar than weighed).

    Attributes:
        bar_length_m: true distance between the cable attachments [m].
        cable_length_m: true cable length [m].
        bar_mass_kg: true bar mass [kg].
    """

    bar_length_m: float | None = positive(None)
    cable_length_m: float | None = positive(None)
    bar_mass_kg: float | None = positive(None)

    def __post_init__(self) -> None:
        validate_fields(self)

    def apply(self, geometry: G) -> G:
        """``geometry`` (a ``PayloadGeometry``) with the given fields replaced."""
        given = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if getattr(self, f.name) is not None}
        return dataclasses.replace(geometry, **given)

    def describe(self) -> str:
        given = [
            f"{f.name} {getattr(self, f.name):g}" for f in dataclasses.fields(self) if getattr(self, f.name) is not None
        ]
        return "simulated payload: " + ", ".join(given) if given else "simulated payload as configured"


@dataclass(frozen=True)
class Scenario:
    """Simulation truth and deliberate model error for one run.

    Attributes:
        name: short name (file stem when loaded from a file).
        source: file it came from (the mission file for an inline scenario), or None.
        description: free text.
        extra_masses: point masses on the bar from the start (before take-off).
        wind: wind from the start, or None for still air.
        drag_plates: drag plates on both vehicles from the start, or None.
        model_error: scaling of the ground station's identified model, or None.
        truth: a simulated payload that differs from the configured one, or None.
        events: timed events (mission clock), sorted by time.
        event_lines: line of each event in ``source`` (for messages; not compared).
    """

    name: str = ""
    source: str | None = None
    description: str = ""
    extra_masses: tuple[PointMass, ...] = ()
    wind: Wind | None = None
    drag_plates: PlateSpec | None = None
    model_error: ModelError | None = None
    truth: PayloadTruth | None = None
    events: tuple[SimEvent, ...] = ()
    event_lines: tuple[int | None, ...] = field(default=(), compare=False, repr=False)

    def line_of_event(self, i: int) -> int | None:
        return self.event_lines[i] if i < len(self.event_lines) else None

    @property
    def is_empty(self) -> bool:
        return not (self.extra_masses or self.wind or self.drag_plates or self.model_error or self.truth or self.events)

    @property
    def extra_mass_kg(self) -> float:
        """Mass on the bar at the start besides the bar itself [kg]."""
        return sum(m.mass_kg for m in self.extra_masses)

    def apply_start(self, world: SimulatedWorld) -> None:
        """Put the start items into a simulated world: extra masses, wind, drag plates."""
        for pm in self.extra_masses:
            world.add_point_mass(pm.offset_m, pm.mass_kg)
        if self.wind is not None:
            world.set_wind(self.wind.velocity_m_s, self.wind.gust_std_m_s)
        if self.drag_plates is not None:
            p = self.drag_plates
            world.set_drag_plates(True, area_m2=p.area_m2, drag_coefficient=p.drag_coefficient, mass_kg=p.mass_kg)


def sort_events(events: tuple[SimEvent, ...] | list[SimEvent]) -> tuple[SimEvent, ...]:
    """Events in time order (stable: equal times keep file order)."""
    return tuple(sorted(events, key=lambda e: e.t_s))
