"""When the live loop wakes: an even control schedule, phase-locked to the measurements.

Two wishes pull apart. The control cycles should come on an even schedule whatever the
motion-capture rate (120 Hz frames into a 100 Hz loop must not give gaps of 8.3 and 16.7 ms),
and a frame should be acted on as soon as it arrives (a frame that waits most of a period for
the next tick adds that wait to the loop's latency). :class:`TickPlanner` gives both:

* the ticks are ``period_s`` apart; the loop wakes at a tick if a new measurement is waiting,
  else on the first one to arrive up to ``slack`` after the tick (none: the turn runs without
  a cycle); locked (below), a measurement arriving up to ``slack`` before the tick wakes it too;
* when the measurement interval is a whole fraction of the period (250 Hz frames into a 250 Hz
  loop, 500 Hz into 250 Hz...) the next tick is put one period after the newest measurement's
  arrival, so that the frames land on the ticks and a cycle runs as a frame arrives. A frame
  that comes early or late (the server's own jitter: its timer, a busy machine) is still taken
  as it arrives: at the control rate every frame is (the cycles are as even as the frames, and
  as many), at a multiple of it one that came at least a period less half a frame interval
  after the one the last turn saw (not the frames between two ticks);
* otherwise the ticks stay on their even grid and each cycle uses the newest measurement.

Pure: wall times are given to it (seconds on a monotonic clock); :mod:`groundstation.runtime.flight`
does the waiting.
"""

from __future__ import annotations

import math
from collections import deque

LOCK_TOLERANCE = 0.05
"""Period / measurement interval this close to a whole number (relative) locks the ticks to frames."""

SLACK_OF_PERIOD = 0.2
"""The window around a tick in which a measurement's arrival wakes the loop, in periods."""

LEAD_OF_INTERVAL = 0.5
"""Locked: a measurement arriving this much of a measurement interval before its due time (one
period after the one the last turn saw) is taken at once."""


class TickPlanner:
    """The live loop's ticks (see the module docstring).

    Args:
        period_s: the control period [s].
        history: loop turns over which the measurement interval is estimated.
    """

    def __init__(self, period_s: float, *, history: int = 64) -> None:
        self.period_s = period_s
        self.slack_s = SLACK_OF_PERIOD * period_s
        self.next_tick_s = math.nan
        self._turn_rx_s = math.nan  # arrival of the newest measurement at the last turn [s]
        self._counts: deque[tuple[float, int]] = deque(maxlen=history)

    def observe(self, now_s: float, measurements: int) -> None:
        """The source's measurement count at a loop turn (for the interval estimate)."""
        if measurements >= 0 and (not self._counts or measurements >= self._counts[-1][1]):
            self._counts.append((now_s, measurements))

    @property
    def measurement_interval_s(self) -> float:
        """The measurements' mean interval over the recent turns [s] (NaN: not known yet)."""
        if len(self._counts) < 8:
            return math.nan
        (t0, c0), (t1, c1) = self._counts[0], self._counts[-1]
        return (t1 - t0) / (c1 - c0) if c1 - c0 >= 4 and t1 > t0 else math.nan

    @property
    def locked(self) -> bool:
        """Whether the ticks follow the measurements' arrival (their interval divides the period)."""
        interval = self.measurement_interval_s
        if not interval > 0.0:
            return False
        ratio = self.period_s / interval
        whole = round(ratio)
        return whole >= 1 and abs(ratio / whole - 1.0) <= LOCK_TOLERANCE

    def due_now(self, now_s: float) -> bool:
        """Whether the loop is so late (or not started) that it should run at once, re-anchored."""
        return not math.isfinite(self.next_tick_s) or now_s - self.next_tick_s > self.period_s

    def wake_at(self, now_s: float, pending: bool, newest_rx_s: float = math.nan) -> float:
        """When to wake [s], given whether a measurement newer than the last cycle's is waiting
        (``pending``) and when the newest arrived (``newest_rx_s`` [s], NaN: unknown): at the
        tick if one is waiting; locked, at once if the frames come at the control rate, or if it
        arrived within ``slack`` of the tick or at least a period less half a frame interval
        after the newest of the last turn, else ``slack`` after the tick (the frame due at the
        tick is late: wait for it); none waiting, ``slack`` after the tick. The caller wakes
        earlier on an arrival and asks again."""
        if not pending:
            return self.next_tick_s + self.slack_s
        if self.locked:
            interval_s = self.measurement_interval_s
            lead_s = LEAD_OF_INTERVAL * interval_s
            if (
                round(self.period_s / interval_s) == 1
                or newest_rx_s >= self.next_tick_s - self.slack_s
                or newest_rx_s - self._turn_rx_s >= self.period_s - lead_s
                or not math.isfinite(self._turn_rx_s)
            ):
                return now_s  # it arrived around its tick (or late): take it as it arrives
            return self.next_tick_s + self.slack_s  # the frame due at this tick is a little late
        return max(now_s, self.next_tick_s)

    def advance(self, woke_s: float, newest_rx_s: float) -> None:
        """After a turn woken at ``woke_s``: the next tick (``newest_rx_s``: arrival of the newest
        measurement [s], NaN: unknown)."""
        self._turn_rx_s = newest_rx_s
        if self.due_now(woke_s):
            self.next_tick_s = woke_s + self.period_s
            return
        after_frame = newest_rx_s + self.period_s
        if self.locked and math.isfinite(after_frame) and woke_s < after_frame <= woke_s + self.period_s:
            self.next_tick_s = after_frame  # frames land on the ticks
        else:
            self.next_tick_s += self.period_s
            if self.next_tick_s <= woke_s:  # woke late within the window: no tick in the past
                self.next_tick_s = woke_s + self.period_s
