"""asyncio UDP endpoints of a simulated PX4 instance.

Like PX4's ``mavlink start -u <bind> -o <remote>``: the endpoint binds ``host:bind_port`` and sends
to ``remote_host:remote_port`` until a packet arrives, then answers the latest sender. MAVLink 2,
parsed with pymavlink's generated ``MAVLink`` class (not mavutil). A datagram carries whole
packets: malformed or partial data is counted and dropped, never raised.

With a :class:`~sitl.px4.signing.VehicleSigning` every packet sent is signed and only validly
signed packets reach the vehicle (see ``sitl/px4/signing.py``); the others are counted in
``LinkStats.rejected_unsigned`` / ``rejected_signature`` and logged at most every 10 s. A rejected
packet never changes the endpoint's remote.
"""

from __future__ import annotations

import asyncio
import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, cast

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from .signing import REJECT_LOG_PERIOD_S, VehicleSigning

log = logging.getLogger(__name__)


@dataclass
class LinkStats:
    """Counters of one link (datagrams and messages in and out, errors, the senders seen)."""

    datagrams_in: int = 0
    messages_in: int = 0
    malformed_in: int = 0
    handler_errors: int = 0
    messages_out: int = 0
    send_errors: int = 0
    rejected_unsigned: int = 0
    rejected_signature: int = 0  # bad signature or replayed timestamp
    remotes_seen: set[tuple[str, int]] = field(default_factory=set)


class _Sink:
    """File-like object that collects what ``MAVLink.send`` writes."""

    __slots__ = ("data",)

    def __init__(self) -> None:
        self.data = b""

    def write(self, b: bytes) -> None:
        self.data = b


class MavlinkUdpEndpoint(asyncio.DatagramProtocol):
    """One MAVLink link over UDP for one vehicle (one sysid/compid, own sequence numbers)."""

    def __init__(
        self,
        name: str,
        sysid: int,
        compid: int,
        remote: tuple[str, int],
        on_message: Callable[[object], None],
        signing: VehicleSigning | None = None,
    ) -> None:
        self.name = name
        self.default_remote = remote
        self.remote = remote
        self._on_message = on_message
        self._sink = _Sink()
        self.signing = signing
        if signing is None:
            self._encoder = mavlink.MAVLink(self._sink, srcSystem=sysid, srcComponent=compid)
        else:
            self._encoder = signing.encoder(self._sink, sysid, compid)
        self._parser = self._new_parser()
        self.transport: asyncio.DatagramTransport | None = None
        self.stats = LinkStats()
        self._rejects_logged = 0
        self._last_reject_log = -float("inf")

    def _new_parser(self) -> Any:
        if self.signing is not None:
            return self.signing.parser(self._rejected)
        p = mavlink.MAVLink(None, srcSystem=0, srcComponent=0)
        p.robust_parsing = True
        return p

    def _rejected(self, why: str) -> None:
        if why == "unsigned":
            self.stats.rejected_unsigned += 1
        else:
            self.stats.rejected_signature += 1

    def log_rejections(self, *, final: bool = False) -> None:
        """Log the packets rejected since the last report (at most every REJECT_LOG_PERIOD_S unless final)."""
        total = self.stats.rejected_unsigned + self.stats.rejected_signature
        now = time.monotonic()
        if total == self._rejects_logged or (not final and now - self._last_reject_log < REJECT_LOG_PERIOD_S):
            return
        log.warning(
            "%s: MAVLink signing: %d packet(s) rejected (%d unsigned, %d bad signature or replayed in all)",
            self.name,
            total - self._rejects_logged,
            self.stats.rejected_unsigned,
            self.stats.rejected_signature,
        )
        self._rejects_logged = total
        self._last_reject_log = now

    # asyncio callbacks
    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)  # a datagram endpoint's transport

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        self.stats.datagrams_in += 1
        try:
            msgs = self._parser.parse_buffer(data) or []
        except Exception:  # pymavlink raises on some corrupt input even when robust
            msgs = []
            self.stats.malformed_in += 1
        if self._parser.buf_len() != 0:  # a partial packet: a datagram never continues
            self.stats.malformed_in += 1
            self._parser = self._new_parser()
        good = []
        for m in msgs:
            if m.get_type() == "BAD_DATA" or m.get_type().startswith("UNKNOWN"):
                signature = str(getattr(m, "reason", "")).startswith("Invalid signature")
                self.stats.malformed_in += m.get_type() == "BAD_DATA" and not signature
                continue
            good.append(m)
        if self.signing is not None:
            self.log_rejections()
        if not good:
            return
        self.remote = (addr[0], addr[1])
        self.stats.remotes_seen.add(self.remote)
        for m in good:
            self.stats.messages_in += 1
            try:
                self._on_message(m)
            except Exception:  # a bug in a handler must not take the link down
                self.stats.handler_errors += 1
                log.exception("%s: error handling %s", self.name, m.get_type())

    def error_received(self, exc: Exception) -> None:
        self.stats.send_errors += 1  # e.g. ICMP port unreachable while nobody listens

    # sending
    def send(self, msg: Any) -> None:
        """Encode ``msg`` (a pymavlink message) and send it to the current remote; errors are counted."""
        if self.transport is None or self.transport.is_closing():
            return
        try:
            if self.signing is not None:
                try:
                    self.signing.before_send()
                except OSError as exc:
                    log.warning("%s: signing timestamp not stored: %s", self.name, exc)
            self._encoder.send(msg)
            self.transport.sendto(self._sink.data, self.remote)
            self.stats.messages_out += 1
        except Exception:
            self.stats.send_errors += 1

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()
        if self.signing is not None:
            self.log_rejections(final=True)
            try:
                self.signing.save()
            except OSError as exc:
                log.warning("%s: signing timestamp not stored: %s", self.name, exc)


async def open_endpoint(
    name: str,
    sysid: int,
    compid: int,
    bind: tuple[str, int],
    remote: tuple[str, int],
    on_message: Callable[[object], None],
    signing: VehicleSigning | None = None,
) -> MavlinkUdpEndpoint:
    loop = asyncio.get_running_loop()
    _, proto = await loop.create_datagram_endpoint(
        lambda: MavlinkUdpEndpoint(name, sysid, compid, remote, on_message, signing), local_addr=bind
    )
    return proto
