"""The ``groundstation`` command line (typer): check, simulate and fly missions.

Thin on purpose: it wires the pieces together and prints; it owns no state. Every bad input
(mission, config, scenario) ends in one red line naming the file and the place, exit code 2.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any, Optional

import typer
from rich.console import Console
from rich.table import Table

from groundstation.errors import InputError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Ground station for two quadrotors carrying a cable-suspended bar (virtual structure + adaptive control).",
)
console = Console()
err_console = Console(stderr=True)


def _fail(message: str, code: int = 2) -> None:
    err_console.print(f"[bold red]error:[/] {message}", highlight=False, markup=True, soft_wrap=True)
    raise typer.Exit(code)


def _load_inputs(mission_path: Path, scenario: Optional[Path], config: Optional[Path], controller: Optional[str],
                 controllers_file: Optional[Path]) -> tuple[Any, Any, Any]:
    from groundstation.config import load_controller, load_pair_config
    from groundstation.mission import load_mission, load_scenario

    mission = load_mission(mission_path)
    if scenario is not None:
        mission = mission.with_scenario(load_scenario(scenario))
    cfg = load_pair_config(config)
    ctrl = load_controller(controller, controllers_file)
    return mission, cfg, ctrl


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return "nan" if math.isnan(x) else f"{x:.{digits}f}"
    return str(x)


def _summary_table(m: dict[str, Any]) -> Table:
    from groundstation.metrics import GOOD_TRACKING_ERROR_NORM_M, GOOD_TRACKING_ORIENTATION_DEG

    t = Table(title=f"{m['mission']} — controller '{m['controller']}'", title_justify="left", show_header=True)
    t.add_column("metric")
    t.add_column("rms", justify="right")
    t.add_column("p95", justify="right")
    t.add_column("max", justify="right")
    t.add_column("paper's 'good tracking'", justify="right")
    t.add_row("payload position error norm [m]", *(_fmt(m["payload_error_norm_m"][k]) for k in ("rms", "p95", "max")),
              f"{GOOD_TRACKING_ERROR_NORM_M:.2f}")
    t.add_row("payload yaw error [deg]", *(_fmt(m["payload_yaw_error_deg"][k], 1) for k in ("rms", "p95", "max")),
              f"{GOOD_TRACKING_ORIENTATION_DEG:.0f}")
    t.add_row("payload pitch error [deg]", *(_fmt(m["payload_pitch_error_deg"][k], 1) for k in ("rms", "p95", "max")),
              f"{GOOD_TRACKING_ORIENTATION_DEG:.0f}")
    return t


def _facts_table(m: dict[str, Any]) -> Table:
    t = Table(show_header=False, box=None, pad_edge=False)
    t.add_column(style="dim")
    t.add_column()
    if m["crashed"]:
        status = f"[bold red]CRASHED[/] — {m['crash_reason']}"
    elif not m.get("landed", True):
        status = "[yellow]flown, but the vehicles did not touch down in time[/]"
    else:
        status = "[green]flown, landed, motors stopped[/]"
    t.add_row("outcome", status)
    t.add_row("simulated / wall time", f"{m['sim_time_s']:.1f} s / {m['wall_time_s']:.2f} s "
              f"({m['real_time_factor']}x real time)")
    t.add_row("evaluation window", f"{m['evaluation_window_s'][0]:.1f}-{m['evaluation_window_s'][1]:.1f} s of the mission "
              f"({100 * m['evaluation_covered']:.0f}% flown)")
    t.add_row("max desired payload acceleration", f"{m['max_payload_accel_des_mps2']:.2f} m/s^2")
    t.add_row("payload / vehicles weight ratio", f"{m['weight_ratio']:.3f}")
    t.add_row("control rate", f"{m['control_rate_hz']:.1f} Hz")
    for ev in m.get("mass_event_recovery", []):
        rec = "not recovered" if ev["recovery_s"] is None else f"{ev['recovery_s']:.2f} s"
        t.add_row(f"recovery after +{1000 * ev['mass_kg']:.0f} g at {ev['t_s']:.0f} s", rec)
    for i, (p0, p1) in enumerate(zip(m["params_initial"], m["params_final"])):
        moved = ", ".join(f"{k} {p0[k]:.3g}->{p1[k]:.3g}" for k in p0 if abs(p1[k] - p0[k]) > 1e-3 * max(1.0, abs(p0[k])))
        t.add_row(f"vehicle {i} parameters", moved or "unchanged")
    return t


@app.command()
def sim(
    mission: Path = typer.Argument(..., help="Mission file (YAML), e.g. missions/paper/task1.yaml."),
    scenario: Optional[Path] = typer.Option(None, "--scenario", help="Scenario file with simulation events (replaces the mission's scenario)."),
    config: Optional[Path] = typer.Option(None, "--config", help="Vehicle-pair config (default configs/bebop2-pair.yaml)."),
    controller: Optional[str] = typer.Option(None, "--controller", help="Controller preset: paper, adaptive (default) or pid."),
    controllers_file: Optional[Path] = typer.Option(None, "--controllers", help="Controller presets file (default configs/controllers.yaml)."),
    seed: int = typer.Option(0, "--seed", help="Seed of every random source (noise, gusts, jitter)."),
    json_path: Optional[Path] = typer.Option(None, "--json", help="Write the metrics as one JSON object to this file ('-' for stdout)."),
    log: Optional[Path] = typer.Option(None, "--log", help="Write a flight log directory (time series, mission, config)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress and no table."),
) -> None:
    """Fly MISSION in the built-in simulator (faster than real time) and report how well it went."""
    from groundstation.simulation import effective_setup, run_simulation

    try:
        m, cfg, ctrl = _load_inputs(mission, scenario, config, controller, controllers_file)
        setup = effective_setup(m, cfg, ctrl, seed)
    except InputError as exc:
        _fail(str(exc))
        return
    if not quiet:
        console.print(f"[bold]groundstation sim[/] {m.source} — controller [cyan]{ctrl.name}[/], seed {seed}")
    progress = None
    if not quiet and console.is_terminal:
        from rich.progress import Progress

        prog = Progress(transient=True, console=console)
        task = prog.add_task("flying", total=1.0)
        prog.start()

        def progress(t: float, total: float) -> None:
            prog.update(task, completed=t / total)
    try:
        result = run_simulation(setup, log_dir=log, progress=progress)
    finally:
        if progress is not None:
            prog.stop()
    metrics = result.metrics
    if json_path is not None:
        text = json.dumps(metrics, indent=2)
        if str(json_path) == "-":
            sys.stdout.write(text + "\n")
        else:
            json_path.parent.mkdir(parents=True, exist_ok=True)
            json_path.write_text(text + "\n", encoding="utf-8")
    if not quiet:
        console.print(_summary_table(metrics))
        console.print(_facts_table(metrics))
        if log is not None:
            console.print(f"flight log: {log}/ (timeseries.csv, columns.json, metrics.json, events.log)")
    if metrics["crashed"]:
        raise typer.Exit(1)


@app.command()
def check(
    mission: Path = typer.Argument(..., help="Mission file (YAML)."),
    scenario: Optional[Path] = typer.Option(None, "--scenario", help="Scenario file to check with it."),
    config: Optional[Path] = typer.Option(None, "--config", help="Vehicle-pair config (limits, bar, cables)."),
    real: bool = typer.Option(False, "--real", help="Check for a real flight: simulation events are errors."),
) -> None:
    """Check MISSION: syntax, limits (acceleration, tilt, speed, floor, room) and, with --real, flyability."""
    from groundstation.config import load_pair_config
    from groundstation.mission import MissionLimits, check_mission, load_mission, load_scenario, trajectory_stats

    try:
        m = load_mission(mission)
        if scenario is not None:
            m = m.with_scenario(load_scenario(scenario))
        cfg = load_pair_config(config)
    except InputError as exc:
        _fail(str(exc))
        return
    payload = m.payload.apply(cfg.payload) if m.payload is not None else cfg.payload
    limits = MissionLimits(max_tilt_deg=min(v.model.max_tilt_deg for v in cfg.vehicles),
                           bar_length_m=payload.bar_length_m, cable_length_m=payload.cable_length_m)
    findings = check_mission(m, limits, real_flight=real)
    st = trajectory_stats(m.trajectory, payload.bar_length_m, payload.cable_length_m, limits.sample_dt_s)
    console.print(f"[bold]{m.name}[/] ({m.source}): {len(m.trajectory.segments)} segments, {m.duration_s:.1f} s, "
                  f"max payload acceleration {st.max_payload_acc_m_s2[0]:.2f} m/s^2, max speed {st.max_payload_speed_m_s[0]:.2f} m/s, "
                  f"{len(m.events)} simulation events")
    errors = 0
    for f in findings:
        colour = "red" if f.severity == "error" else "yellow"
        when = f" at t = {f.t_s:.2f} s" if f.t_s is not None else ""
        console.print(f"[{colour}]{f.severity}[/]{when}: {f.message}", highlight=False)
        errors += f.severity == "error"
    if errors:
        raise typer.Exit(1)
    console.print("[green]ok[/]")


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
