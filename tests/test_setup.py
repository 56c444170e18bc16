"""The resolved flight setup: every quantity has one source, and it reaches every consumer."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from groundstation.config import load_controller, load_pair_config
from groundstation.core.controller import FormationController
from groundstation.errors import InputError
from groundstation.mission import check_mission, load_mission
from groundstation.setup import load_setup, resolve_setup

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "configs" / "bebop2-pair.yaml"

MISSION = """\
name: hold
segments:
  - type: hold
    duration_s: 2.0
    position_m: [0.0, 0.0, 1.0]
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def _config_with(tmp_path: Path, old: str, new: str) -> Path:
    text = SHIPPED.read_text(encoding="utf-8")
    assert old in text, old
    return _write(tmp_path, "pair.yaml", text.replace(old, new, 1))


def test_a_geometry_change_in_one_place_reaches_every_consumer(tmp_path: Path) -> None:
    """Cable 1.3 m and bar 1.8 m in the config's payload: the simulator, the controller, the flight
    plan and the checks all see them (the simulator used to keep its own 0.8 m)."""
    text = SHIPPED.read_text(encoding="utf-8")
    text = text.replace("cable_length_m: 0.8 ", "cable_length_m: 1.3 ", 1).replace(
        "bar_length_m: 1.45 ", "bar_length_m: 1.8 ", 1
    )
    cfg = _write(tmp_path, "pair.yaml", text)
    setup = load_setup(_write(tmp_path, "m.yaml", MISSION), config=cfg)

    assert setup.geometry.cable_length_m == 1.3 and setup.geometry.bar_length_m == 1.8
    assert setup.truth.world.cables.length_m == 1.3  # the simulator
    assert setup.truth.world.bar.length_m == 1.8
    controller = FormationController(setup.controller, setup.vehicle_models, setup.geometry)
    assert controller.payload.cable_length_m == 1.3  # the controller
    plan = setup.flight_plan()
    # The flight plan lifts the vehicles by the cable length above the bar on the floor.
    assert plan.sample(0.0).lift_offset_m == pytest.approx(-1.3 - setup.pair.flight_plan.bar_rest_height_m)
    assert setup.limits.cable_length_m == 1.3 and setup.limits.bar_length_m == 1.8  # the checks
    assert setup.pair.payload == setup.geometry  # and the config a flight log records


def test_a_mission_override_is_applied_once_for_everyone(tmp_path: Path) -> None:
    mission = load_mission(_write(tmp_path, "m.yaml", MISSION + "payload: {cable_length_m: 1.15}\n"))
    setup = resolve_setup(load_pair_config(SHIPPED), load_controller("adaptive"), mission)
    assert setup.geometry.cable_length_m == 1.15
    assert setup.truth.world.cables.length_m == 1.15
    assert setup.limits.cable_length_m == 1.15
    assert setup.flight_plan().sample(0.0).lift_offset_m == pytest.approx(
        -1.15 - setup.pair.flight_plan.bar_rest_height_m
    )
    # The vehicles' model and limits come from the config: the simulated vehicles share them.
    for truth, model in zip(setup.truth.world.vehicles, setup.vehicle_models):
        assert truth.mass_kg == model.mass_kg and truth.max_tilt_deg == model.max_tilt_deg
        assert truth.autopilot.value == model.autopilot.value


@pytest.mark.parametrize(
    "old, new, where",
    [
        ("bar: {radius_m: 0.006}", "bar: {radius_m: 0.006, length_m: 1.3}", "simulation.physics.bar.length_m"),
        (
            "cables: {stiffness_n_m: 2000.0,",
            "cables: {length_m: 1.3, stiffness_n_m: 2000.0,",
            "simulation.physics.cables.length_m",
        ),
        (
            "      - attitude_natural_frequency_rad_s: 9.0",
            "      - mass_kg: 0.6\n        attitude_natural_frequency_rad_s: 9.0",
            "simulation.physics.vehicles[1].mass_kg",
        ),
    ],
)
def test_a_config_stating_one_quantity_twice_is_refused_with_file_and_line(
    tmp_path: Path, old: str, new: str, where: str
) -> None:
    cfg = _config_with(tmp_path, old, new)
    text = cfg.read_text(encoding="utf-8")
    line = 1 + text[: text.index(new)].count("\n")  # where the restated key was written
    with pytest.raises(InputError) as info:
        load_pair_config(cfg)
    message = str(info.value)
    assert message.startswith(f"{cfg}:{line}: {where}: stated twice"), message
    assert "payload." in message or "model." in message  # names the one place it belongs


def test_model_error_changes_only_what_the_ground_station_believes() -> None:
    setup = load_setup("paper/task2")
    plain = load_setup("paper/task1")
    assert setup.vehicle_models[0].identified_a != plain.vehicle_models[0].identified_a
    assert setup.truth.world == plain.truth.world  # the simulated vehicles are the same
    real = load_setup("paper/task2", simulated=False)
    assert real.vehicle_models == plain.vehicle_models  # a real flight ignores the model error


def test_a_scenario_truth_changes_only_the_simulated_payload(tmp_path: Path) -> None:
    """The explicit way to simulate a payload that differs from the configured one."""
    text = MISSION + "scenario:\n  truth: {cable_length_m: 0.85, bar_mass_kg: 0.2}\n"
    setup = load_setup(_write(tmp_path, "m.yaml", text), config=SHIPPED)
    assert setup.truth.world.cables.length_m == 0.85 and setup.truth.world.bar.mass_kg == 0.2
    assert setup.geometry.cable_length_m == 0.8 and setup.geometry.bar_mass_kg == 0.155  # what we believe
    assert setup.limits.cable_length_m == 0.8
    kinds = {f.kind for f in check_mission(setup.require_mission(), setup.limits, real_flight=True)}
    assert "simulation_only" in kinds  # a real flight is told it ignores the truth entry


def test_shipped_missions_and_configs_load_by_name() -> None:
    setup = load_setup("paper/task5", config="px4-pair")
    assert setup.geometry.cable_length_m == 1.15
    assert setup.vehicle_models[0].autopilot.value == "thrust"
    with pytest.raises(InputError, match="no shipped mission of that name"):
        load_setup("paper/task9")
