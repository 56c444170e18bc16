"""``groundstation fly``: the live ground station for two PX4 OFFBOARD vehicles carrying a bar.

The flight sequence for the pair (px4-mavlink.md):

1. connect both links (heartbeats from the configured system ids, never the first one heard);
2. pre-flight checks: the mission (limits; simulation-only events refused), both links alive,
   distinct ids, PX4 autopilots, fresh states from the chosen source, both vehicles on the ground
   and as far apart as the bar is long; ``--dry-run`` stops here;
3. stream idle setpoints (proof of life), switch both to OFFBOARD, arm both;
4. fly the flight plan (take-off, lift with cables going from slack to taut, the mission, hold,
   set-down, landing) with the pure control core: on the ground station's clock one cycle per
   tick of an even schedule at the configured rate, on the newest measurement (older ones are
   dropped, never queued; a tick without a new one sends nothing), run in the callback that
   delivered the measurement when the frames are phase-locked to the ticks, else by a timer
   (:meth:`LiveFlight._drive`); against a lockstep simulator (``vehicle_clock``) one cycle per
   simulator step;
5. on touchdown, disarm both.

The operator's keys (``space`` pause/resume, ``l`` land, ``q`` end the mission, ``k`` kill; see
:mod:`groundstation.runtime.keys`) arrive through an :class:`OperatorInbox`: pause, resume, land
and quit change the flight plan at the next cycle (:meth:`ControlCycle.request`; the ground
station keeps flying both vehicles, also down to the floor); kill disarms both at once, in the air.

Every loop turn the pair's failsafe monitor (:mod:`groundstation.runtime.failsafe`,
docs/failsafes.md) judges what it sees: a hold pauses the plan (the ground station keeps flying
both; ``r`` resumes once the cause has cleared), a coordinated landing ends the plan as the
operator's ``l`` does, and what the ground station cannot fly through (a link lost, a vehicle
leaving OFFBOARD, stale measurements, a non-finite input, an exception, its own loop stalling,
Ctrl-C) lands both vehicles with AUTO.LAND and stops the setpoint stream. The flight log is
written as the flight goes and closed whatever happens.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import gc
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
from groundstation.link.signing import SigningKeyError, open_signing
from groundstation.link.vehicle import VehicleLink, VehicleLinkConfig, VehicleTimeBase
from groundstation.log.flightlog import FlightLog
from groundstation.log.records import (
    MEASUREMENT_AGE_COLUMN,
    BodyRecord,
    control_columns,
    control_row,
    plan_record,
)
from groundstation.mission import Pose
from groundstation.mission.flightplan import ActionOutcome, FlightPlan, OperatorAction, Phase
from groundstation.runtime.alignment import command_to_vehicle, frames_text
from groundstation.runtime.failsafe import (
    Action,
    FailsafeEvent,
    FailsafeMonitor,
    FaultClass,
    Observation,
    VehicleFacts,
    tilt_from_quat,
)
from groundstation.runtime.latency import HorizonUpdate, LatencyFollower
from groundstation.runtime.loopstats import LoopStats
from groundstation.runtime.mocap_open import open_mocap
from groundstation.runtime.options import FlightAborted, FlightReport, FlyOptions, SinkFactory
from groundstation.runtime.preflight import PreflightCheck, preflight_checks
from groundstation.runtime.sources import OdometrySource, StateSource, no_frames_waiting
from groundstation.runtime.ticks import TickPlanner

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
        # the pair's failsafes (runtime/failsafe.py): wall-clock timing judged only on our own clock
        failsafe_cfg = self.cfg.failsafe
        if options.state_timeout_s is not None:
            failsafe_cfg = dataclasses.replace(failsafe_cfg, state_timeout_s=options.state_timeout_s)
        self.monitor = FailsafeMonitor(
            failsafe_cfg,
            period_s=self._schedule.period_s,
            limits=self.cfg.limits,
            landing_timeout_s=options.landing_timeout_s,
            timing=not options.vehicle_clock,
        )
        self._failsafe_log: list[dict[str, Any]] = []
        self._plan_requests: list[OperatorAction] = []  # what the failsafe asks of the plan, next cycle
        self._held_by_failsafe = False
        self._battery_pct: list[float | None] = [None, None]
        self._unsubscribe_battery: list[Callable[[], None]] = []
        self.measurement_age_s = math.nan  # of the measurement the last cycle acted on
        self._measurements_used = 0
        self._last_send_s = math.nan
        self._carrying = False  # both cables hold the bar (after the lift, before the set-down)
        self._last_turn_s = math.nan
        self._ticks = TickPlanner(self._schedule.period_s)
        self._landed_since: float | None = None
        self._resent_for = -math.inf  # lockstep: the measurement time the last command was re-sent for
        # the loop on our clock (_run_on_our_clock): turns in callbacks, one timer
        self._loop: asyncio.AbstractEventLoop | None = None
        self._loop_end: asyncio.Future[_LoopEnd] | None = None
        self._timer: asyncio.TimerHandle | None = None
        self._timer_at = math.nan
        self._in_turn = False
        self._listening = False
        self._frames_waiting: Callable[[], bool] = no_frames_waiting
        self.failsafe_cause: str | None = None  # the cause of a coordinated landing that touched down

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

    def _battery_handler(self, index: int) -> Callable[[Any, float], None]:
        """Remaining battery [%] of vehicle ``index``: the latest of BATTERY_STATUS and SYS_STATUS
        (PX4 fills both from its first battery; SYS_STATUS comes more often)."""

        def on_message(msg: Any, t_rx_s: float) -> None:
            if msg.get_type() not in ("BATTERY_STATUS", "SYS_STATUS"):
                return
            value = getattr(msg, "battery_remaining", -1)
            if isinstance(value, (int, float)) and 0 <= value <= 100:  # -1: not estimated
                self._battery_pct[index] = float(value)

        return on_message

    def _link_change_handler(self, name: str) -> Callable[[bool], None]:
        return lambda up: self.say(f"{name}: link {'up' if up else 'LOST'}")

    async def connect(self) -> None:
        opts = self.options
        by_url: dict[str, MavConnection] = {}
        try:  # MAVLink 2 signing of every link (links.signing), one key and timestamp for all
            signing = open_signing(self.cfg.links.signing.key_file, link_id=self.cfg.links.signing.link_id)
        except SigningKeyError as exc:
            raise FlightAborted(f"links.signing: {exc}") from exc
        if signing is not None:
            self.say(f"MAVLink signing on (key {signing.key.path})")
        for url in opts.vehicle_urls:
            if url not in by_url:
                try:
                    by_url[url] = await MavConnection.open(url, signing=signing, on_warning=self.say)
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
        # Only the streams the flight uses: with odometry as the state source, one ODOMETRY per
        # control cycle (a lockstep simulator advances on our setpoints); with motion capture none
        # at the control rate. Best effort: PX4 may refuse.
        if opts.mocap is None:
            for link in self.links:
                with contextlib.suppress(CommandError, LinkError, asyncio.TimeoutError):
                    await link.set_message_interval("ODOMETRY", self.rate_hz)
        for i, link in enumerate(self.links):
            self._unsubscribe_battery.append(link.connection.subscribe(link.config.system_id, self._battery_handler(i)))
        if opts.mocap is None:
            self.source = OdometrySource(self.links, self.cfg.frames)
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
        """Both setpoints, encoded first and then sent back to back (what goes out is as if sent
        one after the other: a refused second command still lets the first go, then raises)."""
        assert self.links is not None
        link0, link1 = self.links
        vehicles = self.cfg.vehicles
        _, packet0 = link0.prepare_attitude_setpoint(
            command_to_vehicle(self.source, 0, cmds[0]), vehicles[0].model.autopilot
        )
        try:
            _, packet1 = link1.prepare_attitude_setpoint(
                command_to_vehicle(self.source, 1, cmds[1]), vehicles[1].model.autopilot
            )
        except BaseException:
            link0.send_prepared_setpoint(packet0)
            raise
        link0.send_prepared_setpoint(packet0)
        link1.send_prepared_setpoint(packet1)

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

    def _observe(
        self,
        now: float,
        *,
        cycle_time_s: float = math.nan,
        measurement_age_s: float = math.nan,
        loop_gap_s: float = math.nan,
    ) -> Observation:
        """What the failsafe monitor looks at now (wall time ``now`` [s]; the last cycle's time and
        measurement age [s], NaN: no cycle since the last look)."""
        assert self.links is not None and self.source is not None
        facts = []
        states = self.source.states()
        for i, link in enumerate(self.links):
            s = states[i]
            facts.append(
                VehicleFacts(
                    link.who,
                    link.heartbeat_age_s,
                    link.mode,
                    link.armed,
                    pos_m=s.pos_m if s is not None else None,
                    vel_m_s=s.vel_m_s if s is not None else None,
                    tilt_rad=tilt_from_quat(s.quat_wxyz) if s is not None else None,
                    battery_pct=self._battery_pct[i],
                    max_tilt_rad=self.cfg.vehicles[i].model.max_tilt_rad,
                )
            )
        phase = self.cycle.phase if self.cycle is not None else Phase.TAKEOFF
        if phase in (Phase.MISSION, Phase.HOLD):
            self._carrying = True  # the lift is over: both cables hold the bar
        elif phase is not Phase.PAUSED:
            self._carrying = False
        payload_age = getattr(self.source, "payload_age_s", None)
        age_s = payload_age() if callable(payload_age) else None
        payload = self.source.payload() if age_s is not None and age_s <= self.cfg.failsafe.payload_timeout_s else None
        return Observation(
            now,
            (facts[0], facts[1]),
            state_age_s=self.source.age_s(),
            state_source=self.source.description,
            measurement_age_s=measurement_age_s,
            payload_age_s=age_s,
            cycle_time_s=cycle_time_s,
            since_send_s=now - self._last_send_s,
            loop_gap_s=loop_gap_s,
            formation=phase is not Phase.LANDED,
            bar_length_m=self.setup.geometry.bar_length_m,
            payload_pos_m=payload.pos_m if payload is not None else None,
            cables_taut=self._carrying,
            cable_length_m=self.setup.geometry.cable_length_m,
        )

    def _failsafe_events(self, events: list[FailsafeEvent]) -> None:
        """Say and log the failsafe's events; queue what the plan must do (hold, land)."""
        for ev in events:
            self.say(ev.text)
            if ev.fault is None:
                continue  # a resume: in events.log; failsafe.json lists the faults
            t = (
                self.cycle.plan_time_s(self._schedule.last_t_s)
                if self.cycle is not None and self._plan_clock_known()
                else math.nan
            )
            self._failsafe_log.append(
                {
                    "t_s": t,
                    "cycle": self.cycles,
                    "fault": ev.fault.value if ev.fault is not None else None,
                    "cause": ev.cause,
                    "action": ev.action.value,
                    "level": ev.action.level,
                }
            )
            if ev.action is Action.HOLD:
                self._plan_requests.append(OperatorAction.PAUSE)
            elif ev.action is Action.LAND:
                self._plan_requests.append(OperatorAction.LAND)
        if events and self.log is not None:
            self.log.write_file_soon("failsafe.json", json.dumps(self._failsafe_log, indent=1) + "\n")

    def _plan_clock_known(self) -> bool:
        return (
            self.cycle is not None and self.cycle.clock_origin_s is not None and math.isfinite(self._schedule.last_t_s)
        )

    def _apply_plan_requests(self, cycle: ControlCycle, t_meas: float) -> None:
        """Before a cycle: the operator's actions, then the failsafe's (at the cycle's measurement time)."""
        for action in self._pending:
            if action is OperatorAction.RECOVER:
                accepted, ev = self.monitor.recover(time.monotonic())
                self._failsafe_events([ev])
                if accepted and self._held_by_failsafe:
                    self._held_by_failsafe = False
                    if cycle.paused:
                        self._operator(cycle.request(OperatorAction.RESUME, t_meas))
                continue
            resumes = action is OperatorAction.RESUME or (action is OperatorAction.TOGGLE_PAUSE and cycle.paused)
            if resumes and self.monitor.action is Action.HOLD:
                self.say(f"operator: {action.value} refused: failsafe hold ({self.monitor.describe()}); r resumes")
                continue
            self._operator(cycle.request(action, t_meas))
        self._pending.clear()
        for action in self._plan_requests:
            ending = cycle.phase in (Phase.SETDOWN, Phase.LAND, Phase.LANDED) or cycle.operated.ending is not None
            if action is OperatorAction.PAUSE:
                if cycle.paused or ending:
                    continue  # already holding, or the landing goes on
                self._held_by_failsafe = True
            outcome = cycle.request(action, t_meas)
            self.say(f"failsafe: plan: {outcome.text}")
        self._plan_requests.clear()

    async def _next_measurement(self, source: StateSource, period: float) -> None:
        """Lockstep (the vehicles' clock): wait for the next measurement, at most a period."""
        with contextlib.suppress(asyncio.TimeoutError):
            await asyncio.wait_for(source.updated.wait(), timeout=period)
        source.updated.clear()

    async def run(self) -> str | None:
        """The control loop; returns None after a touchdown (``failsafe_cause`` says whether a
        failsafe landed it), or the reason for AUTO.LAND of both."""
        assert self.links is not None and self.source is not None
        self.plan = self.setup.flight_plan(bar_start=self._bar_start())
        if self.log is not None:
            self.log.write_file("plan.json", plan_record(self.plan))
        self.cycle = ControlCycle(self.controller, self.plan)  # the plan clock starts at the first measurement
        source = self.source
        period = self._schedule.period_s
        self._landed_since = None
        self._ticks = TickPlanner(period)
        self._measurements_used = _measurements(source)  # those before the flight are not "dropped"
        self._resent_for = -math.inf
        # What exists now (modules, the controller, the links: a few hundred thousand objects)
        # lives for the whole flight: out of the collector's full passes, which would otherwise
        # scan it all and stall the loop for 20-30 ms every few seconds.
        gc.freeze()
        try:
            if self.options.vehicle_clock:
                while True:
                    await self._next_measurement(source, period)
                    end = self._turn(time.monotonic())
                    if end is not None:
                        break
            else:
                end = await self._run_on_our_clock()
        finally:
            gc.unfreeze()
        return await self._settle() if end.settle else end.reason

    async def _run_on_our_clock(self) -> _LoopEnd:
        """The loop on the ground station's clock: the turns run in callbacks, not in this task.

        A measurement's arrival (the source's ``listener``, called in the datagram callback that
        decoded it) runs the turn right there when the :class:`TickPlanner` says it is due (a
        frame on its tick, phase-locked); otherwise a timer runs it at the tick (the even
        schedule), or ``slack`` after it with nothing new (the failsafe's look at a late
        measurement). No task wake-up between a frame and its setpoints. This task only waits
        for the end (or an exception of a turn, raised here)."""
        assert self.source is not None
        loop = asyncio.get_running_loop()
        self._loop = loop
        done: asyncio.Future[_LoopEnd] = loop.create_future()
        self._loop_end = done
        source = self.source
        listens = hasattr(source, "listener")
        self._listening = listens
        waiting = getattr(source, "frames_waiting", None)
        self._frames_waiting = waiting if callable(waiting) else no_frames_waiting
        if listens:
            source.listener = self._on_measurement  # type: ignore[attr-defined]
        try:
            self._drive()
            return await done
        finally:
            self._loop_end = None
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            if listens:
                source.listener = None  # type: ignore[attr-defined]

    def _on_measurement(self) -> None:
        """A new measurement arrived (called by the source, in the callback that delivered it).
        If a newer one is already waiting in the socket, its own callback comes next: no turn on
        a stale one."""
        if not self._in_turn and self._loop_end is not None and not self._loop_end.done():
            if self._frames_waiting():
                return
            self._drive()

    def _on_timer(self) -> None:
        self._timer = None
        if self._loop_end is not None and not self._loop_end.done():
            self._drive()

    def _arm(self, wake_s: float, now_s: float) -> None:
        """The timer for the next look at ``wake_s`` [s, monotonic] (one timer, moved as needed)."""
        if self._timer is not None:
            if self._timer_at == wake_s:
                return
            self._timer.cancel()
        self._timer_at = wake_s
        assert self._loop is not None
        self._timer = self._loop.call_later(max(wake_s - now_s, 0.0), self._on_timer)

    def _drive(self) -> None:
        """Run a turn if one is due now (at most one per call, so that I/O comes in between),
        and set the timer for the next look."""
        done = self._loop_end
        source = self.source
        assert done is not None and source is not None
        ticks = self._ticks
        ran = False
        while True:
            now = time.monotonic()
            ticks.observe(now, _measurements(source))
            newest_rx = getattr(source, "last_rx_s", math.nan)
            if not ticks.due_now(now):
                pending = source.updated.is_set()
                wake = ticks.wake_at(now, pending, newest_rx)
                if not self._listening and not pending and now < ticks.next_tick_s:
                    wake = min(wake, ticks.next_tick_s)  # no arrival wakes us: look at the tick
                if now < wake:
                    self._arm(wake, now)
                    return
            if ran:  # due again at once: after the I/O that is waiting
                self._arm(now, now)
                return
            ticks.advance(now, newest_rx)
            source.updated.clear()
            self._in_turn = True
            try:
                end = self._turn(now)
            except Exception as exc:  # raised in run(): fly() lands both
                done.set_exception(exc)
                return
            finally:
                self._in_turn = False
            if end is not None:
                done.set_result(end)
                return
            ran = True

    def _turn(self, woke: float) -> _LoopEnd | None:
        """One loop turn woken at ``woke`` [s, monotonic]: the operator's actions, the failsafe's
        look, and a control cycle if there is a new measurement. Returns how the loop ends, or None
        to go on."""
        assert self.links is not None and self.source is not None and self.cycle is not None
        opts = self.options
        cycle = self.cycle
        schedule = self._schedule
        source = self.source
        monitor = self.monitor
        self._pending += self.inbox.drain()
        if OperatorAction.KILL in self._pending:
            self._operator(
                cycle.request(OperatorAction.KILL, schedule.last_t_s) if math.isfinite(schedule.last_t_s) else None
            )
            self.killed = True
            return _LoopEnd("operator kill")
        gap = woke - self._last_turn_s
        self._last_turn_s = woke
        s0, s1 = source.states()
        t_meas = min(s0.t_s, s1.t_s) if s0 is not None and s1 is not None else math.nan
        # a cycle on a new measurement: on the vehicles' clock one per simulator step, on
        # ours the newest since the last cycle, whenever the tick comes
        new = math.isfinite(t_meas) and (schedule.due(t_meas) if opts.vehicle_clock else t_meas > schedule.last_t_s)
        stalled = monitor.timing and gap > monitor.config.stall_timeout_s
        if stalled or not new:
            # one look per turn: here, or after the cycle's send (off the critical path)
            self._failsafe_events(monitor.observe(self._observe(woke, loop_gap_s=gap)))
            if monitor.action.level >= Action.AUTO_LAND.level:
                assert monitor.latched is not None
                return _LoopEnd(monitor.latched.cause)
        if s0 is None or s1 is None:
            return None
        if not new:
            if (
                opts.vehicle_clock
                and self._last_commands is not None
                and self._resent_for != schedule.last_t_s
                and time.monotonic() - self._loop_times[-1] > max(2.0 * schedule.period_s, 0.05)
            ):
                # Lockstep only: the simulator's clock stands still while it waits for us, so
                # the last command is not stale on the vehicles' clock; once per measurement.
                self._send(self._last_commands)
                self._resent_for = schedule.last_t_s
                self._loop_times.append(time.monotonic())
                self.stats.keep_alive()
            return None
        states = (s0, s1)
        used = _measurements(source)
        self.stats.dropped(max(used - self._measurements_used - 1, 0))
        self._measurements_used = used
        # Capture to now, on the ground station's clock (our stamps include any queueing).
        self.measurement_age_s = math.nan if opts.vehicle_clock else woke - t_meas
        if self._pending or self._plan_requests:
            self._apply_plan_requests(cycle, t_meas)
        try:
            result = cycle.step(states)
            self._send(result.output.commands)
        except (NonFiniteInputError, SetpointError) as exc:
            cause = f"control: {exc}"
            self._failsafe_events(monitor.report(FaultClass.NAN, Action.AUTO_LAND, cause, time.monotonic()))
            return _LoopEnd(cause)
        except Exception as exc:  # a bug in the cycle: the ground station cannot fly them
            cause = f"controller exception: {exc!r}"
            self._failsafe_events(monitor.report(FaultClass.CONTROLLER, Action.AUTO_LAND, cause, time.monotonic()))
            return _LoopEnd(cause)
        # Both setpoints are out: the rest of the turn is bookkeeping, off the frame's latency.
        sent = time.monotonic()
        self._last_send_s = sent
        # Measurements on the ground station's clock: from the newest one to the send; a lockstep
        # simulator's clock is not the wall clock: from the loop's wake-up.
        self.stats.cycle(sent, sent - woke if opts.vehicle_clock else sent - max(s0.t_s, s1.t_s))
        self.stats.age(self.measurement_age_s)
        update = self.latency.cycle(t_meas, sent, tuple(link.timesync.rtt_median_s for link in self.links))
        if update is not None:
            self._follow_latency(update, t_meas)
        schedule.done(t_meas)
        self._last_commands = result.output.commands
        self._loop_times.append(sent)
        self.cycles = cycle.cycles
        self._record(result, states)
        look = self._observe(
            time.monotonic(), cycle_time_s=sent - woke, measurement_age_s=self.measurement_age_s, loop_gap_s=gap
        )
        self._failsafe_events(monitor.observe(look))
        if monitor.action.level >= Action.AUTO_LAND.level:
            assert monitor.latched is not None
            return _LoopEnd(monitor.latched.cause)
        if result.plan.phase is Phase.LANDED:
            if result.touched_down:
                if monitor.latched is not None and monitor.action is Action.LAND:
                    self.failsafe_cause = monitor.latched.cause
                return _LoopEnd(None, settle=True)
            if self._landed_since is None:
                self._landed_since = time.monotonic()
            elif time.monotonic() - self._landed_since > opts.landing_timeout_s:
                return _LoopEnd(f"no touchdown within {opts.landing_timeout_s:g} s after the plan ended")
        return None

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
                self.log.write_file_soon("latency.json", json.dumps(self._latency_log, indent=1) + "\n")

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
            row = control_row(ps, out.telemetry, out.commands, vehicles, payload, measured=states)
            row.append(self.measurement_age_s)
            self.log.append(row)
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
                    failsafe=self.monitor.describe(),
                    measurement_age_ms=1000.0 * self.measurement_age_s,
                    dropped_frames=self.stats.dropped_frames,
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
            self.log.write_file_soon("operator.json", json.dumps(self._operator_log, indent=1) + "\n")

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
        if self.monitor.action is not Action.AUTO_LAND:  # from outside the loop: Ctrl-C, a bug, no touchdown
            fault = FaultClass.OPERATOR if reason == "operator interrupt" else FaultClass.CONTROLLER
            self._failsafe_events(self.monitor.report(fault, Action.AUTO_LAND, reason, time.monotonic()))
        self.say(f"FAILSAFE: {reason} -> landing both vehicles")
        await self._land_together(time.monotonic() + self.options.landing_timeout_s)

    async def _land_together(self, deadline_s: float) -> None:
        """AUTO.LAND of both vehicles, together, until both are down (or ``deadline_s``, monotonic).

        Both are first put into AUTO.LOITER, and AUTO.LAND follows only once every vehicle we
        hear has acknowledged that: one whose uplink is silent (its own offboard-loss Hold) would
        otherwise hover while the other lands under the bar. If a vehicle has not acknowledged
        AUTO.LAND ``_LAND_SYNC_S`` after the other did, both hold again until it answers. A
        vehicle we do not hear (a dead downlink) may still hear us: it is sent AUTO.LAND and not
        waited for. Commands are repeated every ``_AUTO_LAND_RESEND_S`` until acknowledged.
        """
        assert self.links is not None
        links = self.links
        loop = asyncio.get_running_loop()
        target, epoch, phase_since = "AUTO.LOITER", 0, time.monotonic()
        acked: set[tuple[int, int]] = set()  # (vehicle, epoch) acknowledged
        sending: dict[int, asyncio.Task[None]] = {}
        sent_at = [-math.inf, -math.inf]
        sending_epoch = [-1, -1]

        def on_done(i: int, sent_epoch: int) -> Callable[[asyncio.Task[None]], None]:
            def done(task: asyncio.Task[None]) -> None:
                # an answer, also a refusal (the uplink works: do not wait for it); not a timeout
                if not task.cancelled() and (task.exception() is None or isinstance(task.exception(), CommandError)):
                    acked.add((i, sent_epoch))

            return done

        try:
            while time.monotonic() < deadline_s:
                down = [link.landed_state == LandedState.ON_GROUND or link.armed is False for link in links]
                if all(d or not link.connected for d, link in zip(down, links)):
                    break
                now = time.monotonic()
                heard = [i for i in range(2) if links[i].connected and not down[i]]
                if all((i, epoch) in acked for i in heard):
                    if target == "AUTO.LOITER":
                        target, epoch, phase_since, sent_at = "AUTO.LAND", epoch + 1, now, [-math.inf] * 2
                        self.say("failsafe: both vehicles answer: AUTO.LAND of both")
                elif target == "AUTO.LAND" and now - phase_since > _LAND_SYNC_S:
                    late = [links[i].who for i in heard if (i, epoch) not in acked]
                    self.say(f"failsafe: {', '.join(late)} does not answer: both hold (AUTO.LOITER) until it does")
                    target, epoch, phase_since, sent_at = "AUTO.LOITER", epoch + 1, now, [-math.inf] * 2
                for i, link in enumerate(links):
                    if down[i] or (i, epoch) in acked or now - sent_at[i] < _AUTO_LAND_RESEND_S:
                        continue
                    if i in sending and not sending[i].done():
                        if link.connected and sending_epoch[i] == epoch:
                            continue  # its command is still waiting for an answer
                        sending[i].cancel()
                    mode = target if link.connected else "AUTO.LAND"
                    sending[i] = loop.create_task(link.set_mode(mode, confirm=False))
                    sending[i].add_done_callback(on_done(i, epoch) if link.connected else _ignore_result)
                    sent_at[i], sending_epoch[i] = now, epoch
                await asyncio.sleep(0.02)
        finally:
            for task in sending.values():
                task.cancel()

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
        idle = command_to_vehicle(self.source, i, self._idle_commands(self._schedule.last_t_s)[i])
        link.send_attitude_setpoint(idle, self.cfg.vehicles[i].model.autopilot)

    async def close(self) -> None:
        for unsubscribe in self._unsubscribe_battery:
            unsubscribe()
        self._unsubscribe_battery.clear()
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
        columns = [*control_columns(self.controller.theta_names, truth=False), MEASUREMENT_AGE_COLUMN]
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
        self.say(frames_text(self.source))


@dataclasses.dataclass(frozen=True)
class _LoopEnd:
    """How the control loop ends: ``reason`` for AUTO.LAND of both (None: none), or ``settle``
    after a touchdown (idle setpoints until both autopilots say landed)."""

    reason: str | None
    settle: bool = False


def _measurements(source: StateSource) -> int:
    """How many measurements ``source`` has delivered (-1: it does not count them)."""
    count = getattr(source, "measurements", -1)
    return count if isinstance(count, int) else -1


_AUTO_LAND_RESEND_S = 0.5
"""How often a failsafe's mode command is sent again to a vehicle that has not acknowledged it [s]."""
_LAND_SYNC_S = 0.3
"""A vehicle that has not acknowledged AUTO.LAND this long after the other: both hold again [s]."""


def _ignore_result(task: asyncio.Task[None]) -> None:
    """A resent mode command that failed (no ACK over a dead uplink) is sent again, not raised."""
    if not task.cancelled():
        task.exception()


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
                if flight.failsafe_cause is not None:  # down by the coordinated landing of a failsafe
                    report.outcome, report.reason = "failsafe", flight.failsafe_cause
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
