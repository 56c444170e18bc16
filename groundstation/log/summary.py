"""The summary of a flight log (``groundstation log``) and a table of several (``compare``).

:func:`summarize` computes from a log what ``groundstation sim --json`` reports of a flight,
with the very functions the simulator uses (:mod:`groundstation.sim.metrics`), plus what only a
log shows: the phases, the events, whether the log is complete, and for a live flight the link
events, failsafes and the rate of the control cycles. The mission comes from the log's
``mission.yaml`` (its evaluation window, added masses, trajectory); if that does not load (a
scenario file named relative to where the mission was), the mission without its scenario file,
and failing that the whole mission phase.

Figures the log cannot give (a simulation's seed, its wall time) are taken from the log's
``metrics.json`` when there is one, and listed under ``from_metrics_json``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rich import box
from rich.console import Group
from rich.markup import escape
from rich.table import Table

from groundstation.errors import InputError
from groundstation.log.reader import FlightLogData
from groundstation.mission.events import AddMass
from groundstation.mission.flightplan import PHASE_CODES, Phase
from groundstation.mission.loader import Mission
from groundstation.sim import metrics as M

FROM_METRICS_JSON = ("seed", "wall_time_s", "real_time_factor")
"""Keys of ``sim --json`` that only the simulator knows: copied from a log's ``metrics.json``."""

_CODE_PHASE = {code: phase for phase, code in PHASE_CODES.items()}
_ADD_MASS = re.compile(r"event: add ([0-9.]+) g at ([+-]?[0-9.]+) m on the bar at t=([0-9.eE+-]+) s")
_CRASH = re.compile(r"CRASH \(([^)]*)\): (.*)")
_LINK = re.compile(r"^(\S+): link (up|LOST)$")


@dataclass(frozen=True)
class LoggedMission:
    """What the summary takes from the logged mission file.

    Attributes:
        mission: the mission as loaded (None: it did not load).
        note: how it was loaded, or why not (None: loaded as it is).
    """

    mission: Mission | None
    note: str | None = None


def logged_mission(data: FlightLogData) -> LoggedMission:
    """Load the log's ``mission.yaml`` (without a scenario file it names, if that is not found)."""
    import yaml

    from groundstation import schema
    from groundstation.mission.loader import load_mission, mission_from_node

    path = data.directory / "mission.yaml"
    if data.mission_text is None:
        return LoggedMission(None, "no mission.yaml in the log: the whole mission phase is evaluated")
    try:
        return LoggedMission(load_mission(path))
    except InputError as exc:
        first = str(exc)
    try:
        plain = yaml.safe_load(data.mission_text)
        if isinstance(plain, dict) and isinstance(plain.get("scenario"), str):
            plain.pop("scenario")
            return LoggedMission(
                mission_from_node(schema.to_node(plain), str(path)), f"loaded without its scenario file ({first})"
            )
    except (InputError, ValueError, yaml.YAMLError):
        pass
    return LoggedMission(None, f"does not load ({first}): the whole mission phase is evaluated")


def evaluation_window(data: FlightLogData, mission: Mission | None) -> tuple[float, float]:
    """The mission's evaluation window (mission clock [s]); without a mission, the span of the
    mission phase in the log (or of the whole log)."""
    if mission is not None:
        return mission.evaluation_start_s, mission.evaluation_end_s
    mt = data.series.get("mission_t_s", np.zeros(0))
    if data.has("phase_1"):
        in_mission = mt[data.series["phase_1"] == PHASE_CODES[Phase.MISSION]]
        if in_mission.size:
            mt = in_mission
    mt = mt[np.isfinite(mt)]
    return (float(mt.min()), float(mt.max())) if mt.size else (0.0, 0.0)


def summarize(data: FlightLogData) -> dict[str, Any]:
    """The summary of one flight log (the keys of ``sim --json`` that a log gives, and more)."""
    lm = logged_mission(data)
    mission = lm.mission
    series = data.series
    metrics_json = data.metrics or {}
    ctrl = data.controller()
    t = series.get("t_s", np.zeros(0))
    mt = series.get("mission_t_s", np.zeros(0))
    window = evaluation_window(data, mission)
    crash = _crash(data)
    result: dict[str, Any] = {
        "log": str(data.directory),
        "source": "simulation" if data.simulated else "live",
        "complete": data.complete,
        "truncated_reason": data.truncated_reason,
        "mission": mission.name if mission is not None else metrics_json.get("mission", data.name),
        "mission_file": metrics_json.get("mission_file", str(data.directory / "mission.yaml")),
        "mission_note": lm.note,
        "controller": ctrl.get("name", metrics_json.get("controller")),
    }
    from_json = [k for k in FROM_METRICS_JSON if k in metrics_json]
    result.update({k: metrics_json[k] for k in from_json})
    last_t = float(t[-1]) if t.size else 0.0
    if data.simulated:
        result["sim_time_s"] = metrics_json.get("sim_time_s", round(last_t, 3))
        if "sim_time_s" in metrics_json:
            from_json.append("sim_time_s")
    else:
        result["flight_time_s"] = round(last_t, 3)
    result["crashed"] = crash is not None
    result["crash_reason"] = crash
    result.update(M.tracking_metrics(series, window))
    result["tilt_at_limit"] = M.tilt_at_limit(series, window, _max_tilts_rad(data))
    result["max_payload_accel_des_mps2"] = (
        round(float(_max_accel(mission)), 3) if mission is not None else round(desired_acceleration_max(data), 3)
    )
    ratio = _weight_ratio(data)
    if ratio is not None:
        result["weight_ratio"] = ratio
    elif "weight_ratio" in metrics_json:
        result["weight_ratio"] = metrics_json["weight_ratio"]
        from_json.append("weight_ratio")
    result["control_rate_hz"] = cycle_rate(t)["mean_hz"]
    theta = [
        np.array([series[f"theta{i}_{n}_1"] for n in data.theta_names(i)]).reshape(len(data.theta_names(i)), -1)
        for i in range(2)
    ]
    result["params_initial"] = [
        M.named_params(data.theta_names(i), th[:, 0] if th.shape[1] else []) for i, th in enumerate(theta)
    ]
    result["params_final"] = [
        M.named_params(data.theta_names(i), th[:, -1] if th.shape[1] else []) for i, th in enumerate(theta)
    ]
    recoveries = M.mass_event_recovery(mt, series.get("payload_error_norm_m", np.zeros(0)), mass_events(data, lm))
    if recoveries:
        result["mass_event_recovery"] = recoveries
    result["landed"] = crash is None and any(e.text.startswith("touchdown") for e in data.events)
    result["rows"] = data.rows
    result["phases"] = phase_spans(data)
    result["events"] = [{"t_s": e.t_s, "text": e.text} for e in data.events]
    if not data.simulated:
        result["link"] = link_statistics(data)
    result["from_metrics_json"] = from_json
    return result


def phase_spans(data: FlightLogData) -> list[dict[str, Any]]:
    """Each phase flown, in order: ``phase``, ``start_s`` and ``end_s`` (plan clock [s]; the end is
    the start of the next phase, or the last cycle)."""
    if not (data.has("phase_1") and data.has("t_s")) or data.rows == 0:
        return []
    codes = data.series["phase_1"]
    t = data.series["t_s"]
    change = np.flatnonzero(np.diff(codes) != 0) + 1
    starts = np.concatenate(([0], change))
    spans = []
    for k, i in enumerate(starts):
        end = float(t[starts[k + 1]]) if k + 1 < len(starts) else float(t[-1])
        phase = _CODE_PHASE.get(int(codes[i])) if np.isfinite(codes[i]) else None
        spans.append(
            {
                "phase": phase.value if phase is not None else f"code {codes[i]:g}",
                "start_s": round(float(t[i]), 3),
                "end_s": round(end, 3),
            }
        )
    return spans


def mass_events(data: FlightLogData, lm: LoggedMission | None = None) -> list[AddMass]:
    """The added masses of the flight: the mission's (exact), plus any the events log names that
    the mission does not have (a scenario given on the command line or not loaded)."""
    lm = lm if lm is not None else logged_mission(data)
    mission = [ev for ev in (lm.mission.events if lm.mission is not None else ()) if isinstance(ev, AddMass)]
    extra = []
    for e in data.events:
        m = _ADD_MASS.match(e.text)
        if m is None:
            continue
        mass_kg, offset_m, t_s = float(m.group(1)) / 1000.0, float(m.group(2)), float(m.group(3))
        if not any(abs(ev.t_s - t_s) < 1e-3 * max(1.0, t_s) and abs(ev.mass_kg - mass_kg) < 6e-4 for ev in mission):
            extra.append(AddMass(t_s=t_s, offset_m=offset_m, mass_kg=mass_kg))
    return sorted(mission + extra, key=lambda ev: ev.t_s)


def cycle_rate(t_s: np.ndarray) -> dict[str, Any]:
    """Rate of the control cycles from their times [s]: ``mean_hz`` (3 decimals), the median and
    longest period [s] and the number of gaps longer than twice the median period."""
    t = np.asarray(t_s, dtype=float)
    t = t[np.isfinite(t)]
    if t.size < 2 or t[-1] <= t[0]:
        return {"mean_hz": None, "median_period_s": None, "max_period_s": None, "gaps": 0}
    dt = np.diff(t)
    med = float(np.median(dt))
    return {
        "mean_hz": round((t.size - 1) / float(t[-1] - t[0]), 3),
        "median_period_s": round(med, 5),
        "max_period_s": round(float(np.max(dt)), 4),
        "gaps": int(np.count_nonzero(dt > 2.0 * med)),
    }


def link_statistics(data: FlightLogData) -> dict[str, Any]:
    """What a live log tells of the links: per vehicle the ``link up`` / ``link LOST`` events,
    the failsafes and aborts, and the control-cycle rate."""
    links: dict[str, dict[str, Any]] = {}
    for e in data.events:
        m = _LINK.match(e.text)
        if m is not None:
            who = links.setdefault(m.group(1), {"up": 0, "lost": 0, "lost_at_s": []})
            if m.group(2) == "up":
                who["up"] += 1
            else:
                who["lost"] += 1
                who["lost_at_s"].append(e.t_s)
    return {
        "vehicles": links,
        "failsafes": [{"t_s": e.t_s, "text": e.text} for e in data.events if e.text.startswith("FAILSAFE")],
        "aborted": next((e.text for e in data.events if e.text.startswith("ABORTED")), None),
        "loop": [e.text for e in data.events if e.text.startswith("loop: ")],
        "control_cycles": cycle_rate(data.series.get("t_s", np.zeros(0))),
    }


def desired_acceleration_max(data: FlightLogData) -> float:
    """Largest desired payload acceleration norm [m/s^2] in the mission phase, by finite
    differences of the logged desired position (when the mission file does not load)."""
    s = data.series
    if not all(data.has(n) for n in ("t_s", "phase_1", "payload_des_x_m", "payload_des_y_m", "payload_des_z_m")):
        return math.nan
    keep = s["phase_1"] == PHASE_CODES[Phase.MISSION]
    t = s["t_s"][keep]
    if t.size < 3:
        return math.nan
    p = np.stack([s[f"payload_des_{a}_m"][keep] for a in "xyz"], axis=1)
    a = np.gradient(np.gradient(p, t, axis=0), t, axis=0)
    return float(np.nanmax(np.linalg.norm(a, axis=1)))


def _max_accel(mission: Mission) -> float:
    from groundstation.mission import max_acceleration

    return max_acceleration(mission.trajectory)


def _weight_ratio(data: FlightLogData) -> float | None:
    if not data.has("payload_mass_kg") or data.rows == 0:
        return None
    try:
        masses = [float(v["model"]["mass_kg"]) for v in data.config()["vehicles"]]
    except (KeyError, TypeError, ValueError):
        return None
    total = sum(masses)
    return round(float(data.series["payload_mass_kg"][-1]) / total, 3) if total > 0 else None


def _max_tilts_rad(data: FlightLogData) -> list[float | None]:
    """Each vehicle's ``max_tilt_deg`` from the log's pair config, in radians (None: not there)."""
    out: list[float | None] = []
    for i in range(2):
        tilt = data.vehicle_model(i).get("max_tilt_deg")
        if isinstance(tilt, (int, float)) and not isinstance(tilt, bool) and math.isfinite(tilt) and tilt > 0.0:
            out.append(math.radians(tilt))
        else:
            out.append(None)
    return out


def _crash(data: FlightLogData) -> str | None:
    for e in data.events:
        m = _CRASH.match(e.text)
        if m is not None:
            return f"{m.group(1)} at t = {e.t_s:.2f} s: {m.group(2)}"
    return None


# -- tables ----------------------------------------------------------------------------------


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return "nan" if math.isnan(x) else f"{x:.{digits}f}"
    return str(x)


def metric_facts(m: dict[str, Any]) -> list[tuple[str, str]]:
    """The rows every flight summary shows (``sim`` and ``log``): evaluation window, desired
    acceleration, weight ratio, control rate, recovery after each added mass, adapted parameters."""
    w = m["evaluation_window_s"]
    rows = [
        ("evaluation window", f"{w[0]:.1f}-{w[1]:.1f} s of the mission ({100 * m['evaluation_covered']:.0f}% flown)"),
        ("max desired payload acceleration", f"{_fmt(m['max_payload_accel_des_mps2'], 2)} m/s^2"),
    ]
    if "weight_ratio" in m:
        rows.append(("payload / vehicles weight ratio", f"{m['weight_ratio']:.3f}"))
    rows.append(("control rate", f"{_fmt(m['control_rate_hz'], 1)} Hz"))
    fractions = m.get("tilt_at_limit", [])
    if any(f is not None for f in fractions):
        text = ", ".join(f"vehicle {i} {'-' if f is None else f'{100 * f:.0f} %'}" for i, f in enumerate(fractions))
        sustained = M.sustained_tilt_at_limit(fractions)
        if sustained:
            text += (
                f" — over {100 * M.SUSTAINED_TILT_AT_LIMIT:.0f} %: the loop is saturating (a limit cycle"
                " or too little tilt for the plan; check the identified model and the mission's accelerations)"
            )
        rows.append(("commanded tilt at its limit", text))
    for ev in m.get("mass_event_recovery", []):
        rec = "not recovered" if ev["recovery_s"] is None else f"{ev['recovery_s']:.2f} s"
        rows.append((f"recovery after +{1000 * ev['mass_kg']:.0f} g at {ev['t_s']:g} s", rec))
    for i, (p0, p1) in enumerate(zip(m["params_initial"], m["params_final"])):
        moved = ", ".join(
            f"{k} {p0[k]:.3g}->{p1[k]:.3g}" for k in p0 if abs(p1[k] - p0[k]) > 1e-3 * max(1.0, abs(p0[k]))
        )
        rows.append((f"vehicle {i} parameters", moved or "unchanged"))
    return rows


def summary_table(s: dict[str, Any]) -> Group:
    """The summary as rich tables (errors, then facts, phases and events)."""
    from groundstation.sim.metrics import GOOD_TRACKING_ERROR_NORM_M, GOOD_TRACKING_ORIENTATION_DEG

    title = escape(f"{s['mission']} — controller '{s['controller']}' — {s['source']} log {s['log']}")
    errors = Table(title=title, title_justify="left")
    errors.add_column("metric")
    for name in ("rms", "p95", "max", "paper's 'good tracking'"):
        errors.add_column(name, justify="right")
    errors.add_row(
        escape("payload position error norm [m]"),
        *(_fmt(s["payload_error_norm_m"][k]) for k in ("rms", "p95", "max")),
        f"{GOOD_TRACKING_ERROR_NORM_M:.2f}",
    )
    for key, label in (
        ("payload_yaw_error_deg", "payload yaw error [deg]"),
        ("payload_pitch_error_deg", "payload pitch error [deg]"),
    ):
        errors.add_row(
            escape(label), *(_fmt(s[key][k], 1) for k in ("rms", "p95", "max")), f"{GOOD_TRACKING_ORIENTATION_DEG:.0f}"
        )
    facts = Table(show_header=False, box=None, pad_edge=False)
    facts.add_column(style="dim")
    facts.add_column()
    if s["complete"]:
        facts.add_row("log", f"[green]complete[/] ({s['rows']} control cycles)")
    else:
        facts.add_row(
            "log", f"[bold yellow]CUT OFF[/] — {escape(str(s['truncated_reason']))} ({s['rows']} control cycles read)"
        )
    if s["crashed"]:
        outcome = f"[bold red]CRASHED[/] — {escape(str(s['crash_reason']))}"
    elif s.get("link", {}).get("aborted"):
        outcome = f"[bold red]{escape(s['link']['aborted'])}[/]"
    elif s.get("link", {}).get("failsafes"):
        outcome = f"[bold red]{escape(s['link']['failsafes'][0]['text'])}[/]"
    else:
        outcome = "[green]landed[/]" if s["landed"] else "[yellow]no touchdown logged[/]"
    facts.add_row("outcome", outcome)
    if s.get("mission_note"):
        facts.add_row("mission", f"[yellow]{escape(s['mission_note'])}[/]")
    for label, value in metric_facts(s):
        facts.add_row(label, value)
    link = s.get("link")
    if link is not None:
        cc = link["control_cycles"]
        facts.add_row(
            "control cycles",
            f"median period {_fmt(cc['median_period_s'], 4)} s, longest {_fmt(cc['max_period_s'], 3)} s, "
            f"{cc['gaps']} gaps > 2 periods",
        )
        for who, st in link["vehicles"].items():
            facts.add_row(f"{escape(who)} link", f"up {st['up']}x, lost {st['lost']}x")
        for text in link["loop"]:
            facts.add_row("control loop", escape(text.removeprefix("loop: ")))
    facts.add_row(
        "phases", ", ".join(f"{p['phase']} {p['start_s']:.1f}-{p['end_s']:.1f} s" for p in s["phases"]) or "-"
    )
    events = Table(title="events", title_justify="left", show_header=False, box=None, pad_edge=False)
    events.add_column(justify="right", style="dim")
    events.add_column()
    for e in s["events"]:
        events.add_row(f"{e['t_s']:.3f}", escape(e["text"]))
    return Group(errors, facts, events)


def compare_table(summaries: Sequence[dict[str, Any]], names: Sequence[str]) -> Table:
    """One row per flight: mission, controller, error statistics, crash, recoveries, complete."""
    t = Table(
        caption=escape(
            "payload error norm [m] over each mission's evaluation window, yaw and pitch error "
            "RMS [deg], recovery after each added mass [s]"
        ),
        caption_justify="left",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        padding=(0, 0),
    )
    for name in ("flight", "mission", "ctrl", "rms", "p95", "max", "yaw", "pitch", "crash", "recov", "log"):
        left = name in ("flight", "mission", "ctrl", "crash", "log")
        t.add_column(name, justify="left" if left else "right", no_wrap=True)
    for name, s in zip(names, summaries):
        e = s["payload_error_norm_m"]
        rec = (
            ", ".join(
                "never" if r["recovery_s"] is None else f"{r['recovery_s']:.2f}"
                for r in s.get("mass_event_recovery", [])
            )
            or "-"
        )
        t.add_row(
            escape(name),
            escape(str(s["mission"])),
            escape(str(s["controller"])),
            _fmt(e["rms"]),
            _fmt(e["p95"]),
            _fmt(e["max"]),
            _fmt(s["payload_yaw_error_deg"]["rms"], 1),
            _fmt(s["payload_pitch_error_deg"]["rms"], 1),
            "[red]yes[/]" if s["crashed"] else "no",
            rec,
            "complete" if s["complete"] else "[yellow]CUT OFF[/]",
        )
    return t
