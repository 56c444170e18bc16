"""The simulated battery: a current that grows with thrust, a capacity, a voltage that sags.

Not PX4's battery estimator, only enough for SYS_STATUS / BATTERY_STATUS to move and for the
"battery critically low" arming check.
"""

from __future__ import annotations

from .interfaces import VehicleConfig

_ELECTRONICS_CURRENT_A = 0.4
_MOTOR_CURRENT_A = 30.0  # at full thrust; current = this * thrust^1.5


class Battery:
    """Charge drawn and current of one vehicle's battery.

    Args:
        config: ``battery_cells`` and ``battery_capacity_mah``.
    """

    def __init__(self, config: VehicleConfig) -> None:
        self._config = config
        self.used_mah = 0.0
        """Charge drawn since boot [mAh]."""
        self.current_a = 0.0
        """Current drawn now [A]."""

    def remaining(self) -> float:
        """Remaining charge as a fraction of the capacity, in [0, 1]."""
        return max(0.0, 1.0 - self.used_mah / self._config.battery_capacity_mah)

    def update(self, dt: float, thrust: float | None) -> None:
        """Draw for ``dt`` [s]; ``thrust``: normalized collective thrust of the running motors
        (None: motors off)."""
        current = _ELECTRONICS_CURRENT_A
        if thrust is not None:
            current += _MOTOR_CURRENT_A * max(0.0, float(thrust)) ** 1.5
        self.current_a = current
        self.used_mah += current * dt / 3.6

    def voltage_v(self) -> float:
        """Pack voltage [V]: per cell 3.5 V empty to 4.2 V full, minus a sag with the current."""
        cell = 3.5 + 0.7 * self.remaining() - 0.004 * self.current_a
        return self._config.battery_cells * max(3.0, cell)
