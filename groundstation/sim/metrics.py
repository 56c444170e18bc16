"""Tracking metrics of a flight: pure functions over logged arrays.

The paper measures the error of the payload's centre of mass (Section VII); "good tracking" is a
position error norm of about 0.26 m and orientation errors of about 10 deg.

The series-based part of a flight's summary lives here, shared by ``groundstation sim`` (the
arrays in memory) and ``groundstation log`` (the arrays read back from a flight log), so that both
report the same figures: :func:`tracking_metrics` (error statistics over the evaluation window),
:func:`mass_event_recovery` and :func:`named_params`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from groundstation.mission.events import AddMass

GOOD_TRACKING_ERROR_NORM_M = 0.26
"""The paper's "good tracking": 15 cm per axis, norm 15*sqrt(3) cm (Section VII)."""
GOOD_TRACKING_ORIENTATION_DEG = 10.0
RECOVERY_FLOOR_M = 0.02
"""Recovery after a mass event: back below the pre-event p95 error (:data:`RECOVERY_BASELINE_S`
before), or this [m] if that is smaller (so an accurate controller is not failed for a sub-2-cm
residual)."""
RECOVERY_BASELINE_S = 10.0
"""How long before a mass event the baseline error is taken over [s]."""
TILT_AT_LIMIT_TOLERANCE = 0.98
"""A commanded tilt within 2 % of the vehicle's ``max_tilt_deg`` counts as at the limit (the
combined-tilt limiter leaves a small margin below it, ``core/command_mapping.py``)."""
SUSTAINED_TILT_AT_LIMIT = 0.1
"""A vehicle whose commanded tilt sits at its limit for more than this fraction of the evaluation
window is flagged: a loop that saturates that long is not tracking, it is oscillating or short of
authority (a limit cycle of the vehicles against a heavy load can keep the payload error small
while they orbit at full tilt, docs/tuning.md section 3)."""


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

    NaN values (not measured, e.g. the payload out of sight of the motion capture) are left out;
    an empty window, or one with nothing measured, gives NaN for each figure (never a made-up zero).
    """
    e = np.abs(np.asarray(errors, dtype=float).ravel())
    e = e[~np.isnan(e)]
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


def tracking_metrics(series: Mapping[str, np.ndarray], window_s: tuple[float, float]) -> dict[str, Any]:
    """Error statistics of a flight over the evaluation window ``window_s`` (mission clock [s]).

    ``series`` needs ``mission_t_s``, ``payload_error_norm_m``, ``payload_yaw_rad``,
    ``payload_des_yaw_rad``, ``payload_pitch_rad`` and ``payload_des_pitch_rad`` (one value per
    control cycle; a missing ``mission_t_s`` counts as no cycle). Returns, in this order, the keys
    ``evaluation_window_s``, ``evaluation_covered`` (fraction of the window flown, 3 decimals),
    ``payload_error_norm_m`` [m], ``payload_yaw_error_deg`` and ``payload_pitch_error_deg`` [deg],
    each ``{rms, p95, max}``.
    """
    start_s, end_s = window_s
    mt = np.asarray(series.get("mission_t_s", np.zeros(0)), dtype=float)
    window = (mt >= start_s) & (mt <= end_s)
    if mt.size:
        err = series["payload_error_norm_m"][window]
        yaw_err = np.degrees(wrapped_difference(series["payload_yaw_rad"], series["payload_des_yaw_rad"]))[window]
        pitch_err = np.degrees(series["payload_pitch_rad"] - series["payload_des_pitch_rad"])[window]
    else:
        err = yaw_err = pitch_err = np.zeros(0)
    eval_duration = end_s - start_s
    flown_eval_s = float(mt[window][-1] - mt[window][0]) if np.any(window) else 0.0
    return {
        "evaluation_window_s": [start_s, end_s],
        "evaluation_covered": round(flown_eval_s / eval_duration, 3) if eval_duration > 0 else 0.0,
        "payload_error_norm_m": error_stats(err).as_dict(),
        "payload_yaw_error_deg": error_stats(yaw_err).as_dict(),
        "payload_pitch_error_deg": error_stats(pitch_err).as_dict(),
    }


def tilt_limit_thresholds(max_tilt_rad: float) -> tuple[float, float]:
    """What a command at the limit ``max_tilt_rad`` reaches: either angle alone at least the first,
    or ``cos(roll) cos(pitch)`` (the cosine of the combined tilt) at most the second, within
    :data:`TILT_AT_LIMIT_TOLERANCE` of the limit (so that it holds for both the combined and the
    paper's per-axis limiter)."""
    edge = TILT_AT_LIMIT_TOLERANCE * max_tilt_rad
    return edge, math.cos(edge)


def command_at_tilt_limit(roll_rad: float, pitch_rad: float, thresholds: tuple[float, float]) -> bool:
    """Whether one command's tilt is at the limit of :func:`tilt_limit_thresholds` (NaN: no); the
    criterion of :func:`tilt_at_limit`, per cycle (the dashboard's live figure, ``cycle.py``)."""
    edge, cos_edge = thresholds
    return abs(roll_rad) >= edge or abs(pitch_rad) >= edge or math.cos(roll_rad) * math.cos(pitch_rad) <= cos_edge


def tilt_at_limit(
    series: Mapping[str, np.ndarray], window_s: tuple[float, float], max_tilt_rad: Sequence[float | None]
) -> list[float | None]:
    """Per vehicle, the fraction of the evaluation window's control cycles whose commanded tilt is
    at the vehicle's limit (:func:`command_at_tilt_limit`; 3 decimals).

    ``series`` needs ``mission_t_s`` and ``cmd{i}_roll_rad``, ``cmd{i}_pitch_rad``; ``max_tilt_rad``
    is each vehicle's ``max_tilt_deg`` in radians. None for a vehicle whose limit is unknown or
    which has no finite command in the window.
    """
    mt = np.asarray(series.get("mission_t_s", np.zeros(0)), dtype=float)
    window = (mt >= window_s[0]) & (mt <= window_s[1])
    out: list[float | None] = []
    for i, limit in enumerate(max_tilt_rad):
        roll = series.get(f"cmd{i}_roll_rad")
        pitch = series.get(f"cmd{i}_pitch_rad")
        if limit is None or not limit > 0.0 or roll is None or pitch is None or not mt.size:
            out.append(None)
            continue
        r = np.asarray(roll, dtype=float)[window]
        p = np.asarray(pitch, dtype=float)[window]
        sent = np.isfinite(r) & np.isfinite(p)
        if not np.any(sent):
            out.append(None)
            continue
        r, p = r[sent], p[sent]
        edge, cos_edge = tilt_limit_thresholds(limit)
        at = (np.abs(r) >= edge) | (np.abs(p) >= edge) | (np.cos(r) * np.cos(p) <= cos_edge)
        out.append(round(float(np.mean(at)), 3))
    return out


def sustained_tilt_at_limit(fractions: Sequence[float | None]) -> list[int]:
    """The vehicles (indices) whose tilt sat at its limit for more than
    :data:`SUSTAINED_TILT_AT_LIMIT` of the window."""
    return [i for i, f in enumerate(fractions) if f is not None and f > SUSTAINED_TILT_AT_LIMIT]


def mass_event_recovery(
    mission_t_s: np.ndarray, error_norm_m: np.ndarray, events: Iterable[object]
) -> list[dict[str, Any]]:
    """Recovery after each added mass (the :class:`AddMass` among ``events``; mission clock [s]).

    For each mass with cycles in the :data:`RECOVERY_BASELINE_S` before it: ``t_s``, ``mass_kg``,
    ``baseline_p95_m`` (the p95 error before it, at least :data:`RECOVERY_FLOOR_M`; 4 decimals) and
    ``recovery_s`` (:func:`recovery_time_s` to that baseline, 2 decimals; None: never recovered).
    """
    t = np.asarray(mission_t_s, dtype=float)
    err = np.asarray(error_norm_m, dtype=float)
    recoveries: list[dict[str, Any]] = []
    for ev in events:
        if isinstance(ev, AddMass) and t.size:
            before = (t >= ev.t_s - RECOVERY_BASELINE_S) & (t < ev.t_s)
            if np.any(before):
                baseline = max(error_stats(err[before]).p95, RECOVERY_FLOOR_M)
                rec = recovery_time_s(t, err, ev.t_s, baseline)
                recoveries.append(
                    {
                        "t_s": ev.t_s,
                        "mass_kg": ev.mass_kg,
                        "baseline_p95_m": round(baseline, 4),
                        "recovery_s": None if math.isinf(rec) else round(rec, 2),
                    }
                )
    return recoveries


def named_params(names: Sequence[str], values: Sequence[float] | np.ndarray) -> dict[str, float]:
    """Adapted parameters by name, 6 decimals (``params_initial`` / ``params_final``)."""
    return {n: round(float(x), 6) for n, x in zip(names, values)}


def flight_summary(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """The flat figures benchmarks tabulate from one flight's ``sim --json`` metrics: crash,
    coverage, payload error norm RMS/p95/max [m], yaw and pitch error RMS/max [deg], and the larger
    of the two vehicles' fractions of the window at the tilt limit (None: not known)."""
    err, yaw, pitch = (metrics[k] for k in ("payload_error_norm_m", "payload_yaw_error_deg", "payload_pitch_error_deg"))
    return {
        "crashed": bool(metrics["crashed"]),
        "crash_reason": metrics["crash_reason"],
        "covered": metrics["evaluation_covered"],
        "rms": err["rms"],
        "p95": err["p95"],
        "max": err["max"],
        "yaw_rms": yaw["rms"],
        "yaw_max": yaw["max"],
        "pitch_rms": pitch["rms"],
        "pitch_max": pitch["max"],
        "tilt_at_limit": max((f for f in metrics.get("tilt_at_limit", []) if f is not None), default=None),
    }
