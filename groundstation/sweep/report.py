"""The report of a sweep: success and error percentiles per preset, the worst combinations, a histogram.

:func:`build_report` turns the rows of a result table into plain data (``report.json``):

* ``presets``: per preset, side by side: flights, successes (flown to the end without a crash),
  the success rate, crashes, refused and failed flights, and over the successful flights the
  payload error norm RMS p50 / p95 / max [m], the payload max error p95 [m] and the bar yaw RMS
  p95 [deg];
* ``cases``: the same per mission, config and preset when the sweep has more than one of those;
* ``effects``: per preset, each varied parameter (and generated-mission feature): the geometric
  mean of the payload RMS of the flights above its median over those below (a choice or 0/1
  feature: present over absent), with the failures on each side; worst first;
* ``combinations``: per preset, the pairs of the strongest parameters: the quadrant (each above or
  below its median) whose flights have the largest errors, against all flights;
* ``worst``: per preset, the worst flights (failures first, then by payload RMS) with their varied
  parameters and run ids, to fly again with ``groundstation sim``.

:func:`markdown` renders it (``report.md``, and what ``groundstation sweep`` prints);
:func:`histogram` draws ``histogram.png`` (payload RMS per preset) when matplotlib imports.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from groundstation.sweep.flight import STATUS_CRASHED, STATUS_DIED, STATUS_ERROR, STATUS_OK, STATUS_REFUSED
from groundstation.sweep.results import METRIC_COLUMNS, RUN_COLUMNS

TOP_EFFECTS = 8
TOP_COMBINATIONS = 5
TOP_WORST = 5
MIN_SIDE = 2
"""Fewest flights on each side of a split for it to be reported."""


def _ok(row: dict[str, Any]) -> bool:
    return row.get("status") == STATUS_OK and row.get("payload_rms_m") is not None


def _pct(values: Sequence[float], q: float) -> float | None:
    return float(np.percentile(np.asarray(values, dtype=float), q)) if values else None


def _stats(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in rows if _ok(r)]
    rms = [float(r["payload_rms_m"]) for r in ok]
    mx = [float(r["payload_max_m"]) for r in ok if r.get("payload_max_m") is not None]
    yaw = [float(r["yaw_rms_deg"]) for r in ok if r.get("yaw_rms_deg") is not None]
    n = len(rows)
    return {
        "flights": n,
        "ok": len(ok),
        "success_rate": len(ok) / n if n else None,
        "crashed": sum(1 for r in rows if r.get("status") == STATUS_CRASHED),
        "refused": sum(1 for r in rows if r.get("status") == STATUS_REFUSED),
        "failed": sum(1 for r in rows if r.get("status") in (STATUS_ERROR, STATUS_DIED)),
        "payload_rms_m": {"p50": _pct(rms, 50), "p95": _pct(rms, 95), "max": max(rms) if rms else None},
        "payload_max_m": {"p95": _pct(mx, 95)},
        "yaw_rms_deg": {"p95": _pct(yaw, 95)},
    }


def _varied_columns(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Parameter and feature columns that take more than one value."""
    fixed = set(RUN_COLUMNS) | set(METRIC_COLUMNS)
    names: list[str] = []
    for r in rows:
        for k in r:
            if k not in fixed and k not in names:
                names.append(k)
    out = []
    for k in names:
        values = {r.get(k) for r in rows if r.get(k) is not None}
        if len(values) > 1:
            out.append(k)
    return out


def _split(rows: Sequence[dict[str, Any]], column: str) -> tuple[np.ndarray, str] | None:
    """Which rows are 'high' in ``column`` and how to say it, or None if it does not split them."""
    values = np.array([np.nan if r.get(column) is None else float(r[column]) for r in rows])
    known = values[~np.isnan(values)]
    if known.size == 0:
        return None
    uniq = np.unique(known)
    if uniq.size < 2:
        return None
    binary = set(uniq.tolist()) <= {0.0, 1.0}
    cut = 0.5 if binary else float(np.median(known))
    if not binary and cut >= uniq[-1]:  # most flights at the top value: split below it
        cut = 0.5 * (uniq[-2] + uniq[-1])
    high = values > cut
    if int(high.sum()) < MIN_SIDE or int((~high).sum()) < MIN_SIDE:
        return None
    label = column if binary else f"{column} > {cut:.4g}"
    return high, label


def _side(rows: Sequence[dict[str, Any]], mask: np.ndarray) -> dict[str, Any]:
    sel = [rows[int(i)] for i in np.flatnonzero(mask)]
    rms = [float(r["payload_rms_m"]) for r in sel if _ok(r) and float(r["payload_rms_m"]) > 0.0]
    return {
        "n": len(sel),
        "failed": sum(1 for r in sel if not _ok(r)),
        "gmean_rms_m": float(np.exp(np.mean(np.log(rms)))) if rms else None,
    }


def _ratio(a: dict[str, Any], b: dict[str, Any]) -> float | None:
    if a["gmean_rms_m"] is None or b["gmean_rms_m"] is None or b["gmean_rms_m"] <= 0:
        return None
    return float(a["gmean_rms_m"] / b["gmean_rms_m"])


def _badness(e: dict[str, Any]) -> tuple[float, float]:
    """Sort key, worst first: more failures on the bad side, then the larger error ratio."""
    with_ = e.get("with") or e.get("quadrant") or {}
    fail = with_.get("failed", 0) / max(1, with_.get("n", 1))
    ratio = e.get("ratio")
    return (-fail, -(ratio if ratio is not None else 0.0))


def effects(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> list[dict[str, Any]]:
    """Per varied column: flights above its median against below (module docstring), worst first."""
    out = []
    for col in columns:
        s = _split(rows, col)
        if s is None:
            continue
        high, label = s
        hi, lo = _side(rows, high), _side(rows, ~high)
        r = _ratio(hi, lo)
        if r is not None and r < 1.0:  # say it the way that is worse
            lo_label = label.replace(" > ", " <= ") if " > " in label else f"not {label}"
            out.append({"parameter": col, "when": lo_label, "ratio": 1.0 / r, "with": lo, "without": hi})
        else:
            out.append({"parameter": col, "when": label, "ratio": r, "with": hi, "without": lo})
    out.sort(key=_badness)
    return out


def combinations(rows: Sequence[dict[str, Any]], strongest: Sequence[str]) -> list[dict[str, Any]]:
    """For each pair of ``strongest`` columns, its worst quadrant against every flight."""
    everything = _side(rows, np.ones(len(rows), dtype=bool))
    out = []
    for a, b in itertools.combinations(strongest, 2):
        sa, sb = _split(rows, a), _split(rows, b)
        if sa is None or sb is None:
            continue
        worst: dict[str, Any] | None = None
        for ha, hb in itertools.product((True, False), repeat=2):
            mask = (sa[0] == ha) & (sb[0] == hb)
            if not mask.any():
                continue
            side = _side(rows, mask)
            labels = [_quadrant_label(s[1], h) for s, h in ((sa, ha), (sb, hb))]
            item = {"when": " and ".join(labels), "quadrant": side, "ratio": _ratio(side, everything)}
            if worst is None or _badness(item) < _badness(worst):
                worst = item
        if worst is not None:
            out.append(worst)
    out.sort(key=_badness)
    return out[:TOP_COMBINATIONS]


def _quadrant_label(label: str, high: bool) -> str:
    if high:
        return label
    return label.replace(" > ", " <= ") if " > " in label else f"not {label}"


def worst_flights(rows: Sequence[dict[str, Any]], varied: Sequence[str]) -> list[dict[str, Any]]:
    def key(r: dict[str, Any]) -> tuple[int, float]:
        return (0 if not _ok(r) else 1, -(float(r["payload_rms_m"]) if _ok(r) else 0.0))

    out = []
    for r in sorted(rows, key=key)[:TOP_WORST]:
        out.append(
            {
                "run_id": r["run_id"],
                "mission": r["mission"],
                "config": r["config"],
                "seed": r["seed"],
                "status": r["status"],
                "payload_rms_m": r.get("payload_rms_m"),
                "error": r.get("error") or r.get("crash_reason"),
                "parameters": {k: r.get(k) for k in varied if not k.startswith("feature_")},
            }
        )
    return out


def build_report(rows: Sequence[dict[str, Any]], *, name: str = "sweep", wall_s: float | None = None) -> dict[str, Any]:
    """The report of a result table (module docstring); plain data."""
    presets: list[str] = []
    for r in rows:
        if r["preset"] not in presets:
            presets.append(r["preset"])
    by_preset = {p: [r for r in rows if r["preset"] == p] for p in presets}
    varied = _varied_columns(rows)
    report: dict[str, Any] = {
        "name": name,
        "flights": len(rows),
        "wall_s": wall_s,
        "varied": varied,
        "presets": {p: _stats(rs) for p, rs in by_preset.items()},
    }
    keys: list[tuple[str, str]] = []
    for r in rows:
        k = ("generated" if str(r["mission"]).startswith("generated/") else r["mission"], r["config"])
        if k not in keys:
            keys.append(k)
    if len(keys) > 1:
        report["cases"] = [
            {"mission": m, "config": c, "preset": p}
            | _stats(
                [
                    r
                    for r in by_preset[p]
                    if r["config"] == c
                    and ("generated" if str(r["mission"]).startswith("generated/") else r["mission"]) == m
                ]
            )
            for m, c in keys
            for p in presets
        ]
    report["effects"] = {p: effects(rs, varied)[:TOP_EFFECTS] for p, rs in by_preset.items()}
    report["combinations"] = {
        p: combinations(rs, [e["parameter"] for e in report["effects"][p][:6]]) for p, rs in by_preset.items()
    }
    report["worst"] = {p: worst_flights(rs, varied) for p, rs in by_preset.items()}
    return report


# ----------------------------------------------------------------------------------------------
# rendering


def _f(x: Any, nd: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{nd}f}"


def _side_text(s: dict[str, Any]) -> str:
    return f"{s['failed']}/{s['n']} failed"


def markdown(report: dict[str, Any]) -> str:
    """The report as Markdown (``report.md``; also what the command prints)."""
    lines = [f"# Sweep {report['name']}: {report['flights']} flights", ""]
    if report.get("wall_s") is not None:
        lines += [f"Wall time {report['wall_s']:.0f} s.", ""]
    lines += [
        "Success: flown to the end without a crash. Errors over the successful flights: payload error "
        "norm RMS [m] (percentiles over flights), payload max error p95 [m], bar yaw RMS p95 [deg].",
        "",
    ]
    head = "| | " + " | ".join(report["presets"]) + " |"
    lines += [head, "|---|" + "---:|" * len(report["presets"])]
    table: list[tuple[str, Callable[[dict[str, Any]], str]]] = [
        ("flights", lambda s: str(s["flights"])),
        ("success rate", lambda s: "-" if s["success_rate"] is None else f"{100 * s['success_rate']:.1f} %"),
        ("crashed / refused / failed", lambda s: f"{s['crashed']} / {s['refused']} / {s['failed']}"),
        ("payload RMS p50 [m]", lambda s: _f(s["payload_rms_m"]["p50"])),
        ("payload RMS p95 [m]", lambda s: _f(s["payload_rms_m"]["p95"])),
        ("payload RMS max [m]", lambda s: _f(s["payload_rms_m"]["max"])),
        ("payload max p95 [m]", lambda s: _f(s["payload_max_m"]["p95"])),
        ("yaw RMS p95 [deg]", lambda s: _f(s["yaw_rms_deg"]["p95"], 2)),
    ]
    for label, fmt in table:
        lines.append(f"| {label} | " + " | ".join(fmt(s) for s in report["presets"].values()) + " |")
    if report.get("cases"):
        lines += [
            "",
            "## Per mission and config",
            "",
            "| mission | config | preset | flights | success | RMS p50 | RMS p95 | RMS max | yaw p95 |",
            "|---|---|---|---:|---:|---:|---:|---:|---:|",
        ]
        for c in report["cases"]:
            rate = "-" if c["success_rate"] is None else f"{100 * c['success_rate']:.0f} %"
            r = c["payload_rms_m"]
            lines.append(
                f"| {c['mission']} | {c['config']} | {c['preset']} | {c['flights']} | {rate} | {_f(r['p50'])} | "
                f"{_f(r['p95'])} | {_f(r['max'])} | {_f(c['yaw_rms_deg']['p95'], 2)} |"
            )
    lines += ["", "## What makes the errors worst", ""]
    if not report["varied"]:
        lines.append("Nothing varies between the flights of a preset but the seed.")
    elif not any(report["effects"].values()):
        lines.append(f"Too few flights to split them by parameter (at least {MIN_SIDE} on each side of a median).")
    for p, effs in report["effects"].items():
        if not effs:
            continue
        lines += [
            f"**{p}**: payload RMS (geometric mean) of the flights where the condition holds over the others; failures",
            "",
        ]
        for e in effs:
            lines.append(
                f"- {e['when']}: x{_f(e['ratio'], 2)} ({_side_text(e['with'])}; others {_side_text(e['without'])})"
            )
        combos = report["combinations"].get(p) or []
        if combos:
            lines += ["", f"Worst combinations ({p}), against all its flights:", ""]
            for c in combos:
                lines.append(f"- {c['when']}: x{_f(c['ratio'], 2)} ({_side_text(c['quadrant'])})")
        lines.append("")
    lines += ["## Worst flights", ""]
    for p, worst in report["worst"].items():
        for w in worst:
            params = ", ".join(f"{k} {v:g}" for k, v in w["parameters"].items() if isinstance(v, (int, float)))
            what = w["status"] if w["status"] != STATUS_OK else f"RMS {_f(w['payload_rms_m'])} m"
            why = f" ({w['error']})" if w.get("error") else ""
            lines.append(f"- {p} `{w['run_id']}` {w['mission']} {w['config']} seed {w['seed']}: {what}{why}; {params}")
    if report.get("figure"):
        lines += ["", f"![payload RMS per preset]({report['figure']})"]
    elif report.get("figure_note"):
        lines += ["", report["figure_note"]]
    return "\n".join(lines) + "\n"


def histogram(rows: Sequence[dict[str, Any]], path: Path) -> str | None:
    """Draw the payload RMS histogram per preset into ``path``; None, or why it was not drawn."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return "No figure: matplotlib is not installed (pip install matplotlib)."
    presets: list[str] = []
    for r in rows:
        if r["preset"] not in presets:
            presets.append(r["preset"])
    values = {p: [float(r["payload_rms_m"]) for r in rows if r["preset"] == p and _ok(r)] for p in presets}
    everything = [v for vs in values.values() for v in vs if v > 0]
    if not everything:
        return "No figure: no flight was flown to the end."
    lo, hi = min(everything), max(everything)
    if hi <= lo:
        hi = lo * 1.01 + 1e-9
    bins = [float(b) for b in np.geomspace(lo, hi, 30)]
    fig, ax = plt.subplots(figsize=(7, 4))
    for p in presets:
        failed = sum(1 for r in rows if r["preset"] == p and not _ok(r))
        ax.hist(values[p], bins=bins, alpha=0.55, label=f"{p} ({len(values[p])} ok, {failed} failed)")
    ax.set_xscale("log")
    ax.set_xlabel("payload error norm RMS per flight [m]")
    ax.set_ylabel("flights")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return None


def write_report(
    rows: Sequence[dict[str, Any]], out_dir: Path, *, name: str, wall_s: float | None = None
) -> dict[str, Any]:
    """``report.json``, ``report.md`` and ``histogram.png`` in ``out_dir``; the report."""
    import json

    report = build_report(rows, name=name, wall_s=wall_s)
    note = histogram(rows, out_dir / "histogram.png")
    if note is None:
        report["figure"] = "histogram.png"
    else:
        report["figure_note"] = note
    (out_dir / "report.json").write_text(json.dumps(report, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    (out_dir / "report.md").write_text(markdown(report), encoding="utf-8")
    return report
