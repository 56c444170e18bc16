"""PID baseline, per vehicle: what the paper compares the adaptive compensator against.

Exactly what this is: the same formation (eqs. (2), (4)-(6)) and kinematic (eq. (3)) layers
as the adaptive controller produce ``x_ref_dot`` and ``x_ddot_ref``; the dynamic layer is a
**fixed-parameter** compensator with the nominal identified ``A_nom``, ``B_nom`` (the vehicle
config's ``identified_a``, ``identified_b``, never adapted, so it suffers from
misidentification in task 2 as the paper says) plus a PID on the velocity error
``v = x_ref_dot - x_dot`` (eq. (13)), per world axis:

    w = A_nom x_ddot_ref + B_nom x_dot + Kp v + Ki int(v dt) + Kd dv/dt

``int(v dt)`` is an integral offset correction on position (``v`` integrates to the position
error against the velocity reference), and ``dv/dt`` is a first-order low-pass filtered finite
difference of ``v`` over measurement time. ``w`` is a world-frame virtual command mapped to
``u`` with ``R_psi^{-1}`` as in ``adaptive.py``.

Anti-windup: (1) the integral contribution is clamped, ``|Ki_k int v_k| <= integral_limit_k``;
(2) conditional integration: an axis whose command saturated in the previous cycle does not
integrate an error that pushes further into that saturation (``v_k w_k > 0``).

:class:`PidCompensator` is this baseline as the controller's
:class:`~groundstation.core.compensator.Compensator` for one vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from groundstation.core.compensator import CompensatorInput, CompensatorOutput
from groundstation.core.kinematic import DifferenceFilterState, filtered_difference
from groundstation.core.params import THETA_NAMES, ControllerParams, PidGains, VehicleModel

PID_INTEGRAL_NAMES = ("int_x", "int_y", "int_z")
"""Telemetry names of the integral contributions ``Ki int(v dt)`` per world axis."""


@dataclass(frozen=True)
class PidState:
    """Memory of the PID baseline for one vehicle.

    Attributes:
        integral: ``int v dt`` per world axis [m].
        derivative: filtered-difference memory for ``dv/dt`` [m/s^2].
    """

    integral: np.ndarray
    derivative: DifferenceFilterState

    @staticmethod
    def initial() -> PidState:
        """Zero integral, derivative filter empty."""
        return PidState(integral=np.zeros(3), derivative=DifferenceFilterState.initial(3))


def pid_command(
    state: PidState,
    v: np.ndarray,
    x_ddot_ref: np.ndarray,
    x_dot: np.ndarray,
    t_s: float,
    dt_s: float,
    a_nom: np.ndarray,
    b_nom: np.ndarray,
    gains: PidGains,
    saturated_axes: tuple[bool, bool, bool] = (False, False, False),
    previous_w: np.ndarray | None = None,
    max_dt_s: float = float("inf"),
) -> tuple[np.ndarray, PidState]:
    """World-frame command ``w`` of the PID baseline and the new state.

    Args:
        state: integral and derivative-filter memory.
        v: velocity error eq. (13) [m/s].
        x_ddot_ref: acceleration reference [m/s^2].
        x_dot: measured velocity [m/s].
        t_s: measurement time [s] (for the derivative filter).
        dt_s: time since the previous measurement [s] (0: no integration).
        a_nom, b_nom: fixed nominal diagonals of eq. (15).
        gains: PID gains.
        saturated_axes: per world axis, whether last cycle's command saturated.
        previous_w: last cycle's world command (sign of the saturation).
        max_dt_s: gaps longer than this are not differentiated.
    """
    kp = np.asarray(gains.kp, dtype=float)
    ki = np.asarray(gains.ki, dtype=float)
    kd = np.asarray(gains.kd, dtype=float)
    limit = np.asarray(gains.integral_limit, dtype=float)
    integral = state.integral
    if dt_s > 0.0:
        step = v * dt_s
        if previous_w is not None and any(saturated_axes):
            for k in range(3):
                if saturated_axes[k] and v[k] * previous_w[k] > 0.0:
                    step[k] = 0.0  # conditional integration (anti-windup)
        integral = integral + step
        bound = np.where(ki > 0.0, limit / np.where(ki > 0.0, ki, 1.0), 0.0)
        integral = np.minimum(np.maximum(integral, -bound), bound)  # integrator clamp
    dv, deriv_state = filtered_difference(state.derivative, v, t_s, gains.derivative_tau_s, max_dt_s)
    w = a_nom * x_ddot_ref + b_nom * x_dot + kp * v + ki * integral + kd * dv
    return w, PidState(integral=integral, derivative=deriv_state)


class PidCompensator:
    """The PID baseline for one vehicle (module docstring): fixed nominal ``A``, ``B`` plus a PID on ``v``.

    Telemetry ``theta``: the fixed nominal ``[a1, b1, a2, b2, a3, b3]`` followed by the integral
    contributions ``Ki int(v dt)`` (``PID_INTEGRAL_NAMES``).
    """

    def __init__(self, params: ControllerParams, vehicle: VehicleModel, vehicle_index: int) -> None:
        del vehicle_index  # nothing to report per vehicle
        self._params = params
        self._a_nom = np.array(vehicle.identified_a, dtype=float)
        self._b_nom = np.array(vehicle.identified_b, dtype=float)
        a, b = vehicle.identified_a, vehicle.identified_b
        self._theta_nominal = np.array([a[0], b[0], a[1], b[1], a[2], b[2]])

    @property
    def theta_names(self) -> tuple[str, ...]:
        """The nominal parameters' and the integral contributions' names."""
        return THETA_NAMES + PID_INTEGRAL_NAMES

    @property
    def delayed_regressors(self) -> bool:
        """Always False: nothing is adapted."""
        return False

    def initial_state(self) -> PidState:
        """Zero integral, derivative filter empty."""
        return PidState.initial()

    def model(self, state: PidState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Eq. (15) with the fixed nominal ``A``, ``B`` and no bias."""
        del state  # the model is fixed
        th = self._theta_nominal
        return th[0:6:2], th[1:6:2], np.zeros(3)

    def model_f(self, state: PidState) -> tuple[list[float], list[float], list[float]]:
        """:meth:`model` as lists of plain floats."""
        del state  # the model is fixed
        th = self._theta_nominal.tolist()
        return th[0:6:2], th[1:6:2], [0.0, 0.0, 0.0]

    def step(self, state: PidState, sample: CompensatorInput) -> CompensatorOutput[PidState]:
        """The PID command (:func:`pid_command`) and the telemetry."""
        p = self._params
        w, new_state = pid_command(
            state,
            sample.v_m_s,
            sample.x_ddot_ref_m_s2,
            sample.x_dot_m_s,
            sample.t_s,
            sample.dt_s,
            self._a_nom,
            self._b_nom,
            p.pid,
            sample.saturated_axes,
            sample.last_w,
            p.max_dt_s,
        )
        theta = np.concatenate((self._theta_nominal, np.asarray(p.pid.ki) * new_state.integral))
        return CompensatorOutput(w=w, state=new_state, theta=theta)
