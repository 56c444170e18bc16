"""The operator's actions in the built-in simulator (``run_simulation`` with scripted actions):
pause holds the formation and stops the mission clock, the flight then resumes and completes;
land sets the bar down and lands both vehicles together with the bar level; quit holds first;
kill stops the motors; every action is in the log. Without actions a flight is unchanged."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from groundstation.config import load_controller, load_pair_config
from groundstation.log.flightlog import read_timeseries
from groundstation.mission import load_mission
from groundstation.mission.flightplan import PHASE_CODES, OperatorAction, Phase
from groundstation.setup import FlightSetup, resolve_setup
from groundstation.sim.runner import ScriptedActions, run_simulation

A = OperatorAction
MOVE = """\
name: move
segments:
  - type: hold
    duration_s: 1.0
    position_m: [0.0, 0.0, 0.6]
  - type: goto
    position_m: [1.0, 0.0, 0.8]
    duration_s: 5.0
  - type: hold
    duration_s: 1.0
"""


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory) -> FlightSetup:
    path = tmp_path_factory.mktemp("mission") / "move.yaml"
    path.write_text(MOVE, encoding="utf-8")
    return resolve_setup(load_pair_config("bebop2-pair"), load_controller("adaptive"), load_mission(path))


def _fly(
    setup: FlightSetup, tmp_path: Path, actions: list[tuple[float, OperatorAction]]
) -> tuple[dict[str, Any], dict[str, np.ndarray], str]:
    """Fly with ``actions`` at mission times; metrics, logged columns (arrays) and events."""
    start = setup.flight_plan().mission_start_s
    result = run_simulation(
        setup, seed=3, log_dir=tmp_path / "log", operator=ScriptedActions([(start + t, a) for t, a in actions])
    )
    cols = {k: np.asarray(v) for k, v in read_timeseries(tmp_path / "log").items()}
    return result.metrics, cols, (tmp_path / "log" / "events.log").read_text(encoding="utf-8")


def _touchdown_times(cols: dict[str, np.ndarray], after_s: float, height_m: float = 0.05) -> tuple[float, float]:
    t = cols["t_s"]
    out = []
    for i in range(2):
        down = (t > after_s) & (cols[f"v{i}_z_m"] < height_m)
        assert np.any(down), f"vehicle {i} never came down"
        out.append(float(t[down][0]))
    return out[0], out[1]


def test_no_actions_fly_the_same_flight(setup: FlightSetup) -> None:
    plain = run_simulation(setup, seed=3)
    scripted = run_simulation(setup, seed=3, operator=ScriptedActions([]))
    assert plain.series.keys() == scripted.series.keys()
    for k in plain.series:
        assert np.array_equal(plain.series[k], scripted.series[k], equal_nan=True), k


def test_pause_holds_the_formation_then_the_flight_resumes_and_completes(setup: FlightSetup, tmp_path: Path) -> None:
    metrics, cols, events = _fly(setup, tmp_path, [(3.0, A.TOGGLE_PAUSE), (7.0, A.TOGGLE_PAUSE)])
    assert metrics["landed"] and not metrics["crashed"], metrics
    start = setup.flight_plan().mission_start_s
    done = [x.split(" s ") for x in metrics["operator_actions"]]
    assert [a for _, a in done] == ["pause", "resume"]
    assert [float(t) for t, _ in done] == pytest.approx([start + 3.0, start + 7.0], abs=0.1)
    paused = cols["phase_1"] == PHASE_CODES[Phase.PAUSED]
    t = cols["t_s"]
    assert 3.8 < t[paused][-1] - t[paused][0] < 4.1  # 4 s paused
    for name in ("payload_des_x_m", "payload_des_y_m", "payload_des_z_m", "payload_des_yaw_rad", "mission_t_s"):
        assert np.ptp(cols[name][paused]) == 0.0, name  # the reference and the mission clock stand still
    assert 2.9 < cols["mission_t_s"][paused][0] < 3.1
    # The bar was moving (goto at ~0.3 m/s): the formation stops it and holds it near the reference.
    held = paused & (t > t[paused][0] + 2.0)
    assert np.max(cols["payload_error_norm_m"][held]) < 0.1
    assert np.max(np.abs(cols["payload_x_m"][held] - cols["payload_des_x_m"][held])) < 0.1
    # Resumed: the whole mission was flown (its clock reaches its end) and the flight landed.
    mission = cols["phase_1"] == PHASE_CODES[Phase.MISSION]
    assert cols["mission_t_s"][mission][-1] > 6.9
    assert metrics["evaluation_covered"] > 0.95
    held_s = float(re.search(r"operator: resume after ([0-9.]+) s paused", events).group(1))  # type: ignore[union-attr]  # known to be set here
    assert held_s == pytest.approx(4.0, abs=0.05) and "operator: pause: formation holding the payload" in events
    assert "phase: paused" in events and "touchdown: motors stopped" in events


def test_land_lands_both_vehicles_together_with_the_bar_level(setup: FlightSetup, tmp_path: Path) -> None:
    metrics, cols, events = _fly(setup, tmp_path, [(3.0, A.LAND)])
    assert metrics["landed"] and not metrics["crashed"], metrics
    t, phase = cols["t_s"], cols["phase_1"]
    t_land = t[np.isnan(cols["mission_t_s"]) & (t > 5.0)][0]  # the mission ended with the key
    descent = (t >= t_land) & np.isin(phase, [PHASE_CODES[Phase.SETDOWN], PHASE_CODES[Phase.LAND]])
    assert np.any(descent)
    assert PHASE_CODES[Phase.MISSION] not in phase[t >= t_land]  # no more mission
    # The bar level all the way down: both vehicles at the same height, the bar's pitch small.
    dz = np.abs(cols["v0_z_m"][descent] - cols["v1_z_m"][descent])
    assert np.max(dz) < 0.05, np.max(dz)
    assert np.max(np.abs(np.degrees(cols["payload_pitch_rad"][descent]))) < 3.0
    # Set down straight below where it was when the key was pressed, then both touch down together.
    at_key = np.argmax(t >= t_land)
    assert abs(cols["payload_x_m"][-1] - cols["payload_des_x_m"][at_key]) < 0.1
    assert cols["payload_z_m"][-1] < 0.05
    t0, t1 = _touchdown_times(cols, t_land)
    assert abs(t0 - t1) < 0.5, (t0, t1)
    assert t0 > t_land + 4.0  # a landing, not a fall
    assert "operator: land: land now" in events and "phase: setdown" in events


def test_quit_holds_then_sets_down_and_lands(setup: FlightSetup, tmp_path: Path) -> None:
    metrics, cols, events = _fly(setup, tmp_path, [(3.0, A.QUIT), (3.5, A.QUIT)])
    assert metrics["landed"], metrics
    t = cols["t_s"]
    hold = (cols["phase_1"] == PHASE_CODES[Phase.HOLD]) & np.isnan(cols["mission_t_s"])
    assert 1.9 < t[hold][-1] - t[hold][0] < 2.1  # the plan's hold (2 s)
    assert "operator: quit: end the mission, holding 2 s" in events
    assert "quit refused: already ending the flight (hold)" in events


def test_kill_stops_the_motors(setup: FlightSetup, tmp_path: Path) -> None:
    metrics, cols, events = _fly(setup, tmp_path, [(-1.0, A.KILL)])  # during the lift, bar barely up
    assert metrics["killed"] is True and metrics["landed"] is False
    assert "operator: kill: motors off" in events and "kill: motors stopped" in events
    assert "phase: mission" not in events  # nothing flown after the kill
    assert len(cols["t_s"]) > 100
