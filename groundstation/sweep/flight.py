"""One run of a sweep, flown in a worker (a pool process, a Ray worker, or the caller itself).

:func:`fly_run` builds the flight exactly as ``groundstation sim`` does
(:func:`groundstation.setup.resolve_setup`, :func:`groundstation.sim.runner.run_simulation`,
:func:`groundstation.sim.metrics.flight_summary`) with the run's parameters applied where the
project keeps each of them: the scenario (``model_error``, ``truth``, ``wind``, ``extra_masses``,
:mod:`groundstation.mission.events`) and the config's simulated measurement and link
(``simulation.mocap``, ``simulation.command_latency_s``). It returns the run's result row (plain
data). It never raises: a refused setup or a failing flight is a row with its error.

Determinism: the flight is seeded with :attr:`Run.seed` only, so a row depends on the run alone,
not on the process, the order or the backend (``wall_s`` and ``cpu_s`` excepted).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from functools import lru_cache
from typing import Any

from groundstation.sweep.spec import Run, apply_overrides

STATUS_OK = "ok"
STATUS_CRASHED = "crashed"
STATUS_REFUSED = "refused"
STATUS_ERROR = "error"
STATUS_DIED = "died"
"""Row statuses: flown to the end; crashed (physically, or far from the plan); the setup was
refused (the run's parameters make an invalid flight); an exception in the flight; the worker
process died (killed, out of memory) while flying it."""


@lru_cache(maxsize=16)
def _pair(config: str) -> Any:
    from groundstation.config import load_pair_config

    return load_pair_config(config)


@lru_cache(maxsize=64)
def _mission(mission_file: str) -> Any:
    from groundstation import resources
    from groundstation.mission import load_mission

    return load_mission(resources.mission_file(mission_file))


@lru_cache(maxsize=64)
def _generated(seed: int, config: str) -> Any:
    from groundstation.mission.generate import generate_case

    return generate_case(seed, _pair(config))


@lru_cache(maxsize=4)
def _presets() -> dict[str, Any]:
    from groundstation.config import load_controller_presets

    return load_controller_presets()[0]


def _with_measurement(pair: Any, p: dict[str, float]) -> Any:
    """The config with the run's simulated mocap and command link."""
    sim = pair.simulation
    mocap_fields = {
        f: p[k]
        for k, f in (
            ("mocap_latency_s", "latency_s"),
            ("mocap_pos_noise_m", "pos_noise_m"),
            ("mocap_att_noise_rad", "att_noise_rad"),
        )
        if k in p
    }
    link = {k: p[k] for k in ("command_latency_s", "command_jitter_s") if k in p}
    if not mocap_fields and not link:
        return pair
    mocap = dataclasses.replace(sim.mocap, **mocap_fields) if mocap_fields else sim.mocap
    return dataclasses.replace(pair, simulation=dataclasses.replace(sim, mocap=mocap, **link))


SCENARIO_KEYS = (
    "model_error_a",
    "model_error_b",
    "payload_mass_kg",
    "payload_offset_m",
    "bar_mass_kg",
    "cable_length_m",
    "wind_speed_m_s",
    "wind_direction_deg",
    "gust_std_m_s",
)


def _scenario(base: Any, p: dict[str, float]) -> Any:
    """The mission's scenario with the run's parameters in it, or None when it sets none."""
    from groundstation.mission.events import ModelError, PayloadTruth, PointMass, Scenario, Wind

    if not any(k == name or k.startswith(name) for k in p for name in SCENARIO_KEYS):
        return None
    sc = base if base is not None else Scenario(name="sweep")
    changes: dict[str, Any] = {}
    if any(k.startswith(("model_error_a", "model_error_b")) for k in p):
        old = sc.model_error or ModelError()
        a = tuple(p.get(f"model_error_a{i + 1}", old.a_scale[i]) for i in range(3))
        b = tuple(p.get(f"model_error_b{i + 1}", old.b_scale[i]) for i in range(3))
        changes["model_error"] = ModelError(a_scale=(a[0], a[1], a[2]), b_scale=(b[0], b[1], b[2]))
    if "payload_mass_kg" in p and p["payload_mass_kg"] > 0.0:
        mass = PointMass(offset_m=p.get("payload_offset_m", 0.0), mass_kg=p["payload_mass_kg"])
        changes["extra_masses"] = sc.extra_masses + (mass,)
    truth = {k: p[k] for k in ("bar_mass_kg", "cable_length_m") if k in p}
    if truth:
        changes["truth"] = dataclasses.replace(sc.truth or PayloadTruth(), **truth)
    if any(k in p for k in ("wind_speed_m_s", "wind_direction_deg", "gust_std_m_s")):
        old_wind = sc.wind or Wind()
        velocity = old_wind.velocity_m_s
        if "wind_speed_m_s" in p or "wind_direction_deg" in p:
            speed = p.get("wind_speed_m_s", math.hypot(velocity[0], velocity[1]))
            heading = math.radians(p.get("wind_direction_deg", math.degrees(math.atan2(velocity[1], velocity[0]))))
            velocity = (speed * math.cos(heading), speed * math.sin(heading), velocity[2])
        changes["wind"] = Wind(velocity_m_s=velocity, gust_std_m_s=p.get("gust_std_m_s", old_wind.gust_std_m_s))
    return dataclasses.replace(sc, **changes)


def build_setup(run: Run) -> Any:
    """The run's :class:`~groundstation.setup.FlightSetup`.

    Raises:
        InputError, ValueError: the run's parameters make a flight the project refuses.
    """
    from groundstation.errors import InputError
    from groundstation.setup import resolve_setup

    p = dict(run.parameters)
    if run.mission_text is not None:
        from groundstation.mission.generate_curves import mission_from_text

        mission, pair = mission_from_text(run.mission_text, run.mission_file or run.mission), _pair(run.config)
    elif run.mission_seed is not None:
        case = _generated(run.mission_seed, run.config)
        mission, pair = case.mission, case.pair
    else:
        if run.mission_file is None:
            raise InputError(f"run {run.run_id}: no mission file")
        mission, pair = _mission(run.mission_file), _pair(run.config)
    presets = _presets()
    if run.controller not in presets:
        raise InputError(f"controller {run.controller!r} is not a preset")
    controller = apply_overrides(presets[run.controller], run.overrides)
    if run.preset != controller.name:
        controller = dataclasses.replace(controller, name=run.preset)
    pair = _with_measurement(pair, p)
    return resolve_setup(pair, controller, mission, scenario=_scenario(mission.scenario, p))


def _finite(x: Any) -> float | None:
    """A metric as a row value: a float, or None when it is not a finite number (not measured)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def run_columns(run: Run) -> dict[str, Any]:
    """The columns that say what the run was (the same before and after it flew)."""
    return {
        "index": run.index,
        "run_id": run.run_id,
        "mission": run.mission,
        "config": run.config,
        "preset": run.preset,
        "controller": run.controller,
        "overrides": json.dumps(run.overrides, sort_keys=True, separators=(",", ":")) if run.overrides else "",
        "seed": run.seed,
        "sample": run.sample,
        **{k: float(v) for k, v in run.parameters.items()},
        **{f"feature_{k}": float(v) for k, v in run.features.items()},
    }


def failed_row(run: Run, status: str, error: str) -> dict[str, Any]:
    """The row of a run that did not fly to a result."""
    return run_columns(run) | {"status": status, "error": error}


def fly_run(run: Run) -> dict[str, Any]:
    """Fly one run; its row (never raises for a bad flight: the error is in the row)."""
    from groundstation.errors import InputError
    from groundstation.sim.metrics import flight_summary
    from groundstation.sim.runner import run_simulation

    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        setup = build_setup(run)
    except (InputError, ValueError) as exc:
        return failed_row(run, STATUS_REFUSED, " ".join(str(exc).split()))
    try:
        metrics = run_simulation(setup, seed=run.seed, keep_series=False).metrics  # the metrics' columns only
        s = flight_summary(metrics)
    except Exception as exc:  # a failing flight is a finding of the study: record it, go on
        return failed_row(run, STATUS_ERROR, f"{type(exc).__name__}: {' '.join(str(exc).split())}")
    return run_columns(run) | {
        "status": STATUS_CRASHED if s["crashed"] else STATUS_OK,
        "error": None,
        "crashed": bool(s["crashed"]),
        "crash_reason": s["crash_reason"],
        "covered": _finite(s["covered"]),
        "payload_rms_m": _finite(s["rms"]),
        "payload_p95_m": _finite(s["p95"]),
        "payload_max_m": _finite(s["max"]),
        "yaw_rms_deg": _finite(s["yaw_rms"]),
        "yaw_max_deg": _finite(s["yaw_max"]),
        "pitch_rms_deg": _finite(s["pitch_rms"]),
        "pitch_max_deg": _finite(s["pitch_max"]),
        "tilt_at_limit": _finite(s["tilt_at_limit"]),
        "sim_time_s": _finite(metrics.get("sim_time_s")),
        "wall_s": round(time.perf_counter() - wall0, 3),
        "cpu_s": round(time.process_time() - cpu0, 3),
    }
