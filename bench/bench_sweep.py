"""Sweep throughput: flights of paper task 2 with +-20 % model error through ``groundstation
sweep`` (a local process pool on every core), in simulated flights finished per wall-clock minute.
Without ``groundstation sweep`` (groundstation/sweep/ absent) it measures sequential
``run_simulation`` flights instead, and says so.

    python bench/bench_sweep.py [--flights 20] [--workers 2]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPEC = """\
name: bench-task2
description: Paper task 2 with +-20 % model error (bench/bench_sweep.py).
seed: 1
samples: {flights}
missions: [paper/task2]
configs: [bebop2-pair]
presets: [adaptive]
parameters:
  model_error_a: {{uniform: [0.8, 1.2]}}
  model_error_b: {{uniform: [0.8, 1.2]}}
"""


def sweep_runs_per_min(flights: int = 20, workers: int | None = None) -> dict[str, float | str | int]:
    """Flights per minute and how they were run (``groundstation sweep`` or sequential)."""
    workers = workers or os.cpu_count() or 1
    if importlib.util.find_spec("groundstation.sweep.command") is None:
        return _sequential(max(2, flights // 5))
    with tempfile.TemporaryDirectory() as d:
        spec = Path(d) / "bench-task2.yaml"
        spec.write_text(SPEC.format(flights=flights), encoding="utf-8")
        cmd = [sys.executable, "-m", "groundstation.cli", "sweep", str(spec), "--workers", str(workers)]
        cmd += ["--out", str(Path(d) / "out"), "--quiet"]
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if res.returncode not in (0, 1):  # 1: some flights crashed (still flown)
        raise RuntimeError(f"groundstation sweep failed ({res.returncode}): {res.stderr.strip()[-400:]}")
    return {
        "runs_per_min": round(60.0 * flights / wall, 1),
        "how": f"groundstation sweep, {workers} workers",
        "flights": flights,
    }


def _sequential(flights: int) -> dict[str, float | str | int]:
    from groundstation.config import load_controller, load_pair_config
    from groundstation.mission import load_mission
    from groundstation.setup import resolve_setup
    from groundstation.sim.runner import run_simulation

    root = Path(__file__).resolve().parent.parent
    setup = resolve_setup(
        load_pair_config(None), load_controller("adaptive"), load_mission(root / "missions/paper/task2.yaml")
    )
    t0 = time.perf_counter()
    for seed in range(flights):
        run_simulation(setup, seed=seed, keep_series=False)
    wall = time.perf_counter() - t0
    return {
        "runs_per_min": round(60.0 * flights / wall, 1),
        "how": "sequential run_simulation (no groundstation sweep)",
        "flights": flights,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=20)
    ap.add_argument("--workers", type=int, default=None)
    a = ap.parse_args()
    r = sweep_runs_per_min(a.flights, a.workers)
    print(f"sweep: {r['runs_per_min']} flights/min ({r['how']}, {r['flights']} flights of task 2)")


if __name__ == "__main__":
    main()
