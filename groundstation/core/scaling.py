"""Scale-free presets: a preset's command-side numbers converted to one vehicle's limits.

The paper normalizes the command, ``u_theta = pitch / max_tilt``, ``u_phi = roll / max_tilt``,
``u_z = climb / max_climb`` (Section V), so that everything that multiplies or bounds ``u`` depends
on the vehicle: the model itself (``a1 = 1 / (g max_tilt)``, ``b1 = drag / (m g max_tilt)``,
``a3 = tau_z / max_climb``, ``b3 = 1 / max_climb``: ``sitl/params.py``), ``kappa_D``, the adaptation
gains, the projection box and the PID gains. A preset tuned on the paper's 15 deg Bebop is wrong
by a factor of two on a 30 deg airframe: its box excludes the vehicle's own identified model and
its velocity loop is twice as stiff in physical terms.

With ``ControllerParams.reference_limits`` a preset is stated for a vehicle with those limits;
:func:`scaled_for_vehicle` converts it to each vehicle, per world axis, by

    s_xy = max_tilt_ref / max_tilt,    s_z = max_climb_ref / max_climb

(the ratio of the two vehicles' ``u`` per radian of tilt and per m/s of climb). Scaled by ``s``:
``kappa_d``, ``kappa_theta``, ``theta_initial``, ``theta_min``, ``theta_max`` (all nine
parameters, each by its axis) and the PID's ``kp``, ``ki``, ``kd``, ``integral_limit``: in
physical units (tilt per m/s of velocity error, model per m/s^2, bias in tilt) the preset is then
the same on every vehicle. Why ``kappa_theta`` scales with ``s`` too: divide the error equation
``a v_dot + (b + kappa_D) v = a~ x_ddot + b~ x_dot + c~`` by ``a``; the parameter errors enter
relative to ``a``, and ``d(a~ / a)/dt = (kappa / a) G^T v``, so the adaptation runs at the same
speed when ``kappa`` is proportional to ``a``, i.e. to ``s``. The hover-thrust estimate of the
thrust emulation scales with the vehicle's configured hover thrust (``hover_thrust /
hover_thrust_ref``): gain and bounds, the bounds capped by the vehicle's thrust limits.

Only the limits enter, never the identified model: a deliberately wrong identified model (a
scenario's ``model_error``) leaves the gains and the box where they are, and the box keeps
containing the truth. A vehicle whose identified model (the initial ``Theta``) lies outside the
scaled box widens it to include that value (the projection never moves the initial model).

For a vehicle with the reference limits every factor is exactly 1.0, and the scaled preset is
the preset, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from groundstation.core.params import (
    ControllerParams,
    ParameterBounds,
    ReferenceLimits,
    VehicleModel,
)

_AXIS_OF_PARAMETER = (0, 0, 1, 1, 2, 2, 0, 1, 2)
"""World axis (x=0, y=1, z=2) of each parameter ``[a1, b1, a2, b2, a3, b3, c1, c2, c3]``."""

_THRUST_BOUND_MARGIN = 1e-3
"""The scaled hover-thrust bounds stay this far inside the vehicle's thrust limits."""


def command_scales(reference: ReferenceLimits | None, vehicle: VehicleModel) -> tuple[float, float, float]:
    """Per world axis (x, y, z) the factor from the reference normalization to ``vehicle``'s.

    ``(max_tilt_ref / max_tilt, same, max_climb_ref / max_climb)``; ``(1, 1, 1)`` without a reference.
    """
    if reference is None:
        return (1.0, 1.0, 1.0)
    s_xy = math.radians(reference.max_tilt_deg) / vehicle.max_tilt_rad
    s_z = reference.max_climb_rate_m_s / vehicle.max_climb_rate_m_s
    return (s_xy, s_xy, s_z)


def hover_thrust_scale(reference: ReferenceLimits | None, vehicle: VehicleModel) -> float:
    """``hover_thrust / hover_thrust_ref`` (1 without a reference)."""
    if reference is None:
        return 1.0
    return vehicle.hover_thrust / reference.hover_thrust


def _per_parameter(values: tuple[float, ...], scales: tuple[float, float, float]) -> tuple[float, ...]:
    return tuple(float(v) * scales[_AXIS_OF_PARAMETER[i]] for i, v in enumerate(values))


def _per_axis(values: tuple[float, float, float], scales: tuple[float, float, float]) -> tuple[float, float, float]:
    return (values[0] * scales[0], values[1] * scales[1], values[2] * scales[2])


def nominal_theta(vehicle: VehicleModel, params: ControllerParams) -> tuple[float, ...]:
    """The vehicle's identified ``[a1, b1, a2, b2, a3, b3]`` (+ zero bias terms)."""
    a, b = vehicle.identified_a, vehicle.identified_b
    theta = (a[0], b[0], a[1], b[1], a[2], b[2])
    return theta + ((0.0, 0.0, 0.0) if params.bias_terms else ())


def drag_for_load(vehicle: VehicleModel, load_kg: float) -> VehicleModel:
    """``vehicle`` with ``b1``, ``b2`` for carrying ``load_kg`` instead of ``identified_load_kg``.

    A tilt ``u max_tilt`` of the thrust that carries the vehicle and its load ``m_l`` (the
    autopilot's vertical loop holds both up) pushes ``(m + m_l) g tan(tilt)``; when the load moves
    with the vehicle the cable passes on its share, so ``x_ddot + c / (m + m_l) x_dot = g tan(tilt)``:
    ``a1 = 1 / (g tan max_tilt)`` does not depend on the load, ``b1 = c / ((m + m_l) g tan
    max_tilt)`` does (the paper's ``b1`` is the vehicle's own, identified without the bar). Hence

        b_xy(load) = b_xy(identified) (m + identified_load_kg) / (m + load_kg).

    ``a`` and the vertical model stay (a climb-rate autopilot follows the load; the thrust
    emulation's hover-thrust estimate absorbs it).
    """
    m = vehicle.mass_kg
    f = (m + vehicle.identified_load_kg) / (m + load_kg)
    b = vehicle.identified_b
    return replace(vehicle, identified_b=(b[0] * f, b[1] * f, b[2]), identified_load_kg=load_kg)


def scaled_for_vehicle(params: ControllerParams, vehicle: VehicleModel) -> ControllerParams:
    """``params`` converted to ``vehicle``'s limits (module docstring); no reference: unchanged.

    The result has no ``reference_limits``: its numbers are for this vehicle as they stand.
    """
    ref = params.reference_limits
    if ref is None:
        return params
    s = command_scales(ref, vehicle)
    theta_initial = _per_parameter(params.theta_initial, s)
    theta_min = _per_parameter(params.theta_min, s)
    theta_max = _per_parameter(params.theta_max, s)
    if params.parameter_bounds is ParameterBounds.PROJECTION:
        # the initial model always lies in the box: widen it where it does not
        th0 = theta_initial or nominal_theta(vehicle, params)
        theta_min = tuple(min(lo, v) for lo, v in zip(theta_min, th0))
        theta_max = tuple(max(hi, v) for hi, v in zip(theta_max, th0))
    pid = replace(
        params.pid,
        kp=_per_axis(params.pid.kp, s),
        ki=_per_axis(params.pid.ki, s),
        kd=_per_axis(params.pid.kd, s),
        integral_limit=_per_axis(params.pid.integral_limit, s),
    )
    h = hover_thrust_scale(ref, vehicle)
    th = params.thrust
    lo_cap = vehicle.min_thrust + _THRUST_BOUND_MARGIN
    hi_cap = vehicle.max_thrust - _THRUST_BOUND_MARGIN
    hover_min = th.hover_thrust_min * h
    hover_max = th.hover_thrust_max * h
    if h != 1.0:  # the shipped reference vehicle keeps its bounds bit for bit
        hover_min = min(max(hover_min, lo_cap), vehicle.hover_thrust)
        hover_max = max(min(hover_max, hi_cap), vehicle.hover_thrust)
    thrust = replace(
        th,
        hover_thrust_gain=th.hover_thrust_gain * h,
        hover_thrust_min=hover_min,
        hover_thrust_max=hover_max,
    )
    return replace(
        params,
        kappa_d=_per_axis(params.kappa_d, s),
        kappa_theta=_per_parameter(params.kappa_theta, s),
        theta_initial=theta_initial,
        theta_min=theta_min,
        theta_max=theta_max,
        pid=pid,
        thrust=thrust,
        reference_limits=None,
    )


def model_floor(params: ControllerParams, vehicle: VehicleModel, floor: float = 0.05) -> np.ndarray:
    """Lower bound of the predictor's ``a`` (x, y, z) for ``vehicle``: ``floor`` in reference units."""
    out: np.ndarray = floor * np.array(command_scales(params.reference_limits, vehicle))
    return out
