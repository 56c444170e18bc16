"""Tracking metrics: statistics, angles on the circle, recovery after an event."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from groundstation.core.geometry import tilt_from_roll_pitch
from groundstation.sim.metrics import error_stats, recovery_time_s, wrapped_difference


def test_error_stats_known_values() -> None:
    s = error_stats(np.array([3.0, -4.0, 0.0, 0.0]))
    assert s.rms == pytest.approx(2.5)
    assert s.max == 4.0
    assert s.p95 == pytest.approx(np.percentile([3, 4, 0, 0], 95))


def test_empty_window_is_nan_not_zero() -> None:
    s = error_stats(np.zeros(0))
    assert math.isnan(s.rms) and math.isnan(s.p95) and math.isnan(s.max)


def test_angle_difference_on_the_circle() -> None:
    d = wrapped_difference(np.array([math.pi - 0.1, -math.pi + 0.1]), np.array([-math.pi + 0.1, math.pi - 0.1]))
    assert np.allclose(d, [-0.2, 0.2])


def test_recovery_time_needs_the_error_to_stay_down() -> None:
    t = np.arange(0.0, 20.0, 0.1)
    err = np.where((t >= 10.0) & (t < 12.0), 0.5, 0.01)
    err[(t >= 12.5) & (t < 12.8)] = 0.3  # a relapse restarts the hold
    assert recovery_time_s(t, err, 10.0, baseline=0.02, hold_s=1.0) == pytest.approx(2.8, abs=0.11)
    assert math.isinf(recovery_time_s(t, np.full_like(t, 0.5), 10.0, baseline=0.02))


# -- the series-based summary shared by `sim` and `log` ------------------------------------------

SHORT_MISSION = """\
name: short-masses
segments:
  - type: hold
    duration_s: 14.0
    position_m: [0.0, 0.0, 0.6]
evaluation:
  start_s: 1.0
events:
  - {type: add_mass, t_s: 5.0, offset_m: 0.5, mass_kg: 0.1}
  - {type: add_mass, t_s: 10.0, offset_m: -0.5, mass_kg: 0.12}
"""


@pytest.fixture(scope="module")
def short_flight(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    from groundstation.setup import load_setup
    from groundstation.sim.runner import run_simulation

    path = tmp_path_factory.mktemp("mission") / "short.yaml"
    path.write_text(SHORT_MISSION, encoding="utf-8")
    setup = load_setup(path, controller="adaptive")
    return setup, run_simulation(setup, seed=1)


def test_shared_functions_give_the_simulator_s_metrics_exactly(short_flight: tuple[Any, Any]) -> None:
    """What runner._metrics computes from its series, the shared functions compute bit for bit
    (so `groundstation log` and `sim --json` report the same figures)."""
    from groundstation.sim.metrics import mass_event_recovery, named_params, tilt_at_limit, tracking_metrics

    setup, result = short_flight
    mission = setup.require_mission()
    m, series = result.metrics, result.series
    shared = tracking_metrics(series, (mission.evaluation_start_s, mission.evaluation_end_s))
    assert shared == {k: m[k] for k in shared}
    assert list(shared) == [k for k in m if k in shared]  # the order of --json
    tilts = tilt_at_limit(
        series,
        (mission.evaluation_start_s, mission.evaluation_end_s),
        [v.max_tilt_rad for v in setup.pair.vehicle_models],
    )
    assert tilts == m["tilt_at_limit"] and tilts == [0.0, 0.0]  # a hover far from the tilt limit
    recoveries = mass_event_recovery(series["mission_t_s"], series["payload_error_norm_m"], mission.events)
    assert len(recoveries) == 2 and recoveries == m["mass_event_recovery"]
    names = tuple(k for k in m["params_final"][0])
    final = [named_params(names, [series[f"theta{i}_{n}_1"][-1] for n in names]) for i in range(2)]
    assert final == m["params_final"]


def test_a_run_keeping_only_the_metric_columns_is_the_same_flight(short_flight: tuple[Any, Any]) -> None:
    """keep_series=False takes the light path (no full world snapshot at the control ticks, only
    the metric columns built): the same metrics and the same kept columns, bit for bit."""
    import numpy as np

    from groundstation.sim.runner import METRIC_COLUMNS, run_simulation

    setup, full = short_flight
    light = run_simulation(setup, seed=1, keep_series=False)
    assert list(light.series) == list(METRIC_COLUMNS)
    for name in METRIC_COLUMNS:
        assert np.array_equal(light.series[name], full.series[name], equal_nan=True), name
    timing = ("wall_time_s", "real_time_factor")
    assert {k: v for k, v in light.metrics.items() if k not in timing} == {
        k: v for k, v in full.metrics.items() if k not in timing
    }
    assert len(light.metrics["mass_event_recovery"]) == 2


def test_tracking_metrics_leave_unmeasured_cycles_out() -> None:
    from groundstation.sim.metrics import tracking_metrics

    t = np.arange(0.0, 10.0, 0.5)
    err = np.full_like(t, 0.1)
    err[3] = math.nan  # the payload out of sight of the motion capture
    zeros = np.zeros_like(t)
    s = {
        "mission_t_s": t,
        "payload_error_norm_m": err,
        "payload_yaw_rad": zeros,
        "payload_des_yaw_rad": zeros,
        "payload_pitch_rad": zeros,
        "payload_des_pitch_rad": zeros,
    }
    m = tracking_metrics(s, (1.0, 9.0))
    assert m["payload_error_norm_m"] == {"rms": pytest.approx(0.1), "p95": pytest.approx(0.1), "max": 0.1}
    assert m["evaluation_covered"] == 1.0 and m["evaluation_window_s"] == [1.0, 9.0]
    empty = tracking_metrics({}, (0.0, 5.0))
    assert math.isnan(empty["payload_error_norm_m"]["rms"]) and empty["evaluation_covered"] == 0.0


def test_flight_summary_flattens_the_sim_metrics() -> None:
    from groundstation.sim.metrics import flight_summary

    stats = {"rms": 0.1, "p95": 0.2, "max": 0.3}
    m = {
        "crashed": 0,
        "crash_reason": None,
        "evaluation_covered": 1.0,
        "payload_error_norm_m": stats,
        "payload_yaw_error_deg": {"rms": 1.0, "p95": 2.0, "max": 3.0},
        "payload_pitch_error_deg": {"rms": 4.0, "p95": 5.0, "max": 6.0},
    }
    s = flight_summary(m)
    assert s["crashed"] is False and (s["rms"], s["p95"], s["max"]) == (0.1, 0.2, 0.3)
    assert (s["yaw_rms"], s["yaw_max"], s["pitch_rms"], s["pitch_max"]) == (1.0, 3.0, 4.0, 6.0)


def _commands(roll_deg: list[float], pitch_deg: list[float]) -> dict[str, np.ndarray]:
    t = np.arange(len(roll_deg), dtype=float)
    r, p = np.radians(roll_deg), np.radians(pitch_deg)
    return {"mission_t_s": t, "cmd0_roll_rad": r, "cmd0_pitch_rad": p, "cmd1_roll_rad": -r, "cmd1_pitch_rad": 0.5 * p}


def test_tilt_at_limit_counts_the_cycles_at_the_combined_or_a_per_axis_limit() -> None:
    from groundstation.sim.metrics import tilt_at_limit

    # 15 deg limit: a pure pitch at the limit, a diagonal at the combined limit (10.6 deg per
    # axis), one just inside the 2 % tolerance, one outside it, and two at rest
    roll = [0.0, 10.6, 0.0, 0.0, 0.0, 0.0]
    pitch = [15.0, 10.6, 14.8, 14.5, 0.0, 0.0]
    s = _commands(roll, pitch)
    lim = math.radians(15.0)
    assert tilt_at_limit(s, (0.0, 5.0), [lim, lim]) == [0.5, 0.0]  # vehicle 1 at half the pitch
    # the paper's per-axis limiter: both angles at 15 deg is a combined tilt of 21 deg, counted
    both = _commands([15.0, 0.0], [15.0, 0.0])
    assert tilt_at_limit(both, (0.0, 1.0), [lim, lim])[0] == 0.5
    assert tilt_at_limit(s, (0.0, 1.0), [lim, lim]) == [1.0, 0.0]  # the window only
    assert tilt_at_limit(s, (0.0, 5.0), [None, 0.0]) == [None, None]  # limit unknown
    nan = _commands([math.nan] * 3, [math.nan] * 3)
    assert tilt_at_limit(nan, (0.0, 5.0), [lim, lim]) == [None, None]  # nothing sent
    assert tilt_at_limit({}, (0.0, 5.0), [lim, lim]) == [None, None]


def test_sustained_tilt_at_limit_is_flagged_in_the_summary_rows() -> None:
    from groundstation.log.summary import metric_facts
    from groundstation.sim.metrics import SUSTAINED_TILT_AT_LIMIT, flight_summary, sustained_tilt_at_limit

    assert sustained_tilt_at_limit([0.43, SUSTAINED_TILT_AT_LIMIT, None]) == [0]
    m = {
        "evaluation_window_s": [0.0, 10.0],
        "evaluation_covered": 1.0,
        "max_payload_accel_des_mps2": 1.0,
        "control_rate_hz": 30.0,
        "params_initial": [],
        "params_final": [],
        "tilt_at_limit": [0.43, 0.02],
    }
    rows = dict(metric_facts(m))
    assert rows["commanded tilt at its limit"].startswith(
        "vehicle 0 43 %, vehicle 1 2 % — over 10 %: the loop is saturating"
    )
    assert "saturating" not in dict(metric_facts(m | {"tilt_at_limit": [0.05, 0.02]}))["commanded tilt at its limit"]
    assert "commanded tilt at its limit" not in dict(metric_facts(m | {"tilt_at_limit": [None, None]}))
    stats = {"rms": 0.1, "p95": 0.2, "max": 0.3}
    flat = {"crashed": False, "crash_reason": None, "evaluation_covered": 1.0}
    flat |= {k: stats for k in ("payload_error_norm_m", "payload_yaw_error_deg", "payload_pitch_error_deg")}
    assert flight_summary(flat | {"tilt_at_limit": [0.43, None]})["tilt_at_limit"] == 0.43
    assert flight_summary(flat)["tilt_at_limit"] is None


@given(
    st.lists(st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6)), min_size=1, max_size=30),
    st.floats(0.05, 0.6),
)
def test_one_command_at_the_limit_is_counted_as_the_flight_counts_it(
    commands: list[tuple[float, float]], limit: float
) -> None:
    """The live monitor's criterion (one command) and the flight's figure (the series) agree."""
    from groundstation.sim.metrics import command_at_tilt_limit, tilt_at_limit, tilt_limit_thresholds

    r = np.array([c[0] for c in commands])
    p = np.array([c[1] for c in commands])
    series = {"mission_t_s": np.arange(len(r), dtype=float), "cmd0_roll_rad": r, "cmd0_pitch_rad": p}
    edges = tilt_limit_thresholds(limit)
    expected = round(float(np.mean([command_at_tilt_limit(a, b, edges) for a, b in commands])), 3)
    assert tilt_at_limit(series, (0.0, float(len(r))), [limit]) == [expected]
    assert not command_at_tilt_limit(math.nan, 0.0, edges)
    # the combined tilt of the two angles, as the core's geometry computes it
    for a, b in commands:
        if abs(a) < edges[0] and abs(b) < edges[0] and abs(tilt_from_roll_pitch(a, b) - edges[0]) > 1e-9:
            assert command_at_tilt_limit(a, b, edges) == (tilt_from_roll_pitch(a, b) >= edges[0])


def test_the_live_monitor_counts_the_last_window_of_cycles() -> None:
    from groundstation.core.types import VehicleCommand
    from groundstation.cycle import TiltLimitMonitor

    lim = math.radians(15.0)
    mon = TiltLimitMonitor((lim, lim), window_s=1.0)
    at = VehicleCommand(0.0, 0.0, lim, 0.0, climb_rate_m_s=0.0)
    level = VehicleCommand(0.0, 0.0, 0.0, 0.0, climb_rate_m_s=0.0)
    fractions = [mon.update(0.1 * k, (at if k < 5 else level, level)) for k in range(20)]
    assert fractions[0] == (1.0, 0.0) and fractions[4] == (1.0, 0.0)
    assert fractions[9] == (0.5, 0.0)  # cycles 0.0-0.9 s: five of ten at the limit
    assert fractions[14] == (0.0, 0.0)  # the window has moved past them


def test_the_dashboard_s_snapshots_carry_the_recent_fraction_at_the_limit(short_flight: tuple[Any, Any]) -> None:
    """Every simulated cycle's snapshot has each vehicle's fraction of the last 5 s at the tilt
    limit (a hover: none), and the flight is the same with a dashboard watching."""
    from groundstation.sim.runner import run_simulation

    setup, full = short_flight
    seen: list[tuple[float, float]] = []
    watched = run_simulation(setup, seed=1, on_cycle=lambda snap: seen.append(snap.tilt_at_limit))
    assert len(seen) == len(full.series["mission_t_s"]) and set(seen) == {(0.0, 0.0)}
    assert watched.metrics["tilt_at_limit"] == full.metrics["tilt_at_limit"] == [0.0, 0.0]
