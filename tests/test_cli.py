"""The ``groundstation`` command line as a user runs it (typer's CliRunner, real files)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from groundstation.cli import app
from groundstation.log.flightlog import read_timeseries

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "missions" / "examples" / "hover-and-move.yaml"
runner = CliRunner()


def test_sim_writes_json_metrics_and_a_flight_log(tmp_path: Path) -> None:
    out = tmp_path / "m.json"
    log = tmp_path / "log"
    result = runner.invoke(
        app, ["sim", str(EXAMPLE), "--controller", "adaptive", "--seed", "3", "--json", str(out), "--log", str(log)]
    )
    assert result.exit_code == 0, result.output
    assert "payload position error" in result.output
    m = json.loads(out.read_text())
    assert m["mission"] == "hover-and-move" and m["controller"] == "adaptive" and m["seed"] == 3
    assert m["crashed"] is False and m["crash_reason"] is None
    assert m["payload_error_norm_m"]["rms"] < 0.08  # measured 0.032 m (seed 3)
    for name in (
        "timeseries.csv",
        "columns.json",
        "metrics.json",
        "mission.yaml",
        "config.yaml",
        "controller.yaml",
        "events.log",
    ):
        assert (log / name).is_file(), name
    cols = json.loads((log / "columns.json").read_text())
    assert all(c["name"].endswith(("_s", "_m", "_m_s", "_rad", "_1", "_n", "_kg")) for c in cols)
    series = read_timeseries(log)
    assert len(series["t_s"]) > 100
    assert set(c["name"] for c in cols) == set(series)
    assert "phase: mission" in (log / "events.log").read_text()


def test_sim_json_to_stdout_is_one_object() -> None:
    result = runner.invoke(app, ["sim", str(EXAMPLE), "--controller", "pid", "--json", "-", "--quiet"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["controller"] == "pid"


def test_unknown_controller_is_a_one_line_error() -> None:
    result = runner.invoke(app, ["sim", str(EXAMPLE), "--controller", "lqr"])
    assert result.exit_code == 2
    assert "lqr" in result.output and "adaptive" in result.output and "Traceback" not in result.output


BAD_MISSIONS = {
    "typo.yaml": (
        "name: x\nsegments:\n  - type: hold\n    duraton_s: 3\n    position_m: [0, 0, 1]\n",
        ":4:",
        "did you mean 'duration_s'",
    ),
    "string_period.yaml": (
        "name: x\nsegments:\n  - type: circle\n    rx_m: 1\n    ry_m: 1\n    z0_m: 0.6\n"
        "    period_s: fast\n    cycles: 1\n",
        ":7:",
        "period_s",
    ),
    "negative.yaml": (
        "name: x\nsegments:\n  - type: hold\n    duration_s: -2\n    position_m: [0, 0, 1]\n",
        ":",
        "duration_s",
    ),
    "empty.yaml": ("", "empty.yaml", "empty"),
    "missing.yaml": ("name: x\n", "missing.yaml", "segments"),
}


@pytest.mark.parametrize("name", sorted(BAD_MISSIONS))
@pytest.mark.parametrize("command", ("sim", "check"))
def test_bad_mission_gets_one_line_naming_file_and_place(tmp_path: Path, name: str, command: str) -> None:
    text, where, what = BAD_MISSIONS[name]
    path = tmp_path / name
    path.write_text(text)
    result = runner.invoke(app, [command, str(path)])
    assert result.exit_code == 2, result.output
    line = " ".join(result.output.split())
    assert str(path) in line and where in line and what in line, line
    assert "Traceback" not in result.output


def test_binary_mission_file(tmp_path: Path) -> None:
    path = tmp_path / "blob.yaml"
    path.write_bytes(bytes(range(256)) * 4)
    result = runner.invoke(app, ["sim", str(path)])
    assert result.exit_code == 2
    assert str(path) in " ".join(result.output.split()) and "binary" in result.output


def test_check_accepts_the_paper_tasks_and_refuses_events_for_real_flight() -> None:
    ok = runner.invoke(app, ["check", str(ROOT / "missions" / "paper" / "task1.yaml")])
    assert ok.exit_code == 0, ok.output
    real = runner.invoke(app, ["check", "--real", str(ROOT / "missions" / "paper" / "task5.yaml")])
    assert real.exit_code == 1
    assert "simulation" in real.output


def test_bad_config_gets_one_line_naming_file_and_place(tmp_path: Path) -> None:
    cfg = tmp_path / "pair.yaml"
    text = (ROOT / "configs" / "bebop2-pair.yaml").read_text().replace("control_rate_hz: 30.0", "control_rate_hz: fast")
    cfg.write_text(text)
    line_no = next(i for i, line in enumerate(text.splitlines(), 1) if line.startswith("control_rate_hz"))
    result = runner.invoke(app, ["sim", str(EXAMPLE), "--config", str(cfg)])
    assert result.exit_code == 2
    line = " ".join(result.output.split())
    assert f"{cfg}:{line_no}:" in line and "control_rate_hz" in line, line
    typo = tmp_path / "typo.yaml"
    typo.write_text(text.replace("control_rate_hz: fast", "control_rate_hz: 30").replace("  mocap: {", "  mocapp: {"))
    result = runner.invoke(app, ["sim", str(EXAMPLE), "--config", str(typo)])
    assert result.exit_code == 2 and "did you mean 'mocap'" in " ".join(result.output.split())


def test_shipped_configs_load_and_agree_on_the_airframes() -> None:
    from groundstation.config import load_controller, load_pair_config
    from groundstation.setup import resolve_setup

    bebop = load_pair_config(ROOT / "configs" / "bebop2-pair.yaml")
    px4 = load_pair_config(ROOT / "configs" / "px4-pair.yaml")
    assert [v.model.autopilot.value for v in bebop.vehicles] == ["climb_rate", "climb_rate"]
    assert [v.model.autopilot.value for v in px4.vehicles] == ["thrust", "thrust"]
    assert bebop.vehicles[0].model.identified_a == (0.39, 0.40, 0.25)
    assert bebop.vehicles[0].model.identified_b == (0.21, 0.20, 1.01)
    assert bebop.control_rate_hz == 30.0 and px4.control_rate_hz == 100.0
    truth = resolve_setup(bebop, load_controller("adaptive")).truth.world
    assert truth.vehicles[1].thrust_scale != truth.vehicles[0].thrust_scale
