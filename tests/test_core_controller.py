"""FormationController: purity, input checks, output limits, closed loop on the ideal plant, cost."""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from references import paper_circle
from references import vehicle_states as _states

from groundstation.core.adaptive import AdaptiveState, body_to_world
from groundstation.core.controller import ControllerState, ControlOutput, FormationController, VehicleControllerState
from groundstation.core.formation import positions_from_formation
from groundstation.core.geometry import tilt_from_roll_pitch
from groundstation.core.params import (
    AccelerationReference,
    CompensatorKind,
    ControllerParams,
    PayloadGeometry,
    TiltLimit,
    VehicleModel,
)
from groundstation.core.pid import PidState
from groundstation.core.types import AutopilotKind, NonFiniteInputError, PayloadReference

PRESETS_FILE = Path(__file__).resolve().parents[1] / "configs" / "controllers.yaml"
GEOM = PayloadGeometry()


def _build(cls: type, node: dict) -> object:
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for key, value in node.items():
        hint = hints[key]
        args = typing.get_args(hint)
        if typing.get_origin(hint) is types.UnionType and type(None) in args:  # X | None
            hint = next(a for a in args if a is not type(None))
        if dataclasses.is_dataclass(hint):
            kwargs[key] = _build(hint, value)
        elif isinstance(hint, type) and issubclass(hint, enum.Enum):
            kwargs[key] = hint(value)
        elif typing.get_origin(hint) is tuple:
            kwargs[key] = tuple(float(v) for v in value)
        else:
            kwargs[key] = value
    return cls(**kwargs)


PRESETS: dict[str, ControllerParams] = {
    name: typing.cast(ControllerParams, _build(ControllerParams, node))
    for name, node in yaml.safe_load(PRESETS_FILE.read_text())["presets"].items()
}


def _vehicles(
    kind: AutopilotKind = AutopilotKind.CLIMB_RATE, yaw_deg: float = 0.0
) -> tuple[VehicleModel, VehicleModel]:
    v = VehicleModel(autopilot=kind, yaw_deg=yaw_deg)
    return v, v


def _hover_ref(t: float = 0.0) -> PayloadReference:
    return PayloadReference(t_s=t, pos_m=np.array([0.0, 0.0, 0.6]), vel_m_s=np.zeros(3), acc_m_s2=np.zeros(3))


def _circle_ref(t: float, r: float = 1.0, period: float = 9.0, z0: float = 0.55) -> PayloadReference:
    """Paper eq. (27) circle, with all derivatives."""
    return paper_circle(t, r, period, z0)


def _simulate(
    ctrl: FormationController,
    ref_fn,
    duration: float,
    dt: float = 0.01,
    x0: np.ndarray | None = None,
    a_true: np.ndarray | None = None,
    b_true: np.ndarray | None = None,
    substeps: int = 5,
):
    """Ideal plant of eq. (15) per vehicle (w = R_psi u = A x_dd + B x_d), yaw = commanded yaw."""
    a_true = np.array(ctrl.vehicles[0].identified_a) if a_true is None else a_true
    b_true = np.array(ctrl.vehicles[0].identified_b) if b_true is None else b_true
    if x0 is None:
        x1, x2 = positions_from_formation(ctrl.formation_reference(ref_fn(0.0)).q_des)
        x0 = np.concatenate((x1, x2))
    x, xd = x0.copy(), np.zeros(6)
    state = ctrl.initial_state()
    log = []
    for k in range(int(round(duration / dt))):
        t = k * dt
        yaws = (ctrl.vehicles[0].yaw_rad, ctrl.vehicles[1].yaw_rad)
        out = ctrl.step(_states(t, x, xd, yaws), ref_fn(t), state)
        state = out.state
        log.append((t, out, x.copy()))
        for i in range(2):
            w = body_to_world(out.commands[i].u_normalized, ctrl.vehicles[i].yaw_rad)
            sl = slice(3 * i, 3 * i + 3)
            h = dt / substeps
            for _ in range(substeps):
                xdd = (w - b_true * xd[sl]) / a_true
                x[sl] = x[sl] + h * xd[sl]
                xd[sl] = xd[sl] + h * xdd
    return log, state


def _ideal_plant(params: ControllerParams) -> ControllerParams:
    """The preset as it must be configured for the delay-free ideal plant of ``_simulate``: a
    preset's delay compensation describes the delays of the real loop (latency, attitude lag,
    velocity-estimation lag), and this plant has none (tests/test_core_predictor.py flies the
    predictor against a plant with them)."""
    if not params.delay_compensation.enabled:
        return params
    return dataclasses.replace(
        params,
        delay_compensation=dataclasses.replace(
            params.delay_compensation, latency_s=0.0, horizon_s=0.0, attitude_tau_s=0.0, velocity_lag_s=0.0
        ),
    )


def _theta(vs: VehicleControllerState) -> np.ndarray:
    assert isinstance(vs.compensator, AdaptiveState)
    return vs.compensator.theta


def _pid(vs: VehicleControllerState) -> PidState:
    assert isinstance(vs.compensator, PidState)
    return vs.compensator


def _snapshot(state: ControllerState) -> list[np.ndarray]:
    out = [state.accel_filter.value]
    for vs in state.vehicles:
        c = vs.compensator
        mem = [c.theta, c.theta_nominal] if isinstance(c, AdaptiveState) else [c.integral, c.derivative.value]
        out += [*mem, vs.last_w, np.array([vs.hover_thrust])]
    return [a.copy() for a in out]


@pytest.mark.parametrize("preset", ["paper", "adaptive", "pid"])
@pytest.mark.parametrize("kind", list(AutopilotKind))
def test_deterministic_and_pure(preset: str, kind: AutopilotKind) -> None:
    ctrl = FormationController(PRESETS[preset], _vehicles(kind), GEOM)
    rng = np.random.default_rng(3)
    inputs = [
        (
            _states(0.01 * k, np.array([-0.7, 0, 1.4, 0.7, 0, 1.4]) + rng.normal(0, 0.1, 6), rng.normal(0, 0.3, 6)),
            _circle_ref(0.01 * k),
        )
        for k in range(50)
    ]

    def run() -> list[ControlOutput]:
        state = ctrl.initial_state()
        outs = []
        for vs, ref in inputs:
            before = _snapshot(state)
            out = ctrl.step(vs, ref, state)
            for a, b in zip(before, _snapshot(state)):
                assert np.array_equal(a, b)  # the input state is never mutated
            outs.append(out)
            state = out.state
        return outs

    a, b = run(), run()
    for oa, ob in zip(a, b):
        for ca, cb in zip(oa.commands, ob.commands):
            assert (ca.roll_rad, ca.pitch_rad, ca.yaw_rad, ca.climb_rate_m_s, ca.thrust) == (
                cb.roll_rad,
                cb.pitch_rad,
                cb.yaw_rad,
                cb.climb_rate_m_s,
                cb.thrust,
            )
        assert np.array_equal(oa.telemetry.theta[0], ob.telemetry.theta[0])


@pytest.mark.parametrize(
    ("where", "message"),
    [
        ("v0pos", "vehicles[0].pos_m is not finite"),
        ("v1vel", "vehicles[1].vel_m_s is not finite"),
        ("v1t", "vehicles[1].t_s is not finite"),
        ("v0yaw", "vehicles[0].yaw_rad is not finite"),
        ("refacc", "reference.acc_m_s2 is not finite"),
        ("refsnap", "reference.snap_m_s4 is not finite"),
        ("refyawrate", "reference.yaw_rate_rad_s is not finite"),
        ("lift", "lift_offset_m is not finite"),
    ],
)
def test_non_finite_inputs_are_rejected_by_name(where: str, message: str) -> None:
    ctrl = FormationController(PRESETS["adaptive"], _vehicles(), GEOM)
    x = np.array([-0.725, 0, 1.4, 0.725, 0, 1.4])
    vs = list(_states(0.0, x, np.zeros(6)))
    ref = _hover_ref()
    kwargs: dict[str, float] = {}
    nan = float("nan")
    if where == "v0pos":
        vs[0] = dataclasses.replace(vs[0], pos_m=np.array([0.0, nan, 1.0]))
    elif where == "v1vel":
        vs[1] = dataclasses.replace(vs[1], vel_m_s=np.array([0.0, 0.0, math.inf]))
    elif where == "v1t":
        vs[1] = dataclasses.replace(vs[1], t_s=nan)
    elif where == "v0yaw":
        vs[0] = dataclasses.replace(vs[0], yaw_rad=nan)
    elif where == "refacc":
        ref = dataclasses.replace(ref, acc_m_s2=np.array([nan, 0.0, 0.0]))
    elif where == "refsnap":
        ref = dataclasses.replace(ref, snap_m_s4=np.array([0.0, 0.0, -math.inf]))
    elif where == "refyawrate":
        ref = dataclasses.replace(ref, yaw_rate_rad_s=nan)
    elif where == "lift":
        kwargs["lift_offset_m"] = math.inf
    with pytest.raises(NonFiniteInputError) as err:
        ctrl.step((vs[0], vs[1]), ref, ctrl.initial_state(), **kwargs)
    assert str(err.value) == message
    assert isinstance(err.value, ValueError)


coord = st.floats(-5, 5)
vel = st.floats(-10, 10)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(coord, min_size=6, max_size=6),
    st.lists(vel, min_size=6, max_size=6),
    st.sampled_from(sorted(PRESETS)),
    st.sampled_from(list(AutopilotKind)),
    st.floats(-math.pi, math.pi),
    st.booleans(),
    st.floats(-3, 3),
)
def test_commands_always_finite_and_in_range(
    xs: list[float], vs: list[float], preset: str, kind: AutopilotKind, yaw: float, coincide: bool, acc: float
) -> None:
    ctrl = FormationController(PRESETS[preset], _vehicles(kind, math.degrees(yaw)), GEOM)
    x = np.array(xs)
    if coincide:  # singular formations: vehicles at one point, or stacked vertically
        x[3:5] = x[0:2]
        if acc > 0:
            x[5] = x[2]
    ref = dataclasses.replace(
        _circle_ref(1.0), acc_m_s2=np.array([acc, -acc, 0.5 * acc]), yaw_rad=yaw, pitch_rad=0.3, yaw_rate_rad_s=acc
    )
    state = ctrl.initial_state()
    for k in range(3):
        out = ctrl.step(_states(0.02 * k, x, np.array(vs), (yaw, -yaw)), ref, state)
        state = out.state
        for c, m in zip(out.commands, ctrl.vehicles):
            assert all(math.isfinite(v) for v in (c.roll_rad, c.pitch_rad, c.yaw_rad, *c.u_normalized))
            if PRESETS[preset].tilt_limit is TiltLimit.COMBINED:
                assert tilt_from_roll_pitch(c.roll_rad, c.pitch_rad) <= m.max_tilt_rad + 1e-12
            else:  # the paper's per-axis limits
                assert max(abs(c.roll_rad), abs(c.pitch_rad)) <= m.max_tilt_rad + 1e-12
            assert np.all(np.abs(c.u_normalized) <= 1.0 + 1e-12)
            if kind is AutopilotKind.THRUST:
                assert c.thrust is not None and m.min_thrust <= c.thrust <= m.max_thrust
            else:
                assert c.climb_rate_m_s is not None and abs(c.climb_rate_m_s) <= m.max_climb_rate_m_s
        for th in out.telemetry.theta:
            assert th.shape == (len(out.telemetry.theta_names),)


def test_hover_converges_from_offset() -> None:
    ctrl = FormationController(PRESETS["paper"], _vehicles(), GEOM)
    x0 = np.array([-0.5, 0.3, 1.0, 0.6, -0.2, 1.6])
    log, _ = _simulate(ctrl, _hover_ref, 12.0, x0=x0)
    tel = log[-1][1].telemetry
    np.testing.assert_allclose(tel.q_tilde, 0.0, atol=1e-3)
    np.testing.assert_allclose(tel.payload_estimate_pos_m, [0.0, 0.0, 0.6], atol=1e-3)


@pytest.mark.parametrize("preset", ["paper", "adaptive", "pid"])
@pytest.mark.parametrize("yaw_deg", [0.0, 60.0])
def test_circle_tracking_on_the_ideal_plant(preset: str, yaw_deg: float) -> None:
    """Paper eq. (27), T = 9 s, on the model eq. (15) itself: the formation tracks within a few mm.

    For the PID the structure is checked with the paper's gains (kp = kappa_D, kappa_1 of the
    paper): the preset's searched gains (bench/tune_pid.py) suit the delayed loop of the paper's
    set-up, and on this delay-free plant their velocity-error dynamics are underdamped
    (kp = 0.1: ~8 cm here), which says nothing about the structure."""
    params = _ideal_plant(PRESETS[preset])
    if params.compensator is CompensatorKind.PID:
        params = dataclasses.replace(
            params, kappa_1=PRESETS["paper"].kappa_1, pid=dataclasses.replace(params.pid, kp=PRESETS["paper"].kappa_d)
        )
    ctrl = FormationController(params, _vehicles(yaw_deg=yaw_deg), GEOM)
    log, _ = _simulate(ctrl, _circle_ref, 15.0)
    errs = [np.abs(out.telemetry.q_tilde).max() for t, out, _ in log if t > 5.0]
    assert max(errs) < 0.01


def test_adaptive_preset_recovers_from_misidentification() -> None:
    """Task-2-like: true A, B 20 % off the identified ones. The adapted estimate moves towards them
    and the formation error after adaptation is smaller than with the same preset's parameters
    frozen (kappa_Theta = 0). (The preset's gains are tuned for the delayed loop of the paper's
    set-up, so on this delay-free plant the paper's high gains track better still: that
    comparison belongs to the simulation, docs/tuning.md.)"""
    a_true = 1.2 * np.array(VehicleModel().identified_a)
    b_true = 0.8 * np.array(VehicleModel().identified_b)
    adaptive = _ideal_plant(PRESETS["adaptive"])
    frozen = dataclasses.replace(adaptive, kappa_theta=tuple(0.0 for _ in adaptive.kappa_theta))
    results = {}
    for name, params in (("frozen", frozen), ("adaptive", adaptive)):
        ctrl = FormationController(params, _vehicles(), GEOM)
        log, state = _simulate(ctrl, lambda t: _circle_ref(t, period=6.0), 40.0, a_true=a_true, b_true=b_true)
        results[name] = (max(np.abs(out.telemetry.q_tilde[:3]).max() for t, out, _ in log if t > 30.0), state)
    assert results["adaptive"][0] <= 0.7 * results["frozen"][0]
    th = _theta(results["adaptive"][1].vehicles[0])
    assert th[0] > VehicleModel().identified_a[0]  # a1 grew towards the true 1.2 a1
    assert th[1] < VehicleModel().identified_b[0]  # b1 fell towards the true 0.8 b1


def test_duplicate_timestamp_integrates_nothing() -> None:
    ctrl = FormationController(PRESETS["adaptive"], _vehicles(AutopilotKind.THRUST), GEOM)
    x = np.array([-0.5, 0.0, 1.2, 0.7, 0.1, 1.5])
    state = ctrl.initial_state()
    out1 = ctrl.step(_states(1.0, x, np.ones(6)), _circle_ref(1.0), state)
    out2 = ctrl.step(_states(1.01, x, np.ones(6)), _circle_ref(1.01), out1.state)
    assert out2.telemetry.dt_s == pytest.approx(0.01)
    out3 = ctrl.step(_states(1.01, x, np.ones(6)), _circle_ref(1.01), out2.state)
    assert out3.telemetry.dt_s == 0.0
    for a, b in zip(out2.state.vehicles, out3.state.vehicles):
        assert np.array_equal(_theta(a), _theta(b)) and a.hover_thrust == b.hover_thrust
    # an older timestamp or a long gap integrates nothing either
    out4 = ctrl.step(_states(1.005, x, np.ones(6)), _circle_ref(1.005), out3.state)
    assert out4.telemetry.dt_s == 0.0 and out4.state.t_s == 1.01  # the clock does not go back
    out5 = ctrl.step(_states(1.02, x, np.ones(6)), _circle_ref(1.02), out4.state)
    assert out5.telemetry.dt_s == pytest.approx(0.01)
    out6 = ctrl.step(_states(9.0, x, np.ones(6)), _circle_ref(9.0), out5.state)
    assert out6.telemetry.dt_s == 0.0


def test_telemetry_names_and_shapes() -> None:
    for preset, kind, n in (
        ("paper", AutopilotKind.CLIMB_RATE, 6),
        ("adaptive", AutopilotKind.CLIMB_RATE, 11),  # + the disturbance observer's d1, d2
        ("pid", AutopilotKind.CLIMB_RATE, 9),
        ("adaptive", AutopilotKind.THRUST, 12),
    ):
        ctrl = FormationController(PRESETS[preset], _vehicles(kind), GEOM)
        out = ctrl.step(
            _states(0.0, np.array([-0.7, 0, 1.4, 0.7, 0, 1.4]), np.zeros(6)), _hover_ref(), ctrl.initial_state()
        )
        tel = out.telemetry
        assert len(tel.theta_names) == n and tel.theta[0].shape == (n,)
        if preset == "adaptive":
            i = tel.theta_names.index("d1")
            assert tel.theta_names[i : i + 2] == ("d1", "d2") and list(tel.theta[0][i : i + 2]) == [0.0, 0.0]
        if kind is AutopilotKind.THRUST:
            assert tel.theta_names[-1] == "hover_thrust" and tel.theta[0][-1] == 0.5
            assert tel.hover_thrust == (0.5, 0.5)
        for arr in (tel.q, tel.q_des, tel.q_des_dot, tel.q_ref_dot, tel.x_ref_dot, tel.x_ddot_ref, tel.velocity_error):
            assert arr.shape == (6,)
        assert tel.payload_estimate_pos_m.shape == (3,)


def test_lift_offset_moves_the_formation_reference() -> None:
    ctrl = FormationController(PRESETS["adaptive"], _vehicles(), GEOM)
    x = np.array([-0.7, 0, 1.4, 0.7, 0, 1.4])
    s = ctrl.initial_state()
    a = ctrl.step(_states(0.0, x, np.zeros(6)), _hover_ref(), s).telemetry
    b = ctrl.step(_states(0.0, x, np.zeros(6)), _hover_ref(), s, lift_offset_m=-0.8, lift_offset_rate_m_s=0.1).telemetry
    np.testing.assert_allclose(b.q_des - a.q_des, [0, 0, -0.8, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(b.q_des_dot - a.q_des_dot, [0, 0, 0.1, 0, 0, 0], atol=1e-12)


def test_pid_anti_windup_in_controller() -> None:
    """Vehicles held far from the reference for 30 s: the integral stays within its limit.

    With kp = kappa_D of the paper, so that the held error saturates the horizontal commands (the
    searched kp = 0.1 of the preset never saturates a static error: kp kappa_1 + the integral
    limit < 1) and the conditional-integration path is exercised."""
    p = dataclasses.replace(PRESETS["pid"], pid=dataclasses.replace(PRESETS["pid"].pid, kp=PRESETS["paper"].kappa_d))
    ctrl = FormationController(p, _vehicles(), GEOM)
    x = np.array([-3.0, -3.0, 0.5, -1.6, -3.0, 0.5])
    state = ctrl.initial_state()
    out = None
    for k in range(3000):
        out = ctrl.step(_states(0.01 * k, x, np.zeros(6)), _hover_ref(0.01 * k), state)
        state = out.state
    assert out is not None
    for vs in state.vehicles:
        assert np.all(np.abs(np.array(p.pid.ki) * _pid(vs).integral) <= np.array(p.pid.integral_limit) + 1e-12)
    # horizontal commands saturated the whole time and pushed the same way: conditional integration held x, y
    assert out.telemetry.saturated == (True, True)
    assert np.all(_pid(state.vehicles[0]).integral[:2] == 0.0)


def test_projection_bounds_hold_in_closed_loop_with_noise() -> None:
    p = PRESETS["adaptive"]
    ctrl = FormationController(
        dataclasses.replace(p, kappa_theta=tuple(20 * k for k in p.kappa_theta)), _vehicles(), GEOM
    )
    rng = np.random.default_rng(5)
    state = ctrl.initial_state()
    for k in range(1500):
        x = np.array([-0.7, 0, 1.4, 0.7, 0, 1.4]) + rng.normal(0, 0.2, 6)
        out = ctrl.step(_states(0.01 * k, x, rng.normal(0, 1.0, 6)), _circle_ref(0.01 * k, period=4.0), state)
        state = out.state
        for vs in state.vehicles:
            assert np.all(_theta(vs) >= np.array(p.theta_min)) and np.all(_theta(vs) <= np.array(p.theta_max))


def test_filtered_difference_option_approximates_analytic() -> None:
    base = PRESETS["paper"]
    fd = dataclasses.replace(
        base, acceleration_reference=AccelerationReference.FILTERED_DIFFERENCE, acceleration_filter_tau_s=0.02
    )
    log_a, _ = _simulate(FormationController(base, _vehicles(), GEOM), _circle_ref, 8.0, dt=0.005)
    log_f, _ = _simulate(FormationController(fd, _vehicles(), GEOM), _circle_ref, 8.0, dt=0.005)
    a = np.array([out.telemetry.x_ddot_ref for t, out, _ in log_a if t > 4.0])
    f = np.array([out.telemetry.x_ddot_ref for t, out, _ in log_f if t > 4.0])
    assert float(np.abs(a - f).max()) < 0.1 * float(np.abs(a).max())


def test_constructor_rejects_initial_theta_outside_an_absolute_projection_box() -> None:
    p = dataclasses.replace(PRESETS["adaptive"], reference_limits=None)  # a box in absolute numbers
    with pytest.raises(ValueError, match="theta_min/theta_max: vehicle 0 initial a1"):
        FormationController(p, (VehicleModel(identified_a=(5.0, 0.4, 0.25)), VehicleModel()), GEOM)


def test_a_scale_free_box_widens_to_the_initial_model() -> None:
    p = PRESETS["adaptive"]
    ctrl = FormationController(p, (VehicleModel(identified_a=(0.2, 0.4, 0.25)), VehicleModel()), GEOM)
    lo, hi = ctrl.vehicle_params[0].theta_min, ctrl.vehicle_params[0].theta_max
    assert lo[0] == 0.2 and hi[0] == p.theta_max[0]  # only the side that excluded it moves
    assert ctrl.vehicle_params[1].theta_min == p.theta_min  # the other vehicle keeps the box
    state = ctrl.initial_state()
    theta = state.vehicles[0].compensator
    assert isinstance(theta, AdaptiveState) and theta.theta[0] == 0.2


def test_pid_compensator_kind() -> None:
    assert PRESETS["pid"].compensator is CompensatorKind.PID


def test_hold_adaptation_freezes_all_integrators() -> None:
    for preset, kind in (("adaptive", AutopilotKind.THRUST), ("pid", AutopilotKind.THRUST)):
        ctrl = FormationController(PRESETS[preset], _vehicles(kind), GEOM)
        x = np.array([-0.7, 0.0, 0.0, 0.7, 0.0, 0.0])  # on the floor, reference above
        state = ctrl.initial_state()
        for k in range(200):
            out = ctrl.step(_states(0.01 * k, x, np.zeros(6)), _circle_ref(0.01 * k), state, hold_adaptation=True)
            state = out.state
        init = ctrl.initial_state()
        for a, b in zip(state.vehicles, init.vehicles):
            assert a.hover_thrust == b.hover_thrust
            if preset == "pid":
                assert np.all(_pid(a).integral == 0.0)
            else:
                assert np.array_equal(_theta(a), _theta(b))


@pytest.mark.parametrize("kind", list(AutopilotKind))
def test_tilt_is_rotated_into_the_body_frame_by_the_right_yaw(kind: AutopilotKind) -> None:
    """Eqs. (11)/(16): ``u = R_psi^{-1} w``. A climb-rate (Bebop-like) autopilot tilts in its current
    body heading, so ``psi`` is the MEASURED yaw; a thrust (PX4) attitude setpoint's roll and pitch
    are in the frame of the setpoint's own yaw, so there ``psi`` is the COMMANDED yaw."""
    commanded, measured = math.radians(10.0), 1.1
    ctrl = FormationController(PRESETS["paper"], _vehicles(kind, math.degrees(commanded)), GEOM)
    x1, x2 = positions_from_formation(ctrl.formation_reference(_hover_ref()).q_des)
    x = np.concatenate((x1, x2)) + np.array([0.03, -0.02, 0.01, -0.01, 0.02, 0.0])
    xd = np.array([0.02, 0.03, 0.0, -0.01, 0.02, 0.01])
    out = ctrl.step(_states(0.0, x, xd, (measured, measured)), _hover_ref(), ctrl.initial_state())
    psi = measured if kind is AutopilotKind.CLIMB_RATE else commanded
    other = commanded if kind is AutopilotKind.CLIMB_RATE else measured
    max_tilt = ctrl.vehicles[0].max_tilt_rad
    for i in range(2):
        assert out.telemetry.w is not None
        wx, wy = out.telemetry.w[i][:2]
        assert not out.telemetry.saturated[i] and abs(wx) > 0.01 and abs(wy) > 0.01
        cmd = out.commands[i]
        # u_theta = c w_x + s w_y -> pitch, u_phi = s w_x - c w_y -> roll (adaptive.world_to_body)
        assert cmd.pitch_rad == pytest.approx(max_tilt * (math.cos(psi) * wx + math.sin(psi) * wy), abs=1e-12)
        assert cmd.roll_rad == pytest.approx(max_tilt * (math.sin(psi) * wx - math.cos(psi) * wy), abs=1e-12)
        wrong = max_tilt * (math.cos(other) * wx + math.sin(other) * wy)
        assert abs(cmd.pitch_rad - wrong) > 1e-3  # the test tells the two yaws apart
        assert cmd.yaw_rad == pytest.approx(commanded)


@pytest.mark.parametrize("preset", ["paper", "adaptive", "pid"])
@pytest.mark.parametrize("kind", list(AutopilotKind))
def test_every_record_the_step_builds_has_all_its_fields(
    preset: str, kind: AutopilotKind, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``types.record`` skips the dataclass ``__init__`` (speed): each call must give exactly the
    class's fields, and only for classes without validation (``__post_init__``)."""
    import importlib

    from groundstation.core import types as core_types

    built: list[str] = []

    def checked(cls: type, fields: dict) -> object:
        names = {f.name for f in dataclasses.fields(cls)}
        assert set(fields) == names, (cls.__name__, names ^ set(fields))
        assert not hasattr(cls, "__post_init__"), cls.__name__
        built.append(cls.__name__)
        return core_types.record(cls, fields)

    for name in ("adaptive", "command_mapping", "controller", "kinematic", "predictor", "shaping"):
        module = importlib.import_module(f"groundstation.core.{name}")
        if hasattr(module, "record"):
            monkeypatch.setattr(module, "record", checked)
    ctrl = FormationController(PRESETS[preset], _vehicles(kind), GEOM)
    state = ctrl.initial_state()
    for k in range(20):
        x, xd = np.array([-0.7, 0, 1.4, 0.7, 0, 1.4]), np.full(6, 0.1)
        out = ctrl.step(_states(0.01 * k, x, xd), _circle_ref(0.01 * k), state)
        state = out.state
    assert built  # the step does build its records this way


# --- the low-passed second feedback on alpha_F (line_yaw_low_band) ------------------------------


def test_line_yaw_band_is_a_first_order_lowpass_of_the_wrapped_held_error() -> None:
    from groundstation.core.controller import _line_yaw_band

    band = (0.5, 0.6, 0.3)  # gain [1/s], tau [s], limit [rad]
    alpha_des = 0.1
    alpha = 0.1 - 0.05  # alpha lags 0.05 rad
    rate, y = _line_yaw_band(alpha_des, alpha, 0.0, 0.02, band)
    assert y == pytest.approx(0.02 / 0.62 * 0.05)
    assert rate == pytest.approx(0.5 * y)
    # converges to the error; dt 0 holds it
    for _ in range(2000):
        rate, y = _line_yaw_band(alpha_des, alpha, y, 0.02, band)
    assert y == pytest.approx(0.05, rel=1e-6)
    assert _line_yaw_band(alpha_des, alpha, 0.01, 0.0, band)[1] == 0.01
    # on the circle, and held within the limit
    alpha = 0.1 - 2 * math.pi + 0.02  # the same angle as 0.12: the error is -0.02, not 2 pi
    assert _line_yaw_band(alpha_des, alpha, 0.0, 1e9, band)[1] == pytest.approx(-0.02)
    alpha = 0.1 + 1.0
    assert _line_yaw_band(alpha_des, alpha, 0.0, 1e9, band)[1] == pytest.approx(-0.3)


def test_line_yaw_band_off_in_the_paper_and_pid_presets_on_in_adaptive() -> None:
    assert PRESETS["paper"].line_yaw_low_band.gain_1_s == 0.0
    assert PRESETS["pid"].line_yaw_low_band.gain_1_s == 0.0
    assert PRESETS["adaptive"].line_yaw_low_band.gain_1_s > 0.0
    with pytest.raises(ValueError, match="gain_1_s"):
        ControllerParams(line_yaw_low_band=dataclasses.replace(PRESETS["adaptive"].line_yaw_low_band, gain_1_s=-1.0))


def test_origin_share_is_the_papers_vehicle_1_in_paper_and_pid_the_midpoint_in_adaptive() -> None:
    assert PRESETS["paper"].origin_share == 0.0
    assert PRESETS["pid"].origin_share == 0.0
    assert PRESETS["adaptive"].origin_share == 0.5
    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(ValueError, match="origin_share"):
            ControllerParams(origin_share=bad)


def test_line_yaw_band_turns_the_line_towards_its_plan_and_remembers_the_filter() -> None:
    params = PRESETS["adaptive"]
    off = dataclasses.replace(params, line_yaw_low_band=dataclasses.replace(params.line_yaw_low_band, gain_1_s=0.0))
    # the vehicles hold the bar's place, its line turned 0.1 rad clockwise from the plan (yaw 0)
    half = 0.5 * GEOM.bar_length_m
    c, s = math.cos(-0.1), math.sin(-0.1)
    x = [-half * c, -half * s, 0.6 + GEOM.cable_length_m, half * c, half * s, 0.6 + GEOM.cable_length_m]
    outs = {}
    for name, p in (("on", params), ("off", off)):
        ctrl = FormationController(p, _vehicles(), GEOM)
        state = ctrl.initial_state()
        for k in range(50):
            out = ctrl.step(_states(0.02 * k, x), _hover_ref(0.02 * k), state)
            state = out.state
        outs[name] = out
    assert outs["off"].state.line_yaw_filter == 0.0
    y = outs["on"].state.line_yaw_filter
    assert 0.0 < y < 0.1  # following the error, low-passed
    # vehicle 2 (at +x) is sent counter-clockwise (+y) faster than without the band, vehicle 1
    # (at -x) clockwise: the line turns about the point eq. (3) feeds back (origin_share: the
    # midpoint), which the band leaves alone (eq. (5))
    assert params.origin_share == 0.5
    dv = outs["on"].telemetry.x_ref_dot - outs["off"].telemetry.x_ref_dot
    assert dv[4] > 0.005 and dv[1] < -0.005
    assert np.abs(0.5 * (dv[:3] + dv[3:])).max() < 1e-3
