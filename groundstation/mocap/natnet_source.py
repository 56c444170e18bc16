"""OptiTrack NatNet client: asyncio sockets, the ``natnet`` package's packet parser.

Why not ``natnet.NatNetClient`` itself (natnet 0.3.0)? Its ``connect()`` blocks (sleep loop up to
its timeout), it runs two threads, prints warnings, and an exception while parsing one packet
(a truncated or unexpected packet) ends its receive thread silently: the stream just stops. The
protocol part a client needs is small (a 6-byte ``NAT_CONNECT`` "Ping", keep-alives, two message
ids), so this module speaks it on asyncio datagram endpoints and hands every packet to the
package's well-tested parsers (``natnet.ServerInfo``, ``natnet.DataFrame``,
``natnet.DataDescriptions``). A bad packet is counted and skipped; the stream goes on.

Unicast (Motive "Transmission Type: Unicast"): frames arrive on the socket that sent the connect
request; keep-alives go out every ``keepalive_s``. Multicast: frames arrive on ``data_port`` of the
multicast group, joined on ``local_address``.

Timestamps (:class:`MocapTimestamps`): ``RECEIVE`` (default) gives ``t_s`` = local receive time
minus the server-reported latency (``stamp_transmit - stamp_camera_mid_exposure``, NatNet >= 3, in
ticks of the server's high-resolution clock), mapped through the frame's own timestamp
(:class:`CaptureClock`) so that a frame that waited in the socket buffer (the ground station busy)
is stamped when it was captured, not when it was read; ``SERVER`` gives the frame's own timestamp
[s] (Motive's clock, or simulation time from ``sitl/natnet_server.py``).

The ``natnet`` package is optional (``pip install "groundstation[mocap]"``): it is imported when
a source connects (or a packet is parsed), never when this module is imported; without it
``connect`` raises :class:`~groundstation.mocap.types.MocapPackageMissing` saying how to install it.
:class:`NatNetConfig` and :class:`MocapTimestamps` live in :mod:`groundstation.mocap.config`.
"""

from __future__ import annotations

import asyncio
import functools
import logging
import math
import socket
import struct
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .config import MocapTimestamps, NatNetConfig
from .transform import MocapFrameConfig, MocapTransform, RigidBodyConfig
from .types import BodyPose, MocapConnectError, MocapFrame, QueuedSource, require_package

if TYPE_CHECKING:
    from natnet import DataDescriptions, DataFrame, Version

log = logging.getLogger("groundstation.mocap")

NAT_CONNECT = 0
NAT_SERVERINFO = 1
NAT_REQUEST = 2
NAT_RESPONSE = 3
NAT_REQUEST_MODELDEF = 4
NAT_MODELDEF = 5
NAT_FRAMEOFDATA = 7
NAT_KEEPALIVE = 10


@functools.cache
def _natnet() -> Any:
    """The ``natnet`` package (its packet parsers), imported on first use; raises
    :class:`~groundstation.mocap.types.MocapPackageMissing` if it is not installed."""
    natnet = require_package("natnet", "NatNet")
    require_package("natnet.packet_buffer", "NatNet")
    return natnet


@functools.cache
def _bounded_buffer_class() -> Any:
    """natnet's ``PacketBuffer`` that refuses to read past the packet's end.

    The package's own reads a string past the end as "" (and moves on), and builds a struct
    format of ``count`` letters for a float array: a hostile count (2**32 - 1 names, or floats)
    would keep the loop busy for minutes. Here both raise at once, so every parse ends within the
    packet's length."""
    base = _natnet().packet_buffer.PacketBuffer

    class BoundedPacketBuffer(base):  # type: ignore[misc, valid-type]  # natnet has no type stubs
        def _left(self) -> int:
            return int(len(self.data) - self.pointer)

        def read_string(self, max_length: int | None = None, static_length: bool = False) -> str:
            if self._left() <= 0:
                raise ValueError("string past the end of the packet")
            return str(super().read_string(max_length, static_length))

        def read_float32_array(self, count: int) -> tuple[float, ...]:
            if not 0 <= 4 * count <= self._left():
                raise ValueError(f"{count} floats past the end of the packet")
            return tuple(super().read_float32_array(count))

    return BoundedPacketBuffer


def _packet_buffer(data: bytes, pointer: int = 0) -> Any:
    buf = _bounded_buffer_class()(data)
    buf.pointer = pointer
    return buf


def request_packet(message_id: int, text: str = "") -> bytes:
    """A NatNet request: uint16 id, uint16 size, NUL-terminated text (``"Ping"`` for NAT_CONNECT)."""
    if message_id == NAT_CONNECT:
        text = "Ping"
    payload = text.encode("utf-8") + b"\0"
    return struct.pack("<HH", message_id, len(payload)) + payload


@dataclass(frozen=True)
class ServerDetails:
    """NAT_SERVERINFO as parsed: natnet's ServerInfo plus the NatNet 3+ connection block when present."""

    application_name: str
    server_version: Version
    nat_net_version: Version
    clock_frequency_hz: int | None
    data_port: int | None
    multicast: bool | None


def parse_server_info(payload: bytes) -> ServerDetails:
    """Parse a NAT_SERVERINFO payload (needs the ``natnet`` package)."""
    info = _natnet().ServerInfo.read_from_buffer(_packet_buffer(payload), None)
    freq = port = mc = None
    if len(payload) >= 264 + 8 + 2 + 1:
        freq, port, mc_byte = struct.unpack_from("<QHB", payload, 264)
        mc = bool(mc_byte)
    return ServerDetails(
        info.application_name, info.server_version, info.nat_net_protocol_version, freq or None, port, mc
    )


_U32 = struct.Struct("<I")
_U32_PAIR = struct.Struct("<II")
_RIGID_BODY = struct.Struct("<I7ffH")  # NatNet >= 3.0: id, pos, rot (x y z w), marker error, params
_SUFFIX = struct.Struct("<IIdQQQH")  # NatNet >= 3.0: timecode, sub, timestamp, 3 hi-res stamps, params
_LABELED_MARKER_SIZE = 26  # NatNet >= 3.0: id, pos, size, params, residual
_ASSET_MARKER_SIZE = 26  # id, pos, size, params, residual


@dataclass(frozen=True)
class DirectFrame:
    """What the flight uses of a NAT_FRAMEOFDATA (:func:`parse_frame_direct`)."""

    frame_number: int
    rigid_bodies: tuple[tuple[int, float, float, float, float, float, float, float, bool], ...]
    timestamp: float
    stamp_camera_mid_exposure: int
    stamp_transmit: int


def _skip(data: bytes, p: int, size: int) -> int:
    p += size
    if size < 0 or p > len(data):
        raise ValueError("section past the end of the packet")
    return p


def _skip_channels(data: bytes, p: int) -> int:
    """One force plate or device: id, channel count, per channel a count and the floats."""
    _id, channels = _U32_PAIR.unpack_from(data, p)
    p += 8
    for _ in range(channels):  # each turn reads 4 bytes at least: bounded by the packet's length
        (n,) = _U32.unpack_from(data, p)
        p = _skip(data, p + 4, 4 * n)
    return p


def parse_frame_direct(data: bytes, version: tuple[int, int]) -> DirectFrame:
    """A NAT_FRAMEOFDATA packet (message header included) of NatNet >= 3.0, parsed with ``struct``.

    The layout natnet's ``DataFrame`` parser reads (natnet 0.3.0), for the fields the flight uses:
    the frame number, the rigid bodies and the suffix; the other sections are stepped over with
    the same bounds. Raises (``struct.error``, ``ValueError``, ``UnicodeDecodeError``) for the
    packets that parser refuses: a read past the end, a marker-set name that is no UTF-8. Every
    loop advances by a few bytes at least, so a hostile count ends the parse within the packet.
    """
    if version < (3, 0):
        raise ValueError(f"direct parser: NatNet {version} < 3.0")
    sized = version >= (4, 1)  # each section's count is followed by its size in bytes
    head = 8 if sized else 4
    (frame_number,) = _U32.unpack_from(data, 4)
    p = 8
    # marker sets: name, count, positions
    (count,) = _U32.unpack_from(data, p)
    p += head
    for _ in range(count):
        end = data.index(b"\0", p)  # ValueError: no terminator, the name runs past the end
        data[p:end].decode("utf-8")
        (n,) = _U32.unpack_from(data, end + 1)
        p = _skip(data, end + 5, 12 * n)
    # unlabeled markers
    (count,) = _U32.unpack_from(data, p)
    p = _skip(data, p + head, 12 * count)
    # rigid bodies
    (count,) = _U32.unpack_from(data, p)
    p += head
    end = _skip(data, p, _RIGID_BODY.size * count)
    bodies = []
    for id_num, x, y, z, qx, qy, qz, qw, _error, param in _RIGID_BODY.iter_unpack(data[p:end]):
        bodies.append((id_num, x, y, z, qx, qy, qz, qw, bool(param & 0x01)))
    p = end
    # skeletons: id, rigid bodies
    (count,) = _U32.unpack_from(data, p)
    p += head
    for _ in range(count):
        _id, n = _U32_PAIR.unpack_from(data, p)
        p = _skip(data, p + 8, _RIGID_BODY.size * n)
    if sized:  # assets (4.1): id, rigid bodies, markers
        (count,) = _U32.unpack_from(data, p)
        p += head
        for _ in range(count):
            _id, n = _U32_PAIR.unpack_from(data, p)
            p = _skip(data, p + 8, _RIGID_BODY.size * n)
            (n,) = _U32.unpack_from(data, p)
            p = _skip(data, p + 4, _ASSET_MARKER_SIZE * n)
    # labeled markers
    (count,) = _U32.unpack_from(data, p)
    p = _skip(data, p + head, _LABELED_MARKER_SIZE * count)
    for _section in ("force plates", "devices"):
        (count,) = _U32.unpack_from(data, p)
        p += head
        for _ in range(count):
            p = _skip_channels(data, p)
    _tc, _sub, timestamp, stamp_mid, _stamp_rx, stamp_tx, _param = _SUFFIX.unpack_from(data, p)
    return DirectFrame(frame_number, tuple(bodies), timestamp, stamp_mid, stamp_tx)


class CaptureClock:
    """A server's frame timestamps [s] mapped onto the local clock [s], queueing excluded.

    Each frame gives one estimate of the offset ``local capture time - server timestamp`` from
    its receive time; a frame that waited (in the socket buffer, in a busy loop) gives a larger
    one. The smallest estimate of the last one or two windows of ``window_s`` is the offset (it
    follows a slow drift of the two clocks), so a late frame gets the capture time it had, and its
    age includes the wait. A server clock that jumps back (Motive restarted) shows as every frame
    more than ``jump_s`` "late": after ``jump_frames`` such frames in a row the map starts over.
    """

    def __init__(self, window_s: float = 5.0, jump_s: float = 1.0, jump_frames: int = 30) -> None:
        self.window_s = window_s
        self.jump_s = jump_s
        self.jump_frames = jump_frames
        self._window_start = -math.inf
        self._previous_min = math.inf
        self._current_min = math.inf
        self._late_in_a_row = 0

    def local_time(self, server_s: float, received_capture_s: float) -> float:
        """The local capture time of a frame stamped ``server_s`` by the server, whose capture
        time estimated from its reception is ``received_capture_s``."""
        if received_capture_s - self._window_start > self.window_s:
            self._window_start = received_capture_s
            self._previous_min, self._current_min = self._current_min, math.inf
        offset = received_capture_s - server_s
        best = min(self._previous_min, self._current_min)
        self._late_in_a_row = self._late_in_a_row + 1 if offset - best > self.jump_s else 0
        if self._late_in_a_row >= self.jump_frames:  # not a wait: the server's clock jumped
            self._previous_min, self._late_in_a_row = math.inf, 0
            self._current_min = offset
        self._current_min = min(self._current_min, offset)
        return server_s + min(self._previous_min, self._current_min)


class _Proto(asyncio.DatagramProtocol):
    def __init__(self, owner: NatNetSource) -> None:
        self.owner = owner

    def datagram_received(self, data: bytes, addr: tuple[Any, ...]) -> None:
        self.owner._on_packet(data)

    def error_received(self, exc: Exception) -> None:
        log.debug("NatNet socket error (server not listening yet?): %s", exc)


class NatNetSource(QueuedSource):
    """A :class:`~groundstation.mocap.types.MocapSource` reading OptiTrack NatNet (2.x-4.1).

    Use ``source = await NatNetSource.connect(config, frame, bodies)``; ``await source.close()``.

    Args:
        config: server and sockets.
        frame: the mocap -> ENU mapping (config or a ready :class:`MocapTransform`).
        bodies: the rigid bodies to report, id -> name (others are ignored and listed in
            ``stats.unknown_ids``).
        clock: monotonic clock for ``RECEIVE`` timestamps.
    """

    def __init__(
        self,
        config: NatNetConfig,
        frame: MocapFrameConfig | MocapTransform,
        bodies: Sequence[RigidBodyConfig],
        *,
        clock: Callable[[], float] = time.monotonic,
        on_frame: Callable[[MocapFrame], None] | None = None,
        queue_size: int = 8,
    ) -> None:
        super().__init__(queue_size=queue_size, on_frame=on_frame)
        self.config = config
        self.transform = frame if isinstance(frame, MocapTransform) else MocapTransform.from_config(frame)
        self.bodies = {b.id: b for b in bodies}
        if len(self.bodies) != len(bodies) or len({b.name for b in bodies}) != len(bodies):
            raise ValueError("bodies: rigid-body ids and names must be unique")
        self.clock = clock
        self.server: ServerDetails | None = None
        self.model_names: dict[int, str] = {}
        self._server_event = asyncio.Event()
        self._cmd: asyncio.DatagramTransport | None = None
        self._data: asyncio.DatagramTransport | None = None
        self._keepalive: asyncio.Task[None] | None = None
        self._frame_sock: socket.socket | None = None
        self.capture_clock = CaptureClock()

    def frames_waiting(self) -> bool:
        """Whether another datagram is already waiting in the frame socket (read on the event
        loop's next turn): the frame just delivered is not the newest."""
        sock = self._frame_sock
        if sock is None or self._closed:
            return False
        try:
            return bool(sock.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT))
        except (BlockingIOError, InterruptedError):
            return False
        except OSError:  # an ICMP error queued on the socket: the transport reports it
            return False

    @classmethod
    async def connect(
        cls,
        config: NatNetConfig,
        frame: MocapFrameConfig | MocapTransform,
        bodies: Sequence[RigidBodyConfig],
        **kw: Any,
    ) -> NatNetSource:
        """Open the sockets, ask the server for its info (retrying), start keep-alives.

        Raises :class:`MocapConnectError` naming the server if it does not answer in time, and
        its subclass :class:`~groundstation.mocap.types.MocapPackageMissing` (saying
        ``pip install "groundstation[mocap]"``) if the ``natnet`` package is not installed.
        """
        return await super().connect(config, frame, bodies, **kw)

    @property
    def protocol_version(self) -> Version | None:
        return None if self.server is None else self.server.nat_net_version

    async def _connect(self) -> None:
        _natnet()  # MocapPackageMissing (pip install "groundstation[mocap]") before any socket is opened
        loop = asyncio.get_running_loop()
        c = self.config
        bind = c.local_address if not c.multicast else "0.0.0.0"
        cmd_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        try:
            cmd_sock.bind((bind, 0))
            cmd_sock.setblocking(False)
            self._cmd, _ = await loop.create_datagram_endpoint(lambda: _Proto(self), sock=cmd_sock)
        except BaseException:
            cmd_sock.close()
            raise
        self._frame_sock = cmd_sock  # unicast: frames come back to the socket that asked
        if c.multicast:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind(("", c.data_port))
            iface = "0.0.0.0" if c.local_address in ("", "0.0.0.0") else c.local_address
            sock.setsockopt(
                socket.IPPROTO_IP,
                socket.IP_ADD_MEMBERSHIP,
                socket.inet_aton(c.multicast_address) + socket.inet_aton(iface),
            )
            sock.setblocking(False)
            self._data, _ = await loop.create_datagram_endpoint(lambda: _Proto(self), sock=sock)
            self._frame_sock = sock
        deadline = loop.time() + c.connect_timeout_s
        while self.server is None:
            self._send(NAT_CONNECT)
            remaining = deadline - loop.time()
            if remaining <= 0:
                raise MocapConnectError(
                    f"NatNet server {c.server_address}:{c.command_port} did not answer NAT_CONNECT within "
                    f"{c.connect_timeout_s:g} s (is Motive streaming, on this address/port, "
                    f"{'multicast' if c.multicast else 'unicast'} as configured?)"
                )
            try:
                await asyncio.wait_for(self._server_event.wait(), min(0.5, remaining))
            except TimeoutError:
                pass
        s = self.server
        log.info(
            "NatNet: %s %s, NatNet %s at %s:%d",
            s.application_name,
            s.server_version,
            s.nat_net_version,
            c.server_address,
            c.command_port,
        )
        if s.multicast is not None and s.multicast != c.multicast:
            log.warning(
                "NatNet: server streams %s but config says %s",
                "multicast" if s.multicast else "unicast",
                "multicast" if c.multicast else "unicast",
            )
        if c.request_model_definitions:
            self._send(NAT_REQUEST_MODELDEF)
        self._keepalive = loop.create_task(self._keepalive_loop(), name="natnet keepalive")

    def _send(self, message_id: int, text: str = "") -> None:
        if self._cmd is not None:
            self._cmd.sendto(request_packet(message_id, text), (self.config.server_address, self.config.command_port))

    async def _keepalive_loop(self) -> None:
        while True:
            await asyncio.sleep(self.config.keepalive_s)
            if not self.config.multicast:
                self._send(NAT_KEEPALIVE)

    async def _stop(self) -> None:
        if self._keepalive is not None:
            self._keepalive.cancel()
            try:
                await self._keepalive
            except asyncio.CancelledError:
                pass
        for t in (self._cmd, self._data):
            if t is not None:
                t.close()
        self._cmd = self._data = None
        self._frame_sock = None

    # -- packets -----------------------------------------------------------------------------

    def _on_packet(self, data: bytes) -> None:
        t_rx = self.clock()
        if len(data) < 4:
            self.stats.bad_packets += 1
            return
        message_id, _size = struct.unpack_from("<HH", data, 0)
        payload = data[4:]
        try:
            if message_id == NAT_SERVERINFO:
                if self.server is not None:  # the server answered already: a stray or forged packet
                    return
                self.server = parse_server_info(payload)
                self._server_event.set()
            elif message_id == NAT_FRAMEOFDATA:
                if self.server is None:
                    return  # cannot parse without the protocol version
                version = self.server.nat_net_version
                if (version.major, version.minor) >= (3, 0):  # the direct parser (NatNet 3.0-4.x)
                    self._publish(self._convert_direct(parse_frame_direct(data, (version.major, version.minor)), t_rx))
                    return
                frame = _natnet().DataFrame.read_from_buffer(_packet_buffer(data, 4), version)
                self._publish(self._convert(frame, t_rx))
            elif message_id == NAT_MODELDEF and self.server is not None:
                desc = _natnet().DataDescriptions.read_from_buffer(_packet_buffer(data, 4), self.server.nat_net_version)
                self._on_model_definitions(desc)
        except Exception as exc:  # a bad packet must not stop the stream
            self.stats.bad_packets += 1
            log.debug("NatNet: skipped packet id %d (%d bytes): %s", message_id, len(data), exc)

    def _on_model_definitions(self, desc: DataDescriptions) -> None:
        self.model_names = {rb.id_num: rb.name for rb in desc.rigid_bodies}
        for b in self.bodies.values():
            if b.id not in self.model_names:
                log.warning(
                    "NatNet: configured rigid body id %d (%s) is not among the server's bodies %s",
                    b.id,
                    b.name,
                    self.model_names,
                )
            else:
                log.info("NatNet: rigid body id %d %r -> %s", b.id, self.model_names[b.id], b.name)

    def _frame_time(self, frame: DataFrame, t_rx: float) -> float:
        sfx = frame.suffix
        if self.config.timestamps == MocapTimestamps.SERVER:
            return float(sfx.timestamp)
        freq = self.server.clock_frequency_hz if self.server is not None else None
        t_capture = t_rx
        if freq and sfx.stamp_transmit is not None and sfx.stamp_camera_mid_exposure is not None:
            latency: float = (sfx.stamp_transmit - sfx.stamp_camera_mid_exposure) / freq  # [s]
            if 0.0 <= latency < 1.0:
                t_capture = t_rx - latency
        server_s = getattr(sfx, "timestamp", None)
        if isinstance(server_s, (int, float)) and math.isfinite(server_s):
            return self.capture_clock.local_time(float(server_s), t_capture)
        return t_capture

    def _convert_direct(self, frame: DirectFrame, t_rx: float) -> MocapFrame:
        """:meth:`_convert` of a :func:`parse_frame_direct` frame (the same checks and results)."""
        bodies: dict[str, BodyPose] = {}
        untracked: list[str] = []
        isfinite = math.isfinite
        for id_num, x, y, z, qx, qy, qz, qw, valid in frame.rigid_bodies:
            cfg = self.bodies.get(id_num)
            if cfg is None:
                if len(self.stats.unknown_ids) < 64:  # bounded: a hostile stream may name millions
                    self.stats.unknown_ids.add(id_num)
                continue
            ok = (
                valid
                and isfinite(x)
                and isfinite(y)
                and isfinite(z)
                and isfinite(qx)
                and isfinite(qy)
                and isfinite(qz)
                and isfinite(qw)
                and math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz) > 0.5
            )
            if not ok:
                untracked.append(cfg.name)
                continue
            bodies[cfg.name] = self.transform.pose_f(x, y, z, qw, qx, qy, qz, math.radians(cfg.yaw_offset_deg))
        return MocapFrame(
            t_s=self._stamp(frame.timestamp, frame.stamp_camera_mid_exposure, frame.stamp_transmit, t_rx),
            bodies=bodies,
            frame_number=frame.frame_number,
            untracked=tuple(untracked),
        )

    def _stamp(self, timestamp: Any, stamp_mid: int | None, stamp_transmit: int | None, t_rx: float) -> float:
        """:meth:`_frame_time` from the suffix's fields."""
        if self.config.timestamps == MocapTimestamps.SERVER:
            return float(timestamp)
        freq = self.server.clock_frequency_hz if self.server is not None else None
        t_capture = t_rx
        if freq and stamp_transmit is not None and stamp_mid is not None:
            latency: float = (stamp_transmit - stamp_mid) / freq  # [s]
            if 0.0 <= latency < 1.0:
                t_capture = t_rx - latency
        if isinstance(timestamp, (int, float)) and math.isfinite(timestamp):
            return self.capture_clock.local_time(float(timestamp), t_capture)
        return t_capture

    def _convert(self, frame: DataFrame, t_rx: float) -> MocapFrame:
        bodies: dict[str, BodyPose] = {}
        untracked: list[str] = []
        for rb in frame.rigid_bodies:
            cfg = self.bodies.get(rb.id_num)
            if cfg is None:
                if len(self.stats.unknown_ids) < 64:  # bounded: a hostile stream may name millions
                    self.stats.unknown_ids.add(rb.id_num)
                continue
            pos = np.array(rb.pos, dtype=float)
            qx, qy, qz, qw = rb.rot  # NatNet order: x, y, z, w
            q = np.array([qw, qx, qy, qz], dtype=float)
            ok = (
                rb.tracking_valid is not False
                and np.all(np.isfinite(pos))
                and np.all(np.isfinite(q))
                and np.linalg.norm(q) > 0.5
            )
            if not ok:
                untracked.append(cfg.name)
                continue
            bodies[cfg.name] = self.transform.pose(pos, q, math.radians(cfg.yaw_offset_deg))
        return MocapFrame(
            t_s=self._frame_time(frame, t_rx),
            bodies=bodies,
            frame_number=frame.prefix.frame_number,
            untracked=tuple(untracked),
        )


__all__ = [
    "NAT_CONNECT",
    "NAT_FRAMEOFDATA",
    "NAT_KEEPALIVE",
    "NAT_MODELDEF",
    "NAT_REQUEST",
    "NAT_REQUEST_MODELDEF",
    "NAT_RESPONSE",
    "NAT_SERVERINFO",
    "MocapConnectError",
    "MocapTimestamps",
    "NatNetConfig",
    "NatNetSource",
    "ServerDetails",
    "parse_frame_direct",
    "parse_server_info",
    "request_packet",
]
