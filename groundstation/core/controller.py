"""The formation controller: one pure, deterministic control step for the pair.

Data flow of :meth:`FormationController.step` (docs/design.md section 1):

0. with ``delay_compensation`` enabled (``predictor.py``, not in the paper): the measured state
   is replaced by the state predicted ``horizon_s`` ahead through the commands already sent,
   and the payload reference by the reference ``horizon_s`` later;
1. measured positions -> ``q`` (eq. (4));
2. payload reference -> formation reference ``q_des, q_des_dot, q_des_ddot``: eq. (2) inverted
   (paper Section VI) or, with ``shaping: cable_flatness``, through the cable directions that
   accelerate the bar ends (``shaping.py``);
3. kinematic law eq. (3) -> ``q_ref_dot`` -> ``x_ref_dot = J^{-1}(q) q_ref_dot`` (eq. (5)) and
   ``x_ddot_ref`` (analytic, or filtered difference);
4. per vehicle, ``v = x_ref_dot - x_dot`` (eq. (13)) -> world command ``w`` from the vehicle's
   compensator (``compensator.py``: the adaptive one of eqs. (16)-(19), ``adaptive.py``, or the
   PID baseline, ``pid.py``, chosen once from ``params.compensator``) -> ``u = R_psi^{-1} w``;
5. ``u`` -> attitude + climb rate / thrust (``command_mapping.py``).

The clock is ``vehicles[0].t_s`` (measurement time). Integration steps use the difference of
successive measurement times; a repeated or older timestamp integrates nothing (and does not
move the integration clock back), and a gap longer than ``params.max_dt_s`` is not integrated
either.

Yaw used for ``R_psi^{-1}``: for THRUST (PX4) autopilots the commanded heading, because the
attitude setpoint's roll/pitch are defined in the frame of the setpoint's yaw; for CLIMB_RATE
(Bebop-like) autopilots the measured ``VehicleState.yaw_rad``, because their roll/pitch
commands act in the current body heading.

Cost (2-core shared x86_64 machine, Python 3.11, numpy 2.4, median per step, 2026-12-21,
``bench/run.py``, load ~1): 'paper' about 52-53 us, 'pid' 71-72 us, 'adaptive' (shaping, 9
parameters, delay compensation at 100 Hz) 98-99 us, of which the predictor ~20-25 us (more
segments at higher control rates). Since 2026-12-24 the predictor builds a second command schedule
for the attitude response's delay on x, y (``attitude_delay_and_lag``): 44 -> 55 us per call on
that day's more loaded machine. The hot paths run on plain floats (``formation_rates_f``,
``predict_f``, ``map_command_f`` and the other ``*_f`` helpers; the array functions wrap them):
six-element numpy arrays cost more in call overhead than in arithmetic; the step's own records
are built with ``types.record`` (no per-field frozen ``__setattr__``); inputs are checked once,
at the top of :meth:`FormationController.step`. ``bench/bench_speed.py`` prints the cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from groundstation.core.adaptive import AdaptiveCompensator, AdaptiveState
from groundstation.core.command_mapping import map_command_f
from groundstation.core.compensator import Compensator, CompensatorInput, DelayedSample
from groundstation.core.disturbance import DisturbanceState, model_bias, updated_estimate
from groundstation.core.formation import (
    FormationReference,
    formation_from_positions_f,
    formation_reference,
    payload_from_formation_f,
)
from groundstation.core.geometry import angle_diff
from groundstation.core.kinematic import DifferenceFilterState, filtered_difference, kinematic_reference
from groundstation.core.params import (
    AccelerationReference,
    CompensatorKind,
    ControllerParams,
    PayloadGeometry,
    ReferenceShaping,
    VehicleModel,
)
from groundstation.core.pid import PID_INTEGRAL_NAMES, PidCompensator, PidState
from groundstation.core.predictor import (
    CommandHistory,
    PendingRegressor,
    advance_reference,
    advance_reference_f,
    attitude_delay_and_lag,
    lag_taus,
    predict_f,
    push_command,
)
from groundstation.core.scaling import drag_for_load, model_floor, scaled_for_vehicle
from groundstation.core.shaping import (
    cable_feedforward_f,
    cable_shares,
    formation_reference_of_vehicles,
    shaped_formation_reference,
    shaped_vehicle_references_f,
)
from groundstation.core.types import (
    GRAVITY_M_S2,
    AutopilotKind,
    NonFiniteInputError,
    PayloadReference,
    VehicleCommand,
    VehicleState,
    record,
)

__all__ = [
    "DISTURBANCE_NAMES",
    "HOVER_THRUST_NAME",
    "PID_INTEGRAL_NAMES",
    "CompensatorState",
    "ControlOutput",
    "ControlTelemetry",
    "ControllerState",
    "FormationController",
    "VehicleControllerState",
    "check_reference",
]

HOVER_THRUST_NAME = "hover_thrust"
DISTURBANCE_NAMES = ("d1", "d2")
"""Telemetry names of the disturbance observer's estimate, x and y, as a bias in the command's
units like ``c1``, ``c2`` (``-a d``; the model's total bias is ``c + d``)."""

CompensatorState = AdaptiveState | PidState
"""The per-vehicle state of the compensators (``adaptive.py``, ``pid.py``)."""

_COMPENSATORS: dict[CompensatorKind, type[AdaptiveCompensator] | type[PidCompensator]] = {
    CompensatorKind.ADAPTIVE: AdaptiveCompensator,
    CompensatorKind.PID: PidCompensator,
}


@dataclass(frozen=True, eq=False)
class VehicleControllerState:
    """What the core remembers of one vehicle between cycles (arrays are never mutated).

    Attributes:
        compensator: the compensator's memory: ``AdaptiveState`` (the adapted parameters) or
            ``PidState`` (the PID baseline's integral and derivative filter).
        hover_thrust: hover-thrust estimate (thrust autopilots; the initial value otherwise).
        saturated_axes: whether last cycle's command saturated, per world axis x, y, z.
        thrust_saturation: last cycle's thrust saturation (+1 high, -1 low, 0 none).
        last_w: last cycle's world-frame command.
    """

    compensator: CompensatorState
    hover_thrust: float
    saturated_axes: tuple[bool, bool, bool] = (False, False, False)
    thrust_saturation: int = 0
    last_w: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True, eq=False)
class ControllerState:
    """Everything the core remembers between cycles.

    Attributes:
        t_s: measurement time of the last step [s], None before the first.
        cycle: number of steps taken.
        vehicles: per-vehicle memory (index 0 = the paper's vehicle 1).
        accel_filter: memory of the filtered-difference ``x_ddot_ref`` (when selected).
        history: commands sent, for the delay-compensation predictor (empty when it is off).
        pending_regressors: regressors waiting for the measurement of their prediction target
            (delayed-regressor adaptation with delay compensation; empty otherwise).
        disturbance: the disturbance observer's memory (its estimate stays 0 when it is off).
        line_yaw_filter: the low-passed alpha_F error of ``line_yaw_low_band`` [rad] (0 when off).
    """

    t_s: float | None
    cycle: int
    vehicles: tuple[VehicleControllerState, VehicleControllerState]
    accel_filter: DifferenceFilterState
    history: CommandHistory = field(default_factory=CommandHistory)
    pending_regressors: tuple[PendingRegressor, ...] = ()
    disturbance: DisturbanceState = field(default_factory=DisturbanceState)
    line_yaw_filter: float = 0.0


@dataclass(frozen=True, eq=False)
class ControlTelemetry:
    """One cycle, for logs and the dashboard (the first block is the architecture contract).

    Attributes:
        t_s: measurement time [s].
        q, q_des, q_des_dot, q_ref_dot: formation variables (6,) (eqs. (1), (3)).
        x_ref_dot: velocity references (6,) [m/s] (eq. (5)).
        x_ddot_ref: acceleration references (6,) [m/s^2].
        velocity_error: ``v`` of eq. (13) (6,) [m/s].
        theta: per vehicle, the adapted parameters (names in ``theta_names``); for the PID
            baseline the fixed nominal A, B and the integral contributions; followed by the
            hover-thrust estimate when a vehicle uses a THRUST autopilot (NaN for a
            climb-rate vehicle of a mixed pair).
        theta_names: names of the ``theta`` entries.
        u: normalized commands per vehicle as sent (after clipping and tilt limiting).
        payload_estimate_pos_m: eq. (2) from the measured ``q`` (open-loop estimate) [m].
        q_tilde: formation error (angles on the circle).
        q_des_ddot: second derivative of ``q_des``.
        payload_reference_pos_m: the payload reference position [m].
        w: world-frame virtual commands per vehicle (before ``R_psi^{-1}`` and clipping).
        saturated: per vehicle, whether any command axis hit a limit.
        hover_thrust: per vehicle hover-thrust estimate, None for climb-rate autopilots.
        dt_s: integration step used this cycle [s].
        predicted_pos_m, predicted_vel_m_s: with delay compensation, the predicted vehicle
            positions and velocities (6,) the controller acted on (``q`` stays the measured
            formation; ``q_tilde`` and ``velocity_error`` are then those of the prediction
            against the advanced reference); None without.
        horizon_s: how far ahead of the measurement the controller acted this cycle [s] (0: on
            the measured state).
    """

    t_s: float
    q: np.ndarray
    q_des: np.ndarray
    q_des_dot: np.ndarray
    q_ref_dot: np.ndarray
    x_ref_dot: np.ndarray
    x_ddot_ref: np.ndarray
    velocity_error: np.ndarray
    theta: tuple[np.ndarray, np.ndarray]
    theta_names: tuple[str, ...]
    u: tuple[np.ndarray, np.ndarray]
    payload_estimate_pos_m: np.ndarray
    q_tilde: np.ndarray | None = None
    q_des_ddot: np.ndarray | None = None
    payload_reference_pos_m: np.ndarray | None = None
    w: tuple[np.ndarray, np.ndarray] | None = None
    saturated: tuple[bool, bool] = (False, False)
    hover_thrust: tuple[float | None, float | None] = (None, None)
    dt_s: float = 0.0
    predicted_pos_m: np.ndarray | None = None
    predicted_vel_m_s: np.ndarray | None = None
    horizon_s: float = 0.0


@dataclass(frozen=True, eq=False)
class ControlOutput:
    """Result of one step: the commands, the new state and the telemetry."""

    commands: tuple[VehicleCommand, VehicleCommand]
    state: ControllerState
    telemetry: ControlTelemetry


def _as_vector(name: str, value: object) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise NonFiniteInputError(f"{name} must have shape (3,), got {arr.shape}")
    return arr


def _check_vector(name: str, value: object) -> np.ndarray:
    arr = _as_vector(name, value)
    if not np.isfinite(arr).all():
        raise NonFiniteInputError(f"{name} is not finite")
    return arr


def _check_scalar(name: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]  # any object float() takes (numpy scalars, 0-d arrays); others raise below
    except (TypeError, ValueError):
        raise NonFiniteInputError(f"{name} is not a number") from None
    if not math.isfinite(x):
        raise NonFiniteInputError(f"{name} is not finite")
    return x


def _check_vectors(items: list[tuple[str, object]]) -> list[np.ndarray]:
    """Convert and check several 3-vectors at once (one isfinite call; names on failure)."""
    arrs = [_as_vector(name, value) for name, value in items]
    if not np.isfinite(np.concatenate(arrs)).all():
        for (name, _), arr in zip(items, arrs):
            if not np.isfinite(arr).all():
                raise NonFiniteInputError(f"{name} is not finite")
    return arrs


_F64 = np.dtype(float)


def _finite_lists(values: list[object]) -> list[list[float]] | None:
    """Float64 3-vectors as lists of floats when every one is finite, else None (also for any
    other type or shape: the caller then takes the general path). One ``tolist`` and one sum
    each: cheaper than stacking them into an array."""
    out = []
    total = 0.0
    for v in values:
        if type(v) is not np.ndarray or v.dtype is not _F64 or v.shape != (3,):
            return None
        xs = v.tolist()
        total += xs[0] + xs[1] + xs[2]
        out.append(xs)
    return out if math.isfinite(total) else None


def _measured_vectors(vehicles: tuple[VehicleState, VehicleState]) -> np.ndarray | None:
    """Positions and velocities of both vehicles as one (4, 3) array, or None when any is not a
    finite 3-vector (then :func:`_check_vectors` names it)."""
    try:
        arr = np.array((vehicles[0].pos_m, vehicles[0].vel_m_s, vehicles[1].pos_m, vehicles[1].vel_m_s), dtype=float)
    except (TypeError, ValueError):
        return None
    if arr.shape != (4, 3) or not _all_finite(arr):
        return None
    return arr


_REF_VECTORS = ("pos_m", "vel_m_s", "acc_m_s2", "jerk_m_s3", "snap_m_s4")
_REF_SCALARS = (
    "t_s",
    "yaw_rad",
    "yaw_rate_rad_s",
    "yaw_acc_rad_s2",
    "pitch_rad",
    "pitch_rate_rad_s",
    "pitch_acc_rad_s2",
)


_add_reduce = np.add.reduce


def _all_finite(values: np.ndarray) -> bool:
    """True when the sum is finite: no NaN or infinity (a finite overflow also answers False,
    and the caller then checks element by element)."""
    return math.isfinite(_add_reduce(values, None))  # values.sum() without its Python wrapper


def check_reference(reference: PayloadReference) -> None:
    """Raise :class:`NonFiniteInputError` naming the first non-finite field of ``reference``."""
    # Fast path (every cycle): one conversion and one sum; the names only when something is wrong.
    try:
        scalars = [float(getattr(reference, name)) for name in _REF_SCALARS]
    except (TypeError, ValueError):
        scalars = [math.nan]
    scalars_ok = math.isfinite(sum(scalars))
    if scalars_ok and _finite_lists([getattr(reference, name) for name in _REF_VECTORS]) is not None:
        return
    try:  # vectors of another type or dtype (lists, float32 arrays...)
        vectors = np.array([getattr(reference, name) for name in _REF_VECTORS], dtype=float)
    except (TypeError, ValueError):
        vectors = np.zeros(0)
    if vectors.shape == (len(_REF_VECTORS), 3) and scalars_ok and _all_finite(vectors):
        return
    for name in _REF_SCALARS:
        _check_scalar(f"reference.{name}", getattr(reference, name))
    _check_vectors([(f"reference.{name}", getattr(reference, name)) for name in _REF_VECTORS])


def _line_yaw_band(
    alpha_des: float,
    alpha: float,
    filtered: float,
    dt_s: float,
    band: tuple[float, float, float],
) -> tuple[float, float]:
    """The rate ``gain * y`` to add to alpha_F's desired rate, and the new ``y``: the error
    ``alpha_des - alpha`` on the circle, held within the limit, through a first-order low-pass of
    time constant ``tau`` (``dt_s`` 0: held) [rad/s, rad]. ``band``: (gain [1/s], tau [s],
    limit [rad])."""
    gain, tau, limit = band
    error = angle_diff(alpha_des, alpha)
    error = min(limit, max(-limit, error))
    if dt_s > 0.0:
        filtered += dt_s / (tau + dt_s) * (error - filtered)
    return gain * filtered, filtered


class FormationController:
    """Virtual-structure formation control of two vehicles carrying a bar (paper Sections II-V).

    Deterministic and pure: :meth:`step` depends only on its arguments and returns a new state.
    """

    def __init__(
        self,
        params: ControllerParams,
        vehicles: tuple[VehicleModel, VehicleModel],
        payload: PayloadGeometry,
    ) -> None:
        if not isinstance(params, ControllerParams):
            raise TypeError("params: must be ControllerParams")
        if len(vehicles) != 2 or not all(isinstance(v, VehicleModel) for v in vehicles):
            raise TypeError("vehicles: must be two VehicleModel")
        if not isinstance(payload, PayloadGeometry):
            raise TypeError("payload: must be PayloadGeometry")
        self.params = params
        if params.drag_for_load:  # the model's b at the configured bar's load (half each)
            share = 0.5 * float(payload.bar_mass_kg)
            vehicles = (drag_for_load(vehicles[0], share), drag_for_load(vehicles[1], share))
        self.vehicles = (vehicles[0], vehicles[1])
        self.payload = payload
        self._k1 = np.array(params.kappa_1, dtype=float)
        self._k2 = np.array(params.kappa_2, dtype=float)
        self._k1_f: list[float] = self._k1.tolist()
        self._k2_f: list[float] = self._k2.tolist()
        self._shaped = params.shaping is ReferenceShaping.CABLE_FLATNESS
        band = params.line_yaw_low_band
        self._line_yaw_band: tuple[float, float, float] | None = (
            (band.gain_1_s, band.tau_s, band.limit_rad) if band.gain_1_s > 0.0 else None
        )
        self._thrust_any = any(v.autopilot is AutopilotKind.THRUST for v in self.vehicles)
        # per-vehicle constants of the command mapping: THRUST autopilot, commanded heading (as
        # given and wrapped to [-pi, pi]), tilt limit [rad]
        self._thrust_kind = tuple(v.autopilot is AutopilotKind.THRUST for v in self.vehicles)
        self._yaw_cmd = tuple(v.yaw_rad for v in self.vehicles)
        self._yaw_wrapped = tuple(math.atan2(math.sin(y), math.cos(y)) for y in self._yaw_cmd)
        self._max_tilt = tuple(v.max_tilt_rad for v in self.vehicles)
        # The preset converted to each vehicle's limits (scaling.py; unchanged without reference_limits).
        self.vehicle_params = (
            scaled_for_vehicle(params, self.vehicles[0]),
            scaled_for_vehicle(params, self.vehicles[1]),
        )
        # the attitude response per vehicle (its own, else the preset's): a delay (x, y) and a
        # lag (predictor.py)
        dc = params.delay_compensation
        taus = [dc.attitude_tau_s if v.attitude_tau_s is None else v.attitude_tau_s for v in self.vehicles]
        splits = [
            attitude_delay_and_lag(
                tau,
                (dc.attitude_damping_ratio if v.attitude_damping_ratio is None else v.attitude_damping_ratio) or None,
            )
            for tau, v in zip(taus, self.vehicles)
        ]
        self._lag_taus = lag_taus(splits[0][1], splits[1][1])
        self._lag_taus_f: list[float] = self._lag_taus.tolist()
        d0, d1 = splits[0][0], splits[1][0]
        self._axis_delays_f: list[float] | None = [d0, d0, 0.0, d1, d1, 0.0] if d0 or d1 else None
        self._history_keep_s = dc.latency_s + max(d0, d1) + dc.velocity_lag_s + 0.05
        # the feed-forward lead per vehicle for another attitude response than the tuned one [s]
        leads = (dc.feedforward_lead_s(taus[0]), dc.feedforward_lead_s(taus[1]))
        self._ff_leads: tuple[float, float] | None = leads if dc.enabled and self._shaped and any(leads) else None
        self._a_floor = np.concatenate([model_floor(params, v) for v in self.vehicles])
        self._a_floor_f: list[float] = self._a_floor.tolist()
        # One compensator per vehicle, chosen once; its state type is opaque to the step.
        kind = _COMPENSATORS[params.compensator]
        c0: Compensator[Any] = kind(self.vehicle_params[0], self.vehicles[0], 0)
        c1: Compensator[Any] = kind(self.vehicle_params[1], self.vehicles[1], 1)
        self._compensators = (c0, c1)
        self._delayed_regressors = c0.delayed_regressors
        # the cables' reaction in the feed-forward (shares of the bar per vehicle), and the
        # disturbance observer (its rate [1/s] and per-axis limits [m/s^2])
        self._cable_shares: tuple[float, float] | None = (
            cable_shares(payload, (self.vehicles[0].mass_kg, self.vehicles[1].mass_kg))
            if params.cable_feedforward
            else None
        )
        dob = params.disturbance_observer
        self._dob_rate: float | None = dob.rate_rad_s if dob.enabled else None  # needs dc (params)
        self._dob_limits: list[float] = [
            0.0 if k == 2 else dob.limit_fraction * GRAVITY_M_S2 * math.tan(self._max_tilt[i])
            for i in (0, 1)
            for k in (0, 1, 2)
        ]
        self.theta_names: tuple[str, ...] = (
            c0.theta_names
            + (DISTURBANCE_NAMES if self._dob_rate is not None else ())
            + ((HOVER_THRUST_NAME,) if self._thrust_any else ())
        )

    def _feedforward_shift(
        self, reference: PayloadReference, horizon_s: float, lift: float, lift_rate: float, tracked: list[float]
    ) -> np.ndarray:
        """The feed-forward lead's change of the vehicles' acceleration references (6,) [m/s^2]:
        each vehicle's shaped reference acceleration ``lead_i`` later than ``tracked``, the one it
        tracks (the reference at ``t + horizon_s``), minus that one (0 for a vehicle without a
        lead). ``reference``: the payload reference at the measurement time; ``lift``: the lift
        offset at ``t + horizon_s``.

        A slower attitude response than the preset was tuned with leaves the feed-forward late
        by more than the delay compensation removes (a faster one: by less, and the lead is
        negative); the kinematic loop's correction of the lag then puts the vehicles ahead of
        their reference on a fast path (X500 pair, 4.1 m/s^2 circle: 32-44 ms ahead, 0.11 m
        RMS; 10-12 ms and 0.042 m with the shipped lead)."""
        leads = self._ff_leads
        assert leads is not None, "called only for a pair with a lead"
        payload = self.payload
        out = [0.0] * 6
        later: dict[float, list[float]] = {}
        for i, lead in enumerate(leads):
            if lead == 0.0:
                continue
            if lead not in later:
                vectors, angles = advance_reference_f(reference, horizon_s + lead)
                later[lead] = shaped_vehicle_references_f(
                    vectors, angles, payload, lift + lift_rate * lead, lift_rate, GRAVITY_M_S2
                )[2]
            for k in range(3 * i, 3 * i + 3):
                out[k] = later[lead][k] - tracked[k]
        return np.array(out)

    def _model_vectors(self, state: ControllerState) -> tuple[list[float], list[float], list[float]]:
        """The compensators' current model eq. (15), both vehicles stacked: ``a``, ``b``, ``c`` (6 floats).

        Adaptive: the adapted ``Theta`` (bias terms as ``c``, else 0); PID: the fixed nominal
        A, B and no bias. ``a`` is floored at 0.05 in the preset's reference units (a prediction
        divides by it).
        """
        a0, b0, c0 = self._compensators[0].model_f(state.vehicles[0].compensator)
        a1, b1, c1 = self._compensators[1].model_f(state.vehicles[1].compensator)
        a, b, c = a0 + a1, b0 + b1, c0 + c1
        # np.maximum(a, floor): the larger, NaN propagated (a NaN parameter must not be hidden)
        a = [x if x >= f or x != x else f for x, f in zip(a, self._a_floor_f)]
        return a, b, c

    def _shaped_references(
        self,
        vectors: list[list[float]],
        angles: tuple[float, float, float, float, float, float],
        lift: float,
        lift_rate: float,
    ) -> tuple[tuple[list[float], list[float], list[float]], list[float] | None]:
        """The shaped vehicle references of a reference given as floats, and the cables'
        feed-forward correction (None when the preset has none)."""
        if self._cable_shares is None:
            return shaped_vehicle_references_f(vectors, angles, self.payload, lift, lift_rate, GRAVITY_M_S2), None
        ends: list[float] = []
        shaped = shaped_vehicle_references_f(vectors, angles, self.payload, lift, lift_rate, GRAVITY_M_S2, ends)
        return shaped, cable_feedforward_f(shaped[2], ends, self._cable_shares)

    def _observe_disturbance(
        self,
        state: ControllerState,
        t: float,
        vel_f: list[float],
        a_m: list[float],
        b_m: list[float],
        c_m: list[float],
        hold: bool,
    ) -> tuple[float, ...]:
        """The disturbance estimate updated with the measurement at ``t`` (``core/disturbance.py``):
        the velocity the model (with the estimate, without the cables' feed-forward) predicts for
        this measurement from the previous one, against the measured one. Held while the
        adaptation is held (near the ground) and across a gap longer than ``max_dt_s``."""
        dist = state.disturbance
        if hold or dist.t_s is None or not 0.0 < t - dist.t_s <= self.params.max_dt_s:
            return dist.estimate
        dc = self.params.delay_compensation
        ff = dist.feedforward_m_s2
        c_obs = model_bias(c_m, a_m, [d - f for d, f in zip(dist.estimate, ff)])
        _, v_pred = predict_f(
            state.history,
            dist.t_s,
            list(dist.pos_m),
            list(dist.vel_m_s),
            a_m,
            b_m,
            c_obs,
            latency_s=dc.latency_s,
            horizon_s=t - dist.t_s - dc.velocity_lag_s,
            velocity_lag_s=dc.velocity_lag_s,
            taus=self._lag_taus_f,
            axis_delays_s=self._axis_delays_f,
        )
        return updated_estimate(
            dist.estimate,
            vel_f,
            v_pred,
            self._dob_rate or 0.0,  # not None: called only with the observer
            self._dob_limits,
            common=self.params.disturbance_observer.common,
        )

    def initial_state(self) -> ControllerState:
        """State before the first measurement: identified parameters, empty filters."""
        vs = []
        for comp, v in zip(self._compensators, self.vehicles):
            vs.append(VehicleControllerState(compensator=comp.initial_state(), hover_thrust=float(v.hover_thrust)))
        return ControllerState(
            t_s=None, cycle=0, vehicles=(vs[0], vs[1]), accel_filter=DifferenceFilterState.initial(6)
        )

    def formation_reference(
        self, reference: PayloadReference, lift_offset_m: float = 0.0, lift_offset_rate_m_s: float = 0.0
    ) -> FormationReference:
        """The formation reference this controller tracks for a payload reference."""
        if self.params.shaping is ReferenceShaping.CABLE_FLATNESS:
            return shaped_formation_reference(reference, self.payload, lift_offset_m, lift_offset_rate_m_s)
        return formation_reference(reference, self.payload, lift_offset_m, lift_offset_rate_m_s)

    def step(
        self,
        vehicles: tuple[VehicleState, VehicleState],
        reference: PayloadReference,
        state: ControllerState,
        *,
        lift_offset_m: float = 0.0,
        lift_offset_rate_m_s: float = 0.0,
        hold_adaptation: bool = False,
    ) -> ControlOutput:
        """One control cycle.

        Args:
            vehicles: measured states (index 0 = the paper's vehicle 1, the formation origin).
            reference: payload reference at the measurement time.
            state: the state returned by the previous step (or :meth:`initial_state`).
            lift_offset_m: vertical offset of the vehicles above the taut-cable position [m].
            lift_offset_rate_m_s: its rate [m/s] (velocity feed-forward; optional).
            hold_adaptation: hold everything that integrates (adapted parameters, hover-thrust
                estimate, PID integral), e.g. while the vehicles sit on the floor before take-off
                or after landing, where the velocity error says nothing about the model.

        Raises:
            NonFiniteInputError: a measurement, the reference or an offset is not finite.
        """
        p = self.params
        if len(vehicles) != 2:
            raise ValueError("vehicles: need exactly two vehicle states")
        # fast path: one conversion each and one sum; the names only when something is wrong
        try:
            scalars = [float(vehicles[0].t_s), float(vehicles[1].t_s), float(vehicles[0].yaw_rad)]
            scalars += [float(vehicles[1].yaw_rad), float(lift_offset_m), float(lift_offset_rate_m_s)]
        except (TypeError, ValueError):
            scalars = [math.nan]
        scalars_ok = math.isfinite(sum(scalars))
        if scalars_ok:
            yaws = scalars[2:4]
        else:
            yaws = []
            for i, vs in enumerate(vehicles):
                _check_scalar(f"vehicles[{i}].t_s", vs.t_s)
                yaws.append(_check_scalar(f"vehicles[{i}].yaw_rad", vs.yaw_rad))
        fast = _finite_lists([vehicles[0].pos_m, vehicles[0].vel_m_s, vehicles[1].pos_m, vehicles[1].vel_m_s])
        if fast is not None:
            pos_f, vel_f = fast[0] + fast[2], fast[1] + fast[3]
        else:
            measured = _measured_vectors(vehicles)
            if measured is not None:
                p0, v0, p1, v1 = measured
            else:  # something is wrong: find it and name it
                p0, v0, p1, v1 = _check_vectors(
                    [
                        ("vehicles[0].pos_m", vehicles[0].pos_m),
                        ("vehicles[0].vel_m_s", vehicles[0].vel_m_s),
                        ("vehicles[1].pos_m", vehicles[1].pos_m),
                        ("vehicles[1].vel_m_s", vehicles[1].vel_m_s),
                    ]
                )
            pos_f, vel_f = p0.tolist() + p1.tolist(), v0.tolist() + v1.tolist()
        check_reference(reference)
        if scalars_ok:
            lift, lift_rate = scalars[4], scalars[5]
        else:
            lift = _check_scalar("lift_offset_m", lift_offset_m)
            lift_rate = _check_scalar("lift_offset_rate_m_s", lift_offset_rate_m_s)

        t = float(vehicles[0].t_s)
        dt = 0.0 if state.t_s is None else t - state.t_s
        dt_int = dt if 0.0 < dt <= p.max_dt_s and not hold_adaptation else 0.0

        x_dot = np.array(vel_f)
        x_dot_measured = x_dot
        q_f = formation_from_positions_f(pos_f[:3], pos_f[3:])  # eq. (4)
        q = np.array(q_f)
        dc = p.delay_compensation
        delayed_adaptation = self._delayed_regressors
        # Delayed-regressor adaptation: the regressor and velocity reference of the cycle whose
        # prediction target is the time the measured velocity is valid, paired with that velocity.
        pending = state.pending_regressors
        due: PendingRegressor | None = None
        if delayed_adaptation:
            t_v = t - dc.velocity_lag_s + 1e-9
            k_due = 0
            while k_due < len(pending) and pending[k_due].target_t_s <= t_v:
                k_due += 1
            if k_due:
                due = pending[k_due - 1]
                pending = pending[k_due:]
        predicted: tuple[np.ndarray, np.ndarray] | None = None
        ff_shift: np.ndarray | None = None  # the feed-forward lead's (shaped, predicting, a lead)
        cable_ff: list[float] | None = None  # the cables' reaction in the feed-forward
        disturbance = state.disturbance
        estimate = disturbance.estimate
        a_m: list[float] | None = None
        if dc.enabled and len(state.history) > 0:
            # Delay compensation (not in the paper): act on the state the vehicles will have when
            # this command takes effect, predicted through the commands already sent.
            a_m, b_m, c_m = self._model_vectors(state)
            if self._dob_rate is not None:
                estimate = self._observe_disturbance(state, t, vel_f, a_m, b_m, c_m, hold_adaptation)
                c_m = model_bias(c_m, a_m, estimate)
            xp, vp = predict_f(
                state.history,
                t,
                pos_f,
                vel_f,
                a_m,
                b_m,
                c_m,
                latency_s=dc.latency_s,
                horizon_s=dc.horizon_s,
                velocity_lag_s=dc.velocity_lag_s,
                taus=self._lag_taus_f,
                axis_delays_s=self._axis_delays_f,
            )
            x_pred, x_dot = np.array(xp), np.array(vp)
            predicted = (x_pred, x_dot)
            q_ctrl: np.ndarray | list[float] = formation_from_positions_f(xp[:3], xp[3:])  # eq. (4)
            lift = lift + lift_rate * dc.horizon_s
        else:
            q_ctrl = q
        horizon = 0.0 if predicted is None else dc.horizon_s
        if self._shaped:
            # the reference advanced by the horizon (exact at 0) as plain floats, into the shaping
            vectors, angles = advance_reference_f(reference, horizon)
            shaped, cable_ff = self._shaped_references(vectors, angles, lift, lift_rate)
            fref = formation_reference_of_vehicles(*shaped)
            reference_pos = np.array(vectors[0])
            if self._ff_leads is not None and predicted is not None:
                ff_shift = self._feedforward_shift(reference, horizon, lift, lift_rate, shaped[2])
        else:
            if predicted is not None:
                reference = advance_reference(reference, horizon)
            fref = self.formation_reference(reference, lift, lift_rate)
            reference_pos = np.asarray(reference.pos_m, dtype=float)
        line_yaw = state.line_yaw_filter
        alpha_rate_extra = 0.0
        if self._line_yaw_band is not None:
            # not in the paper: a low-passed second feedback on alpha_F's error (LineYawLowBand)
            alpha_rate_extra, line_yaw = _line_yaw_band(
                float(fref.q_des[3]), float(q_ctrl[3]), line_yaw, dt_int, self._line_yaw_band
            )
        kin = kinematic_reference(
            q_ctrl,
            vel_f if predicted is None else vp,
            fref,
            self._k1_f,
            self._k2_f,
            origin_share=p.origin_share,
            alpha_rate_extra=alpha_rate_extra,
        )  # eqs. (3), (5)
        accel_state = state.accel_filter
        if p.acceleration_reference is AccelerationReference.FILTERED_DIFFERENCE:
            x_ddot_ref, accel_state = filtered_difference(
                state.accel_filter, kin.x_ref_dot, t, p.acceleration_filter_tau_s, p.max_dt_s
            )
        else:
            x_ddot_ref = kin.x_ddot_ref
        if ff_shift is not None:
            x_ddot_ref = x_ddot_ref + ff_shift
        if cable_ff is not None:
            x_ddot_ref = x_ddot_ref + np.array(cable_ff)
        v_all = kin.x_ref_dot - x_dot  # eq. (13)

        commands = []
        new_vs: list[VehicleControllerState] = []
        thetas = []
        us = []
        ws = []
        sats = []
        hovers: list[float | None] = []
        w_sent: list[float] = []
        gs: list[np.ndarray] = []
        for i in range(2):
            model = self.vehicles[i]
            mem = state.vehicles[i]
            sl = slice(3 * i, 3 * i + 3)
            xdd, xd, v = x_ddot_ref[sl], x_dot[sl], v_all[sl]
            delayed = None
            if due is not None:
                delayed = DelayedSample(due.g[i], due.x_ref_dot[sl] - x_dot_measured[sl], due.saturated[i])
            comp = self._compensators[i].step(
                mem.compensator,
                record(
                    CompensatorInput,
                    {
                        "x_ddot_ref_m_s2": xdd,
                        "x_dot_m_s": xd,
                        "v_m_s": v,
                        "t_s": t,
                        "dt_s": dt_int,
                        "saturated_axes": mem.saturated_axes,
                        "last_w": mem.last_w,
                        "delayed": delayed,
                    },
                ),
            )
            w = comp.w
            theta_tel = comp.theta
            if self._dob_rate is not None:
                # the estimate cancelled in the command, as the bias c - a d (eq. (17)'s c);
                # before the first prediction (no command sent yet) it is still 0
                d_bias = [0.0, 0.0]
                if a_m is not None:
                    d_bias = [-a_m[3 * i] * estimate[3 * i], -a_m[3 * i + 1] * estimate[3 * i + 1]]
                    w = np.array([w[0] + d_bias[0], w[1] + d_bias[1], w[2]])
                theta_tel = np.concatenate((theta_tel, d_bias))
            if comp.regressor is not None:
                gs.append(comp.regressor)
            thrust_kind = self._thrust_kind[i]
            yaw_tilt = self._yaw_cmd[i] if thrust_kind else yaws[i]
            # u = R_psi^{-1} w (eq. (16), as adaptive.world_to_body, on floats)
            c_psi, s_psi = math.cos(yaw_tilt), math.sin(yaw_tilt)
            w0, w1, w2 = w.tolist()
            mapped = map_command_f(
                c_psi * w0 + s_psi * w1,
                s_psi * w0 - c_psi * w1,
                w2,
                model,
                self.vehicle_params[i].thrust,
                t_s=t,
                yaw_wrapped_rad=self._yaw_wrapped[i],
                max_tilt_rad=self._max_tilt[i],
                z_dot_m_s=float(xd[2]),
                hover_thrust=float(mem.hover_thrust),
                dt_s=dt_int,
                previous_thrust_saturation=mem.thrust_saturation,
                gravity_m_s2=GRAVITY_M_S2,
                tilt_limit=p.tilt_limit,
            )
            if self._thrust_any:
                theta_tel = np.concatenate((theta_tel, [mapped.hover_thrust if thrust_kind else math.nan]))
            commands.append(mapped.command)
            ue0, ue1, ue2 = mapped.command.u_normalized.tolist()
            w_sent += (c_psi * ue0 + s_psi * ue1, s_psi * ue0 - c_psi * ue1, ue2)  # R_psi u as sent
            new_vs.append(
                record(
                    VehicleControllerState,
                    {
                        "compensator": comp.state,
                        "hover_thrust": mapped.hover_thrust,
                        "saturated_axes": mapped.saturated_axes,
                        "thrust_saturation": mapped.thrust_saturation,
                        "last_w": w,
                    },
                )
            )
            thetas.append(theta_tel)
            us.append(mapped.command.u_normalized)
            ws.append(w)
            sats.append(any(mapped.saturated_axes))
            hovers.append(mapped.hover_thrust if thrust_kind else None)

        # an older (out-of-order) measurement does not move the integration clock back
        t_clock = t if state.t_s is None or t > state.t_s else state.t_s
        history = state.history
        if dc.enabled:
            history = push_command(history, t, w_sent, self._lag_taus_f, keep_s=self._history_keep_s)
        if delayed_adaptation:
            sat = (new_vs[0].saturated_axes, new_vs[1].saturated_axes)
            pending = pending + (
                record(
                    PendingRegressor,
                    {
                        "target_t_s": t + dc.horizon_s,
                        "g": (gs[0], gs[1]),
                        "x_ref_dot": kin.x_ref_dot,
                        "saturated": sat,
                    },
                ),
            )
            if len(pending) > 64:  # never grows without bound (e.g. a clock running backwards)
                pending = pending[-64:]
        new_state = record(
            ControllerState,
            {
                "t_s": t_clock,
                "cycle": state.cycle + 1,
                "vehicles": (new_vs[0], new_vs[1]),
                "accel_filter": accel_state,
                "history": history,
                "pending_regressors": pending,
                "disturbance": disturbance
                if self._dob_rate is None or (disturbance.t_s is not None and t <= disturbance.t_s)
                else record(
                    DisturbanceState,
                    {
                        "estimate": estimate,
                        "t_s": t,
                        "pos_m": tuple(pos_f),
                        "vel_m_s": tuple(vel_f),
                        "feedforward_m_s2": (0.0,) * 6 if cable_ff is None else tuple(cable_ff),
                    },
                ),
                "line_yaw_filter": line_yaw,
            },
        )
        telemetry = record(
            ControlTelemetry,
            {
                "t_s": t,
                "q": q,
                "q_des": fref.q_des,
                "q_des_dot": fref.q_des_dot,
                "q_ref_dot": kin.q_ref_dot,
                "x_ref_dot": kin.x_ref_dot,
                "x_ddot_ref": x_ddot_ref,
                "velocity_error": v_all,
                "theta": (thetas[0], thetas[1]),
                "theta_names": self.theta_names,
                "u": (us[0], us[1]),
                "payload_estimate_pos_m": np.array(
                    payload_from_formation_f(q_f, self.payload.cable_length_m)
                ),  # eq. (2)
                "q_tilde": kin.q_tilde,
                "q_des_ddot": fref.q_des_ddot,
                "payload_reference_pos_m": reference_pos,
                "w": (ws[0], ws[1]),
                "saturated": (sats[0], sats[1]),
                "hover_thrust": (hovers[0], hovers[1]),
                "dt_s": dt_int,
                "predicted_pos_m": None if predicted is None else predicted[0],
                "predicted_vel_m_s": None if predicted is None else predicted[1],
                "horizon_s": 0.0 if predicted is None else float(dc.horizon_s),
            },
        )
        return record(
            ControlOutput, {"commands": (commands[0], commands[1]), "state": new_state, "telemetry": telemetry}
        )
