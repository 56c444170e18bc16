"""Speed figures: control-core step cost, trajectory sampling cost, and how much faster than real
time ``groundstation sim`` flies each paper task (issue 10 asks for at least 50x; ``bench/run.py``
runs this with the other benchmarks).

    python bench/bench_speed.py            # all paper tasks, adaptive, default (Bebop, 30 Hz) config
    python bench/bench_speed.py --config configs/px4-pair.yaml --controller pid
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from groundstation.config import load_controller, load_pair_config
from groundstation.core.controller import FormationController
from groundstation.core.types import VehicleState
from groundstation.mission import load_mission
from groundstation.setup import resolve_setup
from groundstation.sim.runner import run_simulation

ROOT = Path(__file__).resolve().parent.parent
TASKS = ("task1", "task1-fast", "task2", "task3", "task4", "task5")


def step_cost_us(preset: str, cfg, n: int = 1000) -> tuple[float, float]:
    """Median and p99 of FormationController.step along task 4's reference [us]."""
    mission = load_mission(ROOT / "missions" / "paper" / "task4.yaml")
    ctrl = FormationController(load_controller(preset), cfg.vehicle_models, cfg.payload)
    state = ctrl.initial_state()
    durations = []
    for k in range(n):
        t = 0.01 * k
        ref = mission.trajectory.sample(t)
        x0 = ref.pos_m + np.array([-0.7, 0.0, 0.8])
        x1 = ref.pos_m + np.array([0.7, 0.0, 0.8])
        states = (VehicleState(t, x0, ref.vel_m_s, 0.0), VehicleState(t, x1, ref.vel_m_s, 0.0))
        t0 = time.perf_counter()
        out = ctrl.step(states, ref, state)
        durations.append(time.perf_counter() - t0)
        state = out.state
    return statistics.median(durations) * 1e6, float(np.percentile(durations, 99)) * 1e6


def sample_cost_us(n: int = 5000) -> float:
    traj = load_mission(ROOT / "missions" / "paper" / "task4.yaml").trajectory
    t0 = time.perf_counter()
    for t in np.linspace(0.0, traj.duration_s, n):
        traj.sample(float(t))
    return (time.perf_counter() - t0) / n * 1e6


def sim_rtf(
    config: str | None,
    controller: str = "adaptive",
    tasks: list[str] | None = None,
    seed: int = 0,
    cpu: dict[str, float] | None = None,
) -> dict[str, float]:
    """``groundstation sim``'s real-time factor (simulated / wall time) per paper task; ``cpu``,
    if given, receives simulated / CPU time of the process (less sensitive to a shared machine)."""
    cfg = load_pair_config(config)
    out: dict[str, float] = {}
    for task in tasks or list(TASKS):
        m = load_mission(ROOT / "missions" / "paper" / f"{task}.yaml")
        setup = resolve_setup(cfg, load_controller(controller), m)
        c0 = time.process_time()
        r = run_simulation(setup, seed=seed, keep_series=False)
        cpu_s = time.process_time() - c0
        out[task] = round(r.metrics["sim_time_s"] / r.metrics["wall_time_s"], 1)
        if cpu is not None:
            cpu[task] = round(r.metrics["sim_time_s"] / cpu_s, 1)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None)
    ap.add_argument("--controller", default="adaptive")
    ap.add_argument("--tasks", nargs="*", default=list(TASKS))
    args = ap.parse_args()
    cfg = load_pair_config(args.config)
    for preset in ("paper", "adaptive", "pid"):
        med, p99 = step_cost_us(preset, cfg)
        print(f"controller step ({preset:8s}): median {med:6.0f} us, p99 {p99:6.0f} us")
    print(f"trajectory sample (task 4, tangent yaw): {sample_cost_us():.1f} us")
    print(f"\ngroundstation sim, controller {args.controller}, config {cfg.name}, {cfg.control_rate_hz:g} Hz control")
    factors = sim_rtf(args.config, args.controller, args.tasks)
    for task, f in factors.items():
        print(f"{task:12s} {f:6.1f}x real time")
    print(f"slowest: {min(factors.values()):.1f}x real time")


if __name__ == "__main__":
    main()
