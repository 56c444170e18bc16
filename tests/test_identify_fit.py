"""The least-squares fit of ``groundstation.identify.fit`` on synthetic flights with a known model.

The plant is the paper's model itself, ``a x_dd + b x_d = u(t - T)`` per axis, integrated finely
under commands held between control cycles (zero-order hold), so the fit must find ``a``, ``b``
and the delay ``T`` almost exactly; noise, irregular sampling and several runs must not change that.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from groundstation.identify.fit import FitSettings, Run, fit_vehicle, pendulum_period_s

A = (0.39, 0.40, 0.25)
B = (0.18, 0.17, 1.0)


def _flight(
    *,
    delay_s: tuple[float, float, float] = (0.18, 0.18, 0.0),
    duration_s: float = 90.0,
    rate_hz: float = 30.0,
    jitter: float = 0.0,
    noise_m_s: float = 0.0,
    yaw_rad: float = 0.0,
    z_moves: bool = True,
    seed: int = 0,
) -> Run:
    """One vehicle flying the exact model under random held commands (heading ``yaw_rad``)."""
    rng = np.random.default_rng(seed)
    n = int(duration_s * rate_hz)
    steps = (1.0 + jitter * rng.uniform(-1.0, 1.0, n - 1)) / rate_hz
    t = np.concatenate(([0.0], np.cumsum(steps)))
    # commands: smooth random moves (sums of sines at several periods) plus steps held 1-3 s
    u = np.zeros((n, 3))
    for j in range(3):
        for period in (11.0, 5.3, 2.9, 1.7):
            u[:, j] += 0.08 * np.sin(2 * math.pi * t / period + rng.uniform(0, 2 * math.pi))
        level, until = 0.0, 0.0
        for k in range(n):
            if t[k] >= until:
                level, until = rng.uniform(-0.15, 0.15), t[k] + rng.uniform(1.0, 3.0)
            u[k, j] += level
    if not z_moves:
        u[:, 2] = 0.0
    # integrate the heading-frame velocity at 1 kHz: a v' + b v = u(t - T), u held between samples
    dt = 1e-3
    fine = np.arange(0.0, t[-1] + dt, dt)
    v = np.zeros((fine.size, 3))
    for j in range(3):
        idx = np.searchsorted(t, fine - delay_s[j], side="right") - 1
        held = np.where(idx >= 0, u[np.clip(idx, 0, n - 1), j], 0.0)
        decay = math.exp(-B[j] / A[j] * dt)
        for k in range(1, fine.size):
            v[k, j] = v[k - 1, j] * decay + held[k - 1] / B[j] * (1.0 - decay)
    vel_h = np.column_stack([np.interp(t, fine, v[:, j]) for j in range(3)])
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    vel_w = np.column_stack((c * vel_h[:, 0] - s * vel_h[:, 1], s * vel_h[:, 0] + c * vel_h[:, 1], vel_h[:, 2]))
    vel_w = vel_w + noise_m_s * rng.standard_normal(vel_w.shape)
    return Run(t, u, vel_w, np.full(n, yaw_rad), "synthetic")


@pytest.fixture(scope="module")
def clean() -> Run:
    return _flight()


def test_recovers_a_b_and_the_delay(clean: Run) -> None:
    fit = fit_vehicle([clean], FitSettings(xy_window_s=0.2))
    for k, ax in enumerate(fit.axes):
        assert ax.a == pytest.approx(A[k], rel=0.01), ax
        assert ax.b == pytest.approx(B[k], rel=0.01), ax
        assert ax.r2 > 0.999
        assert ax.condition < 3.0
        assert ax.usable and not ax.warnings
    assert fit.axes[0].delay_s == pytest.approx(0.18, abs=0.005)
    assert fit.axes[0].delay_estimated and not fit.axes[2].delay_estimated


def test_the_fit_without_the_delay_is_biased(clean: Run) -> None:
    """Open loop, ``u(t) = a x_dd(t + T) + b x_d(t + T)``: to second order in ``T`` at frequency ``w``,
    ``a_0 = a + b T - a T^2 w^2 / 2`` and ``b_0 = b - a T w^2``. With this flight's periods (1.7-11 s)
    the two terms of ``a_0`` cancel, and ``b`` is a third low."""
    fit = fit_vehicle([clean], FitSettings(xy_window_s=0.2, xy_delay_s=0.0))
    ax = fit.axes[0]
    assert ax.b < B[0] * 0.8
    assert ax.r2 < 0.99
    assert ax.b_no_delay == ax.b and not ax.delay_estimated


def test_the_wide_horizontal_window_changes_nothing_on_the_exact_model(clean: Run) -> None:
    """The filter is applied alike to both sides: on an exact model it cannot bias the fit."""
    fit = fit_vehicle([clean], FitSettings(), cable_length_m=1.15)
    assert fit.axes[0].a == pytest.approx(A[0], rel=0.01)
    assert fit.axes[1].b == pytest.approx(B[1], rel=0.01)
    assert fit.notes and f"{pendulum_period_s(1.15):.2f} s" in fit.notes[0]


def test_noise_jitter_heading_and_several_runs() -> None:
    """Measured velocity noise, a jittery control clock and a vehicle heading 60 deg."""
    runs = [_flight(jitter=0.3, noise_m_s=0.01, yaw_rad=math.radians(60.0), seed=s, duration_s=60.0) for s in (1, 2)]
    fit = fit_vehicle(runs, FitSettings())
    for k, ax in enumerate(fit.axes):
        assert ax.a == pytest.approx(A[k], rel=0.05), ax
        assert ax.b == pytest.approx(B[k], rel=0.05), ax
    assert fit.axes[0].duration_s > 110.0


def test_an_axis_that_never_moves_is_not_excited() -> None:
    fit = fit_vehicle([_flight(z_moves=False, noise_m_s=0.002)], FitSettings())
    z = fit.axes[2]
    assert not z.excited and not z.usable
    assert len(z.warnings) == 1 and z.warnings[0].startswith("z: not excited")
    assert fit.axes[0].usable and fit.axes[1].usable


def test_too_little_data_is_one_error() -> None:
    from groundstation.identify.fit import FitError

    short = _flight(duration_s=1.0)
    with pytest.raises(FitError, match="no stretch of the flight is long enough"):
        fit_vehicle([short], FitSettings())


def test_settings_refuse_a_delay_beyond_the_search() -> None:
    with pytest.raises(ValueError, match="xy_delay_s"):
        FitSettings(xy_delay_s=0.8)
    with pytest.raises(ValueError, match="smoothing_s"):
        FitSettings(smoothing_s=-1.0)


def test_acceleration_and_velocity_moving_together_is_a_badly_conditioned_fit() -> None:
    """An exponential speed-up has ``x_dd`` proportional to ``x_d + const``: a and b cannot be told apart."""
    t = np.arange(0.0, 12.0, 1.0 / 30.0)
    v = 0.3 * (np.exp(t / 5.0) - 1.0)
    vel = np.column_stack((v, v, v))
    u = 0.39 * np.gradient(vel, t, axis=0) + 0.18 * vel
    fit = fit_vehicle([Run(t, u, vel, np.zeros(t.size))], FitSettings(xy_window_s=0.2, xy_delay_s=0.0))
    assert fit.axes[0].condition > 20.0
    assert any("badly conditioned" in w for w in fit.axes[0].warnings)
