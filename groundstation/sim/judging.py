"""What ends a simulated flight besides the physics' own crashes: the room and the flight plan.

The simulator (:mod:`sitl`, which never imports the ground station) judges what is physical:
ground impacts, tilt, vehicle-vehicle and vehicle-bar contact, cable overload and, given a
:class:`sitl.RoomParams`, the walls and the ceiling (the kinds and thresholds:
:mod:`sitl.crashes`). This module gives it the room of the flight setup and judges what only the
ground station knows, the flight plan:

* :func:`room_params`: the room of ``setup.limits`` (the pair config's ``limits:`` section, or its
  defaults, a 6 x 6 x 3 m room): walls at ``room_x_m``, ``room_y_m``, ceiling at ``ceiling_z_m``.
  The floor is the physics' plane z = 0 (``floor_z_m`` is what the mission checks keep the bar
  above); ``wall_margin_m`` is a planning margin, not a wall: the vehicles' collision radius is
  what touches the wall.
* :class:`FarFromPlan`: the payload far from its plan for too long ends the run as
  ``far_from_plan`` (through :meth:`sitl.World.declare_crash`), with the distance, since when, and
  the centre and yaw errors in the reason.

Neither changes a flight that does not trip them: they only read the world's state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from groundstation.config import SimulationConfig
from groundstation.mission.flightplan import PlanSample
from sitl import BarSnapshot, BarTruth, RoomParams

FAR_FROM_PLAN_M = 1.0
"""Distance [m] from its plan beyond which a point of the bar counts as far off (both ends are
judged, so that a bar spinning about a centre on its plan counts as much as a bar carried away).
About four times the paper's "good tracking" (an error norm of 0.26 m, Section VII); a formation a
metre off its plan is where the plan did not clear the walls for (the mission checks keep the
vehicles 0.3 m from them) and has lost its plan rather than lagging behind it. On the shipped
paper tasks (seed 0) the ``adaptive`` preset stays below 0.25 m, ``pid`` below 0.35 m; the worst,
the ``paper`` preset on task 1 fast (Bebop-like pair), has its centre 0.84 m and a bar end 1.17 m
off, beyond 1 m for 0.26 s at most: a swing, not a fly-away."""

FAR_FROM_PLAN_S = 2.0
"""How long [s] the bar may stay beyond :data:`FAR_FROM_PLAN_M` before the run ends: about one
period of the bar swinging on its cables (``2 pi sqrt(l / g)``: 1.8 s for 0.8 m, 2.2 s for 1.15 m
cables), so that a transient (a gust, a mass dropped on the bar, a lift-off) is not judged, and
short enough that a fly-away ends before it has crossed the room."""


def room_params(limits: Any) -> RoomParams:
    """The simulator's room from the flight setup's limits (``room_x_m``, ``room_y_m``,
    ``ceiling_z_m`` of :class:`groundstation.mission.checks.RoomLimits`)."""
    return RoomParams(
        x_m=(float(limits.room_x_m[0]), float(limits.room_x_m[1])),
        y_m=(float(limits.room_y_m[0]), float(limits.room_y_m[1])),
        ceiling_z_m=float(limits.ceiling_z_m),
    )


BarPose = BarSnapshot | BarTruth
"""What the judge reads of the bar (its ``centre_m``, ``end_pos_m`` and ``yaw_rad``): the world's
snapshot, or the plain floats of :meth:`sitl.World.bar_truth`."""


@dataclass
class FarFromPlan:
    """Judge of the payload's distance from its plan, one call per control cycle.

    The distance is that of the farther bar end from where the plan puts it: the plan's centre
    ``-/+`` half the bar along the plan's yaw and pitch (the bar's true length, so that only the
    pose counts). It is at least the centre's error, and also grows when the bar turns away from
    its planned yaw or pitch.

    Attributes:
        limit_m: distance beyond which the bar is far from its plan [m].
        hold_s: how long it may stay beyond ``limit_m`` [s] before :meth:`__call__` says so.
    """

    limit_m: float = FAR_FROM_PLAN_M
    hold_s: float = FAR_FROM_PLAN_S
    _since_s: float | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        for name in ("limit_m", "hold_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0.0:
                raise ValueError(f"{name}: must be a number > 0, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"{name}: must be finite, got {value!r}")

    def distance_m(self, plan: PlanSample, bar: BarPose) -> tuple[float, int, float]:
        """(distance of the farther end from its plan [m], that end, the centre's error [m]).
        On plain floats (a call per control cycle; the array version cost 10 us)."""
        ref = plan.reference
        dx, dy, dz = (float(v) for v in ref.pos_m)
        (ax, ay, az), (bx, by, bz) = ((float(v) for v in end) for end in bar.end_pos_m)
        cx, cy, cz = (float(v) for v in bar.centre_m)
        dist = math.dist
        half = 0.5 * dist((bx, by, bz), (ax, ay, az))
        cp = math.cos(ref.pitch_rad)
        ox = half * (cp * math.cos(ref.yaw_rad))
        oy = half * (cp * math.sin(ref.yaw_rad))
        oz = half * math.sin(ref.pitch_rad)
        e0 = dist((ax, ay, az), (dx - ox, dy - oy, dz - oz))
        e1 = dist((bx, by, bz), (dx + ox, dy + oy, dz + oz))
        k = 0 if e0 >= e1 else 1
        return (e0, e1)[k], k, dist((cx, cy, cz), (dx, dy, dz))

    def __call__(self, t_s: float, plan: PlanSample, bar: BarPose) -> str | None:
        """The reason to end the run (one line) if the bar has been far from its plan for
        ``hold_s`` at simulated time ``t_s`` [s], else None. A non-finite distance is not judged
        here (the physics judges a diverged state)."""
        distance, end, centre = self.distance_m(plan, bar)
        if not distance > self.limit_m:
            self._since_s = None
            return None
        if self._since_s is None:
            self._since_s = t_s
        if t_s - self._since_s < self.hold_s:
            return None
        yaw_error = math.degrees(abs((bar.yaw_rad - plan.reference.yaw_rad + math.pi) % (2.0 * math.pi) - math.pi))
        return (
            f"payload more than {self.limit_m:g} m from its plan for {self.hold_s:g} s since t = {self._since_s:.2f} s "
            f"(bar end {end} {distance:.2f} m off, centre {centre:.2f} m off, yaw error {yaw_error:.0f} deg; "
            f"phase {plan.phase.value})"
        )


def far_from_plan_judge(simulation: SimulationConfig) -> FarFromPlan:
    """The judge with the thresholds of the pair config's ``simulation:`` section
    (``far_from_plan_m``, ``far_from_plan_s``; their defaults are the constants above)."""
    return FarFromPlan(simulation.far_from_plan_m, simulation.far_from_plan_s)
