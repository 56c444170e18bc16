"""End to end: every shipped paper task flown in simulation with each controller preset, held to
what README.md says of it.

README.md, section "Controllers, and what the simulation reproduces of the paper", prints a
results table (per task and preset: payload error RMS / max, bar yaw RMS, task 4 pitch RMS, task 5
recovery after each added mass) and a table of the paper's claims with their verdicts. Here:

* every figure of the results table is pinned (``README_TABLE``, which mirrors it: a test checks
  that the two agree, so the README cannot be edited alone): the measured figure is at most
  ``FACTOR`` times the printed one and, if the printed figure is large enough to mean something,
  at least the printed one over ``FACTOR``, so a regression fails and so does an unrecorded
  improvement (update the README and the table together);
* every claim is checked for every preset it names; a crash fails the test that compares
  presets, it never counts as an infinitely bad score;
* the simulator is seeded: the same seed flown twice gives the same metrics.

Each flight takes off with the bar on the floor, lifts it, flies the task, holds, sets it down and
lands; the metrics are taken over the mission's evaluation window. Every (task, preset, seed) is
flown once per module, in at most two processes, by the module-scoped fixture ``flights``; the
tests only read its cached metrics.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import re
import traceback
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from groundstation.config import load_controller, load_pair_config
from groundstation.mission import load_mission
from groundstation.setup import resolve_setup
from groundstation.sim.metrics import GOOD_TRACKING_ORIENTATION_DEG
from groundstation.sim.runner import run_simulation

pytestmark = pytest.mark.e2e

ROOT = Path(__file__).resolve().parent.parent

Metrics = dict[str, Any]


def fly(task: str, preset: str, seed: int = 0) -> Metrics:
    """Fly the paper task ``missions/paper/<task>.yaml`` with the controller preset ``preset`` on
    the default pair config; return the run's metrics (the keys of ``groundstation sim --json``).

    The only place in this module that builds and runs a simulation. Module level and returning
    plain data, so that it runs in a worker process.
    """
    mission = load_mission(ROOT / "missions" / "paper" / f"{task}.yaml")
    setup = resolve_setup(load_pair_config(), load_controller(preset), mission)
    return run_simulation(setup, seed=seed).metrics


PAPER_TASKS = ("task1", "task1-fast", "task2", "task3", "task4", "task5")
"""The tasks of the README's results table."""
SHIPPED_TASKS = (*PAPER_TASKS, "task5-abrupt")
"""Every mission in missions/paper/ ("no preset crashes on any task")."""
PRESETS = ("paper", "adaptive", "pid")
DRAG_PLATE_SEEDS = (0, 1, 2)
"""The README: the PID does not crash with drag plates "on any seed"."""

FLIGHTS: tuple[tuple[str, str, int], ...] = (
    *((task, preset, 0) for task in SHIPPED_TASKS for preset in PRESETS),
    *(("task3", "pid", seed) for seed in DRAG_PLATE_SEEDS if seed != 0),
)
"""Everything this module flies (once each)."""

WORKERS = min(2, os.cpu_count() or 1)
"""Processes flying in parallel (CI has 2 cores)."""

# --- The README's results table ----------------------------------------------------------------


@dataclass(frozen=True)
class ReadmeFigures:
    """One cell of the README's results table, as printed (None / empty: not printed)."""

    rms_m: float
    """Payload centre error norm RMS [m], printed to 1 mm."""
    max_m: float
    """Payload centre error norm max [m], printed to 1 cm."""
    yaw_rms_deg: float | None = None
    """Bar yaw error RMS [deg], printed to 0.1 deg."""
    pitch_rms_deg: float | None = None
    """Bar pitch error RMS [deg] (task 4), printed to 0.1 deg."""
    recovery_s: tuple[float, ...] = ()
    """Task 5: seconds until the error is back at its pre-event level, per added mass, to 0.1 s."""


R = ReadmeFigures
# Mirrors the results table of README.md ("Controllers, and what the simulation reproduces of the
# paper"; seed 0, default config), figure for figure. Update the two together:
# test_readme_table_is_mirrored fails if they disagree.
README_TABLE: dict[tuple[str, str], ReadmeFigures] = {
    ("task1", "paper"): R(0.214, 0.42, yaw_rms_deg=1.7),
    ("task1", "adaptive"): R(0.009, 0.02, yaw_rms_deg=0.6),
    ("task1", "pid"): R(0.024, 0.07, yaw_rms_deg=0.3),
    ("task1-fast", "paper"): R(0.446, 0.84, yaw_rms_deg=16.9),
    ("task1-fast", "adaptive"): R(0.019, 0.04, yaw_rms_deg=0.6),
    ("task1-fast", "pid"): R(0.220, 0.34, yaw_rms_deg=0.6),
    ("task2", "paper"): R(0.147, 0.31, yaw_rms_deg=0.6),
    ("task2", "adaptive"): R(0.019, 0.03, yaw_rms_deg=0.4),
    ("task2", "pid"): R(0.040, 0.09, yaw_rms_deg=0.3),
    ("task3", "paper"): R(0.389, 0.74, yaw_rms_deg=8.5),
    ("task3", "adaptive"): R(0.010, 0.03, yaw_rms_deg=0.1),
    ("task3", "pid"): R(0.282, 0.34, yaw_rms_deg=0.7),
    ("task4", "paper"): R(0.198, 0.42, yaw_rms_deg=7.2, pitch_rms_deg=1.9),
    ("task4", "adaptive"): R(0.008, 0.02, yaw_rms_deg=0.7, pitch_rms_deg=0.1),
    ("task4", "pid"): R(0.109, 0.14, yaw_rms_deg=6.8, pitch_rms_deg=1.2),
    ("task5", "paper"): R(0.092, 0.28, recovery_s=(1.8, 3.3)),
    ("task5", "adaptive"): R(0.008, 0.05, recovery_s=(0.8, 1.0)),
    ("task5", "pid"): R(0.085, 0.23, recovery_s=(1.2, 0.0)),
}
README_ROW_LABELS = {
    "task1": "task 1",
    "task1-fast": "task 1 fast (1.6 m/s^2)",
    "task2": "task 2 (20 % model error)",
    "task3": "task 3 (drag plates)",
    "task4": "task 4 (yaw tangent, pitch 20 deg)",
    "task5": "task 5 (+180 g, +240 g; recovery)",
}
"""First cell of each row of the README's results table."""

# Mirrors README.md "How far the adaptation moves" (the `adaptive` preset, both vehicles):
# (task, parameter) -> (initial, final) as printed. Update the two together.
README_ADAPTATION: dict[tuple[str, str], tuple[float, float]] = {
    ("task1", "a1"): (0.39, 0.39),
    ("task1", "b1"): (0.182, 0.165),
    ("task1", "b2"): (0.173, 0.127),
    ("task5", "b1"): (0.182, 0.146),
    ("task2", "a2"): (0.32, 0.365),
}

FACTOR = 1.5
"""A measured figure may be at most this times the README's (and, if meaningful, not below 1/this)."""
MEANINGFUL_UNITS = 5
"""A figure printed as fewer units of its last digit than this gets no lower bound (0.03 m, 0.3 deg)."""


def _figures(row: ReadmeFigures, m: Metrics) -> Iterator[tuple[str, float, float | None, float]]:
    """(name, README figure, measured figure or None if never reached, print resolution)."""
    yield "error RMS [m]", row.rms_m, m["payload_error_norm_m"]["rms"], 0.001
    yield "error max [m]", row.max_m, m["payload_error_norm_m"]["max"], 0.01
    if row.yaw_rms_deg is not None:
        yield "yaw RMS [deg]", row.yaw_rms_deg, m["payload_yaw_error_deg"]["rms"], 0.1
    if row.pitch_rms_deg is not None:
        yield "pitch RMS [deg]", row.pitch_rms_deg, m["payload_pitch_error_deg"]["rms"], 0.1
    events = m.get("mass_event_recovery", [])
    assert len(events) == len(row.recovery_s), events
    for i, (readme_s, e) in enumerate(zip(row.recovery_s, events)):
        yield f"recovery {i + 1} [s]", readme_s, e["recovery_s"], 0.1


def _bounds(readme: float, resolution: float) -> tuple[float, float]:
    """Allowed [lower, upper] for a measured figure printed as ``readme`` to ``resolution``.

    Upper: ``FACTOR`` times the figure, or one printed unit above it (for a figure printed as 0.0).
    Lower: the figure over ``FACTOR`` if it is at least ``MEANINGFUL_UNITS`` printed units, else 0.
    """
    upper = max(FACTOR * readme, readme + resolution)
    lower = readme / FACTOR if readme >= MEANINGFUL_UNITS * resolution - 1e-12 else 0.0
    return lower, upper


# --- Flying, once ------------------------------------------------------------------------------


def _fly_or_traceback(key: tuple[str, str, int]) -> Metrics | str:
    """``fly(*key)``, or the traceback text if it raised (so one broken flight fails only its tests)."""
    try:
        return fly(*key)
    except Exception:
        return traceback.format_exc()


class Flights:
    """The cached metrics of every flight in ``FLIGHTS``."""

    def __init__(self, results: dict[tuple[str, str, int], Metrics | str]) -> None:
        self._results = results

    def __call__(self, task: str, preset: str, seed: int = 0) -> Metrics:
        r = self._results[(task, preset, seed)]
        if isinstance(r, str):
            pytest.fail(f"flying {task} with {preset} (seed {seed}) raised:\n{r}", pytrace=False)
        return r

    def flown(self, task: str, preset: str, seed: int = 0) -> Metrics:
        """The metrics, after asserting the flight did not crash and covered its evaluation window."""
        m = self(task, preset, seed)
        assert m["crashed"] is False, f"{task} with {preset} (seed {seed}) crashed: {m['crash_reason']}"
        assert m["evaluation_covered"] > 0.95, (task, preset, seed, m["evaluation_covered"])
        return m


@pytest.fixture(scope="module")
def flights() -> Flights:
    if WORKERS <= 1:
        return Flights({key: _fly_or_traceback(key) for key in FLIGHTS})
    # fork: the workers find `_fly_or_traceback` in this already imported module.
    ctx = multiprocessing.get_context("fork")
    longest_first = sorted(FLIGHTS, key=lambda k: not k[0].startswith("task5"))
    with ProcessPoolExecutor(max_workers=WORKERS, mp_context=ctx) as pool:
        results = dict(zip(longest_first, pool.map(_fly_or_traceback, longest_first)))
    return Flights(results)


# --- The README's figures ----------------------------------------------------------------------


def test_every_paper_task_is_shipped() -> None:
    shipped = {p.stem for p in (ROOT / "missions" / "paper").glob("*.yaml")}
    assert set(SHIPPED_TASKS) == shipped


def test_readme_table_is_mirrored() -> None:
    """README_TABLE holds exactly the README's results table (no flight)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    header = re.search(r"^\| task \| (.+) \|$", text, re.MULTILINE)
    assert header is not None, "results table header not found in README.md"
    columns = [c.strip() for c in header.group(1).split("|")]
    assert sorted(columns) == sorted(PRESETS), columns
    for task, label in README_ROW_LABELS.items():
        line = re.search(rf"^\| {re.escape(label)} \|(.+)\|$", text, re.MULTILINE)
        assert line is not None, f"row {label!r} not found in README.md"
        for preset, cell in zip(columns, line.group(1).split("|")):
            row = README_TABLE[(task, preset)]
            ours = [row.rms_m, row.max_m, row.yaw_rms_deg, row.pitch_rms_deg, *row.recovery_s]
            printed = [float(x) for x in re.findall(r"\d+(?:\.\d+)?", cell)]
            assert printed == [x for x in ours if x is not None], (task, preset, cell)
    assert len(README_TABLE) == len(README_ROW_LABELS) * len(PRESETS)


@pytest.mark.parametrize(("task", "preset"), list(README_TABLE))
def test_figures_as_in_the_readme(flights: Flights, task: str, preset: str) -> None:
    m = flights.flown(task, preset)
    rows, bad = [], False
    for name, readme, measured, resolution in _figures(README_TABLE[(task, preset)], m):
        lower, upper = _bounds(readme, resolution)
        ok = measured is not None and lower <= measured <= upper
        bad |= not ok
        shown = "never" if measured is None else f"{measured:.4g}"
        rows.append(
            f"  {name:16s} measured {shown:>7s}  README {readme:<6g} allowed [{lower:.4g}, {upper:.4g}]"
            + ("" if ok else "  <-- out")
        )
    assert not bad, f"{task} with {preset} no longer as README.md says (update both?):\n" + "\n".join(rows)


def _comparable(m: Metrics) -> str:
    return json.dumps({k: v for k, v in m.items() if k not in ("wall_time_s", "real_time_factor")}, sort_keys=True)


def test_same_seed_same_metrics(flights: Flights) -> None:
    """Seeded: flown again here (in this process, the cached one in a worker), identical metrics."""
    again = fly("task3", "adaptive", 0)
    assert _comparable(again) == _comparable(flights("task3", "adaptive", 0))


# --- The README's claims -----------------------------------------------------------------------


@pytest.mark.parametrize("task", SHIPPED_TASKS)
@pytest.mark.parametrize("preset", PRESETS)
def test_no_preset_crashes_on_any_task(flights: Flights, task: str, preset: str) -> None:
    flights.flown(task, preset)


@pytest.mark.parametrize("task", PAPER_TASKS)
def test_adaptive_beats_the_published_law_and_the_tuned_pid(flights: Flights, task: str) -> None:
    """Ours against the paper's law and the PID tuned on task 1, seed 0 (none may crash).

    Measured margins (docs/tuning.md): at least 2x on every task, so a 1.3x bound holds with room.
    """
    ours = flights.flown(task, "adaptive")["payload_error_norm_m"]["rms"]
    for other in ("paper", "pid"):
        theirs = flights.flown(task, other)["payload_error_norm_m"]["rms"]
        assert 1.3 * ours < theirs, (task, other, ours, theirs)


@pytest.mark.parametrize("task", ("task1", "task2"))
def test_claim_adaptive_beats_pid_holds_for_ours_not_for_the_published_law(flights: Flights, task: str) -> None:
    """README: "not reproduced for the published law ...; holds for ours (2x better)"."""
    rms = {p: flights.flown(task, p)["payload_error_norm_m"]["rms"] for p in PRESETS}
    assert rms["paper"] > rms["pid"], rms
    assert rms["pid"] / rms["adaptive"] >= 1.5, rms  # "2x", to one figure


def test_claim_pid_does_not_fail_at_1_6_mps2(flights: Flights) -> None:
    """README: no crash, max 0.34 m (9x worse than on task 1, in RMS); the published law exceeds 50 cm."""
    pid_fast, pid = flights.flown("task1-fast", "pid"), flights.flown("task1", "pid")
    assert pid_fast["payload_error_norm_m"]["max"] < 0.5, pid_fast["payload_error_norm_m"]
    ratio = pid_fast["payload_error_norm_m"]["rms"] / pid["payload_error_norm_m"]["rms"]
    assert 9 / FACTOR <= ratio <= 9 * FACTOR, ratio
    assert flights.flown("task1-fast", "paper")["payload_error_norm_m"]["max"] > 0.5


@pytest.mark.parametrize("seed", DRAG_PLATE_SEEDS)
def test_claim_pid_does_not_crash_with_drag_plates(flights: Flights, seed: int) -> None:
    flights.flown("task3", "pid", seed)


@pytest.mark.parametrize("preset", PRESETS)
def test_claim_task4_orientation_within_10_deg(flights: Flights, preset: str) -> None:
    m = flights.flown("task4", preset)
    assert m["payload_yaw_error_deg"]["rms"] < GOOD_TRACKING_ORIENTATION_DEG, m["payload_yaw_error_deg"]
    assert m["payload_pitch_error_deg"]["rms"] < GOOD_TRACKING_ORIENTATION_DEG, m["payload_pitch_error_deg"]


@pytest.mark.parametrize("preset", PRESETS)
def test_claim_task5_recovers_within_5_s_after_each_mass(flights: Flights, preset: str) -> None:
    m = flights.flown("task5", preset)
    events = m["mass_event_recovery"]
    assert [round(e["mass_kg"], 3) for e in events] == [0.18, 0.24]
    for e in events:
        assert e["recovery_s"] is not None, f"{preset}: never recovered after {e}"
        assert e["recovery_s"] <= 5.0, (preset, e)
    assert m["weight_ratio"] == pytest.approx(0.575, abs=1e-3)


@pytest.mark.parametrize(("task", "parameter"), list(README_ADAPTATION))
def test_adapted_parameters_move_as_the_readme_says(flights: Flights, task: str, parameter: str) -> None:
    """Initial value as printed; the move (final - initial) within FACTOR of the printed move, or
    under 0.01 where the README says the parameter stays put."""
    readme_initial, readme_final = README_ADAPTATION[(task, parameter)]
    readme_move = readme_final - readme_initial
    m = flights.flown(task, "adaptive")
    for vehicle, (p0, p1) in enumerate(zip(m["params_initial"], m["params_final"])):
        move = p1[parameter] - p0[parameter]
        where = (task, parameter, f"vehicle {vehicle}", p0[parameter], p1[parameter])
        assert p0[parameter] == pytest.approx(readme_initial, abs=0.005), where
        if abs(readme_move) < 1e-9:
            assert abs(move) < 0.01, where
        else:
            assert move * readme_move > 0, where
            assert abs(readme_move) / FACTOR <= abs(move) <= FACTOR * abs(readme_move), where


# --- Other end-to-end behaviour -----------------------------------------------------------------


def test_metrics_have_the_documented_keys(flights: Flights) -> None:
    m = flights("task1", "adaptive")
    for key in (
        "mission",
        "controller",
        "sim_time_s",
        "wall_time_s",
        "crashed",
        "crash_reason",
        "payload_error_norm_m",
        "payload_yaw_error_deg",
        "payload_pitch_error_deg",
        "max_payload_accel_des_mps2",
        "weight_ratio",
        "params_initial",
        "params_final",
    ):
        assert key in m
    for key in ("rms", "p95", "max"):
        assert key in m["payload_error_norm_m"]
    assert m["weight_ratio"] == pytest.approx(0.335, abs=1e-3)
    assert len(m["params_initial"]) == 2 and set(m["params_initial"][0]) == set(m["params_final"][0])


def test_task1_fast_reaches_the_papers_acceleration(flights: Flights) -> None:
    m = flights("task1-fast", "adaptive")
    assert 1.5 <= m["max_payload_accel_des_mps2"] <= 1.8
