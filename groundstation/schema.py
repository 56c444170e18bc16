"""YAML with line numbers -> typed, frozen dataclasses; every error names file, line and key.

Two entry points:

* :func:`load_yaml_file` reads a file and returns its top-level mapping as a YAML *node* (PyYAML's
  composed tree, which remembers where every key and value sits). An empty, binary, non-UTF-8,
  missing or malformed file, or one whose top level is not a mapping, raises :class:`InputError`
  with one line such as ``missions/x.yaml:7: YAML syntax error: ...``.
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
from pathlib import Path
from typing import Any, TypeVar

import yaml
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from groundstation.errors import InputError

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

_NULL_TAG = "tag:yaml.org,2002:null"
_BOOL_TAG = "tag:yaml.org,2002:bool"
_INT_TAG = "tag:yaml.org,2002:int"
_FLOAT_TAG = "tag:yaml.org,2002:float"
_STR_TAG = "tag:yaml.org,2002:str"
_MERGE_TAG = "tag:yaml.org,2002:merge"

# A plain (unquoted) scalar that reads as a number to a person, including forms YAML 1.1 leaves as
# strings ("1e3", "+5", "1_000"). Quoted strings are never numbers.
_NUMBER_RE = re.compile(r"^[-+]?(\d[\d_]*\.?[\d_]*|\.\d[\d_]*)([eE][-+]?\d+)?$")

MAX_FILE_BYTES = 1_000_000
"""Largest mission or config file read [bytes]; the largest shipped one is about 5 kB."""
MAX_DEPTH = 32
"""Deepest nesting of mappings and lists accepted in a file (the shipped files nest 5 deep)."""
MAX_NODES = 200_000
"""Most nodes a file may expand to, aliases counted each time they are used ("billion laughs")."""
_STANDARD_TAGS = frozenset({_NULL_TAG, _BOOL_TAG, _INT_TAG, _FLOAT_TAG, _STR_TAG, _MERGE_TAG,
                            "tag:yaml.org,2002:map", "tag:yaml.org,2002:seq", "tag:yaml.org,2002:timestamp"})


@dataclasses.dataclass(frozen=True)
class RawSection:
    """A part of a file kept as its YAML node, for a layer that builds it with its own types.

    The vehicle-pair config keeps its ``simulation.physics`` section this way: the config layer
    does not know the simulator's parameter classes; the flight setup builds them from this node
    with :func:`build`, so that errors still name the file and the line.

    Attributes:
        node: the section's YAML node (an empty mapping when the file does not have it).
        source: the file it came from (None for defaults made in code).
        path: the section's key path in that file, for messages (``simulation.physics``).
    """

    node: Any = None
    source: str | None = None
    path: str = ""

    def plain(self) -> dict[str, Any]:
        """The section as plain data (for writing the resolved config into a flight log)."""
        if self.node is None:
            return {}
        data = yaml.load(yaml.serialize(self.node), Loader=yaml.SafeLoader)
        return data if isinstance(data, dict) else {}

    def mapping(self) -> MappingNode:
        """The section as a mapping node (an empty one when absent)."""
        if self.node is None:
            return MappingNode("tag:yaml.org,2002:map", [])
        return self.node  # type: ignore[no-any-return]  # a node checked to be a mapping when built


# --------------------------------------------------------------------------------------------
# reading files


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _error(message: str, source: str | None, line: int | None) -> InputError:
    return InputError(_one_line(message), source, line)


def node_line(node: Node | None) -> int | None:
    """1-based line where ``node`` starts (``None`` for nodes made from plain data)."""
    if node is None or node.start_mark is None:
        return None
    return node.start_mark.line + 1


def compose_yaml(text: str, source: str) -> Node | None:
    """Parse one YAML document into a node tree; syntax errors become one-line InputErrors."""
    try:
        return yaml.compose(text, Loader=yaml.SafeLoader)
    except RecursionError:
        raise _error(f"nested deeper than the parser can follow (at most {MAX_DEPTH} levels are accepted)",
                     source, None) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        what = exc.problem or exc.context or "cannot parse"
        if exc.context and exc.problem:
            what = f"{exc.problem} ({exc.context})"
        column = f" at column {mark.column + 1}" if mark is not None else ""
        if "'\\t'" in what:
            what += "; indent with spaces, not tabs"
        raise _error(f"YAML syntax error{column}: {what}", source, line) from None
    except yaml.YAMLError as exc:  # ReaderError (control characters) and friends
        line = None
        position = getattr(exc, "position", None)
        if isinstance(position, int):
            line = text.count("\n", 0, position) + 1
        reason = getattr(exc, "reason", None) or str(exc)
        raise _error(f"not a YAML text file: {reason}", source, line) from None


def load_yaml_file(path: str | Path) -> MappingNode:
    """Read ``path`` and return its top-level mapping node.

    Raises:
        InputError: missing/unreadable file, empty file, binary or non-UTF-8 content, YAML syntax
            error (with its line), or a top level that is not a mapping.
    """
    source = str(path)
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise _error("file not found", source, None) from None
    except IsADirectoryError:
        raise _error("is a directory, not a YAML file", source, None) from None
    except OSError as exc:
        raise _error(f"cannot read file: {exc.strerror or exc}", source, None) from None
    if len(data) > MAX_FILE_BYTES:
        raise _error(f"file too large ({len(data)} bytes; at most {MAX_FILE_BYTES} are read)", source, None)
    if b"\x00" in data:
        offset = data.index(b"\x00")
        raise _error("binary file (NUL bytes), not YAML text", source, data.count(b"\n", 0, offset) + 1)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise _error(
            f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); save the file as UTF-8",
            source,
            line,
        ) from None
    if not text.strip():
        raise _error("file is empty", source, None)
    root = compose_yaml(text, source)
    if root is None:
        raise _error("file has no content (only comments or blank lines)", source, None)
    _check_shape(root, source)
    if not isinstance(root, MappingNode):
        raise _error(
            f"the top level must be a mapping of 'key: value' lines, got {_describe(root)}",
            source,
            node_line(root),
        )
    return root


def _check_shape(root: Node, source: str) -> None:
    """Refuse YAML tags (``!!python/object``, ``!custom``), nesting deeper than :data:`MAX_DEPTH`
    and files that expand past :data:`MAX_NODES` through aliases, each with its line."""
    count = 0
    stack: list[tuple[Node, int]] = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise _error(f"file expands to more than {MAX_NODES} values (aliases used too often)", source,
                         node_line(node))
        if depth > MAX_DEPTH:
            raise _error(f"nested deeper than {MAX_DEPTH} levels", source, node_line(node))
        if node.tag not in _STANDARD_TAGS:
            raise _error(f"YAML tag {node.tag!r} is not accepted (plain values, lists and mappings only)",
                         source, node_line(node))
        if isinstance(node, ScalarNode) and node.tag in (_BOOL_TAG, _INT_TAG, _FLOAT_TAG):
            try:
                _scalar_value(node)
            except (ValueError, yaml.YAMLError):  # e.g. "!!int abc"
                raise _error(f"{node.value!r} is not a valid {node.tag.rsplit(':', 1)[-1]}", source,
                             node_line(node)) from None
        if isinstance(node, MappingNode):
            for k, v in node.value:
                stack.append((k, depth + 1))
                stack.append((v, depth + 1))
        elif isinstance(node, SequenceNode):
            stack.extend((v, depth + 1) for v in node.value)


# --------------------------------------------------------------------------------------------
# navigating nodes


def _pairs(node: MappingNode) -> list[tuple[Node, Node, bool]]:
    """``(key, value, explicit)`` of a mapping with YAML merge keys (``<<: *anchor``) resolved.

    Explicit keys come first, in file order (duplicates among them are kept, for the caller to
    reject); merged keys follow unless an explicit key overrides them (earlier merges win).
    The node itself is not modified.
    """
    explicit: list[tuple[Node, Node, bool]] = []
    merged: list[tuple[Node, Node, bool]] = []
    for k, v in node.value:
        if k.tag == _MERGE_TAG:
            subs = [v] if isinstance(v, MappingNode) else list(v.value) if isinstance(v, SequenceNode) else []
            for sub in subs:
                if isinstance(sub, MappingNode):
                    merged.extend((kk, vv, False) for kk, vv, _ in _pairs(sub))
        else:
            explicit.append((k, v, True))
    seen = {_key_text(k) for k, _, _ in explicit}
    out = list(explicit)
    for k, v, _ in merged:
        name = _key_text(k)
        if name not in seen:
            seen.add(name)
            out.append((k, v, False))
    return out


def _key_text(key: Node) -> str:
    if isinstance(key, ScalarNode):
        return str(key.value)
    return f"<{_describe(key)}>"


def find_node(node: Node | None, *path: str | int) -> Node | None:
    """The node at ``path`` (mapping keys and sequence indices) under ``node``, or None."""
    current = node
    for part in path:
        if isinstance(part, int) and isinstance(current, SequenceNode):
            if not 0 <= part < len(current.value):
                return None
            current = current.value[part]
        elif isinstance(part, str) and isinstance(current, MappingNode):
            for k, v, _ in _pairs(current):
                if _key_text(k) == part:
                    current = v
                    break
            else:
                return None
        else:
            return None
    return current


def locate(node: Node | None, *path: str | int) -> int | None:
    """Line of the item at ``path`` (for a mapping key: the key's line); None when absent.

    Falls back to the nearest existing parent so an error always has a line when one is known.
    """
    best = node_line(node)
    current = node
    for part in path:
        if isinstance(part, str) and isinstance(current, MappingNode):
            for k, v, _ in _pairs(current):
                if _key_text(k) == part:
                    best = node_line(k) or best
                    current = v
                    break
            else:
                return best
        else:
            nxt = find_node(current, part)
            if nxt is None:
                return best
            best = node_line(nxt) or best
            current = nxt
    return best


def join_path(path: str, part: str | int) -> str:
    """``join_path("segments", 2) == "segments[2]"``, ``join_path("a", "b") == "a.b"``."""
    if isinstance(part, int):
        return f"{path}[{part}]"
    return f"{path}.{part}" if path else part


def to_node(data: Any) -> Node:
    """Plain Python data -> a node tree without line numbers (for :func:`build` on dicts)."""
    if isinstance(data, Node):
        return data
    return _Representer().represent_data(data)


class _Representer(yaml.representer.SafeRepresenter):
    pass


def _represent_tuple(rep: yaml.representer.SafeRepresenter, data: tuple[Any, ...]) -> Node:
    return rep.represent_list(list(data))


def _represent_enum(rep: yaml.representer.SafeRepresenter, data: enum.Enum) -> Node:
    return rep.represent_data(data.value)


def _represent_other(rep: yaml.representer.SafeRepresenter, data: Any) -> Node:
    # numpy scalars and arrays (and anything else with .tolist()) as plain numbers / lists
    if hasattr(data, "tolist"):
        return rep.represent_data(data.tolist())
    if dataclasses.is_dataclass(data) and not isinstance(data, type):
        return rep.represent_data({f.name: getattr(data, f.name) for f in dataclasses.fields(data)})
    return rep.represent_undefined(data)


_Representer.add_representer(tuple, _represent_tuple)
_Representer.add_multi_representer(enum.Enum, _represent_enum)
_Representer.add_multi_representer(object, _represent_other)


def _describe(node: Node) -> str:
    if isinstance(node, MappingNode):
        return "a mapping"
    if isinstance(node, SequenceNode):
        return "a list"
    if node.tag == _NULL_TAG:
        return "nothing (null)"
    text = node.value if len(node.value) <= 40 else node.value[:37] + "..."
    if node.tag == _BOOL_TAG:
        return f"a boolean ({text})"
    if node.tag in (_INT_TAG, _FLOAT_TAG):
        return f"the number {text}"
    return repr(text)


def _scalar_value(node: ScalarNode) -> Any:
    return SafeConstructor().construct_object(node)


# --------------------------------------------------------------------------------------------
# building dataclasses


class _Ctx:
    __slots__ = ("source",)

    def __init__(self, source: str | None) -> None:
        self.source = source

    def fail(self, node: Node | None, path: str, message: str, line: int | None = None) -> InputError:
        where = line if line is not None else node_line(node)
        text = f"{path}: {message}" if path else message
        return _error(text, self.source, where)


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
            raise ctx.fail(node, path, f"expected a mapping, got {_describe(node)}")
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
    if type(None) in args and isinstance(node, ScalarNode) and node.tag == _NULL_TAG:
        return None
    tagged = _tagged(args)
    if tagged is not None:
        return _build_tagged(tagged, node, ctx, path)
    candidates = [a for a in args if a is not type(None) and _node_kind_matches(a, node)]
    if not candidates:
        wanted = " or ".join(_type_name(a) for a in args if a is not type(None))
        raise ctx.fail(node, path, f"expected {wanted}, got {_describe(node)}")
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
        raise ctx.fail(node, path, f"expected a mapping with a '{TYPE_KEY}' key, got {_describe(node)}")
    type_node = find_node(node, TYPE_KEY)
    allowed = ", ".join(repr(k) for k in classes)
    if type_node is None:
        raise ctx.fail(node, path, f"missing key '{TYPE_KEY}' (one of {allowed})")
    if not isinstance(type_node, ScalarNode) or type_node.tag == _NULL_TAG:
        raise ctx.fail(type_node, join_path(path, TYPE_KEY), f"expected one of {allowed}, got {_describe(type_node)}")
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
        raise ctx.fail(node, path, f"expected a mapping (key: value lines), got {_describe(node)}")
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    seen: dict[str, Node] = {}
    values: dict[str, Any] = {}
    for key_node, value_node, _ in _pairs(node):
        key = _key_text(key_node)
        if key in skip:
            continue
        if key in seen:
            raise ctx.fail(
                key_node, join_path(path, key), f"duplicate key (first given at line {node_line(seen[key])})"
            )
        seen[key] = key_node
        if key not in fields:
            allowed = ", ".join(fields) if fields else "none"
            raise ctx.fail(key_node, join_path(path, key), f"unknown key{_did_you_mean(key, fields)}; allowed keys: {allowed}")
        values[key] = _build(hints[key], value_node, ctx, join_path(path, key))
    for name, f in fields.items():
        if name not in values and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ctx.fail(node, path, f"missing required key '{name}'")
    try:
        return cls(**values)
    except ValueError as exc:
        message = _one_line(str(exc))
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
    for k, v, _ in _pairs(node):
        if _key_text(k) == key:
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
        raise ctx.fail(node, path, f"expected {hint}, got {_describe(node)}")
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
        raise ctx.fail(node, path, f"expected a mapping, got {_describe(node)}")
    args = typing.get_args(tp)
    value_tp = args[1] if len(args) == 2 else Any
    out: dict[str, Any] = {}
    for key_node, value_node, _ in _pairs(node):
        key = _key_text(key_node)
        if key in out:
            raise ctx.fail(key_node, join_path(path, key), "duplicate key")
        out[key] = _build(value_tp, value_node, ctx, join_path(path, key))
    return out


def _scalar_or_fail(node: Node, ctx: _Ctx, path: str, what: str) -> ScalarNode:
    if not isinstance(node, ScalarNode):
        raise ctx.fail(node, path, f"expected {what}, got {_describe(node)}")
    return node


def _build_literal(tp: Any, node: Node, ctx: _Ctx, path: str) -> Any:
    options = typing.get_args(tp)
    allowed = ", ".join(repr(o) for o in options)
    scalar = _scalar_or_fail(node, ctx, path, f"one of {allowed}")
    for o in options:
        if str(o) == scalar.value:
            return o
    raise ctx.fail(node, path, f"got {scalar.value!r}{_did_you_mean(scalar.value, map(str, options))}; allowed: {allowed}")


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
    if scalar.tag != _BOOL_TAG:
        raise ctx.fail(node, path, f"expected true or false, got {_describe(scalar)}")
    return bool(_scalar_value(scalar))


def _number(node: Node, ctx: _Ctx, path: str, what: str) -> int | float:
    scalar = _scalar_or_fail(node, ctx, path, what)
    if scalar.tag == _BOOL_TAG:
        raise ctx.fail(node, path, f"expected {what}, got {_describe(scalar)}")
    if scalar.tag in (_INT_TAG, _FLOAT_TAG):
        value = _scalar_value(scalar)
    elif scalar.tag == _STR_TAG and scalar.style is None and _NUMBER_RE.match(scalar.value):
        text = scalar.value.replace("_", "")
        value = float(text) if any(c in text for c in ".eE") else int(text)
    else:
        raise ctx.fail(node, path, f"expected {what}, got {_describe(scalar)}")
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
        raise ctx.fail(node, path, f"expected a finite number, got {_describe(node)}") from None


def _build_str(node: Node, ctx: _Ctx, path: str) -> str:
    scalar = _scalar_or_fail(node, ctx, path, "a text")
    if scalar.tag == _NULL_TAG:
        raise ctx.fail(node, path, "expected a text, got nothing (null)")
    return str(scalar.value)


def check_mapping_keys(node: Node, allowed: typing.Iterable[str], source: str | None, path: str = "") -> None:
    """Reject keys of ``node`` that are not in ``allowed`` (for hand-parsed mappings)."""
    ctx = _Ctx(source)
    if not isinstance(node, MappingNode):
        raise ctx.fail(node, path, f"expected a mapping, got {_describe(node)}")
    allowed = list(allowed)
    for key_node, _, _ in _pairs(node):
        key = _key_text(key_node)
        if key not in allowed:
            raise ctx.fail(key_node, join_path(path, key), f"unknown key{_did_you_mean(key, allowed)}; allowed keys: {', '.join(allowed)}")


def mapping_of(data: Mapping[str, Any]) -> Node:
    """Convenience: a node tree for a plain mapping (tests, defaults)."""
    return to_node(dict(data))
