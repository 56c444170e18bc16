"""Reading a flight log back: any log, simulated or live, complete or cut off.

:func:`read_log` gives a :class:`FlightLogData`: the columns as numpy arrays, their metadata, the
events, the input files and the metrics. A log cut off by a SIGKILL or a power cut (no
``log closed`` line, see :mod:`groundstation.log.flightlog`) reads as far as it goes: a partial
last CSV line is dropped and said in :attr:`FlightLogData.truncated_reason`. A directory that is
not a flight log is one :class:`LogError` line naming it.
"""

from __future__ import annotations

import io
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from groundstation.errors import InputError
from groundstation.log.flightlog import CLOSED_EVENT, Column


class LogError(InputError):
    """A flight log that cannot be read (one line, naming the directory or file)."""


@dataclass(frozen=True)
class LogEvent:
    """One line of ``events.log``: plan time [s] (wall seconds before take-off) and text."""

    t_s: float
    text: str


@dataclass(frozen=True)
class FlightLogData:
    """One flight log as read back.

    Attributes:
        directory: the log directory.
        columns: every column's name, unit and description (``columns.json``), in CSV order.
        series: column name -> values, one per control cycle (float arrays, NaN where not measured).
        events: ``events.log`` in order (the closing line included).
        mission_text, config_text, controller_text: the input files as logged (None: absent).
        plan: ``plan.json`` (None: absent).
        metrics: ``metrics.json`` (None: absent or unreadable).
        complete: the log was closed cleanly (the writer's closing line is there).
        truncated_reason: what was cut off or dropped (None for a complete, clean log).
    """

    directory: Path
    columns: tuple[Column, ...]
    series: Mapping[str, np.ndarray] = field(repr=False)
    events: tuple[LogEvent, ...] = ()
    mission_text: str | None = field(default=None, repr=False)
    config_text: str | None = field(default=None, repr=False)
    controller_text: str | None = field(default=None, repr=False)
    plan: dict[str, Any] | None = field(default=None, repr=False)
    metrics: dict[str, Any] | None = field(default=None, repr=False)
    complete: bool = False
    truncated_reason: str | None = None

    @property
    def name(self) -> str:
        """The log's name: its directory name (legends, tables)."""
        return self.directory.resolve().name if self.directory.name in ("", ".", "..") else self.directory.name

    @property
    def rows(self) -> int:
        """Number of control cycles logged."""
        return int(next(iter(self.series.values())).size) if self.series else 0

    def has(self, name: str) -> bool:
        """Whether the log has column ``name``."""
        return name in self.series

    def column(self, name: str) -> np.ndarray:
        """The values of column ``name``.

        Raises:
            LogError: the log has no such column (naming the directory).
        """
        try:
            return self.series[name]
        except KeyError:
            raise LogError(f"no column {name!r} in this flight log", str(self.directory)) from None

    def config(self) -> dict[str, Any]:
        """``config.yaml`` as plain data ({} if absent or unreadable)."""
        return _yaml_mapping(self.config_text)

    def vehicle_model(self, vehicle: int) -> dict[str, Any]:
        """``vehicles[vehicle].model`` of ``config.yaml`` as plain data ({} if it is not there)."""
        try:
            model = self.config()["vehicles"][vehicle]["model"]
        except (KeyError, IndexError, TypeError):
            return {}
        return model if isinstance(model, dict) else {}

    def controller(self) -> dict[str, Any]:
        """``controller.yaml`` as plain data ({} if absent or unreadable)."""
        return _yaml_mapping(self.controller_text)

    def theta_names(self, vehicle: int) -> tuple[str, ...]:
        """Names of the adapted parameters of ``vehicle`` (from the ``theta{i}_{name}_1`` columns)."""
        pre = f"theta{vehicle}_"
        return tuple(c.name[len(pre) : -2] for c in self.columns if c.name.startswith(pre) and c.name.endswith("_1"))

    @property
    def simulated(self) -> bool:
        """Whether the log is of a simulated flight (true states logged), else live (measured)."""
        return self.has("tension0_n") or any(
            c.name == "payload_x_m" and c.description.startswith("true") for c in self.columns
        )

    def mission_clock_offset_s(self) -> float:
        """Plan time minus mission time [s] (the same for every row): event times to the mission clock."""
        if self.has("t_s") and self.has("mission_t_s") and self.rows:
            d = self.series["t_s"] - self.series["mission_t_s"]
            d = d[np.isfinite(d)]
            if d.size:
                return float(np.median(d))
        return math.nan


def read_log(directory: str | Path) -> FlightLogData:
    """Read the flight log in ``directory``.

    Raises:
        LogError: no such directory, no ``timeseries.csv`` or ``columns.json``, or they are not a
            flight log (one line naming the file).
    """
    d = Path(directory)
    if not d.is_dir():
        raise LogError("not a directory (give a flight log directory, as written by sim --log or fly)", str(d))
    for required in ("timeseries.csv", "columns.json"):
        if not (d / required).is_file():
            raise LogError(f"no {required}: not a flight log directory", str(d))
    columns = _read_columns(d / "columns.json")
    header, data, csv_problem = read_csv(d / "timeseries.csv")
    names = [c.name for c in columns]
    if header != names:
        raise LogError(
            f"the CSV header does not match columns.json ({len(header)} against {len(names)} columns)",
            str(d / "timeseries.csv"),
        )
    events, events_problem = _read_events(d / "events.log")
    complete = any(e.text.startswith(CLOSED_EVENT) for e in events[-1:])
    problems = [p for p in (csv_problem, events_problem) if p]
    if not complete:
        problems.insert(0, "cut off: the log was never closed (process killed, power cut or still flying)")
    if complete:
        rows_said = _closed_rows(events[-1].text)
        if rows_said is not None and rows_said != data.shape[0]:
            problems.append(f"timeseries.csv has {data.shape[0]} rows, the writer closed it with {rows_said}")
            complete = False
    return FlightLogData(
        directory=d,
        columns=columns,
        series={n: data[:, k] for k, n in enumerate(names)},
        events=tuple(events),
        mission_text=_text(d / "mission.yaml"),
        config_text=_text(d / "config.yaml"),
        controller_text=_text(d / "controller.yaml"),
        plan=_json(d / "plan.json"),
        metrics=_json(d / "metrics.json"),
        complete=complete,
        truncated_reason="; ".join(problems) if problems else None,
    )


def read_csv(path: Path) -> tuple[list[str], np.ndarray, str | None]:
    """``timeseries.csv`` as (header, rows x columns array, what was dropped or None).

    A last line without its newline or with too few fields (a write cut off) is dropped.

    Raises:
        LogError: no such file, no header, or a value that is not a number (naming the line).
    """
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise LogError("no such file", str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise LogError(f"cannot read: {exc}", str(path)) from None
    lines = text.replace("\r\n", "\n").split("\n")
    if not lines or not lines[0].strip():
        raise LogError("empty (no header line)", str(path))
    header = lines[0].split(",")
    problem: str | None = None
    body = lines[1:]
    if body and body[-1] == "":
        body.pop()  # the file ends with a newline: nothing cut
    elif body:
        problem = f"dropped a partial last line (line {len(lines)}, {len(body[-1])} characters, no newline)"
        body.pop()
    if body and body[-1].count(",") != len(header) - 1:
        problem = f"dropped a partial last line (line {len(body) + 1}: {body[-1].count(',') + 1} fields)"
        body.pop()
    if not body:
        return header, np.zeros((0, len(header))), problem
    try:
        data = np.loadtxt(io.StringIO("\n".join(body)), delimiter=",", dtype=float, ndmin=2)
    except ValueError as exc:
        raise LogError(f"not a table of numbers: {_first_line(exc)}", str(path)) from None
    if data.shape[1] != len(header):
        raise LogError(f"{data.shape[1]} values per row for {len(header)} columns", str(path))
    return header, data, problem


_EVENT = re.compile(r"^\s*(\S+)  (.*)$")
_CLOSED_ROWS = re.compile(rf"^{re.escape(CLOSED_EVENT)}: (\d+) rows")


def _read_events(path: Path) -> tuple[list[LogEvent], str | None]:
    text = _text(path)
    if text is None:
        return [], "no events.log"
    events: list[LogEvent] = []
    problem = None
    lines = text.split("\n")
    if lines and lines[-1] != "":
        problem = "dropped a partial last line of events.log"
        lines = lines[:-1]
    for line in lines:
        m = _EVENT.match(line)
        if m is None:
            continue
        try:
            t = float(m.group(1))
        except ValueError:
            continue
        events.append(LogEvent(t, m.group(2)))
    return events, problem


def _closed_rows(text: str) -> int | None:
    m = _CLOSED_ROWS.match(text)
    return int(m.group(1)) if m else None


def _read_columns(path: Path) -> tuple[Column, ...]:
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
        return tuple(
            Column(str(c["name"]), str(c["unit"]), str(c.get("description", "")), bool(c.get("exact", False)))
            for c in raw
        )
    except (OSError, UnicodeDecodeError, ValueError, TypeError, KeyError) as exc:
        raise LogError(f"not a list of columns: {_first_line(exc)}", str(path)) from None


def _text(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None


def _json(path: Path) -> dict[str, Any] | None:
    text = _text(path)
    if text is None:
        return None
    try:
        value = json.loads(text)
    except ValueError:
        return None
    return value if isinstance(value, dict) else None


def _yaml_mapping(text: str | None) -> dict[str, Any]:
    import yaml

    if not text:
        return {}
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return {}
    return value if isinstance(value, dict) else {}


def _first_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:200]
