"""PX4 flight modes as they appear on MAVLink (``commander/px4_custom_mode.h``).

``custom_mode = main_mode << 16 | sub_mode << 24``; the HEARTBEAT ``base_mode`` flags follow
``mavlink/streams/HEARTBEAT.hpp`` (see docs/px4-mavlink.md section 1).
"""

from __future__ import annotations

from enum import Enum

# MAV_MODE_FLAG bits
MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MODE_FLAG_TEST_ENABLED = 2
MODE_FLAG_AUTO_ENABLED = 4
MODE_FLAG_GUIDED_ENABLED = 8
MODE_FLAG_STABILIZE_ENABLED = 16
MODE_FLAG_HIL_ENABLED = 32
MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MODE_FLAG_SAFETY_ARMED = 128

# PX4 main modes
MAIN_MANUAL = 1
MAIN_ALTCTL = 2
MAIN_POSCTL = 3
MAIN_AUTO = 4
MAIN_ACRO = 5
MAIN_OFFBOARD = 6
MAIN_STABILIZED = 7
MAIN_RATTITUDE = 8
MAIN_TERMINATION = 10

# PX4 AUTO sub modes
SUB_AUTO_READY = 1
SUB_AUTO_TAKEOFF = 2
SUB_AUTO_LOITER = 3
SUB_AUTO_MISSION = 4
SUB_AUTO_RTL = 5
SUB_AUTO_LAND = 6
SUB_AUTO_FOLLOW_TARGET = 8
SUB_AUTO_PRECLAND = 9


class FlightMode(Enum):
    """The PX4 navigation states this simulator knows, valued ``(main_mode, sub_mode)``."""

    MANUAL = (MAIN_MANUAL, 0)
    ALTCTL = (MAIN_ALTCTL, 0)
    POSCTL = (MAIN_POSCTL, 0)
    AUTO_MISSION = (MAIN_AUTO, SUB_AUTO_MISSION)
    AUTO_TAKEOFF = (MAIN_AUTO, SUB_AUTO_TAKEOFF)
    AUTO_LOITER = (MAIN_AUTO, SUB_AUTO_LOITER)
    AUTO_RTL = (MAIN_AUTO, SUB_AUTO_RTL)
    AUTO_LAND = (MAIN_AUTO, SUB_AUTO_LAND)
    AUTO_FOLLOW_TARGET = (MAIN_AUTO, SUB_AUTO_FOLLOW_TARGET)
    AUTO_PRECLAND = (MAIN_AUTO, SUB_AUTO_PRECLAND)
    ACRO = (MAIN_ACRO, 0)
    OFFBOARD = (MAIN_OFFBOARD, 0)
    STABILIZED = (MAIN_STABILIZED, 0)
    TERMINATION = (MAIN_TERMINATION, 0)

    @property
    def main_mode(self) -> int:
        return self.value[0]

    @property
    def sub_mode(self) -> int:
        return self.value[1]

    @property
    def custom_mode(self) -> int:
        """The HEARTBEAT ``custom_mode`` field: ``main << 16 | sub << 24``."""
        return (self.main_mode << 16) | (self.sub_mode << 24)

    @property
    def label(self) -> str:
        """The name PX4 and QGroundControl show, e.g. ``AUTO.LOITER``."""
        return _LABELS[self]

    @property
    def is_auto(self) -> bool:
        return self.main_mode == MAIN_AUTO

    @property
    def needs_manual_input(self) -> bool:
        """Modes flown from RC sticks (this simulator has no RC: they are refused)."""
        return self in (FlightMode.MANUAL, FlightMode.ALTCTL, FlightMode.POSCTL, FlightMode.ACRO, FlightMode.STABILIZED)

    def base_mode(self, armed: bool) -> int:
        """HEARTBEAT ``base_mode`` as PX4 computes it from its vehicle_control_mode flags."""
        flags = MODE_FLAG_CUSTOM_MODE_ENABLED
        if armed:
            flags |= MODE_FLAG_SAFETY_ARMED
        if self.needs_manual_input:
            flags |= MODE_FLAG_MANUAL_INPUT_ENABLED
        if self in (FlightMode.MANUAL, FlightMode.ALTCTL, FlightMode.POSCTL, FlightMode.STABILIZED):
            # multicopter MANUAL is attitude-stabilized in PX4
            flags |= MODE_FLAG_STABILIZE_ENABLED
        if self.is_auto or self is FlightMode.OFFBOARD:
            flags |= MODE_FLAG_AUTO_ENABLED | MODE_FLAG_STABILIZE_ENABLED | MODE_FLAG_GUIDED_ENABLED
        return flags

    @classmethod
    def from_main_sub(cls, main_mode: int, sub_mode: int) -> FlightMode | None:
        """Decode DO_SET_MODE param2/param3; ``None`` for an unknown combination.

        As in PX4, the sub mode only matters for AUTO; ``AUTO`` with sub mode 0 means MISSION.
        """
        if main_mode == MAIN_AUTO:
            return _BY_VALUE.get((MAIN_AUTO, sub_mode if sub_mode != 0 else SUB_AUTO_MISSION))
        return _BY_VALUE.get((main_mode, 0))

    @classmethod
    def from_custom_mode(cls, custom_mode: int) -> FlightMode | None:
        return cls.from_main_sub((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)


_BY_VALUE = {m.value: m for m in FlightMode}
_LABELS = {
    FlightMode.MANUAL: "MANUAL",
    FlightMode.ALTCTL: "ALTCTL",
    FlightMode.POSCTL: "POSCTL",
    FlightMode.AUTO_MISSION: "AUTO.MISSION",
    FlightMode.AUTO_TAKEOFF: "AUTO.TAKEOFF",
    FlightMode.AUTO_LOITER: "AUTO.LOITER",
    FlightMode.AUTO_RTL: "AUTO.RTL",
    FlightMode.AUTO_LAND: "AUTO.LAND",
    FlightMode.AUTO_FOLLOW_TARGET: "AUTO.FOLLOW_TARGET",
    FlightMode.AUTO_PRECLAND: "AUTO.PRECLAND",
    FlightMode.ACRO: "ACRO",
    FlightMode.OFFBOARD: "OFFBOARD",
    FlightMode.STABILIZED: "STABILIZED",
    FlightMode.TERMINATION: "TERMINATION",
}
