"""The identified model as a config fragment: written by ``identify``, loaded by sim, check and fly.

A fragment (YAML) holds, per vehicle of the pair, in the order of the pair config::

    # identified by groundstation identify from logs/excitation-1 on 2025-01-01 ...
    vehicles:
      - model: {identified_a: [0.389, 0.392, 0.281], identified_b: [0.184, 0.176, 0.948]}
        identified_with: {autopilot: climb_rate, max_tilt_deg: 15.0, max_climb_rate_m_s: 1.0, load_kg: 0.0775}
      - model: {identified_a: [0.388, 0.394, null], identified_b: [0.188, 0.182, null]}

* ``null``: the axis was not identified (not excited): the pair config's value stays.
* ``identified_with`` (optional): the limits that normalized the commands of the flight. The
  model is in normalized command units (``u = 1`` is the tilt limit, the climb-rate limit), so a
  pair config with other limits gets ``a``, ``b`` rescaled (``a_x`` by ``max_tilt_deg`` of the
  flight over the config's, ``a_z`` by the climb-rate limits); another autopilot kind is refused
  (its ``u_z`` means something else). Its ``load_kg`` (optional, default 0) is what the vehicle
  carried beyond its own mass, half the flight's bar: it becomes the vehicle's
  ``identified_load_kg``, against which the controller converts ``b1``, ``b2`` to the load it
  flies with (``scaling.drag_for_load``).

:func:`apply_identified_model` puts a fragment into a :class:`~groundstation.config.PairConfig`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

from yaml.nodes import Node

from groundstation import schema
from groundstation.config import PairConfig, VehicleConfig
from groundstation.core.types import AutopilotKind
from groundstation.core.validation import choice, non_negative, positive, validate_fields
from groundstation.errors import InputError
from groundstation.identify.identification import Identification


def _check_entries(name: str, values: tuple[float | None, ...], *, strict: bool) -> None:
    if len(values) != 3:
        raise ValueError(f"{name}: need 3 entries (x, y, z; null: keep the config's), got {len(values)}")
    for k, v in enumerate(values):
        if v is None:
            continue
        if not math.isfinite(v) or (v <= 0.0 if strict else v < 0.0):
            raise ValueError(f"{name}[{k}]: must be {'> 0' if strict else '>= 0'}, got {v!r}")


@dataclass(frozen=True)
class IdentifiedModel:
    """The identified diagonals of ``A`` and ``B`` of one vehicle (None entries: not identified)."""

    identified_a: tuple[float | None, ...] = (None, None, None)
    identified_b: tuple[float | None, ...] = (None, None, None)

    def __post_init__(self) -> None:
        _check_entries("identified_a", self.identified_a, strict=True)
        _check_entries("identified_b", self.identified_b, strict=False)


@dataclass(frozen=True)
class IdentifiedWith:
    """What normalized the commands of the identification flight."""

    autopilot: AutopilotKind = choice(AutopilotKind)
    max_tilt_deg: float = positive(le=45.0)
    max_climb_rate_m_s: float = positive()
    load_kg: float = non_negative(0.0)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class FragmentVehicle:
    """One vehicle of a fragment."""

    model: IdentifiedModel
    identified_with: IdentifiedWith | None = None


@dataclass(frozen=True)
class ModelFragment:
    """A fragment: one entry per vehicle of the pair, in its order."""

    vehicles: tuple[FragmentVehicle, ...]


def load_model_fragment(path: str | Path) -> tuple[ModelFragment, Node]:
    """Read a fragment; also its YAML node (for the lines of later messages).

    Raises:
        InputError: a missing, malformed or wrong file (one line with file and line).
    """
    root = schema.load_yaml_file(path)
    fragment = schema.build(ModelFragment, root, str(path))
    return fragment, root


def apply_identified_model(pair: PairConfig, fragment: str | Path) -> PairConfig:
    """``pair`` with each vehicle's ``identified_a`` / ``identified_b`` from ``fragment``.

    Entries given as ``null`` keep the pair's values; a fragment identified with other tilt or
    climb-rate limits is rescaled to the pair's (see the module docstring).

    Raises:
        InputError: a bad fragment, another number of vehicles than the pair's, another autopilot
            kind, or a result the vehicle model refuses (one line with file and line).
    """
    source = str(fragment)
    frag, root = load_model_fragment(fragment)
    line = schema.locate(root, "vehicles")
    if len(frag.vehicles) != len(pair.vehicles):
        raise InputError(
            f"vehicles: {len(frag.vehicles)} vehicle(s), but the pair config '{pair.name}' has "
            f"{len(pair.vehicles)}: a fragment identified for another pair?",
            source,
            line,
        )
    new: list[VehicleConfig] = []
    for i, (fv, vc) in enumerate(zip(frag.vehicles, pair.vehicles)):
        model = vc.model
        scale_xy = scale_z = 1.0
        load_kg = 0.0  # a fragment that does not say: the vehicle flown alone
        if fv.identified_with is not None:
            w = fv.identified_with
            if w.autopilot is not model.autopilot:
                raise InputError(
                    f"vehicles[{i}].identified_with.autopilot: identified with a {w.autopilot.value} "
                    f"autopilot, but the pair config's vehicle {i} ({vc.name}) has "
                    f"{model.autopilot.value}: u_z means something else",
                    source,
                    schema.locate(root, "vehicles", i, "identified_with", "autopilot"),
                )
            scale_xy = w.max_tilt_deg / model.max_tilt_deg
            scale_z = w.max_climb_rate_m_s / model.max_climb_rate_m_s
            load_kg = w.load_kg
        scales = (scale_xy, scale_xy, scale_z)
        a = tuple(old if v is None else v * s for v, old, s in zip(fv.model.identified_a, model.identified_a, scales))
        b = tuple(old if v is None else v * s for v, old, s in zip(fv.model.identified_b, model.identified_b, scales))
        try:
            if fv.model.identified_b[0] is None and fv.model.identified_b[1] is None:
                load_kg = model.identified_load_kg  # b1, b2 stay the config's, and so does their load
            model = replace(
                model,
                identified_a=(a[0], a[1], a[2]),
                identified_b=(b[0], b[1], b[2]),
                identified_load_kg=load_kg,
            )
        except ValueError as exc:
            raise InputError(
                f"vehicles[{i}].model: {exc}", source, schema.locate(root, "vehicles", i, "model")
            ) from None
        new.append(replace(vc, model=model))
    try:
        return replace(pair, vehicles=(new[0], new[1]))
    except ValueError as exc:
        raise InputError(f"vehicles: {exc}", source, line) from None


def fragment_text(ident: Identification, *, date: str) -> str:
    """The fragment of ``ident`` (YAML, with the fit quality and the warnings as comments).

    An axis that was not excited or came out non-physical is written as ``null`` (the config's
    value stays when the fragment is applied).
    """
    logs = ", ".join(str(s) for s in ident.sources)
    lines = [
        f"# identified by groundstation identify from {logs} on {date}",
        "# model u = A x_dd + B x_d per axis of each vehicle's heading frame (paper Section V, eq. (15));",
        "# load it with --model FILE (sim, check, fly); reading the numbers: docs/identify.md",
    ]
    for v in ident.vehicles:
        lines.append(
            f"# vehicle {v.index} ({v.name}): axis, a +- se, b +- se, trim c, delay [s], R^2, residual rms, "
            "condition, samples"
        )
        for ax in v.axes:
            delay = f"{ax.delay_s:.3f}{'' if ax.delay_estimated else ' (given)'}"
            lines.append(
                f"#   {ax.axis}  {ax.a:.4f} +- {ax.a_se:.4f}  {ax.b:.4f} +- {ax.b_se:.4f}  {ax.c:+.4f}  {delay}  {ax.r2:.4f}  "
                f"{ax.residual_rms:.4f}  {ax.condition:.1f}  {ax.samples}"
            )
    for w in ident.warnings:
        lines.append(f"# WARNING {w}")
    lines.append("vehicles:")
    for k, v in enumerate(ident.vehicles):
        a = ", ".join(f"{ax.a:.4f}" if ax.usable else "null" for ax in v.axes)
        b = ", ".join(f"{ax.b:.4f}" if ax.usable else "null" for ax in v.axes)
        kept = [ax.axis for ax in v.axes if not ax.usable]
        note = f"  # {', '.join(kept)}: not identified, the config's value stays" if kept else ""
        lines.append(f"  - model: {{identified_a: [{a}], identified_b: [{b}]}}{note}")
        info = ident.infos[k] if ident.infos is not None else None
        if info is not None:
            lines.append(
                f"    identified_with: {{autopilot: {info.autopilot.value}, max_tilt_deg: {info.max_tilt_deg:g}, "
                f"max_climb_rate_m_s: {info.max_climb_rate_m_s:g}, load_kg: {info.load_kg:g}}}"
            )
    return "\n".join(lines) + "\n"
