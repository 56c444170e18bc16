"""``groundstation plot``: every figure for a simulated and for a live (loopback) log, the data on
the axes equal to the log's columns, event marks, an overlay of two logs; and ``groundstation log``
of the live log (link and control-cycle statistics).

The live log is a tiny mission flown by ``groundstation.runtime.flight.fly`` against the lockstep
simulator in-process over UDP on 127.0.0.1. Ports (distinct from the other loopback tests):
API 28780+i -> 28740+i, GCS 28790+i -> 28750, NatNet 28710/28711.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from loopback import Ports, fly_options, lockstep_sitl, natnet_mocap, run_bounded
from typer.testing import CliRunner

from groundstation.cli import app
from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.log import plots
from groundstation.log.reader import FlightLogData, read_log
from groundstation.mission import load_mission
from groundstation.runtime.flight import fly
from groundstation.setup import load_setup, resolve_setup
from groundstation.sim.metrics import wrapped_difference
from groundstation.sim.runner import run_simulation

PORTS = Ports(api_bind=28780, api_remote=28740, gcs_bind=28790, gcs_remote=28750, natnet=28710)
runner = CliRunner()

SIM_MISSION = """\
name: short-move
segments:
  - type: hold
    duration_s: 2.0
    position_m: [0.0, 0.0, 0.6]
  - type: goto
    position_m: [0.5, 0.2, 0.8]
    yaw_deg: 20.0
    duration_s: 4.0
events:
  - {type: add_mass, t_s: 3.0, offset_m: 0.3, mass_kg: 0.05}
"""

LIVE_MISSION = """\
name: tiny-hold
segments:
  - type: hold
    duration_s: 2.0
    position_m: [0.0, 0.0, 0.6]
"""


# -- logs ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sim_logs(tmp_path_factory: pytest.TempPathFactory) -> tuple[FlightLogData, FlightLogData]:
    """The short mission flown in simulation by the adaptive and the PID presets."""
    d = tmp_path_factory.mktemp("sim")
    (d / "short.yaml").write_text(SIM_MISSION, encoding="utf-8")
    logs = []
    for preset in ("adaptive", "pid"):
        run_simulation(load_setup(d / "short.yaml", controller=preset), log_dir=d / f"short-{preset}")
        logs.append(read_log(d / f"short-{preset}"))
    return logs[0], logs[1]


@pytest.fixture(scope="module")
def live_log(tmp_path_factory: pytest.TempPathFactory) -> FlightLogData:
    """The tiny mission flown live (PX4-class pair, motion capture over NatNet) against the lockstep simulator."""
    d = tmp_path_factory.mktemp("live")
    (d / "tiny.yaml").write_text(LIVE_MISSION, encoding="utf-8")
    mission = load_mission(d / "tiny.yaml")
    cfg = load_pair_config(DEFAULT_LIVE_CONFIG)
    controller = load_controller("adaptive")
    setup = resolve_setup(cfg, controller, mission, simulated=False)

    async def main() -> Any:
        async with lockstep_sitl(resolve_setup(cfg, controller, mission), PORTS):
            return await fly(fly_options(setup, PORTS, d / "live-tiny", mocap=natnet_mocap(setup, PORTS)))

    report = run_bounded(main(), 90.0)
    assert report.outcome == "landed", report.reason
    return read_log(d / "live-tiny")


# -- helpers ---------------------------------------------------------------------------------


def _data_lines(ax: Any) -> list[Any]:
    return [line for line in ax.get_lines() if line.get_gid() == "data"]


def _first(values: Any) -> float:
    return float(np.asarray(values, dtype=float)[0])


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_nan=True))


def _check_single(fig_name: str, data: FlightLogData) -> None:
    """The arrays on the axes of figure ``fig_name`` for one log are the log's columns."""
    fig = plots.FIGURE_FUNCTIONS[fig_name]([data])
    t = data.column("mission_t_s")
    axes = fig.axes
    if fig_name == "error":
        for ax, axis in zip(axes[:3], "xyz"):
            (line,) = _data_lines(ax)
            assert _same(line.get_xdata(), t)
            assert _same(line.get_ydata(), data.column(f"payload_des_{axis}_m") - data.column(f"payload_{axis}_m"))
        (norm,) = _data_lines(axes[3])
        assert _same(norm.get_ydata(), data.column("payload_error_norm_m"))
    elif fig_name == "position":
        for ax, axis in zip(axes, "xyz"):
            desired, actual = _data_lines(ax)
            assert desired.get_label() == "desired" and actual.get_label() == data.name
            assert _same(desired.get_ydata(), data.column(f"payload_des_{axis}_m"))
            assert _same(actual.get_ydata(), data.column(f"payload_{axis}_m"))
            assert _same(actual.get_xdata(), t)
    elif fig_name == "orientation":
        (yaw,) = _data_lines(axes[0])
        (pitch,) = _data_lines(axes[1])
        assert _same(
            yaw.get_ydata(),
            np.degrees(wrapped_difference(data.column("payload_des_yaw_rad"), data.column("payload_yaw_rad"))),
        )
        assert _same(
            pitch.get_ydata(), np.degrees(data.column("payload_des_pitch_rad") - data.column("payload_pitch_rad"))
        )
    elif fig_name == "paths3d":
        lines = {line.get_label(): line for line in _data_lines(axes[0])}
        assert set(lines) == {"desired payload", "payload", "vehicle 0", "vehicle 1"}
        for label, prefix in (
            ("payload", "payload_"),
            ("vehicle 0", "v0_"),
            ("vehicle 1", "v1_"),
            ("desired payload", "payload_des_"),
        ):
            xs, ys, zs = lines[label].get_data_3d()
            for got, axis in zip((xs, ys, zs), "xyz"):
                assert _same(got, data.column(f"{prefix}{axis}_m")), (label, axis)
    elif fig_name == "parameters":
        names = data.theta_names(0)
        visible = [ax for ax in axes if ax.get_visible()]
        assert [ax.get_title() for ax in visible] == list(names)
        for ax, name in zip(visible, names):
            v0, v1 = _data_lines(ax)
            assert _same(v0.get_ydata(), data.column(f"theta0_{name}_1"))
            assert _same(v1.get_ydata(), data.column(f"theta1_{name}_1"))
    elif fig_name == "commands":
        model = data.config()["vehicles"][0]["model"]
        roll0, pitch0, vert0 = axes[0], axes[2], axes[4]
        assert _same(_data_lines(roll0)[0].get_ydata(), np.degrees(data.column("cmd0_roll_rad")))
        assert _same(_data_lines(pitch0)[0].get_ydata(), np.degrees(data.column("cmd0_pitch_rad")))
        assert _same(_data_lines(axes[1])[0].get_ydata(), np.degrees(data.column("cmd1_roll_rad")))
        limits = sorted(_first(line.get_ydata()) for line in roll0.get_lines() if line.get_gid() == "limit")
        assert limits == [-model["max_tilt_deg"], model["max_tilt_deg"]]
        vert_limits = sorted(_first(line.get_ydata()) for line in vert0.get_lines() if line.get_gid() == "limit")
        if model["autopilot"] == "climb_rate":
            assert _same(_data_lines(vert0)[0].get_ydata(), data.column("cmd0_climb_rate_m_s"))
            assert vert_limits == [-model["max_climb_rate_m_s"], model["max_climb_rate_m_s"]]
            assert "climb rate" in vert0.get_ylabel()
        else:
            assert _same(_data_lines(vert0)[0].get_ydata(), data.column("cmd0_thrust_1"))
            assert vert_limits == [model.get("min_thrust", 0.0), model.get("max_thrust", 1.0)]
            assert "thrust" in vert0.get_ylabel()
    else:
        raise AssertionError(fig_name)


# -- tests -----------------------------------------------------------------------------------


@pytest.mark.parametrize("fig_name", plots.FIGURES)
def test_figure_data_is_the_simulated_log(sim_logs: tuple[FlightLogData, FlightLogData], fig_name: str) -> None:
    _check_single(fig_name, sim_logs[0])


@pytest.mark.mavlink
@pytest.mark.parametrize("fig_name", plots.FIGURES)
def test_figure_data_is_the_live_log(live_log: FlightLogData, fig_name: str) -> None:
    assert not live_log.simulated and live_log.complete
    _check_single(fig_name, live_log)


def test_events_are_marked_on_the_time_axes(sim_logs: tuple[FlightLogData, FlightLogData]) -> None:
    data = sim_logs[0]
    marks = plots.event_marks(data)
    kinds = {(m.kind, m.label) for m in marks}
    assert ("phase", "mission") in kinds and ("phase", "lift") in kinds
    mass = [m for m in marks if m.kind == "event"]
    assert len(mass) == 1 and mass[0].t_s == pytest.approx(3.0, abs=0.05) and "add 50 g" in mass[0].label
    fig = plots.error_figure([data])
    for ax in fig.axes:
        xs = sorted(_first(line.get_xdata()) for line in ax.get_lines() if line.get_gid() == "event")
        assert len(xs) == len(marks)
        assert any(abs(x - 3.0) < 0.05 for x in xs) and any(abs(x) < 0.05 for x in xs)  # the mass, the mission start


def test_overlay_of_two_logs_has_a_line_each_and_their_names(sim_logs: tuple[FlightLogData, FlightLogData]) -> None:
    a, b = sim_logs
    names = ["short-adaptive", "short-pid"]
    assert [a.name, b.name] == names
    fig = plots.error_figure([a, b])
    for ax in fig.axes:
        lines = _data_lines(ax)
        assert [line.get_label() for line in lines] == names
    assert _same(_data_lines(fig.axes[3])[1].get_ydata(), b.column("payload_error_norm_m"))
    assert [t.get_text() for t in fig.legends[0].get_texts()] == names
    for name in ("orientation", "commands"):
        fig = plots.FIGURE_FUNCTIONS[name]([a, b])
        assert [line.get_label() for line in _data_lines(fig.axes[0])] == names
        assert set(names) <= {t.get_text() for t in fig.legends[0].get_texts()}
    fig = plots.position_figure([a, b])  # the same plan: its desired line once
    assert [line.get_label() for line in _data_lines(fig.axes[0])] == ["desired", *names]
    fig = plots.parameters_figure([a, b])  # the union of both presets' parameters
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert set(a.theta_names(0)) | set(b.theta_names(0)) == set(titles)


def test_plot_command_writes_every_figure(sim_logs: tuple[FlightLogData, FlightLogData], tmp_path: Path) -> None:
    a, b = sim_logs
    result = runner.invoke(app, ["plot", str(a.directory), str(b.directory), "--out", str(tmp_path / "png")])
    assert result.exit_code == 0, result.output
    for name in plots.FIGURES:
        png = tmp_path / "png" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    result = runner.invoke(app, ["plot", str(a.directory), "--out", str(tmp_path / "svg"), "--format", "svg"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / "svg").iterdir()) == sorted(f"{n}.svg" for n in plots.FIGURES)
    assert "<svg" in (tmp_path / "svg" / "error.svg").read_text()[:1000]


def test_plot_command_refuses_bad_input(sim_logs: tuple[FlightLogData, FlightLogData], tmp_path: Path) -> None:
    result = runner.invoke(app, ["plot", str(sim_logs[0].directory), "--format", "jpg", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "jpg" in result.output
    result = runner.invoke(app, ["plot", str(tmp_path / "missing")])
    assert result.exit_code == 2 and "missing" in result.output and "Traceback" not in result.output


@pytest.mark.mavlink
def test_plot_and_log_of_the_live_log(live_log: FlightLogData, tmp_path: Path) -> None:
    result = runner.invoke(app, ["plot", str(live_log.directory), "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{n}.png" for n in plots.FIGURES)
    result = runner.invoke(app, ["log", str(live_log.directory), "--json", "-"])
    assert result.exit_code == 0, result.output
    s = json.loads(result.stdout)
    assert s["source"] == "live" and s["complete"] is True and s["crashed"] is False and s["landed"] is True
    assert s["mission"] == "tiny-hold" and s["controller"] == "adaptive" and "sim_time_s" not in s
    assert s["control_rate_hz"] == pytest.approx(100.0, abs=1.0)  # the PX4 pair's 100 Hz, in lockstep
    link = s["link"]
    assert link["failsafes"] == [] and link["aborted"] is None
    assert link["control_cycles"]["gaps"] == 0 and link["control_cycles"]["median_period_s"] == pytest.approx(0.01)
    assert [p["phase"] for p in s["phases"]][:3] == ["takeoff", "lift", "mission"]
    assert s["payload_error_norm_m"]["rms"] < 0.1 and not math.isnan(s["payload_error_norm_m"]["max"])
    assert s["evaluation_window_s"] == [0.0, 2.0] and s["evaluation_covered"] > 0.95
