"""Mocap, odometry and delay-line models: schedule, latency, noise, determinism."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from sitl import AttitudeSetpoint, DelayLine, MocapModel, OdometryModel, World, WorldParams
from sitl.rigs import lift_with_holds
from sitl.rotations import quat_multiply


def _flying_world() -> World:
    world = World(WorldParams(), seed=0, bar_yaw_rad=0.5)
    lift_with_holds(world, 1.4, settle_s=0.5)
    return world


def _run(world: World, sensor, seconds: float) -> list:
    """Step tick by tick, feed every snapshot, collect what arrives."""
    frames = []
    end = world.tick + int(seconds * world.params.physics_rate_hz)
    while world.tick < end:
        world.step(1)
        sensor.feed(world.snapshot())
        frames.extend(sensor.pop_available(world.t_s))
    return frames


def test_capture_schedule_on_integer_ticks() -> None:
    mocap = MocapModel(rate_hz=120.0)
    ticks = [mocap.capture_tick(j) for j in range(121)]
    assert ticks[:4] == [0, 8, 17, 25]
    assert ticks[120] == 1000  # exactly 120 frames per second, no drift
    assert all(7 <= b - a <= 9 for a, b in itertools.pairwise(ticks))
    for t in range(0, 300):
        n = mocap.next_capture_tick(t)
        assert n >= t and mocap.is_capture_tick(n)
        assert all(not mocap.is_capture_tick(k) for k in range(t, n))
    with pytest.raises(ValueError, match="rate_hz"):
        MocapModel(rate_hz=0.0)
    with pytest.raises(ValueError, match="rate_hz"):
        MocapModel(rate_hz=2000.0)


def test_mocap_frames_rate_latency_and_truth() -> None:
    world = _flying_world()
    t_start = world.t_s
    mocap = MocapModel(rate_hz=120.0, latency_s=0.01, pos_noise_m=0.0, att_noise_rad=0.0)
    frames = _run(world, mocap, 1.0)
    # 120 captures in the second; the last 10 ms of them are still in flight
    assert len(frames) + mocap.pending() in (120, 121)
    assert 1 <= mocap.pending() <= 2
    for f in frames:
        assert f.t_available_s == pytest.approx(f.t_capture_s + 0.01)
        assert f.t_capture_s > t_start and set(f.bodies) == {"vehicle0", "vehicle1", "payload"}
        # capture times are integer ticks
        assert f.t_capture_s * 1000.0 == pytest.approx(round(f.t_capture_s * 1000.0), abs=1e-9)
    assert [f.frame_number for f in frames] == list(range(frames[0].frame_number, frames[0].frame_number + len(frames)))
    # a frame is delivered at the first tick at or after its capture + latency, never before
    snap = world.snapshot()
    last = frames[-1]
    assert last.t_available_s <= world.t_s + 1e-9
    np.testing.assert_allclose(last.bodies["payload"].pos_m, snap.bar.centre_m, atol=1e-4)  # still
    np.testing.assert_allclose(last.bodies["vehicle0"].pos_m, snap.vehicles[0].pos_m, atol=1e-9)
    np.testing.assert_allclose(last.bodies["payload"].quat_wxyz, snap.bar.quat_wxyz, atol=1e-6)


def test_payload_pose_is_the_bar_centre_and_axis() -> None:
    world = _flying_world()
    snap = world.snapshot()
    w, x, y, z = snap.bar.quat_wxyz
    # bar frame x axis (first column of R) is the bar axis
    x_axis = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])
    np.testing.assert_allclose(x_axis, snap.bar.axis, atol=1e-12)
    np.testing.assert_allclose(snap.bar.centre_m, snap.bar.end_pos_m.mean(axis=0), atol=1e-12)


def test_mocap_noise_statistics() -> None:
    world = _flying_world()
    mocap = MocapModel(rate_hz=200.0, latency_s=0.0, pos_noise_m=0.001, att_noise_rad=0.01, seed=4)
    snap = world.snapshot()
    truth_p = snap.vehicles[0].pos_m
    truth_q = snap.vehicles[0].quat_wxyz
    errors, angles = [], []
    for k in range(2000):
        # the same (static) truth fed at successive capture ticks
        tick = mocap.capture_tick(k)
        fake = type("S", (), {"tick": tick, "vehicles": snap.vehicles, "bar": snap.bar})()
        assert mocap.feed(fake)
        (frame,) = mocap.pop_available(tick / 1000.0)
        body = frame.bodies["vehicle0"]
        errors.append(body.pos_m - truth_p)
        w, x, y, z = quat_multiply(tuple(truth_q * np.array([1, -1, -1, -1])), tuple(body.quat_wxyz))
        angles.append(2.0 * np.array([x, y, z]) * math.copysign(1.0, w))
        assert np.linalg.norm(body.quat_wxyz) == pytest.approx(1.0)
    # std per axis within 10 % (2000 samples: the estimate's own spread is ~1.6 %), mean ~0
    np.testing.assert_allclose(np.std(errors, axis=0), [0.001] * 3, rtol=0.1)
    np.testing.assert_allclose(np.mean(errors, axis=0), [0.0] * 3, atol=1e-4)
    np.testing.assert_allclose(np.std(angles, axis=0), [0.01] * 3, rtol=0.1)


def test_mocap_is_deterministic_for_a_seed() -> None:
    out = []
    for seed in (1, 1, 2):
        world = _flying_world()
        frames = _run(world, MocapModel(seed=seed), 0.2)
        out.append(np.array([f.bodies["vehicle1"].pos_m for f in frames]))
    np.testing.assert_array_equal(out[0], out[1])
    assert not np.array_equal(out[0], out[2])


def test_mocap_dropouts() -> None:
    world = _flying_world()
    frames = _run(world, MocapModel(dropout_probability=0.3, seed=2), 1.0)
    seen = np.mean([len(f.bodies) for f in frames]) / 3
    assert seen == pytest.approx(0.7, abs=0.08)


def test_feed_ignores_off_schedule_and_repeated_ticks() -> None:
    world = World(WorldParams(), seed=0)
    mocap = MocapModel(rate_hz=100.0)
    assert mocap.feed(world.snapshot())  # tick 0
    assert not mocap.feed(world.snapshot())  # the same tick again
    world.step(3)
    assert not mocap.feed(world.snapshot())  # tick 3: not a capture tick
    world.step(7)
    assert mocap.feed(world.snapshot())  # tick 10
    assert mocap.pending() == 2


def test_odometry_frames() -> None:
    world = _flying_world()
    world.set_setpoint(0, AttitudeSetpoint(0.0, 0.0, 0.0, climb_rate_m_s=0.0))
    odo = OdometryModel(rate_hz=50.0, latency_s=0.02, seed=3)
    frames = _run(world, odo, 1.0)
    assert 49 <= len(frames) <= 51
    f = frames[-1]
    assert set(f.bodies) == {"vehicle0", "vehicle1"}
    assert f.t_available_s == pytest.approx(f.t_capture_s + 0.02)
    body = f.bodies["vehicle1"]
    assert body.vel_m_s.shape == (3,) and body.omega_rad_s.shape == (3,)
    np.testing.assert_allclose(body.pos_m, world.snapshot().vehicles[1].pos_m, atol=0.01)


def test_delay_line_fifo_latency_and_jitter() -> None:
    line: DelayLine[str] = DelayLine(latency_s=0.05)
    line.push(0.0, "a")
    line.push(0.01, "b")
    assert line.pop_due(0.049) == []
    assert line.pop_due(0.05) == ["a"]
    assert line.next_due_s() == pytest.approx(0.06)
    assert line.pop_due(1.0) == ["b"] and len(line) == 0

    jittery: DelayLine[int] = DelayLine(latency_s=0.02, jitter_s=0.03, seed=5)
    dues = [jittery.push(k * 0.001, k) for k in range(1000)]
    delays = np.array(dues) - np.arange(1000) * 0.001
    assert delays.min() >= 0.02 - 1e-12 and delays.max() <= 0.05 + 1e-12
    assert all(b >= a for a, b in itertools.pairwise(dues))  # FIFO: no overtaking
    out = []
    for k in range(2000):
        out += jittery.pop_due(k * 0.001)
    assert out == list(range(1000))

    again: DelayLine[int] = DelayLine(latency_s=0.02, jitter_s=0.03, seed=5)
    assert [again.push(k * 0.001, k) for k in range(1000)] == dues
    with pytest.raises(ValueError, match="latency_s"):
        DelayLine(latency_s=-1.0)
