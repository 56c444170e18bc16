"""``groundstation sitl``: the software vehicle model as two PX4 SITL instances, plus motion capture.

Glue between a vehicle-pair config (its simulated truth), a scenario (simulation events), the
PX4-compatible MAVLink endpoints of :mod:`sitl.px4` and the NatNet-compatible mocap stream of
:mod:`sitl.natnet_server`:

* vehicle i answers on UDP 14580+i and talks to 14540+i (API link), GCS link 18570+i -> 14550;
* the bar and both vehicles are streamed as NatNet rigid bodies 1 (vehicle0), 2 (vehicle1) and
  3 (payload) on 127.0.0.1:1510/1511, in OptiTrack's y-up convention (east = mocap +x), with the
  config's mocap rate, latency and noise (in lockstep: one frame per tick, no latency);
* the simulated world is the resolved flight setup's truth (:mod:`groundstation.setup`): the same
  geometry, physics and models as ``groundstation sim`` flies with that config and mission, in the
  same room (the config's ``limits``: touching a wall or the ceiling is a crash, as in ``sim``;
  the flight plan is the ground station's, so being far from it is judged by ``sim`` only);
* without a mission, scenario items apply at start (extra masses, wind, drag plates) and its timed
  events at their time on the simulator's clock (seconds since the simulator started);
* with a mission (``--mission``), the bar starts below the mission's first pose, the cables have
  the mission's length, and the mission's simulation items (its scenario, or the one given with
  ``--scenario``, which replaces it as in ``groundstation sim``) are applied by the simulator: start
  items at start, timed events at *mission* time, i.e. ``arming + flight plan's mission start + t``
  (the ground station flies the same flight plan from the same config), so that
  ``groundstation fly --simulator-events`` can fly the paper's task 5 against it;
* faults (issue 8: link loss, latency, silence, mocap dropout, motor failure, gust, cable snap,
  bar snag, battery sag) are events too: :class:`SitlFaults` hands them to the simulator's models
  as plain values (``sitl/`` never sees the mission), each applied fault is logged and announced
  by both vehicles as a STATUSTEXT ``SIM: ...``, and :attr:`_Ticker.applied` lists them (tests).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from groundstation.cycle import PAYLOAD_BODY, VEHICLE_BODIES
from groundstation.mission import Scenario, SimEvent
from groundstation.mission.events import FAULT_TYPES
from groundstation.setup import FlightSetup
from groundstation.sim.judging import room_params
from groundstation.sim.world_faults import WorldFaults
from sitl.natnet_server import NatNetServer
from sitl.px4.interfaces import SetpointInput
from sitl.px4.server import SitlOptions, SitlServer

log = logging.getLogger("groundstation.sitl")

NATNET_BODY_IDS = {VEHICLE_BODIES[0]: 1, VEHICLE_BODIES[1]: 2, PAYLOAD_BODY: 3}
"""NatNet rigid-body ids of the simulated bodies (the shipped configs' ``links.mocap.bodies``)."""


@dataclass(frozen=True)
class SitlServiceOptions:
    """What ``groundstation sitl`` can set (see the module docstring).

    Attributes:
        setup: the resolved flight setup: its truth is the simulated world, its mission (if any)
            gives the start pose and the timed events, its scenario the start items.
        speed: real-time factor; ``lockstep``: advance only with the ground station's setpoints.
        no_payload: vehicles without the bar.
        bar_centre_m, bar_yaw_rad: where the bar (and the vehicles at its ends) start without a
            mission.
        natnet: stream mocap; ``natnet_ports``: command and data ports.
        seed: physics and noise seed.
        host: address the MAVLink endpoints and the NatNet server bind.
        api_base_port, api_remote_base_port, gcs_base_port, gcs_remote_port: PX4 SITL's ports.
        duration_s: stop after this much simulated time (None: until interrupted).
        signing_key_file: MAVLink 2 signing key of every link (None: the pair config's
            ``links.signing.key_file``, if any).
        local_frames: ``"spawn"`` (default, as PX4): each vehicle's local frame starts at its own
            spawn point; ``"shared"``: both on the world (mocap) origin. GPS_GLOBAL_ORIGIN,
            HOME_POSITION and GLOBAL_POSITION_INT are projected from the pair config's
            ``frames.reference_*`` (the room's geodetic reference, the one ``fly`` aligns with).
        spawn_positions_m: where each instance spawns [m; ENU] (PX4_GZ_MODEL_POSE of PX4's
            multi-vehicle SITL): the bar's two ends on the floor; replaces the mission's start.
    """

    setup: FlightSetup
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
    signing_key_file: str | None = None
    local_frames: str = "spawn"
    spawn_positions_m: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None

    @property
    def scenario(self) -> Scenario | None:
        """The scenario the simulator applies: the mission's, or the stand-alone one."""
        return self.setup.scenario


def sitl_options(opts: SitlServiceOptions) -> SitlOptions:
    """The :class:`sitl.px4.server.SitlOptions` for a service configuration."""
    setup = opts.setup
    centre, yaw = opts.bar_centre_m, opts.bar_yaw_rad
    if setup.mission is not None:
        first = setup.mission.trajectory.sample(0.0)
        centre, yaw = (float(first.pos_m[0]), float(first.pos_m[1]), 0.0), float(first.yaw_rad)
    model = setup.vehicle_models[0]
    kind = SetpointInput.THRUST if model.autopilot.value == "thrust" else SetpointInput.CLIMB_RATE
    return SitlOptions(
        host=opts.host,
        remote_host="127.0.0.1",
        api_bind_base_port=opts.api_base_port,
        api_remote_base_port=opts.api_remote_base_port,
        gcs_bind_base_port=opts.gcs_base_port,
        gcs_remote_port=opts.gcs_remote_port,
        speed=opts.speed,
        lockstep=opts.lockstep,
        lockstep_period_s=1.0 / setup.control_rate_hz,
        no_payload=opts.no_payload,
        world_params=setup.truth.world,
        bar_centre_m=centre,
        bar_yaw_rad=yaw,
        room=room_params(setup.limits),
        seed=opts.seed,
        setpoint_input=kind,
        climb_rate_max_m_s=model.max_climb_rate_m_s,
        duration_s=opts.duration_s,
        signing_key_file=opts.signing_key_file or setup.pair.links.signing.key_file or None,
        local_frames=opts.local_frames,
        start_positions_m=opts.spawn_positions_m,
        reference_lat_deg=setup.pair.frames.reference_lat_deg,
        reference_lon_deg=setup.pair.frames.reference_lon_deg,
        reference_alt_m=setup.pair.frames.reference_alt_m,
    )


class SitlFaults(WorldFaults):
    """What the scenario events and faults act on in ``groundstation sitl``
    (:class:`groundstation.mission.events.FaultTarget`): the physics world, the vehicles' MAVLink
    links (:class:`sitl.px4.link_faults.LinkFaults`), the motion-capture stream and the vehicles'
    batteries. Times are simulated seconds from now (the world's clock)."""

    def __init__(self, server: SitlServer) -> None:
        self.server = server
        self.world = server.backend.world  # type: ignore[attr-defined]  # the physics backend has a world
        self.mocap_lost_until: dict[str, float] = {}
        """Body name -> simulated time until which motion capture reports it untracked [s]."""

    def set_packet_loss(self, vehicle: int, direction: str, percent: float, duration_s: float | None) -> None:
        self.server.link_faults.set_loss(vehicle, direction, percent, self.world.t_s, duration_s)

    def set_link_latency(
        self, vehicle: int, direction: str, latency_s: float, jitter_s: float, duration_s: float | None
    ) -> None:
        self.server.link_faults.set_latency(vehicle, direction, latency_s, jitter_s, self.world.t_s, duration_s)

    def silence_link(self, vehicle: int, direction: str, duration_s: float) -> None:
        self.server.link_faults.silence(vehicle, direction, self.world.t_s, duration_s)

    def drop_mocap(self, body: str, duration_s: float) -> None:
        self.mocap_lost_until[body] = self.world.t_s + duration_s

    def sag_battery(
        self, vehicle: int, remaining_percent: float | None, voltage_drop_v: float, thrust_loss: float
    ) -> None:
        remaining = None if remaining_percent is None else remaining_percent / 100.0
        self.server.vehicles[vehicle].battery.sag(remaining, voltage_drop_v)
        if thrust_loss:
            self.world.derate_thrust(vehicle, thrust_loss)

    def tracked(self, body: str) -> bool:
        """Whether motion capture sees ``body`` now."""
        until = self.mocap_lost_until.get(body)
        return until is None or self.world.t_s >= until - 1e-9


@dataclass(frozen=True)
class AppliedEvent:
    """An event the simulator applied: when [s; simulator clock], its mission time (None without a
    mission), the event, and the wall clock then (``time.monotonic()`` [s]: the ground station's
    own timeouts run on it)."""

    t_s: float
    mission_t_s: float | None
    event: SimEvent
    wall_s: float


class _Ticker:
    """Per simulator tick: scenario events due, then a mocap frame."""

    def __init__(self, opts: SitlServiceOptions, natnet: NatNetServer | None) -> None:
        setup = opts.setup
        self.scenario = opts.scenario
        self.events: list[SimEvent] = []  # on the simulator's clock (no mission)
        self.mission_events: list[SimEvent] = []  # on the mission clock, after arming
        self.mission_start_s = 0.0
        if setup.mission is not None:
            self.mission_events = sorted(setup.mission.events, key=lambda e: e.t_s)
            self.mission_start_s = setup.flight_plan().mission_start_s
        elif self.scenario is not None:
            self.events = sorted(self.scenario.events, key=lambda e: e.t_s)
        self.natnet = natnet
        self.started = False
        self.t_armed: float | None = None
        self.faults: SitlFaults | None = None
        self.applied: list[AppliedEvent] = []
        """Every event applied so far, in order (tests read it)."""

    def _apply(self, server: SitlServer, ev: SimEvent, mission_t_s: float | None) -> None:
        assert self.faults is not None
        t = self.faults.world.t_s
        ev.apply(self.faults)
        self.applied.append(AppliedEvent(t, mission_t_s, ev, time.monotonic()))
        if mission_t_s is None:
            log.info("t = %.2f s: %s", t, ev.describe())
        else:
            log.info("t = %.2f s (mission t = %.2f s): %s", t, mission_t_s, ev.describe())
        if type(ev) in FAULT_TYPES:
            for v in server.vehicles:
                v.notify(5, f"SIM: {ev.describe()}")  # MAV_SEVERITY_NOTICE; the log shows the fault

    def __call__(self, server: SitlServer) -> None:
        if self.faults is None:
            self.faults = SitlFaults(server)
        world = self.faults.world
        if not self.started:
            self.started = True
            if self.scenario is not None:
                self.scenario.apply_start(world)
        while self.events and self.events[0].t_s <= world.t_s:
            self._apply(server, self.events.pop(0), None)
        if self.t_armed is None and all(v.armed for v in server.vehicles):
            self.t_armed = world.t_s
        while (
            self.mission_events
            and self.t_armed is not None
            and self.mission_events[0].t_s + self.mission_start_s + self.t_armed <= world.t_s
        ):
            ev = self.mission_events.pop(0)
            self._apply(server, ev, ev.t_s)
        if self.natnet is not None:
            snap = world.pose_snapshot()  # only the poses (a full snapshot costs 10x more)
            tracked = self.faults.tracked
            poses = {
                VEHICLE_BODIES[0]: snap.vehicles[0],
                VEHICLE_BODIES[1]: snap.vehicles[1],
                PAYLOAD_BODY: snap.bar,
            }
            # a body lost to motion capture (a mocap_dropout fault) is sent untracked
            bodies: dict[int, Any] = {
                NATNET_BODY_IDS[name]: (pose.pos_m, pose.quat_wxyz) if tracked(name) else None
                for name, pose in poses.items()
            }
            self.natnet.publish(world.t_s, bodies)


async def serve_sitl(opts: SitlServiceOptions, *, on_ready: Callable[[SitlServer], None] | None = None) -> None:
    """Run the simulator until cancelled (or ``duration_s``)."""
    natnet = None
    if opts.natnet:
        mocap = opts.setup.truth.mocap
        # The server delays frames on the wall clock: in lockstep, wall time is not simulated time,
        # so the latency is left out there (the ground station's cycle still adds one period).
        # In real time the server resamples the latest pose at the config's mocap rate; in
        # lockstep it sends one frame per simulator tick.
        natnet = NatNetServer(
            opts.host,
            opts.natnet_ports[0],
            opts.natnet_ports[1],
            rate_hz=None if opts.lockstep else mocap.rate_hz,
            latency_s=0.0 if opts.lockstep else mocap.latency_s,
            pos_noise_m=mocap.pos_noise_m,
            att_noise_rad=mocap.att_noise_rad,
            seed=opts.seed + 1,
            body_names={v: k for k, v in NATNET_BODY_IDS.items()},
        )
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
