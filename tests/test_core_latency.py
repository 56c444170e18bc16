"""The delay compensation derived from the loop latency (groundstation/core/latency.py): pure."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace

import pytest

from groundstation.config import load_controller
from groundstation.core.latency import delay_for_latency, loop_latency_s, with_latency
from groundstation.core.params import ControllerParams, DelayCompensation

REF = DelayCompensation(enabled=True, latency_s=0.05, horizon_s=0.1, horizon_from_latency=True, min_gain_scale=0.5)


def _auto_preset() -> ControllerParams:
    preset = load_controller("adaptive")
    assert preset.delay_compensation.horizon_from_latency  # the shipped default derives it
    return preset


def test_the_loop_latency_is_the_sum_of_the_configured_delays() -> None:
    """Mocap latency + half the (shorter) measurement period + link + half the jitter."""
    got = loop_latency_s(
        measurement_latency_s=0.01,
        measurement_rate_hz=120.0,
        control_rate_hz=30.0,
        link_latency_s=0.13,
        link_jitter_s=0.01,
    )
    assert got == pytest.approx(0.01 + 0.5 / 120.0 + 0.13 + 0.005, abs=1e-15)
    # a control tick faster than the measurements: the newest measurement is at most a control period old
    fast = loop_latency_s(
        measurement_latency_s=0.0, measurement_rate_hz=50.0, control_rate_hz=200.0, link_latency_s=0.0
    )
    assert fast == pytest.approx(0.5 / 200.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(measurement_latency_s=-0.01),
        dict(link_latency_s=math.nan),
        dict(link_jitter_s=math.inf),
        dict(measurement_rate_hz=0.0),
        dict(control_rate_hz=-30.0),
    ],
)
def test_a_delay_that_cannot_be_is_refused_naming_it(kwargs: dict[str, float]) -> None:
    base = dict(measurement_latency_s=0.01, measurement_rate_hz=120.0, control_rate_hz=30.0, link_latency_s=0.03)
    base.update(kwargs)
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        loop_latency_s(**base)


def test_the_auto_horizon_is_the_latency_plus_the_tuned_lead_stretched_by_the_gain_scale() -> None:
    for latency in (0.0749, 0.1, 0.1492, 0.2192, 0.33):
        res = delay_for_latency(REF, latency)
        s = max(0.5, 0.05 / latency)
        assert res.latency_s == latency  # the predictor assumes the loop's latency
        assert res.gain_scale == pytest.approx(s)
        assert res.horizon_s == pytest.approx(latency + 0.05 / s)
    assert delay_for_latency(REF, 0.1492).horizon_s == pytest.approx(0.2492)  # +100 ms: twice the lead


def test_a_latency_at_or_below_the_reference_keeps_the_tuned_values_exactly() -> None:
    for latency in (0.0, 0.0267, 0.0492, 0.05):
        res = delay_for_latency(REF, latency)
        assert (res.latency_s, res.horizon_s, res.gain_scale) == (0.05, 0.1, 1.0)  # bit for bit
    above = delay_for_latency(REF, 0.05 + 1e-9)  # and continuous above it
    assert above.horizon_s == pytest.approx(0.1, abs=1e-7) and above.gain_scale == pytest.approx(1.0, abs=1e-7)


def test_a_latency_the_compensation_cannot_take_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match=r"loop latency 950 ms: too long"):
        delay_for_latency(REF, 0.95)
    with pytest.raises(ValueError, match="loop latency"):
        delay_for_latency(REF, math.nan)


def test_with_latency_slows_the_horizontal_loop_by_the_gain_scale() -> None:
    preset = _auto_preset()
    flown, res = with_latency(preset, 0.2)
    assert res is not None
    s = res.gain_scale
    assert s == pytest.approx(0.5)
    assert flown.kappa_d == pytest.approx((preset.kappa_d[0] * s, preset.kappa_d[1] * s, preset.kappa_d[2]))
    assert flown.kappa_1[:2] == pytest.approx(tuple(k * s for k in preset.kappa_1[:2]))
    assert flown.kappa_1[2:] == preset.kappa_1[2:]  # z_F and the formation shape keep theirs
    kt0, kt = preset.kappa_theta, flown.kappa_theta
    assert kt[:4] == pytest.approx(tuple(k * s for k in kt0[:4]))  # a1, b1, a2, b2
    assert kt[4:6] == kt0[4:6]  # a3, b3: the vertical loop
    assert kt[6:8] == pytest.approx(tuple(k * s * s for k in kt0[6:8]))  # c1, c2: integrators
    assert preset.line_yaw_low_band.gain_1_s > 0.0
    assert flown.line_yaw_low_band.gain_1_s == pytest.approx(preset.line_yaw_low_band.gain_1_s * s)
    assert flown.line_yaw_low_band.tau_s == preset.line_yaw_low_band.tau_s
    dc = flown.delay_compensation
    assert (dc.latency_s, dc.horizon_s) == (res.latency_s, res.horizon_s)
    assert not dc.horizon_from_latency
    again, none = with_latency(flown, 0.3)  # resolved once: resolving again changes nothing
    assert again == flown and none is None


def test_with_latency_leaves_a_fixed_or_disabled_compensation_alone() -> None:
    preset = _auto_preset()
    fixed = replace(preset, delay_compensation=replace(preset.delay_compensation, horizon_from_latency=False))
    assert with_latency(fixed, 0.2) == (fixed, None)
    pid = load_controller("pid")
    assert with_latency(pid, 0.2) == (pid, None)
    short, res = with_latency(preset, 0.03)
    assert res is not None and res.gain_scale == 1.0
    assert short == replace(preset, delay_compensation=replace(preset.delay_compensation, horizon_from_latency=False))


def test_the_gain_scale_never_drops_below_its_floor() -> None:
    low = replace(REF, min_gain_scale=0.8)
    assert delay_for_latency(low, 0.2).gain_scale == 0.8
    with pytest.raises(ValueError, match="min_gain_scale"):
        DelayCompensation(min_gain_scale=0.0)
    with pytest.raises(ValueError, match="min_gain_scale"):
        DelayCompensation(min_gain_scale=1.5)


# --- the attitude lag (delay_compensation.attitude_gain_scaling) -------------------------------


def test_a_slower_attitude_response_slows_the_horizontal_loop_by_reference_over_lag() -> None:
    from groundstation.core.latency import attitude_gain_scale, with_attitude_lag

    preset = _auto_preset()
    dc = preset.delay_compensation
    assert dc.attitude_gain_scaling and dc.attitude_tau_s == pytest.approx(0.15)
    assert dc.gain_reference_tau_s == pytest.approx(0.17)  # the preset's reference, not its default lag
    assert attitude_gain_scale(dc, 0.25) == pytest.approx(0.68)  # the X500-class pair
    assert attitude_gain_scale(dc, 0.15) == 1.0  # the Bebop-like pairs keep the preset
    assert attitude_gain_scale(dc, 0.17) == 1.0
    assert attitude_gain_scale(dc, 2.0) == dc.min_gain_scale  # never below the floor
    # without a reference of its own the lag the gains were tuned with is the reference
    assert attitude_gain_scale(dataclasses.replace(dc, attitude_reference_tau_s=None), 0.25) == pytest.approx(0.6)
    flown, s = with_attitude_lag(preset, 0.25)
    assert s == pytest.approx(0.68)
    assert flown.kappa_d[:2] == pytest.approx((preset.kappa_d[0] * s, preset.kappa_d[1] * s))
    assert flown.kappa_d[2] == preset.kappa_d[2]  # vertical untouched
    assert flown.kappa_1[:2] == pytest.approx((preset.kappa_1[0] * s, preset.kappa_1[1] * s))
    assert flown.kappa_1[2:] == preset.kappa_1[2:]
    kt, kt0 = flown.kappa_theta, preset.kappa_theta
    assert [kt[i] / kt0[i] for i in (0, 1, 2, 3)] == pytest.approx([s] * 4)
    assert [kt[i] / kt0[i] for i in (6, 7)] == pytest.approx([s * s] * 2)  # integrators: s^2
    assert flown.delay_compensation.horizon_s == dc.horizon_s  # the predictor models the lag itself
    # resolved once: again changes nothing, and with_latency applies on top of it
    assert not flown.delay_compensation.attitude_gain_scaling
    assert with_attitude_lag(flown, 0.25) == (flown, 1.0)
    both, res = with_latency(flown, 0.1)
    assert res is not None
    assert both.kappa_d[0] == pytest.approx(preset.kappa_d[0] * s * res.gain_scale)


def test_the_attitude_scaling_is_off_for_a_preset_without_it_and_refuses_a_bad_lag() -> None:
    from groundstation.core.latency import attitude_gain_scale, with_attitude_lag

    paper = load_controller("paper")
    assert with_attitude_lag(paper, 0.3) == (paper, 1.0)
    with pytest.raises(ValueError, match="attitude lag"):
        attitude_gain_scale(_auto_preset().delay_compensation, math.nan)


def test_the_flight_setup_slows_only_the_pair_that_lags() -> None:
    from groundstation.config import load_pair_config
    from groundstation.mission import load_mission
    from groundstation.resources import mission_file
    from groundstation.setup import resolve_setup

    preset = _auto_preset()
    mission = load_mission(mission_file("paper/task1"))
    bebop = resolve_setup(load_pair_config("bebop2-pair"), preset, mission)
    assert bebop.controller.kappa_d == preset.kappa_d  # 0.15 s: the preset as tuned
    x500 = resolve_setup(load_pair_config("x500-pair"), preset, mission)  # 0.21 / 0.25 s: the slower counts
    assert x500.controller.kappa_d[0] == pytest.approx(preset.kappa_d[0] * 0.68)
    assert x500.preset.kappa_d[0] == pytest.approx(preset.kappa_d[0] * 0.68)  # the live follower's base
