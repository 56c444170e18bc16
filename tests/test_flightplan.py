"""The flight plan around a mission: take-off, lift, mission, hold, set-down, landing."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from groundstation.mission import Pose, load_mission
from groundstation.mission.flightplan import (
    TOUCHDOWN_DEPTH_M,
    FlightPlan,
    FlightPlanParams,
    OperatedPlan,
    OperatorAction,
    Phase,
    PlanSample,
    TouchdownDetector,
)

ROOT = Path(__file__).resolve().parent.parent
TASK4 = load_mission(ROOT / "missions" / "paper" / "task4.yaml")  # pitch 20 deg, yaw tangent
CABLE = 0.8


@pytest.fixture(scope="module")
def plan() -> FlightPlan:
    return FlightPlan(TASK4.trajectory, CABLE)


def test_phases_in_order_and_mission_clock(plan: FlightPlan) -> None:
    times = np.arange(0.0, plan.duration_s + 2.0, 0.05)
    phases = [plan.sample(t).phase for t in times]
    order = [p for i, p in enumerate(phases) if i == 0 or p is not phases[i - 1]]
    assert order == [Phase.TAKEOFF, Phase.LIFT, Phase.MISSION, Phase.HOLD, Phase.SETDOWN, Phase.LAND, Phase.LANDED]
    s = plan.sample(plan.mission_start_s + 3.0)
    assert s.mission_t_s == pytest.approx(3.0)
    assert np.allclose(s.reference.pos_m, TASK4.trajectory.sample(3.0).pos_m)


def test_starts_and_ends_with_vehicles_on_the_floor_and_cables_slack(plan: FlightPlan) -> None:
    p = plan.params
    first = plan.sample(0.0)
    assert first.lift_offset_m == pytest.approx(-(CABLE + p.bar_rest_height_m))
    assert first.vehicle_height_m == pytest.approx(0.0, abs=1e-9) and first.near_ground
    assert first.reference.pos_m[2] == pytest.approx(p.bar_rest_height_m)
    taut = plan.sample(plan.lift_start_s)
    assert taut.lift_offset_m == pytest.approx(0.0, abs=1e-9) and not taut.near_ground
    end = plan.sample(plan.duration_s)
    assert end.vehicle_height_m == pytest.approx(0.0, abs=1e-9)
    assert end.reference.pitch_rad == pytest.approx(0.0, abs=1e-9)


def test_lift_tilts_the_bar_to_the_missions_pitch(plan: FlightPlan) -> None:
    assert plan.sample(plan.lift_start_s).reference.pitch_rad == pytest.approx(0.0, abs=1e-9)
    assert plan.sample(plan.mission_start_s).reference.pitch_rad == pytest.approx(
        TASK4.trajectory.sample(0.0).pitch_rad, abs=1e-9
    )


def test_reference_and_offset_are_continuous(plan: FlightPlan) -> None:
    dt = 1e-3
    prev = plan.sample(0.0)
    for t in np.arange(dt, plan.duration_s, dt):
        s = plan.sample(t)
        assert np.linalg.norm(s.reference.pos_m - prev.reference.pos_m) < 5e-3, t
        assert abs(s.lift_offset_m - prev.lift_offset_m) < 2e-3, t
        assert abs(s.reference.yaw_rad - prev.reference.yaw_rad) < 5e-3, t
        prev = s


def test_offset_rate_is_the_derivative_of_the_offset(plan: FlightPlan) -> None:
    for t in (1.0, 2.5, plan.land_start_s + 1.0, plan.land_start_s + 3.0, plan.duration_s + 1.0):
        h = 1e-4
        num = (plan.sample(t + h).lift_offset_m - plan.sample(t - h).lift_offset_m) / (2 * h)
        assert plan.sample(t).lift_offset_rate_m_s == pytest.approx(num, abs=1e-3)


def test_after_the_plan_the_reference_sinks_into_the_floor_until_touchdown(plan: FlightPlan) -> None:
    end = plan.sample(plan.duration_s)
    later = plan.sample(plan.duration_s + 1.0)
    much_later = plan.sample(plan.duration_s + 100.0)
    assert later.phase is Phase.LANDED and later.vehicle_height_m < end.vehicle_height_m
    assert much_later.vehicle_height_m == pytest.approx(-TOUCHDOWN_DEPTH_M)


def test_bar_start_elsewhere_lifts_and_carries_it_to_the_mission(plan: FlightPlan) -> None:
    other = FlightPlan(TASK4.trajectory, CABLE, bar_start=Pose((-1.0, -1.5, 0.0), 1.0, 0.0))
    assert other.sample(0.0).reference.pos_m[:2] == pytest.approx([-1.0, -1.5])
    assert other.sample(0.0).reference.yaw_rad == pytest.approx(1.0)
    assert other.mission_start_s > plan.mission_start_s  # a longer lift, within its speed limits
    assert np.allclose(other.sample(other.mission_start_s).reference.pos_m, TASK4.trajectory.sample(0.0).pos_m)


def test_bad_params_are_rejected() -> None:
    with pytest.raises(ValueError, match="lift_s"):
        FlightPlanParams(lift_s=0.0)
    with pytest.raises(ValueError, match="cable_length_m"):
        FlightPlan(TASK4.trajectory, 0.0)


def test_touchdown_detector_needs_both_vehicles_down_for_the_hold_time() -> None:
    d = TouchdownDetector(max_height_m=0.08, max_speed_m_s=0.2, hold_s=0.5)
    assert not d.update(0.0, (0.02, 0.03), (0.0, 0.0))
    assert not d.update(0.3, (0.02, 0.30), (0.0, 0.0))  # vehicle 1 still up: restart
    assert not d.update(0.4, (0.02, 0.03), (0.0, -0.5))  # vehicle 1 still moving
    assert not d.update(0.5, (0.02, 0.03), (0.0, 0.0))
    assert not d.update(0.9, (0.02, 0.03), (0.0, 0.0))
    assert d.update(1.0, (0.02, 0.03), (0.0, 0.0))


# -- the operator's actions (OperatedPlan) ------------------------------------------------------


def _same(a: PlanSample, b: PlanSample) -> bool:
    """Every number of two samples equal (NaN equal to NaN)."""
    ra, rb = a.reference, b.reference
    va = [
        a.t_s,
        a.mission_t_s,
        a.lift_offset_m,
        a.lift_offset_rate_m_s,
        a.vehicle_height_m,
        ra.yaw_rad,
        ra.pitch_rad,
        *ra.pos_m,
        *ra.vel_m_s,
        *ra.acc_m_s2,
    ]
    vb = [
        b.t_s,
        b.mission_t_s,
        b.lift_offset_m,
        b.lift_offset_rate_m_s,
        b.vehicle_height_m,
        rb.yaw_rad,
        rb.pitch_rad,
        *rb.pos_m,
        *rb.vel_m_s,
        *rb.acc_m_s2,
    ]
    return a.phase is b.phase and np.array_equal(np.array(va), np.array(vb), equal_nan=True)


def test_operated_plan_without_actions_is_the_plan(plan: FlightPlan) -> None:
    op = OperatedPlan(plan)
    for t in np.arange(-1.0, plan.duration_s + 3.0, 0.37):
        assert _same(op.sample(t), plan.sample(t)), t
    refused = op.request(OperatorAction.RESUME, 3.0)  # a refused request changes nothing
    assert not refused.accepted and "not paused" in refused.text
    assert _same(op.sample(20.0), plan.sample(20.0))


def test_pause_holds_the_pose_and_stops_the_mission_clock(plan: FlightPlan) -> None:
    op = OperatedPlan(plan)
    t_p = plan.mission_start_s + 15.0
    before = plan.sample(t_p)
    assert np.linalg.norm(before.reference.vel_m_s) > 0.05  # the bar is moving: a real test of the hold
    out = op.request(OperatorAction.TOGGLE_PAUSE, t_p)
    assert out.accepted and out.action is OperatorAction.PAUSE and op.paused
    for t in (t_p, t_p + 0.01, t_p + 3.0, t_p + 60.0):
        s = op.sample(t)
        assert s.phase is Phase.PAUSED and s.t_s == t
        assert np.array_equal(s.reference.pos_m, before.reference.pos_m)  # continuous, then still
        assert (s.reference.yaw_rad, s.reference.pitch_rad) == (before.reference.yaw_rad, before.reference.pitch_rad)
        assert not np.any(s.reference.vel_m_s) and not np.any(s.reference.acc_m_s2)
        assert s.reference.yaw_rate_rad_s == 0.0 and s.reference.pitch_rate_rad_s == 0.0
        assert s.mission_t_s == before.mission_t_s  # the mission clock is frozen
        assert s.lift_offset_m == before.lift_offset_m and s.lift_offset_rate_m_s == 0.0
    assert op.end_s() == float("inf")
    # Resume 4 s later: the plan goes on from where it stopped, its later phases 4 s later.
    out = op.request(OperatorAction.TOGGLE_PAUSE, t_p + 4.0)
    assert out.accepted and out.action is OperatorAction.RESUME and not op.paused
    for dt in (0.0, 0.5, 7.0):
        s, ref = op.sample(t_p + 4.0 + dt), plan.sample(t_p + dt)
        assert s.phase is ref.phase and s.mission_t_s == pytest.approx(ref.mission_t_s, abs=1e-9)
        assert np.allclose(s.reference.pos_m, ref.reference.pos_m, atol=1e-9)
    assert op.end_s() == pytest.approx(plan.duration_s + 4.0)
    assert op.sample(plan.duration_s + 4.5).phase is Phase.LANDED


def test_land_sets_the_bar_down_below_the_current_pose_and_lands(plan: FlightPlan) -> None:
    op = OperatedPlan(plan)
    t_l = plan.mission_start_s + 15.0
    now = plan.sample(t_l)
    assert now.reference.pos_m[2] > 0.3 and abs(now.reference.pitch_rad) > 0.1  # up and tilted (task 4)
    out = op.request(OperatorAction.LAND, t_l)
    assert out.accepted and op.ending is OperatorAction.LAND
    end = op.end_s()
    assert t_l + plan.params.setdown_s + plan.params.land_s <= end < t_l + 30.0
    times = np.arange(t_l, end + 3.0, 0.01)
    samples = [op.sample(t) for t in times]
    order = [s.phase for i, s in enumerate(samples) if i == 0 or s.phase is not samples[i - 1].phase]
    assert order == [Phase.SETDOWN, Phase.LAND, Phase.LANDED]
    first = samples[0]
    assert np.allclose(first.reference.pos_m, now.reference.pos_m, atol=1e-9)  # no jump at the switch
    assert first.lift_offset_m == pytest.approx(now.lift_offset_m, abs=1e-12)
    assert first.reference.yaw_rad == pytest.approx(now.reference.yaw_rad, abs=1e-9)
    assert all(np.isnan(s.mission_t_s) for s in samples)  # the mission is over
    for prev, s in itertools.pairwise(samples):  # smooth all the way down (10 ms steps)
        assert np.linalg.norm(s.reference.pos_m - prev.reference.pos_m) < 5e-3
        assert abs(s.lift_offset_m - prev.lift_offset_m) < 5e-3
        assert abs(s.reference.pitch_rad - prev.reference.pitch_rad) < 5e-3
        assert np.allclose(s.reference.pos_m[:2], now.reference.pos_m[:2], atol=1e-9)  # straight down
    landed = op.sample(end)
    assert landed.reference.pos_m[2] == pytest.approx(plan.params.bar_rest_height_m)
    assert landed.reference.pitch_rad == pytest.approx(0.0, abs=1e-9)  # the bar level on the floor
    assert landed.vehicle_height_m == pytest.approx(0.0, abs=1e-9)
    assert op.sample(end + 100.0).vehicle_height_m == pytest.approx(-TOUCHDOWN_DEPTH_M)
    # Once landing, land and quit are refused; so is pausing on the floor.
    assert not op.request(OperatorAction.LAND, t_l + 1.0).accepted
    assert not op.request(OperatorAction.QUIT, t_l + 1.0).accepted
    assert not op.request(OperatorAction.PAUSE, end + 1.0).accepted


def test_land_during_take_off_only_lands(plan: FlightPlan) -> None:
    op = OperatedPlan(plan)
    t = 0.5 * plan.params.takeoff_s
    now = plan.sample(t)
    assert now.phase is Phase.TAKEOFF and now.lift_offset_m < 0.0
    assert "bar on the floor" in op.request(OperatorAction.LAND, t).text
    s = op.sample(t)
    assert s.phase is Phase.LAND and s.lift_offset_m == pytest.approx(now.lift_offset_m, abs=1e-12)
    end = op.end_s()
    assert end - t < plan.params.land_s  # shortened: the vehicles had climbed half way
    assert op.sample(end).vehicle_height_m == pytest.approx(0.0, abs=1e-9)


def test_quit_holds_first_then_sets_down(plan: FlightPlan) -> None:
    op = OperatedPlan(plan)
    t_q = plan.mission_start_s + 2.0
    pos = plan.sample(t_q).reference.pos_m
    assert op.request(OperatorAction.QUIT, t_q).accepted and op.ending is OperatorAction.QUIT
    hold_end = t_q + plan.params.hold_s
    for t in (t_q, hold_end - 0.01):
        s = op.sample(t)
        assert s.phase is Phase.HOLD and np.allclose(s.reference.pos_m, pos, atol=1e-9)
        assert not np.any(s.reference.vel_m_s)
    assert op.sample(hold_end + 0.01).phase is Phase.SETDOWN
    assert not op.request(OperatorAction.QUIT, t_q + 0.5).accepted  # already ending
    assert op.request(OperatorAction.LAND, t_q + 0.5).accepted  # land now: skip the rest of the hold
    assert op.sample(t_q + 0.5).phase is Phase.SETDOWN


def test_land_while_paused_starts_from_the_held_pose(plan: FlightPlan) -> None:
    op = OperatedPlan(plan)
    t_p = plan.mission_start_s + 15.0
    held = plan.sample(t_p).reference.pos_m
    op.request(OperatorAction.PAUSE, t_p)
    assert op.request(OperatorAction.LAND, t_p + 10.0).accepted and not op.paused
    s = op.sample(t_p + 10.0)
    assert s.phase is Phase.SETDOWN and np.allclose(s.reference.pos_m, held, atol=1e-9)
    # A pause during the operator's landing holds it too, and resumes it.
    op.request(OperatorAction.PAUSE, t_p + 11.0)
    z = op.sample(t_p + 11.0).reference.pos_m[2]
    assert op.sample(t_p + 15.0).reference.pos_m[2] == z
    op.request(OperatorAction.RESUME, t_p + 15.0)
    assert op.sample(t_p + 15.5).reference.pos_m[2] < z


def test_kill_ends_every_request(plan: FlightPlan) -> None:
    op = OperatedPlan(plan)
    out = op.request(OperatorAction.KILL, 12.0)
    assert out.accepted and op.killed and "motors off" in out.text
    for action in OperatorAction:
        assert not op.request(action, 13.0).accepted
    assert [o.accepted for o in op.history] == [True] + [False] * len(OperatorAction)


def test_operated_reference_is_continuous_through_a_session_of_keys(plan: FlightPlan) -> None:
    """Pause, resume, pause, quit, as an operator might: the payload reference and the offset never jump."""
    op = OperatedPlan(plan)
    m = plan.mission_start_s
    script = {
        round(m + 3.0, 2): OperatorAction.TOGGLE_PAUSE,
        round(m + 6.0, 2): OperatorAction.TOGGLE_PAUSE,
        round(m + 8.0, 2): OperatorAction.PAUSE,
        round(m + 9.0, 2): OperatorAction.QUIT,
    }
    dt = 1e-3
    prev = op.sample(0.0)
    for t in np.arange(dt, m + 40.0, dt):
        action = script.get(round(t, 3)) if abs(t - round(t, 2)) < dt / 2 else None
        if action is not None:
            assert op.request(action, t).accepted
        s = op.sample(t)
        assert np.linalg.norm(s.reference.pos_m - prev.reference.pos_m) < 5e-3, t
        assert abs(s.lift_offset_m - prev.lift_offset_m) < 2e-3, t
        assert abs(s.reference.yaw_rad - prev.reference.yaw_rad) < 5e-3, t
        prev = s
    assert len(op.history) == 4 and prev.phase is Phase.LANDED
