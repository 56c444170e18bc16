"""Run the physics and one PX4-compatible MAVLink vehicle per simulated quadrotor.

Public API:

* :class:`SitlOptions` - everything ``groundstation sitl`` can set.
* :class:`SitlServer` - ``async with SitlServer(options) as sim:`` (tests, embedding).
* ``async def serve(options)`` - run until cancelled (or ``options.duration_s`` of simulated time).
* ``run_sitl(options=None, **overrides)`` - the blocking wrapper (Ctrl-C stops it).

Clocks. The vehicles tick every ``control_period_s`` of simulated time (commander, autopilot,
telemetry); the physics steps ``control_period_s / backend.dt_s`` times per tick. Telemetry
timestamps are simulated time since boot.

* Real time (default): ticks are paced on the event loop at ``speed`` x real time.
* Lockstep (``lockstep=True``): a vehicle is *in lockstep* while it is armed, flying OFFBOARD, and
  its last setpoint (SET_ATTITUDE_TARGET / SET_POSITION_TARGET_LOCAL_NED) arrived less than
  ``lockstep_timeout_s`` ago (wall clock). While at least one vehicle is in lockstep, simulated time
  advances by exactly one lockstep period (``lockstep_period_s``, default one control period; it is
  rounded to a whole number of control periods) each time every vehicle in lockstep has received
  at least one new setpoint since the previous advance (the latest one is applied), or when
  ``lockstep_timeout_s`` of wall time passed without that (so a stalled client cannot freeze the
  simulation). With no vehicle in lockstep (connecting, arming, auto modes, stream stopped) the
  simulation is paced at ``speed`` x real time, so connecting, arming and the COM_OF_LOSS_T
  fallback work as usual.
"""

from __future__ import annotations

import argparse
import asyncio
import heapq
import itertools
import logging
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ..validation import number, positive, validate_fields
from .backend import (
    PhysicsBackend,
    PointMassBackend,
    default_world_params,
    make_world_backend,
    vehicle_limits_from_world,
)
from .interfaces import Link, MavMessage, Outgoing, SetpointInput, VehicleConfig
from .link_faults import DOWNLINK, UPLINK, LinkFaults
from .modes import FlightMode
from .signing import VehicleSigning
from .udp import MavlinkUdpEndpoint, open_endpoint
from .vehicle import Px4Vehicle

log = logging.getLogger(__name__)

_SETPOINT_TYPES = frozenset(("SET_ATTITUDE_TARGET", "SET_POSITION_TARGET_LOCAL_NED"))
MIN_REST_PERIODS = 0.25
"""Real-time pacing: the least rest between two ticks, in tick periods (see ``_run``)."""


def _is_setpoint(msg: MavMessage) -> bool:
    try:
        return msg.get_type() in _SETPOINT_TYPES
    except Exception:
        return False


DEFAULT_START_POSITIONS_M = ((-0.725, 0.0, 0.0), (0.725, 0.0, 0.0))
LOCAL_FRAMES = ("spawn", "shared")
"""``SitlOptions.local_frames``: each vehicle's origin at its spawn point (PX4), or one shared frame."""


@dataclass(frozen=True)
class SitlOptions:
    """Options of the PX4-compatible simulator.

    Attributes:
        vehicles: number of vehicles (PX4 instances 0..n-1).
        host: address the endpoints bind (PX4 SITL binds all interfaces; loopback by default here).
        remote_host: where the endpoints send before a client has spoken.
        api_bind_base_port, api_remote_base_port: API link of instance i binds api_bind_base_port+i
            and sends to api_remote_base_port+i (PX4: 14580+i -> 14540+i).
        gcs_bind_base_port, gcs_remote_port: GCS link binds gcs_bind_base_port+i, sends to
            gcs_remote_port (PX4: 18570+i -> 14550). ``gcs_link=False`` leaves it out.
        speed: real-time factor of the paced clock (> 0).
        lockstep: advance with the ground station's setpoints (see module docstring).
        control_period_s: simulated time per vehicle tick (and per lockstep advance).
        lockstep_period_s: simulated time per lockstep advance (None: control_period_s), e.g. the
            ground station's control period when it sends one setpoint per cycle.
        lockstep_timeout_s: wall time after which a silent vehicle leaves lockstep.
        no_payload: fly the vehicles without the bar.
        physics: "world" (sitl.World: vehicles, cables, bar), "point_mass" (independent point
            masses, no payload: protocol tests), or "auto" (= world).
        world_params: the physics (``sitl.params.WorldParams``, e.g. from a pair config); None: the
            paper's airframes with a PX4-like (thrust) autopilot, or Bebop-like when
            ``setpoint_input`` is climb rate. With the world, each vehicle's input kind, climb-rate
            scale, tilt limit and MPC_THR_HOVER come from its QuadrotorParams.
        bar_centre_m, bar_yaw_rad: where the bar (and the vehicles at its ends) start.
        room: the walls and ceiling of the physics world (``sitl.params.RoomParams``): touching
            them ends the flight as crashed (``sitl.crashes``); None: an open world.
        seed: physics seed.
        setpoint_input: thrust (PX4) or climb rate (Bebop-like) for every vehicle without its own config.
        params: PX4 parameter overrides applied to every vehicle, e.g. (("COM_OBL_RC_ACT", 4.0),).
        vehicle_configs: per-instance configs (overrides ``setpoint_input``/``params`` for those).
        start_positions_m: spawn position of each instance [m; world ENU], as PX4's multi-vehicle
            SITL takes one pose per instance (PX4_GZ_MODEL_POSE); default: the two bar ends on the
            floor. With the physics world the two must be the bar's ends on the floor (z = 0,
            ``bar length`` apart): the bar is placed between them (replacing ``bar_centre_m`` and
            ``bar_yaw_rad``).
        local_frames: "spawn" (default, as PX4): each vehicle's local frame has its origin where
            that vehicle spawned, so side by side both report a local position near 0; "shared":
            every estimator on the world (mocap) origin, as with external vision alone.
        reference_lat_deg, reference_lon_deg, reference_alt_m: geodetic position of the world
            origin (the room's reference; PX4 SITL's default home): GPS_GLOBAL_ORIGIN,
            HOME_POSITION and GLOBAL_POSITION_INT are projected from it.
        duration_s: stop ``serve`` after this much simulated time (None: run until cancelled).
        signing_key_file: MAVLink 2 signing of every link with this key file (``sitl/px4/signing.py``;
            the ground station's format); None: no signing.
    """

    vehicles: int = number(2, ge=1, le=16)
    host: str = "127.0.0.1"
    remote_host: str = "127.0.0.1"
    api_bind_base_port: int = 14580
    api_remote_base_port: int = 14540
    gcs_bind_base_port: int = 18570
    gcs_remote_port: int = 14550
    gcs_link: bool = True
    speed: float = positive(1.0)
    lockstep: bool = False
    control_period_s: float = positive(0.01)
    lockstep_period_s: float | None = number(None, gt=0.0, optional=True)
    lockstep_timeout_s: float = positive(0.2)
    no_payload: bool = False
    physics: str = "auto"
    world_params: Any = None
    bar_centre_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bar_yaw_rad: float = 0.0
    room: Any = None
    seed: int = 0
    setpoint_input: SetpointInput = SetpointInput.THRUST
    climb_rate_max_m_s: float = positive(1.0)
    params: tuple[tuple[str, float], ...] = ()
    vehicle_configs: tuple[VehicleConfig, ...] = ()
    start_positions_m: tuple[tuple[float, float, float], ...] | None = None
    local_frames: str = "spawn"
    reference_lat_deg: float = number(47.397742, ge=-89.0, le=89.0)
    reference_lon_deg: float = number(8.545594, ge=-180.0, le=180.0)
    reference_alt_m: float = number(488.0, ge=-500.0, le=9000.0)
    duration_s: float | None = number(None, ge=0.0, optional=True)
    signing_key_file: str | None = None

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.physics not in ("auto", "world", "point_mass"):
            raise ValueError("physics: one of auto, world, point_mass")
        for port in (self.api_bind_base_port, self.api_remote_base_port, self.gcs_bind_base_port, self.gcs_remote_port):
            if not 1 <= port <= 65535 - self.vehicles:
                raise ValueError("ports: out of range")
        if self.local_frames not in LOCAL_FRAMES:
            raise ValueError(f"local_frames: one of {', '.join(LOCAL_FRAMES)}, got {self.local_frames!r}")
        if self.start_positions_m is not None:
            if len(self.start_positions_m) < self.vehicles:
                raise ValueError("start_positions_m: one position per vehicle")
            for p in self.start_positions_m:
                if len(p) != 3 or not all(isinstance(c, (int, float)) and math.isfinite(c) for c in p):
                    raise ValueError(f"start_positions_m: (x, y, z) finite numbers, got {p!r}")
        if len(self.vehicle_configs) > self.vehicles:
            raise ValueError("vehicle_configs: more configs than vehicles")

    def vehicle_config(self, i: int) -> VehicleConfig:
        """Instance i's config, with this simulator's local frames and geodetic reference."""
        if i < len(self.vehicle_configs):
            cfg = replace(self.vehicle_configs[i], instance=i)
        else:
            cfg = VehicleConfig(
                instance=i,
                setpoint_input=self.setpoint_input,
                climb_rate_max_m_s=self.climb_rate_max_m_s,
                params=self.params,
            )
        return replace(
            cfg,
            origin_at_spawn=self.local_frames == "spawn",
            home_lat_deg=self.reference_lat_deg,
            home_lon_deg=self.reference_lon_deg,
            home_alt_m=self.reference_alt_m,
        )


def bar_between(
    spawn: tuple[tuple[float, float, float], ...], bar_length_m: float
) -> tuple[tuple[float, float, float], float]:
    """Centre [m; ENU] and yaw [rad] of the bar whose ends are the two spawn positions; ValueError
    unless both are on the floor one bar length apart (within 1 cm)."""
    (x0, y0, z0), (x1, y1, z1) = spawn[0], spawn[1]
    d = math.hypot(x1 - x0, y1 - y0)
    if abs(z0) > 1e-9 or abs(z1) > 1e-9 or abs(d - bar_length_m) > 0.01:
        raise ValueError(
            f"start_positions_m: with the bar the two vehicles spawn at its ends on the floor (z = 0, "
            f"{bar_length_m:g} m apart), got {d:.3f} m apart at z = {z0:g}, {z1:g}"
        )
    return (0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0), math.atan2(y1 - y0, x1 - x0)


def make_backend(options: SitlOptions) -> PhysicsBackend:
    if options.physics in ("auto", "world"):
        if options.vehicles > 2:
            raise ValueError("vehicles: the physics world has two vehicles (use physics=point_mass for more)")
        centre, yaw = options.bar_centre_m, options.bar_yaw_rad
        if options.start_positions_m is not None:
            length = default_world_params(options.setpoint_input.value).bar.length_m
            if options.world_params is not None:
                length = options.world_params.bar.length_m
            centre, yaw = bar_between(options.start_positions_m, length)
        return make_world_backend(
            seed=options.seed,
            no_payload=options.no_payload,
            world_params=options.world_params,
            kind=options.setpoint_input.value,
            bar_centre_m=centre,
            bar_yaw_rad=yaw,
            room=options.room,
        )
    starts = options.start_positions_m
    if starts is None:
        if options.vehicles <= 2:
            starts = DEFAULT_START_POSITIONS_M[: options.vehicles]
        else:
            starts = tuple((1.5 * i, 0.0, 0.0) for i in range(options.vehicles))
    return PointMassBackend(starts[: options.vehicles])


def vehicle_configs_for(options: SitlOptions, backend: PhysicsBackend) -> list[VehicleConfig]:
    """Per-vehicle configs; with the physics world, the airframe decides the autopilot's input."""
    world_params = getattr(getattr(backend, "world", None), "params", None)
    configs = []
    for i in range(options.vehicles):
        cfg = options.vehicle_config(i)
        if world_params is not None:
            lim = vehicle_limits_from_world(world_params, i)
            kind = SetpointInput(lim["setpoint_input"])
            if i < len(options.vehicle_configs) and cfg.setpoint_input is not kind:
                raise ValueError(
                    f"vehicle_configs[{i}].setpoint_input: {cfg.setpoint_input.value} but the "
                    f"physics vehicle {i} has a {kind.value} autopilot"
                )
            cfg = replace(
                cfg,
                setpoint_input=kind,
                climb_rate_max_m_s=lim["climb_rate_max_m_s"],
                max_tilt_deg=lim["max_tilt_deg"],
                params=(("MPC_THR_HOVER", round(lim["hover_thrust"], 4)),) + tuple(cfg.params),
            )
        configs.append(cfg)
    return configs


class SitlServer:
    """The physics plus one :class:`Px4Vehicle` and its UDP links per vehicle."""

    def __init__(
        self,
        options: SitlOptions = SitlOptions(),
        backend: PhysicsBackend | None = None,
        *,
        on_tick: Callable[[SitlServer], None] | None = None,
    ) -> None:
        """``on_tick(server)`` runs after every control period (e.g. to publish mocap of
        ``server.backend.world.snapshot()`` on a NatNet server); its exceptions are logged."""
        self.options = options
        self.on_tick = on_tick
        self.backend = backend if backend is not None else make_backend(options)
        if self.backend.n_vehicles < options.vehicles:
            raise ValueError("backend has fewer vehicles than options.vehicles")
        n = options.vehicles
        t0 = self.backend.t_s
        self.vehicles = [Px4Vehicle(cfg, boot_s=t0) for cfg in vehicle_configs_for(options, self.backend)]
        self.crash_reported = False
        self.links: list[dict[Link, MavlinkUdpEndpoint]] = [{} for _ in range(n)]
        self._steps_per_tick = max(1, int(round(options.control_period_s / self.backend.dt_s)))
        period = options.lockstep_period_s or options.control_period_s
        self._ticks_per_advance = max(1, int(round(period / options.control_period_s)))
        self._fresh = [False] * n
        self._last_sp_wall = [-math.inf] * n
        self._setpoint_event = asyncio.Event()
        self._stopped = asyncio.Event()
        self._task: asyncio.Task[None] | None = None
        self.ticks = 0
        self.lockstep_advances = 0
        self.link_faults = LinkFaults(n, seed=options.seed + 7)
        """Injected link faults (loss, latency, silence) on the simulated clock (sitl.px4.link_faults)."""
        self._held: list[tuple[float, int, int, Link | None, Any]] = []  # delayed messages (heap)
        self._held_seq = itertools.count()

    # ------------------------------------------------------------------ lifecycle
    async def start(self) -> None:
        o = self.options
        signing = VehicleSigning(o.signing_key_file) if o.signing_key_file else None  # SigningError: one line
        try:
            for i, v in enumerate(self.vehicles):
                self.links[i][Link.API] = await open_endpoint(
                    f"vehicle{i}/api",
                    v.sysid,
                    v.compid,
                    (o.host, o.api_bind_base_port + i),
                    (o.remote_host, o.api_remote_base_port + i),
                    self._handler(i, Link.API),
                    signing,
                )
                if o.gcs_link:
                    self.links[i][Link.GCS] = await open_endpoint(
                        f"vehicle{i}/gcs",
                        v.sysid,
                        v.compid,
                        (o.host, o.gcs_bind_base_port + i),
                        (o.remote_host, o.gcs_remote_port),
                        self._handler(i, Link.GCS),
                        signing,
                    )
        except OSError:
            self.close()
            raise
        self._sync_truth_and_tick()
        self._task = asyncio.create_task(self._run(), name="px4-sitl")

    def close(self) -> None:
        if self._task is not None:
            self._task.cancel()
        for links in self.links:
            for ep in links.values():
                ep.close()

    async def stop(self) -> None:
        self.close()
        if self._task is not None:
            try:
                await self._task
            except (asyncio.CancelledError, Exception):
                pass
            self._task = None

    async def __aenter__(self) -> SitlServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    async def wait_closed(self) -> None:
        if self._task is not None:
            await self._task

    # ------------------------------------------------------------------ messages
    def _handler(self, i: int, link: Link) -> Callable[[MavMessage], None]:
        vehicle = self.vehicles[i]

        def on_message(msg: MavMessage) -> None:
            if self.link_faults.active:
                now = self.backend.t_s
                due = self.link_faults.admit(i, UPLINK, now)
                if due is None or due > now:
                    if _is_setpoint(msg):  # lockstep follows the ground station's cycle, not the fault
                        self._fresh[i] = True
                        self._last_sp_wall[i] = time.monotonic()
                        self._setpoint_event.set()
                    if due is not None:
                        heapq.heappush(self._held, (due, next(self._held_seq), i, link, msg))
                    return
            before = vehicle.counters["setpoints_in"]
            outs = vehicle.handle_message(msg, self.backend.t_s, link)
            self._send(i, outs)
            if vehicle.counters["setpoints_in"] != before:
                self._fresh[i] = True
                self._last_sp_wall[i] = time.monotonic()
                self._setpoint_event.set()

        return on_message

    def _send(self, i: int, outs: Iterable[Outgoing], deferred: list[tuple[Any, Any]] | None = None) -> None:
        """Send (or hold, under a link latency fault) vehicle ``i``'s messages; with ``deferred``,
        admitted messages are appended to it (endpoint, message) for the caller to send later."""
        links = self.links[i]
        faults = self.link_faults
        for out in outs:
            if faults.active:
                now = self.backend.t_s
                due = faults.admit(i, DOWNLINK, now)
                if due is None:
                    continue
                if due > now:
                    heapq.heappush(self._held, (due, next(self._held_seq), i, None, out))
                    continue
            ep = links.get(out.link)
            if ep is not None:
                if deferred is None:
                    ep.send(out.msg)
                else:
                    deferred.append((ep, out.msg))

    # ------------------------------------------------------------------ clock
    def _sync_truth_and_tick(self, deferred: list[tuple[Any, Any]] | None = None) -> None:
        snap = self.backend.snapshot()
        wall = time.monotonic()
        for i, v in enumerate(self.vehicles):
            v.update_truth(snap.vehicles[i])
            self._send(i, v.tick(snap.t_s, wall), deferred)

    def _advance(self) -> None:
        """One control period: apply setpoints, step the physics, tick every vehicle."""
        for i, v in enumerate(self.vehicles):
            try:
                self.backend.set_setpoint(i, v.setpoint)
            except ValueError:  # a setpoint the physics refuses: keep the previous one
                log.exception("vehicle %d: setpoint refused by the physics", i)
        self.backend.step(self._steps_per_tick)
        self.ticks += 1
        crash = getattr(self.backend, "crash", None)
        if crash is not None and not self.crash_reported:
            self.crash_reported = True
            log.warning("physics crash: %s", getattr(crash, "reason", crash))
            for v in self.vehicles:
                v.notify(2, f"SIM CRASH: {getattr(crash, 'reason', crash)}"[:50])
        for v in self.vehicles:
            for severity, text in v.battery.take_warnings():
                v.notify(severity, text)
        # In lockstep the ground station's next cycle waits for the motion-capture frame that
        # on_tick publishes: the period's telemetry (decided and admitted now, as always) is sent
        # after that frame, so that packing and sending it, and decoding it on the other side,
        # are not on the loop's critical path.
        deferred: list[tuple[Any, Any]] | None = [] if self.options.lockstep else None
        self._sync_truth_and_tick(deferred)
        if self._held:
            self._release_held()
        if self.on_tick is not None:
            try:
                self.on_tick(self)
            except Exception:
                log.exception("on_tick failed")
        for ep, msg in deferred or ():
            ep.send(msg)

    def _release_held(self) -> None:
        """Deliver the messages a link latency held whose time has come (inbound to the vehicle,
        outbound to its link)."""
        now = self.backend.t_s
        while self._held and self._held[0][0] <= now + 1e-9:
            _, _, i, link, item = heapq.heappop(self._held)
            if link is None:
                ep = self.links[i].get(item.link)
                if ep is not None:
                    ep.send(item.msg)
                continue
            vehicle = self.vehicles[i]
            before = vehicle.counters["setpoints_in"]
            self._send(i, vehicle.handle_message(item, now, link))
            if vehicle.counters["setpoints_in"] != before:
                self._fresh[i] = True
                self._last_sp_wall[i] = time.monotonic()
                self._setpoint_event.set()

    def lockstep_group(self) -> list[int]:
        """Vehicles currently in lockstep (see the module docstring)."""
        if not self.options.lockstep:
            return []
        now = time.monotonic()
        return [
            i
            for i, v in enumerate(self.vehicles)
            if v.armed
            and v.nav_mode is FlightMode.OFFBOARD
            and now - self._last_sp_wall[i] < self.options.lockstep_timeout_s
        ]

    async def _run(self) -> None:
        o = self.options
        period_wall = o.control_period_s / o.speed
        next_wall = time.monotonic() + period_wall
        last_advance_wall = time.monotonic()
        t_end = None if o.duration_s is None else self.backend.t_s + o.duration_s
        while t_end is None or self.backend.t_s < t_end - 1e-9:
            group = self.lockstep_group()
            if group:
                if not all(self._fresh[i] for i in group):
                    self._setpoint_event.clear()
                    remaining = o.lockstep_timeout_s - (time.monotonic() - last_advance_wall)
                    if remaining > 0:
                        try:
                            await asyncio.wait_for(self._setpoint_event.wait(), remaining)
                        except TimeoutError:
                            pass
                        continue
                for i in range(len(self._fresh)):
                    self._fresh[i] = False
                for _ in range(self._ticks_per_advance):
                    self._advance()
                self.lockstep_advances += 1
                last_advance_wall = time.monotonic()
                next_wall = last_advance_wall + period_wall
                await asyncio.sleep(0)  # let the datagrams in
                continue
            now = time.monotonic()
            # Behind schedule (a busy machine) the loop still rests a quarter of a period between
            # ticks: an event-loop pass reads one datagram per socket, so ticks back to back would
            # let the commands and a client sharing the loop (its telemetry piling up in the
            # socket buffers, a COMMAND_ACK seconds late) starve; the clock then runs slower
            # than ``speed``, as it must when the machine cannot keep up.
            await asyncio.sleep(max(next_wall - now, MIN_REST_PERIODS * period_wall))
            now = time.monotonic()
            if now - next_wall > 0.25:  # far behind (machine busy): do not burst to catch up
                next_wall = now
            self._advance()
            last_advance_wall = now
            next_wall += period_wall


async def serve(
    options: SitlOptions = SitlOptions(),
    backend: PhysicsBackend | None = None,
    *,
    on_tick: Callable[[SitlServer], None] | None = None,
) -> None:
    """Run the simulator until cancelled or for ``options.duration_s`` of simulated time."""
    server = SitlServer(options, backend, on_tick=on_tick)
    await server.start()
    log.info(
        "PX4 SITL: %d vehicle(s), physics %s, %s",
        options.vehicles,
        type(server.backend).__name__,
        "lockstep" if options.lockstep else f"{options.speed:g}x real time",
    )
    try:
        await server.wait_closed()
    finally:
        await server.stop()


def run_sitl(
    options: SitlOptions | None = None,
    *,
    backend: PhysicsBackend | None = None,
    on_tick: Callable[[SitlServer], None] | None = None,
    **overrides: Any,
) -> None:
    """Blocking wrapper of :func:`serve`; keyword overrides are SitlOptions fields."""
    opts = replace(options or SitlOptions(), **overrides)
    try:
        asyncio.run(serve(opts, backend, on_tick=on_tick))
    except KeyboardInterrupt:
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sitl.px4``: the simulator without the project CLI (defaults: PX4 SITL's ports)."""
    ap = argparse.ArgumentParser(prog="python -m sitl.px4", description=__doc__.split("\n\n")[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--speed", type=float, default=1.0, help="real-time factor (default 1)")
    g.add_argument("--lockstep", action="store_true", help="advance with the ground station's setpoints")
    ap.add_argument(
        "--lockstep-period",
        type=float,
        default=None,
        metavar="S",
        help="simulated time per lockstep advance (default: the control period, 0.01 s)",
    )
    ap.add_argument("--no-payload", action="store_true", help="fly the vehicles without the bar")
    ap.add_argument("--vehicles", type=int, default=2)
    ap.add_argument("--host", default="127.0.0.1", help="bind address (0.0.0.0 for other machines)")
    ap.add_argument("--remote-host", default="127.0.0.1", help="where to send before a client speaks")
    ap.add_argument("--api-port", type=int, default=14580, help="API link of instance i binds this + i")
    ap.add_argument("--api-remote-port", type=int, default=14540, help="... and sends to this + i")
    ap.add_argument("--gcs-port", type=int, default=18570, help="GCS link of instance i binds this + i")
    ap.add_argument("--gcs-remote-port", type=int, default=14550, help="... and sends to this")
    ap.add_argument("--no-gcs-link", action="store_true")
    ap.add_argument("--physics", choices=("world", "point_mass"), default="world")
    ap.add_argument(
        "--climb-rate", action="store_true", help="Bebop-like vehicles: SET_ATTITUDE_TARGET thrust carries a climb rate"
    )
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="PX4 parameter override")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--frames",
        choices=LOCAL_FRAMES,
        default="spawn",
        help="local frames: each vehicle's origin at its spawn point (PX4, default) or one shared frame",
    )
    ap.add_argument("--duration", type=float, default=None, help="stop after this simulated time [s]")
    ap.add_argument("--signing-key", default=None, metavar="FILE", help="MAVLink 2 signing key file (mode 0600)")
    ap.add_argument("-v", "--verbose", action="store_true")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO if a.verbose else logging.WARNING)
    params = []
    for item in a.param:
        name, _, value = item.partition("=")
        try:
            params.append((name.strip(), float(value)))
        except ValueError:
            ap.error(f"--param {item}: expected NAME=NUMBER")
    try:
        opts = SitlOptions(
            vehicles=a.vehicles,
            host=a.host,
            remote_host=a.remote_host,
            api_bind_base_port=a.api_port,
            api_remote_base_port=a.api_remote_port,
            gcs_bind_base_port=a.gcs_port,
            gcs_remote_port=a.gcs_remote_port,
            gcs_link=not a.no_gcs_link,
            speed=a.speed,
            lockstep=a.lockstep,
            lockstep_period_s=a.lockstep_period,
            no_payload=a.no_payload,
            physics=a.physics,
            seed=a.seed,
            local_frames=a.frames,
            params=tuple(params),
            duration_s=a.duration,
            signing_key_file=a.signing_key,
            setpoint_input=SetpointInput.CLIMB_RATE if a.climb_rate else SetpointInput.THRUST,
        )
        run_sitl(opts)
    except (ValueError, RuntimeError, OSError) as exc:
        ap.exit(2, f"error: {exc}\n")
    return 0
