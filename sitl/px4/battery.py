"""The simulated battery: a current that grows with thrust, a capacity, a voltage that sags.

Not PX4's battery estimator, only enough for SYS_STATUS / BATTERY_STATUS to move, for the
"battery critically low" arming check, and for a battery sag injected as a fault
(:meth:`Battery.sag`): the remaining charge drops, the voltage sags, and the warnings PX4 sends as
the remaining charge crosses its thresholds (``BAT_LOW_THR`` 15 %, ``BAT_CRIT_THR`` 7 %,
``BAT_EMERGEN_THR`` 5 %) are queued once each (:meth:`Battery.take_warnings`), with
BATTERY_STATUS' ``charge_state`` following (:meth:`Battery.charge_state`).
"""

from __future__ import annotations

from .interfaces import VehicleConfig

LOW_THRESHOLD = 0.15
"""PX4's BAT_LOW_THR: remaining charge below which it warns "Low battery level!"."""
CRITICAL_THRESHOLD = 0.07
"""PX4's BAT_CRIT_THR."""
EMERGENCY_THRESHOLD = 0.05
"""PX4's BAT_EMERGEN_THR."""
# MAV_SEVERITY and MAV_BATTERY_CHARGE_STATE values
_SEVERITY_WARNING, _SEVERITY_CRITICAL, _SEVERITY_EMERGENCY = 4, 2, 0
CHARGE_OK, CHARGE_LOW, CHARGE_CRITICAL, CHARGE_EMERGENCY = 1, 2, 3, 4
_WARNINGS = (
    (EMERGENCY_THRESHOLD, CHARGE_EMERGENCY, _SEVERITY_EMERGENCY, "Emergency battery level! Land immediately"),
    (CRITICAL_THRESHOLD, CHARGE_CRITICAL, _SEVERITY_CRITICAL, "Critical battery level! Land now"),
    (LOW_THRESHOLD, CHARGE_LOW, _SEVERITY_WARNING, "Low battery level! Return advised"),
)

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
        self.sag_v = 0.0
        """Extra pack voltage drop of an injected sag [V]."""
        self._warned = CHARGE_OK
        self._warnings: list[tuple[int, str]] = []

    def sag(self, remaining: float | None, voltage_drop_v: float = 0.0) -> None:
        """A sagging battery: ``remaining`` charge left now (fraction [0, 1]; None: unchanged), the
        pack voltage ``voltage_drop_v`` [V] lower from now on. Queues PX4's warnings."""
        if remaining is not None:
            r = min(1.0, max(0.0, float(remaining)))
            self.used_mah = max(self.used_mah, (1.0 - r) * self._config.battery_capacity_mah)
        self.sag_v = max(0.0, float(voltage_drop_v))
        self._check_thresholds()

    def charge_state(self) -> int:
        """MAV_BATTERY_CHARGE_STATE of the remaining charge (OK, LOW, CRITICAL, EMERGENCY)."""
        r = self.remaining()
        for threshold, state, _, _ in _WARNINGS:
            if r < threshold:
                return state
        return CHARGE_OK

    def take_warnings(self) -> list[tuple[int, str]]:
        """The STATUSTEXT warnings (MAV_SEVERITY, text) queued since the last call."""
        out, self._warnings = self._warnings, []
        return out

    def _check_thresholds(self) -> None:
        state = self.charge_state()
        if state > self._warned:
            for _, s, severity, text in reversed(_WARNINGS):
                if self._warned < s <= state:
                    self._warnings.append((severity, text))
            self._warned = state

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
        self._check_thresholds()

    def voltage_v(self) -> float:
        """Pack voltage [V]: per cell 3.5 V empty to 4.2 V full, minus a sag with the current."""
        cell = 3.5 + 0.7 * self.remaining() - 0.004 * self.current_a
        return max(0.0, self._config.battery_cells * max(3.0, cell) - self.sag_v)
