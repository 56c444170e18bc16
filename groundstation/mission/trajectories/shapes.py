"""Segment factories: the named shapes a mission is made of (SI units and radians).

``previous`` is the pose where the previous segment ends (None for the first segment); every
factory starts its yaw on the 2 pi branch nearest to it.

* :func:`hold`: stay at a position, yaw/pitch may ramp meanwhile.
* :func:`goto`, :func:`waypoints`: 9th-order Hermite legs, rest-to-rest or passing through.
* :func:`lissajous`: ``x_i = c_i + A_i fn_i(k_i phi + phase_i)`` along a ramped phase, and the
  paper's curves built from it: :func:`lemniscate` eq. (26), :func:`lemniscate28` eq. (28) and
  :func:`circle` eq. (27).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from groundstation.core.types import PayloadReference
from groundstation.core.validation import check_number, check_numbers
from groundstation.mission.trajectories.angles import AngleSpec, PathAngle, nearest_branch, resolve_angle
from groundstation.mission.trajectories.paths import Axis, ConstantPath, HermitePath, JoinPath, PhasePath, PhaseProfile
from groundstation.mission.trajectories.polynomials import rest_to_rest_duration
from groundstation.mission.trajectories.sequence import Pose, Segment

__all__ = [
    "DEFAULT_MAX_ACC_M_S2",
    "DEFAULT_MAX_ANGULAR_RATE_RAD_S",
    "DEFAULT_MAX_SPEED_M_S",
    "Waypoint",
    "circle",
    "goto",
    "hold",
    "join",
    "lemniscate",
    "lemniscate28",
    "lissajous",
    "moving",
    "rest_reference",
    "waypoints",
]

DEFAULT_MAX_SPEED_M_S = 0.5
DEFAULT_MAX_ACC_M_S2 = 0.5
DEFAULT_MAX_ANGULAR_RATE_RAD_S = math.radians(30.0)


def _vec3(v: Iterable[float], name: str) -> tuple[float, float, float]:
    x, y, z = check_numbers(name, (float(c) for c in v), length=3)
    return (x, y, z)


def hold(
    duration_s: float,
    *,
    previous: Pose | None = None,
    position_m: tuple[float, float, float] | None = None,
    yaw: AngleSpec | None = None,
    pitch: AngleSpec | None = None,
    label: str = "hold",
) -> Segment:
    """Stay at ``position_m`` (default: where the previous segment ended) for ``duration_s``.

    Yaw/pitch may ramp meanwhile (turn or tilt the bar in place).
    """
    check_number("duration_s", duration_s, gt=0.0)
    if position_m is None:
        if previous is None:
            raise ValueError("position_m: the first segment must say where to hold")
        position_m = previous.position_m
    path = ConstantPath(_vec3(position_m, "position_m"), float(duration_s))
    prev_yaw = previous.yaw_rad if previous else None
    prev_pitch = previous.pitch_rad if previous else None
    return Segment(
        "hold",
        label,
        path,
        resolve_angle(yaw, prev_yaw, path, True, "yaw", default_centre=(0.0, 0.0)),
        resolve_angle(pitch, prev_pitch, path, False, "pitch"),
    )


@dataclass(frozen=True)
class Waypoint:
    """A waypoint: position [m], optional leg duration [s] and yaw/pitch targets [rad]."""

    position_m: tuple[float, float, float]
    duration_s: float | None = None
    yaw_rad: float | None = None
    pitch_rad: float | None = None


def waypoints(
    points: list[Waypoint] | tuple[Waypoint, ...],
    *,
    previous: Pose,
    pass_through: bool = False,
    max_speed_m_s: float | None = None,
    max_acc_m_s2: float | None = None,
    max_angular_rate_rad_s: float | None = None,
    yaw: AngleSpec | None = None,
    pitch: AngleSpec | None = None,
    kind: str = "waypoints",
    label: str = "waypoints",
) -> Segment:
    """Legs from ``previous`` through ``points``, at rest at each point or passing through.

    Each leg is a 9th-order Hermite polynomial. With ``pass_through=False`` it is rest-to-rest
    (stop at every point). With ``pass_through=True`` interior points are passed at the
    Catmull-Rom velocity ``(p[i+1] - p[i-1]) / (t[i+1] - t[i-1])`` (start and end at rest).
    Leg durations come from each point's ``duration_s`` or, when absent, from the peak speed,
    acceleration and angular rate of a rest-to-rest leg (defaults 0.5 m/s, 0.5 m/s^2, 30 deg/s).
    Yaw/pitch follow the points' ``yaw_rad``/``pitch_rad`` (yaw the shortest way) unless a
    ``yaw``/``pitch`` profile is given for the whole segment.
    """
    if not points:
        raise ValueError("points: give at least one point")
    vmax = check_number("max_speed_m_s", max_speed_m_s, gt=0.0) if max_speed_m_s is not None else DEFAULT_MAX_SPEED_M_S
    amax = check_number("max_acc_m_s2", max_acc_m_s2, gt=0.0) if max_acc_m_s2 is not None else DEFAULT_MAX_ACC_M_S2
    wmax = (
        check_number("max_angular_rate_rad_s", max_angular_rate_rad_s, gt=0.0)
        if max_angular_rate_rad_s is not None
        else DEFAULT_MAX_ANGULAR_RATE_RAD_S
    )
    if yaw is not None and any(p.yaw_rad is not None for p in points):
        raise ValueError("yaw: give either a yaw profile for the segment or yaw targets at the points, not both")
    if pitch is not None and any(p.pitch_rad is not None for p in points):
        raise ValueError("pitch: give either a pitch profile for the segment or pitch targets at the points, not both")
    values = [(*previous.position_m, previous.yaw_rad, previous.pitch_rad)]
    knots = [0.0]
    for i, wp in enumerate(points):
        last = values[-1]
        pos = _vec3(wp.position_m, f"points[{i}].position_m")
        y = last[3] if wp.yaw_rad is None else nearest_branch(wp.yaw_rad, last[3])
        pt = last[4] if wp.pitch_rad is None else wp.pitch_rad
        if wp.duration_s is not None:
            h = check_number(f"points[{i}].duration_s", wp.duration_s, gt=0.0)
        else:
            dist = math.dist(pos, last[:3])
            h = max(
                rest_to_rest_duration(dist, vmax, amax),
                rest_to_rest_duration(abs(y - last[3]), wmax),
                rest_to_rest_duration(abs(pt - last[4]), wmax),
            )
            if h <= 0.0:
                raise ValueError(
                    f"points[{i}]: nothing moves on this leg; give duration_s to wait, or use a hold segment"
                )
        values.append((*pos, y, pt))
        knots.append(knots[-1] + h)
    dims = 5  # x, y, z, yaw, pitch
    slopes = [tuple(0.0 for _ in range(dims)) for _ in values]
    if pass_through:
        for i in range(1, len(values) - 1):
            dt = knots[i + 1] - knots[i - 1]
            slopes[i] = tuple((values[i + 1][d] - values[i - 1][d]) / dt for d in range(dims))
    path = HermitePath(tuple(knots), tuple(tuple(v) for v in values), tuple(slopes))
    yaw_profile = PathAngle(3) if yaw is None else resolve_angle(yaw, previous.yaw_rad, path, True, "yaw")
    pitch_profile = PathAngle(4) if pitch is None else resolve_angle(pitch, previous.pitch_rad, path, False, "pitch")
    return Segment(kind, label, path, yaw_profile, pitch_profile, (("legs", float(len(points))),))


def goto(
    position_m: tuple[float, float, float] | None = None,
    *,
    previous: Pose,
    duration_s: float | None = None,
    max_speed_m_s: float | None = None,
    max_acc_m_s2: float | None = None,
    max_angular_rate_rad_s: float | None = None,
    yaw_rad: float | None = None,
    pitch_rad: float | None = None,
    yaw: AngleSpec | None = None,
    pitch: AngleSpec | None = None,
    label: str = "goto",
) -> Segment:
    """Smooth rest-to-rest move (9th-order smoothstep) from ``previous`` to a pose.

    ``position_m`` defaults to the previous position (turn/tilt in place); ``yaw_rad`` is
    reached the shortest way round. Duration: ``duration_s`` or from the peak limits.
    """
    if duration_s is not None and any(v is not None for v in (max_speed_m_s, max_acc_m_s2, max_angular_rate_rad_s)):
        raise ValueError("duration_s: give either duration_s or the max_* limits, not both")
    target = previous.position_m if position_m is None else position_m
    return waypoints(
        [Waypoint(_vec3(target, "position_m"), duration_s, yaw_rad, pitch_rad)],
        previous=previous,
        max_speed_m_s=max_speed_m_s,
        max_acc_m_s2=max_acc_m_s2,
        max_angular_rate_rad_s=max_angular_rate_rad_s,
        yaw=yaw,
        pitch=pitch,
        kind="goto",
        label=label,
    )


def _state_rows(ref: PayloadReference) -> tuple[tuple[float, ...], ...]:
    """A reference as ``JoinPath`` state rows: derivatives 0..4 of x, y, z, yaw, pitch (the
    angles' third and fourth derivatives, which a reference does not carry, as 0)."""
    pos = (ref.pos_m, ref.vel_m_s, ref.acc_m_s2, ref.jerk_m_s3, ref.snap_m_s4)
    yaw = (ref.yaw_rad, ref.yaw_rate_rad_s, ref.yaw_acc_rad_s2, 0.0, 0.0)
    pitch = (ref.pitch_rad, ref.pitch_rate_rad_s, ref.pitch_acc_rad_s2, 0.0, 0.0)
    return tuple((float(p[0]), float(p[1]), float(p[2]), float(y), float(q)) for p, y, q in zip(pos, yaw, pitch))


def moving(ref: PayloadReference) -> bool:
    """Whether a reference has any rate (a velocity, an angle rate or a higher derivative)."""
    rows = _state_rows(ref)[1:]
    return any(abs(v) > 1e-9 for row in rows for v in row)


def rest_reference(pose: Pose) -> PayloadReference:
    """The payload at rest at ``pose`` (every rate 0), as a :class:`join` end."""
    return hold(1.0, previous=pose).sample(0.0)


def join(
    start: PayloadReference,
    end: PayloadReference,
    *,
    duration_s: float,
    yaw: AngleSpec | None = None,
    pitch: AngleSpec | None = None,
    label: str = "join",
) -> Segment:
    """A move over ``duration_s`` [s] from the state ``start`` to the state ``end`` that keeps
    their velocities, accelerations and angle rates (``paths.JoinPath``): a transition between
    segments that do not stop there. Its kind is ``goto``. ``yaw``/``pitch``: a profile of the
    move's own (e.g. a goto's ``radial`` yaw) instead of joining the angle's states."""
    h = check_number("duration_s", duration_s, gt=0.0)
    path = JoinPath(h, _state_rows(start), _state_rows(end))
    yaw_profile = PathAngle(3) if yaw is None else resolve_angle(yaw, float(start.yaw_rad), path, True, "yaw")
    pitch_profile = (
        PathAngle(4) if pitch is None else resolve_angle(pitch, float(start.pitch_rad), path, False, "pitch")
    )
    return Segment("goto", label, path, yaw_profile, pitch_profile, (("legs", 1.0),))


def _full_speed_s(period_s: float, cycles: float | None, full_speed_s: float | None) -> float:
    if cycles is not None and full_speed_s is not None:
        raise ValueError("cycles: give either cycles or full_speed_s, not both")
    if cycles is not None:
        return check_number("cycles", cycles, ge=0.0) * period_s
    if full_speed_s is not None:
        return check_number("full_speed_s", full_speed_s, ge=0.0)
    return period_s


def lissajous(
    axes: tuple[Axis, Axis, Axis],
    period_s: float,
    *,
    previous: Pose | None = None,
    cycles: float | None = None,
    full_speed_s: float | None = None,
    ramp_in_s: float = 0.0,
    ramp_out_s: float = 0.0,
    start_phase_rad: float = 0.0,
    yaw: AngleSpec | None = None,
    pitch: AngleSpec | None = None,
    kind: str = "lissajous",
    label: str | None = None,
) -> Segment:
    """Periodic curve ``x_i = c_i + A_i fn_i(k_i phi + phase_i)`` with a ramped phase ``phi(t)``.

    ``cycles`` counts full-speed cycles (default 1), or give ``full_speed_s``; total duration is
    ``ramp_in_s + full_speed + ramp_out_s``. At full speed ``phi = start_phase + 2 pi t / T``.
    The curve starts where the formula puts it at ``start_phase_rad``; joining it to the previous
    segment is the caller's business (the loader adds a transition or reports the gap).

    Raises:
        ValueError: ``"field: why"``; ``period_s``, ``ramp_in_s``, ``ramp_out_s`` are checked by
            :class:`PhaseProfile` (``period_s`` first).
    """
    if len(axes) != 3:
        raise ValueError(f"axes: give three axes (x, y, z), got {len(axes)}")
    check_number("period_s", period_s, gt=0.0)
    profile = PhaseProfile(
        float(period_s),
        _full_speed_s(period_s, cycles, full_speed_s),
        float(ramp_in_s),
        float(ramp_out_s),
        float(start_phase_rad),
    )
    path = PhasePath((axes[0], axes[1], axes[2]), profile)
    centre = (axes[0].centre_m, axes[1].centre_m)
    prev_yaw = previous.yaw_rad if previous else None
    prev_pitch = previous.pitch_rad if previous else None
    info = (
        ("period_s", profile.period_s),
        ("ramp_in_s", profile.ramp_in_s),
        ("full_speed_s", profile.full_speed_s),
        ("ramp_out_s", profile.ramp_out_s),
        ("cycles_total", profile.cycles),
    )
    return Segment(
        kind,
        label or kind,
        path,
        resolve_angle(yaw, prev_yaw, path, True, "yaw", default_centre=centre),
        resolve_angle(pitch, prev_pitch, path, False, "pitch"),
        info,
    )


def lemniscate(
    period_s: float,
    *,
    rx_m: float = 1.0,
    ry_m: float = 1.0,
    rz_m: float = 0.0,
    z0_m: float = 0.0,
    centre_xy_m: tuple[float, float] = (0.0, 0.0),
    **kw: Any,
) -> Segment:
    """Paper eq. (26): ``[rx cos(2 pi t/T), ry sin(4 pi t/T), z0 + rz sin(4 pi t/T)]``.

    ``kw``: the keyword arguments of :func:`lissajous`.
    """
    cx, cy = centre_xy_m
    axes = (
        Axis(rx_m, 1, 0.0, "cos", cx),
        Axis(ry_m, 2, 0.0, "sin", cy),
        Axis(rz_m, 2, 0.0, "sin", z0_m),
    )
    return lissajous(axes, period_s, kind=str(kw.pop("kind", "lemniscate")), **kw)


def lemniscate28(
    period_s: float,
    *,
    rx_m: float = 1.0,
    ry_m: float = 1.0,
    rz_m: float = 0.0,
    z0_m: float = 0.0,
    centre_xy_m: tuple[float, float] = (0.0, 0.0),
    **kw: Any,
) -> Segment:
    """Paper eq. (28): ``[rx sin(4 pi t/T), ry cos(2 pi t/T), z0 + rz sin(4 pi t/T)]``.

    ``kw``: the keyword arguments of :func:`lissajous`.
    """
    cx, cy = centre_xy_m
    axes = (
        Axis(rx_m, 2, 0.0, "sin", cx),
        Axis(ry_m, 1, 0.0, "cos", cy),
        Axis(rz_m, 2, 0.0, "sin", z0_m),
    )
    return lissajous(axes, period_s, kind=str(kw.pop("kind", "lemniscate28")), **kw)


def circle(
    period_s: float,
    *,
    rx_m: float = 1.0,
    ry_m: float = 1.0,
    z0_m: float = 0.0,
    centre_xy_m: tuple[float, float] = (0.0, 0.0),
    **kw: Any,
) -> Segment:
    """Paper eq. (27): ``[rx sin(2 pi t/T), ry cos(2 pi t/T), z0]`` (clockwise seen from above).

    ``kw``: the keyword arguments of :func:`lissajous`.
    """
    cx, cy = centre_xy_m
    axes = (
        Axis(rx_m, 1, 0.0, "sin", cx),
        Axis(ry_m, 1, 0.0, "cos", cy),
        Axis(0.0, 1, 0.0, "sin", z0_m),
    )
    return lissajous(axes, period_s, kind=str(kw.pop("kind", "circle")), **kw)
