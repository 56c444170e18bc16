"""PX4 flight modes and MAVLink enum names, both ways (``commander/px4_custom_mode.h``).

PX4 puts its mode in HEARTBEAT.custom_mode as ``main_mode << 16 | sub_mode << 24`` and flags
CUSTOM_MODE_ENABLED in base_mode; "armed" is the SAFETY_ARMED bit of base_mode.
"""

from __future__ import annotations

from enum import IntEnum

from pymavlink.dialects.v20 import common as mavlink

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128

# name -> (main_mode, sub_mode). Names as PX4/mavutil print them.
PX4_MODES: dict[str, tuple[int, int]] = {
    "MANUAL": (1, 0),
    "ALTCTL": (2, 0),
    "POSCTL": (3, 0),
    "POSCTL.ORBIT": (3, 1),
    "POSCTL.SLOW": (3, 2),
    "AUTO.READY": (4, 1),
    "AUTO.TAKEOFF": (4, 2),
    "AUTO.LOITER": (4, 3),
    "AUTO.MISSION": (4, 4),
    "AUTO.RTL": (4, 5),
    "AUTO.LAND": (4, 6),
    "AUTO.FOLLOW_TARGET": (4, 8),
    "AUTO.PRECLAND": (4, 9),
    "AUTO.VTOL_TAKEOFF": (4, 10),
    "ACRO": (5, 0),
    "OFFBOARD": (6, 0),
    "STABILIZED": (7, 0),
    "RATTITUDE": (8, 0),
    "TERMINATION": (10, 0),
}
_BY_MAIN_SUB = {v: k for k, v in PX4_MODES.items()}
# Aliases accepted by set_mode(); decoding always gives the canonical name above.
_ALIASES = {
    "HOLD": "AUTO.LOITER",
    "LOITER": "AUTO.LOITER",
    "LAND": "AUTO.LAND",
    "RTL": "AUTO.RTL",
    "TAKEOFF": "AUTO.TAKEOFF",
    "MISSION": "AUTO.MISSION",
    "POSITION": "POSCTL",
    "ALTITUDE": "ALTCTL",
}


def px4_mode_name(custom_mode: int) -> str:
    """``custom_mode`` -> canonical PX4 mode name, or ``"UNKNOWN(main,sub)"``.

    Main modes other than AUTO ignore the sub mode when it is not in the table (PX4 sends 0).
    """
    main = (int(custom_mode) >> 16) & 0xFF
    sub = (int(custom_mode) >> 24) & 0xFF
    name = _BY_MAIN_SUB.get((main, sub))
    if name is None and main != 4:
        name = _BY_MAIN_SUB.get((main, 0))
    return name if name is not None else f"UNKNOWN({main},{sub})"


def px4_main_sub(mode: str) -> tuple[int, int]:
    """Mode name (canonical or alias, any case) -> ``(main_mode, sub_mode)``; ValueError lists the names."""
    key = mode.strip().upper()
    key = _ALIASES.get(key, key)
    try:
        return PX4_MODES[key]
    except KeyError:
        raise ValueError(f"unknown PX4 mode {mode!r}; known: {', '.join(PX4_MODES)}") from None


def px4_custom_mode(mode: str) -> int:
    """Mode name -> HEARTBEAT.custom_mode value."""
    main, sub = px4_main_sub(mode)
    return (main << 16) | (sub << 24)


def canonical_mode(mode: str) -> str:
    """Canonical name of a mode name or alias."""
    main, sub = px4_main_sub(mode)
    return _BY_MAIN_SUB[(main, sub)]


def is_armed(base_mode: int) -> bool:
    return bool(int(base_mode) & MAV_MODE_FLAG_SAFETY_ARMED)


class LandedState(IntEnum):
    """MAV_LANDED_STATE (EXTENDED_SYS_STATE.landed_state)."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


def landed_state(value: int) -> LandedState:
    try:
        return LandedState(int(value))
    except ValueError:
        return LandedState.UNDEFINED


def enum_name(enum: str, value: int, strip_prefix: bool = True) -> str:
    """Name of a MAVLink enum value (``enum_name("MAV_RESULT", 1) == "TEMPORARILY_REJECTED"``)."""
    entry = mavlink.enums.get(enum, {}).get(int(value))
    if entry is None:
        return f"{enum}({value})"
    name = str(entry.name)
    prefix = enum + "_"
    return name[len(prefix) :] if strip_prefix and name.startswith(prefix) else name


def command_name(command: int) -> str:
    """``MAV_CMD_COMPONENT_ARM_DISARM`` for 400 (full name: easy to search for)."""
    return enum_name("MAV_CMD", command, strip_prefix=False)


def message_id(message: int | str) -> int:
    """A message id from an id or a name such as ``"ODOMETRY"``; ValueError for unknown names."""
    if isinstance(message, int):
        return message
    attr = "MAVLINK_MSG_ID_" + message.strip().upper()
    value = getattr(mavlink, attr, None)
    if not isinstance(value, int):
        raise ValueError(f"unknown MAVLink message {message!r}")
    return value
