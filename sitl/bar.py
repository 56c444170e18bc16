"""The payload bar of the physics world: a rigid slender body with point masses on its axis.

State: the centre of mass ``c`` [m; ENU], its velocity ``v`` [m/s], the unit axis ``e`` from end 0
to end 1, and the angular velocity ``w`` [rad/s; world] normal to the axis (the spin about the
bar's own axis is not modelled and carries no inertia, so the inertia about any axis normal to
the bar through the centre of mass is one scalar). The ends, where the cables attach, lie at the
arms ``l0 < 0 < l1`` along ``e`` from the centre of mass. Positions along the bar are measured from
the geometric centre, positive towards end 0 (vehicle 0's); internally the axis coordinate ``s``
is measured towards end 1, ``s = -offset``.

The world's tick loop integrates this state on local copies (hot path) and stores it back here.
"""

from __future__ import annotations

import math

from .params import BarParams, EnvironmentParams


class Bar:
    """State and mass properties of the bar.

    Args:
        params: the bar alone.
        environment: air density (drag) and floor (the bar starts resting on it).
        centre_x, centre_y: the geometric centre at start [m; world ENU].
        yaw: the axis' yaw at start [rad].
    """

    __slots__ = (
        "cx",
        "cy",
        "cz",
        "drag",
        "ex",
        "ey",
        "ez",
        "half",
        "inertia",
        "l0",
        "l1",
        "m_bar",
        "mass",
        "point_masses",
        "radius",
        "s_com",
        "vx",
        "vy",
        "vz",
        "wx",
        "wy",
        "wz",
    )

    def __init__(
        self, params: BarParams, environment: EnvironmentParams, centre_x: float, centre_y: float, yaw: float
    ) -> None:
        env = environment
        self.half = 0.5 * params.length_m
        self.radius = params.radius_m
        self.point_masses: list[tuple[float, float]] = []  # (axis coordinate s, mass)
        self.m_bar = params.mass_kg
        self.mass = self.s_com = self.inertia = self.l0 = self.l1 = 0.0
        self.update_mass_properties()
        # resting on the floor: the penalty contact carries the weight at both ends
        sink = (0.5 * self.mass * env.gravity_m_s2 / env.ground_stiffness_n_m) if env.ground_enabled else 0.0
        self.cx, self.cy, self.cz = centre_x, centre_y, params.radius_m - sink
        self.vx = self.vy = self.vz = 0.0
        self.ex, self.ey, self.ez = math.cos(yaw), math.sin(yaw), 0.0
        self.wx = self.wy = self.wz = 0.0
        # cross-flow drag factor 1/2 rho Cd (2 r L) [kg/m]
        self.drag = 0.5 * env.air_density_kg_m3 * params.drag_coefficient * 2.0 * params.radius_m * params.length_m

    def update_mass_properties(self) -> None:
        """Total mass, CoM axis coordinate, inertia about the CoM normal to the bar, end arms."""
        m = self.m_bar
        ms = 0.0
        for s, mk in self.point_masses:
            m += mk
            ms += mk * s
        s_com = ms / m
        inertia = self.m_bar * (self.half * 2.0) ** 2 / 12.0 + self.m_bar * s_com**2
        for s, mk in self.point_masses:
            inertia += mk * (s - s_com) ** 2
        self.mass = m
        self.s_com = s_com
        self.inertia = inertia
        self.l0 = -self.half - s_com
        self.l1 = self.half - s_com

    def add_point_mass(self, offset_m: float, mass_kg: float) -> None:
        """A mass joins at ``offset_m`` from the centre (+ towards end 0), moving with the bar at
        that point: the centre of mass moves along the axis, its velocity follows the rigid field."""
        old = self.s_com
        self.point_masses.append((-offset_m, mass_kg))
        self.update_mass_properties()
        shift = self.s_com - old
        ex, ey, ez = self.ex, self.ey, self.ez
        wx, wy, wz = self.wx, self.wy, self.wz
        self.cx += shift * ex
        self.cy += shift * ey
        self.cz += shift * ez
        self.vx += shift * (wy * ez - wz * ey)
        self.vy += shift * (wz * ex - wx * ez)
        self.vz += shift * (wx * ey - wy * ex)
