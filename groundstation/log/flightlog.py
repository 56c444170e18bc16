"""Flight logs: a directory per flight, written as the flight goes so that nothing is lost.

Layout of a log directory::

    mission.yaml        the mission file flown (copied verbatim)
    config.yaml         the vehicle-pair configuration used (as resolved, YAML)
    controller.yaml     the controller preset used (as resolved, YAML)
    timeseries.csv      one row per control cycle; the header names every column with its unit
    columns.json        for every column: name, unit, description
    metrics.json        the summary metrics (written at the end; also on a crash)
    events.log          operator-facing events (phase changes, crash, link messages), one per line

Column names end with their unit (``_m``, ``_m_s``, ``_rad``, ``_n``, ``_s``; ``_1`` for
dimensionless numbers). Rows are flushed every ``flush_every`` rows and on close, so a killed process
loses at most that many rows.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any


@dataclass(frozen=True)
class Column:
    """One logged signal: ``name`` ends with its unit suffix."""

    name: str
    unit: str
    description: str


class FlightLog:
    """Incremental writer of one flight's log directory."""

    def __init__(self, directory: str | Path, columns: Sequence[Column], *, flush_every: int = 50) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.columns = tuple(columns)
        self._flush_every = max(1, flush_every)
        self._rows_since_flush = 0
        (self.directory / "columns.json").write_text(
            json.dumps([c.__dict__ for c in self.columns], indent=1) + "\n", encoding="utf-8"
        )
        # Open for the whole flight (closed by close()): a context manager cannot span the flight.
        self._csv_file: IO[str] = open(self.directory / "timeseries.csv", "w", newline="", encoding="utf-8")  # noqa: SIM115
        self._csv = csv.writer(self._csv_file)
        self._csv.writerow([c.name for c in self.columns])
        self._events: IO[str] = open(self.directory / "events.log", "w", encoding="utf-8")  # noqa: SIM115

    def write_file(self, name: str, text: str) -> None:
        """Store a side file (mission, config) in the log directory."""
        (self.directory / name).write_text(text, encoding="utf-8")

    def append(self, values: Iterable[float]) -> None:
        """Append one row, in the order of :attr:`columns`."""
        row = [_format(v) for v in values]
        if len(row) != len(self.columns):
            raise ValueError(f"log row has {len(row)} values for {len(self.columns)} columns")
        self._csv.writerow(row)
        self._rows_since_flush += 1
        if self._rows_since_flush >= self._flush_every:
            self.flush()

    def event(self, t_s: float, text: str) -> None:
        """Record an operator-facing event at time ``t_s``."""
        self._events.write(f"{t_s:10.3f}  {text}\n")
        self._events.flush()

    def write_metrics(self, metrics: dict[str, Any]) -> None:
        (self.directory / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")

    def flush(self) -> None:
        self._csv_file.flush()
        self._rows_since_flush = 0

    def close(self) -> None:
        if not self._csv_file.closed:
            self._csv_file.flush()
            self._csv_file.close()
        if not self._events.closed:
            self._events.close()

    def __enter__(self) -> FlightLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _format(value: float) -> str:
    if isinstance(value, str):
        return value
    v = float(value)
    if math.isnan(v):
        return "nan"
    return f"{v:.6g}"


def read_timeseries(directory: str | Path) -> dict[str, list[float]]:
    """Read ``timeseries.csv`` back as columns of floats (for plots and tests)."""
    with open(Path(directory) / "timeseries.csv", newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        header = next(reader)
        cols: dict[str, list[float]] = {h: [] for h in header}
        for row in reader:
            for h, v in zip(header, row):
                cols[h].append(float(v))
    return cols
