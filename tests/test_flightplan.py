"""The flight plan around a mission: take-off, lift, mission, hold, set-down, landing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from groundstation.mission import Pose, load_mission
from groundstation.mission.flightplan import (
    TOUCHDOWN_DEPTH_M,
    FlightPlan,
    FlightPlanParams,
    Phase,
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
        TASK4.trajectory.sample(0.0).pitch_rad, abs=1e-9)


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
