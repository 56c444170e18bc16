"""Link faults of the simulated PX4 instances: packet loss, latency and jitter, silence.

Injected as faults (issue 8) through :class:`LinkFaults`, which the server
(:class:`sitl.px4.server.SitlServer`) asks about every MAVLink message it receives (``uplink``:
ground station -> vehicle) and every one it sends (``downlink``: vehicle -> ground station), on
every link of that vehicle (API and GCS alike: a radio fault hits both). Times are on the
*simulated* clock, so a lockstep flight sees the same faults as a real-time one:

* loss: each message is dropped with the configured probability (one seeded generator, so a run
  is repeatable given the same message sequence);
* latency: each message is held ``latency_s + uniform(0, jitter_s)`` [s] and delivered in the
  order it came (a later message never overtakes an earlier one on the same vehicle and direction);
* silence: nothing passes for the window.

Each fault lasts for its window (``duration_s``; None: for the rest of the run); a new fault of the
same kind on the same vehicle and direction replaces the previous one. Counters per vehicle and
direction tell what happened (tests).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

UPLINK = "uplink"
DOWNLINK = "downlink"
BOTH = "both"
DIRECTIONS = (UPLINK, DOWNLINK)


def directions_of(direction: str) -> tuple[str, ...]:
    """``uplink``, ``downlink`` or ``both`` -> the directions it names."""
    if direction == BOTH:
        return DIRECTIONS
    if direction not in DIRECTIONS:
        raise ValueError(f"direction: must be uplink, downlink or both, got {direction!r}")
    return (direction,)


@dataclass
class LinkCounters:
    """What the faults did to one vehicle's messages in one direction."""

    passed: int = 0
    dropped: int = 0
    silenced: int = 0
    delayed: int = 0


@dataclass
class _Window:
    start_s: float
    end_s: float  # math.inf: for the rest of the run

    def covers(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.end_s


@dataclass
class _Loss(_Window):
    probability: float


@dataclass
class _Latency(_Window):
    latency_s: float
    jitter_s: float


class LinkFaults:
    """The link faults of ``vehicles`` vehicles (see the module docstring).

    Args:
        vehicles: number of vehicles.
        seed: seed of the loss and jitter draws.
    """

    def __init__(self, vehicles: int, seed: int = 0) -> None:
        self._rng = random.Random(seed)
        self._n = vehicles
        self._loss: dict[tuple[int, str], _Loss] = {}
        self._latency: dict[tuple[int, str], _Latency] = {}
        self._silence: dict[tuple[int, str], _Window] = {}
        self._last_due: dict[tuple[int, str], float] = {}
        self.counters: dict[tuple[int, str], LinkCounters] = {
            (v, d): LinkCounters() for v in range(vehicles) for d in DIRECTIONS
        }
        self.active = False
        """Whether any fault was ever set (the server's fast path skips the rest when not)."""

    # ------------------------------------------------------------------ setting faults
    def set_loss(self, vehicle: int, direction: str, percent: float, now_s: float, duration_s: float | None) -> None:
        """Drop ``percent`` [0, 100] % of the messages from ``now_s`` for ``duration_s`` [s]."""
        p = float(percent)
        if not 0.0 <= p <= 100.0:
            raise ValueError(f"percent: must be in [0, 100], got {percent!r}")
        for key in self._keys(vehicle, direction):
            self._loss[key] = _Loss(now_s, _end(now_s, duration_s), p / 100.0)
        self.active = True

    def set_latency(
        self,
        vehicle: int,
        direction: str,
        latency_s: float,
        jitter_s: float,
        now_s: float,
        duration_s: float | None,
    ) -> None:
        """Delay messages by ``latency_s`` + uniform(0, ``jitter_s``) [s] from ``now_s``."""
        lat, jit = float(latency_s), float(jitter_s)
        if not (math.isfinite(lat) and lat >= 0.0 and math.isfinite(jit) and jit >= 0.0):
            raise ValueError(f"latency_s, jitter_s: must be finite and >= 0, got {latency_s!r}, {jitter_s!r}")
        for key in self._keys(vehicle, direction):
            self._latency[key] = _Latency(now_s, _end(now_s, duration_s), lat, jit)
        self.active = True

    def silence(self, vehicle: int, direction: str, now_s: float, duration_s: float) -> None:
        """Let nothing through from ``now_s`` for ``duration_s`` [s]."""
        d = float(duration_s)
        if not (math.isfinite(d) and d > 0.0):
            raise ValueError(f"duration_s: must be > 0, got {duration_s!r}")
        for key in self._keys(vehicle, direction):
            self._silence[key] = _Window(now_s, now_s + d)
        self.active = True

    # ------------------------------------------------------------------ asking
    def admit(self, vehicle: int, direction: str, now_s: float) -> float | None:
        """When a message of ``vehicle`` in ``direction`` offered at ``now_s`` is delivered [s;
        simulated time], or None if it is lost (silence or loss)."""
        if not self.active:
            return now_s
        key = (vehicle, direction)
        c = self.counters[key]
        window = self._silence.get(key)
        if window is not None and window.covers(now_s):
            c.silenced += 1
            return None
        loss = self._loss.get(key)
        if loss is not None and loss.covers(now_s) and self._rng.random() < loss.probability:
            c.dropped += 1
            return None
        due = now_s
        lat = self._latency.get(key)
        if lat is not None and lat.covers(now_s):
            due = now_s + lat.latency_s + (self._rng.uniform(0.0, lat.jitter_s) if lat.jitter_s > 0.0 else 0.0)
        due = max(due, self._last_due.get(key, -math.inf))  # in order
        self._last_due[key] = due
        if due > now_s:
            c.delayed += 1
        else:
            c.passed += 1
        return due

    def silent(self, vehicle: int, direction: str, now_s: float) -> bool:
        """Whether the link is silenced now (for status read-outs)."""
        window = self._silence.get((vehicle, direction))
        return window is not None and window.covers(now_s)

    def _keys(self, vehicle: int, direction: str) -> list[tuple[int, str]]:
        if not (isinstance(vehicle, int) and not isinstance(vehicle, bool) and 0 <= vehicle < self._n):
            raise ValueError(f"vehicle: must be 0..{self._n - 1}, got {vehicle!r}")
        return [(vehicle, d) for d in directions_of(direction)]


def _end(now_s: float, duration_s: float | None) -> float:
    if duration_s is None:
        return math.inf
    d = float(duration_s)
    if not (math.isfinite(d) and d > 0.0):
        raise ValueError(f"duration_s: must be > 0 or None, got {duration_s!r}")
    return now_s + d
