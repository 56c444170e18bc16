"""YAML files as node trees that remember where every key and value sits; hostile files refused.

:func:`load_yaml_file` reads a file and returns its top-level mapping as a YAML *node* (PyYAML's
composed tree). An empty, binary, non-UTF-8, missing, malformed, oversized or too deeply nested file,
one with YAML tags (``!!python/object``, ``!custom``), an alias bomb, or one whose top level is not a
mapping raises :class:`InputError` with one line such as ``missions/x.yaml:7: YAML syntax error: ...``.
The rest of this module navigates node trees (:func:`find_node`, :func:`locate`, :func:`node_line`);
:mod:`groundstation.schema` builds typed dataclasses from them.
"""

from __future__ import annotations

import dataclasses
import enum
import re
from pathlib import Path
from typing import Any

import yaml
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from groundstation.errors import InputError

NULL_TAG = "tag:yaml.org,2002:null"
BOOL_TAG = "tag:yaml.org,2002:bool"
INT_TAG = "tag:yaml.org,2002:int"
FLOAT_TAG = "tag:yaml.org,2002:float"
STR_TAG = "tag:yaml.org,2002:str"
MERGE_TAG = "tag:yaml.org,2002:merge"

# A plain (unquoted) scalar that reads as a number to a person, including forms YAML 1.1 leaves as
# strings ("1e3", "+5", "1_000"). Quoted strings are never numbers.
NUMBER_RE = re.compile(r"^[-+]?(\d[\d_]*\.?[\d_]*|\.\d[\d_]*)([eE][-+]?\d+)?$")

MAX_FILE_BYTES = 1_000_000
"""Largest mission or config file read [bytes]; the largest shipped one is about 5 kB."""
MAX_DEPTH = 32
"""Deepest nesting of mappings and lists accepted in a file (the shipped files nest 5 deep)."""
MAX_NODES = 200_000
"""Most nodes a file may expand to, aliases counted each time they are used ("billion laughs")."""
_STANDARD_TAGS = frozenset(
    {
        NULL_TAG,
        BOOL_TAG,
        INT_TAG,
        FLOAT_TAG,
        STR_TAG,
        MERGE_TAG,
        "tag:yaml.org,2002:map",
        "tag:yaml.org,2002:seq",
        "tag:yaml.org,2002:timestamp",
    }
)


@dataclasses.dataclass(frozen=True)
class RawSection:
    """A part of a file kept as its YAML node, for a layer that builds it with its own types.

    The vehicle-pair config keeps its ``simulation.physics`` section this way: the config layer
    does not know the simulator's parameter classes; the flight setup builds them from this node
    with :func:`groundstation.schema.build`, so that errors still name the file and the line.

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


def one_line(text: str) -> str:
    return " ".join(str(text).split())


def input_error(message: str, source: str | None, line: int | None) -> InputError:
    return InputError(one_line(message), source, line)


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
        raise input_error(
            f"nested deeper than the parser can follow (at most {MAX_DEPTH} levels are accepted)", source, None
        ) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        what = exc.problem or exc.context or "cannot parse"
        if exc.context and exc.problem:
            what = f"{exc.problem} ({exc.context})"
        column = f" at column {mark.column + 1}" if mark is not None else ""
        if "'\\t'" in what:
            what += "; indent with spaces, not tabs"
        raise input_error(f"YAML syntax error{column}: {what}", source, line) from None
    except yaml.YAMLError as exc:  # ReaderError (control characters) and friends
        line = None
        position = getattr(exc, "position", None)
        if isinstance(position, int):
            line = text.count("\n", 0, position) + 1
        reason = getattr(exc, "reason", None) or str(exc)
        raise input_error(f"not a YAML text file: {reason}", source, line) from None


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
        raise input_error("file not found", source, None) from None
    except IsADirectoryError:
        raise input_error("is a directory, not a YAML file", source, None) from None
    except OSError as exc:
        raise input_error(f"cannot read file: {exc.strerror or exc}", source, None) from None
    if len(data) > MAX_FILE_BYTES:
        raise input_error(f"file too large ({len(data)} bytes; at most {MAX_FILE_BYTES} are read)", source, None)
    if b"\x00" in data:
        offset = data.index(b"\x00")
        raise input_error("binary file (NUL bytes), not YAML text", source, data.count(b"\n", 0, offset) + 1)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise input_error(
            f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); save the file as UTF-8",
            source,
            line,
        ) from None
    if not text.strip():
        raise input_error("file is empty", source, None)
    root = compose_yaml(text, source)
    if root is None:
        raise input_error("file has no content (only comments or blank lines)", source, None)
    _check_shape(root, source)
    if not isinstance(root, MappingNode):
        raise input_error(
            f"the top level must be a mapping of 'key: value' lines, got {describe(root)}",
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
            raise input_error(
                f"file expands to more than {MAX_NODES} values (aliases used too often)", source, node_line(node)
            )
        if depth > MAX_DEPTH:
            raise input_error(f"nested deeper than {MAX_DEPTH} levels", source, node_line(node))
        if node.tag not in _STANDARD_TAGS:
            raise input_error(
                f"YAML tag {node.tag!r} is not accepted (plain values, lists and mappings only)",
                source,
                node_line(node),
            )
        if isinstance(node, ScalarNode) and node.tag in (BOOL_TAG, INT_TAG, FLOAT_TAG):
            try:
                scalar_value(node)
            except (ValueError, yaml.YAMLError):  # e.g. "!!int abc"
                raise input_error(
                    f"{node.value!r} is not a valid {node.tag.rsplit(':', 1)[-1]}", source, node_line(node)
                ) from None
        if isinstance(node, MappingNode):
            for k, v in node.value:
                stack.append((k, depth + 1))
                stack.append((v, depth + 1))
        elif isinstance(node, SequenceNode):
            stack.extend((v, depth + 1) for v in node.value)


# --------------------------------------------------------------------------------------------
# navigating nodes


def pairs(node: MappingNode) -> list[tuple[Node, Node, bool]]:
    """``(key, value, explicit)`` of a mapping with YAML merge keys (``<<: *anchor``) resolved.

    Explicit keys come first, in file order (duplicates among them are kept, for the caller to
    reject); merged keys follow unless an explicit key overrides them (earlier merges win).
    The node itself is not modified.
    """
    explicit: list[tuple[Node, Node, bool]] = []
    merged: list[tuple[Node, Node, bool]] = []
    for k, v in node.value:
        if k.tag == MERGE_TAG:
            subs = [v] if isinstance(v, MappingNode) else list(v.value) if isinstance(v, SequenceNode) else []
            for sub in subs:
                if isinstance(sub, MappingNode):
                    merged.extend((kk, vv, False) for kk, vv, _ in pairs(sub))
        else:
            explicit.append((k, v, True))
    seen = {key_text(k) for k, _, _ in explicit}
    out = list(explicit)
    for k, v, _ in merged:
        name = key_text(k)
        if name not in seen:
            seen.add(name)
            out.append((k, v, False))
    return out


def key_text(key: Node) -> str:
    if isinstance(key, ScalarNode):
        return str(key.value)
    return f"<{describe(key)}>"


def find_node(node: Node | None, *path: str | int) -> Node | None:
    """The node at ``path`` (mapping keys and sequence indices) under ``node``, or None."""
    current = node
    for part in path:
        if isinstance(part, int) and isinstance(current, SequenceNode):
            if not 0 <= part < len(current.value):
                return None
            current = current.value[part]
        elif isinstance(part, str) and isinstance(current, MappingNode):
            for k, v, _ in pairs(current):
                if key_text(k) == part:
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
            for k, v, _ in pairs(current):
                if key_text(k) == part:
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


def describe(node: Node) -> str:
    if isinstance(node, MappingNode):
        return "a mapping"
    if isinstance(node, SequenceNode):
        return "a list"
    if node.tag == NULL_TAG:
        return "nothing (null)"
    text = node.value if len(node.value) <= 40 else node.value[:37] + "..."
    if node.tag == BOOL_TAG:
        return f"a boolean ({text})"
    if node.tag in (INT_TAG, FLOAT_TAG):
        return f"the number {text}"
    return repr(text)


def scalar_value(node: ScalarNode) -> Any:
    return SafeConstructor().construct_object(node)
