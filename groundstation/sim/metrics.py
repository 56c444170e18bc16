"""Tracking metrics of a flight: pure functions over logged arrays.

The paper measures the error of the payload's centre of mass (Section VII); "good tracking" is a
position error norm of about 0.26 m and orientation errors of about 10 deg.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

GOOD_TRACKING_ERROR_NORM_M = 0.26
"""The paper's "good tracking": 15 cm per axis, norm 15*sqrt(3) cm (Section VII)."""
GOOD_TRACKING_ORIENTATION_DEG = 10.0


@dataclass(frozen=True)
class ErrorStats:
    """Summary of an error signal over the evaluation window (same unit as the signal)."""

    rms: float
    p95: float
    max: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def error_stats(errors: np.ndarray) -> ErrorStats:
    """RMS, 95th percentile and maximum of the absolute values of ``errors``.

    An empty window gives NaN for each figure (never a made-up zero).
    """
    e = np.abs(np.asarray(errors, dtype=float).ravel())
    if e.size == 0:
        return ErrorStats(math.nan, math.nan, math.nan)
    return ErrorStats(
        rms=float(np.sqrt(np.mean(e * e))),
        p95=float(np.percentile(e, 95.0)),
        max=float(np.max(e)),
    )


def wrapped_difference(a_rad: np.ndarray, b_rad: np.ndarray) -> np.ndarray:
    """``a - b`` on the circle, in [-pi, pi)."""
    d = np.asarray(a_rad, dtype=float) - np.asarray(b_rad, dtype=float)
    return np.asarray((d + np.pi) % (2.0 * np.pi) - np.pi, dtype=float)


def recovery_time_s(
    t_s: np.ndarray, error: np.ndarray, event_t_s: float, baseline: float, *, hold_s: float = 1.0
) -> float:
    """Time after ``event_t_s`` until ``error`` is back at or below ``baseline`` for ``hold_s``.

    Returns ``inf`` if it never recovers within the record.
    """
    t = np.asarray(t_s, dtype=float)
    e = np.asarray(error, dtype=float)
    after = t >= event_t_s
    t_after, e_after = t[after], e[after]
    ok_since: float | None = None
    for ti, ei in zip(t_after, e_after):
        if ei <= baseline:
            if ok_since is None:
                ok_since = ti
            if ti - ok_since >= hold_s:
                return float(ok_since - event_t_s)
        else:
            ok_since = None
    return math.inf
