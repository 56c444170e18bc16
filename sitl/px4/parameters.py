"""The small PX4 parameter set of the simulated vehicle and its MAVLink encoding.

PX4 announces ``MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE``: an INT32 parameter travels as
the four bytes of the integer reinterpreted as the float ``param_value`` (MAVSDK and QGroundControl
decode it that way for PX4). REAL32 parameters are plain floats.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

PARAM_TYPE_INT32 = 6  # MAV_PARAM_TYPE_INT32
PARAM_TYPE_REAL32 = 9  # MAV_PARAM_TYPE_REAL32


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name (<= 16 chars), type, default, and the closed range PX4 accepts."""

    name: str
    is_int: bool
    default: float
    min_value: float
    max_value: float
    description: str

    @property
    def param_type(self) -> int:
        return PARAM_TYPE_INT32 if self.is_int else PARAM_TYPE_REAL32


def _f(name: str, default: float, lo: float, hi: float, description: str) -> ParamSpec:
    return ParamSpec(name, False, default, lo, hi, description)


def _i(name: str, default: int, lo: int, hi: int, description: str) -> ParamSpec:
    return ParamSpec(name, True, float(default), float(lo), float(hi), description)


# PX4 defaults (recent main), except where noted. Order = param_index.
PARAM_SPECS: tuple[ParamSpec, ...] = (
    _i("MAV_SYS_ID", 1, 1, 250, "MAVLink system id (set per instance: i + 1)"),
    _i("MAV_COMP_ID", 1, 1, 250, "MAVLink component id"),
    _i("MAV_TYPE", 2, 0, 50, "MAV_TYPE (2 quadrotor)"),
    _f("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "offboard setpoint timeout [s]"),
    _i(
        "COM_OBL_RC_ACT",
        0,
        0,
        7,
        "offboard loss action: 0 Position, 1 Altitude, 2 Stabilized, 3 Return, 4 Land, 5 Hold, 6 Terminate, 7 Disarm",
    ),
    _f("COM_DISARM_LAND", 2.0, -1.0, 20.0, "auto-disarm delay after landing [s] (<= 0: off)"),
    _f("COM_DISARM_PRFLT", 10.0, -1.0, 20.0, "auto-disarm delay after arming without take-off [s] (<= 0: off)"),
    _i("COM_RC_IN_MODE", 4, 0, 4, "manual control source (4: none; this simulator has no RC)"),
    _f("MIS_TAKEOFF_ALT", 2.5, 0.0, 80.0, "take-off altitude above home [m]"),
    _f("MPC_TKO_SPEED", 1.5, 0.5, 5.0, "take-off climb rate [m/s]"),
    _f("MPC_LAND_SPEED", 0.7, 0.3, 3.0, "landing descent rate [m/s]"),
    _f("MPC_Z_VEL_MAX_UP", 3.0, 0.5, 8.0, "maximum climb rate [m/s]"),
    _f("MPC_Z_VEL_MAX_DN", 1.5, 0.5, 4.0, "maximum descent rate [m/s]"),
    _f("MPC_XY_VEL_MAX", 12.0, 0.0, 20.0, "maximum horizontal speed [m/s]"),
    _f("MPC_TILTMAX_AIR", 45.0, 20.0, 89.0, "maximum tilt in the air [deg]"),
    _f("MPC_THR_HOVER", 0.5, 0.1, 0.8, "hover thrust (initial estimate) [0, 1]"),
    _f("MPC_THR_MIN", 0.12, 0.05, 0.5, "minimum collective thrust in the air [0, 1]"),
    _f("RTL_RETURN_ALT", 60.0, 0.0, 150.0, "RTL altitude (unused here: RTL returns at current altitude)"),
    _i(
        "EKF2_EV_CTRL",
        15,
        0,
        15,
        "external vision aiding: bit 0 horizontal position, 1 vertical position, 2 velocity, 3 yaw",
    ),
    _i("EKF2_GPS_CTRL", 7, 0, 15, "GNSS aiding: bit 0 lon/lat, 1 altitude, 2 3D velocity, 3 dual-antenna heading"),
    _i("EKF2_HGT_REF", 1, 0, 3, "height reference: 0 baro, 1 GPS, 2 range, 3 vision"),
    _f("EKF2_EV_DELAY", 0.0, 0.0, 300.0, "vision measurement delay [ms] (recorded, not used)"),
    _i("NAV_DLL_ACT", 0, 0, 6, "GCS link loss action (0 disabled; not simulated)"),
    _i("CBRK_SUPPLY_CHK", 894281, 0, 894281, "circuit breaker of the power check (SITL default)"),
    _f("BAT1_CAPACITY", 5000.0, -1.0, 100000.0, "battery capacity [mAh]"),
    _i("BAT1_N_CELLS", 4, 1, 14, "battery cells in series"),
    _i("SYS_AUTOSTART", 4001, 0, 9999999, "airframe (4001 generic quadcopter)"),
)


def encode_value(spec: ParamSpec, value: float) -> float:
    """Wire ``param_value`` for ``value``: bytewise for INT32, plain for REAL32."""
    if spec.is_int:
        return float(struct.unpack("<f", struct.pack("<i", int(value)))[0])
    return float(value)


def decode_value(param_type: int, wire_value: float) -> float:
    """Inverse of :func:`encode_value` given the sender's ``param_type``."""
    if param_type in (PARAM_TYPE_INT32, 5, 4, 3, 2, 1):  # INT32, UINT32, INT16, UINT16, INT8, UINT8
        raw = struct.unpack("<i", struct.pack("<f", wire_value))[0]
        return float(raw)
    return float(wire_value)


class ParamStore:
    """Values of :data:`PARAM_SPECS`, by name and by index."""

    def __init__(self, overrides: dict[str, float] | None = None) -> None:
        self._specs = PARAM_SPECS
        self._index = {s.name: i for i, s in enumerate(self._specs)}
        self._values = [s.default for s in self._specs]
        for name, value in (overrides or {}).items():
            if not self.set(name, value):
                raise ValueError(f"params: unknown parameter or value out of range: {name}={value}")

    def __len__(self) -> int:
        return len(self._specs)

    def __getitem__(self, name: str) -> float:
        return self._values[self._index[name]]

    def index_of(self, name: str) -> int | None:
        return self._index.get(name)

    def spec(self, index: int) -> ParamSpec:
        return self._specs[index]

    def value_at(self, index: int) -> float:
        return self._values[index]

    def set(self, name: str, value: float) -> bool:
        """Set a parameter; False (unchanged) if unknown, not finite or outside its range."""
        i = self._index.get(name)
        if i is None or not math.isfinite(value):
            return False
        spec = self._specs[i]
        if spec.is_int:
            value = float(round(value))
        if not spec.min_value <= value <= spec.max_value:
            return False
        self._values[i] = float(value)
        return True

    # last in the class: below this definition ``int`` in annotations would name this method
    def int(self, name: str) -> int:
        """An integer parameter's value."""
        return int(self[name])
