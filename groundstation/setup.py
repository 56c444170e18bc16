"""One resolved flight setup: everything a flight depends on, decided in one place.

:func:`resolve_setup` turns (mission, vehicle-pair config, controller preset, scenario) into one
immutable :class:`FlightSetup` that ``groundstation sim``, ``sitl``, ``fly`` and ``check`` all
take. Nothing downstream re-applies an override or reads a default of its own:

* **geometry** (bar length, bar mass, cable length): the config's ``payload``, then the
  mission's ``payload:`` overrides (task 5 flies 1.15 m cables). The controller, the flight plan,
  the mission checks and the simulator all read :attr:`FlightSetup.geometry`.
* **the ground station's models**: the config's ``vehicles[i].model``; in a simulated flight
  a scenario's ``model_error`` scales their identified ``A``, ``B`` (task 2) - the one place
  where what the ground station believes is made to differ from the simulated truth.
* **limits**: the config's ``limits`` (room, speeds), the vehicles' tilt limit and the geometry.
* **rates**: control rate, velocity estimator, flight-plan durations.
* **simulated truth** (:class:`SimulatedTruth`): the physics section of the config built into the
  simulator's parameters, with the geometry and each vehicle's mass, autopilot kind, tilt and
  climb-rate limits taken from their one source, then the scenario's ``truth`` entry (a simulated
  payload that differs from the configured one), the measurement and link models.
* **the loop latency** (:func:`configured_loop_latency_s`): capture of a measurement to the
  setpoint acting, from the configured delays (the simulated mocap and command link; for a real
  flight the link's ``links.expected_latency_s`` when the config states it). A preset with
  ``delay_compensation.horizon_from_latency`` gets its latency, horizon and horizontal gains from
  it here, once (:mod:`groundstation.core.latency`): :attr:`FlightSetup.controller` is what flies
  and what a flight log records; :attr:`FlightSetup.preset` keeps the preset as given, from which
  a live flight re-derives them for the latency it measures.

This module composes the layers below it (core, mission, config, the simulator's parameter
classes); it does no I/O besides what the loaders it calls do.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, replace
from pathlib import Path

from groundstation import resources, schema
from groundstation.config import (
    MocapSimParams,
    PairConfig,
    VehicleConfig,
    load_controller,
    load_pair_config,
)
from groundstation.core.controller import FormationController
from groundstation.core.latency import loop_latency_s, with_attitude_lag, with_latency
from groundstation.core.params import ControllerParams, PayloadGeometry, VehicleModel
from groundstation.errors import InputError
from groundstation.mission.checks import MissionLimits
from groundstation.mission.events import Scenario
from groundstation.mission.flightplan import FlightPlan
from groundstation.mission.loader import Mission, load_mission, load_scenario
from groundstation.mission.trajectories import Pose
from sitl.params import AutopilotKind as SimAutopilotKind
from sitl.params import WorldParams


@dataclass(frozen=True)
class SimulatedTruth:
    """What the simulated world is (never used by a real flight).

    Attributes:
        world: the physics (vehicles, bar, cables, environment, integration rate).
        mocap: the motion-capture model (rate, latency, noise).
        command_latency_s: ground station -> autopilot delay of each setpoint [s].
        command_jitter_s: uniform extra delay in [0, jitter] [s].
    """

    world: WorldParams
    mocap: MocapSimParams
    command_latency_s: float
    command_jitter_s: float


@dataclass(frozen=True)
class FlightSetup:
    """Everything one flight depends on, resolved once (see the module docstring).

    Attributes:
        pair: the vehicle-pair config with the resolution applied (``payload`` is
            :attr:`geometry`; the models are :attr:`vehicle_models`): what a flight log records.
        controller: the controller preset.
        mission: the mission (with its scenario), or None for a simulator serving without one.
        scenario: the scenario in force: the mission's (after ``--scenario`` replaced it), or the
            simulator's own when there is no mission; None for none.
        geometry: the bar and cables of this flight (the one source).
        limits: what the mission is checked against.
        truth: the simulated world.
        simulated: whether this is a simulated flight (a scenario's model error applies).
        preset: the controller preset as given, before the loop latency was applied (None: the
            same as ``controller``).
        loop_latency_s: the configured loop latency [s] ``controller`` was derived for (None: its
            delay compensation is fixed, no ``horizon_from_latency``).
    """

    pair: PairConfig
    controller: ControllerParams
    mission: Mission | None
    scenario: Scenario | None
    geometry: PayloadGeometry
    limits: MissionLimits
    truth: SimulatedTruth
    simulated: bool
    preset: ControllerParams | None = None
    loop_latency_s: float | None = None

    @property
    def vehicles(self) -> tuple[VehicleConfig, VehicleConfig]:
        """Both vehicles as the ground station knows them (ids, names, models)."""
        return self.pair.vehicles

    @property
    def vehicle_models(self) -> tuple[VehicleModel, VehicleModel]:
        """The models the controller starts from (after a simulated model error)."""
        return self.pair.vehicle_models

    @property
    def control_rate_hz(self) -> float:
        """Rate of the control loop [Hz]."""
        return self.pair.control_rate_hz

    def require_mission(self) -> Mission:
        """The mission; a setup made without one has none to fly."""
        if self.mission is None:
            raise ValueError("this flight setup has no mission")
        return self.mission

    def flight_plan(self, *, bar_start: Pose | None = None) -> FlightPlan:
        """The mission wrapped in take-off, lift, hold, set-down and landing."""
        return FlightPlan(
            self.require_mission().trajectory, self.geometry.cable_length_m, self.pair.flight_plan, bar_start=bar_start
        )


def resolve_setup(
    pair: PairConfig,
    controller: ControllerParams,
    mission: Mission | None = None,
    *,
    scenario: Scenario | None = None,
    simulated: bool = True,
) -> FlightSetup:
    """Resolve one flight (see the module docstring).

    Args:
        pair: the vehicle-pair config as loaded.
        controller: the controller preset.
        mission: the mission, or None (``groundstation sitl`` without ``--mission``).
        scenario: replaces the mission's own scenario (``--scenario FILE``); for a setup without a
            mission it is the simulator's scenario.
        simulated: a simulated flight (``sim``, or ``fly`` against the simulator with its events):
            the scenario's model error applies to the ground station's models.

    Raises:
        InputError: the physics section does not build (with file and line), or a scenario event
            lies after the end of the mission.
        ValueError: the resolved values are inconsistent (e.g. a mission override that no model
            accepts); the CLI reports it in one line.
    """
    if mission is not None and scenario is not None:
        mission = mission.with_scenario(scenario)
    active_scenario = mission.scenario if mission is not None else scenario
    geometry = pair.payload
    if mission is not None and mission.payload is not None:
        given = {
            f.name: getattr(mission.payload, f.name)
            for f in dataclasses.fields(mission.payload)
            if getattr(mission.payload, f.name) is not None
        }
        geometry = replace(geometry, **given)
    vehicles = pair.vehicles
    if simulated and active_scenario is not None and active_scenario.model_error is not None:
        error = active_scenario.model_error
        new = []
        for v in vehicles:
            a, b = error.apply(v.model.identified_a, v.model.identified_b)
            new.append(
                replace(v, model=replace(v.model, identified_a=(a[0], a[1], a[2]), identified_b=(b[0], b[1], b[2])))
            )
        vehicles = (new[0], new[1])
    resolved = replace(pair, payload=geometry, vehicles=vehicles)
    limits = MissionLimits.for_geometry(
        pair.limits,
        max_tilt_deg=min(v.model.max_tilt_deg for v in vehicles),
        bar_length_m=geometry.bar_length_m,
        cable_length_m=geometry.cable_length_m,
    )
    truth = _simulated_truth(pair, geometry, active_scenario)
    latency = configured_loop_latency_s(pair, truth, simulated=simulated)
    try:  # a preset that cannot fly these vehicles (e.g. an initial model outside its box): say so now
        lag = max(
            controller.delay_compensation.attitude_tau_s if m.attitude_tau_s is None else m.attitude_tau_s
            for m in resolved.vehicle_models
        )
        controller, _ = with_attitude_lag(controller, lag)  # the base the live latency follower scales
        flown, resolution = with_latency(controller, latency)
        FormationController(flown, resolved.vehicle_models, geometry)
    except ValueError as exc:
        raise InputError(f"controller {controller.name!r} with {pair.name!r}: {exc}") from None
    return FlightSetup(
        resolved,
        flown,
        mission,
        active_scenario,
        geometry,
        limits,
        truth,
        simulated,
        preset=controller,
        loop_latency_s=None if resolution is None else latency,
    )


def configured_loop_latency_s(pair: PairConfig, truth: SimulatedTruth, *, simulated: bool) -> float:
    """Capture -> setpoint acting [s] from the configured delays (:func:`loop_latency_s`).

    The measurement: the simulated motion capture's latency and rate (a real flight's best
    description of its own until it is measured); the link: the simulated command latency plus
    half its jitter, or, for a real flight, ``links.expected_latency_s`` when the config states it.
    The control rate is the configured one.
    """
    link = truth.command_latency_s + 0.5 * truth.command_jitter_s
    expected = pair.links.expected_latency_s
    if not simulated and expected is not None:
        link = float(expected)
    return loop_latency_s(
        measurement_latency_s=truth.mocap.latency_s,
        measurement_rate_hz=truth.mocap.rate_hz,
        control_rate_hz=pair.control_rate_hz,
        link_latency_s=link,
    )


def _simulated_truth(pair: PairConfig, geometry: PayloadGeometry, scenario: Scenario | None) -> SimulatedTruth:
    """The simulator's parameters: the physics section plus each quantity from its one source."""
    raw = pair.simulation.physics
    world = schema.build(WorldParams, raw.mapping(), raw.source, raw.path)
    try:
        return _with_sources(world, pair, geometry, scenario)
    except ValueError as exc:  # e.g. a configured mass the simulated thrust cannot lift
        raise InputError(
            f"{raw.path or 'simulation.physics'}: {exc}",
            raw.source,
            schema.node_line(raw.node) if raw.node is not None else None,
        ) from None


def _with_sources(
    world: WorldParams, pair: PairConfig, geometry: PayloadGeometry, scenario: Scenario | None
) -> SimulatedTruth:
    truth_geometry = geometry
    truth_override = getattr(scenario, "truth", None) if scenario is not None else None
    if truth_override is not None:
        truth_geometry = truth_override.apply(geometry)
    vehicles = []
    for truth_v, gs_v in zip(world.vehicles, pair.vehicles):  # the configured models, before any model error
        m = gs_v.model
        vehicles.append(
            replace(
                truth_v,
                mass_kg=m.mass_kg,
                autopilot=SimAutopilotKind(m.autopilot.value),
                max_tilt_deg=m.max_tilt_deg,
                max_climb_rate_m_s=m.max_climb_rate_m_s,
            )
        )
    world = replace(
        world,
        vehicles=(vehicles[0], vehicles[1]),
        bar=replace(world.bar, length_m=truth_geometry.bar_length_m, mass_kg=truth_geometry.bar_mass_kg),
        cables=replace(world.cables, length_m=truth_geometry.cable_length_m),
    )
    sim = pair.simulation
    return SimulatedTruth(world, sim.mocap, sim.command_latency_s, sim.command_jitter_s)


def load_setup(
    mission: str | Path | None,
    *,
    config: str | Path | None = None,
    controller: str | None = None,
    controllers_file: str | Path | None = None,
    scenario: str | Path | None = None,
    model: str | Path | None = None,
    default_config: str | Path | None = None,
    simulated: bool = True,
) -> FlightSetup:
    """Load the files (paths, or names of shipped ones) and resolve them: the CLI's one call.

    ``model``: a fragment written by ``groundstation identify`` whose identified ``A``, ``B``
    replace the config's (the initial model of the controller).

    Raises:
        InputError: any file is missing or wrong, with file and line.
    """
    m = load_mission(resources.mission_file(mission)) if mission is not None else None
    sc = load_scenario(resources.mission_file(scenario)) if scenario is not None else None
    pair = load_pair_config(config if config is not None else default_config)
    if model is not None:
        from groundstation.identify import apply_identified_model

        pair = apply_identified_model(pair, Path(model))
    ctrl = load_controller(controller, controllers_file)
    return resolve_setup(pair, ctrl, m, scenario=sc, simulated=simulated)
