"""A vehicle's status as its autopilot reports it: HEARTBEAT (connected, mode, armed) and STATUSTEXT.

* :class:`HeartbeatMonitor`: the last HEARTBEAT of the configured autopilot component;
  ``connected`` while it is younger than the timeout, ``mode`` and ``armed`` decoded from it (PX4
  table in :mod:`groundstation.link.px4`); the lost / regained transitions, logged and reported to
  a callback.
* :class:`StatusTextCollector`: STATUSTEXT to the operator (chunked texts joined), into a bounded
  queue and a callback, and the recent ones kept to explain a rejected command.
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from .connection import Message
from .px4 import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, enum_name, is_armed, px4_mode_name
from .telemetry import Sample
from .vehicle_config import VehicleLinkStats

log = logging.getLogger("groundstation.link")

MAV_AUTOPILOT_INVALID = 8
"""HEARTBEAT.autopilot of components that are not flight controllers (a GCS, a companion)."""


@dataclass(frozen=True)
class StatusText:
    """A STATUSTEXT for the operator (chunked texts already joined).

    Attributes:
        vehicle: the link's name, e.g. ``"vehicle0 (sysid 1)"``.
        t_s: receive time [s, the connection's clock].
        severity: MAV_SEVERITY (0 EMERGENCY ... 7 DEBUG).
        text: the message.
    """

    vehicle: str
    t_s: float
    severity: int
    text: str

    @property
    def severity_name(self) -> str:
        return enum_name("MAV_SEVERITY", self.severity)

    def __str__(self) -> str:
        return f"[{self.vehicle}] {self.severity_name}: {self.text}"


def severity_level(severity: int) -> int:
    """The :mod:`logging` level of a MAV_SEVERITY."""
    if severity <= 3:
        return logging.ERROR
    if severity == 4:
        return logging.WARNING
    return logging.INFO if severity <= 6 else logging.DEBUG


class StatusTextCollector:
    """STATUSTEXT from one vehicle: joined, logged, queued (oldest dropped) and handed to a callback.

    Args:
        who: the vehicle's name in the texts.
        queue_size: size of :attr:`queue`.
        on_statustext: called with each :class:`StatusText` (in the receive task; must not block).
    """

    def __init__(self, who: str, queue_size: int, on_statustext: Callable[[StatusText], None] | None = None) -> None:
        self.who = who
        self.queue: asyncio.Queue[StatusText] = asyncio.Queue(maxsize=queue_size)
        self.on_statustext = on_statustext
        self._recent: deque[StatusText] = deque(maxlen=8)
        self._event = asyncio.Event()
        self._chunks: dict[int, list[str]] = {}

    def on_message(self, msg: Message, t_rx: float) -> None:
        """Take one STATUSTEXT received at ``t_rx`` [s]."""
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("utf-8", "replace")
        text = text.rstrip("\x00")
        chunk_id = getattr(msg, "id", 0)
        if chunk_id:
            parts = self._chunks.setdefault(chunk_id, [])
            parts.append(text)
            if len(text) >= 50 and len(parts) < 20:
                return
            text = "".join(self._chunks.pop(chunk_id))
            if len(self._chunks) > 8:
                self._chunks.clear()
        st = StatusText(self.who, t_rx, int(msg.severity), text)
        self._recent.append(st)
        self._event.set()
        log.log(severity_level(st.severity), "%s", st)
        if self.queue.full():
            self.queue.get_nowait()
        self.queue.put_nowait(st)
        if self.on_statustext is not None:
            self.on_statustext(st)

    async def reason_since(self, t_start: float, grace_s: float = 0.15) -> str | None:
        """The latest text received since ``t_start`` [s], waiting up to ``grace_s`` [s] for one
        (PX4 may send it just after the ACK)."""

        def latest() -> str | None:
            texts = [t for t in self._recent if t.t_s >= t_start]
            return texts[-1].text if texts else None

        if latest() is None:
            self._event.clear()
            try:
                await asyncio.wait_for(self._event.wait(), grace_s)
            except TimeoutError:
                pass
        return latest()


class HeartbeatMonitor:
    """The autopilot's last HEARTBEAT and what it says.

    Args:
        who: the vehicle's name in log messages.
        clock: the connection's monotonic clock [s].
        timeout_s: ``connected`` while the last heartbeat is younger than this [s].
        stats: the link's counters (``heartbeats``, ``lost``).
        on_connection_change: called with True/False when the heartbeat appears / is lost.
    """

    def __init__(
        self,
        who: str,
        clock: Callable[[], float],
        timeout_s: float,
        stats: VehicleLinkStats,
        on_connection_change: Callable[[bool], None] | None = None,
    ) -> None:
        self.who = who
        self.clock = clock
        self.timeout_s = timeout_s
        self.stats = stats
        self.on_connection_change = on_connection_change
        self.last: Sample | None = None
        self._connected = False
        self._connected_event = asyncio.Event()

    # -- what the last heartbeat says ---------------------------------------------------------

    @property
    def connected(self) -> bool:
        """True while the last HEARTBEAT is younger than ``timeout_s``."""
        return self.last is not None and self.clock() - self.last.t_rx_s < self.timeout_s

    @property
    def age_s(self) -> float:
        return math.inf if self.last is None else self.clock() - self.last.t_rx_s

    @property
    def mode(self) -> str | None:
        """PX4 mode name (``"OFFBOARD"``, ``"AUTO.LOITER"``...), None before a heartbeat."""
        hb = self.last
        if hb is None:
            return None
        if not hb.msg.base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return f"BASE({hb.msg.base_mode})"
        return px4_mode_name(hb.msg.custom_mode)

    @property
    def armed(self) -> bool | None:
        return None if self.last is None else is_armed(self.last.msg.base_mode)

    @property
    def system_status(self) -> int | None:
        """MAV_STATE (3 STANDBY, 4 ACTIVE, 5 CRITICAL ...)."""
        return None if self.last is None else int(self.last.msg.system_status)

    @property
    def autopilot(self) -> int | None:
        """MAV_AUTOPILOT (12 = PX4)."""
        return None if self.last is None else int(self.last.msg.autopilot)

    # -- updates ------------------------------------------------------------------------------

    def on_heartbeat(self, msg: Message, t_rx: float) -> None:
        """Take a HEARTBEAT of the autopilot component (others are ignored by the caller)."""
        self.last = Sample(msg, t_rx)
        self.stats.heartbeats += 1
        if not self._connected:
            self._set_connected(True)

    def check_lost(self) -> None:
        """Report the loss once the heartbeat is older than the timeout (called periodically)."""
        if self._connected and not self.connected:
            self._set_connected(False)

    async def wait(self) -> None:
        """Until a fresh heartbeat is seen."""
        while not self.connected:
            await self._connected_event.wait()
            if not self.connected:
                await asyncio.sleep(0.01)

    def _set_connected(self, value: bool) -> None:
        self._connected = value
        if value:
            self._connected_event.set()
            log.info("%s: connected (%s, %s)", self.who, self.mode, "armed" if self.armed else "disarmed")
        else:
            self._connected_event.clear()
            self.stats.lost += 1
            log.warning("%s: LOST: no heartbeat for %.1f s", self.who, self.age_s)
        if self.on_connection_change is not None:
            try:
                self.on_connection_change(value)
            except Exception:  # a bad callback must not stop supervision
                log.exception("%s: on_connection_change failed", self.who)


__all__ = ["MAV_AUTOPILOT_INVALID", "HeartbeatMonitor", "StatusText", "StatusTextCollector", "severity_level"]
