"""Tracking metrics: statistics, angles on the circle, recovery after an event."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groundstation.sim.metrics import error_stats, recovery_time_s, wrapped_difference


def test_error_stats_known_values() -> None:
    s = error_stats(np.array([3.0, -4.0, 0.0, 0.0]))
    assert s.rms == pytest.approx(2.5)
    assert s.max == 4.0
    assert s.p95 == pytest.approx(np.percentile([3, 4, 0, 0], 95))


def test_empty_window_is_nan_not_zero() -> None:
    s = error_stats(np.zeros(0))
    assert math.isnan(s.rms) and math.isnan(s.p95) and math.isnan(s.max)


def test_angle_difference_on_the_circle() -> None:
    d = wrapped_difference(np.array([math.pi - 0.1, -math.pi + 0.1]), np.array([-math.pi + 0.1, math.pi - 0.1]))
    assert np.allclose(d, [-0.2, 0.2])


def test_recovery_time_needs_the_error_to_stay_down() -> None:
    t = np.arange(0.0, 20.0, 0.1)
    err = np.where((t >= 10.0) & (t < 12.0), 0.5, 0.01)
    err[(t >= 12.5) & (t < 12.8)] = 0.3  # a relapse restarts the hold
    assert recovery_time_s(t, err, 10.0, baseline=0.02, hold_s=1.0) == pytest.approx(2.8, abs=0.11)
    assert math.isinf(recovery_time_s(t, np.full_like(t, 0.5), 10.0, baseline=0.02))
