"""Cable-bar physics against closed-form results (docs/design.md section 5).

The vehicles are held on ideal mounts (``World.hold_vehicle``) so that only the cables, the bar
and gravity act. Tolerances are stated per check.

Bifilar pendulum, derived for our geometry: two vertical cables of length l at distance d from
the vertical axis through the centre of mass, each carrying its share of the weight M g. A
twist by a small angle phi moves each attachment sideways by d phi; each cable then leans by
d phi / l and pulls back horizontally with (its tension) * d phi / l. With the bar's centre of
mass midway between the cables both carry M g / 2, the restoring torque is
2 * d * (M g / 2) * d phi / l = M g d^2 phi / l, so I phi_dd = -(M g d^2 / l) phi and

    T = 2 pi sqrt(I l / (M g d^2)).

For a uniform bar with cables at its ends d = L/2, I = m L^2 / 12: T = 2 pi sqrt(l / (3 g)).
A point mass at the centre adds to M but not to I.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from sitl import CableParams, EnvironmentParams, World, WorldParams
from sitl.rigs import lift_with_holds

G = 9.81
HEIGHT = 1.5


def _lifted(params: WorldParams | None = None, seed: int = 0, yaw: float = 0.0) -> World:
    world = World(params or WorldParams(), seed=seed, bar_yaw_rad=yaw)
    lift_with_holds(world, HEIGHT)
    return world


def _period(signal: np.ndarray, dt: float) -> float:
    """Mean period from upward zero crossings (linear interpolation) of a zero-mean signal."""
    x = signal - signal.mean()
    idx = np.nonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))[0]
    t = (idx + x[idx] / (x[idx] - x[idx + 1])) * dt
    assert len(t) >= 3, "not enough oscillations to measure a period"
    return float((t[-1] - t[0]) / (len(t) - 1))


def _nudge(world: World, dv: tuple[tuple[float, float, float], tuple[float, float, float]], seconds: float) -> None:
    """Move the held vehicles at the given velocities for ``seconds``, then hold them still."""
    snap = world.snapshot()
    for i, v in enumerate(snap.vehicles):
        world.hold_vehicle(i, tuple(v.pos_m), dv[i])
    world.step(int(seconds * world.params.physics_rate_hz))
    snap = world.snapshot()
    for i, v in enumerate(snap.vehicles):
        world.hold_vehicle(i, tuple(v.pos_m))


def _record(world: World, seconds: float, fn) -> np.ndarray:
    out = []
    for _ in range(int(seconds * world.params.physics_rate_hz)):
        world.step()
        out.append(fn(world))
    return np.array(out)


def test_static_tension_is_half_the_bar_weight_each() -> None:
    world = _lifted()
    snap = world.snapshot()
    half = 0.5 * 0.155 * G
    assert snap.cable_taut == (True, True)
    # within 0.5 % of m g / 2 each (residual bounce is damped by the cables)
    np.testing.assert_allclose(snap.cable_tension_n, [half, half], rtol=5e-3)
    # the bar hangs one cable length (plus the static stretch T/k) below the vehicles
    stretch = half / 2000.0
    assert snap.bar.pos_m[2] == pytest.approx(HEIGHT - 0.8 - stretch, abs=2e-4)
    assert not any(snap.bar.ends_on_ground)


@pytest.mark.parametrize("axis", ["sideways", "along"])
def test_parallel_swing_period_is_simple_pendulum(axis: str) -> None:
    world = _lifted(yaw=0.3)
    yaw = 0.3
    along = (math.cos(yaw), math.sin(yaw), 0.0)
    side = (-math.sin(yaw), math.cos(yaw), 0.0)
    d = side if axis == "sideways" else along
    v = tuple(0.3 * c for c in d)
    _nudge(world, (v, v), 0.1)  # 3 cm shift of both mounts: a ~2 deg swing
    dt = world.dt_s
    x = _record(world, 9.0, lambda w: float(np.dot(w.snapshot().bar.pos_m, d)))
    l_eff = 0.8 + 0.5 * 0.155 * G / 2000.0
    expected = 2.0 * math.pi * math.sqrt(l_eff / G)
    # within 0.5 % (small-angle pendulum, ~2 deg amplitude: the amplitude correction is 0.01 %)
    assert _period(x, dt) == pytest.approx(expected, rel=5e-3)


def _bar_yaw(world: World) -> float:
    return world.snapshot().bar.yaw_rad


@pytest.mark.parametrize("centre_mass_kg", [0.0, 0.18])
def test_twist_period_is_bifilar_pendulum(centre_mass_kg: float) -> None:
    world = _lifted()
    if centre_mass_kg:
        world.add_point_mass(0.0, centre_mass_kg)
        world.step(2000)
    # opposite sideways moves of the two mounts twist the bar about the vertical
    _nudge(world, ((0.0, 0.2, 0.0), (0.0, -0.2, 0.0)), 0.1)
    dt = world.dt_s
    yaw = _record(world, 6.0, _bar_yaw)
    m_bar, length, l_cable = 0.155, 1.45, 0.8
    mass = m_bar + centre_mass_kg
    inertia = m_bar * length**2 / 12.0
    d = length / 2.0
    l_eff = l_cable + 0.5 * mass * G / 2000.0
    expected = 2.0 * math.pi * math.sqrt(inertia * l_eff / (mass * G * d**2))
    if not centre_mass_kg:
        assert expected == pytest.approx(2.0 * math.pi * math.sqrt(l_eff / (3.0 * G)), rel=1e-12)
    # within 1 % (small twist, ~1.5 deg; the coupling to vertical bounce is second order)
    assert _period(yaw, dt) == pytest.approx(expected, rel=1e-2)


def _conservative_world() -> World:
    params = WorldParams(
        cables=CableParams(damping_n_s_m=0.0),
        environment=EnvironmentParams(ground_enabled=False, air_density_kg_m3=0.0),
    )
    return World(params, seed=0)


def test_energy_is_conserved_without_damping_drag_and_ground() -> None:
    world = _conservative_world()
    snap = world.snapshot()
    # mounts at the static-equilibrium height: the bar hangs at rest from the first tick
    h = snap.bar.pos_m[2] + 0.8 + 0.5 * 0.155 * G / 2000.0
    for i, v in enumerate(snap.vehicles):
        world.hold_vehicle(i, (v.pos_m[0], v.pos_m[1], h))
    world.step(500)
    # mounts moved 3 cm in different directions: swing, twist and a little bounce
    _nudge(world, ((0.3, 0.3, 0.0), (0.0, -0.3, 0.0)), 0.1)
    e0 = world.energy().total_j
    energies, kinetic, slack = [], [], 0
    for _ in range(20_000):
        world.step()
        e = world.energy()
        energies.append(e.total_j)
        kinetic.append(e.kinetic_j)
        slack += not all(world.snapshot().cable_taut)
    energies = np.array(energies)
    peak_ke = max(kinetic)
    assert world.crash is None and slack == 0
    assert peak_ke > 5e-4  # it really moves
    # symplectic Euler: the error oscillates (order omega*dt), bounded, within 1 % of the
    # oscillation's peak kinetic energy ...
    assert np.max(np.abs(energies - e0)) < 0.01 * peak_ke
    # ... and does not drift: the mean of the last second equals the first's within 0.1 %
    assert abs(energies[-1000:].mean() - energies[:1000].mean()) < 1e-3 * peak_ke


def test_energy_is_conserved_through_slack_and_taut_cables() -> None:
    world = _conservative_world()
    # mounts fixed at 0.7 m, offset: the bar falls ~10 cm onto the cables, then bounces,
    # swings and twists, the cables going slack and taut again many times
    snap = world.snapshot()
    p0, p1 = snap.vehicles[0].pos_m, snap.vehicles[1].pos_m
    world.hold_vehicle(0, (p0[0] + 0.1, p0[1] + 0.15, 0.7))
    world.hold_vehicle(1, (p1[0] - 0.05, p1[1] - 0.1, 0.7))
    e0 = world.energy().total_j
    deviation_slack, peak_ke, snaps, was_slack = 0.0, 0.0, 0, True
    for _ in range(20_000):
        world.step()
        e = world.energy()
        peak_ke = max(peak_ke, e.kinetic_j)
        slack = not any(world.snapshot().cable_taut)
        snaps += was_slack and not slack
        was_slack = slack
        if slack:
            deviation_slack = max(deviation_slack, abs(e.total_j - e0))
    assert world.crash is None
    assert snaps > 10 and peak_ke > 0.1
    # while a stiff cable is being stretched the discrete energy dips (by up to ~10 % of the
    # kinetic energy, and returns); between such events it stays within 3 % of the peak kinetic
    # energy after 20 s and >10 slack-taut transitions
    assert deviation_slack < 0.03 * peak_ke


def test_energy_decays_with_cable_damping() -> None:
    params = WorldParams(environment=EnvironmentParams(ground_enabled=False, air_density_kg_m3=0.0))
    world = World(params, seed=0)
    snap = world.snapshot()
    for i, v in enumerate(snap.vehicles):
        world.hold_vehicle(i, (v.pos_m[0], v.pos_m[1], 0.9))
    e = [world.energy().total_j]
    for _ in range(5):
        world.step(1000)
        e.append(world.energy().total_j)
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(e))


def test_finer_step_agrees() -> None:
    """2 kHz and 1 kHz give the same swing (the step is converged)."""
    out = []
    for rate in (1000.0, 2000.0):
        world = _lifted(replace(WorldParams(), physics_rate_hz=rate))
        _nudge(world, ((0.0, 0.3, 0.0), (0.0, 0.3, 0.0)), 0.1)
        world.step(int(1.3 * rate))
        out.append(world.snapshot().bar.pos_m)
    np.testing.assert_allclose(out[0], out[1], atol=1e-3)
