"""Vehicle-pair configuration files (``configs/*.yaml``) and controller presets.

A pair config says what the ground station knows of its vehicles (the identified model, limits,
autopilot kind, MAVLink ids), the payload geometry, the room, the control loop, the flight plan
around a mission, and, for ``groundstation sim`` and ``groundstation sitl``, the simulated truth
(physics, measurement and link models). Controller gains live in ``configs/controllers.yaml`` as
named presets.

Every quantity has one source. The bar and cables are stated in ``payload`` only; each vehicle's
mass, autopilot kind, tilt limit and climb-rate limit in ``vehicles[i].model`` only. The
simulator's ``simulation.physics`` section holds what only the simulator needs (inner-loop
bandwidths, thrust limits, drag, the small differences between two airframes) and is kept here as
a raw YAML section: this layer does not know the simulator's parameter classes, the flight setup
(:mod:`groundstation.setup`) builds them. A physics section that restates a quantity of
``payload`` or ``vehicles`` is refused with its file and line; a simulated truth that must differ
from what the ground station believes is a scenario entry (``model_error``, ``truth``).

Every file is checked with :func:`groundstation.schema.build`: a typo, a wrong type or a value
out of range is an :class:`~groundstation.errors.InputError` naming the file and the line.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, replace
from enum import Enum
from pathlib import Path
from typing import Any

from groundstation import resources, schema
from groundstation.core.estimator import VelocityEstimatorParams
from groundstation.core.params import ControllerParams, PayloadGeometry, VehicleModel
from groundstation.core.types import GRAVITY_M_S2, AutopilotKind
from groundstation.core.validation import choice, non_negative, number, numbers, positive, validate_fields
from groundstation.errors import InputError
from groundstation.mission.checks import RoomLimits
from groundstation.mission.flightplan import FlightPlanParams
from groundstation.mocap.config import (
    LIBMOCAP_SYSTEMS,
    FramePreset,
    LibMocapConfig,
    MocapFrameConfig,
    NatNetConfig,
    RigidBodyConfig,
)

DEFAULT_PAIR_CONFIG = "bebop2-pair"
"""``sim`` flies the paper's setup by default (a packaged config, see :mod:`groundstation.resources`)."""
DEFAULT_LIVE_CONFIG = "px4-pair"
"""``fly`` and ``sitl`` default to a PX4-class pair on the standard PX4 SITL ports."""
DEFAULT_CONTROLLERS = "controllers"
CONTROLLER_NAMES = ("paper", "adaptive", "pid")

RESTATED_IN_PHYSICS: dict[str, str] = {
    "bar.length_m": "payload.bar_length_m",
    "bar.mass_kg": "payload.bar_mass_kg",
    "cables.length_m": "payload.cable_length_m",
    "vehicles[].mass_kg": "vehicles[i].model.mass_kg",
    "vehicles[].autopilot": "vehicles[i].model.autopilot",
    "vehicles[].max_tilt_deg": "vehicles[i].model.max_tilt_deg",
    "vehicles[].max_climb_rate_m_s": "vehicles[i].model.max_climb_rate_m_s",
}
"""Keys of ``simulation.physics`` whose quantity the config states elsewhere (-> its one place)."""


@dataclass(frozen=True)
class VehicleConfig:
    """One vehicle as the ground station knows it.

    Attributes:
        name: for people and logs.
        sysid: MAVLink system id (PX4's MAV_SYS_ID); ids must differ within a pair.
        model: identified model, limits and autopilot kind (:class:`VehicleModel`).
    """

    name: str
    sysid: int = number(1, ge=1, le=255)
    model: VehicleModel = field(default_factory=VehicleModel)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class MocapSimParams:
    """Simulated motion capture (OptiTrack-like).

    Attributes:
        rate_hz: frame rate [Hz].
        latency_s: capture-to-ground-station latency [s].
        pos_noise_m: position noise, standard deviation per axis [m].
        att_noise_rad: attitude noise, standard deviation per axis [rad].
    """

    rate_hz: float = positive(120.0)
    latency_s: float = non_negative(0.01)
    pos_noise_m: float = non_negative(0.0005)
    att_noise_rad: float = non_negative(0.002)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class SimulationConfig:
    """The simulated world used by ``groundstation sim``.

    Attributes:
        command_latency_s: ground station -> autopilot delay of each setpoint [s] (the paper's
            Bebops were commanded over Wi-Fi through ROS).
        command_jitter_s: uniform extra delay in [0, jitter] [s] (order is kept).
        far_from_plan_m, far_from_plan_s: a run ends as crashed when a bar end stays farther than
            this from where the plan puts it [m] for this long [s] (``groundstation/sim/judging.py``).
        mocap: the motion-capture model.
        physics: what only the simulator needs of the physical truth (inner loops, thrust, drag,
            cable stiffness, environment, integration rate), as a raw section the flight setup
            builds into the simulator's parameters; never a quantity stated elsewhere in the file
            (:data:`RESTATED_IN_PHYSICS`).
    """

    command_latency_s: float = non_negative(0.03)
    command_jitter_s: float = non_negative(0.01)
    far_from_plan_m: float = positive(1.0)
    far_from_plan_s: float = positive(2.0)
    mocap: MocapSimParams = field(default_factory=MocapSimParams)
    physics: schema.RawSection = field(default_factory=schema.RawSection)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class MocapInputConfig:
    """Motion capture for a live flight.

    Attributes:
        system: ``natnet`` (OptiTrack through our own NatNet client, the default), or, through the
            ``motioncapture`` package, ``vicon``, ``qualisys``, ``vrpn``, ``optitrack`` or ``mock``.
        natnet: for ``natnet``: server address, ports, unicast/multicast, timestamps.
        hostname: for the motioncapture systems: the server's address.
        port: for the motioncapture systems: the server's port, 0 for the SDK's default (Vicon 801,
            Qualisys base port 22222, VRPN 3883, OptiTrack 1510).
        options: for the motioncapture systems: further ``motioncapture.connect`` options (strings).
        frame: how mocap axes map to our ENU world (configured, never guessed; OptiTrack streams
            y-up by default; motioncapture's Vicon backend is always z-up).
        bodies: streamed rigid bodies, named ``vehicle0``, ``vehicle1`` and (optional) ``payload``;
            NatNet matches them by ``id``, the motioncapture systems by ``mocap_name`` (or
            ``name`` when empty).
        forward_rate_hz: each vehicle's pose is sent to it as VISION_POSITION_ESTIMATE at this rate
            (PX4's EKF2 wants 30-50 Hz); 0 switches forwarding off.
    """

    system: str = "natnet"
    natnet: NatNetConfig = field(default_factory=NatNetConfig)
    hostname: str = ""
    port: int = 0
    options: dict[str, str] = field(default_factory=dict)
    frame: MocapFrameConfig = field(default_factory=lambda: MocapFrameConfig(FramePreset.OPTITRACK_YUP, east_axis="+x"))
    bodies: tuple[RigidBodyConfig, ...] = (
        RigidBodyConfig(1, "vehicle0"),
        RigidBodyConfig(2, "vehicle1"),
        RigidBodyConfig(3, "payload"),
    )
    forward_rate_hz: float = 30.0

    def __post_init__(self) -> None:
        if self.system not in MOCAP_SYSTEMS:
            raise ValueError(f"system: one of {', '.join(MOCAP_SYSTEMS)}, got {self.system!r}")
        names = {b.name for b in self.bodies}
        if not {"vehicle0", "vehicle1"} <= names:
            raise ValueError("bodies: need rigid bodies named vehicle0 and vehicle1 (and optionally payload)")
        if self.forward_rate_hz and not 1.0 <= self.forward_rate_hz <= 200.0:
            raise ValueError(f"forward_rate_hz: 0 (off) or 1..200, got {self.forward_rate_hz}")
        if self.system == "natnet" and len({b.id for b in self.bodies}) != len(self.bodies):
            raise ValueError("bodies: NatNet matches rigid bodies by id; the ids must be unique")
        if self.system != "natnet":
            self.libmocap()  # checks hostname, port, options
            if len({b.streamed_name for b in self.bodies}) != len(self.bodies):
                raise ValueError("bodies: the streamed names (mocap_name, or name) must be unique")
            if self.system == "vicon" and self.frame.preset == FramePreset.OPTITRACK_YUP:
                raise ValueError(
                    "frame: motioncapture's Vicon backend streams z-up; configure the frame "
                    "(e.g. {preset: zup, east_axis: +x}), not optitrack_yup"
                )

    def libmocap(self) -> LibMocapConfig:
        """The :class:`LibMocapConfig` for a motioncapture system."""
        if self.system == "natnet":
            raise ValueError("system: natnet is our own NatNet client, not motioncapture")
        return LibMocapConfig(self.system, hostname=self.hostname, port=self.port, options=dict(self.options))


MOCAP_SYSTEMS = ("natnet", *LIBMOCAP_SYSTEMS)
"""``links.mocap.system`` values: our NatNet client, then the motioncapture backends."""


@dataclass(frozen=True)
class SigningConfig:
    """MAVLink 2 message signing of every vehicle link (docs/link.md, "Signing").

    Attributes:
        key_file: the shared secret (``groundstation keygen FILE`` makes one; mode 0600), relative
            to the config file; empty: signing off. The same file configures ``groundstation sitl``.
            The signing timestamp is kept beside it in ``FILE.timestamp``.
        link_id: the link id our signatures carry (0..255).
    """

    key_file: str = ""
    link_id: int = number(0, ge=0, le=255)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.key_file != self.key_file.strip() or "\0" in self.key_file:
            raise ValueError(f"key_file: a file name without surrounding blanks, got {self.key_file!r}")


@dataclass(frozen=True)
class LinksConfig:
    """How the live ground station reaches the vehicles and their states.

    Attributes:
        vehicle_urls: MAVLink connection string of vehicle 0 and vehicle 1 (PX4 SITL instance i
            sends to 14540+i).
        state_source: ``odometry`` (each vehicle's ODOMETRY / LOCAL_POSITION_NED) or ``mocap``.
        mocap: the motion-capture input used with ``state_source: mocap``.
        expected_latency_s: the expected ground-station-to-autopilot setpoint latency [s], from
            which the delay compensation takes its horizon before the live measurement replaces
            it; None: the ``simulation`` section's link values.
        signing: MAVLink 2 signing of the vehicle links (off unless a key file is named).
    """

    vehicle_urls: tuple[str, str] = ("udpin:0.0.0.0:14540", "udpin:0.0.0.0:14541")
    state_source: str = "odometry"
    mocap: MocapInputConfig = field(default_factory=MocapInputConfig)
    expected_latency_s: float | None = non_negative(None, le=1.0)
    signing: SigningConfig = field(default_factory=SigningConfig)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.state_source not in ("odometry", "mocap"):
            raise ValueError(f"state_source: 'odometry' or 'mocap', got {self.state_source!r}")


@dataclass(frozen=True)
class FailsafeConfig:
    """Detection bounds and escalation of the live flight's failsafes (``failsafe:``; the policy:
    docs/failsafes.md, the state machine: :mod:`groundstation.runtime.failsafe`).

    Attributes:
        link_timeout_s: a vehicle whose last HEARTBEAT is older is lost -> AUTO.LAND of both [s].
        state_timeout_s: a vehicle measurement (mocap body or odometry) older than this, on the
            ground station's clock since reception -> AUTO.LAND of both [s].
        payload_timeout_s: the payload body unmeasured this long -> a warning [s].
        age_warn_periods, age_failsafe_periods: age of the measurement a cycle acts on (capture to
            cycle, queueing included) beyond this many control periods -> warning; -> hold.
        cycle_warn_periods, cycle_failsafe_periods: a cycle (wake-up to setpoints sent) longer than
            this many control periods -> warning; ``overrun_cycles`` in a row beyond the second -> hold.
        overrun_cycles: consecutive overrunning cycles that make a hold.
        stall_timeout_s: no setpoint sent for this long: the loop has stalled; it stops streaming
            (PX4's offboard-loss failsafe takes over) and lands both with AUTO.LAND [s].
        hold_timeout_s: a hold whose cause is still active after this long -> coordinated landing [s].
        formation_tolerance_m: vehicle distance off the bar length by more -> hold [m].
        formation_limit_m: off by more -> coordinated landing [m].
        payload_drop_limit_m: while the cables are taut, the measured payload centre lower than
            this below where both cables hold it (the vehicles' midpoint lowered by the cable
            length, eq. 2) -> coordinated landing: a snapped cable, a propped bar [m]. A swing
            moves it sideways and up, never lower. (Sideways is not judged: a bar caught low
            moves it sideways, and the formation check holds for that.)
        tilt_margin_deg: measured tilt above a vehicle's ``max_tilt_deg`` by more -> landing [deg].
        speed_factor: measured speed above ``limits.max_speed_m_s`` times this -> hold.
        geofence_margin_m: a vehicle beyond the room (``limits.room_*``, ceiling) by more -> landing [m].
        battery_warn_pct, battery_land_pct: remaining battery below -> warning; -> landing [%].
        warn_repeat_s: the same warning is logged again at most this often [s].
    """

    link_timeout_s: float = positive(2.5)
    state_timeout_s: float = positive(0.5)
    payload_timeout_s: float = positive(0.5)
    age_warn_periods: float = positive(2.0)
    age_failsafe_periods: float = positive(10.0)
    cycle_warn_periods: float = positive(1.0)
    cycle_failsafe_periods: float = positive(5.0)
    overrun_cycles: int = number(3, ge=1, le=1000)
    stall_timeout_s: float = positive(0.3, le=5.0)
    hold_timeout_s: float = positive(10.0)
    formation_tolerance_m: float = positive(0.35)
    formation_limit_m: float = positive(0.8)
    payload_drop_limit_m: float = positive(0.2)
    tilt_margin_deg: float = non_negative(15.0, le=60.0)
    speed_factor: float = number(1.5, ge=1.0)
    geofence_margin_m: float = non_negative(0.0)
    battery_warn_pct: float = number(30.0, ge=0.0, le=100.0)
    battery_land_pct: float = number(20.0, ge=0.0, le=100.0)
    warn_repeat_s: float = positive(5.0)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.age_failsafe_periods <= self.age_warn_periods:
            raise ValueError("age_failsafe_periods: must be above age_warn_periods")
        if self.cycle_failsafe_periods <= self.cycle_warn_periods:
            raise ValueError("cycle_failsafe_periods: must be above cycle_warn_periods")
        if self.formation_limit_m <= self.formation_tolerance_m:
            raise ValueError("formation_limit_m: must be above formation_tolerance_m")
        if self.battery_land_pct > self.battery_warn_pct:
            raise ValueError("battery_land_pct: must not be above battery_warn_pct")


class FrameAlignment(str, Enum):
    """How ``fly`` puts both vehicles' odometry into one world frame (``frames.alignment``)."""

    AUTO = "auto"
    """The vehicles' global origins when both report one, else one shared frame."""
    GLOBAL_ORIGIN = "global_origin"
    """Each vehicle's GPS_GLOBAL_ORIGIN (or HOME_POSITION) in the room's tangent plane (GNSS)."""
    OFFSETS = "offsets"
    """Fixed offsets from the config (``frames.offsets``)."""
    SHARED = "shared"
    """Both local frames are already the world frame (EKF2 on one external vision / mocap)."""


@dataclass(frozen=True)
class FrameOffset:
    """Where one vehicle's local frame lies in the world frame (``frames.offsets[i]``).

    Attributes:
        position_m: the local origin in the world frame [m; ENU].
        yaw_deg: heading of the local frame's x axis (ENU east) in the world frame [deg,
            counter-clockwise]; 0 for PX4 with a compass or GNSS (local frames are north-aligned).
    """

    position_m: tuple[float, float, float] = numbers((0.0, 0.0, 0.0), length=3)
    yaw_deg: float = number(0.0, ge=-180.0, le=180.0)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class FramesConfig:
    """The vehicles' local frames and the world frame the ground station flies in (``frames:``;
    docs/link.md, "Frames of several vehicles"). Used with ``links.state_source: odometry``; motion
    capture is one frame already.

    Attributes:
        alignment: auto, global_origin, offsets or shared (:class:`FrameAlignment`).
        reference_lat_deg, reference_lon_deg, reference_alt_m: geodetic position of the world
            frame's origin (the room's reference point, altitude AMSL [m]); global origins are
            converted to the tangent plane there. Default: PX4 SITL's home, as ``groundstation sitl``.
        offsets: per vehicle, where its local frame lies in the world frame (``alignment: offsets``).
        origin_timeout_s: how long ``fly`` waits for GPS_GLOBAL_ORIGIN / HOME_POSITION (requested
            with MAV_CMD_REQUEST_MESSAGE when not heard) [s].
        max_origin_distance_m: a global origin farther from the reference is refused (wrong
            reference, or a GNSS fix elsewhere) [m].
        max_start_heading_error_deg: before arming, the heading from vehicle 0 to vehicle 1 may
            differ this much from the bar's start heading (the mission's first yaw) [deg]; 180: off.
    """

    alignment: FrameAlignment = choice(FrameAlignment, FrameAlignment.AUTO)
    reference_lat_deg: float = number(47.397742, ge=-89.0, le=89.0)
    reference_lon_deg: float = number(8.545594, ge=-180.0, le=180.0)
    reference_alt_m: float = number(488.0, ge=-500.0, le=9000.0)
    offsets: tuple[FrameOffset, FrameOffset] = (FrameOffset(), FrameOffset())
    origin_timeout_s: float = positive(3.0, le=60.0)
    max_origin_distance_m: float = positive(1000.0)
    max_start_heading_error_deg: float = number(90.0, gt=0.0, le=180.0)

    def __post_init__(self) -> None:
        validate_fields(self)
        if len(self.offsets) != 2:
            raise ValueError("offsets: one entry per vehicle (two)")


@dataclass(frozen=True)
class PairConfig:
    """A vehicle-pair configuration file.

    Attributes:
        name: for people.
        description: free text.
        vehicles: vehicle 0 (the paper's vehicle 1, the formation origin) and vehicle 1.
        payload: bar and cables as the controller knows them (a mission may override), the one
            source of the geometry for the controller, the flight plan, the checks and the simulator.
        limits: the room and the motion limits missions are checked against.
        control_rate_hz: rate of the control loop [Hz] (the paper ran at 30 Hz).
        estimator: velocity estimation from motion capture.
        flight_plan: take-off / lift / set-down / landing durations.
        simulation: the simulated truth.
        links: MAVLink and motion capture for live flights.
        failsafe: detection bounds and escalation of the live flight's failsafes.
        frames: how the vehicles' local frames become one world frame (:class:`FramesConfig`).
    """

    name: str = "Parrot Bebop 2 pair"
    description: str = ""
    vehicles: tuple[VehicleConfig, VehicleConfig] = (
        VehicleConfig("uav1", 1),
        VehicleConfig("uav2", 2),
    )
    payload: PayloadGeometry = field(default_factory=PayloadGeometry)
    limits: RoomLimits = field(default_factory=RoomLimits)
    control_rate_hz: float = number(30.0, ge=1.0, le=1000.0)
    estimator: VelocityEstimatorParams = field(default_factory=VelocityEstimatorParams)
    flight_plan: FlightPlanParams = field(default_factory=FlightPlanParams)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    links: LinksConfig = field(default_factory=LinksConfig)
    failsafe: FailsafeConfig = field(default_factory=FailsafeConfig)
    frames: FramesConfig = field(default_factory=FramesConfig)

    def __post_init__(self) -> None:
        if len(self.vehicles) != 2:
            raise ValueError("vehicles: exactly two vehicles")
        if self.vehicles[0].sysid == self.vehicles[1].sysid:
            raise ValueError(f"vehicles: both have sysid {self.vehicles[0].sysid}; MAVLink needs distinct ids")
        validate_fields(self)
        if self.vehicles[0].model.autopilot is not self.vehicles[1].model.autopilot:
            raise ValueError("vehicles: both vehicles must take the same kind of setpoint (autopilot)")
        _check_room(self.payload, self.limits)
        for i, v in enumerate(self.vehicles):
            _check_lift(i, v.model, self.payload)

    @property
    def vehicle_models(self) -> tuple[VehicleModel, VehicleModel]:
        return (self.vehicles[0].model, self.vehicles[1].model)


MODEL_RATIO_RANGE = (1.0 / 3.0, 3.0)
"""``a1 g max_tilt``, ``a2 g max_tilt`` and ``b3 max_climb`` must lie in this range (physics: ~1)."""


def _check_room(payload: PayloadGeometry, limits: RoomLimits) -> None:
    """The bar must fit in the room, and the bar must clear the floor below the ceiling."""
    span_x = limits.room_x_m[1] - limits.room_x_m[0] - 2.0 * limits.wall_margin_m
    span_y = limits.room_y_m[1] - limits.room_y_m[0] - 2.0 * limits.wall_margin_m
    if payload.bar_length_m > max(span_x, span_y):
        raise ValueError(
            f"payload: a {payload.bar_length_m:g} m bar does not fit in the room (limits: {span_x:g} m x "
            f"{span_y:g} m inside the {limits.wall_margin_m:g} m wall margin)"
        )
    head = limits.ceiling_z_m - limits.wall_margin_m - limits.floor_z_m - limits.min_clearance_m
    if payload.cable_length_m >= head:
        raise ValueError(
            f"payload: {payload.cable_length_m:g} m cables cannot lift the bar {limits.min_clearance_m:g} m off the "
            f"floor below the ceiling (limits: {head:g} m of height between them, wall margin included)"
        )


def _check_lift(index: int, model: VehicleModel, payload: PayloadGeometry) -> None:
    """A thrust vehicle must be able to hover with its half of the bar."""
    if model.autopilot is not AutopilotKind.THRUST:
        return
    loaded = model.hover_thrust * (1.0 + 0.5 * payload.bar_mass_kg / model.mass_kg)
    if loaded >= model.max_thrust:
        raise ValueError(
            f"vehicles[{index}].model: hover thrust {model.hover_thrust:g} with half the {payload.bar_mass_kg:g} kg bar "
            f"is {loaded:.2f}, at or above max_thrust {model.max_thrust:g}: this vehicle cannot lift the bar"
        )


def _refuse_inconsistent_models(pair: PairConfig, root: Any, source: str) -> None:
    """An identified model that contradicts the vehicle's limits (e.g. a tilt limit changed, the
    model of the old one kept): ``a1 = 1 / (g max_tilt)``, ``b3 = 1 / max_climb`` (sitl/params.py)."""
    lo, hi = MODEL_RATIO_RANGE
    for i, v in enumerate(pair.vehicles):
        m = v.model
        checks = (
            (
                "identified_a",
                0,
                m.identified_a[0] * GRAVITY_M_S2 * m.max_tilt_rad,
                f"1 / (g max_tilt) = {1.0 / (GRAVITY_M_S2 * m.max_tilt_rad):.3f}",
            ),
            (
                "identified_a",
                1,
                m.identified_a[1] * GRAVITY_M_S2 * m.max_tilt_rad,
                f"1 / (g max_tilt) = {1.0 / (GRAVITY_M_S2 * m.max_tilt_rad):.3f}",
            ),
            (
                "identified_b",
                2,
                m.identified_b[2] * m.max_climb_rate_m_s,
                f"1 / max_climb_rate = {1.0 / m.max_climb_rate_m_s:.3f}",
            ),
        )
        for key, k, ratio, expected in checks:
            if not lo <= ratio <= hi:
                value = getattr(m, key)[k]
                raise InputError(
                    f"vehicles[{i}].model.{key}[{k}]: {value:g} contradicts the vehicle's limits (physics: about "
                    f"{expected}; {ratio:.2f} times that); identify the model for these limits",
                    source,
                    schema.locate(root, "vehicles", i, "model", key),
                )


def load_pair_config(path: str | Path | None = None) -> PairConfig:
    """Load a pair config: a file path, or the name of a shipped one (``px4-pair``); default the
    paper's setup (``bebop2-pair``).

    Raises:
        InputError: with file and line, also for a physics section that restates a quantity, a bar
            that does not fit in the room, a thrust vehicle that cannot lift its half of the bar,
            and an identified model that contradicts the vehicle's limits.
    """
    p = resources.config_file(path if path is not None else DEFAULT_PAIR_CONFIG)
    root = schema.load_yaml_file(p)
    _refuse_restated(root, str(p))
    pair = schema.build(PairConfig, root, str(p))
    _refuse_inconsistent_models(pair, root, str(p))
    return _signing_key_beside(pair, p)


def _signing_key_beside(pair: PairConfig, config_file: Path) -> PairConfig:
    """``links.signing.key_file`` made absolute, relative to the config file's folder."""
    key_file = pair.links.signing.key_file
    if not key_file or Path(key_file).expanduser().is_absolute():
        return pair if not key_file else _with_key_file(pair, str(Path(key_file).expanduser()))
    return _with_key_file(pair, str(Path(config_file).resolve().parent / key_file))


def _with_key_file(pair: PairConfig, key_file: str) -> PairConfig:
    signing = replace(pair.links.signing, key_file=key_file)
    return replace(pair, links=replace(pair.links, signing=signing))


def _refuse_restated(root: Any, source: str) -> None:
    """A ``simulation.physics`` key that states a quantity of ``payload`` or ``vehicles`` again."""
    physics = schema.find_node(root, "simulation", "physics")
    if physics is None:
        return
    for key, home in RESTATED_IN_PHYSICS.items():
        section, name = key.split(".")
        if section.endswith("[]"):
            vehicles = schema.find_node(physics, section[:-2])
            count = len(vehicles.value) if vehicles is not None and isinstance(vehicles.value, list) else 0
            places: list[tuple[str | int, ...]] = [(section[:-2], i, name) for i in range(count)]
        else:
            places = [(section, name)]
        for place in places:
            if schema.find_node(physics, *place) is not None:
                where = "simulation.physics." + ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in place)
                where = where.replace(".[", "[")
                raise InputError(
                    f"{where}: stated twice; it is {home} (one source for the ground station and the "
                    f"simulator; a simulated truth that differs is a scenario entry)",
                    source,
                    schema.locate(physics, *place),
                )


def load_controller_presets(path: str | Path | None = None) -> tuple[dict[str, ControllerParams], str]:
    """All presets of a controllers file and the name of its default preset."""
    p = resources.config_file(path if path is not None else DEFAULT_CONTROLLERS)
    root = schema.load_yaml_file(p)
    schema.check_mapping_keys(root, ("default", "presets"), str(p))
    presets_node = schema.find_node(root, "presets")
    if presets_node is None:
        raise InputError("presets: missing (a mapping of preset name -> gains)", str(p), schema.node_line(root))
    raw = schema.build(dict[str, ControllerParams], presets_node, str(p), "presets")
    presets = {}
    for key, params in raw.items():
        if params.name != key:
            params = replace(params, name=key)
        presets[key] = params
    default_node = schema.find_node(root, "default")
    default = schema.build(str, default_node, str(p), "default") if default_node is not None else "adaptive"
    if default not in presets:
        raise InputError(
            f"default: {default!r} is not one of the presets {sorted(presets)}", str(p), schema.node_line(default_node)
        )
    return presets, default


def load_controller(name: str | None = None, path: str | Path | None = None) -> ControllerParams:
    """One preset by name (default: the file's default, ``adaptive``)."""
    presets, default = load_controller_presets(path)
    key = name or default
    if key not in presets:
        raise InputError(
            f"controller {key!r} is not a preset; choose one of {', '.join(sorted(presets))}",
            str(resources.config_file(path if path is not None else DEFAULT_CONTROLLERS)),
        )
    return presets[key]


def plain_data(obj: Any) -> Any:
    """Dataclasses, enums and tuples as plain YAML-safe data (to store a resolved config)."""
    if isinstance(obj, schema.RawSection):
        return obj.plain()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: plain_data(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [plain_data(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): plain_data(v) for k, v in obj.items()}
    if isinstance(obj, Enum):
        return obj.value
    return obj
