"""Peak memory of a long simulated flight with logging: a hold of ``--minutes`` at 1.3 m (bar
lifted), flown by ``groundstation sim``'s runner with a flight log, in a fresh subprocess so that
the peak (``VmHWM``) is that flight's alone.

    python bench/bench_memory.py [--minutes 60] [--config bebop2-pair]

Memory should be flat in flight length: the rows stream to the log, the metrics keep 48 bytes
per control cycle.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MISSION = """\
name: long-hold
description: Lift the bar and hold it for {minutes} minutes (memory benchmark).
segments:
  - type: hold
    duration_s: {seconds}
    position_m: [0.0, 0.0, 1.3]
"""


def _peak_mb() -> float:
    """This process's peak RSS [MB]: ``VmHWM`` (its own address space's high-water mark).

    Not ``ru_maxrss``: Linux carries that over ``execve`` from the parent's address space, so a
    child started by a large benchmark process would report the parent's peak."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0  # kB
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def _child(minutes: float, config: str | None) -> None:
    from groundstation.config import load_controller, load_pair_config
    from groundstation.mission import load_mission
    from groundstation.setup import resolve_setup
    from groundstation.sim.runner import run_simulation

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "long-hold.yaml"
        path.write_text(MISSION.format(minutes=minutes, seconds=60.0 * minutes), encoding="utf-8")
        setup = resolve_setup(load_pair_config(config), load_controller("adaptive"), load_mission(path))
        base_mb = _peak_mb()
        t0 = time.perf_counter()
        r = run_simulation(setup, seed=0, log_dir=Path(d) / "log", keep_series=False)
        wall = time.perf_counter() - t0
        size_mb = (Path(d) / "log" / "timeseries.csv").stat().st_size / 1e6
    peak_mb = _peak_mb()
    print(
        json.dumps(
            {
                "peak_rss_mb": round(peak_mb, 1),
                "rss_before_flight_mb": round(base_mb, 1),
                "sim_s": r.metrics["sim_time_s"],
                "wall_s": round(wall, 1),
                "log_csv_mb": round(size_mb, 1),
                "crashed": r.metrics["crashed"],
            }
        )
    )


def peak_rss(minutes: float, config: str | None = None) -> dict[str, float]:
    """Run the long hold in a subprocess; its peak RSS [MB] and what it flew."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", "--minutes", str(minutes)]
    if config:
        cmd += ["--config", config]
    res = subprocess.run(cmd, capture_output=True, text=True, check=True)
    out: dict[str, float] = json.loads(res.stdout.strip().splitlines()[-1])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--config", default=None)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        _child(a.minutes, a.config)
        return
    r = peak_rss(a.minutes, a.config)
    print(
        f"{a.minutes:g} min hold with logging: peak RSS {r['peak_rss_mb']:.0f} MB "
        f"(before the flight {r['rss_before_flight_mb']:.0f} MB), {r['wall_s']:.0f} s wall, "
        f"log {r['log_csv_mb']:.0f} MB"
    )


if __name__ == "__main__":
    main()
