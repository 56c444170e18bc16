"""Polynomials of the trajectories: Horner evaluation, the 9th-order Hermite basis, smoothsteps.

Coefficient lists run from the constant term up (``c[0] + c[1] u + ...``), on ``u`` in [0, 1].

* :data:`H9`: four degree-9 Hermite basis polynomials (value at 0, value at 1, slope at 0, slope at
  1) with derivatives 1..4 (2..4 for the slopes) vanishing at both ends, so legs built from them
  join with continuous derivatives up to snap.
* :data:`H9_FULL`: all ten degree-9 Hermite basis polynomials (each derivative 0..4 at each end),
  for a move that joins a moving state to another.
* :data:`SMOOTHSTEP9` ``= H9[1]``: the rest-to-rest smoothstep
  ``s(u) = 126u^5 - 420u^6 + 540u^7 - 315u^8 + 70u^9`` and its derivatives.
* :data:`S7`: the 7th-order ramp ``s7(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7`` (derivatives 1..3 vanish
  at both ends) that the phase speed follows in and out; :data:`S7_INT` its integral.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

__all__ = [
    "H9",
    "H9_FULL",
    "S7",
    "S7_INT",
    "SMOOTHSTEP9",
    "SMOOTHSTEP_PEAK_ACC",
    "SMOOTHSTEP_PEAK_RATE",
    "horner",
    "poly_derivs",
    "rest_to_rest_duration",
]


def poly_derivs(coeffs: list[float], n: int) -> list[list[float]]:
    """Coefficient lists (low -> high) of p, p', ..., p^(n)."""
    out = [list(coeffs)]
    for _ in range(n):
        c = out[-1]
        out.append([i * c[i] for i in range(1, len(c))] or [0.0])
    return out


def horner(c: list[float], u: float) -> float:
    """``c[0] + c[1] u + ... + c[n] u^n`` by Horner's scheme."""
    acc = 0.0
    for a in reversed(c):
        acc = acc * u + a
    return acc


# omega ramp s7 (0 -> 1, derivatives 1..3 vanish at both ends) and its integral S7.
S7 = poly_derivs([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0], 3)
S7_INT = [0.0, 0.0, 0.0, 0.0, 0.0, 7.0, -14.0, 10.0, -2.5]


def _hermite9_basis() -> list[list[list[float]]]:
    """The ten degree-9 polynomials on [0, 1], basis ``5 e + d`` for the d-th derivative
    (d = 0..4) at end ``e`` (0: u = 0, 1: u = 1).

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
    basis = []
    for row_index in range(10):  # basis k -> row k has the unit condition
        rhs = [Fraction(int(i == row_index)) for i in range(10)]
        coeffs = _solve_exact([[Fraction(int(v)) for v in row] for row in rows], rhs)
        basis.append(poly_derivs([float(c) for c in coeffs], 4))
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


H9_FULL = _hermite9_basis()
"""All ten degree-9 Hermite basis polynomials: ``H9_FULL[5 e + d]`` has d-th derivative 1 at end
``e`` (d = 0..4) and every other derivative 0..4 at both ends 0 (a move joining two states up to
snap, ``paths.JoinPath``)."""
H9 = [H9_FULL[0], H9_FULL[5], H9_FULL[1], H9_FULL[6]]  # value at 0, at 1, slope at 0, at 1
SMOOTHSTEP9 = H9[1]  # 126u^5 - 420u^6 + 540u^7 - 315u^8 + 70u^9


def _peak(c: list[float]) -> float:
    u = np.linspace(0.0, 1.0, 20001)
    return float(np.max(np.abs(np.polyval(c[::-1], u))))


SMOOTHSTEP_PEAK_RATE = _peak(SMOOTHSTEP9[1])
"""max s'(u) of the rest-to-rest smoothstep (= 630/256 ~ 2.461): peak speed = distance / T * this."""
SMOOTHSTEP_PEAK_ACC = _peak(SMOOTHSTEP9[2])
"""max |s''(u)| (~ 9.37): peak acceleration = distance / T^2 * this."""


def rest_to_rest_duration(distance: float, max_rate: float | None, max_acc: float | None = None) -> float:
    """Shortest smoothstep duration [s] moving ``distance`` within a peak rate and acceleration."""
    distance = abs(distance)
    t = 0.0
    if max_rate is not None and max_rate > 0.0:
        t = max(t, distance * SMOOTHSTEP_PEAK_RATE / max_rate)
    if max_acc is not None and max_acc > 0.0:
        t = max(t, math.sqrt(distance * SMOOTHSTEP_PEAK_ACC / max_acc))
    return t
