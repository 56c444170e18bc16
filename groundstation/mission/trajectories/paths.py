"""Paths: the payload centre's position (and its time derivatives up to snap) over a segment.

Three kinds, each a frozen dataclass with ``duration_s`` and ``eval(t)`` (``t`` in seconds on the
segment's own clock, already clamped by the caller):

* :class:`ConstantPath`: one position (``hold``).
* :class:`HermitePath`: piecewise 9th-order Hermite polynomials through knots (``goto``,
  ``waypoints``); it carries yaw and pitch as two extra dimensions.
* :class:`JoinPath`: one 9th-order polynomial per dimension from one full state (position and
  derivatives up to snap, yaw and pitch with theirs) to another (``transition_s`` moves between
  segments that do not stop).
* :class:`PhasePath`: a periodic curve ``x_i = c_i + A_i sin(k_i phi + phase_i)`` driven by the
  phase ``phi(t)`` of a :class:`PhaseProfile` (``omega = 2 pi / T`` at full speed, ramped in and out
  smoothly). Time derivatives follow from Faa di Bruno's formula. The paper's lemniscates
  (eqs. (26), (28)) and circle (eq. (27)) are such curves (see ``shapes.py``).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from groundstation.core.geometry import TWO_PI
from groundstation.core.validation import non_negative, number, positive, validate_fields
from groundstation.mission.trajectories.polynomials import H9, H9_FULL, S7, S7_INT, horner

__all__ = [
    "Axis",
    "ConstantPath",
    "Derivatives",
    "HermitePath",
    "JoinPath",
    "PathEval",
    "PayloadPath",
    "PhaseEval",
    "PhasePath",
    "PhaseProfile",
    "PhaseState",
    "faa_di_bruno",
    "shape_derivs",
    "shape_derivs_np",
]

Derivatives = list[list[float]]
"""``d[k][i]``: k-th derivative (k = 0..4) of coordinate i (x, y, z [m], for Hermite paths also
yaw, pitch [rad]), wrt time or, for a curve's shape, wrt the phase."""
PhaseState = tuple[float, float, float, float, float]
"""``(phi, phi', phi'', phi''', phi'''')``: a phase [rad] and its time derivatives [rad/s^k]."""
PhaseEval = tuple[Derivatives, PhaseState]
"""A periodic curve's shape derivatives wrt the phase, and the phase state."""
PathEval = tuple[Derivatives, "Derivatives | PhaseEval | None"]
"""A path evaluation ``(p, extra)``: ``p[k] = [x, y, z]`` k-th time derivative (k = 0..4);
``extra`` is None for a constant path, all five dimensions for a Hermite path, the
:data:`PhaseEval` for a periodic curve (angle profiles read it)."""


class PayloadPath(Protocol):
    """What a segment needs from its path."""

    @property
    def duration_s(self) -> float: ...

    def eval(self, t: float) -> PathEval: ...


@dataclass(frozen=True)
class ConstantPath:
    """Stay at ``position`` [m; ENU] for ``duration_s`` [s]."""

    position: tuple[float, float, float]
    duration_s: float

    def eval(self, t: float) -> PathEval:
        z = [0.0, 0.0, 0.0]
        return [list(self.position), z, z, z, z], None


@dataclass(frozen=True)
class HermitePath:
    """Piecewise 9th-order Hermite curve through ``values`` at ``knots`` [s] with ``slopes``.

    ``values``/``slopes`` have five entries per knot (x, y, z [m], yaw, pitch [rad]; slopes per
    second).
    """

    knots: tuple[float, ...]
    values: tuple[tuple[float, ...], ...]
    slopes: tuple[tuple[float, ...], ...]

    @property
    def duration_s(self) -> float:
        return self.knots[-1]

    def _all(self, t: float) -> Derivatives:
        knots = self.knots
        j = min(max(bisect.bisect_right(knots, t) - 1, 0), len(knots) - 2)
        h = knots[j + 1] - knots[j]
        u = (t - knots[j]) / h
        p0, p1 = self.values[j], self.values[j + 1]
        v0, v1 = self.slopes[j], self.slopes[j + 1]
        out = []
        scale = 1.0
        for d in range(5):
            b0 = horner(H9[0][d], u)
            b1 = horner(H9[1][d], u)
            b2 = horner(H9[2][d], u) * h
            b3 = horner(H9[3][d], u) * h
            out.append([(b0 * a + b1 * b + b2 * c + b3 * e) * scale for a, b, c, e in zip(p0, p1, v0, v1)])
            scale /= h
        return out

    def eval(self, t: float) -> PathEval:
        allv = self._all(t)
        return [row[:3] for row in allv], allv


@dataclass(frozen=True)
class JoinPath:
    """A move over ``duration_s`` [s] from the state ``start`` to the state ``end``.

    ``start[d]`` / ``end[d]`` (d = 0..4): the d-th time derivative of the five dimensions (x, y, z
    [m], yaw, pitch [rad]) at either end; each dimension is the degree-9 polynomial matching all
    ten (``polynomials.H9_FULL``), so the move joins its neighbours with continuous derivatives up
    to snap. Between two rests it is the rest-to-rest smoothstep of a ``goto``.
    """

    duration_s: float
    start: tuple[tuple[float, ...], ...]
    end: tuple[tuple[float, ...], ...]
    _terms: tuple[tuple[list[list[float]], tuple[float, ...]], ...] = field(
        init=False, repr=False, compare=False, default=()
    )

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"duration_s: must be > 0, got {self.duration_s!r}")
        for name in ("start", "end"):
            rows = getattr(self, name)
            if len(rows) != 5 or any(len(r) != 5 for r in rows):
                raise ValueError(f"{name}: needs derivatives 0..4 of five dimensions")
        # the conditions that are not zero (a rest end has only its position): basis polynomial
        # 5 e + k with the state row scaled by h^k (the condition is per second^k, the basis per u^k)
        h = self.duration_s
        terms = tuple(
            (H9_FULL[5 * e + k], tuple(v * h**k for v in state[k]))
            for e, state in ((0, self.start), (1, self.end))
            for k in range(5)
            if any(v != 0.0 for v in state[k])
        )
        object.__setattr__(self, "_terms", terms)

    def _all(self, t: float) -> Derivatives:
        h = self.duration_s
        u = t / h
        out = []
        scale = 1.0
        for d in range(5):
            acc = [0.0] * 5
            for basis, row in self._terms:
                w = horner(basis[d], u)
                for i in range(5):
                    acc[i] += w * row[i]
            out.append([a * scale for a in acc])
            scale /= h
        return out

    def eval(self, t: float) -> PathEval:
        allv = self._all(t)
        return [row[:3] for row in allv], allv


@dataclass(frozen=True)
class Axis:
    """One axis of a Lissajous curve: ``centre + amplitude * fn(harmonic * phi + phase)``.

    ``fn`` is ``"sin"`` or ``"cos"``; ``harmonic`` a positive integer (multiple of the base
    frequency, so the curve repeats with the base period). Amplitude and centre in metres, phase
    in radians.
    """

    amplitude_m: float = number(0.0)
    harmonic: int = number(1, ge=1)
    phase_rad: float = number(0.0)
    fn: str = "sin"
    centre_m: float = number(0.0)

    def __post_init__(self) -> None:
        if self.fn not in ("sin", "cos"):
            raise ValueError(f"fn: must be 'sin' or 'cos', got {self.fn!r}")
        validate_fields(self)
        if int(self.harmonic) != self.harmonic:
            raise ValueError(f"harmonic: must be a positive integer, got {self.harmonic!r}")

    @property
    def sin_phase(self) -> float:
        """Phase of the equivalent sine: cos(x) = sin(x + pi/2)."""
        return self.phase_rad + (0.5 * math.pi if self.fn == "cos" else 0.0)


@dataclass(frozen=True)
class PhaseProfile:
    """Phase ``phi(t)`` of a periodic curve: smooth ramp in, full speed, smooth ramp out.

    ``omega(t) = dphi/dt`` rises from 0 to ``2 pi / period_s`` over ``ramp_in_s`` following the
    7th-order smoothstep, stays there for ``full_speed_s``, and falls back to 0 over
    ``ramp_out_s`` (all in seconds). During a ramp the phase advances half as much as at full
    speed. ``start_phase_rad``: the phase at ``t = 0``.
    """

    period_s: float = positive()
    full_speed_s: float = non_negative()
    ramp_in_s: float = non_negative(0.0)
    ramp_out_s: float = non_negative(0.0)
    start_phase_rad: float = number(0.0)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.duration_s <= 0.0:
            raise ValueError("full_speed_s: the curve has zero duration (give cycles, full_speed_s or ramps)")

    @property
    def omega_rad_s(self) -> float:
        return TWO_PI / self.period_s

    @property
    def duration_s(self) -> float:
        return self.ramp_in_s + self.full_speed_s + self.ramp_out_s

    @property
    def end_phase_rad(self) -> float:
        return self.start_phase_rad + self.omega_rad_s * (
            0.5 * self.ramp_in_s + self.full_speed_s + 0.5 * self.ramp_out_s
        )

    @property
    def cycles(self) -> float:
        """Cycles travelled in total, ramps included."""
        return (self.end_phase_rad - self.start_phase_rad) / TWO_PI

    def eval(self, t: float) -> PhaseState:
        """``(phi, phi', phi'', phi''', phi'''')`` at ``t`` (clamped to the profile)."""
        w = self.omega_rad_s
        tin, tfull, tout = self.ramp_in_s, self.full_speed_s, self.ramp_out_s
        t = min(max(t, 0.0), self.duration_s)
        phi0 = self.start_phase_rad
        if t < tin:
            u = t / tin
            return (
                phi0 + w * tin * horner(S7_INT, u),
                w * horner(S7[0], u),
                w * horner(S7[1], u) / tin,
                w * horner(S7[2], u) / tin**2,
                w * horner(S7[3], u) / tin**3,
            )
        phi_a = phi0 + 0.5 * w * tin
        if t <= tin + tfull or tout == 0.0:
            return (phi_a + w * (t - tin), w, 0.0, 0.0, 0.0)
        u = (t - tin - tfull) / tout
        phi_b = phi_a + w * tfull
        return (
            phi_b + w * tout * (u - horner(S7_INT, u)),
            w * (1.0 - horner(S7[0], u)),
            -w * horner(S7[1], u) / tout,
            -w * horner(S7[2], u) / tout**2,
            -w * horner(S7[3], u) / tout**3,
        )


def shape_derivs(axes: tuple[Axis, Axis, Axis], phi: float) -> Derivatives:
    """f[k][axis]: k-th derivative wrt the phase, k = 0..4."""
    f = [[0.0] * 3 for _ in range(5)]
    for i, ax in enumerate(axes):
        k = ax.harmonic
        a = ax.amplitude_m
        arg = k * phi + ax.sin_phase
        s, c = math.sin(arg), math.cos(arg)
        f[0][i] = ax.centre_m + a * s
        f[1][i] = a * k * c
        f[2][i] = -a * k * k * s
        f[3][i] = -a * k**3 * c
        f[4][i] = a * k**4 * s
    return f


def shape_derivs_np(axes: tuple[Axis, Axis, Axis], phi: np.ndarray, upto: int = 3) -> np.ndarray:
    """Vectorised :func:`shape_derivs`: array (upto+1, 3, len(phi))."""
    out = np.zeros((upto + 1, 3, phi.size))
    for i, ax in enumerate(axes):
        k = ax.harmonic
        arg = k * phi + ax.sin_phase
        s, c = np.sin(arg), np.cos(arg)
        seq = [
            ax.centre_m + ax.amplitude_m * s,
            ax.amplitude_m * k * c,
            -ax.amplitude_m * k * k * s,
            -ax.amplitude_m * k**3 * c,
            ax.amplitude_m * k**4 * s,
        ]
        for d in range(upto + 1):
            out[d, i] = seq[d]
    return out


def faa_di_bruno(f: list[float], p: PhaseState) -> list[float]:
    """Time derivatives 0..4 of f(phi(t)) from f^(k) (wrt phi) and p = (phi, phi', .., phi'''')."""
    _, p1, p2, p3, p4 = p
    f0, f1, f2, f3, f4 = f
    return [
        f0,
        f1 * p1,
        f2 * p1 * p1 + f1 * p2,
        f3 * p1**3 + 3.0 * f2 * p1 * p2 + f1 * p3,
        f4 * p1**4 + 6.0 * f3 * p1 * p1 * p2 + f2 * (3.0 * p2 * p2 + 4.0 * p1 * p3) + f1 * p4,
    ]


@dataclass(frozen=True)
class PhasePath:
    """The periodic curve of ``axes`` (x, y, z) travelled along the phase ``profile``."""

    axes: tuple[Axis, Axis, Axis]
    profile: PhaseProfile

    @property
    def duration_s(self) -> float:
        return self.profile.duration_s

    def eval(self, t: float) -> PathEval:
        ph = self.profile.eval(t)
        f = shape_derivs(self.axes, ph[0])
        cols = [faa_di_bruno([f[k][i] for k in range(5)], ph) for i in range(3)]
        p = [[cols[0][k], cols[1][k], cols[2][k]] for k in range(5)]
        return p, (f, ph)
