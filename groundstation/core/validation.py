"""Field constraints declared once, on the dataclass fields themselves.

Every frozen dataclass of the ground station (core parameters, mission segments and events,
configs, link messages) declares the range of each field next to its default::

    @dataclass(frozen=True)
    class PayloadGeometry:
        bar_length_m: float = positive(1.45)
        bar_mass_kg: float = non_negative(0.155)

        def __post_init__(self) -> None:
            validate_fields(self)          # then any cross-field rule

:func:`validate_fields` reads the declarations and raises ``ValueError("field: why")``, the form
``groundstation.schema.build`` turns into ``file:line: path.field: why``. The schema builder also
reads :func:`constraint_of` to describe a field in its messages. Only the standard library is used
here, so the pure control core can depend on it. (The simulator ``sitl/`` keeps its own, smaller
equivalent: it must not import the ground station it is used to test.)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

_KEY = "constraint"


@dataclass(frozen=True)
class Constraint:
    """What a field accepts. For a tuple field the bounds apply to every entry.

    Attributes:
        gt, ge, lt, le: strict / inclusive lower and upper bounds (None: unbounded).
        length: required number of entries of a tuple field (None: any).
        finite: numbers must be finite (NaN and infinities refused).
        kind: ``"number"``, ``"integer"``, ``"numbers"`` (tuple of numbers), ``"bool"``, ``"enum"``
            or ``"text"``.
        enum: the enum class of an ``"enum"`` field.
        allow_empty: a ``"numbers"`` field may be the empty tuple (meaning "not given").
    """

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    length: int | None = None
    finite: bool = True
    kind: str = "number"
    enum: type[Enum] | None = None
    allow_empty: bool = False

    def describe(self) -> str:
        """The accepted range in words, e.g. ``"> 0"``, ``"in [0, 1]"``."""
        lo = f"> {self.gt:g}" if self.gt is not None else f">= {self.ge:g}" if self.ge is not None else ""
        hi = f"< {self.lt:g}" if self.lt is not None else f"<= {self.le:g}" if self.le is not None else ""
        if self.ge is not None and self.le is not None:
            return f"in [{self.ge:g}, {self.le:g}]"
        return " and ".join(p for p in (lo, hi) if p) or "finite"

    def check_number(self, name: str, value: Any) -> None:
        """Raise ``ValueError("name: why")`` if ``value`` is not an accepted number."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{name}: must be a number, got {value!r}")
        if math.isnan(value) or (self.finite and not math.isfinite(value)):
            raise ValueError(f"{name}: must be a finite number, got {value!r}")
        if self.gt is not None and not value > self.gt:
            raise ValueError(f"{name}: must be > {self.gt:g}, got {value!r}")
        if self.ge is not None and not value >= self.ge:
            raise ValueError(f"{name}: must be >= {self.ge:g}, got {value!r}")
        if self.lt is not None and not value < self.lt:
            raise ValueError(f"{name}: must be < {self.lt:g}, got {value!r}")
        if self.le is not None and not value <= self.le:
            raise ValueError(f"{name}: must be <= {self.le:g}, got {value!r}")

    def check(self, name: str, value: Any) -> None:
        """Raise ``ValueError("name: why")`` if ``value`` is not accepted."""
        if self.kind == "number":
            self.check_number(name, value)
        elif self.kind == "integer":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"{name}: must be an integer, got {value!r}")
            self.check_number(name, value)
        elif self.kind == "numbers":
            if not isinstance(value, tuple):
                raise ValueError(f"{name}: must be a list of numbers, got {type(value).__name__}")
            if self.allow_empty and not value:
                return
            if self.length is not None and len(value) != self.length:
                raise ValueError(f"{name}: must have {self.length} entries, got {len(value)}")
            for i, v in enumerate(value):
                self.check_number(f"{name}[{i}]", v)
        elif self.kind == "bool":
            if not isinstance(value, bool):
                raise ValueError(f"{name}: must be true or false, got {value!r}")
        elif self.kind == "enum":
            assert self.enum is not None
            if not isinstance(value, self.enum):
                raise ValueError(f"{name}: must be one of {[m.value for m in self.enum]}, got {value!r}")
        elif self.kind == "text":
            if not isinstance(value, str) or not value:
                raise ValueError(f"{name}: must be a non-empty text, got {value!r}")
        else:  # pragma: no cover - programming error
            raise TypeError(f"unknown constraint kind {self.kind!r}")


def _field(default: Any, constraint: Constraint) -> Any:
    if isinstance(default, (list, dict, set)):
        raise TypeError("mutable default: use a tuple")
    return dataclasses.field(default=default, metadata={_KEY: constraint})


def number(
    default: Any = dataclasses.MISSING,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    finite: bool = True,
) -> Any:
    """A number field with optional bounds (``default`` MISSING: required)."""
    return _field(default, Constraint(gt=gt, ge=ge, lt=lt, le=le, finite=finite))


def integer(
    default: Any = dataclasses.MISSING,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> Any:
    """An integer field (``bool`` refused) with optional bounds."""
    return _field(default, Constraint(gt=gt, ge=ge, lt=lt, le=le, kind="integer"))


def positive(default: Any = dataclasses.MISSING, *, lt: float | None = None, le: float | None = None) -> Any:
    """A finite number > 0 (and optionally below ``lt`` / ``le``)."""
    return number(default, gt=0.0, lt=lt, le=le)


def non_negative(default: Any = dataclasses.MISSING, *, lt: float | None = None, le: float | None = None) -> Any:
    """A finite number >= 0 (and optionally below ``lt`` / ``le``)."""
    return number(default, ge=0.0, lt=lt, le=le)


def fraction(default: Any = dataclasses.MISSING) -> Any:
    """A finite number in [0, 1]."""
    return number(default, ge=0.0, le=1.0)


def numbers(
    default: Any = dataclasses.MISSING,
    *,
    length: int | None = None,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    allow_empty: bool = False,
) -> Any:
    """A tuple of finite numbers, each within the bounds, of ``length`` entries if given."""
    return _field(
        default, Constraint(gt=gt, ge=ge, lt=lt, le=le, length=length, kind="numbers", allow_empty=allow_empty)
    )


def flag(default: Any = dataclasses.MISSING) -> Any:
    """A boolean field (``true`` / ``false`` only, never 0 / 1)."""
    return _field(default, Constraint(kind="bool"))


def choice(enum_cls: type[Enum], default: Any = dataclasses.MISSING) -> Any:
    """A field holding a member of ``enum_cls``."""
    return _field(default, Constraint(kind="enum", enum=enum_cls))


def text(default: Any = dataclasses.MISSING) -> Any:
    """A non-empty string field."""
    return _field(default, Constraint(kind="text"))


def constraint_of(f: dataclasses.Field[Any]) -> Constraint | None:
    """The constraint declared on a dataclass field, or None."""
    c = f.metadata.get(_KEY)
    return c if isinstance(c, Constraint) else None


def validate_fields(obj: Any) -> None:
    """Check every declared field constraint of the dataclass instance ``obj``.

    A field whose default is None is optional: None passes, any other value must meet the constraint.

    Raises:
        ValueError: ``"field: why"`` for the first field that is out of its range.
    """
    for f in dataclasses.fields(obj):
        c = constraint_of(f)
        if c is None:
            continue
        value = getattr(obj, f.name)
        if value is None and f.default is None:
            continue  # an optional field (default None) that was not given
        c.check(f.name, value)


def check_number(
    name: str,
    value: Any,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> float:
    """Check one value that is not a dataclass field (a function argument); return it as float."""
    Constraint(gt=gt, ge=ge, lt=lt, le=le).check_number(name, value)
    return float(value)


def check_numbers(
    name: str, values: Any, *, length: int | None = None, gt: float | None = None, ge: float | None = None
) -> tuple[float, ...]:
    """Check a sequence of numbers that is not a dataclass field; return it as a tuple of floats."""
    t = tuple(values)
    Constraint(gt=gt, ge=ge, length=length, kind="numbers").check(name, t)
    return tuple(float(v) for v in t)
