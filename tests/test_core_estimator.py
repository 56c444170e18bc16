"""Velocity from timestamped positions: irregular dt, duplicates, order, gaps."""

from __future__ import annotations

import numpy as np
import pytest

from groundstation.core.estimator import (
    VelocityEstimator,
    VelocityEstimatorParams,
    VelocityEstimatorState,
    VelocityMethod,
    update_velocity,
)
from groundstation.core.types import NonFiniteInputError

V = np.array([0.7, -0.3, 0.2])
P0 = np.array([1.0, 2.0, 0.5])


@pytest.mark.parametrize("method", list(VelocityMethod))
def test_constant_velocity_with_irregular_dt(method: VelocityMethod) -> None:
    params = VelocityEstimatorParams(method=method)
    st = VelocityEstimatorState()
    rng = np.random.default_rng(1)
    t = 10.0
    vel = np.zeros(3)
    for _ in range(200):
        t += 0.002 + 0.015 * rng.random()
        vel, st = update_velocity(params, st, t, P0 + V * t)
    np.testing.assert_allclose(vel, V, atol=1e-9)
    assert st.valid


def test_linear_fit_is_exact_on_two_samples_and_first_sample_is_invalid() -> None:
    params = VelocityEstimatorParams()
    vel, st = update_velocity(params, VelocityEstimatorState(), 0.0, P0)
    assert not st.valid and np.all(vel == 0.0)
    vel, st = update_velocity(params, st, 0.01, P0 + 0.01 * V)
    np.testing.assert_allclose(vel, V, atol=1e-12)


def test_duplicate_timestamp_replaces_sample() -> None:
    params = VelocityEstimatorParams()
    st = VelocityEstimatorState()
    for k in range(5):
        _, st = update_velocity(params, st, 0.01 * k, P0 + V * 0.01 * k)
    # a duplicate of the last frame with a corrected position: newer frame wins, no division by zero
    vel, st2 = update_velocity(params, st, 0.04, P0 + V * 0.04)
    assert len(st2.times_s) == len(st.times_s)
    np.testing.assert_allclose(vel, V, atol=1e-9)
    assert np.all(np.isfinite(vel))
    # alpha-beta ignores duplicates
    ab = VelocityEstimatorParams(method=VelocityMethod.ALPHA_BETA)
    s = VelocityEstimatorState()
    _, s = update_velocity(ab, s, 0.0, P0)
    _, s = update_velocity(ab, s, 0.01, P0 + 0.01 * V)
    vel, s2 = update_velocity(ab, s, 0.01, P0 + 5.0)
    assert s2 is s and np.all(np.isfinite(vel))


def test_out_of_order_is_ignored_and_gap_restarts() -> None:
    params = VelocityEstimatorParams(max_gap_s=0.5)
    st = VelocityEstimatorState()
    for k in range(5):
        _vel, st = update_velocity(params, st, 0.01 * k, P0 + V * 0.01 * k)
    _vel2, st2 = update_velocity(params, st, 0.0, P0 + 100.0)
    assert st2 is st
    vel3, st3 = update_velocity(params, st, 5.0, P0)  # long gap
    assert not st3.valid and np.all(vel3 == 0.0) and len(st3.times_s) == 1


def test_window_limits_samples() -> None:
    params = VelocityEstimatorParams(window_s=0.05, max_samples=4)
    st = VelocityEstimatorState()
    for k in range(50):
        _, st = update_velocity(params, st, 0.001 * k, P0)
    assert len(st.times_s) == 4
    params = VelocityEstimatorParams(window_s=0.05, max_samples=100)
    st = VelocityEstimatorState()
    for k in range(50):
        _, st = update_velocity(params, st, 0.01 * k, P0)
    assert st.times_s[-1] - st.times_s[0] <= 0.05 + 1e-12


def test_noise_is_reduced_by_the_fit() -> None:
    rng = np.random.default_rng(2)
    params = VelocityEstimatorParams(window_s=0.05)
    est = VelocityEstimator(params)
    errs = []
    for k in range(2000):
        t = k / 240.0
        vel = est.update(t, P0 + V * t + rng.normal(0.0, 1e-4, 3))
        if k > 20:
            errs.append(vel - V)
    naive = np.sqrt(2) * 1e-4 * 240.0  # noise of a plain two-sample difference
    assert float(np.std(errs)) < 0.25 * naive
    assert est.valid


def test_non_finite_raises() -> None:
    with pytest.raises(NonFiniteInputError, match="pos_m"):
        update_velocity(VelocityEstimatorParams(), VelocityEstimatorState(), 0.0, np.array([0.0, np.nan, 0.0]))
    with pytest.raises(NonFiniteInputError, match="t_s"):
        update_velocity(VelocityEstimatorParams(), VelocityEstimatorState(), float("inf"), P0)
    with pytest.raises(ValueError, match="max_samples"):
        VelocityEstimatorParams(max_samples=1)


def test_batch_feeding_without_intermediate_fits_gives_the_same_estimate() -> None:
    """Feeding frames with fit=False and fitting on the last one equals fitting every frame."""
    from groundstation.core.estimator import VelocityEstimator

    rng = np.random.default_rng(4)
    every, batched = VelocityEstimator(), VelocityEstimator()
    t = 0.0
    for k in range(60):
        t += 1.0 / 120.0 + rng.uniform(0, 1e-3)
        p = np.array([np.sin(t), 0.3 * t, np.cos(2 * t)]) + rng.normal(0, 1e-3, 3)
        v_every = every.update(t, p)
        v_batched = batched.update(t, p, fit=k % 4 == 3)
        if k % 4 == 3:
            assert np.allclose(v_every, v_batched)
    assert every.valid and batched.valid
