"""The result table of a sweep: one row per flight, appended as each finishes, crash-safe.

``results.csv`` in the sweep's directory is the journal: its header is written first (every
column the sweep's runs can fill), then one line per finished flight, in the order they finish,
each flushed and ``fsync``-ed before the next is taken, so that a killed sweep loses at most the
line being written; :func:`read_rows` drops a torn last line and ``--resume`` appends after the
last whole one. When the sweep ends the file is rewritten in run order (atomically: a temporary
file renamed over it), so the same spec gives the same file whatever the worker count, the
backend or the interruptions (``wall_s`` and ``cpu_s`` excepted). ``results.parquet`` is written
beside it at the end when asked for and pyarrow is installed.

Values: empty = not applicable / not measured (a failed flight's metrics, a NaN metric); booleans
``true``/``false``; floats written with ``repr`` (they read back bit for bit).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from groundstation.sweep.spec import PARAMETERS, Run, parameter_columns

RESULTS_FILE = "results.csv"
PARQUET_FILE = "results.parquet"

RUN_COLUMNS = ("index", "run_id", "mission", "config", "preset", "controller", "overrides", "seed", "sample")
METRIC_COLUMNS = (
    "status",
    "error",
    "crashed",
    "crash_reason",
    "covered",
    "payload_rms_m",
    "payload_p95_m",
    "payload_max_m",
    "yaw_rms_deg",
    "yaw_max_deg",
    "pitch_rms_deg",
    "pitch_max_deg",
    "tilt_at_limit",
    "sim_time_s",
    "wall_s",
    "cpu_s",
)
TIMING_COLUMNS = ("wall_s", "cpu_s")
"""The only columns that differ between two runs of the same spec (how long the flight took)."""
INT_COLUMNS = frozenset({"index", "seed", "sample"})
BOOL_COLUMNS = frozenset({"crashed"})
TEXT_COLUMNS = frozenset(
    {"run_id", "mission", "config", "preset", "controller", "overrides", "status", "error", "crash_reason"}
)


def columns_for(runs: Sequence[Run]) -> list[str]:
    """The table's columns: the run's, its parameters (in :data:`PARAMETERS` order), the generated
    missions' features, the metrics."""
    present = {k for r in runs for k in r.parameters}
    params = [c for name in PARAMETERS for c in parameter_columns(name) if c in present]
    features = sorted({f"feature_{k}" for r in runs for k in r.features})
    return list(RUN_COLUMNS) + params + features + list(METRIC_COLUMNS)


def _text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _value(column: str, text: str) -> Any:
    if column in TEXT_COLUMNS:
        return text if text != "" or column in ("overrides",) else None
    if text == "":
        return None
    if column in BOOL_COLUMNS:
        return text == "true"
    if column in INT_COLUMNS:
        return int(text)
    return float(text)


def normalized(row: dict[str, Any], columns: Sequence[str]) -> dict[str, Any]:
    """``row`` as it reads back from the file: every column present, the file's types."""
    return {c: _value(c, _text(row.get(c))) for c in columns}


def _line(row: dict[str, Any], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_text(row.get(c)) for c in columns])
    return buf.getvalue()


class ResultWriter:
    """Appends rows to ``results.csv``, each flushed and synced to disk before :meth:`write` returns."""

    def __init__(self, path: Path, columns: Sequence[str], *, append: bool) -> None:
        self.path = path
        self.columns = list(columns)
        if append and path.exists():
            _cut_torn_line(path)
            self._file = path.open("a", encoding="utf-8", newline="")
        else:
            self._file = path.open("w", encoding="utf-8", newline="")
            self._file.write(_line(dict(zip(self.columns, self.columns)), self.columns))
            self._sync()

    def _sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def write(self, row: dict[str, Any]) -> None:
        self._file.write(_line(row, self.columns))
        self._sync()

    def close(self) -> None:
        self._file.close()


def _cut_torn_line(path: Path) -> None:
    """Truncate a last line that a kill left without its newline."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with path.open("r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)
            f.flush()
            os.fsync(f.fileno())


def read_header(path: Path) -> list[str]:
    with path.open(encoding="utf-8", newline="") as f:
        return next(csv.reader(f), [])


def read_rows(path: Path) -> tuple[list[str], list[dict[str, Any]]]:
    """The header and the whole rows of a result file (a torn last line is left out)."""
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    reader = csv.reader(io.StringIO(text))
    header = next(reader, [])
    rows = []
    for fields in reader:
        if len(fields) != len(header):
            continue
        rows.append({c: _value(c, v) for c, v in zip(header, fields)})
    return header, rows


def write_sorted(path: Path, columns: Sequence[str], rows: Iterable[dict[str, Any]]) -> None:
    """Rewrite the file with ``rows`` in run order, atomically (temporary file, fsync, rename)."""
    ordered = sorted(rows, key=lambda r: int(r["index"]))
    tmp = path.with_suffix(path.suffix + ".tmp")
    with tmp.open("w", encoding="utf-8", newline="") as f:
        f.write(_line(dict(zip(columns, columns)), columns))
        for r in ordered:
            f.write(_line(r, columns))
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_parquet(path: Path, columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> None:
    """The table as Parquet (needs pyarrow).

    Raises:
        ImportError: pyarrow is not installed.
    """
    import pyarrow as pa  # type: ignore[import-not-found, import-untyped, unused-ignore]
    import pyarrow.parquet as pq  # type: ignore[import-not-found, import-untyped, unused-ignore]

    table = pa.table({c: [r.get(c) for r in rows] for c in columns})
    pq.write_table(table, str(path))


def comparable(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows without the timing columns, in run order: what two runs of one spec agree on."""
    return [
        {k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in sorted(rows, key=lambda r: int(r["index"]))
    ]
