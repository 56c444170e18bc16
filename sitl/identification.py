"""Least-squares identification of one simulated vehicle, as in the paper (Sections V, VI).

The paper identifies, per axis and for a single vehicle flying without payload,

    u = A x_dd + B x_d,   A = diag(a1, a2, a3),  B = diag(b1, b2, b3),

with the normalized commands ``u_theta = pitch / max_tilt``, ``u_phi = -roll / max_tilt``
(positive roll tilts thrust to -y, paper eq. 11) and ``u_z = climb_rate / max_climb_rate``, and
finds A = diag(0.39, 0.40, 0.25), B = diag(0.21, 0.20, 1.01) for the Bebop 2.

:func:`identify_vehicle` flies vehicle 0 of a :class:`~sitl.world.World` with both cables
detached (vehicle 1 stays on the floor), feeds open-loop multisine commands on the three
axes at distinct frequencies (heading 0, so ``R_psi`` is the identity), samples the truth
velocity, differentiates it centrally, and solves the three 2-parameter least-squares problems.

What to expect from the physics (the model of each axis is linear, plus lags):

* horizontal: ``x_dd = g tan(theta) - (d/m) x_d`` with ``theta`` the attitude loop's response
  (lag ``T = 2 zeta / wn``). Ideal (no lag): ``a1 = 1 / (g theta_max)``, ``b1 = a1 d / m``.
  The lag adds ``(d/m) T`` to the fitted ``a1`` (relative) and subtracts ``~T w^2 a1`` from
  ``b1`` at excitation frequency ``w``. With slow excitation (periods of 10-60 s, as below) the
  fitted values sit within ~10 % of the ideal ones.
* vertical: the climb-rate loop's reference model gives ``a3 = tau_z / vz_max`` and
  ``b3 = 1 / vz_max``; motor lag and the PI's tracking error add a little to ``a3``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .params import AutopilotKind, QuadrotorParams, WorldParams
from .state import AttitudeSetpoint
from .world import World


@dataclass(frozen=True)
class IdentificationResult:
    """Identified diagonal model ``u = A x_dd + B x_d`` of one vehicle.

    Attributes:
        a: (a1, a2, a3) [u / (m/s^2)]; b: (b1, b2, b3) [u / (m/s)].
        fit_rms: RMS residual of each axis fit, in normalized command units.
        samples: number of samples per axis.
        duration_s: length of the excitation [s].
    """

    a: tuple[float, float, float]
    b: tuple[float, float, float]
    fit_rms: tuple[float, float, float]
    samples: int
    duration_s: float


def _multisine(t: float, amplitude: float, periods_s: tuple[float, ...], phase: float) -> float:
    n = len(periods_s)
    return amplitude / n * sum(math.sin(2.0 * math.pi * t / p + phase + 1.7 * k) for k, p in enumerate(periods_s))


def identify_vehicle(
    vehicle: QuadrotorParams,
    *,
    duration_s: float = 180.0,
    sample_rate_hz: float = 50.0,
    physics_rate_hz: float = 1000.0,
    tilt_amplitude: float = 0.25,
    horizontal_periods_s: tuple[float, ...] = (60.0, 36.0, 20.0, 12.0),
    climb_amplitude: float = 0.4,
    vertical_periods_s: tuple[float, ...] = (12.0, 7.0, 4.0, 2.5),
    seed: int = 0,
) -> IdentificationResult:
    """Fly ``vehicle`` alone with open-loop multisine commands and fit ``u = A x_dd + B x_d``.

    Only climb-rate autopilots have the paper's z channel; the vehicle is flown as one.
    """
    if vehicle.autopilot is not AutopilotKind.CLIMB_RATE:
        vehicle = replace(vehicle, autopilot=AutopilotKind.CLIMB_RATE)
    params = WorldParams(vehicles=(vehicle, vehicle), physics_rate_hz=physics_rate_hz)
    world = World(params, seed=seed)
    world.set_cable_attached(0, False)
    world.set_cable_attached(1, False)
    tilt = math.radians(vehicle.max_tilt_deg)
    vz_max = vehicle.max_climb_rate_m_s
    ticks_per_sample = int(round(physics_rate_hz / sample_rate_hz))
    dt_sample = ticks_per_sample / physics_rate_hz

    # take off to 3 m and settle
    world.set_setpoint(0, AttitudeSetpoint(0.0, 0.0, 0.0, climb_rate_m_s=0.6))
    world.step(int(5.0 * physics_rate_hz))
    world.set_setpoint(0, AttitudeSetpoint(0.0, 0.0, 0.0, climb_rate_m_s=0.0))
    world.step(int(3.0 * physics_rate_hz))

    n = int(duration_s / dt_sample)
    u = np.zeros((n, 3))
    vel = np.zeros((n + 1, 3))
    for k in range(n + 1):
        vel[k] = world.snapshot().vehicles[0].vel_m_s
        if k == n:
            break
        t = k * dt_sample
        u_theta = _multisine(t, tilt_amplitude, horizontal_periods_s, 0.0)
        u_phi = _multisine(t, tilt_amplitude, horizontal_periods_s, 0.9)
        u_z = _multisine(t, climb_amplitude, vertical_periods_s, 0.3)
        u[k] = (u_theta, u_phi, u_z)
        world.set_setpoint(
            0,
            AttitudeSetpoint(
                roll_rad=-u_phi * tilt, pitch_rad=u_theta * tilt, yaw_rad=0.0, climb_rate_m_s=u_z * vz_max
            ),
        )
        world.step(ticks_per_sample)
        if world.crash is not None:
            raise RuntimeError(f"identification flight crashed: {world.crash.reason}")
    # Commands are zero-order held over [t_k, t_k+1); the state responds continuously: use the
    # velocity and acceleration at the centre of each hold interval.
    v_mid = 0.5 * (vel[1:] + vel[:-1])
    acc = (vel[1:] - vel[:-1]) / dt_sample
    skip = int(10.0 / dt_sample)  # let the excitation's transient pass
    a = []
    b = []
    rms = []
    for axis in range(3):
        reg = np.column_stack((acc[skip:, axis], v_mid[skip:, axis]))
        y = u[skip:, axis]
        coef, *_ = np.linalg.lstsq(reg, y, rcond=None)
        a.append(float(coef[0]))
        b.append(float(coef[1]))
        rms.append(float(np.sqrt(np.mean((reg @ coef - y) ** 2))))
    return IdentificationResult(
        a=(a[0], a[1], a[2]),
        b=(b[0], b[1], b[2]),
        fit_rms=(rms[0], rms[1], rms[2]),
        samples=n - skip,
        duration_s=duration_s,
    )
