"""Mocap forwarding: each vehicle's own pose sent to it, rate-limited (PX4 needs it to fly indoors)."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field

from groundstation.link.errors import SetpointError
from groundstation.link.vehicle import VehicleLink
from groundstation.mocap.types import MocapFrame, MocapSource

log = logging.getLogger("groundstation.mocap")


@dataclass
class ForwardStats:
    sent: dict[str, int] = field(default_factory=dict)
    skipped_rate: int = 0  # frames within the rate limit
    missing: int = 0  # body not tracked in a frame
    refused: int = 0  # non-finite pose (SetpointError)


class MocapForwarder:
    """Send ``frame.bodies[name]`` to ``links[name]`` at most ``rate_hz`` times per second.

    The limit is applied on capture time (``frame.t_s``), so the output rate follows the mocap
    clock, not scheduling jitter: a 120 Hz stream with ``rate_hz=30`` sends every 4th frame. PX4's
    EKF2 wants 30-50 Hz. Untracked bodies are not sent (the vehicle times the vision source out).
    """

    def __init__(self, links: Mapping[str, VehicleLink], *, rate_hz: float = 30.0) -> None:
        if not 1.0 <= rate_hz <= 200.0:
            raise ValueError(f"rate_hz: must be in [1, 200], got {rate_hz}")
        self.links = dict(links)
        self.rate_hz = rate_hz
        self.stats = ForwardStats(sent={name: 0 for name in self.links})
        self._last: dict[str, float] = {}

    def on_frame(self, frame: MocapFrame) -> int:
        """Forward what is due from one frame; returns the number of messages sent."""
        n = 0
        min_gap = 0.9 / self.rate_hz
        for name, link in self.links.items():
            pose = frame.bodies.get(name)
            if pose is None:
                self.stats.missing += 1
                continue
            last = self._last.get(name)
            if last is not None and 0.0 <= frame.t_s - last < min_gap:
                self.stats.skipped_rate += 1
                continue
            try:
                link.send_vision_pose(frame.t_s, pose.pos_m, pose.quat_wxyz)
            except SetpointError as exc:
                self.stats.refused += 1
                log.warning("mocap forward: %s", exc)
                continue
            self._last[name] = frame.t_s
            self.stats.sent[name] += 1
            n += 1
        return n

    async def run(self, source: MocapSource) -> None:
        """Forward every frame of ``source`` until it ends (cancel to stop)."""
        async for frame in source:
            self.on_frame(frame)
