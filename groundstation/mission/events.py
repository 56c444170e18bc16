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
from enum import Enum
from typing import TYPE_CHECKING, ClassVar, Protocol, TypeVar

from groundstation.core.validation import (
    choice,
    flag,
    integer,
    non_negative,
    number,
    numbers,
    positive,
    validate_fields,
)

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


class FaultTarget(SimulatedWorld, Protocol):
    """What a fault event acts on: the simulated world plus, in ``groundstation sitl``, the MAVLink
    links, the motion-capture stream and the vehicles' batteries (``groundstation sim`` has no links
    and refuses link faults). Times are seconds of simulated time from now."""

    def set_packet_loss(self, vehicle: int, direction: str, percent: float, duration_s: float | None) -> None: ...

    def set_link_latency(
        self, vehicle: int, direction: str, latency_s: float, jitter_s: float, duration_s: float | None
    ) -> None: ...

    def silence_link(self, vehicle: int, direction: str, duration_s: float) -> None: ...

    def drop_mocap(self, body: str, duration_s: float) -> None: ...

    def fail_motor(self, vehicle: int, motor: int, thrust_loss: float) -> None: ...

    def add_gust(self, velocity_m_s: tuple[float, float, float], duration_s: float) -> None: ...

    def snap_cable(self, cable: int) -> None: ...

    def snag_bar(
        self, end: int, duration_s: float | None, release_force_n: float | None, stiffness_n_m: float
    ) -> None: ...

    def sag_battery(
        self, vehicle: int, remaining_percent: float | None, voltage_drop_v: float, thrust_loss: float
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


# ----------------------------------------------------------------------------------------------
# faults (issue 8): link, motion capture, vehicle, payload, battery


class LinkDirection(str, Enum):
    """Which way a link fault acts: ``uplink`` ground station -> vehicle, ``downlink`` vehicle ->
    ground station, ``both``."""

    UPLINK = "uplink"
    DOWNLINK = "downlink"
    BOTH = "both"


class MocapBody(str, Enum):
    """A motion-capture rigid body (the config's ``links.mocap.bodies`` names)."""

    VEHICLE0 = "vehicle0"
    VEHICLE1 = "vehicle1"
    PAYLOAD = "payload"


def _for(duration_s: float | None) -> str:
    return " for the rest of the flight" if duration_s is None else f" for {duration_s:g} s"


def _links(vehicle: int, direction: LinkDirection) -> str:
    if direction is LinkDirection.BOTH:
        return f"vehicle {vehicle}'s uplink and downlink"
    return f"vehicle {vehicle}'s {direction.value}"


@dataclass(frozen=True)
class PacketLoss:
    """Drop each MAVLink message of one vehicle's links in ``direction`` with probability
    ``percent`` / 100 (seeded) from ``t_s`` on, for ``duration_s`` (None: the rest of the flight).
    MAVLink only: ``groundstation sim`` has no link and refuses it."""

    yaml_type: ClassVar[str] = "packet_loss"
    link_fault: ClassVar[bool] = True

    t_s: float = non_negative()
    vehicle: int = integer(ge=0, le=1)
    percent: float = number(ge=0.0, le=100.0)
    direction: LinkDirection = choice(LinkDirection, LinkDirection.BOTH)
    duration_s: float | None = positive(None)

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        return (
            f"{self.percent:g} % packet loss on {_links(self.vehicle, self.direction)}"
            f" at t={self.t_s:g} s{_for(self.duration_s)}"
        )

    def apply(self, world: FaultTarget) -> None:
        world.set_packet_loss(self.vehicle, self.direction.value, self.percent, self.duration_s)


@dataclass(frozen=True)
class LinkLatency:
    """From ``t_s`` on (for ``duration_s``; None: the rest of the flight), every MAVLink message of
    one vehicle's links in ``direction`` arrives ``latency_s`` + uniform(0, ``jitter_s``) later
    [s; simulated time], in order. MAVLink only."""

    yaml_type: ClassVar[str] = "link_latency"
    link_fault: ClassVar[bool] = True

    t_s: float = non_negative()
    vehicle: int = integer(ge=0, le=1)
    latency_s: float = non_negative(le=5.0)
    jitter_s: float = non_negative(0.0, le=5.0)
    direction: LinkDirection = choice(LinkDirection, LinkDirection.BOTH)
    duration_s: float | None = positive(None)

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        return (
            f"latency {self.latency_s * 1000:.0f} ms + jitter {self.jitter_s * 1000:.0f} ms on"
            f" {_links(self.vehicle, self.direction)} at t={self.t_s:g} s{_for(self.duration_s)}"
        )

    def apply(self, world: FaultTarget) -> None:
        world.set_link_latency(self.vehicle, self.direction.value, self.latency_s, self.jitter_s, self.duration_s)


@dataclass(frozen=True)
class LinkSilence:
    """Nothing passes on one vehicle's links in ``direction`` for ``duration_s`` [s] from ``t_s``.
    MAVLink only."""

    yaml_type: ClassVar[str] = "link_silence"
    link_fault: ClassVar[bool] = True

    t_s: float = non_negative()
    vehicle: int = integer(ge=0, le=1)
    direction: LinkDirection = choice(LinkDirection)
    duration_s: float = positive()

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        return f"{_links(self.vehicle, self.direction)} silent for {self.duration_s:g} s at t={self.t_s:g} s"

    def apply(self, world: FaultTarget) -> None:
        world.silence_link(self.vehicle, self.direction.value, self.duration_s)


@dataclass(frozen=True)
class MocapDropout:
    """Motion capture loses one rigid body for ``duration_s`` [s] from ``t_s`` (NatNet reports it
    untracked; in ``sim`` its frames are withheld)."""

    yaml_type: ClassVar[str] = "mocap_dropout"
    link_fault: ClassVar[bool] = False

    t_s: float = non_negative()
    body: MocapBody = choice(MocapBody)
    duration_s: float = positive()

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        return f"mocap loses {self.body.value} for {self.duration_s:g} s at t={self.t_s:g} s"

    def apply(self, world: FaultTarget) -> None:
        world.drop_mocap(self.body.value, self.duration_s)


@dataclass(frozen=True)
class MotorFailure:
    """One motor of vehicle ``vehicle`` loses the fraction ``thrust_loss`` of its thrust at ``t_s``
    (for the rest of the flight). ``motor``: PX4's quad-X numbering (1 front right, 2 rear left,
    3 front left, 4 rear right). Model: :meth:`sitl.World.fail_motor`."""

    yaml_type: ClassVar[str] = "motor_failure"
    link_fault: ClassVar[bool] = False

    t_s: float = non_negative()
    vehicle: int = integer(ge=0, le=1)
    thrust_loss: float = number(gt=0.0, le=1.0)
    motor: int = integer(1, ge=1, le=4)

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        return (
            f"motor {self.motor} of vehicle {self.vehicle} loses {self.thrust_loss * 100:.0f} % of its thrust"
            f" at t={self.t_s:g} s"
        )

    def apply(self, world: FaultTarget) -> None:
        world.fail_motor(self.vehicle, self.motor, self.thrust_loss)


@dataclass(frozen=True)
class Gust:
    """A discrete (1 - cosine) gust on top of the wind: from ``t_s`` the air velocity rises from 0
    to ``velocity_m_s`` [m/s; ENU] at mid-gust and falls back to 0 at ``t_s + duration_s``."""

    yaml_type: ClassVar[str] = "gust"
    link_fault: ClassVar[bool] = False

    t_s: float = non_negative()
    velocity_m_s: tuple[float, float, float] = numbers(length=3, ge=-20.0, le=20.0)
    duration_s: float = positive(le=60.0)

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        v = ", ".join(f"{c:g}" for c in self.velocity_m_s)
        return f"gust peaking at ({v}) m/s over {self.duration_s:g} s at t={self.t_s:g} s"

    def apply(self, world: FaultTarget) -> None:
        world.add_gust(self.velocity_m_s, self.duration_s)


@dataclass(frozen=True)
class CableSnap:
    """Cable ``cable`` (vehicle 0's or vehicle 1's) snaps at ``t_s``: its tension is zero for the
    rest of the flight."""

    yaml_type: ClassVar[str] = "cable_snap"
    link_fault: ClassVar[bool] = False

    t_s: float = non_negative()
    cable: int = integer(ge=0, le=1)

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        return f"cable {self.cable} snaps at t={self.t_s:g} s"

    def apply(self, world: FaultTarget) -> None:
        world.snap_cable(self.cable)


@dataclass(frozen=True)
class BarSnag:
    """Bar end ``end`` (under vehicle ``end``) snags on the floor at ``t_s``: a tether from the
    floor point below it, its rest length the end's height at ``t_s``, pulls the end down when taut
    (spring ``stiffness_n_m`` [N/m]). It lets go after ``duration_s`` [s] or when its tension
    exceeds ``release_force_n`` [N]; with neither given it holds for the rest of the flight."""

    yaml_type: ClassVar[str] = "bar_snag"
    link_fault: ClassVar[bool] = False

    t_s: float = non_negative()
    end: int = integer(ge=0, le=1)
    duration_s: float | None = positive(None)
    release_force_n: float | None = positive(None)
    stiffness_n_m: float = positive(2000.0)

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        until = []
        if self.duration_s is not None:
            until.append(f"{self.duration_s:g} s have passed")
        if self.release_force_n is not None:
            until.append(f"a pull above {self.release_force_n:g} N")
        held = " until " + " or ".join(until) if until else " for the rest of the flight"
        return f"bar end {self.end} snags on the floor at t={self.t_s:g} s{held}"

    def apply(self, world: FaultTarget) -> None:
        world.snag_bar(self.end, self.duration_s, self.release_force_n, self.stiffness_n_m)


@dataclass(frozen=True)
class BatterySag:
    """Vehicle ``vehicle``'s battery sags at ``t_s``: its remaining charge drops to
    ``remaining_percent`` [%] (None: unchanged), its pack voltage by ``voltage_drop_v`` [V], and its
    motors lose the fraction ``thrust_loss`` of their maximum thrust. The simulated PX4 reports it in
    BATTERY_STATUS / SYS_STATUS and warns with STATUSTEXT as PX4 does (low 15 %, critical 7 %,
    emergency 5 %); ``groundstation sim`` applies only the thrust loss."""

    yaml_type: ClassVar[str] = "battery_sag"
    link_fault: ClassVar[bool] = False

    t_s: float = non_negative()
    vehicle: int = integer(ge=0, le=1)
    remaining_percent: float | None = number(None, ge=0.0, le=100.0)
    voltage_drop_v: float = non_negative(0.0, le=20.0)
    thrust_loss: float = number(0.0, ge=0.0, le=0.5)

    def __post_init__(self) -> None:
        validate_fields(self)

    def describe(self) -> str:
        left = "" if self.remaining_percent is None else f" to {self.remaining_percent:g} %"
        parts = [f"-{self.voltage_drop_v:g} V"] if self.voltage_drop_v else []
        if self.thrust_loss:
            parts.append(f"-{self.thrust_loss * 100:.0f} % thrust")
        more = f" ({', '.join(parts)})" if parts else ""
        return f"battery of vehicle {self.vehicle} sags{left}{more} at t={self.t_s:g} s"

    def apply(self, world: FaultTarget) -> None:
        world.sag_battery(self.vehicle, self.remaining_percent, self.voltage_drop_v, self.thrust_loss)


FaultEvent = (
    PacketLoss | LinkLatency | LinkSilence | MocapDropout | MotorFailure | Gust | CableSnap | BarSnag | BatterySag
)
"""A fault injected on the mission clock (issue 8)."""

FAULT_TYPES: tuple[type, ...] = (
    PacketLoss,
    LinkLatency,
    LinkSilence,
    MocapDropout,
    MotorFailure,
    Gust,
    CableSnap,
    BarSnag,
    BatterySag,
)

SimEvent = (
    AddMass
    | SetWind
    | DragPlates
    | PacketLoss
    | LinkLatency
    | LinkSilence
    | MocapDropout
    | MotorFailure
    | Gust
    | CableSnap
    | BarSnag
    | BatterySag
)
"""A timed simulation event (tagged by ``type:`` in YAML)."""

EVENT_TYPES: tuple[type, ...] = (AddMass, SetWind, DragPlates, *FAULT_TYPES)


def is_link_fault(event: object) -> bool:
    """Whether ``event`` acts on the MAVLink links (only ``groundstation sitl`` can inject it)."""
    return bool(getattr(type(event), "link_fault", False))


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
