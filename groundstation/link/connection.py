"""One MAVLink connection: a transport, pymavlink's generated MAVLink 2 codec, routing, our heartbeat.

A :class:`MavConnection` may carry several vehicles (two PX4s behind one port or a router): it
decodes every packet, remembers which peer address each system id was last heard from, and
hands each message to the subscribers of its source system id. Vehicle ids come from config,
never from the first heartbeat.

Messages are parsed with ``pymavlink.dialects.v20.common.MAVLink.parse_buffer`` (robust mode,
one parser per UDP peer so that datagrams from two senders never mix); malformed bytes, bad CRCs
and unknown message ids are counted in :attr:`MavConnection.stats` and skipped. The receive loop
never raises: a subscriber that raises is logged and counted.

With ``signing`` (:class:`~groundstation.link.signing.LinkSigning`) every packet sent is signed and
every packet received must carry a valid signature: unsigned, MAVLink 1, badly signed and replayed
packets are dropped before routing (a forger is never greeted nor remembered as a system), counted
in ``stats.rx_rejected_unsigned`` / ``stats.rx_rejected_signature``, and reported to ``on_warning``
at most once every :data:`REJECT_REPORT_PERIOD_S`.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import Any, TypeAlias

from pymavlink.dialects.v20 import common as mavlink

from .errors import TransportClosed
from .signing import LinkSigning
from .transport import ConnectionSpec, Datagram, Peer, Transport, open_transport

log = logging.getLogger("groundstation.link")

Message: TypeAlias = Any  # pymavlink has no type stubs: a decoded message is ``mavlink.MAVLink_message``
Subscriber = Callable[[Message, float], None]
"""Called with each decoded message and its receive time [s, the connection's clock]."""

MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
MAX_PARSERS = 64
"""Parsers kept (one per UDP peer); beyond that the oldest is dropped (many senders cannot grow memory)."""
REJECT_REPORT_PERIOD_S = 10.0
"""Rejected packets are reported at most this often [s] (counted always)."""


@dataclass
class ConnectionStats:
    rx_messages: int = 0
    rx_bad: int = 0  # bad prefix, CRC, length, signature: skipped
    rx_unknown: int = 0  # well-formed packets with a message id this dialect does not know
    tx_messages: int = 0
    callback_errors: int = 0
    rx_rejected_unsigned: int = 0  # signing on: unsigned (or MAVLink 1) packets dropped
    rx_rejected_signature: int = 0  # signing on: bad signature or replayed timestamp, dropped


class MavConnection:
    """A transport plus codec. Create with :meth:`open`; close with :meth:`close` or ``async with``.

    Args:
        transport: an open :class:`~groundstation.link.transport.Transport`.
        system_id, component_id: our identity (GCS 255/190 by default; MAVSDK uses 245/190).
        heartbeat_rate_hz: our GCS HEARTBEAT rate (0 to send none).
        clock: monotonic time source [s] for receive stamps; the transport's stamps are used when
            it shares this clock.
        signing: sign what is sent, accept only signed packets (None: signing off).
        on_warning: told, in one line, of rejected packets (at most every REJECT_REPORT_PERIOD_S).
    """

    def __init__(
        self,
        transport: Transport,
        *,
        system_id: int = 255,
        component_id: int = 190,
        heartbeat_rate_hz: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        signing: LinkSigning | None = None,
        on_warning: Callable[[str], None] | None = None,
    ) -> None:
        if not 1 <= system_id <= 255 or not 0 <= component_id <= 255:
            raise ValueError(f"system_id/component_id out of range: {system_id}/{component_id}")
        self.transport = transport
        self.system_id = system_id
        self.component_id = component_id
        self.heartbeat_rate_hz = heartbeat_rate_hz
        self.clock = clock
        self.stats = ConnectionStats()
        self.signing = signing
        self.on_warning = on_warning
        if signing is None:
            self._encoder = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        else:
            self._encoder = signing.encoder(system_id, component_id)
        self._rejected_reported = 0
        self._last_reject_report = -float("inf")
        self._last_rejected_peer: Peer | None = None
        self._parsers: dict[Peer | None, mavlink.MAVLink] = {}
        self._routes: dict[int, Peer] = {}
        self._last_heard: dict[int, float] = {}
        self._subscribers: dict[int | None, list[Subscriber]] = {}
        self._tasks: list[asyncio.Task[None]] = []
        self._closed = False

    @classmethod
    async def open(
        cls, url: str | ConnectionSpec, *, transport_options: dict[str, Any] | None = None, **kw: Any
    ) -> MavConnection:
        """Open ``url`` (see :mod:`groundstation.link.transport`) and start receiving and heartbeating."""
        clock = kw.get("clock", time.monotonic)
        transport = await open_transport(url, clock=clock, **(transport_options or {}))
        conn = cls(transport, **kw)
        conn.start()
        return conn

    def start(self) -> None:
        """Start the receive and heartbeat tasks (done by :meth:`open`)."""
        if self._tasks:
            return
        loop = asyncio.get_running_loop()
        self._tasks.append(loop.create_task(self._receive_loop(), name=f"mavlink rx {self.transport.spec}"))
        if self.heartbeat_rate_hz > 0:
            self._tasks.append(loop.create_task(self._heartbeat_loop(), name=f"mavlink hb {self.transport.spec}"))

    async def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for t in self._tasks:
            t.cancel()
        for t in self._tasks:
            try:
                await t
            except (asyncio.CancelledError, Exception):
                pass
        self._tasks.clear()
        await self.transport.close()
        if self.signing is not None:
            self._report_rejections(final=True)
            try:
                self.signing.save()
            except OSError as exc:
                log.warning("%s: signing timestamp not saved: %s", self.transport.spec, exc)

    async def __aenter__(self) -> MavConnection:
        return self

    async def __aexit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.close()

    # -- sending -----------------------------------------------------------------------------

    def send(self, msg: Message, *, target_system: int | None = None) -> bool:
        """Encode ``msg`` as MAVLink 2 from our ids and send it.

        With ``target_system`` the packet goes to the peer that system was last heard from (if
        known), otherwise to every peer. Returns False if the transport dropped it.
        """
        return self.transmit(self.encode(msg), target_system=target_system)

    def encode(self, msg: Message) -> bytes:
        """``msg`` as the MAVLink 2 packet :meth:`send` sends (signed, next sequence number);
        :meth:`transmit` sends it. Encoding several packets before sending any puts them on the
        wire back to back (the two setpoints of a control cycle)."""
        if self.signing is not None:
            try:
                self.signing.before_send()
            except OSError as exc:  # the timestamp file: the packet still goes out, signed
                log.warning("%s: signing timestamp not saved: %s", self.transport.spec, exc)
        buf: bytes = msg.pack(self._encoder)
        self._encoder.seq = (self._encoder.seq + 1) % 256
        self.stats.tx_messages += 1
        return buf

    def transmit(self, buf: bytes, *, target_system: int | None = None) -> bool:
        """Send a packet from :meth:`encode` (routed as :meth:`send` routes)."""
        peer = self._routes.get(target_system) if target_system else None
        return self.transport.send(buf, peer)

    def heard_from(self) -> dict[int, float]:
        """System ids heard on this connection and when [s] (for diagnosing a wrong MAV_SYS_ID)."""
        return dict(self._last_heard)

    def peer_of(self, system_id: int) -> Peer | None:
        """The address ``system_id`` was last heard from (UDP), if any."""
        return self._routes.get(system_id)

    # -- receiving ---------------------------------------------------------------------------

    def subscribe(self, system_id: int | None, callback: Subscriber) -> Callable[[], None]:
        """Call ``callback(msg, t_rx_s)`` for every message from ``system_id`` (None: from anyone).

        Callbacks run in the receive task and must not block. Returns an unsubscribe function.
        """
        self._subscribers.setdefault(system_id, []).append(callback)

        def unsubscribe() -> None:
            subs = self._subscribers.get(system_id, [])
            if callback in subs:
                subs.remove(callback)

        return unsubscribe

    def feed(self, datagram: Datagram) -> None:
        """Decode one datagram/chunk and dispatch its messages (the receive loop calls this)."""
        parser = self._parsers.get(datagram.peer)
        if parser is None:
            if self.signing is None:
                parser = mavlink.MAVLink(None)
                parser.robust_parsing = True
            else:
                parser = self.signing.parser(self._rejected)
            if len(self._parsers) >= MAX_PARSERS:
                del self._parsers[next(iter(self._parsers))]
            self._parsers[datagram.peer] = parser
        rejected_before = self.stats.rx_rejected_unsigned + self.stats.rx_rejected_signature
        try:
            msgs = parser.parse_buffer(datagram.data) or []
        except Exception as exc:
            self.stats.rx_bad += 1
            log.debug("%s: parser error %s; parser reset", self.transport.spec, exc)
            self._parsers.pop(datagram.peer, None)
            return
        if datagram.peer is not None and parser.buf_len() > 0:
            # MAVLink over UDP never splits a packet across datagrams: a leftover is a broken
            # packet, and keeping it would swallow the start of the next datagram.
            self.stats.rx_bad += 1
            self._parsers.pop(datagram.peer, None)
        if (
            self.signing is not None
            and self.stats.rx_rejected_unsigned + self.stats.rx_rejected_signature > rejected_before
        ):
            self._last_rejected_peer = datagram.peer
            self._report_rejections()
        for msg in msgs:
            if isinstance(msg, mavlink.MAVLink_bad_data):
                if not str(getattr(msg, "reason", "")).startswith("Invalid signature"):
                    self.stats.rx_bad += 1
                continue
            if isinstance(msg, mavlink.MAVLink_unknown):
                self.stats.rx_unknown += 1
                continue
            self.stats.rx_messages += 1
            sysid = msg.get_srcSystem()
            new_system = sysid not in self._last_heard
            self._last_heard[sysid] = datagram.t_rx_s
            if datagram.peer is not None:
                self._routes[sysid] = datagram.peer
            if new_system and self.heartbeat_rate_hz > 0:
                self.send(self._heartbeat_msg(), target_system=sysid)  # greet at once, not up to 1 s later
            for key in (sysid, None):
                for cb in tuple(self._subscribers.get(key, ())):
                    try:
                        cb(msg, datagram.t_rx_s)
                    except Exception:
                        self.stats.callback_errors += 1
                        log.exception("%s: subscriber failed on %s", self.transport.spec, msg.get_type())

    def _rejected(self, reason: str) -> None:
        if reason == "unsigned":
            self.stats.rx_rejected_unsigned += 1
        else:
            self.stats.rx_rejected_signature += 1

    def _report_rejections(self, *, final: bool = False) -> None:
        total = self.stats.rx_rejected_unsigned + self.stats.rx_rejected_signature
        now = self.clock()
        if total == self._rejected_reported or (not final and now - self._last_reject_report < REJECT_REPORT_PERIOD_S):
            return
        new = total - self._rejected_reported
        self._rejected_reported = total
        self._last_reject_report = now
        peer = (
            f"; last from {self._last_rejected_peer[0]}:{self._last_rejected_peer[1]}"
            if self._last_rejected_peer
            else ""
        )
        text = (
            f"MAVLink signing: {new} packet(s) rejected on {self.transport.spec} ({self.stats.rx_rejected_unsigned} "
            f"unsigned, {self.stats.rx_rejected_signature} bad signature or replayed in all{peer})"
        )
        log.warning("%s", text)
        if self.on_warning is not None:
            try:
                self.on_warning(text)
            except Exception:
                log.exception("%s: on_warning failed", self.transport.spec)

    async def _receive_loop(self) -> None:
        while True:
            try:
                datagram = await self.transport.recv()
            except TransportClosed:
                return
            self.feed(datagram)

    @staticmethod
    def _heartbeat_msg() -> Message:
        return mavlink.MAVLink_heartbeat_message(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE, 3)

    async def _heartbeat_loop(self) -> None:
        period = 1.0 / self.heartbeat_rate_hz
        while True:
            self.send(self._heartbeat_msg())
            await asyncio.sleep(period)

    def __repr__(self) -> str:
        return f"<MavConnection {self.transport.spec} as {self.system_id}/{self.component_id}>"
