"""End to end: every shipped paper task flown in simulation with each controller preset.

These are the acceptance scenarios of issue 2. Each flight takes off with the bar on the floor,
lifts it, flies the task, holds, sets it down and lands; the metrics are taken over the mission's
evaluation window. Results are cached per (task, preset) for the whole module.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import pytest

from groundstation.config import load_controller, load_pair_config
from groundstation.sim.metrics import GOOD_TRACKING_ERROR_NORM_M, GOOD_TRACKING_ORIENTATION_DEG
from groundstation.mission import load_mission
from groundstation.sim.runner import SimulationResult, effective_setup, run_simulation

pytestmark = pytest.mark.e2e

ROOT = Path(__file__).resolve().parent.parent
PAPER_TASKS = ("task1", "task1-fast", "task2", "task3", "task4", "task5")
PRESETS = ("paper", "adaptive", "pid")


@functools.lru_cache(maxsize=None)
def flight(task: str, preset: str, seed: int = 0) -> SimulationResult:
    mission = load_mission(ROOT / "missions" / "paper" / f"{task}.yaml")
    setup = effective_setup(mission, load_pair_config(), load_controller(preset), seed)
    return run_simulation(setup)


def test_every_paper_task_is_shipped() -> None:
    shipped = {p.stem for p in (ROOT / "missions" / "paper").glob("*.yaml")}
    assert set(PAPER_TASKS) <= shipped


@pytest.mark.parametrize("task", PAPER_TASKS)
@pytest.mark.parametrize("preset", ("paper", "adaptive"))
def test_no_crash(task: str, preset: str) -> None:
    m = flight(task, preset).metrics
    assert not m["crashed"], m["crash_reason"]
    assert m["evaluation_covered"] > 0.95


@pytest.mark.parametrize("task", PAPER_TASKS)
def test_adaptive_tracks_within_the_papers_good_tracking(task: str) -> None:
    m = flight(task, "adaptive").metrics
    assert m["payload_error_norm_m"]["rms"] < GOOD_TRACKING_ERROR_NORM_M, m["payload_error_norm_m"]


@pytest.mark.parametrize("task", PAPER_TASKS)
def test_adaptive_beats_the_published_law_and_the_tuned_pid(task: str) -> None:
    """Our controller against the paper's law and the PID tuned on task 1, side by side (seed 0).

    Measured margins (docs/tuning.md): at least 2x on every task, so a 1.3x bound holds with room.
    """
    ours = flight(task, "adaptive").metrics["payload_error_norm_m"]["rms"]
    for other in ("paper", "pid"):
        m = flight(task, other).metrics
        theirs = math.inf if m["crashed"] else m["payload_error_norm_m"]["rms"]
        assert 1.3 * ours < theirs, (task, other, ours, theirs)


def test_adapted_parameters_move() -> None:
    """The adaptive preset's drag terms follow the payload share (b falls by > 10 % on task 1)."""
    m = flight("task1", "adaptive").metrics
    for p0, p1 in zip(m["params_initial"], m["params_final"]):
        assert p1["b1"] < 0.9 * p0["b1"] and p1["b2"] < 0.9 * p0["b2"], (p0, p1)


def test_task4_orientation_within_10_deg() -> None:
    m = flight("task4", "adaptive").metrics
    assert m["payload_yaw_error_deg"]["rms"] < GOOD_TRACKING_ORIENTATION_DEG, m["payload_yaw_error_deg"]
    assert m["payload_pitch_error_deg"]["rms"] < GOOD_TRACKING_ORIENTATION_DEG, m["payload_pitch_error_deg"]


def test_task5_recovers_within_5_s_after_each_mass() -> None:
    m = flight("task5", "adaptive").metrics
    events = m["mass_event_recovery"]
    assert [round(e["mass_kg"], 3) for e in events] == [0.18, 0.24]
    for e in events:
        assert e["recovery_s"] is not None and e["recovery_s"] <= 5.0, e
    assert m["weight_ratio"] == pytest.approx(0.575, abs=1e-3)


def test_metrics_have_the_documented_keys() -> None:
    m = flight("task1", "adaptive").metrics
    for key in ("mission", "controller", "sim_time_s", "wall_time_s", "crashed", "crash_reason",
                "payload_error_norm_m", "payload_yaw_error_deg", "payload_pitch_error_deg",
                "max_payload_accel_des_mps2", "weight_ratio", "params_initial", "params_final"):
        assert key in m
    for key in ("rms", "p95", "max"):
        assert key in m["payload_error_norm_m"]
    assert m["weight_ratio"] == pytest.approx(0.335, abs=1e-3)
    assert len(m["params_initial"]) == 2 and set(m["params_initial"][0]) == set(m["params_final"][0])


def test_task1_fast_reaches_the_papers_acceleration() -> None:
    m = flight("task1-fast", "adaptive").metrics
    assert 1.5 <= m["max_payload_accel_des_mps2"] <= 1.8
