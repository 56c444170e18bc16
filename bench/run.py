"""Every benchmark in one run: one JSON object, the figures printed as they come.

    python bench/run.py [--quick] [--json PATH]

Keys (all times from this machine, as a user would run it; see README "Speed"):

* ``core_cycle_us`` {median, p99}: ``FormationController.step`` for two vehicles, ``adaptive``
  preset, along task 4's reference (``bench_speed.py``); ``core_cycle_us_by_preset`` for all three.
* ``udp_rtt_us`` {median, p99}: the bare UDP echo round trip on 127.0.0.1, the floor of every live
  figure (``bench_udp.py``).
* ``latency_250hz_us`` {median, p99}: the live loop at 250 Hz, a NatNet frame leaving the server
  -> both SET_ATTITUDE_TARGET arriving at the PX4-like endpoints, matched by content
  (``bench_live.py``); ``max_loop_hz``: the highest rate tried whose cycles all arrive with p99
  below the period; ``live_loop`` has every rate's figures.
* ``sim_rtf`` {config: {task: factor}}: ``groundstation sim`` per paper task, both shipped pair
  configs, physics at 1 kHz (``bench_speed.py``), simulated over wall time; ``sim_rtf_cpu`` the
  same over the process's CPU time (what a busy machine changes least).
* ``lockstep_rtf`` {task: factor}: ``fly`` against ``sitl --lockstep`` over MAVLink
  (``bench_lockstep.py``).
* ``peak_rss_mb_1h`` (and ``peak_rss_mb_5min``): a simulated hold with logging, in a subprocess
  (``bench_memory.py``).
* ``sweep_runs_per_min``: task 2 with +-20 % model error through ``groundstation sweep``
  (``bench_sweep.py``; ``sweep_how`` says how it ran).
* ``physics_us``, ``log_row_us``: the physics tick and snapshot costs (``bench_physics.py``), one
  flight-log row (``bench_log_sync.py``).

``--quick`` (about 5-8 minutes on the 2-core machine): fewer control steps, lockstep on task 1
only, a smaller sweep; the one-hour flight is flown in both modes.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_live
import bench_lockstep
import bench_log_sync
import bench_memory
import bench_physics
import bench_speed
import bench_sweep
import bench_udp

CONFIGS = ("bebop2-pair", "px4-pair")


def _machine() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "date_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M"),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "load_average_start": [round(x, 2) for x in os.getloadavg()],
    }


def _timed(name: str, fn: Callable[[], Any], report: dict[str, Any]) -> Any:
    t0 = time.perf_counter()
    try:
        value = fn()
    except Exception as exc:  # one failing benchmark must not lose the others
        report.setdefault("errors", {})[name] = f"{type(exc).__name__}: {exc}"
        print(f"{name}: FAILED: {exc}", flush=True)
        return None
    report.setdefault("bench_wall_s", {})[name] = round(time.perf_counter() - t0, 1)
    return value


def run(quick: bool) -> dict[str, Any]:
    """All benchmarks; the report as a JSON-ready dict (printed as it goes)."""
    r: dict[str, Any] = {"quick": quick, "machine": _machine()}
    steps = 2000 if quick else 5000
    from groundstation.config import load_pair_config

    cfg = load_pair_config(None)
    by_preset = {}
    for preset in ("adaptive", "paper", "pid"):
        med, p99 = bench_speed.step_cost_us(preset, cfg, steps)
        by_preset[preset] = {"median": round(med, 1), "p99": round(p99, 1)}
        print(f"core step ({preset}, two vehicles): median {med:.0f} us, p99 {p99:.0f} us", flush=True)
    r["core_cycle_us"] = by_preset["adaptive"]
    r["core_cycle_us_by_preset"] = by_preset

    rtt = _timed("udp_rtt_us", lambda: bench_udp.udp_rtt_us(1000 if quick else 3000), r)
    r["udp_rtt_us"] = rtt
    if rtt:
        print(f"UDP echo round trip: median {rtt['median']:.0f} us, p99 {rtt['p99']:.0f} us", flush=True)
    rates = [250.0, 1000.0] if quick else [100.0, 250.0, 500.0, 1000.0]
    best, live = _timed("live_loop", lambda: bench_live.max_loop_hz(rates, 6.0 if quick else 10.0), r) or (None, [])
    r["live_loop"] = live
    at250 = next((x for x in live if x["rate_hz"] == 250.0 and "median" in x), None)
    r["latency_250hz_us"] = None if at250 is None else {"median": at250["median"], "p99": at250["p99"]}
    r["max_loop_hz"] = best
    for x in live:
        if "median" in x:
            print(
                f"live loop {x['rate_hz']:g} Hz: frame -> both setpoints median {x['median']:.0f} us, p99 "
                f"{x['p99']:.0f} us, {x['matched_cycles']} of {x['expected_cycles']} cycles; sustained {x['sustained']}",
                flush=True,
            )
        else:
            print(f"live loop {x['rate_hz']:g} Hz: {x.get('error')}", flush=True)
    print(f"max_loop_hz: {best}", flush=True)

    r["sim_rtf"] = {}
    r["sim_rtf_cpu"] = {}
    for config in CONFIGS:
        cpu: dict[str, float] = {}
        f = _timed(f"sim_rtf.{config}", lambda c=config, cc=cpu: bench_speed.sim_rtf(c, cpu=cc), r)
        r["sim_rtf"][config] = f
        r["sim_rtf_cpu"][config] = cpu
        if f:
            text = ", ".join(f"{t} {x:.0f}x ({cpu[t]:.0f}x CPU)" for t, x in f.items())
            print(f"groundstation sim ({config}): {text}", flush=True)

    tasks = ["task1"] if quick else list(bench_speed.TASKS)
    ls = _timed("lockstep_rtf", lambda: bench_lockstep.lockstep_rtf(tasks), r)
    r["lockstep_rtf"] = ls
    if ls:
        print("lockstep over MAVLink: " + ", ".join(f"{t} {x:.1f}x" for t, x in ls.items()), flush=True)

    for minutes, key in ((5.0, "peak_rss_mb_5min"), (60.0, "peak_rss_mb_1h")):
        m = _timed(key, lambda mm=minutes: bench_memory.peak_rss(mm), r)
        r[key] = None if m is None else m["peak_rss_mb"]
        if m:
            r[key + "_detail"] = m
            print(f"{minutes:g} min simulated hold with logging: peak RSS {m['peak_rss_mb']:.0f} MB", flush=True)

    sw = _timed("sweep_runs_per_min", lambda: bench_sweep.sweep_runs_per_min(8 if quick else 40), r)
    r["sweep_runs_per_min"] = None if sw is None else sw["runs_per_min"]
    r["sweep_how"] = None if sw is None else f"{sw['how']}, {sw['flights']} flights of task 2"
    if sw:
        print(f"sweep: {sw['runs_per_min']} flights/min ({r['sweep_how']})", flush=True)

    phys = _timed("physics_us", lambda: bench_physics.physics_costs(5000 if quick else 20_000, 3), r)
    r["physics_us"] = phys
    if phys:
        print(
            f"physics tick {phys['calm_step1000_us']:.1f} us (chunks of 1000), snapshot {phys['snapshot_us']:.1f} us, "
            f"pose snapshot {phys['pose_snapshot_us']:.1f} us",
            flush=True,
        )
    row = _timed("log_row_us", lambda: bench_log_sync.log_row_us(5 if quick else 20), r)
    r["log_row_us"] = row
    if row:
        print(f"flight-log row (105 columns, CSV + fsync thread): median {row['median']:.0f} us", flush=True)
    r["machine"]["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the short version (within 10 minutes here)")
    ap.add_argument("--json", type=Path, default=None, help="write the report here ('-': stdout)")
    a = ap.parse_args()
    t0 = time.perf_counter()
    report = run(a.quick)
    report["total_wall_s"] = round(time.perf_counter() - t0, 1)
    text = json.dumps(report, indent=2)
    if a.json is None:
        pass
    elif str(a.json) == "-":
        print(text)
    else:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(text + "\n", encoding="utf-8")
        print(f"wrote {a.json}")
    print(f"total {report['total_wall_s']:.0f} s")


if __name__ == "__main__":
    main()
