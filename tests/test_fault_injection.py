"""Fault injection, flown: the live ground station (``fly``) against the lockstep simulator over
MAVLink and NatNet on 127.0.0.1, one fault per flight, injected by the simulator from the mission's
events on the mission clock (``sitl --mission`` + ``fly --simulator-events``).

Every flight asserts (:func:`_assert_safe`):

* the expected failsafe (class and action of docs/failsafes.md / groundstation.runtime.failsafe)
  happened, within its configured detection time plus one report period and a margin for a
  loaded machine (:func:`_detected`); or, for a fault the pair rides out, that nothing above a
  warning happened and the flight landed as planned;
* both vehicles end landed (disarmed on the floor) or holding (armed, still, in a PX4 hold mode:
  a vehicle that hears nothing more from the ground station), never one flying off, and the
  physics never crashed;
* no NaN or out-of-range command ever reached a vehicle (every SET_ATTITUDE_TARGET: finite unit
  quaternion, tilt within the vehicle's limit, thrust in [0, 1]) nor is in the flight log's
  command columns;
* the flight log is complete (``groundstation.log.reader.read_log``: closed, no truncation) and
  carries the failsafe's event line with its cause.

Clocks: the simulator's faults run on simulated time; the ground station's own timeouts (link,
measurement) on the wall clock. In lockstep simulated time runs faster than the wall clock, so a
fault meant to trip a wall-clock timeout lasts for the rest of the flight, and the detection time
is measured on the clock of the detector. Outside lockstep (connecting, PX4's own modes after a
failsafe) the simulator runs at ``SPEED`` x real time, except for the tests where the ground
station's wall-clock timeout must win against PX4's simulated-time one (``speed=1``).

Ports: 33000 + 20 k (k = the test's index): API 33000+20k+i -> +2+i, GCS +4+i -> +6, NatNet +8/+9.
Set ``FAULT_TABLE_OUT=file.jsonl`` to append each flight's measured detection (the README table).
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from loopback import Ports, fly_options, lockstep_sitl, natnet_mocap, run_bounded

from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.cycle import OperatorInbox
from groundstation.log.reader import FlightLogData, read_log
from groundstation.mission import load_mission
from groundstation.mission.events import FAULT_TYPES
from groundstation.mission.flightplan import OperatorAction
from groundstation.runtime.flight import FlightReport, fly
from groundstation.setup import resolve_setup
from groundstation.sim.sitl_service import AppliedEvent
from sitl.px4.modes import FlightMode

pytestmark = pytest.mark.mavlink

_BASE = load_pair_config(DEFAULT_LIVE_CONFIG)
CFG = dataclasses.replace(
    _BASE,
    flight_plan=dataclasses.replace(
        _BASE.flight_plan, takeoff_s=1.5, settle_s=0.3, lift_s=1.5, hold_s=0.3, setdown_s=1.5, land_s=1.5
    ),
)
"""The live config with a short flight plan around the mission (take-off to landing ~10 s)."""
CONTROLLER = load_controller("adaptive")
FS = CFG.failsafe
SPEED = 4.0
"""Real-time factor of the simulator outside lockstep."""
MARGIN_S = 1.0
"""Allowance on every detection time for a loaded machine [s]."""
HEARTBEAT_PERIOD_S = 1.0
"""PX4 sends HEARTBEAT at 1 Hz: a link's loss is seen up to one period late [s]."""
BATTERY_PERIOD_S = 2.0
"""BATTERY_STATUS at 0.5 Hz (SYS_STATUS faster) [s]."""
STATE_TIMEOUT_S = 0.5
"""tests/loopback.fly_options' ``state_timeout_s`` [s; wall clock]."""
LINK_HOLD_S = 90.0
"""Mission hold of the flights whose fault must trip a wall-clock timeout: lockstep runs up to
~10x faster than the wall clock here, so 90 s of simulated time outlast the link timeout on the
wall clock on a fast machine; the flight ends at the failsafe anyway, so a slow one flies no
more of it [s]."""
SETTLE_WAIT_S = 20.0
"""Wall time the flights wait, after ``fly`` returned, for both vehicles to land or hold still: a
vehicle the ground station cannot hear lands in AUTO.LAND on the simulator's paced clock
(``SPEED`` x real time, slower on a loaded machine), after ``fly`` stopped waiting for it; a
settled flight ends the wait at once [s]."""
COM_OF_LOSS_T_S = 1.0
"""PX4's offboard-loss timeout (simulated default) [s]."""

HOLD_MISSION = """\
name: fault
segments:
  - type: hold
    duration_s: {hold_s}
    position_m: [0.0, 0.0, 0.6]
events:
"""

LOW_MOVE_MISSION = """\
name: fault-low-move
segments:
  - type: hold
    duration_s: 1.0
    position_m: [0.0, 0.0, 0.15]
  - type: goto
    position_m: [1.0, 0.0, 0.15]
    duration_s: 2.0
  - type: hold
    duration_s: 1.0
events:
"""
"""The bar 15 cm above the floor (paper task 5 flies 10 cm), then 1 m sideways."""


def _ports(k: int) -> Ports:
    base = 33000 + 20 * k
    assert base + 20 <= 34000
    return Ports(api_bind=base, api_remote=base + 2, gcs_bind=base + 4, gcs_remote=base + 6, natnet=base + 8)


@dataclasses.dataclass
class Flight:
    """One flight with one fault, as the tests inspect it."""

    report: FlightReport
    messages: list[tuple[float, float, str]]  # (wall [s], simulated time [s], text)
    applied: list[AppliedEvent]
    log: FlightLogData
    failsafes: list[dict[str, Any]]
    setpoints: list[list[tuple[tuple[float, ...], float]]]  # per vehicle: (q wxyz NED/FRD, thrust)
    final: list[dict[str, Any]]  # per vehicle: armed, mode, pos, speed
    max_distance_m: float  # farthest any vehicle got from the room's centre
    crash: Any
    server: Any

    @property
    def fault(self) -> AppliedEvent:
        faults = [a for a in self.applied if type(a.event) in FAULT_TYPES]
        assert faults, f"no fault applied: {self.applied}"
        return faults[0]

    def first(self, prefix: str) -> tuple[float, float, str] | None:
        return next((m for m in self.messages if m[2].startswith(prefix)), None)


def _watch_setpoints(server: Any) -> list[list[tuple[tuple[float, ...], float]]]:
    seen: list[list[tuple[tuple[float, ...], float]]] = [[], []]
    for i, vehicle in enumerate(server.vehicles):
        original = vehicle.handle_message

        def handle(
            msg: Any, now_s: float, link: Any = None, *, _i: int = i, _orig: Callable[..., Any] = original
        ) -> Any:
            if msg.get_type() == "SET_ATTITUDE_TARGET":
                seen[_i].append((tuple(float(x) for x in msg.q), float(msg.thrust)))
            return _orig(msg, now_s, link) if link is not None else _orig(msg, now_s)

        vehicle.handle_message = handle
    return seen


def _settled(server: Any) -> bool:
    """Both vehicles landed (disarmed) or holding still in a PX4 mode of their own."""
    snap = server.backend.world.snapshot()
    for i, v in enumerate(server.vehicles):
        if not v.armed:
            continue
        if v.nav_mode is FlightMode.OFFBOARD or float(np.linalg.norm(snap.vehicles[i].vel_m_s)) > 0.2:
            return False
        if v.nav_mode is FlightMode.AUTO_LAND:
            return False
    return True


def _fly(
    tmp_path: Path,
    k: int,
    events: list[str],
    *,
    mission: str = HOLD_MISSION,
    hold_s: float = 2.5,
    speed: float = SPEED,
    resume_after_hold: bool = False,
    config: Any = CFG,
) -> Flight:
    """Fly ``mission`` (formatted with ``hold_s``) with ``events`` against the lockstep simulator.
    ``resume_after_hold``: the operator asks to resume (``r``) every 0.3 s once a failsafe holds
    the formation, until the ground station accepts (the fault cleared)."""
    path = tmp_path / "mission.yaml"
    path.write_text(mission.format(hold_s=hold_s) + "".join(f"  - {e}\n" for e in events), encoding="utf-8")
    m = load_mission(path)
    ports = _ports(k)
    messages: list[tuple[float, float, str]] = []
    inbox = OperatorInbox()

    async def main() -> Flight:
        async with lockstep_sitl(resolve_setup(config, CONTROLLER, m), ports, speed=speed) as server:
            setpoints = _watch_setpoints(server)
            far = [0.0]
            ticker = server.on_tick

            def on_tick(srv: Any) -> None:
                ticker(srv)
                snap = srv.backend.world.snapshot()
                far[0] = max(far[0], *(float(np.hypot(*v.pos_m[:2])) for v in snap.vehicles))

            server.on_tick = on_tick

            def said(text: str) -> None:
                messages.append((time.monotonic(), server.backend.t_s, text))

            async def operator() -> None:
                while True:
                    texts = [m[2] for m in messages]
                    if any(t.startswith("failsafe: resume by operator") for t in texts):
                        return
                    if any(t.startswith("failsafe: ") and t.endswith("-> hold") for t in texts):
                        inbox.put(OperatorAction.RECOVER)
                    await asyncio.sleep(0.3)

            setup = resolve_setup(config, CONTROLLER, m, simulated=False)
            options = fly_options(
                setup,
                ports,
                tmp_path / "log",
                mocap=natnet_mocap(setup, ports),
                simulator_events=True,
                idle_stream_s=0.3,
                landing_timeout_s=8.0,
            )
            nudger = asyncio.get_running_loop().create_task(operator()) if resume_after_hold else None
            try:
                report = await fly(options, on_message=said, inbox=inbox)
            finally:
                if nudger is not None:
                    nudger.cancel()
            deadline = time.monotonic() + SETTLE_WAIT_S
            while time.monotonic() < deadline and not _settled(server):
                await asyncio.sleep(0.05)
            await asyncio.sleep(0.3)  # a settled vehicle stays settled
            snap = server.backend.world.snapshot()
            final = [
                {
                    "armed": v.armed,
                    "mode": v.nav_mode,
                    "pos": np.asarray(snap.vehicles[i].pos_m, dtype=float).copy(),
                    "speed": float(np.linalg.norm(snap.vehicles[i].vel_m_s)),
                    "sim_t_s": server.backend.t_s,
                }
                for i, v in enumerate(server.vehicles)
            ]
            log_dir = tmp_path / "log"
            failsafes = (
                json.loads((log_dir / "failsafe.json").read_text()) if (log_dir / "failsafe.json").exists() else []
            )
            return Flight(
                report=report,
                messages=messages,
                applied=list(ticker.applied),
                log=read_log(log_dir),
                failsafes=failsafes,
                setpoints=setpoints,
                final=final,
                max_distance_m=far[0],
                crash=snap.crash,
                server=server,
            )

    return run_bounded(main(), 45.0)


# -- the common assertions --------------------------------------------------------------------


def _tilt_of(q: tuple[float, ...]) -> float:
    _w, x, y, _z = q
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))


def _assert_safe(f: Flight, *, expect: tuple[str, str] | None) -> None:
    """The properties every fault flight must have (module docstring); ``expect``: the failsafe
    (class, action) that must have happened, None: none above a warning."""
    texts = [m[2] for m in f.messages]
    assert f.crash is None, (f.crash, texts)
    # commands: what reached the vehicles, and what the log says was sent
    limit = math.radians(max(v.model.max_tilt_deg for v in CFG.vehicles)) + 1e-6
    for i in range(2):
        assert f.setpoints[i], f"vehicle {i}: no setpoint ever arrived"
        for q, thrust in f.setpoints[i]:
            assert all(math.isfinite(c) for c in q) and math.isfinite(thrust), (i, q, thrust)
            assert abs(math.fsum(c * c for c in q) - 1.0) < 1e-3, (i, q)
            assert 0.0 <= thrust <= 1.0, (i, thrust)
            assert _tilt_of(q) <= limit, (i, math.degrees(_tilt_of(q)))
        for name in (f"cmd{i}_roll_rad", f"cmd{i}_pitch_rad", f"cmd{i}_yaw_rad", f"cmd{i}_thrust_1"):
            col = f.log.column(name)
            assert col.size > 100, (name, col.size, f.report, texts)
            assert np.all(np.isfinite(col)), (name, col[~np.isfinite(col)][:5])
        assert np.all(np.abs(f.log.column(f"cmd{i}_roll_rad")) <= limit)
        assert np.all(np.abs(f.log.column(f"cmd{i}_pitch_rad")) <= limit)
        thrust = f.log.column(f"cmd{i}_thrust_1")
        assert np.all((thrust >= 0.0) & (thrust <= 1.0))
    # the log: complete, with the fault's own notice and the failsafe's line
    assert f.log.complete and f.log.truncated_reason is None, f.log.truncated_reason
    events = [e.text for e in f.log.events]
    if any(type(a.event) in FAULT_TYPES for a in f.applied):
        assert any("SIM: " in e for e in events), events  # the simulator's notice of the fault
    above_warn = [fs for fs in f.failsafes if fs["action"] != "warn"]
    if expect is None:
        assert not above_warn, (above_warn, texts)
        assert f.report.outcome == "landed", (f.report, texts)
    else:
        fault, action = expect
        assert any(fs["fault"] == fault and fs["action"] == action for fs in f.failsafes), (f.failsafes, texts)
        line = next((e for e in events if e.startswith(f"failsafe: {fault}: ") and e.endswith(f"-> {action}")), None)
        assert line is not None, events
        cause = line[len(f"failsafe: {fault}: ") : -len(f" -> {action}")]
        assert cause.strip(), line
        if action in ("land", "auto_land"):
            assert f.report.outcome == "failsafe", (f.report, texts)
    # the end: landed or holding, never flying off
    for i, v in enumerate(f.final):
        landed = not v["armed"] and v["pos"][2] < 0.1
        holding = v["armed"] and v["mode"] is not FlightMode.OFFBOARD and v["speed"] < 0.2
        assert landed or holding, (i, v, texts)
    assert f.max_distance_m < 2.0, f.max_distance_m  # never left the flight area (the room is +-3 m)


def _detected(f: Flight, fault: str, action: str, *, configured_s: float, report_period_s: float, clock: str) -> float:
    """Time from the fault's injection to the ground station's failsafe ``fault -> action`` [s]
    on ``clock`` ("wall" for the ground station's own timeouts, "sim" for PX4's and the
    telemetry's); asserts it is within ``configured + report period + MARGIN_S``."""
    line = next((m for m in f.messages if m[2].startswith(f"failsafe: {fault}: ") and m[2].endswith(action)), None)
    assert line is not None, [m[2] for m in f.messages]
    applied = f.fault
    took = line[0] - applied.wall_s if clock == "wall" else line[1] - applied.t_s
    assert 0.0 <= took <= configured_s + report_period_s + MARGIN_S, (fault, took, configured_s)
    _record(f, fault, action, configured_s, took, clock)
    return took


def _record(f: Flight, fault: str, action: str, configured_s: float | None, took_s: float | None, clock: str) -> None:
    out = os.environ.get("FAULT_TABLE_OUT")
    if not out:
        return
    row = {
        "fault": type(f.fault.event).yaml_type,
        "describe": f.fault.event.describe(),
        "failsafe": fault,
        "action": action,
        "configured_s": configured_s,
        "measured_s": None if took_s is None else round(took_s, 3),
        "clock": clock,
        "outcome": f.report.outcome,
        "final": ["landed" if not v["armed"] else f"holding ({v['mode'].name})" for v in f.final],
    }
    with open(out, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(row) + "\n")


def _rode_out(f: Flight) -> None:
    _assert_safe(f, expect=None)
    _record(f, "none", "none", None, None, "-")


# -- link faults ------------------------------------------------------------------------------


@pytest.mark.parametrize("vehicle", [0, 1])
def test_downlink_silent_lands_both_on_link_loss(tmp_path: Path, vehicle: int) -> None:
    f = _fly(
        tmp_path,
        vehicle,
        [f"{{type: link_silence, t_s: 0.5, vehicle: {vehicle}, direction: downlink, duration_s: 60}}"],
        hold_s=LINK_HOLD_S,
    )
    _assert_safe(f, expect=("link", "auto_land"))
    _detected(f, "link", "auto_land", configured_s=FS.link_timeout_s, report_period_s=HEARTBEAT_PERIOD_S, clock="wall")
    assert f.server.link_faults.counters[(vehicle, "downlink")].silenced > 50
    assert all(not v["armed"] for v in f.final), f.final  # the uplink works: the silent one got AUTO.LAND too


@pytest.mark.parametrize("vehicle", [0, 1])
def test_uplink_silent_px4_offboard_loss_then_both_land(tmp_path: Path, vehicle: int) -> None:
    f = _fly(
        tmp_path,
        2 + vehicle,
        [f"{{type: link_silence, t_s: 0.5, vehicle: {vehicle}, direction: uplink, duration_s: 3}}"],
    )
    _assert_safe(f, expect=("mode", "auto_land"))
    # PX4 leaves OFFBOARD COM_OF_LOSS_T after the last setpoint; its next heartbeat says so
    _detected(f, "mode", "auto_land", configured_s=COM_OF_LOSS_T_S, report_period_s=HEARTBEAT_PERIOD_S, clock="sim")
    assert any("offboard lost" in m[2] for m in f.messages)


def test_link_silent_both_ways_other_lands_silent_one_holds(tmp_path: Path) -> None:
    f = _fly(
        tmp_path, 4, ["{type: link_silence, t_s: 0.5, vehicle: 1, direction: both, duration_s: 60}"], hold_s=LINK_HOLD_S
    )
    _assert_safe(f, expect=("link", "auto_land"))
    _detected(f, "link", "auto_land", configured_s=FS.link_timeout_s, report_period_s=HEARTBEAT_PERIOD_S, clock="wall")
    assert not f.final[0]["armed"]  # the one the ground station still reaches landed


def test_total_downlink_loss_is_a_link_loss(tmp_path: Path) -> None:
    f = _fly(
        tmp_path,
        5,
        ["{type: packet_loss, t_s: 0.5, vehicle: 0, direction: downlink, percent: 100}"],
        hold_s=LINK_HOLD_S,
    )
    _assert_safe(f, expect=("link", "auto_land"))
    _detected(f, "link", "auto_land", configured_s=FS.link_timeout_s, report_period_s=HEARTBEAT_PERIOD_S, clock="wall")
    assert f.server.link_faults.counters[(0, "downlink")].dropped > 50


def test_thirty_percent_loss_both_ways_is_ridden_out(tmp_path: Path) -> None:
    f = _fly(tmp_path, 6, ["{type: packet_loss, t_s: 0.3, vehicle: 0, direction: both, percent: 30, duration_s: 2}"])
    _rode_out(f)
    c = f.server.link_faults.counters
    for d in ("uplink", "downlink"):
        lost, total = c[(0, d)].dropped, c[(0, d)].dropped + c[(0, d)].passed
        assert 0.2 * 0.3 * total < lost < total  # the fault acted (counted over the whole flight)


def test_half_the_setpoints_lost_is_ridden_out(tmp_path: Path) -> None:
    f = _fly(tmp_path, 7, ["{type: packet_loss, t_s: 0.3, vehicle: 1, direction: uplink, percent: 50, duration_s: 2}"])
    _rode_out(f)
    assert f.server.link_faults.counters[(1, "uplink")].dropped > 50


def test_downlink_latency_with_jitter_is_ridden_out(tmp_path: Path) -> None:
    f = _fly(
        tmp_path, 8, ["{type: link_latency, t_s: 0.3, vehicle: 1, direction: downlink, latency_s: 0.2, jitter_s: 0.05}"]
    )
    _rode_out(f)
    assert f.server.link_faults.counters[(1, "downlink")].delayed > 100


def test_uplink_latency_step_is_ridden_out(tmp_path: Path) -> None:
    f = _fly(
        tmp_path, 9, ["{type: link_latency, t_s: 0.3, vehicle: 0, direction: uplink, latency_s: 0.1, duration_s: 2}"]
    )
    _rode_out(f)
    assert f.server.link_faults.counters[(0, "uplink")].delayed > 100


def test_lossy_slow_links_on_both_vehicles_are_ridden_out(tmp_path: Path) -> None:
    f = _fly(
        tmp_path,
        10,
        [
            "{type: packet_loss, t_s: 0.2, vehicle: 0, percent: 15}",
            "{type: packet_loss, t_s: 0.2, vehicle: 1, percent: 15}",
            "{type: link_latency, t_s: 0.2, vehicle: 0, latency_s: 0.03, jitter_s: 0.02}",
            "{type: link_latency, t_s: 0.2, vehicle: 1, latency_s: 0.03, jitter_s: 0.02}",
        ],
    )
    _rode_out(f)


# -- motion capture ---------------------------------------------------------------------------


@pytest.mark.parametrize("body", ["vehicle0", "vehicle1"])
def test_vehicle_lost_to_mocap_lands_both(tmp_path: Path, body: str) -> None:
    # at 2x outside lockstep: the ground station's 0.5 s wall-clock timeout (0.3 s of it after
    # the lockstep gives up waiting) comes before PX4's 1 s offboard-loss timeout, which would
    # also land both
    f = _fly(
        tmp_path, 11 + int(body[-1]), [f"{{type: mocap_dropout, t_s: 0.5, body: {body}, duration_s: 30}}"], speed=2.0
    )
    _assert_safe(f, expect=("state", "auto_land"))
    _detected(f, "state", "auto_land", configured_s=STATE_TIMEOUT_S, report_period_s=0.0, clock="wall")


def test_payload_lost_to_mocap_is_a_warning(tmp_path: Path) -> None:
    f = _fly(tmp_path, 13, ["{type: mocap_dropout, t_s: 0.3, body: payload, duration_s: 30}"], hold_s=4.0)
    _assert_safe(f, expect=("payload", "warn"))
    _detected(f, "payload", "warn", configured_s=FS.payload_timeout_s, report_period_s=0.0, clock="wall")
    assert f.report.outcome == "landed"  # the controller does not need the payload's pose


# -- vehicle faults ---------------------------------------------------------------------------


def test_motor_losing_forty_percent_is_ridden_out(tmp_path: Path) -> None:
    f = _fly(tmp_path, 14, ["{type: motor_failure, t_s: 0.5, vehicle: 0, motor: 1, thrust_loss: 0.4}"])
    _rode_out(f)
    q = f.server.backend.world._vehicles[0]  # the model state, no other read-out
    assert q.motor_loss == 0.4


def test_motor_losing_seventy_percent_holds_the_formation_until_resumed(tmp_path: Path) -> None:
    """The onset torque tilts vehicle 1 and it drifts out of the formation: the ground station
    holds the payload; once the formation is back the operator resumes and the plan lands.
    (70 %: since the default gains keep vehicle 2 in formation faster, a 60 % loss no longer
    drifts it past the formation bound.)"""
    f = _fly(
        tmp_path,
        15,
        ["{type: motor_failure, t_s: 0.5, vehicle: 1, motor: 3, thrust_loss: 0.7}"],
        resume_after_hold=True,
    )
    _assert_safe(f, expect=("formation", "hold"))
    _detected(f, "formation", "hold", configured_s=0.0, report_period_s=1.0, clock="sim")
    assert any(m[2].startswith("failsafe: resume by operator") for m in f.messages)
    assert f.report.outcome == "landed", f.report


def test_battery_below_warn_level_warns_and_flies_on(tmp_path: Path) -> None:
    f = _fly(tmp_path, 16, ["{type: battery_sag, t_s: 0.5, vehicle: 1, remaining_percent: 25}"])
    _assert_safe(f, expect=("battery", "warn"))
    _detected(f, "battery", "warn", configured_s=0.0, report_period_s=BATTERY_PERIOD_S, clock="sim")
    assert f.report.outcome == "landed"


def test_battery_sag_below_land_level_lands_together(tmp_path: Path) -> None:
    f = _fly(
        tmp_path,
        17,
        ["{type: battery_sag, t_s: 0.5, vehicle: 1, remaining_percent: 12, voltage_drop_v: 1.0, thrust_loss: 0.1}"],
    )
    _assert_safe(f, expect=("battery", "land"))
    _detected(f, "battery", "land", configured_s=0.0, report_period_s=BATTERY_PERIOD_S, clock="sim")
    assert any("Low battery level!" in m[2] for m in f.messages)  # PX4's own STATUSTEXT
    assert all(not v["armed"] for v in f.final)  # the coordinated landing touched down


def test_battery_emergency_level_lands_together(tmp_path: Path) -> None:
    f = _fly(
        tmp_path,
        18,
        ["{type: battery_sag, t_s: 0.5, vehicle: 0, remaining_percent: 4, voltage_drop_v: 2.0, thrust_loss: 0.2}"],
    )
    _assert_safe(f, expect=("battery", "land"))
    _detected(f, "battery", "land", configured_s=0.0, report_period_s=BATTERY_PERIOD_S, clock="sim")
    assert any("Emergency battery level!" in m[2] for m in f.messages)


# -- the payload and the air ------------------------------------------------------------------


def test_snapped_cable_lands_the_pair_on_the_hang_failsafe(tmp_path: Path) -> None:
    """The bar falls onto one cable: the payload body hangs far from where both cables hold it,
    and the ground station lands the pair (coordinated landing)."""
    f = _fly(tmp_path, 19, ["{type: cable_snap, t_s: 0.5, cable: 1}"])
    snap = f.server.backend.world.snapshot()
    assert snap.cable_tension_n[1] == 0.0 and not snap.cable_attached[1]
    _assert_safe(f, expect=("hang", "land"))
    _record(f, "hang", "land", None, None, "sim")


def test_gust_is_ridden_out(tmp_path: Path) -> None:
    f = _fly(tmp_path, 20, ["{type: gust, t_s: 0.5, velocity_m_s: [3.0, 0.0, 0.0], duration_s: 1.0}"])
    _rode_out(f)


def test_steady_wind_with_random_gusts_is_ridden_out(tmp_path: Path) -> None:
    f = _fly(tmp_path, 21, ["{type: set_wind, t_s: 0.3, velocity_m_s: [1.0, 0.5, 0.0], gust_std_m_s: 0.4}"])
    _assert_safe(f, expect=None)


def test_bar_snagged_on_the_floor_holds_the_formation_until_resumed(tmp_path: Path) -> None:
    """Flying the bar 15 cm above the floor, its end 0 catches (a short tether to the floor) while
    the formation moves 1 m sideways: vehicle 0 is held back, the formation stretches beyond the
    bar, the ground station holds it; once the snag lets go (after 2.5 s) the operator resumes
    and the plan lands as usual. The formation tolerance is set tight (0.15 m) as for a low flight
    over obstacles: the default 0.35 m is more than this snag stretches it (~0.2 m)."""
    config = dataclasses.replace(CFG, failsafe=dataclasses.replace(CFG.failsafe, formation_tolerance_m=0.15))
    f = _fly(
        tmp_path,
        22,
        ["{type: bar_snag, t_s: 0.5, end: 0, duration_s: 2.5}"],
        mission=LOW_MOVE_MISSION,
        resume_after_hold=True,
        config=config,
    )
    _assert_safe(f, expect=("formation", "hold"))
    _detected(f, "formation", "hold", configured_s=2.5, report_period_s=0.0, clock="sim")
    assert f.server.backend.world.snag_released_t_s is not None
    assert f.report.outcome == "landed", f.report
