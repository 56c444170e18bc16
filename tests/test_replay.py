"""``groundstation replay``: the control core re-run open loop over simulated flight logs.

The controller that flew must give the logged commands exactly (``==`` on every float of every
cycle, also against the simulator's in-memory series, which never went through the CSV), another
preset or a gain moved by 1e-12 must not; bad and old logs give one line, exit code 2.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from groundstation import cli
from groundstation.config import load_controller, load_pair_config, plain_data
from groundstation.log.replay import COMMAND_CHANNELS, LoggedFlight, load_flight, replay_flight
from groundstation.mission.flightplan import OperatorAction
from groundstation.setup import load_setup, resolve_setup
from groundstation.sim.runner import ScriptedActions, SimulationResult, run_simulation

ROOT = Path(__file__).resolve().parent.parent
SHORT_MISSION = """\
name: replay-short
segments:
  - type: hold
    duration_s: 1.5
    position_m: [0.0, 0.0, 0.8]
  - type: goto
    position_m: [0.4, 0.2, 0.9]
    duration_s: 3.0
"""

runner = CliRunner()


def _cmd_names() -> list[str]:
    return [f"cmd{i}_{c}" for i in range(2) for c, _ in COMMAND_CHANNELS]


@pytest.fixture(scope="module")
def short_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, SimulationResult]:
    d = tmp_path_factory.mktemp("short")
    mission = d / "short.yaml"
    mission.write_text(SHORT_MISSION, encoding="utf-8")
    result = run_simulation(load_setup(mission), log_dir=d / "log")
    assert not result.crashed
    return d / "log", result


@pytest.fixture(scope="module")
def task_logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, SimulationResult]]:
    logs = {}
    for task in ("task2", "task5"):
        d = tmp_path_factory.mktemp(task)
        setup = load_setup(ROOT / "missions" / "paper" / f"{task}.yaml")
        result = run_simulation(setup, log_dir=d / "log")
        assert not result.crashed, result.metrics
        logs[task] = (d / "log", result)
    return logs


def _assert_exact(flight: LoggedFlight, result: SimulationResult) -> None:
    """The replay's commands are the logged floats and the simulator's own, every cycle."""
    report = replay_flight(flight)
    assert report.own_controller and report.identical and not report.regression, report.channels
    assert report.cycles == flight.cycles == len(result.series["t_s"]) > 100
    for name in _cmd_names():
        logged, mine, sim = flight.commands[name], report.replayed[name], result.series[name]
        both_nan = np.isnan(mine) & np.isnan(sim)
        assert np.all(both_nan | (mine == sim)), name  # exact, not approx
        assert np.all(both_nan | (mine == logged)), name
    assert len(report.channels) == 8  # roll, pitch, yaw and one vertical channel per vehicle
    assert all(c.rms == 0.0 and c.max_abs == 0.0 and c.first_cycle is None for c in report.channels)


def test_the_controller_that_flew_gives_the_logged_commands_exactly(short_log: tuple[Path, SimulationResult]) -> None:
    log, result = short_log
    flight = load_flight(log)
    assert flight.notes == ()
    # the states read back are the very floats the core stepped on (the CSV round trip is exact)
    for k in (0, flight.cycles // 2, flight.cycles - 1):
        assert flight.states[k][0].t_s == result.series["meas0_t_s"][k]
        assert flight.states[k][1].pos_m[2] == result.series["meas1_z_m"][k]
    _assert_exact(flight, result)


def test_operator_actions_are_replayed(tmp_path: Path) -> None:
    """Pause, resume, pause, land and a refused land (the dashboard's keys, scripted): replayed from
    operator.json before the cycles they preceded, the commands are the logged ones; without the
    file the replay differs from the pause on, and says why it may."""
    mission = tmp_path / "short.yaml"
    mission.write_text(SHORT_MISSION, encoding="utf-8")
    actions = ScriptedActions(
        [
            (9.0, OperatorAction.TOGGLE_PAUSE),
            (11.0, OperatorAction.TOGGLE_PAUSE),
            (12.5, OperatorAction.PAUSE),
            (13.0, OperatorAction.LAND),
            (13.2, OperatorAction.LAND),
        ]
    )
    result = run_simulation(load_setup(mission), log_dir=tmp_path / "log", operator=actions)
    assert result.metrics["landed"], result.metrics
    flight = load_flight(tmp_path / "log")
    assert [r.requested for r in flight.operator] == ["pause/resume", "pause/resume", "pause", "land", "land"]
    assert [r.accepted for r in flight.operator] == [True, True, True, True, False]
    _assert_exact(flight, result)
    (tmp_path / "log" / "operator.json").unlink()
    report = replay_flight(load_flight(tmp_path / "log"))
    assert report.regression and report.first_cycle == flight.operator[0].cycle
    assert any("phase differs" in n and "paused" in n for n in report.notes), report.notes


@pytest.mark.parametrize("task", ["task2", "task5"])
def test_paper_tasks_replay_exactly(task_logs: dict[str, tuple[Path, SimulationResult]], task: str) -> None:
    log, result = task_logs[task]
    flight = load_flight(log)
    flown = load_setup(ROOT / "missions" / "paper" / f"{task}.yaml")
    assert flight.setup.vehicle_models == flown.vehicle_models  # task 2: the model error, as flown
    assert flight.setup.geometry == flown.geometry  # task 5: 1.15 m cables
    if task == "task2":
        assert flight.setup.vehicle_models != load_setup(ROOT / "missions" / "paper" / "task1.yaml").vehicle_models
        assert len(flight.notes) == 1 and "task2-model-error.yaml" in flight.notes[0], flight.notes
    else:
        assert flight.setup.geometry.cable_length_m == 1.15 and flight.notes == ()
        assert result.metrics["weight_ratio"] > 0.3  # the added masses were flown
    _assert_exact(flight, result)


def test_resolving_the_logged_config_again_changes_nothing(task_logs: dict[str, tuple[Path, SimulationResult]]) -> None:
    log, _ = task_logs["task2"]
    pair = load_pair_config(log / "config.yaml")
    flight = load_flight(log)
    again = resolve_setup(pair, flight.setup.controller, flight.setup.mission, simulated=False)
    assert plain_data(again.pair) == plain_data(pair)
    assert again.vehicle_models == pair.vehicle_models


def test_scenario_found_next_to_the_log_is_loaded_and_changes_nothing(
    task_logs: dict[str, tuple[Path, SimulationResult]], tmp_path: Path
) -> None:
    """task2.yaml names ../scenarios/task2-model-error.yaml: put it there; with simulated=False
    its model error is not applied a second time."""
    log, result = task_logs["task2"]
    copy = tmp_path / "flights" / "log"
    shutil.copytree(log, copy)
    (tmp_path / "flights" / "scenarios").mkdir()
    shutil.copy(ROOT / "missions" / "scenarios" / "task2-model-error.yaml", tmp_path / "flights" / "scenarios")
    flight = load_flight(copy)
    assert flight.notes == ()
    assert flight.setup.scenario is not None and flight.setup.scenario.model_error is not None
    _assert_exact(flight, result)


def test_another_preset_differs(short_log: tuple[Path, SimulationResult]) -> None:
    log, _ = short_log
    flight = load_flight(log)
    for preset in ("pid", "paper"):
        report = replay_flight(flight, load_controller(preset))
        assert not report.own_controller and not report.identical and not report.regression
        assert report.controller == preset and report.logged_controller == "adaptive"
        tilt = [c for c in report.channels if c.channel in ("roll_rad", "pitch_rad")]
        assert len(tilt) == 4 and all(c.rms > 1e-4 and c.max_abs >= c.rms and c.differing > 0 for c in tilt), tilt
        assert report.first_cycle is not None and report.first_cycle < 10


def test_a_gain_moved_by_1e_12_is_seen(short_log: tuple[Path, SimulationResult]) -> None:
    """The exactness check can fail: the smallest change of a gain changes some command bits."""
    log, _ = short_log
    flight = load_flight(log)
    params = flight.setup.controller
    moved = dataclasses.replace(params, kappa_1=(params.kappa_1[0] + 1e-12, *params.kappa_1[1:]))
    report = replay_flight(flight, moved)
    assert not report.own_controller and not report.identical
    assert 0.0 < max(c.max_abs for c in report.channels) < 1e-6


def test_latency_retunes_are_replayed_from_their_cycle(
    short_log: tuple[Path, SimulationResult], tmp_path: Path
) -> None:
    """A live flight's delay compensation may switch controller mid-flight (``latency.json``): the
    replay switches at the same cycle. Here the logged flight never switched, so a recorded switch
    to the same parameters changes nothing, and one to other gains differs from that cycle on."""
    log, _ = short_log
    copy = tmp_path / "log"
    shutil.copytree(log, copy)
    params = load_flight(log).setup.controller
    (copy / "latency.json").write_text(json.dumps([{"from_cycle": 50, "controller": plain_data(params)}]))
    assert replay_flight(load_flight(copy)).identical
    slower = dataclasses.replace(params, kappa_d=tuple(0.5 * k for k in params.kappa_d))
    (copy / "latency.json").write_text(json.dumps([{"from_cycle": 50, "controller": plain_data(slower)}]))
    report = replay_flight(load_flight(copy))
    assert not report.identical and report.first_cycle == 50, report.first_cycle


# -- the command -----------------------------------------------------------------------------


def test_cli_identical_exit_0_and_json(short_log: tuple[Path, SimulationResult], tmp_path: Path) -> None:
    log, _ = short_log
    out = tmp_path / "replay.json"
    res = runner.invoke(cli.app, ["replay", str(log), "--json", str(out)])
    assert res.exit_code == 0, res.output
    assert "identical" in res.output and "adaptive" in res.output
    data = json.loads(out.read_text(encoding="utf-8"))
    assert data["identical"] is True and data["regression"] is False and data["first_differing_cycle"] is None
    assert len(data["channels"]) == 8 and all(c["max_abs"] == 0.0 for c in data["channels"])


def test_cli_other_controllers_exit_0(short_log: tuple[Path, SimulationResult], tmp_path: Path) -> None:
    log, _ = short_log
    out = tmp_path / "pid.json"
    res = runner.invoke(cli.app, ["replay", str(log), "--controller", "pid", "--json", str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text(encoding="utf-8"))
    assert data["controller"] == "pid" and not data["identical"] and not data["own_controller"]
    assert all(c["rms"] > 0.0 for c in data["channels"] if c["channel"] in ("roll_rad", "pitch_rad"))
    # a controllers file whose default preset is the one that flew, gains unchanged: its own controller
    presets = tmp_path / "controllers.yaml"
    gains = plain_data(load_controller("adaptive"))
    presets.write_text(json.dumps({"default": "adaptive", "presets": {"adaptive": gains}}), encoding="utf-8")
    res = runner.invoke(cli.app, ["replay", str(log), "--controllers", str(presets)])
    assert res.exit_code == 0 and "identical" in res.output, res.output
    # the same name with another gain: another controller, exit 0
    gains["kappa_d"] = [1.0, 1.0, 3.0]
    presets.write_text(json.dumps({"default": "adaptive", "presets": {"adaptive": gains}}), encoding="utf-8")
    res = runner.invoke(cli.app, ["replay", str(log), "--controllers", str(presets), "--json", str(out)])
    assert res.exit_code == 0, res.output
    assert not json.loads(out.read_text(encoding="utf-8"))["identical"]


def _copy_with_csv(log: Path, tmp_path: Path, edit: Callable[[str], str]) -> Path:
    copy = tmp_path / "log"
    shutil.copytree(log, copy)
    csv_path = copy / "timeseries.csv"
    csv_path.write_text(edit(csv_path.read_text(encoding="utf-8")), encoding="utf-8")
    return copy


def test_cli_a_changed_command_is_a_regression_exit_1(short_log: tuple[Path, SimulationResult], tmp_path: Path) -> None:
    """One logged command one bit off (as if the core had changed): exit 1, naming the cycle."""
    log, _ = short_log
    header = (log / "timeseries.csv").read_text(encoding="utf-8").splitlines()[0].split(",")
    col = header.index("cmd1_pitch_rad")

    def edit(text: str) -> str:
        lines = text.splitlines(keepends=True)
        fields = lines[41].rstrip("\n").split(",")  # row 41 = cycle 40
        fields[col] = repr(float(np.nextafter(float(fields[col]), np.inf)))
        lines[41] = ",".join(fields) + "\n"
        return "".join(lines)

    copy = _copy_with_csv(log, tmp_path, edit)
    out = tmp_path / "r.json"
    res = runner.invoke(cli.app, ["replay", str(copy), "--json", str(out)])
    assert res.exit_code == 1, res.output
    assert "REGRESSION" in res.output
    data = json.loads(out.read_text(encoding="utf-8"))
    assert data["regression"] and data["first_differing_cycle"] == 40
    (pitch,) = [c for c in data["channels"] if c["vehicle"] == 1 and c["channel"] == "pitch_rad"]
    assert pitch["differing"] == 1 and 0.0 < pitch["max_abs"] < 1e-15
    assert all(c["differing"] == 0 for c in data["channels"] if c is not pitch)


@pytest.mark.parametrize("cut", [200, 2])  # in the middle of the row, in its last value
def test_a_cut_off_last_row_is_left_out_and_said(
    short_log: tuple[Path, SimulationResult], tmp_path: Path, cut: int
) -> None:
    log, result = short_log
    copy = _copy_with_csv(log, tmp_path, lambda text: text[: len(text) - cut])
    flight = load_flight(copy)
    assert flight.cycles == len(result.series["t_s"]) - 1
    assert len(flight.notes) == 1 and "cut off" in flight.notes[0]
    assert replay_flight(flight).identical


def test_old_log_without_measured_columns_one_line_error(
    short_log: tuple[Path, SimulationResult], tmp_path: Path
) -> None:
    log, _ = short_log

    def strip_measured(text: str) -> str:
        rows = [line.split(",") for line in text.splitlines()]
        keep = [j for j, name in enumerate(rows[0]) if not name.startswith("meas")]
        return "".join(",".join(r[j] for j in keep) + "\n" for r in rows)

    copy = _copy_with_csv(log, tmp_path, strip_measured)
    res = runner.invoke(cli.app, ["replay", str(copy)])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "no measured-state columns" in lines[0] and "timeseries.csv" in lines[0], res.output
    assert "Traceback" not in res.output


@pytest.mark.parametrize(
    ("damage", "expected"),
    [
        ("missing-dir", "no such directory"),
        ("no-plan", "plan.json is missing"),
        ("bad-plan", "plan.json"),
        ("bad-row", "row 5"),
        ("no-rows", "no control cycle"),
    ],
)
def test_bad_logs_one_line_error(
    short_log: tuple[Path, SimulationResult], tmp_path: Path, damage: str, expected: str
) -> None:
    log, _ = short_log
    copy = tmp_path / "log"
    if damage != "missing-dir":
        shutil.copytree(log, copy)
    csv_path = copy / "timeseries.csv"
    if damage == "no-plan":
        (copy / "plan.json").unlink()
    elif damage == "bad-plan":
        (copy / "plan.json").write_text('{"bar_start": {"position_m": [1, 2]}}', encoding="utf-8")
    elif damage == "bad-row":
        lines = csv_path.read_text(encoding="utf-8").splitlines(keepends=True)
        lines[4] = lines[4].replace(",", ",oops,", 1)
        csv_path.write_text("".join(lines), encoding="utf-8")
    elif damage == "no-rows":
        csv_path.write_text(csv_path.read_text(encoding="utf-8").splitlines(keepends=True)[0], encoding="utf-8")
    res = runner.invoke(cli.app, ["replay", str(copy)])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0] and "Traceback" not in res.output, res.output
