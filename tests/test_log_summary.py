"""``groundstation log`` and ``compare``: the summary of a simulated log agrees with that flight's
``sim --json``; a mission file that does not load, a crash, a cut-off log; the table of flights.
(The summary of a live loopback log is in tests/test_log_plots.py, with its flight.)"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from groundstation.cli import app
from groundstation.log.reader import read_log
from groundstation.log.summary import summarize

runner = CliRunner()

ROUNDED = {
    "recovery_s": 0.01,
    "baseline_p95_m": 1e-4,
    "evaluation_covered": 1e-3,
    "control_rate_hz": 2e-3,
    "max_payload_accel_des_mps2": 1e-3,
    "weight_ratio": 1e-3,
}
"""Keys that --json rounds (to these steps): a 6-digit log value may round to the next step."""


def _agree(sim: Any, log: Any, path: str, out: list[str]) -> None:
    if isinstance(sim, dict):
        for k, v in sim.items():
            if k not in log:
                out.append(f"{path}.{k}: missing in the log summary")
            else:
                _agree(v, log[k], f"{path}.{k}", out)
    elif isinstance(sim, list):
        if not isinstance(log, list) or len(sim) != len(log):
            out.append(f"{path}: {sim!r} != {log!r}")
            return
        for i, (a, b) in enumerate(zip(sim, log)):
            _agree(a, b, f"{path}[{i}]", out)
    elif isinstance(sim, float) and not isinstance(sim, bool):
        key = path.rsplit(".", 1)[-1].split("[")[0]
        step = ROUNDED.get(key, 0.0)
        # 6 significant digits in the CSV: relative 5e-6 on each value (angles near 1.6 rad: 1e-5 rad on a
        # difference of two, 6e-4 deg); params (6 decimals): 2e-6.
        angle = path.split(".")[1].endswith("_deg") if path.count(".") > 1 else False
        tol = step + 1e-9 if step else (1e-3 if angle else 2e-6 + 2e-5 * abs(sim))
        if not (math.isnan(sim) and log is None) and not (isinstance(log, float) and abs(sim - log) <= tol):
            out.append(f"{path}: sim {sim!r} != log {log!r}")
    elif sim != log:
        out.append(f"{path}: sim {sim!r} != log {log!r}")


@pytest.fixture(scope="module")
def task5_pid(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """Paper task 5 (two added masses) flown by the PID preset: its log and its --json."""
    d = tmp_path_factory.mktemp("task5")
    result = runner.invoke(
        app,
        [
            "sim",
            "paper/task5",
            "--controller",
            "pid",
            "--seed",
            "0",
            "--quiet",
            "--json",
            str(d / "sim.json"),
            "--log",
            str(d / "task5-pid"),
        ],
    )
    assert result.exit_code == 0, result.output
    return d / "task5-pid", json.loads((d / "sim.json").read_text())


def test_log_summary_agrees_with_sim_json(task5_pid: tuple[Path, dict[str, Any]]) -> None:
    log_dir, sim = task5_pid
    result = runner.invoke(app, ["log", str(log_dir), "--json", "-"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    diffs: list[str] = []
    _agree({k: v for k, v in sim.items() if k != "mission_file"}, summary, "", diffs)
    assert not diffs, diffs
    assert len(summary["mass_event_recovery"]) == 2  # the part that needs the mission's events
    assert summary["complete"] is True and summary["truncated_reason"] is None and summary["source"] == "simulation"
    assert [p["phase"] for p in summary["phases"]] == [
        "takeoff",
        "lift",
        "mission",
        "hold",
        "setdown",
        "land",
        "landed",
    ]
    starts = {p["phase"]: p["start_s"] for p in summary["phases"]}
    events = {e["text"]: e["t_s"] for e in summary["events"]}
    assert starts["mission"] == pytest.approx(events["phase: mission"], abs=0.05)  # row: plan time of the measurement
    assert any(e["text"].startswith("event: add 180 g") for e in summary["events"])
    assert set(summary["from_metrics_json"]) == {"seed", "wall_time_s", "real_time_factor", "sim_time_s"}


def test_the_table_shows_the_figures(task5_pid: tuple[Path, dict[str, Any]]) -> None:
    log_dir, sim = task5_pid
    result = runner.invoke(app, ["log", str(log_dir)])
    assert result.exit_code == 0, result.output
    text = result.output
    for what in (
        "task5",
        "pid",
        "complete",
        f"{sim['payload_error_norm_m']['rms']:.3f}",
        "recovery after +180 g",
        "phase: setdown",
        "payload position error",
    ):
        assert what in text, (what, text)


def test_a_mission_that_does_not_load_falls_back(task5_pid: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    log_dir, sim = task5_pid
    copy = tmp_path / "copy"
    shutil.copytree(log_dir, copy)
    mission = copy / "mission.yaml"
    # A scenario file named relative to where the mission was: without it, the same figures.
    mission.write_text(mission.read_text() + "\nscenario: ../scenarios/elsewhere.yaml\n")
    s = summarize(read_log(copy))
    assert "without its scenario file" in s["mission_note"] and "elsewhere.yaml" in s["mission_note"]
    assert s["payload_error_norm_m"]["rms"] == pytest.approx(sim["payload_error_norm_m"]["rms"], rel=1e-5)
    assert len(s["mass_event_recovery"]) == 2
    # Not a mission at all: the whole mission phase, the masses from the events log.
    mission.write_text("segments: 3\n")
    s = summarize(read_log(copy))
    assert "whole mission phase" in s["mission_note"]
    lo, hi = s["evaluation_window_s"]
    assert lo == pytest.approx(0.0, abs=0.05)  # the mission phase: from the first segment
    assert hi == pytest.approx(sim["evaluation_window_s"][1], abs=0.05)  # to the end of the last
    assert [r["mass_kg"] for r in s["mass_event_recovery"]] == [0.18, 0.24]
    assert s["max_payload_accel_des_mps2"] == pytest.approx(sim["max_payload_accel_des_mps2"], rel=0.05)


def test_a_crash_in_the_events_is_reported(task5_pid: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    log_dir, _ = task5_pid
    copy = tmp_path / "copy"
    shutil.copytree(log_dir, copy)
    events = copy / "events.log"
    lines = events.read_text().splitlines(keepends=True)
    events.write_text("".join(lines[:-1]) + f"{41.234:10.3f}  CRASH (floor): bar hit the floor\n" + lines[-1])
    s = summarize(read_log(copy))
    assert s["crashed"] is True and s["landed"] is False
    assert s["crash_reason"] == "floor at t = 41.23 s: bar hit the floor"


def test_compare_is_one_table_naming_each_flight(task5_pid: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    log_dir, sim = task5_pid
    cut = tmp_path / "cut-off"
    shutil.copytree(log_dir, cut)
    events = cut / "events.log"
    events.write_text("".join(events.read_text().splitlines(keepends=True)[:-1]))  # no closing line
    result = runner.invoke(app, ["compare", str(log_dir), str(cut)])
    assert result.exit_code == 0, result.output
    rows = [line for line in result.output.splitlines() if line.strip().startswith(("task5-pid", "cut-off"))]
    assert len(rows) == 2, result.output
    assert "complete" in rows[0] and "CUT OFF" in rows[1]
    assert all(f"{sim['payload_error_norm_m']['rms']:.3f}" in r and "task5" in r and "pid" in r for r in rows)
    result = runner.invoke(app, ["log", str(cut)])
    assert result.exit_code == 0 and "cut off" in result.output.lower()


def test_compare_refuses_a_directory_that_is_not_a_log(task5_pid: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    result = runner.invoke(app, ["compare", str(task5_pid[0]), str(tmp_path)])
    assert result.exit_code == 2 and str(tmp_path) in result.output and "Traceback" not in result.output
