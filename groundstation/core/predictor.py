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
from dataclasses import dataclass, field

import numpy as np

from groundstation.core.types import PayloadReference


@dataclass(frozen=True, eq=False)
class CommandHistory:
    """Commands sent, for the predictor (oldest first, times strictly increasing).

    Attributes:
        t_s: measurement time of the cycle that computed each command [s].
        w: world-frame commands as sent, both vehicles stacked, shape (n, 6).
        y: attitude-lag model state at each command's activation time ``t_s + latency``, (n, 6).
    """

    t_s: tuple[float, ...] = ()
    w: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    y: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))

    def __len__(self) -> int:
        return len(self.t_s)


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


def _lag_factor(dt: float, taus: np.ndarray) -> np.ndarray:
    """``exp(-dt / tau)`` per axis, 0 where ``tau`` is 0 (no lag)."""
    out = np.zeros(6)
    pos = taus > 0.0
    out[pos] = np.exp(-dt / taus[pos])
    return out


def lag_taus(attitude_tau_s: float, attitude_tau_1_s: float | None = None) -> np.ndarray:
    """Per-axis lag time constants, both vehicles stacked: the attitude lag on x, y; none on z.

    ``attitude_tau_s`` is vehicle 0's (and vehicle 1's unless ``attitude_tau_1_s`` is given) [s].
    """
    t1 = attitude_tau_s if attitude_tau_1_s is None else attitude_tau_1_s
    return np.array([attitude_tau_s, attitude_tau_s, 0.0, t1, t1, 0.0])


def push_command(history: CommandHistory, t_s: float, w: np.ndarray, taus: np.ndarray, keep_s: float) -> CommandHistory:
    """Append the command computed at measurement time ``t_s``; drop entries no longer needed.

    A command whose time is not later than the last one replaces it (a repeated measurement
    time). Entries older than ``t_s - keep_s`` are dropped, except the newest of them (the
    segment in force at the start of the next prediction window). The attitude-lag state at the
    new command's activation is propagated from the previous entry (the lag runs the same
    between activations as between the commands' times, the latency being constant).
    """
    w = np.asarray(w, dtype=float).reshape(6)
    times = list(history.t_s)
    ws, ys = history.w, history.y
    if times and t_s <= times[-1]:
        times, ws, ys = times[:-1], ws[:-1], ys[:-1]
    if times:
        y_new = ws[-1] + (ys[-1] - ws[-1]) * _lag_factor(t_s - times[-1], taus)
        y_new = np.where(taus > 0.0, y_new, w)
    else:
        y_new = w.copy()  # first command: the model starts settled on it
    times.append(float(t_s))
    ws = np.vstack((ws, w))
    ys = np.vstack((ys, y_new))
    first = 0
    limit = t_s - keep_s
    while first < len(times) - 1 and times[first + 1] <= limit:
        first += 1
    return CommandHistory(tuple(times[first:]), ws[first:], ys[first:])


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
    pos: np.ndarray,
    vel: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    *,
    latency_s: float,
    horizon_s: float,
    velocity_lag_s: float,
    taus: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Predicted positions and velocities (6,) at ``t_s + horizon_s``.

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
    """
    if len(history) == 0 or (horizon_s <= 0.0 and velocity_lag_s <= 0.0):
        return np.array(pos, dtype=float), np.array(vel, dtype=float)
    xs = [float(q) for q in pos]
    vs = [float(q) for q in vel]
    ks = [1.0 / float(q) for q in a]
    lams = [float(bb) * kk for bb, kk in zip(b, ks)]
    cs = [float(q) for q in c]
    mus = [1.0 / float(q) if q > 0.0 else 0.0 for q in taus]
    times = history.t_s
    n = len(times)
    s0 = t_s - velocity_lag_s
    s_end = t_s + horizon_s
    # the segment in force at s0: the last command activated at or before s0 (or the first)
    j = 0
    while j + 1 < n and times[j + 1] + latency_s <= s0:
        j += 1
    ws = history.w[j].tolist()
    ys = history.y[j].tolist()
    act = times[j] + latency_s
    if s0 > act:
        ys = [w + (y - w) * math.exp(-mu * (s0 - act)) if mu > 0.0 else w for w, y, mu in zip(ws, ys, mus)]
    s = s0
    while s < s_end - 1e-12:
        nxt = times[j + 1] + latency_s if j + 1 < n else math.inf
        seg_end = min(nxt, s_end, t_s if s < t_s - 1e-12 else math.inf)
        span = seg_end - s
        if span > 1e-12:
            move_x = s >= t_s - 1e-12  # before the measurement time only the velocity catches up
            for i in range(6):
                xs[i], vs[i], ys[i] = _segment(xs[i], vs[i], ys[i], ws[i], lams[i], ks[i], cs[i], mus[i], span, move_x)
        s = seg_end
        if j + 1 < n and s >= nxt - 1e-12:
            j += 1
            ws = history.w[j].tolist()
            ys = [y if mu > 0.0 else w for y, w, mu in zip(ys, ws, mus)]  # no lag: follows at once
    return np.array(xs), np.array(vs)


def advance_reference(ref: PayloadReference, h_s: float) -> PayloadReference:
    """The payload reference ``h_s`` later, by Taylor series (position through snap, angles
    through their second derivative). Exact for quartic positions and quadratic angles."""
    if h_s == 0.0:
        return ref
    h = float(h_s)
    h2, h3, h4 = h * h / 2.0, h**3 / 6.0, h**4 / 24.0
    p = np.asarray(ref.pos_m, dtype=float)
    v = np.asarray(ref.vel_m_s, dtype=float)
    a = np.asarray(ref.acc_m_s2, dtype=float)
    j = np.asarray(ref.jerk_m_s3, dtype=float)
    s = np.asarray(ref.snap_m_s4, dtype=float)
    return PayloadReference(
        t_s=ref.t_s + h,
        pos_m=p + v * h + a * h2 + j * h3 + s * h4,
        vel_m_s=v + a * h + j * h2 + s * h3,
        acc_m_s2=a + j * h + s * h2,
        jerk_m_s3=j + s * h,
        snap_m_s4=s.copy(),
        yaw_rad=ref.yaw_rad + ref.yaw_rate_rad_s * h + ref.yaw_acc_rad_s2 * h2,
        yaw_rate_rad_s=ref.yaw_rate_rad_s + ref.yaw_acc_rad_s2 * h,
        yaw_acc_rad_s2=ref.yaw_acc_rad_s2,
        pitch_rad=ref.pitch_rad + ref.pitch_rate_rad_s * h + ref.pitch_acc_rad_s2 * h2,
        pitch_rate_rad_s=ref.pitch_rate_rad_s + ref.pitch_acc_rad_s2 * h,
        pitch_acc_rad_s2=ref.pitch_acc_rad_s2,
    )
