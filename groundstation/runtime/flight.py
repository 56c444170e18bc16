"""``groundstation fly``: the live ground station for two PX4 OFFBOARD vehicles carrying a bar.

The flight sequence for the pair (px4-mavlink.md):

1. connect both links (heartbeats from the configured system ids, never the first one heard);
2. pre-flight checks: the mission (limits; simulation-only events refused), both links alive,
   distinct ids, PX4 autopilots, fresh states from the chosen source, both vehicles on the ground
   and as far apart as the bar is long; ``--dry-run`` stops here;
3. stream idle setpoints (proof of life), switch both to OFFBOARD, arm both;
4. fly the flight plan (take-off, lift with cables going from slack to taut, the mission, hold,
   set-down, landing) with the pure control core, one cycle per new measurement (at most at the
   configured rate, at least at that rate with the latest measurement as keep-alive);
5. on touchdown, disarm both.

The operator's keys (``space`` pause/resume, ``l`` land, ``q`` end the mission, ``k`` kill; see
:mod:`groundstation.runtime.keys`) arrive through an :class:`OperatorInbox`: pause, resume, land
and quit change the flight plan at the next cycle (:meth:`ControlCycle.request`; the ground
station keeps flying both vehicles, also down to the floor); kill disarms both at once, in the air.

Anything unexpected in flight (a link lost, a vehicle leaving OFFBOARD, stale measurements, a
non-finite input, Ctrl-C) lands both vehicles with AUTO.LAND. The flight log is written as the
flight goes and closed whatever happens.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from groundstation.config import PairConfig, plain_data
from groundstation.core.controller import FormationController
from groundstation.core.quaternion import euler_from_quat
from groundstation.core.types import NonFiniteInputError, VehicleCommand, VehicleState
from groundstation.cycle import (
    ControlCycle,
    CycleResult,
    CycleSchedule,
    CycleSnapshot,
    OperatorInbox,
    VehicleSnapshot,
    cycle_snapshot,
)
from groundstation.link.connection import MavConnection
from groundstation.link.errors import CommandError, LinkError, SetpointError, VehicleTimeout
from groundstation.link.px4 import LandedState
from groundstation.link.vehicle import VehicleLink, VehicleLinkConfig, VehicleTimeBase
from groundstation.log.flightlog import FlightLog
from groundstation.log.records import BodyRecord, control_columns, control_row, plan_record
from groundstation.mission import Pose
from groundstation.mission.flightplan import ActionOutcome, FlightPlan, OperatorAction, Phase
from groundstation.runtime.latency import HorizonUpdate, LatencyFollower
from groundstation.runtime.loopstats import LoopStats
from groundstation.runtime.mocap_open import open_mocap
from groundstation.runtime.options import FlightAborted, FlightReport, FlyOptions, SinkFactory
from groundstation.runtime.preflight import PreflightCheck, preflight_checks
from groundstation.runtime.sources import OdometrySource, StateSource

__all__ = [  # with what options.py, preflight.py and cycle.py define, as before they were split off
    "CycleSnapshot",
    "FlightAborted",
    "FlightReport",
    "FlyOptions",
    "LiveFlight",
    "PreflightCheck",
    "SinkFactory",
    "VehicleSnapshot",
    "fly",
]


class LiveFlight:
    """One live flight of the pair; see the module docstring. Use :func:`fly`."""

    def __init__(
        self,
        options: FlyOptions,
        *,
        on_message: Callable[[str], None] | None = None,
        on_cycle: Callable[[CycleSnapshot], None] | None = None,
        inbox: OperatorInbox | None = None,
        sink_factories: Sequence[SinkFactory] = (),
    ) -> None:
        self.options = options
        self.sink_factories = tuple(sink_factories)
        self.inbox = inbox if inbox is not None else OperatorInbox()
        self.killed = False
        self.setup = options.setup
        self.mission = options.setup.require_mission()
        self.cfg: PairConfig = options.setup.pair  # resolved: the mission's geometry, the flight's models
        self.on_message = on_message or (lambda text: None)
        self.on_cycle = on_cycle
        self.rate_hz = self.cfg.control_rate_hz
        self.controller = FormationController(self.setup.controller, self.setup.vehicle_models, self.setup.geometry)
        self.links: tuple[VehicleLink, VehicleLink] | None = None
        self.connections: list[MavConnection] = []
        self.source: StateSource | None = None
        self.log: FlightLog | None = None
        self.plan: FlightPlan | None = None
        self.cycle: ControlCycle | None = None
        self.cycles = 0
        self._schedule = CycleSchedule(1.0 / self.rate_hz, every_measurement=options.vehicle_clock)
        self._last_commands: tuple[VehicleCommand, VehicleCommand] | None = None
        self._loop_times: deque[float] = deque(maxlen=50)  # wall times of the last sends (rate, keep-alive)
        self._log_opened = time.monotonic()
        self.stats = LoopStats(
            self._schedule.period_s, latency_from="wake-up" if options.vehicle_clock else "measurement"
        )
        self._pending: list[OperatorAction] = []
        self._operator_log: list[dict[str, Any]] = []
        # the loop latency, measured on the ground station's clock; the delay compensation follows it
        self.latency = LatencyFollower(self.setup.preset, self.setup.loop_latency_s, measure=not options.vehicle_clock)
        self._latency_log: list[dict[str, Any]] = []

    # -- messages ----------------------------------------------------------------------------

    def say(self, text: str) -> None:
        """Tell the operator, and log it at the plan time (negative before take-off: wall seconds)."""
        self.on_message(text)
        if self.log is not None:
            if (
                self.cycle is not None
                and self.cycle.clock_origin_s is not None
                and math.isfinite(self._schedule.last_t_s)
            ):
                t = self.cycle.plan_time_s(self._schedule.last_t_s)
            else:
                t = time.monotonic() - self._log_opened
            self.log.event(t, text)

    # -- connection and checks ---------------------------------------------------------------

    def _statustext_handler(self, name: str) -> Callable[[Any], None]:
        return lambda status: self.say(f"{name}: {status}")

    def _link_change_handler(self, name: str) -> Callable[[bool], None]:
        return lambda up: self.say(f"{name}: link {'up' if up else 'LOST'}")

    async def connect(self) -> None:
        opts = self.options
        by_url: dict[str, MavConnection] = {}
        for url in opts.vehicle_urls:
            if url not in by_url:
                try:
                    by_url[url] = await MavConnection.open(url)
                except (LinkError, OSError, ValueError) as exc:
                    who = ", ".join(
                        f"{v.name} (sysid {v.sysid})" for v, u in zip(self.cfg.vehicles, opts.vehicle_urls) if u == url
                    )
                    raise FlightAborted(f"{who}: cannot open link {url}: {exc}") from exc
                # Known at once, so that close() also closes the links opened before one that fails.
                self.connections.append(by_url[url])
        time_base = VehicleTimeBase.VEHICLE if opts.vehicle_clock else VehicleTimeBase.GROUND
        links = []
        for i, vc in enumerate(self.cfg.vehicles):
            lc = VehicleLinkConfig(system_id=vc.sysid, name=vc.name, time_base=time_base)
            links.append(
                VehicleLink(
                    by_url[opts.vehicle_urls[i]],
                    lc,
                    on_statustext=self._statustext_handler(vc.name),
                    on_connection_change=self._link_change_handler(vc.name),
                )
            )
        self.links = (links[0], links[1])
        results = await asyncio.gather(
            *(link.wait_connected(opts.connect_timeout_s) for link in self.links), return_exceptions=True
        )
        problems = [
            f"{self.cfg.vehicles[i].name} (sysid {self.cfg.vehicles[i].sysid}) on {opts.vehicle_urls[i]}: "
            f"no heartbeat within {opts.connect_timeout_s:g} s{_heard_hint(self.links[i])}"
            for i, r in enumerate(results)
            if isinstance(r, BaseException)
        ]
        if problems:
            raise FlightAborted("; ".join(problems))
        self.say("both vehicles connected")
        # One state message per control cycle: the loop runs on new measurements (and a lockstep
        # simulator advances on our setpoints). Best effort: PX4 may refuse.
        for link in self.links:
            with contextlib.suppress(CommandError, LinkError, asyncio.TimeoutError):
                await link.set_message_interval("ODOMETRY", self.rate_hz)
        if opts.mocap is None:
            self.source = OdometrySource(self.links)
        else:
            self.source = await open_mocap(opts.mocap, self.links, self.cfg, server_clock=opts.vehicle_clock)
        deadline = time.monotonic() + opts.connect_timeout_s
        while any(s is None for s in self.source.states()):
            if time.monotonic() > deadline:
                missing = [self.cfg.vehicles[i].name for i, s in enumerate(self.source.states()) if s is None]
                raise FlightAborted(
                    f"no state from {self.source.description} for {', '.join(missing)} "
                    f"within {opts.connect_timeout_s:g} s"
                )
            await asyncio.sleep(0.05)

    def preflight(self) -> list[PreflightCheck]:
        """Run the pre-flight checks (:func:`groundstation.runtime.preflight.preflight_checks`)."""
        assert self.links is not None and self.source is not None
        return preflight_checks(self.setup, self.links, self.source, real_flight=not self.options.simulator_events)

    def _bar_start(self) -> Pose:
        assert self.source is not None
        p0, p1 = (np.asarray(s.pos_m, dtype=float) for s in self.source.states() if s is not None)
        mid = 0.5 * (p0 + p1)
        yaw = math.atan2(p1[1] - p0[1], p1[0] - p0[0])
        return Pose((float(mid[0]), float(mid[1]), 0.0), yaw, 0.0)

    # -- flight ------------------------------------------------------------------------------

    def _idle_commands(self, t_s: float) -> tuple[VehicleCommand, VehicleCommand]:
        cmds = []
        for v in self.cfg.vehicles:
            yaw = math.radians(v.model.yaw_deg)
            if v.model.autopilot.value == "thrust":
                cmds.append(VehicleCommand(t_s, 0.0, 0.0, yaw, thrust=0.0))
            else:
                cmds.append(VehicleCommand(t_s, 0.0, 0.0, yaw, climb_rate_m_s=-0.2))
        return (cmds[0], cmds[1])

    def _send(self, cmds: tuple[VehicleCommand, VehicleCommand]) -> None:
        assert self.links is not None
        for i, link in enumerate(self.links):
            link.send_attitude_setpoint(cmds[i], self.cfg.vehicles[i].model.autopilot)

    async def _stream_idle(self, duration_s: float) -> None:
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            self._send(self._idle_commands(0.0))
            await asyncio.sleep(1.0 / self.rate_hz)

    async def start(self) -> None:
        """Idle stream, OFFBOARD, arm (both, or neither)."""
        assert self.links is not None
        stream = asyncio.get_running_loop().create_task(self._stream_idle(1e9))
        try:
            await asyncio.sleep(self.options.idle_stream_s)
            try:
                await asyncio.gather(*(link.set_mode("OFFBOARD") for link in self.links))
                self.say("both in OFFBOARD")
                await asyncio.gather(*(link.arm() for link in self.links))
                self.say("both armed")
            except (CommandError, VehicleTimeout, LinkError) as exc:
                await asyncio.gather(*(link.disarm(confirm=False) for link in self.links), return_exceptions=True)
                raise FlightAborted(f"could not start: {exc}") from exc
        finally:
            stream.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await stream

    def _problem(self) -> str | None:
        """A reason to land now, or None."""
        assert self.links is not None and self.source is not None
        for link in self.links:
            if not link.connected:
                return f"{link.who}: link lost"
            if link.mode is not None and link.mode != "OFFBOARD":
                return f"{link.who}: left OFFBOARD (now {link.mode})"
            if link.armed is False:
                return f"{link.who}: disarmed in flight"
        age = self.source.age_s()
        if age > self.options.state_timeout_s:
            return f"{self.source.description}: no fresh measurement for {age:.2f} s"
        return None

    async def run(self) -> str | None:
        """The control loop; returns None after a touchdown, or the reason for a failsafe landing."""
        assert self.links is not None and self.source is not None
        opts = self.options
        self.plan = self.setup.flight_plan(bar_start=self._bar_start())
        if self.log is not None:
            self.log.write_file("plan.json", plan_record(self.plan))
        self.cycle = cycle = ControlCycle(self.controller, self.plan)  # the plan clock starts at the first measurement
        schedule = self._schedule
        period = schedule.period_s
        keep_alive_s = max(2.0 * period, 0.05)
        source = self.source
        landed_since: float | None = None
        while True:
            with contextlib.suppress(asyncio.TimeoutError):
                await asyncio.wait_for(source.updated.wait(), timeout=period)
            source.updated.clear()
            woke = time.monotonic()
            self._pending += self.inbox.drain()
            if OperatorAction.KILL in self._pending:
                self._operator(
                    cycle.request(OperatorAction.KILL, self._schedule.last_t_s)
                    if math.isfinite(self._schedule.last_t_s)
                    else None
                )
                self.killed = True
                return "operator kill"
            problem = self._problem()
            if problem is not None:
                return problem
            s0, s1 = source.states()
            if s0 is None or s1 is None:
                continue
            t_meas = min(s0.t_s, s1.t_s)
            if not schedule.due(t_meas):
                if self._last_commands is not None and time.monotonic() - self._loop_times[-1] > keep_alive_s:
                    self._send(self._last_commands)  # proof of life while measurements are late
                    self._loop_times.append(time.monotonic())
                    self.stats.keep_alive()
                continue
            states = (s0, s1)
            for action in self._pending:
                self._operator(cycle.request(action, t_meas))
            self._pending.clear()
            try:
                result = cycle.step(states)
                self._send(result.output.commands)
            except (NonFiniteInputError, SetpointError) as exc:
                return f"control: {exc}"
            sent = time.monotonic()
            # Measurements on the ground station's clock: from the newest one to the send; a lockstep
            # simulator's clock is not the wall clock: from the loop's wake-up.
            self.stats.cycle(sent, sent - woke if opts.vehicle_clock else sent - max(s0.t_s, s1.t_s))
            update = self.latency.cycle(t_meas, sent, tuple(link.timesync.rtt_median_s for link in self.links))
            if update is not None:
                self._follow_latency(update, t_meas)
            schedule.done(t_meas)
            self._last_commands = result.output.commands
            self._loop_times.append(time.monotonic())
            self.cycles = cycle.cycles
            self._record(result, states)
            if result.plan.phase is Phase.LANDED:
                if result.touched_down:
                    return await self._settle()
                if landed_since is None:
                    landed_since = time.monotonic()
                elif time.monotonic() - landed_since > opts.landing_timeout_s:
                    return f"no touchdown within {opts.landing_timeout_s:g} s after the plan ended"

    def _follow_latency(self, update: HorizonUpdate, t_meas: float) -> None:
        """The controller derived for the measured latency, from the next cycle on (same state);
        ``latency.json`` in the log says from which cycle (what a replay needs)."""
        try:
            self.controller = FormationController(update.params, self.setup.vehicle_models, self.setup.geometry)
        except ValueError as exc:
            self.say(f"latency: {self.latency.estimator.describe()}; kept the delay compensation ({exc})")
            return
        self.say(f"latency: {self.latency.estimator.describe()}; {update.describe()}")
        if self.cycle is not None:
            self.cycle.controller = self.controller
            if self.log is not None:
                t = self.cycle.plan_time_s(t_meas)
                self._latency_log.append(update.record(self.cycle.cycles, t, plain_data(update.params)))
                self.log.write_file("latency.json", json.dumps(self._latency_log, indent=1) + "\n")

    async def _settle(self, timeout_s: float = 5.0) -> str | None:
        """After touchdown: idle setpoints (motors to minimum) until both autopilots say landed."""
        assert self.links is not None
        self.say("touchdown: motors to idle")
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._send(self._idle_commands(self._schedule.last_t_s))
            if all(link.landed_state == LandedState.ON_GROUND for link in self.links):
                return None
            await asyncio.sleep(1.0 / self.rate_hz)
        not_landed = [link.who for link in self.links if link.landed_state != LandedState.ON_GROUND]
        self.say(f"{', '.join(not_landed)}: autopilot does not report landed after touchdown; disarming anyway")
        return None

    def _record(self, result: CycleResult, states: tuple[VehicleState, VehicleState]) -> None:
        ps, out = result.plan, result.output
        payload = self.source.payload() if self.source is not None else None
        if self.log is not None:
            vehicles = (_body_record(states[0]), _body_record(states[1]))
            self.log.append(control_row(ps, out.telemetry, out.commands, vehicles, payload, measured=states))
        if self.on_cycle is not None and self.links is not None:
            times = list(self._loop_times)
            rate = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 and times[-1] > times[0] else 0.0
            links = self.links
            snapshots = tuple(
                VehicleSnapshot(
                    self.cfg.vehicles[i].name,
                    links[i].mode,
                    links[i].armed,
                    links[i].heartbeat_age_s,
                    np.array(states[i].pos_m),
                    out.commands[i],
                )
                for i in range(2)
            )
            self.on_cycle(
                cycle_snapshot(
                    result,
                    (snapshots[0], snapshots[1]),
                    theta_names=self.controller.theta_names,
                    payload_pos_m=payload.pos_m if payload is not None else None,
                    cycles=self.cycles,
                    loop_rate_hz=rate,
                    paused=self.cycle.paused if self.cycle is not None else False,
                    latency_ms=self.stats.recent_max_ms,
                    late_cycles=self.stats.late,
                )
            )

    def request(self, action: OperatorAction) -> None:
        """An operator's action (from any task or thread): pause, resume, land and quit at the next
        control cycle, kill at once."""
        self.inbox.put(action)

    def _operator(self, outcome: ActionOutcome | None) -> None:
        """Tell and log what an operator's action did (None: a kill before the first cycle)."""
        if outcome is None:
            self.say("operator: kill: motors off on both vehicles")
            return
        self.say(f"operator: {outcome.text}")
        self._operator_log.append(
            {
                "cycle": self.cycles,
                "t_s": outcome.t_s,
                "requested": outcome.requested.value,
                "action": outcome.action.value,
                "accepted": outcome.accepted,
            }
        )
        if self.log is not None:
            self.log.write_file("operator.json", json.dumps(self._operator_log, indent=1) + "\n")

    def log_loop_summary(self) -> None:
        """The loop's statistics as log events (``loop: ...``), at the end of a flight."""
        if self.stats.cycles == 0 or self.log is None:
            return
        for line in self.stats.summary().events():
            self.say(line)
        if self.latency.estimator.cycles:
            self.say(f"loop: {self.latency.estimator.describe()}")

    async def kill(self, attempts: int = 3) -> bool:
        """The operator's kill: force-disarm both (motors stop, in the air too); no more setpoints.
        True once both confirmed it."""
        assert self.links is not None
        self.say("KILL: disarming both vehicles now (motors off)")
        pending = list(self.links)
        problems: list[str] = []
        for _ in range(attempts):
            results = await asyncio.gather(*(link.disarm(force=True) for link in pending), return_exceptions=True)
            problems = [f"{link.who}: {r}" for link, r in zip(pending, results) if isinstance(r, BaseException)]
            pending = [link for link, r in zip(pending, results) if isinstance(r, BaseException)]
            if not pending:
                self.say("both disarmed (killed)")
                return True
        self.say(f"KILL not confirmed: {'; '.join(problems)}")
        return False

    async def failsafe(self, reason: str) -> None:
        """Land both vehicles (AUTO.LAND), stop streaming, wait for them to be down."""
        assert self.links is not None
        self.say(f"FAILSAFE: {reason} -> landing both vehicles")
        # Every vehicle, also one whose link is "lost": that only means we no longer hear it (a dead
        # downlink); it may still hear us, and AUTO.LAND beats its offboard-loss action (Hold by default).
        await asyncio.gather(
            *(link.set_mode("AUTO.LAND", confirm=False) for link in self.links), return_exceptions=True
        )
        deadline = time.monotonic() + self.options.landing_timeout_s
        while time.monotonic() < deadline:
            if all(
                link.landed_state == LandedState.ON_GROUND or link.armed is False or not link.connected
                for link in self.links
            ):
                break
            await asyncio.sleep(0.1)

    async def disarm(self, attempts: int = 3) -> bool:
        """Disarm both (retrying a refusal while the land detector settles); if a vehicle still
        refuses, hand it to AUTO.LAND, which disarms after landing. True if both are disarmed."""
        assert self.links is not None
        pending = list(self.links)
        for _ in range(attempts):
            results = await asyncio.gather(*(link.disarm() for link in pending), return_exceptions=True)
            pending = [link for link, r in zip(pending, results) if isinstance(r, BaseException)]
            if not pending:
                self.say("both disarmed")
                return True
            for link in pending:
                self._send_idle_to(link)
            await asyncio.sleep(0.5)
        for link in pending:
            self.say(f"{link.who}: still armed after {attempts} disarm attempts -> AUTO.LAND (disarms when landed)")
            with contextlib.suppress(CommandError, LinkError, VehicleTimeout):
                await link.set_mode("AUTO.LAND", confirm=False)
        return False

    def _send_idle_to(self, link: VehicleLink) -> None:
        assert self.links is not None
        i = self.links.index(link)
        link.send_attitude_setpoint(
            self._idle_commands(self._schedule.last_t_s)[i], self.cfg.vehicles[i].model.autopilot
        )

    async def close(self) -> None:
        if self.source is not None:
            await self.source.close()
        if self.links is not None:
            for link in self.links:
                await link.close()
        for conn in self.connections:
            await conn.close()
        if self.log is not None:
            self.log.close()

    def open_log(self) -> None:
        if self.options.log_dir is None:
            return
        columns = control_columns(self.controller.theta_names, truth=False)
        try:
            sinks = [make(columns) for make in self.sink_factories]
        except OSError as exc:
            raise FlightAborted(str(exc)) from exc
        self.log = FlightLog(self.options.log_dir, columns, geometry=self.setup.geometry, sinks=sinks)
        self._log_opened = time.monotonic() + self.options.idle_stream_s
        with contextlib.suppress(OSError):
            self.log.write_file("mission.yaml", Path(self.mission.source).read_text(encoding="utf-8"))
        self.log.write_file("config.yaml", yaml.safe_dump(plain_data(self.cfg), sort_keys=False))
        self.log.write_file("controller.yaml", yaml.safe_dump(plain_data(self.setup.controller), sort_keys=False))


def _heard_hint(link: VehicleLink) -> str:
    """What a silent vehicle's connection does hear: nothing (wrong port, vehicle off) or other
    system ids (wrong ``sysid`` in the config, or the other vehicle's URL)."""
    others = sorted(s for s in link.connection.heard_from() if s != link.config.system_id)
    return f" (this link hears sysid(s) {others})" if others else " (nothing heard on this link)"


def _body_record(s: VehicleState) -> BodyRecord:
    euler = euler_from_quat(s.quat_wxyz) if s.quat_wxyz is not None else (math.nan, math.nan, s.yaw_rad)
    return BodyRecord(s.pos_m, s.vel_m_s, euler)


async def fly(
    options: FlyOptions,
    *,
    on_message: Callable[[str], None] | None = None,
    on_cycle: Callable[[CycleSnapshot], None] | None = None,
    inbox: OperatorInbox | None = None,
    sink_factories: Sequence[SinkFactory] = (),
) -> FlightReport:
    """Run one live flight (or a dry run) and report how it ended. Never leaves a vehicle armed
    in the air without commands: every path after arming ends in a landing, a failsafe landing,
    or the operator's kill. ``inbox``: the operator's actions (the dashboard's keys);
    ``sink_factories``: further sinks of the flight log (``fly --foxglove``)."""
    flight = LiveFlight(options, on_message=on_message, on_cycle=on_cycle, inbox=inbox, sink_factories=sink_factories)
    report = FlightReport("aborted", log_dir=options.log_dir)
    armed = False
    try:
        await flight.connect()
        report.checks = flight.preflight()
        failed = [c for c in report.checks if not c.ok]
        if failed:
            report.reason = "pre-flight checks failed: " + "; ".join(c.text for c in failed)
            return report
        if options.dry_run:
            report.outcome = "checked"
            return report
        flight.open_log()
        await flight.start()
        armed = True
        reason = await flight.run()
        report.cycles = flight.cycles
        if flight.killed:
            confirmed = await flight.kill()
            report.outcome = "killed"
            report.reason = "operator kill: both disarmed" if confirmed else "operator kill: a vehicle did not confirm"
        elif reason is None:
            if await flight.disarm():
                report.outcome = "landed"
            else:
                report.outcome, report.reason = "failsafe", "a vehicle refused to disarm; handed to AUTO.LAND"
        else:
            await flight.failsafe(reason)
            report.outcome, report.reason = "failsafe", reason
        armed = False
        return report
    except FlightAborted as exc:
        report.reason = str(exc)
        if flight.log is not None:  # opened once the checks passed: say in it why nothing flew
            flight.say(f"ABORTED: {exc}")
        return report
    except (asyncio.CancelledError, KeyboardInterrupt):
        if armed and flight.links is not None:
            await asyncio.shield(flight.failsafe("operator interrupt"))
            report.outcome, report.reason = "failsafe", "operator interrupt"
        raise
    except Exception as exc:  # a bug must still land the vehicles
        if armed and flight.links is not None:
            await flight.failsafe(f"internal error: {exc!r}")
            report.outcome, report.reason = "failsafe", f"internal error: {exc!r}"
            return report
        raise
    finally:
        report.cycles = flight.cycles
        flight.log_loop_summary()
        await flight.close()
