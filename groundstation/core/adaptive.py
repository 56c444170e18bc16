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

:class:`AdaptiveCompensator` puts eqs. (16)-(19) together as the controller's
:class:`~groundstation.core.compensator.Compensator` for one vehicle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groundstation.core.compensator import NO_FROZEN_AXES, CompensatorInput, CompensatorOutput
from groundstation.core.params import (
    AdaptationTimeBase,
    ControllerParams,
    ParameterBounds,
    VehicleModel,
)
from groundstation.core.types import record

AXIS_OF_PARAMETER = (0, 0, 1, 1, 2, 2, 0, 1, 2)
"""World axis (x=0, y=1, z=2) each parameter belongs to."""


def _template(bias_terms: bool) -> np.ndarray:
    g = np.zeros((3, 9 if bias_terms else 6))
    if bias_terms:
        g[0, 6] = g[1, 7] = g[2, 8] = 1.0
    g.flags.writeable = False
    return g


_G_TEMPLATES = (_template(False), _template(True))
"""The constant part of eq. (18) (zeros, and the bias columns' identity), copied per call."""


def regressor(x_ddot_ref: np.ndarray, x_dot: np.ndarray, bias_terms: bool = False) -> np.ndarray:
    """Regressor ``G(x_ddot_ref, x_dot)`` of eq. (18): 3x6, or 3x9 with bias columns."""
    a0, a1, a2 = np.asarray(x_ddot_ref, dtype=float).tolist()
    d0, d1, d2 = np.asarray(x_dot, dtype=float).tolist()
    g = _G_TEMPLATES[bias_terms].copy()  # eq. (18): rows [a0, d0, 0 ...], [0, 0, a1, d1, ...], ...
    g[0, 0] = a0
    g[0, 1] = d0
    g[1, 2] = a1
    g[1, 3] = d1
    g[2, 4] = a2
    g[2, 5] = d2
    return g


def virtual_command(theta: np.ndarray, g: np.ndarray, v: np.ndarray, kappa_d: np.ndarray) -> np.ndarray:
    """World-frame command ``w = G Theta_hat + kappa_D v`` (eq. (17) before ``R_psi^{-1}``)."""
    w: np.ndarray = g @ theta + kappa_d * v  # eq. (17)
    return w


def world_to_body(w: np.ndarray, yaw_rad: float) -> np.ndarray:
    """``u = R_psi^{-1} w`` (eq. (16)): ``[c w_x + s w_y, s w_x - c w_y, w_z]``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    w0, w1, w2 = np.asarray(w, dtype=float).tolist()
    return np.array([c * w0 + s * w1, s * w0 - c * w1, w2])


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


_ARRAYS: dict[tuple[float, ...], np.ndarray] = {}


def _array(values: tuple[float, ...]) -> np.ndarray:
    """A config tuple as a read-only float array, converted once (not on every cycle)."""
    arr = _ARRAYS.get(values)
    if arr is None:
        if len(_ARRAYS) > 256:  # bounded: configs are few
            _ARRAYS.clear()
        arr = np.array(values, dtype=float)
        arr.flags.writeable = False
        _ARRAYS[values] = arr
    return arr


def _gtv(g: np.ndarray, v: np.ndarray) -> list[float]:
    """``G^T v`` of eq. (19) on plain floats: ``[a0 v0, d0 v0, a1 v1, d1 v1, a2 v2, d2 v2 (, v0, v1, v2)]``
    (one non-zero entry of ``G`` per column, eq. (18))."""
    r0, r1, r2 = g.tolist()
    v0, v1, v2 = v.tolist()
    out = [r0[0] * v0, r0[1] * v0, r1[2] * v1, r1[3] * v1, r2[4] * v2, r2[5] * v2]
    if len(r0) > 6:
        out += [r0[6] * v0, r1[7] * v1, r2[8] * v2]
    return out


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
    if params.parameter_bounds is ParameterBounds.PROJECTION and not any(frozen_axes):
        # The common case on plain floats (the same operations as below, element by element).
        old = theta.tolist()
        gtv = _gtv(g, v)
        lo, hi = params.theta_min, params.theta_max
        out = []
        for i, (th, kap, gv) in enumerate(zip(old, params.kappa_theta, gtv)):
            x = th + step * kap * gv  # eq. (19)
            x = x if x > lo[i] else lo[i]
            out.append(x if x < hi[i] else hi[i])
        return np.array(out)
    kappa = _array(params.kappa_theta)
    new: np.ndarray = theta + step * kappa * (g.T @ v)  # eq. (19)
    if params.parameter_bounds is ParameterBounds.SIGMA:
        decay = math.exp(-params.sigma_per_s * step)
        new = theta_nominal + (new - theta_nominal) * decay
    elif params.parameter_bounds is ParameterBounds.PROJECTION:
        new = np.minimum(np.maximum(new, _array(params.theta_min)), _array(params.theta_max))
    if any(frozen_axes):
        for i in range(new.shape[0]):
            if frozen_axes[AXIS_OF_PARAMETER[i]]:
                new[i] = theta[i]
    return new


def lyapunov(v: np.ndarray, theta_tilde: np.ndarray, a_diag: np.ndarray, kappa_theta: np.ndarray) -> float:
    """Eq. (20): ``V = v^T A v / 2 + Theta_tilde^T kappa_Theta^{-1} Theta_tilde / 2`` (one vehicle)."""
    return 0.5 * float(v @ (a_diag * v)) + 0.5 * float(theta_tilde @ (theta_tilde / kappa_theta))


@dataclass(frozen=True, eq=False)
class AdaptiveState:
    """Memory of the adaptive compensator for one vehicle (arrays are never mutated).

    Attributes:
        theta: the adapted parameters ``Theta_hat``, eq. (18) order (6, or 9 with bias terms).
        theta_nominal: the initial estimate (sigma-modification target).
    """

    theta: np.ndarray
    theta_nominal: np.ndarray


class AdaptiveCompensator:
    """The paper's adaptive compensator for one vehicle, eqs. (16)-(19).

    ``w = G(x_ddot_ref, x_dot) Theta_hat + kappa_D v`` with ``Theta_hat`` adapted by eq. (19);
    with delayed-regressor adaptation (delay compensation on) the adaptation uses the regressor
    of the cycle whose prediction target has just been measured, paired with the measured error.

    Raises:
        ValueError: (constructor) with projection bounds, an initial parameter outside
            ``[theta_min, theta_max]``.
    """

    def __init__(self, params: ControllerParams, vehicle: VehicleModel, vehicle_index: int) -> None:
        self._params = params
        self._kd = np.array(params.kappa_d, dtype=float)
        self._kd_f: tuple[float, float, float] = (self._kd[0].item(), self._kd[1].item(), self._kd[2].item())
        self._theta_initial = initial_theta(vehicle, params)
        dc = params.delay_compensation
        self._delayed = dc.enabled and dc.delayed_adaptation
        # the common case of eq. (19) on plain floats: projection bounds (adapt() does the rest)
        self._projection = params.parameter_bounds is ParameterBounds.PROJECTION
        self._per_second = params.adaptation_time_base is AdaptationTimeBase.PER_SECOND
        self._kappa_lo_hi = tuple(zip(params.kappa_theta, params.theta_min, params.theta_max))
        if params.parameter_bounds is ParameterBounds.PROJECTION:
            th = self._theta_initial
            lo, hi = np.array(params.theta_min), np.array(params.theta_max)
            bad = np.nonzero((th < lo) | (th > hi))[0]
            if bad.size:
                k = int(bad[0])
                raise ValueError(
                    f"theta_min/theta_max: vehicle {vehicle_index} initial {params.theta_names[k]}={th[k]} "
                    f"is outside [{lo[k]}, {hi[k]}]"
                )

    @property
    def theta_names(self) -> tuple[str, ...]:
        """The adapted parameters' names."""
        return self._params.theta_names

    @property
    def delayed_regressors(self) -> bool:
        """True with delay compensation and delayed-regressor adaptation."""
        return self._delayed

    def initial_state(self) -> AdaptiveState:
        """``params.theta_initial`` or the identified A, B (+ zero bias)."""
        th = self._theta_initial.copy()
        return AdaptiveState(theta=th, theta_nominal=th.copy())

    def model(self, state: AdaptiveState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Eq. (15) with the adapted parameters: ``a``, ``b``, and the bias terms as ``c`` (else 0)."""
        th = state.theta
        c = th[6:9] if self._params.bias_terms else np.zeros(3)
        return th[0:6:2], th[1:6:2], c

    def model_f(self, state: AdaptiveState) -> tuple[list[float], list[float], list[float]]:
        """:meth:`model` as lists of plain floats."""
        th = state.theta.tolist()
        return th[0:6:2], th[1:6:2], th[6:9] if self._params.bias_terms else [0.0, 0.0, 0.0]

    def step(self, state: AdaptiveState, sample: CompensatorInput) -> CompensatorOutput[AdaptiveState]:
        """Adapt (eq. (19)), then ``w`` (eq. (17))."""
        p = self._params
        g = regressor(sample.x_ddot_ref_m_s2, sample.x_dot_m_s, p.bias_terms)  # eq. (18)
        a0, a1, a2 = sample.x_ddot_ref_m_s2.tolist()
        d0, d1, d2 = sample.x_dot_m_s.tolist()
        v0, v1, v2 = sample.v_m_s.tolist()
        dt = sample.dt_s
        frozen_now = sample.saturated_axes if p.freeze_adaptation_when_saturated else NO_FROZEN_AXES
        if not self._delayed and self._projection and dt > 0.0 and not any(frozen_now):
            # eq. (19) with projection, as adapt() on plain floats: G^T v has one non-zero
            # entry per column of G (eq. (18))
            gtv = [a0 * v0, d0 * v0, a1 * v1, d1 * v1, a2 * v2, d2 * v2]
            if p.bias_terms:
                gtv += [1.0 * v0, 1.0 * v1, 1.0 * v2]
            step = dt if self._per_second else 1.0
            out = []
            for th_i, gv, (kap, lo, hi) in zip(state.theta.tolist(), gtv, self._kappa_lo_hi):
                x = th_i + step * kap * gv  # eq. (19)
                x = x if x > lo else lo
                out.append(x if x < hi else hi)
            theta = np.array(out)
        elif self._delayed:
            due = sample.delayed
            if due is not None:
                frozen = due.saturated_axes if p.freeze_adaptation_when_saturated else NO_FROZEN_AXES
                theta = adapt(
                    state.theta, due.regressor, due.velocity_error_m_s, sample.dt_s, p, state.theta_nominal, frozen
                )  # eq. (19)
            else:
                theta = state.theta
        else:
            theta = adapt(state.theta, g, sample.v_m_s, dt, p, state.theta_nominal, frozen_now)  # eq. (19)
        # eq. (17), w = G Theta_hat + kappa_D v, row by row on plain floats (G of eq. (18) has two
        # non-zero entries per row, plus the bias column)
        th = theta.tolist()
        k0, k1, k2 = self._kd_f
        w0 = a0 * th[0] + d0 * th[1]
        w1 = a1 * th[2] + d1 * th[3]
        w2 = a2 * th[4] + d2 * th[5]
        if p.bias_terms:
            w0, w1, w2 = w0 + th[6], w1 + th[7], w2 + th[8]
        w = np.array([w0 + k0 * v0, w1 + k1 * v1, w2 + k2 * v2])  # eq. (17)
        new_state = (
            state
            if theta is state.theta
            else record(AdaptiveState, {"theta": theta, "theta_nominal": state.theta_nominal})
        )
        return record(CompensatorOutput, {"w": w, "state": new_state, "theta": theta, "regressor": g})
