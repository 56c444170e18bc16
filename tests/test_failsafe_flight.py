"""The pair's failsafes in flight: ``groundstation fly`` against the lockstep simulator over real
UDP on 127.0.0.1 (two PX4 SITL instances + NatNet, in-process), state from motion capture.

* a formation fault mid-mission holds the formation (the ground station keeps flying both, the
  plan paused); ``r`` is refused while it lasts, accepted once it cleared; the flight completes;
* a low battery on one vehicle lands the pair the coordinated way: the ground station sets the bar
  down level and lands both beside it (no AUTO.LAND), then disarms on the floor.

Ports: API 34180+i -> 34140+i, GCS 34190+i -> 34150, NatNet 34110/34111. The flight plan's phases
are shortened to keep each flight a few seconds.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from loopback import Ports, fly_options, lockstep_sitl, natnet_mocap, run_bounded

from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.cycle import CycleSnapshot, OperatorInbox
from groundstation.log.flightlog import read_timeseries
from groundstation.mission import load_mission
from groundstation.mission.flightplan import PHASE_CODES, OperatorAction, Phase
from groundstation.runtime import flight as flight_module
from groundstation.runtime.failsafe import Observation
from groundstation.runtime.flight import FlightReport, fly
from groundstation.setup import resolve_setup
from sitl.px4.modes import FlightMode

pytestmark = pytest.mark.mavlink

PORTS = Ports(api_bind=34180, api_remote=34140, gcs_bind=34190, gcs_remote=34150, natnet=34110)
BASE = load_pair_config(DEFAULT_LIVE_CONFIG)
CFG = dataclasses.replace(
    BASE,
    flight_plan=dataclasses.replace(
        BASE.flight_plan, takeoff_s=2.5, settle_s=0.3, lift_s=2.0, hold_s=0.5, setdown_s=2.0, land_s=2.0
    ),
)
CONTROLLER = load_controller("adaptive")

MISSION = """\
name: failsafe-flight
segments:
  - type: hold
    duration_s: 2.0
    position_m: [0.0, 0.0, 0.5]
"""


class Truth:
    """The simulated world at every tick: time, modes, armed flags, heights, bar pitch."""

    def __init__(self, server: Any) -> None:
        self.server = server
        self.ticks: list[
            tuple[float, tuple[FlightMode, FlightMode], tuple[bool, bool], tuple[float, float], float]
        ] = []
        ticker = server.on_tick

        def on_tick(srv: Any) -> None:
            ticker(srv)
            snap = srv.backend.world.snapshot()
            self.ticks.append(
                (
                    snap.t_s,
                    (srv.vehicles[0].nav_mode, srv.vehicles[1].nav_mode),
                    (srv.vehicles[0].armed, srv.vehicles[1].armed),
                    (float(snap.vehicles[0].pos_m[2]), float(snap.vehicles[1].pos_m[2])),
                    float(snap.bar.pitch_rad),
                )
            )

        server.on_tick = on_tick

    def modes_seen(self) -> set[FlightMode]:
        return {m for t in self.ticks for m in t[1]}


@contextlib.asynccontextmanager
async def watched_sitl(mission: Any) -> AsyncIterator[Truth]:
    async with lockstep_sitl(resolve_setup(CFG, CONTROLLER, mission), PORTS) as server:
        yield Truth(server)


def _fly(tmp_path: Path, on_cycle: Any, inbox: OperatorInbox | None = None) -> tuple[FlightReport, Truth, list[str]]:
    path = tmp_path / "mission.yaml"
    path.write_text(MISSION, encoding="utf-8")
    mission = load_mission(path)
    setup = resolve_setup(CFG, CONTROLLER, mission, simulated=False)
    options = fly_options(setup, PORTS, tmp_path / "log", mocap=natnet_mocap(setup, PORTS))
    messages: list[str] = []

    async def main() -> tuple[FlightReport, Truth]:
        async with watched_sitl(mission) as truth:
            report = await fly(options, on_message=messages.append, on_cycle=lambda s: on_cycle(s, truth), inbox=inbox)
            return report, truth

    report, truth = run_bounded(main(), 90.0)
    return report, truth, messages


def _columns(tmp_path: Path) -> dict[str, np.ndarray]:
    return {k: np.asarray(v) for k, v in read_timeseries(tmp_path / "log").items()}


def test_a_formation_fault_holds_and_r_resumes_once_cleared(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """What the failsafe sees of vehicle 1 is shifted 0.6 m away (a mocap calibration jump, as the
    monitor meets it) for 0.8 s of the mission; the controller flies on the true measurements."""
    fault: dict[str, Any] = {"on": False}
    observe = flight_module.LiveFlight._observe

    def shifted(self: Any, now: float, **kw: Any) -> Observation:
        obs = observe(self, now, **kw)
        if not fault["on"]:
            return obs
        v1 = obs.vehicles[1]
        pos = np.asarray(v1.pos_m, dtype=float) + np.array([0.6, 0.0, 0.0])
        return dataclasses.replace(obs, vehicles=(obs.vehicles[0], dataclasses.replace(v1, pos_m=pos)))

    monkeypatch.setattr(flight_module.LiveFlight, "_observe", shifted)
    inbox = OperatorInbox()
    marks: dict[str, float] = {}

    def on_cycle(s: CycleSnapshot, truth: Truth) -> None:
        if "on" not in marks and s.phase == "mission" and s.mission_t_s >= 0.5:
            marks["on"] = s.t_s
            fault["on"] = True
        elif "on" in marks and "r1" not in marks and s.t_s >= marks["on"] + 0.3:
            marks["r1"] = s.t_s
            inbox.put(OperatorAction.RECOVER)  # refused: still active
        elif "r1" in marks and "off" not in marks and s.t_s >= marks["on"] + 0.8:
            marks["off"] = s.t_s
            fault["on"] = False
        elif "off" in marks and "r2" not in marks and s.t_s >= marks["off"] + 0.3:
            marks["r2"] = s.t_s
            inbox.put(OperatorAction.RECOVER)

    report, truth, messages = _fly(tmp_path, on_cycle, inbox)
    assert report.outcome == "landed", (report.reason, messages[-12:])
    assert set(marks) == {"on", "r1", "off", "r2"}
    cols = _columns(tmp_path)
    t, phase = cols["t_s"], cols["phase_1"]
    paused = phase == PHASE_CODES[Phase.PAUSED]
    assert paused.any()
    assert t[paused][0] - marks["on"] < 0.1  # held at once
    assert abs(t[paused][-1] - marks["r2"]) < 0.1  # until the accepted r, not before
    assert np.ptp(cols["payload_des_x_m"][paused]) == 0.0 and np.ptp(cols["mission_t_s"][paused]) == 0.0
    # the ground station kept flying both: still airborne through the hold, then the plan went on
    assert min(cols["v0_z_m"][paused].min(), cols["v1_z_m"][paused].min()) > 0.5
    assert cols["mission_t_s"][phase == PHASE_CODES[Phase.MISSION]][-1] > 1.9
    assert PHASE_CODES[Phase.LANDED] in phase
    assert FlightMode.AUTO_LAND not in truth.modes_seen()
    assert [v.armed for v in truth.server.vehicles] == [False, False]
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "failsafe: formation: vehicles" in events and "-> hold" in events
    assert "failsafe: resume refused: formation" in events and "failsafe: resume by operator" in events
    assert np.all(np.isnan(cols["measurement_age_s"]))  # the simulator's clock: no wall-clock age


def test_low_battery_lands_the_pair_with_the_bar_level(tmp_path: Path) -> None:
    marks: dict[str, float] = {}

    def on_cycle(s: CycleSnapshot, truth: Truth) -> None:
        if not marks and s.phase == "mission" and s.mission_t_s >= 0.3:
            marks["t"] = s.t_s
            battery = truth.server.vehicles[1].battery
            battery.used_mah = 0.83 * truth.server.vehicles[1].config.battery_capacity_mah  # 17 % left

    report, truth, messages = _fly(tmp_path, on_cycle)
    assert report.outcome == "failsafe", (report.reason, messages[-12:])
    assert report.reason is not None and report.reason.startswith("uav2 (sysid 2): battery 1"), report.reason
    cols = _columns(tmp_path)
    t, phase = cols["t_s"], cols["phase_1"]
    after = t > marks["t"] + 1.2  # SYS_STATUS comes at 5 Hz (simulated time)
    assert PHASE_CODES[Phase.MISSION] not in phase[after]  # the mission was ended
    descent = after & np.isin(phase, [PHASE_CODES[Phase.SETDOWN], PHASE_CODES[Phase.LAND]])
    assert np.isin(PHASE_CODES[Phase.SETDOWN], phase[after]) and np.isin(PHASE_CODES[Phase.LAND], phase[after])
    dz = np.abs(cols["v0_z_m"][descent] - cols["v1_z_m"][descent])
    assert np.max(dz) < 0.08, np.max(dz)  # the two ends together all the way down
    tilt = max(abs(math.degrees(k[4])) for k in truth.ticks if min(k[3]) > 0.3)
    assert tilt < 6.0, tilt
    assert FlightMode.AUTO_LAND not in truth.modes_seen()  # flown down by the ground station
    assert [v.armed for v in truth.server.vehicles] == [False, False]
    assert max(truth.ticks[-1][3]) < 0.1
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "failsafe: battery: uav2 (sysid 2): battery 1" in events and "% remaining -> land" in events
    assert "failsafe: plan: land: land now, setting the bar down" in events and "touchdown" in events
    assert '"action": "land"' in (tmp_path / "log" / "failsafe.json").read_text(encoding="utf-8")
