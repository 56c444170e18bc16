"""The live loop's tick planner (groundstation.runtime.ticks): an even schedule whatever the
measurement rate, phase-locked to the measurements when their interval divides the period."""

from __future__ import annotations

import itertools
import math
import random

import pytest

from groundstation.runtime.ticks import TickPlanner


def _run(period_s: float, frame_dt_s: float, phase_s: float, *, turns: int = 400, jitter_s: float = 0.0):
    """Simulate the loop's waiting against frames arriving every ``frame_dt_s`` (from ``phase_s``);
    returns (cycle times, the wait of each cycle's newest frame) once settled."""

    rng = random.Random(1)
    frames = [
        phase_s + k * frame_dt_s + rng.uniform(-jitter_s, jitter_s)
        for k in range(int(turns * period_s / frame_dt_s) + 50)
    ]
    ticks = TickPlanner(period_s)
    now, used, count = 0.0, -1, 0
    cycles: list[float] = []
    waits: list[float] = []

    def arrived(t: float) -> int:
        return sum(1 for f in frames if f <= t) - 1  # index of the newest frame by t

    for _ in range(turns):
        count = arrived(now) + 1
        ticks.observe(now, count)
        if not ticks.due_now(now):
            while True:
                newest = arrived(now)
                wake = ticks.wake_at(now, newest > used, frames[newest] if newest >= 0 else math.nan)
                if now >= wake:
                    break
                now = min(wake, next((f for f in frames if f > now), math.inf))  # an arrival wakes it
        newest = arrived(now)
        ticks.advance(now, frames[newest] if newest >= 0 else math.nan)
        if newest > used:
            cycles.append(now)
            waits.append(now - frames[newest])
            used = newest
        now += 1e-5  # the cycle's own cost
    return cycles[100:], waits[100:]


@pytest.mark.parametrize("phase_s", [0.0003, 0.0017, 0.0031])
def test_frames_at_the_control_rate_are_acted_on_as_they_arrive(phase_s: float) -> None:
    cycles, waits = _run(1 / 250, 1 / 250, phase_s, jitter_s=0.0002)
    assert max(waits) < 0.0005  # locked: each cycle as its frame arrives (was up to a period)
    gaps = [b - a for a, b in itertools.pairwise(cycles)]
    assert min(gaps) > 0.7 / 250 and max(gaps) < 1.3 / 250


def test_frames_with_a_jitter_beyond_the_slack_are_still_acted_on_as_they_arrive() -> None:
    # a server on a busy machine (its own timer): frames up to +-0.9 ms off a 4 ms grid, so that
    # one can come 1.8 ms earlier than a period after the one before it (the slack is 0.8 ms)
    cycles, waits = _run(1 / 250, 1 / 250, 0.0017, jitter_s=0.0009)
    assert max(waits) < 0.0005  # none waits for the next tick (was up to 1.6 ms)
    assert len(cycles) >= 0.99 * (cycles[-1] - cycles[0]) * 250  # and none is dropped


def test_frames_twice_the_control_rate_lock_too() -> None:
    cycles, waits = _run(1 / 250, 1 / 500, 0.0013)
    assert max(waits) < 0.0003
    gaps = [b - a for a, b in itertools.pairwise(cycles)]
    assert max(abs(g - 1 / 250) for g in gaps) < 1e-4


def test_120_hz_frames_into_a_100_hz_loop_keep_an_even_schedule() -> None:
    cycles, waits = _run(1 / 100, 1 / 120, 0.002)
    gaps = [b - a for a, b in itertools.pairwise(cycles)]
    assert max(abs(g - 0.01) for g in gaps) < 1e-4  # not 8.3 / 16.7 ms
    assert max(waits) < 1 / 120 + 1e-4  # the newest frame, at most one frame old


def test_a_loop_far_behind_runs_at_once_and_re_anchors() -> None:
    ticks = TickPlanner(0.01)
    assert ticks.due_now(0.0)
    ticks.advance(0.0, math.nan)
    assert ticks.next_tick_s == pytest.approx(0.01)
    assert ticks.due_now(0.5)
    ticks.advance(0.5, math.nan)
    assert ticks.next_tick_s == pytest.approx(0.51)
