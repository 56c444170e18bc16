"""The sweep spec: a YAML file describing a study of many simulated flights, and its expansion.

A spec names missions (shipped names, paths, or cases of the random generator of
:mod:`groundstation.mission.generate`), vehicle-pair configs, controller presets (by name, or a
preset with overrides), simulation seeds, and distributions of the flight's parameters (model
error, an added payload mass and its position, the true bar mass and cable length, wind, latency,
noise). :func:`expand` turns it, from the spec's one ``seed``, into the list of :class:`Run` (one
simulated flight each) with a stable :attr:`Run.run_id` (a hash of the run's parameters): the same
spec gives the same runs, ids and values, always. See docs/sweeps.md for the file format.

Draws: sample ``k`` of parameter ``name`` comes from its own random stream
``numpy.random.default_rng([seed, k, crc32(name)])``, so a draw does not depend on which other
parameters, missions, configs or presets the spec lists: every mission, config and preset flies
the same draws (paired comparisons), and adding a parameter leaves the others' draws as they were.
"""

from __future__ import annotations

import hashlib
import json
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from groundstation import schema
from groundstation.core.validation import non_negative, positive, validate_fields
from groundstation.errors import InputError
from groundstation.yamlnodes import locate

# ----------------------------------------------------------------------------------------------
# distributions


@dataclass(frozen=True)
class NormalSpec:
    """A normal distribution, optionally truncated to ``[min, max]`` (redrawn until inside).

    Attributes:
        mean: mean (unit of the parameter).
        std: standard deviation (>= 0).
        min, max: bounds (None: unbounded on that side).
    """

    mean: float = 0.0
    std: float = non_negative(0.0)
    min: float | None = None
    max: float | None = None

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.min is not None and self.max is not None and self.max < self.min:
            raise ValueError(f"max: must be >= min ({self.min:g}), got {self.max:g}")
        if self.min is not None and self.mean + 3.0 * self.std < self.min:
            raise ValueError(f"min: {self.min:g} lies beyond mean + 3 std: nothing would be drawn")
        if self.max is not None and self.mean - 3.0 * self.std > self.max:
            raise ValueError(f"max: {self.max:g} lies beyond mean - 3 std: nothing would be drawn")


@dataclass(frozen=True)
class Distribution:
    """Exactly one of ``uniform: [lo, hi]``, ``normal: {mean, std, min, max}``, ``choice: [..]``."""

    uniform: tuple[float, float] | None = None
    normal: NormalSpec | None = None
    choice: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        given = [k for k in ("uniform", "normal", "choice") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                "uniform: give exactly one of uniform: [lo, hi], normal: {mean, std, min, max}, choice: [...]"
                + (f" (got {', '.join(given)})" if given else "")
            )
        if self.uniform is not None and self.uniform[1] < self.uniform[0]:
            raise ValueError(f"uniform: the upper bound must be >= the lower, got {list(self.uniform)}")
        if self.choice is not None and not self.choice:
            raise ValueError("choice: give at least one value")

    def support(self) -> tuple[float, float]:
        """Smallest and largest value that can be drawn (the normal's bounds, else +-inf)."""
        if self.uniform is not None:
            return self.uniform
        if self.choice is not None:
            return min(self.choice), max(self.choice)
        assert self.normal is not None
        n = self.normal
        return (-math.inf if n.min is None else n.min), (math.inf if n.max is None else n.max)

    def draw(self, rng: np.random.Generator, n: int) -> list[float]:
        """``n`` independent draws."""
        if self.uniform is not None:
            lo, hi = self.uniform
            return [float(x) for x in rng.uniform(lo, hi, size=n)]
        if self.choice is not None:
            return [float(self.choice[int(i)]) for i in rng.integers(0, len(self.choice), size=n)]
        assert self.normal is not None
        spec = self.normal
        lo, hi = self.support()
        out = []
        for _ in range(n):
            x = float(rng.normal(spec.mean, spec.std))
            for _retry in range(1000):
                if lo <= x <= hi:
                    break
                x = float(rng.normal(spec.mean, spec.std))
            out.append(min(max(x, lo), hi))
        return out


Value = float | Distribution
"""A parameter: a constant, or a distribution."""


# ----------------------------------------------------------------------------------------------
# the parameters a sweep can vary


@dataclass(frozen=True)
class ParameterInfo:
    """What one parameter means: its unit, the values it may take, how many values it draws."""

    description: str
    lower: float = -math.inf
    lower_open: bool = False  # True: values must be > lower; False: >= lower
    axes: tuple[str, ...] = ("",)  # column suffixes; one draw each (per-axis parameters)


PARAMETERS: dict[str, ParameterInfo] = {
    "model_error_a": ParameterInfo(
        "scale of the ground station's identified a_i, drawn per axis (x, y, z); replaces the mission's",
        0.0,
        True,
        ("1", "2", "3"),
    ),
    "model_error_b": ParameterInfo(
        "scale of the ground station's identified b_i, drawn per axis (x, y, z); replaces the mission's",
        0.0,
        True,
        ("1", "2", "3"),
    ),
    "payload_mass_kg": ParameterInfo("a point mass on the bar from the start, unknown to the controller [kg]", 0.0),
    "payload_offset_m": ParameterInfo("its position along the bar from the centre, + towards vehicle 0 [m]"),
    "bar_mass_kg": ParameterInfo("true bar mass (the controller keeps the configured one) [kg]", 0.0, True),
    "cable_length_m": ParameterInfo("true cable length (the controller keeps the configured one) [m]", 0.0, True),
    "wind_speed_m_s": ParameterInfo("mean wind speed from the start, horizontal [m/s]", 0.0),
    "wind_direction_deg": ParameterInfo("direction the air moves towards, from +x (east) counter-clockwise [deg]"),
    "gust_std_m_s": ParameterInfo("gust standard deviation about the mean wind [m/s]", 0.0),
    "command_latency_s": ParameterInfo("ground station -> autopilot delay of each setpoint [s]", 0.0),
    "command_jitter_s": ParameterInfo("uniform extra command delay in [0, jitter] [s]", 0.0),
    "mocap_latency_s": ParameterInfo("motion capture latency [s]", 0.0),
    "mocap_pos_noise_m": ParameterInfo("motion capture position noise, std per axis [m]", 0.0),
    "mocap_att_noise_rad": ParameterInfo("motion capture attitude noise, std per axis [rad]", 0.0),
}
"""Every parameter a spec's ``parameters:`` may name (docs/sweeps.md)."""


def parameter_columns(name: str) -> list[str]:
    """The result columns of one parameter (``model_error_a1`` .. ``a3`` for a per-axis one)."""
    return [name + axis for axis in PARAMETERS[name].axes]


@dataclass(frozen=True)
class Parameters:
    """The ``parameters:`` section: each a constant or a distribution (:data:`PARAMETERS`)."""

    model_error_a: Value | None = None
    model_error_b: Value | None = None
    payload_mass_kg: Value | None = None
    payload_offset_m: Value | None = None
    bar_mass_kg: Value | None = None
    cable_length_m: Value | None = None
    wind_speed_m_s: Value | None = None
    wind_direction_deg: Value | None = None
    gust_std_m_s: Value | None = None
    command_latency_s: Value | None = None
    command_jitter_s: Value | None = None
    mocap_latency_s: Value | None = None
    mocap_pos_noise_m: Value | None = None
    mocap_att_noise_rad: Value | None = None

    def __post_init__(self) -> None:
        for name, info in PARAMETERS.items():
            value = getattr(self, name)
            if value is None:
                continue
            lo, _hi = value.support() if isinstance(value, Distribution) else (value, value)
            bad = lo <= info.lower if info.lower_open else lo < info.lower
            if bad:
                sign = ">" if info.lower_open else ">="
                what = "every value that can be drawn" if isinstance(value, Distribution) else "the value"
                raise ValueError(
                    f"{name}: {what} must be {sign} {info.lower:g} ({info.description}); "
                    f"lowest possible {lo:g}" + (" (bound a normal with min:)" if math.isinf(lo) else "")
                )

    def given(self) -> list[tuple[str, Value]]:
        """The parameters the spec sets, in :data:`PARAMETERS` order."""
        return [(name, getattr(self, name)) for name in PARAMETERS if getattr(self, name) is not None]


# ----------------------------------------------------------------------------------------------
# the spec file


@dataclass(frozen=True)
class GeneratedMissions:
    """Missions of the random generator: ``{generated: COUNT, first_seed: S}`` (seeds S .. S+COUNT-1).

    Each case is drawn by :func:`groundstation.mission.generate.generate_case` from its seed and
    scaled to each config (its mocap latency and noise become the run's parameters unless the spec
    sets them).
    """

    generated: int = positive()
    first_seed: int = non_negative(0)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class PresetVariant:
    """A preset of configs/controllers.yaml with some of its fields replaced.

    Attributes:
        name: the label of this variant in the results (a column value).
        preset: the preset it starts from.
        overrides: preset fields -> values (a mapping for a nested section such as ``pid``).
    """

    name: str
    preset: str
    overrides: Any = None


@dataclass(frozen=True)
class SweepSpec:
    """A sweep spec file (docs/sweeps.md).

    Attributes:
        name: for people (default the file stem).
        description: free text.
        seed: the study seed: every draw and every derived simulation seed comes from it.
        samples: draws of the parameters (each flown on every mission, config, preset and seed).
        missions: shipped names (``paper/task2``), paths (relative to the spec file), or
            ``{generated: N, first_seed: S}``.
        configs: vehicle-pair configs (names or paths).
        presets: controller presets by name, or ``{name, preset, overrides}``.
        seeds: simulation seeds each draw is flown with; None: one seed per draw, derived from
            ``seed``.
        parameters: the varied parameters.
    """

    missions: tuple[str | GeneratedMissions, ...]
    name: str = ""
    description: str = ""
    seed: int = non_negative(0)
    samples: int = positive(1)
    configs: tuple[str, ...] = ("bebop2-pair",)
    presets: tuple[str | PresetVariant, ...] = ("adaptive",)
    seeds: tuple[int, ...] | None = None
    parameters: Parameters = field(default_factory=Parameters)

    def __post_init__(self) -> None:
        validate_fields(self)
        if not self.missions:
            raise ValueError("missions: give at least one mission")
        if not self.configs:
            raise ValueError("configs: give at least one config")
        if not self.presets:
            raise ValueError("presets: give at least one preset")
        if self.seeds is not None:
            if not self.seeds:
                raise ValueError("seeds: give at least one seed, or leave seeds out")
            if any(s < 0 for s in self.seeds):
                raise ValueError("seeds: seeds must be >= 0")
            if len(set(self.seeds)) != len(self.seeds):
                raise ValueError("seeds: a seed is listed twice")
        labels = [p if isinstance(p, str) else p.name for p in self.presets]
        for label in labels:
            if labels.count(label) > 1:
                raise ValueError(f"presets: {label!r} is listed twice")


# ----------------------------------------------------------------------------------------------
# runs


@dataclass(frozen=True)
class Run:
    """One simulated flight of a sweep (plain data: picklable, sent to the workers).

    Attributes:
        index: position in the sweep's expansion (the order of the result table).
        run_id: hash of the run's parameters (12 hex digits), stable across machines.
        mission: the mission as the spec names it (a shipped name, a path, or ``generated/SEED``).
        config: the vehicle-pair config (name or path).
        preset: the label of the controller (the preset's name, or a variant's ``name``).
        controller: the preset of configs/controllers.yaml it is built from.
        overrides: the preset fields replaced (plain data; empty for a plain preset).
        seed: the simulation seed (every noise source of the flight).
        sample: which draw of the parameters.
        parameters: result column -> drawn value (per-axis parameters have one column per axis).
        mission_file: the mission file to load (None for a generated mission).
        mission_seed: the generator's seed (generated missions).
        features: the generated case's features (``feature_*`` columns of the results).
        mission_text: a generated mission's file text (then ``mission_file`` names its source in
            messages); None: the worker loads ``mission_file``, or draws the case again.
    """

    index: int
    run_id: str
    mission: str
    config: str
    preset: str
    controller: str
    overrides: Mapping[str, Any]
    seed: int
    sample: int
    parameters: Mapping[str, float]
    mission_file: str | None = None
    mission_seed: int | None = None
    features: Mapping[str, float] = field(default_factory=dict)
    mission_text: str | None = field(default=None, repr=False)


def run_id_of(
    mission: str,
    config: str,
    preset: str,
    controller: str,
    overrides: Mapping[str, Any],
    seed: int,
    parameters: Mapping[str, float],
) -> str:
    """The run's id: the first 12 hex digits of the SHA-256 of its parameters as canonical JSON."""
    text = json.dumps(
        {
            "mission": mission,
            "config": config,
            "preset": preset,
            "controller": controller,
            "overrides": overrides,
            "seed": seed,
            "parameters": dict(parameters),
        },
        sort_keys=True,
        separators=(",", ":"),
        default=str,
    )
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def make_run(
    index: int,
    *,
    mission: str,
    config: str = "bebop2-pair",
    preset: str = "adaptive",
    controller: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    seed: int = 0,
    sample: int = 0,
    parameters: Mapping[str, float] | None = None,
    mission_file: str | None = None,
    mission_seed: int | None = None,
    features: Mapping[str, float] | None = None,
    mission_text: str | None = None,
) -> Run:
    """A :class:`Run` with its id (for studies built in code, e.g. bench/tune_pid.py).

    ``mission_file`` defaults to ``mission`` (a shipped name or a path) unless ``mission_seed``
    makes it a generated mission.
    """
    controller = controller or preset
    ov = dict(overrides or {})
    params = dict(parameters or {})
    if mission_file is None and mission_seed is None:
        mission_file = mission
    return Run(
        index=index,
        run_id=run_id_of(mission, config, preset, controller, ov, seed, params),
        mission=mission,
        config=config,
        preset=preset,
        controller=controller,
        overrides=ov,
        seed=seed,
        sample=sample,
        parameters=params,
        mission_file=mission_file,
        mission_seed=mission_seed,
        features=dict(features or {}),
        mission_text=mission_text,
    )


def generated_fields(case: Any) -> dict[str, Any]:
    """What a run of a generated case (:class:`~groundstation.mission.generate.GeneratedCase`)
    carries: its mission text and source, its measurement variations as parameters, its features."""
    mocap = case.pair.simulation.mocap
    return {
        "mission_text": case.yaml_text,
        "mission_file": case.mission.source,
        "mission_seed": case.seed,
        "parameters": {
            "mocap_latency_s": mocap.latency_s,
            "mocap_pos_noise_m": mocap.pos_noise_m,
            "mocap_att_noise_rad": mocap.att_noise_rad,
        },
        "features": {k: float(v) for k, v in case.features.items()},
    }


def _rounded(x: float) -> float:
    """A draw as a spec file would state it: 6 significant digits."""
    return float(f"{x:.6g}")


def draw_parameters(spec: SweepSpec, sample: int) -> dict[str, float]:
    """Sample ``sample`` of every parameter (module docstring), column -> value."""
    out: dict[str, float] = {}
    for name, value in spec.parameters.given():
        cols = parameter_columns(name)
        if isinstance(value, Distribution):
            rng = np.random.default_rng([spec.seed, sample, zlib.crc32(name.encode())])
            draws = value.draw(rng, len(cols))
        else:
            draws = [float(value)] * len(cols)
        out.update({c: _rounded(v) for c, v in zip(cols, draws, strict=True)})
    return out


def simulation_seed(spec_seed: int, sample: int) -> int:
    """The simulation seed of draw ``sample`` when the spec lists no ``seeds`` (31 bits)."""
    state = np.random.SeedSequence([spec_seed, sample, 0x5EED]).generate_state(1)
    return int(state[0]) & 0x7FFFFFFF


# ----------------------------------------------------------------------------------------------
# loading and expanding


@dataclass(frozen=True)
class LoadedSpec:
    """A validated spec with where it came from (for messages and mission paths)."""

    spec: SweepSpec
    source: str
    root: Any = field(default=None, compare=False, repr=False)

    @property
    def name(self) -> str:
        return self.spec.name or Path(self.source).stem

    def line_of(self, *path: str | int) -> int | None:
        return locate(self.root, *path) if self.root is not None else None


def load_spec(path: str | Path) -> LoadedSpec:
    """Read and validate a spec file; every mission, config and preset it names is loaded once.

    Raises:
        InputError: one line ``spec.yaml:LINE: key: what is wrong`` (a mission's or config's own
            error is prefixed with the spec's place that names it).
    """
    source = str(path)
    root = schema.load_yaml_file(path)
    spec = schema.build(SweepSpec, root, source)
    loaded = LoadedSpec(spec, source, root)
    validate_references(loaded)
    return loaded


def _beside_spec(loaded: LoadedSpec, name: str) -> str:
    """A mission or config as named: a file beside the spec when there is one (a relative path),
    else a shipped name or a path as given."""
    if name.endswith((".yaml", ".yml")) and not Path(name).is_absolute():
        beside = Path(loaded.source).parent / name
        if beside.is_file():
            return str(beside)
    return name


def validate_references(loaded: LoadedSpec) -> None:
    """Load every mission, config and preset the spec names; a bad one is an error at its line."""
    from groundstation import resources
    from groundstation.config import load_controller_presets, load_pair_config
    from groundstation.mission import load_mission

    spec, source = loaded.spec, loaded.source
    for i, m in enumerate(spec.missions):
        if isinstance(m, str):
            try:
                load_mission(resources.mission_file(_beside_spec(loaded, m)))
            except InputError as exc:
                raise InputError(f"missions[{i}]: {m!r}: {exc}", source, loaded.line_of("missions", i)) from None
    for i, c in enumerate(spec.configs):
        try:
            load_pair_config(_beside_spec(loaded, c))
        except InputError as exc:
            raise InputError(f"configs[{i}]: {c!r}: {exc}", source, loaded.line_of("configs", i)) from None
    presets, _default = load_controller_presets()
    for i, p in enumerate(spec.presets):
        base = p if isinstance(p, str) else p.preset
        where = ("presets", i) if isinstance(p, str) else ("presets", i, "preset")
        if base not in presets:
            raise InputError(
                f"presets[{i}]: {base!r} is not a preset of configs/controllers.yaml; choose one of "
                f"{', '.join(sorted(presets))}",
                source,
                loaded.line_of(*where),
            )
        if isinstance(p, PresetVariant) and p.overrides is not None:
            if not isinstance(p.overrides, dict):
                raise InputError(
                    f"presets[{i}].overrides: expected a mapping of preset fields", source, loaded.line_of(*where)
                )
            try:
                apply_overrides(presets[base], p.overrides)
            except (InputError, ValueError) as exc:
                msg = exc.message if isinstance(exc, InputError) else str(exc)
                raise InputError(
                    f"presets[{i}].overrides: {msg}", source, loaded.line_of("presets", i, "overrides")
                ) from None


def apply_overrides(preset: Any, overrides: Mapping[str, Any]) -> Any:
    """``preset`` (a ``ControllerParams``) with ``overrides`` merged in and validated as a preset
    file's entry would be (a mapping merges into a nested section such as ``pid``).

    Raises:
        InputError: an unknown field, a wrong type or a violated constraint (no line: plain data).
    """
    from groundstation.config import plain_data
    from groundstation.core.params import ControllerParams

    if not overrides:
        return preset
    data = _merged(plain_data(preset), plain_data(dict(overrides)))
    return schema.build(ControllerParams, data, None, "overrides")


def _merged(base: Any, over: Any) -> Any:
    if isinstance(base, dict) and isinstance(over, dict):
        out = dict(base)
        for k, v in over.items():
            out[k] = _merged(base[k], v) if k in base else v
        return out
    return over


def expand(loaded: LoadedSpec) -> list[Run]:
    """Every run of the spec, in a fixed order: mission, config, draw, seed, preset.

    Raises:
        InputError: a generated mission cannot be drawn for a config (at the mission's line), or
            two runs would be the same flight.
    """
    from groundstation.config import load_pair_config

    spec, source = loaded.spec, loaded.source
    draws = [draw_parameters(spec, k) for k in range(spec.samples)]
    presets = [(p, p, {}) if isinstance(p, str) else (p.name, p.preset, dict(p.overrides or {})) for p in spec.presets]
    runs: list[Run] = []
    for i, m in enumerate(spec.missions):
        for config in spec.configs:
            cases: list[tuple[str, dict[str, Any]]] = []
            if isinstance(m, str):
                cases.append((m, {"mission_file": _beside_spec(loaded, m), "parameters": {}}))
            else:
                from groundstation.mission.generate import GenerationError, generate_case

                pair = load_pair_config(_beside_spec(loaded, config))
                for seed in range(m.first_seed, m.first_seed + m.generated):
                    try:
                        case = generate_case(seed, pair)
                    except GenerationError as exc:
                        raise InputError(f"missions[{i}]: {exc}", source, loaded.line_of("missions", i)) from None
                    cases.append((f"generated/{seed}", generated_fields(case)))
            for mission, fields in cases:
                mission_seed = fields.get("mission_seed")
                for k, drawn in enumerate(draws):
                    seeds = spec.seeds if spec.seeds is not None else (simulation_seed(spec.seed, k),)
                    if mission_seed is not None and spec.seeds is None and spec.samples == 1:
                        seeds = (mission_seed,)  # as bench/generalize.py flies a case
                    for seed in seeds:
                        for label, base, overrides in presets:
                            runs.append(
                                make_run(
                                    len(runs),
                                    mission=mission,
                                    config=_beside_spec(loaded, config),
                                    preset=label,
                                    controller=base,
                                    overrides=overrides,
                                    seed=int(seed),
                                    sample=k,
                                    **(fields | {"parameters": fields["parameters"] | drawn}),
                                )
                            )
    check_unique(runs, source)
    return runs


def check_unique(runs: Sequence[Run], source: str | None = None) -> None:
    """Two runs with the same id are the same flight listed twice: refuse."""
    seen: dict[str, Run] = {}
    for r in runs:
        if r.run_id in seen:
            first = seen[r.run_id]
            raise InputError(
                f"runs {first.index} and {r.index} are the same flight ({r.mission}, {r.config}, {r.preset}, "
                f"seed {r.seed}): list each mission, config and seed once, or vary a parameter",
                source,
            )
        seen[r.run_id] = r


__all__ = [
    "PARAMETERS",
    "Distribution",
    "GeneratedMissions",
    "LoadedSpec",
    "NormalSpec",
    "Parameters",
    "PresetVariant",
    "Run",
    "SweepSpec",
    "apply_overrides",
    "check_unique",
    "draw_parameters",
    "expand",
    "generated_fields",
    "load_spec",
    "make_run",
    "parameter_columns",
    "run_id_of",
    "simulation_seed",
]
