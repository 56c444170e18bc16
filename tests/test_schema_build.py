"""groundstation.schema: YAML with lines -> typed dataclasses, one-line errors with place."""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar, Literal

import pytest

from groundstation import schema
from groundstation.errors import InputError


class Mode(str, enum.Enum):
    FAST = "fast"
    SLOW = "slow"


@dataclass(frozen=True)
class Inner:
    gain: float
    label: str = "x"


@dataclass(frozen=True)
class Config:
    rate_hz: float
    count: int = 1
    enabled: bool = False
    name: str = "cfg"
    mode: Mode = Mode.FAST
    gains: tuple[float, ...] = ()
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inner: Inner | None = None
    inners: tuple[Inner, ...] = ()
    limit: float | None = None
    kind: Literal["a", "b"] = "a"

    def __post_init__(self) -> None:
        if self.rate_hz <= 0:
            raise ValueError(f"rate_hz: must be > 0, got {self.rate_hz:g}")
        if self.count > 100:
            raise ValueError("too many things in total")


@dataclass(frozen=True)
class Apple:
    yaml_type: ClassVar[str] = "apple"
    weight_kg: float


@dataclass(frozen=True)
class Pear:
    yaml_type: ClassVar[str] = "pear"
    ripe: bool = True


@dataclass(frozen=True)
class Basket:
    fruit: tuple[Apple | Pear, ...]
    note: str | Inner | None = None


def write(tmp_path: Path, text: str | bytes, name: str = "cfg.yaml") -> Path:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


def load(tmp_path: Path, text: str, cls: type = Config, name: str = "cfg.yaml"):
    p = write(tmp_path, text, name)
    return schema.build(cls, schema.load_yaml_file(p), str(p))


def error(tmp_path: Path, text: str | bytes, cls: type = Config, name: str = "cfg.yaml") -> InputError:
    p = write(tmp_path, text, name)
    with pytest.raises(InputError) as info:
        schema.build(cls, schema.load_yaml_file(p), str(p))
    err = info.value
    assert "\n" not in str(err)
    assert str(err).startswith(str(p))
    return err


# ------------------------------------------------------------------------------------------- ok


def test_builds_every_supported_type(tmp_path: Path) -> None:
    cfg = load(
        tmp_path,
        """
rate_hz: 30            # int accepted for float
count: 3
enabled: true
name: 2024             # a number is fine as a text
mode: slow
gains: [1, 2.5, 3e-3]
offset_m: [0.1, -0.2, 0.3]
inner: {gain: 2}
inners:
  - {gain: 1.5, label: a}
  - gain: 2.5
limit: null
kind: b
""",
    )
    assert cfg == Config(
        rate_hz=30.0,
        count=3,
        enabled=True,
        name="2024",
        mode=Mode.SLOW,
        gains=(1.0, 2.5, 0.003),
        offset_m=(0.1, -0.2, 0.3),
        inner=Inner(2.0),
        inners=(Inner(1.5, "a"), Inner(2.5)),
        limit=None,
        kind="b",
    )
    assert isinstance(cfg.rate_hz, float) and isinstance(cfg.gains[0], float)


def test_defaults_and_plain_dicts() -> None:
    assert schema.build(Config, {"rate_hz": 10}, "x.yaml") == Config(rate_hz=10.0)
    with pytest.raises(InputError, match=r"^x.yaml: rate_hz: must be > 0, got -1$"):
        schema.build(Config, {"rate_hz": -1}, "x.yaml")


def test_exponent_without_dot_is_a_number(tmp_path: Path) -> None:
    # YAML 1.1 reads 1e3 as a string; people mean a number.
    assert load(tmp_path, "rate_hz: 1e3\n").rate_hz == 1000.0
    # ... but a quoted string stays a string.
    err = error(tmp_path, "rate_hz: '1e3'\n")
    assert "expected a number" in str(err)


def test_tagged_union_and_kind_union(tmp_path: Path) -> None:
    b = load(tmp_path, "fruit:\n  - {type: apple, weight_kg: 0.2}\n  - type: pear\nnote: {gain: 1}\n", Basket)
    assert b == Basket((Apple(0.2), Pear()), Inner(1.0))
    assert load(tmp_path, "fruit: []\nnote: hello\n", Basket).note == "hello"


def test_merge_keys_work(tmp_path: Path) -> None:
    text = "inner: &i {gain: 3, label: q}\ninners:\n  - *i\n  - {<<: *i, gain: 4}\nrate_hz: 1\n"
    cfg = load(tmp_path, text)
    assert cfg.inners == (Inner(3.0, "q"), Inner(4.0, "q"))


def test_locate_and_find_node(tmp_path: Path) -> None:
    p = write(tmp_path, "rate_hz: 1\ninners:\n  - gain: 1\n  - gain: 2\n    label: z\n")
    root = schema.load_yaml_file(p)
    assert schema.locate(root, "inners", 1, "label") == 5
    assert schema.locate(root, "inners", 1, "nope") == 4  # falls back to the parent
    assert schema.find_node(root, "inners", 7) is None
    assert schema.join_path(schema.join_path("inners", 1), "label") == "inners[1].label"


# ------------------------------------------------------------------------------------------- errors


def test_unknown_key_lists_allowed_and_suggests(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\nenabeld: true\n")
    assert err.line == 2
    assert "enabeld: unknown key (did you mean 'enabled'?)" in str(err)
    assert "allowed keys: rate_hz, count, enabled" in str(err)
    assert re.match(r"^.*cfg\.yaml:2: enabeld: ", str(err))


def test_nested_unknown_key_has_full_path(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\ninners:\n  - gain: 1\n  - gain: 2\n    lable: x\n")
    assert err.line == 5
    assert "inners[1].lable: unknown key (did you mean 'label'?)" in str(err)


def test_string_for_a_number(tmp_path: Path) -> None:
    err = error(tmp_path, "\n\nrate_hz: abc\n")
    assert err.line == 3
    assert str(err).endswith("cfg.yaml:3: rate_hz: expected a number, got 'abc'")


def test_bool_is_not_a_number(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: yes\n")
    assert "rate_hz: expected a number, got a boolean (yes)" in str(err)


def test_number_is_not_a_bool(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\nenabled: 1\n")
    assert err.line == 2 and "enabled: expected true or false" in str(err)


def test_integer_field_rejects_fraction(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\ncount: 2.5\n")
    assert "count: expected an integer" in str(err)


@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
def test_non_finite_numbers(tmp_path: Path, value: str) -> None:
    err = error(tmp_path, f"rate_hz: {value}\n")
    assert "rate_hz: expected a finite number" in str(err)


def test_missing_required_field(tmp_path: Path) -> None:
    err = error(tmp_path, "count: 2\nname: x\n")
    assert err.line == 1
    assert str(err).endswith("cfg.yaml:1: missing required key 'rate_hz'")
    err = error(tmp_path, "rate_hz: 1\ninners:\n  - label: a\n")
    assert err.line == 3 and "inners[0]: missing required key 'gain'" in str(err)


def test_wrong_enum_lists_allowed_values(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\nmode: fsat\n")
    assert err.line == 2
    assert "mode: unknown value 'fsat' (did you mean 'fast'?); allowed: 'fast', 'slow'" in str(err)


def test_literal(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\nkind: c\n")
    assert "kind:" in str(err) and "'a', 'b'" in str(err)


def test_fixed_length_tuple(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\noffset_m: [1, 2]\n")
    assert "offset_m: expected a list of exactly 3 values, got 2" in str(err)
    err = error(tmp_path, "rate_hz: 1\noffset_m: 3\n")
    assert "offset_m: expected a list of 3 values" in str(err)
    err = error(tmp_path, "rate_hz: 1\noffset_m: [1, x, 3]\n")
    assert "offset_m[1]: expected a number, got 'x'" in str(err)


def test_mapping_expected(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\ninner: 5\n")
    assert "inner: expected a mapping, got the number 5" in str(err)


def test_post_init_error_points_at_the_field(tmp_path: Path) -> None:
    err = error(tmp_path, "count: 2\n\nrate_hz: -4\n")
    assert err.line == 3
    assert str(err).endswith("cfg.yaml:3: rate_hz: must be > 0, got -4")


def test_post_init_error_without_field_points_at_mapping(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\ncount: 101\n")
    assert err.line == 1 and str(err).endswith("cfg.yaml:1: too many things in total")


def test_duplicate_key(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\nrate_hz: 2\n")
    assert err.line == 2 and "duplicate key (first given at line 1)" in str(err)


def test_unknown_tag_in_union(tmp_path: Path) -> None:
    err = error(tmp_path, "fruit:\n  - {type: aple}\n", Basket)
    assert err.line == 2
    assert "fruit[0].type: unknown type 'aple' (did you mean 'apple'?); allowed: 'apple', 'pear'" in str(err)
    err = error(tmp_path, "fruit:\n  - {weight_kg: 1}\n", Basket)
    assert "fruit[0]: missing key 'type'" in str(err)


# ------------------------------------------------------------------------------------------- files


def test_empty_file(tmp_path: Path) -> None:
    err = error(tmp_path, "")
    assert str(err).endswith("cfg.yaml: file is empty")
    err = error(tmp_path, "# only a comment\n\n")
    assert "no content" in str(err)


def test_binary_file(tmp_path: Path) -> None:
    err = error(tmp_path, b"\x89PNG\r\n\x1a\n\x00\x00\x00")
    assert "binary file" in str(err) and err.line == 3  # the NUL byte is on line 3


def test_non_utf8_file(tmp_path: Path) -> None:
    err = error(tmp_path, b"rate_hz: 1\nname: caf\xe9\n")
    assert err.line == 2 and "not UTF-8" in str(err)


def test_utf8_bom_is_fine(tmp_path: Path) -> None:
    p = write(tmp_path, "\ufeffrate_hz: 2\n".encode("utf-8"))
    assert schema.build(Config, schema.load_yaml_file(p), str(p)).rate_hz == 2.0


def test_yaml_syntax_error_with_line(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\ngains: [1, 2\nname: x\n")
    assert str(err).split(":")[1].isdigit()
    assert "YAML syntax error" in str(err)
    err = error(tmp_path, "rate_hz: 1\n  bad: indent\n")
    assert err.line == 2 and "YAML syntax error" in str(err)


def test_tab_indentation(tmp_path: Path) -> None:
    err = error(tmp_path, "inner:\n\tgain: 1\n")
    assert err.line == 2 and "tabs" in str(err)


def test_top_level_must_be_mapping(tmp_path: Path) -> None:
    err = error(tmp_path, "- 1\n- 2\n")
    assert "top level must be a mapping" in str(err) and "got a list" in str(err)
    err = error(tmp_path, "just text\n")
    assert "top level must be a mapping" in str(err)


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"nope\.yaml: file not found$"):
        schema.load_yaml_file(tmp_path / "nope.yaml")
    with pytest.raises(InputError, match="is a directory"):
        schema.load_yaml_file(tmp_path)


def test_multiple_documents_rejected(tmp_path: Path) -> None:
    err = error(tmp_path, "rate_hz: 1\n---\nrate_hz: 2\n")
    assert err.line == 2 and "YAML syntax error" in str(err)


def test_unsupported_hint_is_a_programming_error() -> None:
    @dataclass(frozen=True)
    class Odd:
        x: complex

    with pytest.raises(TypeError):
        schema.build(Odd, {"x": 1}, "odd.yaml")


def test_plain_data_with_numpy_and_huge_numbers() -> None:
    import numpy as np

    cfg = schema.build(Config, {"rate_hz": np.float64(2.5), "gains": np.array([1.0, 2.0]), "mode": Mode.SLOW}, "x.yaml")
    assert cfg.rate_hz == 2.5 and cfg.gains == (1.0, 2.0) and cfg.mode is Mode.SLOW
    with pytest.raises(InputError, match="expected a finite number"):
        schema.build(Config, {"rate_hz": 10**400}, "x.yaml")
