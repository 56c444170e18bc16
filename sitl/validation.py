"""Field constraints of the simulator's dataclasses, declared once on the fields themselves.

A parameter dataclass states what each field accepts next to its default, and checks all of
them with one call::

    @dataclass(frozen=True)
    class CableParams:
        length_m: float = positive(0.8)
        damping_n_s_m: float = non_negative(1.0)

        def __post_init__(self) -> None:
            validate_fields(self)          # then only the cross-field rules, by hand

A violated constraint raises ``ValueError("field: why")`` naming the field as it is spelled in
the class (and ``field[k]`` for an entry of a tuple), the form the ground station's YAML loader
turns into ``file:line: path.field: why``. Values that are not dataclass fields (function
arguments such as ``World.add_point_mass(offset_m, ...)``) are checked with :func:`number_arg`
and :func:`vector_arg`, which return them as floats.

The simulator keeps its own small module rather than sharing the ground station's
(``groundstation/core/validation.py``): ``sitl`` must not import the code it is used to test.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from enum import Enum
from typing import Any, TypeVar

import numpy as np

_T = TypeVar("_T")
_RULE_KEY = "sitl.validation.rule"

_REAL_TYPES = (int, float)
"""What a dataclass field accepts as a number (``bool`` excluded; ``np.float64`` is a float)."""

_ARG_TYPES = (int, float, np.integer, np.floating)
"""What a function argument accepts as a number (numpy scalars too, e.g. from a snapshot)."""


@dataclass(frozen=True)
class Rule:
    """What one field accepts.

    Attributes:
        kind: ``"number"``, ``"vector"`` (tuple of numbers), ``"flag"`` (bool), ``"enum"`` (a member
            of ``type_``, or its value, which is then replaced by the member) or ``"instance"`` (an
            instance of ``type_``, e.g. a nested parameter dataclass).
        gt, ge, le: strict lower, inclusive lower and inclusive upper bound of a number, or of
            every entry of a vector (None: unbounded). Numbers are always finite.
        length: number of entries of a vector.
        optional: None is accepted too.
        type_: the enum or class of ``"enum"`` and ``"instance"`` fields.
    """

    kind: str = "number"
    gt: float | None = None
    ge: float | None = None
    le: float | None = None
    length: int | None = None
    optional: bool = False
    type_: type | None = None

    def check(self, name: str, value: Any) -> Any:
        """Raise ``ValueError("name: why")`` unless ``value`` is accepted; return it (an enum's
        value converted to the member)."""
        if value is None and self.optional:
            return value
        if self.kind == "number":
            _check_real(name, value, self.gt, self.ge, self.le)
        elif self.kind == "vector":
            if not isinstance(value, tuple) or (self.length is not None and len(value) != self.length):
                raise ValueError(f"{name}: must be a tuple of {self.length} numbers, got {value!r}")
            for k, x in enumerate(value):
                _check_real(f"{name}[{k}]", x, self.gt, self.ge, self.le)
        elif self.kind == "flag":
            if not isinstance(value, bool):
                raise ValueError(f"{name}: must be a bool, got {value!r}")
        elif self.kind == "enum":
            assert self.type_ is not None and issubclass(self.type_, Enum)
            try:
                return self.type_(value)
            except ValueError:
                raise ValueError(f"{name}: must be one of {[k.value for k in self.type_]}, got {value!r}") from None
        elif self.kind == "instance":
            assert self.type_ is not None
            if not isinstance(value, self.type_):
                alternative = " or None" if self.optional else ""
                raise ValueError(f"{name}: must be {self.type_.__name__}{alternative}, got {value!r}")
        else:  # pragma: no cover - a programming error in a declaration
            raise TypeError(f"unknown rule kind {self.kind!r}")
        return value


def _bounds_text(gt: float | None, ge: float | None, le: float | None) -> str:
    if ge is not None and le is not None:
        return f"in [{ge:g}, {le:g}]"
    parts = []
    if gt is not None:
        parts.append(f"> {gt:g}")
    if ge is not None:
        parts.append(f">= {ge:g}")
    if le is not None:
        parts.append(f"<= {le:g}")
    return " and ".join(parts)


def _check_bounds(name: str, value: float, shown: Any, gt: float | None, ge: float | None, le: float | None) -> None:
    if (
        (gt is not None and not value > gt)
        or (ge is not None and not value >= ge)
        or (le is not None and not value <= le)
    ):
        raise ValueError(f"{name}: must be {_bounds_text(gt, ge, le)}, got {shown!r}")


def _check_real(name: str, value: Any, gt: float | None, ge: float | None, le: float | None) -> None:
    if isinstance(value, bool) or not isinstance(value, _REAL_TYPES) or not math.isfinite(value):
        raise ValueError(f"{name}: must be a finite number, got {value!r}")
    _check_bounds(name, value, value, gt, ge, le)


# ---------------------------------------------------------------------------------------- declarations
def _declare(default: _T, rule: Rule) -> _T:
    return dataclasses.field(default=default, metadata={_RULE_KEY: rule})


def number(
    default: _T, *, gt: float | None = None, ge: float | None = None, le: float | None = None, optional: bool = False
) -> _T:
    """A finite number, optionally bounded; None too if ``optional``."""
    return _declare(default, Rule(gt=gt, ge=ge, le=le, optional=optional))


def positive(default: _T) -> _T:
    """A finite number > 0."""
    return number(default, gt=0.0)


def non_negative(default: _T) -> _T:
    """A finite number >= 0."""
    return number(default, ge=0.0)


def vector(default: _T, *, length: int = 3, ge: float | None = None, optional: bool = False) -> _T:
    """A tuple of ``length`` finite numbers (each >= ``ge`` if given); None too if ``optional``."""
    return _declare(default, Rule(kind="vector", length=length, ge=ge, optional=optional))


def flag(default: _T) -> _T:
    """A bool (never 0 / 1)."""
    return _declare(default, Rule(kind="flag"))


def choice(enum_type: type[Enum], default: _T) -> _T:
    """A member of ``enum_type``; its value is accepted and converted to the member."""
    return _declare(default, Rule(kind="enum", type_=enum_type))


def instance(cls: type[Any], default: _T, *, optional: bool = False) -> _T:
    """An instance of ``cls`` (e.g. a nested parameter dataclass); None too if ``optional``."""
    return _declare(default, Rule(kind="instance", type_=cls, optional=optional))


def nested(cls: type[_T]) -> _T:
    """A nested parameter dataclass defaulting to ``cls()`` (its own fields validate themselves)."""
    field: _T = dataclasses.field(default_factory=cls, metadata={_RULE_KEY: Rule(kind="instance", type_=cls)})
    return field


def rule_of(f: dataclasses.Field[Any]) -> Rule | None:
    """The rule declared on a dataclass field, or None."""
    rule = f.metadata.get(_RULE_KEY)
    return rule if isinstance(rule, Rule) else None


def validate_fields(obj: Any) -> None:
    """Check every declared field of the dataclass instance ``obj``, in declaration order.

    Enum fields given by value are replaced by their member (also on frozen dataclasses).

    Raises:
        ValueError: ``"field: why"`` for the first field that is not accepted.
    """
    for f in dataclasses.fields(obj):
        rule = rule_of(f)
        if rule is None:
            continue
        value = getattr(obj, f.name)
        checked = rule.check(f.name, value)
        if checked is not value:
            object.__setattr__(obj, f.name, checked)


# ---------------------------------------------------------------------------------------- arguments
def number_arg(
    name: str, value: Any, *, gt: float | None = None, ge: float | None = None, le: float | None = None
) -> float:
    """Check a number that is not a dataclass field (numpy scalars accepted); return it as float.

    Raises:
        ValueError: ``"name: why"``.
    """
    if isinstance(value, bool) or not isinstance(value, _ARG_TYPES):
        raise ValueError(f"{name}: must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name}: must be a finite number, got {value!r}")
    _check_bounds(name, x, value, gt, ge, le)
    return x


def vector_arg(name: str, value: Any) -> tuple[float, float, float]:
    """Check 3 finite numbers given as any sequence (tuple, list, array); return them as floats.

    Raises:
        ValueError: ``"name: why"``.
    """
    try:
        items = [float(x) for x in value]
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be 3 numbers, got {value!r}") from None
    if len(items) != 3 or not all(math.isfinite(x) for x in items):
        raise ValueError(f"{name}: must be 3 finite numbers, got {value!r}")
    return items[0], items[1], items[2]


def is_finite(value: Any) -> bool:
    """True for a finite real number (NaN, infinities and anything not a number are False)."""
    try:
        return math.isfinite(value)
    except TypeError:
        return False
