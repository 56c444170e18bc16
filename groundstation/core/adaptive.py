"""Adaptive dynamic compensator, per vehicle (paper Section V, eqs. (15)-(20)).

Model eq. (15), in the world frame: ``w = A x_ddot + B x_dot (+ c)`` where ``w = R_psi u`` is
the "virtual" command (world axes) and ``u = [u_theta, u_phi, u_z]`` the normalized command
the vehicle receives. Control law eqs. (16)-(17):
``w = G(x_ddot_ref, x_dot) Theta_hat + kappa_D v`` with ``v = x_ref_dot - x_dot`` (eq. (13)),
regressor eq. (18), and adaptation eq. (19): ``Theta_hat_dot = kappa_Theta G^T v``.

Parameter order: ``[a1, b1, a2, b2, a3, b3]``; with bias terms ``[a1, b1, a2, b2, a3, b3,
c1, c2, c3]`` where ``G`` gains three identity columns (constant terms: payload weight, steady
wind, trim), so ``w = A x_ddot_ref + B x_dot + c + kappa_D v``.

Yaw, ``R_psi^{-1}``: the small-angle model eq. (14) gives ``[x_dd, y_dd] ~ M [theta, phi]`` with
``M = [[c_psi, s_psi], [s_psi, -c_psi]]``, its own inverse, so
``u_theta = c_psi w_x + s_psi w_y``, ``u_phi = s_psi w_x - c_psi w_y``, ``u_z = w_z``.

``kappa_Theta`` is diagonal with one gain per parameter (the paper's "3x3" is a typo).
"""

from __future__ import annotations

import math

import numpy as np

from groundstation.core.params import (
    AdaptationTimeBase,
    ControllerParams,
    ParameterBounds,
    VehicleModel,
)

AXIS_OF_PARAMETER = (0, 0, 1, 1, 2, 2, 0, 1, 2)
"""World axis (x=0, y=1, z=2) each parameter belongs to."""


def regressor(x_ddot_ref: np.ndarray, x_dot: np.ndarray, bias_terms: bool = False) -> np.ndarray:
    """Regressor ``G(x_ddot_ref, x_dot)`` of eq. (18): 3x6, or 3x9 with bias columns."""
    n = 9 if bias_terms else 6
    g = np.zeros((3, n))
    for k in range(3):
        g[k, 2 * k] = x_ddot_ref[k]  # eq. (18)
        g[k, 2 * k + 1] = x_dot[k]
        if bias_terms:
            g[k, 6 + k] = 1.0
    return g


def virtual_command(theta: np.ndarray, g: np.ndarray, v: np.ndarray, kappa_d: np.ndarray) -> np.ndarray:
    """World-frame command ``w = G Theta_hat + kappa_D v`` (eq. (17) before ``R_psi^{-1}``)."""
    return g @ theta + kappa_d * v  # eq. (17)


def world_to_body(w: np.ndarray, yaw_rad: float) -> np.ndarray:
    """``u = R_psi^{-1} w`` (eq. (16)): ``[c w_x + s w_y, s w_x - c w_y, w_z]``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([c * w[0] + s * w[1], s * w[0] - c * w[1], w[2]])


def body_to_world(u: np.ndarray, yaw_rad: float) -> np.ndarray:
    """``w = R_psi u`` (the same matrix: it is its own inverse)."""
    return world_to_body(u, yaw_rad)


def initial_theta(vehicle: VehicleModel, params: ControllerParams) -> np.ndarray:
    """Initial ``Theta_hat``: ``params.theta_initial`` or the vehicle's identified A, B (+ zero bias)."""
    if params.theta_initial:
        return np.array(params.theta_initial, dtype=float)
    a, b = vehicle.identified_a, vehicle.identified_b
    theta = [a[0], b[0], a[1], b[1], a[2], b[2]]
    if params.bias_terms:
        theta += [0.0, 0.0, 0.0]
    return np.array(theta, dtype=float)


def adapt(
    theta: np.ndarray,
    g: np.ndarray,
    v: np.ndarray,
    dt_s: float,
    params: ControllerParams,
    theta_nominal: np.ndarray,
    frozen_axes: tuple[bool, bool, bool] = (False, False, False),
) -> np.ndarray:
    """One update of eq. (19) with the configured time base and bounds.

    ``per_second``: ``Theta += kappa_Theta G^T v dt`` (right rectangle over the interval since
    the previous measurement, regressor and error of this measurement). ``per_sample``:
    ``Theta += kappa_Theta G^T v`` for every new measurement (``dt_s > 0``).

    Bounds: ``projection`` clips to ``[theta_min, theta_max]`` (for a box and a diagonal
    ``kappa_Theta`` this is the projection in the ``kappa_Theta^{-1}`` metric, so it never
    increases the parameter term of eq. (20) when the true parameters lie in the box);
    ``sigma`` adds leakage ``-sigma (Theta - Theta_nominal)``, integrated exactly.
    Parameters of a frozen axis are held (no adaptation, no leakage).

    Args:
        theta: current estimate (6 or 9).
        g: regressor eq. (18) of this measurement.
        v: velocity error eq. (13) [m/s] of this vehicle.
        dt_s: time since the previous measurement [s]; ``<= 0`` means no new sample.
        params: gains, time base and bounds.
        theta_nominal: leakage target (the initial estimate).
        frozen_axes: per world axis, whether adaptation is held (saturation).
    """
    if dt_s <= 0.0:
        return theta
    step = dt_s if params.adaptation_time_base is AdaptationTimeBase.PER_SECOND else 1.0
    kappa = np.asarray(params.kappa_theta, dtype=float)
    new = theta + step * kappa * (g.T @ v)  # eq. (19)
    if params.parameter_bounds is ParameterBounds.SIGMA:
        decay = math.exp(-params.sigma_per_s * step)
        new = theta_nominal + (new - theta_nominal) * decay
    elif params.parameter_bounds is ParameterBounds.PROJECTION:
        new = np.minimum(np.maximum(new, np.asarray(params.theta_min)), np.asarray(params.theta_max))
    if any(frozen_axes):
        for i in range(new.shape[0]):
            if frozen_axes[AXIS_OF_PARAMETER[i]]:
                new[i] = theta[i]
    return new


def lyapunov(v: np.ndarray, theta_tilde: np.ndarray, a_diag: np.ndarray, kappa_theta: np.ndarray) -> float:
    """Eq. (20): ``V = v^T A v / 2 + Theta_tilde^T kappa_Theta^{-1} Theta_tilde / 2`` (one vehicle)."""
    return 0.5 * float(v @ (a_diag * v)) + 0.5 * float(theta_tilde @ (theta_tilde / kappa_theta))
