"""Identify both vehicles of a pair from one or several flight logs (the logs concatenated)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

from groundstation.errors import InputError
from groundstation.identify.fit import FitError, FitSettings, Run, VehicleFit, fit_vehicle
from groundstation.identify.logs import FlightSamples, VehicleInfo, read_flight


@dataclass(frozen=True)
class Identification:
    """The model of both vehicles, fitted on every log given.

    Attributes:
        sources: the log directories.
        vehicles: the fit of each vehicle.
        infos: each vehicle as the (first) log's config knew it (None: no readable config).
        cable_length_m: the cables the horizontal window was set from (None: unknown).
        airborne_s: airborne flight time used, all logs [s].
        notes: per log, what the reader noticed (cut off, crash, no config).
        settings: how it was fitted.
    """

    sources: tuple[Path, ...]
    vehicles: tuple[VehicleFit, VehicleFit]
    infos: tuple[VehicleInfo, VehicleInfo] | None
    cable_length_m: float | None
    airborne_s: float
    notes: tuple[str, ...]
    settings: FitSettings

    @property
    def warnings(self) -> tuple[str, ...]:
        """Every axis warning, each prefixed with its vehicle."""
        return tuple(f"vehicle {v.index} ({v.name}) {w}" for v in self.vehicles for ax in v.axes for w in ax.warnings)


def identify_logs(directories: Sequence[str | Path], settings: FitSettings | None = None) -> Identification:
    """Fit ``u = A x_dd + B x_d`` per vehicle and axis on the airborne part of every log.

    Raises:
        InputError: a log that cannot be read or has no airborne data, logs of different pairs
            (other autopilot kind or command normalization), or too little data to fit; one line
            naming the log.
    """
    if not directories:
        raise InputError("no flight log given")
    settings = settings or FitSettings()
    flights = [read_flight(d) for d in directories]
    infos = _consistent_infos(flights)
    cables = [f.cable_length_m for f in flights if f.cable_length_m is not None]
    cable = max(cables) if cables else None  # the widest window: below every log's pendulum
    notes = tuple(f"{f.directory}: {n}" for f in flights for n in f.notes)
    if len(set(cables)) > 1 and cable is not None:
        notes += (f"the logs flew cables of {min(cables):.2f}-{cable:.2f} m: horizontal window from the longest",)
    where = ", ".join(str(f.directory) for f in flights)
    fits = []
    for i in range(2):
        runs: list[Run] = [r for f in flights for r in f.runs[i]]
        info = infos[i] if infos is not None else None
        try:
            fits.append(
                fit_vehicle(
                    runs,
                    settings,
                    index=i,
                    name=info.name if info else f"vehicle {i}",
                    cable_length_m=cable,
                    scales=info.scales if info else None,
                )
            )
        except FitError as exc:
            raise InputError(f"vehicle {i}: {exc}", where) from None
    return Identification(
        tuple(f.directory for f in flights),
        (fits[0], fits[1]),
        infos,
        cable,
        sum(f.airborne_s for f in flights),
        notes,
        settings,
    )


def _consistent_infos(flights: Sequence[FlightSamples]) -> tuple[VehicleInfo, VehicleInfo] | None:
    """The vehicles of the first log with a config; refuses logs that normalize ``u`` differently."""
    known = [f for f in flights if f.vehicles is not None]
    if not known:
        return None
    first = known[0]
    assert first.vehicles is not None
    for f in known[1:]:
        assert f.vehicles is not None
        for i, (a, b) in enumerate(zip(first.vehicles, f.vehicles)):
            for what in ("autopilot", "max_tilt_deg", "max_climb_rate_m_s"):
                mine, theirs = _shown(getattr(b, what)), _shown(getattr(a, what))
                if mine != theirs:
                    raise InputError(
                        f"vehicle {i} {what} is {mine} here but {theirs} in "
                        f"{first.directory}: identify the logs of one pair (the same command "
                        "normalization) together",
                        str(f.directory),
                    )
    return first.vehicles


def _shown(value: object) -> str:
    return str(value.value) if isinstance(value, Enum) else f"{value:g}" if isinstance(value, float) else str(value)
