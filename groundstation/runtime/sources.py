"""Where the live ground station's vehicle states come from: motion capture or odometry.

Both sources give, for the control loop, the latest :class:`VehicleState` of each vehicle (world
ENU, timestamped on the measurement clock), the payload pose if it is measured, a wall-clock age,
and an :class:`asyncio.Event` set whenever a new measurement arrives, so that the loop can run as
soon as there is something new (this is what makes lockstep simulation fast). Only the newest
measurement is ever kept: ``measurements`` counts them, so that the loop knows how many were
superseded (dropped) before a cycle used one; nothing is queued for the loop. Each source also
calls its ``listener`` (if set) right after a new measurement, in the callback that delivered
it: the live loop runs a due cycle there, without a task wake-up.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from collections.abc import Callable
from typing import Any, Protocol

from groundstation.config import FramesConfig
from groundstation.core.estimator import VelocityEstimatorParams
from groundstation.core.quaternion import euler_from_quat
from groundstation.core.types import VehicleState
from groundstation.cycle import PAYLOAD_BODY, VEHICLE_BODIES, MocapStateTracker
from groundstation.link.vehicle import VehicleLink
from groundstation.log.records import BodyRecord
from groundstation.mocap.types import MocapFrame, MocapSource, QueuedSource
from groundstation.runtime.alignment import MOCAP, Alignment, FrameAligner, shared
from groundstation.runtime.forward import MocapForwarder

_STATE_MESSAGES = ("ODOMETRY", "LOCAL_POSITION_NED")


class StateSource(Protocol):
    """What the control loop reads."""

    description: str
    updated: asyncio.Event

    def states(self) -> tuple[VehicleState | None, VehicleState | None]: ...

    def payload(self) -> BodyRecord | None: ...

    def age_s(self) -> float:
        """Wall-clock age of the older of the two vehicles' latest measurements [s] (inf: none)."""
        ...

    async def close(self) -> None: ...


class OdometrySource:
    """Each vehicle's own estimate (ODOMETRY, else LOCAL_POSITION_NED + attitude) over its link,
    put into the world frame as ``frames`` says (:mod:`groundstation.runtime.alignment`; None:
    the local frames are taken as the world frame). No state before the alignment is known."""

    def __init__(self, links: tuple[VehicleLink, VehicleLink], frames: FramesConfig | None = None) -> None:
        self.links = links
        self.description = "vehicle odometry"
        names = [link.config.name or f"sysid {link.config.system_id}" for link in links]
        self._aligner = FrameAligner(frames, links, names) if frames is not None else None
        self.updated = asyncio.Event()
        self._counts = {(link.config.system_id, kind): 0 for link in links for kind in _STATE_MESSAGES}
        self.last_rx_s = math.nan  # arrival of the newest state message [s, monotonic]
        self.listener: Callable[[], None] | None = None  # called after each state message
        self._unsubscribe = [link.connection.subscribe(link.config.system_id, self._on_message) for link in links]

    def _on_message(self, msg: Any, t_rx_s: float) -> None:  # msg: a pymavlink message
        kind = msg.get_type()
        if kind in _STATE_MESSAGES:
            key = (msg.get_srcSystem(), kind)
            if key in self._counts:
                self._counts[key] += 1
            self.last_rx_s = t_rx_s
            self.updated.set()
            if self.listener is not None:
                self.listener()

    @property
    def measurements(self) -> int:
        """New states of the less frequent vehicle so far (each counted by the message it uses:
        ODOMETRY once it has sent one, else LOCAL_POSITION_NED)."""
        per_vehicle = []
        for link in self.links:
            sysid = link.config.system_id
            odometry = self._counts[(sysid, "ODOMETRY")]
            per_vehicle.append(odometry if odometry else self._counts[(sysid, "LOCAL_POSITION_NED")])
        return min(per_vehicle)

    @property
    def alignment(self) -> Alignment | None:
        """How the local frames became the world frame (None: still being resolved)."""
        return shared("no frames configured") if self._aligner is None else self._aligner.alignment

    def states(self) -> tuple[VehicleState | None, VehicleState | None]:
        alignment = self.alignment
        if alignment is None:
            self.description = "vehicle odometry (frames not aligned yet: no GPS_GLOBAL_ORIGIN / HOME_POSITION)"
            return (None, None)
        self.description = "vehicle odometry"
        return alignment.apply((self.links[0].state(), self.links[1].state()))

    def payload(self) -> BodyRecord | None:
        return None

    def age_s(self) -> float:
        return max(min(link.time_since(m) for m in _STATE_MESSAGES) for link in self.links)

    async def close(self) -> None:
        for unsubscribe in self._unsubscribe:
            unsubscribe()
        if self._aligner is not None:
            await self._aligner.close()


class MocapStateSource:
    """Motion capture of both vehicles (and the payload, if tracked); velocities estimated from
    the positions; each vehicle's pose forwarded to it as external vision at ``forward_rate_hz``."""

    def __init__(
        self,
        source: MocapSource,
        links: tuple[VehicleLink, VehicleLink],
        *,
        estimator: VelocityEstimatorParams,
        forward_rate_hz: float | None = 30.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.source = source
        self.description = "motion capture"
        self.alignment: Alignment | None = MOCAP
        self.updated = asyncio.Event()
        self._clock = clock
        self._tracker = MocapStateTracker(estimator)
        self._payload: BodyRecord | None = None
        self._rx = [-math.inf, -math.inf]
        self._payload_rx = -math.inf
        self.last_rx_s = math.nan  # arrival of the newest frame with a vehicle in it [s, clock]
        self.bad_frames = 0
        self.measurements = 0
        self.forwarder = (
            MocapForwarder({VEHICLE_BODIES[i]: links[i] for i in range(2)}, rate_hz=forward_rate_hz)
            if forward_rate_hz
            else None
        )
        self.listener: Callable[[], None] | None = None
        """Called (no arguments) after every frame, in the callback that delivered it: the live loop
        runs a cycle right there when the frame is due (no task wake-up between frame and cycle)."""
        self._task: asyncio.Task[None] | None = None
        waiting = getattr(source, "frames_waiting", None)
        self.frames_waiting: Callable[[], bool] = waiting if callable(waiting) else no_frames_waiting
        """Whether a newer frame is already waiting to be read (then the one just delivered is stale)."""
        if isinstance(source, QueuedSource):
            source.take_frames(self._take)  # each frame as it is decoded, nothing queued
        else:
            self._task = asyncio.get_running_loop().create_task(self._run(), name="mocap states")

    async def _run(self) -> None:
        async for frame in self.source:
            self._take(frame)

    def _take(self, frame: MocapFrame) -> None:
        """A frame from the source: used (a bad one is counted and named, never raised), then the
        listener is told."""
        try:
            self.on_frame(frame, forward=False)
        except Exception as exc:  # one bad frame must not end the reader; name it instead
            self.bad_frames += 1
            self.description = f"motion capture (last frame rejected: {exc})"
        if self.listener is not None:
            self.listener()
        if self.forwarder is not None:  # after the cycle the frame may have run: off its latency
            try:
                self.forwarder.on_frame(frame)
            except Exception as exc:
                self.bad_frames += 1
                self.description = f"motion capture (last frame rejected: {exc})"

    def on_frame(self, frame: MocapFrame, *, forward: bool = True) -> None:
        """Use one frame (also callable directly, e.g. from a replay); ``forward``: also forward
        it to the vehicles (else the caller does)."""
        now = self._clock()
        changed = self._tracker.update([(frame.t_s, frame.bodies)])
        for i in range(2):
            if changed[i]:
                self._rx[i] = now
        pose = frame.bodies.get(PAYLOAD_BODY)
        if pose is not None:
            roll, pitch, yaw = euler_from_quat(pose.quat_wxyz)
            self._payload = BodyRecord(pose.pos_m, (math.nan,) * 3, (roll, pitch, yaw))
            self._payload_rx = now
        if forward and self.forwarder is not None:
            self.forwarder.on_frame(frame)
        if changed[0] or changed[1]:
            self.measurements += 1
            self.last_rx_s = now
        self.updated.set()

    def states(self) -> tuple[VehicleState | None, VehicleState | None]:
        return self._tracker.states()

    def payload(self) -> BodyRecord | None:
        return self._payload

    def age_s(self) -> float:
        return self._clock() - min(self._rx)

    def payload_age_s(self) -> float | None:
        """Wall-clock age of the payload body's latest measurement [s] (None: never tracked, so
        not configured or not streamed; inf cannot occur)."""
        return None if self._payload is None else self._clock() - self._payload_rx

    async def close(self) -> None:
        self.listener = None
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._task
        await self.source.close()


def no_frames_waiting() -> bool:
    """For a source that cannot tell whether frames are waiting: none."""
    return False
