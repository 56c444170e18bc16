"""The Compensator protocol: both implementations conform, and the controller chooses by params only."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from groundstation.core.adaptive import AdaptiveCompensator, AdaptiveState
from groundstation.core.compensator import Compensator, CompensatorInput, CompensatorOutput, DelayedSample
from groundstation.core.controller import FormationController
from groundstation.core.params import (
    CompensatorKind,
    ControllerParams,
    DelayCompensation,
    ParameterBounds,
    PayloadGeometry,
    VehicleModel,
)
from groundstation.core.pid import PID_INTEGRAL_NAMES, PidCompensator, PidState

IMPLEMENTATIONS = [(AdaptiveCompensator, AdaptiveState), (PidCompensator, PidState)]
VEHICLE = VehicleModel(identified_a=(0.3, 0.4, 0.5), identified_b=(0.2, 0.1, 1.0))


def _sample(dt_s: float = 0.01, delayed: DelayedSample | None = None) -> CompensatorInput:
    return CompensatorInput(
        x_ddot_ref_m_s2=np.array([0.5, -0.2, 0.1]),
        x_dot_m_s=np.array([0.3, 0.1, -0.2]),
        v_m_s=np.array([0.2, -0.4, 0.05]),
        t_s=1.0,
        dt_s=dt_s,
        saturated_axes=(False, False, False),
        last_w=np.zeros(3),
        delayed=delayed,
    )


@pytest.mark.parametrize(("cls", "state_type"), IMPLEMENTATIONS)
def test_implementation_conforms_to_the_protocol(cls: type, state_type: type) -> None:
    comp = cls(ControllerParams(bias_terms=True, kappa_theta=(1e-3,) * 9), VEHICLE, 0)
    assert isinstance(comp, Compensator)
    # the same method signatures as the protocol (names and parameters)
    for name in ("initial_state", "model", "step"):
        proto = list(inspect.signature(getattr(Compensator, name)).parameters)
        impl = list(inspect.signature(getattr(cls, name)).parameters)
        assert impl == proto, name
    state = comp.initial_state()
    assert isinstance(state, state_type)
    a, b, c = comp.model(state)
    assert a.shape == b.shape == c.shape == (3,)
    out = comp.step(state, _sample())
    assert isinstance(out, CompensatorOutput) and isinstance(out.state, state_type)
    assert out.w.shape == (3,) and np.isfinite(out.w).all()
    assert out.theta.shape == (len(comp.theta_names),)
    assert isinstance(comp.delayed_regressors, bool)
    # pure: the input state is not changed, and the same call gives the same result
    again = comp.step(state, _sample())
    assert np.array_equal(again.w, out.w) and np.array_equal(again.theta, out.theta)
    # nothing integrates with dt = 0
    held = comp.step(state, _sample(dt_s=0.0)).state
    for before, after in zip(comp.model(state), comp.model(held)):
        assert np.array_equal(before, after)
    for f in dataclasses.fields(held):
        if isinstance(getattr(held, f.name), np.ndarray):
            assert np.array_equal(getattr(held, f.name), getattr(state, f.name)), f.name


def test_adaptive_model_and_names() -> None:
    p = ControllerParams(bias_terms=True, kappa_theta=(1e-3,) * 9)
    comp = AdaptiveCompensator(p, VEHICLE, 0)
    state = comp.initial_state()
    assert comp.theta_names == p.theta_names and not comp.delayed_regressors
    assert np.array_equal(state.theta, [0.3, 0.2, 0.4, 0.1, 0.5, 1.0, 0.0, 0.0, 0.0])
    biased = AdaptiveState(theta=state.theta + np.r_[np.zeros(6), 1.0, 2.0, 3.0], theta_nominal=state.theta_nominal)
    a, b, c = comp.model(biased)
    assert np.array_equal(a, [0.3, 0.4, 0.5]) and np.array_equal(b, [0.2, 0.1, 1.0]) and np.array_equal(c, [1, 2, 3])
    out = comp.step(state, _sample())
    assert out.regressor is not None and out.regressor.shape == (3, 9)
    assert not np.array_equal(out.state.theta, state.theta)  # eq. (19) adapted


def test_adaptive_delayed_regressors_adapt_only_on_the_due_sample() -> None:
    dc = DelayCompensation(enabled=True, delayed_adaptation=True)
    comp = AdaptiveCompensator(ControllerParams(delay_compensation=dc), VEHICLE, 0)
    assert comp.delayed_regressors
    state = comp.initial_state()
    assert comp.step(state, _sample()).state is state  # nothing due: held
    g = np.zeros((3, 6))
    g[0, 1] = 1.0  # only b1 sees the delayed error
    due = DelayedSample(regressor=g, velocity_error_m_s=np.array([2.0, 0.0, 0.0]), saturated_axes=(False,) * 3)
    new = comp.step(state, _sample(delayed=due)).state.theta
    expected = state.theta.copy()
    expected[1] += 0.01 * 1e-4 * 2.0  # dt kappa_b1 G^T v
    np.testing.assert_allclose(new, expected, rtol=0, atol=1e-15)


def test_pid_model_is_fixed_and_names() -> None:
    comp = PidCompensator(ControllerParams(compensator=CompensatorKind.PID), VEHICLE, 0)
    state = comp.initial_state()
    out = comp.step(state, _sample())
    assert comp.theta_names[-3:] == PID_INTEGRAL_NAMES and not comp.delayed_regressors
    assert out.regressor is None
    for s in (state, out.state):
        a, b, c = comp.model(s)
        assert np.array_equal(a, VEHICLE.identified_a) and np.array_equal(b, VEHICLE.identified_b) and not c.any()
    assert np.array_equal(out.theta[:6], [0.3, 0.2, 0.4, 0.1, 0.5, 1.0])


@pytest.mark.parametrize(
    ("kind", "cls"), [(CompensatorKind.ADAPTIVE, AdaptiveCompensator), (CompensatorKind.PID, PidCompensator)]
)
def test_controller_builds_the_configured_compensator(kind: CompensatorKind, cls: type) -> None:
    ctrl = FormationController(ControllerParams(compensator=kind), (VEHICLE, VehicleModel()), PayloadGeometry())
    comps = ctrl._compensators
    assert all(type(c) is cls for c in comps)
    state = ctrl.initial_state()
    assert all(isinstance(vs.compensator, type(comps[0].initial_state())) for vs in state.vehicles)


def test_projection_box_checked_per_vehicle() -> None:
    p = ControllerParams(parameter_bounds=ParameterBounds.PROJECTION, theta_min=(0.0,) * 6, theta_max=(1.0,) * 6)
    bad = dataclasses.replace(VEHICLE, identified_b=(0.2, 0.1, 1.5))
    with pytest.raises(ValueError, match=r"theta_min/theta_max: vehicle 1 initial b3=1.5 is outside \[0.0, 1.0\]"):
        FormationController(p, (VEHICLE, bad), PayloadGeometry())
    # the PID baseline adapts nothing: its nominal model may lie outside the box
    FormationController(dataclasses.replace(p, compensator=CompensatorKind.PID), (VEHICLE, bad), PayloadGeometry())
