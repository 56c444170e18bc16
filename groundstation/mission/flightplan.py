"""The whole flight around a mission: take-off, lift, mission, hold, set-down, landing.

Every paper task starts with both vehicles and the bar on the floor (issue 2). The plan gives,
at any time of the plan clock, the payload reference and the ``lift_offset_m`` of the formation
(how far the vehicles are above the height at which the cables are just taut):

=========  ===========================================================================
phase      what happens
=========  ===========================================================================
take-off   payload reference resting on the floor; ``lift_offset_m`` rises smoothly from
           ``-(l + bar rest height)`` (vehicles on the floor, cables slack) to 0 (cables just
           taut): the paper's lifting mode begins
lift       the payload reference goes smoothly from the floor to the mission's first pose
           (pitch from 0 to the mission's pitch): cables take the load
mission    the mission's own trajectory (mission clock = plan clock - ``mission_start_s``)
hold       at the mission's last pose
set-down   smoothly down to the floor below the last pose, pitch back to 0
landing    ``lift_offset_m`` back to ``-(l + bar rest height)``: the vehicles descend beside
           the bar and touch down; then the motors are stopped
=========  ===========================================================================

The same plan is flown by ``groundstation sim`` and by the live ground station.

:class:`OperatedPlan` puts a plan under the operator's keys (pause, resume, land, quit, kill): a
small state machine on the plan clock, with no clock of its own (see its docstring).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from groundstation.core.types import PayloadReference, record
from groundstation.core.validation import non_negative, positive, validate_fields
from groundstation.mission.trajectories import Pose, Segment, Trajectory, goto, hold


class Phase(str, Enum):
    TAKEOFF = "takeoff"
    LIFT = "lift"
    MISSION = "mission"
    HOLD = "hold"
    SETDOWN = "setdown"
    LAND = "land"
    LANDED = "landed"
    PAUSED = "paused"


LIFT_MAX_SPEED_M_S = 0.4
LIFT_MAX_ACC_M_S2 = 0.3
LIFT_MAX_ANGULAR_RATE_RAD_S = math.radians(20.0)
"""Limits of the lift when the bar starts away from the mission's first pose (at least ``lift_s``)."""

TOUCHDOWN_DESCENT_M_S = 0.2
TOUCHDOWN_DEPTH_M = 0.5
"""After the plan, the vehicles' reference keeps sinking at this speed, to this depth below the floor."""

NEAR_GROUND_M = 0.3
"""Below this commanded vehicle height the vehicles may touch the floor: adaptation is held."""

PHASE_CODES = {p: i for i, p in enumerate(Phase)}
"""Numeric code of each phase, for logs (``phase_1`` column)."""


@dataclass(frozen=True)
class FlightPlanParams:
    """Durations [s] of the phases around the mission.

    Attributes:
        takeoff_s: vehicles climb from the floor until the cables are just taut.
        settle_s: pause with the cables taut and the bar still on the floor.
        lift_s: payload from the floor to the mission's first pose (at least; longer when the bar
            starts away from below that pose).
        hold_s: hold at the mission's last pose.
        setdown_s: payload from the last pose down to the floor.
        land_s: vehicles descend to the floor beside the bar.
        bar_rest_height_m: height of the bar's centre when it rests on the floor.
    """

    takeoff_s: float = positive(4.0)
    settle_s: float = non_negative(1.0)
    lift_s: float = positive(4.0)
    hold_s: float = non_negative(2.0)
    setdown_s: float = positive(4.0)
    land_s: float = positive(4.0)
    bar_rest_height_m: float = non_negative(0.01)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class PlanSample:
    """The plan at one instant.

    Attributes:
        t_s: plan clock [s] (0 = start of take-off).
        mission_t_s: the mission clock [s] (negative before the mission starts).
        phase: the flight phase.
        reference: the payload reference (its ``t_s`` is the plan clock).
        lift_offset_m: vertical offset of the formation [m] (see the module docstring).
        lift_offset_rate_m_s: its time derivative [m/s].
        vehicle_height_m: height the formation reference puts the vehicles at for a level bar [m].
    """

    t_s: float
    mission_t_s: float
    phase: Phase
    reference: PayloadReference
    lift_offset_m: float
    lift_offset_rate_m_s: float
    vehicle_height_m: float

    @property
    def near_ground(self) -> bool:
        """The vehicles are commanded close to the floor (take-off start, landing end)."""
        return self.vehicle_height_m < NEAR_GROUND_M


def _smoothstep5(tau: float) -> tuple[float, float]:
    """Quintic rest-to-rest profile on [0, 1]: value and d/dtau (zero velocity and acceleration at the ends)."""
    x = min(max(tau, 0.0), 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x)), 30.0 * x * x * (1.0 - x) ** 2


class FlightPlan:
    """A mission wrapped in take-off, lift, hold, set-down and landing (see module docstring)."""

    def __init__(
        self,
        mission_trajectory: Trajectory,
        cable_length_m: float,
        params: FlightPlanParams | None = None,
        *,
        bar_start: Pose | None = None,
    ) -> None:
        """``bar_start``: where the bar lies on the floor before take-off (position of its centre
        and yaw; default: right below the mission's first pose). A live flight starts from where
        the bar really is; the lift then also carries it to the mission's first pose."""
        self.params = params or FlightPlanParams()
        p = self.params
        if not cable_length_m > 0.0:
            raise ValueError(f"cable_length_m: must be > 0, got {cable_length_m!r}")
        self.trajectory = mission_trajectory
        self.cable_length_m = float(cable_length_m)
        start = Pose.of(mission_trajectory.sample(0.0))
        end = Pose.of(mission_trajectory.sample(mission_trajectory.duration_s))
        if bar_start is None:
            bar_start = Pose((start.position_m[0], start.position_m[1], p.bar_rest_height_m), start.yaw_rad, 0.0)
        self.floor_start = Pose(
            (bar_start.position_m[0], bar_start.position_m[1], p.bar_rest_height_m), bar_start.yaw_rad, 0.0
        )
        self.floor_end = Pose((end.position_m[0], end.position_m[1], p.bar_rest_height_m), end.yaw_rad, 0.0)
        self._ground_offset_m = -(self.cable_length_m + p.bar_rest_height_m)

        self._takeoff = hold(
            p.takeoff_s + p.settle_s, position_m=self.floor_start.position_m, previous=self.floor_start
        )
        self._lift = goto(
            start.position_m,
            previous=self.floor_start,
            max_speed_m_s=LIFT_MAX_SPEED_M_S,
            max_acc_m_s2=LIFT_MAX_ACC_M_S2,
            max_angular_rate_rad_s=LIFT_MAX_ANGULAR_RATE_RAD_S,
            yaw_rad=start.yaw_rad,
            pitch_rad=start.pitch_rad,
        )
        if self._lift.duration_s < p.lift_s:
            self._lift = goto(
                start.position_m,
                previous=self.floor_start,
                duration_s=p.lift_s,
                yaw_rad=start.yaw_rad,
                pitch_rad=start.pitch_rad,
            )
        self._hold: Segment | None = hold(p.hold_s, previous=end) if p.hold_s > 0.0 else None
        self._setdown = goto(
            self.floor_end.position_m, previous=end, duration_s=p.setdown_s, yaw_rad=end.yaw_rad, pitch_rad=0.0
        )
        self._land = hold(p.land_s, previous=self.floor_end)

        self.lift_start_s = p.takeoff_s + p.settle_s
        self.mission_start_s = self.lift_start_s + self._lift.duration_s
        self.mission_end_s = self.mission_start_s + mission_trajectory.duration_s
        self.setdown_start_s = self.mission_end_s + p.hold_s
        self.land_start_s = self.setdown_start_s + p.setdown_s
        self.duration_s = self.land_start_s + p.land_s

    @property
    def start_pose(self) -> Pose:
        """Where the bar rests on the floor before take-off."""
        return self.floor_start

    def sample(self, t_s: float) -> PlanSample:
        """The plan at plan time ``t_s`` (clamped to the plan, except that after its end the
        vehicles' reference keeps sinking into the floor until touchdown: ``Phase.LANDED``)."""
        p = self.params
        t_raw = float(t_s)
        t = min(max(t_raw, 0.0), self.duration_s)
        offset, offset_rate = 0.0, 0.0
        if t < self.lift_start_s:
            phase = Phase.TAKEOFF
            ref = self._takeoff.sample(t)
            s, ds = _smoothstep5(t / p.takeoff_s)
            offset = self._ground_offset_m * (1.0 - s)
            offset_rate = -self._ground_offset_m * ds / p.takeoff_s
        elif t < self.mission_start_s:
            phase, ref = Phase.LIFT, self._lift.sample(t - self.lift_start_s)
        elif t < self.mission_end_s:
            phase, ref = Phase.MISSION, self.trajectory.sample(t - self.mission_start_s)
        elif t < self.setdown_start_s and self._hold is not None:
            phase, ref = Phase.HOLD, self._hold.sample(t - self.mission_end_s)
        elif t < self.land_start_s:
            phase, ref = Phase.SETDOWN, self._setdown.sample(t - self.setdown_start_s)
        else:
            tl = t - self.land_start_s
            phase = Phase.LAND if t < self.duration_s else Phase.LANDED
            ref = self._land.sample(tl)
            s, ds = _smoothstep5(tl / p.land_s)
            offset = self._ground_offset_m * s
            offset_rate = self._ground_offset_m * ds / p.land_s
            if t_raw > self.duration_s:
                # Landed phase: keep descending slowly into the floor until touchdown is detected
                # (as PX4's land mode does), whatever the hover estimate: a vehicle that floats a
                # few cm up (lighter without the bar) is pushed down.
                extra, offset_rate = _touchdown_sink(t_raw - self.duration_s)
                offset -= extra
                t = t_raw
        ref = _retime(ref, t)
        height = float(ref.pos_m[2]) + self.cable_length_m + offset
        return PlanSample(t, t - self.mission_start_s, phase, ref, offset, offset_rate, height)


def _touchdown_sink(after_s: float) -> tuple[float, float]:
    """After the landing phase: how far below the landing's end the vehicles' reference is [m],
    and its rate [m/s] (``after_s``: time since the landing phase ended [s])."""
    extra = min(TOUCHDOWN_DESCENT_M_S * after_s, TOUCHDOWN_DEPTH_M)
    return extra, -TOUCHDOWN_DESCENT_M_S if extra < TOUCHDOWN_DEPTH_M else 0.0


def _retime(ref: PayloadReference, t_s: float) -> PayloadReference:
    # as replace(ref, t_s=t_s), without the frozen __init__ (PayloadReference has no
    # __post_init__: nothing to check is skipped); once per control cycle
    return ref if ref.t_s == t_s else record(PayloadReference, {**ref.__dict__, "t_s": t_s})


class TouchdownDetector:
    """Both vehicles down: measured height below ``max_height_m`` and vertical speed below
    ``max_speed_m_s`` for ``hold_s`` of measurement time. Only then are the motors stopped."""

    def __init__(self, max_height_m: float = 0.08, max_speed_m_s: float = 0.2, hold_s: float = 0.5) -> None:
        self.max_height_m = max_height_m
        self.max_speed_m_s = max_speed_m_s
        self.hold_s = hold_s
        self._since: float | None = None

    def update(self, t_s: float, heights_m: tuple[float, ...], climb_rates_m_s: tuple[float, ...]) -> bool:
        """Feed one measurement of every vehicle; True once they have all been down for ``hold_s``."""
        down = all(h < self.max_height_m for h in heights_m) and all(
            abs(v) < self.max_speed_m_s for v in climb_rates_m_s
        )
        if not down:
            self._since = None
            return False
        if self._since is None:
            self._since = t_s
        return t_s - self._since >= self.hold_s


# -- the operator's actions -------------------------------------------------------------------

OPERATOR_LAND_MIN_S = 0.5
"""Shortest landing phase of an operator's landing (from a take-off barely begun) [s]."""


class OperatorAction(str, Enum):
    """What the operator asks for (the dashboard's keys)."""

    PAUSE = "pause"
    RESUME = "resume"
    TOGGLE_PAUSE = "pause/resume"
    LAND = "land"
    QUIT = "quit"
    KILL = "kill"
    RECOVER = "recover"
    """Resume from a failsafe hold (the ``r`` key; the live ground station checks the cause has
    cleared, :meth:`groundstation.runtime.failsafe.FailsafeMonitor.recover`); to the plan a resume."""


@dataclass(frozen=True)
class ActionOutcome:
    """What one request did.

    Attributes:
        requested: the action asked for.
        action: the action done (``TOGGLE_PAUSE`` resolved into ``PAUSE`` or ``RESUME``).
        accepted: whether the plan changed (a refused request changes nothing).
        t_s: plan clock of the request [s].
        text: one line for the operator and the log.
    """

    requested: OperatorAction
    action: OperatorAction
    accepted: bool
    t_s: float
    text: str


def _at_rest(ref: PayloadReference) -> PayloadReference:
    """``ref``'s pose with every derivative zero (a reference that holds still)."""
    return replace(
        ref,
        vel_m_s=np.zeros(3),
        acc_m_s2=np.zeros(3),
        jerk_m_s3=np.zeros(3),
        snap_m_s4=np.zeros(3),
        yaw_rate_rad_s=0.0,
        yaw_acc_rad_s2=0.0,
        pitch_rate_rad_s=0.0,
        pitch_acc_rad_s2=0.0,
    )


class _Ending:
    """The operator's end of the flight from a pose at rest: [hold], set-down, landing, landed,
    as the plan's own phases do it, on the plan's progress clock from ``start_s``.

    The bar is set down only if it is lifted (cables taut and the bar above the floor or tilted);
    during take-off (bar on the floor, vehicles below the taut height) only the landing remains,
    shortened in proportion to the height the vehicles have climbed.
    """

    def __init__(self, plan: FlightPlan, start_s: float, pose: Pose, offset_m: float, hold_s: float) -> None:
        p = plan.params
        self.start_s = start_s
        ground = plan._ground_offset_m
        self.ground_offset_m = ground
        lifted = offset_m > -1e-9 and (pose.position_m[2] > p.bar_rest_height_m + 1e-3 or abs(pose.pitch_rad) > 1e-6)
        self.hold: Segment | None = hold(hold_s, previous=pose) if lifted and hold_s > 0.0 else None
        self.setdown: Segment | None = None
        floor = pose
        if lifted:
            floor = Pose((pose.position_m[0], pose.position_m[1], p.bar_rest_height_m), pose.yaw_rad, 0.0)
            setdown = goto(
                floor.position_m,
                previous=pose,
                max_speed_m_s=LIFT_MAX_SPEED_M_S,
                max_acc_m_s2=LIFT_MAX_ACC_M_S2,
                max_angular_rate_rad_s=LIFT_MAX_ANGULAR_RATE_RAD_S,
                yaw_rad=pose.yaw_rad,
                pitch_rad=0.0,
            )
            if setdown.duration_s < p.setdown_s:
                setdown = goto(
                    floor.position_m, previous=pose, duration_s=p.setdown_s, yaw_rad=pose.yaw_rad, pitch_rad=0.0
                )
            self.setdown = setdown
        self.offset0_m = min(offset_m, 0.0)
        climbed = (self.offset0_m - ground) / -ground if ground < 0.0 else 1.0
        self.land_s = max(p.land_s * min(max(climbed, 0.0), 1.0), OPERATOR_LAND_MIN_S)
        self._land = hold(self.land_s, previous=floor)
        self.setdown_start_s = self.hold.duration_s if self.hold is not None else 0.0
        self.land_start_s = self.setdown_start_s + (self.setdown.duration_s if self.setdown is not None else 0.0)
        self.duration_s = self.land_start_s + self.land_s

    def sample(self, progress_s: float) -> tuple[Phase, PayloadReference, float, float]:
        """Phase, payload reference, lift offset [m] and its rate [m/s] at plan progress ``progress_s``."""
        e = max(progress_s - self.start_s, 0.0)
        if self.hold is not None and e < self.setdown_start_s:
            return Phase.HOLD, self.hold.sample(e), self.offset0_m, 0.0
        if self.setdown is not None and e < self.land_start_s:
            return Phase.SETDOWN, self.setdown.sample(e - self.setdown_start_s), self.offset0_m, 0.0
        tl = e - self.land_start_s
        s, ds = _smoothstep5(tl / self.land_s)
        span = self.ground_offset_m - self.offset0_m
        offset, rate = self.offset0_m + span * s, span * ds / self.land_s
        phase = Phase.LAND
        if tl > self.land_s:
            phase = Phase.LANDED
            extra, rate = _touchdown_sink(tl - self.land_s)
            offset -= extra
        return phase, self._land.sample(tl), offset, rate


class OperatedPlan:
    """A :class:`FlightPlan` under the operator's control: pause, resume, land, quit, kill.

    A state machine on the plan clock (the caller says when each request happens; nothing here
    reads a clock), the same in ``sim`` and ``fly``:

    * ``pause``: the plan's progress stops (the mission clock with it); the reference holds the
      pose of the moment of the pause with zero velocity and acceleration, and the lift offset its
      value: the position is continuous, the formation holds still. The phase reads ``paused``.
    * ``resume``: the plan goes on from where it stopped (its later phases shifted by the pause).
    * ``land``: from the current reference (brought to rest), the bar is set down straight below
      and the vehicles land beside it, both together with the bar level, as the plan's own
      set-down and landing do (``setdown``, ``land``, ``landed``); the mission clock is NaN from then.
    * ``quit``: as ``land``, after the plan's hold (``hold_s``) at the current pose.
    * ``kill``: recorded (the caller stops the motors); nothing is accepted after it.

    ``TOGGLE_PAUSE`` pauses, or resumes when paused (the space key). Every request returns an
    :class:`ActionOutcome`; one that makes no sense now (land while already landing, resume when
    not paused) is refused and changes nothing. Until the first accepted request the samples are
    exactly those of the plan.
    """

    def __init__(self, plan: FlightPlan) -> None:
        self.plan = plan
        self.paused = False
        self.killed = False
        self.ending: OperatorAction | None = None
        """``LAND`` or ``QUIT`` once the operator has ended the mission."""
        self.history: list[ActionOutcome] = []
        """Every request, accepted or refused, in order."""
        self._changed = False
        self._paused_total_s = 0.0
        self._paused_at_s = 0.0
        self._frozen: PlanSample | None = None
        self._ending: _Ending | None = None

    def progress_s(self, t_s: float) -> float:
        """The plan's progress at plan time ``t_s`` [s]: the plan clock less the time spent paused."""
        return (self._paused_at_s if self.paused else float(t_s)) - self._paused_total_s

    def end_s(self) -> float:
        """Plan time at which the landing phase ends as things stand [s] (inf while paused or killed)."""
        if self.paused or self.killed:
            return math.inf
        if self._ending is not None:
            return self._paused_total_s + self._ending.start_s + self._ending.duration_s
        return self._paused_total_s + self.plan.duration_s

    def sample(self, t_s: float) -> PlanSample:
        """The operated plan at plan time ``t_s`` (``t_s`` of the sample; its ``mission_t_s`` is
        the plan's progress on the mission clock, NaN after the operator ended the mission)."""
        if not self._changed:
            return self.plan.sample(t_s)
        t = float(t_s)
        if self._frozen is not None:
            f = self._frozen
            return PlanSample(
                t, f.mission_t_s, Phase.PAUSED, _retime(f.reference, t), f.lift_offset_m, 0.0, f.vehicle_height_m
            )
        return self._running_sample(t)

    def _running_sample(self, t: float) -> PlanSample:
        progress = self.progress_s(t)
        if self._ending is None:
            base = self.plan.sample(progress)
            return PlanSample(
                t,
                base.mission_t_s,
                base.phase,
                _retime(base.reference, t),
                base.lift_offset_m,
                base.lift_offset_rate_m_s,
                base.vehicle_height_m,
            )
        phase, ref, offset, rate = self._ending.sample(progress)
        height = float(ref.pos_m[2]) + self.plan.cable_length_m + offset
        return PlanSample(t, math.nan, phase, _retime(ref, t), offset, rate, height)

    def request(self, action: OperatorAction, t_s: float) -> ActionOutcome:
        """Apply ``action`` at plan time ``t_s`` [s] (not before the last sample's time)."""
        requested = OperatorAction(action)
        t = float(t_s)
        if requested is OperatorAction.TOGGLE_PAUSE:
            action = OperatorAction.RESUME if self.paused else OperatorAction.PAUSE
        elif requested is OperatorAction.RECOVER:
            action = OperatorAction.RESUME
        outcome = self._apply(requested, OperatorAction(action), t)
        self.history.append(outcome)
        if outcome.accepted:
            self._changed = True
        return outcome

    def _apply(self, requested: OperatorAction, action: OperatorAction, t: float) -> ActionOutcome:
        def done(text: str, accepted: bool = True) -> ActionOutcome:
            return ActionOutcome(
                requested, action, accepted, t, text if accepted else f"{action.value} refused: {text}"
            )

        if self.killed:
            return done("killed: motors are off", False)
        now = self._frozen if self._frozen is not None else self.sample(t)
        where = "(" + ", ".join(f"{v:.2f}" for v in now.reference.pos_m) + ") m"
        if action is OperatorAction.KILL:
            self.killed = True
            self._freeze(t, now)
            return done("kill: motors off on both vehicles")
        if action is OperatorAction.PAUSE:
            if self.paused:
                return done("already paused", False)
            if now.phase is Phase.LANDED:
                return done("landed: nothing to hold", False)
            self._freeze(t, now)
            mission = "" if math.isnan(now.mission_t_s) else f", mission clock stopped at {now.mission_t_s:.2f} s"
            return done(f"pause: formation holding the payload at {where}{mission}")
        if action is OperatorAction.RESUME:
            if not self.paused:
                return done("not paused", False)
            held = self._unfreeze(t)
            return done(f"resume after {held:.2f} s paused")
        ending_phases = (Phase.SETDOWN, Phase.LAND, Phase.LANDED) + (
            (Phase.HOLD,) if action is OperatorAction.QUIT else ()
        )
        if now.phase in ending_phases:
            return done(f"already ending the flight ({now.phase.value})", False)
        pose = Pose.of(now.reference)
        offset = now.lift_offset_m
        if self.paused:
            self._unfreeze(t)
        hold_s = self.plan.params.hold_s if action is OperatorAction.QUIT else 0.0
        self._ending = ending = _Ending(self.plan, self.progress_s(t), pose, offset, hold_s)
        self.ending = action
        verb = "land now" if action is OperatorAction.LAND else "end the mission"
        how = (f"holding {hold_s:g} s, " if ending.hold is not None else "") + (
            f"setting the bar down below {where}, " if ending.setdown is not None else "the bar on the floor, "
        )
        return done(f"{action.value}: {verb}, {how}landing both vehicles together")

    def _freeze(self, t: float, now: PlanSample) -> None:
        if not self.paused:
            self.paused = True
            self._paused_at_s = t
        self._frozen = replace(now, reference=_at_rest(now.reference), lift_offset_rate_m_s=0.0)

    def _unfreeze(self, t: float) -> float:
        held = t - self._paused_at_s
        self._paused_total_s += held
        self.paused = False
        self._frozen = None
        return held
