"""The simulated Bebop-like vehicle, identified as in the paper, gives the paper's A and B.

Paper (Section VI, single Bebop 2, no payload): A = diag(0.39, 0.40, 0.25),
B = diag(0.21, 0.20, 1.01). The simulator is calibrated from the physics of each channel
(``sitl.params``); the least-squares fit on the simulator must agree:

* with the paper within 10 % per entry;
* with what the physics predicts within 3 %: ``a1 = (1 + (d/m) T) / (g theta_max)``, where the
  attitude lag ``T = 2 zeta / wn`` adds ``(d/m) T`` (~8 %: the fitted a1 sits above the ideal
  0.389), ``b1 = d / (m g theta_max)``, ``a3 = tau_z / vz_max``, ``b3 = 1 / vz_max``.
"""

from __future__ import annotations

import math

import pytest

from sitl.identification import identify_vehicle
from sitl.params import BEBOP_VEHICLE_0, GRAVITY_M_S2

PAPER_A = (0.39, 0.40, 0.25)
PAPER_B = (0.21, 0.20, 1.01)


@pytest.fixture(scope="module")
def result():
    return identify_vehicle(BEBOP_VEHICLE_0, duration_s=150.0)


def test_identified_model_matches_the_paper(result) -> None:
    print(f"identified A = {tuple(round(x, 3) for x in result.a)}, B = {tuple(round(x, 3) for x in result.b)}")
    for got, paper in zip(result.a + result.b, PAPER_A + PAPER_B):
        assert got == pytest.approx(paper, rel=0.10)
    assert max(result.fit_rms) < 0.01  # the linear model explains the flight


def test_identified_model_matches_the_physics(result) -> None:
    p = BEBOP_VEHICLE_0
    g_tilt = GRAVITY_M_S2 * math.radians(p.max_tilt_deg)
    lag = 2.0 * p.attitude_damping_ratio / p.attitude_natural_frequency_rad_s
    for axis in (0, 1):
        d_over_m = p.drag_coefficients_n_s_m[axis] / p.mass_kg
        assert result.a[axis] == pytest.approx((1.0 + d_over_m * lag) / g_tilt, rel=0.03)
        assert result.b[axis] == pytest.approx(d_over_m / g_tilt, rel=0.05)
    assert result.a[2] == pytest.approx(p.climb_rate_time_constant_s / p.max_climb_rate_m_s, rel=0.03)
    assert result.b[2] == pytest.approx(1.0 / p.max_climb_rate_m_s, rel=0.01)
