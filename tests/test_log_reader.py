"""Flight logs written and read back: columns, events, sinks, crash safety, cut-off logs, bad input."""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from groundstation.cli import app
from groundstation.log.flightlog import CLOSED_EVENT, Column, FlightLog, read_timeseries
from groundstation.log.reader import LogError, read_log

COLUMNS = [Column("t_s", "s", "time"), Column("x_m", "m", "a position"), Column("q_1", "1", "exact", exact=True)]
runner = CliRunner()


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class RecordingSink:
    name = "recorder"

    def __init__(self, fail_on_row: int | None = None) -> None:
        self.rows: list[list[float]] = []
        self.events: list[tuple[float, str]] = []
        self.closed = 0
        self.fail_on_row = fail_on_row

    def append(self, row: Sequence[float]) -> None:
        if self.fail_on_row is not None and len(self.rows) == self.fail_on_row:
            raise RuntimeError("disk full\nsecond line")
        self.rows.append(list(row))

    def event(self, t_s: float, text: str) -> None:
        self.events.append((t_s, text))

    def close(self) -> None:
        self.closed += 1


def _write(directory: Path, n: int = 5, **kw: Any) -> FlightLog:
    log = FlightLog(directory, COLUMNS, mcap=False, **kw)
    for k in range(n):
        log.append([0.01 * k, 1.0 / 3.0 + k, math.pi / (k + 1)])
    return log


def test_a_closed_log_reads_back_complete(tmp_path: Path) -> None:
    log = _write(tmp_path / "log")
    log.event(0.02, "phase: lift")
    log.write_metrics({"rms": 0.5})
    log.close()
    data = read_log(tmp_path / "log")
    assert data.complete and data.truncated_reason is None
    assert data.rows == 5 and data.name == "log"
    assert [c.name for c in data.columns] == ["t_s", "x_m", "q_1"] and data.columns[2].exact
    assert np.allclose(data.column("x_m"), 1.0 / 3.0 + np.arange(5), rtol=5e-6, atol=0)  # 6 significant digits
    assert data.column("x_m")[0] != 1.0 / 3.0  # 6 significant digits
    assert list(data.column("q_1")) == [math.pi / (k + 1) for k in range(5)]  # exact: every digit
    assert data.events[0].t_s == pytest.approx(0.02) and data.events[0].text == "phase: lift"
    assert data.events[-1].text == f"{CLOSED_EVENT}: 5 rows"
    assert data.metrics == {"rms": 0.5}
    assert not list((tmp_path / "log").glob(".*.tmp"))  # atomic writes leave no temporary file
    with pytest.raises(LogError, match="no column 'y_m'"):
        data.column("y_m")
    assert read_timeseries(tmp_path / "log")["x_m"] == list(data.column("x_m"))  # the old reader still works


def test_side_files_written_soon_are_all_there_after_close(tmp_path: Path) -> None:
    """``write_file_soon`` (what the live loop uses for failsafe.json and the like, off the loop's
    thread): the latest text of each file is on disk once the log is closed, none half-written."""
    log = _write(tmp_path / "log")
    for k in range(200):
        log.write_file_soon("failsafe.json", json.dumps(list(range(k + 1))) + "\n")
        log.write_file_soon("operator.json", json.dumps({"k": k}) + "\n")
    log.close()
    assert json.loads((tmp_path / "log" / "failsafe.json").read_text()) == list(range(200))
    assert json.loads((tmp_path / "log" / "operator.json").read_text()) == {"k": 199}
    assert not list((tmp_path / "log").glob(".*.tmp"))
    assert read_log(tmp_path / "log").complete
    log.write_file_soon("late.json", "{}\n")  # after close: written at once
    assert (tmp_path / "log" / "late.json").read_text() == "{}\n"


def test_a_log_never_closed_is_cut_off(tmp_path: Path) -> None:
    log = _write(tmp_path / "log")
    log.flush()  # what the periodic flush has done before a SIGKILL
    data = read_log(tmp_path / "log")
    assert data.rows == 5
    assert not data.complete and "never closed" in (data.truncated_reason or "")
    log.close()
    assert read_log(tmp_path / "log").complete


def test_a_partial_last_line_is_dropped_and_said(tmp_path: Path) -> None:
    _write(tmp_path / "log").flush()
    with open(tmp_path / "log" / "timeseries.csv", "a", encoding="utf-8") as f:
        f.write("0.05,5.333")  # cut off mid-row
    data = read_log(tmp_path / "log")
    assert data.rows == 5 and not data.complete
    assert "partial last line" in (data.truncated_reason or "")
    with open(tmp_path / "log" / "timeseries.csv", "a", encoding="utf-8") as f:
        f.write("\n")  # a short row that did end with its newline
    data = read_log(tmp_path / "log")
    assert data.rows == 5 and "2 fields" in (data.truncated_reason or "")


def test_a_row_count_that_disagrees_with_the_closing_line_is_not_complete(tmp_path: Path) -> None:
    _write(tmp_path / "log").close()
    csv_path = tmp_path / "log" / "timeseries.csv"
    lines = csv_path.read_text().splitlines(keepends=True)
    csv_path.write_text("".join(lines[:-1]))
    data = read_log(tmp_path / "log")
    assert not data.complete and "closed it with 5" in (data.truncated_reason or "")


@pytest.mark.parametrize("missing", ["timeseries.csv", "columns.json"])
def test_missing_files_are_one_line_naming_the_directory(tmp_path: Path, missing: str) -> None:
    _write(tmp_path / "log").close()
    (tmp_path / "log" / missing).unlink()
    with pytest.raises(LogError) as err:
        read_log(tmp_path / "log")
    assert str(tmp_path / "log") in str(err.value) and missing in str(err.value)
    result = runner.invoke(app, ["log", str(tmp_path / "log")])
    assert result.exit_code == 2
    assert missing in result.output and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) <= 2  # one line (wrapped at most once at 80 columns)


def test_not_a_directory_and_garbage_are_one_line(tmp_path: Path) -> None:
    with pytest.raises(LogError, match="not a directory"):
        read_log(tmp_path / "nowhere")
    _write(tmp_path / "log").close()
    (tmp_path / "log" / "timeseries.csv").write_text("t_s,x_m,q_1\n1,2,3\n4,abc,6\n")
    with pytest.raises(LogError, match="not a table of numbers"):
        read_log(tmp_path / "log")
    (tmp_path / "log" / "columns.json").write_text("{not json")
    with pytest.raises(LogError, match=r"columns\.json"):
        read_log(tmp_path / "log")


def test_rows_and_events_reach_every_sink(tmp_path: Path) -> None:
    sink = RecordingSink()
    log = _write(tmp_path / "log", n=3, sinks=[sink])
    log.event(0.5, "hello")
    log.close()
    assert sink.rows == [[0.01 * k, 1.0 / 3.0 + k, math.pi / (k + 1)] for k in range(3)]  # the floats, not text
    assert sink.events == [(0.5, "hello")] and sink.closed == 1


def test_a_failing_sink_is_dropped_and_the_csv_goes_on(tmp_path: Path) -> None:
    bad, good = RecordingSink(fail_on_row=2), RecordingSink()
    log = _write(tmp_path / "log", n=6, sinks=[bad, good])
    assert bad not in log.sinks and good in log.sinks
    log.close()
    assert bad.closed == 1 and len(bad.rows) == 2 and len(good.rows) == 6
    data = read_log(tmp_path / "log")
    assert data.rows == 6 and data.complete
    said = [e.text for e in data.events if "disabled after error" in e.text]
    assert said == ["recorder: disabled after error: RuntimeError: disk full second line"]


def test_an_mcap_writer_that_cannot_start_leaves_the_log_going(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from groundstation.log import mcap

    def broken(*args: object, **kw: object) -> None:
        raise OSError("no space left")

    monkeypatch.setattr(mcap, "McapSink", broken)
    log = FlightLog(tmp_path / "log", COLUMNS)  # mcap=True by default
    log.append([0.0, 1.0, 2.0])
    log.close()
    data = read_log(tmp_path / "log")
    assert data.rows == 1 and data.complete
    assert any(e.text.startswith("mcap: disabled: OSError: no space left") for e in data.events)


def test_rows_are_flushed_and_fsynced_at_most_a_period_apart(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    synced: list[int] = []
    real_fsync = os.fsync

    def counting_fsync(fd: int) -> None:
        synced.append(fd)
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", counting_fsync)
    clock = FakeClock()
    log = _write(tmp_path / "log", n=3, clock=clock)
    start = len(synced)
    csv_path = tmp_path / "log" / "timeseries.csv"
    assert csv_path.read_text().count("\n") == 1  # the header only: rows buffered
    clock.t = 0.99
    log.append([0.03, 0.0, 0.0])
    assert csv_path.read_text().count("\n") == 1
    clock.t = 1.0
    log.append([0.04, 0.0, 0.0])
    assert csv_path.read_text().count("\n") == 6  # the period passed: flushed to the OS
    deadline = time.monotonic() + 10.0
    while len(synced) < start + 2 and time.monotonic() < deadline:  # the fsync runs in the background
        time.sleep(0.01)
    assert set(synced[start : start + 2]) == {log._csv_file.fileno(), log._events.fileno()}  # both files
    log.event(1.1, "an event is flushed at once")
    assert "an event" in (tmp_path / "log" / "events.log").read_text()
    n = len(synced)
    log.close()
    assert len(synced) >= n + 2  # close fsyncs in the caller's thread


def test_metrics_are_replaced_atomically(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    log = _write(tmp_path / "log")
    log.write_metrics({"v": 1})

    def crash(*a: object) -> None:
        raise OSError("power cut")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError):
        log.write_metrics({"v": 2, "long": "x" * 10000})
    assert json.loads((tmp_path / "log" / "metrics.json").read_text()) == {"v": 1}  # old file whole
    monkeypatch.undo()
    log.close()
