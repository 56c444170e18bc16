"""Payload trajectories: immutable objects with ``duration_s`` and ``sample(t_s)``.

Every derivative is analytic: position, velocity, acceleration, jerk and snap; yaw and pitch with
their rate and acceleration. Units are SI and radians (degrees live only in mission files).

Modules, each building on the ones before it:

* ``polynomials``: Horner evaluation, the 9th-order Hermite basis (each leg matches position and
  velocity at its ends and has zero acceleration, jerk and snap there, so legs join with
  continuous derivatives up to snap), the rest-to-rest smoothstep
  ``s(u) = 126u^5 - 420u^6 + 540u^7 - 315u^8 + 70u^9`` and the phase-speed ramp
  ``s7(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7``.
* ``paths``: position curves. Constant (``hold``); piecewise Hermite (``goto``, ``waypoints``);
  a join from one full state to another (``transition_s`` moves between segments that do not
  stop there: every derivative up to snap matched at both ends);
  phase-driven periodic curves ``x(t) = f(phi(t))`` with the phase ``phi`` advancing at
  ``omega = 2 pi / T`` at full speed, ramped in and out by :class:`PhaseProfile` (``omega``
  follows ``s7``, so ``omega_dot``, ``omega_ddot`` and ``omega_dddot`` are continuous and vanish
  at the ramp ends: the curve starts and stops at rest with zero acceleration, jerk and snap).
  Time derivatives follow from Faa di Bruno's formula.
* ``angles``: yaw/pitch profiles: constant, ramp (smoothstep from a to b), tangent (yaw along the
  path's horizontal tangent ``d(x, y)/d(phi)``, defined even at zero speed in the ramps), radial
  (``atan2(y - cy, x - cx)``), or taken from a Hermite path. All unwrapped continuously.
* ``sequence``: :class:`Segment` = path + yaw profile + pitch profile over ``[0, duration_s]``;
  :class:`Sequence` = segments back to back, continuity of position, yaw and pitch checked.
* ``shapes``: the segment factories: ``hold``, ``goto``, ``waypoints``, ``lissajous`` and the
  paper's ``lemniscate`` eq. (26), ``lemniscate28`` eq. (28) and ``circle`` eq. (27).

``sample(t_s)`` clamps ``t_s`` to ``[0, duration_s]``; the returned reference carries the clamped
time (on the trajectory's own clock). Import from this package; the modules' other names are
internal.
"""

from groundstation.mission.trajectories.angles import AngleMode, AngleSpec
from groundstation.mission.trajectories.paths import Axis, PhaseProfile
from groundstation.mission.trajectories.polynomials import (
    SMOOTHSTEP_PEAK_ACC,
    SMOOTHSTEP_PEAK_RATE,
    rest_to_rest_duration,
)
from groundstation.mission.trajectories.sequence import (
    ANGLE_TOL_RAD,
    POSITION_TOL_M,
    Pose,
    Segment,
    Sequence,
    Trajectory,
    pose_gap,
)
from groundstation.mission.trajectories.shapes import (
    DEFAULT_MAX_ACC_M_S2,
    DEFAULT_MAX_ANGULAR_RATE_RAD_S,
    DEFAULT_MAX_SPEED_M_S,
    Waypoint,
    circle,
    goto,
    hold,
    join,
    lemniscate,
    lemniscate28,
    lissajous,
    moving,
    rest_reference,
    waypoints,
)

__all__ = [
    "ANGLE_TOL_RAD",
    "DEFAULT_MAX_ACC_M_S2",
    "DEFAULT_MAX_ANGULAR_RATE_RAD_S",
    "DEFAULT_MAX_SPEED_M_S",
    "POSITION_TOL_M",
    "SMOOTHSTEP_PEAK_ACC",
    "SMOOTHSTEP_PEAK_RATE",
    "AngleMode",
    "AngleSpec",
    "Axis",
    "PhaseProfile",
    "Pose",
    "Segment",
    "Sequence",
    "Trajectory",
    "Waypoint",
    "circle",
    "goto",
    "hold",
    "join",
    "lemniscate",
    "lemniscate28",
    "lissajous",
    "moving",
    "pose_gap",
    "rest_reference",
    "rest_to_rest_duration",
    "waypoints",
]
