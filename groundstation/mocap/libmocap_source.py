"""Vicon, Qualisys, VRPN (and OptiTrack, a mock) through the ``motioncapture`` package.

``motioncapture`` (PyPI, 1.1) is the Python face of libmotioncapture (IMRCLab), the library
Crazyswarm2 uses: one C++ API over the Vicon DataStream SDK, the Qualisys RT SDK, VRPN and an
OptiTrack NatNet parser, plus a ``mock`` backend. Its Python API is small::

    mc = motioncapture.connect(system, {"hostname": ..., ...})   # str -> str options
    mc.waitForNextFrame()                                         # blocks until the next frame
    mc.rigidBodies   # {name: RigidBody}; .position (3,) float32 [m], .rotation .w .x .y .z

Facts measured with motioncapture 1.1 on this project's machine (see docs/link.md):

* ``connect()`` holds the GIL for as long as it runs. Vicon's constructor retries
  ``Connect`` forever while nothing accepts on TCP 801, and the OptiTrack backend waits forever
  for a server that does not answer: the whole process freezes, every thread and the event loop
  with it. So before ``connect`` we check the server answers (:func:`probe`, per system below) and
  fail with :class:`MocapConnectError` naming system and host.
* ``connect()`` also runs in its own thread with ``connect_timeout_s``. That only helps if a hang
  releases the GIL, which motioncapture 1.1's ``connect`` never does: the probe is the real guard.
  When the timeout does fire, the thread is left behind (a daemon; it cannot be stopped).
* ``waitForNextFrame()`` releases the GIL, so a reader thread works once connected. It blocks
  until a frame arrives (OptiTrack, Vicon), or returns empty frames at ~200 Hz (VRPN without
  data), or sleeps 1/frequency (mock).
* Units: metres (the C++ side divides Vicon's and Qualisys' millimetres). Quaternions are Eigen's,
  read by component name (w, x, y, z). Vicon is always set to z-up (``SetAxisMapping(Forward,
  Left, Up)``). Bodies are identified by name, not id. There are no server timestamps or latency
  figures in the Python API: ``t_s`` is our monotonic clock when ``waitForNextFrame`` returned.

What is probed (``port`` 0 means the SDK's default):

==========  ==================================================================================
system      probe before ``connect``
==========  ==================================================================================
vicon       TCP connect to ``hostname:801`` (DataStream server); the SDK needs exactly that
qualisys    TCP connect to ``hostname:22223``: the SDK takes the base port (22222) and connects
            to base + 1, QTM's little-endian RT protocol port (seen on the wire)
vrpn        TCP connect to ``hostname:3883``. The VRPN client itself sends a UDP request to 3883
            and the server calls back; VRPN servers also accept TCP on the same port (for clients
            behind firewalls), which is what we probe. ``probe: false`` skips it (older servers)
optitrack   NatNet ``NAT_CONNECT`` ("Ping") to UDP ``hostname:1510``, waiting for
            ``NAT_SERVERINFO`` (as :class:`NatNetSource` does)
mock        nothing
==========  ==================================================================================

The ``motioncapture`` package is optional (``pip install "groundstation[mocap]"``): it is imported
when a source connects, never when this module is imported; without it ``connect`` raises
:class:`~groundstation.mocap.types.MocapPackageMissing` saying how to install it.
:class:`LibMocapConfig`, :data:`SYSTEMS` (``LIBMOCAP_SYSTEMS``) and :func:`mock_rigid_bodies` live in
:mod:`groundstation.mocap.config`.
"""

from __future__ import annotations

import asyncio
import atexit
import contextlib
import logging
import math
import socket
import struct
import threading
import time
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .config import DEFAULT_PORTS, LIBMOCAP_SYSTEMS, LibMocapConfig, mock_rigid_bodies
from .natnet_source import NAT_CONNECT, NAT_SERVERINFO, request_packet
from .transform import MocapFrameConfig, MocapTransform, RigidBodyConfig
from .types import BodyPose, MocapConnectError, MocapFrame, QueuedSource, SourceStats, require_package

log = logging.getLogger("groundstation.mocap")

SYSTEMS = LIBMOCAP_SYSTEMS
"""The motioncapture backends we use (old name of :data:`groundstation.mocap.config.LIBMOCAP_SYSTEMS`)."""

_LIVE: weakref.WeakSet[LibMocapSource] = weakref.WeakSet()


@dataclass
class LibMocapStats(SourceStats):
    unknown_names: set[str] = field(default_factory=set)  # streamed bodies not in the config
    errors: int = 0  # exceptions from waitForNextFrame / rigidBodies (reader goes on)


# -- probes -------------------------------------------------------------------------------------


async def _probe_tcp(what: str, host: str, port: int, timeout_s: float) -> None:
    try:
        _, writer = await asyncio.wait_for(asyncio.open_connection(host, port), timeout_s)
    except TimeoutError:
        raise MocapConnectError(
            f"{what}: no answer to a TCP connect to {host}:{port} within {timeout_s:g} s "
            "(server down, wrong address, or a firewall?)"
        ) from None
    except OSError as exc:
        raise MocapConnectError(
            f"{what}: TCP connect to {host}:{port} failed: {exc.strerror or exc} "
            "(is the server running and streaming on this address?)"
        ) from None
    writer.close()
    with contextlib.suppress(Exception):
        await asyncio.wait_for(writer.wait_closed(), 1.0)


class _NatNetPing(asyncio.DatagramProtocol):
    def __init__(self) -> None:
        self.answered = asyncio.Event()

    def datagram_received(self, data: bytes, addr: tuple[Any, ...]) -> None:
        if len(data) >= 4 and struct.unpack_from("<H", data, 0)[0] == NAT_SERVERINFO:
            self.answered.set()

    def error_received(self, exc: Exception) -> None:
        pass  # ICMP port unreachable while the server is not up: keep asking until the timeout


async def _probe_natnet(what: str, host: str, port: int, timeout_s: float) -> None:
    loop = asyncio.get_running_loop()
    try:
        infos = await loop.getaddrinfo(host, port, family=socket.AF_INET, type=socket.SOCK_DGRAM)
    except OSError as exc:
        raise MocapConnectError(f"{what}: cannot resolve {host!r}: {exc}") from None
    addr = infos[0][4]
    transport, proto = await loop.create_datagram_endpoint(_NatNetPing, local_addr=("0.0.0.0", 0))
    try:
        deadline = loop.time() + timeout_s
        while not proto.answered.is_set():
            remaining = deadline - loop.time()
            if remaining <= 0:
                raise MocapConnectError(
                    f"{what}: no NAT_SERVERINFO answer to a NatNet ping on UDP {host}:{port} "
                    f"within {timeout_s:g} s (is Motive streaming, on this address?)"
                )
            transport.sendto(request_packet(NAT_CONNECT), addr)
            with contextlib.suppress(asyncio.TimeoutError):
                await asyncio.wait_for(proto.answered.wait(), min(0.5, remaining))
    finally:
        transport.close()


async def probe(config: LibMocapConfig) -> None:
    """Check the server answers (see the module docstring); raise :class:`MocapConnectError` if not."""
    target = config.probe_address
    if target is None:
        return
    kind, host, port = target
    if kind == "natnet":
        await _probe_natnet(config.describe(), host, port, config.probe_timeout_s)
    else:
        await _probe_tcp(config.describe(), host, port, config.probe_timeout_s)


# -- the source ---------------------------------------------------------------------------------


class LibMocapSource(QueuedSource):
    """A :class:`~groundstation.mocap.types.MocapSource` over the ``motioncapture`` package.

    Use ``source = await LibMocapSource.connect(config, frame, bodies)``; ``await source.close()``
    (joins the reader thread). Bodies are matched by name: each configured body's ``mocap_name``
    (or, if empty, its ``name``) against the names the system streams; ids are not used. Others
    are ignored and listed in ``stats.unknown_names``.

    Args:
        config: system, server, timeouts.
        frame: the mocap -> ENU mapping (config or a ready :class:`MocapTransform`).
        bodies: the rigid bodies to report.
        clock: monotonic clock for receive timestamps (read in the reader thread).
    """

    def __init__(
        self,
        config: LibMocapConfig,
        frame: MocapFrameConfig | MocapTransform,
        bodies: Sequence[RigidBodyConfig],
        *,
        clock: Callable[[], float] = time.monotonic,
        on_frame: Callable[[MocapFrame], None] | None = None,
        queue_size: int = 8,
    ) -> None:
        super().__init__(queue_size=queue_size, on_frame=on_frame)
        self.stats: LibMocapStats = LibMocapStats()
        self.config = config
        self.transform = frame if isinstance(frame, MocapTransform) else MocapTransform.from_config(frame)
        self.bodies = {b.streamed_name: b for b in bodies}
        if len(self.bodies) != len(bodies) or len({b.name for b in bodies}) != len(bodies):
            raise ValueError("bodies: names and streamed (mocap) names must be unique")
        self.clock = clock
        self.reader_left_running = False
        self.last_error: BaseException | None = None
        self._mc: Any = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self._frame_number = 0
        self._names_checked = False

    @classmethod
    async def connect(
        cls,
        config: LibMocapConfig,
        frame: MocapFrameConfig | MocapTransform,
        bodies: Sequence[RigidBodyConfig],
        **kw: Any,
    ) -> LibMocapSource:
        """Probe the server, ``motioncapture.connect`` (in a thread, with a timeout), start reading.

        Raises :class:`MocapConnectError` naming system and host if the server does not answer,
        ``connect`` fails, or it does not return within ``connect_timeout_s``.
        """
        return await super().connect(config, frame, bodies, **kw)

    @property
    def reader_alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    async def _connect(self) -> None:
        c = self.config
        motioncapture = require_package("motioncapture", c.describe())  # before the probe: nothing opened yet
        await probe(c)
        self._loop = loop = asyncio.get_running_loop()
        t0 = time.monotonic()
        result: asyncio.Future[Any] = loop.create_future()  # Any: motioncapture has no type stubs

        def settle(mc: Any, exc: BaseException | None) -> None:
            if result.done():
                return  # timed out meanwhile; the late object is dropped here
            if exc is None:
                result.set_result(mc)
            else:
                result.set_exception(exc)

        def run() -> None:
            mc = exc = None
            try:
                mc = motioncapture.connect(c.system, c.sdk_options())
            except BaseException as e:
                exc = e
            with contextlib.suppress(RuntimeError):  # loop closed: nobody is waiting any more
                loop.call_soon_threadsafe(settle, mc, exc)

        threading.Thread(target=run, name=f"motioncapture connect {c.system}", daemon=True).start()
        try:
            self._mc = await asyncio.wait_for(result, c.connect_timeout_s)
        except TimeoutError:
            raise MocapConnectError(
                f"{c.describe()}: motioncapture.connect did not return within {c.connect_timeout_s:g} s "
                "although the server answered the probe (its thread is left behind)"
            ) from None
        except Exception as exc:
            raise MocapConnectError(f"{c.describe()}: motioncapture.connect failed: {exc}") from None
        log.info("motioncapture: connected to %s in %.2f s", c.describe(), time.monotonic() - t0)
        self._thread = threading.Thread(target=self._read_loop, name=f"motioncapture reader {c.system}", daemon=True)
        self._thread.start()
        _LIVE.add(self)

    # -- reader thread ---------------------------------------------------------------------------

    def _read_loop(self) -> None:
        mc, loop = self._mc, self._loop
        assert loop is not None
        while not self._stopping.is_set():
            try:
                mc.waitForNextFrame()
                t_rx = self.clock()
                if self._stopping.is_set():
                    break
                frame = self._convert(mc.rigidBodies, t_rx)
            except Exception as exc:
                self.stats.errors += 1
                self.last_error = exc
                if self.stats.errors in (1, 10, 100) or self.stats.errors % 1000 == 0:
                    log.warning(
                        "motioncapture %s: error #%d reading a frame: %s",
                        self.config.describe(),
                        self.stats.errors,
                        exc,
                    )
                self._stopping.wait(0.1)
                continue
            try:
                loop.call_soon_threadsafe(self._publish, frame)
            except RuntimeError:  # the event loop is closed
                break

    def _convert(self, rigid_bodies: Mapping[str, Any], t_rx: float) -> MocapFrame:
        bodies: dict[str, BodyPose] = {}
        untracked: list[str] = []
        for streamed, rb in rigid_bodies.items():
            cfg = self.bodies.get(streamed)
            if cfg is None:
                self.stats.unknown_names.add(streamed)
                continue
            pos = np.asarray(rb.position, dtype=float).reshape(-1)
            r = rb.rotation
            q = np.array([r.w, r.x, r.y, r.z], dtype=float)
            if (
                pos.shape != (3,)
                or not np.all(np.isfinite(pos))
                or not np.all(np.isfinite(q))
                or np.linalg.norm(q) < 0.5
            ):
                untracked.append(cfg.name)
                continue
            bodies[cfg.name] = self.transform.pose(pos, q, math.radians(cfg.yaw_offset_deg))
        self._frame_number += 1
        if not self._names_checked and rigid_bodies:
            self._names_checked = True
            missing = sorted(set(self.bodies) - set(rigid_bodies))
            if missing:
                log.warning(
                    "motioncapture %s: configured bodies %s not in the first frame (streamed: %s)",
                    self.config.describe(),
                    missing,
                    sorted(rigid_bodies),
                )
        return MocapFrame(t_s=t_rx, bodies=bodies, frame_number=self._frame_number, untracked=tuple(untracked))

    # -- stop --------------------------------------------------------------------------------------

    async def _stop(self) -> None:
        self._stopping.set()
        th = self._thread
        if th is not None:
            loop = asyncio.get_running_loop()
            deadline = loop.time() + self.config.stop_timeout_s
            while th.is_alive() and loop.time() < deadline:
                await asyncio.sleep(0.005)
            if th.is_alive():
                # Blocked in waitForNextFrame (the stream stopped). It cannot be interrupted; keep the
                # SDK object alive under it (freeing it would pull the rug) and say so.
                self.reader_left_running = True
                log.warning(
                    "motioncapture %s: reader thread still waiting for a frame after %g s; left running",
                    self.config.describe(),
                    self.config.stop_timeout_s,
                )
                return
            th.join()
        _LIVE.discard(self)
        self._mc = None  # releases the SDK connection


@atexit.register
def _join_readers_at_exit() -> None:
    """Safety net for a source nobody closed: a reader thread still inside motioncapture while the
    interpreter finalizes aborts the process ("terminate called without an active exception",
    seen with the mock backend). atexit runs before that teardown, so stop and join them here."""
    for source in list(_LIVE):
        source._stopping.set()
    for source in list(_LIVE):
        th = source._thread
        if th is not None:
            th.join(source.config.stop_timeout_s)


__all__ = [
    "DEFAULT_PORTS",
    "SYSTEMS",
    "LibMocapConfig",
    "LibMocapSource",
    "LibMocapStats",
    "MocapConnectError",
    "mock_rigid_bodies",
    "probe",
]
