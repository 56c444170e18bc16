"""Payload references and vehicle states the core's tests share (no test of their own: the core's
tests use them)."""

from __future__ import annotations

import math

import numpy as np

from groundstation.core.types import PayloadReference, VehicleState


def paper_circle(t: float, radius_m: float = 1.0, period_s: float = 9.0, z_m: float = 0.55) -> PayloadReference:
    """The circle of the paper's eq. (27) at time ``t`` [s], ``(r sin wt, r cos wt, z)``, with its
    derivatives through snap (bar yaw and pitch 0)."""
    w = 2 * math.pi / period_s
    r = radius_m
    s, c = math.sin(w * t), math.cos(w * t)
    return PayloadReference(
        t_s=t,
        pos_m=np.array([r * s, r * c, z_m]),
        vel_m_s=np.array([r * w * c, -r * w * s, 0.0]),
        acc_m_s2=np.array([-r * w * w * s, -r * w * w * c, 0.0]),
        jerk_m_s3=np.array([-r * w**3 * c, r * w**3 * s, 0.0]),
        snap_m_s4=np.array([r * w**4 * s, r * w**4 * c, 0.0]),
    )


def vehicle_states(
    t: float,
    x: np.ndarray | list[float],
    xd: np.ndarray | list[float] | None = None,
    yaws: tuple[float, float] = (0.0, 0.0),
) -> tuple[VehicleState, VehicleState]:
    """Both vehicles' measured states at ``t`` [s] from stacked positions ``x`` and velocities
    ``xd`` (6 each; None: at rest) [m, m/s], and their yaws [rad]."""
    pos = np.array(x, dtype=float)
    vel = np.zeros(6) if xd is None else np.array(xd, dtype=float)
    return (
        VehicleState(t_s=t, pos_m=pos[:3], vel_m_s=vel[:3], yaw_rad=yaws[0]),
        VehicleState(t_s=t, pos_m=pos[3:], vel_m_s=vel[3:], yaw_rad=yaws[1]),
    )
