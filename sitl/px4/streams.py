"""Telemetry stream rates per link, as PX4 configures them (``mavlink_main.cpp``, docs/px4-mavlink.md §5),
and the per-link schedule that SET_MESSAGE_INTERVAL adjusts.

Rates are in simulated time: in lockstep, a stream at 100 Hz gives one message per 10 ms of
simulated time whatever the wall clock does.
"""

from __future__ import annotations

import math

from .interfaces import Link

# message ids (common.xml)
HEARTBEAT = 0
SYS_STATUS = 1
ATTITUDE = 30
ATTITUDE_QUATERNION = 31
LOCAL_POSITION_NED = 32
GLOBAL_POSITION_INT = 33
GPS_GLOBAL_ORIGIN = 49
VFR_HUD = 74
ATTITUDE_TARGET = 83
TIMESYNC = 111
BATTERY_STATUS = 147
AUTOPILOT_VERSION = 148
ALTITUDE = 141
EXTENDED_SYS_STATE = 245
HOME_POSITION = 242
ODOMETRY = 331

# default rates [Hz]: onboard/API link and normal/GCS link; 0 = off by default (can be enabled)
DEFAULT_RATES_HZ: dict[Link, dict[int, float]] = {
    Link.API: {
        SYS_STATUS: 5.0,
        EXTENDED_SYS_STATE: 5.0,
        ATTITUDE: 100.0,
        ATTITUDE_QUATERNION: 50.0,
        LOCAL_POSITION_NED: 30.0,
        ODOMETRY: 30.0,
        GLOBAL_POSITION_INT: 50.0,
        BATTERY_STATUS: 0.5,
        HOME_POSITION: 0.5,
        GPS_GLOBAL_ORIGIN: 0.1,
        VFR_HUD: 10.0,
        ATTITUDE_TARGET: 10.0,
        ALTITUDE: 10.0,
        TIMESYNC: 10.0,
    },
    Link.GCS: {
        SYS_STATUS: 1.0,
        EXTENDED_SYS_STATE: 1.0,
        ATTITUDE: 15.0,
        ATTITUDE_QUATERNION: 10.0,
        LOCAL_POSITION_NED: 1.0,
        ODOMETRY: 0.0,
        GLOBAL_POSITION_INT: 5.0,
        BATTERY_STATUS: 0.5,
        HOME_POSITION: 0.5,
        GPS_GLOBAL_ORIGIN: 0.1,
        VFR_HUD: 4.0,
        ATTITUDE_TARGET: 2.0,
        ALTITUDE: 1.0,
        TIMESYNC: 0.0,
    },
}

# PX4 SITL's rcS raises these on the GCS link (px4-rc.mavlink: "mavlink stream -r 50 ...")
SITL_RAISED_GCS_RATES_HZ: dict[int, float] = {
    ATTITUDE: 50.0,
    ATTITUDE_QUATERNION: 50.0,
    LOCAL_POSITION_NED: 50.0,
    GLOBAL_POSITION_INT: 50.0,
}

STREAMABLE = frozenset(DEFAULT_RATES_HZ[Link.API])

_EPS_S = 1e-9


class StreamSchedule:
    """Which stream is due when, on one link."""

    def __init__(self, link: Link, *, raised_gcs_rates: bool = False) -> None:
        self._defaults = dict(DEFAULT_RATES_HZ[link])
        if link is Link.GCS and raised_gcs_rates:
            self._defaults.update(SITL_RAISED_GCS_RATES_HZ)
        self._interval: dict[int, float | None] = {}
        self._next: dict[int, float] = {}
        for msg_id in self._defaults:
            self._interval[msg_id] = self._default_interval(msg_id)

    def _default_interval(self, msg_id: int) -> float | None:
        hz = self._defaults.get(msg_id, 0.0)
        return 1.0 / hz if hz > 0 else None

    def interval_s(self, msg_id: int) -> float | None:
        """Current interval, None when the stream is off."""
        return self._interval.get(msg_id)

    def set_interval_us(self, msg_id: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics: -1 off, 0 default, > 0 interval [us]. False: unknown."""
        if msg_id not in STREAMABLE or not math.isfinite(interval_us):
            return False
        if interval_us < -1e-5:
            self._interval[msg_id] = None
        elif interval_us > 1e-5:
            self._interval[msg_id] = interval_us * 1e-6
        else:
            self._interval[msg_id] = self._default_interval(msg_id)
        self._next.pop(msg_id, None)  # due now
        return True

    def due(self, now_s: float) -> list[int]:
        """Streams due at ``now_s``; each is rescheduled one interval later (no burst catch-up)."""
        out = []
        for msg_id, interval in self._interval.items():
            if interval is None:
                continue
            nxt = self._next.get(msg_id)
            if nxt is None or now_s + _EPS_S >= nxt:
                out.append(msg_id)
                if nxt is None or now_s - nxt > interval:
                    self._next[msg_id] = now_s + interval
                else:
                    self._next[msg_id] = nxt + interval
        return out
