"""Field constraints declared on the dataclass fields (groundstation.core.validation) and their use in core."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from enum import Enum

import pytest

from groundstation.core.estimator import VelocityEstimatorParams
from groundstation.core.params import ControllerParams, DelayCompensation, ThrustEmulation, VehicleModel
from groundstation.core.validation import (
    choice,
    constraint_of,
    flag,
    fraction,
    integer,
    non_negative,
    number,
    numbers,
    positive,
    text,
    validate_fields,
)


class Mode(str, Enum):
    FAST = "fast"
    SLOW = "slow"


@dataclasses.dataclass(frozen=True)
class Sample:
    rate_hz: float = positive(1.0)
    offset_m: float = number(0.0)
    gain: float = non_negative(0.0, le=2.0)
    share: float = fraction(0.5)
    count: int = integer(3, ge=2)
    weights: tuple[float, ...] = numbers((1.0, 2.0, 3.0), length=3, gt=0.0)
    extra: tuple[float, ...] = numbers((), allow_empty=True)
    enabled: bool = flag(False)
    mode: Mode = choice(Mode, Mode.FAST)
    label: str = text("a")

    def __post_init__(self) -> None:
        validate_fields(self)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"rate_hz": 0.0}, "rate_hz: must be > 0, got 0.0"),
        ({"rate_hz": float("nan")}, "rate_hz: must be a finite number"),
        ({"offset_m": float("inf")}, "offset_m: must be a finite number"),
        ({"offset_m": True}, "offset_m: must be a number"),
        ({"gain": 2.5}, "gain: must be <= 2"),
        ({"share": -0.1}, "share: must be >= 0"),
        ({"count": 2.0}, "count: must be an integer"),
        ({"count": True}, "count: must be an integer"),
        ({"count": 1}, "count: must be >= 2"),
        ({"weights": (1.0, 2.0)}, "weights: must have 3 entries, got 2"),
        ({"weights": (1.0, 0.0, 3.0)}, "weights[1]: must be > 0"),
        ({"weights": [1.0, 2.0, 3.0]}, "weights: must be a list of numbers"),
        ({"extra": (float("nan"),)}, "extra[0]: must be a finite number"),
        ({"enabled": 1}, "enabled: must be true or false"),
        ({"mode": "fast"}, "mode: must be one of ['fast', 'slow']"),
        ({"label": ""}, "label: must be a non-empty text"),
    ],
)
def test_constraints_name_the_field(changes: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError) as err:
        Sample(**changes)  # type: ignore[arg-type]  # a wrong type on purpose
    assert str(err.value).startswith(message), str(err.value)


def test_valid_values_and_descriptions() -> None:
    Sample(rate_hz=2, count=5, extra=(), share=1.0, gain=2.0)
    fields = {f.name: f for f in dataclasses.fields(Sample)}
    assert constraint_of(fields["rate_hz"]).describe() == "> 0"  # type: ignore[union-attr]  # known to be set here
    assert constraint_of(fields["share"]).describe() == "in [0, 1]"  # type: ignore[union-attr]  # known to be set here


@pytest.mark.parametrize(
    ("factory", "field"),
    [
        (lambda: VehicleModel(max_tilt_deg=46.0), "max_tilt_deg"),
        (lambda: VehicleModel(min_thrust=0.5, max_thrust=1.5), "min_thrust"),  # cross-field rule
        (lambda: VehicleModel(yaw_deg=float("nan")), "yaw_deg"),
        (lambda: VehicleModel(identified_b=(0.2, -0.1, 1.0)), "identified_b[1]"),
        (lambda: ThrustEmulation(max_vertical_acc_m_s2=9.0), "max_vertical_acc_m_s2"),
        (lambda: DelayCompensation(latency_s=1.5), "latency_s"),
        (lambda: DelayCompensation(velocity_lag_s=-0.1), "velocity_lag_s"),
        (lambda: DelayCompensation(enabled=1), "enabled"),
        (lambda: ControllerParams(name=""), "name"),
        (lambda: ControllerParams(theta_initial=(1.0,) * 5), "theta_initial"),
        (lambda: ControllerParams(theta_max=(1.0,) * 5), "theta_max"),
        (lambda: ControllerParams(kappa_theta=(-1.0,) * 6), "kappa_theta[0]"),
        (lambda: ControllerParams(acceleration_filter_tau_s=-1.0), "acceleration_filter_tau_s"),
        (lambda: VelocityEstimatorParams(max_samples=1), "max_samples"),
        (lambda: VelocityEstimatorParams(max_samples=4.0), "max_samples"),
        (lambda: VelocityEstimatorParams(alpha=0.0), "alpha"),
        (lambda: VelocityEstimatorParams(alpha=1.5), "alpha"),
        (lambda: VelocityEstimatorParams(beta=2.0), "beta"),
        (lambda: VelocityEstimatorParams(window_s=float("inf")), "window_s"),
        (lambda: VelocityEstimatorParams(method="linear_fit"), "method"),
    ],
)
def test_core_parameters_name_the_field(factory: Callable[[], object], field: str) -> None:
    with pytest.raises(ValueError) as err:
        factory()
    assert str(err.value).startswith(f"{field}:"), str(err.value)


def test_core_parameter_edges_are_accepted() -> None:
    VehicleModel(max_tilt_deg=45.0)
    DelayCompensation(latency_s=1.0, horizon_s=0.0)
    VelocityEstimatorParams(alpha=1.0, beta=0.0, max_samples=2)
    ControllerParams(bias_terms=True, kappa_theta=(0.0,) * 9, theta_initial=(0.5,) * 9)
