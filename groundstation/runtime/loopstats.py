"""How well the live control loop kept time: cycles, rate, latency, late cycles.

One :class:`LoopStats` per flight. For every cycle the loop books when its setpoints went out and
how late they were: from the measurement that started the cycle to the setpoints on the wire
(when the measurements are stamped on the ground station's monotonic clock), else from the loop's
wake-up to the send (a lockstep simulator's clock is not the wall clock). A cycle is *late* when
that took longer than one control period: the next measurement would already have been due.

At the end of a flight :meth:`LoopStats.summary` gives the log events (``loop: ...``) that
``groundstation log`` reads back as the link statistics of a live flight.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

LOOP_EVENT_PREFIX = "loop: "
"""Every summary event starts with this."""


@dataclass(frozen=True)
class LoopSummary:
    """The loop's statistics over a flight.

    Attributes:
        cycles: control cycles run.
        duration_s: wall time from the first to the last cycle [s].
        rate_hz: measured cycle rate [Hz] (NaN: fewer than two cycles).
        latency_p50_ms, latency_p99_ms, latency_max_ms: measurement (or wake-up) to setpoints [ms].
        late_cycles: cycles later than ``period_ms``.
        period_ms: the control period [ms].
        keep_alive_sends: setpoints re-sent while measurements were late (lockstep only).
        latency_from: ``measurement`` or ``wake-up`` (what the latency is measured from).
        dropped_frames: measurements superseded by a newer one before a cycle used them.
        age_p50_ms, age_p99_ms, age_max_ms: age of the measurement each cycle acted on, from
            capture, queueing included [ms] (NaN: not on the ground station's clock).
    """

    cycles: int
    duration_s: float
    rate_hz: float
    latency_p50_ms: float
    latency_p99_ms: float
    latency_max_ms: float
    late_cycles: int
    period_ms: float
    keep_alive_sends: int
    latency_from: str
    dropped_frames: int = 0
    age_p50_ms: float = math.nan
    age_p99_ms: float = math.nan
    age_max_ms: float = math.nan

    def events(self) -> list[str]:
        """The log events of this summary (one line each, ``loop: ...``)."""
        p = LOOP_EVENT_PREFIX
        age = (
            f"measurement age p50 {self.age_p50_ms:.2f} ms, p99 {self.age_p99_ms:.2f} ms, max {self.age_max_ms:.2f} ms; "
            if math.isfinite(self.age_max_ms)
            else ""
        )
        return [
            f"{p}{self.cycles} cycles in {self.duration_s:.2f} s, {self.rate_hz:.1f} Hz",
            f"{p}latency ({self.latency_from} to setpoints) p50 {self.latency_p50_ms:.2f} ms, "
            f"p99 {self.latency_p99_ms:.2f} ms, max {self.latency_max_ms:.2f} ms",
            f"{p}{self.late_cycles} late cycles (> {self.period_ms:.1f} ms), {self.keep_alive_sends} keep-alive sends",
            f"{p}{age}{self.dropped_frames} stale measurements dropped (superseded before a cycle used them)",
        ]


class LoopStats:
    """Per-cycle timing of the live loop (wall-clock values are given, never read here).

    Args:
        period_s: the control period [s]; a cycle later than this is late.
        latency_from: what the latencies are measured from (for the summary's wording).
        recent: how many recent cycles :attr:`recent_max_ms` looks at.
    """

    def __init__(self, period_s: float, *, latency_from: str = "measurement", recent: int = 100) -> None:
        self.period_s = period_s
        self.latency_from = latency_from
        self.latencies_s: list[float] = []
        self.late = 0
        self.keep_alive_sends = 0
        self.dropped_frames = 0
        self.ages_s: list[float] = []
        self._first_s: float | None = None
        self._last_s: float | None = None
        self._recent: deque[float] = deque(maxlen=recent)

    def cycle(self, sent_s: float, latency_s: float) -> None:
        """Book one cycle whose setpoints went out at wall time ``sent_s`` [s], ``latency_s`` late."""
        if self._first_s is None:
            self._first_s = sent_s
        self._last_s = sent_s
        lat = latency_s if math.isfinite(latency_s) and latency_s >= 0.0 else math.nan
        self.latencies_s.append(lat)
        self._recent.append(lat)
        if lat > self.period_s:
            self.late += 1

    def dropped(self, count: int) -> None:
        """Book ``count`` measurements superseded by a newer one before any cycle used them."""
        self.dropped_frames += count

    def age(self, age_s: float) -> None:
        """Book the age of the measurement a cycle acted on [s] (NaN: not measured)."""
        if math.isfinite(age_s):
            self.ages_s.append(age_s)

    def keep_alive(self) -> None:
        """Book setpoints re-sent without a new measurement."""
        self.keep_alive_sends += 1

    @property
    def cycles(self) -> int:
        return len(self.latencies_s)

    @property
    def recent_max_ms(self) -> float:
        """Worst latency of the recent cycles [ms] (NaN: none measured)."""
        finite = [x for x in self._recent if math.isfinite(x)]
        return 1000.0 * max(finite) if finite else math.nan

    def summary(self) -> LoopSummary:
        lat = np.asarray([x for x in self.latencies_s if math.isfinite(x)], dtype=float) * 1000.0
        span = (self._last_s - self._first_s) if self._first_s is not None and self._last_s is not None else 0.0
        rate = (self.cycles - 1) / span if self.cycles > 1 and span > 0.0 else math.nan

        def pct(q: float) -> float:
            return float(np.percentile(lat, q)) if lat.size else math.nan

        ages = np.asarray(self.ages_s, dtype=float) * 1000.0

        def age_pct(q: float) -> float:
            return float(np.percentile(ages, q)) if ages.size else math.nan

        return LoopSummary(
            self.cycles,
            span,
            rate,
            pct(50),
            pct(99),
            float(lat.max()) if lat.size else math.nan,
            self.late,
            1000.0 * self.period_s,
            self.keep_alive_sends,
            self.latency_from,
            self.dropped_frames,
            age_pct(50),
            age_pct(99),
            float(ages.max()) if ages.size else math.nan,
        )
