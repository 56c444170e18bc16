"""Adaptive compensator eqs. (16)-(19) and the Lyapunov property of eqs. (20)-(25)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.core.adaptive import (
    adapt,
    body_to_world,
    initial_theta,
    lyapunov,
    regressor,
    virtual_command,
    world_to_body,
)
from groundstation.core.geometry import rot_zyx
from groundstation.core.params import (
    AdaptationTimeBase,
    ControllerParams,
    ParameterBounds,
    VehicleModel,
)

A_TRUE = np.array([0.39, 0.40, 0.25])
B_TRUE = np.array([0.21, 0.20, 1.01])
C_TRUE = np.array([0.05, -0.03, 0.12])


def test_regressor_eq18() -> None:
    g = regressor(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]))
    np.testing.assert_array_equal(g, [[1, 4, 0, 0, 0, 0], [0, 0, 2, 5, 0, 0], [0, 0, 0, 0, 3, 6]])
    gb = regressor(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), bias_terms=True)
    assert gb.shape == (3, 9)
    np.testing.assert_array_equal(gb[:, 6:], np.eye(3))
    theta = np.array([0.39, 0.21, 0.40, 0.20, 0.25, 1.01])
    # G Theta = A x_ddot_ref + B x_dot (eq. (16) with the compact form eq. (17))
    np.testing.assert_allclose(g @ theta, A_TRUE * [1, 2, 3] + B_TRUE * [4, 5, 6])
    np.testing.assert_allclose(
        virtual_command(theta, g, np.array([1.0, 0, -1]), np.array([2.7, 2.7, 3.0])),
        A_TRUE * [1, 2, 3] + B_TRUE * [4, 5, 6] + [2.7, 0, -3.0],
    )


@settings(max_examples=50, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-1, 1), st.floats(-1, 1))
def test_yaw_mapping_is_self_inverse_and_matches_small_angle_model(yaw: float, wx: float, wy: float) -> None:
    w = np.array([wx, wy, 0.3])
    u = world_to_body(w, yaw)
    np.testing.assert_allclose(body_to_world(u, yaw), w, atol=1e-12)
    # eq. (14): [x_dd, y_dd] ~ [[c, s], [s, -c]] [theta, phi]
    c, s = math.cos(yaw), math.sin(yaw)
    np.testing.assert_allclose([c * u[0] + s * u[1], s * u[0] - c * u[1]], [wx, wy], atol=1e-12)
    # and the real ZYX attitude with roll = k u_phi, pitch = k u_theta tilts thrust along w
    k = 1e-4
    n = rot_zyx(k * u[1], k * u[0], yaw)[:, 2]
    np.testing.assert_allclose(n[:2] / k, [wx, wy], atol=1e-3)


def test_initial_theta_from_identified_model() -> None:
    v = VehicleModel()
    np.testing.assert_allclose(initial_theta(v, ControllerParams()), [0.39, 0.21, 0.40, 0.20, 0.25, 1.01])
    p9 = ControllerParams(bias_terms=True, kappa_theta=(0.1,) * 9)
    np.testing.assert_allclose(initial_theta(v, p9), [0.39, 0.21, 0.40, 0.20, 0.25, 1.01, 0, 0, 0])
    p = ControllerParams(theta_initial=(1.0,) * 6)
    np.testing.assert_allclose(initial_theta(v, p), np.ones(6))


def _reference(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity reference and its derivative (rich excitation)."""
    xr = np.array([math.sin(1.1 * t) + 0.3 * math.sin(3.1 * t), math.cos(0.7 * t), 0.5 * math.sin(1.9 * t)])
    ar = np.array(
        [1.1 * math.cos(1.1 * t) + 0.93 * math.cos(3.1 * t), -0.7 * math.sin(0.7 * t), 0.95 * math.cos(1.9 * t)]
    )
    return xr, ar


@pytest.mark.parametrize("bias", [False, True])
def test_lyapunov_eq20_never_increases_with_ideal_plant(bias: bool) -> None:
    """Ideal plant eq. (15), u = A x_dd + B x_d (+ c): V of eq. (20) is non-increasing (eq. (25))."""
    n = 9 if bias else 6
    kappa = np.array([0.5, 0.3, 0.5, 0.3, 0.8, 0.6] + ([0.7, 0.7, 0.7] if bias else []))
    params = ControllerParams(kappa_theta=tuple(kappa), bias_terms=bias)
    kd = np.array([2.7, 2.7, 3.0])
    theta_true = np.array(
        [A_TRUE[0], B_TRUE[0], A_TRUE[1], B_TRUE[1], A_TRUE[2], B_TRUE[2]] + (list(C_TRUE) if bias else [])
    )
    c_true = C_TRUE if bias else np.zeros(3)

    def deriv(t: float, s: np.ndarray) -> np.ndarray:
        x_dot, theta = s[:3], s[3:]
        xr, ar = _reference(t)
        v = xr - x_dot  # eq. (13)
        g = regressor(ar, x_dot, bias)
        w = virtual_command(theta, g, v, kd)  # eq. (17)
        x_ddot = (w - B_TRUE * x_dot - c_true) / A_TRUE  # plant eq. (15)
        theta_dot = adapt(theta, g, v, 1.0, params, theta) - theta  # eq. (19) rate
        return np.concatenate((x_ddot, theta_dot))

    theta0 = theta_true * np.array([1.3, 0.6, 0.75, 1.4, 1.25, 0.8] + ([0, 0, 0] if bias else []))
    s = np.concatenate((np.array([0.5, -0.4, 0.3]), theta0))
    dt, t = 1e-3, 0.0
    vs = []
    for _ in range(int(20.0 / dt)):
        v = _reference(t)[0] - s[:3]
        vs.append(lyapunov(v, s[3:] - theta_true, A_TRUE, kappa))
        k1 = deriv(t, s)
        k2 = deriv(t + dt / 2, s + dt / 2 * k1)
        k3 = deriv(t + dt / 2, s + dt / 2 * k2)
        k4 = deriv(t + dt, s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
    vv = np.array(vs)
    assert np.all(np.diff(vv) <= 1e-10 * vv[0]), float(np.diff(vv).max())
    assert vv[-1] < 0.5 * vv[0]
    assert len(s) == 3 + n


def test_lyapunov_with_discrete_adaptation_small_dt() -> None:
    """The shipped discrete update (right rectangle, dt from timestamps) keeps eq. (20) non-increasing
    within integration tolerance."""
    kappa = np.array([0.5, 0.3, 0.5, 0.3, 0.8, 0.6])
    params = ControllerParams(kappa_theta=tuple(kappa))
    kd = np.array([2.7, 2.7, 3.0])
    theta_true = np.array([0.39, 0.21, 0.40, 0.20, 0.25, 1.01])
    theta = theta_true * np.array([1.3, 0.6, 0.75, 1.4, 1.25, 0.8])
    x_dot = np.array([0.5, -0.4, 0.3])
    dt, t = 2e-4, 0.0
    vs = []
    for _ in range(int(10.0 / dt)):
        xr, ar = _reference(t)
        v = xr - x_dot
        vs.append(lyapunov(v, theta - theta_true, A_TRUE, kappa))
        g = regressor(ar, x_dot)
        theta = adapt(theta, g, v, dt, params, theta)
        w = virtual_command(theta, g, v, kd)
        x_dot = x_dot + dt * (w - B_TRUE * x_dot) / A_TRUE
        t += dt
    vv = np.array(vs)
    assert float(np.diff(vv).max()) <= 1e-5 * vv[0]
    assert vv[-1] < 0.5 * vv[0]


def test_time_base_per_second_and_per_sample() -> None:
    g = regressor(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0]))
    v = np.array([0.1, 0.0, 0.0])
    theta = np.zeros(6)
    ps = ControllerParams(kappa_theta=(1.0,) * 6)
    pn = ControllerParams(kappa_theta=(1.0,) * 6, adaptation_time_base=AdaptationTimeBase.PER_SAMPLE)
    assert math.isclose(adapt(theta, g, v, 0.02, ps, theta)[0], 0.1 * 0.02)
    assert math.isclose(adapt(theta, g, v, 0.02, pn, theta)[0], 0.1)
    assert math.isclose(adapt(theta, g, v, 0.5, pn, theta)[0], 0.1)
    # no new sample: nothing moves
    assert np.array_equal(adapt(theta, g, v, 0.0, pn, theta), theta)
    assert np.array_equal(adapt(theta, g, v, -0.1, ps, theta), theta)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    st.lists(st.floats(-5, 5), min_size=3, max_size=3),
)
def test_projection_keeps_parameters_in_bounds(xdd: list[float], xd: list[float], v: list[float]) -> None:
    lo = (0.1, 0.02, 0.1, 0.02, 0.1, 0.3, -0.3, -0.3, -0.5)
    hi = (1.2, 1.0, 1.2, 1.0, 1.2, 2.0, 0.3, 0.3, 0.5)
    p = ControllerParams(
        kappa_theta=(10.0,) * 9,
        bias_terms=True,
        parameter_bounds=ParameterBounds.PROJECTION,
        theta_min=lo,
        theta_max=hi,
    )
    theta = np.array([0.39, 0.21, 0.40, 0.20, 0.25, 1.01, 0, 0, 0])
    g = regressor(np.array(xdd), np.array(xd), True)
    for _ in range(20):
        theta = adapt(theta, g, np.array(v), 0.05, p, theta)
        assert np.all(theta >= np.array(lo)) and np.all(theta <= np.array(hi))


def test_sigma_modification_leaks_to_nominal() -> None:
    p = ControllerParams(kappa_theta=(1.0,) * 6, parameter_bounds=ParameterBounds.SIGMA, sigma_per_s=0.5)
    nominal = np.array([0.39, 0.21, 0.40, 0.20, 0.25, 1.01])
    theta = nominal + 1.0
    g = regressor(np.zeros(3), np.zeros(3))
    for _ in range(100):
        theta = adapt(theta, g, np.zeros(3), 0.01, p, nominal)
    np.testing.assert_allclose(theta - nominal, math.exp(-0.5), rtol=1e-12)


def test_frozen_axes_hold_their_parameters() -> None:
    p = ControllerParams(kappa_theta=(1.0,) * 9, bias_terms=True)
    theta = np.zeros(9)
    g = regressor(np.ones(3), np.ones(3), True)
    new = adapt(theta, g, np.ones(3), 0.1, p, theta, frozen_axes=(True, False, True))
    assert np.all(new[[0, 1, 6, 4, 5, 8]] == 0.0)
    assert np.all(new[[2, 3, 7]] > 0.0)


def test_paper_gains_barely_move_parameters() -> None:
    """docs/design.md section 7: with the published per-second gains, Theta moves ~1e-4 per second."""
    p = ControllerParams()
    theta = initial_theta(VehicleModel(), p)
    g = regressor(np.array([1.0, 1.0, 0.5]), np.array([1.0, 1.0, 0.3]))
    v = np.array([0.1, 0.1, 0.05])
    new = theta
    for _ in range(100):  # one second at 100 Hz
        new = adapt(new, g, v, 0.01, p, theta)
    assert float(np.abs(new - theta).max()) < 1e-3
