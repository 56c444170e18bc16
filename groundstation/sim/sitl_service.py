"""``groundstation sitl``: the software vehicle model as two PX4 SITL instances, plus motion capture.

Glue between a vehicle-pair config (its simulated truth), a scenario (simulation events), the
PX4-compatible MAVLink endpoints of :mod:`sitl.px4` and the NatNet-compatible mocap stream of
:mod:`sitl.natnet_server`:

* vehicle i answers on UDP 14580+i and talks to 14540+i (API link), GCS link 18570+i -> 14550;
* the bar and both vehicles are streamed as NatNet rigid bodies 1 (vehicle0), 2 (vehicle1) and
  3 (payload) on 127.0.0.1:1510/1511, in OptiTrack's y-up convention (east = mocap +x), with the
  config's mocap rate, latency and noise (in lockstep: one frame per tick, no latency);
* scenario items apply at start (extra masses, wind, drag plates) and its timed events at their
  time on the simulator's clock (seconds since the simulator started);
* with a mission (``--mission``), the bar starts below the mission's first pose, the cables have
  the mission's length, and the mission's simulation items are applied by the simulator: its timed
  events at *mission* time, i.e. ``arming + flight plan's mission start + t`` (the ground station
  flies the same flight plan from the same config), so that ``groundstation fly --simulator-events``
  can fly the paper's task 5 against it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from typing import Any, Callable

from groundstation.config import PairConfig
from groundstation.mission.flightplan import FlightPlan
from groundstation.mission import Mission, Scenario
from sitl.natnet_server import NatNetServer
from sitl.px4.interfaces import SetpointInput
from sitl.px4.server import SitlOptions, SitlServer

log = logging.getLogger("groundstation.sitl")

NATNET_BODY_IDS = {"vehicle0": 1, "vehicle1": 2, "payload": 3}


@dataclass(frozen=True)
class SitlServiceOptions:
    """What ``groundstation sitl`` can set (see the module docstring).

    Attributes:
        config: the vehicle pair (its ``simulation.physics`` is the truth; its ``payload`` sets the
            cable length and bar).
        scenario: simulation events and start items, or None.
        mission: a mission whose start pose, payload and simulation items the simulator takes
            (see the module docstring), or None.
        speed: real-time factor; ``lockstep``: advance only with the ground station's setpoints.
        no_payload: vehicles without the bar.
        bar_centre_m, bar_yaw_rad: where the bar (and the vehicles at its ends) start.
        natnet: stream mocap; ``natnet_ports``: command and data ports.
        seed: physics and noise seed.
        host: address the MAVLink endpoints and the NatNet server bind.
        api_base_port, api_remote_base_port, gcs_base_port, gcs_remote_port: PX4 SITL's ports.
        duration_s: stop after this much simulated time (None: until interrupted).
    """

    config: PairConfig
    scenario: Scenario | None = None
    mission: Mission | None = None
    speed: float = 1.0
    lockstep: bool = False
    no_payload: bool = False
    bar_centre_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bar_yaw_rad: float = 0.0
    natnet: bool = True
    natnet_ports: tuple[int, int] = (1510, 1511)
    seed: int = 0
    host: str = "127.0.0.1"
    api_base_port: int = 14580
    api_remote_base_port: int = 14540
    gcs_base_port: int = 18570
    gcs_remote_port: int = 14550
    duration_s: float | None = None


def effective_config(opts: SitlServiceOptions) -> PairConfig:
    """The config with the mission's payload overrides (cable length, bar)."""
    cfg = opts.config
    if opts.mission is not None and opts.mission.payload is not None:
        cfg = replace(cfg, payload=opts.mission.payload.apply(cfg.payload))  # type: ignore[arg-type]
    return cfg


def sitl_options(opts: SitlServiceOptions) -> SitlOptions:
    """The :class:`sitl.px4.server.SitlOptions` for a service configuration."""
    cfg = effective_config(opts)
    centre, yaw = opts.bar_centre_m, opts.bar_yaw_rad
    if opts.mission is not None:
        first = opts.mission.trajectory.sample(0.0)
        centre, yaw = (float(first.pos_m[0]), float(first.pos_m[1]), 0.0), float(first.yaw_rad)
    physics = cfg.simulation.physics
    physics = replace(physics,
                      bar=replace(physics.bar, length_m=cfg.payload.bar_length_m, mass_kg=cfg.payload.bar_mass_kg),
                      cables=replace(physics.cables, length_m=cfg.payload.cable_length_m))
    kind = SetpointInput.THRUST if cfg.vehicles[0].model.autopilot.value == "thrust" else SetpointInput.CLIMB_RATE
    return SitlOptions(
        host=opts.host, remote_host="127.0.0.1",
        api_bind_base_port=opts.api_base_port, api_remote_base_port=opts.api_remote_base_port,
        gcs_bind_base_port=opts.gcs_base_port, gcs_remote_port=opts.gcs_remote_port,
        speed=opts.speed, lockstep=opts.lockstep, lockstep_period_s=1.0 / cfg.control_rate_hz,
        no_payload=opts.no_payload, world_params=physics, bar_centre_m=centre,
        bar_yaw_rad=yaw, seed=opts.seed, setpoint_input=kind,
        climb_rate_max_m_s=cfg.vehicles[0].model.max_climb_rate_m_s, duration_s=opts.duration_s,
    )


class _Ticker:
    """Per simulator tick: scenario events due, then a mocap frame."""

    def __init__(self, opts: SitlServiceOptions, natnet: NatNetServer | None) -> None:
        self.scenario = opts.scenario
        self.events = sorted(opts.scenario.events, key=lambda e: e.t_s) if opts.scenario is not None else []
        self.mission_events: list = []
        self.mission_start_s = 0.0
        if opts.mission is not None:
            if opts.mission.scenario is not None and self.scenario is None:
                self.scenario = opts.mission.scenario
            self.mission_events = sorted(opts.mission.events, key=lambda e: e.t_s)
            cfg = effective_config(opts)
            self.mission_start_s = FlightPlan(opts.mission.trajectory, cfg.payload.cable_length_m,
                                              cfg.flight_plan).mission_start_s
        self.natnet = natnet
        self.started = False
        self.t_armed: float | None = None

    def __call__(self, server: SitlServer) -> None:
        world = server.backend.world  # type: ignore[attr-defined]
        if not self.started:
            self.started = True
            if self.scenario is not None:
                self.scenario.apply_start(world)
        while self.events and self.events[0].t_s <= world.t_s:
            ev = self.events.pop(0)
            ev.apply(world)
            log.info("t = %.2f s: %s", world.t_s, ev.describe())
        if self.t_armed is None and all(v.armed for v in server.vehicles):
            self.t_armed = world.t_s
        while self.mission_events and self.t_armed is not None and \
                self.mission_events[0].t_s + self.mission_start_s + self.t_armed <= world.t_s:
            ev = self.mission_events.pop(0)
            ev.apply(world)
            log.info("t = %.2f s (mission t = %.2f s): %s", world.t_s, ev.t_s, ev.describe())
        if self.natnet is not None:
            snap = world.snapshot()
            bodies: dict[int, Any] = {
                NATNET_BODY_IDS["vehicle0"]: (snap.vehicles[0].pos_m, snap.vehicles[0].quat_wxyz),
                NATNET_BODY_IDS["vehicle1"]: (snap.vehicles[1].pos_m, snap.vehicles[1].quat_wxyz),
                NATNET_BODY_IDS["payload"]: (snap.bar.centre_m, snap.bar.quat_wxyz),
            }
            self.natnet.publish(snap.t_s, bodies)


async def serve_sitl(opts: SitlServiceOptions, *, on_ready: Callable[[SitlServer], None] | None = None) -> None:
    """Run the simulator until cancelled (or ``duration_s``)."""
    natnet = None
    if opts.natnet:
        mocap = opts.config.simulation.mocap
        # The server delays frames on the wall clock: in lockstep, wall time is not simulated time,
        # so the latency is left out there (the ground station's cycle still adds one period).
        # In real time the server resamples the latest pose at the config's mocap rate; in
        # lockstep it sends one frame per simulator tick.
        natnet = NatNetServer(opts.host, opts.natnet_ports[0], opts.natnet_ports[1],
                              rate_hz=None if opts.lockstep else mocap.rate_hz,
                              latency_s=0.0 if opts.lockstep else mocap.latency_s, pos_noise_m=mocap.pos_noise_m,
                              att_noise_rad=mocap.att_noise_rad, seed=opts.seed + 1,
                              body_names={v: k for k, v in NATNET_BODY_IDS.items()})
        await natnet.start()
    server = SitlServer(sitl_options(opts), on_tick=_Ticker(opts, natnet))
    try:
        await server.start()
        if on_ready is not None:
            on_ready(server)
        await server.wait_closed()
    finally:
        await server.stop()
        if natnet is not None:
            natnet.close()
