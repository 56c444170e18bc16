"""Motion-capture frames as the rest of the ground station sees them, the source protocol, errors.

No network client is imported here: ``natnet`` and ``motioncapture`` are the optional extra
``groundstation[mocap]``, imported by a source when it connects (:func:`require_package`).
"""

from __future__ import annotations

import asyncio
import importlib
import logging
from collections.abc import AsyncIterator, Callable, Mapping
from dataclasses import dataclass, field
from types import ModuleType, TracebackType
from typing import Any, Protocol, Self, runtime_checkable

import numpy as np

log = logging.getLogger("groundstation.mocap")

MOCAP_EXTRA = 'pip install "groundstation[mocap]"'
"""How to install the optional motion-capture clients (``natnet``, ``motioncapture``)."""


class MocapConnectError(ConnectionError):
    """A motion-capture source could not connect (server silent, SDK failure, client not installed)."""


class MocapPackageMissing(MocapConnectError):
    """The client package a source needs (``natnet``, ``motioncapture``) is not installed."""


def require_package(name: str, what: str) -> ModuleType:
    """Import the optional client package ``name`` for the source ``what``.

    Raises:
        MocapPackageMissing: saying which package is missing and :data:`MOCAP_EXTRA`.
    """
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise MocapPackageMissing(
            f"{what}: the {name.partition('.')[0]} package is not installed; {MOCAP_EXTRA} ({exc})"
        ) from None


@dataclass(frozen=True)
class BodyPose:
    """Pose of one rigid body.

    Attributes:
        pos_m: position of the body origin [m; world ENU].
        quat_wxyz: attitude quaternion ``(w, x, y, z)``, body FLU -> world ENU.
    """

    pos_m: np.ndarray
    quat_wxyz: np.ndarray


@dataclass(frozen=True)
class MocapFrame:
    """One motion-capture frame.

    Attributes:
        t_s: capture time [s] on the source's timeline: the ground station's monotonic clock for
            live sources (``MocapTimestamps.RECEIVE``), or the server's own clock / simulation
            time when configured so (``MocapTimestamps.SERVER``).
        bodies: tracked bodies by configured name (``"vehicle0"``, ``"vehicle1"``, ``"payload"``).
        frame_number: the server's frame counter.
        untracked: configured bodies present in the frame but not tracked now.
    """

    t_s: float
    bodies: Mapping[str, BodyPose]
    frame_number: int = 0
    untracked: tuple[str, ...] = ()


@runtime_checkable
class MocapSource(Protocol):
    """What every motion-capture source offers.

    ``latest()`` for a control loop that polls; ``async for frame in source`` for a consumer that
    wants every frame (one consumer; a slow one loses the oldest frames, counted in
    ``stats.dropped``); ``close()`` to stop.
    """

    def latest(self) -> MocapFrame | None: ...

    def __aiter__(self) -> AsyncIterator[MocapFrame]: ...

    async def close(self) -> None: ...


@dataclass
class SourceStats:
    frames: int = 0
    dropped: int = 0  # frames the consumer did not take in time
    bad_packets: int = 0  # undecodable packets (skipped)
    unknown_ids: set[int] = field(default_factory=set)  # streamed rigid-body ids not in the config


class QueuedSource:
    """Shared plumbing: latest-value cache, bounded queue for ``async for``, optional callback."""

    def __init__(self, *, queue_size: int = 8, on_frame: Callable[[MocapFrame], None] | None = None) -> None:
        self.stats = SourceStats()
        self.on_frame = on_frame
        self._latest: MocapFrame | None = None
        self._queue: asyncio.Queue[MocapFrame | None] = asyncio.Queue(maxsize=queue_size)
        self._taker: Callable[[MocapFrame], None] | None = None
        self._closed = False

    def take_frames(self, taker: Callable[[MocapFrame], None]) -> None:
        """Hand every frame to ``taker`` as it is published (in the event loop's thread, in the
        callback that decoded it) instead of queueing it for ``async for``: the consumer that
        wants each frame at once. Its exceptions are its own: they propagate to the publisher."""
        self._taker = taker

    @classmethod
    async def connect(cls, *args: Any, **kw: Any) -> Self:
        """Build the source with ``args``/``kw`` and run its ``_connect()``; on any failure close
        it (sockets, threads) before re-raising, so a failed connect leaves nothing behind."""
        source = cls(*args, **kw)
        try:
            await source._connect()
        except BaseException:
            await source.close()
            raise
        return source

    async def _connect(self) -> None:
        """Subclasses: reach the server (raise :class:`MocapConnectError` when it does not answer)."""

    def latest(self) -> MocapFrame | None:
        return self._latest

    def _publish(self, frame: MocapFrame) -> None:
        if self._closed:
            return
        self.stats.frames += 1
        self._latest = frame
        if self._taker is not None:
            self._taker(frame)
        else:
            if self._queue.full():
                self._queue.get_nowait()
                self.stats.dropped += 1
            self._queue.put_nowait(frame)
        if self.on_frame is not None:
            try:
                self.on_frame(frame)
            except Exception:
                log.exception("mocap on_frame callback failed")

    def __aiter__(self) -> AsyncIterator[MocapFrame]:
        return self

    async def __anext__(self) -> MocapFrame:
        if self._closed and self._queue.empty():
            raise StopAsyncIteration
        item = await self._queue.get()
        if item is None:
            self._queue.put_nowait(None)
            raise StopAsyncIteration
        return item

    async def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        await self._stop()
        while not self._queue.empty():
            self._queue.get_nowait()
        self._queue.put_nowait(None)

    async def _stop(self) -> None:
        """Subclasses release their sockets/tasks here."""

    async def __aenter__(self) -> Self:
        return self

    async def __aexit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.close()
