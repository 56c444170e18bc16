"""Scale-free presets (groundstation/core/scaling.py): a preset means the same on every airframe."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest
from references import paper_circle

from groundstation.core.adaptive import AdaptiveState
from groundstation.core.command_mapping import map_command
from groundstation.core.controller import FormationController
from groundstation.core.params import (
    ControllerParams,
    ParameterBounds,
    PayloadGeometry,
    PidGains,
    ReferenceLimits,
    ReferenceShaping,
    ThrustEmulation,
    TiltLimit,
    VehicleModel,
)
from groundstation.core.predictor import advance_reference, attitude_delay_and_lag
from groundstation.core.scaling import command_scales, drag_for_load, scaled_for_vehicle
from groundstation.core.shaping import shaped_vehicle_references
from groundstation.core.types import AutopilotKind, PayloadReference, VehicleState

REF = ReferenceLimits()  # 15 deg, 1 m/s, hover thrust 0.5
BOX_MIN = (0.25, 0.05, 0.25, 0.05, 0.15, 0.5, -0.3, -0.3, -0.5)
BOX_MAX = (0.55, 0.5, 0.55, 0.5, 0.5, 2.0, 0.3, 0.3, 0.5)
ADAPTIVE = ControllerParams(
    name="adaptive-like",
    kappa_1=(3.0, 3.0, 3.0, 0.5, 2.0, 0.5),
    kappa_d=(0.8, 0.8, 3.0),
    kappa_theta=(0.05, 0.3, 0.05, 0.3, 0.1, 0.1, 0.4, 0.4, 0.0),
    bias_terms=True,
    parameter_bounds=ParameterBounds.PROJECTION,
    theta_min=BOX_MIN,
    theta_max=BOX_MAX,
    shaping=ReferenceShaping.CABLE_FLATNESS,
    reference_limits=REF,
)
BEBOP = VehicleModel()


def _like(v: VehicleModel, tilt_deg: float, climb: float, **kw: object) -> VehicleModel:
    """``v`` with other limits and the model the physics gives for them (a ~ 1/tilt, z ~ 1/climb)."""
    s = math.radians(15.0) / math.radians(tilt_deg)
    sz = 1.0 / climb
    a, b = v.identified_a, v.identified_b
    return dataclasses.replace(
        v,
        max_tilt_deg=tilt_deg,
        max_climb_rate_m_s=climb,
        identified_a=(a[0] * s, a[1] * s, a[2] * sz),
        identified_b=(b[0] * s, b[1] * s, b[2] * sz),
        **kw,  # type: ignore[arg-type]  # test helper: any VehicleModel field
    )


def test_reference_vehicle_gets_the_preset_bit_for_bit() -> None:
    for v in (BEBOP, dataclasses.replace(BEBOP, autopilot=AutopilotKind.THRUST)):
        scaled = scaled_for_vehicle(ADAPTIVE, v)
        assert command_scales(REF, v) == (1.0, 1.0, 1.0)
        assert scaled == dataclasses.replace(ADAPTIVE, reference_limits=None)


def test_no_reference_means_unchanged() -> None:
    p = dataclasses.replace(ADAPTIVE, reference_limits=None)
    assert scaled_for_vehicle(p, _like(BEBOP, 30.0, 2.0)) is p


def test_a_30_deg_vehicle_gets_half_the_command_side_numbers() -> None:
    v = _like(BEBOP, 30.0, 2.0)
    s = scaled_for_vehicle(ADAPTIVE, v)
    assert s.kappa_d == pytest.approx((0.4, 0.4, 1.5))
    assert s.kappa_theta == pytest.approx((0.025, 0.15, 0.025, 0.15, 0.05, 0.05, 0.2, 0.2, 0.0))
    assert s.theta_min[:2] == pytest.approx((0.125, 0.025)) and s.theta_max[4] == pytest.approx(0.25)
    assert s.theta_min[6:] == pytest.approx((-0.15, -0.15, -0.25))  # bias: the same tilt / climb rate
    assert s.kappa_1 == ADAPTIVE.kappa_1  # kinematic gains are physical already
    th0 = (*v.identified_a, *v.identified_b)
    for i, name in enumerate(("a1", "a2", "a3")):
        k = 2 * i
        assert s.theta_min[k] < th0[i] < s.theta_max[k], name  # the 30 deg model lies in its box


def test_pid_gains_scale_per_axis() -> None:
    p = dataclasses.replace(
        ADAPTIVE, pid=PidGains(kp=(0.1, 0.2, 3.0), ki=(0.8, 0.8, 0.8), integral_limit=(0.3, 0.3, 0.5))
    )
    s = scaled_for_vehicle(p, _like(BEBOP, 30.0, 0.5))
    assert s.pid.kp == pytest.approx((0.05, 0.1, 6.0))
    assert s.pid.integral_limit == pytest.approx((0.15, 0.15, 1.0))


def test_a_model_error_moves_neither_gains_nor_box() -> None:
    """Only the limits enter: a wrong identified model keeps the box that contains the truth."""
    a, b = BEBOP.identified_a, BEBOP.identified_b
    wrong = dataclasses.replace(
        BEBOP, identified_a=(0.8 * a[0], 0.8 * a[1], 0.8 * a[2]), identified_b=(0.8 * b[0], 0.8 * b[1], 0.8 * b[2])
    )
    s = scaled_for_vehicle(ADAPTIVE, wrong)
    assert s.kappa_d == ADAPTIVE.kappa_d and s.theta_min == ADAPTIVE.theta_min and s.theta_max == ADAPTIVE.theta_max


def test_an_initial_model_outside_the_box_widens_it() -> None:
    v = dataclasses.replace(
        BEBOP, identified_a=(0.234, 0.24, 0.15), identified_b=(0.126, 0.12, 2.5)
    )  # 40 % low, b3 high
    s = scaled_for_vehicle(ADAPTIVE, v)
    assert s.theta_min[0] == 0.234 and s.theta_min[2] == 0.24 and s.theta_min[4] == 0.15
    assert s.theta_max[5] == 2.5 and s.theta_max[0] == ADAPTIVE.theta_max[0]
    ctrl = FormationController(ADAPTIVE, (v, v), PayloadGeometry())  # no ValueError
    th = ctrl.initial_state().vehicles[0].compensator
    assert isinstance(th, AdaptiveState) and th.theta[0] == 0.234


def test_hover_thrust_gain_and_bounds_follow_the_hover_thrust() -> None:
    p = dataclasses.replace(
        ADAPTIVE, thrust=ThrustEmulation(hover_thrust_gain=0.2, hover_thrust_min=0.1, hover_thrust_max=0.9)
    )
    light = VehicleModel(autopilot=AutopilotKind.THRUST, hover_thrust=0.25)
    s = scaled_for_vehicle(p, light).thrust
    assert s.hover_thrust_gain == pytest.approx(0.1)
    assert (s.hover_thrust_min, s.hover_thrust_max) == pytest.approx((0.051, 0.45))  # capped at min_thrust 0.05
    heavy = VehicleModel(autopilot=AutopilotKind.THRUST, hover_thrust=0.7)
    s = scaled_for_vehicle(p, heavy).thrust
    assert s.hover_thrust_max == pytest.approx(heavy.max_thrust - 1e-3)  # capped at max_thrust 0.95
    assert s.hover_thrust_min < heavy.hover_thrust < s.hover_thrust_max


def _run(
    ctrl: FormationController,
    vehicles: tuple[VehicleModel, VehicleModel],
    n: int = 60,
    reference: Callable[[float], PayloadReference] | None = None,
) -> list[np.ndarray]:
    """Physical commands (roll, pitch, climb or thrust) of ``n`` steps along a synthetic flight
    (``reference``: the payload reference at a time; default a slow ellipse without jerk)."""
    geom = ctrl.payload
    state = ctrl.initial_state()
    out = []
    for k in range(n):
        t = 0.02 * k
        ref = (
            PayloadReference(
                t_s=t,
                pos_m=np.array([0.3 * math.sin(t), 0.2 * math.cos(t), 0.6]),
                vel_m_s=np.array([0.3 * math.cos(t), -0.2 * math.sin(t), 0.0]),
                acc_m_s2=np.array([-0.3 * math.sin(t), -0.2 * math.cos(t), 0.0]),
            )
            if reference is None
            else reference(t)
        )
        wobble = np.array([0.05 * math.sin(3 * t), -0.04 * math.cos(2 * t), 0.03 * math.sin(t)])
        h = geom.cable_length_m + 0.6
        states = (
            VehicleState(t, np.array([-geom.bar_length_m / 2, 0.0, h]) + wobble, 0.5 * wobble, 0.01),
            VehicleState(t, np.array([geom.bar_length_m / 2, 0.0, h]) - wobble, -0.5 * wobble, -0.01),
        )
        res = ctrl.step(states, ref, state)
        state = res.state
        for c in res.commands:
            out.append(np.array([c.roll_rad, c.pitch_rad, c.climb_rate_m_s if c.thrust is None else c.thrust]))
    return out


@pytest.mark.parametrize("kind", list(AutopilotKind))
def test_same_physical_commands_on_a_vehicle_with_twice_the_limits(kind: AutopilotKind) -> None:
    """The point of scale-free presets: a 30 deg / 2 m/s vehicle gets the same roll, pitch and
    climb rate (or thrust) as the 15 deg / 1 m/s one, step after step (adaptation included)."""
    base = dataclasses.replace(BEBOP, autopilot=kind)
    wide = _like(base, 30.0, 2.0)
    params = dataclasses.replace(
        ADAPTIVE, delay_compensation=dataclasses.replace(ADAPTIVE.delay_compensation, enabled=True)
    )
    a = _run(FormationController(params, (base, base), PayloadGeometry()), (base, base))
    b = _run(FormationController(params, (wide, wide), PayloadGeometry()), (wide, wide))
    diff = max(float(np.abs(x - y).max()) for x, y in zip(a, b))
    assert diff < 1e-9
    moved = max(float(np.abs(x).max()) for x in a)
    assert moved > 1e-3  # the commands are not trivially zero


def test_without_scaling_the_same_preset_would_command_twice_the_tilt() -> None:
    """The bug the scaling removes (a test that can fail: the unscaled preset differs)."""
    base, wide = BEBOP, _like(BEBOP, 30.0, 1.0)
    absolute = dataclasses.replace(ADAPTIVE, reference_limits=None, parameter_bounds=ParameterBounds.NONE)
    a = _run(FormationController(absolute, (base, base), PayloadGeometry()), (base, base), n=10)
    b = _run(FormationController(absolute, (wide, wide), PayloadGeometry()), (wide, wide), n=10)
    assert max(float(np.abs(x - y).max()) for x, y in zip(a, b)) > 1e-3


def test_per_axis_limiter_gives_the_paper_its_diagonal_authority() -> None:
    v = VehicleModel()
    emu = ThrustEmulation()
    u = np.array([1.0, 1.0, 0.0])  # full pitch and full roll: a diagonal
    per_axis = map_command(u, v, emu, t_s=0.0, yaw_cmd_rad=0.0, tilt_limit=TiltLimit.PER_AXIS).command
    combined = map_command(u, v, emu, t_s=0.0, yaw_cmd_rad=0.0, tilt_limit=TiltLimit.COMBINED).command
    assert per_axis.roll_rad == pytest.approx(v.max_tilt_rad) and per_axis.pitch_rad == pytest.approx(v.max_tilt_rad)

    def horizontal(c: object) -> float:
        r, p = c.roll_rad, c.pitch_rad  # type: ignore[attr-defined]  # a VehicleCommand
        return math.hypot(math.sin(p) * math.cos(r), math.sin(r))

    ratio = horizontal(combined) / horizontal(per_axis)
    assert 0.70 < ratio < 0.74  # the combined limiter: ~28 % less horizontal thrust on the diagonal
    small = np.array([0.3, -0.2, 0.1])  # within the limits both agree exactly
    a = map_command(small, v, emu, t_s=0.0, yaw_cmd_rad=0.0, tilt_limit=TiltLimit.PER_AXIS).command
    b = map_command(small, v, emu, t_s=0.0, yaw_cmd_rad=0.0, tilt_limit=TiltLimit.COMBINED).command
    assert (a.roll_rad, a.pitch_rad) == (b.roll_rad, b.pitch_rad)


def test_vehicle_attitude_lag_overrides_the_preset() -> None:
    dc = dataclasses.replace(ADAPTIVE.delay_compensation, enabled=True, attitude_tau_s=0.15)
    p = dataclasses.replace(ADAPTIVE, delay_compensation=dc)
    slow = dataclasses.replace(BEBOP, attitude_tau_s=0.25)
    ctrl = FormationController(p, (BEBOP, slow), PayloadGeometry())
    assert ctrl._lag_taus.tolist() == [0.15, 0.15, 0.0, 0.25, 0.25, 0.0]


def test_vehicle_attitude_damping_ratio_splits_its_lag_into_a_delay_and_a_lag() -> None:
    """A damping ratio (the vehicle's, else the preset's; 0 = none) makes the predictor model the
    second-order attitude response as a delay on x, y plus a shorter lag (predictor.py)."""
    dc = dataclasses.replace(ADAPTIVE.delay_compensation, enabled=True, attitude_tau_s=0.15, attitude_damping_ratio=0.7)
    p = dataclasses.replace(ADAPTIVE, delay_compensation=dc)
    first_order = dataclasses.replace(BEBOP, attitude_damping_ratio=0.0)
    ctrl = FormationController(p, (BEBOP, first_order), PayloadGeometry())
    delay, lag = attitude_delay_and_lag(0.15, 0.7)
    assert ctrl._axis_delays_f == [delay, delay, 0.0, 0.0, 0.0, 0.0]
    assert ctrl._lag_taus.tolist() == [lag, lag, 0.0, 0.15, 0.15, 0.0]
    # the vehicle's own damping ratio wins over the preset's
    damped = dataclasses.replace(BEBOP, attitude_damping_ratio=1.2)
    ctrl = FormationController(p, (damped, damped), PayloadGeometry())
    assert ctrl._axis_delays_f is not None and ctrl._axis_delays_f[0] == attitude_delay_and_lag(0.15, 1.2)[0]
    # none anywhere: the first-order lag alone, no delays
    plain = dataclasses.replace(p, delay_compensation=dataclasses.replace(dc, attitude_damping_ratio=0.0))
    ctrl = FormationController(plain, (BEBOP, BEBOP), PayloadGeometry())
    assert ctrl._axis_delays_f is None and ctrl._lag_taus.tolist() == [0.15, 0.15, 0.0, 0.15, 0.15, 0.0]


def _circle_reference(t: float) -> PayloadReference:
    """A fast payload circle (1 m at 1.3 rad/s), its derivatives through snap."""
    return paper_circle(t, period_s=2 * math.pi / 1.3, z_m=1.0)


def test_feedforward_lead_follows_the_attitude_lag_against_the_tuned_one() -> None:
    """A vehicle lagging more (less) than the preset's attitude_tau_s takes its feed-forward
    acceleration ``feedforward_lead_per_lag`` s per s of the difference later (earlier) along the
    shaped reference; one lagging exactly that gets none, and its commands stay bit for bit those
    without the lead."""
    dc = dataclasses.replace(ADAPTIVE.delay_compensation, enabled=True, attitude_tau_s=0.15)
    assert dc.feedforward_lead_s(0.25) == 0.0  # the default: no lead
    dc = dataclasses.replace(dc, feedforward_lead_per_lag=0.5)
    assert dc.feedforward_lead_s(0.25) == pytest.approx(0.05)
    assert dc.feedforward_lead_s(0.15) == 0.0 and dc.feedforward_lead_s(0.09) == pytest.approx(-0.03)
    slow = dataclasses.replace(BEBOP, attitude_tau_s=0.25)
    geom = PayloadGeometry()
    led = FormationController(dataclasses.replace(ADAPTIVE, delay_compensation=dc), (BEBOP, slow), geom)
    assert led._ff_leads is not None and led._ff_leads[0] == 0.0 and led._ff_leads[1] == pytest.approx(0.05)
    # the shift is the slow vehicle's reference acceleration 0.05 s later minus the one it tracks,
    # both on the reference previewed from the measurement time through its snap (as the
    # horizon's): lead x that shaped reference's jerk to first order (central differences)
    ref = _circle_reference(0.4)
    tracked = shaped_vehicle_references(advance_reference(ref, dc.horizon_s), geom)[2].tolist()
    shift = led._feedforward_shift(ref, dc.horizon_s, 0.0, 0.0, tracked)
    assert shift[:3].tolist() == [0.0, 0.0, 0.0]
    eps = 1e-3
    acc = [shaped_vehicle_references(advance_reference(ref, dc.horizon_s + e), geom)[2] for e in (-eps, eps)]
    jerk = (acc[1] - acc[0]) / (2 * eps)
    assert np.linalg.norm(jerk[3:]) > 1.5  # a fast circle: the lead moves the feed-forward
    np.testing.assert_allclose(shift[3:], 0.05 * jerk[3:], atol=0.03 * np.linalg.norm(0.05 * jerk[3:]) + 1e-3)
    # a faster vehicle (0.09 s) takes it 0.03 s earlier
    fast = FormationController(
        dataclasses.replace(ADAPTIVE, delay_compensation=dc),
        (dataclasses.replace(BEBOP, attitude_tau_s=0.09), BEBOP),
        geom,
    )
    early = fast._feedforward_shift(ref, dc.horizon_s, 0.0, 0.0, tracked)
    assert early[3:].tolist() == [0.0, 0.0, 0.0]
    np.testing.assert_allclose(early[:3], -0.03 * jerk[:3], atol=0.03 * np.linalg.norm(0.03 * jerk[:3]) + 1e-3)
    # a pair at the tuned lag has no lead at all
    plain = FormationController(dataclasses.replace(ADAPTIVE, delay_compensation=dc), (BEBOP, BEBOP), geom)
    assert plain._ff_leads is None
    # along a flight only the slow vehicle's commands change
    unled = dataclasses.replace(ADAPTIVE, delay_compensation=dataclasses.replace(dc, feedforward_lead_per_lag=0.0))
    a = _run(led, (BEBOP, slow), n=40, reference=_circle_reference)
    b = _run(FormationController(unled, (BEBOP, slow), geom), (BEBOP, slow), n=40, reference=_circle_reference)
    assert all(np.array_equal(x, y) for x, y in zip(a[0::2], b[0::2]))
    assert max(float(np.max(np.abs(x - y))) for x, y in zip(a[1::2], b[1::2])) > 1e-4


# --- the drag term at the carried load (drag_for_load) --------------------------------------------


def test_drag_for_load_is_drag_over_the_thrust_that_carries_vehicle_and_load() -> None:
    """b = c / ((m + m_l) g tan max_tilt): identified alone (0.21 at 0.5 kg), half of a 244 g bar
    makes it 0.21 * 0.5 / 0.622; a and the vertical model stay."""
    loaded = drag_for_load(BEBOP, 0.122)
    assert loaded.identified_b[0] == pytest.approx(0.21 * 0.5 / 0.622)
    assert loaded.identified_b[1] == pytest.approx(0.20 * 0.5 / 0.622)
    assert loaded.identified_b[2] == BEBOP.identified_b[2]
    assert loaded.identified_a == BEBOP.identified_a
    assert loaded.identified_load_kg == 0.122
    # the physics the simulator flies: c = 0.27 N s/m, 0.5 kg, 15 deg
    c, m, tan_max = 0.27, 0.5, math.tan(math.radians(15.0))
    alone = dataclasses.replace(BEBOP, identified_b=(c / (m * 9.81 * tan_max), 0.2, 1.01))
    assert drag_for_load(alone, 0.122).identified_b[0] == pytest.approx(c / ((m + 0.122) * 9.81 * tan_max))


def test_drag_for_load_converts_from_the_load_it_was_identified_with() -> None:
    """Identified carrying 0.1 kg and flown with 0.1 kg: unchanged; back to none: the vehicle's own."""
    with_bar = dataclasses.replace(BEBOP, identified_b=(0.18, 0.17, 1.01), identified_load_kg=0.1)
    assert drag_for_load(with_bar, 0.1).identified_b == pytest.approx(with_bar.identified_b)
    assert drag_for_load(with_bar, 0.0).identified_b[0] == pytest.approx(0.18 * 0.6 / 0.5)
    assert drag_for_load(drag_for_load(with_bar, 0.3), 0.1).identified_b == pytest.approx(with_bar.identified_b)


def test_the_adaptive_preset_starts_b_at_the_configured_bar_the_paper_at_the_identified_model() -> None:
    from test_core_controller import PRESETS

    payload = PayloadGeometry(bar_mass_kg=0.244)
    share = 0.122
    assert PRESETS["adaptive"].drag_for_load and not PRESETS["paper"].drag_for_load
    assert not PRESETS["pid"].drag_for_load
    ctrl = FormationController(PRESETS["adaptive"], (BEBOP, BEBOP), payload)
    b0 = ctrl.initial_state().vehicles[0].compensator.theta[1]
    assert b0 == pytest.approx(0.21 * 0.5 / (0.5 + share))
    paper = FormationController(PRESETS["paper"], (BEBOP, BEBOP), payload)
    assert paper.initial_state().vehicles[0].compensator.theta[1] == pytest.approx(0.21)
