"""Parameter dataclasses: defaults from the paper, validation, builder-friendly types."""

from __future__ import annotations

import dataclasses
import enum
import math
import subprocess
import sys
import types
import typing

import pytest

from sitl import (
    BEBOP_VEHICLE_0,
    BEBOP_VEHICLE_1,
    AutopilotKind,
    BarParams,
    CableParams,
    DragPlateParams,
    EnvironmentParams,
    QuadrotorParams,
    WorldParams,
    px4_like,
)

ALL = (QuadrotorParams, BarParams, CableParams, DragPlateParams, EnvironmentParams, WorldParams)


def test_defaults_are_the_papers_setup() -> None:
    w = WorldParams()
    assert [v.mass_kg for v in w.vehicles] == [0.5, 0.5]
    assert (w.bar.length_m, w.bar.mass_kg, w.cables.length_m) == (1.45, 0.155, 0.8)
    assert w.physics_rate_hz == 1000.0
    assert all(v.autopilot is AutopilotKind.CLIMB_RATE for v in w.vehicles)
    v = w.vehicles[0]
    assert v.max_tilt_deg == 15.0 and v.max_climb_rate_m_s == 1.0
    assert 1.0 / (9.81 * math.radians(v.max_tilt_deg)) == pytest.approx(0.39, abs=0.005)  # a1
    assert v.climb_rate_time_constant_s / v.max_climb_rate_m_s == pytest.approx(0.25)  # a3
    assert 2.0 * v.attitude_damping_ratio / v.attitude_natural_frequency_rad_s == pytest.approx(0.15, abs=0.01)
    assert DragPlateParams().area_m2 == 0.25 * 0.25


def test_default_pair_differs_a_little() -> None:
    a, b = BEBOP_VEHICLE_0, BEBOP_VEHICLE_1
    assert a != b
    assert 0.0 < abs(a.thrust_scale - b.thrust_scale) <= 0.05
    for x, y in zip(a.drag_coefficients_n_s_m, b.drag_coefficients_n_s_m):
        assert x != y and abs(x - y) / x <= 0.1
    assert 0.0 < abs(a.attitude_natural_frequency_rad_s - b.attitude_natural_frequency_rad_s) / 9.5 <= 0.1


def test_px4_like_and_hover_thrust() -> None:
    v = px4_like(BEBOP_VEHICLE_1)
    assert v.autopilot is AutopilotKind.THRUST and v.thrust_scale == BEBOP_VEHICLE_1.thrust_scale
    assert v.hover_thrust == pytest.approx(0.5 * 9.81 / (0.97 * 11.0))
    assert QuadrotorParams(autopilot="thrust").autopilot is AutopilotKind.THRUST


@pytest.mark.parametrize(
    "cls, kwargs, field",
    [
        (QuadrotorParams, {"mass_kg": 0.0}, "mass_kg"),
        (QuadrotorParams, {"mass_kg": float("nan")}, "mass_kg"),
        (QuadrotorParams, {"autopilot": "rotor"}, "autopilot"),
        (QuadrotorParams, {"max_tilt_deg": 80.0}, "max_tilt_deg"),
        (QuadrotorParams, {"drag_coefficients_n_s_m": (0.1, 0.1)}, "drag_coefficients_n_s_m"),
        (QuadrotorParams, {"drag_coefficients_n_s_m": (0.1, -0.1, 0.1)}, "drag_coefficients_n_s_m[1]"),
        (QuadrotorParams, {"max_thrust_n": 4.0}, "max_thrust_n"),
        (QuadrotorParams, {"crash_tilt_deg": 10.0}, "crash_tilt_deg"),
        (BarParams, {"length_m": -1.0}, "length_m"),
        (BarParams, {"radius_m": 0.5}, "radius_m"),
        (CableParams, {"stiffness_n_m": 0.0}, "stiffness_n_m"),
        (DragPlateParams, {"normal_body": (1.0, 1.0, 0.0)}, "normal_body"),
        (DragPlateParams, {"thrust_loss": 0.9}, "thrust_loss"),
        (EnvironmentParams, {"gust_std_m_s": -0.1}, "gust_std_m_s"),
        (EnvironmentParams, {"ground_enabled": 1}, "ground_enabled"),
        (EnvironmentParams, {"wind_velocity_m_s": (1.0, 0.0)}, "wind_velocity_m_s"),
        (WorldParams, {"vehicles": (QuadrotorParams(),)}, "vehicles"),
        (WorldParams, {"physics_rate_hz": 200.0}, "physics_rate_hz"),
        (WorldParams, {"cables": CableParams(stiffness_n_m=50_000.0)}, "physics_rate_hz"),
    ],
)
def test_validation_names_the_field(cls, kwargs, field) -> None:
    with pytest.raises(ValueError) as err:
        cls(**kwargs)
    assert str(err.value).startswith(f"{field}: ")


def test_finer_rate_allows_stiffer_cables() -> None:
    WorldParams(cables=CableParams(stiffness_n_m=20_000.0), physics_rate_hz=4000.0)


def _allowed(tp) -> bool:
    if tp in (float, int, bool, str):
        return True
    if isinstance(tp, type) and issubclass(tp, enum.Enum) and issubclass(tp, str):
        return True
    if dataclasses.is_dataclass(tp):
        return tp.__dataclass_params__.frozen
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        return len(args) == 2 and type(None) in args and all(_allowed(a) for a in args if a is not type(None))
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return args[0] is float
        return all(_allowed(a) for a in args)
    return False


@pytest.mark.parametrize("cls", ALL)
def test_field_types_suit_a_generic_yaml_builder(cls) -> None:
    assert cls.__dataclass_params__.frozen
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        assert _allowed(hints[f.name]), f"{cls.__name__}.{f.name}: {hints[f.name]}"
        assert f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
    cls()  # every default is valid


def test_built_by_the_project_schema_builder() -> None:
    schema = pytest.importorskip("groundstation.schema")
    data = {
        "vehicles": [
            {"mass_kg": 0.5, "autopilot": "climb_rate", "drag_coefficients_n_s_m": [0.27, 0.255, 0.1]},
            {"mass_kg": 0.52, "autopilot": "thrust", "thrust_scale": 0.97},
        ],
        "cables": {"length_m": 1.15},
        "environment": {"wind_velocity_m_s": [0.5, 0.0, 0.0], "gust_std_m_s": 0.2},
    }
    try:
        params = schema.build(WorldParams, data, "test.yaml")
    except Exception as exc:  # the builder is another module's, still evolving: say what failed
        pytest.fail(f"groundstation.schema.build could not build WorldParams: {exc}")
    assert params.vehicles[1].autopilot is AutopilotKind.THRUST
    assert params.cables.length_m == 1.15
    assert params.environment.wind_velocity_m_s == (0.5, 0.0, 0.0)


def test_sitl_never_imports_the_control_core() -> None:
    code = (
        "import sys, sitl, sitl.world, sitl.sensors, sitl.params, sitl.identification, sitl.rigs;"
        "bad = [m for m in sys.modules if m.startswith('groundstation')];"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
