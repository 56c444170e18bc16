"""Side-by-side comparison of the controller presets on the paper's tasks.

    python bench/compare_presets.py                  # all tasks x paper/adaptive/pid, seed 0
    python bench/compare_presets.py --seeds 0 1 2    # several seeds (mean over seeds, worst crash)
    python bench/compare_presets.py --tasks task1 task3 --presets adaptive pid --jobs 2
    python bench/compare_presets.py --ablations      # `adaptive` with each departure turned off
    python bench/compare_presets.py --config x500-pair --tasks examples/x500-lemniscate examples/x500-fast-circle

``--config`` flies another vehicle-pair config (a path or a shipped name, default bebop2-pair);
``--tasks`` takes paper task names or any mission (a path or a shipped name such as
``examples/x500-lemniscate``).

Prints one row per (task, preset): payload error norm RMS / p95 / max [m], yaw and pitch error
RMS [deg], crash, task-5 recovery times [s] and how far the adapted parameters moved. Runs the
simulations in at most ``--jobs`` processes (default 2: the machine is shared). Every figure is
computed by ``groundstation.sim.runner.run_simulation`` exactly as ``groundstation sim`` does.

The helpers here (``run_one``, ``run_many``) are shared with ``tune_pid.py`` and
``tune_adaptive.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
TASKS = ("task1", "task1-fast", "task2", "task3", "task4", "task5", "task5-abrupt")
PRESETS = ("paper", "adaptive", "pid")


def _tuple(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


def _build_controller(preset: str, overrides: dict[str, Any] | None) -> Any:
    """The named preset with ``overrides`` (field -> value; a mapping for a nested dataclass such
    as ``pid`` or ``delay_compensation`` overrides its fields)."""
    from groundstation.config import load_controller

    c = load_controller(preset)
    if overrides:
        fields = {}
        for k, v in overrides.items():
            if isinstance(v, dict):
                fields[k] = dataclasses.replace(getattr(c, k), **{kk: _tuple(vv) for kk, vv in v.items()})
            else:
                fields[k] = _tuple(v)
        c = dataclasses.replace(c, **fields)
    return c


def _mission_file(task: str) -> Path:
    """A paper task by name (``task1``), else any mission path or shipped name."""
    from groundstation import resources

    if "/" in task or task.endswith(".yaml"):
        return resources.mission_file(task)
    return ROOT / "missions" / "paper" / f"{task}.yaml"


def run_one(
    task: str, preset: str, seed: int = 0, overrides: dict[str, Any] | None = None, config: str | None = None
) -> dict[str, Any]:
    """Fly one mission (a paper task name or a mission file); return a compact summary (plain
    data, picklable). ``config``: a vehicle-pair config (path or shipped name; default bebop2-pair)."""
    from groundstation.config import load_pair_config
    from groundstation.mission import load_mission
    from groundstation.setup import resolve_setup
    from groundstation.sim.metrics import flight_summary
    from groundstation.sim.runner import run_simulation

    mission = load_mission(_mission_file(task))
    ctrl = _build_controller(preset, overrides)
    t0 = time.process_time()
    r = run_simulation(resolve_setup(load_pair_config(config), ctrl, mission), seed=seed)
    m = r.metrics
    return {
        "task": Path(task).stem if "/" in task else task,
        "preset": preset,
        "seed": seed,
        "overrides": overrides or {},
        "config": config,
        **flight_summary(m),
        "recovery": [e["recovery_s"] for e in m.get("mass_event_recovery", [])],
        "params_initial": m["params_initial"],
        "params_final": m["params_final"],
        "cpu_s": time.process_time() - t0,
    }


def run_many(jobs_list: list[tuple[Any, ...]], n_proc: int = 2) -> list[dict[str, Any]]:
    """Run ``run_one(*args)`` for every tuple, in at most ``n_proc`` processes, order kept."""
    if n_proc <= 1:
        return [run_one(*a) for a in jobs_list]
    with ProcessPoolExecutor(max_workers=n_proc) as ex:
        futs = [ex.submit(run_one, *a) for a in jobs_list]
        return [f.result() for f in futs]


def score(r: dict[str, Any]) -> float:
    """Tuning objective: RMS payload error norm; a crash or an unfinished window is infinite."""
    if r["crashed"] or r["covered"] < 0.99:
        return float("inf")
    return float(r["rms"])


def _moved(r: dict[str, Any]) -> str:
    """Largest relative move of the adapted a_i, b_i (vehicle 0 and 1) and the final biases."""
    parts = []
    for i, (p0, p1) in enumerate(zip(r["params_initial"], r["params_final"])):
        rel = {k: (p1[k] - p0[k]) / p0[k] for k in p0 if k[0] in "ab" and abs(p0[k]) > 1e-9}
        if not rel:
            continue
        k = max(rel, key=lambda n: abs(rel[n]))
        parts.append(f"v{i} {k} {p0[k]:.3g}->{p1[k]:.3g}")
    return ", ".join(parts)


def print_table(rows: list[dict[str, Any]], out: Any = sys.stdout) -> None:
    """Mean over seeds per (task, preset); crash if any seed crashed."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["task"], r["preset"]), []).append(r)
    hdr = (
        f"| {'task':12s} | {'preset':13s} | {'seeds':>5s} | {'RMS m':>6s} | {'p95 m':>6s} | {'max m':>6s} | "
        f"{'yaw deg':>7s} | {'pitch deg':>9s} | crash | recovery s | parameters moved (seed 0) |"
    )
    print(hdr, file=out)
    print("|" + "|".join("-" * (len(c)) for c in hdr.split("|")[1:-1]) + "|", file=out)
    for (task, preset), rs in groups.items():
        n = len(rs)

        def mean(key: str, rs: list[dict[str, Any]] = rs, n: int = n) -> float:
            return float(sum(r[key] for r in rs)) / n

        crash = sum(r["crashed"] for r in rs)
        rec = rs[0]["recovery"]
        rec_s = "/".join("never" if x is None else f"{x:.1f}" for x in rec) if rec else "-"
        if n > 1 and rec:
            worst = []
            for k in range(len(rec)):
                vals = [r["recovery"][k] for r in rs if len(r["recovery"]) > k]
                worst.append(None if any(v is None for v in vals) else max(vals))
            rec_s = "/".join("never" if x is None else f"{x:.1f}" for x in worst) + " (worst)"
        print(
            f"| {task:12s} | {preset:13s} | {n:5d} | {mean('rms'):6.3f} | {mean('p95'):6.3f} | {mean('max'):6.3f} | "
            f"{mean('yaw_rms'):7.2f} | {mean('pitch_rms'):9.2f} | {f'{crash}/{n}' if crash else 'no':5s} | "
            f"{rec_s:10s} | {_moved(rs[0])} |",
            file=out,
        )


def ablations() -> dict[str, dict[str, Any]]:
    """Each departure of the `adaptive` preset from the paper turned off (overrides of the preset)."""
    from groundstation.config import load_controller
    from groundstation.core.params import PAPER_KAPPA_1, PAPER_KAPPA_D, ParameterBounds, ReferenceShaping

    base = load_controller("adaptive")
    kt = list(base.kappa_theta)
    c3_on = list(kt)
    c3_on[8] = 0.4
    return {
        "adaptive": {},
        "-delay comp": {"delay_compensation": {"enabled": False}},
        "-shaping": {"shaping": ReferenceShaping.NONE},
        "-adaptation": {"kappa_theta": [0.0] * len(kt)},
        "-bias terms": {
            "bias_terms": False,
            "kappa_theta": kt[:6],
            "theta_min": list(base.theta_min[:6]),
            "theta_max": list(base.theta_max[:6]),
        },
        "-projection": {"parameter_bounds": ParameterBounds.NONE},
        "paper gains": {"kappa_1": list(PAPER_KAPPA_1), "kappa_d": list(PAPER_KAPPA_D)},
        "c3 adapts": {"kappa_theta": c3_on},
        "-line yaw band": {"line_yaw_low_band": {"gain_1_s": 0.0}},
        "x_F fed back": {"origin_share": 0.0},
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", nargs="+", default=list(TASKS))
    ap.add_argument("--presets", nargs="+", default=list(PRESETS))
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    ap.add_argument(
        "--config", default=None, help="vehicle-pair config, a path or a shipped name (default bebop2-pair)"
    )
    ap.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2)")
    ap.add_argument("--json", help="also write all rows to this file")
    ap.add_argument(
        "--ablations",
        action="store_true",
        help="instead of the presets: `adaptive` with each of its departures turned off",
    )
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    jobs: list[tuple[Any, ...]]
    if a.ablations:
        abl = ablations()
        jobs = [(t, "adaptive", s, abl[name], a.config) for t in a.tasks for name in abl for s in a.seeds]
        rows = run_many(jobs, a.jobs)
        names = [name for t in a.tasks for name in abl for s in a.seeds]
        for r, name in zip(rows, names):
            r["preset"] = name
    else:
        jobs = [(t, p, s, None, a.config) for t in a.tasks for p in a.presets for s in a.seeds]
        rows = run_many(jobs, a.jobs)
    if a.config:
        print(f"config: {a.config}\n")
    print_table(rows)
    cpu = sum(r["cpu_s"] for r in rows)
    print(f"\n{len(rows)} simulations, {cpu:.0f} s CPU, {time.perf_counter() - t0:.0f} s wall")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
