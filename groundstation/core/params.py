"""Configuration of the control core: vehicles, payload, controller presets.

Frozen dataclasses with YAML-friendly field types only (``float``, ``int``, ``bool``, ``str``,
``tuple[float, ...]``, ``tuple[float, float, float]``, ``str`` enums, nested frozen dataclasses,
``X | None``) so that ``groundstation.schema.build`` can construct them from YAML. Defaults are
the paper's values (Section VI; design.md section 3). Every ``__post_init__`` raises
``ValueError("field: reason")``.

Adapted parameter vector per vehicle (eq. (18)): ``Theta = [a1, b1, a2, b2, a3, b3]``, extended
with bias terms ``[c1, c2, c3]`` when ``bias_terms`` is true (see ``adaptive.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from groundstation.core.types import AutopilotKind

PAPER_KAPPA_1 = (2.5, 2.5, 3.0, 2.0, 2.0, 2.0)
PAPER_KAPPA_2 = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
PAPER_KAPPA_D = (2.7, 2.7, 3.0)
PAPER_KAPPA_THETA = (1.0e-3, 1.0e-4, 1.0e-3, 1.0e-4, 2.0e-3, 5.0e-3)
"""Paper Section VI: ``1e-3 diag(1.0, 0.1, 1.0, 0.1, 2.0, 5.0)`` (6x6, not 3x3: design.md)."""

THETA_NAMES = ("a1", "b1", "a2", "b2", "a3", "b3")
BIAS_NAMES = ("c1", "c2", "c3")


class CompensatorKind(str, Enum):
    """Dynamic layer: the paper's adaptive compensator or the fixed-parameter PID baseline."""

    ADAPTIVE = "adaptive"
    PID = "pid"


class ParameterBounds(str, Enum):
    """How adapted parameters are kept bounded (design.md: eq. (19) alone drifts)."""

    NONE = "none"
    """Pure eq. (19), as published."""
    PROJECTION = "projection"
    """Clip to ``[theta_min, theta_max]`` after each update (box projection)."""
    SIGMA = "sigma"
    """Leakage towards the initial (nominal) value at rate ``sigma_per_s``."""


class ReferenceShaping(str, Enum):
    """How the formation reference is derived from the payload reference."""

    NONE = "none"
    """Paper Section VI: vehicles straight above the bar ends (eq. (2) inverted)."""
    CABLE_FLATNESS = "cable_flatness"
    """Vehicles along the cable direction that accelerates each bar end (pendulum flatness)."""


class AdaptationTimeBase(str, Enum):
    """Meaning of ``kappa_theta`` (the paper is ambiguous, design.md section 7)."""

    PER_SECOND = "per_second"
    """``Theta += kappa G^T v dt`` with dt from measurement timestamps."""
    PER_SAMPLE = "per_sample"
    """``Theta += kappa G^T v`` once per new measurement (gain per control sample)."""


class AccelerationReference(str, Enum):
    """How ``x_ddot_ref`` is obtained."""

    ANALYTIC = "analytic"
    """Derivative of eq. (3) and of ``J^{-1}`` (kinematic.py)."""
    FILTERED_DIFFERENCE = "filtered_difference"
    """Low-pass filtered difference of ``x_ref_dot`` over measurement time."""


def _finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ValueError(f"{name}: must be a finite number, got {value!r}")


def _positive(name: str, value: float) -> None:
    _finite(name, value)
    if value <= 0.0:
        raise ValueError(f"{name}: must be > 0, got {value!r}")


def _non_negative(name: str, value: float) -> None:
    _finite(name, value)
    if value < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {value!r}")


def _vector(name: str, values: tuple[float, ...], length: int | None, *, positive: bool = False,
            non_negative: bool = False) -> None:
    if not isinstance(values, tuple):
        raise ValueError(f"{name}: must be a list of numbers, got {type(values).__name__}")
    if length is not None and len(values) != length:
        raise ValueError(f"{name}: must have {length} entries, got {len(values)}")
    for i, v in enumerate(values):
        if positive:
            _positive(f"{name}[{i}]", v)
        elif non_negative:
            _non_negative(f"{name}[{i}]", v)
        else:
            _finite(f"{name}[{i}]", v)


def _enum(name: str, value: object, cls: type[Enum]) -> None:
    if not isinstance(value, cls):
        raise ValueError(f"{name}: must be one of {[m.value for m in cls]}, got {value!r}")


@dataclass(frozen=True)
class VehicleModel:
    """What the ground station knows of one vehicle.

    Attributes:
        autopilot: command style (climb rate or collective thrust).
        mass_kg: vehicle mass [kg] (reporting).
        max_tilt_deg: |roll|, |pitch| and combined tilt limit [deg]; ``u = 1`` <-> this tilt.
        max_climb_rate_m_s: ``u_z = 1`` <-> this climb rate [m/s].
        hover_thrust: initial hover-thrust estimate [0, 1] (thrust autopilots).
        min_thrust, max_thrust: normalized thrust command limits (thrust autopilots).
        identified_a, identified_b: nominal ``A``, ``B`` diagonals of eq. (15) (Section VI).
        yaw_deg: commanded heading [deg, ENU] (the paper leaves yaw free).
    """

    autopilot: AutopilotKind = AutopilotKind.CLIMB_RATE
    mass_kg: float = 0.5
    max_tilt_deg: float = 15.0
    max_climb_rate_m_s: float = 1.0
    hover_thrust: float = 0.5
    min_thrust: float = 0.05
    max_thrust: float = 0.95
    identified_a: tuple[float, float, float] = (0.39, 0.40, 0.25)
    identified_b: tuple[float, float, float] = (0.21, 0.20, 1.01)
    yaw_deg: float = 0.0

    def __post_init__(self) -> None:
        _enum("autopilot", self.autopilot, AutopilotKind)
        _positive("mass_kg", self.mass_kg)
        _positive("max_tilt_deg", self.max_tilt_deg)
        if self.max_tilt_deg > 45.0:
            raise ValueError(f"max_tilt_deg: must be <= 45 (small-angle model), got {self.max_tilt_deg}")
        _positive("max_climb_rate_m_s", self.max_climb_rate_m_s)
        _finite("min_thrust", self.min_thrust)
        _finite("max_thrust", self.max_thrust)
        _finite("hover_thrust", self.hover_thrust)
        if not 0.0 <= self.min_thrust < self.max_thrust <= 1.0:
            raise ValueError("min_thrust: need 0 <= min_thrust < max_thrust <= 1")
        if not self.min_thrust < self.hover_thrust < self.max_thrust:
            raise ValueError(f"hover_thrust: must lie strictly between min_thrust and max_thrust, got {self.hover_thrust}")
        _vector("identified_a", self.identified_a, 3, positive=True)
        _vector("identified_b", self.identified_b, 3, non_negative=True)
        _finite("yaw_deg", self.yaw_deg)

    @property
    def max_tilt_rad(self) -> float:
        """``max_tilt_deg`` in radians."""
        return math.radians(self.max_tilt_deg)

    @property
    def yaw_rad(self) -> float:
        """``yaw_deg`` in radians."""
        return math.radians(self.yaw_deg)


@dataclass(frozen=True)
class PayloadGeometry:
    """The bar and its cables.

    Attributes:
        bar_length_m: bar length, ``rho_des`` (paper Section VI) [m].
        cable_length_m: ``l`` in eq. (2) [m].
        bar_mass_kg: nominal bar mass [kg] (reporting).
    """

    bar_length_m: float = 1.45
    cable_length_m: float = 0.8
    bar_mass_kg: float = 0.155

    def __post_init__(self) -> None:
        _positive("bar_length_m", self.bar_length_m)
        _positive("cable_length_m", self.cable_length_m)
        _non_negative("bar_mass_kg", self.bar_mass_kg)


@dataclass(frozen=True)
class PidGains:
    """Gains of the PID baseline (``pid.py``), per world axis x, y, z.

    Attributes:
        kp: on the velocity error ``v`` [normalized command per m/s].
        ki: on ``int v dt`` (an integral offset correction on position) [per m].
        kd: on the filtered ``dv/dt`` [per m/s^2].
        integral_limit: bound of the integral contribution ``|ki int v|`` [normalized command].
        derivative_tau_s: time constant of the first-order filter on ``dv/dt`` [s].
    """

    kp: tuple[float, float, float] = (2.7, 2.7, 3.0)
    ki: tuple[float, float, float] = (0.8, 0.8, 0.8)
    kd: tuple[float, float, float] = (0.1, 0.1, 0.05)
    integral_limit: tuple[float, float, float] = (0.3, 0.3, 0.5)
    derivative_tau_s: float = 0.05

    def __post_init__(self) -> None:
        _vector("kp", self.kp, 3, non_negative=True)
        _vector("ki", self.ki, 3, non_negative=True)
        _vector("kd", self.kd, 3, non_negative=True)
        _vector("integral_limit", self.integral_limit, 3, non_negative=True)
        _non_negative("derivative_tau_s", self.derivative_tau_s)


@dataclass(frozen=True)
class ThrustEmulation:
    """Ground-station climb-rate loop for THRUST (PX4) autopilots (``command_mapping.py``).

    The climb-rate command ``c = u_z max_climb_rate`` is turned into a vertical acceleration
    ``(c - z_dot) / tau_z_s`` and a collective thrust through an adapted hover thrust, so that
    the paper's ``A``, ``B`` still describe the vehicle as seen by the compensator.

    Attributes:
        tau_z_s: time constant of the emulated climb-rate loop [s] (``tau_z`` of eq. (14));
            the paper's ``a3 / b3 = 0.25 / 1.01`` suggests 0.25 s.
        hover_thrust_gain: ``d T_hover / dt = gain (c - z_dot)`` [1/m].
        hover_thrust_min, hover_thrust_max: bounds of the hover-thrust estimate.
        max_vertical_acc_m_s2: bound of the emulated vertical acceleration command [m/s^2].
    """

    tau_z_s: float = 0.25
    hover_thrust_gain: float = 0.2
    hover_thrust_min: float = 0.1
    hover_thrust_max: float = 0.9
    max_vertical_acc_m_s2: float = 5.0

    def __post_init__(self) -> None:
        _positive("tau_z_s", self.tau_z_s)
        _non_negative("hover_thrust_gain", self.hover_thrust_gain)
        _finite("hover_thrust_min", self.hover_thrust_min)
        _finite("hover_thrust_max", self.hover_thrust_max)
        if not 0.0 < self.hover_thrust_min < self.hover_thrust_max < 1.0:
            raise ValueError("hover_thrust_min: need 0 < hover_thrust_min < hover_thrust_max < 1")
        _positive("max_vertical_acc_m_s2", self.max_vertical_acc_m_s2)
        if self.max_vertical_acc_m_s2 >= 9.0:
            raise ValueError("max_vertical_acc_m_s2: must be < 9 m/s^2 (thrust must stay positive)")


@dataclass(frozen=True)
class DelayCompensation:
    """Model-based state prediction across the loop delay (``predictor.py``); not in the paper.

    The controller runs on the vehicles' state predicted ``horizon_s`` ahead of the measurement
    time, from the measured state and the commands already sent, through the model eq. (15)
    with the compensator's current parameters, and tracks the payload reference advanced by the
    same time.

    Attributes:
        enabled: predict (True) or use the measurements as they are (False, the paper).
        latency_s: measurement (capture) time -> setpoint acting on the autopilot [s]: mocap
            latency + wait for the control tick + command link.
        horizon_s: how far ahead of the measurement time the state is predicted [s].
        attitude_tau_s: first-order model of the autopilot's roll/pitch response [s] (0: none).
        velocity_lag_s: age of the velocity estimate relative to the position [s] (linear fit:
            half its window).
        delayed_adaptation: adapt (eq. (19)) with each cycle's regressor and velocity reference
            paired with the velocity later *measured* for its prediction target (True), or
            with the predicted velocity error of the cycle itself (False).
    """

    enabled: bool = False
    latency_s: float = 0.05
    horizon_s: float = 0.1
    attitude_tau_s: float = 0.15
    velocity_lag_s: float = 0.025
    delayed_adaptation: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ValueError("enabled: must be true or false")
        if not isinstance(self.delayed_adaptation, bool):
            raise ValueError("delayed_adaptation: must be true or false")
        for name in ("latency_s", "horizon_s", "attitude_tau_s", "velocity_lag_s"):
            _non_negative(name, getattr(self, name))
            if getattr(self, name) > 1.0:
                raise ValueError(f"{name}: must be <= 1 s, got {getattr(self, name)}")


@dataclass(frozen=True)
class ControllerParams:
    """One controller preset (``configs/controllers.yaml``: 'paper', 'adaptive', 'pid').

    Defaults are the paper as published.

    Attributes:
        name: preset name.
        kappa_1, kappa_2: diagonals (6) of eq. (3).
        compensator: adaptive (eqs. (16)-(19)) or PID baseline.
        kappa_d: diagonal of ``kappa_D`` in eq. (16) [normalized command per m/s].
        kappa_theta: diagonal of ``kappa_Theta`` in eq. (19): 6 entries, or 9 with bias terms.
        adaptation_time_base: whether ``kappa_theta`` is per second or per control sample.
        bias_terms: extend eq. (18) with constant columns (parameters c1, c2, c3).
        theta_initial: initial Theta (6 or 9); empty: the vehicle's identified A, B (+ zero bias).
        parameter_bounds: none / projection / sigma-modification.
        theta_min, theta_max: projection intervals (6 or 9 each) when ``projection``.
        sigma_per_s: leakage rate towards ``theta_initial`` [1/s] when ``sigma``
            (per sample with the per_sample time base).
        freeze_adaptation_when_saturated: hold an axis' parameters while that axis' command was
            saturated in the previous cycle.
        acceleration_reference: analytic or filtered finite difference ``x_ddot_ref``.
        acceleration_filter_tau_s: low-pass time constant of the finite difference [s].
        shaping: formation-reference shaping.
        max_dt_s: longest interval integrated in one step [s] (longer gaps are not integrated).
        pid: PID baseline gains (used when ``compensator`` is pid).
        thrust: climb-rate emulation for THRUST autopilots.
        delay_compensation: state prediction across the loop delay (off in the paper).
    """

    name: str = "paper"
    kappa_1: tuple[float, ...] = PAPER_KAPPA_1
    kappa_2: tuple[float, ...] = PAPER_KAPPA_2
    compensator: CompensatorKind = CompensatorKind.ADAPTIVE
    kappa_d: tuple[float, float, float] = PAPER_KAPPA_D
    kappa_theta: tuple[float, ...] = PAPER_KAPPA_THETA
    adaptation_time_base: AdaptationTimeBase = AdaptationTimeBase.PER_SECOND
    bias_terms: bool = False
    theta_initial: tuple[float, ...] = ()
    parameter_bounds: ParameterBounds = ParameterBounds.NONE
    theta_min: tuple[float, ...] = ()
    theta_max: tuple[float, ...] = ()
    sigma_per_s: float = 0.0
    freeze_adaptation_when_saturated: bool = False
    acceleration_reference: AccelerationReference = AccelerationReference.ANALYTIC
    acceleration_filter_tau_s: float = 0.05
    shaping: ReferenceShaping = ReferenceShaping.NONE
    max_dt_s: float = 0.2
    pid: PidGains = field(default_factory=PidGains)
    thrust: ThrustEmulation = field(default_factory=ThrustEmulation)
    delay_compensation: DelayCompensation = field(default_factory=DelayCompensation)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError("name: must be a non-empty string")
        _vector("kappa_1", self.kappa_1, 6, positive=True)
        _vector("kappa_2", self.kappa_2, 6, positive=True)
        _enum("compensator", self.compensator, CompensatorKind)
        _vector("kappa_d", self.kappa_d, 3, positive=True)
        _enum("adaptation_time_base", self.adaptation_time_base, AdaptationTimeBase)
        if not isinstance(self.bias_terms, bool):
            raise ValueError("bias_terms: must be true or false")
        n = self.n_theta
        _vector("kappa_theta", self.kappa_theta, n, non_negative=True)
        if self.theta_initial:
            _vector("theta_initial", self.theta_initial, n)
        _enum("parameter_bounds", self.parameter_bounds, ParameterBounds)
        if self.parameter_bounds is ParameterBounds.PROJECTION:
            _vector("theta_min", self.theta_min, n)
            _vector("theta_max", self.theta_max, n)
            for i, (lo, hi) in enumerate(zip(self.theta_min, self.theta_max)):
                if lo > hi:
                    raise ValueError(f"theta_min[{i}]: must be <= theta_max[{i}] ({lo} > {hi})")
            if self.theta_initial:
                for i, (lo, hi, v) in enumerate(zip(self.theta_min, self.theta_max, self.theta_initial)):
                    if not lo <= v <= hi:
                        raise ValueError(f"theta_initial[{i}]: {v} is outside [{lo}, {hi}]")
        else:
            if self.theta_min:
                _vector("theta_min", self.theta_min, n)
            if self.theta_max:
                _vector("theta_max", self.theta_max, n)
        _non_negative("sigma_per_s", self.sigma_per_s)
        if self.parameter_bounds is ParameterBounds.SIGMA and self.sigma_per_s <= 0.0:
            raise ValueError("sigma_per_s: must be > 0 with parameter_bounds: sigma")
        if not isinstance(self.freeze_adaptation_when_saturated, bool):
            raise ValueError("freeze_adaptation_when_saturated: must be true or false")
        _enum("acceleration_reference", self.acceleration_reference, AccelerationReference)
        _non_negative("acceleration_filter_tau_s", self.acceleration_filter_tau_s)
        _enum("shaping", self.shaping, ReferenceShaping)
        _positive("max_dt_s", self.max_dt_s)
        if not isinstance(self.pid, PidGains):
            raise ValueError("pid: must be a PID gains mapping")
        if not isinstance(self.thrust, ThrustEmulation):
            raise ValueError("thrust: must be a thrust-emulation mapping")
        if not isinstance(self.delay_compensation, DelayCompensation):
            raise ValueError("delay_compensation: must be a delay-compensation mapping")

    @property
    def n_theta(self) -> int:
        """Number of adapted parameters per vehicle: 6 (eq. (18)) or 9 with bias terms."""
        return 9 if self.bias_terms else 6

    @property
    def theta_names(self) -> tuple[str, ...]:
        """Names of the adapted parameters in order."""
        return THETA_NAMES + BIAS_NAMES if self.bias_terms else THETA_NAMES
