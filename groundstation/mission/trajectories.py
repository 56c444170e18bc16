"""Payload trajectories: immutable objects with ``duration_s`` and ``sample(t_s)``.

Every derivative is analytic: position, velocity, acceleration, jerk and snap; yaw and pitch with
their rate and acceleration. Units are SI and radians (degrees live only in mission files).

Building blocks
---------------

* **Paths** (position, and for polynomial paths also yaw/pitch):
  - constant position (``hold``);
  - piecewise 9th-order Hermite polynomials (``goto``, ``waypoints``): each leg matches position
    and velocity at its ends and has zero acceleration, jerk and snap there, so legs join with
    continuous derivatives up to snap; rest-to-rest legs use the smoothstep
    ``s(u) = 126u^5 - 420u^6 + 540u^7 - 315u^8 + 70u^9``;
  - phase-driven periodic curves (``lissajous`` and the paper's ``lemniscate`` eq. (26),
    ``lemniscate28`` eq. (28) and ``circle`` eq. (27)): ``x(t) = f(phi(t))`` with the phase
    ``phi`` advancing at ``omega = 2 pi / T`` at full speed, ramped in and out smoothly
    (``omega`` follows ``s7(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7``, so ``omega_dot``,
    ``omega_ddot`` and ``omega_dddot`` are continuous and vanish at the ramp ends: the curve
    starts and stops at rest with zero acceleration, jerk and snap). Time derivatives follow from
    Faa di Bruno's formula.
* **Angle profiles** for yaw/pitch: constant, ramp (smoothstep from a to b), tangent (yaw along
  the path's horizontal tangent ``d(x, y)/d(phi)``, defined even at zero speed in the ramps),
  radial (``atan2(y - cy, x - cx)``), or taken from a polynomial path. All unwrapped continuously.
* :class:`Segment` = path + yaw profile + pitch profile over ``[0, duration_s]``.
* :class:`Sequence` = segments back to back, continuity of position, yaw and pitch checked.

``sample(t_s)`` clamps ``t_s`` to ``[0, duration_s]``; the returned reference carries the clamped
time (on the trajectory's own clock).
"""

from __future__ import annotations

import bisect
import math
from fractions import Fraction
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol, runtime_checkable

import numpy as np

from groundstation.core.types import PayloadReference

__all__ = [
    "Trajectory",
    "Pose",
    "AngleMode",
    "AngleSpec",
    "Axis",
    "PhaseProfile",
    "Segment",
    "Sequence",
    "hold",
    "goto",
    "waypoints",
    "Waypoint",
    "lissajous",
    "lemniscate",
    "lemniscate28",
    "circle",
    "rest_to_rest_duration",
    "POSITION_TOL_M",
    "ANGLE_TOL_RAD",
]

TWO_PI = 2.0 * math.pi
POSITION_TOL_M = 1e-6
"""Largest position jump accepted at a segment join [m]."""
ANGLE_TOL_RAD = 1e-6
"""Largest yaw/pitch jump accepted at a segment join [rad]."""


@runtime_checkable
class Trajectory(Protocol):
    """What the flight plan and the controller need from a mission's trajectory."""

    @property
    def duration_s(self) -> float: ...

    def sample(self, t_s: float) -> PayloadReference: ...


@dataclass(frozen=True)
class Pose:
    """Payload pose: centre position [m; ENU], yaw and pitch [rad] (yaw unwrapped)."""

    position_m: tuple[float, float, float]
    yaw_rad: float = 0.0
    pitch_rad: float = 0.0

    @staticmethod
    def of(ref: PayloadReference) -> Pose:
        return Pose(tuple(float(v) for v in ref.pos_m), float(ref.yaw_rad), float(ref.pitch_rad))  # type: ignore[arg-type]


# ----------------------------------------------------------------------------------------------
# polynomials


def _poly_derivs(coeffs: list[float], n: int) -> list[list[float]]:
    """Coefficient lists (low -> high) of p, p', ..., p^(n)."""
    out = [list(coeffs)]
    for _ in range(n):
        c = out[-1]
        out.append([i * c[i] for i in range(1, len(c))] or [0.0])
    return out


def _horner(c: list[float], u: float) -> float:
    acc = 0.0
    for a in reversed(c):
        acc = acc * u + a
    return acc


# omega ramp s7 (0 -> 1, derivatives 1..3 vanish at both ends) and its integral S7.
_S7 = _poly_derivs([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0], 3)
_S7_INT = [0.0, 0.0, 0.0, 0.0, 0.0, 7.0, -14.0, 10.0, -2.5]


def _hermite9_basis() -> list[list[list[float]]]:
    """Four degree-9 polynomials on [0, 1]: value at 0, value at 1, slope at 0, slope at 1.

    Each has derivatives 0..4 prescribed at both ends (all zero except its own unit entry).
    Returned as ``basis[k][d]`` = coefficients of the d-th derivative of basis k (d = 0..4).
    """
    rows = []
    for end in (0.0, 1.0):
        for d in range(5):
            row = []
            for j in range(10):
                if j < d:
                    row.append(0.0)
                else:
                    row.append(math.perm(j, d) * end ** (j - d))
            rows.append(row)
    targets = {0: 0, 1: 5, 2: 1, 3: 6}  # basis k -> row with the unit condition
    basis = []
    for k in range(4):
        rhs = [Fraction(int(i == targets[k])) for i in range(10)]
        coeffs = _solve_exact([[Fraction(int(v)) for v in row] for row in rows], rhs)
        basis.append(_poly_derivs([float(c) for c in coeffs], 4))
    return basis


def _solve_exact(a: list[list[Fraction]], b: list[Fraction]) -> list[Fraction]:
    """Gauss-Jordan elimination in rationals (the Hermite coefficients are integers)."""
    n = len(b)
    m = [row[:] + [b[i]] for i, row in enumerate(a)]
    for col in range(n):
        piv = next(r for r in range(col, n) if m[r][col] != 0)
        m[col], m[piv] = m[piv], m[col]
        pv = m[col][col]
        m[col] = [v / pv for v in m[col]]
        for r in range(n):
            if r != col and m[r][col] != 0:
                f = m[r][col]
                m[r] = [x - f * y for x, y in zip(m[r], m[col])]
    return [m[i][n] for i in range(n)]


_H9 = _hermite9_basis()
_SMOOTHSTEP9 = _H9[1]  # 126u^5 - 420u^6 + 540u^7 - 315u^8 + 70u^9


def _peak(c: list[float]) -> float:
    u = np.linspace(0.0, 1.0, 20001)
    return float(np.max(np.abs(np.polyval(c[::-1], u))))


SMOOTHSTEP_PEAK_RATE = _peak(_SMOOTHSTEP9[1])
"""max s'(u) of the rest-to-rest smoothstep (= 630/256 ~ 2.461): peak speed = distance / T * this."""
SMOOTHSTEP_PEAK_ACC = _peak(_SMOOTHSTEP9[2])
"""max |s''(u)| (~ 9.37): peak acceleration = distance / T^2 * this."""


def rest_to_rest_duration(
    distance: float, max_rate: float | None, max_acc: float | None = None
) -> float:
    """Shortest smoothstep duration [s] moving ``distance`` within a peak rate and acceleration."""
    distance = abs(distance)
    t = 0.0
    if max_rate is not None and max_rate > 0.0:
        t = max(t, distance * SMOOTHSTEP_PEAK_RATE / max_rate)
    if max_acc is not None and max_acc > 0.0:
        t = max(t, math.sqrt(distance * SMOOTHSTEP_PEAK_ACC / max_acc))
    return t


# ----------------------------------------------------------------------------------------------
# path evaluation results

# A path evaluation is (p, phase): p[k] = [x, y, z] k-th time derivative (k = 0..4), and for phase
# curves phase = (f, ph) with f[k] = k-th derivative wrt the phase, ph = (phi, phi', .. phi'''').
PathEval = tuple[list[list[float]], object]


class _Path:
    duration_s: float
    dims: int = 3

    def eval(self, t: float) -> PathEval:
        raise NotImplementedError

    def eval_dims(self, t: float) -> list[list[float]] | None:  # polynomial paths: extra dims
        return None


@dataclass(frozen=True)
class _ConstantPath(_Path):
    position: tuple[float, float, float]
    duration_s: float

    def eval(self, t: float) -> PathEval:
        z = [0.0, 0.0, 0.0]
        return [list(self.position), z, z, z, z], None


@dataclass(frozen=True)
class _HermitePath(_Path):
    """Piecewise 9th-order Hermite curve through ``values`` at ``knots`` with ``slopes``.

    ``values``/``slopes`` have ``dims`` entries per knot (x, y, z, yaw, pitch).
    """

    knots: tuple[float, ...]
    values: tuple[tuple[float, ...], ...]
    slopes: tuple[tuple[float, ...], ...]

    @property
    def duration_s(self) -> float:  # type: ignore[override]
        return self.knots[-1]

    def _all(self, t: float) -> list[list[float]]:
        knots = self.knots
        j = min(max(bisect.bisect_right(knots, t) - 1, 0), len(knots) - 2)
        h = knots[j + 1] - knots[j]
        u = (t - knots[j]) / h
        p0, p1 = self.values[j], self.values[j + 1]
        v0, v1 = self.slopes[j], self.slopes[j + 1]
        out = []
        scale = 1.0
        for d in range(5):
            b0 = _horner(_H9[0][d], u)
            b1 = _horner(_H9[1][d], u)
            b2 = _horner(_H9[2][d], u) * h
            b3 = _horner(_H9[3][d], u) * h
            out.append([(b0 * a + b1 * b + b2 * c + b3 * e) * scale for a, b, c, e in zip(p0, p1, v0, v1)])
            scale /= h
        return out

    def eval(self, t: float) -> PathEval:
        allv = self._all(t)
        return [row[:3] for row in allv], allv

    def eval_dims(self, t: float) -> list[list[float]]:
        return self._all(t)


@dataclass(frozen=True)
class Axis:
    """One axis of a Lissajous curve: ``centre + amplitude * fn(harmonic * phi + phase)``.

    ``fn`` is ``"sin"`` or ``"cos"``; ``harmonic`` a positive integer (multiple of the base
    frequency, so the curve repeats with the base period).
    """

    amplitude_m: float = 0.0
    harmonic: int = 1
    phase_rad: float = 0.0
    fn: str = "sin"
    centre_m: float = 0.0

    def __post_init__(self) -> None:
        if self.fn not in ("sin", "cos"):
            raise ValueError(f"fn: must be 'sin' or 'cos', got {self.fn!r}")
        if int(self.harmonic) != self.harmonic or self.harmonic < 1:
            raise ValueError(f"harmonic: must be a positive integer, got {self.harmonic!r}")
        for name in ("amplitude_m", "phase_rad", "centre_m"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name}: must be finite")

    @property
    def sin_phase(self) -> float:
        """Phase of the equivalent sine: cos(x) = sin(x + pi/2)."""
        return self.phase_rad + (0.5 * math.pi if self.fn == "cos" else 0.0)


@dataclass(frozen=True)
class PhaseProfile:
    """Phase ``phi(t)`` of a periodic curve: smooth ramp in, full speed, smooth ramp out.

    ``omega(t) = dphi/dt`` rises from 0 to ``2 pi / period_s`` over ``ramp_in_s`` following the
    7th-order smoothstep, stays there for ``full_speed_s``, and falls back to 0 over
    ``ramp_out_s``. During a ramp the phase advances half as much as at full speed.
    """

    period_s: float
    full_speed_s: float
    ramp_in_s: float = 0.0
    ramp_out_s: float = 0.0
    start_phase_rad: float = 0.0

    def __post_init__(self) -> None:
        if not (self.period_s > 0.0 and math.isfinite(self.period_s)):
            raise ValueError(f"period_s: must be > 0, got {self.period_s!r}")
        for name in ("full_speed_s", "ramp_in_s", "ramp_out_s"):
            v = getattr(self, name)
            if not (v >= 0.0 and math.isfinite(v)):
                raise ValueError(f"{name}: must be >= 0, got {v!r}")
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
        return self.start_phase_rad + self.omega_rad_s * (0.5 * self.ramp_in_s + self.full_speed_s + 0.5 * self.ramp_out_s)

    @property
    def cycles(self) -> float:
        """Cycles travelled in total, ramps included."""
        return (self.end_phase_rad - self.start_phase_rad) / TWO_PI

    def eval(self, t: float) -> tuple[float, float, float, float, float]:
        """``(phi, phi', phi'', phi''', phi'''')`` at ``t`` (clamped to the profile)."""
        w = self.omega_rad_s
        tin, tfull, tout = self.ramp_in_s, self.full_speed_s, self.ramp_out_s
        t = min(max(t, 0.0), self.duration_s)
        phi0 = self.start_phase_rad
        if t < tin:
            u = t / tin
            return (
                phi0 + w * tin * _horner(_S7_INT, u),
                w * _horner(_S7[0], u),
                w * _horner(_S7[1], u) / tin,
                w * _horner(_S7[2], u) / tin**2,
                w * _horner(_S7[3], u) / tin**3,
            )
        phi_a = phi0 + 0.5 * w * tin
        if t <= tin + tfull or tout == 0.0:
            return (phi_a + w * (t - tin), w, 0.0, 0.0, 0.0)
        u = (t - tin - tfull) / tout
        phi_b = phi_a + w * tfull
        return (
            phi_b + w * tout * (u - _horner(_S7_INT, u)),
            w * (1.0 - _horner(_S7[0], u)),
            -w * _horner(_S7[1], u) / tout,
            -w * _horner(_S7[2], u) / tout**2,
            -w * _horner(_S7[3], u) / tout**3,
        )


def _shape_derivs(axes: tuple[Axis, Axis, Axis], phi: float) -> list[list[float]]:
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


def _shape_derivs_np(axes: tuple[Axis, Axis, Axis], phi: np.ndarray, upto: int = 3) -> np.ndarray:
    """Vectorised :func:`_shape_derivs`: array (upto+1, 3, len(phi))."""
    out = np.zeros((upto + 1, 3, phi.size))
    for i, ax in enumerate(axes):
        k = ax.harmonic
        arg = k * phi + ax.sin_phase
        s, c = np.sin(arg), np.cos(arg)
        seq = [ax.centre_m + ax.amplitude_m * s, ax.amplitude_m * k * c, -ax.amplitude_m * k * k * s,
               -ax.amplitude_m * k**3 * c, ax.amplitude_m * k**4 * s]
        for d in range(upto + 1):
            out[d, i] = seq[d]
    return out


def _faa_di_bruno(f: list[float], p: tuple[float, float, float, float, float]) -> list[float]:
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
class _PhasePath(_Path):
    axes: tuple[Axis, Axis, Axis]
    profile: PhaseProfile

    @property
    def duration_s(self) -> float:  # type: ignore[override]
        return self.profile.duration_s

    def eval(self, t: float) -> PathEval:
        ph = self.profile.eval(t)
        f = _shape_derivs(self.axes, ph[0])
        cols = [_faa_di_bruno([f[k][i] for k in range(5)], ph) for i in range(3)]
        p = [[cols[0][k], cols[1][k], cols[2][k]] for k in range(5)]
        return p, (f, ph)

    def position_at_phase(self, phi: float) -> tuple[float, float, float]:
        f = _shape_derivs(self.axes, phi)
        return (f[0][0], f[0][1], f[0][2])


# ----------------------------------------------------------------------------------------------
# angle profiles


class AngleMode(str, Enum):
    """How a segment's yaw or pitch evolves."""

    CONSTANT = "constant"
    """Fixed value (default: the previous segment's end value)."""
    RAMP = "ramp"
    """Smoothstep from the start value to the end value over the whole segment."""
    TANGENT = "tangent"
    """Yaw only, periodic curves only: along the horizontal tangent d(x, y)/d(phase) + offset."""
    RADIAL = "radial"
    """Yaw only: atan2(y - cy, x - cx) + offset (the paper's task 4 formula, literally)."""


@dataclass(frozen=True)
class AngleSpec:
    """What an operator asked for one angle of one segment (radians).

    ``ramp``: ``to_rad`` (yaw: the shortest way round) or ``by_rad`` (signed change, may exceed a
    turn); starts from ``from_rad`` or the previous end. ``constant``: ``value_rad`` or the
    previous end. ``tangent``/``radial``: ``offset_rad``; radial uses ``centre_xy_m`` (default the
    curve's centre, or the origin).
    """

    mode: AngleMode = AngleMode.CONSTANT
    value_rad: float | None = None
    from_rad: float | None = None
    to_rad: float | None = None
    by_rad: float | None = None
    offset_rad: float = 0.0
    centre_xy_m: tuple[float, float] | None = None


class _Angle:
    def eval(self, t: float, path_eval: PathEval) -> tuple[float, float, float]:
        raise NotImplementedError


@dataclass(frozen=True)
class _ConstantAngle(_Angle):
    value: float

    def eval(self, t: float, path_eval: PathEval) -> tuple[float, float, float]:
        return (self.value, 0.0, 0.0)


@dataclass(frozen=True)
class _RampAngle(_Angle):
    start: float
    end: float
    duration_s: float

    def eval(self, t: float, path_eval: PathEval) -> tuple[float, float, float]:
        T = self.duration_s
        u = min(max(t / T, 0.0), 1.0)
        d = self.end - self.start
        return (
            self.start + d * _horner(_SMOOTHSTEP9[0], u),
            d * _horner(_SMOOTHSTEP9[1], u) / T,
            d * _horner(_SMOOTHSTEP9[2], u) / (T * T),
        )


@dataclass(frozen=True)
class _PathAngle(_Angle):
    """Angle carried by a Hermite path's extra dimension ``index`` (3 = yaw, 4 = pitch)."""

    index: int

    def eval(self, t: float, path_eval: PathEval) -> tuple[float, float, float]:
        allv = path_eval[1]
        return (allv[0][self.index], allv[1][self.index], allv[2][self.index])  # type: ignore[index]


@dataclass(frozen=True)
class _Unwrap:
    """Picks the 2 pi branch of a wrapped angle from a precomputed unwrapped table."""

    grid: tuple[float, ...] = field(repr=False)
    unwrapped: tuple[float, ...] = field(repr=False)

    def pick(self, x: float, wrapped: float) -> float:
        g = self.grid
        j = min(max(bisect.bisect_right(g, x) - 1, 0), len(g) - 2)
        w = (x - g[j]) / (g[j + 1] - g[j])
        w = min(max(w, 0.0), 1.0)
        ref = self.unwrapped[j] + w * (self.unwrapped[j + 1] - self.unwrapped[j])
        return wrapped + TWO_PI * round((ref - wrapped) / TWO_PI)


def _make_unwrap(grid: np.ndarray, wrapped: np.ndarray, shift: float) -> _Unwrap:
    return _Unwrap(tuple(grid.tolist()), tuple((np.unwrap(wrapped) + shift).tolist()))


@dataclass(frozen=True)
class _TangentYaw(_Angle):
    offset: float
    unwrap: _Unwrap

    def eval(self, t: float, path_eval: PathEval) -> tuple[float, float, float]:
        f, ph = path_eval[1]  # type: ignore[misc]
        x1, y1 = f[1][0], f[1][1]
        x2, y2 = f[2][0], f[2][1]
        x3, y3 = f[3][0], f[3][1]
        d = x1 * x1 + y1 * y1
        n = x1 * y2 - y1 * x2
        dn = x1 * y3 - y1 * x3
        dd = 2.0 * (x1 * x2 + y1 * y2)
        psi_p = n / d
        psi_pp = (dn * d - n * dd) / (d * d)
        value = self.unwrap.pick(ph[0], math.atan2(y1, x1) + self.offset)
        return (value, psi_p * ph[1], psi_pp * ph[1] ** 2 + psi_p * ph[2])


@dataclass(frozen=True)
class _RadialYaw(_Angle):
    centre: tuple[float, float]
    offset: float
    unwrap: _Unwrap

    def eval(self, t: float, path_eval: PathEval) -> tuple[float, float, float]:
        p = path_eval[0]
        x, y = p[0][0] - self.centre[0], p[0][1] - self.centre[1]
        vx, vy = p[1][0], p[1][1]
        ax, ay = p[2][0], p[2][1]
        r2 = x * x + y * y
        n = x * vy - y * vx
        rate = n / r2
        acc = ((x * ay - y * ax) * r2 - n * 2.0 * (x * vx + y * vy)) / (r2 * r2)
        value = self.unwrap.pick(t, math.atan2(y, x) + self.offset)
        return (value, rate, acc)


# ----------------------------------------------------------------------------------------------
# segments and sequences


def _reference(t: float, p: list[list[float]], yaw: tuple[float, float, float], pitch: tuple[float, float, float]) -> PayloadReference:
    arr = np.array(p, dtype=float)
    return PayloadReference(
        t_s=t,
        pos_m=arr[0],
        vel_m_s=arr[1],
        acc_m_s2=arr[2],
        jerk_m_s3=arr[3],
        snap_m_s4=arr[4],
        yaw_rad=yaw[0],
        yaw_rate_rad_s=yaw[1],
        yaw_acc_rad_s2=yaw[2],
        pitch_rad=pitch[0],
        pitch_rate_rad_s=pitch[1],
        pitch_acc_rad_s2=pitch[2],
    )


@dataclass(frozen=True)
class Segment:
    """One piece of a mission: a path with yaw and pitch profiles over ``[0, duration_s]``.

    Attributes:
        kind: segment type as written in the mission file (``hold``, ``goto``, ``lemniscate``...).
        label: human-readable name for messages.
        duration_s: [s].
        info: read-only facts for people and checks (e.g. period, ramps, cycles).
    """

    kind: str
    label: str
    path: _Path = field(repr=False)
    yaw: _Angle = field(repr=False)
    pitch: _Angle = field(repr=False)
    info: tuple[tuple[str, float], ...] = ()

    @property
    def duration_s(self) -> float:
        return self.path.duration_s

    def sample(self, t_s: float) -> PayloadReference:
        t = min(max(float(t_s), 0.0), self.duration_s)
        pe = self.path.eval(t)
        return _reference(t, pe[0], self.yaw.eval(t, pe), self.pitch.eval(t, pe))

    @property
    def start_pose(self) -> Pose:
        return Pose.of(self.sample(0.0))

    @property
    def end_pose(self) -> Pose:
        return Pose.of(self.sample(self.duration_s))


def pose_gap(a: Pose, b: Pose) -> tuple[float, float, float]:
    """(position distance [m], yaw difference [rad], pitch difference [rad]) between poses."""
    dp = math.dist(a.position_m, b.position_m)
    return dp, abs(a.yaw_rad - b.yaw_rad), abs(a.pitch_rad - b.pitch_rad)


@dataclass(frozen=True)
class Sequence:
    """Segments back to back. Position, yaw (unwrapped) and pitch are continuous at every join.

    Raises:
        ValueError: ``"segments[i]: ..."`` when a segment does not start where the previous ended.
    """

    segments: tuple[Segment, ...]
    start_times_s: tuple[float, ...] = field(init=False)
    duration_s: float = field(init=False)

    def __post_init__(self) -> None:
        if not self.segments:
            raise ValueError("segments: a trajectory needs at least one segment")
        starts = []
        t = 0.0
        for i, seg in enumerate(self.segments):
            if i > 0:
                prev_end = self.segments[i - 1].end_pose
                start = seg.start_pose
                dp, dy, dpi = pose_gap(prev_end, start)
                if dp > POSITION_TOL_M or dy > ANGLE_TOL_RAD or dpi > ANGLE_TOL_RAD:
                    raise ValueError(
                        f"segments[{i}]: starts at {_fmt_pose(start)} but segments[{i - 1}] ends at {_fmt_pose(prev_end)}"
                    )
            starts.append(t)
            t += seg.duration_s
        object.__setattr__(self, "segments", tuple(self.segments))
        object.__setattr__(self, "start_times_s", tuple(starts))
        object.__setattr__(self, "duration_s", t)

    def index_at(self, t_s: float) -> int:
        """Index of the segment active at ``t_s`` (the later one at a join)."""
        t = min(max(t_s, 0.0), self.duration_s)
        return min(max(bisect.bisect_right(self.start_times_s, t) - 1, 0), len(self.segments) - 1)

    def sample(self, t_s: float) -> PayloadReference:
        t = min(max(float(t_s), 0.0), self.duration_s)
        i = self.index_at(t)
        seg = self.segments[i]
        local = min(t - self.start_times_s[i], seg.duration_s)
        pe = seg.path.eval(local)
        return _reference(t, pe[0], seg.yaw.eval(local, pe), seg.pitch.eval(local, pe))

    @property
    def end_times_s(self) -> tuple[float, ...]:
        return tuple(s + seg.duration_s for s, seg in zip(self.start_times_s, self.segments))


def _fmt_pose(p: Pose) -> str:
    pos = ", ".join(f"{v:.3f}" for v in p.position_m)
    return f"[{pos}] m, yaw {math.degrees(p.yaw_rad):.1f} deg, pitch {math.degrees(p.pitch_rad):.1f} deg"


# ----------------------------------------------------------------------------------------------
# angle resolution


def _nearest_branch(value: float, near: float) -> float:
    return value + TWO_PI * round((near - value) / TWO_PI)


def _resolve_plain_angle(
    spec: AngleSpec | None, previous: float | None, duration: float, is_yaw: bool, name: str
) -> _Angle:
    """constant / ramp profiles (the others need the path)."""
    prev = 0.0 if previous is None else previous
    if spec is None:
        return _ConstantAngle(prev)
    if spec.mode is AngleMode.CONSTANT:
        if spec.value_rad is None:
            return _ConstantAngle(prev)
        v = spec.value_rad
        if is_yaw and previous is not None:
            v = _nearest_branch(v, previous)
        return _ConstantAngle(v)
    if spec.mode is AngleMode.RAMP:
        start = prev if spec.from_rad is None else spec.from_rad
        if is_yaw and spec.from_rad is not None and previous is not None:
            start = _nearest_branch(start, previous)
        if spec.by_rad is not None:
            end = start + spec.by_rad
        elif spec.to_rad is not None:
            end = _nearest_branch(spec.to_rad, start) if is_yaw else spec.to_rad
        else:
            raise ValueError(f"{name}: mode 'ramp' needs a target (to or by)")
        return _RampAngle(start, end, duration)
    raise ValueError(f"{name}: mode {spec.mode.value!r} is not available here")


def _resolve_angle(
    spec: AngleSpec | None,
    previous: float | None,
    path: _Path,
    is_yaw: bool,
    name: str,
    default_centre: tuple[float, float] = (0.0, 0.0),
) -> _Angle:
    duration = path.duration_s
    if spec is None or spec.mode in (AngleMode.CONSTANT, AngleMode.RAMP):
        return _resolve_plain_angle(spec, previous, duration, is_yaw, name)
    if not is_yaw:
        raise ValueError(f"{name}: mode {spec.mode.value!r} is for yaw only (pitch: constant or ramp)")
    if spec.mode is AngleMode.TANGENT:
        if not isinstance(path, _PhasePath):
            raise ValueError(f"{name}: mode 'tangent' needs a periodic curve (lissajous, lemniscate, circle)")
        return _tangent_yaw(path, spec.offset_rad, previous, name)
    if spec.mode is AngleMode.RADIAL:
        centre = spec.centre_xy_m if spec.centre_xy_m is not None else default_centre
        return _radial_yaw(path, centre, spec.offset_rad, previous, name)
    raise ValueError(f"{name}: unknown mode {spec.mode!r}")


def _grid_count(span: float, step: float) -> int:
    return int(min(max(math.ceil(span / step) + 1, 64), 400_000))


def _tangent_yaw(path: _PhasePath, offset: float, previous: float | None, name: str) -> _TangentYaw:
    prof = path.profile
    a, b = prof.start_phase_rad, prof.end_phase_rad
    grid = np.linspace(a, b, _grid_count(b - a, 0.002))
    f = _shape_derivs_np(path.axes, grid, upto=2)
    x1, y1 = f[1, 0], f[1, 1]
    speed2 = x1 * x1 + y1 * y1
    scale2 = max(float(np.max(speed2)), 1e-12)
    if float(np.min(speed2)) < 1e-8 * scale2 or scale2 <= 1e-12:
        bad = float(grid[int(np.argmin(speed2))])
        raise ValueError(
            f"{name}: tangent yaw is undefined where the path has no horizontal direction (phase {math.degrees(bad):.1f} deg)"
        )
    rate = np.abs((x1 * f[2, 1] - y1 * f[2, 0]) / speed2)
    if float(np.max(rate)) * (grid[1] - grid[0]) > 0.5:
        grid = np.linspace(a, b, _grid_count(b - a, 0.25 / float(np.max(rate))))
        f = _shape_derivs_np(path.axes, grid, upto=1)
        x1, y1 = f[1, 0], f[1, 1]
    wrapped = np.arctan2(y1, x1) + offset
    shift = 0.0 if previous is None else _nearest_branch(float(wrapped[0]), previous) - float(wrapped[0])
    return _TangentYaw(offset, _make_unwrap(grid, wrapped, shift))


def _radial_yaw(path: _Path, centre: tuple[float, float], offset: float, previous: float | None, name: str) -> _RadialYaw:
    T = path.duration_s
    n = _grid_count(T, 0.005)
    grid = np.linspace(0.0, T, n)
    pos = np.array([path.eval(float(t))[0][0][:2] for t in grid])
    dx, dy = pos[:, 0] - centre[0], pos[:, 1] - centre[1]
    r = np.hypot(dx, dy)
    if float(np.min(r)) < 1e-3:
        bad = float(grid[int(np.argmin(r))])
        raise ValueError(f"{name}: radial yaw is undefined: the path passes over the centre {list(centre)} at t={bad:.2f} s")
    wrapped = np.arctan2(dy, dx) + offset
    if float(np.max(np.abs(np.diff(np.unwrap(wrapped))))) > 0.5:
        raise ValueError(f"{name}: radial yaw turns too fast near the centre {list(centre)}; move the centre or the path")
    shift = 0.0 if previous is None else _nearest_branch(float(wrapped[0]), previous) - float(wrapped[0])
    return _RadialYaw(centre, offset, _make_unwrap(grid, wrapped, shift))


# ----------------------------------------------------------------------------------------------
# segment factories (SI units; `previous` = where the previous segment ends, None for the first)


def _vec3(v: object, name: str) -> tuple[float, float, float]:
    t = tuple(float(x) for x in v)  # type: ignore[union-attr]
    if len(t) != 3 or not all(math.isfinite(x) for x in t):
        raise ValueError(f"{name}: expected 3 finite numbers, got {v!r}")
    return t  # type: ignore[return-value]


def _positive(value: float, name: str) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name}: must be > 0, got {value:g}")
    return value


def hold(
    duration_s: float,
    *,
    previous: Pose | None = None,
    position_m: tuple[float, float, float] | None = None,
    yaw: AngleSpec | None = None,
    pitch: AngleSpec | None = None,
    label: str = "hold",
) -> Segment:
    """Stay at ``position_m`` (default: where the previous segment ended) for ``duration_s``.

    Yaw/pitch may ramp meanwhile (turn or tilt the bar in place).
    """
    _positive(duration_s, "duration_s")
    if position_m is None:
        if previous is None:
            raise ValueError("position_m: the first segment must say where to hold")
        position_m = previous.position_m
    path = _ConstantPath(_vec3(position_m, "position_m"), float(duration_s))
    prev_yaw = previous.yaw_rad if previous else None
    prev_pitch = previous.pitch_rad if previous else None
    return Segment(
        "hold",
        label,
        path,
        _resolve_angle(yaw, prev_yaw, path, True, "yaw", default_centre=(0.0, 0.0)),
        _resolve_angle(pitch, prev_pitch, path, False, "pitch"),
    )


@dataclass(frozen=True)
class Waypoint:
    """A waypoint: position [m], optional leg duration [s] and yaw/pitch targets [rad]."""

    position_m: tuple[float, float, float]
    duration_s: float | None = None
    yaw_rad: float | None = None
    pitch_rad: float | None = None


DEFAULT_MAX_SPEED_M_S = 0.5
DEFAULT_MAX_ACC_M_S2 = 0.5
DEFAULT_MAX_ANGULAR_RATE_RAD_S = math.radians(30.0)


def waypoints(
    points: list[Waypoint] | tuple[Waypoint, ...],
    *,
    previous: Pose,
    pass_through: bool = False,
    max_speed_m_s: float | None = None,
    max_acc_m_s2: float | None = None,
    max_angular_rate_rad_s: float | None = None,
    yaw: AngleSpec | None = None,
    pitch: AngleSpec | None = None,
    kind: str = "waypoints",
    label: str = "waypoints",
) -> Segment:
    """Legs from ``previous`` through ``points``, at rest at each point or passing through.

    Each leg is a 9th-order Hermite polynomial. With ``pass_through=False`` it is rest-to-rest
    (stop at every point). With ``pass_through=True`` interior points are passed at the
    Catmull-Rom velocity ``(p[i+1] - p[i-1]) / (t[i+1] - t[i-1])`` (start and end at rest).
    Leg durations come from each point's ``duration_s`` or, when absent, from the peak speed,
    acceleration and angular rate of a rest-to-rest leg (defaults 0.5 m/s, 0.5 m/s^2, 30 deg/s).
    Yaw/pitch follow the points' ``yaw_rad``/``pitch_rad`` (yaw the shortest way) unless a
    ``yaw``/``pitch`` profile is given for the whole segment.
    """
    if not points:
        raise ValueError("points: give at least one point")
    vmax = _positive(max_speed_m_s, "max_speed_m_s") if max_speed_m_s is not None else DEFAULT_MAX_SPEED_M_S
    amax = _positive(max_acc_m_s2, "max_acc_m_s2") if max_acc_m_s2 is not None else DEFAULT_MAX_ACC_M_S2
    wmax = (
        _positive(max_angular_rate_rad_s, "max_angular_rate_rad_s")
        if max_angular_rate_rad_s is not None
        else DEFAULT_MAX_ANGULAR_RATE_RAD_S
    )
    if yaw is not None and any(p.yaw_rad is not None for p in points):
        raise ValueError("yaw: give either a yaw profile for the segment or yaw targets at the points, not both")
    if pitch is not None and any(p.pitch_rad is not None for p in points):
        raise ValueError("pitch: give either a pitch profile for the segment or pitch targets at the points, not both")
    values = [(*previous.position_m, previous.yaw_rad, previous.pitch_rad)]
    knots = [0.0]
    for i, wp in enumerate(points):
        last = values[-1]
        pos = _vec3(wp.position_m, f"points[{i}].position_m")
        y = last[3] if wp.yaw_rad is None else _nearest_branch(wp.yaw_rad, last[3])
        pt = last[4] if wp.pitch_rad is None else wp.pitch_rad
        if wp.duration_s is not None:
            h = _positive(wp.duration_s, f"points[{i}].duration_s")
        else:
            dist = math.dist(pos, last[:3])
            h = max(
                rest_to_rest_duration(dist, vmax, amax),
                rest_to_rest_duration(abs(y - last[3]), wmax),
                rest_to_rest_duration(abs(pt - last[4]), wmax),
            )
            if h <= 0.0:
                raise ValueError(
                    f"points[{i}]: nothing moves on this leg; give duration_s to wait, or use a hold segment"
                )
        values.append((*pos, y, pt))
        knots.append(knots[-1] + h)
    dims = 5
    slopes = [tuple(0.0 for _ in range(dims)) for _ in values]
    if pass_through:
        for i in range(1, len(values) - 1):
            dt = knots[i + 1] - knots[i - 1]
            slopes[i] = tuple((values[i + 1][d] - values[i - 1][d]) / dt for d in range(dims))
    path = _HermitePath(tuple(knots), tuple(tuple(v) for v in values), tuple(slopes))
    yaw_profile = _PathAngle(3) if yaw is None else _resolve_angle(yaw, previous.yaw_rad, path, True, "yaw")
    pitch_profile = _PathAngle(4) if pitch is None else _resolve_angle(pitch, previous.pitch_rad, path, False, "pitch")
    return Segment(kind, label, path, yaw_profile, pitch_profile, (("legs", float(len(points))),))


def goto(
    position_m: tuple[float, float, float] | None = None,
    *,
    previous: Pose,
    duration_s: float | None = None,
    max_speed_m_s: float | None = None,
    max_acc_m_s2: float | None = None,
    max_angular_rate_rad_s: float | None = None,
    yaw_rad: float | None = None,
    pitch_rad: float | None = None,
    yaw: AngleSpec | None = None,
    pitch: AngleSpec | None = None,
    label: str = "goto",
) -> Segment:
    """Smooth rest-to-rest move (9th-order smoothstep) from ``previous`` to a pose.

    ``position_m`` defaults to the previous position (turn/tilt in place); ``yaw_rad`` is
    reached the shortest way round. Duration: ``duration_s`` or from the peak limits.
    """
    if duration_s is not None and any(v is not None for v in (max_speed_m_s, max_acc_m_s2, max_angular_rate_rad_s)):
        raise ValueError("duration_s: give either duration_s or the max_* limits, not both")
    target = previous.position_m if position_m is None else position_m
    return waypoints(
        [Waypoint(_vec3(target, "position_m"), duration_s, yaw_rad, pitch_rad)],
        previous=previous,
        max_speed_m_s=max_speed_m_s,
        max_acc_m_s2=max_acc_m_s2,
        max_angular_rate_rad_s=max_angular_rate_rad_s,
        yaw=yaw,
        pitch=pitch,
        kind="goto",
        label=label,
    )


def _full_speed_s(period_s: float, cycles: float | None, full_speed_s: float | None) -> float:
    if cycles is not None and full_speed_s is not None:
        raise ValueError("cycles: give either cycles or full_speed_s, not both")
    if cycles is not None:
        if not (math.isfinite(cycles) and cycles >= 0.0):
            raise ValueError(f"cycles: must be >= 0, got {cycles:g}")
        return cycles * period_s
    if full_speed_s is not None:
        if not (math.isfinite(full_speed_s) and full_speed_s >= 0.0):
            raise ValueError(f"full_speed_s: must be >= 0, got {full_speed_s:g}")
        return full_speed_s
    return period_s


def lissajous(
    axes: tuple[Axis, Axis, Axis],
    period_s: float,
    *,
    previous: Pose | None = None,
    cycles: float | None = None,
    full_speed_s: float | None = None,
    ramp_in_s: float = 0.0,
    ramp_out_s: float = 0.0,
    start_phase_rad: float = 0.0,
    yaw: AngleSpec | None = None,
    pitch: AngleSpec | None = None,
    kind: str = "lissajous",
    label: str | None = None,
) -> Segment:
    """Periodic curve ``x_i = c_i + A_i fn_i(k_i phi + phase_i)`` with a ramped phase ``phi(t)``.

    ``cycles`` counts full-speed cycles (default 1), or give ``full_speed_s``; total duration is
    ``ramp_in_s + full_speed + ramp_out_s``. At full speed ``phi = start_phase + 2 pi t / T``.
    The curve starts where the formula puts it at ``start_phase_rad``; joining it to the previous
    segment is the caller's business (the loader adds a transition or reports the gap).
    """
    _positive(period_s, "period_s")
    for name, v in (("ramp_in_s", ramp_in_s), ("ramp_out_s", ramp_out_s)):
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"{name}: must be >= 0, got {v:g}")
    profile = PhaseProfile(
        float(period_s), _full_speed_s(period_s, cycles, full_speed_s), float(ramp_in_s), float(ramp_out_s), float(start_phase_rad)
    )
    path = _PhasePath(tuple(axes), profile)  # type: ignore[arg-type]
    centre = (axes[0].centre_m, axes[1].centre_m)
    prev_yaw = previous.yaw_rad if previous else None
    prev_pitch = previous.pitch_rad if previous else None
    info = (
        ("period_s", profile.period_s),
        ("ramp_in_s", profile.ramp_in_s),
        ("full_speed_s", profile.full_speed_s),
        ("ramp_out_s", profile.ramp_out_s),
        ("cycles_total", profile.cycles),
    )
    return Segment(
        kind,
        label or kind,
        path,
        _resolve_angle(yaw, prev_yaw, path, True, "yaw", default_centre=centre),
        _resolve_angle(pitch, prev_pitch, path, False, "pitch"),
        info,
    )


def lemniscate(
    period_s: float,
    *,
    rx_m: float = 1.0,
    ry_m: float = 1.0,
    rz_m: float = 0.0,
    z0_m: float = 0.0,
    centre_xy_m: tuple[float, float] = (0.0, 0.0),
    **kw: object,
) -> Segment:
    """Paper eq. (26): ``[rx cos(2 pi t/T), ry sin(4 pi t/T), z0 + rz sin(4 pi t/T)]``."""
    cx, cy = centre_xy_m
    axes = (
        Axis(rx_m, 1, 0.0, "cos", cx),
        Axis(ry_m, 2, 0.0, "sin", cy),
        Axis(rz_m, 2, 0.0, "sin", z0_m),
    )
    return lissajous(axes, period_s, kind=str(kw.pop("kind", "lemniscate")), **kw)  # type: ignore[arg-type]


def lemniscate28(
    period_s: float,
    *,
    rx_m: float = 1.0,
    ry_m: float = 1.0,
    rz_m: float = 0.0,
    z0_m: float = 0.0,
    centre_xy_m: tuple[float, float] = (0.0, 0.0),
    **kw: object,
) -> Segment:
    """Paper eq. (28): ``[rx sin(4 pi t/T), ry cos(2 pi t/T), z0 + rz sin(4 pi t/T)]``."""
    cx, cy = centre_xy_m
    axes = (
        Axis(rx_m, 2, 0.0, "sin", cx),
        Axis(ry_m, 1, 0.0, "cos", cy),
        Axis(rz_m, 2, 0.0, "sin", z0_m),
    )
    return lissajous(axes, period_s, kind=str(kw.pop("kind", "lemniscate28")), **kw)  # type: ignore[arg-type]


def circle(
    period_s: float,
    *,
    rx_m: float = 1.0,
    ry_m: float = 1.0,
    z0_m: float = 0.0,
    centre_xy_m: tuple[float, float] = (0.0, 0.0),
    **kw: object,
) -> Segment:
    """Paper eq. (27): ``[rx sin(2 pi t/T), ry cos(2 pi t/T), z0]`` (clockwise seen from above)."""
    cx, cy = centre_xy_m
    axes = (
        Axis(rx_m, 1, 0.0, "sin", cx),
        Axis(ry_m, 1, 0.0, "cos", cy),
        Axis(0.0, 1, 0.0, "sin", z0_m),
    )
    return lissajous(axes, period_s, kind=str(kw.pop("kind", "circle")), **kw)  # type: ignore[arg-type]


def sample_many(trajectory: Trajectory, times_s: np.ndarray | list[float]) -> list[PayloadReference]:
    """Convenience: ``[trajectory.sample(t) for t in times_s]``."""
    return [trajectory.sample(float(t)) for t in times_s]


SegmentFactory = Callable[..., Segment]
