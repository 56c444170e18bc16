"""Delay compensation for the loop's latency: the horizon and the loop's speed from one number.

The loop latency ``L`` [s] is the time from the capture of a measurement to the setpoint computed
from it acting on the autopilot: the measurement's own latency (motion capture to the ground
station), its mean wait for the control tick, and the command link (mean, jitter included). The
autopilot's attitude lag comes after it and is modelled by the predictor itself (each vehicle's
``attitude_tau_s``, ``predictor.py``), so it is not part of ``L``.

A preset with ``delay_compensation.horizon_from_latency`` states its ``latency_s`` and
``horizon_s`` for the loop it was tuned on (the reference ``L_ref``, ``h_ref``); for a loop of
latency ``L`` (:func:`delay_for_latency`):

    s         = clip(L_ref / L, min_gain_scale, 1)
    latency_s = max(L, L_ref)
    horizon_s = latency_s + (h_ref - L_ref) / s

and the horizontal loop runs ``s`` times slower (:func:`with_latency`): ``kappa_d`` x, y and
``kappa_1`` of x_F, y_F times ``s``, the adaptation gains of a1, b1, a2, b2, the disturbance
observer's rate and the gain of ``line_yaw_low_band`` times ``s``, and the adaptation gains of
the bias terms c1, c2 times ``s^2`` (an integrator: the error equation ``a v' = -kappa_d v -
c~``, ``c~' = kappa_c v`` keeps its damping when ``kappa_c`` scales with ``kappa_d^2``); the
horizon's lead beyond the latency, a time constant of the loop, stretches by ``1 / s``.

Why (docs/tuning.md section 8, measured on task 1 with the Bebop-like pair):

* the predictor removes a delay it knows, but a latency it underestimates is left in the loop:
  with the reference gains, 100 ms more command latency crashes task 1 when the predictor
  assumes half of it. Keeping ``gain * L`` constant keeps a given *relative* error of ``L`` the
  same fraction of the loop's time scale; below ``min_gain_scale`` the tracking cost grows
  faster than the robustness gained (task 1 with 100 ms more latency: 0.031 m RMS at s = 0.5,
  0.050 m at 0.4), and 0.5 still holds 0.2 s of command latency assumed at half.
* a latency at or below the reference keeps the preset as it is (``s = 1``): assuming a short
  latency a little too long costs nothing measurable (the paper's 49 ms loop flies the same with
  ``latency_s`` 0.05 or 0.1), underestimating it is what crashes; so the tuned presets are exactly
  the presets on every shipped config.

The same horizontal gains are also slowed for a slow attitude response
(:func:`with_attitude_lag`, ``delay_compensation.attitude_gain_scaling``): a pair whose slower
vehicle's roll/pitch lag (2 zeta / omega_n) ``tau`` exceeds the preset's reference
(``attitude_reference_tau_s``, else its ``attitude_tau_s``, the lag its gains were tuned with) runs
its horizontal loop ``s_att = clip(reference / tau, min_gain_scale, 1)`` times slower, with the
same rule as above (``kappa_d``, ``kappa_1`` x, y and the a, b adaptation gains times ``s_att``,
the c1, c2 gains times ``s_att^2``; the horizon is not changed: the predictor models the lag
itself). Why: the velocity loop's crossover must stay below the attitude bandwidth, whose phase
lag grows with ``tau``. A faster vehicle keeps the preset (``s_att = 1``). Measured with the
X500-class pair (0.25 s; docs/tuning.md section 6): with the reference at the 0.15 s the gains
were tuned with (``s_att`` 0.6), no crash in 22 random missions (9 without the scaling, 5 with a
0.2 s reference), at the price of 0.16 m instead of 0.06 m RMS on the 4.1 m/s^2 circle. With the
second-order attitude model (2026-12-24) the reference is 0.17 s (``s_att`` 0.68): the same 2
crashes as at 0.15 s in 64 tuning missions, 8-9 % lower payload RMS, the circle at 0.109 m.
A pair slowed this way flies without the disturbance observer (``core/disturbance.py``): with
it, the X500-class pair crashed 2 of 32 tuning missions (none without), and a PX4 pair with
attitude loops at 6 rad/s 2 of 16 (also at a quarter of its rate), its adapted ``a``, ``b`` and
the estimate running to their bounds together.

Everything here is pure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from groundstation.core.params import ControllerParams, DelayCompensation


@dataclass(frozen=True)
class DelayResolution:
    """The delay compensation for one loop latency.

    Attributes:
        loop_latency_s: the loop latency it was derived from [s].
        latency_s: the latency the predictor assumes [s].
        horizon_s: the prediction horizon [s].
        gain_scale: ``s`` of the module docstring, in (0, 1].
    """

    loop_latency_s: float
    latency_s: float
    horizon_s: float
    gain_scale: float


def loop_latency_s(
    *,
    measurement_latency_s: float,
    measurement_rate_hz: float,
    control_rate_hz: float,
    link_latency_s: float,
    link_jitter_s: float = 0.0,
) -> float:
    """Capture -> setpoint acting [s], from the loop's configured delays.

    ``measurement_latency_s`` + the mean age of the newest measurement at a control tick (half the
    shorter of the measurement and control periods: the tick uses the newest frame) +
    ``link_latency_s`` + half ``link_jitter_s`` (a uniform extra delay in ``[0, jitter]``).

    Raises:
        ValueError: a delay is negative or not finite, or a rate is not positive.
    """
    for name, v in (
        ("measurement_latency_s", measurement_latency_s),
        ("link_latency_s", link_latency_s),
        ("link_jitter_s", link_jitter_s),
    ):
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"{name}: must be a finite number >= 0, got {v!r}")
    for name, v in (("measurement_rate_hz", measurement_rate_hz), ("control_rate_hz", control_rate_hz)):
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"{name}: must be a finite number > 0, got {v!r}")
    tick_wait_s = 0.5 / max(measurement_rate_hz, control_rate_hz)
    return measurement_latency_s + tick_wait_s + link_latency_s + 0.5 * link_jitter_s


def delay_for_latency(dc: DelayCompensation, loop_latency: float) -> DelayResolution:
    """The latency, horizon and gain scale for a loop of latency ``loop_latency`` [s] (module
    docstring), from ``dc``'s reference ``latency_s`` and ``horizon_s``.

    Raises:
        ValueError: ``loop_latency`` is negative or not finite, or the horizon would exceed 1 s.
    """
    if not (math.isfinite(loop_latency) and loop_latency >= 0.0):
        raise ValueError(f"loop latency: must be a finite number >= 0 s, got {loop_latency!r}")
    l_ref, h_ref = dc.latency_s, dc.horizon_s
    if loop_latency <= l_ref:  # the tuned preset, bit for bit
        return DelayResolution(loop_latency, l_ref, h_ref, 1.0)
    s = max(dc.min_gain_scale, l_ref / loop_latency) if l_ref > 0.0 else dc.min_gain_scale
    horizon = loop_latency + (h_ref - l_ref) / s
    if horizon > 1.0:
        raise ValueError(
            f"loop latency {loop_latency * 1000:.0f} ms: too long for the delay compensation "
            f"(horizon {horizon:.2f} s > 1 s)"
        )
    return DelayResolution(loop_latency, loop_latency, horizon, s)


def with_latency(params: ControllerParams, loop_latency: float) -> tuple[ControllerParams, DelayResolution | None]:
    """``params`` for a loop of latency ``loop_latency`` [s] (module docstring), and the resolution.

    A preset without ``horizon_from_latency`` (or without delay compensation) is returned as it
    is, with None. The result states the derived numbers and ``horizon_from_latency: false``:
    resolving it again changes nothing.
    """
    dc = params.delay_compensation
    if not (dc.enabled and dc.horizon_from_latency):
        return params, None
    res = delay_for_latency(dc, loop_latency)
    new_dc = replace(dc, latency_s=res.latency_s, horizon_s=res.horizon_s, horizon_from_latency=False)
    return _horizontal_slower(params, res.gain_scale, new_dc), res


def _horizontal_slower(params: ControllerParams, s: float, dc: DelayCompensation) -> ControllerParams:
    """``params`` with its horizontal loop ``s`` times slower (module docstring) and ``dc``."""
    if s == 1.0:
        return replace(params, delay_compensation=dc)
    kappa_1 = (params.kappa_1[0] * s, params.kappa_1[1] * s) + tuple(params.kappa_1[2:])
    kd = params.kappa_d
    kappa_theta = list(params.kappa_theta)
    for i in (0, 1, 2, 3):  # a1, b1, a2, b2
        kappa_theta[i] *= s
    if params.bias_terms:
        for i in (6, 7):  # c1, c2
            kappa_theta[i] *= s * s
    dob = params.disturbance_observer
    band = params.line_yaw_low_band
    return replace(
        params,
        kappa_1=kappa_1,
        kappa_d=(kd[0] * s, kd[1] * s, kd[2]),
        kappa_theta=tuple(kappa_theta),
        delay_compensation=dc,
        disturbance_observer=replace(dob, rate_rad_s=dob.rate_rad_s * s),
        line_yaw_low_band=replace(band, gain_1_s=band.gain_1_s * s),
    )


def attitude_gain_scale(dc: DelayCompensation, attitude_tau_s: float) -> float:
    """``s_att`` (module docstring) for a pair whose slower vehicle lags ``attitude_tau_s`` [s].

    Raises:
        ValueError: the lag is negative or not finite.
    """
    if not (math.isfinite(attitude_tau_s) and attitude_tau_s >= 0.0):
        raise ValueError(f"attitude lag: must be a finite number >= 0 s, got {attitude_tau_s!r}")
    ref = dc.gain_reference_tau_s
    if attitude_tau_s <= ref:
        return 1.0
    return max(dc.min_gain_scale, ref / attitude_tau_s)


def with_attitude_lag(params: ControllerParams, attitude_tau_s: float) -> tuple[ControllerParams, float]:
    """``params`` for a pair whose slower vehicle lags ``attitude_tau_s`` [s], and ``s_att``.

    A preset without ``attitude_gain_scaling`` (or without delay compensation), or a pair that
    does not lag more than the reference, is returned as it is (scale 1). A slowed result has
    ``attitude_gain_scaling: false``: resolving it again changes nothing; :func:`with_latency`
    then applies on top of it.
    """
    dc = params.delay_compensation
    if not (dc.enabled and dc.attitude_gain_scaling):
        return params, 1.0
    s = attitude_gain_scale(dc, attitude_tau_s)
    if s == 1.0:
        return params, 1.0
    slowed = _horizontal_slower(params, s, replace(dc, attitude_gain_scaling=False))
    if slowed.disturbance_observer.enabled:  # not on a slowed loop (module docstring)
        slowed = replace(slowed, disturbance_observer=replace(slowed.disturbance_observer, enabled=False))
    return slowed, s
