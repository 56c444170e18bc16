"""Configuration of the control core: vehicles, payload, controller presets.

Frozen dataclasses with YAML-friendly field types only (``float``, ``int``, ``bool``, ``str``,
``tuple[float, ...]``, ``tuple[float, float, float]``, ``str`` enums, nested frozen dataclasses,
``X | None``) so that ``groundstation.schema.build`` can construct them from YAML. Defaults are
the paper's values (Section VI; docs/design.md section 3). Each field declares its range
(``core/validation.py``); every ``__post_init__`` checks them, then the cross-field rules, and
raises ``ValueError("field: reason")``.

Adapted parameter vector per vehicle (eq. (18)): ``Theta = [a1, b1, a2, b2, a3, b3]``, extended
with bias terms ``[c1, c2, c3]`` when ``bias_terms`` is true (see ``adaptive.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from groundstation.core.types import AutopilotKind
from groundstation.core.validation import (
    choice,
    flag,
    non_negative,
    number,
    numbers,
    positive,
    text,
    validate_fields,
)

PAPER_KAPPA_1 = (2.5, 2.5, 3.0, 2.0, 2.0, 2.0)
PAPER_KAPPA_2 = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
PAPER_KAPPA_D = (2.7, 2.7, 3.0)
PAPER_KAPPA_THETA = (1.0e-3, 1.0e-4, 1.0e-3, 1.0e-4, 2.0e-3, 5.0e-3)
"""Paper Section VI: ``1e-3 diag(1.0, 0.1, 1.0, 0.1, 2.0, 5.0)`` (6x6, not 3x3: docs/design.md)."""

THETA_NAMES = ("a1", "b1", "a2", "b2", "a3", "b3")
BIAS_NAMES = ("c1", "c2", "c3")


class CompensatorKind(str, Enum):
    """Dynamic layer: the paper's adaptive compensator or the fixed-parameter PID baseline."""

    ADAPTIVE = "adaptive"
    PID = "pid"


class ParameterBounds(str, Enum):
    """How adapted parameters are kept bounded (docs/design.md: eq. (19) alone drifts)."""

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
    """Meaning of ``kappa_theta`` (the paper is ambiguous, docs/design.md section 7)."""

    PER_SECOND = "per_second"
    """``Theta += kappa G^T v dt`` with dt from measurement timestamps."""
    PER_SAMPLE = "per_sample"
    """``Theta += kappa G^T v`` once per new measurement (gain per control sample)."""


class TiltLimit(str, Enum):
    """How the roll and pitch commands are limited (``command_mapping.py``)."""

    PER_AXIS = "per_axis"
    """The paper (Section V): ``u_theta``, ``u_phi`` each clipped to [-1, 1], i.e. pitch and roll
    each within ``max_tilt``; on a diagonal the combined tilt reaches ~1.4 ``max_tilt``."""
    COMBINED = "combined"
    """Also limit the combined tilt ``acos(cos roll cos pitch)`` to ``max_tilt``, keeping the
    direction of the horizontal thrust (what an autopilot's tilt limit does): on a diagonal
    about 28 % less horizontal authority than two per-axis limits (a departure from the paper)."""


class AccelerationReference(str, Enum):
    """How ``x_ddot_ref`` is obtained."""

    ANALYTIC = "analytic"
    """Derivative of eq. (3) and of ``J^{-1}`` (kinematic.py)."""
    FILTERED_DIFFERENCE = "filtered_difference"
    """Low-pass filtered difference of ``x_ref_dot`` over measurement time."""


def _check_length(name: str, values: tuple[float, ...], length: int) -> None:
    """A tuple field whose length depends on another field (``n_theta``)."""
    if len(values) != length:
        raise ValueError(f"{name}: must have {length} entries, got {len(values)}")


@dataclass(frozen=True)
class VehicleModel:
    """What the ground station knows of one vehicle.

    Attributes:
        autopilot: command style (climb rate or collective thrust).
        mass_kg: vehicle mass [kg]: its share of the thrust that also pushes the bar
            (``cable_feedforward``), and reporting.
        max_tilt_deg: |roll|, |pitch| (and, with ``tilt_limit: combined``, combined) tilt limit
            [deg], at most 45 (the small-angle model eq. (14)); ``u = 1`` <-> this tilt.
        max_climb_rate_m_s: ``u_z = 1`` <-> this climb rate [m/s].
        hover_thrust: initial hover-thrust estimate [0, 1] (thrust autopilots).
        min_thrust, max_thrust: normalized thrust command limits (thrust autopilots).
        identified_a, identified_b: nominal ``A``, ``B`` diagonals of eq. (15) (Section VI).
        identified_load_kg: what the vehicle carried beyond its own mass when ``A``, ``B`` were
            identified [kg] (its share of a bar hung from it: ``identify`` writes half the log's
            bar mass); 0: identified flying alone, as the paper's model. ``b1``, ``b2`` are drag
            over thrust, so they depend on it (``scaling.drag_for_load``).
        yaw_deg: commanded heading [deg, ENU] (the paper leaves yaw free).
        attitude_tau_s: first-order model of this vehicle's roll/pitch response [s] (about
            ``2 zeta / omega_n`` of its attitude loop), used by the delay compensation; None: the
            preset's ``delay_compensation.attitude_tau_s``.
        attitude_damping_ratio: damping ratio zeta of that response, which is then modelled as
            second order: the delay compensation predicts it as a delay followed by a shorter lag
            (``predictor.attitude_delay_and_lag``); 0: the first-order lag alone; None: the
            preset's ``delay_compensation.attitude_damping_ratio``.
    """

    autopilot: AutopilotKind = choice(AutopilotKind, AutopilotKind.CLIMB_RATE)
    mass_kg: float = positive(0.5)
    max_tilt_deg: float = positive(15.0, le=45.0)
    max_climb_rate_m_s: float = positive(1.0)
    hover_thrust: float = number(0.5)
    min_thrust: float = number(0.05)
    max_thrust: float = number(0.95)
    identified_a: tuple[float, float, float] = numbers((0.39, 0.40, 0.25), length=3, gt=0.0)
    identified_b: tuple[float, float, float] = numbers((0.21, 0.20, 1.01), length=3, ge=0.0)
    identified_load_kg: float = non_negative(0.0)
    yaw_deg: float = number(0.0)
    attitude_tau_s: float | None = non_negative(None, le=1.0)
    attitude_damping_ratio: float | None = non_negative(None, le=2.0)

    def __post_init__(self) -> None:
        validate_fields(self)
        if not 0.0 <= self.min_thrust < self.max_thrust <= 1.0:
            raise ValueError("min_thrust: need 0 <= min_thrust < max_thrust <= 1")
        if not self.min_thrust < self.hover_thrust < self.max_thrust:
            raise ValueError(
                f"hover_thrust: must lie strictly between min_thrust and max_thrust, got {self.hover_thrust}"
            )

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
        bar_mass_kg: nominal bar mass [kg], the part of the payload the controller is told of
            (``cable_feedforward``: half of it hangs from each vehicle), and reporting.
    """

    bar_length_m: float = positive(1.45)
    cable_length_m: float = positive(0.8)
    bar_mass_kg: float = non_negative(0.155)

    def __post_init__(self) -> None:
        validate_fields(self)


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

    kp: tuple[float, float, float] = numbers((2.7, 2.7, 3.0), length=3, ge=0.0)
    ki: tuple[float, float, float] = numbers((0.8, 0.8, 0.8), length=3, ge=0.0)
    kd: tuple[float, float, float] = numbers((0.1, 0.1, 0.05), length=3, ge=0.0)
    integral_limit: tuple[float, float, float] = numbers((0.3, 0.3, 0.5), length=3, ge=0.0)
    derivative_tau_s: float = non_negative(0.05)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class ThrustEmulation:
    """Ground-station climb-rate loop for THRUST (PX4) autopilots (``command_mapping.py``).

    The climb-rate command ``c = u_z max_climb_rate`` is turned into a vertical acceleration
    ``(c - z_dot) / tau_z_s`` and a collective thrust through an adapted hover thrust, so that
    the paper's ``A``, ``B`` still describe the vehicle as seen by the compensator.

    With ``reference_limits`` the gain and the bounds are stated for a vehicle of the reference
    hover thrust and scale with the vehicle's own (``hover_thrust / hover_thrust_ref``): the
    loop ``d z_dd / dt ~ g gain / T_hover (c - z_dot)`` then has the same time constant on every
    airframe, and the bounds are the same fractions of its hover thrust (capped by its thrust
    limits).

    Attributes:
        tau_z_s: time constant of the emulated climb-rate loop [s] (``tau_z`` of eq. (14));
            the paper's ``a3 / b3 = 0.25 / 1.01`` suggests 0.25 s. A thrust vehicle's identified
            ``a3``, ``b3`` describe this emulated loop: ``a3 = tau_z / max_climb``, ``b3 = 1 / max_climb``.
        hover_thrust_gain: ``d T_hover / dt = gain (c - z_dot)`` [1/m].
        hover_thrust_min, hover_thrust_max: bounds of the hover-thrust estimate.
        max_vertical_acc_m_s2: bound of the emulated vertical acceleration command [m/s^2], below
            9 m/s^2 (the thrust must stay positive).
    """

    tau_z_s: float = positive(0.25)
    hover_thrust_gain: float = non_negative(0.2)
    hover_thrust_min: float = number(0.1)
    hover_thrust_max: float = number(0.9)
    max_vertical_acc_m_s2: float = positive(5.0, lt=9.0)

    def __post_init__(self) -> None:
        validate_fields(self)
        if not 0.0 < self.hover_thrust_min < self.hover_thrust_max < 1.0:
            raise ValueError("hover_thrust_min: need 0 < hover_thrust_min < hover_thrust_max < 1")


@dataclass(frozen=True)
class ReferenceLimits:
    """The vehicle normalization a preset's command-side numbers are stated for (``scaling.py``).

    The paper's normalized command ``u = [pitch / max_tilt, roll / max_tilt, climb / max_climb]``
    makes every number that multiplies or bounds ``u`` (``kappa_D``, ``kappa_Theta``, the
    parameter box, the PID gains, the model ``A``, ``B`` themselves: ``a1 = 1 / (g max_tilt)``,
    ``a3 = tau_z / max_climb``) depend on the vehicle's limits. A preset that states these limits
    is written for a vehicle with them, and :func:`groundstation.core.scaling.scaled_for_vehicle`
    converts each such number to every other vehicle so that its *physical* meaning (tilt per m/s
    of velocity error, climb rate per m/s, the model per m/s^2) is the same: x, y entries times
    ``max_tilt_ref / max_tilt``, z entries times ``max_climb_ref / max_climb``, hover-thrust
    bounds and gain times ``hover_thrust / hover_thrust_ref``. For a vehicle with the reference
    limits every factor is exactly 1.

    Attributes:
        max_tilt_deg: the reference ``u_theta = u_phi = 1`` tilt [deg].
        max_climb_rate_m_s: the reference ``u_z = 1`` climb rate [m/s].
        hover_thrust: the reference hover thrust (thrust autopilots) [normalized].
    """

    max_tilt_deg: float = positive(15.0, le=45.0)
    max_climb_rate_m_s: float = positive(1.0)
    hover_thrust: float = number(0.5, gt=0.0, lt=1.0)

    def __post_init__(self) -> None:
        validate_fields(self)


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
            latency + wait for the control tick + command link. This and the next three times
            are each in [0, 1] s.
        horizon_s: how far ahead of the measurement time the state is predicted [s].
        attitude_tau_s: first-order model of the autopilot's roll/pitch response [s] (0: none),
            for a vehicle whose model does not state its own (``VehicleModel.attitude_tau_s``).
        attitude_damping_ratio: damping ratio of that response, for a vehicle whose model does
            not state its own: in (0, 2], the response is second order and predicted as a delay
            plus a shorter lag (``predictor.attitude_delay_and_lag``); 0: a first-order lag.
        velocity_lag_s: age of the velocity estimate relative to the position [s] (linear fit:
            half its window).
        delayed_adaptation: adapt (eq. (19)) with each cycle's regressor and velocity reference
            paired with the velocity later *measured* for its prediction target (True), or
            with the predicted velocity error of the cycle itself (False).
        horizon_from_latency: derive ``latency_s``, ``horizon_s`` and the speed of the
            horizontal loop from the flight's loop latency (``core/latency.py``): the configured
            delays in ``resolve_setup``, the measured latency in a live flight. ``latency_s`` and
            ``horizon_s`` are then the reference the preset's gains were tuned for; the resolved
            controller of a flight states the derived numbers (and this flag false).
        min_gain_scale: with ``horizon_from_latency``, the slowest the horizontal loop is made:
            its gains are scaled by ``clip(latency_s / latency, min_gain_scale, 1)`` (in (0, 1]);
            also the floor of ``attitude_gain_scaling``'s factor.
        attitude_gain_scaling: slow the horizontal loop for a pair whose attitude response lags
            more than ``attitude_reference_tau_s`` (``core/latency.py``, ``with_attitude_lag``).
        attitude_reference_tau_s: the slowest attitude response the preset's horizontal gains fly
            unchanged [s] (``attitude_gain_scaling``); None: ``attitude_tau_s``, the lag they
            were tuned with.
        feedforward_lead_per_lag: for a vehicle whose attitude response lags more (or less)
            than ``attitude_tau_s`` (the lag the preset was tuned with), its feed-forward
            acceleration is taken from the shaped reference this many seconds later (earlier)
            per second of the difference [s/s] (``controller.py``; with ``cable_flatness``
            shaping); 0: none.
    """

    enabled: bool = flag(False)
    latency_s: float = non_negative(0.05, le=1.0)
    horizon_s: float = non_negative(0.1, le=1.0)
    attitude_tau_s: float = non_negative(0.15, le=1.0)
    attitude_damping_ratio: float = non_negative(0.0, le=2.0)
    velocity_lag_s: float = non_negative(0.025, le=1.0)
    delayed_adaptation: bool = flag(False)
    horizon_from_latency: bool = flag(False)
    min_gain_scale: float = positive(0.5, le=1.0)
    attitude_gain_scaling: bool = flag(False)
    attitude_reference_tau_s: float | None = positive(None, le=1.0)
    feedforward_lead_per_lag: float = non_negative(0.0, le=2.0)

    def __post_init__(self) -> None:
        validate_fields(self)

    def feedforward_lead_s(self, attitude_tau_s: float) -> float:
        """The feed-forward lead for a vehicle whose attitude response lags ``attitude_tau_s``
        [s] (``feedforward_lead_per_lag``; negative for a faster one: a delay)."""
        return self.feedforward_lead_per_lag * (attitude_tau_s - self.attitude_tau_s)

    @property
    def gain_reference_tau_s(self) -> float:
        """The attitude lag up to which the horizontal gains stay as they are [s]."""
        return self.attitude_tau_s if self.attitude_reference_tau_s is None else self.attitude_reference_tau_s


@dataclass(frozen=True)
class DisturbanceObserver:
    """An estimate of the horizontal acceleration the model eq. (15) does not explain (wind on the
    vehicles, mostly), from the predictor's own model, cancelled in the command:
    ``core/disturbance.py``; not in the paper. Needs ``delay_compensation``.

    Attributes:
        enabled: estimate and cancel it (True) or not (False, the paper).
        rate_rad_s: how fast the estimate follows the disturbance (a first-order lag of
            ``1 / rate_rad_s``) [rad/s], in (0, 20]; slowed with the horizontal loop for a long
            latency (``core/latency.py``). A pair whose loop is slowed for its attitude lag flies
            without the observer.
        limit_fraction: the largest estimate, per axis, as a fraction of the vehicle's
            acceleration at its tilt limit ``g tan(max_tilt)``, in (0, 1].
        common: one estimate for both vehicles, from the mean of their innovations (True: the
            wind is the same on both, and the bar's twist, in which they move in opposite
            directions, is not in it), or one per vehicle (False).
    """

    enabled: bool = flag(False)
    rate_rad_s: float = positive(0.5, le=20.0)
    limit_fraction: float = positive(0.5, le=1.0)
    common: bool = flag(True)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class LineYawLowBand:
    """A second feedback on the line's yaw error ``alpha_F`` (not in the paper), low-passed:
    ``alpha_F_dot_ref += gain_1_s * y``, ``y`` the error (on the circle, held within
    ``limit_rad``) through a first-order low-pass of time constant ``tau_s``. It adds gain at the
    frequencies of a turn (a bar following a curve's tangent, a spin) and little at the bar's
    twist mode (1-1.5 Hz), which bounds ``kappa_1`` of alpha_F (docs/tuning.md section 3).

    Attributes:
        gain_1_s: the gain [rad/s per rad]; 0: off (the paper).
        tau_s: the low-pass time constant [s].
        limit_rad: the largest error the filter takes [rad].
    """

    gain_1_s: float = non_negative(0.0, le=5.0)
    tau_s: float = positive(0.6, le=10.0)
    limit_rad: float = positive(0.3, le=math.pi)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class ControllerParams:
    """One controller preset (``configs/controllers.yaml``: 'paper', 'adaptive', 'pid').

    Defaults are the paper as published, except ``tilt_limit`` (combined, as every autopilot
    limits its tilt; the ``paper`` preset says ``per_axis``).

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
        cable_feedforward: the feed-forward acceleration of each vehicle accounts for the
            cables' reaction: the thrust that accelerates a vehicle also accelerates its share
            of the bar (``shaping.cable_feedforward_f``; needs ``cable_flatness`` shaping; off
            in the paper).
        disturbance_observer: the estimate of the unmodelled horizontal acceleration (off in
            the paper).
        line_yaw_low_band: the low-passed second feedback on alpha_F's error (off in the paper).
        drag_for_load: start each vehicle's ``b1``, ``b2`` at the configured bar's load rather
            than at the load they were identified with (``scaling.drag_for_load``; off in the
            paper, whose model is the vehicle's own).
        origin_share: where on the line eq. (3) feeds back the position, as a share of
            ``rho_F`` from vehicle 1: 0 is ``x_F``, vehicle 1 (the paper), 0.5 the vehicles'
            midpoint (``kinematic.kinematic_reference``).
        tilt_limit: per-axis roll/pitch limits only (the paper) or also the combined tilt.
        reference_limits: the vehicle limits the command-side numbers (``kappa_d``,
            ``kappa_theta``, ``theta_initial``, ``theta_min``, ``theta_max``, ``pid``, the
            hover-thrust bounds and gain) are stated for; each vehicle gets them converted to its
            own limits (:class:`ReferenceLimits`). None: used as they are on every vehicle.
    """

    name: str = text("paper")
    kappa_1: tuple[float, ...] = numbers(PAPER_KAPPA_1, length=6, gt=0.0)
    kappa_2: tuple[float, ...] = numbers(PAPER_KAPPA_2, length=6, gt=0.0)
    compensator: CompensatorKind = choice(CompensatorKind, CompensatorKind.ADAPTIVE)
    kappa_d: tuple[float, float, float] = numbers(PAPER_KAPPA_D, length=3, gt=0.0)
    kappa_theta: tuple[float, ...] = numbers(PAPER_KAPPA_THETA, ge=0.0)  # length: n_theta
    adaptation_time_base: AdaptationTimeBase = choice(AdaptationTimeBase, AdaptationTimeBase.PER_SECOND)
    bias_terms: bool = flag(False)
    theta_initial: tuple[float, ...] = numbers((), allow_empty=True)  # length: n_theta if given
    parameter_bounds: ParameterBounds = choice(ParameterBounds, ParameterBounds.NONE)
    theta_min: tuple[float, ...] = numbers((), allow_empty=True)  # length: n_theta if given or projection
    theta_max: tuple[float, ...] = numbers((), allow_empty=True)
    sigma_per_s: float = non_negative(0.0)
    freeze_adaptation_when_saturated: bool = flag(False)
    acceleration_reference: AccelerationReference = choice(AccelerationReference, AccelerationReference.ANALYTIC)
    acceleration_filter_tau_s: float = non_negative(0.05)
    shaping: ReferenceShaping = choice(ReferenceShaping, ReferenceShaping.NONE)
    max_dt_s: float = positive(0.2)
    pid: PidGains = field(default_factory=PidGains)
    thrust: ThrustEmulation = field(default_factory=ThrustEmulation)
    delay_compensation: DelayCompensation = field(default_factory=DelayCompensation)
    cable_feedforward: bool = flag(False)
    disturbance_observer: DisturbanceObserver = field(default_factory=DisturbanceObserver)
    line_yaw_low_band: LineYawLowBand = field(default_factory=LineYawLowBand)
    drag_for_load: bool = flag(False)
    origin_share: float = non_negative(0.0, le=1.0)
    tilt_limit: TiltLimit = choice(TiltLimit, TiltLimit.COMBINED)
    reference_limits: ReferenceLimits | None = None

    def __post_init__(self) -> None:
        validate_fields(self)
        n = self.n_theta
        _check_length("kappa_theta", self.kappa_theta, n)
        if self.theta_initial:
            _check_length("theta_initial", self.theta_initial, n)
        projection = self.parameter_bounds is ParameterBounds.PROJECTION
        for name in ("theta_min", "theta_max"):
            if projection or getattr(self, name):
                _check_length(name, getattr(self, name), n)
        if projection:
            for i, (lo, hi) in enumerate(zip(self.theta_min, self.theta_max)):
                if lo > hi:
                    raise ValueError(f"theta_min[{i}]: must be <= theta_max[{i}] ({lo} > {hi})")
            if self.theta_initial:
                for i, (lo, hi, v) in enumerate(zip(self.theta_min, self.theta_max, self.theta_initial)):
                    if not lo <= v <= hi:
                        raise ValueError(f"theta_initial[{i}]: {v} is outside [{lo}, {hi}]")
        if self.parameter_bounds is ParameterBounds.SIGMA and self.sigma_per_s <= 0.0:
            raise ValueError("sigma_per_s: must be > 0 with parameter_bounds: sigma")
        if not isinstance(self.pid, PidGains):
            raise ValueError("pid: must be a PID gains mapping")
        if not isinstance(self.thrust, ThrustEmulation):
            raise ValueError("thrust: must be a thrust-emulation mapping")
        if not isinstance(self.delay_compensation, DelayCompensation):
            raise ValueError("delay_compensation: must be a delay-compensation mapping")
        if not isinstance(self.disturbance_observer, DisturbanceObserver):
            raise ValueError("disturbance_observer: must be a disturbance-observer mapping")
        if not isinstance(self.line_yaw_low_band, LineYawLowBand):
            raise ValueError("line_yaw_low_band: must be a mapping of gain_1_s, tau_s, limit_rad")
        if self.disturbance_observer.enabled and not self.delay_compensation.enabled:
            raise ValueError("disturbance_observer: needs delay_compensation (its model is the predictor's)")
        if self.cable_feedforward and self.shaping is not ReferenceShaping.CABLE_FLATNESS:
            raise ValueError("cable_feedforward: needs shaping: cable_flatness (the cables' forces come from it)")
        if self.reference_limits is not None and not isinstance(self.reference_limits, ReferenceLimits):
            raise ValueError("reference_limits: must be a reference-limits mapping")

    @property
    def n_theta(self) -> int:
        """Number of adapted parameters per vehicle: 6 (eq. (18)) or 9 with bias terms."""
        return 9 if self.bias_terms else 6

    @property
    def theta_names(self) -> tuple[str, ...]:
        """Names of the adapted parameters in order."""
        return THETA_NAMES + BIAS_NAMES if self.bias_terms else THETA_NAMES
