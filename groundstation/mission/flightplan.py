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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

from groundstation.core.types import PayloadReference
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

    def __init__(self, mission_trajectory: Trajectory, cable_length_m: float, params: FlightPlanParams | None = None,
                 *, bar_start: Pose | None = None) -> None:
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
        self.floor_start = Pose((bar_start.position_m[0], bar_start.position_m[1], p.bar_rest_height_m), bar_start.yaw_rad, 0.0)
        self.floor_end = Pose((end.position_m[0], end.position_m[1], p.bar_rest_height_m), end.yaw_rad, 0.0)
        self._ground_offset_m = -(self.cable_length_m + p.bar_rest_height_m)

        self._takeoff = hold(p.takeoff_s + p.settle_s, position_m=self.floor_start.position_m, previous=self.floor_start)
        self._lift = goto(start.position_m, previous=self.floor_start, max_speed_m_s=LIFT_MAX_SPEED_M_S,
                          max_acc_m_s2=LIFT_MAX_ACC_M_S2, max_angular_rate_rad_s=LIFT_MAX_ANGULAR_RATE_RAD_S,
                          yaw_rad=start.yaw_rad, pitch_rad=start.pitch_rad)
        if self._lift.duration_s < p.lift_s:
            self._lift = goto(start.position_m, previous=self.floor_start, duration_s=p.lift_s,
                              yaw_rad=start.yaw_rad, pitch_rad=start.pitch_rad)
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
                extra = min(TOUCHDOWN_DESCENT_M_S * (t_raw - self.duration_s), TOUCHDOWN_DEPTH_M)
                offset -= extra
                offset_rate = -TOUCHDOWN_DESCENT_M_S if extra < TOUCHDOWN_DEPTH_M else 0.0
                t = t_raw
        ref = _retime(ref, t)
        height = float(ref.pos_m[2]) + self.cable_length_m + offset
        return PlanSample(t, t - self.mission_start_s, phase, ref, offset, offset_rate, height)


def _retime(ref: PayloadReference, t_s: float) -> PayloadReference:
    return ref if ref.t_s == t_s else replace(ref, t_s=t_s)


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
        down = all(h < self.max_height_m for h in heights_m) and all(abs(v) < self.max_speed_m_s for v in climb_rates_m_s)
        if not down:
            self._since = None
            return False
        if self._since is None:
            self._since = t_s
        return t_s - self._since >= self.hold_s
