"""A small OptiTrack-NatNet-compatible server for simulation and tests (asyncio, numpy only).

Enough of the protocol for NatNet clients (the ``natnet`` package, our
``groundstation.mocap.NatNetSource``, the OptiTrack SDK samples):

* command socket (``command_port``): ``NAT_CONNECT`` ("Ping") -> ``NAT_SERVERINFO`` (application
  name, versions, and the NatNet 3+ connection block: clock frequency, data port, multicast);
  ``NAT_KEEPALIVE``; ``NAT_REQUEST_MODELDEF`` -> rigid-body descriptions; ``NAT_REQUEST`` (text
  commands) -> ``NAT_RESPONSE`` 0; ``NAT_REQUEST_FRAMEOFDATA`` -> the latest frame;
  ``NAT_DISCONNECT``; anything else -> ``NAT_UNRECOGNIZED_REQUEST``.
* data: ``NAT_FRAMEOFDATA`` with rigid bodies (id, position, quaternion x y z w, mean error,
  tracking-valid flag) and empty marker/skeleton/... sections, in the layout of NatNet 3.0-4.1
  (``protocol_version``), sent from the data socket to every connected unicast client (to the
  address its connect request came from, as Motive does) and, optionally, to a multicast group.

Poses are published in our ENU world and streamed in the mocap convention: y-up by default
(``up_axis="y"``) with ``east_axis`` the mocap axis along our east, so a client must apply the
inverse rotation (``optitrack_yup`` with the same ``east_axis``). The conversion here is written
independently of ``groundstation.mocap`` on purpose, so tests exercise the client's.

Timing: ``publish(t_s, bodies)``; with ``rate_hz=None`` every publish is sent (after
``latency_s``); with ``rate_hz`` the cameras "expose" at that rate and see the latest published
poses (zero-order hold; capture time = its ``t_s`` + time since it was published). The frame
timestamp is ``t_s`` (the publisher's timeline, e.g. simulation time); the high-resolution stamps
say exposure = ``t_s`` and transmit = ``t_s + latency_s`` (+ time the sample waited), in ticks of
``CLOCK_FREQUENCY_HZ``, so clients can subtract the latency.
"""

from __future__ import annotations

import asyncio
import logging
import math
import socket
import struct
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .validation import number_arg

log = logging.getLogger("sitl.natnet")

NAT_CONNECT = 0
NAT_SERVERINFO = 1
NAT_REQUEST = 2
NAT_RESPONSE = 3
NAT_REQUEST_MODELDEF = 4
NAT_MODELDEF = 5
NAT_REQUEST_FRAMEOFDATA = 6
NAT_FRAMEOFDATA = 7
NAT_MESSAGESTRING = 8
NAT_DISCONNECT = 9
NAT_KEEPALIVE = 10
NAT_UNRECOGNIZED_REQUEST = 100

CLOCK_FREQUENCY_HZ = 10_000_000
"""Ticks per second of the high-resolution stamps (Windows' QueryPerformanceCounter rate)."""

_AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}

Pose = tuple[np.ndarray, np.ndarray]
"""(position [m; ENU], quaternion (w, x, y, z) body FLU -> ENU)."""


def enu_to_mocap_matrix(up_axis: str, east_axis: str) -> np.ndarray:
    """``A`` with ``p_mocap = A @ p_enu``: columns are the mocap coordinates of our E, N, U axes."""
    up = np.array(_AXES["+" + up_axis.lstrip("+")], dtype=float)
    east = np.array(_AXES[east_axis], dtype=float)
    if abs(float(up @ east)) > 0.5:
        raise ValueError(f"east_axis {east_axis} is the up axis {up_axis}")
    north = np.cross(up, east)
    return np.column_stack([east, north, up])


Matrix3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]
"""A 3 x 3 matrix as rows of plain floats (the frame encoder's arithmetic, ~10x cheaper than
numpy on 3 x 3 arrays)."""


def _matrix_from_quat(w: float, x: float, y: float, z: float) -> Matrix3:
    """Rotation matrix of the quaternion (w, x, y, z) [1] (normalised here)."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return (
        (w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z),
    )


def _mat_mul(a: Matrix3, b: Matrix3) -> Matrix3:
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = b
    return (
        (a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21, a00 * b02 + a01 * b12 + a02 * b22),
        (a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21, a10 * b02 + a11 * b12 + a12 * b22),
        (a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21, a20 * b02 + a21 * b12 + a22 * b22),
    )


def _transpose(a: Matrix3) -> Matrix3:
    return ((a[0][0], a[1][0], a[2][0]), (a[0][1], a[1][1], a[2][1]), (a[0][2], a[1][2], a[2][2]))


def _quat_xyzw_from_matrix(m: Matrix3) -> tuple[float, float, float, float]:
    # Largest-component method, written out independently of groundstation.link.quat.
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m
    candidates = (m00 + m11 + m22, m00, m11, m22)
    k = candidates.index(max(candidates))  # the first largest, as numpy's argmax
    if k == 0:
        w = 0.5 * math.sqrt(max(0.0, 1 + m00 + m11 + m22))
        x, y, z = (m21 - m12) / (4 * w), (m02 - m20) / (4 * w), (m10 - m01) / (4 * w)
    elif k == 1:
        x = 0.5 * math.sqrt(max(0.0, 1 + m00 - m11 - m22))
        w, y, z = (m21 - m12) / (4 * x), (m01 + m10) / (4 * x), (m02 + m20) / (4 * x)
    elif k == 2:
        y = 0.5 * math.sqrt(max(0.0, 1 - m00 + m11 - m22))
        w, x, z = (m02 - m20) / (4 * y), (m01 + m10) / (4 * y), (m12 + m21) / (4 * y)
    else:
        z = 0.5 * math.sqrt(max(0.0, 1 - m00 - m11 + m22))
        w, x, y = (m10 - m01) / (4 * z), (m02 + m20) / (4 * z), (m12 + m21) / (4 * z)
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    return float(x), float(y), float(z), float(w)


def _small_rotation(rx: float, ry: float, rz: float) -> Matrix3:
    """Rotation matrix of the rotation vector (rx, ry, rz) [rad] (Rodrigues)."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    kx, ky, kz = rx / angle, ry / angle, rz / angle
    k: Matrix3 = ((0.0, -kz, ky), (kz, 0.0, -kx), (-ky, kx, 0.0))
    k2 = _mat_mul(k, k)
    s, c = math.sin(angle), 1 - math.cos(angle)
    return (
        (1.0 + s * k[0][0] + c * k2[0][0], s * k[0][1] + c * k2[0][1], s * k[0][2] + c * k2[0][2]),
        (s * k[1][0] + c * k2[1][0], 1.0 + s * k[1][1] + c * k2[1][1], s * k[1][2] + c * k2[1][2]),
        (s * k[2][0] + c * k2[2][0], s * k[2][1] + c * k2[2][1], 1.0 + s * k[2][2] + c * k2[2][2]),
    )


@dataclass(frozen=True)
class _Sample:
    t_s: float
    bodies: dict[int, Pose | None]
    published_at: float  # server clock


def _section(version: tuple[int, int], count: int, body: bytes) -> bytes:
    if version >= (4, 1):
        return struct.pack("<II", count, len(body)) + body
    return struct.pack("<I", count) + body


def encode_frame(
    version: tuple[int, int],
    frame_number: int,
    rigid_bodies: list[tuple[int, tuple[float, float, float], tuple[float, float, float, float], bool]],
    timestamp_s: float,
    stamps: tuple[int, int, int],
) -> bytes:
    """A complete NAT_FRAMEOFDATA packet (header included) for protocol ``version`` (major, minor)."""
    v = version
    out = struct.pack("<I", frame_number)
    out += _section(v, 0, b"")  # marker sets
    out += _section(v, 0, b"")  # unlabeled ("other") markers
    rb = b""
    for body_id, pos, q_xyzw, valid in rigid_bodies:
        rb += struct.pack("<I3f4f", body_id, *pos, *q_xyzw)
        if v < (3, 0):
            rb += struct.pack("<I", 0)  # no per-body markers
        if v >= (2, 0):
            rb += struct.pack("<f", 0.0005 if valid else 0.0)  # mean marker error [m]
        if v >= (2, 6):
            rb += struct.pack("<h", 1 if valid else 0)
    out += _section(v, len(rigid_bodies), rb)
    if v >= (2, 1):
        out += _section(v, 0, b"")  # skeletons
    if v >= (4, 1):
        out += _section(v, 0, b"")  # assets
    if v >= (2, 3):
        out += _section(v, 0, b"")  # labeled markers
    if v >= (2, 9):
        out += _section(v, 0, b"")  # force plates
    if v >= (2, 11):
        out += _section(v, 0, b"")  # devices
    out += struct.pack("<II", 0, 0)  # timecode, subframe
    out += struct.pack("<d", timestamp_s) if v >= (2, 7) else struct.pack("<f", timestamp_s)
    if v >= (3, 0):
        out += struct.pack("<QQQ", *stamps)
    if v >= (4, 1):
        sec = int(max(0.0, timestamp_s))
        out += struct.pack("<II", sec, int((max(0.0, timestamp_s) - sec) * 2**32) & 0xFFFFFFFF)
    out += struct.pack("<h", 0)  # frame params
    out += struct.pack("<i", 0)  # end of data
    return struct.pack("<HH", NAT_FRAMEOFDATA, len(out)) + out


class _CommandProtocol(asyncio.DatagramProtocol):
    def __init__(self, server: NatNetServer) -> None:
        self.server = server

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        self.server._on_command(data, (addr[0], addr[1]))

    def error_received(self, exc: Exception) -> None:
        log.debug("natnet server command socket: %s", exc)


class _DataProtocol(asyncio.DatagramProtocol):
    def error_received(self, exc: Exception) -> None:
        log.debug("natnet server data socket: %s", exc)


class NatNetServer:
    """See the module docstring.

    Args:
        host: address to bind both sockets (loopback for tests and the simulator).
        command_port, data_port: ports (0: pick free ones; read them back after ``start``).
        rate_hz: stream the latest sample at this rate; None: send each ``publish``.
        latency_s: delay between a sample's capture time and its transmission.
        pos_noise_m, att_noise_rad: white noise (std) on position and attitude, per frame.
        seed: noise generator seed.
        up_axis, east_axis: the mocap convention (OptiTrack default: ``"y"``; ``east_axis`` one of
            ``+x -x +z -z`` for y-up).
        protocol_version: NatNet (major, minor) to speak, 3.0 .. 4.1.
        multicast_address: also send frames to this group on ``data_port`` (None: unicast only).
        body_names: rigid-body names for the model definitions (id -> name).
        clock: the server's clock (monotonic), used for latency and rate.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        command_port: int = 1510,
        data_port: int = 1511,
        *,
        rate_hz: float | None = None,
        latency_s: float = 0.0,
        pos_noise_m: float = 0.0,
        att_noise_rad: float = 0.0,
        seed: int = 0,
        up_axis: str = "y",
        east_axis: str = "+x",
        protocol_version: tuple[int, int] = (4, 1),
        multicast_address: str | None = None,
        body_names: Mapping[int, str] | None = None,
        app_name: str = "Motive",
        server_version: tuple[int, int, int, int] = (3, 1, 0, 0),
        client_timeout_s: float = 30.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if rate_hz is not None:
            number_arg("rate_hz", rate_hz, gt=0.0)
        for name, value in (("latency_s", latency_s), ("pos_noise_m", pos_noise_m), ("att_noise_rad", att_noise_rad)):
            number_arg(name, value, ge=0.0)
        if not (3, 0) <= tuple(protocol_version) <= (4, 1):
            raise ValueError(f"protocol_version: supported 3.0 .. 4.1, got {protocol_version}")
        self.host = host
        self._ports = (command_port, data_port)
        self.rate_hz = rate_hz
        self.latency_s = latency_s
        self.pos_noise_m = pos_noise_m
        self.att_noise_rad = att_noise_rad
        self.version = (int(protocol_version[0]), int(protocol_version[1]))
        self.multicast_address = multicast_address
        self.body_names = dict(body_names or {})
        self.app_name = app_name
        self.server_version = server_version
        self.client_timeout_s = client_timeout_s
        self.clock = clock
        self.enu_to_mocap = enu_to_mocap_matrix(up_axis, east_axis)
        self._rows_cache: tuple[np.ndarray, Matrix3] | None = None
        self._rng = np.random.default_rng(seed)
        self._clients: dict[tuple[str, int], float] = {}
        self._latest: _Sample | None = None
        self._frame_number = 0
        self._cmd: asyncio.DatagramTransport | None = None
        self._data: asyncio.DatagramTransport | None = None
        self._tasks: list[asyncio.Task[None]] = []
        self._timers: set[asyncio.TimerHandle] = set()
        self.frames_sent = 0
        self.requests = 0

    # -- lifecycle ---------------------------------------------------------------------------

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        self._cmd, _ = await loop.create_datagram_endpoint(
            lambda: _CommandProtocol(self), local_addr=(self.host, self._ports[0])
        )
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if self.multicast_address is not None:
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(self.host))
        sock.bind((self.host, self._ports[1]))
        sock.setblocking(False)
        self._data, _ = await loop.create_datagram_endpoint(_DataProtocol, sock=sock)
        if self.rate_hz is not None:
            self._tasks.append(loop.create_task(self._stream(self.rate_hz), name="natnet server stream"))
        log.info(
            "NatNet server on %s: command %d, data %d, NatNet %d.%d",
            self.host,
            self.command_port,
            self.data_port,
            *self.version,
        )

    def close(self) -> None:
        """Stop streaming and close the sockets (safe to call more than once)."""
        for t in self._tasks:
            t.cancel()
        for h in self._timers:
            h.cancel()
        self._timers.clear()
        for tr in (self._cmd, self._data):
            if tr is not None:
                tr.close()
        self._cmd = self._data = None

    async def stop(self) -> None:
        """:meth:`close`, then wait for the streaming task to end."""
        self.close()
        for t in self._tasks:
            try:
                await t
            except asyncio.CancelledError:
                pass
        self._tasks.clear()

    async def __aenter__(self) -> NatNetServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    @property
    def command_port(self) -> int:
        return self._cmd.get_extra_info("sockname")[1] if self._cmd else self._ports[0]

    @property
    def data_port(self) -> int:
        return self._data.get_extra_info("sockname")[1] if self._data else self._ports[1]

    @property
    def clients(self) -> list[tuple[str, int]]:
        return list(self._clients)

    # -- publishing --------------------------------------------------------------------------

    def publish(self, t_s: float, bodies: Mapping[int, Pose | None]) -> None:
        """New poses captured at ``t_s``: rigid-body id -> (pos ENU [m], quat wxyz FLU->ENU), or None if untracked."""
        sample = _Sample(float(t_s), dict(bodies), self.clock())
        self._latest = sample
        if self.rate_hz is None:
            self._schedule(sample)

    def _schedule(self, sample: _Sample) -> None:
        if self._data is None:
            return
        delay = self.latency_s - (self.clock() - sample.published_at)
        if delay <= 0:
            self._send_frame(sample)
            return
        loop = asyncio.get_running_loop()
        handle: asyncio.TimerHandle

        def fire() -> None:
            self._timers.discard(handle)
            self._send_frame(sample)

        handle = loop.call_later(delay, fire)
        self._timers.add(handle)

    async def _stream(self, rate_hz: float) -> None:
        t0 = self.clock()
        n = 0
        while True:
            n += 1
            delay = t0 + n / rate_hz - self.clock()
            if delay > 0:
                await asyncio.sleep(delay)
            latest = self._latest
            if latest is not None:
                # The cameras expose now and see the latest published pose (zero-order hold); the
                # capture time moves on the publisher's timeline by the time since it was published.
                now = self.clock()
                self._schedule(_Sample(latest.t_s + (now - latest.published_at), latest.bodies, now))

    def _to_mocap(
        self, pose: Pose | None
    ) -> tuple[tuple[float, float, float], tuple[float, float, float, float], bool]:
        invalid = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), False
        if pose is None:
            return invalid
        try:
            px, py, pz = (float(c) for c in pose[0])
            qw, qx, qy, qz = (float(c) for c in pose[1])
        except (TypeError, ValueError):  # not a 3-vector and a quaternion
            return invalid
        finite = math.isfinite
        if not all(finite(c) for c in (px, py, pz, qw, qx, qy, qz)) or qw * qw + qx * qx + qy * qy + qz * qz < 0.25:
            return invalid
        r_enu = _matrix_from_quat(qw, qx, qy, qz)
        if self.pos_noise_m > 0:
            nx, ny, nz = self._rng.normal(0.0, self.pos_noise_m, 3).tolist()
            px, py, pz = px + nx, py + ny, pz + nz
        if self.att_noise_rad > 0:
            rx, ry, rz = self._rng.normal(0.0, self.att_noise_rad, 3).tolist()
            r_enu = _mat_mul(_small_rotation(rx, ry, rz), r_enu)
        a = self._enu_to_mocap_rows()
        p_m = tuple(row[0] * px + row[1] * py + row[2] * pz for row in a)
        r_m = _mat_mul(_mat_mul(a, r_enu), _transpose(a))  # the rigid body's axes were the mocap axes at creation
        return (p_m[0], p_m[1], p_m[2]), _quat_xyzw_from_matrix(r_m), True

    def _enu_to_mocap_rows(self) -> Matrix3:
        """:attr:`enu_to_mocap` as rows of floats (cached while it is the same array)."""
        a = self.enu_to_mocap
        cached = self._rows_cache
        if cached is None or cached[0] is not a:
            rows = a.tolist()
            cached = (
                a,
                (
                    (rows[0][0], rows[0][1], rows[0][2]),
                    (rows[1][0], rows[1][1], rows[1][2]),
                    (rows[2][0], rows[2][1], rows[2][2]),
                ),
            )
            self._rows_cache = cached
        return cached[1]

    def _frame_bytes(self, sample: _Sample) -> bytes:
        now = self.clock()
        bodies = []
        for body_id in sorted(sample.bodies):
            pos, q, valid = self._to_mocap(sample.bodies[body_id])
            bodies.append((int(body_id), pos, q, valid))
        exposure = int(round(max(0.0, sample.t_s) * CLOCK_FREQUENCY_HZ))
        waited = max(self.latency_s, now - sample.published_at)
        transmit = exposure + int(round(waited * CLOCK_FREQUENCY_HZ))
        received = exposure + int(round(0.5 * waited * CLOCK_FREQUENCY_HZ))
        self._frame_number += 1
        return encode_frame(self.version, self._frame_number, bodies, sample.t_s, (exposure, received, transmit))

    def _send_frame(self, sample: _Sample) -> None:
        if self._data is None:
            return
        now = self.clock()
        for addr, seen in list(self._clients.items()):
            if now - seen > self.client_timeout_s:
                del self._clients[addr]
        if not self._clients and self.multicast_address is None:
            return
        packet = self._frame_bytes(sample)
        for addr in self._clients:
            self._data.sendto(packet, addr)
        if self.multicast_address is not None:
            self._data.sendto(packet, (self.multicast_address, self.data_port))
        self.frames_sent += 1

    # -- command socket ----------------------------------------------------------------------

    def _server_info(self) -> bytes:
        payload = self.app_name.encode("utf-8")[:255].ljust(256, b"\0")
        payload += bytes(self.server_version) + bytes((*self.version, 0, 0))
        group = socket.inet_aton(self.multicast_address or "0.0.0.0")
        payload += struct.pack("<QHB", CLOCK_FREQUENCY_HZ, self.data_port, int(self.multicast_address is not None))
        payload += group
        return struct.pack("<HH", NAT_SERVERINFO, len(payload)) + payload

    def _model_definitions(self) -> bytes:
        ids = sorted(set(self.body_names) | (set(self._latest.bodies) if self._latest else set()))
        body = struct.pack("<I", len(ids))
        for body_id in ids:
            d = self.body_names.get(body_id, f"RigidBody{body_id}").encode("utf-8") + b"\0"
            d += struct.pack("<Ii3f", body_id, -1, 0.0, 0.0, 0.0)
            d += struct.pack("<I", 0)  # no markers (NatNet 3+: positions, labels, [4.0+ names] follow, all empty)
            body += struct.pack("<I", 1)  # data type: rigid body
            if self.version >= (4, 1):
                body += struct.pack("<I", len(d))
            body += d
        return struct.pack("<HH", NAT_MODELDEF, len(body)) + body

    def _on_command(self, data: bytes, addr: tuple[str, int]) -> None:
        if len(data) < 4 or self._cmd is None:
            return
        self.requests += 1
        message_id = struct.unpack_from("<H", data, 0)[0]
        now = self.clock()
        if message_id == NAT_CONNECT:
            self._cmd.sendto(self._server_info(), addr)
            self._clients[addr] = now  # frames only after the server info
        elif message_id == NAT_KEEPALIVE:
            if addr in self._clients:
                self._clients[addr] = now
        elif message_id == NAT_DISCONNECT:
            self._clients.pop(addr, None)
        elif message_id == NAT_REQUEST_MODELDEF:
            self._cmd.sendto(self._model_definitions(), addr)
        elif message_id == NAT_REQUEST:
            self._cmd.sendto(struct.pack("<HHi", NAT_RESPONSE, 4, 0), addr)
        elif message_id == NAT_REQUEST_FRAMEOFDATA:
            if self._latest is not None:
                self._cmd.sendto(self._frame_bytes(self._latest), addr)
        else:
            self._cmd.sendto(struct.pack("<HH", NAT_UNRECOGNIZED_REQUEST, 0), addr)
