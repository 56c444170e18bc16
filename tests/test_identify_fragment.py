"""The identified-model fragment: applied to a pair config, or refused with one line naming the place."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from groundstation.config import PairConfig, load_pair_config
from groundstation.errors import InputError
from groundstation.identify import apply_identified_model


@pytest.fixture(scope="module")
def pair() -> PairConfig:
    return load_pair_config("bebop2-pair")


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "model.yaml"
    p.write_text(text)
    return p


GOOD = """\
# identified by hand
vehicles:
  - model: {identified_a: [0.30, 0.31, 0.28], identified_b: [0.15, 0.16, 0.95]}
    identified_with: {autopilot: climb_rate, max_tilt_deg: 15, max_climb_rate_m_s: 1.0}
  - model: {identified_a: [0.32, 0.33, null], identified_b: [0.17, 0.18, null]}
"""


def test_applies_the_model_and_keeps_null_entries(pair: PairConfig, tmp_path: Path) -> None:
    new = apply_identified_model(pair, _write(tmp_path, GOOD))
    assert new.vehicles[0].model.identified_a == (0.30, 0.31, 0.28)
    assert new.vehicles[0].model.identified_b == (0.15, 0.16, 0.95)
    assert new.vehicles[1].model.identified_a == (0.32, 0.33, pair.vehicles[1].model.identified_a[2])
    assert new.vehicles[1].model.identified_b[2] == pair.vehicles[1].model.identified_b[2]
    assert new.vehicles[0].model.max_tilt_deg == pair.vehicles[0].model.max_tilt_deg  # only A, B change
    assert new.payload == pair.payload and new.name == pair.name


def test_other_limits_rescale_the_normalized_model(pair: PairConfig, tmp_path: Path) -> None:
    """u = 1 is the tilt limit: identified at 15 deg, a 30 deg config needs half the a and b."""
    wide = replace(
        pair,
        vehicles=tuple(
            replace(v, model=replace(v.model, max_tilt_deg=30.0, max_climb_rate_m_s=2.0)) for v in pair.vehicles
        ),
    )
    new = apply_identified_model(wide, _write(tmp_path, GOOD))
    assert new.vehicles[0].model.identified_a == pytest.approx((0.15, 0.155, 0.14))
    assert new.vehicles[0].model.identified_b == pytest.approx((0.075, 0.08, 0.475))
    assert new.vehicles[1].model.identified_a[0] == pytest.approx(0.32)  # no identified_with: as given


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("vehicles:\n  - model: {identified_a: [0.3, 0.3, 0.3]}\n", 1, "1 vehicle(s), but the pair config"),
        (
            "vehicles:\n  - model: {identified_a: [0.3, -0.3, 0.3]}\n  - model: {}\n",
            2,
            "vehicles[0].model.identified_a[1]: must be > 0",
        ),
        ("vehicles:\n  - model: {identified_a: [0.3, 0.3]}\n  - model: {}\n", 2, "need 3 entries"),
        ("vehicles:\n  - model: {identifed_a: [0.3, 0.3, 0.3]}\n  - model: {}\n", 2, "did you mean 'identified_a'"),
        ("vehicles:\n  - model: {identified_b: [0.3, nan, 0.3]}\n  - model: {}\n", 2, "identified_b"),
        (
            "vehicles:\n  - model: {}\n    identified_with: {autopilot: thrust, max_tilt_deg: 15, max_climb_rate_m_s: 1}\n"
            "  - model: {}\n",
            3,
            "identified with a thrust autopilot",
        ),
        ("vehicles: [\n", 2, "YAML syntax error"),
        ("model: {}\n", 1, "vehicles"),
    ],
)
def test_a_bad_fragment_is_one_line_with_file_and_line(
    pair: PairConfig, tmp_path: Path, text: str, line: int, what: str
) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(InputError) as err:
        apply_identified_model(pair, path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}:{line}:") or msg.startswith(f"{path}:"), msg
    assert what in msg, msg
    assert err.value.line == line, msg


def test_a_missing_fragment_names_the_file(pair: PairConfig, tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"model\.yaml: file not found"):
        apply_identified_model(pair, tmp_path / "model.yaml")


def test_the_load_it_was_identified_with_comes_along(pair: PairConfig, tmp_path: Path) -> None:
    """``identified_with.load_kg`` becomes the vehicle's ``identified_load_kg``; without it, or
    with b1, b2 kept from the config, the config's stays."""
    text = GOOD.replace("max_climb_rate_m_s: 1.0}", "max_climb_rate_m_s: 1.0, load_kg: 0.0775}")
    new = apply_identified_model(pair, _write(tmp_path, text))
    assert new.vehicles[0].model.identified_load_kg == 0.0775
    assert new.vehicles[1].model.identified_load_kg == 0.0  # no identified_with: flown alone
    kept = text.replace("identified_b: [0.15, 0.16, 0.95]", "identified_b: [null, null, 0.95]")
    loaded = replace(
        pair, vehicles=tuple(replace(v, model=replace(v.model, identified_load_kg=0.2)) for v in pair.vehicles)
    )
    assert apply_identified_model(loaded, _write(tmp_path, kept)).vehicles[0].model.identified_load_kg == 0.2
    with pytest.raises(InputError, match="load_kg"):
        apply_identified_model(pair, _write(tmp_path, text.replace("load_kg: 0.0775", "load_kg: -1")))
