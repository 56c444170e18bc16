"""The disturbance observer (core/disturbance.py) and the cables' feed-forward (shaping.py).

Pure tests of each piece, then two flights of the simulator: a wind set in flight is estimated as
the force the simulated drag puts on the vehicles and the payload is held better than without the
observer; a heavy bar's fast curve is flown better with the cables' feed-forward than without.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from references import paper_circle, vehicle_states

from groundstation.config import load_controller, load_pair_config
from groundstation.core.controller import FormationController
from groundstation.core.disturbance import model_bias, updated_estimate
from groundstation.core.latency import with_attitude_lag, with_latency
from groundstation.core.params import (
    ControllerParams,
    DisturbanceObserver,
    PayloadGeometry,
    VehicleModel,
)
from groundstation.core.predictor import CommandHistory, predict_f, push_command
from groundstation.core.shaping import cable_feedforward_f, cable_shares, shaped_vehicle_references_f
from groundstation.core.types import GRAVITY_M_S2, PayloadReference
from groundstation.mission import load_mission
from groundstation.setup import resolve_setup
from groundstation.sim.runner import run_simulation

LIMITS = [1.0, 1.0, 0.0, 1.0, 1.0, 0.0]


# -- the observer's pieces ------------------------------------------------------------------------


def test_the_estimate_moves_by_rate_times_the_innovation_and_is_clipped() -> None:
    meas = [0.1, -0.2, 5.0, 0.3, 0.0, -5.0]
    pred = [0.0] * 6
    d = updated_estimate((0.0,) * 6, meas, pred, 0.5, LIMITS, common=False)
    assert d == pytest.approx((0.05, -0.1, 0.0, 0.15, 0.0, 0.0))  # z is the autopilot's: untouched
    d = updated_estimate((0.0,) * 6, meas, pred, 0.5, LIMITS, common=True)
    assert d == pytest.approx((0.1, -0.05, 0.0, 0.1, -0.05, 0.0))  # one estimate: the mean
    big = updated_estimate((0.9, -0.9, 0.0, 0.0, 0.0, 0.0), [10, -10, 0, 0, 0, 0], pred, 1.0, LIMITS, common=False)
    assert big[:2] == (1.0, -1.0)


def test_the_bias_with_the_estimate_is_eq_15_with_the_acceleration_added() -> None:
    # a x'' + b x' + (c - a d) = y  <=>  x'' = (y - b x' - c) / a + d
    a, b, c, y, v, d = 0.4, 0.2, 0.05, 0.3, 0.7, 0.25
    (c_d,) = model_bias([c], [a], [d])
    assert (y - b * v - c_d) / a == pytest.approx((y - b * v - c) / a + d)


def test_the_observer_follows_a_constant_disturbance_with_a_first_order_lag() -> None:
    """The vehicles' true motion is the predictor's model with a disturbance ``d`` added (a bias
    ``c - a d``); the observer, fed each measurement, converges on ``d`` at its rate."""
    a = [0.39, 0.4, 0.25, 0.38, 0.41, 0.25]
    b = [0.2, 0.21, 1.0, 0.19, 0.2, 1.0]
    c = [0.0] * 6
    d_true = [0.3, -0.2, 0.0, 0.1, 0.25, 0.0]
    taus = [0.04, 0.04, 0.0, 0.05, 0.05, 0.0]
    kw: dict[str, Any] = dict(
        latency_s=0.05, velocity_lag_s=0.0, taus=taus, axis_delays_s=[0.1, 0.1, 0.0, 0.11, 0.11, 0.0]
    )
    dt, rate = 1.0 / 30.0, 0.5
    history = CommandHistory()
    t, pos, vel = 0.0, [0.0] * 6, [0.0] * 6
    estimate: tuple[float, ...] = (0.0,) * 6
    trace = []
    for k in range(int(10.0 / dt)):
        w = [0.2 * math.sin(0.7 * k * dt + j) for j in range(6)]  # commands that keep it moving
        history = push_command(history, t, w, taus, keep_s=1.0)
        true_pos, true_vel = predict_f(history, t, pos, vel, a, b, model_bias(c, a, d_true), horizon_s=dt, **kw)
        _, v_pred = predict_f(history, t, pos, vel, a, b, model_bias(c, a, estimate), horizon_s=dt, **kw)
        estimate = updated_estimate(estimate, true_vel, v_pred, rate, LIMITS, common=False)
        t, pos, vel = t + dt, true_pos, true_vel
        trace.append(estimate)
    after_tau = np.array(trace[int(round(1.0 / rate / dt)) - 1])
    for k in (0, 1, 3, 4):
        assert after_tau[k] / d_true[k] == pytest.approx(1.0 - math.exp(-1.0), abs=0.03)
        assert trace[-1][k] == pytest.approx(d_true[k], rel=0.02)


def test_the_observer_needs_the_predictor_and_is_off_on_a_slowed_loop() -> None:
    with pytest.raises(ValueError, match="disturbance_observer: needs delay_compensation"):
        ControllerParams(disturbance_observer=DisturbanceObserver(enabled=True))
    with pytest.raises(ValueError, match="cable_feedforward: needs shaping"):
        ControllerParams(cable_feedforward=True)
    preset = load_controller("adaptive")
    assert preset.disturbance_observer.enabled and preset.cable_feedforward
    slowed, s = with_attitude_lag(preset, 0.25)  # the X500's slower vehicle
    assert s < 1.0 and not slowed.disturbance_observer.enabled
    late, res = with_latency(preset, 0.149)  # 100 ms more command latency: s = 0.5
    assert res is not None and res.gain_scale == pytest.approx(0.5)
    assert late.disturbance_observer.enabled
    assert late.disturbance_observer.rate_rad_s == pytest.approx(0.5 * preset.disturbance_observer.rate_rad_s)
    same, res = with_latency(preset, 0.04)
    assert same.disturbance_observer == preset.disturbance_observer


# -- the cables' feed-forward ---------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    m_vehicle=st.floats(0.3, 3.0),
    bar=st.floats(0.0, 2.0),
    a_vehicle=st.lists(st.floats(-5.0, 5.0), min_size=6, max_size=6),
    a_end=st.lists(st.floats(-5.0, 5.0), min_size=6, max_size=6),
)
def test_the_corrected_feedforward_gives_the_vehicle_its_planned_acceleration(
    m_vehicle: float, bar: float, a_vehicle: list[float], a_end: list[float]
) -> None:
    """With the thrust of a vehicle carrying its share tilted for ``A``, ``(m + m_s) A``, and its
    cable pulling back with ``m_s f``, the vehicle accelerates at the planned ``a_vehicle``."""
    shares = cable_shares(PayloadGeometry(bar_mass_kg=bar), (m_vehicle, m_vehicle))
    corr = cable_feedforward_f(a_vehicle, a_end, shares)
    m_s = 0.5 * bar
    for i in (0, 1):
        for k in (0, 1, 2):
            j = 3 * i + k
            if k == 2:
                assert corr[j] == 0.0  # the vertical is the autopilot's loop
                continue
            big_a = a_vehicle[j] + corr[j]
            achieved = ((m_vehicle + m_s) * big_a - m_s * a_end[j]) / m_vehicle
            assert achieved == pytest.approx(a_vehicle[j], abs=1e-9)


def test_the_end_accelerations_are_the_attachment_points_second_derivative() -> None:
    geom = PayloadGeometry(bar_length_m=1.4, cable_length_m=0.8)

    def reference(t: float) -> tuple[list[list[float]], tuple[float, ...]]:
        # a circle with the bar turning at a changing rate (jerk and snap from the same closed form)
        w = 1.3
        p = [
            [math.cos(w * t), math.sin(w * t), 0.6],
            [-w * math.sin(w * t), w * math.cos(w * t), 0.0],
            [-(w**2) * math.cos(w * t), -(w**2) * math.sin(w * t), 0.0],
            [w**3 * math.sin(w * t), -(w**3) * math.cos(w * t), 0.0],
            [w**4 * math.cos(w * t), w**4 * math.sin(w * t), 0.0],
        ]
        yaw = 0.4 * t + 0.2 * t * t
        return p, (yaw, 0.4 + 0.4 * t, 0.4, 0.0, 0.0, 0.0)

    def ends(t: float) -> np.ndarray:
        p, ang = reference(t)
        u = np.array([math.cos(ang[0]), math.sin(ang[0]), 0.0])
        c = np.array(p[0])
        return np.concatenate([c - 0.7 * u, c + 0.7 * u])

    t, h = 0.8, 1e-3
    p, ang = reference(t)
    out: list[float] = []
    shaped_vehicle_references_f(p, ang, geom, 0.0, 0.0, GRAVITY_M_S2, out)  # type: ignore[arg-type]
    numeric = (ends(t + h) - 2.0 * ends(t) + ends(t - h)) / h**2
    np.testing.assert_allclose(out, numeric, atol=1e-4)


# -- in flight ------------------------------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]

HOVER_IN_WIND = """\
name: hover-in-wind
segments:
  - type: hold
    duration_s: 24.0
    position_m: [0.0, 0.0, 0.8]
events:
  - {type: set_wind, t_s: 4.0, velocity_m_s: [1.2, 0.0, 0.0]}
"""


def _fly(tmp_path: Path, mission_text: str, **overrides: object) -> tuple[dict[str, np.ndarray], Any]:
    path = tmp_path / "mission.yaml"
    path.write_text(mission_text, encoding="utf-8")
    preset = dataclasses.replace(load_controller("adaptive"), **overrides)  # type: ignore[arg-type]
    setup = resolve_setup(load_pair_config(ROOT / "configs" / "bebop2-pair.yaml"), preset, load_mission(path))
    return run_simulation(setup, seed=0, keep_series=True).series, setup


def test_a_wind_set_in_flight_is_estimated_as_its_drag_and_the_payload_held_closer(tmp_path: Path) -> None:
    on, setup = _fly(tmp_path, HOVER_IN_WIND)
    off_dob = dataclasses.replace(load_controller("adaptive").disturbance_observer, enabled=False)
    off, _ = _fly(tmp_path, HOVER_IN_WIND, disturbance_observer=off_dob)
    t = on["mission_t_s"]
    late = (t > 18.0) & (t < 24.0)
    # the estimate is the bias -a d in command units, and the bias term c1 integrates the rest:
    # together they are the drag the wind adds over the mass the tilted thrust accelerates
    # (vehicle + its share of the bar), D w / (m + m_s)
    m_s = 0.5 * setup.geometry.bar_mass_kg
    for i in (0, 1):
        truth = setup.truth.world.vehicles[i]
        expected = truth.drag_coefficients_n_s_m[0] * 1.2 / (truth.mass_kg + m_s)
        a1 = np.mean(on[f"theta{i}_a1_1"][late])
        d = -np.mean(on[f"theta{i}_d1_1"][late]) / a1
        total = d - np.mean(on[f"theta{i}_c1_1"][late]) / a1
        assert total == pytest.approx(expected, rel=0.25), (i, d, total, expected)
        assert d > 0.25 * expected  # the observer carries its share (measured 0.39)
    # the 10 s after the wind rose (measured: RMS 0.040 vs 0.049 m, peak 0.146 vs 0.169 m)
    after = (t > 4.0) & (t < 14.0)
    e_on, e_off = on["payload_error_norm_m"][after], off["payload_error_norm_m"][after]
    rms_on, rms_off = float(np.sqrt(np.mean(e_on**2))), float(np.sqrt(np.mean(e_off**2)))
    assert rms_on < 0.9 * rms_off, (rms_on, rms_off)
    assert float(np.max(e_on)) < 0.95 * float(np.max(e_off))


def test_a_heavy_bars_lemniscate_flies_closer_with_the_cables_feedforward() -> None:
    """Generated tuning mission 7 (Bebop-like pair): a 0.5 kg bar of 1.94 m on 0.7 m cables, a
    fast lemniscate, no wind (measured 0.020 vs 0.039 m RMS)."""
    from groundstation.mission.generate import generate_case

    case = generate_case(7, load_pair_config("bebop2-pair"))
    rms = {}
    for on in (True, False):
        preset = dataclasses.replace(load_controller("adaptive"), cable_feedforward=on)
        result = run_simulation(resolve_setup(case.pair, preset, case.mission), seed=7, keep_series=False)
        assert not result.metrics["crashed"]
        rms[on] = result.metrics["payload_error_norm_m"]["rms"]
    assert rms[True] < 0.7 * rms[False], rms


# -- in the controller ----------------------------------------------------------------------------


def _circle(t: float) -> PayloadReference:
    return paper_circle(t, period_s=6.0, z_m=0.6)


GEOM_HEAVY = PayloadGeometry(bar_length_m=1.4, cable_length_m=0.8, bar_mass_kg=0.5)
VEHICLES = (VehicleModel(mass_kg=0.5), VehicleModel(mass_kg=0.5))
X0 = [0.0, 0.3, 1.4, 0.0, 1.7, 1.4]


def test_the_feedforward_correction_reaches_the_acceleration_reference_with_or_without_prediction() -> None:
    base = load_controller("adaptive")
    for dc_on in (True, False):
        dc = dataclasses.replace(base.delay_compensation, enabled=dc_on)
        dob = dataclasses.replace(base.disturbance_observer, enabled=dc_on)
        out = {}
        for on in (True, False):
            preset = dataclasses.replace(base, delay_compensation=dc, disturbance_observer=dob, cable_feedforward=on)
            ctrl = FormationController(preset, VEHICLES, GEOM_HEAVY)
            s = ctrl.initial_state()
            for k in range(3):  # the third cycle predicts (a command history exists)
                res = ctrl.step(vehicle_states(0.1 * k, X0), _circle(0.1 * k), s)
                s = res.state
            out[on] = res.telemetry.x_ddot_ref
        diff = out[True] - out[False]
        assert np.all(np.isfinite(diff)) and diff[2] == 0.0 and diff[5] == 0.0
        assert 0.01 < float(np.linalg.norm(diff)) < 1.0, (dc_on, diff)


def test_an_older_measurement_leaves_the_observers_memory_as_it_was() -> None:
    ctrl = FormationController(load_controller("adaptive"), VEHICLES, GEOM_HEAVY)
    s = ctrl.initial_state()
    for k in range(4):
        s = ctrl.step(vehicle_states(0.1 * k, X0), _circle(0.1 * k), s).state
    assert s.disturbance.t_s == pytest.approx(0.3)
    late = ctrl.step(vehicle_states(0.25, X0), _circle(0.25), s).state  # out of order
    assert late.disturbance is s.disturbance
