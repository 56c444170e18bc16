"""Documented gain search for the PID baseline on paper task 1 (then fixed for every task).

    python bench/tune_pid.py              # the search as documented in docs/tuning.md (~5 min CPU, ~3 min wall with 2 jobs)
    python bench/tune_pid.py --jobs 1     # sequential

Every candidate is a run of the sweep engine (``groundstation/sweep``, docs/sweeps.md): paper
task 1, preset ``pid`` with the candidate's gains as preset overrides, flown as ``groundstation
sim`` flies it.

What is tuned (the PID shares the formation and kinematic layers, so their gains are tuned too):

    kp_xy, ki_xy, kd_xy   PID on the velocity error v, horizontal axes (x and y share the gains)
    kp_z,  ki_z,  kd_z    vertical axis
    k1_xy                 kappa_1 of eq. (3) for x_F, y_F
    k1_z                  kappa_1 for z_F
    k1_shape              kappa_1 for alpha_F and rho_F (one common value)
    k1_beta               kappa_1 for beta_F (equal to k1_shape in the coarse grid)

kappa_2 stays I6 (it only sets where tanh saturates), the integral limit (0.3 / 0.5 normalized
command) and the derivative filter (50 ms) stay as they are.

Method: (1) a coarse grid over the dominant gains (kp_xy, k1_xy, k1_shape) with the other gains at
their start values; (2) coordinate search from the best grid point: each gain in turn is moved to its
neighbours on a fixed per-gain grid, the best of (current, neighbours) is kept; rounds repeat until
a whole round changes nothing (at most ``--rounds``); stages 1-2 fly seed 0; (3) the eight best
distinct candidates are flown again on seeds 1 and 2 and the winner is the best worst-seed RMS
among those that pass the constraints on every seed (a candidate near the twist-mode stability
edge can be lucky on one seed).

Objective: RMS of the payload position error norm over task 1's evaluation window. A candidate is
rejected (objective = inf) if it crashes, does not fly the whole window, or lets the bar's
orientation error exceed 10 deg at any time (the paper's orientation 'good tracking' bound; task 1
asks for a constant orientation, and the rejected candidates are the ones whose bar twist mode
(bifilar pendulum, ~1.4 Hz) is driven unstable by soft velocity loops, see docs/tuning.md).
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

MAX_ORIENTATION_DEG = 10.0

GRIDS: dict[str, tuple[float, ...]] = {
    "kp_xy": (0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.3, 1.7, 2.2, 2.7),
    "k1_xy": (0.6, 0.8, 1.0, 1.2, 1.5, 1.8, 2.2, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0),
    "ki_xy": (0.0, 0.1, 0.2, 0.4, 0.8, 1.2, 1.6, 2.4, 3.2),
    "kd_xy": (0.0, 0.025, 0.05, 0.1, 0.2),
    "k1_shape": (0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0),
    "k1_beta": (0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0),
    "kp_z": (1.0, 1.5, 2.0, 3.0, 4.0, 5.0),
    "ki_z": (0.0, 0.2, 0.4, 0.8, 1.6),
    "kd_z": (0.0, 0.025, 0.05, 0.1),
    "k1_z": (1.0, 1.5, 2.0, 3.0, 4.0),
}
START = {
    "kp_xy": 2.7,
    "k1_xy": 2.5,
    "ki_xy": 0.8,
    "kd_xy": 0.1,
    "k1_shape": 2.0,
    "k1_beta": 2.0,
    "kp_z": 3.0,
    "ki_z": 0.8,
    "kd_z": 0.05,
    "k1_z": 3.0,
}  # the preset before the search
COARSE_KP = (0.0, 0.1, 0.2, 0.4, 0.8, 1.3, 2.7)
COARSE_K1 = (2.5, 3.0, 4.0)
COARSE_SHAPE = (0.5, 2.0)
ORDER = ("kp_xy", "k1_xy", "ki_xy", "kd_xy", "k1_shape", "k1_beta", "kp_z", "ki_z", "kd_z", "k1_z")


def _mission(task: str) -> str:
    """A paper task by name (``task1``), else any mission path or shipped name."""
    return task if "/" in task or task.endswith(".yaml") else f"paper/{task}"


def _result(row: dict[str, Any]) -> dict[str, Any]:
    """A sweep row as the search's result (a refused or failed flight counts as a crash)."""
    flown = row["status"] in ("ok", "crashed")

    def num(key: str) -> float:
        return math.nan if row.get(key) is None else float(row[key])

    return {
        "crashed": bool(row["crashed"]) if flown else True,
        "crash_reason": row["crash_reason"] if flown else f"{row['status']}: {row['error']}",
        "covered": num("covered") if flown else 0.0,
        "rms": num("payload_rms_m"),
        "max": num("payload_max_m"),
        "yaw_rms": num("yaw_rms_deg"),
        "yaw_max": num("yaw_max_deg"),
        "pitch_max": num("pitch_max_deg"),
        "cpu_s": num("cpu_s") if row.get("cpu_s") is not None else 0.0,
    }


def run_many(jobs: list[tuple[str, str, int, dict]], n_proc: int = 2) -> list[dict[str, Any]]:
    """Fly ``(task, preset, seed, overrides)`` for every tuple on the sweep engine (groundstation/sweep),
    in at most ``n_proc`` processes; results in the order given."""
    from groundstation.sweep.engine import run_sweep
    from groundstation.sweep.spec import make_run

    runs: dict[str, Any] = {}
    ids = []
    for task, preset, seed, ov in jobs:
        run = make_run(len(runs), mission=_mission(task), preset=preset, seed=seed, overrides=ov)
        runs.setdefault(run.run_id, run)
        ids.append(run.run_id)
    unique = list(runs.values())
    rows = run_sweep(unique, workers=max(1, n_proc)).rows if unique else []
    by_id = {r["run_id"]: _result(r) for r in rows}
    return [by_id[i] for i in ids]


def overrides(g: dict[str, float]) -> dict:
    s = g["k1_shape"]
    return {
        "kappa_1": [g["k1_xy"], g["k1_xy"], g["k1_z"], s, g["k1_beta"], s],
        "pid": {
            "kp": [g["kp_xy"], g["kp_xy"], g["kp_z"]],
            "ki": [g["ki_xy"], g["ki_xy"], g["ki_z"]],
            "kd": [g["kd_xy"], g["kd_xy"], g["kd_z"]],
        },
    }


def objective(r: dict) -> float:
    if r["crashed"] or r["covered"] < 0.99:
        return float("inf")
    if max(r["yaw_max"], r["pitch_max"]) > MAX_ORIENTATION_DEG:
        return float("inf")
    return float(r["rms"])


class Search:
    def __init__(self, task: str, seed: int, jobs: int) -> None:
        self.task, self.seed, self.jobs = task, seed, jobs
        self.cache: dict[tuple, tuple[float, dict]] = {}
        self.extra: dict[tuple, tuple[float, dict]] = {}  # (candidate key, seed) -> result, other seeds
        self.cpu = 0.0

    @property
    def n_runs(self) -> int:
        return len(self.cache) + len(self.extra)

    def key(self, g: dict[str, float]) -> tuple:
        return tuple(g[k] for k in ORDER)

    def evaluate(self, cands: list[dict[str, float]]) -> list[float]:
        todo = [g for g in cands if self.key(g) not in self.cache]
        uniq = {self.key(g): g for g in todo}
        rows = run_many([(self.task, "pid", self.seed, overrides(g)) for g in uniq.values()], self.jobs)
        for (k, g), r in zip(uniq.items(), rows):
            self.cache[k] = (objective(r), r)
            self.cpu += r["cpu_s"]
            print(f"  {fmt(g)}  ->  {describe(r)}", flush=True)
        return [self.cache[self.key(g)][0] for g in cands]


def robustness_stage(s: Search, top: int, seeds: list[int]) -> dict[str, float]:
    """Stage 3: the ``top`` best distinct candidates of stages 1-2 flown again on ``seeds``; the
    winner is the best worst-seed RMS among those that pass the constraints on every seed.

    Why: near the stability edge of the bar's twist mode one seed can be lucky (measured: a
    candidate at 0.023 m on seed 0 gave 0.057-0.068 m and a 10.6 deg twist on seeds 1-2)."""
    ranked = sorted((v, k) for k, (v, _) in s.cache.items() if v < float("inf"))[:top]
    cands = [dict(zip(ORDER, k)) for _, k in ranked]
    print(f"stage 3: the {len(cands)} best candidates on seeds {seeds}")
    jobs = [(s.task, "pid", seed, overrides(g)) for g in cands for seed in seeds]
    rows = run_many(jobs, s.jobs)
    best, best_val = cands[0], float("inf")
    for n, g in enumerate(cands):
        rs = [s.cache[s.key(g)][1]] + rows[n * len(seeds) : (n + 1) * len(seeds)]
        for seed, r in zip(seeds, rs[1:]):
            s.extra[(s.key(g), seed)] = (objective(r), r)
            s.cpu += r["cpu_s"]
        worst = max(objective(r) for r in rs)
        print(
            f"  {fmt(g)}  ->  RMS per seed "
            + " ".join(f"{r['rms']:.4f}" for r in rs)
            + f"  worst {worst:.4f}"
            + ("" if worst < float("inf") else " (rejected on some seed)")
        )
        if worst < best_val:
            best, best_val = g, worst
    print(f"stage 3 winner (worst-seed RMS {best_val:.4f}): {fmt(best)}")
    return best


def fmt(g: dict[str, float]) -> str:
    return " ".join(f"{k}={g[k]:g}" for k in ORDER)


def describe(r: dict) -> str:
    obj = objective(r)
    why = ""
    if r["crashed"]:
        why = f" CRASH {r['crash_reason']}"
    elif max(r["yaw_max"], r["pitch_max"]) > MAX_ORIENTATION_DEG:
        why = f" REJECTED orientation max {max(r['yaw_max'], r['pitch_max']):.1f} deg"
    return (
        f"RMS {r['rms']:.4f} max {r['max']:.3f} yaw rms/max {r['yaw_rms']:.1f}/{r['yaw_max']:.1f}"
        f"{why}{'' if obj < float('inf') else ' (inf)'}"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="task1")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--top", type=int, default=8, help="candidates re-flown on the check seeds")
    ap.add_argument("--check-seeds", type=int, nargs="+", default=[1, 2])
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    s = Search(a.task, a.seed, a.jobs)

    print(f"start (the preset before the search): {fmt(START)}")
    s.evaluate([START])
    print(f"stage 1: coarse grid kp_xy x k1_xy x k1_shape = {COARSE_KP} x {COARSE_K1} x {COARSE_SHAPE}")
    grid = [
        dict(START, kp_xy=kp, k1_xy=k1, k1_shape=sh, k1_beta=sh)
        for sh in COARSE_SHAPE
        for kp in COARSE_KP
        for k1 in COARSE_K1
    ]
    vals = s.evaluate(grid)
    n1 = len(COARSE_K1)
    for m, sh in enumerate(COARSE_SHAPE):
        print(f"\n  k1_shape = {sh:g}: RMS [m] (inf = rejected)   k1_xy: " + " ".join(f"{k1:>6g}" for k1 in COARSE_K1))
        for i, kp in enumerate(COARSE_KP):
            base = (m * len(COARSE_KP) + i) * n1
            print(f"  kp_xy = {kp:<5g}{'':33s}" + " ".join(f"{vals[base + j]:6.3f}" for j in range(n1)))
    best = min([START] + grid, key=lambda g: s.cache[s.key(g)][0])
    best_val = s.cache[s.key(best)][0]
    print(f"\nbest grid point: {fmt(best)}  RMS {best_val:.4f}")

    print("stage 2: coordinate search")
    for rnd in range(1, a.rounds + 1):
        changed = False
        for p in ORDER:
            grid_p = GRIDS[p]
            i = grid_p.index(best[p])
            cands = [dict(best, **{p: grid_p[j]}) for j in (i - 1, i + 1) if 0 <= j < len(grid_p)]
            vals = s.evaluate(cands)
            for g, v in zip(cands, vals):
                if v < best_val - 1e-4:  # a real improvement, not a tie in the 4th decimal
                    best, best_val, changed = g, v, True
            # keep walking in the improving direction
            while changed and best[p] != grid_p[i]:
                j = grid_p.index(best[p]) + (1 if grid_p.index(best[p]) > i else -1)
                i = grid_p.index(best[p])
                if not 0 <= j < len(grid_p):
                    break
                g = dict(best, **{p: grid_p[j]})
                v = s.evaluate([g])[0]
                if v < best_val - 1e-4:
                    best, best_val = g, v
                else:
                    break
        print(f"round {rnd}: best {fmt(best)}  RMS {best_val:.4f}")
        if not changed:
            break

    best = robustness_stage(s, a.top, a.check_seeds)
    r = s.cache[s.key(best)][1]
    print(f"\nRESULT ({s.n_runs} simulations, {s.cpu:.0f} s CPU, {time.perf_counter() - t0:.0f} s wall)")
    print(f"  {fmt(best)}")
    print(f"  task-1 {describe(r)}")
    o = overrides(best)
    print("  preset:")
    print(f"    kappa_1: {o['kappa_1']}")
    for k in ("kp", "ki", "kd"):
        print(f"    pid.{k}: {o['pid'][k]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
