"""Byte transports for MAVLink, opened from the usual connection strings.

==========================  =================================================================
``udpin:HOST:PORT``         listen on HOST:PORT (``udpin:0.0.0.0:14540``; ``udp:`` is an alias,
                            ``udpin://:14540`` also works); replies go to the peers heard from
``udpout:HOST:PORT``        send to HOST:PORT from an ephemeral port; replies arrive on it
``tcp:HOST:PORT``           TCP client; reconnects in the background when the link drops
``serial:DEVICE:BAUD``      serial port through termios (POSIX, no pyserial), ``serial:/dev/ttyUSB0:921600``
==========================  =================================================================

Every transport is an asyncio object: ``send(data, peer=None)`` never blocks (it queues or drops,
and counts), ``await recv()`` returns the next :class:`Datagram` with its receive time. Nothing in
the receive path raises into the caller except :class:`TransportClosed` after ``close()``.
"""

from __future__ import annotations

import abc
import asyncio
import errno
import logging
import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from .errors import ConnectionStringError, TransportClosed

log = logging.getLogger("groundstation.link")

Peer = tuple[str, int]
"""A UDP peer address ``(host, port)``; stream transports use ``None``."""

MAX_PEERS = 256
"""UDP peers a ``udpin`` transport remembers (the oldest are forgotten beyond that)."""
_FORMS = "udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or serial:DEVICE:BAUD"
_KINDS = {"udpin": "udpin", "udp": "udpin", "udpout": "udpout", "tcp": "tcp", "serial": "serial"}


@dataclass(frozen=True)
class ConnectionSpec:
    """A parsed connection string.

    Attributes:
        kind: ``"udpin"``, ``"udpout"``, ``"tcp"`` or ``"serial"``.
        host, port: network address (UDP/TCP); for udpin the local address to bind.
        device, baud: serial device path and baud rate.
        text: the original string (for messages).
    """

    kind: str
    text: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def __str__(self) -> str:
        return self.text


def _baud_constants() -> dict[int, int]:
    try:
        import termios
    except ImportError:  # pragma: no cover - non-POSIX
        return {}
    out = {}
    for name in dir(termios):
        m = re.fullmatch(r"B(\d+)", name)
        if m and int(m.group(1)) > 0:
            out[int(m.group(1))] = getattr(termios, name)
    return out


_BAUDS = _baud_constants()


def parse_connection_string(text: str) -> ConnectionSpec:
    """Parse a connection string; raise :class:`ConnectionStringError` naming it and the accepted forms."""

    def bad(why: str) -> ConnectionStringError:
        return ConnectionStringError(f"bad connection string {text!r}: {why} (expected {_FORMS})")

    if not isinstance(text, str) or not text.strip():
        raise bad("empty")
    s = text.strip()
    m = re.fullmatch(r"([A-Za-z]+)(?::(?://)?)(.*)", s)
    if m is None:
        raise bad("no 'kind:' prefix")
    kind_word, rest = m.group(1).lower(), m.group(2)
    kind = _KINDS.get(kind_word)
    if kind is None:
        raise bad(f"unknown kind {kind_word!r}")
    if kind == "serial":
        device, sep, baud_text = rest.rpartition(":")
        if not sep or not device:
            raise bad("missing baud rate, e.g. serial:/dev/ttyUSB0:921600")
        if not baud_text.isdigit():
            raise bad(f"baud rate {baud_text!r} is not a number")
        baud = int(baud_text)
        if _BAUDS and baud not in _BAUDS:
            raise bad(f"baud rate {baud} is not supported here (e.g. 57600, 115200, 921600)")
        return ConnectionSpec(kind=kind, text=s, device=device, baud=baud)
    host, sep, port_text = rest.rpartition(":")
    if not sep:
        raise bad("missing ':PORT'")
    host = host.strip("[]")
    if not port_text.isdigit():
        raise bad(f"port {port_text!r} is not a number")
    port = int(port_text)
    if not 0 <= port <= 65535:
        raise bad(f"port {port} out of range 0..65535")
    if kind == "udpin":
        host = host or "0.0.0.0"
    else:
        if not host:
            raise bad("missing host")
        if port == 0:
            raise bad("port 0 cannot be a destination")
    if re.search(r"[\s/]", host):
        raise bad(f"host {host!r} is not a host name or address")
    return ConnectionSpec(kind=kind, text=s, host=host, port=port)


class Datagram(NamedTuple):
    """Bytes as received: ``peer`` is the UDP sender (``None`` on streams), ``t_rx_s`` the transport's clock."""

    data: bytes
    peer: Peer | None
    t_rx_s: float


@dataclass
class TransportStats:
    rx_packets: int = 0
    rx_bytes: int = 0
    rx_dropped: int = 0  # receive queue full (the consumer is too slow): oldest dropped
    tx_packets: int = 0
    tx_bytes: int = 0
    tx_dropped: int = 0  # no peer yet, link down or send buffer full
    errors: int = 0  # socket/device errors (ICMP refused, EIO, ...)
    reconnects: int = 0
    last_error: str = field(default="")


class Transport(abc.ABC):
    """Base class: a receive queue fed by the I/O callbacks, bounded, dropping the oldest."""

    def __init__(
        self, spec: ConnectionSpec, *, clock: Callable[[], float] = time.monotonic, queue_size: int = 4096
    ) -> None:
        self.spec = spec
        self.stats = TransportStats()
        self._clock = clock
        self._rx: asyncio.Queue[Datagram | None] = asyncio.Queue(maxsize=queue_size)
        self._closed = False

    @property
    def closed(self) -> bool:
        return self._closed

    @abc.abstractmethod
    def send(self, data: bytes, peer: Peer | None = None) -> bool:
        """Queue ``data`` for sending (to ``peer``, or to every current peer); False if it was dropped."""

    async def recv(self) -> Datagram:
        """The next datagram/chunk; raises :class:`TransportClosed` once closed."""
        if self._closed and self._rx.empty():
            raise TransportClosed(f"{self.spec}: closed")
        item = await self._rx.get()
        if item is None:
            self._rx.put_nowait(None)  # wake any other waiter too
            raise TransportClosed(f"{self.spec}: closed")
        return item

    def _deliver(self, data: bytes, peer: Peer | None) -> None:
        if self._closed or not data:
            return
        self.stats.rx_packets += 1
        self.stats.rx_bytes += len(data)
        item = Datagram(bytes(data), peer, self._clock())
        if self._rx.full():
            try:
                self._rx.get_nowait()
            except asyncio.QueueEmpty:  # pragma: no cover
                pass
            self.stats.rx_dropped += 1
        self._rx.put_nowait(item)

    def _error(self, exc: BaseException) -> None:
        self.stats.errors += 1
        self.stats.last_error = f"{type(exc).__name__}: {exc}"
        log.debug("%s: %s", self.spec, self.stats.last_error)

    async def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        await self._close_io()
        while not self._rx.empty():
            self._rx.get_nowait()
        self._rx.put_nowait(None)

    @abc.abstractmethod
    async def _open(self) -> None: ...

    @abc.abstractmethod
    async def _close_io(self) -> None: ...

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.spec}>"


class _UdpProtocol(asyncio.DatagramProtocol):
    def __init__(self, owner: _UdpTransportBase) -> None:
        self.owner = owner

    def datagram_received(self, data: bytes, addr: tuple[Any, ...]) -> None:  # (host, port[, flow, scope])
        self.owner._on_datagram(data, (addr[0], addr[1]))

    def error_received(self, exc: Exception) -> None:
        self.owner._error(exc)


class _UdpTransportBase(Transport):
    _sock: asyncio.DatagramTransport | None = None

    def _on_datagram(self, data: bytes, peer: Peer) -> None:
        self._deliver(data, peer)

    def _sendto(self, data: bytes, addr: Peer | None) -> bool:
        if self._sock is None or self._closed:
            self.stats.tx_dropped += 1
            return False
        try:
            if addr is None:
                self._sock.sendto(data)
            else:
                self._sock.sendto(data, addr)
        except OSError as exc:
            self._error(exc)
            self.stats.tx_dropped += 1
            return False
        self.stats.tx_packets += 1
        self.stats.tx_bytes += len(data)
        return True

    @property
    def local_address(self) -> Peer:
        """The bound local address (useful with port 0)."""
        assert self._sock is not None
        host, port = self._sock.get_extra_info("sockname")[:2]
        return host, port

    async def _close_io(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


class UdpInTransport(_UdpTransportBase):
    """Listen on a local address; answer the peers that have spoken.

    ``send(data)`` without a peer goes to every peer heard within ``peer_timeout_s`` (usually one:
    the last sender); if none is that recent, to the last sender; before anyone has spoken it is
    dropped (counted in ``stats.tx_dropped``). ``send(data, peer)`` goes to that peer only.
    """

    def __init__(self, spec: ConnectionSpec, *, peer_timeout_s: float = 5.0, **kw: Any) -> None:
        super().__init__(spec, **kw)
        self.peer_timeout_s = peer_timeout_s
        self._peers: dict[Peer, float] = {}
        self._last_peer: Peer | None = None

    async def _open(self) -> None:
        loop = asyncio.get_running_loop()
        try:
            self._sock, _ = await loop.create_datagram_endpoint(
                lambda: _UdpProtocol(self), local_addr=(self.spec.host, self.spec.port)
            )
        except OSError as exc:
            raise OSError(
                exc.errno, f"{self.spec}: cannot listen on {self.spec.host}:{self.spec.port}: {exc.strerror}"
            ) from exc

    def _on_datagram(self, data: bytes, peer: Peer) -> None:
        now = self._clock()
        if peer not in self._peers and len(self._peers) >= MAX_PEERS:  # many senders: forget the silent ones
            self._peers = {p: t for p, t in self._peers.items() if now - t <= self.peer_timeout_s}
            while len(self._peers) >= MAX_PEERS:
                del self._peers[min(self._peers, key=self._peers.__getitem__)]
        self._peers[peer] = now
        self._last_peer = peer
        self._deliver(data, peer)

    @property
    def peers(self) -> list[Peer]:
        """Peers heard within ``peer_timeout_s``, most recent last."""
        now = self._clock()
        return [p for p, t in sorted(self._peers.items(), key=lambda kv: kv[1]) if now - t <= self.peer_timeout_s]

    def send(self, data: bytes, peer: Peer | None = None) -> bool:
        if peer is not None:
            return self._sendto(data, peer)
        targets = self.peers or ([self._last_peer] if self._last_peer is not None else [])
        if not targets:
            self.stats.tx_dropped += 1
            return False
        ok = True
        for p in targets:
            ok = self._sendto(data, p) and ok
        return ok


class UdpOutTransport(_UdpTransportBase):
    """Send to a fixed remote address from an ephemeral local port; receive the replies there."""

    async def _open(self) -> None:
        loop = asyncio.get_running_loop()
        try:
            self._sock, _ = await loop.create_datagram_endpoint(
                lambda: _UdpProtocol(self), remote_addr=(self.spec.host, self.spec.port)
            )
        except OSError as exc:
            raise OSError(
                exc.errno, f"{self.spec}: cannot open UDP to {self.spec.host}:{self.spec.port}: {exc.strerror}"
            ) from exc

    def send(self, data: bytes, peer: Peer | None = None) -> bool:
        return self._sendto(data, None)


class TcpTransport(Transport):
    """TCP client that keeps reconnecting (0.5 s, then up to ``max_backoff_s``) while open."""

    def __init__(
        self, spec: ConnectionSpec, *, max_backoff_s: float = 2.0, max_buffer_bytes: int = 256 * 1024, **kw: Any
    ) -> None:
        super().__init__(spec, **kw)
        self.max_backoff_s = max_backoff_s
        self.max_buffer_bytes = max_buffer_bytes
        self._writer: asyncio.StreamWriter | None = None
        self._task: asyncio.Task[None] | None = None
        self._connected_event = asyncio.Event()

    @property
    def connected(self) -> bool:
        return self._writer is not None

    async def wait_connected(self, timeout_s: float) -> None:
        await asyncio.wait_for(self._connected_event.wait(), timeout_s)

    async def _open(self) -> None:
        self._task = asyncio.get_running_loop().create_task(self._run(), name=f"tcp {self.spec}")

    async def _run(self) -> None:
        backoff = 0.5
        first = True
        while not self._closed:
            try:
                reader, writer = await asyncio.open_connection(self.spec.host, self.spec.port)
            except OSError as exc:
                self._error(exc)
                await asyncio.sleep(backoff)
                backoff = min(self.max_backoff_s, backoff * 2)
                continue
            if not first:
                self.stats.reconnects += 1
            first = False
            backoff = 0.5
            self._writer = writer
            self._connected_event.set()
            try:
                while True:
                    chunk = await reader.read(65536)
                    if not chunk:
                        break
                    self._deliver(chunk, None)
            except (OSError, asyncio.IncompleteReadError) as exc:
                self._error(exc)
            finally:
                self._writer = None
                self._connected_event.clear()
                writer.close()
            if not self._closed:
                log.warning("%s: connection lost, reconnecting", self.spec)
                await asyncio.sleep(0.1)

    def send(self, data: bytes, peer: Peer | None = None) -> bool:
        w = self._writer
        if w is None or w.is_closing() or w.transport.get_write_buffer_size() > self.max_buffer_bytes:
            self.stats.tx_dropped += 1
            return False
        w.write(data)
        self.stats.tx_packets += 1
        self.stats.tx_bytes += len(data)
        return True

    async def _close_io(self) -> None:
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except (asyncio.CancelledError, Exception):
                pass
        if self._writer is not None:
            self._writer.close()
            self._writer = None


class SerialTransport(Transport):
    """A serial device in raw mode through termios and the event loop's reader (no thread, no pyserial).

    On a read/write error (device unplugged) it closes the device and tries to reopen it every second.
    """

    def __init__(self, spec: ConnectionSpec, *, max_buffer_bytes: int = 64 * 1024, **kw: Any) -> None:
        super().__init__(spec, **kw)
        self.max_buffer_bytes = max_buffer_bytes
        self._fd: int | None = None
        self._out = bytearray()
        self._reopen: asyncio.TimerHandle | None = None

    async def _open(self) -> None:
        self._open_device(raise_errors=True)

    def _open_device(self, raise_errors: bool) -> None:
        import termios
        import tty

        self._reopen = None
        if self._closed:
            return
        try:
            fd = os.open(self.spec.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as exc:
            if raise_errors:
                raise OSError(exc.errno, f"{self.spec}: cannot open {self.spec.device}: {exc.strerror}") from exc
            self._error(exc)
            self._schedule_reopen()
            return
        try:
            tty.setraw(fd)
            attrs = termios.tcgetattr(fd)
            speed = _BAUDS[self.spec.baud]
            attrs[4] = attrs[5] = speed
            attrs[2] |= termios.CLOCAL | termios.CREAD
            if hasattr(termios, "CRTSCTS"):
                attrs[2] &= ~termios.CRTSCTS
            termios.tcsetattr(fd, termios.TCSANOW, attrs)
        except (OSError, termios.error) as exc:
            os.close(fd)
            if raise_errors:
                raise OSError(errno.EINVAL, f"{self.spec}: cannot configure {self.spec.device}: {exc}") from exc
            self._error(exc)
            self._schedule_reopen()
            return
        self._fd = fd
        asyncio.get_running_loop().add_reader(fd, self._on_readable)

    def _schedule_reopen(self) -> None:
        if not self._closed and self._reopen is None:
            self._reopen = asyncio.get_running_loop().call_later(1.0, self._open_device, False)

    def _drop_device(self, exc: BaseException) -> None:
        self._error(exc)
        loop = asyncio.get_running_loop()
        if self._fd is not None:
            loop.remove_reader(self._fd)
            loop.remove_writer(self._fd)
            try:
                os.close(self._fd)
            except OSError:
                pass
            self._fd = None
        self._out.clear()
        self.stats.reconnects += 1
        self._schedule_reopen()

    def _on_readable(self) -> None:
        if self._fd is None:
            return
        try:
            data = os.read(self._fd, 65536)
        except BlockingIOError:
            return
        except OSError as exc:
            self._drop_device(exc)
            return
        if data:
            self._deliver(data, None)

    def _on_writable(self) -> None:
        if self._fd is None:
            return
        try:
            n = os.write(self._fd, self._out)
        except BlockingIOError:
            return
        except OSError as exc:
            self._drop_device(exc)
            return
        del self._out[:n]
        if not self._out:
            asyncio.get_running_loop().remove_writer(self._fd)

    def send(self, data: bytes, peer: Peer | None = None) -> bool:
        if self._fd is None or len(self._out) + len(data) > self.max_buffer_bytes:
            self.stats.tx_dropped += 1
            return False
        self.stats.tx_packets += 1
        self.stats.tx_bytes += len(data)
        if self._out:
            self._out += data
            return True
        try:
            n = os.write(self._fd, data)
        except BlockingIOError:
            n = 0
        except OSError as exc:
            self._drop_device(exc)
            return False
        if n < len(data):
            self._out += data[n:]
            asyncio.get_running_loop().add_writer(self._fd, self._on_writable)
        return True

    async def _close_io(self) -> None:
        if self._reopen is not None:
            self._reopen.cancel()
            self._reopen = None
        if self._fd is not None:
            loop = asyncio.get_running_loop()
            loop.remove_reader(self._fd)
            loop.remove_writer(self._fd)
            os.close(self._fd)
            self._fd = None


_CLASSES: dict[str, type[Transport]] = {
    "udpin": UdpInTransport,
    "udpout": UdpOutTransport,
    "tcp": TcpTransport,
    "serial": SerialTransport,
}


async def open_transport(spec: str | ConnectionSpec, **kw: Any) -> Transport:
    """Open a transport from a connection string (or parsed spec).

    Raises :class:`ConnectionStringError` for a bad string and ``OSError`` (message naming the
    string) when the socket/device cannot be opened. Extra keyword arguments go to the class
    (``clock``, ``queue_size``, ``peer_timeout_s`` ...).
    """
    if isinstance(spec, str):
        spec = parse_connection_string(spec)
    transport = _CLASSES[spec.kind](spec, **kw)
    await transport._open()
    return transport
