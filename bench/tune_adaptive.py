"""Gain search for the `adaptive` preset on paper task 1 (the same objective and rules as the PID's).

    python bench/tune_adaptive.py            # coordinate search from the preset in configs/ (~3 min CPU)
    python bench/tune_adaptive.py --jobs 1

Coordinates (each on a fixed grid; x and y share every gain):

    kd_xy      kappa_D of eq. (16), horizontal
    k1_xy      kappa_1 of eq. (3) for x_F, y_F
    k1_shape   kappa_1 for alpha_F and rho_F
    k1_beta    kappa_1 for beta_F
    horizon    delay compensation: prediction horizon [s]
    ka         adaptation gain of a1, a2 (kappa_Theta)
    kb         adaptation gain of b1, b2
    kc         adaptation gain of the bias terms c1, c2

Start: the `adaptive` preset as it is in configs/controllers.yaml. Coordinate search: each
coordinate in turn moves to its grid neighbours, the best of (current, neighbours) is kept, and it
keeps walking while that improves; rounds repeat until a whole round changes nothing (seed 0).
Then the four best distinct candidates fly seeds 1 and 2 too, and the best worst-seed RMS wins.

Objective: task-1 RMS payload position error; a crash, an unfinished evaluation window or an
orientation error above 10 deg at any time rejects the candidate (exactly as bench/tune_pid.py).
Seed 0.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare_presets import run_many
from tune_pid import describe, objective

GRIDS: dict[str, tuple[float, ...]] = {
    "kd_xy": (0.3, 0.5, 0.65, 0.8, 1.0, 1.2, 1.5, 2.0, 2.7),
    "k1_xy": (1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0),
    "k1_shape": (0.25, 0.5, 0.75, 1.0, 1.5, 2.0),
    "k1_beta": (0.5, 1.0, 1.5, 2.0, 3.0, 4.0),
    "horizon": (0.05, 0.075, 0.1, 0.125, 0.15, 0.2),
    "ka": (0.0, 0.02, 0.05, 0.1, 0.2),
    "kb": (0.0, 0.1, 0.2, 0.3, 0.5, 1.0),
    "kc": (0.0, 0.1, 0.2, 0.4, 0.8, 1.6),
}
ORDER = tuple(GRIDS)


def from_preset() -> tuple[dict[str, float], object]:
    from groundstation.config import load_controller

    c = load_controller("adaptive")
    g = {
        "kd_xy": c.kappa_d[0],
        "k1_xy": c.kappa_1[0],
        "k1_shape": c.kappa_1[3],
        "k1_beta": c.kappa_1[4],
        "horizon": c.delay_compensation.horizon_s,
        "ka": c.kappa_theta[0],
        "kb": c.kappa_theta[1],
        "kc": c.kappa_theta[6],
    }
    return g, c


def overrides(g: dict[str, float], base) -> dict:
    k1 = list(base.kappa_1)
    k1[0] = k1[1] = g["k1_xy"]
    k1[3] = k1[5] = g["k1_shape"]
    k1[4] = g["k1_beta"]
    kd = list(base.kappa_d)
    kd[0] = kd[1] = g["kd_xy"]
    kt = list(base.kappa_theta)
    kt[0] = kt[2] = g["ka"]
    kt[1] = kt[3] = g["kb"]
    kt[6] = kt[7] = g["kc"]
    return {"kappa_1": k1, "kappa_d": kd, "kappa_theta": kt, "delay_compensation": {"horizon_s": g["horizon"]}}


def fmt(g: dict[str, float]) -> str:
    return " ".join(f"{k}={g[k]:g}" for k in ORDER)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="task1")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--top", type=int, default=4, help="candidates re-flown on the check seeds")
    ap.add_argument("--check-seeds", type=int, nargs="+", default=[1, 2])
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    best, base = from_preset()
    for k, v in best.items():
        if v not in GRIDS[k]:
            GRIDS[k] = tuple(sorted(GRIDS[k] + (v,)))
    cache: dict[tuple, tuple[float, dict]] = {}
    cpu = 0.0

    def evaluate(cands: list[dict[str, float]]) -> list[float]:
        nonlocal cpu
        uniq = {tuple(g[k] for k in ORDER): g for g in cands if tuple(g[k] for k in ORDER) not in cache}
        rows = run_many([(a.task, "adaptive", a.seed, overrides(g, base)) for g in uniq.values()], a.jobs)
        for (key, g), r in zip(uniq.items(), rows):
            cache[key] = (objective(r), r)
            cpu += r["cpu_s"]
            print(f"  {fmt(g)}  ->  {describe(r)}", flush=True)
        return [cache[tuple(g[k] for k in ORDER)][0] for g in cands]

    print(f"start (the adaptive preset): {fmt(best)}")
    best_val = evaluate([best])[0]
    for rnd in range(1, a.rounds + 1):
        changed = False
        for p in ORDER:
            grid = GRIDS[p]
            i0 = grid.index(best[p])
            cands = [dict(best, **{p: grid[j]}) for j in (i0 - 1, i0 + 1) if 0 <= j < len(grid)]
            for g, v in zip(cands, evaluate(cands)):
                if v < best_val - 1e-4:
                    best, best_val, changed = g, v, True
            step = 0 if best[p] == grid[i0] else (1 if grid.index(best[p]) > i0 else -1)
            while step:
                j = grid.index(best[p]) + step
                if not 0 <= j < len(grid):
                    break
                g = dict(best, **{p: grid[j]})
                v = evaluate([g])[0]
                if v < best_val - 1e-4:
                    best, best_val = g, v
                else:
                    break
        print(f"round {rnd}: best {fmt(best)}  RMS {best_val:.4f}")
        if not changed:
            break
    # stage 2: the best distinct candidates again on the check seeds (as bench/tune_pid.py)
    ranked = sorted((v, k) for k, (v, _) in cache.items() if v < float("inf"))[: a.top]
    cands = [dict(zip(ORDER, k)) for _, k in ranked]
    print(f"robustness: the {len(cands)} best candidates on seeds {a.check_seeds}")
    rows = run_many([(a.task, "adaptive", seed, overrides(g, base)) for g in cands for seed in a.check_seeds], a.jobs)
    n_extra = len(rows)
    best_val = float("inf")
    for n, g in enumerate(cands):
        rs = [cache[tuple(g[k] for k in ORDER)][1]] + rows[n * len(a.check_seeds) : (n + 1) * len(a.check_seeds)]
        cpu += sum(r["cpu_s"] for r in rs[1:])
        worst = max(objective(r) for r in rs)
        print(f"  {fmt(g)}  ->  RMS per seed " + " ".join(f"{r['rms']:.4f}" for r in rs) + f"  worst {worst:.4f}")
        if worst < best_val:
            best, best_val = g, worst
    print(f"winner (worst-seed RMS {best_val:.4f}): {fmt(best)}")
    r = cache[tuple(best[k] for k in ORDER)][1]
    print(f"\nRESULT ({len(cache) + n_extra} simulations, {cpu:.0f} s CPU, {time.perf_counter() - t0:.0f} s wall)")
    print(f"  {fmt(best)}")
    print(f"  task-1 {describe(r)}")
    o = overrides(best, base)
    for k in ("kappa_1", "kappa_d", "kappa_theta"):
        print(f"    {k}: {o[k]}")
    print(f"    delay_compensation.horizon_s: {o['delay_compensation']['horizon_s']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
