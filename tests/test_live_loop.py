"""The live loop on the ground station's own clock (``groundstation fly`` without
``--vehicle-clock``), against fake links and a fake motion-capture stream in-process, no sockets:

* a burst of queued frames: the next cycle acts on the newest, the older ones are dropped (counted),
  and the cycle logs the measurement's age from capture, the wait included;
* a stalled loop is reported (``failsafe: stall``) and no setpoint is sent after the stall;
* while measurements are late nothing is re-sent (no stale command repeated), and when they stay
  away the flight goes to AUTO.LAND;
* a failsafe hold: the plan pauses, space cannot resume it, ``r`` resumes only once the cause has
  cleared.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.cycle import CycleSnapshot
from groundstation.link.px4 import LandedState
from groundstation.log.flightlog import read_timeseries
from groundstation.mission import load_mission
from groundstation.mission.flightplan import OperatorAction
from groundstation.mocap.types import BodyPose, MocapFrame, QueuedSource
from groundstation.runtime.failsafe import Action, FaultClass
from groundstation.runtime.flight import FlyOptions, LiveFlight
from groundstation.runtime.sources import MocapStateSource
from groundstation.setup import resolve_setup

BASE = load_pair_config(DEFAULT_LIVE_CONFIG)
# These flights run on the wall clock of a shared, slow machine: the timing faults (age, overrun,
# stall) get bounds far beyond anything but a deliberate stall, so that only the fault under test acts.
CFG = dataclasses.replace(
    BASE,
    failsafe=dataclasses.replace(
        BASE.failsafe, age_failsafe_periods=1e4, cycle_failsafe_periods=1e4, stall_timeout_s=5.0, warn_repeat_s=60.0
    ),
)
CONTROLLER = load_controller("adaptive")
HALF_BAR = CFG.payload.bar_length_m / 2
FRAME_DT = 1.0 / 120.0

MISSION = """\
name: live-loop-hold
segments:
  - type: hold
    duration_s: 30.0
    position_m: [0.0, 0.0, 0.6]
"""


class FakeTimesync:
    rtt_median_s = math.nan


class FakeLink:
    """A vehicle that is always there, in OFFBOARD, armed; it records every setpoint (wall time)."""

    def __init__(self, name: str) -> None:
        self.who = name
        self.heartbeat_age_s = 0.1
        self.mode: str | None = "OFFBOARD"
        self.armed: bool | None = True
        self.connected = True
        self.landed_state = LandedState.IN_AIR
        self.timesync = FakeTimesync()
        self.sent: list[float] = []

    async def close(self) -> None:
        pass

    def prepare_attitude_setpoint(self, cmd: Any, autopilot: Any) -> tuple[None, bytes]:
        assert all(math.isfinite(x) for x in (cmd.roll_rad, cmd.pitch_rad, cmd.yaw_rad))
        return None, b""

    def send_prepared_setpoint(self, packet: bytes) -> None:
        self.sent.append(time.monotonic())

    def send_attitude_setpoint(self, cmd: Any, autopilot: Any) -> None:
        self.send_prepared_setpoint(self.prepare_attitude_setpoint(cmd, autopilot)[1])


class Mocap:
    """A motion-capture stream the test drives: frames of both vehicles resting at the bar ends."""

    def __init__(self) -> None:
        self.source = QueuedSource(queue_size=64)
        self.offset_m = np.zeros(3)  # added to vehicle 1 (a formation fault)
        self.frames = 0

    def frame(self, t_capture: float) -> MocapFrame:
        q = np.array([1.0, 0.0, 0.0, 0.0])
        bodies = {
            "vehicle0": BodyPose(np.array([-HALF_BAR, 0.0, 0.0]), q),
            "vehicle1": BodyPose(np.array([HALF_BAR, 0.0, 0.0]) + self.offset_m, q),
        }
        self.frames += 1
        return MocapFrame(t_capture, bodies, frame_number=self.frames)

    def publish(self, t_capture: float) -> MocapFrame:
        f = self.frame(t_capture)
        self.source._publish(f)
        return f


async def stream(mocap: Mocap, stop: asyncio.Event, paused: Callable[[], bool]) -> None:
    """120 Hz frames, captured 2 ms before they are published, unless ``paused()``."""
    while not stop.is_set():
        if not paused():
            mocap.publish(time.monotonic() - 0.002)
        await asyncio.sleep(FRAME_DT)


def _flight(tmp_path: Path, config: Any = CFG, **options: Any) -> tuple[LiveFlight, Mocap]:
    path = tmp_path / "mission.yaml"
    path.write_text(MISSION, encoding="utf-8")
    setup = resolve_setup(config, CONTROLLER, load_mission(path), simulated=False)
    flight = LiveFlight(FlyOptions(setup, log_dir=tmp_path / "log", vehicle_clock=False, **options))
    flight.links = (FakeLink("uav1"), FakeLink("uav2"))  # type: ignore[assignment]
    return flight, Mocap()


async def _start(flight: LiveFlight, mocap: Mocap) -> None:
    assert flight.links is not None
    flight.source = MocapStateSource(mocap.source, flight.links, estimator=CFG.estimator, forward_rate_hz=None)
    t = time.monotonic()
    for k in range(3):  # two samples make a velocity estimate
        mocap.publish(t - 0.02 + k * FRAME_DT)
    await asyncio.sleep(0.01)
    flight.open_log()


def _run(main: Any, timeout_s: float = 30.0) -> Any:
    async def bounded() -> Any:
        return await asyncio.wait_for(main, timeout_s)

    return asyncio.run(bounded())


def _sends(flight: LiveFlight) -> list[float]:
    assert flight.links is not None
    return flight.links[0].sent  # type: ignore[attr-defined,no-any-return]


def test_a_burst_of_queued_frames_the_cycle_acts_on_the_newest_and_logs_its_age(tmp_path: Path) -> None:
    flight, mocap = _flight(tmp_path)
    burst: dict[str, Any] = {}
    snapshots: list[CycleSnapshot] = []

    async def main() -> str | None:
        await _start(flight, mocap)
        stop = asyncio.Event()
        # the stream pauses from the burst until the cycle after it (so that cycle has only the burst)
        feeder = asyncio.get_running_loop().create_task(
            stream(mocap, stop, lambda: "times" in burst and "after" not in burst)
        )

        def on_cycle(s: CycleSnapshot) -> None:
            snapshots.append(s)
            if s.cycles == 60 and "times" not in burst:
                # The loop is held up (another process takes the core) while 12 frames queue up;
                # they are delivered together, the newest captured 30 ms ago.
                time.sleep(0.12)
                now = time.monotonic()
                times = [now - 0.030 - (11 - k) * FRAME_DT for k in range(12)]
                burst["times"] = times
                burst["dropped_before"] = flight.stats.dropped_frames
                for t in times:
                    mocap.publish(t)
                burst["published"] = now
            elif "times" in burst and "after" not in burst:
                burst["after"] = s
            elif s.cycles == 75:
                flight.request(OperatorAction.KILL)

        flight.on_cycle = on_cycle
        try:
            return await flight.run()
        finally:
            stop.set()
            await feeder
            await flight.close()

    reason = _run(main())
    assert reason == "operator kill", reason
    times = burst["times"]
    series = read_timeseries(tmp_path / "log")
    meas_t = series["meas0_t_s"]
    acted = [k for k, t in enumerate(meas_t) if t in times]
    assert len(acted) == 1, [meas_t[k] for k in acted]  # one cycle on the burst, not one per frame
    k = acted[0]
    assert meas_t[k] == times[-1]  # ... on its newest frame
    age = series["measurement_age_s"][k]
    assert 0.030 <= age < 0.030 + 0.5, age  # from capture: the 30 ms before it arrived are in it
    assert math.isfinite(series["measurement_age_s"][k - 1]) and series["measurement_age_s"][k - 1] < age
    assert flight.stats.dropped_frames - burst["dropped_before"] >= 11
    assert burst["after"].dropped_frames >= 11 and math.isfinite(burst["after"].measurement_age_ms)
    # the loop's summary says it too
    flight.log_loop_summary()
    summary = flight.stats.summary()
    assert summary.dropped_frames >= 11 and summary.age_max_ms >= 30.0
    # 120 Hz frames into a 100 Hz loop: cycles on the period, not one per frame
    assert len(series["t_s"]) <= 1.1 * 100 * (series["t_s"][-1] - series["t_s"][0]) + 5


def test_frames_at_the_control_rate_run_their_cycle_in_the_callback_that_delivers_them(tmp_path: Path) -> None:
    """Phase-locked (100 Hz frames, 100 Hz loop): a frame's setpoints are out when its
    ``_publish`` returns (no task wake-up in between); a frame published while a newer one waits
    in the socket runs no cycle (that one's callback comes next)."""
    flight, mocap = _flight(tmp_path)
    direct: list[bool] = []
    waiting = {"now": False}

    async def main() -> str | None:
        await _start(flight, mocap)
        assert flight.source is not None
        flight.source.frames_waiting = lambda: waiting["now"]  # type: ignore[attr-defined]
        loop = asyncio.get_running_loop()

        async def feed() -> None:
            period = 1.0 / CFG.control_rate_hz
            t0 = time.monotonic() + 0.05
            for k in range(160):  # on an absolute grid: the mean interval is the period
                await asyncio.sleep(max(t0 + k * period - time.monotonic(), 0.0))
                waiting["now"] = 120 <= k < 130  # a newer frame is (said to be) waiting
                before = len(_sends(flight))
                mocap.publish(time.monotonic() - 0.002)
                direct.append(len(_sends(flight)) > before)
            flight.request(OperatorAction.KILL)

        feeder = loop.create_task(feed())
        try:
            return await flight.run()
        finally:
            await feeder
            await flight.close()

    reason = _run(main())
    assert reason == "operator kill", reason
    locked = direct[40:120]  # once the interval is known (a few dozen frames)
    assert sum(locked) >= 0.8 * len(locked), direct  # nearly every frame: its cycle ran at once
    assert not any(direct[120:130]), direct[120:130]  # not on a frame a newer one supersedes


def test_a_stalled_loop_is_reported_and_sends_nothing_more(tmp_path: Path) -> None:
    stall = dataclasses.replace(CFG, failsafe=dataclasses.replace(CFG.failsafe, stall_timeout_s=0.5))
    flight, mocap = _flight(tmp_path, stall, state_timeout_s=5.0)  # only the stall, not the stale state
    stalled: dict[str, Any] = {}

    async def main() -> str | None:
        await _start(flight, mocap)
        stop = asyncio.Event()
        feeder = asyncio.get_running_loop().create_task(stream(mocap, stop, lambda: False))

        def on_cycle(s: CycleSnapshot) -> None:
            if s.cycles == 40 and not stalled:
                stalled["sends"] = len(_sends(flight))
                time.sleep(1.0)  # the ground station's loop stalls (blocked), beyond stall_timeout_s

        flight.on_cycle = on_cycle
        try:
            return await flight.run()
        finally:
            stop.set()
            await feeder
            await flight.close()

    reason = _run(main())
    assert reason is not None and "loop stalled" in reason and "streaming stopped" in reason, reason
    assert flight.monitor.action is Action.AUTO_LAND
    assert flight.monitor.latched is not None and flight.monitor.latched.fault is FaultClass.STALL
    assert len(_sends(flight)) == stalled["sends"]  # not one setpoint after the stall
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "failsafe: stall: ground station loop stalled for" in events and "-> auto_land" in events
    assert '"fault": "stall"' in (tmp_path / "log" / "failsafe.json").read_text(encoding="utf-8")


def test_late_measurements_nothing_is_repeated_and_lost_ones_land(tmp_path: Path) -> None:
    flight, mocap = _flight(tmp_path)
    gaps: dict[str, Any] = {}

    async def main() -> str | None:
        await _start(flight, mocap)
        stop = asyncio.Event()

        def paused() -> bool:
            now = time.monotonic()
            return any(a <= now < b for a, b in gaps.get("windows", []))

        feeder = asyncio.get_running_loop().create_task(stream(mocap, stop, paused))

        def on_cycle(s: CycleSnapshot) -> None:
            if s.cycles == 40 and not gaps:
                now = time.monotonic()
                # a 0.25 s dropout (below the state timeout), then one that does not end
                gaps["windows"] = [(now, now + 0.25), (now + 0.6, math.inf)]

        flight.on_cycle = on_cycle
        try:
            return await flight.run()
        finally:
            stop.set()
            await feeder
            await flight.close()

    reason = _run(main())
    assert reason is not None and "motion capture: no fresh measurement" in reason, reason
    (a, b), (c, _) = gaps["windows"]
    sends = np.asarray(_sends(flight))
    # during each dropout, nothing is sent beyond the cycle on the last frame before it
    assert np.count_nonzero((sends > a + 0.05) & (sends < b)) == 0
    assert np.count_nonzero(sends > c + 0.05) == 0
    assert np.count_nonzero((sends > b) & (sends < c)) > 5  # the flight went on in between
    assert flight.stats.keep_alive_sends == 0
    assert flight.monitor.latched is not None and flight.monitor.latched.fault is FaultClass.STATE


def test_a_failsafe_hold_resumes_only_by_r_once_cleared(tmp_path: Path) -> None:
    flight, mocap = _flight(tmp_path)
    steps: dict[str, Any] = {}
    phases: list[tuple[int, str]] = []

    async def main() -> str | None:
        await _start(flight, mocap)
        stop = asyncio.Event()
        feeder = asyncio.get_running_loop().create_task(stream(mocap, stop, lambda: False))

        def on_cycle(s: CycleSnapshot) -> None:
            phases.append((s.cycles, s.phase))
            n = s.cycles
            # vehicle 1 drifts 0.5 m away (1.95 m apart for a 1.45 m bar) and back, slowly
            # enough that its speed stays within the limit
            ramp = min(max(n - 30, 0), 40) / 40 - min(max(n - 90, 0), 40) / 40
            mocap.offset_m = np.array([0.5 * ramp, 0.0, 0.0])
            if n == 80:
                steps["held"] = s.failsafe
                flight.request(OperatorAction.TOGGLE_PAUSE)  # space: refused in a failsafe hold
                flight.request(OperatorAction.RECOVER)  # r: refused, the cause is still there
            elif n == 150:
                assert s.phase == "paused"  # nothing resumed by itself
                flight.request(OperatorAction.RECOVER)
            elif n == 180:
                flight.request(OperatorAction.KILL)

        flight.on_cycle = on_cycle
        try:
            return await flight.run()
        finally:
            stop.set()
            await feeder
            await flight.close()

    reason = _run(main())
    assert reason == "operator kill"
    by_cycle = dict(phases)
    assert by_cycle[29] == "takeoff" and by_cycle[75] == "paused" and by_cycle[149] == "paused"
    assert by_cycle[170] == "takeoff", phases[145:175]  # resumed
    assert steps["held"].startswith("HOLD: formation: vehicles 1.8"), steps  # past the 0.35 m tolerance
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "failsafe: formation: vehicles 1.8" in events and "m apart for a 1.45 m bar -> hold" in events
    assert "failsafe: plan: pause: formation holding the payload" in events
    assert "operator: pause/resume refused: failsafe hold" in events
    assert "failsafe: resume refused: formation" in events
    assert "failsafe: resume by operator" in events and "operator: resume after" in events


@pytest.mark.parametrize("pct, action", [(25.0, Action.NONE), (12.0, Action.LAND)])
def test_low_battery_warns_then_lands_the_formation(tmp_path: Path, pct: float, action: Action) -> None:
    flight, mocap = _flight(tmp_path)

    async def main() -> str | None:
        await _start(flight, mocap)
        stop = asyncio.Event()
        feeder = asyncio.get_running_loop().create_task(stream(mocap, stop, lambda: False))

        def on_cycle(s: CycleSnapshot) -> None:
            if s.cycles == 20:
                flight._battery_pct[1] = pct  # what BATTERY_STATUS said
            elif s.cycles == 60:
                flight.request(OperatorAction.KILL)

        flight.on_cycle = on_cycle
        try:
            return await flight.run()
        finally:
            stop.set()
            await feeder
            await flight.close()

    assert _run(main()) == "operator kill"
    assert flight.monitor.action is action  # a warning changes nothing; a landing is in force
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert f"failsafe: battery: uav2: battery {pct:.0f} % remaining -> {'warn' if pct > 20 else 'land'}" in events
    if action is Action.LAND:
        assert "failsafe: plan: land: land now" in events


def test_natnet_capture_times_include_the_wait_in_the_socket_buffer() -> None:
    """Frames that queued up (read late, all at once) keep their capture time: the server's own
    timestamps mapped onto our clock by the least-delayed frames."""
    from groundstation.mocap.natnet_source import CaptureClock

    clock = CaptureClock(window_s=5.0)
    server0, local0 = 1000.0, 50.0  # the two clocks' origins differ
    for k in range(120):  # 1 s of fresh frames, 2-3 ms transport
        t = k / 120
        assert clock.local_time(server0 + t, local0 + t + 0.002 + 0.001 * (k % 2)) == pytest.approx(
            local0 + t + 0.002, abs=1e-9
        )
    # 20 frames wait 150 ms in the buffer and are read within 1 ms
    t_read = local0 + 1.0 + 20 / 120 + 0.150
    stamped = [clock.local_time(server0 + 1.0 + k / 120, t_read + 0.00005 * k) for k in range(20)]
    captured = [local0 + 1.0 + k / 120 + 0.002 for k in range(20)]
    assert stamped == pytest.approx(captured, abs=1e-9)
    assert t_read - stamped[-1] > 0.150  # the newest one's age includes the wait
    # the server's clock restarts (jumps back 990 s): after a burst of "late" frames the map starts over
    for k in range(40):
        t = 2.0 + k / 120
        last = clock.local_time(10.0 + k / 120, local0 + t + 0.002)
    assert last == pytest.approx(local0 + 2.0 + 39 / 120 + 0.002, abs=1e-6)


def test_the_dashboard_shows_the_failsafe_and_the_measurement_age() -> None:
    import io

    from rich.console import Console

    from groundstation.core.types import VehicleCommand
    from groundstation.cycle import VehicleSnapshot
    from groundstation.dashboard import render

    vehicles = tuple(
        VehicleSnapshot(
            name, "OFFBOARD", True, 0.1, np.array([x, 0.0, 1.4]), VehicleCommand(1.0, 0.0, 0.0, 0.0, thrust=0.5)
        )
        for name, x in (("uav1", -0.7), ("uav2", 0.7))
    )
    snap = CycleSnapshot(
        t_s=9.0,
        mission_t_s=1.0,
        phase="paused",
        q_tilde=np.zeros(6),
        payload_error_m=0.01,
        vehicles=(vehicles[0], vehicles[1]),
        theta_names=("a",),
        theta=(np.zeros(1), np.zeros(1)),
        cycles=900,
        loop_rate_hz=100.0,
        paused=True,
        failsafe="HOLD: formation: vehicles 1.90 m apart for a 1.45 m bar  (r resumes once cleared)",
        measurement_age_ms=12.5,
        dropped_frames=180,
    )
    for s, words in (
        (
            snap,
            (
                "FAILSAFE HOLD: formation: vehicles 1.90 m apart",
                "r resumes once cleared",
                "measurement age 12.5 ms",
                "180 stale dropped",
            ),
        ),
        (dataclasses.replace(snap, failsafe="", measurement_age_ms=math.nan, dropped_frames=0, paused=False), ()),
    ):
        console = Console(record=True, width=120, force_terminal=False, color_system=None, file=io.StringIO())
        console.print(render(s, []))
        text = console.export_text()
        for w in words:
            assert w in text, (w, text)
        if not words:
            assert "FAILSAFE" not in text and "measurement age" not in text and "nan" not in text.lower(), text
