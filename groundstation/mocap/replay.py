"""Mocap sources without a mocap system: a replay of recorded frames and a mock from a function."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable, Iterable, Mapping

from .types import BodyPose, MocapFrame, QueuedSource


class ReplaySource(QueuedSource):
    """Plays frames back.

    Args:
        frames: the frames, in time order.
        realtime: pace them by their ``t_s`` differences (scaled by ``speed``); else as fast as
            the consumer takes them (``queue_size`` frames ahead).
        restamp: give each frame ``t_s`` on ``clock`` (the time it is played), keeping the
            recorded spacing, so downstream code sees a live source; else keep recorded stamps.
        loop: start over at the end (restamping continues; recorded stamps repeat).
    """

    def __init__(
        self,
        frames: Iterable[MocapFrame],
        *,
        realtime: bool = True,
        speed: float = 1.0,
        restamp: bool = True,
        loop: bool = False,
        clock: Callable[[], float] = time.monotonic,
        queue_size: int = 8,
        on_frame: Callable[[MocapFrame], None] | None = None,
    ) -> None:
        super().__init__(queue_size=queue_size, on_frame=on_frame)
        self._frames = list(frames)
        if speed <= 0:
            raise ValueError(f"speed: must be > 0, got {speed}")
        self.realtime, self.speed, self.restamp, self.loop, self.clock = realtime, speed, restamp, loop, clock
        self.finished = asyncio.Event()
        self._task = asyncio.get_running_loop().create_task(self._run(), name="mocap replay")

    async def _run(self) -> None:
        if not self._frames:
            self.finished.set()
            return
        t_play0 = self.clock()
        span = self._frames[-1].t_s - self._frames[0].t_s
        period = span / max(1, len(self._frames) - 1) if len(self._frames) > 1 else 0.0
        lap = 0
        while True:
            t_rec0 = self._frames[0].t_s
            for f in self._frames:
                rel = (f.t_s - t_rec0) + lap * (span + period)
                if self.realtime:
                    delay = t_play0 + rel / self.speed - self.clock()
                    if delay > 0:
                        await asyncio.sleep(delay)
                else:
                    while self._queue.full():
                        await asyncio.sleep(0.001)
                    await asyncio.sleep(0)
                t = t_play0 + rel / self.speed if self.restamp else f.t_s
                self._publish(MocapFrame(t, f.bodies, f.frame_number, f.untracked))
            if not self.loop:
                break
            lap += 1
        self.finished.set()

    async def _stop(self) -> None:
        self._task.cancel()
        try:
            await self._task
        except asyncio.CancelledError:
            pass


class MockSource(QueuedSource):
    """Frames from ``poses(t_s) -> {name: BodyPose}`` at ``rate_hz``, stamped with ``clock``."""

    def __init__(
        self,
        poses: Callable[[float], Mapping[str, BodyPose]],
        rate_hz: float = 120.0,
        *,
        clock: Callable[[], float] = time.monotonic,
        queue_size: int = 8,
        on_frame: Callable[[MocapFrame], None] | None = None,
    ) -> None:
        super().__init__(queue_size=queue_size, on_frame=on_frame)
        if not rate_hz > 0:
            raise ValueError(f"rate_hz: must be > 0, got {rate_hz}")
        self.poses, self.rate_hz, self.clock = poses, rate_hz, clock
        self._task = asyncio.get_running_loop().create_task(self._run(), name="mocap mock")

    async def _run(self) -> None:
        t0 = self.clock()
        n = 0
        while True:
            t = t0 + n / self.rate_hz  # integer ticks: no drift
            delay = t - self.clock()
            if delay > 0:
                await asyncio.sleep(delay)
            self._publish(MocapFrame(t, dict(self.poses(t)), n))
            n += 1

    async def _stop(self) -> None:
        self._task.cancel()
        try:
            await self._task
        except asyncio.CancelledError:
            pass
