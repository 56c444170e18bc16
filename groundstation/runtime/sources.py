"""Where the live ground station's vehicle states come from: motion capture or odometry.

Both sources give, for the control loop, the latest :class:`VehicleState` of each vehicle (world
ENU, timestamped on the measurement clock), the payload pose if it is measured, a wall-clock age,
and an :class:`asyncio.Event` set whenever a new measurement arrives, so that the loop can run as
soon as there is something new (this is what makes lockstep simulation fast).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from collections.abc import Callable
from typing import Any, Protocol

from groundstation.core.estimator import VelocityEstimatorParams
from groundstation.core.quaternion import euler_from_quat
from groundstation.core.types import VehicleState
from groundstation.cycle import PAYLOAD_BODY, VEHICLE_BODIES, MocapStateTracker
from groundstation.link.vehicle import VehicleLink
from groundstation.log.records import BodyRecord
from groundstation.mocap.types import MocapFrame, MocapSource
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
    """Each vehicle's own estimate (ODOMETRY, else LOCAL_POSITION_NED + attitude) over its link."""

    def __init__(self, links: tuple[VehicleLink, VehicleLink]) -> None:
        self.links = links
        self.description = "vehicle odometry"
        self.updated = asyncio.Event()
        self._unsubscribe = [link.connection.subscribe(link.config.system_id, self._on_message) for link in links]

    def _on_message(self, msg: Any, t_rx_s: float) -> None:  # msg: a pymavlink message
        if msg.get_type() in _STATE_MESSAGES:
            self.updated.set()

    def states(self) -> tuple[VehicleState | None, VehicleState | None]:
        return (self.links[0].state(), self.links[1].state())

    def payload(self) -> BodyRecord | None:
        return None

    def age_s(self) -> float:
        return max(min(link.time_since(m) for m in _STATE_MESSAGES) for link in self.links)

    async def close(self) -> None:
        for unsubscribe in self._unsubscribe:
            unsubscribe()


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
        self.updated = asyncio.Event()
        self._clock = clock
        self._tracker = MocapStateTracker(estimator)
        self._payload: BodyRecord | None = None
        self._rx = [-math.inf, -math.inf]
        self.bad_frames = 0
        self.forwarder = (
            MocapForwarder({VEHICLE_BODIES[i]: links[i] for i in range(2)}, rate_hz=forward_rate_hz)
            if forward_rate_hz
            else None
        )
        self._task = asyncio.get_running_loop().create_task(self._run(), name="mocap states")

    async def _run(self) -> None:
        async for frame in self.source:
            try:
                self.on_frame(frame)
            except Exception as exc:  # one bad frame must not end the reader; name it instead
                self.bad_frames += 1
                self.description = f"motion capture (last frame rejected: {exc})"

    def on_frame(self, frame: MocapFrame) -> None:
        """Use one frame (also callable directly, e.g. from a replay)."""
        now = self._clock()
        changed = self._tracker.update([(frame.t_s, frame.bodies)])
        for i in range(2):
            if changed[i]:
                self._rx[i] = now
        pose = frame.bodies.get(PAYLOAD_BODY)
        if pose is not None:
            roll, pitch, yaw = euler_from_quat(pose.quat_wxyz)
            self._payload = BodyRecord(pose.pos_m, (math.nan,) * 3, (roll, pitch, yaw))
        if self.forwarder is not None:
            self.forwarder.on_frame(frame)
        self.updated.set()

    def states(self) -> tuple[VehicleState | None, VehicleState | None]:
        return self._tracker.states()

    def payload(self) -> BodyRecord | None:
        return self._payload

    def age_s(self) -> float:
        return self._clock() - min(self._rx)

    async def close(self) -> None:
        self._task.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await self._task
        await self.source.close()
