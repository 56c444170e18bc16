"""Generalization benchmark (issue 7 item 6): random feasible missions, every preset, several pairs.

    python bench/generalize.py --set heldout --n 12 --jobs 2 --json /tmp/generalize.json
    python bench/generalize.py --set tune --n 40 --config bebop2-pair px4-pair x500-pair
    python bench/generalize.py --set heldout --seed 1007 --n 1 --dump /tmp/missions   # one case again

Each case is drawn by :func:`groundstation.mission.generate.generate_case` from its seed and scaled
to the pair config (a mission file's text, checked with ``check_mission`` against the setup's
limits, plus the case's mocap latency and noise), then flown with every preset on the sweep
engine (``groundstation/sweep``, as ``groundstation sweep`` flies a spec with
``missions: [{generated: N}]``), which runs ``groundstation.sim.runner.run_simulation(setup,
seed=seed)`` exactly as ``groundstation sim`` flies it.

Two seed sets, never mixed: TUNING seeds 0-999 (``--set tune``, default first seed 0), for
improving the controller, and HELD-OUT seeds 1000-1999 (``--set heldout``, default first seed
1000), for reporting. ``--seed S`` moves the first seed inside the set; the output says which set
ran.

Printed (and written to ``--json``): per config and preset the crash count (and refused setups),
payload error norm RMS and max percentiles over the missions (p50, p95, max; over the flights
that did not crash), bar yaw and pitch RMS percentiles; the issue's targets for the default
preset; the missions flown to the end with a vehicle's commanded tilt at its limit for over 10 %
of the window (``sat``: a limit cycle can keep the payload error small while the vehicles orbit at
full tilt); and which generator features go with the largest errors: for each feature the geometric
mean of the payload RMS (each normalized by its config's median for that preset) with the feature
over without it (numeric features: above over below their median), and the crash counts.
Runs the flights in at most ``--jobs`` processes (default 2: the machine is shared).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from groundstation.sim.metrics import SUSTAINED_TILT_AT_LIMIT

SETS = {"tune": (0, 1000), "heldout": (1000, 2000)}
"""Seed ranges [first, end) of the tuning and held-out sets."""
DEFAULT_CONFIGS = ("bebop2-pair", "px4-pair")
PRESETS = ("paper", "adaptive", "pid")
TARGETS = {
    "crashes": 0,
    "rms_p50_m": 0.03,
    "rms_p95_m": 0.06,
    "yaw_rms_p95_deg": 3.0,
    "pid_p95_ratio": 2.0,
}
"""Issue 7's targets for the default controller (held-out set, each pair config)."""


# ----------------------------------------------------------------------------------------------
# the cases, flown on the sweep engine (groundstation/sweep)


def _flight(row: dict[str, Any]) -> dict[str, Any]:
    """A sweep row as this benchmark's flight record (the keys of ``flight_summary``)."""
    flight: dict[str, Any] = {"preset": row["preset"]}
    if row["status"] == "refused":
        return flight | {"refused": row["error"]}
    if row["status"] not in ("ok", "crashed"):
        return flight | {"error": row["error"]}
    nan = math.nan
    return flight | {
        "crashed": bool(row["crashed"]),
        "crash_reason": row["crash_reason"],
        "covered": row["covered"],
        "rms": nan if row["payload_rms_m"] is None else row["payload_rms_m"],
        "p95": nan if row["payload_p95_m"] is None else row["payload_p95_m"],
        "max": nan if row["payload_max_m"] is None else row["payload_max_m"],
        "yaw_rms": nan if row["yaw_rms_deg"] is None else row["yaw_rms_deg"],
        "yaw_max": nan if row["yaw_max_deg"] is None else row["yaw_max_deg"],
        "pitch_rms": nan if row["pitch_rms_deg"] is None else row["pitch_rms_deg"],
        "pitch_max": nan if row["pitch_max_deg"] is None else row["pitch_max_deg"],
        "tilt_at_limit": nan if row.get("tilt_at_limit") is None else row["tilt_at_limit"],
        "wall_s": row["wall_s"],
    }


def fly_cases(configs: Sequence[str], seeds: Sequence[int], presets: Sequence[str], jobs: int) -> list[dict[str, Any]]:
    """Generate the case of each seed for each config (here, in order) and fly it with each
    preset on the sweep engine's process pool (``jobs`` workers); one plain record per case."""
    from groundstation.config import load_pair_config
    from groundstation.mission.generate import generate_case
    from groundstation.sweep.engine import run_sweep
    from groundstation.sweep.spec import generated_fields, make_run

    cases: dict[tuple[str, int], dict[str, Any]] = {}
    runs = []
    for seed in seeds:
        for config in configs:
            t0 = time.perf_counter()
            case = generate_case(seed, load_pair_config(config))
            fields = generated_fields(case)
            cases[(config, seed)] = {
                "config": config,
                "seed": seed,
                "mission": case.yaml_text,
                "mocap": {
                    "latency_s": case.pair.simulation.mocap.latency_s,
                    "pos_noise_m": case.pair.simulation.mocap.pos_noise_m,
                    "att_noise_rad": case.pair.simulation.mocap.att_noise_rad,
                },
                "features": dict(case.features),
                "attempts": case.attempts,
                "rejections": list(case.rejections),
                "warnings": list(case.warnings),
                "duration_s": case.mission.duration_s,
                "generate_s": round(time.perf_counter() - t0, 2),
                "flights": [],
            }
            for preset in presets:  # seeded as groundstation sim --seed SEED flies it
                runs.append(
                    make_run(len(runs), mission=f"generated/{seed}", config=config, preset=preset, seed=seed, **fields)
                )
    outcome = run_sweep(runs, workers=max(1, jobs), progress=True)
    for run, row in zip(runs, outcome.rows):
        cases[(run.config, run.mission_seed or 0)]["flights"].append(_flight(row))
    return list(cases.values())


# ----------------------------------------------------------------------------------------------
# statistics


def _ok(f: dict[str, Any]) -> bool:
    """Flown to the end (not refused, no error, no crash)."""
    return "rms" in f and not f["crashed"]


def _pct(values: list[float]) -> dict[str, float]:
    if not values:
        return {"p50": math.nan, "p95": math.nan, "max": math.nan}
    a = np.asarray(values, dtype=float)
    return {"p50": float(np.percentile(a, 50)), "p95": float(np.percentile(a, 95)), "max": float(np.max(a))}


def summarize(cases: list[dict[str, Any]], configs: Sequence[str], presets: Sequence[str]) -> dict[str, Any]:
    """Per config and preset: counts and percentiles over the missions."""
    out: dict[str, Any] = {}
    for config in configs:
        for preset in presets:
            flights = [f for c in cases if c["config"] == config for f in c["flights"] if f["preset"] == preset]
            ok = [f for f in flights if _ok(f)]
            out[f"{config}/{preset}"] = {
                "config": config,
                "preset": preset,
                "n": len(flights),
                "crashes": sum(1 for f in flights if f.get("crashed")),
                "refused": sum(1 for f in flights if "refused" in f),
                "errors": sum(1 for f in flights if "error" in f),
                "crash_reasons": [f["crash_reason"] for f in flights if f.get("crashed")],
                "rms_m": _pct([f["rms"] for f in ok]),
                "max_m": _pct([f["max"] for f in ok]),
                "yaw_rms_deg": _pct([f["yaw_rms"] for f in ok]),
                "pitch_rms_deg": _pct([f["pitch_rms"] for f in ok]),
                # flown to the end with a vehicle's tilt at its limit for over 10 % of the window
                "saturated": [
                    c["seed"]
                    for c in cases
                    if c["config"] == config
                    for f in c["flights"]
                    if f["preset"] == preset and _ok(f) and f.get("tilt_at_limit", 0.0) > SUSTAINED_TILT_AT_LIMIT
                ],
            }
    return out


def feature_effects(cases: list[dict[str, Any]], preset: str) -> list[dict[str, Any]]:
    """For each feature: RMS with / without it (normalized per config), and crashes; worst first."""
    rows = []
    for c in cases:
        f = next((f for f in c["flights"] if f["preset"] == preset), None)
        if f is not None:
            rows.append((c["config"], c["features"], f))
    medians = {}
    for config in {r[0] for r in rows}:
        vals = [f["rms"] for cfg, _, f in rows if cfg == config and _ok(f)]
        medians[config] = float(np.median(vals)) if vals else math.nan
    names = sorted({k for _, feats, _ in rows for k in feats} - {"attempts"})
    effects = []
    for name in names:
        values = np.array([feats.get(name, 0.0) for _, feats, _ in rows], dtype=float)
        binary = set(np.unique(values)) <= {0.0, 1.0}
        cut = 0.5 if binary else float(np.median(values))
        has = values > cut
        if has.all() or not has.any():
            continue

        def stats(mask: np.ndarray) -> tuple[float, int, int]:
            sel = [rows[i] for i in np.flatnonzero(mask)]
            norm = [f["rms"] / medians[cfg] for cfg, _, f in sel if _ok(f) and medians[cfg] > 0]
            crashes = sum(1 for _, _, f in sel if not _ok(f))
            return (float(np.exp(np.mean(np.log(norm)))) if norm else math.nan), crashes, len(sel)

        w, w_crash, w_n = stats(has)
        wo, wo_crash, wo_n = stats(~has)
        effects.append(
            {
                "feature": name if binary else f"{name} > {cut:.3g}",
                "ratio": w / wo if wo > 0 else math.nan,
                "with_n": w_n,
                "with_crashes": w_crash,
                "without_n": wo_n,
                "without_crashes": wo_crash,
            }
        )
    effects.sort(key=lambda e: -float(e["ratio"]) if math.isfinite(float(e["ratio"])) else 0.0)
    return effects


def check_targets(summary: dict[str, Any], configs: Sequence[str], default: str) -> dict[str, Any]:
    """The issue's targets for the default preset, per config: value, target, met."""
    out: dict[str, Any] = {}
    for config in configs:
        s = summary.get(f"{config}/{default}")
        pid = summary.get(f"{config}/pid")
        if s is None:
            continue
        failures = s["crashes"] + s["refused"] + s["errors"]
        rows = {
            "crashes": (failures, TARGETS["crashes"], failures <= TARGETS["crashes"]),
            "rms_p50_m": (s["rms_m"]["p50"], TARGETS["rms_p50_m"], s["rms_m"]["p50"] <= TARGETS["rms_p50_m"]),
            "rms_p95_m": (s["rms_m"]["p95"], TARGETS["rms_p95_m"], s["rms_m"]["p95"] <= TARGETS["rms_p95_m"]),
            "yaw_rms_p95_deg": (
                s["yaw_rms_deg"]["p95"],
                TARGETS["yaw_rms_p95_deg"],
                s["yaw_rms_deg"]["p95"] <= TARGETS["yaw_rms_p95_deg"],
            ),
        }
        if pid is not None and default != "pid":
            ratio = pid["rms_m"]["p95"] / s["rms_m"]["p95"] if s["rms_m"]["p95"] > 0 else math.nan
            rows["pid_p95_ratio"] = (ratio, TARGETS["pid_p95_ratio"], ratio >= TARGETS["pid_p95_ratio"])
        out[config] = {k: {"value": v, "target": t, "met": bool(m)} for k, (v, t, m) in rows.items()}
    return out


# ----------------------------------------------------------------------------------------------
# printing


def _f(x: float, nd: int = 3) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.{nd}f}"


def print_report(report: dict[str, Any], top: int = 8) -> None:
    print(
        f"\nGeneralization benchmark: {report['set'].upper()} set, seeds {report['seeds'][0]}-{report['seeds'][-1]} "
        f"(n = {len(report['seeds'])} per config), {report['date']}"
    )
    print(f"command: {report['command']}\n")
    head = (
        f"{'config':<13} {'preset':<9} {'n':>3} {'crash':>5} {'ref':>3} "
        f"{'rms p50':>8} {'rms p95':>8} {'rms max':>8} {'max p50':>8} {'max p95':>8} {'max max':>8} "
        f"{'yaw p50':>8} {'yaw p95':>8} {'pit p50':>8} {'pit p95':>8} {'sat':>3}"
    )
    print(head + "\n" + "-" * len(head))
    for s in report["summary"].values():
        r, mx, y, p = s["rms_m"], s["max_m"], s["yaw_rms_deg"], s["pitch_rms_deg"]
        print(
            f"{s['config']:<13} {s['preset']:<9} {s['n']:>3} {s['crashes']:>5} {s['refused'] + s['errors']:>3} "
            f"{_f(r['p50']):>8} {_f(r['p95']):>8} {_f(r['max']):>8} {_f(mx['p50']):>8} {_f(mx['p95']):>8} "
            f"{_f(mx['max']):>8} {_f(y['p50'], 2):>8} {_f(y['p95'], 2):>8} {_f(p['p50'], 2):>8} {_f(p['p95'], 2):>8}"
            f" {len(s['saturated']):>3}"
        )
    print(
        "\n(payload error norm [m]: RMS and max per mission, percentiles over missions that did not crash; yaw/pitch RMS [deg];"
        f"\n sat: missions flown to the end with a vehicle's commanded tilt at its limit for over"
        f" {100 * SUSTAINED_TILT_AT_LIMIT:.0f} % of the window)"
    )
    for s in report["summary"].values():
        for reason in s["crash_reasons"]:
            print(f"  crash {s['config']}/{s['preset']}: {reason}")
        if s["saturated"]:
            print(f"  tilt at its limit {s['config']}/{s['preset']}: seeds {', '.join(map(str, s['saturated']))}")
    print(f"\nTargets for the default preset ({report['default_preset']}):")
    for config, rows in report["targets"].items():
        items = ", ".join(
            f"{k} {_f(v['value'], 3)} ({'<=' if k != 'pid_p95_ratio' else '>='} {v['target']:g}) "
            f"{'met' if v['met'] else 'NOT met'}"
            for k, v in rows.items()
        )
        print(f"  {config}: {items}")
    for preset, effects in report["features"].items():
        print(f"\nFeatures with the largest errors, {preset} (RMS with/without, normalized per config; crashes):")
        for e in effects[:top]:
            print(
                f"  {e['feature']:<32} x{_f(e['ratio'], 2):>5}   crashes {e['with_crashes']}/{e['with_n']} with, "
                f"{e['without_crashes']}/{e['without_n']} without"
            )


# ----------------------------------------------------------------------------------------------
# main


def _plain(obj: Any) -> Any:
    """``obj`` with NaN and infinities as None (strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--set", choices=sorted(SETS), default="tune", help="tuning or held-out seeds (default tune)")
    ap.add_argument("--n", type=int, default=12, help="missions per config (default 12)")
    ap.add_argument("--seed", type=int, default=None, help="first seed (default: the set's first)")
    ap.add_argument("--config", nargs="+", default=list(DEFAULT_CONFIGS), help="pair configs (names or paths)")
    ap.add_argument("--presets", nargs="+", default=list(PRESETS), help="controller presets (default all)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--json", type=Path, default=None, help="write the full report here")
    ap.add_argument("--dump", type=Path, default=None, help="write each generated mission file into this directory")
    args = ap.parse_args(argv)

    lo, hi = SETS[args.set]
    first = lo if args.seed is None else args.seed
    if args.n < 1 or not lo <= first or first + args.n > hi:
        print(
            f"error: the {args.set} set is seeds {lo}-{hi - 1}; --seed {first} --n {args.n} leaves it", file=sys.stderr
        )
        return 2
    seeds = list(range(first, first + args.n))
    from groundstation.config import load_controller_presets, load_pair_config
    from groundstation.errors import InputError

    try:
        for config in args.config:
            load_pair_config(config)
        known, default = load_controller_presets()
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    unknown = [p for p in args.presets if p not in known]
    if unknown:
        print(f"error: unknown preset(s) {', '.join(unknown)}; known: {', '.join(known)}", file=sys.stderr)
        return 2

    n_cases = len(seeds) * len(args.config)
    t0 = time.perf_counter()
    cases = fly_cases(args.config, seeds, args.presets, args.jobs)
    cases.sort(key=lambda c: (args.config.index(c["config"]), c["seed"]))

    summary = summarize(cases, args.config, args.presets)
    report = {
        "set": args.set,
        "seeds": seeds,
        "configs": args.config,
        "presets": args.presets,
        "default_preset": default,
        "date": datetime.date.today().isoformat(),
        "command": "python bench/generalize.py " + " ".join(sys.argv[1:] if argv is None else argv),
        "wall_s": round(time.perf_counter() - t0, 1),
        "summary": summary,
        "targets": check_targets(summary, args.config, default),
        "features": {p: feature_effects(cases, p) for p in args.presets},
        "cases": cases,
    }
    print_report(report)
    print(f"\n{n_cases} cases x {len(args.presets)} presets in {report['wall_s']:.0f} s")
    if args.dump is not None:
        args.dump.mkdir(parents=True, exist_ok=True)
        for c in cases:
            (args.dump / f"{Path(c['config']).stem}-{c['seed']}.yaml").write_text(c["mission"], encoding="utf-8")
    if args.json is not None:
        args.json.write_text(json.dumps(_plain(report), indent=1) + "\n", encoding="utf-8")
        print(f"report written to {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
