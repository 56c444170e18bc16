"""What ends a flight in the physics world: the room's walls and ceiling, vehicle-bar contact, a
crash declared by a judge outside the physics (sitl.crashes).

Each check is triggered in a small world set up by hand (vehicles on the test rig's ideal
mounts, cables detached where the bar must stay put); times are checked against the kinematics
to a few physics ticks.
"""

from __future__ import annotations

import pytest

from sitl import BarParams, EnvironmentParams, RoomParams, World, WorldParams
from sitl.crashes import CRASH_KINDS, bar_contact, room_exit
from sitl.rigs import hover_with_payload, lift_with_holds

ROOM = RoomParams(x_m=(-3.0, 3.0), y_m=(-3.0, 3.0), ceiling_z_m=3.0)
RADIUS = 0.2  # the default vehicles' collision radius [m]
BAR_RADIUS = 0.006  # the default bar's radius [m]
TICK = 1e-3


def free_vehicles(world: World) -> World:
    """Both cables detached: the bar stays where it lies, the vehicles move alone."""
    world.set_cable_attached(0, False)
    world.set_cable_attached(1, False)
    return world


# --------------------------------------------------------------------------- the room


def test_room_params_validate() -> None:
    with pytest.raises(ValueError, match="x_m"):
        RoomParams(x_m=(1.0, -1.0))
    with pytest.raises(ValueError, match="ceiling_z_m"):
        RoomParams(ceiling_z_m=0.0)
    with pytest.raises(ValueError, match="room"):
        World(WorldParams(), seed=0, room=(-3.0, 3.0))  # type: ignore[arg-type]  # the wrong type on purpose


def test_a_vehicle_touching_a_wall_leaves_the_room() -> None:
    world = free_vehicles(World(WorldParams(), seed=0, room=ROOM))
    world.hold_vehicle(0, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0))
    world.hold_vehicle(1, (0.0, 1.5, 1.0))
    world.step(4000)
    crash = world.crash
    assert crash is not None and crash.kind == "left_room" and crash.vehicle == 0
    # its centre reaches 3 m - 0.2 m (its collision radius) after 2.8 s
    assert crash.t_s == pytest.approx(2.8, abs=3 * TICK)
    assert "vehicle 0" in crash.reason and "wall x = 3 m" in crash.reason and "t = 2.8" in crash.reason


def test_a_vehicle_touching_the_ceiling_leaves_the_room() -> None:
    world = free_vehicles(World(WorldParams(), seed=0, room=ROOM))
    world.hold_vehicle(0, (0.0, 0.0, 1.0))
    world.hold_vehicle(1, (0.0, 1.5, 1.0), (0.0, 0.0, 2.0))
    world.step(2000)
    crash = world.crash
    assert crash is not None and crash.kind == "left_room" and crash.vehicle == 1
    assert crash.t_s == pytest.approx((3.0 - RADIUS - 1.0) / 2.0, abs=3 * TICK)
    assert "ceiling z = 3 m" in crash.reason


def test_the_bar_outside_the_room_leaves_it() -> None:
    # the bar lies from x = -0.725 to 0.725; a wall at x = -0.7 cuts through end 0
    room = RoomParams(x_m=(-0.7, 3.0), y_m=(-3.0, 3.0), ceiling_z_m=3.0)
    world = free_vehicles(World(WorldParams(), seed=0, room=room))
    world.hold_vehicle(0, (0.0, -1.0, 1.0))
    world.hold_vehicle(1, (0.0, 1.0, 1.0))
    world.step(1)
    crash = world.crash
    assert crash is not None and crash.kind == "left_room" and crash.vehicle is None
    assert "bar end 0" in crash.reason and "wall x = -0.7 m" in crash.reason


def test_a_bar_swinging_into_a_wall_leaves_the_room() -> None:
    """Carried towards +x at 1 m/s and stopped dead, the bar swings on (about 0.4 m beyond the
    vehicles): its end 1 meets a wall that vehicle 1, stopped above it, stays clear of."""
    room = RoomParams(x_m=(-3.0, 1.5), y_m=(-3.0, 3.0), ceiling_z_m=3.0)
    world = World(WorldParams(), seed=0, room=room)
    lift_with_holds(world, 1.3)
    snap = world.snapshot()
    for i, v in enumerate(snap.vehicles):
        world.hold_vehicle(i, tuple(v.pos_m), (1.0, 0.0, 0.0))
    world.step(500)  # vehicle 1 from x = 0.725 to 1.225: 0.275 m from the wall, more than its radius
    assert world.crash is None
    snap = world.snapshot()
    for i, v in enumerate(snap.vehicles):
        world.hold_vehicle(i, tuple(v.pos_m))
    world.step(3000)
    crash = world.crash
    assert crash is not None and crash.kind == "left_room" and crash.vehicle is None, crash
    assert "bar end 1" in crash.reason and "wall x = 1.5 m" in crash.reason
    assert world.snapshot().vehicles[1].pos_m[0] == pytest.approx(1.225)


def test_without_a_room_the_world_is_open() -> None:
    world = free_vehicles(World(WorldParams(), seed=0))
    world.hold_vehicle(0, (0.0, 0.0, 1.0), (5.0, 0.0, 0.0))
    world.step(2000)  # 10 m away
    assert world.crash is None


def test_hovering_inside_the_room_is_no_crash() -> None:
    world = World(WorldParams(), seed=0, room=ROOM)
    hover_with_payload(world, height_m=1.3)
    world.step(2000)
    assert world.crash is None


def test_room_exit_names_the_first_body_outside() -> None:
    inside = [(0.0, 0.0, 1.0, RADIUS), (1.0, 0.0, 1.0, RADIUS)]
    bar = ((0.5, 0.0, 0.2), (1.0, 0.0, 0.0), (-0.725, 0.725), BAR_RADIUS)
    assert room_exit(ROOM, inside, *bar) is None
    out = room_exit(ROOM, [inside[0], (1.0, -2.81, 1.0, RADIUS)], *bar)
    assert out is not None and out[0] == 1 and "wall y = -3 m" in out[1]


# --------------------------------------------------------------------------- vehicle-bar contact


def test_the_bar_falling_onto_a_vehicle_is_a_contact() -> None:
    """No floor, no air drag: the bar falls from z = 0.006 onto vehicle 0 held 1 m below; contact
    when the bar's axis is within 0.2 m (collision radius) + 0.006 m (bar radius) of its centre."""
    params = WorldParams(bar=BarParams(drag_coefficient=0.0), environment=EnvironmentParams(ground_enabled=False))
    world = free_vehicles(World(params, seed=0))
    world.hold_vehicle(0, (0.1, 0.0, -1.0))
    world.hold_vehicle(1, (0.0, 2.0, 1.0))
    world.step(1000)
    crash = world.crash
    assert crash is not None and crash.kind == "vehicle_bar_contact" and crash.vehicle == 0
    fall_m = BAR_RADIUS + 1.0 - (RADIUS + BAR_RADIUS)
    assert crash.t_s == pytest.approx((2.0 * fall_m / 9.81) ** 0.5, abs=3 * TICK)
    assert "vehicle 0" in crash.reason and "touched the bar" in crash.reason


def test_a_vehicle_flying_into_the_hanging_bar_is_a_contact() -> None:
    """Vehicle 0 lets go of its cable at 3 m: the bar hangs from vehicle 1 (its ends between about
    0.75 and 2.2 m, swinging in the plane y = 0); vehicle 0 then flies along x at 1.5 m through it."""
    world = World(WorldParams(), seed=0, room=RoomParams(ceiling_z_m=5.0))
    lift_with_holds(world, 3.0)
    world.set_cable_attached(0, False)
    world.hold_vehicle(0, (-2.0, 0.0, 1.5), (1.0, 0.0, 0.0))
    world.step(4500)
    crash = world.crash
    assert crash is not None and crash.kind == "vehicle_bar_contact" and crash.vehicle == 0, crash
    snap = world.snapshot()
    assert not any(snap.bar.ends_on_ground)
    assert -2.0 < snap.vehicles[0].pos_m[0] < 2.2


def test_no_contact_is_judged_while_the_bar_rests_on_the_floor() -> None:
    """The vehicles take off from and land beside the bar's ends: the start layout."""
    world = free_vehicles(World(WorldParams(), seed=0, room=ROOM))
    world.hold_vehicle(0, (0.0, 0.0, 0.1))  # right above the bar's centre, 0.1 m up
    world.step(500)
    assert world.crash is None
    assert bar_contact(0, (0.0, 0.0, 0.1), RADIUS, (0.0, 0.0, 0.006), (1.0, 0.0, 0.0), (-0.725, 0.725), BAR_RADIUS)


def test_bar_contact_measures_the_distance_to_the_segment() -> None:
    centre, axis, arms = (0.0, 0.0, 0.5), (1.0, 0.0, 0.0), (-0.725, 0.725)
    assert bar_contact(1, (0.0, 0.0, 0.5 + 0.205), RADIUS, centre, axis, arms, BAR_RADIUS) is not None
    assert bar_contact(1, (0.0, 0.0, 0.5 + 0.207), RADIUS, centre, axis, arms, BAR_RADIUS) is None
    # beyond the end: the distance to the end, not to the axis' line
    assert bar_contact(1, (0.725 + 0.15, 0.0, 0.5 + 0.15), RADIUS, centre, axis, arms, BAR_RADIUS) is None
    assert bar_contact(1, (0.725 + 0.14, 0.0, 0.5 + 0.14), RADIUS, centre, axis, arms, BAR_RADIUS) is not None


# --------------------------------------------------------------------------- declared crashes


def test_a_declared_crash_ends_the_flight() -> None:
    world = World(WorldParams(), seed=0)
    world.step(100)
    with pytest.raises(ValueError, match="kind"):
        world.declare_crash("bored", "no reason")
    with pytest.raises(ValueError, match="reason"):
        world.declare_crash("far_from_plan", " ")
    with pytest.raises(ValueError, match="vehicle"):
        world.declare_crash("far_from_plan", "x", vehicle=2)
    world.declare_crash("far_from_plan", "payload 3 m from its plan")
    crash = world.crash
    assert crash is not None and crash.kind == "far_from_plan" and crash.t_s == 0.1
    assert crash.reason == "payload 3 m from its plan at t = 0.100 s"
    world.declare_crash("left_room", "later")  # the first crash stands
    world.step(100)
    assert world.crash == crash and world.tick == 100
    assert set(CRASH_KINDS) >= {"left_room", "vehicle_bar_contact", "far_from_plan", "cable_overload"}
