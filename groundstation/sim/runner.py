"""``groundstation sim``: fly a mission against the software vehicle model, faster than real time.

One loop on integer physics ticks (no float time accumulates):

* the physics (:class:`sitl.World`) steps at its fixed rate (1 kHz by default);
* motion capture (:class:`sitl.MocapModel`) captures both vehicles and the bar at its rate and
  delivers each frame after its latency, with noise;
* at every control tick the ground station's pure control core runs on the frames delivered so
  far (velocity estimated from the positions, as the live ground station does) and on the flight
  plan sampled at the measurement time;
* its setpoints reach the autopilots after the command latency and jitter
  (:class:`sitl.DelayLine`), like setpoints over Wi-Fi;
* simulation events (masses added, wind, plates) are applied at their mission time.

What ends a run as crashed (:mod:`groundstation.sim.judging`, kinds in :mod:`sitl.crashes`): the
physics' own crashes (ground impact, tilt, vehicle-vehicle and vehicle-bar contact, cable
overload, divergence), leaving the room of ``setup.limits`` (walls and ceiling), and the payload
far from its plan for too long (judged at each control cycle). The crash's kind and reason are in
the metrics (``crashed``, ``crash_reason``) and in the flight log's events.

The metrics compare the payload's true pose (its geometric centre, where the controller's eq. (2)
puts it) with the desired pose over the mission's evaluation window.

Hooks, all optional (without them a flight is the same bit for bit): ``operator`` gives the
operator's actions due at each control tick (:class:`ScriptedActions` for tests, the keys'
:class:`~groundstation.cycle.OperatorInbox` for ``sim --realtime``), ``pace`` is called at each
control tick with the simulated time (:class:`RealTimePacer` sleeps until the wall clock catches
up), ``on_cycle`` receives the dashboard's :class:`~groundstation.cycle.CycleSnapshot`.
While the operator pauses, the mission's simulation events wait (they follow the mission clock);
after an operator's land or quit the remaining ones are dropped; a kill stops the motors.
"""

from __future__ import annotations

import json
import math
import threading
import time
from array import array
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from groundstation.config import plain_data
from groundstation.core.controller import ControlOutput, FormationController
from groundstation.core.types import VehicleCommand, VehicleState
from groundstation.cycle import (
    ControlCycle,
    CycleResult,
    CycleSnapshot,
    MocapStateTracker,
    VehicleSnapshot,
    cycle_snapshot,
)
from groundstation.log.flightlog import Column, FlightLog, LogSink
from groundstation.log.records import BodyRecord, control_columns, control_row, plan_record
from groundstation.mission import max_acceleration
from groundstation.mission.checks import refuse_link_faults
from groundstation.mission.flightplan import ActionOutcome, OperatorAction, PlanSample
from groundstation.setup import FlightSetup
from groundstation.sim import metrics as M
from groundstation.sim.judging import BarPose, far_from_plan_judge, room_params
from groundstation.sim.world_faults import WorldFaults
from sitl import AttitudeSetpoint, DelayLine, MocapModel, StepMark, World, WorldSnapshot

LANDED_EXTRA_S = 1.0
"""Simulated time after the motors stop before the run ends [s]."""
TOUCHDOWN_TIMEOUT_S = 15.0
"""How long after the plan ends the vehicles may take to touch down before the run gives up [s]."""
KILLED_EXTRA_S = 3.0
"""Simulated time after an operator's kill before the run ends [s] (the vehicles fall)."""

OperatorHook = Callable[[float], Iterable[OperatorAction]]
"""The operator's actions due at simulated time ``t_s`` [s] (called once per control tick)."""


class ScriptedActions:
    """Operator actions at given simulated times: ``ScriptedActions([(12.0, OperatorAction.PAUSE), ...])``.
    Each is requested at the first control cycle at or after its time, in order."""

    def __init__(self, actions: Sequence[tuple[float, OperatorAction]]) -> None:
        self.actions = sorted(((float(t), OperatorAction(a)) for t, a in actions), key=lambda x: x[0])
        self._next = 0

    def __call__(self, t_s: float) -> list[OperatorAction]:
        due = []
        while self._next < len(self.actions) and self.actions[self._next][0] <= t_s:
            due.append(self.actions[self._next][1])
            self._next += 1
        return due


class SimulationInterrupted(Exception):
    """A paced simulation was stopped from outside (Ctrl-C of ``sim --realtime``)."""


class RealTimePacer:
    """Paces a simulation to the wall clock: at simulated time ``t_s`` it sleeps until ``t_s``
    of wall time has passed since its first call (a slow machine lags, never skips). ``stop``
    set: raises :class:`SimulationInterrupted`."""

    def __init__(
        self,
        *,
        speed: float = 1.0,
        stop: threading.Event | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not speed > 0.0:
            raise ValueError(f"speed: must be > 0, got {speed!r}")
        self.speed = speed
        self.stop = stop
        self.clock = clock
        self.sleep = sleep
        self.lag_s = 0.0
        """How far the simulation was behind the wall clock at the last call [s]."""
        self._origin: tuple[float, float] | None = None

    def __call__(self, t_s: float) -> None:
        if self.stop is not None and self.stop.is_set():
            raise SimulationInterrupted("stopped")
        now = self.clock()
        if self._origin is None:
            self._origin = (now, t_s)
        wall0, sim0 = self._origin
        ahead = (t_s - sim0) / self.speed - (now - wall0)
        self.lag_s = max(-ahead, 0.0)
        if ahead > 0.0:
            self.sleep(ahead)


@dataclass
class SimulationResult:
    """Outcome of one simulated flight.

    Attributes:
        metrics: the summary (the keys of ``--json``).
        series: logged columns as arrays (name -> values per control cycle; with
            ``keep_series=False`` only :data:`METRIC_COLUMNS`).
        log_dir: where the flight log was written, if asked.
    """

    metrics: dict[str, Any]
    series: dict[str, np.ndarray] = field(repr=False)
    log_dir: Path | None = None

    @property
    def crashed(self) -> bool:
        return bool(self.metrics["crashed"])


METRIC_COLUMNS = (
    "mission_t_s",
    "payload_error_norm_m",
    "payload_yaw_rad",
    "payload_des_yaw_rad",
    "payload_pitch_rad",
    "payload_des_pitch_rad",
    "cmd0_roll_rad",
    "cmd0_pitch_rad",
    "cmd1_roll_rad",
    "cmd1_pitch_rad",
)
"""The columns the metrics need (:func:`groundstation.sim.metrics.tracking_metrics`,
``mass_event_recovery``, ``tilt_at_limit``): all that a run with ``keep_series=False`` keeps in
memory."""


class _Recorder:
    """Rows in a flight log on disk as the flight goes (if asked) and in memory, packed as 8-byte
    floats (a list of Python floats costs 4x that): every column, or only ``keep``."""

    def __init__(self, columns: list[Column], log: FlightLog | None, keep: Sequence[str] | None = None) -> None:
        self.columns = columns
        names = [c.name for c in columns]
        self._keep = None if keep is None else [names.index(n) for n in keep if n in names]
        self._names = names if self._keep is None else [names[k] for k in self._keep]
        self._data = array("d")
        self.rows = 0
        self.log = log

    def append(self, row: list[float]) -> None:
        self._data.extend(row if self._keep is None else [row[k] for k in self._keep])
        self.rows += 1
        if self.log is not None:
            self.log.append(row)

    def append_kept(self, values: Sequence[float]) -> None:
        """Only the kept columns' values, in ``keep``'s order (no log, not every column kept)."""
        assert self.log is None and self._keep is not None and len(values) == len(self._names)
        self._data.extend(values)
        self.rows += 1

    def arrays(self) -> dict[str, np.ndarray]:
        data = np.frombuffer(self._data, dtype=float).reshape(-1, len(self._names))
        return {name: data[:, k] for k, name in enumerate(self._names)}


def run_simulation(
    setup: FlightSetup,
    *,
    seed: int = 0,
    log_dir: str | Path | None = None,
    progress: Callable[[float, float], None] | None = None,
    operator: OperatorHook | None = None,
    pace: Callable[[float], None] | None = None,
    on_cycle: Callable[[CycleSnapshot], None] | None = None,
    on_message: Callable[[str], None] | None = None,
    sink_factories: Sequence[Callable[[Sequence[Column]], LogSink]] = (),
    keep_series: bool = True,
) -> SimulationResult:
    """Fly ``setup``'s mission in simulation and return its metrics (and write a log if asked).

    ``seed`` seeds every random source (noise, gusts, jitter): the same setup and seed give the
    same flight, bit for bit. ``operator``, ``pace``, ``on_cycle``: see the module docstring;
    ``on_message``: what the operator is told (operator actions, phases); ``sink_factories``:
    further sinks of the flight log, made from its columns (``sim --realtime --foxglove``).
    ``keep_series=False``: keep in memory only the columns the metrics need
    (:data:`METRIC_COLUMNS`, 80 bytes per control cycle), the rest going only to the log:
    ``SimulationResult.series`` then holds only those (long flights, sweeps). Without a log,
    a dashboard or the series, the control ticks also skip the world's full snapshot (the
    metrics read :meth:`sitl.World.bar_truth`): the same flight and metrics, bit for bit, faster.
    """
    wall_start = time.perf_counter()
    mission = setup.require_mission()
    truth = setup.truth
    plan = setup.flight_plan()
    start = plan.start_pose
    world = World(
        truth.world,
        seed=seed,
        bar_centre_m=(start.position_m[0], start.position_m[1], 0.0),
        bar_yaw_rad=start.yaw_rad,
        room=room_params(setup.limits),
    )
    far_from_plan = far_from_plan_judge(setup.pair.simulation)
    refuse_link_faults(mission)  # no MAVLink links here
    faults = SimFaults(world)
    if mission.scenario is not None:
        mission.scenario.apply_start(world)
    rate = truth.world.physics_rate_hz
    mocap = MocapModel(
        truth.mocap.rate_hz,
        truth.mocap.latency_s,
        truth.mocap.pos_noise_m,
        truth.mocap.att_noise_rad,
        seed=seed + 1,
        physics_rate_hz=rate,
    )
    delay: DelayLine[tuple[VehicleCommand, VehicleCommand] | None] = DelayLine(
        truth.command_latency_s, truth.command_jitter_s, seed=seed + 2
    )
    controller = FormationController(setup.controller, setup.vehicle_models, setup.geometry)
    cycle = ControlCycle(controller, plan, clock_origin_s=0.0)  # simulated time starts with the plan
    tracker = MocapStateTracker(setup.pair.estimator)
    theta_initial: list[np.ndarray] = []

    control_ticks = max(1, int(round(rate / setup.control_rate_hz)))
    end_tick = int(math.ceil((plan.duration_s + TOUCHDOWN_TIMEOUT_S) * rate))
    motors_off_tick: int | None = None
    event_ticks = [(int(round((plan.mission_start_s + ev.t_s) * rate)), ev) for ev in mission.events]
    event_ticks.sort(key=lambda e: e[0])
    next_event = 0

    columns = control_columns(controller.theta_names, truth=True) + [
        Column("tension0_n", "N", "cable 0 tension"),
        Column("tension1_n", "N", "cable 1 tension"),
        Column("payload_mass_kg", "kg", "bar plus added masses"),
    ]
    log = (
        FlightLog(log_dir, columns, geometry=setup.geometry, sinks=[make(columns) for make in sink_factories])
        if log_dir is not None
        else None
    )
    recorder = _Recorder(columns, log, None if keep_series else METRIC_COLUMNS)
    # Every column of a cycle needs the world's full snapshot; the metrics alone need only the
    # bar's pose (World.bar_truth) and motion capture the poses (World.pose_snapshot).
    full_truth = log is not None or keep_series or on_cycle is not None
    if log is not None:
        _write_inputs(log, setup)
        log.write_file("plan.json", plan_record(plan))
    last_telemetry = None
    last_commands: tuple[VehicleCommand, VehicleCommand] | None = None
    crash_logged = False
    killed_tick: int | None = None
    events_held_tick: int | None = None  # paused: the mission's events wait
    operator_log: list[dict[str, Any]] = []
    wall_times: deque[float] = deque(maxlen=50)
    say = on_message or (lambda text: None)

    def operate(tick: int, t_meas: float) -> None:
        """The operator's actions due now, at the measurement time of this control cycle."""
        nonlocal end_tick, killed_tick, events_held_tick, event_ticks
        assert operator is not None
        for action in operator(tick / rate):
            outcome: ActionOutcome = cycle.request(action, t_meas)
            text = f"operator: {outcome.text}"
            say(text)
            operator_log.append(
                {
                    "cycle": cycle.cycles,
                    "t_s": outcome.t_s,
                    "requested": outcome.requested.value,
                    "action": outcome.action.value,
                    "accepted": outcome.accepted,
                }
            )
            if log is not None:
                log.event(tick / rate, text)
                log.write_file("operator.json", json.dumps(operator_log, indent=1) + "\n")
            if not outcome.accepted:
                continue
            if outcome.action is OperatorAction.KILL:
                killed_tick = tick
            elif outcome.action is OperatorAction.PAUSE:
                events_held_tick = tick
            elif outcome.action is OperatorAction.RESUME and events_held_tick is not None:
                held = tick - events_held_tick
                event_ticks = event_ticks[:next_event] + [(k + held, ev) for k, ev in event_ticks[next_event:]]
                events_held_tick = None
            elif outcome.action in (OperatorAction.LAND, OperatorAction.QUIT):
                dropped = len(event_ticks) - next_event
                event_ticks = event_ticks[:next_event]
                events_held_tick = None
                if dropped and log is not None:
                    log.event(tick / rate, f"operator ended the mission: {dropped} simulation events not applied")
            end_s = cycle.operated.end_s()
            end_tick = int(math.ceil((end_s + TOUCHDOWN_TIMEOUT_S) * rate)) if math.isfinite(end_s) else 2**62

    def apply_due(t_s: float) -> None:
        for cmds in delay.pop_due(t_s):
            for i, sp in _setpoints(cmds):
                world.set_setpoint(i, sp)

    def apply_events(tick: int) -> None:
        nonlocal next_event
        while events_held_tick is None and next_event < len(event_ticks) and event_ticks[next_event][0] <= tick:
            ev = event_ticks[next_event][1]
            ev.apply(faults)
            if log is not None:
                log.event(world.t_s, f"event: {ev.describe()}")
            next_event += 1

    try:
        tick = 0
        snapshot = world.snapshot()
        bar: BarPose = snapshot.bar
        mocap.feed(snapshot)
        while tick < end_tick and world.crash is None:
            # --- control cycle at this tick --------------------------------------------------
            t = tick / rate
            apply_due(t)
            tracker.update((f.t_capture_s, faults.visible(f.t_capture_s, f.bodies)) for f in mocap.pop_available(t))
            if pace is not None:
                pace(t)
            if killed_tick is not None:
                if last_commands is not None:
                    delay.push(t, None)  # the operator's kill: motors off, wherever the vehicles are
                    last_commands = None
                    if log is not None:
                        log.event(t, "kill: motors stopped")
                if tick >= killed_tick + int(KILLED_EXTRA_S * rate):
                    break
            elif motors_off_tick is not None:
                if last_commands is not None:
                    delay.push(t, None)  # stop the motors (disarm)
                    last_commands = None
                    if log is not None:
                        log.event(t, "touchdown: motors stopped")
                if tick >= motors_off_tick + int(LANDED_EXTRA_S * rate):
                    break
            elif tracker.ready:
                s0, s1 = tracker.states()
                assert s0 is not None and s1 is not None  # ready
                if operator is not None:
                    operate(tick, min(s0.t_s, s1.t_s))
                    if killed_tick is not None:
                        continue  # no more setpoints: the next pass stops the motors
                result = cycle.step((s0, s1))
                out = result.output
                if result.phase_changed:
                    if log is not None:
                        log.event(t, f"phase: {result.plan.phase.value}")
                    say(f"phase: {result.plan.phase.value}")
                if last_telemetry is None:
                    theta_initial = [np.asarray(th, dtype=float) for th in out.telemetry.theta]
                last_telemetry = out.telemetry
                last_commands = out.commands
                delay.push(t, out.commands)
                if full_truth:
                    recorder.append(_truth_row(snapshot, result.plan, out, (s0, s1)))
                else:
                    recorder.append_kept(_metric_values(result.plan, bar, out.commands))
                far = far_from_plan(t, result.plan, bar)
                if far is not None:
                    world.declare_crash("far_from_plan", far)
                if on_cycle is not None:
                    wall_times.append(time.monotonic())
                    on_cycle(_snapshot(setup, result, snapshot, (s0, s1), cycle, wall_times))
                if result.touched_down:
                    motors_off_tick = tick
            if progress is not None and tick % (control_ticks * 30) == 0:
                progress(min(t, plan.duration_s), plan.duration_s)
            # --- physics until the next control tick ------------------------------------------
            # One World.step call to the next control tick (or simulation event): the capture
            # ticks and setpoint arrivals on the way are its marks, at the ticks where stepping
            # from one to the next would stop (the same flight, bit for bit, one loop set-up).
            next_control = tick + control_ticks
            while tick < next_control and world.crash is None:
                end = next_control
                if next_event < len(event_ticks) and events_held_tick is None:
                    end = min(end, max(tick + 1, event_ticks[next_event][0]))
                dues = delay.due_times()
                handed = 0  # queued setpoints handed to the world as marks
                marks: list[StepMark] = []
                at = tick
                while True:
                    capture = mocap.next_capture_tick(at + 1)  # no capture tick before this one
                    stop = min(end, capture)
                    if handed < len(dues):
                        stop = min(stop, max(at + 1, int(math.ceil(dues[handed] * rate - 1e-9))))
                    if stop == end:
                        break
                    t_stop = stop / rate + _DUE_EPS_S  # what DelayLine.pop_due(stop / rate) takes
                    first = handed
                    while handed < len(dues) and dues[handed] <= t_stop:
                        handed += 1
                    setpoints = tuple(sp for k in range(first, handed) for sp in _setpoints(delay.peek(k)))
                    marks.append(StepMark(stop, stop == capture, setpoints))
                    at = stop
                if handed:
                    popped = delay.pop_due(marks[-1].tick / rate)
                    assert len(popped) == handed
                for pose in world.step(end - tick, marks):
                    mocap.feed(pose)
                if world.crash is not None and marks and world.tick <= marks[-1].tick:
                    tick = next(m.tick for m in marks if m.tick >= world.tick)
                    break  # crashed before the last stretch: as if stepped mark to mark
                tick = end
                apply_events(tick)
                apply_due(tick / rate)
                if tick == next_control:
                    if full_truth:
                        snapshot = world.snapshot()  # the truth of the next control cycle
                        bar = snapshot.bar
                        mocap.feed(snapshot)
                    else:
                        mocap.feed(world.pose_snapshot())
                        bar = world.bar_truth()
                elif tick == capture:
                    mocap.feed(world.pose_snapshot())  # only what motion capture sees: cheaper
        crash = world.crash
        if crash is not None and log is not None:
            log.event(crash.t_s, f"CRASH ({crash.kind}): {crash.reason}")
            crash_logged = True
        series = recorder.arrays()
        theta_final = [np.asarray(th, dtype=float) for th in last_telemetry.theta] if last_telemetry else theta_initial
        result_metrics = _metrics(
            setup,
            seed,
            series,
            crash,
            theta_initial or [np.zeros(0), np.zeros(0)],
            theta_final,
            controller,
            world,
            time.perf_counter() - wall_start,
        )
        result_metrics["landed"] = crash is None and motors_off_tick is not None and killed_tick is None
        if operator_log:
            result_metrics["operator_actions"] = [
                f"{a['t_s']:.2f} s {a['action']}" + ("" if a["accepted"] else " (refused)") for a in operator_log
            ]
        if killed_tick is not None:
            result_metrics["killed"] = True
        if crash is None and motors_off_tick is None and killed_tick is None and log is not None:
            log.event(world.t_s, f"no touchdown within {TOUCHDOWN_TIMEOUT_S:.0f} s after the plan ended")
        if log is not None:
            log.write_metrics(result_metrics)
        return SimulationResult(result_metrics, series, Path(log_dir) if log_dir is not None else None)
    finally:
        if log is not None:
            if world.crash is not None and not crash_logged:
                log.event(world.crash.t_s, f"CRASH ({world.crash.kind}): {world.crash.reason}")
            log.close()


def _snapshot(
    setup: FlightSetup,
    result: CycleResult,
    world: WorldSnapshot,
    states: tuple[VehicleState, VehicleState],
    cycle: ControlCycle,
    wall_times: deque[float],
) -> CycleSnapshot:
    """The dashboard's view of one simulated cycle (``wall_times``: wall clock of the recent cycles)."""
    cmds = result.output.commands
    vehicles = tuple(
        VehicleSnapshot(setup.pair.vehicles[i].name, "sim", True, 0.0, np.array(states[i].pos_m), cmds[i])
        for i in range(2)
    )
    span = wall_times[-1] - wall_times[0] if len(wall_times) > 1 else 0.0
    rate = (len(wall_times) - 1) / span if span > 0.0 else 0.0
    return cycle_snapshot(
        result,
        (vehicles[0], vehicles[1]),
        theta_names=cycle.controller.theta_names,
        payload_pos_m=world.bar.centre_m,
        cycles=cycle.cycles,
        loop_rate_hz=rate,
        paused=cycle.paused,
    )


_DUE_EPS_S = 1e-9
"""The tolerance of :meth:`sitl.DelayLine.pop_due` [s]."""


def _setpoints(
    cmds: tuple[VehicleCommand, VehicleCommand] | None,
) -> tuple[tuple[int, AttitudeSetpoint | None], tuple[int, AttitudeSetpoint | None]]:
    """Both vehicles' setpoints of one queued command pair (None: motors off, disarmed)."""
    out = []
    for i in range(2):
        c = None if cmds is None else cmds[i]
        out.append(
            (i, None if c is None else AttitudeSetpoint(c.roll_rad, c.pitch_rad, c.yaw_rad, c.climb_rate_m_s, c.thrust))
        )
    return out[0], out[1]


def _metric_values(ps: PlanSample, bar: BarPose, cmds: tuple[VehicleCommand, VehicleCommand]) -> tuple[float, ...]:
    """The :data:`METRIC_COLUMNS` of one cycle: the values :func:`_truth_row` gives them."""
    ref = ps.reference
    err = float(np.linalg.norm(np.asarray(ref.pos_m) - np.asarray(bar.centre_m)))
    c0, c1 = cmds
    return (
        ps.mission_t_s,
        err,
        bar.yaw_rad,
        ref.yaw_rad,
        bar.pitch_rad,
        ref.pitch_rad,
        c0.roll_rad,
        c0.pitch_rad,
        c1.roll_rad,
        c1.pitch_rad,
    )


def _truth_row(
    snapshot: WorldSnapshot, ps: PlanSample, out: ControlOutput, measured: tuple[VehicleState, VehicleState]
) -> list[float]:
    bar = snapshot.bar
    v0, v1 = (BodyRecord(v.pos_m, v.vel_m_s, v.euler_rad) for v in snapshot.vehicles)
    vehicles = (v0, v1)
    payload = BodyRecord(bar.centre_m, bar.vel_m_s, (0.0, bar.pitch_rad, bar.yaw_rad))
    row = control_row(ps, out.telemetry, out.commands, vehicles, payload, measured=measured)
    return row + [*snapshot.cable_tension_n, snapshot.payload_mass_kg]


def _write_inputs(log: FlightLog, setup: FlightSetup) -> None:
    try:
        log.write_file("mission.yaml", Path(setup.require_mission().source).read_text(encoding="utf-8"))
    except OSError:
        pass
    log.write_file("config.yaml", yaml.safe_dump(plain_data(setup.pair), sort_keys=False))
    log.write_file("controller.yaml", yaml.safe_dump(plain_data(setup.controller), sort_keys=False))


def _metrics(
    setup: FlightSetup,
    seed: int,
    series: dict[str, np.ndarray],
    crash: Any,
    theta_initial: list[np.ndarray],
    theta_final: list[np.ndarray],
    controller: FormationController,
    world: World,
    wall_s: float,
) -> dict[str, Any]:
    mission = setup.require_mission()
    names = controller.theta_names
    vehicles_mass = sum(v.mass_kg for v in setup.truth.world.vehicles)
    physics_hz = setup.truth.world.physics_rate_hz
    window = (mission.evaluation_start_s, mission.evaluation_end_s)
    result: dict[str, Any] = {
        "mission": mission.name,
        "mission_file": mission.source,
        "controller": setup.controller.name,
        "seed": seed,
        "sim_time_s": round(world.t_s, 3),
        "wall_time_s": round(wall_s, 3),
        "real_time_factor": round(world.t_s / wall_s, 1) if wall_s > 0 else None,
        "crashed": crash is not None,
        "crash_reason": None if crash is None else f"{crash.kind} at t = {crash.t_s:.2f} s: {crash.reason}",
        **M.tracking_metrics(series, window),
        "tilt_at_limit": M.tilt_at_limit(series, window, [v.max_tilt_rad for v in controller.vehicles]),
        "max_payload_accel_des_mps2": round(float(max_acceleration(mission.trajectory)), 3),
        "weight_ratio": round(world.payload_mass_kg / vehicles_mass, 3),
        "control_rate_hz": round(physics_hz / max(1, int(round(physics_hz / setup.control_rate_hz))), 3),
        "params_initial": [M.named_params(names, th) for th in theta_initial],
        "params_final": [M.named_params(names, th) for th in theta_final],
    }
    recoveries = M.mass_event_recovery(
        series.get("mission_t_s", np.zeros(0)), series["payload_error_norm_m"], mission.events
    )
    if recoveries:
        result["mass_event_recovery"] = recoveries
    return result


class SimFaults(WorldFaults):
    """What the mission's events and faults act on in ``groundstation sim``
    (:class:`groundstation.mission.events.FaultTarget`): the physics world, and the motion capture
    (a dropout withholds that body's frames). There are no MAVLink links or batteries here: link
    faults are refused before the flight (:func:`groundstation.mission.checks.refuse_link_faults`)
    and a battery sag costs only its thrust."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.mocap_lost: dict[str, tuple[float, float]] = {}
        """Body name -> (from, until) [s; simulated time] motion capture does not see it."""

    def _no_link(self, *args: object) -> None:
        raise ValueError("link faults need MAVLink links: groundstation sim has none")

    set_packet_loss = _no_link
    set_link_latency = _no_link
    silence_link = _no_link

    def drop_mocap(self, body: str, duration_s: float) -> None:
        t = self.world.t_s
        self.mocap_lost[body] = (t, t + duration_s)

    def sag_battery(
        self, vehicle: int, remaining_percent: float | None, voltage_drop_v: float, thrust_loss: float
    ) -> None:
        if thrust_loss:
            self.world.derate_thrust(vehicle, thrust_loss)

    def visible(self, t_capture_s: float, bodies: dict[str, Any]) -> dict[str, Any]:
        """``bodies`` of a frame captured at ``t_capture_s`` without those lost to a dropout."""
        if not self.mocap_lost:
            return bodies
        return {
            name: pose
            for name, pose in bodies.items()
            if not (name in self.mocap_lost and self.mocap_lost[name][0] <= t_capture_s < self.mocap_lost[name][1])
        }
