"""Cost of the flight log's crash safety: flush + ``os.fsync`` of the CSV and events once per second
on a 100 Hz log (the live PX4 pair's rate), with the columns of a live flight.

    python bench/bench_log_sync.py [--seconds 60] [--dir /tmp]

Prints the cost of one row (formatting and buffered write), of one sync (flush + fsync of about
100 rows), and what syncing once per second costs of each second of flight.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from groundstation.log.flightlog import FlightLog
from groundstation.log.records import control_columns

THETA = ("a1", "b1", "a2", "b2", "a3", "b3", "c1", "c2", "c3", "hover_thrust")


def _fly(
    log: FlightLog,
    columns: int,
    seconds: int,
    every_second: str,
    rng: np.random.Generator,
    row_s: list[float],
    sync_s: list[float],
) -> None:
    for second in range(seconds):
        for k in range(100):
            values = rng.normal(size=columns).tolist()
            values[0] = second + k / 100.0
            t0 = time.perf_counter()
            log.append(values)
            row_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        getattr(log, every_second)()
        sync_s.append(time.perf_counter() - t0)
        time.sleep(0.01)  # let the background fsync run, as the loop's idle time does


def log_costs(
    seconds: int, directory: Path | None = None
) -> tuple[int, int, dict[str, tuple[list[float], list[float]]]]:
    """Fly ``seconds`` of 100 Hz rows into a log twice (background fsync, synchronous fsync):
    (columns, CSV bytes, {how: (per-row costs [s], per-second sync costs [s])})."""
    columns = control_columns(THETA, truth=False)
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory(dir=directory) as d:
        results = {}
        for how in ("flush", "sync"):
            log = FlightLog(Path(d) / how, columns, mcap=False, sync_period_s=float("inf"))  # only when told
            row_s: list[float] = []
            sync_s: list[float] = []
            _fly(log, len(columns), seconds, how, rng, row_s, sync_s)
            log.close()
            results[how] = (row_s, sync_s)
        size = (Path(d) / "sync" / "timeseries.csv").stat().st_size
    return len(columns), size, results


def log_row_us(seconds: int = 10) -> dict[str, float]:
    """Median and p99 of appending one 100 Hz row to a flight log [us] (bench/run.py)."""
    _, _, results = log_costs(seconds)
    row_s = results["flush"][0]
    return {"median": round(1e6 * statistics.median(row_s), 1), "p99": round(1e6 * float(np.percentile(row_s, 99)), 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=int, default=60, help="seconds of flight at 100 Hz")
    ap.add_argument("--dir", type=Path, default=None, help="where to write (default: a temporary directory)")
    a = ap.parse_args()
    n_columns, size, results = log_costs(a.seconds, a.dir)
    print(f"{n_columns} columns, {a.seconds} s at 100 Hz ({a.seconds * 100} rows, {size / 1e6:.1f} MB of CSV)")
    row_s = results["flush"][0] + results["sync"][0]
    print(
        f"append one row: median {1e6 * statistics.median(row_s):.0f} us, p99 {1e6 * np.percentile(row_s, 99):.0f} us"
    )
    for how, what in (
        ("flush", "in the loop: flush, fsync in the background (FlightLog's way)"),
        ("sync", "in the loop: flush + fsync (a synchronous fsync)"),
    ):
        s = results[how][1]
        print(
            f"once per second, {what}: median {1e3 * statistics.median(s):.2f} ms, p99 "
            f"{1e3 * np.percentile(s, 99):.2f} ms, max {1e3 * max(s):.2f} ms; "
            f"{100 * statistics.mean(s):.3f} % of each second"
        )


if __name__ == "__main__":
    main()
