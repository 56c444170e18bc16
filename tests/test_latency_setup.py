"""The flight's delay compensation is derived once, in resolve_setup, from the configured delays."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
import yaml

from groundstation.config import load_controller, load_pair_config, plain_data
from groundstation.core.latency import loop_latency_s
from groundstation.errors import InputError
from groundstation.setup import configured_loop_latency_s, resolve_setup

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "configs" / "bebop2-pair.yaml"


def _slow_config(tmp_path: Path, latency_s: float) -> Path:
    text = SHIPPED.read_text(encoding="utf-8")
    old = "command_latency_s: 0.03 "
    assert old in text
    path = tmp_path / "slow.yaml"
    path.write_text(text.replace(old, f"command_latency_s: {latency_s} ", 1), encoding="utf-8")
    return path


def test_resolve_setup_writes_the_derived_horizon_into_the_flights_controller(tmp_path: Path) -> None:
    """+100 ms of command latency: the controller that flies (and its log's controller.yaml) states
    the latency 149 ms and the horizon 249 ms; the preset stays as it was."""
    pair = load_pair_config(_slow_config(tmp_path, 0.13))
    preset = load_controller("adaptive")
    setup = resolve_setup(pair, preset)
    expected = 0.01 + 0.5 / 120.0 + 0.13 + 0.5 * 0.01  # mocap, frame age at the tick, link, mean jitter
    assert setup.loop_latency_s == pytest.approx(expected, abs=1e-12)
    dc = setup.controller.delay_compensation
    assert dc.latency_s == pytest.approx(expected, abs=1e-12)
    assert dc.horizon_s == pytest.approx(expected + 0.1, abs=1e-12)  # the 50 ms lead at half the gains
    assert not dc.horizon_from_latency
    assert setup.controller.kappa_d[:2] == pytest.approx((0.4, 0.4))
    assert setup.preset == preset and setup.preset.delay_compensation.horizon_from_latency
    logged: Any = yaml.safe_load(yaml.safe_dump(plain_data(setup.controller)))
    assert logged["delay_compensation"]["horizon_s"] == pytest.approx(expected + 0.1)
    # a log's controller resolves to itself (replay flies exactly what flew)
    assert resolve_setup(pair, setup.controller).controller == setup.controller


def test_the_shipped_configs_fly_the_tuned_preset_unchanged_but_for_a_slow_attitude() -> None:
    """Every shipped loop is within the preset's latency; only the X500-class pair (attitude lag
    0.21 / 0.25 s against the preset's 0.15 s) gets its horizontal loop slowed (core/latency.py)."""
    from groundstation.core.latency import with_attitude_lag

    preset = load_controller("adaptive")
    for name in ("bebop2-pair", "px4-pair", "x500-pair", "px4-250-pair"):
        setup = resolve_setup(load_pair_config(name), preset)
        assert setup.loop_latency_s is not None and setup.loop_latency_s <= 0.05, name
        base, s = with_attitude_lag(preset, 0.25) if name == "x500-pair" else (preset, 1.0)
        assert (s < 1.0) == (name == "x500-pair"), name
        fixed = replace(base.delay_compensation, horizon_from_latency=False)
        assert setup.controller == replace(base, delay_compensation=fixed), name


def test_a_fixed_preset_has_no_loop_latency() -> None:
    setup = resolve_setup(load_pair_config("bebop2-pair"), load_controller("pid"))
    assert setup.loop_latency_s is None and setup.controller == setup.preset


def test_a_real_flight_takes_the_links_expected_latency_when_the_config_states_it() -> None:
    """``links.expected_latency_s`` (proposed config field) replaces the simulated link for a real
    flight only; without it, the simulated link is the config's best description of its loop."""
    pair = load_pair_config("bebop2-pair")
    truth = resolve_setup(pair, load_controller("pid")).truth
    mocap = dict(measurement_latency_s=0.01, measurement_rate_hz=120.0, control_rate_hz=30.0)
    simulated_link = loop_latency_s(**mocap, link_latency_s=0.03 + 0.005)
    assert configured_loop_latency_s(pair, truth, simulated=False) == pytest.approx(simulated_link)
    stated = SimpleNamespace(links=SimpleNamespace(expected_latency_s=0.12), control_rate_hz=30.0)
    real = configured_loop_latency_s(stated, truth, simulated=False)  # type: ignore[arg-type]  # a stand-in config
    assert real == pytest.approx(loop_latency_s(**mocap, link_latency_s=0.12))
    simulated = configured_loop_latency_s(stated, truth, simulated=True)  # type: ignore[arg-type]  # a stand-in config
    assert simulated == pytest.approx(simulated_link)


def test_a_latency_too_long_to_compensate_is_one_line_naming_the_controller(tmp_path: Path) -> None:
    pair = load_pair_config(_slow_config(tmp_path, 0.95))
    with pytest.raises(InputError, match=r"controller 'adaptive' with .*loop latency .* too long"):
        resolve_setup(pair, load_controller("adaptive"))
