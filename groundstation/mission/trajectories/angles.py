"""Angle profiles: how a segment's yaw or pitch [rad] evolves, with rate and acceleration.

* constant (default: the previous segment's end value);
* ramp: the 9th-order smoothstep from a start to an end value over the whole segment;
* tangent (yaw only, periodic curves only): along the path's horizontal tangent
  ``d(x, y)/d(phi)``, defined even at zero speed in the phase ramps;
* radial (yaw only): ``atan2(y - cy, x - cx)``, the paper's task 4 formula;
* taken from a Hermite path's yaw/pitch dimension (``goto``, ``waypoints``).

Yaw is unwrapped continuously: every profile starts on the 2 pi branch nearest the previous
segment's end, and tangent/radial profiles pick the branch from a table unwrapped on a grid.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol, cast

import numpy as np

from groundstation.core.geometry import TWO_PI
from groundstation.mission.trajectories.paths import (
    Derivatives,
    PathEval,
    PayloadPath,
    PhaseEval,
    PhasePath,
    shape_derivs_np,
)
from groundstation.mission.trajectories.polynomials import SMOOTHSTEP9, horner

__all__ = [
    "AngleMode",
    "AngleProfile",
    "AngleSpec",
    "ConstantAngle",
    "PathAngle",
    "RadialYaw",
    "RampAngle",
    "TangentYaw",
    "nearest_branch",
    "resolve_angle",
]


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
    previous end. ``tangent``/``radial``: ``offset_rad``; radial uses ``centre_xy_m`` [m] (default
    the curve's centre, or the origin).
    """

    mode: AngleMode = AngleMode.CONSTANT
    value_rad: float | None = None
    from_rad: float | None = None
    to_rad: float | None = None
    by_rad: float | None = None
    offset_rad: float = 0.0
    centre_xy_m: tuple[float, float] | None = None


class AngleProfile(Protocol):
    """An angle over a segment: ``eval(t, path_eval) -> (angle [rad], rate [rad/s], acc [rad/s^2])``."""

    def eval(self, t: float, path_eval: PathEval) -> tuple[float, float, float]: ...


@dataclass(frozen=True)
class ConstantAngle:
    value: float

    def eval(self, t: float, path_eval: PathEval) -> tuple[float, float, float]:
        return (self.value, 0.0, 0.0)


@dataclass(frozen=True)
class RampAngle:
    """Smoothstep from ``start`` to ``end`` [rad] over ``duration_s`` [s]."""

    start: float
    end: float
    duration_s: float

    def eval(self, t: float, path_eval: PathEval) -> tuple[float, float, float]:
        T = self.duration_s
        u = min(max(t / T, 0.0), 1.0)
        d = self.end - self.start
        return (
            self.start + d * horner(SMOOTHSTEP9[0], u),
            d * horner(SMOOTHSTEP9[1], u) / T,
            d * horner(SMOOTHSTEP9[2], u) / (T * T),
        )


@dataclass(frozen=True)
class PathAngle:
    """Angle carried by a Hermite or join path's extra dimension ``index`` (3 = yaw, 4 = pitch)."""

    index: int

    def eval(self, t: float, path_eval: PathEval) -> tuple[float, float, float]:
        allv = cast(Derivatives, path_eval[1])  # a PathAngle only rides on a HermitePath or a JoinPath
        return (allv[0][self.index], allv[1][self.index], allv[2][self.index])


@dataclass(frozen=True)
class Unwrap:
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


def _make_unwrap(grid: np.ndarray, wrapped: np.ndarray, shift: float) -> Unwrap:
    return Unwrap(tuple(grid.tolist()), tuple((np.unwrap(wrapped) + shift).tolist()))


@dataclass(frozen=True)
class TangentYaw:
    """Yaw along the horizontal tangent of a periodic curve, plus ``offset`` [rad]."""

    offset: float
    unwrap: Unwrap

    def eval(self, t: float, path_eval: PathEval) -> tuple[float, float, float]:
        f, ph = cast(PhaseEval, path_eval[1])  # a TangentYaw only ever rides on a PhasePath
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
class RadialYaw:
    """Yaw ``atan2(y - cy, x - cx) + offset`` [rad] about ``centre`` [m]."""

    centre: tuple[float, float]
    offset: float
    unwrap: Unwrap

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
# resolution: an operator's AngleSpec + where the previous segment ended -> a profile


def nearest_branch(value: float, near: float) -> float:
    """``value`` plus the multiple of 2 pi that brings it nearest to ``near`` [rad]."""
    return value + TWO_PI * round((near - value) / TWO_PI)


def _resolve_plain_angle(
    spec: AngleSpec | None, previous: float | None, duration: float, is_yaw: bool, name: str
) -> AngleProfile:
    """constant / ramp profiles (the others need the path)."""
    prev = 0.0 if previous is None else previous
    if spec is None:
        return ConstantAngle(prev)
    if spec.mode is AngleMode.CONSTANT:
        if spec.value_rad is None:
            return ConstantAngle(prev)
        v = spec.value_rad
        if is_yaw and previous is not None:
            v = nearest_branch(v, previous)
        return ConstantAngle(v)
    if spec.mode is AngleMode.RAMP:
        start = prev if spec.from_rad is None else spec.from_rad
        if is_yaw and spec.from_rad is not None and previous is not None:
            start = nearest_branch(start, previous)
        if spec.by_rad is not None:
            end = start + spec.by_rad
        elif spec.to_rad is not None:
            end = nearest_branch(spec.to_rad, start) if is_yaw else spec.to_rad
        else:
            raise ValueError(f"{name}: mode 'ramp' needs a target (to or by)")
        return RampAngle(start, end, duration)
    raise ValueError(f"{name}: mode {spec.mode.value!r} is not available here")


def resolve_angle(
    spec: AngleSpec | None,
    previous: float | None,
    path: PayloadPath,
    is_yaw: bool,
    name: str,
    default_centre: tuple[float, float] = (0.0, 0.0),
) -> AngleProfile:
    """The profile ``spec`` asks for on ``path``, continuing from ``previous`` [rad; None: first].

    Raises:
        ValueError: ``"yaw: ..."`` / ``"pitch: ..."`` (``name``) when the mode does not fit.
    """
    duration = path.duration_s
    if spec is None or spec.mode in (AngleMode.CONSTANT, AngleMode.RAMP):
        return _resolve_plain_angle(spec, previous, duration, is_yaw, name)
    if not is_yaw:
        raise ValueError(f"{name}: mode {spec.mode.value!r} is for yaw only (pitch: constant or ramp)")
    if spec.mode is AngleMode.TANGENT:
        if not isinstance(path, PhasePath):
            raise ValueError(f"{name}: mode 'tangent' needs a periodic curve (lissajous, lemniscate, circle)")
        return _tangent_yaw(path, spec.offset_rad, previous, name)
    if spec.mode is AngleMode.RADIAL:
        centre = spec.centre_xy_m if spec.centre_xy_m is not None else default_centre
        return _radial_yaw(path, centre, spec.offset_rad, previous, name)
    raise ValueError(f"{name}: unknown mode {spec.mode!r}")


def _grid_count(span: float, step: float) -> int:
    return int(min(max(math.ceil(span / step) + 1, 64), 400_000))


def _tangent_yaw(path: PhasePath, offset: float, previous: float | None, name: str) -> TangentYaw:
    prof = path.profile
    a, b = prof.start_phase_rad, prof.end_phase_rad
    grid = np.linspace(a, b, _grid_count(b - a, 0.002))
    f = shape_derivs_np(path.axes, grid, upto=2)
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
        f = shape_derivs_np(path.axes, grid, upto=1)
        x1, y1 = f[1, 0], f[1, 1]
    wrapped = np.arctan2(y1, x1) + offset
    shift = 0.0 if previous is None else nearest_branch(float(wrapped[0]), previous) - float(wrapped[0])
    return TangentYaw(offset, _make_unwrap(grid, wrapped, shift))


def _radial_yaw(
    path: PayloadPath, centre: tuple[float, float], offset: float, previous: float | None, name: str
) -> RadialYaw:
    T = path.duration_s
    n = _grid_count(T, 0.005)
    grid = np.linspace(0.0, T, n)
    pos = np.array([path.eval(float(t))[0][0][:2] for t in grid])
    dx, dy = pos[:, 0] - centre[0], pos[:, 1] - centre[1]
    r = np.hypot(dx, dy)
    if float(np.min(r)) < 1e-3:
        bad = float(grid[int(np.argmin(r))])
        raise ValueError(
            f"{name}: radial yaw is undefined: the path passes over the centre {list(centre)} at t={bad:.2f} s"
        )
    wrapped = np.arctan2(dy, dx) + offset
    if float(np.max(np.abs(np.diff(np.unwrap(wrapped))))) > 0.5:
        raise ValueError(
            f"{name}: radial yaw turns too fast near the centre {list(centre)}; move the centre or the path"
        )
    shift = 0.0 if previous is None else nearest_branch(float(wrapped[0]), previous) - float(wrapped[0])
    return RadialYaw(centre, offset, _make_unwrap(grid, wrapped, shift))
