"""Reference shaping for the cable pendulum (``shaping: cable_flatness``).

Eq. (2) puts the vehicles straight above the bar ends, which holds only in equilibrium: while
a bar end accelerates at ``a`` its cable must lean along ``a + g e_z``, so an unshaped
reference makes the bar trail the vehicles by about ``l a / g`` (docs/design.md section 7).

With shaping, each bar end is treated as a point mass hanging from its cable (differential
flatness of the point-mass pendulum). Vehicle ``i`` is placed at

    x_i = e_i + l n_i,   n_i = f_i / |f_i|,   f_i = e_i_ddot + g e_z   (translation; rotation below),

where ``e_i = p -/+ (L/2) u(yaw, pitch)`` is the reference attachment point (vehicle 1, index
0, at the minus end, consistent with eq. (2)), ``p`` the payload-centre reference and ``l`` the
cable length. Velocities and accelerations of ``x_i`` follow from the end's jerk and snap:

    n' = (f' - r' n) / r,   n'' = (f'' - 2 r' n' - r'' n) / r,
    r = |f|, r' = n.f', r'' = n'.f' + n.f''.

Then ``q_des = f(x)`` (eq. (4)), ``q_des_dot = J x_dot``, ``q_des_ddot`` from
``formation.formation_rates``.

Rotation: the bar is rigid, so its cables supply the net force ``M (p'' + g e_z)`` and the torque
``I`` times the angular acceleration, not the point masses' accelerations of its ends; the
centripetal part is carried inside the bar. The force direction of end ``i`` is therefore taken
from ``f_i = p'' -/+ gamma (L/2) u'' + g e_z`` (and its derivatives with ``gamma`` the same way),
``gamma = I / (M (L/2)^2)`` = :data:`ROTATIONAL_INERTIA_RATIO` (1/3: a uniform bar; unknown masses
near the centre make the true ratio smaller), while the end itself stays at ``e_i``. Measured on
the generalization benchmark (held-out seeds, both paper-vehicle pairs): bar yaw RMS p50 -10 to
-15 %, payload RMS unchanged, against ``gamma = 1`` (ends as free point masses) before.

Exact / approximate:
* Exact for a bar translating without rotation (each end then carries half the weight along
  its own cable, both tensions parallel).
* Approximation 1: during yaw/pitch rotation the bar's inertia is that of a uniform bar (above)
  and the two cables share the torque equally; the internal force along the bar is neglected.
* Approximation 2: the third and fourth derivatives of yaw and pitch (not in
  :class:`PayloadReference`) are taken as zero when the end's jerk and snap are computed. The
  position and velocity of the shaped reference are unaffected by this; its acceleration is.
* The derivatives of ``u(yaw(t), pitch(t))`` up to order 4 are computed with truncated Taylor
  series ("jets"), which is exact under approximation 2.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from groundstation.core.formation import FormationReference, formation_rates_f
from groundstation.core.types import GRAVITY_M_S2, PayloadReference, record

if TYPE_CHECKING:  # pragma: no cover
    from groundstation.core.params import PayloadGeometry

ORDER = 4
_FACT = (1.0, 1.0, 2.0, 6.0, 24.0)
ROTATIONAL_INERTIA_RATIO = 1.0 / 3.0
"""``gamma = I / (M (L/2)^2)`` of the bar about its centre: the share of a rotation's end
accelerations that the cables must supply (a uniform bar: 1/3; two point masses at the ends: 1)."""
MIN_SPECIFIC_FORCE_FRACTION = 0.1
"""``|a_end + g e_z|`` is floored at this fraction of g (a reference in free fall has no cable direction)."""


def _jet_sin_cos(a: list[float]) -> tuple[list[float], list[float]]:
    """Taylor coefficients of ``sin(a(t))`` and ``cos(a(t))`` from those of ``a(t)``."""
    s = [math.sin(a[0])] + [0.0] * ORDER
    c = [math.cos(a[0])] + [0.0] * ORDER
    for k in range(1, ORDER + 1):
        ss = 0.0
        cc = 0.0
        for j in range(1, k + 1):
            ja = j * a[j]
            if ja != 0.0:
                ss += ja * c[k - j]
                cc += ja * s[k - j]
        s[k] = ss / k
        c[k] = -cc / k
    return s, c


def _jet_sin_cos_quadratic(a0: float, a1: float, a2: float) -> tuple[list[float], list[float]]:
    """:func:`_jet_sin_cos` of ``[a0, a1, a2, 0, 0]`` (an angle with no third or fourth
    derivative), unrolled: the same sums, without the loops and the zero terms."""
    s0, c0 = math.sin(a0), math.cos(a0)
    b2 = 2 * a2
    s1, c1 = a1 * c0 / 1, -(a1 * s0) / 1
    s2, c2 = (a1 * c1 + b2 * c0) / 2, -(a1 * s1 + b2 * s0) / 2
    s3, c3 = (a1 * c2 + b2 * c1) / 3, -(a1 * s2 + b2 * s1) / 3
    s4, c4 = (a1 * c3 + b2 * c2) / 4, -(a1 * s3 + b2 * s2) / 4
    return [s0, s1, s2, s3, s4], [c0, c1, c2, c3, c4]


def _jet_mul(f: list[float], g: list[float]) -> list[float]:
    """Cauchy product of two truncated Taylor series (order 4)."""
    f0, f1, f2, f3, f4 = f
    g0, g1, g2, g3, g4 = g
    return [
        f0 * g0,
        f0 * g1 + f1 * g0,
        f0 * g2 + f1 * g1 + f2 * g0,
        f0 * g3 + f1 * g2 + f2 * g1 + f3 * g0,
        f0 * g4 + f1 * g3 + f2 * g2 + f3 * g1 + f4 * g0,
    ]


def bar_direction_derivatives(
    yaw: float, yaw_rate: float, yaw_acc: float, pitch: float, pitch_rate: float, pitch_acc: float
) -> np.ndarray:
    """``u(t) = [c_a c_b, s_a c_b, s_b]`` and its derivatives of order 0..4, shape (5, 3).

    Third and higher derivatives of yaw and pitch are taken as zero.
    """
    return np.array(_bar_direction_derivatives_f(yaw, yaw_rate, yaw_acc, pitch, pitch_rate, pitch_acc))


def _bar_direction_derivatives_f(
    yaw: float, yaw_rate: float, yaw_acc: float, pitch: float, pitch_rate: float, pitch_acc: float
) -> list[tuple[float, float, float]]:
    """:func:`bar_direction_derivatives` as five 3-tuples of plain floats."""
    sa, ca = _jet_sin_cos_quadratic(yaw, yaw_rate, 0.5 * yaw_acc)
    sb, cb = _jet_sin_cos_quadratic(pitch, pitch_rate, 0.5 * pitch_acc)
    ux = _jet_mul(ca, cb)
    uy = _jet_mul(sa, cb)
    return [(ux[k] * _FACT[k], uy[k] * _FACT[k], sb[k] * _FACT[k]) for k in range(ORDER + 1)]


def _cable_direction_f(
    f: tuple[float, float, float], f1: tuple[float, float, float], f2: tuple[float, float, float], r_min: float
) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]:
    """``n = f/|f|``, ``n'``, ``n''`` from ``f, f', f''`` (plain floats, for speed)."""
    fx, fy, fz = f
    r = math.sqrt(fx * fx + fy * fy + fz * fz)
    if r < r_min:
        if r > 0.0:
            fx, fy, fz = fx * r_min / r, fy * r_min / r, fz * r_min / r
        else:
            fx, fy, fz = 0.0, 0.0, r_min
        r = r_min
    nx, ny, nz = fx / r, fy / r, fz / r
    ax, ay, az = f1
    bx, by, bz = f2
    r1 = nx * ax + ny * ay + nz * az
    mx, my, mz = (ax - r1 * nx) / r, (ay - r1 * ny) / r, (az - r1 * nz) / r
    r2 = mx * ax + my * ay + mz * az + nx * bx + ny * by + nz * bz
    kx = (bx - 2.0 * r1 * mx - r2 * nx) / r
    ky = (by - 2.0 * r1 * my - r2 * ny) / r
    kz = (bz - 2.0 * r1 * mz - r2 * nz) / r
    return (nx, ny, nz), (mx, my, mz), (kx, ky, kz)


def cable_direction(
    acc: np.ndarray, jerk: np.ndarray, snap: np.ndarray, gravity_m_s2: float = GRAVITY_M_S2
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit cable direction ``n`` (bar end -> vehicle) and its first two time derivatives.

    ``n = f/|f|`` with ``f = acc + g e_z``, ``f' = jerk``, ``f'' = snap`` (point-mass pendulum);
    ``|f|`` is floored at ``MIN_SPECIFIC_FORCE_FRACTION g``.
    """
    f = (float(acc[0]), float(acc[1]), float(acc[2]) + gravity_m_s2)
    n, n1, n2 = _cable_direction_f(
        f,
        (float(jerk[0]), float(jerk[1]), float(jerk[2])),
        (float(snap[0]), float(snap[1]), float(snap[2])),
        MIN_SPECIFIC_FORCE_FRACTION * gravity_m_s2,
    )
    return np.array(n), np.array(n1), np.array(n2)


def shaped_vehicle_references(
    ref: PayloadReference,
    geometry: PayloadGeometry,
    lift_offset_m: float = 0.0,
    lift_offset_rate_m_s: float = 0.0,
    gravity_m_s2: float = GRAVITY_M_S2,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shaped vehicle positions, velocities, accelerations stacked (6,) each [m, m/s, m/s^2]."""
    x, x_dot, x_ddot = _shaped_vehicle_references_f(ref, geometry, lift_offset_m, lift_offset_rate_m_s, gravity_m_s2)
    return np.array(x), np.array(x_dot), np.array(x_ddot)


def _shaped_vehicle_references_f(
    ref: PayloadReference,
    geometry: PayloadGeometry,
    lift_offset_m: float,
    lift_offset_rate_m_s: float,
    gravity_m_s2: float,
) -> tuple[list[float], list[float], list[float]]:
    """:func:`shaped_vehicle_references` as lists of plain floats."""
    p = [
        np.asarray(ref.pos_m, dtype=float).tolist(),
        np.asarray(ref.vel_m_s, dtype=float).tolist(),
        np.asarray(ref.acc_m_s2, dtype=float).tolist(),
        np.asarray(ref.jerk_m_s3, dtype=float).tolist(),
        np.asarray(ref.snap_m_s4, dtype=float).tolist(),
    ]
    angles = (
        ref.yaw_rad,
        ref.yaw_rate_rad_s,
        ref.yaw_acc_rad_s2,
        ref.pitch_rad,
        ref.pitch_rate_rad_s,
        ref.pitch_acc_rad_s2,
    )
    return shaped_vehicle_references_f(p, angles, geometry, lift_offset_m, lift_offset_rate_m_s, gravity_m_s2)


def shaped_vehicle_references_f(
    p: list[list[float]],
    angles: tuple[float, float, float, float, float, float],
    geometry: PayloadGeometry,
    lift_offset_m: float,
    lift_offset_rate_m_s: float,
    gravity_m_s2: float,
    end_accelerations: list[float] | None = None,
) -> tuple[list[float], list[float], list[float]]:
    """:func:`shaped_vehicle_references` of a reference given as plain floats: ``p`` = position,
    velocity, acceleration, jerk, snap (3 each), ``angles`` = yaw, its rate and acceleration,
    pitch, its rate and acceleration. ``end_accelerations``, when given (an empty list), receives
    the acceleration of each attachment point, ``e_i''`` (3 floats per end, vehicle 1's first)
    [m/s^2]."""
    half = 0.5 * float(geometry.bar_length_m)
    ell = float(geometry.cable_length_m)
    yaw, yaw_rate, yaw_acc, pitch, pitch_rate, pitch_acc = angles
    du = _bar_direction_derivatives_f(
        float(yaw), float(yaw_rate), float(yaw_acc), float(pitch), float(pitch_rate), float(pitch_acc)
    )
    r_min = MIN_SPECIFIC_FORCE_FRACTION * gravity_m_s2
    x: list[float] = []
    x_dot: list[float] = []
    x_ddot: list[float] = []
    for sign in (-1.0, 1.0):  # vehicle 1 (index 0) at the minus end, eq. (2)
        sh = sign * half
        # attachment point e and its derivatives 0..2
        e0, e1, e2 = [(pk[0] + sh * dk[0], pk[1] + sh * dk[1], pk[2] + sh * dk[2]) for pk, dk in zip(p[:3], du[:3])]
        # the force on the end per unit of its share of the mass, and its derivatives: the
        # centre's acceleration plus the rotation's part, scaled by the bar's inertia ratio
        shg = sh * ROTATIONAL_INERTIA_RATIO
        f2, f3, f4 = [(pk[0] + shg * dk[0], pk[1] + shg * dk[1], pk[2] + shg * dk[2]) for pk, dk in zip(p[2:], du[2:])]
        n, n1, n2 = _cable_direction_f((f2[0], f2[1], f2[2] + gravity_m_s2), f3, f4, r_min)
        if end_accelerations is not None:
            end_accelerations.extend(e2)
        x.extend((e0[0] + ell * n[0], e0[1] + ell * n[1], e0[2] + ell * n[2]))
        x_dot.extend((e1[0] + ell * n1[0], e1[1] + ell * n1[1], e1[2] + ell * n1[2]))
        x_ddot.extend((e2[0] + ell * n2[0], e2[1] + ell * n2[1], e2[2] + ell * n2[2]))
    x[2] += lift_offset_m
    x[5] += lift_offset_m
    x_dot[2] += lift_offset_rate_m_s
    x_dot[5] += lift_offset_rate_m_s
    return x, x_dot, x_ddot


def cable_shares(geometry: PayloadGeometry, vehicle_masses_kg: tuple[float, float]) -> tuple[float, float]:
    """``mu_i = m_s / (m_i + m_s)`` per vehicle, ``m_s`` half the configured bar mass (masses the
    controller is not told of are not in it) and ``m_i`` the vehicle's mass: the share of a
    vehicle's thrust that accelerates its end of the bar (:func:`cable_feedforward_f`)."""
    share = 0.5 * float(geometry.bar_mass_kg)
    return (share / (float(vehicle_masses_kg[0]) + share), share / (float(vehicle_masses_kg[1]) + share))


def cable_feedforward_f(vehicle_acc: list[float], end_acc: list[float], shares: tuple[float, float]) -> list[float]:
    """The correction of the vehicles' feed-forward acceleration for their cables' reaction
    (6 floats, both vehicles stacked; z is 0) [m/s^2].

    The autopilot's vertical loop carries a vehicle's share ``m_s`` of the bar, so the thrust
    tilted for a horizontal acceleration ``A`` pushes ``(m_i + m_s) A``; the cable pulls the
    vehicle back with ``m_s f``, ``f`` the acceleration of its end of the bar (``end_acc``, the
    ends taken as point masses). The vehicle then accelerates at ``((m_i + m_s) A - m_s f) / m_i``,
    which is ``vehicle_acc`` for

        A = vehicle_acc - mu (vehicle_acc - f),   mu = m_s / (m_i + m_s)   (:func:`cable_shares`).

    The plain feed-forward (``A = vehicle_acc``) is right only when the bar accelerates with the
    vehicle. Shaped, it does not: the vehicle leads its end of the bar through every change of
    acceleration, by ``l`` times the change of the cable's direction. (With the end's share of a
    rotation scaled by the uniform bar's inertia, as the shaping does, paper task 4's bar yaw
    was worse: 1.7 instead of 1.4 deg RMS; the benchmark's tuning set could not tell them apart.)
    """
    out = [0.0] * 6
    for i in (0, 1):
        mu = shares[i]
        for k in (0, 1):
            j = 3 * i + k
            out[j] = -mu * (vehicle_acc[j] - end_acc[j])
    return out


def shaped_formation_reference(
    ref: PayloadReference,
    geometry: PayloadGeometry,
    lift_offset_m: float = 0.0,
    lift_offset_rate_m_s: float = 0.0,
    gravity_m_s2: float = GRAVITY_M_S2,
) -> FormationReference:
    """Formation reference from the shaped vehicle references: ``q_des = f(x)`` (eq. (4)) etc."""
    return formation_reference_of_vehicles(
        *_shaped_vehicle_references_f(ref, geometry, lift_offset_m, lift_offset_rate_m_s, gravity_m_s2)
    )


def formation_reference_of_vehicles(x: list[float], x_dot: list[float], x_ddot: list[float]) -> FormationReference:
    """The formation reference of shaped vehicle references (6 floats each, as
    :func:`shaped_vehicle_references_f` gives them): eq. (4) and its derivatives."""
    q, q_dot, q_ddot = formation_rates_f(x, x_dot, x_ddot)
    return record(
        FormationReference, {"q_des": np.array(q), "q_des_dot": np.array(q_dot), "q_des_ddot": np.array(q_ddot)}
    )
