"""What ends a simulated flight: the crash kinds, their checks off the hot path, their reasons.

:class:`~sitl.world.World` checks every physics tick (inlined, cheap bounding tests) and calls
the functions here only when a test fails, to find out exactly what happened and to say so in one
line. Every crash is a :class:`~sitl.state.CrashInfo` with one of these kinds:

===================== ==========================================================================
kind                  when (threshold and where it comes from)
===================== ==========================================================================
``ground_impact``     a vehicle touches down faster than its ``crash_impact_speed_m_s``
``tilt``              a vehicle tilts beyond its ``crash_tilt_deg``
``vehicle_collision`` the vehicles' centres closer than the sum of their ``collision_radius_m``
``vehicle_bar_contact`` with the bar off the floor, a vehicle's centre within its
                      ``collision_radius_m`` (plus the bar's radius) of the bar: a propeller hits
                      the bar. Not judged while an end rests on the floor: the vehicles take off
                      from and land beside the bar ends (the start layout puts them there).
``cable_overload``    a cable's tension above ``CableParams.max_tension_n`` (the cord or its
                      attachment breaks)
``left_room``         a vehicle (centre within its ``collision_radius_m`` of a wall or the ceiling)
                      or a bar end (within the bar's radius) outside the :class:`RoomParams`
``far_from_plan``     declared by the simulation runner (``World.declare_crash``): the payload
                      far from its flight plan for longer than allowed (the plan is not the
                      physics' business)
``divergence``        a non-finite state, or positions, speeds or rates no flight reaches
===================== ==========================================================================

The simulator never imports the ground station; the runner turns the flight setup's room limits
into a :class:`RoomParams`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .params import RoomParams

CRASH_KINDS = (
    "ground_impact",
    "tilt",
    "vehicle_collision",
    "vehicle_bar_contact",
    "cable_overload",
    "left_room",
    "far_from_plan",
    "divergence",
)
"""Every kind a :class:`~sitl.state.CrashInfo` may have."""

MAX_POSITION_M = 1.0e4
MAX_SPEED_M_S = 200.0
MAX_BAR_RATE_RAD_S = 500.0
"""Divergence: no flight of these vehicles reaches such positions [m], speeds [m/s] or bar rates
[rad/s] (a numerical blow-up does, within a few ticks)."""

Point = tuple[float, float, float]


def room_box(room: RoomParams | None, radius0_m: float, radius1_m: float, bar_arm_m: float) -> tuple[float, ...]:
    """The room shrunk for a cheap test of each body's centre (15 bounds [m]): for vehicle 0, vehicle
    1 (by their collision radii) and the bar's centre of mass (by ``bar_arm_m``, its farthest end
    plus its radius): x min, x max, y min, y max, z max. Zeros without a room."""
    if room is None:
        return (0.0,) * 15
    (xlo, xhi), (ylo, yhi), top = room.x_m, room.y_m, room.ceiling_z_m
    box: tuple[float, ...] = ()
    for r in (radius0_m, radius1_m, bar_arm_m):
        box += (xlo + r, xhi - r, ylo + r, yhi - r, top - r)
    return box


def room_exit(
    room: RoomParams,
    vehicles: Sequence[tuple[float, float, float, float]],
    centre: Point,
    axis: Point,
    arms: tuple[float, float],
    bar_radius_m: float,
) -> tuple[int | None, str] | None:
    """The first body outside ``room``: (vehicle index or None for the bar, reason), or None.

    ``vehicles``: (x, y, z, collision radius) of each vehicle [m]; the bar: its ends are
    ``centre + arm * axis`` for each of ``arms`` [m], of radius ``bar_radius_m``.
    """
    bodies: list[tuple[int | None, str, Point, float]] = [
        (i, f"vehicle {i}", (x, y, z), r) for i, (x, y, z, r) in enumerate(vehicles)
    ]
    for k, a in enumerate(arms):
        end = (centre[0] + a * axis[0], centre[1] + a * axis[1], centre[2] + a * axis[2])
        bodies.append((None, f"bar end {k}", end, bar_radius_m))
    (xlo, xhi), (ylo, yhi) = room.x_m, room.y_m
    walls = (("x", 0, xlo, -1.0), ("x", 0, xhi, 1.0), ("y", 1, ylo, -1.0), ("y", 1, yhi, 1.0))
    for who, name, p, r in bodies:
        where = f"at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m"
        for coord, k, wall, sign in walls:
            if (p[k] - wall) * sign + r >= 0.0:
                return who, f"{name} {where} hit the wall {coord} = {wall:g} m (left the room)"
        if p[2] + r >= room.ceiling_z_m:
            return who, f"{name} {where} hit the ceiling z = {room.ceiling_z_m:g} m (left the room)"
    return None


def bar_contact(
    vehicle: int, p: Point, radius_m: float, centre: Point, axis: Point, arms: tuple[float, float], bar_radius_m: float
) -> str | None:
    """Why vehicle ``vehicle`` at ``p`` touches the bar, or None.

    The bar is the segment ``centre + s axis`` for ``s`` between ``arms`` (its ends' arms from
    ``centre`` along the unit ``axis``) [m]; contact when the distance from ``p`` to it is below
    ``radius_m + bar_radius_m``.
    """
    dx, dy, dz = p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]
    s = dx * axis[0] + dy * axis[1] + dz * axis[2]
    s = min(max(s, min(arms)), max(arms))
    qx, qy, qz = dx - s * axis[0], dy - s * axis[1], dz - s * axis[2]
    d = math.sqrt(qx * qx + qy * qy + qz * qz)
    if d >= radius_m + bar_radius_m:
        return None
    return (
        f"vehicle {vehicle} at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m touched the bar "
        f"({d:.2f} m from its axis, collision radius {radius_m:.2f} m)"
    )


def bar_contacts(
    vehicles: Sequence[tuple[float, float, float, float]],
    centre: Point,
    axis: Point,
    arms: tuple[float, float],
    bar_radius_m: float,
) -> tuple[int, str] | None:
    """The first vehicle touching the bar: (its index, reason), or None. ``vehicles``: (x, y, z,
    collision radius) of each [m]; the bar as in :func:`bar_contact`."""
    for i, (x, y, z, r) in enumerate(vehicles):
        reason = bar_contact(i, (x, y, z), r, centre, axis, arms, bar_radius_m)
        if reason is not None:
            return i, reason
    return None


def collision_reason(p0: Point, p1: Point, limit_m: float) -> str:
    """The vehicles at ``p0``, ``p1`` [m] closer than ``limit_m``: where and how close."""
    mid = ", ".join(f"{(a + b) / 2.0:.2f}" for a, b in zip(p0, p1))
    return f"vehicles 0 and 1 {math.dist(p0, p1):.2f} m apart at ({mid}) m, closer than {limit_m:.2f} m (collision)"


def diverged(bar_state: Sequence[float], vehicle_states: Sequence[Sequence[float]]) -> bool:
    """Non-finite or out of bounds: ``bar_state`` = centre, velocity, rate (9 values);
    ``vehicle_states``: position and velocity (6 values) of each vehicle."""
    values = list(bar_state)
    for v in vehicle_states:
        values += v
    if not all(math.isfinite(x) for x in values):
        return True
    cx, cy, cz, bvx, bvy, bvz, wx, wy, wz = bar_state
    if max(abs(cx), abs(cy), abs(cz)) > MAX_POSITION_M:
        return True
    if bvx * bvx + bvy * bvy + bvz * bvz > MAX_SPEED_M_S**2:
        return True
    if wx * wx + wy * wy + wz * wz > MAX_BAR_RATE_RAD_S**2:
        return True
    for px, py, pz, vx, vy, vz in vehicle_states:
        if max(abs(px), abs(py), abs(pz)) > MAX_POSITION_M:
            return True
        if vx * vx + vy * vy + vz * vz > MAX_SPEED_M_S**2:
            return True
    return False
