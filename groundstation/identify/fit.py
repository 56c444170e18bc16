"""Least-squares fit of the paper's vehicle model from flown samples (pure numpy, no I/O).

The model (paper Section V, eq. (15)), per vehicle and per axis of the vehicle's heading frame:

    u(t - T) = a x_dd(t) + b x_d(t) + c

* ``u``: the normalized command the ground station sent, in the heading frame
  (``u_x = pitch / max_tilt``, ``u_y = -roll / max_tilt``: positive roll tilts the thrust to -y,
  paper eq. (11); ``u_z = climb_rate / max_climb_rate``, for thrust autopilots the command of the
  ground station's emulated climb-rate loop);
* ``x_d``, ``x_dd``: the vehicle's velocity [m/s] and acceleration [m/s^2], world ENU rotated by
  the heading ``R_psi^{-1}`` (x forward, y left);
* ``T`` [s]: the delay from the logged command to the vehicle's response (link latency plus the
  autopilot's attitude lag, ``2 zeta / wn`` of a second-order loop). It is estimated (the ``T``
  of least residual on a grid) unless given; ``T = 0`` is the paper's fit, whose ``a`` is then
  biased (see docs/identify.md: about ``+ b T`` on ``a`` and ``- a w^2 T`` on ``b``);
* ``c``: a trim offset (a mis-levelled IMU, a steady wind), fitted and reported, not part of the
  model the controller starts from (the adaptive preset's bias terms pick it up in flight).

Samples: the commands are held from one control cycle to the next (zero-order hold), so each
interval ``[t_k, t_k+1]`` between two logged rows gives one exact equation in the interval's means:
mean acceleration ``(v_k+1 - v_k) / h``, mean velocity ``(v_k + v_k+1) / 2`` (trapezoid) and mean
command ``(U(t_k+1 - T) - U(t_k - T)) / h``, with ``U`` the integral of the held command. No
derivative is estimated beyond this one difference. Against measurement noise the three series are
then smoothed by the same zero-phase window (a Hann window of ``smoothing_s``): every smoothed
sample is a weighted sum of exact equations with the same weights on both sides, so the filter
cancels out of the fit (no phase lag, no attenuation bias), and only the noise is reduced.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from groundstation.core.types import GRAVITY_M_S2
from groundstation.core.validation import non_negative, number, positive, validate_fields

AXES = ("x", "y", "z")
"""Axis names of the heading frame (x forward, y left, z up)."""
DEFAULT_XY_WINDOW_S = 1.8
"""Horizontal window when the cable length is not known [s]: the pendulum period of 0.8 m cables."""


@dataclass(frozen=True)
class Run:
    """One contiguous stretch of one vehicle's flight (no gap, every value finite).

    Attributes:
        t_s: sample times [s], strictly increasing (n,).
        u: normalized commands in the heading frame ``[u_x, u_y, u_z]``, each held until the next
            sample (n, 3).
        vel_m_s: vehicle velocity, world ENU [m/s] (n, 3).
        yaw_rad: heading that rotates the world into the vehicle's frame [rad] (n,).
        source: where the run comes from (messages).
    """

    t_s: np.ndarray
    u: np.ndarray
    vel_m_s: np.ndarray
    yaw_rad: np.ndarray
    source: str = ""

    @property
    def duration_s(self) -> float:
        """Length of the run [s]."""
        return float(self.t_s[-1] - self.t_s[0]) if self.t_s.size else 0.0


@dataclass(frozen=True)
class FitSettings:
    """How the model is fitted and judged.

    Attributes:
        smoothing_s: width of the Hann window applied alike to commands, accelerations and
            velocities of every axis [s] (against measurement noise; 0: none).
        xy_window_s: the window of the horizontal axes [s], at least ``smoothing_s``; None: one
            pendulum period ``2 pi sqrt(l / g)`` of the cables (see :func:`fit_vehicle`). The paper's
            model lumps the payload with the vehicle (``M = m + m_bar / 2``), which holds only
            below the pendulum frequency: above it the bar does not follow and ``a`` falls
            towards ``m / M`` of its value.
        xy_delay_s: delay of the horizontal axes [s]; None: estimated, one for x and y (the same
            link and attitude loop), on ``[0, max_delay_s]`` every ``delay_step_s``, refined by a
            parabola.
        z_delay_s: delay of the vertical axis [s]. Not estimated: a first-order climb-rate loop
            and a delay look alike to the fit, so with 0 (default) ``a3`` includes the latency
            (``a3 = (tau_z + L) / vz_max``).
        max_delay_s, delay_step_s: the delay search [s].
        intercept: fit the trim offset ``c``.
        min_excitation: an axis is not excited when the standard deviation of its acceleration
            or of its velocity is below this fraction of the pair's motion scales (see
            :class:`MotionScales`).
        max_rel_error: above this relative standard error of ``a`` or ``b`` the parameter is
            reported as not determined.
        max_condition: above this condition number of the (column-normalized) regressor the fit
            is reported as badly conditioned.
        min_r2: below this coefficient of determination the model is reported as poor.
        min_samples: fewest regression samples per vehicle.
    """

    smoothing_s: float = non_negative(0.4)
    xy_window_s: float | None = number(None, ge=0.0)
    xy_delay_s: float | None = number(None, ge=0.0)
    z_delay_s: float = non_negative(0.0)
    max_delay_s: float = positive(0.5)
    delay_step_s: float = positive(0.005)
    intercept: bool = True
    min_excitation: float = non_negative(0.02)
    max_rel_error: float = positive(0.1)
    max_condition: float = positive(20.0)
    min_r2: float = number(0.8, le=1.0)
    min_samples: int = 50

    def __post_init__(self) -> None:
        validate_fields(self)
        for name in ("xy_delay_s", "z_delay_s"):
            value = getattr(self, name)
            if value is not None and value > self.max_delay_s:
                raise ValueError(f"{name}: at most max_delay_s = {self.max_delay_s:g} s, got {value:g}")


@dataclass(frozen=True)
class MotionScales:
    """How much the pair may move (the config's limits): what "excited" is measured against.

    Attributes:
        acc_m_s2: the acceleration limit of the checks (``limits.max_acc_m_s2``) [m/s^2].
        speed_m_s: the speed limit of the checks (``limits.max_speed_m_s``) [m/s], for x and y.
        climb_m_s: the climb-rate limit (``max_climb_rate_m_s``, ``u_z = 1``) [m/s], for z.
    """

    acc_m_s2: float = positive(2.5)
    speed_m_s: float = positive(2.0)
    climb_m_s: float = positive(1.0)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class AxisFit:
    """The fit of one axis of one vehicle.

    Attributes:
        axis: ``"x"``, ``"y"`` or ``"z"`` (heading frame).
        a, b, c: the model's coefficients [u per m/s^2], [u per m/s], [u].
        a_se, b_se: their standard errors (least squares, the residual taken as correlated over
            the smoothing window: ``n_eff = 1.5 duration / window`` independent samples, the noise
            bandwidth of a Hann window); an estimate, not a bound.
        delay_s: the delay used [s]; ``delay_estimated`` says whether it was searched.
        r2: coefficient of determination of the command (1: explained entirely).
        residual_rms: RMS of the residual [normalized command].
        condition: condition number of the regressor with unit-norm columns (1: orthogonal).
        samples: regression samples; duration_s: flight time they cover [s].
        acc_std_m_s2, vel_std_m_s, u_std: standard deviations of the (smoothed) signals.
        a_no_delay, b_no_delay: the fit with ``T = 0`` (the paper's), for comparison.
        excited: whether the flight moved this axis enough to determine ``a`` and ``b``.
        warnings: what is wrong with this fit, one sentence each.
    """

    axis: str
    a: float
    b: float
    c: float
    a_se: float
    b_se: float
    delay_s: float
    delay_estimated: bool
    r2: float
    residual_rms: float
    condition: float
    samples: int
    duration_s: float
    acc_std_m_s2: float
    vel_std_m_s: float
    u_std: float
    a_no_delay: float
    b_no_delay: float
    excited: bool
    warnings: tuple[str, ...] = ()

    @property
    def usable(self) -> bool:
        """Excited, and physically possible (``a > 0``, ``b >= 0``): fit for a config."""
        return self.excited and self.a > 0.0 and self.b >= 0.0


@dataclass(frozen=True)
class VehicleFit:
    """The three axis fits of one vehicle."""

    index: int
    name: str
    axes: tuple[AxisFit, AxisFit, AxisFit]
    notes: tuple[str, ...] = field(default=())

    @property
    def a(self) -> tuple[float, float, float]:
        return (self.axes[0].a, self.axes[1].a, self.axes[2].a)

    @property
    def b(self) -> tuple[float, float, float]:
        return (self.axes[0].b, self.axes[1].b, self.axes[2].b)


class FitError(ValueError):
    """Too little data to fit (one line)."""


@dataclass(frozen=True)
class _Samples:
    """Regression samples of one vehicle, the delay-independent part (all runs concatenated)."""

    acc: np.ndarray  # (m, 3) heading frame, smoothed
    vel: np.ndarray  # (m, 3)
    duration_s: float
    runs: tuple[_RunSamples, ...]


@dataclass(frozen=True)
class _RunSamples:
    run: Run
    first: int  # first interval used (the delay search needs history before it)
    weights: np.ndarray  # smoothing window (odd length)
    cum_u: np.ndarray  # (n, 3) integral of the held command at t_s


def _hann(width_samples: int) -> np.ndarray:
    if width_samples < 3:
        return np.ones(1)
    n = width_samples | 1  # odd: centred
    w: np.ndarray = np.hanning(n + 2)[1:-1]
    normalized: np.ndarray = w / float(w.sum())
    return normalized


def _smooth(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Zero-phase weighted moving average along axis 0, 'valid' part only."""
    if w.size == 1:
        return x
    return np.stack([np.convolve(x[:, j], w[::-1], mode="valid") for j in range(x.shape[1])], axis=1)


def _to_heading(v: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """World ENU vectors (m, 3) -> heading frame (``R_psi^{-1}``: x forward, y left)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.column_stack((c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]))


def _prepare(runs: Sequence[Run], window_s: float, max_delay_s: float) -> _Samples:
    """The delay-independent regression samples of every run, smoothed by a ``window_s`` Hann window."""
    accs, vels, used = [], [], []
    duration = 0.0
    for run in runs:
        t = run.t_s
        if t.size < 3:
            continue
        h = np.diff(t)
        w = _hann(int(round(window_s / float(np.median(h)))) if window_s > 0 else 0)
        # intervals whose delayed command lies before the run are not used (same set for every delay)
        first = int(np.searchsorted(t, t[0] + max_delay_s, side="left"))
        if t.size - 1 - first < w.size + 2:
            continue
        acc = np.diff(run.vel_m_s, axis=0) / h[:, None]
        vel = 0.5 * (run.vel_m_s[1:] + run.vel_m_s[:-1])
        yaw_mid = run.yaw_rad[:-1] + 0.5 * np.angle(np.exp(1j * np.diff(run.yaw_rad)))
        accs.append(_smooth(_to_heading(acc, yaw_mid)[first:], w))
        vels.append(_smooth(_to_heading(vel, yaw_mid)[first:], w))
        cum = np.concatenate((np.zeros((1, 3)), np.cumsum(run.u[:-1] * h[:, None], axis=0)))
        used.append(_RunSamples(run, first, w, cum))
        duration += float(t[-1] - t[first])
    if not used:
        raise FitError(
            f"no stretch of the flight is long enough to fit (each needs more than "
            f"{max_delay_s + window_s:.1f} s of airborne data without a gap)"
        )
    return _Samples(np.concatenate(accs), np.concatenate(vels), duration, tuple(used))


def _commands(samples: _Samples, delay_s: float) -> np.ndarray:
    """Mean delayed command over every regression interval, smoothed like the states (m, 3)."""
    out = []
    for rs in samples.runs:
        t = rs.run.t_s
        h = np.diff(t)
        lo = t[:-1] - delay_s
        hi = t[1:] - delay_s
        u = np.column_stack(
            [(np.interp(hi, t, rs.cum_u[:, j]) - np.interp(lo, t, rs.cum_u[:, j])) / h for j in range(3)]
        )
        out.append(_smooth(u[rs.first :], rs.weights))
    return np.concatenate(out)


def _lstsq(acc: np.ndarray, vel: np.ndarray, u: np.ndarray, intercept: bool) -> tuple[np.ndarray, float, float]:
    """Coefficients ``[a, b, c]``, residual sum of squares, condition number (unit-norm columns)."""
    cols = [acc, vel] + ([np.ones_like(acc)] if intercept else [])
    x = np.column_stack(cols)
    norms = np.linalg.norm(x, axis=0)
    norms[norms == 0.0] = 1.0
    xs = x / norms
    coef_s, *_ = np.linalg.lstsq(xs, u, rcond=None)
    coef = coef_s / norms
    resid = u - x @ coef
    sv = np.linalg.svd(xs, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    full = np.zeros(3)
    full[: coef.size] = coef
    return full, float(resid @ resid), cond


def _standard_errors(
    acc: np.ndarray, vel: np.ndarray, intercept: bool, sse: float, n_eff: float
) -> tuple[float, float]:
    """Standard errors of ``a`` and ``b``: ``sigma^2 (X^T X)^-1``, inflated by ``n / n_eff``."""
    cols = [acc, vel] + ([np.ones_like(acc)] if intercept else [])
    x = np.column_stack(cols)
    n, p = x.shape
    if n <= p:
        return math.inf, math.inf
    cov = np.linalg.pinv(x.T @ x) * (sse / (n - p)) * max(1.0, n / max(n_eff, 1.0))
    return math.sqrt(max(float(cov[0, 0]), 0.0)), math.sqrt(max(float(cov[1, 1]), 0.0))


def _best_delay(samples: _Samples, axes: Sequence[int], settings: FitSettings) -> float:
    """The delay of least summed residual over ``axes`` (grid, then a parabola through the minimum)."""
    grid = np.arange(0.0, settings.max_delay_s + 1e-12, settings.delay_step_s)
    sse = np.zeros(grid.size)
    for k, d in enumerate(grid):
        u = _commands(samples, float(d))
        sse[k] = sum(_lstsq(samples.acc[:, j], samples.vel[:, j], u[:, j], settings.intercept)[1] for j in axes)
    k = int(np.argmin(sse))
    if 0 < k < grid.size - 1:
        s0, s1, s2 = sse[k - 1], sse[k], sse[k + 1]
        denom = s0 - 2.0 * s1 + s2
        if denom > 0.0:
            return float(grid[k] + 0.5 * settings.delay_step_s * (s0 - s2) / denom)
    return float(grid[k])


def pendulum_period_s(cable_length_m: float) -> float:
    """Period of the bar swinging on its cables, ``2 pi sqrt(l / g)`` [s]."""
    return 2.0 * math.pi * math.sqrt(cable_length_m / GRAVITY_M_S2)


def fit_vehicle(
    runs: Sequence[Run],
    settings: FitSettings,
    *,
    index: int = 0,
    name: str = "",
    cable_length_m: float | None = None,
    scales: MotionScales | None = None,
) -> VehicleFit:
    """Fit ``u = A x_dd + B x_d (+ c)`` on every run of one vehicle, axis by axis.

    Args:
        runs: the vehicle's flight stretches (several logs concatenated).
        settings: smoothing, delays and the thresholds of the warnings.
        index, name: the vehicle (messages).
        cable_length_m: the cables the bar hung from (the horizontal window: one pendulum
            period); None: :data:`DEFAULT_XY_WINDOW_S` unless ``settings.xy_window_s`` says.
        scales: what "excited" is measured against (default: the default limits).

    Raises:
        FitError: no run long enough, or fewer usable samples than ``settings.min_samples``.
    """
    scales = scales or MotionScales()
    if settings.xy_window_s is not None:
        xy_window = settings.xy_window_s
    elif cable_length_m is not None:
        xy_window = pendulum_period_s(cable_length_m)
    else:
        xy_window = DEFAULT_XY_WINDOW_S
    xy_window = max(xy_window, settings.smoothing_s)
    notes = (f"horizontal window {xy_window:.2f} s, vertical {settings.smoothing_s:.2f} s",)
    xy = _prepare(runs, xy_window, settings.max_delay_s)
    z = xy if xy_window == settings.smoothing_s else _prepare(runs, settings.smoothing_s, settings.max_delay_s)
    m = min(xy.acc.shape[0], z.acc.shape[0])
    if m < settings.min_samples:
        raise FitError(f"vehicle {index}: only {m} usable samples (at least {settings.min_samples})")
    estimated = settings.xy_delay_s is None
    xy_delay = _best_delay(xy, (0, 1), settings) if settings.xy_delay_s is None else settings.xy_delay_s
    vel_scales = (scales.speed_m_s, scales.speed_m_s, scales.climb_m_s)
    fits = [
        _fit_axis(xy, 0, xy_delay, estimated, xy_window, settings, scales.acc_m_s2, vel_scales[0]),
        _fit_axis(xy, 1, xy_delay, estimated, xy_window, settings, scales.acc_m_s2, vel_scales[1]),
        _fit_axis(z, 2, settings.z_delay_s, False, settings.smoothing_s, settings, scales.acc_m_s2, vel_scales[2]),
    ]
    return VehicleFit(index, name, (fits[0], fits[1], fits[2]), notes)


def _fit_axis(
    samples: _Samples,
    axis: int,
    delay: float,
    estimated: bool,
    window_s: float,
    settings: FitSettings,
    acc_scale: float,
    vel_scale: float,
) -> AxisFit:
    acc, vel = samples.acc[:, axis], samples.vel[:, axis]
    u = _commands(samples, delay)[:, axis]
    coef, sse, cond = _lstsq(acc, vel, u, settings.intercept)
    coef0 = coef if delay == 0.0 else _lstsq(acc, vel, _commands(samples, 0.0)[:, axis], settings.intercept)[0]
    sst = float(np.sum((u - u.mean()) ** 2))
    r2 = 1.0 - sse / sst if sst > 0.0 else 0.0
    a, b, c = (float(v) for v in coef)
    dt = samples.duration_s / max(u.size, 1)
    # independent samples: a Hann window of width W passes the noise of a 1.5 / W band
    a_se, b_se = _standard_errors(acc, vel, settings.intercept, sse, 1.5 * samples.duration_s / max(window_s, dt))
    acc_std, vel_std = float(np.std(acc)), float(np.std(vel))
    name = AXES[axis]
    warnings = []
    weak = [
        f"the {what} varied by {std:.3f} {unit} (std), {std / scale:.3f} of {scale:g} {unit}"
        for what, std, unit, scale in (
            ("acceleration", acc_std, "m/s^2", acc_scale),
            ("velocity", vel_std, "m/s", vel_scale),
        )
        if std < settings.min_excitation * scale
    ]
    excited = not weak
    if weak:
        warnings.append(
            f"{name}: not excited: {' and '.join(weak)} (< {settings.min_excitation:g}); "
            f"fly moves along {name} (missions/examples/excitation.yaml)"
        )
    if excited and cond > settings.max_condition:
        warnings.append(
            f"{name}: badly conditioned fit (condition number {cond:.0f} > {settings.max_condition:g}): "
            "acceleration and velocity moved together; fly moves of several lengths and durations"
        )
    if excited and r2 < settings.min_r2:
        warnings.append(
            f"{name}: the model explains only {100 * r2:.0f} % of the command variance "
            f"(R^2 < {settings.min_r2:g}): unmodelled forces (swing, wind, contact) or a bad log"
        )
    if excited and (a <= 0.0 or b < 0.0):
        warnings.append(f"{name}: not physical (a = {a:.3g}, b = {b:.3g}; need a > 0, b >= 0)")
    elif excited:
        loose = [
            f"{what} = {v:.3g} +- {se:.2g}"
            for what, v, se in (("a", a, a_se), ("b", b, b_se))
            if se > settings.max_rel_error * abs(v)
        ]
        if loose:
            warnings.append(
                f"{name}: not determined to {100 * settings.max_rel_error:.0f} %: {', '.join(loose)} "
                "(standard error); fly longer or larger moves"
            )
    if estimated and settings.max_delay_s - delay < 0.5 * settings.delay_step_s:
        warnings.append(f"{name}: the delay estimate sits at the search limit ({delay:.3f} s)")
    return AxisFit(
        axis=name,
        a=a,
        b=b,
        c=c,
        a_se=a_se,
        b_se=b_se,
        delay_s=float(delay),
        delay_estimated=estimated,
        r2=r2,
        residual_rms=math.sqrt(sse / u.size),
        condition=cond,
        samples=int(u.size),
        duration_s=samples.duration_s,
        acc_std_m_s2=acc_std,
        vel_std_m_s=vel_std,
        u_std=float(np.std(u)),
        a_no_delay=float(coef0[0]),
        b_no_delay=float(coef0[1]),
        excited=excited,
        warnings=tuple(warnings),
    )
