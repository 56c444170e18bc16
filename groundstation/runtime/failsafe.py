"""The pair's failsafes: a pure state machine from observed facts to one action for both vehicles.

Two vehicles tied to one bar fail together, so every fault leads to one action for the pair, in
escalation order (:class:`Action`): ``warn`` (log and show, nothing changes), ``hold`` (the plan
pauses, the ground station keeps flying both and holds the formation at the payload pose of that
moment), ``land`` (coordinated landing: the bar set down level, then both vehicles down beside it,
flown by the ground station), ``auto_land`` (the ground station cannot fly them: it stops
streaming and commands AUTO.LAND to both), ``kill`` (the operator's only).

:class:`FailsafeMonitor` is given, once per loop turn, an :class:`Observation` (wall-clock ages,
modes, positions, battery: plain facts with their timestamps) and answers with the events of
that turn (:class:`FailsafeEvent`, one log line each). It never reads a clock or a socket, so
each fault class, each escalation and the operator's resume are tested without a vehicle
(tests/test_failsafe.py). The action never goes down by itself: a hold is left only by the
operator (:meth:`FailsafeMonitor.recover`, the ``r`` key), and only once its cause has cleared;
a hold whose cause stays longer than ``hold_timeout_s`` becomes a landing, and a landing that
has not touched down within ``landing_timeout_s`` becomes AUTO.LAND.

The policy, with the defaults of :class:`groundstation.config.FailsafeConfig`, is in
docs/failsafes.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike

from groundstation.config import FailsafeConfig
from groundstation.mission.checks import RoomLimits


class Action(str, Enum):
    """What the pair does about a fault, in escalation order (see :attr:`level`)."""

    NONE = "none"
    WARN = "warn"
    HOLD = "hold"
    LAND = "land"
    AUTO_LAND = "auto_land"
    KILL = "kill"

    @property
    def level(self) -> int:
        """Escalation level: 0 (none) ... 5 (kill)."""
        return _LEVELS[self]


_LEVELS = {a: i for i, a in enumerate(Action)}


class FaultClass(str, Enum):
    """What went wrong (docs/failsafes.md has the detection and the action of each)."""

    LINK = "link"
    MODE = "mode"
    DISARMED = "disarmed"
    STATE = "state"
    AGE = "age"
    PAYLOAD = "payload"
    HANG = "hang"
    NAN = "nan"
    CONTROLLER = "controller"
    FORMATION = "formation"
    TILT = "tilt"
    SPEED = "speed"
    GEOFENCE = "geofence"
    BATTERY = "battery"
    OVERRUN = "overrun"
    STALL = "stall"
    OPERATOR = "operator"


@dataclass(frozen=True)
class Fault:
    """One detected fault: its class, the action it calls for, and its cause in words."""

    fault: FaultClass
    action: Action
    cause: str


@dataclass(frozen=True)
class FailsafeEvent:
    """A change worth a log line: a fault raised (or escalated), a resume accepted or refused.

    Attributes:
        t_s: wall time of the observation [s].
        fault: the fault class (None: a resume).
        cause: what was observed.
        action: the action now in force (for a warning: ``warn``).
        text: the log and operator line, ``failsafe: <class>: <cause> -> <action>``.
    """

    t_s: float
    fault: FaultClass | None
    cause: str
    action: Action
    text: str


@dataclass(frozen=True)
class VehicleFacts:
    """One vehicle as observed at one loop turn.

    Attributes:
        name: the config's name.
        heartbeat_age_s: time since its last HEARTBEAT [s] (inf: never heard).
        mode: the PX4 mode it reports (None: not known yet).
        armed: whether it reports armed (None: not known).
        pos_m, vel_m_s: its latest measured position [m] and velocity [m/s] (world ENU; None: none).
        tilt_rad: the angle between its body z axis and the world's z axis [rad] (None: not measured).
        battery_pct: remaining battery [%] (None: not reported).
        max_tilt_rad: its configured tilt limit [rad].
    """

    name: str
    heartbeat_age_s: float
    mode: str | None = "OFFBOARD"
    armed: bool | None = True
    pos_m: ArrayLike | None = None
    vel_m_s: ArrayLike | None = None
    tilt_rad: float | None = None
    battery_pct: float | None = None
    max_tilt_rad: float = math.radians(35.0)


@dataclass(frozen=True)
class Observation:
    """Everything the monitor looks at in one loop turn (plain facts; every age on the ground
    station's wall clock).

    Attributes:
        t_s: wall time of this turn [s].
        vehicles: both vehicles.
        state_age_s: age of the older vehicle's latest measurement since it was received [s].
        state_source: the state source's name (for the cause).
        measurement_age_s: capture-to-now age of the measurement this turn's cycle acts on [s]
            (NaN: no cycle, or not on the ground station's clock).
        payload_age_s: age of the payload body's measurement [s] (None: the payload is not tracked).
        cycle_time_s: this turn's cycle, wake-up to setpoints sent [s] (NaN: no cycle).
        since_send_s: time since setpoints were last sent [s] (NaN: nothing sent yet).
        loop_gap_s: time since the loop's previous turn [s] (NaN: the first turn).
        formation: whether the formation distance is meaningful now (in flight, not landed).
        bar_length_m: the bar's length [m].
        payload_pos_m: the payload body's fresh measured position [m] (None: not tracked, or stale).
        cables_taut: whether both cables carry the bar now (after the lift, before the set-down).
        cable_length_m: the cables' length [m].
    """

    t_s: float
    vehicles: tuple[VehicleFacts, VehicleFacts]
    state_age_s: float = 0.0
    state_source: str = "state source"
    measurement_age_s: float = math.nan
    payload_age_s: float | None = None
    cycle_time_s: float = math.nan
    since_send_s: float = math.nan
    loop_gap_s: float = math.nan
    formation: bool = True
    bar_length_m: float = 1.45
    payload_pos_m: ArrayLike | None = None
    cables_taut: bool = False
    cable_length_m: float = 1.0


class FailsafeMonitor:
    """The pair's failsafe state machine (see the module docstring).

    Args:
        config: bounds and timeouts (the pair config's ``failsafe:``).
        period_s: the control period [s] (the age and cycle bounds are in periods).
        limits: the room and motion limits (speed, geofence).
        landing_timeout_s: a coordinated landing not touched down after this long -> AUTO.LAND [s].
        timing: judge the measurement age, cycle time and stalls (False on a lockstep
            simulator's clock, where wall time says nothing about the loop).
    """

    def __init__(
        self,
        config: FailsafeConfig,
        *,
        period_s: float,
        limits: RoomLimits | None = None,
        landing_timeout_s: float = 30.0,
        timing: bool = True,
    ) -> None:
        self.config = config
        self.period_s = period_s
        self.limits = limits if limits is not None else RoomLimits()
        self.landing_timeout_s = landing_timeout_s
        self.timing = timing
        self.action = Action.NONE
        """The action in force (``warn`` is never in force: a warning changes nothing)."""
        self.latched: Fault | None = None
        """The fault that set the action in force."""
        self.since_s = math.nan
        """Wall time the action in force began [s]."""
        self.active: dict[FaultClass, Fault] = {}
        """Faults detected at the last observation (and one-off reports since)."""
        self.events: list[FailsafeEvent] = []
        """Every event, in order."""
        self._active_since: dict[FaultClass, float] = {}
        self._warned_at: dict[FaultClass, float] = {}
        self._overruns = 0
        self._t_last = -math.inf

    # -- detection ---------------------------------------------------------------------------

    def detect(self, obs: Observation) -> list[Fault]:
        """The faults ``obs`` shows (no state change except the overrun counter)."""
        c = self.config
        faults: list[Fault] = []
        for v in obs.vehicles:
            if not v.heartbeat_age_s <= c.link_timeout_s:
                faults.append(
                    Fault(
                        FaultClass.LINK,
                        Action.AUTO_LAND,
                        f"{v.name}: link lost (no heartbeat for {v.heartbeat_age_s:.2f} s)",
                    )
                )
                continue  # its mode and armed flag are stale
            if v.mode is not None and v.mode != "OFFBOARD":
                faults.append(Fault(FaultClass.MODE, Action.AUTO_LAND, f"{v.name}: left OFFBOARD (now {v.mode})"))
            if v.armed is False:
                faults.append(Fault(FaultClass.DISARMED, Action.AUTO_LAND, f"{v.name}: disarmed in flight"))
        if not obs.state_age_s <= c.state_timeout_s:
            faults.append(
                Fault(
                    FaultClass.STATE,
                    Action.AUTO_LAND,
                    f"{obs.state_source}: no fresh measurement for {obs.state_age_s:.2f} s",
                )
            )
        if obs.payload_age_s is not None and not obs.payload_age_s <= c.payload_timeout_s:
            faults.append(Fault(FaultClass.PAYLOAD, Action.WARN, f"payload not measured for {obs.payload_age_s:.2f} s"))
        faults += self._vehicle_limits(obs)
        if self.timing:
            faults += self._timing(obs)
        return faults

    def _vehicle_limits(self, obs: Observation) -> list[Fault]:
        c, lim = self.config, self.limits
        faults: list[Fault] = []
        positions = []
        for v in obs.vehicles:
            if v.battery_pct is not None and v.battery_pct >= 0.0:
                if v.battery_pct < c.battery_land_pct:
                    faults.append(
                        Fault(FaultClass.BATTERY, Action.LAND, f"{v.name}: battery {v.battery_pct:.0f} % remaining")
                    )
                elif v.battery_pct < c.battery_warn_pct:
                    faults.append(
                        Fault(FaultClass.BATTERY, Action.WARN, f"{v.name}: battery {v.battery_pct:.0f} % remaining")
                    )
            tilt = v.tilt_rad
            if tilt is not None and math.isfinite(tilt) and tilt > v.max_tilt_rad + math.radians(c.tilt_margin_deg):
                limit = math.degrees(v.max_tilt_rad)
                faults.append(
                    Fault(
                        FaultClass.TILT,
                        Action.LAND,
                        f"{v.name}: tilted {math.degrees(tilt):.0f} deg (limit {limit:.0f} deg)",
                    )
                )
            if v.vel_m_s is not None:
                speed = float(np.linalg.norm(np.asarray(v.vel_m_s, dtype=float)))
                if speed > lim.max_speed_m_s * c.speed_factor:
                    faults.append(
                        Fault(
                            FaultClass.SPEED,
                            Action.HOLD,
                            f"{v.name}: {speed:.2f} m/s (limit {lim.max_speed_m_s:g} m/s x {c.speed_factor:g})",
                        )
                    )
            if v.pos_m is not None:
                p = np.asarray(v.pos_m, dtype=float)
                positions.append(p)
                m = c.geofence_margin_m
                outside = (
                    p[0] < lim.room_x_m[0] - m
                    or p[0] > lim.room_x_m[1] + m
                    or p[1] < lim.room_y_m[0] - m
                    or p[1] > lim.room_y_m[1] + m
                    or p[2] > lim.ceiling_z_m + m
                )
                if outside:
                    where = "(" + ", ".join(f"{x:.2f}" for x in p) + ") m"
                    faults.append(Fault(FaultClass.GEOFENCE, Action.LAND, f"{v.name}: at {where}, outside the room"))
        if obs.formation and len(positions) == 2:
            d = float(np.linalg.norm(positions[1] - positions[0]))
            off = abs(d - obs.bar_length_m)
            cause = f"vehicles {d:.2f} m apart for a {obs.bar_length_m:.2f} m bar"
            if not off <= c.formation_limit_m:
                faults.append(Fault(FaultClass.FORMATION, Action.LAND, cause))
            elif off > c.formation_tolerance_m:
                faults.append(Fault(FaultClass.FORMATION, Action.HOLD, cause))
        if obs.cables_taut and obs.payload_pos_m is not None and len(positions) == 2:
            held_at = 0.5 * (positions[0] + positions[1]) - np.array([0.0, 0.0, obs.cable_length_m])  # eq. (2)
            drop = float(held_at[2] - np.asarray(obs.payload_pos_m, dtype=float)[2])
            if not drop <= c.payload_drop_limit_m:  # a swing never lowers it: a lost cable or a prop does
                cause = f"payload {drop:.2f} m below where the cables hold it (a cable lost, or the bar propped?)"
                faults.append(Fault(FaultClass.HANG, Action.LAND, cause))
        return faults

    def _timing(self, obs: Observation) -> list[Fault]:
        c, period = self.config, self.period_s
        faults: list[Fault] = []
        age = obs.measurement_age_s
        if math.isfinite(age):
            ms = f"measurement {1000.0 * age:.1f} ms old when acted on"
            if age > c.age_failsafe_periods * period:
                faults.append(Fault(FaultClass.AGE, Action.HOLD, f"{ms} (> {c.age_failsafe_periods:g} periods)"))
            elif age > c.age_warn_periods * period:
                faults.append(Fault(FaultClass.AGE, Action.WARN, f"{ms} (> {c.age_warn_periods:g} periods)"))
        cycle = obs.cycle_time_s
        if math.isfinite(cycle):
            text = f"cycle took {1000.0 * cycle:.1f} ms (period {1000.0 * period:.1f} ms)"
            if cycle > c.cycle_failsafe_periods * period:
                self._overruns += 1
                action = Action.HOLD if self._overruns >= c.overrun_cycles else Action.WARN
                faults.append(Fault(FaultClass.OVERRUN, action, f"{text}, {self._overruns} in a row"))
            else:
                self._overruns = 0
                if cycle > c.cycle_warn_periods * period:
                    faults.append(Fault(FaultClass.OVERRUN, Action.WARN, text))
        if math.isfinite(obs.loop_gap_s) and obs.loop_gap_s > c.stall_timeout_s:
            faults.append(
                Fault(
                    FaultClass.STALL,
                    Action.AUTO_LAND,
                    f"ground station loop stalled for {obs.loop_gap_s:.2f} s; streaming stopped",
                )
            )
        elif (
            math.isfinite(obs.since_send_s)
            and obs.since_send_s > c.stall_timeout_s
            and obs.state_age_s <= c.stall_timeout_s  # measurements arrive, yet nothing goes out
        ):
            faults.append(
                Fault(
                    FaultClass.STALL,
                    Action.AUTO_LAND,
                    f"setpoint rate too low: none sent for {obs.since_send_s:.2f} s; streaming stopped",
                )
            )
        return faults

    # -- the state machine -------------------------------------------------------------------

    def observe(self, obs: Observation) -> list[FailsafeEvent]:
        """Judge one loop turn: the events it raises (empty: nothing new)."""
        t = obs.t_s
        self._t_last = t
        faults = self.detect(obs)
        # the worst fault of each class counts
        active: dict[FaultClass, Fault] = {}
        for f in faults:
            if f.fault not in active or f.action.level > active[f.fault].action.level:
                active[f.fault] = f
        for cls in list(self._active_since):
            if cls not in active or active[cls].action.level < Action.HOLD.level:
                del self._active_since[cls]
        for cls, f in active.items():
            if f.action.level >= Action.HOLD.level:
                self._active_since.setdefault(cls, t)
        self.active = active
        events: list[FailsafeEvent] = []
        for f in sorted(active.values(), key=lambda f: -f.action.level):
            events += self._raise(f, t)
        events += self._escalate(t)
        return events

    def report(self, fault: FaultClass, action: Action, cause: str, t_s: float) -> list[FailsafeEvent]:
        """A fault seen outside the observation (a NaN, an exception, the operator): raise it now."""
        f = Fault(fault, action, cause)
        self.active[fault] = f
        return self._raise(f, t_s)

    def _raise(self, f: Fault, t: float) -> list[FailsafeEvent]:
        if f.action is Action.WARN:
            last = self._warned_at.get(f.fault, -math.inf)
            if t - last < self.config.warn_repeat_s:
                return []
            self._warned_at[f.fault] = t
            return [self._event(t, f.fault, f.cause, Action.WARN)]
        if f.action.level <= self.action.level:
            return []
        self.action, self.latched, self.since_s = f.action, f, t
        return [self._event(t, f.fault, f.cause, f.action)]

    def _escalate(self, t: float) -> list[FailsafeEvent]:
        if self.action is Action.HOLD:
            held = [
                (cls, since)
                for cls, since in self._active_since.items()
                if self.active[cls].action is Action.HOLD and t - since >= self.config.hold_timeout_s
            ]
            if held:
                cls, since = held[0]
                f = self.active[cls]
                cause = f"{f.cause} still active after {t - since:.1f} s"
                self.action, self.latched, self.since_s = Action.LAND, Fault(cls, Action.LAND, cause), t
                return [self._event(t, cls, cause, Action.LAND)]
        if self.action is Action.LAND and t - self.since_s > self.landing_timeout_s:
            assert self.latched is not None
            cause = f"coordinated landing not down after {t - self.since_s:.1f} s ({self.latched.cause})"
            self.action = Action.AUTO_LAND
            self.latched = Fault(self.latched.fault, Action.AUTO_LAND, cause)
            self.since_s = t
            return [self._event(t, self.latched.fault, cause, Action.AUTO_LAND)]
        return []

    def _event(self, t: float, fault: FaultClass | None, cause: str, action: Action) -> FailsafeEvent:
        head = f"failsafe: {fault.value}: " if fault is not None else "failsafe: "
        ev = FailsafeEvent(t, fault, cause, action, f"{head}{cause} -> {action.value}")
        self.events.append(ev)
        return ev

    # -- the operator ------------------------------------------------------------------------

    def blocking(self) -> list[Fault]:
        """Active faults that keep a hold from being resumed (level hold or above)."""
        return [f for f in self.active.values() if f.action.level >= Action.HOLD.level]

    def recover(self, t_s: float) -> tuple[bool, FailsafeEvent]:
        """The operator's resume (``r``): accepted only from a hold whose causes have all cleared
        (at the last observation). Returns whether it was accepted, and its event."""
        if self.action is not Action.HOLD:
            why = "not holding" if self.action is Action.NONE else f"{self.action.value} cannot be resumed"
            return False, self._resume_event(t_s, f"resume refused: {why}")
        still = self.blocking()
        if still:
            names = ", ".join(f"{f.fault.value} ({f.cause})" for f in still)
            return False, self._resume_event(t_s, f"resume refused: {names} still active")
        assert self.latched is not None
        cause = self.latched.cause
        self.action, self.latched, self.since_s = Action.NONE, None, math.nan
        return True, self._resume_event(t_s, f"resume by operator (the hold was: {cause})")

    def _resume_event(self, t: float, text: str) -> FailsafeEvent:
        ev = FailsafeEvent(t, None, text, self.action, f"failsafe: {text}")
        self.events.append(ev)
        return ev

    def describe(self) -> str:
        """One line for the dashboard ("" when nothing is in force)."""
        if self.latched is None or self.action is Action.NONE:
            return ""
        text = f"{self.action.value.upper()}: {self.latched.fault.value}: {self.latched.cause}"
        if self.action is Action.HOLD:
            text += "  (r resumes once cleared)" if not self.blocking() else "  (holding until cleared)"
        return text


def tilt_from_quat(quat_wxyz: ArrayLike | None) -> float | None:
    """Angle between a body's z axis and the world's z axis [rad] of a unit quaternion ``(w, x, y,
    z)`` (body FLU -> world ENU); None for None."""
    if quat_wxyz is None:
        return None
    w, x, y, z = (float(v) for v in np.asarray(quat_wxyz, dtype=float).reshape(4))
    n = w * w + x * x + y * y + z * z
    if not n > 0.0:
        return math.nan
    zz = 1.0 - 2.0 * (x * x + y * y) / n  # the world z component of the body z axis
    return math.acos(min(max(zz, -1.0), 1.0))


__all__ = [
    "Action",
    "FailsafeEvent",
    "FailsafeMonitor",
    "Fault",
    "FaultClass",
    "Observation",
    "VehicleFacts",
    "tilt_from_quat",
]
