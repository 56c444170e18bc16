"""State and command types shared by every layer.

Conventions (fixed for the whole project, see docs/architecture.md):

* World frame ``w``: ENU-like, x east, y north, z **up**; metres, seconds, radians.
* Vehicle body frame: FLU (x forward, y left, z up).
* Attitude: ZYX Euler angles (yaw about world z, then pitch about body y, then roll about
  body x), rotation matrix ``R = Rz(yaw) Ry(pitch) Rx(roll)`` maps body -> world.
  With this convention a positive pitch tilts the thrust towards body +x and a positive
  roll tilts it towards body -y, exactly as in the paper's eq. (11).
* Quaternions are ``(w, x, y, z)``, body -> world, arrays named ``quat_wxyz``.
* Every array is a float64 ``numpy.ndarray``; vectors have shape ``(3,)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, TypeVar

import numpy as np

_T = TypeVar("_T")

GRAVITY_M_S2 = 9.81
"""Gravity acceleration [m/s^2] used by the control core and the simulator."""


def record(cls: type[_T], fields: dict[str, Any]) -> _T:
    """An instance of the frozen dataclass ``cls`` built without running its ``__init__``.

    For the control step's own records (about 20 a cycle): a frozen ``__init__`` sets each field
    through ``object.__setattr__`` (~0.1 us a field); this fills the instance dict at once. Only
    for classes with no ``__post_init__`` (no validation is skipped) and no ``__slots__``; every
    field must be given (defaults are not applied). The result is an ordinary instance: equal,
    printable and ``dataclasses.replace``-able like one built by ``cls(**fields)``.
    """
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


def floats(values: np.ndarray | list[float]) -> list[float]:
    """A vector as a new list of plain floats (a list is copied as it is: the control step's
    internal lists hold floats already)."""
    if type(values) is list:
        return values[:]
    return np.asarray(values, dtype=float).tolist()  # type: ignore[no-any-return]


class AutopilotKind(str, Enum):
    """What the vehicle's autopilot takes besides roll/pitch/yaw."""

    CLIMB_RATE = "climb_rate"
    """Bebop-like: attitude + climb rate [m/s]; the autopilot holds the rate against load."""
    THRUST = "thrust"
    """PX4-like OFFBOARD attitude setpoint: attitude + normalized collective thrust [0, 1]."""


@dataclass(frozen=True)
class VehicleState:
    """Estimated state of one vehicle, as the control core sees it.

    Attributes:
        t_s: time of validity of the measurement [s] (measurement clock, not wall clock).
        pos_m: position of the vehicle's centre of mass [m; world ENU].
        vel_m_s: velocity [m/s; world ENU].
        yaw_rad: heading [rad; ENU, 0 = body x along world x, counter-clockwise positive].
        quat_wxyz: attitude quaternion body FLU -> world ENU, if measured.
    """

    t_s: float
    pos_m: np.ndarray
    vel_m_s: np.ndarray
    yaw_rad: float = 0.0
    quat_wxyz: np.ndarray | None = None


@dataclass(frozen=True)
class PayloadReference:
    """Desired payload pose and its time derivatives at time ``t_s``.

    Position derivatives up to snap are given so that the kinematic layer can compute
    ``x_ddot_ref`` analytically and reference shaping can use jerk/snap.

    Attributes:
        t_s: time [s] on the mission clock.
        pos_m, vel_m_s, acc_m_s2, jerk_m_s3, snap_m_s4: payload centre-of-mass position
            and derivatives [world ENU].
        yaw_rad, yaw_rate_rad_s, yaw_acc_rad_s2: payload yaw (angle of the bar's
            projection on the xy plane from world x; the paper's alpha) and derivatives.
        pitch_rad, pitch_rate_rad_s, pitch_acc_rad_s2: payload pitch (angle between the
            bar and the xy plane, positive when the end of vehicle 2 is higher; the paper's
            beta) and derivatives.
    """

    t_s: float
    pos_m: np.ndarray
    vel_m_s: np.ndarray
    acc_m_s2: np.ndarray
    jerk_m_s3: np.ndarray = field(default_factory=lambda: np.zeros(3))
    snap_m_s4: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0
    yaw_acc_rad_s2: float = 0.0
    pitch_rad: float = 0.0
    pitch_rate_rad_s: float = 0.0
    pitch_acc_rad_s2: float = 0.0


@dataclass(frozen=True)
class VehicleCommand:
    """What the ground station sends to one vehicle's autopilot in one cycle.

    Exactly one of ``climb_rate_m_s`` and ``thrust`` is set, by the vehicle's
    :class:`AutopilotKind`. Every field is finite and within the configured limits.

    Attributes:
        t_s: time of the measurements this command was computed from [s].
        roll_rad, pitch_rad, yaw_rad: desired attitude [rad; ZYX Euler, FLU body in ENU].
        climb_rate_m_s: desired vertical speed [m/s; up positive] (climb-rate autopilots).
        thrust: normalized collective thrust in [0, 1] (thrust autopilots).
        u_normalized: the paper's normalized command ``[u_theta, u_phi, u_z]`` in [-1, 1].
    """

    t_s: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    climb_rate_m_s: float | None = None
    thrust: float | None = None
    u_normalized: np.ndarray = field(default_factory=lambda: np.zeros(3))


class NonFiniteInputError(ValueError):
    """An input to the control core holds NaN or infinity; the message names the field.

    Example: ``"vehicles[0].pos_m is not finite"``. The core never turns such an input into a
    command: the caller must hold the last safe command or fail over.
    """
