"""The control cycle shared by the simulation runner and the live ground station.

Three pieces, each used by both ``groundstation sim`` (:mod:`groundstation.sim.runner`) and
``groundstation fly`` (:mod:`groundstation.runtime.flight`), so that a simulated flight exercises
the very code a live one runs:

* :class:`MocapStateTracker` - measurement to state: timestamped motion-capture poses of both
  vehicles become :class:`VehicleState` s, with the velocity estimated from the positions.
* :class:`ControlCycle` - one cycle: the flight plan sampled at the measurement time, the pure
  control core stepped, phase changes and touchdown detected.
* :class:`CycleSchedule` - when a measurement starts a cycle, on the measurement clock.

The operator's actions (pause, resume, land, quit, kill: the dashboard's keys) reach the plan
through :meth:`ControlCycle.request`, at a measurement time, before the cycle of that measurement
(:class:`groundstation.mission.flightplan.OperatedPlan`); :class:`OperatorInbox` carries them from
the keyboard to the loop. :class:`CycleSnapshot` is what the dashboard shows after a cycle, built
alike by both.

The simulator decides when to run a cycle from its integer physics ticks (it knows the exact
time; a cycle every ``physics_rate / control_rate`` ticks), the live ground station from the
measurement clock with :class:`CycleSchedule`; both then run the same :class:`ControlCycle`.
Nothing here reads a clock or touches a socket.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from groundstation.core.controller import ControllerState, ControlOutput, FormationController
from groundstation.core.estimator import VelocityEstimator, VelocityEstimatorParams
from groundstation.core.quaternion import yaw_from_quat
from groundstation.core.types import VehicleCommand, VehicleState
from groundstation.mission.flightplan import (
    ActionOutcome,
    FlightPlan,
    OperatedPlan,
    OperatorAction,
    Phase,
    PlanSample,
    TouchdownDetector,
)
from groundstation.sim.metrics import command_at_tilt_limit, tilt_limit_thresholds

VEHICLE_BODIES = ("vehicle0", "vehicle1")
"""Rigid-body names of the two vehicles, index 0 the paper's vehicle 1 (every source uses these)."""
PAYLOAD_BODY = "payload"
"""Rigid-body name of the bar, when the motion capture tracks it."""


class MocapStateTracker:
    """Motion-capture poses of both vehicles -> the latest :class:`VehicleState` of each.

    Velocities come from the positions (:class:`VelocityEstimator`); a vehicle has a state once its
    estimate rests on two samples. A batch of frames that arrived together is fitted once per
    vehicle, on its newest frame (the older ones are stored: the same estimate, less work).
    """

    def __init__(self, params: VelocityEstimatorParams) -> None:
        self._estimators = [VelocityEstimator(params) for _ in VEHICLE_BODIES]
        self._states: list[VehicleState | None] = [None, None]

    def update(self, frames: Iterable[tuple[float, Mapping[str, Any]]]) -> tuple[bool, bool]:
        """Add frames ``(capture time [s], {body name: pose with pos_m and quat_wxyz})``, oldest
        first. Returns, per vehicle, whether its state changed."""
        batch = list(frames)
        changed = [False, False]
        for i, body in enumerate(VEHICLE_BODIES):
            seen = [(t, bodies[body]) for t, bodies in batch if body in bodies]
            if not seen:
                continue
            estimator = self._estimators[i]
            vel = np.zeros(3)
            for k, (t_capture, pose) in enumerate(seen):
                vel = estimator.update(t_capture, pose.pos_m, fit=k == len(seen) - 1)
            if estimator.valid:
                t_capture, pose = seen[-1]
                self._states[i] = VehicleState(
                    t_capture, pose.pos_m, vel, yaw_from_quat(pose.quat_wxyz), pose.quat_wxyz
                )
                changed[i] = True
        return (changed[0], changed[1])

    def states(self) -> tuple[VehicleState | None, VehicleState | None]:
        """The latest state of each vehicle (None until it has one)."""
        return (self._states[0], self._states[1])

    @property
    def ready(self) -> bool:
        """Both vehicles have a state."""
        return self._states[0] is not None and self._states[1] is not None


@dataclass(frozen=True)
class CycleResult:
    """What one control cycle produced.

    Attributes:
        plan: the flight plan sampled at the measurement time.
        output: the control core's commands, new state and telemetry.
        phase_changed: the flight phase differs from the previous cycle's.
        touched_down: in the landed phase, both vehicles have been down long enough.
        tilt_at_limit: per vehicle, the fraction of the last :data:`TILT_WINDOW_S` of cycles
            whose commanded tilt was at the vehicle's limit (:class:`TiltLimitMonitor`).
    """

    plan: PlanSample
    output: ControlOutput
    phase_changed: bool
    touched_down: bool
    tilt_at_limit: tuple[float, float] = (math.nan, math.nan)


TILT_WINDOW_S = 5.0
"""How far back the live fraction of cycles at the tilt limit looks [s; measurement clock]."""


class TiltLimitMonitor:
    """Per vehicle, the fraction of the recent cycles (the last ``window_s`` of measurement time)
    whose commanded tilt was at the vehicle's limit (``sim.metrics.command_at_tilt_limit``, the
    criterion of the flight's ``tilt_at_limit``), for the operator: a loop at its limit that long
    is oscillating or short of tilt, even while the payload error is small. About 1 us a cycle."""

    def __init__(self, max_tilt_rad: tuple[float, float], window_s: float = TILT_WINDOW_S) -> None:
        if not window_s > 0.0:
            raise ValueError(f"window_s: must be > 0, got {window_s!r}")
        self.window_s = window_s
        self._thresholds = (tilt_limit_thresholds(max_tilt_rad[0]), tilt_limit_thresholds(max_tilt_rad[1]))
        self._cycles: deque[tuple[float, bool, bool]] = deque()
        self._at0 = 0
        self._at1 = 0

    def update(self, t_s: float, commands: tuple[VehicleCommand, VehicleCommand]) -> tuple[float, float]:
        """Book the commands of the cycle at ``t_s`` [s]; the fractions over the window."""
        c0, c1 = commands
        a0 = command_at_tilt_limit(c0.roll_rad, c0.pitch_rad, self._thresholds[0])
        a1 = command_at_tilt_limit(c1.roll_rad, c1.pitch_rad, self._thresholds[1])
        cycles = self._cycles
        cycles.append((t_s, a0, a1))
        self._at0 += a0
        self._at1 += a1
        start = t_s - self.window_s
        while cycles[0][0] <= start:
            _, old0, old1 = cycles.popleft()
            self._at0 -= old0
            self._at1 -= old1
        n = len(cycles)
        return (self._at0 / n, self._at1 / n)


class ControlCycle:
    """The flight plan and the pure control core, stepped once per measurement cycle.

    Args:
        controller: the control core.
        plan: the flight plan (take-off ... landing around the mission).
        clock_origin_s: measurement time of the plan's t = 0 [s]; None: the first cycle's
            measurement time (a live flight, whose clock starts anywhere).
    """

    def __init__(
        self, controller: FormationController, plan: FlightPlan, *, clock_origin_s: float | None = None
    ) -> None:
        self.controller = controller
        self.plan = plan
        self.operated = OperatedPlan(plan)
        self.state: ControllerState = controller.initial_state()
        self.clock_origin_s = clock_origin_s
        self.phase: Phase = Phase.TAKEOFF
        self.cycles = 0
        self._touchdown = TouchdownDetector()
        self._tilt = TiltLimitMonitor((controller.vehicles[0].max_tilt_rad, controller.vehicles[1].max_tilt_rad))

    def plan_time_s(self, t_meas_s: float) -> float:
        """The plan clock at measurement time ``t_meas_s`` [s]."""
        origin = self.clock_origin_s if self.clock_origin_s is not None else t_meas_s
        return t_meas_s - origin

    def request(self, action: OperatorAction, t_meas_s: float) -> ActionOutcome:
        """An operator's action at measurement time ``t_meas_s`` [s], before that measurement's
        cycle (see :class:`OperatedPlan`; a request before the first cycle starts the plan clock)."""
        if self.clock_origin_s is None:
            self.clock_origin_s = t_meas_s
        return self.operated.request(action, t_meas_s - self.clock_origin_s)

    @property
    def paused(self) -> bool:
        """The operator has paused the plan."""
        return self.operated.paused

    @property
    def killed(self) -> bool:
        """The operator has killed the flight (motors off): no more cycles."""
        return self.operated.killed

    def step(self, states: tuple[VehicleState, VehicleState]) -> CycleResult:
        """One cycle on the vehicles' latest states (the older one's time is the cycle's time).

        Raises:
            NonFiniteInputError: a measurement is not finite (the caller's failsafe decides).
        """
        t_meas = min(states[0].t_s, states[1].t_s)
        if self.clock_origin_s is None:
            self.clock_origin_s = t_meas
        ps = self.operated.sample(t_meas - self.clock_origin_s)
        out = self.controller.step(
            states,
            ps.reference,
            self.state,
            lift_offset_m=ps.lift_offset_m,
            lift_offset_rate_m_s=ps.lift_offset_rate_m_s,
            hold_adaptation=ps.near_ground,
        )
        self.state = out.state
        self.cycles += 1
        changed = ps.phase is not self.phase
        self.phase = ps.phase
        touched = ps.phase is Phase.LANDED and self._touchdown.update(
            t_meas, (float(states[0].pos_m[2]), float(states[1].pos_m[2])), (_vz(states[0]), _vz(states[1]))
        )
        return CycleResult(ps, out, changed, touched, self._tilt.update(t_meas, out.commands))


def _vz(state: VehicleState) -> float:
    v = float(state.vel_m_s[2])
    return v if math.isfinite(v) else 0.0


class CycleSchedule:
    """When a new measurement starts a control cycle, on the measurement clock.

    ``period_s`` apart on a schedule: a measurement within a quarter period of the due time
    counts, and the next cycle is due one period later (re-anchored after a gap), so that a 120 Hz
    motion-capture stream gives 100 cycles/s at 100 Hz, not every other frame. With
    ``every_measurement`` (a lockstep simulator, whose step is the period rounded to its ticks and
    which only advances when it receives a setpoint) every new measurement at least half a period
    on starts a cycle.
    """

    def __init__(self, period_s: float, *, every_measurement: bool = False) -> None:
        if not period_s > 0.0:
            raise ValueError(f"period_s: must be > 0, got {period_s!r}")
        self.period_s = period_s
        self.every_measurement = every_measurement
        self.last_t_s = -math.inf
        self._next_due_s = -math.inf

    def due(self, t_meas_s: float) -> bool:
        """Whether a measurement at ``t_meas_s`` starts a cycle."""
        if t_meas_s <= self.last_t_s:
            return False
        if self.every_measurement:
            return t_meas_s - self.last_t_s >= 0.5 * self.period_s
        return t_meas_s >= self._next_due_s - 0.25 * self.period_s

    def done(self, t_meas_s: float) -> None:
        """Book a cycle run on the measurement at ``t_meas_s``."""
        self.last_t_s = t_meas_s
        p = self.period_s
        self._next_due_s = self._next_due_s + p if t_meas_s - self._next_due_s < p else t_meas_s + p


class OperatorInbox:
    """Operator actions on their way from the keyboard to the control loop: ``put`` from any
    thread or task, ``drain`` in the loop (oldest first). Thread-safe (a deque's append and
    popleft are atomic)."""

    def __init__(self) -> None:
        self._queue: deque[OperatorAction] = deque()

    def put(self, action: OperatorAction) -> None:
        self._queue.append(OperatorAction(action))

    def drain(self) -> list[OperatorAction]:
        """Every action put since the last drain."""
        out = []
        while self._queue:
            out.append(self._queue.popleft())
        return out

    def __len__(self) -> int:
        return len(self._queue)


@dataclass(frozen=True)
class VehicleSnapshot:
    """One vehicle as the dashboard shows it after a control cycle.

    Attributes:
        name: the config's name of the vehicle.
        mode: the PX4 mode it reports (None before its first heartbeat; ``sim`` in simulation).
        armed: whether it reports armed (None: unknown).
        link_age_s: time since its last heartbeat [s].
        pos_m: measured position [m; world ENU].
        command: the setpoint just sent.
    """

    name: str
    mode: str | None
    armed: bool | None
    link_age_s: float
    pos_m: np.ndarray
    command: VehicleCommand


@dataclass(frozen=True)
class CycleSnapshot:
    """What the dashboard shows after a control cycle (plain values, copied).

    Attributes:
        t_s, mission_t_s: plan and mission clocks [s].
        phase: flight phase name.
        q_tilde: formation error (eq. (3)'s ``q_des - q``) [m, rad].
        payload_error_m: |desired - measured payload position| [m] (NaN when not measured).
        vehicles: both vehicles.
        theta_names, theta: the adapted parameters of each vehicle.
        cycles: control cycles run so far.
        loop_rate_hz: recent rate of the control loop [Hz].
        paused: the operator has paused the plan.
        latency_ms: recent worst time from a measurement to its setpoints on the wire [ms]
            (NaN: not measured, e.g. in simulation).
        late_cycles: cycles whose setpoints went out later than one control period.
        failsafe: the failsafe in force, one line ("" none; live flights).
        measurement_age_ms: age of the measurement this cycle acted on, from capture [ms] (NaN:
            not measured).
        dropped_frames: stale measurements dropped so far (superseded before a cycle used them).
        tilt_at_limit: per vehicle, the fraction of the last :data:`TILT_WINDOW_S` of cycles with
            the commanded tilt at its limit (NaN: none yet).
    """

    t_s: float
    mission_t_s: float
    phase: str
    q_tilde: np.ndarray
    payload_error_m: float
    vehicles: tuple[VehicleSnapshot, VehicleSnapshot]
    theta_names: tuple[str, ...]
    theta: tuple[np.ndarray, np.ndarray]
    cycles: int
    loop_rate_hz: float
    paused: bool = False
    latency_ms: float = math.nan
    late_cycles: int = 0
    failsafe: str = ""
    measurement_age_ms: float = math.nan
    dropped_frames: int = 0
    tilt_at_limit: tuple[float, float] = (math.nan, math.nan)


def cycle_snapshot(
    result: CycleResult,
    vehicles: tuple[VehicleSnapshot, VehicleSnapshot],
    *,
    theta_names: tuple[str, ...],
    payload_pos_m: Any | None,
    cycles: int,
    loop_rate_hz: float,
    paused: bool = False,
    latency_ms: float = math.nan,
    late_cycles: int = 0,
    failsafe: str = "",
    measurement_age_ms: float = math.nan,
    dropped_frames: int = 0,
) -> CycleSnapshot:
    """The dashboard's :class:`CycleSnapshot` of one cycle (``payload_pos_m``: the measured or
    true payload centre, None when not measured)."""
    ps, tel = result.plan, result.output.telemetry
    err = (
        float(np.linalg.norm(np.asarray(ps.reference.pos_m) - np.asarray(payload_pos_m, dtype=float)))
        if payload_pos_m is not None
        else math.nan
    )
    return CycleSnapshot(
        t_s=ps.t_s,
        mission_t_s=ps.mission_t_s,
        phase=ps.phase.value,
        q_tilde=np.array(tel.q_tilde if tel.q_tilde is not None else np.full(6, np.nan)),
        payload_error_m=err,
        vehicles=vehicles,
        theta_names=theta_names,
        theta=(np.array(tel.theta[0]), np.array(tel.theta[1])),
        cycles=cycles,
        loop_rate_hz=loop_rate_hz,
        paused=paused,
        latency_ms=latency_ms,
        late_cycles=late_cycles,
        failsafe=failsafe,
        measurement_age_ms=measurement_age_ms,
        dropped_frames=dropped_frames,
        tilt_at_limit=result.tilt_at_limit,
    )
