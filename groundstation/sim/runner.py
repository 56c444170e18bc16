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

The metrics compare the payload's true pose (its geometric centre, where the controller's eq. (2)
puts it) with the desired pose over the mission's evaluation window.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from groundstation.config import plain_data
from groundstation.core.controller import ControlOutput, FormationController
from groundstation.core.types import VehicleCommand
from groundstation.cycle import ControlCycle, MocapStateTracker
from groundstation.log.flightlog import Column, FlightLog
from groundstation.log.records import BodyRecord, control_columns, control_row
from groundstation.mission import AddMass, max_acceleration
from groundstation.mission.flightplan import PlanSample
from groundstation.setup import FlightSetup
from groundstation.sim import metrics as M
from sitl import AttitudeSetpoint, DelayLine, MocapModel, World, WorldSnapshot

LANDED_EXTRA_S = 1.0
"""Simulated time after the motors stop before the run ends [s]."""
RECOVERY_FLOOR_M = 0.02
"""Recovery after a mass event: back below the pre-event p95 error (10 s before), or this [m]
if that is smaller (so an accurate controller is not failed for a sub-2-cm residual)."""
TOUCHDOWN_TIMEOUT_S = 15.0
"""How long after the plan ends the vehicles may take to touch down before the run gives up [s]."""


@dataclass
class SimulationResult:
    """Outcome of one simulated flight.

    Attributes:
        metrics: the summary (the keys of ``--json``).
        series: logged columns as arrays (name -> values per control cycle).
        log_dir: where the flight log was written, if asked.
    """

    metrics: dict[str, Any]
    series: dict[str, np.ndarray] = field(repr=False)
    log_dir: Path | None = None

    @property
    def crashed(self) -> bool:
        return bool(self.metrics["crashed"])


class _Recorder:
    """Rows in memory (for metrics) and, if asked, in a flight log on disk as the flight goes."""

    def __init__(self, columns: list[Column], log: FlightLog | None) -> None:
        self.columns = columns
        self.rows: list[list[float]] = []
        self.log = log

    def append(self, row: list[float]) -> None:
        self.rows.append(row)
        if self.log is not None:
            self.log.append(row)

    def arrays(self) -> dict[str, np.ndarray]:
        data = np.array(self.rows, dtype=float).reshape(-1, len(self.columns))
        return {c.name: data[:, k] for k, c in enumerate(self.columns)}


def run_simulation(
    setup: FlightSetup,
    *,
    seed: int = 0,
    log_dir: str | Path | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> SimulationResult:
    """Fly ``setup``'s mission in simulation and return its metrics (and write a log if asked).

    ``seed`` seeds every random source (noise, gusts, jitter): the same setup and seed give the
    same flight, bit for bit.
    """
    wall_start = time.perf_counter()
    mission = setup.require_mission()
    truth = setup.truth
    plan = setup.flight_plan()
    start = plan.start_pose
    world = World(truth.world, seed=seed, bar_centre_m=(start.position_m[0], start.position_m[1], 0.0),
                  bar_yaw_rad=start.yaw_rad)
    if mission.scenario is not None:
        mission.scenario.apply_start(world)
    rate = truth.world.physics_rate_hz
    mocap = MocapModel(truth.mocap.rate_hz, truth.mocap.latency_s, truth.mocap.pos_noise_m, truth.mocap.att_noise_rad,
                       seed=seed + 1, physics_rate_hz=rate)
    delay: DelayLine[tuple[VehicleCommand, VehicleCommand] | None] = DelayLine(
        truth.command_latency_s, truth.command_jitter_s, seed=seed + 2)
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
    log = FlightLog(log_dir, columns) if log_dir is not None else None
    recorder = _Recorder(columns, log)
    if log is not None:
        _write_inputs(log, setup)
    last_telemetry = None
    last_commands: tuple[VehicleCommand, VehicleCommand] | None = None
    crash_logged = False

    def apply_due(t_s: float) -> None:
        for cmds in delay.pop_due(t_s):
            for i in range(2):
                c = None if cmds is None else cmds[i]  # None: motors off (disarmed)
                world.set_setpoint(i, None if c is None else AttitudeSetpoint(
                    c.roll_rad, c.pitch_rad, c.yaw_rad, c.climb_rate_m_s, c.thrust))

    def apply_events(tick: int) -> None:
        nonlocal next_event
        while next_event < len(event_ticks) and event_ticks[next_event][0] <= tick:
            ev = event_ticks[next_event][1]
            ev.apply(world)
            if log is not None:
                log.event(world.t_s, f"event: {ev.describe()}")
            next_event += 1

    try:
        tick = 0
        snapshot = world.snapshot()
        mocap.feed(snapshot)
        while tick < end_tick and world.crash is None:
            # --- control cycle at this tick --------------------------------------------------
            t = tick / rate
            apply_due(t)
            tracker.update((f.t_capture_s, f.bodies) for f in mocap.pop_available(t))
            if motors_off_tick is not None:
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
                result = cycle.step((s0, s1))
                out = result.output
                if result.phase_changed and log is not None:
                    log.event(t, f"phase: {result.plan.phase.value}")
                if last_telemetry is None:
                    theta_initial = [np.asarray(th, dtype=float) for th in out.telemetry.theta]
                last_telemetry = out.telemetry
                last_commands = out.commands
                delay.push(t, out.commands)
                recorder.append(_truth_row(snapshot, result.plan, out))
                if result.touched_down:
                    motors_off_tick = tick
            if progress is not None and tick % (control_ticks * 30) == 0:
                progress(min(t, plan.duration_s), plan.duration_s)
            # --- physics until the next control tick ------------------------------------------
            next_control = tick + control_ticks
            while tick < next_control and world.crash is None:
                stop = min(next_control, mocap.next_capture_tick(tick + 1))
                due = delay.next_due_s()
                if due is not None:
                    stop = min(stop, max(tick + 1, int(math.ceil(due * rate - 1e-9))))
                if next_event < len(event_ticks):
                    stop = min(stop, max(tick + 1, event_ticks[next_event][0]))
                world.step(stop - tick)
                tick = stop
                apply_events(tick)
                apply_due(tick / rate)
                if mocap.is_capture_tick(tick) or tick == next_control:
                    snapshot = world.snapshot()
                    mocap.feed(snapshot)
        crash = world.crash
        if crash is not None and log is not None:
            log.event(crash.t_s, f"CRASH ({crash.kind}): {crash.reason}")
            crash_logged = True
        series = recorder.arrays()
        theta_final = [np.asarray(th, dtype=float) for th in last_telemetry.theta] if last_telemetry else theta_initial
        result_metrics = _metrics(setup, seed, series, crash, theta_initial or [np.zeros(0), np.zeros(0)], theta_final,
                                  controller, world, time.perf_counter() - wall_start)
        result_metrics["landed"] = crash is None and motors_off_tick is not None
        if crash is None and motors_off_tick is None and log is not None:
            log.event(world.t_s, f"no touchdown within {TOUCHDOWN_TIMEOUT_S:.0f} s after the plan ended")
        if log is not None:
            log.write_metrics(result_metrics)
        return SimulationResult(result_metrics, series, Path(log_dir) if log_dir is not None else None)
    finally:
        if log is not None:
            if world.crash is not None and not crash_logged:
                log.event(world.crash.t_s, f"CRASH ({world.crash.kind}): {world.crash.reason}")
            log.close()


def _truth_row(snapshot: WorldSnapshot, ps: PlanSample, out: ControlOutput) -> list[float]:
    bar = snapshot.bar
    v0, v1 = (BodyRecord(v.pos_m, v.vel_m_s, v.euler_rad) for v in snapshot.vehicles)
    vehicles = (v0, v1)
    payload = BodyRecord(bar.centre_m, bar.vel_m_s, (0.0, bar.pitch_rad, bar.yaw_rad))
    row = control_row(ps, out.telemetry, out.commands, vehicles, payload)
    return row + [*snapshot.cable_tension_n, snapshot.payload_mass_kg]


def _write_inputs(log: FlightLog, setup: FlightSetup) -> None:
    try:
        log.write_file("mission.yaml", Path(setup.require_mission().source).read_text(encoding="utf-8"))
    except OSError:
        pass
    log.write_file("config.yaml", yaml.safe_dump(plain_data(setup.pair), sort_keys=False))
    log.write_file("controller.yaml", yaml.safe_dump(plain_data(setup.controller), sort_keys=False))


def _metrics(setup: FlightSetup, seed: int, series: dict[str, np.ndarray], crash: Any, theta_initial: list[np.ndarray],
             theta_final: list[np.ndarray], controller: FormationController, world: World, wall_s: float) -> dict[str, Any]:
    mission = setup.require_mission()
    mt = series.get("mission_t_s", np.zeros(0))
    window = (mt >= mission.evaluation_start_s) & (mt <= mission.evaluation_end_s)
    err = series["payload_error_norm_m"][window] if mt.size else np.zeros(0)
    yaw_err = np.degrees(M.wrapped_difference(series["payload_yaw_rad"], series["payload_des_yaw_rad"]))[window] if mt.size else np.zeros(0)
    pitch_err = np.degrees(series["payload_pitch_rad"] - series["payload_des_pitch_rad"])[window] if mt.size else np.zeros(0)
    names = controller.theta_names
    vehicles_mass = sum(v.mass_kg for v in setup.truth.world.vehicles)
    physics_hz = setup.truth.world.physics_rate_hz
    eval_duration = mission.evaluation_end_s - mission.evaluation_start_s
    flown_eval_s = float(mt[window][-1] - mt[window][0]) if np.any(window) else 0.0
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
        "evaluation_window_s": [mission.evaluation_start_s, mission.evaluation_end_s],
        "evaluation_covered": round(flown_eval_s / eval_duration, 3) if eval_duration > 0 else 0.0,
        "payload_error_norm_m": M.error_stats(err).as_dict(),
        "payload_yaw_error_deg": M.error_stats(yaw_err).as_dict(),
        "payload_pitch_error_deg": M.error_stats(pitch_err).as_dict(),
        "max_payload_accel_des_mps2": round(float(max_acceleration(mission.trajectory)), 3),
        "weight_ratio": round(world.payload_mass_kg / vehicles_mass, 3),
        "control_rate_hz": round(physics_hz / max(1, int(round(physics_hz / setup.control_rate_hz))), 3),
        "params_initial": [_named(names, th) for th in theta_initial],
        "params_final": [_named(names, th) for th in theta_final],
    }
    recoveries = []
    t_mission = mt
    for ev in mission.events:
        if isinstance(ev, AddMass) and t_mission.size:
            before = (t_mission >= ev.t_s - 10.0) & (t_mission < ev.t_s)
            if np.any(before):
                baseline = max(M.error_stats(series["payload_error_norm_m"][before]).p95, RECOVERY_FLOOR_M)
                rec = M.recovery_time_s(t_mission, series["payload_error_norm_m"], ev.t_s, baseline)
                recoveries.append({"t_s": ev.t_s, "mass_kg": ev.mass_kg, "baseline_p95_m": round(baseline, 4),
                                   "recovery_s": None if math.isinf(rec) else round(rec, 2)})
    if recoveries:
        result["mass_event_recovery"] = recoveries
    return result


def _named(names: tuple[str, ...], values: np.ndarray) -> dict[str, float]:
    return {n: round(float(x), 6) for n, x in zip(names, values)}
