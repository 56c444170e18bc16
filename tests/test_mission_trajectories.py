"""Trajectories: analytic derivatives vs central differences, continuity, ramps, paper formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.core.types import PayloadReference
from groundstation.mission import trajectories as tr
from groundstation.mission.trajectories import AngleMode, AngleSpec, Axis, Pose

H = 1e-4


def _vec(ref: PayloadReference, name: str) -> np.ndarray:
    return np.atleast_1d(np.asarray(getattr(ref, name), dtype=float))


# (quantity, its time derivative) pairs checked by central differences.
CHAINS = [
    ("pos_m", "vel_m_s"),
    ("vel_m_s", "acc_m_s2"),
    ("acc_m_s2", "jerk_m_s3"),
    ("jerk_m_s3", "snap_m_s4"),
    ("yaw_rad", "yaw_rate_rad_s"),
    ("yaw_rate_rad_s", "yaw_acc_rad_s2"),
    ("pitch_rad", "pitch_rate_rad_s"),
    ("pitch_rate_rad_s", "pitch_acc_rad_s2"),
]


def assert_derivatives(traj: tr.Trajectory, times: list[float] | np.ndarray, tol: float = 1e-6) -> None:
    """Each derivative equals the central difference of the quantity below it (relative tol)."""
    checked = 0
    for t in times:
        t = float(t)
        if t - H < 0.0 or t + H > traj.duration_s:
            continue
        ref, before, after = traj.sample(t), traj.sample(t - H), traj.sample(t + H)
        for q, dq in CHAINS:
            numeric = (_vec(after, q) - _vec(before, q)) / (2 * H)
            analytic = _vec(ref, dq)
            scale = 1.0 + float(np.max(np.abs(analytic)))
            err = float(np.max(np.abs(numeric - analytic)))
            assert err <= tol * scale, f"d({q})/dt != {dq} at t={t:.4f}: numeric {numeric}, analytic {analytic}"
        checked += 1
    assert checked > 0


def grid(traj: tr.Trajectory, n: int = 97) -> np.ndarray:
    return np.linspace(0.0, traj.duration_s, n)[1:-1] + 0.0123


START = Pose((0.0, 0.0, 1.0), 0.0, 0.0)

# ----------------------------------------------------------------------------------- each segment type


def test_hold_with_yaw_and_pitch_ramps() -> None:
    seg = tr.hold(
        6.0, previous=START, yaw=AngleSpec(AngleMode.RAMP, to_rad=1.2), pitch=AngleSpec(AngleMode.RAMP, to_rad=-0.3)
    )
    assert_derivatives(seg, grid(seg))
    assert seg.sample(0).yaw_rad == pytest.approx(0.0) and seg.sample(6).yaw_rad == pytest.approx(1.2)
    assert seg.sample(6).pitch_rad == pytest.approx(-0.3)
    for t in (0.0, 6.0):
        r = seg.sample(t)
        assert r.yaw_rate_rad_s == pytest.approx(0.0, abs=1e-12) and r.yaw_acc_rad_s2 == pytest.approx(0.0, abs=1e-12)
    assert np.all(seg.sample(3).vel_m_s == 0.0)


def test_goto_rest_to_rest() -> None:
    seg = tr.goto((1.0, -2.0, 1.5), previous=START, duration_s=5.0, yaw_rad=math.radians(170), pitch_rad=0.2)
    assert_derivatives(seg, grid(seg))
    a, b = seg.sample(0.0), seg.sample(5.0)
    np.testing.assert_allclose(a.pos_m, START.position_m)
    np.testing.assert_allclose(b.pos_m, (1.0, -2.0, 1.5), atol=1e-12)
    for r in (a, b):
        for name in ("vel_m_s", "acc_m_s2", "jerk_m_s3", "snap_m_s4"):
            np.testing.assert_allclose(getattr(r, name), 0.0, atol=1e-12)
    assert b.yaw_rad == pytest.approx(math.radians(170))


def test_goto_duration_from_limits() -> None:
    seg = tr.goto((2.0, 0.0, 1.0), previous=START, max_speed_m_s=0.5, max_acc_m_s2=10.0)
    speeds = [np.linalg.norm(seg.sample(t).vel_m_s) for t in np.linspace(0, seg.duration_s, 2001)]
    assert max(speeds) == pytest.approx(0.5, rel=1e-3)
    seg = tr.goto((2.0, 0.0, 1.0), previous=START, max_speed_m_s=10.0, max_acc_m_s2=0.3)
    accs = [np.linalg.norm(seg.sample(t).acc_m_s2) for t in np.linspace(0, seg.duration_s, 4001)]
    assert max(accs) == pytest.approx(0.3, rel=1e-3)


def test_goto_yaw_takes_the_shortest_way() -> None:
    prev = Pose((0.0, 0.0, 1.0), math.radians(170.0), 0.0)
    seg = tr.goto(None, previous=prev, duration_s=3.0, yaw_rad=math.radians(-170.0))
    assert seg.end_pose.yaw_rad == pytest.approx(math.radians(190.0))


@pytest.mark.parametrize("pass_through", [False, True])
def test_waypoints(pass_through: bool) -> None:
    pts = [
        tr.Waypoint((1.0, 0.0, 1.0)),
        tr.Waypoint((1.0, 1.0, 1.2), duration_s=3.0, yaw_rad=0.8),
        tr.Waypoint((0.0, 1.0, 1.0), pitch_rad=0.2),
        tr.Waypoint((0.0, 0.0, 1.0)),
    ]
    seg = tr.waypoints(pts, previous=START, pass_through=pass_through, max_speed_m_s=0.6, max_acc_m_s2=0.5)
    times = list(grid(seg, 301))
    knots = seg.path.knots  # type: ignore[attr-defined]  # test-only access
    times += [k + d for k in knots[1:-1] for d in (-2 * H, 2 * H)]  # next to the joins (snap is C0 there)
    assert_derivatives(seg, times)
    for k, p in zip(knots[1:], pts):
        np.testing.assert_allclose(seg.sample(k).pos_m, p.position_m, atol=1e-12)
    mid = seg.sample(knots[1])
    if pass_through:
        assert np.linalg.norm(mid.vel_m_s) > 0.05
    else:
        np.testing.assert_allclose(mid.vel_m_s, 0.0, atol=1e-12)
    np.testing.assert_allclose(seg.sample(seg.duration_s).vel_m_s, 0.0, atol=1e-12)
    assert seg.sample(knots[2]).yaw_rad == pytest.approx(0.8)


def test_waypoint_legs_are_c4_at_the_joins() -> None:
    pts = [tr.Waypoint((1.0, 0.0, 1.0), 2.0), tr.Waypoint((1.0, 1.0, 1.0), 2.5), tr.Waypoint((3.0, 1.0, 2.0), 3.0)]
    seg = tr.waypoints(pts, previous=START, pass_through=True)
    for k in seg.path.knots[1:-1]:  # type: ignore[attr-defined]  # test-only access
        a, b = seg.sample(k - 1e-9), seg.sample(k + 1e-9)
        for name in ("pos_m", "vel_m_s", "acc_m_s2", "jerk_m_s3", "snap_m_s4"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-5)


def _state_matches(a: PayloadReference, b: PayloadReference) -> None:
    """Every derivative a reference carries is equal (position to snap, angles to acceleration)."""
    for name in ("pos_m", "vel_m_s", "acc_m_s2", "jerk_m_s3", "snap_m_s4"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-9, err_msg=name)
    for name in ("yaw_rad", "yaw_rate_rad_s", "yaw_acc_rad_s2", "pitch_rad", "pitch_rate_rad_s", "pitch_acc_rad_s2"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), abs=1e-9), name


def test_join_matches_both_states_up_to_snap() -> None:
    """A join from a curve's end at full speed to another curve's start at full speed: every
    derivative equal at both ends (no kick), analytic derivatives inside."""
    spec = AngleSpec(AngleMode.TANGENT)
    first = tr.circle(previous=None, z0_m=1.0, period_s=6.0, cycles=0.6, yaw=spec)
    second = tr.lemniscate(previous=None, z0_m=1.3, period_s=9.0, cycles=1.0, yaw=spec)
    before, after = first.sample(first.duration_s), second.sample(0.0)
    assert tr.moving(before) and tr.moving(after)
    seg = tr.join(before, after, duration_s=4.0)
    assert seg.kind == "goto" and seg.duration_s == 4.0
    _state_matches(seg.sample(0.0), before)
    _state_matches(seg.sample(4.0), after)
    assert_derivatives(seg, grid(seg))


def test_join_between_rests_is_the_goto_smoothstep() -> None:
    end = Pose((1.0, -2.0, 1.5), 0.7, 0.2)
    seg = tr.join(tr.rest_reference(START), tr.rest_reference(end), duration_s=5.0)
    goto = tr.goto((1.0, -2.0, 1.5), previous=START, duration_s=5.0, yaw_rad=0.7, pitch_rad=0.2)
    for t in np.linspace(0.0, 5.0, 11):
        a, b = seg.sample(float(t)), goto.sample(float(t))
        np.testing.assert_allclose(a.pos_m, b.pos_m, atol=1e-12)
        np.testing.assert_allclose(a.acc_m_s2, b.acc_m_s2, atol=1e-12)
        assert a.yaw_rad == pytest.approx(b.yaw_rad, abs=1e-12)
    assert not tr.moving(tr.rest_reference(START))


def test_join_refuses_a_zero_duration() -> None:
    ref = tr.rest_reference(START)
    with pytest.raises(ValueError, match="duration_s"):
        tr.join(ref, ref, duration_s=0.0)


def test_lissajous_general() -> None:
    axes = (Axis(0.8, 1, 0.3, "sin", 0.5), Axis(0.6, 3, -1.0, "cos", -0.2), Axis(0.2, 2, 0.0, "sin", 1.0))
    seg = tr.lissajous(axes, 7.0, previous=None, cycles=1.5, ramp_in_s=4.0, ramp_out_s=3.0, start_phase_rad=0.4)
    assert seg.duration_s == pytest.approx(4.0 + 10.5 + 3.0)
    assert_derivatives(seg, grid(seg, 301))


@pytest.mark.parametrize("factory", [tr.lemniscate, tr.lemniscate28, tr.circle])
def test_paper_curves_with_ramps(factory) -> None:  # type: ignore[no-untyped-def]  # parametrized test
    kw = dict(rx_m=1.0, ry_m=1.0, z0_m=0.55)
    if factory is not tr.circle:
        kw["rz_m"] = 0.35
    seg = factory(10.0, cycles=2, ramp_in_s=6.0, ramp_out_s=4.0, **kw)
    assert seg.duration_s == pytest.approx(30.0)
    assert_derivatives(seg, list(grid(seg, 301)) + [6.0 - 2 * H, 6.0 + 2 * H, 26.0 - 2 * H, 26.0 + 2 * H])


def test_tangent_yaw_derivatives_including_ramps() -> None:
    seg = tr.lemniscate(
        12.0,
        rx_m=1.0,
        ry_m=0.8,
        rz_m=0.3,
        z0_m=1.0,
        cycles=2,
        ramp_in_s=8.0,
        ramp_out_s=5.0,
        yaw=AngleSpec(AngleMode.TANGENT, offset_rad=-math.pi),
    )
    assert_derivatives(seg, grid(seg, 401))
    # at rest at the start, yet the yaw is defined: along d(x, y)/d(phase) at phase 0 (+y) - 180 deg
    r = seg.sample(0.0)
    assert np.linalg.norm(r.vel_m_s) == 0.0
    assert r.yaw_rad == pytest.approx(math.pi / 2 - math.pi)
    # where the payload moves, the yaw is the direction of the horizontal velocity (+ offset)
    for t in np.linspace(1.0, seg.duration_s - 1.0, 50):
        r = seg.sample(t)
        heading = math.atan2(r.vel_m_s[1], r.vel_m_s[0]) - math.pi
        assert math.remainder(r.yaw_rad - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_tangent_yaw_is_unwrapped_over_many_turns() -> None:
    seg = tr.circle(5.0, z0_m=1.0, cycles=4, ramp_in_s=3.0, ramp_out_s=3.0, yaw=AngleSpec(AngleMode.TANGENT))
    yaws = np.array([seg.sample(t).yaw_rad for t in np.linspace(0, seg.duration_s, 4001)])
    assert np.max(np.abs(np.diff(yaws))) < 0.05  # no 2 pi jumps
    # eq. (27) goes clockwise: the yaw decreases by about one turn per cycle
    cycles = dict(seg.info)["cycles_total"]
    assert yaws[-1] - yaws[0] == pytest.approx(-2 * math.pi * cycles, abs=1e-6)


def test_radial_yaw() -> None:
    seg = tr.circle(
        9.0, z0_m=0.55, cycles=1, ramp_in_s=4.0, ramp_out_s=4.0, yaw=AngleSpec(AngleMode.RADIAL, offset_rad=-math.pi)
    )
    assert_derivatives(seg, grid(seg, 301))
    for t in np.linspace(0, seg.duration_s, 37):
        r = seg.sample(t)
        expected = math.atan2(r.pos_m[1], r.pos_m[0]) - math.pi
        assert math.remainder(r.yaw_rad - expected, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_radial_yaw_on_a_goto() -> None:
    prev = Pose((1.0, 0.0, 1.0), 0.0, 0.0)
    seg = tr.goto(
        (0.0, 1.5, 1.0), previous=prev, duration_s=4.0, yaw=AngleSpec(AngleMode.RADIAL, centre_xy_m=(-0.5, -0.5))
    )
    assert_derivatives(seg, grid(seg))


def test_tangent_needs_a_curve_and_pitch_cannot_be_tangent() -> None:
    with pytest.raises(ValueError, match="yaw: mode 'tangent' needs a periodic curve"):
        tr.hold(2.0, previous=START, yaw=AngleSpec(AngleMode.TANGENT))
    with pytest.raises(ValueError, match="pitch: mode 'tangent' is for yaw only"):
        tr.circle(5.0, z0_m=1.0, pitch=AngleSpec(AngleMode.TANGENT))


def test_radial_through_the_centre_is_rejected() -> None:
    with pytest.raises(ValueError, match="radial yaw is undefined"):
        tr.goto((2.0, 0.0, 1.0), previous=Pose((-2.0, 0.0, 1.0)), duration_s=4.0, yaw=AngleSpec(AngleMode.RADIAL))


@settings(max_examples=25, deadline=None)
@given(
    amp=st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3),
    harm=st.lists(st.integers(1, 4), min_size=3, max_size=3),
    phase=st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
    period=st.floats(3.0, 40.0),
    ramp_in=st.floats(0.0, 8.0),
    ramp_out=st.floats(0.0, 8.0),
    cycles=st.floats(0.2, 2.0),
    t_frac=st.floats(0.01, 0.99),
)
def test_random_lissajous_derivatives(amp, harm, phase, period, ramp_in, ramp_out, cycles, t_frac) -> None:  # type: ignore[no-untyped-def]  # parametrized test
    axes = tuple(Axis(a, k, p, "sin", 0.0) for a, k, p in zip(amp, harm, phase))
    seg = tr.lissajous(axes, period, cycles=cycles, ramp_in_s=ramp_in, ramp_out_s=ramp_out)  # type: ignore[arg-type]  # a wrong type on purpose
    assert_derivatives(seg, [t_frac * seg.duration_s], tol=1e-5)


# ----------------------------------------------------------------------------------- ramps and phase


@pytest.mark.parametrize("factory", [tr.lemniscate, tr.lemniscate28, tr.circle])
def test_ramps_start_and_end_at_rest(factory) -> None:  # type: ignore[no-untyped-def]  # parametrized test
    seg = factory(10.0, z0_m=0.6, cycles=1, ramp_in_s=5.0, ramp_out_s=5.0)
    for t in (0.0, seg.duration_s):
        r = seg.sample(t)
        for name in ("vel_m_s", "acc_m_s2", "jerk_m_s3", "snap_m_s4"):
            np.testing.assert_allclose(getattr(r, name), 0.0, atol=1e-12, err_msg=f"{name} at t={t}")


def test_phase_profile_is_smooth_and_reaches_full_speed() -> None:
    prof = tr.PhaseProfile(period_s=8.0, full_speed_s=16.0, ramp_in_s=10.0, ramp_out_s=5.0)
    w = 2 * math.pi / 8.0
    assert prof.eval(0.0)[1:] == (0.0, 0.0, 0.0, 0.0)
    assert prof.eval(10.0)[1] == pytest.approx(w) and prof.eval(10.0)[2] == pytest.approx(0.0, abs=1e-12)
    assert prof.eval(31.0)[1:] == pytest.approx((0.0, 0.0, 0.0, 0.0), abs=1e-12)
    # omega and its first three derivatives are continuous at the ramp ends
    for tb in (10.0, 26.0):
        a, b = prof.eval(tb - 1e-9), prof.eval(tb + 1e-9)
        assert a == pytest.approx(b, abs=1e-6)
    # the ramps advance the phase by half of what full speed would
    assert prof.end_phase_rad == pytest.approx(w * (5.0 + 16.0 + 2.5))
    omegas = [prof.eval(t)[1] for t in np.linspace(0, prof.duration_s, 500)]
    assert min(omegas) >= 0.0 and max(omegas) <= w * (1 + 1e-12)


def test_no_ramp_starts_at_full_speed() -> None:
    seg = tr.circle(5.0, z0_m=1.0, cycles=1)
    assert seg.duration_s == 5.0
    assert np.linalg.norm(seg.sample(0.0).vel_m_s) == pytest.approx(2 * math.pi / 5.0)


def test_full_speed_s_alternative_to_cycles() -> None:
    assert tr.circle(5.0, z0_m=1.0, full_speed_s=12.5).duration_s == 12.5
    with pytest.raises(ValueError, match="cycles"):
        tr.circle(5.0, z0_m=1.0, full_speed_s=12.5, cycles=2)


# ----------------------------------------------------------------------------------- paper formulas


def _full_speed(seg: tr.Segment, ramp_in: float, T: float, n: int = 40):  # type: ignore[no-untyped-def]  # parametrized test
    """(t_paper, sample) over the full-speed part; t_paper is the paper's t for the same phase."""
    prof = seg.path.profile  # type: ignore[attr-defined]  # test-only access
    for tt in np.linspace(ramp_in, ramp_in + prof.full_speed_s, n):
        phi = prof.eval(tt)[0]
        yield phi * T / (2 * math.pi), seg.sample(tt)


def test_lemniscate_is_eq26() -> None:
    T, rx, ry, rz, z0 = 16.0, 1.0, 1.0, 0.35, 0.55
    seg = tr.lemniscate(T, rx_m=rx, ry_m=ry, rz_m=rz, z0_m=z0, cycles=2, ramp_in_s=10.0, ramp_out_s=5.0)
    w = 2 * math.pi / T
    for t, r in _full_speed(seg, 10.0, T):
        np.testing.assert_allclose(
            r.pos_m, [rx * math.cos(w * t), ry * math.sin(2 * w * t), z0 + rz * math.sin(2 * w * t)], atol=1e-12
        )
        np.testing.assert_allclose(
            r.vel_m_s,
            [-rx * w * math.sin(w * t), 2 * w * ry * math.cos(2 * w * t), 2 * w * rz * math.cos(2 * w * t)],
            atol=1e-12,
        )
        np.testing.assert_allclose(
            r.acc_m_s2,
            [-rx * w**2 * math.cos(w * t), -4 * w**2 * ry * math.sin(2 * w * t), -4 * w**2 * rz * math.sin(2 * w * t)],
            atol=1e-12,
        )
    # no ramp: the mission clock is the paper's clock
    seg = tr.lemniscate(T, rx_m=rx, ry_m=ry, rz_m=rz, z0_m=z0, cycles=1)
    for t in np.linspace(0, T, 17):
        np.testing.assert_allclose(
            seg.sample(t).pos_m,
            [rx * math.cos(w * t), ry * math.sin(2 * w * t), z0 + rz * math.sin(2 * w * t)],
            atol=1e-12,
        )


def test_lemniscate28_is_eq28() -> None:
    T, rx, ry, rz, z0 = 30.0, 1.0, 1.0, 0.35, 0.45
    seg = tr.lemniscate28(T, rx_m=rx, ry_m=ry, rz_m=rz, z0_m=z0, cycles=1)
    w = 2 * math.pi / T
    for t in np.linspace(0, T, 31):
        r = seg.sample(t)
        np.testing.assert_allclose(
            r.pos_m, [rx * math.sin(2 * w * t), ry * math.cos(w * t), z0 + rz * math.sin(2 * w * t)], atol=1e-12
        )
        np.testing.assert_allclose(
            r.vel_m_s,
            [2 * w * rx * math.cos(2 * w * t), -ry * w * math.sin(w * t), 2 * w * rz * math.cos(2 * w * t)],
            atol=1e-12,
        )


def test_circle_is_eq27() -> None:
    T, rx, ry, z0 = 5.0, 1.0, 1.0, 0.55
    seg = tr.circle(T, rx_m=rx, ry_m=ry, z0_m=z0, cycles=3, ramp_in_s=10.0, ramp_out_s=5.0)
    w = 2 * math.pi / T
    for t, r in _full_speed(seg, 10.0, T):
        np.testing.assert_allclose(r.pos_m, [rx * math.sin(w * t), ry * math.cos(w * t), z0], atol=1e-12)
        np.testing.assert_allclose(
            r.acc_m_s2, [-rx * w**2 * math.sin(w * t), -ry * w**2 * math.cos(w * t), 0.0], atol=1e-12
        )
        assert np.linalg.norm(r.acc_m_s2) == pytest.approx(4 * math.pi**2 / 25)  # "up to 1.6 m/s^2"


# ----------------------------------------------------------------------------------- sequences


def _example_sequence() -> tr.Sequence:
    s0 = tr.hold(2.0, position_m=(1.0, 0.0, 0.55))
    s1 = tr.lemniscate(
        10.0,
        rx_m=1.0,
        ry_m=1.0,
        rz_m=0.35,
        z0_m=0.55,
        cycles=1,
        ramp_in_s=5.0,
        ramp_out_s=5.0,
        previous=s0.end_pose,
        yaw=AngleSpec(AngleMode.TANGENT, offset_rad=-math.pi / 2),
    )
    s2 = tr.goto((0.0, 0.0, 0.8), previous=s1.end_pose, duration_s=4.0, yaw_rad=0.0, pitch_rad=0.3)
    s3 = tr.hold(3.0, previous=s2.end_pose, yaw=AngleSpec(AngleMode.RAMP, by_rad=2 * math.pi))
    return tr.Sequence((s0, s1, s2, s3))


def test_sequence_times_and_sampling() -> None:
    seq = _example_sequence()
    assert seq.start_times_s == pytest.approx((0.0, 2.0, 22.0, 26.0))
    assert seq.duration_s == pytest.approx(29.0)
    assert seq.sample(5.0).t_s == 5.0
    assert seq.index_at(2.0) == 1 and seq.index_at(1.999) == 0
    assert isinstance(seq, tr.Trajectory)


def test_sequence_is_continuous_at_joins() -> None:
    seq = _example_sequence()
    for tj in seq.start_times_s[1:]:
        a, b = seq.sample(tj - 1e-9), seq.sample(tj + 1e-9)
        for name in ("pos_m", "vel_m_s", "acc_m_s2"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-6)
        assert a.yaw_rad == pytest.approx(b.yaw_rad, abs=1e-6)
        assert a.pitch_rad == pytest.approx(b.pitch_rad, abs=1e-6)
    assert_derivatives(seq, np.linspace(0.01, seq.duration_s - 0.01, 301))


def test_sequence_rejects_a_gap() -> None:
    s0 = tr.hold(2.0, position_m=(0.0, 0.0, 0.55))
    s1 = tr.circle(5.0, z0_m=0.55)
    with pytest.raises(ValueError, match=r"segments\[1\]: starts at \[0.000, 1.000, 0.550\]"):
        tr.Sequence((s0, s1))


def test_sample_clamps_time() -> None:
    seq = _example_sequence()
    first, last = seq.sample(-5.0), seq.sample(1e6)
    assert first.t_s == 0.0 and last.t_s == seq.duration_s
    np.testing.assert_allclose(first.pos_m, seq.sample(0.0).pos_m)
    np.testing.assert_allclose(last.pos_m, seq.sample(seq.duration_s).pos_m)


def test_yaw_keeps_turning_continuously_across_segments() -> None:
    seq = _example_sequence()
    end = seq.sample(seq.duration_s)
    before = seq.sample(seq.start_times_s[3])
    assert end.yaw_rad - before.yaw_rad == pytest.approx(2 * math.pi)


def test_references_are_independent_arrays() -> None:
    seg = tr.hold(1.0, position_m=(0.0, 0.0, 1.0))
    a = seg.sample(0.5)
    a.pos_m[0] = 99.0
    assert seg.sample(0.5).pos_m[0] == 0.0


def test_segments_are_immutable() -> None:
    seg = tr.hold(1.0, position_m=(0.0, 0.0, 1.0))
    with pytest.raises(AttributeError):
        seg.kind = "x"  # type: ignore[misc]  # test double


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: tr.hold(0.0, position_m=(0, 0, 1)), "duration_s: must be > 0"),
        (lambda: tr.hold(-1.0, position_m=(0, 0, 1)), "duration_s: must be > 0"),
        (lambda: tr.circle(0.0, z0_m=1.0), "period_s: must be > 0"),
        (lambda: tr.circle(5.0, z0_m=1.0, ramp_in_s=-1.0), "ramp_in_s: must be >= 0"),
        (lambda: tr.circle(5.0, z0_m=1.0, cycles=0.0), "zero duration"),
        (lambda: tr.goto((0, 0, 1), previous=START), "nothing moves"),
        (lambda: tr.goto((1, 0, 1), previous=START, duration_s=2.0, max_speed_m_s=1.0), "not both"),
        (lambda: Axis(1.0, 0), "harmonic"),
        (lambda: Axis(1.0, 1.5), "harmonic: must be a positive integer"),
        (lambda: Axis(float("nan")), "amplitude_m: must be a finite number"),
        (lambda: Axis(fn="tan"), "fn: must be 'sin' or 'cos'"),
        (lambda: tr.hold(1.0, position_m=(0, 1)), "position_m: must have 3 entries"),
        (lambda: tr.circle(5.0, z0_m=1.0, ramp_out_s=float("nan")), "ramp_out_s: must be a finite number"),
        (lambda: tr.circle(5.0, z0_m=1.0, cycles=1.0, full_speed_s=2.0), "cycles: give either"),
        (lambda: tr.lissajous((Axis(), Axis()), 5.0), "axes: give three axes"),  # type: ignore[arg-type]  # a wrong type on purpose
        (lambda: tr.waypoints([tr.Waypoint((1, 0, 1), -1.0)], previous=START), r"points\[0\]\.duration_s: must be > 0"),
        (lambda: tr.PhaseProfile(period_s=5.0, full_speed_s=-1.0), "full_speed_s: must be >= 0"),
    ],
)
def test_invalid_arguments(call, message: str) -> None:  # type: ignore[no-untyped-def]  # parametrized test
    with pytest.raises(ValueError, match=message):
        call()


def test_the_package_keeps_the_names_the_repository_imports() -> None:
    """``trajectories`` became a package; what the mission layer imports from it stays there."""
    from groundstation.mission.trajectories import (  # noqa: F401
        ANGLE_TOL_RAD,
        POSITION_TOL_M,
        AngleMode,
        AngleSpec,
        Axis,
        PhaseProfile,
        Pose,
        Segment,
        Sequence,
        Trajectory,
        Waypoint,
        circle,
        goto,
        hold,
        join,
        lemniscate,
        lemniscate28,
        lissajous,
        moving,
        pose_gap,
        rest_reference,
        rest_to_rest_duration,
        waypoints,
    )

    assert all(hasattr(tr, name) for name in tr.__all__)
    assert isinstance(tr.hold(1.0, position_m=(0.0, 0.0, 1.0)), tr.Trajectory)
