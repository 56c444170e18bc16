"""What one vehicle last said: a latest-value cache, the vehicle clocks, waiters, our ENU state.

* :class:`TelemetryCache`: the last message of each type with its receive time, and the two
  vehicle clocks (time since boot, UNIX time) their stamps give (:mod:`groundstation.link.clock`);
  :meth:`TelemetryCache.state` decodes ODOMETRY, else LOCAL_POSITION_NED + attitude, into our ENU
  :class:`~groundstation.core.types.VehicleState` (through :mod:`groundstation.link.messages`).
* :class:`MessageWaiters`: futures the next matching message resolves (``wait_message``, ACKs).

No sockets here: the vehicle link feeds :meth:`TelemetryCache.observe` and
:meth:`MessageWaiters.dispatch` from its receive path.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable
from typing import NamedTuple

from groundstation.core.quaternion import yaw_from_quat
from groundstation.core.types import VehicleState

from .clock import ClockMapper
from .connection import Message
from .messages import attitude_enu, local_position_to_state, odometry_to_state
from .vehicle_config import VehicleTimeBase

EPOCH_USEC = 10**15
"""A ``time_usec`` above this is UNIX time, below it time since boot [us]."""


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


__all__ = ["EPOCH_USEC", "MessageWaiters", "Sample", "TelemetryCache", "Waiter"]
