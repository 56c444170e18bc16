"""The operator's keys in a live flight over MAVLink: ``groundstation fly`` against the lockstep
simulator (two PX4 SITL instances, in-process, real UDP on 127.0.0.1), keys written into a pipe
read by the key reader, as a terminal would give them.

* ``space`` mid-mission holds the formation (the payload reference stands still, the mission
  clock stops), ``space`` again resumes, and the flight completes and lands;
* ``l`` mid-mission lands both vehicles together, the bar level, flown by the ground station.

Ports (distinct from the other loopback tests): API 24580+i -> 24540+i, GCS 24590+i -> 24550.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from loopback import Ports, fly_options, lockstep_sitl, run_bounded

from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.cycle import CycleSnapshot, OperatorInbox
from groundstation.log.flightlog import read_timeseries
from groundstation.mission import load_mission
from groundstation.mission.flightplan import PHASE_CODES, Phase
from groundstation.runtime.flight import FlightReport, fly
from groundstation.runtime.keys import KeyReader
from groundstation.setup import resolve_setup

pytestmark = pytest.mark.mavlink

PORTS = Ports(api_bind=24580, api_remote=24540, gcs_bind=24590, gcs_remote=24550)
CFG = load_pair_config(DEFAULT_LIVE_CONFIG)
CONTROLLER = load_controller("adaptive")

MOVE = """\
name: move
segments:
  - type: hold
    duration_s: 1.0
    position_m: [0.0, 0.0, 0.6]
  - type: goto
    position_m: [0.6, 0.0, 0.7]
    duration_s: 4.0
  - type: hold
    duration_s: 1.0
"""


class Truth:
    """The simulated world at every tick: time, armed flags, vehicle heights, bar pitch."""

    def __init__(self, server: Any) -> None:
        self.server = server
        self.ticks: list[tuple[float, tuple[bool, bool], tuple[float, float], float]] = []
        ticker = server.on_tick

        def on_tick(srv: Any) -> None:
            ticker(srv)
            snap = srv.backend.world.snapshot()
            self.ticks.append(
                (
                    snap.t_s,
                    (srv.vehicles[0].armed, srv.vehicles[1].armed),
                    (float(snap.vehicles[0].pos_m[2]), float(snap.vehicles[1].pos_m[2])),
                    float(snap.bar.pitch_rad),
                )
            )

        server.on_tick = on_tick


@contextlib.asynccontextmanager
async def watched_sitl(mission: Any) -> AsyncIterator[Truth]:
    async with lockstep_sitl(resolve_setup(CFG, CONTROLLER, mission), PORTS, natnet=False) as server:
        yield Truth(server)


def _fly_with_keys(tmp_path: Path, press: Any) -> tuple[FlightReport, Truth, list[str]]:
    """Fly MOVE; ``press(snapshot) -> bytes`` says what to type after each cycle (b"": nothing)."""
    path = tmp_path / "move.yaml"
    path.write_text(MOVE, encoding="utf-8")
    mission = load_mission(path)
    setup = resolve_setup(CFG, CONTROLLER, mission, simulated=False)
    options = fly_options(setup, PORTS, tmp_path / "log")
    messages: list[str] = []
    inbox = OperatorInbox()
    r, w = os.pipe()

    def on_cycle(s: CycleSnapshot) -> None:
        keys = press(s)
        if keys:
            os.write(w, keys)

    async def main() -> tuple[FlightReport, Truth]:
        async with watched_sitl(mission) as truth:
            with KeyReader(inbox.put, messages.append, fd=r):
                report = await fly(options, on_message=messages.append, on_cycle=on_cycle, inbox=inbox)
            return report, truth

    try:
        report, truth = run_bounded(main(), 120.0)
    finally:
        os.close(r)
        os.close(w)
    return report, truth, messages


def _columns(tmp_path: Path) -> dict[str, np.ndarray]:
    return {k: np.asarray(v) for k, v in read_timeseries(tmp_path / "log").items()}


def test_space_holds_the_formation_then_the_flight_resumes_and_lands(tmp_path: Path) -> None:
    pressed: dict[str, float] = {}

    def press(s: CycleSnapshot) -> bytes:
        if "pause" not in pressed and s.phase == "mission" and s.mission_t_s >= 2.0:  # the bar moving
            pressed["pause"] = s.t_s
            return b" "
        if "pause" in pressed and "resume" not in pressed and s.t_s >= pressed["pause"] + 3.0:
            pressed["resume"] = s.t_s
            return b" "
        return b""

    report, truth, messages = _fly_with_keys(tmp_path, press)
    assert report.outcome == "landed", (report.reason, messages[-10:])
    assert set(pressed) == {"pause", "resume"}
    cols = _columns(tmp_path)
    t, phase = cols["t_s"], cols["phase_1"]
    paused = phase == PHASE_CODES[Phase.PAUSED]
    assert 2.8 < t[paused][-1] - t[paused][0] < 3.2, (t[paused][0], t[paused][-1])
    assert t[paused][0] - pressed["pause"] < 0.1  # the key took effect at once
    for name in (
        "payload_des_x_m",
        "payload_des_y_m",
        "payload_des_z_m",
        "payload_des_yaw_rad",
        "payload_des_pitch_rad",
        "mission_t_s",
    ):
        assert np.ptp(cols[name][paused]) == 0.0, name  # reference and mission clock stand still
    first = np.argmax(paused)
    assert abs(cols["payload_des_x_m"][first] - cols["payload_des_x_m"][first - 1]) < 0.01  # no jump
    # The vehicles stop with it: after a second, they hardly move.
    settled = paused & (t > t[paused][0] + 1.5)
    for i in range(2):
        assert np.ptp(cols[f"v{i}_x_m"][settled]) < 0.1, i
    # Resumed and completed: the mission clock runs to the mission's end, then set-down and landing.
    mission = phase == PHASE_CODES[Phase.MISSION]
    assert cols["mission_t_s"][mission][-1] > 5.9
    assert PHASE_CODES[Phase.LANDED] in phase
    assert [v.armed for v in truth.server.vehicles] == [False, False]
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "operator: pause: formation holding the payload" in events and "operator: resume after" in events
    # The loop's statistics at the end of the flight, for `groundstation log`.
    assert f"loop: {report.cycles} cycles in" in events and "late cycles" in events and "latency" in events


def test_l_lands_both_vehicles_together_with_the_bar_level(tmp_path: Path) -> None:
    pressed: dict[str, float] = {}

    def press(s: CycleSnapshot) -> bytes:
        if not pressed and s.phase == "mission" and s.mission_t_s >= 2.0:
            pressed["l"] = s.t_s
            return b"l"
        return b""

    report, truth, messages = _fly_with_keys(tmp_path, press)
    assert report.outcome == "landed", (report.reason, messages[-10:])  # by the ground station, not AUTO.LAND
    cols = _columns(tmp_path)
    t, phase = cols["t_s"], cols["phase_1"]
    after = t > pressed["l"] + 0.1
    assert PHASE_CODES[Phase.MISSION] not in phase[after] and np.all(np.isnan(cols["mission_t_s"][after]))
    descent = after & np.isin(phase, [PHASE_CODES[Phase.SETDOWN], PHASE_CODES[Phase.LAND]])
    assert t[descent][-1] - t[descent][0] > 6.0  # set-down and landing: a descent, not a drop
    # The two vehicles' heights in the log: together all the way down (the bar level).
    dz = np.abs(cols["v0_z_m"][descent] - cols["v1_z_m"][descent])
    assert np.max(dz) < 0.06, np.max(dz)
    # In the simulator: the bar's pitch stays small, both touch down within a short time of each other.
    ticks_after = [k for k in truth.ticks if k[0] > truth.ticks[0][0] + 1.0]
    down = []
    for i in range(2):
        z = np.array([k[2][i] for k in ticks_after])
        tt = np.array([k[0] for k in ticks_after])
        up = np.nonzero(z > 0.3)[0]
        assert up.size, f"vehicle {i} never flew"
        below = np.nonzero((tt > tt[up[-1]]) & (z < 0.05))[0]
        assert below.size, f"vehicle {i} did not come down"
        down.append(float(tt[below[0]]))
    assert abs(down[0] - down[1]) < 0.5, down
    tilt = max(abs(math.degrees(k[3])) for k in ticks_after if min(k[2]) > 0.3)
    assert tilt < 5.0, tilt
    assert [v.armed for v in truth.server.vehicles] == [False, False]
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "operator: land: land now" in events and "touchdown" in events
