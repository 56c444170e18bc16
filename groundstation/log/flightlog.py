"""Flight logs: a directory per flight, written as the flight goes so that nothing is lost.

Layout of a log directory::

    mission.yaml        the mission file flown (copied verbatim)
    config.yaml         the vehicle-pair configuration used (as resolved, YAML)
    controller.yaml     the controller preset used (as resolved, YAML)
    plan.json           what the flight plan was built from beyond mission and config
    timeseries.csv      one row per control cycle; the header names every column with its unit
    columns.json        for every column: name, unit, description, exact
    metrics.json        the summary metrics (written at the end; also on a crash)
    events.log          operator-facing events (phase changes, crash, link messages), one per line
    flight.mcap         the same flight for Foxglove (a :class:`LogSink`, if enabled)

Column names end with their unit (``_m``, ``_m_s``, ``_rad``, ``_n``, ``_s``; ``_1`` for
dimensionless numbers).

Crash safety: a SIGKILL, a power cut or an exception loses at most the last
:data:`SYNC_PERIOD_S` of rows. The CSV and the events are flushed and ``os.fsync``-ed at most that
far apart (wall clock, checked on every row), on every event and on close (the fsync in a
background thread: the control loop never waits for the disk); side files and ``metrics.json``
are replaced atomically (temporary file, fsync, ``os.replace``). A cleanly
closed log ends its ``events.log`` with the line :data:`CLOSED_EVENT` (with the row count): a log
without it was cut off (see :mod:`groundstation.log.reader`).

Sinks: every row and event also goes to each :class:`LogSink` (the MCAP writer, a live viewer).
A sink that raises is closed and dropped with an event line saying so; the CSV and the flight
go on.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from groundstation.core.params import PayloadGeometry

SYNC_PERIOD_S = 1.0
"""Longest wall-clock time between two fsyncs of the CSV and events while rows arrive [s]."""
CLOSED_EVENT = "log closed"
"""Text of the last line of ``events.log`` of a cleanly closed log (followed by ``: N rows``)."""


@dataclass(frozen=True)
class Column:
    """One logged signal: ``name`` ends with its unit suffix.

    ``exact`` columns are written with every digit (``repr``), so that reading them back gives the
    very float that was logged (the inputs of a replay); the others with 6 significant digits.
    """

    name: str
    unit: str
    description: str
    exact: bool = False


class LogSink(Protocol):
    """Where a flight log's rows and events also go (an MCAP file, a live viewer)."""

    def append(self, row: Sequence[float]) -> None:
        """One control cycle: the values in the order of the log's columns."""

    def event(self, t_s: float, text: str) -> None:
        """An operator-facing event at plan time ``t_s`` [s]."""

    def close(self) -> None:
        """End of the flight (also after an error of this sink)."""


class FlightLog:
    """Incremental, crash-safe writer of one flight's log directory.

    Args:
        directory: the log directory (created).
        columns: the per-cycle columns, in row order.
        geometry: the bar and cables of the flight (for the 3D view of the MCAP sink).
        sinks: further sinks for rows and events.
        mcap: also write ``flight.mcap`` (``groundstation.log.mcap.McapSink``).
        sync_period_s: longest wall-clock time between two syncs while rows arrive [s].
        clock: the wall clock for the sync period [s] (``time.monotonic``; tests pass another).

    A periodic or event sync flushes the files to the OS in the caller's thread (what survives a
    SIGKILL; a few microseconds) and leaves the ``os.fsync`` (what survives a power cut; up to
    tens of milliseconds on a busy disk) to a background thread, so that the control loop never
    waits for the disk. :meth:`sync` and :meth:`close` fsync in the caller's thread.
    """

    def __init__(
        self,
        directory: str | Path,
        columns: Sequence[Column],
        *,
        geometry: PayloadGeometry | None = None,
        sinks: Sequence[LogSink] = (),
        mcap: bool = True,
        sync_period_s: float = SYNC_PERIOD_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.columns = tuple(columns)
        self._exact = tuple(c.exact for c in self.columns)
        self.rows = 0
        self._sync_period_s = float(sync_period_s)
        self._clock = clock
        self._t_index = next((k for k, c in enumerate(self.columns) if c.name == "t_s"), None)
        self._last_t_s = 0.0
        self._writer: _BackgroundWriter | None = None  # write_file_soon's thread, started on first use
        self.write_file("columns.json", json.dumps([asdict(c) for c in self.columns], indent=1) + "\n")
        # Open for the whole flight (closed by close()): a context manager cannot span the flight.
        self._csv_file: IO[str] = open(self.directory / "timeseries.csv", "w", newline="", encoding="utf-8")  # noqa: SIM115
        self._csv = csv.writer(self._csv_file)
        self._csv.writerow([c.name for c in self.columns])
        self._events: IO[str] = open(self.directory / "events.log", "w", encoding="utf-8")  # noqa: SIM115
        self._sinks: list[LogSink] = []
        self._last_flush = self._clock()
        self.sync()
        self._fsync = _BackgroundFsync((self._csv_file.fileno(), self._events.fileno()))
        if mcap:
            try:
                from groundstation.log.mcap import McapSink

                self._sinks.append(McapSink(self.directory / "flight.mcap", self.columns, geometry=geometry))
            except Exception as exc:  # any failure of the optional MCAP writer leaves the CSV log going
                self._event_line(0.0, f"mcap: disabled: {_one_line(exc)}")
        self._sinks.extend(sinks)

    @property
    def sinks(self) -> tuple[LogSink, ...]:
        """The sinks still receiving rows and events."""
        return tuple(self._sinks)

    def write_file(self, name: str, text: str) -> None:
        """Store a side file (mission, config) in the log directory, atomically."""
        write_atomic(self.directory / name, text)

    def write_file_soon(self, name: str, text: str) -> None:
        """:meth:`write_file` in a background thread (the control loop does not wait for the
        disk: an atomic write fsyncs, up to a hundred milliseconds on a busy disk). Writes of the
        same file coalesce (the latest text wins); :meth:`close` finishes every pending one."""
        if self._csv_file.closed:
            self.write_file(name, text)
            return
        if self._writer is None:
            self._writer = _BackgroundWriter(self.directory)
        self._writer.put(name, text)

    def append(self, values: Iterable[float]) -> None:
        """Append one row, in the order of :attr:`columns` (synced at most ``sync_period_s`` apart)."""
        given = list(values)
        if len(given) != len(self.columns):
            raise ValueError(f"log row has {len(given)} values for {len(self.columns)} columns")
        try:  # the common case, numbers only: one conversion per value, no call per value
            row = [repr(float(v)) if exact else format(float(v), ".6g") for v, exact in zip(given, self._exact)]
        except (TypeError, ValueError):  # a text value
            row = [_format_exact(v) if c.exact else _format(v) for v, c in zip(given, self.columns)]
        self._csv.writerow(row)
        self.rows += 1
        if self._t_index is not None and math.isfinite(t := float(given[self._t_index])):
            self._last_t_s = max(self._last_t_s, t)
        for sink in list(self._sinks):
            self._to_sink(sink, lambda s: s.append(given))
        if self._clock() - self._last_flush >= self._sync_period_s:
            self.flush()

    def event(self, t_s: float, text: str) -> None:
        """Record an operator-facing event at time ``t_s`` [s] (flushed at once, fsync-ed soon)."""
        self._event_line(t_s, text)
        for sink in list(self._sinks):
            self._to_sink(sink, lambda s: s.event(t_s, text))

    def write_metrics(self, metrics: dict[str, Any]) -> None:
        """Write ``metrics.json`` atomically (a reader never sees half of it)."""
        write_atomic(self.directory / "metrics.json", json.dumps(metrics, indent=2) + "\n")

    def flush(self) -> None:
        """Flush the CSV and the events to the OS now (safe from a SIGKILL); fsync them in the background."""
        for f in (self._csv_file, self._events):
            if not f.closed:
                f.flush()
        self._last_flush = self._clock()
        fsync = getattr(self, "_fsync", None)
        if fsync is not None:
            fsync.request()

    def sync(self) -> None:
        """Flush the CSV and the events and ``os.fsync`` them now, in this thread (safe from a power cut)."""
        for f in (self._csv_file, self._events):
            if not f.closed:
                f.flush()
                os.fsync(f.fileno())
        self._last_flush = self._clock()

    def close(self) -> None:
        """Close the sinks, mark the log complete (:data:`CLOSED_EVENT`), fsync and close (idempotent)."""
        if self._csv_file.closed:
            return
        for sink in list(self._sinks):
            self._to_sink(sink, lambda s: s.close(), closing=True)
        self._sinks.clear()
        if self._writer is not None:  # every side file written before the log is marked complete
            error = self._writer.stop()
            if error is not None:
                self._event_line(self._last_t_s, f"side file not written: {_one_line(error)}")
        self._event_line(self._last_t_s, f"{CLOSED_EVENT}: {self.rows} rows")
        self._fsync.stop()  # before the files close: the thread holds their descriptors
        self.sync()
        self._csv_file.close()
        self._events.close()

    def __enter__(self) -> FlightLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _event_line(self, t_s: float, text: str) -> None:
        if self._events.closed:
            return
        if math.isfinite(t_s):
            self._last_t_s = max(self._last_t_s, t_s)
        self._events.write(f"{t_s:10.3f}  {_one_line(text)}\n")
        self.flush()

    def _to_sink(self, sink: LogSink, call: Callable[[LogSink], None], *, closing: bool = False) -> None:
        try:
            call(sink)
        except Exception as exc:  # a sink's failure must never lose the CSV or stop the flight
            if sink in self._sinks:
                self._sinks.remove(sink)
            if not closing:
                with contextlib.suppress(Exception):
                    sink.close()
            self._event_line(self._last_t_s, f"{_sink_name(sink)}: disabled after error: {_one_line(exc)}")


class _BackgroundFsync:
    """A daemon thread that ``os.fsync``-s file descriptors when asked (coalescing requests)."""

    def __init__(self, fds: tuple[int, ...]) -> None:
        self._fds = fds
        self._wake = threading.Event()
        self._stopping = False
        self.syncs = 0
        self.error: OSError | None = None
        self._thread = threading.Thread(target=self._run, name="flightlog-fsync", daemon=True)
        self._thread.start()

    def request(self) -> None:
        self._wake.set()

    def stop(self) -> None:
        self._stopping = True
        self._wake.set()
        self._thread.join()

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            if self._stopping:
                return
            for fd in self._fds:
                try:
                    os.fsync(fd)
                except OSError as exc:  # e.g. a disk gone: the next sync in close() reports it
                    self.error = exc
            self.syncs += 1


class _BackgroundWriter:
    """A daemon thread writing side files atomically (:func:`write_atomic`) when asked; pending
    writes of one file coalesce to the latest text."""

    def __init__(self, directory: Path) -> None:
        self._directory = directory
        self._pending: dict[str, str] = {}
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stopping = False
        self.error: OSError | None = None
        self._thread = threading.Thread(target=self._run, name="flightlog-files", daemon=True)
        self._thread.start()

    def put(self, name: str, text: str) -> None:
        with self._lock:
            self._pending[name] = text
        self._wake.set()

    def stop(self) -> OSError | None:
        """Write what is pending, end the thread; the last write error (None: none)."""
        self._stopping = True
        self._wake.set()
        self._thread.join()
        self._write_pending()
        return self.error

    def _write_pending(self) -> None:
        with self._lock:
            pending, self._pending = self._pending, {}
        for name, text in pending.items():
            try:
                write_atomic(self._directory / name, text)
            except OSError as exc:
                self.error = exc

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            self._write_pending()
            if self._stopping:
                return


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a crash leaves the old file or the new one, never half."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _sink_name(sink: object) -> str:
    name = getattr(sink, "name", None)
    if isinstance(name, str):
        return name
    cls = type(sink).__name__
    return cls[: -len("Sink")].lower() if cls.endswith("Sink") and len(cls) > 4 else cls


def _one_line(what: object) -> str:
    text = f"{type(what).__name__}: {what}" if isinstance(what, BaseException) else str(what)
    return " ".join(text.split())


def _format_exact(value: float) -> str:
    return value if isinstance(value, str) else repr(float(value))


def _format(value: float) -> str:
    if isinstance(value, str):
        return value
    v = float(value)
    if math.isnan(v):
        return "nan"
    return f"{v:.6g}"


def read_timeseries(directory: str | Path) -> dict[str, list[float]]:
    """Read ``timeseries.csv`` back as columns of floats (a cut-off last line is dropped).

    See :func:`groundstation.log.reader.read_log` for the whole log (events, metadata, arrays).
    """
    from groundstation.log.reader import read_csv

    header, data, _ = read_csv(Path(directory) / "timeseries.csv")
    return {h: data[:, k].tolist() for k, h in enumerate(header)}
