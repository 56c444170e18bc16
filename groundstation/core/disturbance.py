"""The disturbance observer: what the model eq. (15) does not explain, estimated and cancelled.

Why (docs/tuning.md section 3, departure 9): on the generalization benchmark the largest single
cause of payload error is wind on the vehicles. The drag a wind ``w`` adds is ``D w``: over the
Bebop-like vehicle's mass 0.1-0.8 m/s^2 for the benchmark's winds and gusts; the bias terms ``c``
of eq. (18) adapt to it, but
they are integrators of the velocity error at about 0.6 rad/s with ``kappa_D``, and a wind that
changes (a gust, a wind set in flight) is not cancelled before the payload has moved. Fed the
simulator's true wind force, the payload RMS of the tuning set dropped by a fifth.

The observer (per horizontal axis, plain floats): at each measurement the velocity the model
predicts for it is computed from the previous measurement, through the commands sent in between
(``predictor.predict_f``, with the estimate ``d`` in the model as a bias ``c - a d``), and the
difference from the measured velocity is the innovation ``e``:

    d <- clip(d + rate e, +-limit)

The shipped preset keeps one estimate for both vehicles (``common``), moved by the mean of their
innovations: the wind is the same on both, and the bar's twist, in which the vehicles move in
opposite directions, is then not in it (per vehicle, paper task 1's bar yaw went 0.6 -> 1.1 deg).

Since ``e ~ (d_true - d) dt``, ``d`` follows the disturbance with a first-order lag of
``1 / rate``. The controller adds ``-a d`` to the command and to the predictor's model
(:func:`model_bias`). The feed-forward for the cables' reaction (``shaping.cable_feedforward_f``)
is not a command the vehicle follows: the cable's pull cancels it when the bar moves as planned,
so the observer's own prediction leaves it out (``c + a (feedforward - d)``), else it would
estimate it as a disturbance and cancel it.

What it is blind to, and must be: it estimates every unmodelled force, the cables' too. With a
fast rate it cancels the cables' swinging pull as well, and a heavy bar's swing and twist then
grow (rate 1-2 rad/s on the tuning set's heavy lemniscates: 0.04 -> 0.09 m). 0.5 rad/s is
below the pendulum modes (2.7-4.4 rad/s) and follows the gusts' correlation time (2 s). It is
slowed with the loop for a long latency, and off on a pair slowed for its attitude lag
(``core/latency.py``).

Everything here is pure.
"""

from __future__ import annotations

from dataclasses import dataclass

HORIZONTAL_AXES = (0, 1, 3, 4)
"""The stacked axes (x, y of each vehicle) the observer estimates; z is the autopilot's."""


@dataclass(frozen=True, eq=False)
class DisturbanceState:
    """The observer's memory.

    Attributes:
        estimate: ``d`` per stacked axis (6 floats, z 0) [m/s^2].
        t_s: time of the measurement the last update used [s]; None before the first.
        pos_m, vel_m_s: that measurement (6 floats each) [m, m/s].
        feedforward_m_s2: the cables' feed-forward correction of the command computed from it
            (6 floats) [m/s^2].
    """

    estimate: tuple[float, ...] = (0.0,) * 6
    t_s: float | None = None
    pos_m: tuple[float, ...] = ()
    vel_m_s: tuple[float, ...] = ()
    feedforward_m_s2: tuple[float, ...] = (0.0,) * 6


def updated_estimate(
    estimate: tuple[float, ...] | list[float],
    measured_vel: list[float],
    predicted_vel: list[float],
    rate: float,
    limits: tuple[float, ...] | list[float],
    *,
    common: bool,
) -> tuple[float, ...]:
    """``d + rate (measured - predicted)`` on the horizontal axes, clipped to ``+-limits``
    (6 floats each) [m/s^2]. ``rate`` [1/s]: the innovation is the velocity the estimate missed
    over the interval, ``(d_true - d) dt``, so ``d' = rate (d_true - d)`` whatever the interval.
    ``common``: both vehicles take the mean of their innovations (module docstring)."""
    e = [m - p for m, p in zip(measured_vel, predicted_vel)]
    if common:
        e = [0.5 * (e[k % 3] + e[3 + k % 3]) for k in range(6)]
    out = list(estimate)
    for k in HORIZONTAL_AXES:
        x = out[k] + rate * e[k]
        lim = limits[k]
        out[k] = lim if x > lim else (-lim if x < -lim else x)
    return tuple(out)


def model_bias(c: list[float], a: list[float], estimate: tuple[float, ...] | list[float]) -> list[float]:
    """The model's bias with the disturbance in it: ``a x'' + b x' + (c - a d) = y`` is eq. (15)
    with ``x'' + d`` (6 floats each)."""
    return [ck - ak * dk for ck, ak, dk in zip(c, a, estimate)]
