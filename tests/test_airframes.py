"""Other airframes: the X500- and 250-class pair configs, scale-free presets on any consistent
pair (a 30 deg pair, a 40 % model error), configs that cannot be right, and the mission beyond the
paper's accelerations. Flights go through ``groundstation sim`` as a user runs it (CliRunner)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from groundstation.cli import app
from groundstation.config import load_controller, load_pair_config
from groundstation.core.types import GRAVITY_M_S2, AutopilotKind
from groundstation.mission import load_mission
from groundstation.mission.checks import check_mission, trajectory_stats
from groundstation.setup import resolve_setup
from sitl.identification import identify_vehicle

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "missions" / "examples"
runner = CliRunner()

NEW_PAIRS = {
    "x500-pair": ("x500-hover-and-move", "x500-lemniscate", "x500-fast-lemniscate", "x500-fast-circle"),
    "px4-250-pair": ("px4-250-hover-and-move", "px4-250-lemniscate"),
}
SHORT_MISSION = """\
name: short
segments:
  - {type: hold, duration_s: 2.0, position_m: [0.0, 0.0, 0.6]}
  - {type: goto, position_m: [0.6, 0.3, 0.8], duration_s: 5.0}
  - {type: hold, duration_s: 2.0}
"""


def _one_line(output: str) -> str:
    return " ".join(output.split())


def _sim(args: list[str], tmp_path: Path) -> tuple[int, dict[str, Any] | None, str]:
    """Run ``groundstation sim``; never an uncaught exception. Returns exit code, metrics, output."""
    out = tmp_path / "m.json"
    result = runner.invoke(app, ["sim", *args, "--quiet", "--json", str(out)])
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert "Traceback" not in result.output
    metrics = json.loads(out.read_text()) if out.exists() else None
    return result.exit_code, metrics, result.output


def _short(tmp_path: Path) -> Path:
    p = tmp_path / "short.yaml"
    p.write_text(SHORT_MISSION)
    return p


def _px4_pair_with(tmp_path: Path, name: str, replacements: dict[str, str]) -> Path:
    text = (ROOT / "configs" / "px4-pair.yaml").read_text()
    for old, new in replacements.items():
        assert old in text, old
        text = text.replace(old, new)
    p = tmp_path / name
    p.write_text(text)
    return p


TILT30 = {  # a1, a2, b1, b2 halve with the tilt limit (a1 = 1 / (g max_tilt)), z keeps
    "max_tilt_deg: 15.0": "max_tilt_deg: 30.0",
    "identified_a: [0.39, 0.40, 0.25]": "identified_a: [0.18, 0.20, 0.25]",
    "identified_b: [0.21, 0.20, 1.01]": "identified_b: [0.105, 0.10, 1.01]",
}


# ------------------------------------------------------------------------------------------
# the new pair configs


@pytest.mark.parametrize("name", sorted(NEW_PAIRS))
def test_new_pair_configs_load_with_the_model_their_physics_implies(name: str) -> None:
    """Calibration formulas of sitl/params.py: a1 = 1/(g max_tilt), b1 = a1 drag/mass,
    a3 = tau_z/max_climb (the ground station's emulated climb-rate loop), b3 = 1/max_climb."""
    pair = load_pair_config(name)
    setup = resolve_setup(pair, load_controller("adaptive"))
    tau_z = setup.controller.thrust.tau_z_s
    for v, truth in zip(pair.vehicles, setup.truth.world.vehicles):
        m = v.model
        assert m.autopilot is AutopilotKind.THRUST and truth.mass_kg == m.mass_kg
        a1 = 1.0 / (GRAVITY_M_S2 * m.max_tilt_rad)
        for k in (0, 1):
            assert m.identified_a[k] == pytest.approx(a1, rel=0.1)
            assert m.identified_b[k] == pytest.approx(a1 * truth.drag_coefficients_n_s_m[k] / truth.mass_kg, rel=0.1)
        assert m.identified_a[2] == pytest.approx(tau_z / m.max_climb_rate_m_s, rel=0.1)
        assert m.identified_b[2] == pytest.approx(1.0 / m.max_climb_rate_m_s, rel=0.1)
        zeta, wn = truth.attitude_damping_ratio, truth.attitude_natural_frequency_rad_s
        assert m.attitude_tau_s == pytest.approx(2.0 * zeta / wn, rel=0.1)
        # the initial hover-thrust estimate lies between the vehicle alone and with half the bar
        alone = truth.hover_thrust
        loaded = alone * (1.0 + 0.5 * pair.payload.bar_mass_kg / m.mass_kg)
        assert alone <= m.hover_thrust <= loaded
    # the attitude loop is what the classes say (X500: 6-8 rad/s; 250: fast)
    wns = [t.attitude_natural_frequency_rad_s for t in setup.truth.world.vehicles]
    assert all(6.0 <= w <= 8.0 for w in wns) if name == "x500-pair" else all(w >= 12.0 for w in wns)


@pytest.mark.parametrize("name", sorted(NEW_PAIRS))
def test_an_identification_flight_finds_the_configured_model(name: str) -> None:
    """The simulated vehicle flown open loop (sitl.identification) gives the configured a1, b1
    within 10 % (the attitude lag biases a1 up by about drag/mass * lag, 2-7 % here)."""
    setup = resolve_setup(load_pair_config(name), load_controller("adaptive"))
    model = setup.vehicles[0].model
    fit = identify_vehicle(setup.truth.world.vehicles[0], duration_s=120.0)
    for k in (0, 1):
        assert fit.a[k] == pytest.approx(model.identified_a[k], rel=0.1), (k, fit.a)
        assert fit.b[k] == pytest.approx(model.identified_b[k], rel=0.1), (k, fit.b)


@pytest.mark.parametrize(("config", "mission"), [(c, m) for c, ms in NEW_PAIRS.items() for m in ms])
def test_example_missions_pass_check_with_their_pair(config: str, mission: str) -> None:
    result = runner.invoke(app, ["check", str(EXAMPLES / f"{mission}.yaml"), "--config", config])
    assert result.exit_code == 0, result.output


@pytest.mark.parametrize("mission", ["x500-fast-circle", "x500-fast-lemniscate"])
def test_the_fast_missions_reach_4_m_s2_within_the_configured_tilt(mission: str) -> None:
    setup = resolve_setup(
        load_pair_config("x500-pair"), load_controller("adaptive"), load_mission(EXAMPLES / f"{mission}.yaml")
    )
    m = setup.require_mission()
    g = setup.geometry
    stats = trajectory_stats(m.trajectory, g.bar_length_m, g.cable_length_m, setup.limits.sample_dt_s)
    assert stats.max_payload_acc_m_s2[0] >= 4.0  # 2.5 times the paper's 1.6 m/s^2
    assert stats.max_tilt_deg[0] < 0.8 * setup.limits.max_tilt_deg
    findings = check_mission(m, setup.limits)
    assert not [f for f in findings if f.severity == "error"], findings
    assert not [f for f in findings if f.kind == "tilt"], findings  # below check's 80 % of 35 deg
    # and without the X500 pair's limits (the default 2.5 m/s^2 room) it would be refused
    default = resolve_setup(load_pair_config("px4-pair"), load_controller("adaptive"), m)
    assert any(f.severity == "error" for f in check_mission(m, default.limits))


def test_the_default_controller_flies_the_fast_circle_within_the_target_by_its_feedforward_lead(
    tmp_path: Path,
) -> None:
    """The X500's horizontal loop runs at 0.68 of the preset's speed for its attitude lag (2 crashes
    in 64 tuning missions instead of 9 in 22 without it, docs/tuning.md section 6); its
    feed-forward takes the reference 0.03 / 0.05 s later for the same lag. On this 4.1 m/s^2
    circle the issue's 0.10 m is met with the lead, and was not without it (the vehicles ran
    32-44 ms ahead of their reference). Both sides are pinned."""
    from groundstation.sim.runner import run_simulation

    code, metrics, out = _sim([str(EXAMPLES / "x500-fast-circle.yaml"), "--config", "x500-pair"], tmp_path)
    assert code == 0, out
    assert metrics is not None and not metrics["crashed"]
    assert metrics["max_payload_accel_des_mps2"] >= 4.0
    assert metrics["payload_error_norm_m"]["rms"] < 0.07  # measured 0.042 m (seed 0)
    preset = load_controller("adaptive")
    assert preset.delay_compensation.feedforward_lead_per_lag > 0.0
    unled = dataclasses.replace(
        preset, delay_compensation=dataclasses.replace(preset.delay_compensation, feedforward_lead_per_lag=0.0)
    )
    mission = load_mission(EXAMPLES / "x500-fast-circle.yaml")
    m = run_simulation(resolve_setup(load_pair_config("x500-pair"), unled, mission), seed=0).metrics
    assert not m["crashed"] and m["payload_error_norm_m"]["rms"] > 0.09  # measured 0.109 m


# ------------------------------------------------------------------------------------------
# any consistent pair flies


@pytest.mark.parametrize("controller", ["adaptive", "pid"])
def test_a_30_deg_pair_flies(tmp_path: Path, controller: str) -> None:
    """The issue's report: 'theta_min/theta_max: vehicle 0 initial a1=0.18 is outside [0.25, 0.55]'."""
    cfg = _px4_pair_with(tmp_path, "tilt30.yaml", TILT30)
    code, metrics, out = _sim([str(_short(tmp_path)), "--config", str(cfg), "--controller", controller], tmp_path)
    assert code == 0, out
    assert metrics is not None and not metrics["crashed"]
    assert metrics["payload_error_norm_m"]["rms"] < 0.08  # measured 0.01-0.03 m
    assert metrics["params_initial"][0]["a1"] == pytest.approx(0.18)


@pytest.mark.parametrize(
    "scales", [{"a_scale": [0.6, 0.6, 0.6]}, {"a_scale": [0.6, 0.6, 0.6], "b_scale": [0.6, 0.6, 0.6]}]
)
def test_a_40_percent_model_error_flies(tmp_path: Path, scales: dict[str, list[float]]) -> None:
    scenario = tmp_path / "error40.yaml"
    scenario.write_text("name: error40\nmodel_error: " + json.dumps(scales) + "\n")
    code, metrics, out = _sim([str(_short(tmp_path)), "--scenario", str(scenario)], tmp_path)
    assert code == 0, out
    assert metrics is not None and not metrics["crashed"]
    assert metrics["params_initial"][0]["a1"] == pytest.approx(0.6 * 0.39)
    assert metrics["payload_error_norm_m"]["rms"] < 0.10


REFUSED = {
    "bar longer than the room": ({"bar_length_m: 1.45 ": "bar_length_m: 7.0 "}, "does not fit in the room"),
    "cables longer than the room is high": ({"cable_length_m: 0.8 ": "cable_length_m: 2.8 "}, "ceiling"),
    "a mass the thrust cannot lift": (
        {"hover_thrust: 0.5 ": "hover_thrust: 0.9 ", "bar_mass_kg: 0.155": "bar_mass_kg: 0.2"},
        "cannot lift the bar",
    ),
    "a model that contradicts the tilt limit": (
        {"identified_a: [0.39, 0.40, 0.25]   #": "identified_a: [1.5, 0.40, 0.25]   #"},
        "contradicts the vehicle's limits",
    ),
    "a tilt limit of 0": ({"max_tilt_deg: 15.0 ": "max_tilt_deg: 0.0 "}, "max_tilt_deg"),
    "a non-positive a": (
        {"identified_a: [0.39, 0.40, 0.25]   #": "identified_a: [0.39, 0.0, 0.25]   #"},
        "must be > 0",
    ),
    "a negative attitude damping ratio": (
        {"attitude_damping_ratio: 0.7  #": "attitude_damping_ratio: -0.7  #"},
        "attitude_damping_ratio",
    ),
}


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_configs_that_cannot_be_right_are_refused_in_one_line(tmp_path: Path, case: str) -> None:
    replacements, what = REFUSED[case]
    cfg = _px4_pair_with(tmp_path, "bad.yaml", replacements)
    code, metrics, out = _sim([str(_short(tmp_path)), "--config", str(cfg)], tmp_path)
    assert code == 2 and metrics is None, out
    line = _one_line(out)
    assert str(cfg) in line and what in line, line
    assert len(out.strip().splitlines()) <= 3  # one line (wrapped by the console at most)


ODD_BUT_ACCEPTED = {
    "45 deg tilt": {
        "max_tilt_deg: 15.0": "max_tilt_deg: 45.0",
        "identified_a: [0.39, 0.40, 0.25]": "identified_a: [0.13, 0.133, 0.25]",
        "identified_b: [0.21, 0.20, 1.01]": "identified_b: [0.07, 0.067, 1.01]",
    },
    "fast climb rate": {
        "max_climb_rate_m_s: 1.0": "max_climb_rate_m_s: 3.0",
        "identified_a: [0.39, 0.40, 0.25]": "identified_a: [0.39, 0.40, 0.083]",
        "identified_b: [0.21, 0.20, 1.01]": "identified_b: [0.21, 0.20, 0.34]",
    },
    "a model 2.5 times too large": {"identified_a: [0.39, 0.40, 0.25]": "identified_a: [0.95, 0.95, 0.25]"},
    "a slow control loop": {"control_rate_hz: 100.0": "control_rate_hz: 15.0"},
    "a light hover thrust": {"hover_thrust: 0.5 ": "hover_thrust: 0.2 "},
    "a slow attitude lag stated": {"attitude_tau_s: 0.15 ": "attitude_tau_s: 0.6 "},
    "an overdamped attitude response": {"attitude_damping_ratio: 0.7  #": "attitude_damping_ratio: 2.0  #"},
}


@pytest.mark.parametrize("case", sorted(ODD_BUT_ACCEPTED))
def test_whatever_the_loader_accepts_flies_or_is_refused_never_a_traceback(tmp_path: Path, case: str) -> None:
    cfg = _px4_pair_with(tmp_path, "odd.yaml", ODD_BUT_ACCEPTED[case])
    for controller in ("adaptive", "pid", "paper"):
        code, metrics, out = _sim([str(_short(tmp_path)), "--config", str(cfg), "--controller", controller], tmp_path)
        assert code in (0, 1, 2), out  # flown (1: crashed) or refused; _sim asserts no uncaught exception
        if code != 2:
            assert metrics is not None and math.isfinite(metrics["sim_time_s"])
