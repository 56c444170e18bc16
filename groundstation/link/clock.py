"""Mapping a vehicle's clock onto the ground station's monotonic timeline.

Two estimates, both of ``offset = t_local - t_vehicle`` [s]:

* :class:`ClockMapper` (used for telemetry timestamps): every message stamped by the vehicle
  (``time_boot_ms``, ``time_usec``) received at local time ``t_rx`` gives the bound
  ``offset <= t_rx - t_vehicle`` (latency is never negative). The minimum over a sliding window
  is the estimate, so a mapped time is late by at most the smallest latency seen in the window
  (~0.1 ms on loopback, a few ms on a radio). A jump of more than ``jump_s`` (vehicle reboot, clock
  step) restarts the window.
* :class:`TimesyncEstimator` (TIMESYNC round trips): ``offset = (t_send + t_recv)/2 - t_vehicle``
  with the round-trip time; kept for diagnostics (``rtt_s``), as a cross-check, and for the live
  loop-latency estimate (``rtt_median_s``: half of it is the link's one-way latency,
  :mod:`groundstation.runtime.latency`). PX4 uses our answers to *its* TIMESYNC requests to map
  the timestamps of the vision messages we send.
"""

from __future__ import annotations

import math
from collections import deque


class ClockMapper:
    """Sliding-window minimum of ``t_rx - t_vehicle``."""

    def __init__(self, window_s: float = 10.0, jump_s: float = 1.0) -> None:
        self.window_s = window_s
        self.jump_s = jump_s
        self._win: deque[tuple[float, float]] = deque()  # (t_rx, sample), samples increasing
        self.resets = 0

    def observe(self, t_vehicle_s: float, t_rx_s: float) -> None:
        if not (math.isfinite(t_vehicle_s) and math.isfinite(t_rx_s)):
            return
        sample = t_rx_s - t_vehicle_s
        if self._win and abs(sample - self._win[0][1]) > self.jump_s:
            self._win.clear()
            self.resets += 1
        while self._win and self._win[-1][1] >= sample:
            self._win.pop()
        self._win.append((t_rx_s, sample))
        while len(self._win) > 1 and self._win[0][0] < t_rx_s - self.window_s:
            self._win.popleft()

    @property
    def offset_s(self) -> float | None:
        """``t_local - t_vehicle`` [s], or None before the first sample."""
        return self._win[0][1] if self._win else None

    def to_local(self, t_vehicle_s: float) -> float | None:
        off = self.offset_s
        return None if off is None else t_vehicle_s + off


class TimesyncEstimator:
    """Offset and round-trip time from TIMESYNC exchanges, keeping the lowest-RTT recent sample."""

    def __init__(self, keep: int = 16) -> None:
        self._samples: deque[tuple[float, float]] = deque(maxlen=keep)  # (rtt, offset)

    def observe(self, t_send_s: float, t_vehicle_s: float, t_recv_s: float) -> None:
        rtt = t_recv_s - t_send_s
        if rtt < 0 or not math.isfinite(rtt):
            return
        self._samples.append((rtt, 0.5 * (t_send_s + t_recv_s) - t_vehicle_s))

    @property
    def rtt_s(self) -> float | None:
        """The lowest round-trip time of the recent exchanges [s] (None: none yet)."""
        return min(s[0] for s in self._samples) if self._samples else None

    @property
    def rtt_median_s(self) -> float | None:
        """The median round-trip time of the recent exchanges [s] (None: none yet): twice the
        typical one-way latency of the link, for the live loop-latency estimate."""
        if not self._samples:
            return None
        rtts = sorted(s[0] for s in self._samples)
        n = len(rtts)
        return rtts[n // 2] if n % 2 else 0.5 * (rtts[n // 2 - 1] + rtts[n // 2])

    @property
    def offset_s(self) -> float | None:
        """``t_local - t_vehicle`` [s] from the best (lowest RTT) of the recent exchanges."""
        return min(self._samples)[1] if self._samples else None

    @property
    def count(self) -> int:
        return len(self._samples)
