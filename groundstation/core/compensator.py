"""The dynamic layer of one vehicle as a protocol: velocity error -> world-frame command ``w``.

The formation and kinematic layers (eqs. (2)-(6), (13)) give each vehicle a velocity reference,
an acceleration reference and the velocity error ``v``; a *compensator* turns them into the
world-frame virtual command ``w`` of the model eq. (15) (``w = R_psi u``), which the controller
then maps to ``u = R_psi^{-1} w`` and to the autopilot's command. Two implementations:

* :class:`groundstation.core.adaptive.AdaptiveCompensator`: the paper's adaptive compensator,
  eqs. (16)-(19) (state: the adapted parameters);
* :class:`groundstation.core.pid.PidCompensator`: the fixed-parameter PID baseline (state: the
  integral and derivative-filter memory).

The controller builds one per vehicle, once, from ``ControllerParams.compensator``; each owns the
type of its per-vehicle state, which the controller stores without looking into it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, Protocol, TypeVar, runtime_checkable

import numpy as np

StateT = TypeVar("StateT")

NO_FROZEN_AXES = (False, False, False)


@dataclass(frozen=True, eq=False)
class DelayedSample:
    """Adaptation data of an earlier cycle whose prediction target has now been measured.

    With delay compensation and delayed-regressor adaptation (``predictor.PendingRegressor``)
    the adaptation eq. (19) pairs that cycle's regressor with the velocity error as measured.

    Attributes:
        regressor: that cycle's regressor eq. (18) of this vehicle.
        velocity_error_m_s: that cycle's velocity reference minus the measured velocity (3,) [m/s].
        saturated_axes: per world axis, whether that cycle's command saturated.
    """

    regressor: np.ndarray
    velocity_error_m_s: np.ndarray
    saturated_axes: tuple[bool, bool, bool]


@dataclass(frozen=True, eq=False)
class CompensatorInput:
    """One vehicle's signals for one cycle (world frame, ENU).

    Attributes:
        x_ddot_ref_m_s2: acceleration reference (3,) [m/s^2].
        x_dot_m_s: the velocity the controller acts on (measured, or predicted with delay
            compensation) (3,) [m/s].
        v_m_s: velocity error eq. (13) ``x_ref_dot - x_dot`` (3,) [m/s].
        t_s: measurement time [s].
        dt_s: integration step [s]; 0 integrates nothing (repeated sample, gap, held adaptation).
        saturated_axes: per world axis, whether last cycle's command saturated.
        last_w: last cycle's world-frame command (3,).
        delayed: with delayed-regressor adaptation, the sample that is due now, if any.
    """

    x_ddot_ref_m_s2: np.ndarray
    x_dot_m_s: np.ndarray
    v_m_s: np.ndarray
    t_s: float
    dt_s: float
    saturated_axes: tuple[bool, bool, bool]
    last_w: np.ndarray
    delayed: DelayedSample | None = None


@dataclass(frozen=True, eq=False)
class CompensatorOutput(Generic[StateT]):
    """Result of one compensator cycle.

    Attributes:
        w: world-frame virtual command (3,) (before ``R_psi^{-1}`` and clipping).
        state: the compensator's new state for this vehicle.
        theta: the telemetry entries named by ``Compensator.theta_names``.
        regressor: the regressor eq. (18) used (for delayed-regressor adaptation), None if the
            compensator has none.
    """

    w: np.ndarray
    state: StateT
    theta: np.ndarray
    regressor: np.ndarray | None = None


@runtime_checkable
class Compensator(Protocol[StateT]):
    """The dynamic layer of one vehicle (see the module docstring).

    Attributes:
        theta_names: names of the ``CompensatorOutput.theta`` entries (telemetry and logs).
        delayed_regressors: whether the controller should queue this compensator's regressors
            and hand them back through ``CompensatorInput.delayed`` when their prediction target
            has been measured (delayed-regressor adaptation).
    """

    @property
    def theta_names(self) -> tuple[str, ...]: ...

    @property
    def delayed_regressors(self) -> bool: ...

    def initial_state(self) -> StateT:
        """The state before the first measurement."""
        ...

    def model(self, state: StateT) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The current model eq. (15) per world axis: ``a``, ``b``, bias ``c`` (each (3,)), for the
        delay-compensation predictor."""
        ...

    def model_f(self, state: StateT) -> tuple[list[float], list[float], list[float]]:
        """:meth:`model` as lists of plain floats (the predictor's fast path)."""
        ...

    def step(self, state: StateT, sample: CompensatorInput) -> CompensatorOutput[StateT]:
        """One cycle: the world command and the new state."""
        ...
