"""What one vehicle last said: a latest-value cache, the vehicle clocks, waiters, our ENU state.

* :class:`TelemetryCache`: the last message of each type with its receive time, and the two
  vehicle clocks (time since boot, UNIX time) their stamps give (:mod:`groundstation.link.clock`);
  :meth:`TelemetryCache.state` decodes ODOMETRY, else LOCAL_POSITION_NED + attitude, into our ENU
  :class:`~groundstation.core.types.VehicleState` (through :mod:`groundstation.link.messages`).
* :class:`MessageWaiters`: futures the next matching message resolves (``wait_message``, ACKs).
* :func:`global_origin` and :func:`home_position`: where a vehicle's local frame sits on the
  Earth (GPS_GLOBAL_ORIGIN; HOME_POSITION, global and local), for the frame alignment of ``fly``
  (:mod:`groundstation.runtime.alignment`); :meth:`TelemetryCache.global_origin` gives the
  latest, from either.

No sockets here: the vehicle link feeds :meth:`TelemetryCache.observe` and
:meth:`MessageWaiters.dispatch` from its receive path.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from groundstation.core.quaternion import yaw_from_quat
from groundstation.core.types import VehicleState
from groundstation.frames import ned_to_enu
from groundstation.geodesy import GeodeticPoint, from_enu

from .clock import ClockMapper
from .connection import Message
from .messages import attitude_enu, local_position_to_state, odometry_to_state
from .vehicle_config import VehicleTimeBase

EPOCH_USEC = 10**15
"""A ``time_usec`` above this is UNIX time, below it time since boot [us]."""


class HomePosition(NamedTuple):
    """HOME_POSITION decoded: the home as a geodetic point and in the local frame [m; ENU]."""

    point: GeodeticPoint
    local_enu_m: tuple[float, float, float]

    def origin(self) -> GeodeticPoint:
        """The local frame's origin it implies: the home minus its local position."""
        e, n, u = self.local_enu_m
        return from_enu(-e, -n, -u, self.point)


def _geodetic(lat_e7: Any, lon_e7: Any, alt_mm: Any) -> GeodeticPoint | None:
    """A geodetic point from MAVLink integers; None for a missing, zero (unset) or invalid one."""
    try:
        lat, lon, alt = int(lat_e7), int(lon_e7), int(alt_mm)
    except (TypeError, ValueError):
        return None
    if lat == 0 and lon == 0:
        return None  # PX4 sends zeros while it has no global position
    try:
        return GeodeticPoint.from_mavlink(lat, lon, alt)
    except ValueError:
        return None


def global_origin(msg: Message | None) -> GeodeticPoint | None:
    """GPS_GLOBAL_ORIGIN -> the local frame's origin (None: no message or no valid origin)."""
    if msg is None:
        return None
    return _geodetic(getattr(msg, "latitude", None), getattr(msg, "longitude", None), getattr(msg, "altitude", None))


def home_position(msg: Message | None) -> HomePosition | None:
    """HOME_POSITION -> the home, global and local (None: no message or not valid)."""
    if msg is None:
        return None
    point = _geodetic(getattr(msg, "latitude", None), getattr(msg, "longitude", None), getattr(msg, "altitude", None))
    try:
        ned = np.array([float(msg.x), float(msg.y), float(msg.z)])
    except (AttributeError, TypeError, ValueError):
        return None
    if point is None or not np.all(np.isfinite(ned)):
        return None
    e, n, u = (float(c) for c in ned_to_enu(ned))
    return HomePosition(point, (e, n, u))


class Sample(NamedTuple):
    """A cached message and its receive time [s, link clock]."""

    msg: Message
    t_rx_s: float


class TelemetryCache:
    """The latest message of each type from one vehicle and the clocks its stamps give.

    Args:
        clock: the connection's monotonic clock [s] (receive stamps are on it).
        clock_window_s: window of the vehicle-clock offset estimates [s].
    """

    def __init__(self, clock: Callable[[], float], clock_window_s: float) -> None:
        self.clock = clock
        self.samples: dict[str, Sample] = {}
        self.boot_clock = ClockMapper(window_s=clock_window_s)
        self.epoch_clock = ClockMapper(window_s=clock_window_s)

    def observe(self, mtype: str, msg: Message, t_rx: float) -> None:
        """Take one message of type ``mtype`` received at ``t_rx`` [s]: its stamp, then the cache."""
        boot_ms = getattr(msg, "time_boot_ms", None)
        if boot_ms is not None:
            self.boot_clock.observe(boot_ms * 1e-3, t_rx)
        elif mtype == "ODOMETRY":
            if msg.time_usec >= EPOCH_USEC:
                self.epoch_clock.observe(msg.time_usec * 1e-6, t_rx)
            else:
                self.boot_clock.observe(msg.time_usec * 1e-6, t_rx)
        self.samples[mtype] = Sample(msg, t_rx)

    def get(self, msg_type: str) -> Sample | None:
        return self.samples.get(msg_type)

    def latest(self, msg_type: str) -> Message | None:
        """The last message of that type (``"ODOMETRY"``), or None."""
        s = self.samples.get(msg_type)
        return None if s is None else s.msg

    def global_origin(self) -> GeodeticPoint | None:
        """Where this vehicle's local frame starts: GPS_GLOBAL_ORIGIN, else what HOME_POSITION
        implies (home minus its local position); None before either arrived with a valid value."""
        origin = global_origin(self.latest("GPS_GLOBAL_ORIGIN"))
        if origin is not None:
            return origin
        home = home_position(self.latest("HOME_POSITION"))
        return None if home is None else home.origin()

    def time_since(self, msg_type: str) -> float:
        """Seconds since the last message of that type arrived (inf if never)."""
        s = self.samples.get(msg_type)
        return math.inf if s is None else self.clock() - s.t_rx_s

    def to_local(self, t_vehicle_s: float, *, usec_epoch: bool = False) -> float | None:
        """A vehicle timestamp [s] on our monotonic timeline (None before any stamped message)."""
        return (self.epoch_clock if usec_epoch else self.boot_clock).to_local(t_vehicle_s)

    def vehicle_time(
        self, t_vehicle_s: float, t_rx_s: float, time_base: VehicleTimeBase, *, epoch: bool = False
    ) -> float:
        """A vehicle stamp [s] on the ``time_base`` timeline (GROUND: the receive time until mapped)."""
        if time_base == VehicleTimeBase.VEHICLE:
            return t_vehicle_s
        t = (self.epoch_clock if epoch else self.boot_clock).to_local(t_vehicle_s)
        return t_rx_s if t is None else t

    def state(self, time_base: VehicleTimeBase, state_max_age_s: float) -> VehicleState | None:
        """Latest ENU state: ODOMETRY if fresh, else LOCAL_POSITION_NED + ATTITUDE_QUATERNION/ATTITUDE.

        ``t_s`` is the vehicle's measurement time on ``time_base`` (GROUND: our monotonic clock).
        ODOMETRY older than ``state_max_age_s`` [s] gives way to a fresher LOCAL_POSITION_NED.
        Velocity the vehicle did not report is NaN. None before any position arrived.
        """
        odo = self.samples.get("ODOMETRY")
        lpos = self.samples.get("LOCAL_POSITION_NED")
        if odo is not None and (
            lpos is None or self.clock() - odo.t_rx_s <= state_max_age_s or odo.t_rx_s >= lpos.t_rx_s
        ):
            usec = odo.msg.time_usec
            t = self.vehicle_time(usec * 1e-6, odo.t_rx_s, time_base, epoch=usec >= EPOCH_USEC)
            st = odometry_to_state(odo.msg, t)
            if st is not None:
                if st.quat_wxyz is None:
                    q = attitude_enu(self.latest("ATTITUDE_QUATERNION"), self.latest("ATTITUDE"))
                    if q is not None:
                        st = VehicleState(st.t_s, st.pos_m, st.vel_m_s, yaw_from_quat(q), q)
                return st
        if lpos is None:
            return None
        t = self.vehicle_time(lpos.msg.time_boot_ms * 1e-3, lpos.t_rx_s, time_base)
        return local_position_to_state(lpos.msg, t, self.latest("ATTITUDE_QUATERNION"), self.latest("ATTITUDE"))


class Waiter(NamedTuple):
    """One pending wait: the next ``msg_type`` message for which ``predicate`` holds."""

    msg_type: str
    predicate: Callable[[Message], bool]
    future: asyncio.Future[Message]


class MessageWaiters:
    """Futures resolved by the next matching incoming message (create inside a running loop)."""

    def __init__(self) -> None:
        self._waiters: list[Waiter] = []

    def __bool__(self) -> bool:
        return bool(self._waiters)

    def add(self, msg_type: str, predicate: Callable[[Message], bool]) -> Waiter:
        w = Waiter(msg_type, predicate, asyncio.get_running_loop().create_future())
        self._waiters.append(w)
        return w

    def drop(self, w: Waiter) -> None:
        if w in self._waiters:
            self._waiters.remove(w)

    def rearm(self, w: Waiter) -> Waiter:
        """A fresh waiter for the same message and predicate, replacing ``w``."""
        self.drop(w)
        return self.add(w.msg_type, w.predicate)

    def dispatch(self, mtype: str, msg: Message) -> None:
        """Resolve every pending waiter for ``mtype`` whose predicate accepts ``msg``."""
        for w in tuple(self._waiters):
            if w.msg_type == mtype and not w.future.done() and w.predicate(msg):
                w.future.set_result(msg)

    def cancel_all(self) -> None:
        for w in self._waiters:
            if not w.future.done():
                w.future.cancel()
        self._waiters.clear()


__all__ = [
    "EPOCH_USEC",
    "HomePosition",
    "MessageWaiters",
    "Sample",
    "TelemetryCache",
    "Waiter",
    "global_origin",
    "home_position",
]
