"""``groundstation identify`` on simulated flights whose physics is known, and the whole new-airframe
workflow in simulation: fly the excitation mission, identify, check, sim with the identified model.

What the physics implies (sitl.params' calibration docstring; docs/identify.md), per vehicle:

* x, y: ``a = 1 / (g max_tilt)``, ``b = a d / M`` with ``M = m + m_bar / 2``: the climb-rate loop (or
  the ground station's emulation) holds the vertical thrust at ``M g``, so a tilt gives ``g theta``
  to the vehicle and its share of the bar, against the vehicle's drag ``d``. This holds below the
  pendulum frequency (the paper's "payload in equilibrium"); identify's horizontal window is one
  pendulum period for that reason. Above it the bar does not follow and a falls towards
  ``m / M`` of its value (-13 % here), which a 0.2 s window shows (test below).
* the delay the fit removes from x, y: the attitude loop's lag ``2 zeta / wn`` (0.147 / 0.157 s)
  plus the mean command latency. Read without it (``--xy-delay-s 0``), ``u(t) = a x_dd(t + T) +
  b x_d(t + T)`` gives ``a + b T - a T^2 w^2 / 2`` and ``b - a T w^2`` at frequency ``w``: here
  a1 +2 % (the two terms nearly cancel) and b1 -23 %. The open-loop, slow multisine of
  sitl.identification sees the ``+ (d/m) T`` on a1 (~8 %) instead.
* z: no delay is fitted (a first-order loop and a delay look alike), so
  ``a3 = (tau_z + L) / vz_max`` with the mean command latency ``L``, and ``b3 = 1 / vz_max``. For
  the thrust autopilot (PX4 pair) the emulated climb-rate loop integrates the climb-rate error into
  the hover thrust, a PI loop whose first-order fit has ``b3`` ~0.75-0.8 over the excitation band.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from groundstation.cli import app
from groundstation.config import load_controller, load_pair_config
from groundstation.core.types import GRAVITY_M_S2, AutopilotKind
from groundstation.errors import InputError
from groundstation.identify import apply_identified_model, identify_logs
from groundstation.mission import check_mission
from groundstation.mission.loader import load_mission
from groundstation.setup import FlightSetup, load_setup, resolve_setup
from groundstation.sim.runner import run_simulation

EXCITATION = Path(__file__).resolve().parents[1] / "missions" / "examples" / "excitation.yaml"
runner = CliRunner()

XY_ONLY = """\
name: xy-only
segments:
  - {type: hold, duration_s: 2.0, position_m: [0.0, 0.0, 0.8]}
  - {type: goto, position_m: [1.0, 0.0, 0.8], duration_s: 4.0}
  - {type: hold, duration_s: 1.0}
  - {type: goto, position_m: [-1.0, 0.0, 0.8], duration_s: 4.5}
  - {type: goto, position_m: [0.0, 0.0, 0.8], duration_s: 3.0}
  - {type: goto, position_m: [0.0, 1.0, 0.8], duration_s: 4.0}
  - {type: hold, duration_s: 1.0}
  - {type: goto, position_m: [0.0, -1.0, 0.8], duration_s: 4.5}
  - {type: goto, position_m: [0.0, 0.0, 0.8], duration_s: 3.0}
  - {type: hold, duration_s: 2.0}
"""


def _implied(setup: FlightSetup, i: int) -> dict[str, Any]:
    """The model and the delays the simulated physics implies for vehicle ``i`` (module docstring)."""
    v = setup.truth.world.vehicles[i]
    a = 1.0 / (GRAVITY_M_S2 * math.radians(v.max_tilt_deg))
    m_share = v.mass_kg + setup.truth.world.bar.mass_kg / 2.0
    latency = setup.truth.command_latency_s + setup.truth.command_jitter_s / 2.0
    thrust = setup.vehicle_models[i].autopilot is AutopilotKind.THRUST
    tau_z = setup.controller.thrust.tau_z_s if thrust else v.climb_rate_time_constant_s
    d = v.drag_coefficients_n_s_m
    return {
        "a": (a, a, (tau_z + latency) / v.max_climb_rate_m_s),
        "b": (a * d[0] / m_share, a * d[1] / m_share, 1.0 / v.max_climb_rate_m_s),
        "xy_delay_s": 2.0 * v.attitude_damping_ratio / v.attitude_natural_frequency_rad_s + latency,
        "a_fast": a * v.mass_kg / m_share,
    }


def _fly(tmp: Path, mission: Path | str, config: str) -> tuple[FlightSetup, Path]:
    setup = load_setup(mission, config=config)
    log = tmp / "log"
    result = run_simulation(setup, log_dir=log)
    assert not result.crashed, result.metrics["crash_reason"]
    return setup, log


@pytest.fixture(scope="module")
def bebop(tmp_path_factory: pytest.TempPathFactory) -> tuple[FlightSetup, Path]:
    return _fly(tmp_path_factory.mktemp("bebop"), EXCITATION, "bebop2-pair")


@pytest.fixture(scope="module")
def px4(tmp_path_factory: pytest.TempPathFactory) -> tuple[FlightSetup, Path]:
    return _fly(tmp_path_factory.mktemp("px4"), EXCITATION, "px4-pair")


@pytest.fixture(scope="module")
def xy_only(tmp_path_factory: pytest.TempPathFactory) -> tuple[FlightSetup, Path]:
    tmp = tmp_path_factory.mktemp("xy")
    mission = tmp / "xy-only.yaml"
    mission.write_text(XY_ONLY)
    return _fly(tmp, mission, "bebop2-pair")


@pytest.mark.parametrize("config", ["bebop2-pair", "px4-pair"])
def test_the_excitation_mission_passes_the_checks(config: str) -> None:
    setup = load_setup(EXCITATION, config=config)
    findings = check_mission(setup.require_mission(), setup.limits)
    assert not [f for f in findings if f.severity == "error"], findings
    assert not [f for f in findings if f.severity == "warning"], findings


def test_climb_rate_pair_recovers_the_physics_within_10_percent(bebop: tuple[FlightSetup, Path]) -> None:
    setup, log = bebop
    ident = identify_logs([log])
    assert not ident.warnings, ident.warnings
    for v in ident.vehicles:
        want = _implied(setup, v.index)
        print(
            f"vehicle {v.index}: A = {[round(x, 4) for x in v.a]} (physics {[round(x, 4) for x in want['a']]}), "
            f"B = {[round(x, 4) for x in v.b]} (physics {[round(x, 4) for x in want['b']]}), "
            f"delay {v.axes[0].delay_s:.3f} s (physics {want['xy_delay_s']:.3f} s)"
        )
        for k in range(3):
            assert v.a[k] == pytest.approx(want["a"][k], rel=0.10), (v.index, k)
            assert v.b[k] == pytest.approx(want["b"][k], rel=0.10), (v.index, k)
            assert v.axes[k].r2 > 0.95
        assert v.axes[0].delay_s == pytest.approx(want["xy_delay_s"], abs=0.03)
        # without the delay, the lag is read as a smaller drag term (module docstring)
        assert v.axes[0].b_no_delay < 0.85 * want["b"][0]


def test_a_narrow_window_sees_the_bar_not_following(bebop: tuple[FlightSetup, Path]) -> None:
    """With 0.2 s instead of one pendulum period, the fit weights the band above the pendulum
    frequency, where the bar does not follow the vehicle: a1 falls towards ``m / M`` of its value."""
    from groundstation.identify import FitSettings

    setup, log = bebop
    narrow = identify_logs([log], FitSettings(xy_window_s=0.2, smoothing_s=0.2))
    for v in narrow.vehicles:
        want = _implied(setup, v.index)
        assert v.a[0] < 0.95 * want["a"][0]
        assert v.a[0] == pytest.approx(want["a_fast"], rel=0.06)


def test_thrust_pair_recovers_the_horizontal_physics_and_the_emulated_loop(px4: tuple[FlightSetup, Path]) -> None:
    setup, log = px4
    ident = identify_logs([log])
    assert not ident.warnings, ident.warnings
    for v in ident.vehicles:
        want = _implied(setup, v.index)
        for k in range(2):
            assert v.a[k] == pytest.approx(want["a"][k], rel=0.10), (v.index, k)
            assert v.b[k] == pytest.approx(want["b"][k], rel=0.10), (v.index, k)
        assert v.axes[0].delay_s == pytest.approx(want["xy_delay_s"], abs=0.03)
        assert v.a[2] == pytest.approx(want["a"][2], rel=0.10)
        assert 0.6 < v.b[2] < 1.05  # the hover-thrust integral makes the emulated loop a PI (docstring)


def test_a_flight_that_never_climbs_warns_for_z_and_keeps_its_model(
    xy_only: tuple[FlightSetup, Path], tmp_path: Path
) -> None:
    _, log = xy_only
    frag = tmp_path / "model.yaml"
    result = runner.invoke(app, ["identify", str(log), "--out", str(frag)])
    assert result.exit_code == 0, result.output
    out = " ".join(result.output.split())
    for i in range(2):
        assert f"vehicle {i} (uav{i + 1}) z: not excited" in out
    assert "x: not excited" not in out and "y: not excited" not in out
    pair = load_pair_config("bebop2-pair")
    new = apply_identified_model(pair, frag)
    for old, got in zip(pair.vehicles, new.vehicles):
        assert got.model.identified_a[2] == old.model.identified_a[2]  # z kept (null in the fragment)
        assert got.model.identified_b[2] == old.model.identified_b[2]
        assert got.model.identified_a[0] != old.model.identified_a[0]  # x identified


def test_workflow_excitation_identify_check_sim(bebop: tuple[FlightSetup, Path], tmp_path: Path) -> None:
    """The new-airframe workflow end to end: the fragment loads and flies paper task 1."""
    excitation, log = bebop
    frag = tmp_path / "model.yaml"
    js = tmp_path / "fit.json"
    result = runner.invoke(app, ["identify", str(log), "--out", str(frag), "--json", str(js)])
    assert result.exit_code == 0, result.output
    fit = json.loads(js.read_text())
    pair = apply_identified_model(load_pair_config("bebop2-pair"), frag)
    mission = load_mission(Path(__file__).resolve().parents[1] / "missions" / "paper" / "task1.yaml")
    setup = resolve_setup(pair, load_controller(None), mission)
    for i in range(2):
        assert setup.vehicle_models[i].identified_a == pytest.approx(fit["vehicles"][i]["identified_a"], abs=1e-4)
        assert setup.vehicle_models[i].identified_b == pytest.approx(fit["vehicles"][i]["identified_b"], abs=1e-4)
        # the fit carries the excitation flight's bar (half on each vehicle): recorded with it
        assert setup.vehicle_models[i].identified_load_kg == pytest.approx(0.5 * excitation.geometry.bar_mass_kg)
    assert f"load_kg: {0.5 * excitation.geometry.bar_mass_kg:g}" in frag.read_text()
    assert not [f for f in check_mission(mission, setup.limits) if f.severity == "error"]
    flown = run_simulation(setup)
    assert not flown.crashed, flown.metrics["crash_reason"]
    assert flown.metrics["payload_error_norm_m"]["rms"] < 0.05


def _one_line_error(args: list[str], *needles: str) -> str:
    result = runner.invoke(app, ["identify", *args])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1, result.output
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


def test_bad_and_truncated_logs_are_one_line_errors(xy_only: tuple[FlightSetup, Path], tmp_path: Path) -> None:
    _, log = xy_only
    _one_line_error([str(tmp_path / "nowhere")], "nowhere", "not a directory")
    # columns.json gone
    broken = tmp_path / "no-columns"
    shutil.copytree(log, broken)
    (broken / "columns.json").unlink()
    _one_line_error([str(broken)], str(broken), "columns.json")
    # cut off during the take-off: header and a few rows, the last one half written
    short = tmp_path / "short"
    shutil.copytree(log, short)
    lines = (short / "timeseries.csv").read_text().splitlines(keepends=True)
    (short / "timeseries.csv").write_text("".join(lines[:40]) + lines[40][:25])
    _one_line_error([str(short)], str(short), "no airborne rows")
    # a value that is not a number
    garbage = tmp_path / "garbage"
    shutil.copytree(log, garbage)
    text = (garbage / "timeseries.csv").read_text().splitlines(keepends=True)
    text[500] = "x" + text[500][1:]
    (garbage / "timeseries.csv").write_text("".join(text))
    _one_line_error([str(garbage)], str(garbage), "not a table of numbers")
    # a column the fit needs is missing
    missing = tmp_path / "missing"
    shutil.copytree(log, missing)
    cols = json.loads((missing / "columns.json").read_text())
    k = next(n for n, c in enumerate(cols) if c["name"] == "v1_vx_m_s")
    del cols[k]
    (missing / "columns.json").write_text(json.dumps(cols))
    rows = [ln.rstrip("\n").split(",") for ln in (missing / "timeseries.csv").read_text().splitlines()]
    (missing / "timeseries.csv").write_text("".join(",".join(r[:k] + r[k + 1 :]) + "\n" for r in rows))
    _one_line_error([str(missing)], str(missing), "v1_vx_m_s")
    # two different pairs together
    other = tmp_path / "other"
    shutil.copytree(log, other)
    cfg = (other / "config.yaml").read_text().replace("max_tilt_deg: 15.0", "max_tilt_deg: 20.0")
    (other / "config.yaml").write_text(cfg)
    _one_line_error([str(log), str(other)], "max_tilt_deg", "one pair")


def test_a_log_cut_off_in_flight_is_used_as_far_as_it_goes(xy_only: tuple[FlightSetup, Path], tmp_path: Path) -> None:
    _, log = xy_only
    cut = tmp_path / "cut"
    shutil.copytree(log, cut)
    lines = (cut / "timeseries.csv").read_text().splitlines(keepends=True)
    (cut / "timeseries.csv").write_text("".join(lines[: int(len(lines) * 0.7)]) + lines[int(len(lines) * 0.7)][:30])
    events = (cut / "events.log").read_text().splitlines(keepends=True)
    (cut / "events.log").write_text("".join(e for e in events if "log closed" not in e))
    ident = identify_logs([cut])
    assert any("cut off" in n for n in ident.notes)
    assert ident.vehicles[0].axes[0].usable


def test_the_fragment_of_another_pair_is_refused(bebop: tuple[FlightSetup, Path], tmp_path: Path) -> None:
    _, log = bebop
    frag = tmp_path / "model.yaml"
    assert runner.invoke(app, ["identify", str(log), "--out", str(frag)]).exit_code == 0
    with pytest.raises(InputError, match="thrust"):
        apply_identified_model(load_pair_config("px4-pair"), frag)
