"""Field constraints declared on the simulator's dataclasses (sitl/validation.py)."""

from __future__ import annotations

import dataclasses
import math
from enum import Enum

import numpy as np
import pytest

from sitl.params import BarParams, CableParams, DragPlateParams, EnvironmentParams, QuadrotorParams, WorldParams
from sitl.px4.backend import PointMassParams
from sitl.px4.interfaces import VehicleConfig
from sitl.px4.server import SitlOptions
from sitl.validation import (
    choice,
    flag,
    instance,
    is_finite,
    non_negative,
    number,
    number_arg,
    positive,
    rule_of,
    validate_fields,
    vector,
    vector_arg,
)


class Mode(str, Enum):
    SLOW = "slow"
    FAST = "fast"


@dataclasses.dataclass(frozen=True)
class Inner:
    x: float = positive(1.0)


@dataclasses.dataclass(frozen=True)
class Example:
    rate_hz: float = positive(10.0)
    gain: float = non_negative(0.0)
    fraction: float = number(0.5, ge=0.0, le=1.0)
    optional_s: float | None = number(None, gt=0.0, optional=True)
    wind_m_s: tuple[float, float, float] = vector((0.0, 0.0, 0.0))
    drag: tuple[float, float, float] = vector((1.0, 1.0, 1.0), ge=0.0)
    normal: tuple[float, float, float] | None = vector(None, optional=True)
    enabled: bool = flag(True)
    mode: Mode = choice(Mode, Mode.SLOW)
    inner: Inner | None = instance(Inner, None, optional=True)

    def __post_init__(self) -> None:
        validate_fields(self)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"rate_hz": 0.0}, "rate_hz: must be > 0, got 0.0"),
        ({"rate_hz": math.nan}, "rate_hz: must be a finite number, got nan"),
        ({"rate_hz": True}, "rate_hz: must be a finite number, got True"),
        ({"rate_hz": "5"}, "rate_hz: must be a finite number, got '5'"),
        ({"gain": -1}, "gain: must be >= 0, got -1"),
        ({"fraction": 1.5}, "fraction: must be in [0, 1], got 1.5"),
        ({"optional_s": 0.0}, "optional_s: must be > 0, got 0.0"),
        ({"wind_m_s": (1.0, 2.0)}, "wind_m_s: must be a tuple of 3 numbers, got (1.0, 2.0)"),
        ({"wind_m_s": [1.0, 2.0, 3.0]}, "wind_m_s: must be a tuple of 3 numbers"),
        ({"wind_m_s": (1.0, math.inf, 3.0)}, "wind_m_s[1]: must be a finite number, got inf"),
        ({"drag": (1.0, 1.0, -0.1)}, "drag[2]: must be >= 0, got -0.1"),
        ({"enabled": 1}, "enabled: must be a bool, got 1"),
        ({"mode": "medium"}, "mode: must be one of ['slow', 'fast'], got 'medium'"),
        ({"inner": 3}, "inner: must be Inner or None, got 3"),
    ],
)
def test_messages_name_the_field(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError) as err:
        Example(**kwargs)  # type: ignore[arg-type]  # wrong types on purpose
    assert str(err.value).startswith(message), str(err.value)


def test_accepted_values_and_enum_coercion() -> None:
    e = Example(optional_s=2.0, normal=(0.0, 0.0, 1.0), mode="fast", inner=Inner(2.0))  # type: ignore[arg-type]  # a value coerces
    assert e.mode is Mode.FAST
    assert Example().optional_s is None and Example().normal is None


def test_arguments() -> None:
    assert number_arg("t_s", np.float64(1.5)) == 1.5 and type(number_arg("t_s", 2)) is float
    assert number_arg("p", np.int64(3), gt=0.0) == 3.0
    with pytest.raises(ValueError, match=r"^p: must be in \[0, 1\], got 2$"):
        number_arg("p", 2, ge=0.0, le=1.0)
    with pytest.raises(ValueError, match=r"^p: must be a number, got None$"):
        number_arg("p", None)
    with pytest.raises(ValueError, match=r"^t_s: must be a finite number"):
        number_arg("t_s", math.inf)
    assert vector_arg("pos_m", np.array([1, 2, 3])) == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match=r"^pos_m: must be 3 numbers"):
        vector_arg("pos_m", 5)
    with pytest.raises(ValueError, match=r"^pos_m: must be 3 finite numbers"):
        vector_arg("pos_m", (1.0, math.nan, 0.0))
    assert is_finite(1) and not is_finite(math.nan) and not is_finite("x") and not is_finite(None)


@pytest.mark.parametrize(
    "cls",
    [
        DragPlateParams,
        QuadrotorParams,
        BarParams,
        CableParams,
        EnvironmentParams,
        WorldParams,
        PointMassParams,
        VehicleConfig,
        SitlOptions,
    ],
)
def test_numeric_parameters_declare_their_range(cls: type) -> None:
    """Every physical number of the simulator's parameter classes states what it accepts (a few
    fields are free by nature: coordinates, offsets, ports and seeds)."""
    free = {
        "drag_1_s",
        "ground_z_m",
        "home_lat_deg",
        "home_lon_deg",
        "home_alt_m",
        "api_bind_base_port",
        "api_remote_base_port",
        "gcs_bind_base_port",
        "gcs_remote_port",
        "bar_yaw_rad",
        "seed",
    }
    for f in dataclasses.fields(cls):
        if f.type in ("float", "int", "float | None") and f.name not in free:
            assert rule_of(f) is not None, f"{cls.__name__}.{f.name} declares no rule"
