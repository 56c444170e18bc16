"""World behaviour: layout, floor, lift-off, inner loops, point masses, wind, plates, crashes.

Tolerances are stated at each check.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from sitl import (
    AttitudeSetpoint,
    AutopilotKind,
    BarParams,
    CableParams,
    EnvironmentParams,
    QuadrotorParams,
    World,
    WorldParams,
    px4_like,
)
from sitl.rigs import hover_with_payload, lift_with_holds
from sitl.rotations import euler_from_quat, rotation_matrix_from_euler

G = 9.81
BAR_WEIGHT = 0.155 * G


def climb(rate: float, roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> AttitudeSetpoint:
    return AttitudeSetpoint(roll, pitch, yaw, climb_rate_m_s=rate)


def solo_world(vehicle: QuadrotorParams | None = None, **env) -> World:
    """Vehicle 0 alone: both cables detached, vehicle 1 stays on the floor."""
    v = vehicle or QuadrotorParams()
    world = World(WorldParams(vehicles=(v, v), environment=EnvironmentParams(**env)), seed=0)
    world.set_cable_attached(0, False)
    world.set_cable_attached(1, False)
    return world


def fly_to(world: World, height: float, i: int = 0) -> None:
    world.set_setpoint(i, climb(0.8))
    while world.snapshot().vehicles[i].pos_m[2] < height:
        world.step(10)
    world.set_setpoint(i, climb(0.0))
    world.step(2000)


# --------------------------------------------------------------------------- layout, time


def test_initial_layout() -> None:
    yaw = 0.4
    world = World(WorldParams(), seed=0, bar_centre_m=(1.0, -2.0, 0.0), bar_yaw_rad=yaw)
    snap = world.snapshot()
    axis = np.array((math.cos(yaw), math.sin(yaw), 0.0))
    centre = np.array((1.0, -2.0, 0.0))
    np.testing.assert_allclose(snap.vehicles[0].pos_m, centre - 0.725 * axis, atol=1e-12)
    np.testing.assert_allclose(snap.vehicles[1].pos_m, centre + 0.725 * axis, atol=1e-12)
    # bar axis at its radius above the floor, less the static contact sink (< 0.2 mm)
    assert snap.bar.pos_m[2] == pytest.approx(0.006, abs=2e-4)
    np.testing.assert_allclose(snap.bar.pos_m[:2], centre[:2], atol=1e-12)
    np.testing.assert_allclose(snap.bar.axis, axis, atol=1e-12)
    assert snap.bar.yaw_rad == pytest.approx(yaw)
    np.testing.assert_allclose(snap.bar.end_pos_m[:, :2], [snap.vehicles[0].pos_m[:2], snap.vehicles[1].pos_m[:2]])
    assert snap.cable_taut == (False, False)
    assert list(snap.cable_tension_n) == [0.0, 0.0]
    assert all(v.on_ground and not v.motors_on for v in snap.vehicles)
    assert snap.payload_mass_kg == pytest.approx(0.155)
    assert snap.t_s == 0.0 and snap.tick == 0 and snap.crash is None


def test_bar_centre_must_be_on_the_floor() -> None:
    with pytest.raises(ValueError, match="bar_centre_m"):
        World(WorldParams(), seed=0, bar_centre_m=(0.0, 0.0, 1.0))


def test_time_is_integer_ticks() -> None:
    world = World(WorldParams(), seed=0)
    for _ in range(2500):
        world.step()
    world.step(7500)
    assert world.tick == 10_000
    assert world.t_s == 10.0  # exact: tick / rate, never an accumulated sum
    assert world.snapshot().t_s == 10.0


# --------------------------------------------------------------------------- floor, lift-off


def test_bar_rests_on_the_floor_with_slack_cables() -> None:
    world = World(WorldParams(), seed=0)
    world.step(2000)
    snap = world.snapshot()
    assert snap.bar.pos_m[2] == pytest.approx(0.006, abs=2e-4)
    assert np.linalg.norm(snap.bar.vel_m_s) < 1e-6
    assert snap.bar.ends_on_ground == (True, True)
    assert list(snap.cable_tension_n) == [0.0, 0.0]
    for v in snap.vehicles:
        assert v.on_ground and v.pos_m[2] == 0.0 and np.linalg.norm(v.vel_m_s) == 0.0
    assert world.crash is None


def test_lift_off_slack_to_taut_to_hover() -> None:
    world = World(WorldParams(), seed=0)
    for i in (0, 1):
        world.set_setpoint(i, climb(0.4))
    tensions, bar_z, t_taut = [], [], None
    for _ in range(300):  # 3 s at 0.4 m/s
        world.step(10)
        s = world.snapshot()
        tensions.append(s.cable_tension_n.copy())
        bar_z.append(s.bar.pos_m[2])
        if t_taut is None and all(s.cable_taut):
            t_taut = s.t_s
    tensions = np.array(tensions)
    # slack (zero tension) until the vehicles are a cable length above the ends: ~0.8 / 0.4 s
    # plus the climb loop's 0.25 s lag
    assert t_taut is not None and 1.9 < t_taut < 2.4
    assert np.all(tensions[: int((t_taut - 0.2) * 100)] == 0.0)
    assert bar_z[int((t_taut - 0.2) * 100)] == pytest.approx(0.006, abs=3e-4)
    for i in (0, 1):
        world.set_setpoint(i, climb(0.0))
    world.step(4000)
    s = world.snapshot()
    assert world.crash is None
    assert s.bar.pos_m[2] > 0.2 and not any(s.bar.ends_on_ground)
    # hovering: each cable carries half the bar's weight within 2 %
    np.testing.assert_allclose(s.cable_tension_n, [BAR_WEIGHT / 2] * 2, rtol=0.02)
    for v in s.vehicles:
        assert abs(v.vel_m_s[2]) < 0.01


def test_vehicle_sits_on_the_floor_when_thrust_is_below_weight() -> None:
    world = World(WorldParams(vehicles=(px4_like(QuadrotorParams()),) * 2), seed=0)
    world.set_setpoint(0, AttitudeSetpoint(0.0, 0.0, 0.0, thrust=0.3))
    world.step(1000)
    v = world.snapshot().vehicles[0]
    assert v.on_ground and v.pos_m[2] == 0.0 and v.thrust_n == pytest.approx(0.3 * 11.0, rel=1e-6)
    assert world.crash is None


def test_gentle_landing_is_not_a_crash() -> None:
    world = solo_world()
    fly_to(world, 1.0)
    world.set_setpoint(0, climb(-0.8))
    world.step(3000)
    v = world.snapshot().vehicles[0]
    assert world.crash is None and v.on_ground and v.pos_m[2] == 0.0
    assert v.thrust_n < 0.5 * 0.5 * G  # the integrator winds down once it cannot descend


# --------------------------------------------------------------------------- inner loops


def test_attitude_loop_is_second_order_with_stated_lag() -> None:
    world = solo_world()
    fly_to(world, 2.0)
    world.set_setpoint(0, climb(0.0, pitch=0.2))
    pitch = []
    for _ in range(1500):
        world.step()
        pitch.append(world.snapshot().vehicles[0].euler_rad[1])
    pitch = np.array(pitch)
    p = QuadrotorParams()
    zeta, wn = p.attitude_damping_ratio, p.attitude_natural_frequency_rad_s
    overshoot = math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2))
    assert pitch.max() == pytest.approx(0.2 * (1.0 + overshoot), rel=0.01)
    assert pitch[-1] == pytest.approx(0.2, rel=1e-3)
    # effective lag: area between the step and the response = 2 zeta / wn (~0.15 s), within 2 %
    lag = float(np.sum(0.2 - pitch) * world.dt_s / 0.2)
    assert lag == pytest.approx(2.0 * zeta / wn, rel=0.02)
    assert 0.13 < lag < 0.17


def test_setpoints_are_clamped_to_max_tilt() -> None:
    world = solo_world()
    fly_to(world, 2.0)
    world.set_setpoint(0, climb(0.0, roll=1.0, pitch=1.0))
    world.step(1500)
    roll, pitch, _ = world.snapshot().vehicles[0].euler_rad
    tilt = math.acos(math.cos(roll) * math.cos(pitch))
    assert tilt == pytest.approx(math.radians(15.0), rel=0.01)


def test_attitude_sign_conventions() -> None:
    """Positive pitch accelerates to +x, positive roll to -y (paper eq. 11); quat matches R."""
    for roll, pitch, expect in ((0.0, 0.15, (1, 0)), (0.15, 0.0, (0, -1))):
        world = solo_world()
        fly_to(world, 2.0)
        world.set_setpoint(0, climb(0.0, roll=roll, pitch=pitch, yaw=0.0))
        world.step(1000)
        v = world.snapshot().vehicles[0]
        assert np.sign(v.vel_m_s[0]) == expect[0] or expect[0] == 0
        assert np.sign(v.vel_m_s[1]) == expect[1] or expect[1] == 0
        assert abs(v.vel_m_s[0 if expect[0] == 0 else 1]) < 1e-3
        np.testing.assert_allclose(euler_from_quat(tuple(v.quat_wxyz)), v.euler_rad, atol=1e-12)
        r = np.array(rotation_matrix_from_euler(*v.euler_rad))
        w, x, y, z = v.quat_wxyz
        r_q = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        np.testing.assert_allclose(r, r_q, atol=1e-12)


def test_climb_rate_loop_holds_rate_under_half_the_task5_payload() -> None:
    """Task 5's 575 g payload (bar + 180 g + 240 g at the ends): each vehicle carries ~0.29 kg
    (58 % of its own mass) and still holds its commanded climb rate (integral action)."""
    params = WorldParams(cables=CableParams(length_m=1.15))
    world = World(params, seed=0)
    hover_with_payload(world, height_m=1.5)
    world.add_point_mass(+0.725, 0.18)  # at vehicle 0's end
    world.add_point_mass(-0.725, 0.24)  # at vehicle 1's end
    for i in (0, 1):
        world.set_setpoint(i, climb(0.0))
    world.step(4000)
    s = world.snapshot()
    np.testing.assert_allclose(s.cable_tension_n, [(0.0775 + 0.18) * G, (0.0775 + 0.24) * G], rtol=0.02)
    z0 = [v.pos_m[2] for v in s.vehicles]
    for v in s.vehicles:
        assert abs(v.vel_m_s[2]) < 0.01
    for i in (0, 1):
        world.set_setpoint(i, climb(0.3))
    world.step(1500)
    vz = []
    commands = []
    for _ in range(100):
        world.step(10)
        s = world.snapshot()
        vz.append([v.vel_m_s[2] for v in s.vehicles])
        commands.append([v.thrust_command for v in s.vehicles])
    vz = np.array(vz)
    # the commanded 0.3 m/s within 5 % (mean over 1 s, after 1.5 s), motors not saturated
    np.testing.assert_allclose(vz.mean(axis=0), [0.3, 0.3], rtol=0.05)
    assert np.max(commands) < 0.95
    for i in (0, 1):
        world.set_setpoint(i, climb(0.0))
    world.step(3000)
    s = world.snapshot()
    assert world.crash is None
    for v, z in zip(s.vehicles, z0):
        assert abs(v.vel_m_s[2]) < 0.01 and v.pos_m[2] > z + 0.3


def test_climb_rate_loop_without_load_is_first_order() -> None:
    world = solo_world()
    fly_to(world, 2.0)
    world.set_setpoint(0, climb(0.5))
    vz = []
    for _ in range(1500):
        world.step()
        vz.append(world.snapshot().vehicles[0].vel_m_s[2])
    tau = QuadrotorParams().climb_rate_time_constant_s
    i63 = int(np.argmax(np.array(vz) >= 0.5 * (1 - math.exp(-1))))
    # 63 % of the step after tau (0.25 s) plus the motor lag, within 0.03 s
    assert (i63 + 1) * world.dt_s == pytest.approx(tau, abs=0.03)
    assert vz[-1] == pytest.approx(0.5, rel=0.01)


def test_px4_hover_thrust_is_weight_over_scaled_max_thrust() -> None:
    vehicle = px4_like(replace(QuadrotorParams(), thrust_scale=0.95, drag_coefficients_n_s_m=(0.27, 0.255, 0.0)))
    world = solo_world(vehicle)
    hover = 0.5 * G / (0.95 * 11.0)
    assert vehicle.hover_thrust == pytest.approx(hover)
    world.set_setpoint(0, AttitudeSetpoint(0.0, 0.0, 0.0, thrust=hover * 1.3))
    world.step(800)
    world.set_setpoint(0, AttitudeSetpoint(0.0, 0.0, 0.0, thrust=hover))
    world.step(300)  # 10 motor time constants
    v1 = world.snapshot().vehicles[0]
    world.step(2000)
    v2 = world.snapshot().vehicles[0]
    assert not v1.on_ground and v1.vel_m_s[2] > 0.5
    assert v2.thrust_n == pytest.approx(0.5 * G, rel=1e-6)
    # at hover thrust the vertical speed stays constant (no vertical drag here): < 1 mm/s over 2 s
    assert abs(v2.vel_m_s[2] - v1.vel_m_s[2]) < 1e-3


# --------------------------------------------------------------------------- point masses


def test_point_mass_changes_tensions_by_the_lever_rule() -> None:
    world = World(WorldParams(), seed=0)
    lift_with_holds(world, 1.5)
    offset, mass = 0.3, 0.2
    world.add_point_mass(offset, mass)
    world.step(3000)
    s = world.snapshot()
    length = 1.45
    # cable 0 is at +L/2 (vehicle 0's end) in the offset coordinate
    t0 = G * (0.155 / 2 + mass * (length / 2 + offset) / length)
    t1 = G * (0.155 / 2 + mass * (length / 2 - offset) / length)
    np.testing.assert_allclose(s.cable_tension_n, [t0, t1], rtol=0.005)
    assert s.payload_mass_kg == pytest.approx(0.355)
    assert s.bar.com_offset_m == pytest.approx(mass * offset / 0.355)
    # the bar stays (nearly) level: the cables' stretch differs by (t0 - t1) / k
    assert abs(s.bar.pitch_rad) < 2.0 * (t0 - t1) / 2000.0 / length


def test_point_mass_added_in_flight_keeps_momentum() -> None:
    world = World(WorldParams(), seed=0)
    lift_with_holds(world, 1.5)
    snap = world.snapshot()
    for i, v in enumerate(snap.vehicles):
        world.hold_vehicle(i, tuple(v.pos_m), (0.0, 0.4, 0.0))
    world.step(150)
    before = world.snapshot().bar
    world.add_point_mass(-0.5, 0.1)
    after = world.snapshot().bar
    np.testing.assert_allclose(
        after.mass_kg * after.vel_m_s,
        before.mass_kg * before.vel_m_s + 0.1 * _point_velocity(before, -0.5),
        rtol=1e-12,
        atol=1e-12,
    )
    np.testing.assert_allclose(after.centre_m, before.centre_m, atol=1e-12)
    np.testing.assert_allclose(after.end_pos_m, before.end_pos_m, atol=1e-12)
    np.testing.assert_allclose(after.omega_rad_s, before.omega_rad_s)


def _point_velocity(bar, offset: float) -> np.ndarray:
    r = bar.centre_m - offset * bar.axis - bar.pos_m
    return bar.vel_m_s + np.cross(bar.omega_rad_s, r)


def test_point_mass_must_lie_on_the_bar() -> None:
    world = World(WorldParams(), seed=0)
    with pytest.raises(ValueError, match="offset_m"):
        world.add_point_mass(0.8, 0.1)
    with pytest.raises(ValueError, match="mass_kg"):
        world.add_point_mass(0.0, -0.1)


# --------------------------------------------------------------------------- wind, plates


def test_steady_wind_carries_a_level_vehicle_at_wind_speed() -> None:
    world = solo_world()
    fly_to(world, 2.0)
    world.set_wind((1.0, -0.5, 0.0))
    world.step(15_000)  # drag time constant m / d ~ 2 s
    v = world.snapshot().vehicles[0].vel_m_s
    np.testing.assert_allclose(v[:2], [1.0, -0.5], atol=0.01)


def test_gusts_have_the_stated_statistics() -> None:
    world = World(WorldParams(), seed=3)
    world.set_wind((0.5, 0.0, 0.0), gust_std_m_s=0.4, gust_correlation_time_s=0.5)
    samples = []
    for _ in range(4000):  # 200 s, every 50 ms
        world.step(50)
        samples.append(world.snapshot().wind_m_s)
    samples = np.array(samples)
    # 200 s / 0.5 s = 400 correlation times: mean within 0.1 m/s, std within 15 %
    np.testing.assert_allclose(samples.mean(axis=0), [0.5, 0.0, 0.0], atol=0.1)
    np.testing.assert_allclose(samples.std(axis=0), [0.4] * 3, rtol=0.15)
    lag = 10  # 0.5 s: autocorrelation exp(-1)
    x = samples[:, 1] - samples[:, 1].mean()
    rho = float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x))
    assert rho == pytest.approx(math.exp(-1.0), abs=0.1)


def _terminal_speed(world: World, pitch: float) -> float:
    world.set_setpoint(0, climb(0.0, pitch=pitch))
    world.step(25_000)
    return float(world.snapshot().vehicles[0].vel_m_s[0])


def test_drag_plate_quadratic_drag_and_mass() -> None:
    pitch = math.radians(10.0)
    speeds = []
    for plate in (None, {}, {"normal_body": (0.0, 1.0, 0.0)}):
        world = solo_world()
        if plate is not None:
            world.set_drag_plates(True, vehicles=(0,), **plate)
        fly_to(world, 3.0)
        speeds.append(_terminal_speed(world, pitch))
        if plate == {}:
            assert world.snapshot().vehicles[0].mass_kg == pytest.approx(0.56)
            assert abs(world.snapshot().vehicles[0].vel_m_s[2]) < 0.01  # integrator carries 60 g
    bare, plate, edge_on = speeds
    # steady state: horizontal thrust (m g tan(pitch), vertical balance by the climb loop)
    # balances linear + plate drag; body-axis drag at 10 deg tilt mixes x and z coefficients
    p = QuadrotorParams()
    d_x = p.drag_coefficients_n_s_m[0] * math.cos(pitch) ** 2 + p.drag_coefficients_n_s_m[2] * math.sin(pitch) ** 2
    assert bare == pytest.approx(0.5 * G * math.tan(pitch) / d_x, rel=0.02)
    k = 0.5 * 1.2 * 1.2 * 0.0625
    force = 0.56 * G * math.tan(pitch)
    expected = (-d_x + math.sqrt(d_x**2 + 4 * k * force)) / (2 * k)
    assert plate == pytest.approx(expected, rel=0.02)
    assert plate < 0.85 * bare
    # a plate facing sideways (normal body y) meets the forward flow edge-on: only its mass counts
    assert edge_on == pytest.approx(0.56 * G * math.tan(pitch) / d_x, rel=0.02)


def test_drag_plate_thrust_loss_is_carried_by_the_climb_loop() -> None:
    world = solo_world()
    world.set_drag_plates(True, thrust_loss=0.1, vehicles=(0,))
    fly_to(world, 1.0)
    world.step(3000)
    v = world.snapshot().vehicles[0]
    assert abs(v.vel_m_s[2]) < 0.005
    assert v.thrust_n == pytest.approx(0.56 * G, rel=0.01)
    assert v.thrust_command == pytest.approx(0.56 * G / (0.9 * 11.0), rel=0.01)


# --------------------------------------------------------------------------- crashes


def test_motors_off_in_the_air_is_a_ground_impact() -> None:
    world = World(WorldParams(), seed=0)
    hover_with_payload(world, height_m=1.3)
    assert world.crash is None
    t_off = world.t_s
    world.set_setpoint(0, None)
    world.step(3000)
    crash = world.crash
    assert crash is not None and crash.kind == "ground_impact" and crash.vehicle == 0
    assert "vehicle 0" in crash.reason and "m/s" in crash.reason
    # free fall from 1.3 m takes 0.51 s; the motors spin down over ~0.1 s (lag 0.03 s)
    assert 0.5 < crash.t_s - t_off < 0.7
    assert crash.t_s == world.t_s
    frozen = world.snapshot()
    world.step(1000)
    after = world.snapshot()
    assert after.tick == frozen.tick and after.crash == crash
    np.testing.assert_array_equal(after.vehicles[1].pos_m, frozen.vehicles[1].pos_m)


def test_vehicles_closer_than_their_size_collide() -> None:
    world = World(WorldParams(), seed=0)
    world.set_cable_attached(0, False)
    world.set_cable_attached(1, False)
    world.hold_vehicle(0, (-0.725, 0.0, 1.0), (1.0, 0.0, 0.0))
    world.hold_vehicle(1, (0.725, 0.0, 1.0))
    world.step(2000)
    crash = world.crash
    assert crash is not None and crash.kind == "vehicle_collision"
    # contact when the centres are 0.4 m apart: after (1.45 - 0.4) / 1 m/s
    assert crash.t_s == pytest.approx(1.05, abs=2e-3)


def test_tilt_beyond_limit_is_a_crash() -> None:
    vehicle = replace(QuadrotorParams(), crash_tilt_deg=16.0)
    world = solo_world(vehicle)
    fly_to(world, 2.0)
    world.set_setpoint(0, climb(0.0, pitch=math.radians(15.0)))  # 4.6 % overshoot -> 15.7 deg
    world.step(2000)
    assert world.crash is None
    world.set_setpoint(0, climb(0.0, pitch=-math.radians(15.0)))  # reversing overshoots more
    world.step(2000)
    assert world.crash is not None and world.crash.kind == "tilt"


def test_cable_overload_is_a_crash() -> None:
    world = World(WorldParams(cables=CableParams(max_tension_n=5.0)), seed=0)
    lift_with_holds(world, 1.3)
    snap = world.snapshot()
    world.hold_vehicle(0, tuple(snap.vehicles[0].pos_m), (0.0, 0.0, 2.0))  # yank
    world.step(500)
    assert world.crash is not None and world.crash.kind == "cable_overload"


def test_divergence_is_a_crash() -> None:
    world = World(WorldParams(), seed=0)
    world.set_cable_attached(0, False)
    world.hold_vehicle(0, (0.0, 0.0, 1.0), (0.0, 0.0, 500.0))
    world.step(200)
    assert world.crash is not None and world.crash.kind == "divergence"


# --------------------------------------------------------------------------- inputs, determinism


def test_setpoint_validation() -> None:
    world = World(WorldParams(), seed=0)
    with pytest.raises(ValueError, match="climb_rate_m_s"):
        world.set_setpoint(0, AttitudeSetpoint(0.0, 0.0, 0.0, thrust=0.5))
    with pytest.raises(ValueError, match="roll_rad"):
        world.set_setpoint(0, AttitudeSetpoint(float("nan"), 0.0, 0.0, climb_rate_m_s=0.0))
    with pytest.raises(ValueError, match="vehicle index"):
        world.set_setpoint(2, climb(0.0))
    px4 = World(WorldParams(vehicles=(px4_like(QuadrotorParams()),) * 2), seed=0)
    with pytest.raises(ValueError, match="thrust"):
        px4.set_setpoint(1, climb(0.0))
    with pytest.raises(ValueError, match="n:"):
        world.step(-1)


def _scripted_flight(seed: int) -> World:
    world = World(WorldParams(environment=EnvironmentParams(gust_std_m_s=0.3)), seed=seed)
    world.set_wind((0.4, 0.2, 0.0), gust_std_m_s=0.3)
    for k in range(400):
        t = k * 0.01
        for i in (0, 1):
            world.set_setpoint(i, climb(0.5 if t < 2.5 else 0.0, roll=0.02 * math.sin(t), pitch=0.03 * math.cos(2 * t)))
        world.step(10)
    world.add_point_mass(0.2, 0.05)
    world.step(500)
    return world


def test_deterministic_for_a_seed() -> None:
    a, b, c = _scripted_flight(5), _scripted_flight(5), _scripted_flight(6)
    sa, sb, sc = a.snapshot(), b.snapshot(), c.snapshot()
    for va, vb in zip(sa.vehicles, sb.vehicles):
        np.testing.assert_array_equal(va.pos_m, vb.pos_m)
        np.testing.assert_array_equal(va.quat_wxyz, vb.quat_wxyz)
    np.testing.assert_array_equal(sa.bar.pos_m, sb.bar.pos_m)
    np.testing.assert_array_equal(sa.cable_tension_n, sb.cable_tension_n)
    assert not np.array_equal(sa.bar.pos_m, sc.bar.pos_m)  # gusts differ with the seed


def test_vehicle_command_like_objects_are_accepted() -> None:
    class Command:  # the core's VehicleCommand has these fields
        roll_rad, pitch_rad, yaw_rad, climb_rate_m_s, thrust = 0.0, 0.0, 0.0, 0.5, None

    world = World(WorldParams(), seed=0)
    world.set_setpoint(0, Command())
    world.step(1000)
    assert world.snapshot().vehicles[0].pos_m[2] > 0.2


def test_released_cable_drops_the_payload_end() -> None:
    world = World(WorldParams(), seed=0)
    lift_with_holds(world, 1.5)
    world.set_cable_attached(1, False)
    world.step(2000)
    s = world.snapshot()
    assert s.cable_tension_n[1] == 0.0 and s.cable_attached == (True, False)
    assert s.bar.ends_on_ground[1] and s.bar.pitch_rad == pytest.approx(-math.asin(0.7 / 1.45), abs=0.02)
    # hanging from one end, the other on the floor (a lever about it): tension m g / 2 within 5 %
    assert s.cable_tension_n[0] == pytest.approx(BAR_WEIGHT / 2, rel=0.05)


def test_bar_params_change_the_payload() -> None:
    world = World(WorldParams(bar=BarParams(length_m=1.15, mass_kg=0.2)), seed=0)
    s = world.snapshot()
    assert s.payload_mass_kg == 0.2
    assert np.linalg.norm(s.vehicles[1].pos_m - s.vehicles[0].pos_m) == pytest.approx(1.15)
    assert s.bar.inertia_kg_m2 == pytest.approx(0.2 * 1.15**2 / 12)


def test_autopilot_kind_strings() -> None:
    assert QuadrotorParams(autopilot="thrust").autopilot is AutopilotKind.THRUST


# --------------------------------------------------------------------------- one call, many marks


def _marked_flight(world: World, end: int, marks: list[Any], *, one_call: bool) -> list[Any]:
    """Step ``world`` to tick ``end`` doing ``marks`` (StepMark), in one call or mark to mark;
    returns the recorded poses."""
    if one_call:
        return world.step(end - world.tick, marks)
    poses = []
    for m in marks:
        world.step(m.tick - world.tick)
        if m.capture:
            poses.append(world.pose_snapshot())
        for i, sp in m.setpoints:
            world.set_setpoint(i, sp)
    world.step(end - world.tick)
    return poses


def test_step_with_marks_is_stepping_mark_to_mark_bit_for_bit() -> None:
    from sitl import StepMark

    marks = [
        StepMark(7, capture=True),
        StepMark(8, setpoints=((0, climb(0.5)), (1, climb(0.5, roll=0.02)))),
        StepMark(15, capture=True, setpoints=((1, climb(0.6, pitch=-0.03)),)),
        StepMark(333, capture=True),
        StepMark(334, setpoints=((0, climb(0.2, yaw=0.3)), (0, climb(0.4)))),
        StepMark(990, capture=True, setpoints=((0, None),)),  # motors off: falls
        StepMark(1200, capture=True),  # the last tick
    ]
    results = []
    for one_call in (True, False):
        world = World(WorldParams(), seed=3)
        for i in (0, 1):
            world.set_setpoint(i, climb(0.8))
        world.step(400)  # in the air, cables taut
        world.add_gust((1.5, -0.5, 0.2), 0.6)  # the gust's wind updates restart at each mark
        shifted = [m._replace(tick=m.tick + 400) for m in marks]
        poses = _marked_flight(world, 1600, shifted, one_call=one_call)
        s = world.snapshot()
        results.append((poses, s.vehicles[0].pos_m.tolist(), s.vehicles[1].vel_m_s.tolist(), s.bar.pos_m.tolist()))
    (poses_a, *truth_a), (poses_b, *truth_b) = results
    assert len(poses_a) == 5 and poses_a == poses_b  # tuples of floats: exact
    assert truth_a == truth_b
    assert truth_a[0] != pytest.approx([0.0, 0.0, 0.0])  # it flew


def test_step_marks_must_lie_in_the_steps() -> None:
    from sitl import StepMark

    world = World(WorldParams(), seed=0)
    with pytest.raises(ValueError, match="marks"):
        world.step(10, [StepMark(11, capture=True)])
    with pytest.raises(ValueError, match="marks"):
        world.step(10, [StepMark(5), StepMark(5)])
    assert world.tick == 0


def test_bar_truth_is_the_snapshot_bar() -> None:
    world = World(WorldParams(), seed=1, bar_yaw_rad=0.4)
    for i in (0, 1):
        world.set_setpoint(i, climb(0.6, roll=0.05 * i))
    world.add_point_mass(0.3, 0.1)
    world.step(2500)
    s, b = world.snapshot().bar, world.bar_truth()
    assert b.centre_m == tuple(s.centre_m.tolist())
    assert b.end_pos_m == tuple(tuple(e) for e in s.end_pos_m.tolist())
    assert (b.yaw_rad, b.pitch_rad) == (s.yaw_rad, s.pitch_rad)
    assert s.pos_m[2] > 0.2  # lifted: a pose that is not the start
