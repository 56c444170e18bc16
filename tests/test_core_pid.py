"""PID baseline: fixed nominal compensator + PID on the velocity error, anti-windup."""

from __future__ import annotations

import numpy as np

from groundstation.core.params import PidGains
from groundstation.core.pid import PidState, pid_command

A = np.array([0.39, 0.40, 0.25])
B = np.array([0.21, 0.20, 1.01])


def test_proportional_and_feedforward_terms() -> None:
    gains = PidGains(kp=(2.0, 3.0, 4.0), ki=(0.0, 0.0, 0.0), kd=(0.0, 0.0, 0.0))
    v = np.array([0.1, -0.2, 0.3])
    xdd = np.array([1.0, 2.0, 3.0])
    xd = np.array([0.5, 0.5, 0.5])
    w, _ = pid_command(PidState.initial(), v, xdd, xd, 0.0, 0.0, A, B, gains)
    np.testing.assert_allclose(w, A * xdd + B * xd + np.array([2.0, 3.0, 4.0]) * v)


def test_integral_is_position_offset_and_clamped() -> None:
    gains = PidGains(kp=(0.0,) * 3, ki=(1.0, 2.0, 0.5), kd=(0.0,) * 3, integral_limit=(0.3, 0.3, 0.5))
    st = PidState.initial()
    v = np.array([0.1, 0.1, -0.1])
    w = np.zeros(3)
    for k in range(1, 11):
        w, st = pid_command(st, v, np.zeros(3), np.zeros(3), 0.01 * k, 0.01, A, B, gains)
    np.testing.assert_allclose(st.integral, v * 0.1)  # int v dt over 0.1 s
    for k in range(11, 2000):
        w, st = pid_command(st, v, np.zeros(3), np.zeros(3), 0.01 * k, 0.01, A, B, gains)
    ki = np.array(gains.ki)
    np.testing.assert_allclose(np.abs(ki * st.integral), gains.integral_limit)
    assert np.all(np.abs(w) <= np.array(gains.integral_limit) + 1e-12)


def test_conditional_integration_while_saturated() -> None:
    gains = PidGains(kp=(1.0,) * 3, ki=(1.0,) * 3, kd=(0.0,) * 3, integral_limit=(10.0,) * 3)
    st = PidState(integral=np.array([0.2, 0.2, 0.2]), derivative=PidState.initial().derivative)
    v = np.array([0.5, -0.5, 0.5])
    prev_w = np.array([2.0, 2.0, 2.0])  # saturated positive on x and y, z not saturated
    _, st2 = pid_command(
        st, v, np.zeros(3), np.zeros(3), 1.0, 0.1, A, B, gains, saturated_axes=(True, True, False), previous_w=prev_w
    )
    assert st2.integral[0] == 0.2  # pushes further into saturation: held
    assert np.isclose(st2.integral[1], 0.2 - 0.05)  # unwinds: allowed
    assert np.isclose(st2.integral[2], 0.2 + 0.05)  # not saturated: integrates


def test_derivative_is_filtered_rate_of_v() -> None:
    gains = PidGains(kp=(0.0,) * 3, ki=(0.0,) * 3, kd=(1.0, 1.0, 1.0), derivative_tau_s=0.02)
    st = PidState.initial()
    w = np.zeros(3)
    for k in range(500):
        t = 0.01 * k
        w, st = pid_command(st, np.array([0.5 * t, -t, 0.0]), np.zeros(3), np.zeros(3), t, 0.01, A, B, gains)
    np.testing.assert_allclose(w, [0.5, -1.0, 0.0], atol=1e-9)


def test_parameters_are_fixed() -> None:
    """The baseline never adapts A, B: the same inputs give the same feed-forward forever."""
    gains = PidGains(kp=(0.0,) * 3, ki=(0.0,) * 3, kd=(0.0,) * 3)
    st = PidState.initial()
    outs = []
    for k in range(100):
        w, st = pid_command(st, np.array([0.3, 0.3, 0.3]), np.ones(3), np.ones(3), 0.01 * k, 0.01, A, B, gains)
        outs.append(w)
    np.testing.assert_allclose(outs[0], outs[-1])
    np.testing.assert_allclose(outs[0], A + B)
