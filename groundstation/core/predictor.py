"""Delay compensation: a model-based state predictor (Smith-predictor-like) and reference preview.

Why (docs/tuning.md, design.md section 7): between the instant a motion-capture frame is
captured and the instant the setpoint computed from it acts on the vehicle there are the mocap
latency, the wait for the next control tick and the command link (~50 ms in all in the paper's
set-up); then the autopilot's attitude loop (~0.15 s) has to tilt the vehicle. The velocity
estimate from positions lags by half its fit window besides. A velocity loop with the paper's
gain behind ~0.2 s of delay limit-cycles; a softer one tracks with a phase lag. The commands
that will act during the delay have all been sent already, so the core can compute what they
will do.

Model (per vehicle and world axis k, the paper's eq. (15) with the compensator's parameters,
plus the link latency and the attitude lag):

    a_k x_k'' + b_k x_k' + c_k = y_k(t)
    y_k' = (w_k(t - L) - y_k) / tau      (x, y: the attitude loop; z: y_k = w_k(t - L))

where ``w`` is the world-frame command *as sent* (after clipping and tilt limiting, i.e.
``R_psi u_normalized``), held from one control cycle to the next, ``L`` the latency from the
measurement time to the setpoint acting (``latency_s``), and ``tau`` a first-order model of the
attitude response (each vehicle's ``VehicleModel.attitude_tau_s``, else the preset's
``attitude_tau_s``; 0 = none).

The attitude response of a PX4-class autopilot is second order, ``1 / (1 + 2 zeta s / omega_n +
s^2 / omega_n^2)``, whose low-frequency lag is ``2 zeta / omega_n``. With its damping ratio known
(``attitude_damping_ratio``) the predictor models it as a delay ``d`` followed by a shorter lag
``tau - d`` (:func:`attitude_delay_and_lag`: the first-order-plus-delay model closest to the
second-order response over the outer loops' band, 0.5-6 rad/s). For zeta 0.7 and omega_n 9.5
rad/s (the Bebop-like vehicle: 2 zeta / omega_n = 0.147 s) that is 0.105 s of delay and a 0.042 s
lag: the response's complex error over the band is 13 times smaller than the 0.147 s lag's, whose
gain is 14 % low and phase 5 deg short at 4 rad/s. The x, y axes then act ``L + d`` after the
measurement (:func:`predict_f`'s ``axis_delays_s``).

Prediction: the measured velocity is ``velocity_lag_s`` old (linear-fit estimator: half its
window), the measured position is current. From the measured state the model is integrated to
``t + horizon_s`` through the commands already sent; commands that would act after the last one
sent are taken equal to it. Integration: exact, command segment by command segment (each axis
is a linear system with a piecewise-constant input). The controller then runs on the predicted state against the
payload reference advanced by the same ``horizon_s`` (:func:`advance_reference`, Taylor series
through snap, exact for polynomials of degree 4).

Everything here is pure: the command history is part of the controller state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groundstation.core.types import PayloadReference, floats, record


@dataclass(frozen=True, eq=False)
class CommandHistory:
    """Commands sent, for the predictor (oldest first, times strictly increasing).

    Rows are kept as tuples of floats (the predictor works on plain floats; small numpy arrays
    cost more than they save here); :attr:`w` and :attr:`y` give them as arrays.

    Attributes:
        t_s: measurement time of the cycle that computed each command [s].
        w_rows: world-frame commands as sent, both vehicles stacked, one 6-tuple per command.
        y_rows: attitude-lag model state at each command's activation time ``t_s + latency``
            (plus the axis' attitude delay, :func:`predict_f`), one 6-tuple per command.
    """

    t_s: tuple[float, ...] = ()
    w_rows: tuple[tuple[float, ...], ...] = ()
    y_rows: tuple[tuple[float, ...], ...] = ()

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def w(self) -> np.ndarray:
        """The commands as an array, shape (n, 6)."""
        return np.array(self.w_rows, dtype=float).reshape(len(self.w_rows), 6)

    @property
    def y(self) -> np.ndarray:
        """The attitude-lag states as an array, shape (n, 6)."""
        return np.array(self.y_rows, dtype=float).reshape(len(self.y_rows), 6)


@dataclass(frozen=True, eq=False)
class PendingRegressor:
    """One cycle's adaptation data, waiting for the measurement of its prediction target.

    With delay compensation the command of a cycle is computed for the predicted state at
    ``target_t_s``; whether it was right shows only in the velocity measured for that time. The
    adaptation eq. (19) then pairs this cycle's regressor and velocity reference with that
    measured velocity (the error ``v`` of eq. (13) *as it happened*), which is what the
    Lyapunov argument of eq. (20) needs: pairing the regressor with the predicted error instead
    would adapt on the model's own prediction.

    Attributes:
        target_t_s: measurement time + horizon [s].
        g: per vehicle the regressor eq. (18) used for the command.
        x_ref_dot: the velocity references (6,) [m/s].
        saturated: per vehicle and world axis whether the command was clipped.
    """

    target_t_s: float
    g: tuple[np.ndarray, np.ndarray]
    x_ref_dot: np.ndarray
    saturated: tuple[tuple[bool, bool, bool], tuple[bool, bool, bool]]


def lag_taus(attitude_tau_s: float, attitude_tau_1_s: float | None = None) -> np.ndarray:
    """Per-axis lag time constants, both vehicles stacked: the attitude lag on x, y; none on z.

    ``attitude_tau_s`` is vehicle 0's (and vehicle 1's unless ``attitude_tau_1_s`` is given) [s].
    """
    t1 = attitude_tau_s if attitude_tau_1_s is None else attitude_tau_1_s
    return np.array([attitude_tau_s, attitude_tau_s, 0.0, t1, t1, 0.0])


ATTITUDE_FIT_BAND_RAD_S = (0.5, 6.0)
"""Band of the delay-plus-lag fit of a second-order attitude response [rad/s]: where the outer
loops (velocity, position, the cables' pendulum modes) cross over and need its phase."""


def attitude_delay_and_lag(attitude_tau_s: float, damping_ratio: float | None) -> tuple[float, float]:
    """The delay and the first-order lag ``(d, tau - d)`` [s] that model a second-order attitude
    response of low-frequency lag ``attitude_tau_s = 2 zeta / omega_n`` and damping ratio
    ``damping_ratio`` (zeta) over :data:`ATTITUDE_FIT_BAND_RAD_S` (module docstring).

    The delay minimizes the summed squared complex error of ``exp(-d s) / (1 + (tau - d) s)``
    against ``1 / (1 + 2 zeta s / omega_n + s^2 / omega_n^2)`` at 221 frequencies of the band: on
    a grid of ``tau / 40`` over ``[0, tau]``, then of ``tau / 800`` around the best (~1 ms); the
    low-frequency lag ``d + (tau - d) = tau`` is kept. None (no damping ratio known) or a zero
    lag: the first-order lag alone, ``(0, tau)``.

    Raises:
        ValueError: the lag is negative or not finite, or the damping ratio is not positive.
    """
    if not (math.isfinite(attitude_tau_s) and attitude_tau_s >= 0.0):
        raise ValueError(f"attitude lag: must be a finite number >= 0 s, got {attitude_tau_s!r}")
    if damping_ratio is None or attitude_tau_s == 0.0:
        return 0.0, float(attitude_tau_s)
    if not (math.isfinite(damping_ratio) and damping_ratio > 0.0):
        raise ValueError(f"attitude damping ratio: must be a finite number > 0, got {damping_ratio!r}")
    tau = float(attitude_tau_s)
    omega_n = 2.0 * damping_ratio / tau
    s = 1j * np.linspace(*ATTITUDE_FIT_BAND_RAD_S, 221)
    second_order = 1.0 / (1.0 + 2.0 * damping_ratio * s / omega_n + (s / omega_n) ** 2)

    def best_of(delays: np.ndarray) -> float:
        d = delays[:, None]
        model = np.exp(-d * s) / (1.0 + (tau - d) * s)
        return float(delays[int(np.argmin(np.sum(np.abs(model - second_order) ** 2, axis=1)))])

    coarse = best_of(np.linspace(0.0, tau, 41))
    step = tau / 40.0
    delay = best_of(np.linspace(max(0.0, coarse - step), min(tau, coarse + step), 41))
    return delay, tau - delay


def push_command(
    history: CommandHistory, t_s: float, w: np.ndarray | list[float], taus: np.ndarray | list[float], keep_s: float
) -> CommandHistory:
    """Append the command computed at measurement time ``t_s``; drop entries no longer needed.

    A command whose time is not later than the last one replaces it (a repeated measurement
    time). Entries older than ``t_s - keep_s`` are dropped, except the newest of them (the
    segment in force at the start of the next prediction window). The attitude-lag state at the
    new command's activation is propagated from the previous entry (the lag runs the same
    between activations as between the commands' times, the latency being constant).
    """
    w_new = tuple(floats(w))
    if len(w_new) != 6:
        raise ValueError(f"w: need 6 values, got {len(w_new)}")
    times, ws, ys = history.t_s, history.w_rows, history.y_rows
    if times and t_s <= times[-1]:
        times, ws, ys = times[:-1], ws[:-1], ys[:-1]
    if times:
        dt = t_s - times[-1]
        w_last, y_last = ws[-1], ys[-1]
        # y = w_last + (y_last - w_last) exp(-dt / tau) where tau > 0, else the new command
        y_new = tuple(
            [
                wl + (yl - wl) * math.exp(-dt / tau) if tau > 0.0 else wn
                for wl, yl, wn, tau in zip(w_last, y_last, w_new, floats(taus))
            ]
        )
    else:
        y_new = w_new  # first command: the model starts settled on it
    times = (*times, float(t_s))
    ws = (*ws, w_new)
    ys = (*ys, y_new)
    first = 0
    limit = t_s - keep_s
    while first < len(times) - 1 and times[first + 1] <= limit:
        first += 1
    if first:
        times, ws, ys = times[first:], ws[first:], ys[first:]
    return record(CommandHistory, {"t_s": times, "w_rows": ws, "y_rows": ys})


def _segment(
    x0: float, v0: float, y0: float, w: float, lam: float, k: float, c: float, mu: float, t: float, move_x: bool
) -> tuple[float, float, float]:
    """Exact solution over ``t`` of ``v' = k (y - c) - lam v``, ``x' = v``, ``y' = mu (w - y)``
    (``mu = 0``: no lag, ``y = w``). Returns ``(x, v, y)`` at the end; ``x`` stays put unless
    ``move_x``."""
    lt = lam * t
    if abs(lt) < 1e-6:
        e = 1.0 - lt
        big_e = t - 0.5 * lam * t * t
        big_f = 0.5 * t * t - lam * t**3 / 6.0
    else:
        e = math.exp(-lt)
        big_e = (1.0 - e) / lam
        big_f = (t - big_e) / lam
    drive = k * (w - c)
    v1 = v0 * e + drive * big_e
    x1 = x0 + v0 * big_e + drive * big_f if move_x else x0
    if mu > 0.0 and y0 != w:
        g = math.exp(-mu * t)
        e_mu = (1.0 - g) / mu
        d = lam - mu
        if abs(d * t) < 1e-9:  # lam == mu: the limits of the two quotients below
            big_d = t * g
            int_d = (1.0 - g * (1.0 + mu * t)) / (mu * mu)
        else:
            big_d = (g - e) / d
            int_d = (e_mu - big_e) / d
        amp = k * (y0 - w)
        v1 += amp * big_d
        if move_x:
            x1 += amp * int_d
        return x1, v1, w + (y0 - w) * g
    return x1, v1, w


def predict(
    history: CommandHistory,
    t_s: float,
    pos: np.ndarray | list[float],
    vel: np.ndarray | list[float],
    a: np.ndarray | list[float],
    b: np.ndarray | list[float],
    c: np.ndarray | list[float],
    *,
    latency_s: float,
    horizon_s: float,
    velocity_lag_s: float,
    taus: np.ndarray | list[float],
    axis_delays_s: np.ndarray | list[float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Predicted positions and velocities (6,) at ``t_s + horizon_s`` (:func:`predict_f` as arrays)."""
    xs, vs = predict_f(
        history,
        t_s,
        pos,
        vel,
        a,
        b,
        c,
        latency_s=latency_s,
        horizon_s=horizon_s,
        velocity_lag_s=velocity_lag_s,
        taus=taus,
        axis_delays_s=axis_delays_s,
    )
    return np.array(xs), np.array(vs)


def predict_f(
    history: CommandHistory,
    t_s: float,
    pos: np.ndarray | list[float],
    vel: np.ndarray | list[float],
    a: np.ndarray | list[float],
    b: np.ndarray | list[float],
    c: np.ndarray | list[float],
    *,
    latency_s: float,
    horizon_s: float,
    velocity_lag_s: float,
    taus: np.ndarray | list[float],
    axis_delays_s: np.ndarray | list[float] | None = None,
) -> tuple[list[float], list[float]]:
    """Predicted positions and velocities (6 floats each) at ``t_s + horizon_s``.

    Integrated exactly, command segment by command segment (each axis is linear with a
    piecewise-constant input).

    Args:
        history: commands sent so far (see :func:`push_command`); empty: no prediction.
        t_s: measurement time of ``pos`` [s].
        pos: measured positions, both vehicles stacked (6,) [m].
        vel: measured velocities (6,) [m/s], valid ``velocity_lag_s`` before ``t_s``.
        a, b, c: model eq. (15) per axis (6,): ``a x'' + b x' + c = y``; ``a`` must be > 0.
        latency_s: measurement time -> setpoint acting [s].
        horizon_s: how far ahead of ``t_s`` to predict [s].
        velocity_lag_s: age of ``vel`` relative to ``pos`` [s].
        taus: per-axis lag time constants (6,) (:func:`lag_taus`).
        axis_delays_s: per-axis delay added to ``latency_s`` (6,) [s] (the attitude response's
            delay part on x, y, :func:`attitude_delay_and_lag`); None: none.
    """
    if len(history) == 0 or (horizon_s <= 0.0 and velocity_lag_s <= 0.0):
        return floats(pos), floats(vel)
    xs = floats(pos)
    vs = floats(vel)
    ks = [1.0 / q for q in floats(a)]
    lams = [bb * kk for bb, kk in zip(floats(b), ks)]
    cs = floats(c)
    mus = [1.0 / q if q > 0.0 else 0.0 for q in floats(taus)]
    delays = [latency_s] * 6 if axis_delays_s is None else [latency_s + dd for dd in floats(axis_delays_s)]
    s0 = t_s - velocity_lag_s
    s_end = t_s + horizon_s
    w_rows = history.w_rows
    exp = math.exp
    # the schedule per distinct delay (shared by the axes with that delay), and with exp(-mu t)
    # and (1 - exp(-mu t)) / mu per segment once per distinct (delay, lag)
    schedules: dict[float, tuple[int, float, list[tuple[float, bool, tuple[float, ...]]]]] = {}
    lag_schedules: dict[tuple[float, float], list[tuple[float, bool, tuple[float, ...], float, float]]] = {}
    for delay, mu in zip(delays, mus):
        if delay not in schedules:
            schedules[delay] = _schedule(history, t_s, s0, s_end, delay)
        if mu > 0.0 and (delay, mu) not in lag_schedules:
            lag_schedules[(delay, mu)] = [
                (t, mx, row, g, (1.0 - g) / mu)
                for t, mx, row, g in ((*seg, exp(-mu * seg[0])) for seg in schedules[delay][2])
            ]
    for i in range(6):
        # Axis i through its schedule: _segment() inlined (the same operations, in the same order;
        # what does not change between segments is computed once).
        x, v, lam, k, c_i, mu = xs[i], vs[i], lams[i], ks[i], cs[i], mus[i]
        j_start, act, schedule = schedules[delays[i]]
        w = w_rows[j_start][i]
        y = history.y_rows[j_start][i]
        if s0 > act:
            y = w + (y - w) * exp(-mu * (s0 - act)) if mu > 0.0 else w
        if mu > 0.0:
            d = lam - mu
            for t, move_x, row, g, e_mu in lag_schedules[(delays[i], mu)]:
                w = row[i]
                drive = k * (w - c_i)
                lt = lam * t
                if -1e-6 < lt < 1e-6:  # abs(lt) < 1e-6 without the call
                    e = 1.0 - lt
                    big_e = t - 0.5 * lam * t * t
                    big_f = 0.5 * t * t - lam * t**3 / 6.0
                else:
                    e = exp(-lt)
                    big_e = (1.0 - e) / lam
                    big_f = (t - big_e) / lam
                v1 = v * e + drive * big_e
                x1 = x + v * big_e + drive * big_f if move_x else x
                if y != w:
                    if -1e-9 < d * t < 1e-9:  # lam == mu: the limits of the two quotients below
                        big_d = t * g
                        int_d = (1.0 - g * (1.0 + mu * t)) / (mu * mu)
                    else:
                        big_d = (g - e) / d
                        int_d = (e_mu - big_e) / d
                    amp = k * (y - w)
                    v1 += amp * big_d
                    if move_x:
                        x1 += amp * int_d
                    y = w + (y - w) * g
                x, v = x1, v1
        else:  # no lag: y follows w at once
            for t, move_x, row in schedule:
                w = row[i]
                drive = k * (w - c_i)
                lt = lam * t
                if -1e-6 < lt < 1e-6:  # abs(lt) < 1e-6 without the call
                    e = 1.0 - lt
                    big_e = t - 0.5 * lam * t * t
                    big_f = 0.5 * t * t - lam * t**3 / 6.0
                else:
                    e = exp(-lt)
                    big_e = (1.0 - e) / lam
                    big_f = (t - big_e) / lam
                if move_x:
                    x = x + v * big_e + drive * big_f
                v = v * e + drive * big_e
        xs[i], vs[i] = x, v
    return xs, vs


def _schedule(
    history: CommandHistory, t_s: float, s0: float, s_end: float, latency_s: float
) -> tuple[int, float, list[tuple[float, bool, tuple[float, ...]]]]:
    """The command segments from ``s0`` to ``s_end`` for commands acting ``latency_s`` after their
    time: the index of the command in force at ``s0`` (the last activated at or before it, or the
    first), its activation time, and ``(span, move_x, command row)`` per segment (before ``t_s``
    only the velocity catches up: ``move_x`` False)."""
    times = history.t_s
    n = len(times)
    j = 0
    while j + 1 < n and times[j + 1] + latency_s <= s0:
        j += 1
    j_start = j
    act = times[j] + latency_s
    w_rows = history.w_rows
    schedule: list[tuple[float, bool, tuple[float, ...]]] = []
    s = s0
    while s < s_end - 1e-12:
        nxt = times[j + 1] + latency_s if j + 1 < n else math.inf
        seg_end = min(nxt, s_end, t_s if s < t_s - 1e-12 else math.inf)
        span = seg_end - s
        if span > 1e-12:
            schedule.append((span, s >= t_s - 1e-12, w_rows[j]))
        s = seg_end
        if j + 1 < n and s >= nxt - 1e-12:
            j += 1
    return j_start, act, schedule


ReferenceFloats = tuple[list[list[float]], tuple[float, float, float, float, float, float]]
"""A payload reference as plain floats: ``[pos, vel, acc, jerk, snap]`` (3 floats each) and
``(yaw, yaw_rate, yaw_acc, pitch, pitch_rate, pitch_acc)``."""


def advance_reference(ref: PayloadReference, h_s: float) -> PayloadReference:
    """The payload reference ``h_s`` later, by Taylor series (position through snap, angles
    through their second derivative). Exact for quartic positions and quadratic angles."""
    if h_s == 0.0:
        return ref
    (p, v, a, j, s), angles = advance_reference_f(ref, h_s)
    return record(
        PayloadReference,
        {
            "t_s": ref.t_s + float(h_s),
            "pos_m": np.array(p),
            "vel_m_s": np.array(v),
            "acc_m_s2": np.array(a),
            "jerk_m_s3": np.array(j),
            "snap_m_s4": np.array(s),
            "yaw_rad": angles[0],
            "yaw_rate_rad_s": angles[1],
            "yaw_acc_rad_s2": angles[2],
            "pitch_rad": angles[3],
            "pitch_rate_rad_s": angles[4],
            "pitch_acc_rad_s2": angles[5],
        },
    )


def advance_reference_f(ref: PayloadReference, h_s: float) -> ReferenceFloats:
    """:func:`advance_reference` as plain floats (:data:`ReferenceFloats`), the control step's
    fast path with reference shaping."""
    h = float(h_s)
    h2, h3, h4 = h * h / 2.0, h**3 / 6.0, h**4 / 24.0
    # plain floats per axis: the same operations in the same order as on arrays, without their cost
    p = np.asarray(ref.pos_m, dtype=float).tolist()
    v = np.asarray(ref.vel_m_s, dtype=float).tolist()
    a = np.asarray(ref.acc_m_s2, dtype=float).tolist()
    j = np.asarray(ref.jerk_m_s3, dtype=float).tolist()
    s = np.asarray(ref.snap_m_s4, dtype=float).tolist()
    r = range(3)
    vectors = [
        [p[k] + v[k] * h + a[k] * h2 + j[k] * h3 + s[k] * h4 for k in r],
        [v[k] + a[k] * h + j[k] * h2 + s[k] * h3 for k in r],
        [a[k] + j[k] * h + s[k] * h2 for k in r],
        [j[k] + s[k] * h for k in r],
        s,
    ]
    angles = (
        ref.yaw_rad + ref.yaw_rate_rad_s * h + ref.yaw_acc_rad_s2 * h2,
        ref.yaw_rate_rad_s + ref.yaw_acc_rad_s2 * h,
        ref.yaw_acc_rad_s2,
        ref.pitch_rad + ref.pitch_rate_rad_s * h + ref.pitch_acc_rad_s2 * h2,
        ref.pitch_rate_rad_s + ref.pitch_acc_rad_s2 * h,
        ref.pitch_acc_rad_s2,
    )
    return vectors, angles
