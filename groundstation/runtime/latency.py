"""The live loop's latency, measured, and the delay compensation that follows it.

The loop latency is the time from the capture of a measurement to the setpoint computed from it
acting on the autopilot (:mod:`groundstation.core.latency`). A live flight measures both parts on
the ground station's monotonic clock:

* **capture to send**: every cycle knows the capture time of the measurement it stepped on (the
  cycle's time: motion-capture frames are stamped at capture, NatNet's own latency subtracted;
  odometry through the link's clock mapping) and when its setpoints went out;
* **the link**: half the round trip of the MAVLink TIMESYNC exchanges with each vehicle
  (:class:`groundstation.link.clock.TimesyncEstimator`), the slower vehicle's.

:class:`LatencyEstimator` keeps both over a sliding window (medians: one late cycle or a lost
exchange does not move it) and gives ``L = capture-to-send + link``. :class:`HorizonUpdater`
decides when the flight's controller should follow it: a preset with
``delay_compensation.horizon_from_latency`` is re-derived for the measured latency
(:func:`groundstation.core.latency.with_latency`) once the estimate rests on enough cycles and
the derived latency differs from the one in force by more than ``rel_change`` (and
``abs_change_s``), at most every ``min_interval_s``: the runtime computes the number, the core
takes it as its parameters between two cycles.

Both classes are pure: every time is given, none is read.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from groundstation.core.latency import DelayResolution, delay_for_latency, with_latency
from groundstation.core.params import ControllerParams

LOOK_EVERY_S = 0.1
"""The measured latency is compared with the delay compensation's at most this often [s]."""


def _median(values: deque[float]) -> float | None:
    return float(np.median(np.fromiter(values, dtype=float))) if values else None


class LatencyEstimator:
    """Capture -> setpoint acting of the live loop, from per-cycle times and the links' round trips.

    Args:
        window: how many recent cycles (and round trips per link) the medians look at.
        min_cycles: cycles needed before :attr:`latency_s` is given.
    """

    def __init__(self, window: int = 300, min_cycles: int = 50) -> None:
        if window < 1 or min_cycles < 1:
            raise ValueError("window, min_cycles: must be >= 1")
        self.min_cycles = min_cycles
        self._ages: deque[float] = deque(maxlen=window)
        self._rtts: tuple[deque[float], deque[float]] = (deque(maxlen=window), deque(maxlen=window))
        self.cycles = 0
        self.rejected = 0

    def observe_cycle(self, t_capture_s: float, t_sent_s: float) -> None:
        """One cycle: its measurement was captured at ``t_capture_s``, its setpoints went out at
        ``t_sent_s`` (both on the ground station's clock) [s]. A non-finite or negative age (a
        clock that does not match) is counted in :attr:`rejected`, not used."""
        age = t_sent_s - t_capture_s
        if not (math.isfinite(age) and 0.0 <= age < 10.0):
            self.rejected += 1
            return
        self._ages.append(age)
        self.cycles += 1

    def observe_round_trip(self, vehicle: int, rtt_s: float | None) -> None:
        """A round-trip time of vehicle ``vehicle``'s link [s] (None: none measured yet; a
        non-finite or negative one is ignored)."""
        if rtt_s is None or not (math.isfinite(rtt_s) and 0.0 <= rtt_s < 10.0):
            return
        self._rtts[vehicle].append(rtt_s)

    @property
    def capture_to_send_s(self) -> float | None:
        """Median capture -> send of the recent cycles [s]."""
        return _median(self._ages)

    @property
    def link_s(self) -> float | None:
        """Half the median round trip of the slower link [s]; None until both links have one."""
        halves = [_median(r) for r in self._rtts]
        if any(h is None for h in halves):
            return None
        return 0.5 * max(h for h in halves if h is not None)

    @property
    def latency_s(self) -> float | None:
        """The measured loop latency [s]: capture to send plus the link; None until the estimate
        rests on ``min_cycles`` cycles and a round trip of each link."""
        age, link = self.capture_to_send_s, self.link_s
        if self.cycles < self.min_cycles or age is None or link is None:
            return None
        return age + link

    def describe(self) -> str:
        """One line for the operator and the log."""
        age, link, total = self.capture_to_send_s, self.link_s, self.latency_s

        def ms(x: float | None) -> str:
            return "?" if x is None else f"{1000.0 * x:.1f} ms"

        return (
            f"measured loop latency {ms(total)} (capture to send {ms(age)} + link {ms(link)}, "
            f"half the TIMESYNC round trip; {self.cycles} cycles)"
        )


@dataclass(frozen=True)
class HorizonUpdate:
    """A new controller for the measured latency.

    Attributes:
        params: the controller parameters derived for it (``with_latency`` of the preset).
        resolution: the latency, horizon and gain scale they use.
        measured_s: the measured loop latency [s] they were derived from.
    """

    params: ControllerParams
    resolution: DelayResolution
    measured_s: float

    def record(self, from_cycle: int, t_s: float, controller: Any) -> dict[str, Any]:
        """This update as the flight log keeps it (``latency.json``): from which cycle (0-based)
        on, at what plan time [s], the numbers, and the controller (``controller``: its plain
        data) a replay steps with from that cycle on."""
        r = self.resolution
        return {
            "from_cycle": from_cycle,
            "t_s": t_s,
            "measured_latency_s": self.measured_s,
            "latency_s": r.latency_s,
            "horizon_s": r.horizon_s,
            "gain_scale": r.gain_scale,
            "controller": controller,
        }

    def describe(self) -> str:
        r = self.resolution
        return (
            f"delay compensation for the measured loop latency {1000.0 * self.measured_s:.0f} ms: "
            f"latency {1000.0 * r.latency_s:.0f} ms, horizon {1000.0 * r.horizon_s:.0f} ms, "
            f"horizontal gains x{r.gain_scale:.2f}"
        )


class HorizonUpdater:
    """When the flight's delay compensation follows the measured latency (module docstring).

    Args:
        preset: the controller preset as given (``FlightSetup.preset``); it must have
            ``delay_compensation.horizon_from_latency``.
        configured_s: the loop latency the flight started with (``FlightSetup.loop_latency_s``) [s].
        rel_change, abs_change_s: the derived latency must move by more than both to update.
        min_interval_s: at least this long between two updates [s].
    """

    def __init__(
        self,
        preset: ControllerParams,
        configured_s: float,
        *,
        rel_change: float = 0.15,
        abs_change_s: float = 0.01,
        min_interval_s: float = 2.0,
    ) -> None:
        if not preset.delay_compensation.horizon_from_latency:
            raise ValueError("preset: has no delay_compensation.horizon_from_latency")
        self.preset = preset
        self.rel_change = rel_change
        self.abs_change_s = abs_change_s
        self.min_interval_s = min_interval_s
        self.current = delay_for_latency(preset.delay_compensation, configured_s)
        self.updates = 0
        self._last_s = -math.inf

    def update(self, measured_s: float | None, t_s: float) -> HorizonUpdate | None:
        """The new controller if the measured latency ``measured_s`` [s] calls for one at time
        ``t_s`` [s] (any monotonic clock), else None. A latency the delay compensation cannot
        take (its horizon would exceed 1 s) keeps the current one."""
        if measured_s is None or t_s - self._last_s < self.min_interval_s:
            return None
        try:
            res = delay_for_latency(self.preset.delay_compensation, measured_s)
        except ValueError:
            return None
        now = self.current.latency_s
        change = abs(res.latency_s - now)
        if change <= self.abs_change_s or change <= self.rel_change * now:
            return None
        params, _ = with_latency(self.preset, measured_s)
        self.current = res
        self._last_s = t_s
        self.updates += 1
        return HorizonUpdate(params, res, measured_s)


class LatencyFollower:
    """What a live flight does with its latency: measure every cycle and, for a preset with
    ``horizon_from_latency``, hand over a new controller when the measurement calls for one.

    Args:
        preset: the controller preset as given (``FlightSetup.preset``; None: nothing to follow).
        configured_s: the loop latency the flight's controller was derived for
            (``FlightSetup.loop_latency_s``; None: its delay compensation is fixed).
        measure: whether the cycle times are on the ground station's clock (not a lockstep
            simulator's, whose time is not the wall clock): nothing is measured otherwise.
    """

    def __init__(self, preset: ControllerParams | None, configured_s: float | None, *, measure: bool) -> None:
        self.measure = measure
        self.estimator = LatencyEstimator()
        self._next_look_s = -math.inf
        self.updater = (
            HorizonUpdater(preset, configured_s)
            if measure and preset is not None and configured_s is not None
            else None
        )

    def cycle(self, t_capture_s: float, t_sent_s: float, round_trips: tuple[float | None, ...]) -> HorizonUpdate | None:
        """Book one cycle (its measurement's capture time and its send time [s], each link's
        recent round trip [s]); the new controller if one is due."""
        if not self.measure:
            return None
        self.estimator.observe_cycle(t_capture_s, t_sent_s)
        for i, rtt in enumerate(round_trips):
            self.estimator.observe_round_trip(i, rtt)
        if self.updater is None or t_sent_s < self._next_look_s:
            return None
        self._next_look_s = t_sent_s + LOOK_EVERY_S  # the medians cost tens of us: not every cycle
        return self.updater.update(self.estimator.latency_s, t_sent_s)
