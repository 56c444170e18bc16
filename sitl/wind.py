"""Wind of the physics world: a constant velocity plus Ornstein-Uhlenbeck gusts, uniform in space.

Each gust component follows ``g[k+1] = a g[k] + b n[k]`` with ``a = exp(-dt / tau)``,
``b = std sqrt(1 - a^2)`` and standard normal ``n`` (the exact discretization of an OU process
of standard deviation ``std`` and correlation time ``tau``). The world's tick loop runs that
recursion on local copies of :attr:`Wind.gust` and the noise buffer (hot path) and stores them
back; this class owns the state, the constants and the seeded generator (the only random source
of the physics), drawing normals in blocks.
"""

from __future__ import annotations

import math

import numpy as np

NOISE_BLOCK = 3 * 4096
"""Normals drawn per refill of the noise buffer (three per tick while gusting)."""


class Wind:
    """Constant wind and gusts [m/s; world ENU].

    Args:
        rng: the seeded generator (gusts draw from it, nothing else does).
        dt_s: physics step [s].
        velocity_m_s: constant wind.
        gust_std_m_s: gust standard deviation per axis.
        gust_correlation_time_s: gust correlation time.
    """

    __slots__ = ("_rng", "a", "b", "dt_s", "gust", "noise", "noise_i", "std", "tau_s", "velocity")

    def __init__(
        self,
        rng: np.random.Generator,
        dt_s: float,
        velocity_m_s: tuple[float, float, float],
        gust_std_m_s: float,
        gust_correlation_time_s: float,
    ) -> None:
        self._rng = rng
        self.dt_s = dt_s
        self.velocity = velocity_m_s
        self.noise: list[float] = []
        self.noise_i = 0
        self.gust = [0.0, 0.0, 0.0]
        self.tau_s = gust_correlation_time_s
        self.std = 0.0
        self.a = 0.0
        self.b = 0.0
        self.set_gust_std(gust_std_m_s)

    def set_gust_std(self, std: float) -> None:
        """New gust standard deviation [m/s]; the current gust is rescaled (or drawn afresh from
        the stationary distribution when gusts start)."""
        old = self.std
        self.std = std
        a = math.exp(-self.dt_s / self.tau_s)
        self.a = a
        self.b = std * math.sqrt(1.0 - a * a)
        if std == 0.0:
            self.gust = [0.0, 0.0, 0.0]
        elif old == 0.0:
            # start from the stationary distribution
            self.gust = [float(x) * std for x in self._rng.standard_normal(3)]
        else:
            self.gust = [x * std / old for x in self.gust]

    def refill(self) -> list[float]:
        """A fresh block of standard normals (the tick loop restarts its index at 0)."""
        noise: list[float] = self._rng.standard_normal(NOISE_BLOCK).tolist()
        self.noise = noise
        return noise

    def now_m_s(self) -> tuple[float, float, float]:
        """Wind now: constant + gust."""
        w = self.velocity
        g = self.gust
        return w[0] + g[0], w[1] + g[1], w[2] + g[2]
