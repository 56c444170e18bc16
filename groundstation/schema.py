"""YAML with line numbers -> typed, frozen dataclasses; every error names file, line and key.

Two entry points:

* :func:`load_yaml_file` (from :mod:`groundstation.yamlnodes`, re-exported here) reads a file and
  returns its top-level mapping as a YAML *node*; bad and hostile files are refused with one line.
* :func:`build` turns a mapping node (or plain Python data, then without line numbers) into a
  dataclass instance by reading the dataclass's type hints.

Supported field types: ``float`` (ints accepted, bools rejected, must be finite), ``int``, ``bool``,
``str``, ``str`` enums (by value), ``typing.Literal`` of strings, nested dataclasses,
``tuple[X, ...]`` / ``list[X]`` (X any supported type), fixed ``tuple[float, float, float]``
(length checked), ``dict[str, X]``, ``X | None`` and other unions (by the node's kind), and
*tagged unions* of dataclasses that each declare ``yaml_type: ClassVar[str]``: the mapping's
``type:`` key picks the class. Fields with defaults are optional. A ``ValueError("field: why")``
raised by the dataclass's ``__post_init__`` becomes an :class:`InputError` at that field's line.

The error text is always ``file:line: path.to.key: what is wrong`` on one line.
"""

from __future__ import annotations

import dataclasses
import difflib
import enum
import math
import re
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from groundstation.errors import InputError
from groundstation.yamlnodes import (
    BOOL_TAG,
    FLOAT_TAG,
    INT_TAG,
    MAX_DEPTH,
    MAX_FILE_BYTES,
    NULL_TAG,
    NUMBER_RE,
    STR_TAG,
    RawSection,
    compose_yaml,
    describe,
    find_node,
    input_error,
    join_path,
    key_text,
    load_yaml_file,
    locate,
    node_line,
    one_line,
    pairs,
    scalar_value,
    to_node,
)

__all__ = [
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "TYPE_KEY",
    "InputError",
    "RawSection",
    "build",
    "check_mapping_keys",
    "compose_yaml",
    "find_node",
    "join_path",
    "load_yaml_file",
    "locate",
    "node_line",
    "to_node",
]

T = TypeVar("T")

TYPE_KEY = "type"
"""Key that selects the dataclass in a tagged union (see module docstring)."""


# --------------------------------------------------------------------------------------------
# building dataclasses


class _Ctx:
    __slots__ = ("source",)

    def __init__(self, source: str | None) -> None:
        self.source = source

    def fail(self, node: Node | None, path: str, message: str, line: int | None = None) -> InputError:
        where = line if line is not None else node_line(node)
        text = f"{path}: {message}" if path else message
        return input_error(text, self.source, where)


def build(cls: type[T], node: Any, source: str | None, path: str = "") -> T:
    """Build a ``cls`` (a dataclass, or any supported type hint) from ``node``.

    Args:
        cls: the target type, usually a frozen dataclass with type hints.
        node: a YAML node from :func:`load_yaml_file` / :func:`find_node`, or plain Python data.
        source: file name used in error messages.
        path: key path of ``node`` inside the file, for messages (``"segments[2]"``).

    Raises:
        InputError: with ``file:line: path.key: what is wrong``.
    """
    return typing.cast(T, _build(cls, to_node(node), _Ctx(source), path))


_HINTS_CACHE: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    hints = _HINTS_CACHE.get(cls)
    if hints is None:
        hints = typing.get_type_hints(cls)
        _HINTS_CACHE[cls] = hints
    return hints


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a text"
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return "one of " + ", ".join(repr(m.value) for m in tp)
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    if origin in (tuple, list):
        return "a list"
    if origin is dict:
        return "a mapping"
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    return str(tp)


def _is_union(tp: Any) -> bool:
    origin = typing.get_origin(tp)
    return origin is typing.Union or origin is types.UnionType


def _tagged(args: tuple[Any, ...]) -> dict[str, type] | None:
    classes = [a for a in args if a is not type(None)]
    if classes and all(dataclasses.is_dataclass(c) and isinstance(getattr(c, "yaml_type", None), str) for c in classes):
        return {c.yaml_type: c for c in classes}
    return None


def _node_kind_matches(tp: Any, node: Node) -> bool:
    origin = typing.get_origin(tp)
    if isinstance(node, MappingNode):
        return dataclasses.is_dataclass(tp) or origin is dict
    if isinstance(node, SequenceNode):
        return origin in (tuple, list)
    return not (dataclasses.is_dataclass(tp) or origin in (tuple, list, dict))


def _build(tp: Any, node: Node, ctx: _Ctx, path: str) -> Any:
    if tp is RawSection:
        if not isinstance(node, MappingNode):
            raise ctx.fail(node, path, f"expected a mapping, got {describe(node)}")
        return RawSection(node, ctx.source, path)
    if _is_union(tp):
        return _build_union(tp, node, ctx, path)
    if tp is Any:
        return yaml.load(yaml.serialize(node), Loader=yaml.SafeLoader)
    if dataclasses.is_dataclass(tp):
        return _build_dataclass(typing.cast(type, tp), node, ctx, path)
    origin = typing.get_origin(tp)
    if origin in (tuple, list):
        return _build_sequence(tp, node, ctx, path)
    if origin is dict:
        return _build_dict(tp, node, ctx, path)
    if origin is typing.Literal:
        return _build_literal(tp, node, ctx, path)
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return _build_enum(tp, node, ctx, path)
    if tp is bool:
        return _build_bool(node, ctx, path)
    if tp is int:
        return _build_int(node, ctx, path)
    if tp is float:
        return _build_float(node, ctx, path)
    if tp is str:
        return _build_str(node, ctx, path)
    raise TypeError(f"schema.build: unsupported type hint {tp!r} at {path or '<top>'}")


def _build_union(tp: Any, node: Node, ctx: _Ctx, path: str) -> Any:
    args = typing.get_args(tp)
    if type(None) in args and isinstance(node, ScalarNode) and node.tag == NULL_TAG:
        return None
    tagged = _tagged(args)
    if tagged is not None:
        return _build_tagged(tagged, node, ctx, path)
    candidates = [a for a in args if a is not type(None) and _node_kind_matches(a, node)]
    if not candidates:
        wanted = " or ".join(_type_name(a) for a in args if a is not type(None))
        raise ctx.fail(node, path, f"expected {wanted}, got {describe(node)}")
    # Scalars: try the most specific type first so that 3 reads as a number, not as the text "3".
    order = {bool: 0, int: 1, float: 2}
    candidates.sort(key=lambda a: order.get(a, 3) if not (isinstance(a, type) and issubclass(a, enum.Enum)) else 3)
    first_error: InputError | None = None
    for cand in candidates:
        try:
            return _build(cand, node, ctx, path)
        except InputError as exc:
            first_error = first_error or exc
    assert first_error is not None
    raise first_error


def _build_tagged(classes: dict[str, type], node: Node, ctx: _Ctx, path: str) -> Any:
    if not isinstance(node, MappingNode):
        raise ctx.fail(node, path, f"expected a mapping with a '{TYPE_KEY}' key, got {describe(node)}")
    type_node = find_node(node, TYPE_KEY)
    allowed = ", ".join(repr(k) for k in classes)
    if type_node is None:
        raise ctx.fail(node, path, f"missing key '{TYPE_KEY}' (one of {allowed})")
    if not isinstance(type_node, ScalarNode) or type_node.tag == NULL_TAG:
        raise ctx.fail(type_node, join_path(path, TYPE_KEY), f"expected one of {allowed}, got {describe(type_node)}")
    name = type_node.value
    if name not in classes:
        raise ctx.fail(
            type_node,
            join_path(path, TYPE_KEY),
            f"unknown {TYPE_KEY} {name!r}{_did_you_mean(name, classes)}; allowed: {allowed}",
        )
    return _build_dataclass(classes[name], node, ctx, path, skip=(TYPE_KEY,))


def _did_you_mean(word: str, options: typing.Iterable[str]) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    if not close:
        lowered = {o.lower(): o for o in options}
        if word.lower() in lowered:
            close = [lowered[word.lower()]]
    return f" (did you mean {close[0]!r}?)" if close else ""


def _build_dataclass(cls: type, node: Node, ctx: _Ctx, path: str, skip: tuple[str, ...] = ()) -> Any:
    if not isinstance(node, MappingNode):
        raise ctx.fail(node, path, f"expected a mapping (key: value lines), got {describe(node)}")
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    seen: dict[str, Node] = {}
    values: dict[str, Any] = {}
    for key_node, value_node, _ in pairs(node):
        key = key_text(key_node)
        if key in skip:
            continue
        if key in seen:
            raise ctx.fail(
                key_node, join_path(path, key), f"duplicate key (first given at line {node_line(seen[key])})"
            )
        seen[key] = key_node
        if key not in fields:
            allowed = ", ".join(fields) if fields else "none"
            raise ctx.fail(
                key_node, join_path(path, key), f"unknown key{_did_you_mean(key, fields)}; allowed keys: {allowed}"
            )
        values[key] = _build(hints[key], value_node, ctx, join_path(path, key))
    for name, f in fields.items():
        if name not in values and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ctx.fail(node, path, f"missing required key '{name}'")
    try:
        return cls(**values)
    except ValueError as exc:
        message = one_line(str(exc))
        where, _, rest = message.partition(":")
        where = where.strip()
        match = _INDEXED_FIELD_RE.match(where)  # "field" or "field[2]" (an entry of a list field)
        field_name = match.group(1) if match else where
        if rest and field_name in fields:
            line = node_line(seen[field_name]) if field_name in seen else node_line(node)
            if match and match.group(2) and field_name in seen:
                entry = find_node(_value_of(node, field_name), int(match.group(2)))
                line = node_line(entry) or line
            raise ctx.fail(node, join_path(path, where), rest.strip(), line=line) from None
        raise ctx.fail(node, path, message) from None


_INDEXED_FIELD_RE = re.compile(r"^(\w+)(?:\[(\d+)\])?$")


def _value_of(node: MappingNode, key: str) -> Node | None:
    for k, v, _ in pairs(node):
        if key_text(k) == key:
            return v
    return None


def _build_sequence(tp: Any, node: Node, ctx: _Ctx, path: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if not isinstance(node, SequenceNode):
        if origin is tuple and args and args[-1] is not Ellipsis:
            hint = f"a list of {len(args)} values like [{', '.join('0.0' for _ in args)}]"
        else:
            hint = "a list"
        raise ctx.fail(node, path, f"expected {hint}, got {describe(node)}")
    items = node.value
    if origin is tuple and not (len(args) == 2 and args[1] is Ellipsis) and args:
        if len(items) != len(args):
            raise ctx.fail(node, path, f"expected a list of exactly {len(args)} values, got {len(items)}")
        return tuple(_build(a, item, ctx, join_path(path, i)) for i, (a, item) in enumerate(zip(args, items)))
    item_tp = args[0] if args else Any
    built = [_build(item_tp, item, ctx, join_path(path, i)) for i, item in enumerate(items)]
    return tuple(built) if origin is tuple else built


def _build_dict(tp: Any, node: Node, ctx: _Ctx, path: str) -> dict[str, Any]:
    if not isinstance(node, MappingNode):
        raise ctx.fail(node, path, f"expected a mapping, got {describe(node)}")
    args = typing.get_args(tp)
    value_tp = args[1] if len(args) == 2 else Any
    out: dict[str, Any] = {}
    for key_node, value_node, _ in pairs(node):
        key = key_text(key_node)
        if key in out:
            raise ctx.fail(key_node, join_path(path, key), "duplicate key")
        out[key] = _build(value_tp, value_node, ctx, join_path(path, key))
    return out


def _scalar_or_fail(node: Node, ctx: _Ctx, path: str, what: str) -> ScalarNode:
    if not isinstance(node, ScalarNode):
        raise ctx.fail(node, path, f"expected {what}, got {describe(node)}")
    return node


def _build_literal(tp: Any, node: Node, ctx: _Ctx, path: str) -> Any:
    options = typing.get_args(tp)
    allowed = ", ".join(repr(o) for o in options)
    scalar = _scalar_or_fail(node, ctx, path, f"one of {allowed}")
    for o in options:
        if str(o) == scalar.value:
            return o
    raise ctx.fail(
        node, path, f"got {scalar.value!r}{_did_you_mean(scalar.value, map(str, options))}; allowed: {allowed}"
    )


def _build_enum(tp: type[enum.Enum], node: Node, ctx: _Ctx, path: str) -> Any:
    allowed = ", ".join(repr(str(m.value)) for m in tp)
    scalar = _scalar_or_fail(node, ctx, path, f"one of {allowed}")
    for m in tp:
        if str(m.value) == scalar.value:
            return m
    raise ctx.fail(
        node,
        path,
        f"unknown value {scalar.value!r}{_did_you_mean(scalar.value, [str(m.value) for m in tp])}; allowed: {allowed}",
    )


def _build_bool(node: Node, ctx: _Ctx, path: str) -> bool:
    scalar = _scalar_or_fail(node, ctx, path, "true or false")
    if scalar.tag != BOOL_TAG:
        raise ctx.fail(node, path, f"expected true or false, got {describe(scalar)}")
    return bool(scalar_value(scalar))


def _number(node: Node, ctx: _Ctx, path: str, what: str) -> int | float:
    scalar = _scalar_or_fail(node, ctx, path, what)
    if scalar.tag == BOOL_TAG:
        raise ctx.fail(node, path, f"expected {what}, got {describe(scalar)}")
    if scalar.tag in (INT_TAG, FLOAT_TAG):
        value = scalar_value(scalar)
    elif scalar.tag == STR_TAG and scalar.style is None and NUMBER_RE.match(scalar.value):
        text = scalar.value.replace("_", "")
        value = float(text) if any(c in text for c in ".eE") else int(text)
    else:
        raise ctx.fail(node, path, f"expected {what}, got {describe(scalar)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ctx.fail(node, path, f"expected a finite number, got {scalar.value}")
    return typing.cast(int | float, value)


def _build_int(node: Node, ctx: _Ctx, path: str) -> int:
    value = _number(node, ctx, path, "an integer")
    if isinstance(value, float):
        if not value.is_integer():
            raise ctx.fail(node, path, f"expected an integer, got {value!r}")
        value = int(value)
    return value


def _build_float(node: Node, ctx: _Ctx, path: str) -> float:
    value = _number(node, ctx, path, "a number")
    try:
        return float(value)
    except OverflowError:
        raise ctx.fail(node, path, f"expected a finite number, got {describe(node)}") from None


def _build_str(node: Node, ctx: _Ctx, path: str) -> str:
    scalar = _scalar_or_fail(node, ctx, path, "a text")
    if scalar.tag == NULL_TAG:
        raise ctx.fail(node, path, "expected a text, got nothing (null)")
    return str(scalar.value)


def check_mapping_keys(node: Node, allowed: typing.Iterable[str], source: str | None, path: str = "") -> None:
    """Reject keys of ``node`` that are not in ``allowed`` (for hand-parsed mappings)."""
    ctx = _Ctx(source)
    if not isinstance(node, MappingNode):
        raise ctx.fail(node, path, f"expected a mapping, got {describe(node)}")
    allowed = list(allowed)
    for key_node, _, _ in pairs(node):
        key = key_text(key_node)
        if key not in allowed:
            raise ctx.fail(
                key_node,
                join_path(path, key),
                f"unknown key{_did_you_mean(key, allowed)}; allowed keys: {', '.join(allowed)}",
            )


def mapping_of(data: Mapping[str, Any]) -> Node:
    """Convenience: a node tree for a plain mapping (tests, defaults)."""
    return to_node(dict(data))
