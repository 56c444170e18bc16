"""The mission generator of the generalization benchmark (groundstation/mission/generate.py).

No flights here: the generator is deterministic per seed, every mission it returns is a valid
mission file that passes ``check_mission`` with the pair config it was scaled to, its features
say what it has, and over a modest number of seeds the whole mission language appears. The
benchmark's statistics (bench/generalize.py) are checked on made-up flights.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import sys
from collections import Counter
from functools import cache
from pathlib import Path
from typing import Any

import pytest
import yaml

from groundstation.config import PairConfig, load_pair_config
from groundstation.core.params import ControllerParams
from groundstation.mission import check_mission, load_mission
from groundstation.mission.generate import (
    PITCH_MODES,
    SEGMENT_KINDS,
    YAW_MODES,
    GeneratedCase,
    GenerationError,
    GeneratorRanges,
    generate_case,
    mission_from_text,
)
from groundstation.setup import resolve_setup

COVERAGE_SEEDS = range(1000, 1030)
"""Seeds over which every segment type and angle mode must appear (held-out numbering)."""


@cache
def _pair(name: str) -> PairConfig:
    return load_pair_config(name)


@cache
def _case(seed: int, config: str = "bebop2-pair") -> GeneratedCase:
    return generate_case(seed, _pair(config))


def _doc(case: GeneratedCase) -> dict[str, Any]:
    doc = yaml.safe_load(case.yaml_text)
    assert isinstance(doc, dict)
    return doc


def test_the_same_seed_gives_the_same_case() -> None:
    pair = _pair("bebop2-pair")
    a, b = generate_case(7, pair), generate_case(7, pair)
    assert a.yaml_text == b.yaml_text
    assert a.features == b.features
    assert a.pair == b.pair
    assert a.attempts == b.attempts
    other = generate_case(8, pair)
    assert other.yaml_text != a.yaml_text


@pytest.mark.parametrize("config", ["bebop2-pair", "px4-pair"])
@pytest.mark.parametrize("seed", [0, 1, 1000])
def test_every_case_is_a_valid_file_that_passes_the_checks(config: str, seed: int, tmp_path: Path) -> None:
    case = _case(seed, config)
    path = tmp_path / f"{case.mission.name}.yaml"
    path.write_text(case.yaml_text, encoding="utf-8")
    mission = load_mission(path)  # the file loader, as `groundstation check` reads it
    assert mission.duration_s == pytest.approx(case.mission.duration_s)
    setup = resolve_setup(case.pair, ControllerParams(), mission)
    errors = [f for f in check_mission(mission, setup.limits) if f.severity == "error"]
    assert errors == []
    # the limits are the config's: the geometry comes from the mission's payload overrides
    doc = _doc(case)
    assert setup.geometry.bar_length_m == doc["payload"]["bar_length_m"]
    assert setup.geometry.cable_length_m == doc["payload"]["cable_length_m"]


def test_features_are_recorded_and_agree_with_the_file() -> None:
    for seed in (0, 1, 2, 3):
        case = _case(seed)
        f = case.features
        for name in (
            *(f"seg_{k}" for k in SEGMENT_KINDS),
            *(f"yaw_{m}" for m in YAW_MODES),
            *(f"pitch_{m}" for m in PITCH_MODES),
            "mass_ratio",
            "off_centre",
            "flight_masses",
            "wind_m_s",
            "model_error",
            "mocap_latency_s",
            "peak_payload_acc_m_s2",
        ):
            assert name in f, name
        doc = _doc(case)
        middle = {s["type"] for s in doc["segments"][1:-2]}  # between the start hold and the final goto/hold
        assert {k for k in SEGMENT_KINDS if f[f"seg_{k}"]} == middle
        assert 0.5 <= f["cable_length_m"] <= 1.3
        assert 0.8 <= f["bar_length_m"] <= 2.0
        assert 0.1 - 0.01 <= f["mass_ratio"] <= 0.6 + 0.01
        events = doc.get("events", [])
        assert f["flight_masses"] == float(any(e["type"] == "add_mass" for e in events))
        scenario = doc.get("scenario", {})
        assert f["start_masses"] == float(bool(scenario.get("extra_masses")))
        assert f["model_error_any"] == float("model_error" in scenario)
        if "model_error" in scenario:
            scales = scenario["model_error"]["a_scale"] + scenario["model_error"]["b_scale"]
            assert all(0.6 - 1e-9 <= s <= 1.4 + 1e-9 for s in scales)
        assert f["mocap_latency_s"] == case.pair.simulation.mocap.latency_s


def test_measurement_variations_change_only_the_mocap_model() -> None:
    pair = _pair("bebop2-pair")
    latencies = set()
    for seed in range(6):
        case = _case(seed)
        assert dataclasses.replace(case.pair, simulation=pair.simulation) == pair
        assert case.pair.simulation.physics == pair.simulation.physics
        assert case.pair.simulation.command_latency_s == pair.simulation.command_latency_s
        latencies.add(case.pair.simulation.mocap.latency_s)
        assert 0.005 <= case.pair.simulation.mocap.latency_s <= 0.04
    assert len(latencies) > 1  # some cases vary it


def test_every_segment_type_and_angle_mode_appears_over_modest_seeds() -> None:
    seen: Counter[str] = Counter()
    for seed in COVERAGE_SEEDS:
        case = _case(seed)
        for name, value in case.features.items():
            if value == 1.0:
                seen[name] += 1
        for seg in _doc(case)["segments"]:  # the file itself, not only the features
            seen[f"file_{seg['type']}"] += 1
            for angle in ("yaw", "pitch"):
                if isinstance(seg.get(angle), dict):
                    seen[f"file_{angle}_{seg[angle]['mode']}"] += 1
    for kind in SEGMENT_KINDS:
        assert seen[f"seg_{kind}"] > 0 and seen[f"file_{kind}"] > 0, kind
    for mode in YAW_MODES:
        assert seen[f"yaw_{mode}"] > 0 and seen[f"file_yaw_{mode}"] > 0, mode
    for mode in PITCH_MODES:
        assert seen[f"pitch_{mode}"] > 0, mode
    for name in ("pass_through", "full_turn", "curve_ramped", "curve_abrupt", "transition"):
        assert seen[name] > 0, name
    for name in ("start_masses", "flight_masses", "off_centre", "wind", "model_error_any"):
        assert 0 < seen[name] < len(COVERAGE_SEEDS), name  # some cases have it, some do not


def test_abrupt_curves_are_joined_without_a_kick() -> None:
    """A generated curve that starts or stops at full speed is reached and left by transitions,
    or a goto, that carry its motion: over the coverage seeds check warns of no velocity step.
    (A hold right after such a curve would still be one: the mission asks to stop dead.)"""
    abrupt = 0
    for seed in COVERAGE_SEEDS:
        case = _case(seed)
        abrupt += int(case.features["curve_abrupt"])
        kicks = [w for w in case.warnings if "velocity jumps" in w]
        assert not kicks, (seed, kicks)
    assert abrupt >= 3  # the seeds do exercise it


def test_the_x500_pair_flies_larger_and_faster() -> None:
    small = [_case(s, "bebop2-pair") for s in (1000, 1001, 1002, 1003)]
    large = [_case(s, "x500-pair") for s in (1000, 1001, 1002, 1003)]

    def mean(cases: list[GeneratedCase], key: str) -> float:
        return sum(c.features[key] for c in cases) / len(cases)

    assert mean(large, "peak_payload_acc_m_s2") > 1.4 * mean(small, "peak_payload_acc_m_s2")
    x500 = _pair("x500-pair")
    for case in large:  # and within that pair's own limits
        setup = resolve_setup(case.pair, ControllerParams(), case.mission)
        assert setup.limits.max_acc_m_s2 == x500.limits.max_acc_m_s2
        assert not [f for f in check_mission(case.mission, setup.limits) if f.severity == "error"]
        assert case.features["bar_length_m"] >= 2 * 0.35 + 0.3  # two X500 collision radii apart


def test_impossible_ranges_end_in_one_clear_error() -> None:
    ranges = GeneratorRanges(mass_ratio=(5.0, 6.0), max_attempts=5)  # no vehicle lifts 5x its mass
    with pytest.raises(GenerationError, match=r"seed 3, .*no feasible mission in 5 attempts.*thrust"):
        generate_case(3, _pair("bebop2-pair"), ranges=ranges)


def test_mission_from_text_reports_the_place() -> None:
    from groundstation.errors import InputError

    with pytest.raises(InputError, match=r"gen\.yaml:3: segments\[0\]\.duration_s"):
        mission_from_text("name: x\nsegments:\n  - {type: hold, duration_s: -1, position_m: [0, 0, 1]}\n", "gen.yaml")


# ----------------------------------------------------------------------------------------------
# the benchmark's statistics, on made-up flights


@cache
def _bench() -> Any:
    path = Path(__file__).resolve().parent.parent / "bench" / "generalize.py"
    spec = importlib.util.spec_from_file_location("bench_generalize", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _flight(preset: str, rms: float, crashed: bool = False) -> dict[str, Any]:
    return {
        "preset": preset,
        "crashed": crashed,
        "crash_reason": "left_room" if crashed else None,
        "covered": 1.0,
        "rms": rms,
        "p95": 2 * rms,
        "max": 3 * rms,
        "yaw_rms": 100 * rms,
        "yaw_max": 200 * rms,
        "pitch_rms": 10 * rms,
        "pitch_max": 20 * rms,
    }


def _made_up_cases() -> list[dict[str, Any]]:
    cases = []
    for seed in range(10):
        windy = seed % 2 == 1
        rms = 0.04 if windy else 0.01
        cases.append(
            {
                "config": "c",
                "seed": seed,
                "features": {"wind": float(windy), "duration_s": 30.0 + seed},
                "flights": [
                    _flight("adaptive", rms),
                    _flight("pid", 9.9, crashed=True) if seed == 9 else _flight("pid", 5 * rms),
                ],
            }
        )
    return cases


def test_bench_summary_and_targets() -> None:
    bench = _bench()
    cases = _made_up_cases()
    summary = bench.summarize(cases, ["c"], ["adaptive", "pid"])
    a, p = summary["c/adaptive"], summary["c/pid"]
    assert (a["n"], a["crashes"], p["crashes"]) == (10, 0, 1)
    assert a["rms_m"]["p50"] == pytest.approx(0.025)
    assert a["rms_m"]["max"] == pytest.approx(0.04)
    assert a["max_m"]["max"] == pytest.approx(0.12)
    assert p["rms_m"]["max"] == pytest.approx(0.2)  # the crashed flight (9.9 m) is left out ...
    assert p["crash_reasons"] == ["left_room"]  # ... and counted
    targets = bench.check_targets(summary, ["c"], "adaptive")["c"]
    assert targets["crashes"]["met"]
    assert targets["rms_p50_m"]["met"]  # 0.025 <= 0.03
    assert targets["rms_p95_m"]["met"]  # 0.04 <= 0.06
    assert not targets["yaw_rms_p95_deg"]["met"]  # 4 deg > 3 deg
    assert targets["pid_p95_ratio"]["met"]


def test_bench_feature_effects_find_the_worst_feature() -> None:
    effects = _bench().feature_effects(_made_up_cases(), "adaptive")
    assert effects[0]["feature"] == "wind"
    assert effects[0]["ratio"] == pytest.approx(4.0)
    assert effects[0]["with_n"] == 5 and effects[0]["without_n"] == 5
    numeric = [e for e in effects if e["feature"].startswith("duration_s >")]
    assert numeric and math.isfinite(numeric[0]["ratio"])
