"""Velocity from timestamped positions (motion capture measures no velocity).

Two methods, both pure (state in, state out) and driven by the samples' own timestamps:

* ``linear_fit`` (default): least-squares slope of position over time for the samples of the
  last ``window_s`` (at most ``max_samples``). Irregular spacing is handled by the fit itself.
  For constant acceleration the slope is the velocity at the window's mean time, i.e. the
  estimate lags by about half the window (25 ms for the default 50 ms).
* ``alpha_beta``: predict ``p + v dt``, correct with gains ``alpha`` (position) and
  ``beta / dt`` (velocity).

Timestamps: a sample with the same timestamp as the last one replaces it in the linear fit
(the newer frame wins) and is ignored by the alpha-beta filter; an older sample is ignored; after a gap longer than ``max_gap_s`` the history restarts
and the estimate is invalid (zero) until two samples are available again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from groundstation.core.types import NonFiniteInputError
from groundstation.core.validation import choice, integer, non_negative, positive, validate_fields

_MIN_DT_S = 1e-6


class VelocityMethod(str, Enum):
    """Velocity estimation method."""

    LINEAR_FIT = "linear_fit"
    ALPHA_BETA = "alpha_beta"


@dataclass(frozen=True)
class VelocityEstimatorParams:
    """Settings of the velocity estimator.

    Attributes:
        method: ``linear_fit`` or ``alpha_beta``.
        window_s: fit window [s] (linear fit).
        max_samples: most samples in the fit (linear fit).
        alpha, beta: alpha-beta filter gains, ``0 < alpha <= 1``, ``0 <= beta < 2``.
        max_gap_s: a longer gap between samples restarts the estimator [s].
    """

    method: VelocityMethod = choice(VelocityMethod, VelocityMethod.LINEAR_FIT)
    window_s: float = positive(0.05)
    max_samples: int = integer(12, ge=2)
    alpha: float = positive(0.5, le=1.0)
    beta: float = non_negative(0.15, lt=2.0)
    max_gap_s: float = positive(0.5)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True, eq=False)
class VelocityEstimatorState:
    """Memory of the estimator.

    Attributes:
        times_s: timestamps of the kept samples (linear fit), oldest first [s].
        position_rows: the kept positions, one (x, y, z) per sample [m] (plain floats: the
            estimator runs for every frame of every body, and small arrays cost more than they save).
        pos_m: filtered position (alpha-beta) or latest position [m].
        vel_m_s: current velocity estimate [m/s].
        valid: whether ``vel_m_s`` is based on at least two samples.
    """

    times_s: tuple[float, ...] = ()
    position_rows: tuple[tuple[float, float, float], ...] = ()
    pos_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    vel_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    valid: bool = False

    @property
    def t_s(self) -> float | None:
        """Time of the latest accepted sample, or None."""
        return self.times_s[-1] if self.times_s else None

    @property
    def positions_m(self) -> np.ndarray:
        """The kept positions as an array, shape (n, 3) [m]."""
        return np.array(self.position_rows, dtype=float).reshape(len(self.position_rows), 3)


def _linear_fit(times: tuple[float, ...], rows: tuple[tuple[float, float, float], ...]) -> np.ndarray:
    """Least-squares slope of each coordinate over time (plain floats; n is small)."""
    n = len(times)
    t_mean = sum(times) / n
    tc = [t - t_mean for t in times]
    den = sum(c * c for c in tc)
    if den <= 0.0:
        return np.zeros(3)
    slope = []
    for k in range(3):
        m = sum(r[k] for r in rows) / n
        slope.append(sum(c * (r[k] - m) for c, r in zip(tc, rows)) / den)
    return np.array(slope)


def update_velocity(
    params: VelocityEstimatorParams,
    state: VelocityEstimatorState,
    t_s: float,
    pos_m: np.ndarray,
    *,
    fit: bool = True,
) -> tuple[np.ndarray, VelocityEstimatorState]:
    """Add one timestamped position sample; return ``(velocity [m/s], new state)``.

    With ``fit=False`` (linear fit only) the sample is stored but the fit is not recomputed: the
    returned velocity is the previous estimate. Feed a batch of frames with ``fit=False`` and the
    last one with ``fit=True`` to get the same result at a fraction of the cost.
    """
    p = np.array(pos_m, dtype=float).reshape(3)
    px, py, pz = p.tolist()
    if not math.isfinite(t_s):
        raise NonFiniteInputError("t_s is not finite")
    if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)):
        raise NonFiniteInputError("pos_m is not finite")
    times = state.times_s
    rows = state.position_rows
    last = state.t_s
    if last is not None:
        if t_s < last:
            return state.vel_m_s, state  # out of order: ignore
        if t_s - last > params.max_gap_s:
            times, rows, last = (), (), None  # restart after a gap
    if last is not None and t_s - last < _MIN_DT_S:
        if params.method is VelocityMethod.ALPHA_BETA:
            return state.vel_m_s, state  # duplicate: the filter already used this instant
        # Duplicate timestamp: the newer frame replaces the previous one.
        times = times[:-1]
        rows = rows[:-1]

    if params.method is VelocityMethod.LINEAR_FIT:
        times = times + (float(t_s),)
        rows = rows + ((px, py, pz),)
        t0 = float(t_s) - params.window_s
        first = 0
        while first < len(times) - 2 and (times[first] < t0 - 1e-12 or len(times) - first > params.max_samples):
            first += 1
        times = times[first:]
        rows = rows[first:]
        if not fit:
            new = VelocityEstimatorState(times, rows, p, state.vel_m_s, state.valid and len(times) >= 2)
            return state.vel_m_s, new
        if len(times) >= 2:
            vel, valid = _linear_fit(times, rows), True
        else:
            vel, valid = np.zeros(3), False
        new = VelocityEstimatorState(times, rows, p, vel, valid)
        return vel, new

    # alpha-beta filter (keeps only the latest timestamp)
    if not times:
        new = VelocityEstimatorState((float(t_s),), ((px, py, pz),), p, np.zeros(3), False)
        return new.vel_m_s, new
    dt = float(t_s) - times[-1]
    pred = state.pos_m + state.vel_m_s * dt
    resid = p - pred
    pos = pred + params.alpha * resid
    vel = state.vel_m_s + (params.beta / dt) * resid
    if not state.valid:
        vel = (p - state.pos_m) / dt  # second sample: plain difference
        pos = p
    new = VelocityEstimatorState((float(t_s),), ((px, py, pz),), pos, vel, True)
    return vel, new


class VelocityEstimator:
    """Small stateful wrapper of :func:`update_velocity` for glue code (one per vehicle)."""

    def __init__(self, params: VelocityEstimatorParams | None = None) -> None:
        self.params = params or VelocityEstimatorParams()
        self.state = VelocityEstimatorState()

    def update(self, t_s: float, pos_m: np.ndarray, *, fit: bool = True) -> np.ndarray:
        """Add a sample, return the velocity estimate [m/s] (see :func:`update_velocity` for ``fit``)."""
        vel, self.state = update_velocity(self.params, self.state, t_s, pos_m, fit=fit)
        return vel

    @property
    def valid(self) -> bool:
        """Whether the estimate is based on at least two samples."""
        return self.state.valid
