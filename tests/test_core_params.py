"""Config dataclasses: paper defaults, validation messages, the presets in configs/controllers.yaml."""

from __future__ import annotations

import dataclasses
import enum
import types
import typing
from pathlib import Path

import pytest
import yaml

from groundstation.core.params import (
    AccelerationReference,
    AdaptationTimeBase,
    CompensatorKind,
    ControllerParams,
    ParameterBounds,
    PayloadGeometry,
    PidGains,
    ReferenceLimits,
    ReferenceShaping,
    ThrustEmulation,
    TiltLimit,
    VehicleModel,
)
from groundstation.core.types import AutopilotKind

PRESETS = Path(__file__).resolve().parents[1] / "configs" / "controllers.yaml"
ALLOWED = (float, int, bool, str)


def _unwrap_optional(hint: typing.Any) -> typing.Any:
    """``X | None`` -> ``X`` (optional fields: None means "not given")."""
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, types.UnionType) and len(args) == 2 and type(None) in args:
        return args[0] if args[1] is type(None) else args[1]
    return hint


def _build(cls: type, node: dict) -> object:
    """Minimal stand-in for groundstation.schema.build: type hints -> values, unknown keys rejected."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(node) - names
    assert not unknown, f"unknown keys {unknown} for {cls.__name__}"
    kwargs = {}
    for key, value in node.items():
        hint = _unwrap_optional(hints[key])
        origin = typing.get_origin(hint)
        if dataclasses.is_dataclass(hint):
            kwargs[key] = _build(hint, value)
        elif isinstance(hint, type) and issubclass(hint, enum.Enum):
            kwargs[key] = hint(value)
        elif origin is tuple:
            kwargs[key] = tuple(float(v) for v in value)
        else:
            kwargs[key] = value
    return cls(**kwargs)


def test_field_types_are_yaml_friendly() -> None:
    for cls in (VehicleModel, PayloadGeometry, ControllerParams, PidGains, ThrustEmulation):
        for name, hint in typing.get_type_hints(cls).items():
            hint = _unwrap_optional(hint)
            origin = typing.get_origin(hint)
            ok = (
                hint in ALLOWED
                or dataclasses.is_dataclass(hint)
                or (isinstance(hint, type) and issubclass(hint, enum.Enum) and issubclass(hint, str))
                or (origin is tuple and all(a in (float, Ellipsis) for a in typing.get_args(hint)))
            )
            assert ok, f"{cls.__name__}.{name}: {hint}"
        assert cls.__dataclass_params__.frozen  # type: ignore[attr-defined]  # test-only access


def test_defaults_are_the_paper() -> None:
    p = ControllerParams()
    assert p.kappa_1 == (2.5, 2.5, 3.0, 2.0, 2.0, 2.0)
    assert p.kappa_2 == (1.0,) * 6
    assert p.kappa_d == (2.7, 2.7, 3.0)
    assert p.kappa_theta == pytest.approx(tuple(1e-3 * k for k in (1.0, 0.1, 1.0, 0.1, 2.0, 5.0)))
    assert p.parameter_bounds is ParameterBounds.NONE and not p.bias_terms
    assert p.shaping is ReferenceShaping.NONE and p.acceleration_reference is AccelerationReference.ANALYTIC
    v = VehicleModel()
    assert v.identified_a == (0.39, 0.40, 0.25) and v.identified_b == (0.21, 0.20, 1.01)
    assert v.max_tilt_deg == 15.0 and v.mass_kg == 0.5
    g = PayloadGeometry()
    assert (g.bar_length_m, g.cable_length_m, g.bar_mass_kg) == (1.45, 0.8, 0.155)
    assert p.theta_names == ("a1", "b1", "a2", "b2", "a3", "b3")


@pytest.mark.parametrize(
    ("factory", "field"),
    [
        (lambda: ControllerParams(kappa_1=(1.0,) * 5), "kappa_1"),
        (lambda: ControllerParams(kappa_2=(1.0, 1.0, 1.0, 1.0, 1.0, -1.0)), "kappa_2[5]"),
        (lambda: ControllerParams(kappa_theta=(0.1,) * 6, bias_terms=True), "kappa_theta"),
        (lambda: ControllerParams(parameter_bounds=ParameterBounds.PROJECTION), "theta_min"),
        (
            lambda: ControllerParams(
                parameter_bounds=ParameterBounds.PROJECTION, theta_min=(1.0,) * 6, theta_max=(0.0,) * 6
            ),
            "theta_min[0]",
        ),
        (lambda: ControllerParams(parameter_bounds=ParameterBounds.SIGMA), "sigma_per_s"),
        (lambda: ControllerParams(kappa_d=(2.7, 2.7, float("nan"))), "kappa_d[2]"),
        (lambda: ControllerParams(compensator="adaptive"), "compensator"),  # type: ignore[arg-type]  # a wrong type on purpose
        (lambda: ControllerParams(max_dt_s=0.0), "max_dt_s"),
        (lambda: VehicleModel(max_tilt_deg=60.0), "max_tilt_deg"),
        (lambda: VehicleModel(hover_thrust=0.99), "hover_thrust"),
        (lambda: VehicleModel(identified_a=(0.39, 0.0, 0.25)), "identified_a[1]"),
        (lambda: PayloadGeometry(cable_length_m=0.0), "cable_length_m"),
        (lambda: PidGains(kp=(1.0, 1.0)), "kp"),  # type: ignore[arg-type]  # a wrong type on purpose
        (lambda: ThrustEmulation(hover_thrust_min=0.9, hover_thrust_max=0.5), "hover_thrust_min"),
    ],
)
def test_validation_names_the_field(factory, field: str) -> None:  # type: ignore[no-untyped-def]  # parametrized test
    with pytest.raises(ValueError) as err:
        factory()
    assert str(err.value).startswith(f"{field}:"), str(err.value)


def test_presets_file_builds() -> None:
    doc = yaml.safe_load(PRESETS.read_text())
    assert doc["default"] in doc["presets"]
    presets = {name: _build(ControllerParams, node) for name, node in doc["presets"].items()}
    assert set(presets) == {"paper", "adaptive", "pid"}
    for name, p in presets.items():
        assert isinstance(p, ControllerParams) and p.name == name
    paper = presets["paper"]
    defaults = ControllerParams()
    for f in dataclasses.fields(ControllerParams):
        same = f.name in ("pid", "thrust", "tilt_limit", "reference_limits")
        assert same or getattr(paper, f.name) == pytest.approx(getattr(defaults, f.name)), f.name
    # the paper limits roll and pitch each (Section V); the other presets the combined tilt (a departure)
    assert paper.tilt_limit is TiltLimit.PER_AXIS
    assert presets["adaptive"].tilt_limit is TiltLimit.COMBINED and presets["pid"].tilt_limit is TiltLimit.COMBINED
    # every preset is stated for the paper's normalization (15 deg, 1 m/s, hover thrust 0.5): scale-free
    for p in presets.values():
        assert p.reference_limits == ReferenceLimits(max_tilt_deg=15.0, max_climb_rate_m_s=1.0, hover_thrust=0.5)
    adaptive = presets["adaptive"]
    assert adaptive.bias_terms and adaptive.n_theta == 9
    assert adaptive.parameter_bounds is ParameterBounds.PROJECTION
    assert adaptive.shaping is ReferenceShaping.CABLE_FLATNESS
    assert adaptive.adaptation_time_base is AdaptationTimeBase.PER_SECOND
    # the identified model lies inside the projection box (else the controller refuses it)
    v = VehicleModel()
    theta0 = [
        v.identified_a[0],
        v.identified_b[0],
        v.identified_a[1],
        v.identified_b[1],
        v.identified_a[2],
        v.identified_b[2],
        0,
        0,
        0,
    ]
    for lo, x, hi in zip(adaptive.theta_min, theta0, adaptive.theta_max):
        assert lo <= 0.8 * x <= hi and lo <= 1.2 * x <= hi  # task 2: +-20 % misidentification
    assert presets["pid"].compensator is CompensatorKind.PID


def test_vehicle_model_angles() -> None:
    v = VehicleModel(autopilot=AutopilotKind.THRUST, yaw_deg=90.0)
    assert v.yaw_rad == pytest.approx(1.5707963267948966)
    assert v.max_tilt_rad == pytest.approx(0.2617993877991494)
