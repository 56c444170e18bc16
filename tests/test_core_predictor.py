"""Delay compensation (``groundstation.core.predictor``): reference preview, command history,
state prediction against a brute-force integration of the same model, and the closed loop on a
plant with latency and attitude lag (where the paper's gain limit-cycles without prediction)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from references import paper_circle

from groundstation.core.adaptive import AdaptiveState, body_to_world
from groundstation.core.controller import FormationController
from groundstation.core.formation import positions_from_formation
from groundstation.core.params import ControllerParams, DelayCompensation, PayloadGeometry, VehicleModel
from groundstation.core.predictor import (
    ATTITUDE_FIT_BAND_RAD_S,
    CommandHistory,
    advance_reference,
    attitude_delay_and_lag,
    lag_taus,
    predict,
    push_command,
)
from groundstation.core.types import PayloadReference, VehicleState

TAUS = lag_taus(0.15)


def _poly_ref(t: float) -> PayloadReference:
    """Quartic position, quadratic angles: the Taylor preview is exact for these."""
    c = np.array([[0.3, -0.2, 0.5], [0.1, 0.4, -0.3], [0.05, -0.1, 0.2], [0.02, 0.03, -0.01], [0.004, -0.002, 0.001]])
    pos = c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3 + c[4] * t**4
    vel = c[1] + 2 * c[2] * t + 3 * c[3] * t**2 + 4 * c[4] * t**3
    acc = 2 * c[2] + 6 * c[3] * t + 12 * c[4] * t**2
    jerk = 6 * c[3] + 24 * c[4] * t
    snap = 24 * c[4]
    return PayloadReference(
        t_s=t,
        pos_m=pos,
        vel_m_s=vel,
        acc_m_s2=acc,
        jerk_m_s3=jerk,
        snap_m_s4=snap,
        yaw_rad=0.2 + 0.3 * t + 0.05 * t * t,
        yaw_rate_rad_s=0.3 + 0.1 * t,
        yaw_acc_rad_s2=0.1,
        pitch_rad=-0.1 + 0.02 * t - 0.01 * t * t,
        pitch_rate_rad_s=0.02 - 0.02 * t,
        pitch_acc_rad_s2=-0.02,
    )


@pytest.mark.parametrize("h", [0.0, 0.05, 0.2, 1.0])
def test_advance_reference_is_exact_for_polynomials(h: float) -> None:
    got, want = advance_reference(_poly_ref(1.3), h), _poly_ref(1.3 + h)
    assert got.t_s == pytest.approx(want.t_s)
    for name in ("pos_m", "vel_m_s", "acc_m_s2", "jerk_m_s3", "snap_m_s4"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), atol=1e-12)
    for name in ("yaw_rad", "yaw_rate_rad_s", "yaw_acc_rad_s2", "pitch_rad", "pitch_rate_rad_s", "pitch_acc_rad_s2"):
        assert getattr(got, name) == pytest.approx(getattr(want, name), abs=1e-12)


def test_push_command_keeps_what_the_next_prediction_needs() -> None:
    h = CommandHistory()
    for k in range(20):
        h = push_command(h, 0.033 * k, np.full(6, float(k)), TAUS, keep_s=0.1)
    # entries newer than t - keep, plus the newest older one (in force at the window start)
    assert h.t_s[0] <= 0.033 * 19 - 0.1 < h.t_s[1]
    assert h.w.shape == h.y.shape == (len(h), 6)
    assert all(b > a for a, b in zip(h.t_s, h.t_s[1:]))
    # a repeated time replaces the last command
    h2 = push_command(h, h.t_s[-1], np.full(6, -1.0), TAUS, keep_s=0.1)
    assert len(h2) == len(h) and h2.w[-1, 0] == -1.0 and h2.t_s == h.t_s


def test_push_command_propagates_the_attitude_lag_exactly() -> None:
    h = push_command(CommandHistory(), 0.0, np.zeros(6), TAUS, keep_s=1.0)
    h = push_command(h, 0.1, np.ones(6), TAUS, keep_s=1.0)
    h = push_command(h, 0.3, np.ones(6), TAUS, keep_s=1.0)
    # from 0.1 to 0.3 the lag moves from 0 towards 1 (x, y); z has no lag and equals its command
    assert h.y[2, 0] == pytest.approx(1.0 - math.exp(-0.2 / 0.15))
    assert h.y[2, 2] == 1.0 and h.y[1, 2] == 1.0


def test_predict_without_history_returns_the_measurement() -> None:
    x, v = predict(
        CommandHistory(),
        1.0,
        np.arange(6.0),
        np.ones(6),
        np.full(6, 0.4),
        np.full(6, 0.2),
        np.zeros(6),
        latency_s=0.05,
        horizon_s=0.1,
        velocity_lag_s=0.025,
        taus=TAUS,
    )
    np.testing.assert_array_equal(x, np.arange(6.0))
    np.testing.assert_array_equal(v, np.ones(6))


def test_predict_in_steady_state_is_constant_velocity() -> None:
    a, b, c = np.full(6, 0.4), np.full(6, 0.2), np.full(6, 0.05)
    w = np.array([0.25, -0.15, 0.3, 0.1, 0.0, -0.2])
    v_ss = (w - c) / b
    h = CommandHistory()
    for k in range(30):
        h = push_command(h, 0.033 * k, w, TAUS, keep_s=1.0)
    t = 0.033 * 29
    x, v = predict(h, t, np.zeros(6), v_ss, a, b, c, latency_s=0.05, horizon_s=0.12, velocity_lag_s=0.025, taus=TAUS)
    np.testing.assert_allclose(v, v_ss, atol=1e-9)
    np.testing.assert_allclose(x, v_ss * 0.12, atol=1e-9)


def _brute_force(times, ws, t0, pos, vel, a, b, c, latency, horizon, vlag, tau, dt=1e-5):
    """Fine explicit integration of the same model (lag state started settled on the first command)."""
    y = ws[0].copy()
    x, v = pos.copy(), vel.copy()
    lagged = np.array([tau > 0, tau > 0, False] * 2)
    s = times[0] + latency
    s0, s_end = t0 - vlag, t0 + horizon
    while s < s_end - 1e-12:
        k = max(i for i in range(len(times)) if times[i] + latency <= s + 1e-12)
        w = ws[k]
        y = np.where(lagged, y + dt * (w - y) / tau, w)
        if s >= s0 - 1e-12:
            acc = (y - b * v - c) / a
            if s >= t0 - 1e-12:
                x = x + dt * v + 0.5 * dt * dt * acc
            v = v + dt * acc
        s += dt
    return x, v


def test_predict_matches_a_brute_force_integration_of_the_model() -> None:
    rng = np.random.default_rng(7)
    times = [0.033 * k + 0.004 * rng.random() for k in range(25)]
    ws = [rng.uniform(-1, 1, 6) for _ in times]
    h = CommandHistory()
    for t, w in zip(times, ws):
        h = push_command(h, t, w, TAUS, keep_s=5.0)  # keep everything: the brute force starts at the first
    a = np.array([0.39, 0.40, 0.25, 0.45, 0.41, 0.3])
    b = np.array([0.21, 0.20, 1.01, 0.25, 0.0, 0.9])  # b = 0 exercises the drag-free branch
    c = np.array([0.01, -0.02, 0.03, 0.0, 0.0, -0.01])
    pos, vel = rng.normal(0, 1, 6), rng.normal(0, 0.5, 6)
    t0 = times[-1] + 0.01
    for horizon, vlag in ((0.1, 0.025), (0.2, 0.0), (0.03, 0.025)):
        got = predict(h, t0, pos, vel, a, b, c, latency_s=0.05, horizon_s=horizon, velocity_lag_s=vlag, taus=TAUS)
        want = _brute_force(times, ws, t0, pos, vel, a, b, c, 0.05, horizon, vlag, 0.15)
        np.testing.assert_allclose(got[0], want[0], atol=1e-5)
        np.testing.assert_allclose(got[1], want[1], atol=1e-4)


# --- the second-order attitude response as a delay plus a lag ---------------------------------


def _band_error(tau: float, zeta: float, delay: float, lag: float) -> float:
    """Summed squared complex error of ``exp(-delay s) / (1 + lag s)`` against the second-order
    response over the fit band."""
    wn = 2.0 * zeta / tau
    s = 1j * np.linspace(*ATTITUDE_FIT_BAND_RAD_S, 500)
    second = 1.0 / (1.0 + 2.0 * zeta * s / wn + (s / wn) ** 2)
    return float(np.sum(np.abs(np.exp(-delay * s) / (1.0 + lag * s) - second) ** 2))


@pytest.mark.parametrize("tau, zeta", [(0.147, 0.7), (0.16, 0.72), (0.21, 0.75), (0.25, 0.8), (0.09, 0.7), (0.15, 1.2)])
def test_attitude_delay_and_lag_fits_the_second_order_response(tau: float, zeta: float) -> None:
    delay, lag = attitude_delay_and_lag(tau, zeta)
    assert delay > 0.0 and lag >= 0.0
    assert delay + lag == pytest.approx(tau)  # the low-frequency lag 2 zeta / omega_n is kept
    fitted, first_order = _band_error(tau, zeta, delay, lag), _band_error(tau, zeta, 0.0, tau)
    assert fitted < 0.25 * first_order
    # the best delay on the grid: its neighbours fit no better
    for step in (-tau / 400, tau / 400):
        if 0.0 <= delay + step <= tau:
            assert fitted <= _band_error(tau, zeta, delay + step, lag - step) + 1e-12


def test_attitude_delay_and_lag_the_bebop_like_vehicle_and_the_limits() -> None:
    delay, lag = attitude_delay_and_lag(0.147, 0.7)  # omega_n 9.5 rad/s
    assert delay == pytest.approx(0.105, abs=0.003) and lag == pytest.approx(0.042, abs=0.003)
    # a better damped response is more lag and less delay
    assert attitude_delay_and_lag(0.15, 1.5)[0] < attitude_delay_and_lag(0.15, 0.7)[0]
    assert attitude_delay_and_lag(0.15, None) == (0.0, 0.15)  # no damping ratio: the first-order lag
    assert attitude_delay_and_lag(0.0, 0.7) == (0.0, 0.0)
    for bad in ((-0.1, 0.7), (math.nan, 0.7), (0.15, 0.0), (0.15, -1.0), (0.15, math.inf)):
        with pytest.raises(ValueError, match="attitude"):
            attitude_delay_and_lag(*bad)


def test_axis_delays_act_as_a_longer_latency_on_their_axes() -> None:
    rng = np.random.default_rng(3)
    times = [0.033 * k for k in range(25)]
    h = CommandHistory()
    for t in times:
        h = push_command(h, t, rng.uniform(-1, 1, 6), TAUS, keep_s=5.0)
    a, b, c = np.full(6, 0.4), np.full(6, 0.2), np.zeros(6)
    pos, vel = rng.normal(0, 1, 6), rng.normal(0, 0.5, 6)
    t0 = times[-1] + 0.01
    kw = dict(horizon_s=0.1, velocity_lag_s=0.025, taus=TAUS)
    delays = np.array([0.1, 0.1, 0.0, 0.08, 0.08, 0.0])
    got = predict(h, t0, pos, vel, a, b, c, latency_s=0.05, axis_delays_s=delays, **kw)
    for i, d in enumerate(delays):
        want = predict(h, t0, pos, vel, a, b, c, latency_s=0.05 + d, **kw)
        assert got[0][i] == pytest.approx(want[0][i], abs=1e-12) and got[1][i] == pytest.approx(want[1][i], abs=1e-12)
    # zero delays: the prediction without them, bit for bit
    same = predict(h, t0, pos, vel, a, b, c, latency_s=0.05, axis_delays_s=np.zeros(6), **kw)
    plain = predict(h, t0, pos, vel, a, b, c, latency_s=0.05, **kw)
    np.testing.assert_array_equal(same[0], plain[0])
    np.testing.assert_array_equal(same[1], plain[1])


def test_the_delay_plus_lag_predicts_a_second_order_vehicle_better() -> None:
    """A vehicle whose attitude follows a second-order response (omega_n 9.5 rad/s, zeta 0.7),
    commanded at 30 Hz with tilts at 1.3, 2.9 and 4.7 rad/s (the outer loops' band, where a closed
    loop's commands are): predicted 0.1 s ahead, the delay-plus-lag model of
    :func:`attitude_delay_and_lag` misses its velocity by a quarter of what the first-order lag
    misses (measured 0.0028 against 0.0119 m/s RMS)."""
    wn, zeta, latency, a, b = 9.5, 0.7, 0.05, 0.39, 0.21
    tau = 2 * zeta / wn
    delay, lag = attitude_delay_and_lag(tau, zeta)
    dt, n_cmd = 1e-4, 150
    cmd_t = [k / 30.0 for k in range(n_cmd)]
    tt = np.array(cmd_t)
    cmds = 0.3 * np.sin(1.3 * tt) + 0.3 * np.sin(2.9 * tt + 1.0) + 0.3 * np.sin(4.7 * tt + 2.0)
    # the plant, finely integrated: y'' = wn^2 (w(t - L) - y) - 2 zeta wn y', a x'' + b x' = y
    steps = int((cmd_t[-1] + 0.5) / dt)
    y = yd = x = xd = 0.0
    xs, vs = np.zeros(steps), np.zeros(steps)
    k = 0
    for n in range(steps):
        t = n * dt
        while k + 1 < n_cmd and cmd_t[k + 1] + latency <= t:
            k += 1
        w = cmds[k] if t >= cmd_t[0] + latency else 0.0
        ydd = wn * wn * (w - y) - 2 * zeta * wn * yd
        yd += dt * ydd
        y += dt * yd
        xdd = (y - b * xd) / a
        xd += dt * xdd
        x += dt * xd
        xs[n], vs[n] = x, xd
    errs = {"first order": [], "delay + lag": []}
    for split, name in (((0.0, tau), "first order"), ((delay, lag), "delay + lag")):
        taus = np.array([split[1], 0.0, 0.0, 0.0, 0.0, 0.0])
        h = CommandHistory()
        for j in range(n_cmd - 3):
            h = push_command(h, cmd_t[j], [cmds[j], 0, 0, 0, 0, 0], taus, keep_s=1.0)
            if j < 60:  # let both settle on the history first
                continue
            t0 = cmd_t[j] + 0.005
            n0, n1 = int(round(t0 / dt)), int(round((t0 + 0.1) / dt))
            _, v = predict(
                h,
                t0,
                [xs[n0], 0, 0, 0, 0, 0],
                [vs[n0], 0, 0, 0, 0, 0],
                [a] * 6,
                [b] * 6,
                [0.0] * 6,
                latency_s=latency,
                horizon_s=0.1,
                velocity_lag_s=0.0,
                taus=taus,
                axis_delays_s=[split[0], 0, 0, 0, 0, 0],
            )
            errs[name].append(v[0] - vs[n1])
    rms = {name: float(np.sqrt(np.mean(np.square(e)))) for name, e in errs.items()}
    print(f"\nvelocity prediction error 0.1 s ahead, RMS: {rms}")
    assert rms["delay + lag"] < 0.5 * rms["first order"]


# --- closed loop on a plant with the latency and the lag the predictor models ------------------

GEOM = PayloadGeometry()


def _circle_ref(t: float, period: float = 9.0) -> PayloadReference:
    return paper_circle(t, period_s=period)


def _delayed_plant_run(
    params: ControllerParams,
    latency: float = 0.05,
    duration: float = 20.0,
    wn: float = 9.5,
    zeta: float = 0.7,
    velocity_lag: float = 0.025,
    b_scale: float = 1.0,
    with_state: bool = False,
):
    """Eq. (15) per vehicle behind a command latency and a second-order attitude response (x, y;
    the predictor models it as a first-order lag), the velocity measured ``velocity_lag`` late,
    control at 30 Hz. Returns the largest payload-estimate error after 8 s [m]."""
    v = VehicleModel()
    ctrl = FormationController(params, (v, v), GEOM)
    a = np.array(v.identified_a * 2)
    b = np.array(v.identified_b * 2) * b_scale
    x1, x2 = positions_from_formation(ctrl.formation_reference(_circle_ref(0.0)).q_des)
    x, xd = np.concatenate((x1, x2)), np.zeros(6)
    y, yd = np.zeros(6), np.zeros(6)
    dt_ctrl, h = 1.0 / 30.0, 0.001
    n_lag = int(round(velocity_lag / h))
    past_v = [xd.copy()] * (n_lag + 1)
    pending: list[tuple[float, np.ndarray]] = []
    w_act = np.zeros(6)
    state = ctrl.initial_state()
    errs = []
    lagged = np.array([True, True, False] * 2)
    for k in range(int(duration / dt_ctrl)):
        t = k * dt_ctrl
        vm = past_v[0]
        vs = (VehicleState(t, x[:3].copy(), vm[:3].copy()), VehicleState(t, x[3:].copy(), vm[3:].copy()))
        out = ctrl.step(vs, _circle_ref(t), state)
        state = out.state
        w = np.concatenate([body_to_world(c.u_normalized, 0.0) for c in out.commands])
        pending.append((t + latency, w))
        if t > 8.0:
            errs.append(np.abs(out.telemetry.payload_estimate_pos_m - _circle_ref(t).pos_m).max())
        for j in range(int(round(dt_ctrl / h))):
            s = t + j * h
            while pending and pending[0][0] <= s + 1e-12:
                w_act = pending.pop(0)[1]
            ydd = wn * wn * (w_act - y) - 2 * zeta * wn * yd
            yd = np.where(lagged, yd + h * ydd, 0.0)
            y = np.where(lagged, y + h * yd, w_act)
            acc = (y - b * xd) / a
            x = x + h * xd
            xd = xd + h * acc
            past_v = past_v[1:] + [xd.copy()]
        if with_state:
            assert len(state.pending_regressors) <= 5  # ~horizon / period + 1, never accumulates
    if with_state:
        return float(np.max(errs)), state
    return float(np.max(errs))


def test_prediction_removes_the_limit_cycle_of_the_paper_gain() -> None:
    """kappa_D = 2.7 (the paper) behind 50 ms, a ~0.15 s attitude response and a 25 ms velocity lag
    has no phase margin left; the predictor (first-order model of the attitude response, so not a
    perfect model) restores tracking of the circle."""
    paper = ControllerParams()
    pred = dataclasses.replace(
        paper,
        delay_compensation=DelayCompensation(
            enabled=True, latency_s=0.05, horizon_s=0.1, attitude_tau_s=0.15, velocity_lag_s=0.025
        ),
    )
    err_plain = _delayed_plant_run(paper)
    err_pred = _delayed_plant_run(pred)
    print(f"\nlargest error after 8 s: paper {err_plain:.3f} m, with prediction {err_pred:.3f} m")
    assert err_pred < 0.05
    assert err_pred < 0.5 * err_plain


@pytest.mark.parametrize("delayed", [False, True])
def test_adaptation_with_prediction_moves_b_towards_the_truth(delayed: bool) -> None:
    """Drag term 30 % below the identified one (as a heavier payload share does): with the
    predictor, eq. (19) on the predicted signals and the delayed-regressor pairing both move b1
    down from the identified value, and the pending queue stays bounded."""
    base = ControllerParams(
        kappa_1=(3.0, 3.0, 3.0, 0.5, 2.0, 0.5),
        kappa_d=(0.8, 0.8, 3.0),
        bias_terms=True,
        kappa_theta=(0.05, 0.3, 0.05, 0.3, 0.1, 0.1, 0.4, 0.4, 0.0),
        delay_compensation=DelayCompensation(enabled=True, horizon_s=0.1, delayed_adaptation=delayed),
    )
    err, state = _delayed_plant_run(base, b_scale=0.7, duration=30.0, with_state=True)
    assert isinstance(state.vehicles[0].compensator, AdaptiveState)
    b1 = state.vehicles[0].compensator.theta[1]
    assert b1 < 0.95 * VehicleModel().identified_b[0]
    assert err < 0.05
    assert (len(state.pending_regressors) > 0) is delayed


def test_controller_state_carries_the_history_only_when_enabled() -> None:
    v = VehicleModel()
    paper = ControllerParams()
    pred = dataclasses.replace(paper, delay_compensation=DelayCompensation(enabled=True))

    def states(t: float) -> tuple[VehicleState, VehicleState]:
        return (
            VehicleState(t, np.array([-0.7, 0.0, 1.3]), np.zeros(3)),
            VehicleState(t, np.array([0.7, 0.0, 1.3]), np.zeros(3)),
        )

    for params, enabled in ((paper, False), (pred, True)):
        ctrl = FormationController(params, (v, v), GEOM)
        out = ctrl.step(states(0.0), _circle_ref(0.0), ctrl.initial_state())
        assert len(out.state.history) == (1 if enabled else 0)
        assert out.telemetry.predicted_pos_m is None  # first step: nothing sent yet to predict from
        out = ctrl.step(states(0.033), _circle_ref(0.033), out.state)
        assert (out.telemetry.predicted_pos_m is not None) is enabled
        assert len(out.state.history) == (2 if enabled else 0)


def test_delay_compensation_validation() -> None:
    with pytest.raises(ValueError, match="horizon_s"):
        DelayCompensation(horizon_s=-0.1)
    with pytest.raises(ValueError, match="latency_s"):
        DelayCompensation(latency_s=2.0)
    with pytest.raises(ValueError, match="delayed_adaptation"):
        DelayCompensation(delayed_adaptation=1)  # type: ignore[arg-type]  # a wrong type on purpose


def test_predict_bias_terms_enter_the_model() -> None:
    """``a x'' + b x' + c = y`` with a constant command: only the bias differs between the axes.

    Axis 0: a = 0.5, b = 0 (no damping), c = 0.1, w = 0.3: x'' = (w - c) / a = 0.4 m/s^2, so after
    h = 0.1 s from rest v = 0.04 m/s and x = 0.5 * 0.4 * 0.01 = 0.002 m. Axis 1: the same with
    c = 0: x'' = 0.6, v = 0.06, x = 0.003. Axis 2: c = -0.1: x'' = 0.8, v = 0.08, x = 0.004.
    Axis 3: a = 0.5, b = 0.2 (lambda = b / a = 0.4), c = 0.1: v = 0.4 (1 - e^{-0.04}) / 0.4
    = 1 - e^{-0.04}, x = 0.4 (0.1 - (1 - e^{-0.04}) / 0.4) / 0.4.
    """
    w = np.array([0.3, 0.3, 0.3, 0.3, 0.0, 0.0])
    history = push_command(CommandHistory(), 0.0, w, np.zeros(6), keep_s=1.0)
    a = np.full(6, 0.5)
    b = np.array([0.0, 0.0, 0.0, 0.2, 0.0, 0.0])
    c = np.array([0.1, 0.0, -0.1, 0.1, 0.0, 0.0])
    x, v = predict(
        history,
        0.0,
        np.zeros(6),
        np.zeros(6),
        a,
        b,
        c,
        latency_s=0.0,
        horizon_s=0.1,
        velocity_lag_s=0.0,
        taus=np.zeros(6),
    )
    e = 1.0 - math.exp(-0.04)
    np.testing.assert_allclose(v, [0.04, 0.06, 0.08, e, 0.0, 0.0], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(x, [0.002, 0.003, 0.004, 0.4 * (0.1 - e / 0.4) / 0.4, 0.0, 0.0], rtol=1e-9, atol=1e-15)


def test_controller_predicts_with_the_adapted_bias_terms() -> None:
    """Delay compensation with bias terms: two states that differ only in vehicle 0's adapted
    ``c`` predict velocities that differ by the bias response of eq. (15) over the prediction span:
    ``dv = -(c / a) (1 - e^{-lambda T}) / lambda`` (``lambda = b / a``, ``T`` = velocity lag +
    horizon), and positions by ``dx = dv(t) E(h) - (c / a) (h - E(h)) / lambda`` with
    ``E(h) = (1 - e^{-lambda h}) / lambda`` (the position moves from the measurement time on)."""
    dc = DelayCompensation(enabled=True, latency_s=0.05, horizon_s=0.1, attitude_tau_s=0.15, velocity_lag_s=0.025)
    params = ControllerParams(bias_terms=True, kappa_theta=(0.0,) * 9, delay_compensation=dc)
    ctrl = FormationController(params, (VehicleModel(), VehicleModel()), PayloadGeometry())
    ref = PayloadReference(t_s=0.0, pos_m=np.array([0.0, 0.0, 0.6]), vel_m_s=np.zeros(3), acc_m_s2=np.zeros(3))
    x1, x2 = positions_from_formation(ctrl.formation_reference(ref).q_des)

    def states(t: float) -> tuple[VehicleState, VehicleState]:
        return (VehicleState(t, x1 + 0.02, np.full(3, 0.05), 0.0), VehicleState(t, x2 - 0.01, np.full(3, -0.03), 0.0))

    state = ctrl.step(states(0.0), ref, ctrl.initial_state()).state  # now there is a command history
    bias = np.array([0.1, -0.2, 0.3])
    vs0 = state.vehicles[0]
    assert isinstance(vs0.compensator, AdaptiveState)
    theta_b = vs0.compensator.theta + np.r_[np.zeros(6), bias]
    biased = dataclasses.replace(
        state,
        vehicles=(
            dataclasses.replace(vs0, compensator=AdaptiveState(theta_b, vs0.compensator.theta_nominal)),
            state.vehicles[1],
        ),
    )
    ref1 = dataclasses.replace(ref, t_s=0.01)
    plain = ctrl.step(states(0.01), ref1, state).telemetry
    shifted = ctrl.step(states(0.01), ref1, biased).telemetry
    assert plain.predicted_vel_m_s is not None and shifted.predicted_vel_m_s is not None
    assert plain.predicted_pos_m is not None and shifted.predicted_pos_m is not None
    a, b = np.array(VehicleModel().identified_a), np.array(VehicleModel().identified_b)
    lam, drive = b / a, -bias / a
    big_e = lambda t: (1.0 - np.exp(-lam * t)) / lam  # noqa: E731
    dv = drive * big_e(dc.velocity_lag_s + dc.horizon_s)
    dx = drive * big_e(dc.velocity_lag_s) * big_e(dc.horizon_s) + drive * (dc.horizon_s - big_e(dc.horizon_s)) / lam
    np.testing.assert_allclose(shifted.predicted_vel_m_s[:3] - plain.predicted_vel_m_s[:3], dv, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(shifted.predicted_pos_m[:3] - plain.predicted_pos_m[:3], dx, rtol=1e-6, atol=1e-12)
    np.testing.assert_array_equal(shifted.predicted_vel_m_s[3:], plain.predicted_vel_m_s[3:])
    assert np.abs(dv).min() > 1e-3  # large enough to tell
