"""The live ground station (``groundstation fly``) as an operator meets it: links that do not
answer, bad connection strings, failed pre-flight checks, dry runs, and the failsafe landings
(a pilot switching a vehicle to Hold, the motion-capture stream stopping, a NaN from the state
source), against the simulator (two PX4 SITL instances + NatNet) in-process over real UDP on
127.0.0.1, and the dashboard's rendering.

Ports (distinct from tests/test_integration_fly_sitl.py): API 22580+i -> 22540+i,
GCS 22590+i -> 22550, NatNet 22510/22511. Every flight is bounded with ``asyncio.wait_for``.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import io
import math
import socket
import time
from collections.abc import AsyncIterator, Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from loopback import Ports, fly_options, lockstep_sitl, natnet_mocap, run_bounded
from pymavlink.dialects.v20 import common as mavlink2
from rich.console import Console

from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.core.types import VehicleState
from groundstation.cycle import CycleSnapshot
from groundstation.dashboard import render
from groundstation.log.flightlog import read_timeseries
from groundstation.mission import load_mission
from groundstation.runtime import flight as flight_module
from groundstation.runtime.flight import FlightReport, FlyOptions, fly
from groundstation.runtime.sources import OdometrySource
from groundstation.setup import resolve_setup
from sitl.px4.interfaces import Link
from sitl.px4.modes import FlightMode

pytestmark = pytest.mark.mavlink

PORTS = Ports(api_bind=22580, api_remote=22540, gcs_bind=22590, gcs_remote=22550, natnet=22510)
API_BIND, API_REMOTE, GCS_BIND, GCS_REMOTE, NATNET = (
    PORTS.api_bind,
    PORTS.api_remote,
    PORTS.gcs_bind,
    PORTS.gcs_remote,
    PORTS.natnet,
)
URLS = PORTS.urls
CFG = load_pair_config(DEFAULT_LIVE_CONFIG)
CONTROLLER = load_controller("adaptive")
MAV_CMD_DO_SET_MODE = 176

TINY_MISSION = """\
name: tiny-hold
segments:
  - type: hold
    duration_s: 2.0
    position_m: [0.0, 0.0, 0.6]
"""


def _mission(tmp_path: Path, text: str = TINY_MISSION, name: str = "tiny.yaml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return load_mission(path)


def _mocap() -> Any:
    return natnet_mocap(resolve_setup(CFG, CONTROLLER), PORTS)


def _options(mission: Any, tmp_path: Path | None, *, config: Any = None, **kw: Any) -> FlyOptions:
    setup = resolve_setup(config or CFG, CONTROLLER, mission, simulated=False)
    return fly_options(setup, PORTS, None if tmp_path is None else tmp_path / "log", **kw)


class SimWatch:
    """What the simulated vehicles saw and did: every tick's mode, armed flag and height, every
    SET_ATTITUDE_TARGET and COMMAND_LONG that reached them (on any link)."""

    def __init__(self, server: Any) -> None:
        self.server = server
        self.ticks: list[tuple[float, list[FlightMode], list[bool], list[float]]] = []
        self.setpoints: list[list[tuple[tuple[float, ...], float]]] = [[], []]
        self.commands: list[list[tuple[int, tuple[float, ...]]]] = [[], []]
        ticker = server.on_tick
        self.ticker = ticker

        def on_tick(srv: Any) -> None:
            ticker(srv)
            snap = srv.backend.world.snapshot()
            self.ticks.append(
                (
                    snap.t_s,
                    [v.nav_mode for v in srv.vehicles],
                    [v.armed for v in srv.vehicles],
                    [float(snap.vehicles[i].pos_m[2]) for i in range(2)],
                )
            )

        server.on_tick = on_tick
        for i, vehicle in enumerate(server.vehicles):
            original = vehicle.handle_message

            def handle(msg: Any, now_s: float, link: Any = None, *, _i: int = i, _orig: Callable = original) -> Any:
                kind = msg.get_type()
                if kind == "SET_ATTITUDE_TARGET":
                    self.setpoints[_i].append((tuple(float(x) for x in msg.q), float(msg.thrust)))
                elif kind == "COMMAND_LONG":
                    self.commands[_i].append((int(msg.command), (msg.param1, msg.param2, msg.param3)))
                return _orig(msg, now_s, link) if link is not None else _orig(msg, now_s)

            vehicle.handle_message = handle

    @property
    def ever_armed(self) -> list[bool]:
        return [any(t[2][i] for t in self.ticks) or self.server.vehicles[i].armed for i in range(2)]

    def modes_seen(self, i: int) -> set[FlightMode]:
        return {t[1][i] for t in self.ticks}

    def land_commands(self, i: int) -> list[tuple[int, tuple[float, ...]]]:
        return [c for c in self.commands[i] if c[0] == MAV_CMD_DO_SET_MODE and (c[1][1], c[1][2]) == (4.0, 6.0)]

    async def wait_disarmed_on_ground(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if not any(v.armed for v in self.server.vehicles):
                return
            await asyncio.sleep(0.05)


@contextlib.asynccontextmanager
async def running_sitl(
    *, mission: Any = None, lockstep: bool = True, natnet: bool = True, config: Any = CFG
) -> AsyncIterator[SimWatch]:
    async with lockstep_sitl(
        resolve_setup(config, CONTROLLER, mission), PORTS, lockstep=lockstep, natnet=natnet
    ) as server:
        yield SimWatch(server)


_run = run_bounded


def _assert_port_free(port: int) -> None:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind(("127.0.0.1", port))  # the ground station closed its socket
    finally:
        s.close()


# -- 1. nothing answers ----------------------------------------------------------------------


def test_unreachable_vehicles_abort_naming_each_vehicle(tmp_path: Path) -> None:
    """No simulator: both links silent -> aborted, naming name, sysid and URL of both; no log."""
    mission = _mission(tmp_path)
    messages: list[str] = []

    async def main() -> FlightReport:
        return await fly(_options(mission, tmp_path, connect_timeout_s=1.0), on_message=messages.append)

    t0 = time.monotonic()
    report = _run(main(), 10.0)
    assert time.monotonic() - t0 < 5.0
    assert report.outcome == "aborted"
    assert report.checks == [] and report.cycles == 0
    for name, sysid, url in (("uav1", 1, URLS[0]), ("uav2", 2, URLS[1])):
        assert name in report.reason and f"sysid {sysid}" in report.reason and url in report.reason, report.reason
    assert "1 s" in report.reason and report.reason.count("nothing heard on this link") == 2
    assert not (tmp_path / "log").exists()  # the log opens only after the pre-flight checks pass
    for port in (API_REMOTE, API_REMOTE + 1):
        _assert_port_free(port)


def test_one_vehicle_unreachable_names_only_it_and_what_is_heard(tmp_path: Path) -> None:
    """Vehicle 0 answers; vehicle 1's URL points at vehicle 0's port (a typo an operator makes):
    the reason names uav2 (sysid 2) on that URL and says the link hears sysid 1; nothing armed."""
    mission = _mission(tmp_path)

    async def main() -> tuple[FlightReport, SimWatch]:
        async with running_sitl(lockstep=False, natnet=False) as sim:
            report = await fly(
                _options(mission, tmp_path, vehicle_urls=(URLS[0], URLS[0]), connect_timeout_s=1.5, vehicle_clock=False)
            )
            return report, sim

    report, sim = _run(main(), 20.0)
    assert report.outcome == "aborted"
    assert "uav2 (sysid 2)" in report.reason and URLS[0] in report.reason, report.reason
    assert "uav1" not in report.reason.split("uav2", 1)[0], report.reason  # uav1 did answer
    assert "hears sysid(s) [1]" in report.reason.split("uav2 (sysid 2)", 1)[1], report.reason  # what it does hear
    assert sim.ever_armed == [False, False]
    assert all(not sp for sp in sim.setpoints)
    assert not (tmp_path / "log").exists()


# -- 2. bad connection strings ---------------------------------------------------------------


@pytest.mark.parametrize("bad", ["udpin:notaport", "carrier-pigeon:1", "udpin:127.0.0.1:99999"])
def test_bad_connection_string_aborts_naming_it(tmp_path: Path, bad: str) -> None:
    mission = _mission(tmp_path)

    async def main() -> FlightReport:
        return await fly(_options(mission, tmp_path, vehicle_urls=(URLS[0], bad), connect_timeout_s=1.0))

    report = _run(main(), 10.0)
    assert report.outcome == "aborted"
    assert bad in report.reason and "cannot open link" in report.reason, report.reason
    assert report.reason.startswith("uav2 (sysid 2)"), report.reason  # whose link it is
    assert not (tmp_path / "log").exists()
    _assert_port_free(API_REMOTE)  # vehicle 0's link, opened before the bad one, was closed


def test_port_in_use_aborts_naming_the_url(tmp_path: Path) -> None:
    mission = _mission(tmp_path)
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", API_REMOTE + 1))
    try:
        report = _run(fly(_options(mission, tmp_path, connect_timeout_s=1.0)), 10.0)
    finally:
        blocker.close()
    assert report.outcome == "aborted"
    assert URLS[1] in report.reason, report.reason
    _assert_port_free(API_REMOTE)


# -- 3. pre-flight failure -------------------------------------------------------------------


def test_preflight_reads_the_state_age_before_the_slow_mission_check(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """check_mission computes for ~0.5 s without letting the event loop read a frame (task 5:
    0.45 s); the source's age must be the one before it, not that time (a lockstep test flight
    was aborted with motion capture '542 ms' and '717 ms' old)."""
    from groundstation.runtime import preflight

    clock = [100.0]

    class Source:
        description = "motion capture"

        def age_s(self) -> float:
            return clock[0] - 99.99  # a frame 10 ms before the checks started

        def states(self) -> tuple[None, None]:
            return (None, None)

    def slow_check(*args: Any, **kwargs: Any) -> list[Any]:
        clock[0] += 0.7  # the frames the check kept the loop from reading
        return []

    monkeypatch.setattr(preflight, "check_mission", slow_check)
    setup = resolve_setup(
        load_pair_config(DEFAULT_LIVE_CONFIG), load_controller("adaptive"), _mission(tmp_path, TINY_MISSION, "m.yaml")
    )
    checks = preflight.preflight_checks(setup, (), Source(), real_flight=False)  # type: ignore[arg-type]
    fresh = [c for c in checks if "fresh" in c.text]
    assert len(fresh) == 1 and fresh[0].ok, fresh
    assert "(10 ms old)" in fresh[0].text


def test_preflight_fails_when_vehicles_are_not_a_bar_length_apart(tmp_path: Path) -> None:
    """The mission says the bar is 2.2 m; the vehicles sit 1.45 m apart -> aborted, never armed."""
    mission = _mission(tmp_path, TINY_MISSION + "payload:\n  bar_length_m: 2.2\n", "long-bar.yaml")

    async def main() -> tuple[FlightReport, SimWatch]:
        async with running_sitl(lockstep=False, natnet=False) as sim:
            report = await fly(_options(mission, tmp_path, vehicle_clock=False))
            await asyncio.sleep(0.3)
            return report, sim

    report, sim = _run(main(), 30.0)
    assert report.outcome == "aborted", report
    failed = [c for c in report.checks if not c.ok]
    assert len(failed) == 1, report.checks
    assert "1.45 m apart for a 2.20 m bar" in failed[0].text
    assert "1.45 m apart for a 2.20 m bar" in report.reason and report.reason.startswith("pre-flight checks failed")
    assert sim.ever_armed == [False, False]
    assert all(not sp for sp in sim.setpoints)  # not even the idle stream started
    assert not any(c[0] in (400, MAV_CMD_DO_SET_MODE) for cmds in sim.commands for c in cmds)
    assert not (tmp_path / "log").exists()


# -- 4. dry run ------------------------------------------------------------------------------


@pytest.mark.parametrize("source", ["odometry", "mocap"])
def test_dry_run_against_real_time_simulator_checks_and_never_arms(tmp_path: Path, source: str) -> None:
    mission = _mission(tmp_path)

    async def main() -> tuple[FlightReport, SimWatch]:
        async with running_sitl(lockstep=False) as sim:
            report = await fly(
                _options(
                    mission, tmp_path, dry_run=True, vehicle_clock=False, mocap=_mocap() if source == "mocap" else None
                )
            )
            await asyncio.sleep(0.3)
            return report, sim

    report, sim = _run(main(), 30.0)
    assert report.outcome == "checked", (report.reason, report.checks)
    assert report.reason is None and report.cycles == 0
    assert len(report.checks) >= 10
    assert all(c.ok for c in report.checks), report.checks
    joined = "\n".join(str(c) for c in report.checks)
    for what in (
        "uav1 (sysid 1): PX4 autopilot",
        "uav2 (sysid 2): disarmed",
        "1.45 m apart",
        "motion capture fresh" if source == "mocap" else "vehicle odometry fresh",
    ):
        assert what in joined, joined
    assert sim.ever_armed == [False, False]
    assert all(not sp for sp in sim.setpoints)
    assert not any(c[0] in (400, MAV_CMD_DO_SET_MODE) for cmds in sim.commands for c in cmds)
    assert not (tmp_path / "log").exists()


# -- 5-7. failsafes in flight ----------------------------------------------------------------


class QgcLike(asyncio.DatagramProtocol):
    """A ground-control station on the simulator's GCS links (as QGroundControl on UDP 14550):
    records the ACKs and heartbeats it hears and can ask a vehicle for a mode, as a pilot does."""

    def __init__(self) -> None:
        self.mav = mavlink2.MAVLink(None, srcSystem=254, srcComponent=190)
        self.mav.robust_parsing = True
        self.transport: asyncio.DatagramTransport | None = None
        self.acks: list[tuple[int, int, int]] = []  # (sysid, command, result)
        self.modes: dict[int, set[int]] = {1: set(), 2: set()}  # custom_mode heard per sysid

    def connection_made(self, transport: Any) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr: Any) -> None:
        for m in self.mav.parse_buffer(data) or []:
            if m.get_type() == "COMMAND_ACK":
                self.acks.append((m.get_srcSystem(), m.command, m.result))
            elif m.get_type() == "HEARTBEAT" and m.get_srcSystem() in self.modes:
                self.modes[m.get_srcSystem()].add(m.custom_mode)

    def request_hold(self, vehicle_index: int) -> None:
        """DO_SET_MODE Hold (custom | armed, AUTO.LOITER = main 4, sub 3): the pilot's "Hold" button.
        Non-blocking: this runs inside the ground station's on_cycle, on the simulator's loop."""
        msg = self.mav.command_long_encode(vehicle_index + 1, 1, MAV_CMD_DO_SET_MODE, 0, 1 | 128, 4, 3, 0, 0, 0, 0)
        assert self.transport is not None
        self.transport.sendto(msg.pack(self.mav), ("127.0.0.1", GCS_BIND + vehicle_index))


@contextlib.asynccontextmanager
async def qgc_like() -> AsyncIterator[QgcLike]:
    transport, protocol = await asyncio.get_running_loop().create_datagram_endpoint(
        QgcLike, local_addr=("127.0.0.1", GCS_REMOTE)
    )
    try:
        yield protocol
    finally:
        transport.close()


def _assert_both_landed(sim: SimWatch, t_trigger: float) -> None:
    after = [t for t in sim.ticks if t[0] >= t_trigger]
    assert after
    for i in range(2):
        assert FlightMode.AUTO_LAND in {t[1][i] for t in after}, (i, {t[1][i] for t in after})
        assert sim.land_commands(i), f"vehicle {i}: no DO_SET_MODE AUTO.LAND received"
    # In the air when the failsafe started (a real landing, not a ground abort) ...
    assert max(max(t[3]) for t in after[:50]) > 0.1
    # ... and down now; never armed on the ground for long, never armed in the air at the end.
    z_now = [float(sim.server.backend.world.snapshot().vehicles[i].pos_m[2]) for i in range(2)]
    assert max(z_now) < 0.1, z_now
    assert [v.armed for v in sim.server.vehicles] == [False, False]


def test_failsafe_when_a_pilot_switches_one_vehicle_to_hold(tmp_path: Path) -> None:
    mission = _mission(tmp_path)
    snapshots: list[CycleSnapshot] = []
    messages: list[str] = []
    trigger: dict[str, float] = {}

    async def main() -> tuple[FlightReport, SimWatch, QgcLike]:
        async with running_sitl(mission=mission) as sim, qgc_like() as qgc:

            def on_cycle(s: CycleSnapshot) -> None:
                snapshots.append(s)
                if s.cycles == 300 and not trigger:  # 3 s into the take-off
                    trigger["t"] = sim.server.backend.t_s
                    qgc.request_hold(1)

            report = await fly(
                _options(mission, tmp_path, mocap=_mocap()), on_message=messages.append, on_cycle=on_cycle
            )
            await sim.wait_disarmed_on_ground(8.0)  # PX4's auto-disarm after AUTO.LAND (COM_DISARM_LAND 2 s)
            return report, sim, qgc

    report, sim, qgc = _run(main(), 60.0)
    assert "t" in trigger, (report, messages)
    assert (2, MAV_CMD_DO_SET_MODE, 0) in qgc.acks  # the vehicle accepted the pilot's Hold
    assert {50593792, 100925440} <= qgc.modes[2], qgc.modes  # QGC saw it go Hold, then AUTO.LAND
    assert 100925440 in qgc.modes[1], qgc.modes  # and the other one land too
    assert report.outcome == "failsafe", (report.reason, messages)
    assert "uav2" in report.reason and "left OFFBOARD" in report.reason and "AUTO.LOITER" in report.reason
    # Seen at the vehicle's next heartbeat (PX4 sends it at 1 Hz): within 1 s of simulated time.
    assert 300 <= report.cycles <= 300 + 105, report.cycles
    assert FlightMode.AUTO_LOITER in sim.modes_seen(1)
    _assert_both_landed(sim, trigger["t"])
    series = read_timeseries(tmp_path / "log")
    assert len(next(iter(series.values()))) >= 300
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "FAILSAFE" in events and "uav2" in events
    # The dashboard renders a real snapshot of this flight.
    last = snapshots[-1]
    assert last.phase == "takeoff" and len(last.theta_names) >= 10
    text = _render_text(last, messages)
    assert "phase takeoff" in text and "formation error" in text and "OFFBOARD" in text, text
    for name in last.theta_names:
        assert f" {name} " in text, (name, text)
    assert "nan" not in text.lower(), text  # odometry-less mocap flight: the payload error is measured


def test_failsafe_when_motion_capture_stops(tmp_path: Path) -> None:
    mission = _mission(tmp_path)
    trigger: dict[str, float] = {}
    messages: list[str] = []

    async def main() -> tuple[FlightReport, SimWatch]:
        async with running_sitl(mission=mission) as sim:

            def on_cycle(s: CycleSnapshot) -> None:
                if s.cycles == 400 and not trigger:
                    trigger["t"] = sim.server.backend.t_s
                    trigger["wall"] = time.monotonic()
                    sim.ticker.natnet = None  # Motive stops streaming (the simulator keeps flying)

            report = await fly(
                _options(mission, tmp_path, mocap=_mocap()), on_message=messages.append, on_cycle=on_cycle
            )
            trigger["detected_wall"] = time.monotonic()
            await sim.wait_disarmed_on_ground(8.0)
            return report, sim

    report, sim = _run(main(), 60.0)
    assert report.outcome == "failsafe", (report.reason, messages)
    assert "motion capture" in report.reason and "no fresh measurement" in report.reason, report.reason
    assert report.cycles == 400  # no cycle ran on stale states
    _assert_both_landed(sim, trigger["t"])
    assert "FAILSAFE" in (tmp_path / "log" / "events.log").read_text(encoding="utf-8")


class _NanOnce(OdometrySource):
    """Vehicle odometry in which one measurement of vehicle 1 (the first new one after ``at``
    reads) has a non-finite ``field``: every read of that measurement returns it, so the
    control cycle that uses it cannot miss it."""

    at = 250
    field = "pos_m"
    calls = 0
    after_t: float | None = None
    bad_t: float | None = None

    def states(self) -> tuple[VehicleState | None, VehicleState | None]:
        s0, s1 = super().states()
        cls = type(self)
        cls.calls += 1
        if s1 is None:
            return s0, s1
        if cls.calls == cls.at:
            cls.after_t = s1.t_s
        elif cls.after_t is not None and cls.bad_t is None and s1.t_s > cls.after_t:
            cls.bad_t = s1.t_s
        if cls.bad_t is not None and s1.t_s == cls.bad_t:
            value = np.array(getattr(s1, cls.field), dtype=float)
            value[2] = math.nan
            s1 = dataclasses.replace(s1, **{cls.field: value})
        return s0, s1


@pytest.mark.parametrize("field", ["pos_m", "vel_m_s"])
def test_nan_from_the_state_source_never_reaches_the_wire(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, field: str
) -> None:
    mission = _mission(tmp_path)
    nan_source = type("NanSource", (_NanOnce,), {"field": field, "calls": 0, "after_t": None, "bad_t": None})
    monkeypatch.setattr(flight_module, "OdometrySource", nan_source)
    messages: list[str] = []
    cycles: list[int] = []

    async def main() -> tuple[FlightReport, SimWatch]:
        async with running_sitl(mission=mission, natnet=False) as sim:
            report = await fly(
                _options(mission, tmp_path), on_message=messages.append, on_cycle=lambda s: cycles.append(s.cycles)
            )
            await sim.wait_disarmed_on_ground(8.0)
            return report, sim

    report, sim = _run(main(), 60.0)
    assert nan_source.bad_t is not None
    assert report.outcome == "failsafe", (report.reason, messages)
    assert report.reason == f"control: vehicles[1].{field} is not finite", report.reason  # a handled case, not a bug
    for i in range(2):
        assert len(sim.setpoints[i]) > 100
        bad = [sp for sp in sim.setpoints[i] if not (all(math.isfinite(x) for x in sp[0]) and math.isfinite(sp[1]))]
        assert bad == [], bad[:3]
    assert sim.server.vehicles[0].counters["ignored_wrong_target"] == 0
    t_fail = next(t[0] for t in sim.ticks if FlightMode.AUTO_LAND in t[1])
    _assert_both_landed(sim, t_fail - 0.05)
    assert "FAILSAFE" in (tmp_path / "log" / "events.log").read_text(encoding="utf-8")


# -- more of what an operator meets -----------------------------------------------------------


def test_one_vehicle_refusing_to_arm_leaves_neither_armed(tmp_path: Path) -> None:
    """uav2's battery is empty: PX4 refuses to arm it. "Both, or neither": uav1, which did arm,
    is disarmed at once, the reason quotes uav2's own refusal, nothing takes off."""
    mission = _mission(tmp_path)

    async def main() -> tuple[FlightReport, SimWatch]:
        async with running_sitl(mission=mission, natnet=False) as sim:
            v = sim.server.vehicles[1]
            v.battery.used_mah = 0.99 * v.config.battery_capacity_mah
            report = await fly(_options(mission, tmp_path))
            await asyncio.sleep(0.5)
            return report, sim

    report, sim = _run(main(), 30.0)
    assert report.outcome == "aborted", report
    assert report.reason.startswith("could not start") and "uav2" in report.reason, report.reason
    assert "battery" in report.reason, report.reason  # the vehicle's STATUSTEXT
    assert report.cycles == 0
    assert [v.armed for v in sim.server.vehicles] == [False, False]
    assert max(max(t[3]) for t in sim.ticks) < 0.05  # nothing left the floor
    armed_ticks = sum(t[2][0] for t in sim.ticks)
    assert armed_ticks < 100, armed_ticks  # uav1 armed for less than 1 s of simulated time
    # The log (opened once the checks passed) says why nothing flew; it has no control rows.
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "battery critically low" in events and f"ABORTED: {report.reason}" in events, events
    assert len(next(iter(read_timeseries(tmp_path / "log").values()), [])) == 0


def test_operator_interrupt_lands_both(tmp_path: Path) -> None:
    """Ctrl-C in flight (asyncio cancels fly's task): AUTO.LAND to both, then the cancellation
    propagates; the log is closed with the FAILSAFE line."""
    mission = _mission(tmp_path)
    trigger: dict[str, float] = {}

    async def main() -> SimWatch:
        async with running_sitl(mission=mission, natnet=False) as sim:
            task: asyncio.Task | None = None

            def on_cycle(s: CycleSnapshot) -> None:
                if s.cycles == 350 and not trigger:
                    trigger["t"] = sim.server.backend.t_s
                    assert task is not None
                    task.cancel()

            task = asyncio.get_running_loop().create_task(fly(_options(mission, tmp_path), on_cycle=on_cycle))
            with pytest.raises(asyncio.CancelledError):
                await task
            await sim.wait_disarmed_on_ground(8.0)
            return sim

    sim = _run(main(), 60.0)
    assert "t" in trigger
    _assert_both_landed(sim, trigger["t"])
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "FAILSAFE: operator interrupt" in events
    assert len(next(iter(read_timeseries(tmp_path / "log").values()))) >= 350


def test_downlink_lost_on_mocap_still_lands_that_vehicle(tmp_path: Path) -> None:
    """Flying on motion capture, uav2's telemetry stops (radio downlink dead, uplink fine): the
    ground station declares the link lost after the heartbeat timeout and must still command
    AUTO.LAND to uav2 (it may hear us), not leave it to PX4's offboard-loss action (Hold by default:
    hovering until the battery runs out). The link timeout runs on the wall clock and lockstep
    is several times faster: a long hold, which the failsafe cuts short."""
    mission = _mission(tmp_path, TINY_MISSION.replace("duration_s: 2.0", "duration_s: 90.0"))
    trigger: dict[str, float] = {}
    messages: list[str] = []

    async def main() -> tuple[FlightReport, SimWatch]:
        async with running_sitl(mission=mission) as sim:

            def on_cycle(s: CycleSnapshot) -> None:
                if s.cycles == 400 and not trigger:
                    trigger["t"] = sim.server.backend.t_s
                    sim.server.links[1][Link.API].send = lambda msg: None  # nothing reaches us from uav2

            report = await fly(
                _options(mission, tmp_path, mocap=_mocap()), on_message=messages.append, on_cycle=on_cycle
            )
            await sim.wait_disarmed_on_ground(8.0)
            return report, sim

    report, sim = _run(main(), 60.0)
    assert report.outcome == "failsafe", (report.reason, messages)
    assert "uav2" in report.reason and "link lost" in report.reason, report.reason
    _assert_both_landed(sim, trigger["t"])


# -- 8. control cycle schedule (the dashboard: tests/test_dashboard.py) -------------------


def _render_text(snapshot: CycleSnapshot | None, messages: list[str], width: int = 120) -> str:
    console = Console(record=True, width=width, force_terminal=False, color_system=None, file=io.StringIO())
    console.print(render(snapshot, messages))
    return console.export_text()


@pytest.mark.parametrize(
    "vehicle_clock, frame_dt, period, expected",
    [
        (False, 1 / 120, 1 / 100, 100),  # live: 120 Hz mocap into a 100 Hz loop gives 100 cycles/s
        (False, 1 / 30, 1 / 100, 30),  # slower measurements: one cycle per measurement
        (True, 0.030, 1 / 30, 34),  # lockstep: every simulator step of 30 ms (period rounded to ticks)
    ],
)
def test_cycle_schedule_on_the_measurement_clock(
    vehicle_clock: bool, frame_dt: float, period: float, expected: int
) -> None:
    from groundstation.cycle import CycleSchedule

    schedule = CycleSchedule(period, every_measurement=vehicle_clock)
    cycles = 0
    for k in range(int(round(1.0 / frame_dt)) + 1):
        t = k * frame_dt
        if schedule.due(t):
            cycles += 1
            schedule.done(t)
    assert abs(cycles - expected) <= 1, cycles
