"""The ``groundstation`` command line (typer): check, simulate and fly missions.

Thin on purpose: it wires the pieces together and prints; it owns no state. Every bad input
(mission, config, scenario) ends in one red line naming the file and the place, exit code 2.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.markup import escape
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


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return "nan" if math.isnan(x) else f"{x:.{digits}f}"
    return str(x)


def _summary_table(m: dict[str, Any]) -> Table:
    from groundstation.sim.metrics import GOOD_TRACKING_ERROR_NORM_M, GOOD_TRACKING_ORIENTATION_DEG

    t = Table(title=f"{m['mission']} — controller '{m['controller']}'", title_justify="left", show_header=True)
    t.add_column("metric")
    t.add_column("rms", justify="right")
    t.add_column("p95", justify="right")
    t.add_column("max", justify="right")
    t.add_column("paper's 'good tracking'", justify="right")
    t.add_row(
        escape("payload position error norm [m]"),
        *(_fmt(m["payload_error_norm_m"][k]) for k in ("rms", "p95", "max")),
        f"{GOOD_TRACKING_ERROR_NORM_M:.2f}",
    )
    t.add_row(
        escape("payload yaw error [deg]"),
        *(_fmt(m["payload_yaw_error_deg"][k], 1) for k in ("rms", "p95", "max")),
        f"{GOOD_TRACKING_ORIENTATION_DEG:.0f}",
    )
    t.add_row(
        escape("payload pitch error [deg]"),
        *(_fmt(m["payload_pitch_error_deg"][k], 1) for k in ("rms", "p95", "max")),
        f"{GOOD_TRACKING_ORIENTATION_DEG:.0f}",
    )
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
    t.add_row(
        "simulated / wall time",
        f"{m['sim_time_s']:.1f} s / {m['wall_time_s']:.2f} s ({m['real_time_factor']}x real time)",
    )
    from groundstation.log.summary import metric_facts

    for label, value in metric_facts(m):
        t.add_row(label, value)
    return t


@app.command()
def sim(
    mission: str = typer.Argument(
        ..., help="Mission file (YAML), e.g. missions/paper/task1.yaml, or a shipped mission by name, e.g. paper/task1."
    ),
    scenario: str | None = typer.Option(
        None,
        "--scenario",
        help="Scenario file (or shipped name) with simulation events (replaces the mission's scenario).",
    ),
    config: str | None = typer.Option(
        None, "--config", help="Vehicle-pair config file or shipped name (default bebop2-pair, the paper's setup)."
    ),
    controller: str | None = typer.Option(
        None, "--controller", help="Controller preset: paper, adaptive (default) or pid."
    ),
    controllers_file: Path | None = typer.Option(
        None, "--controllers", help="Controller presets file (default configs/controllers.yaml)."
    ),
    model: Path | None = typer.Option(
        None, "--model", help="Identified model (groundstation identify --out FILE): the controller's initial A, B."
    ),
    seed: int = typer.Option(0, "--seed", help="Seed of every random source (noise, gusts, jitter)."),
    json_path: Path | None = typer.Option(
        None, "--json", help="Write the metrics as one JSON object to this file ('-' for stdout)."
    ),
    log: Path | None = typer.Option(None, "--log", help="Write a flight log directory (time series, mission, config)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress and no table."),
    realtime: bool = typer.Option(
        False,
        "--realtime",
        help="Paced to the wall clock, with the live dashboard and the "
        "operator's keys (as fly); writes a log (default logs/<mission>-sim-<time>).",
    ),
    no_dashboard: bool = typer.Option(
        False, "--no-dashboard", help="With --realtime: status lines instead of the dashboard (and no keys)."
    ),
    foxglove: bool = typer.Option(
        False, "--foxglove", help="With --realtime: serve the flight live to Foxglove (ws://127.0.0.1:PORT)."
    ),
    foxglove_port: int = typer.Option(8765, "--foxglove-port", help="Port of the live Foxglove server."),
) -> None:
    """Fly MISSION in the built-in simulator (faster than real time) and report how well it went."""
    import time as _time

    from groundstation.setup import load_setup
    from groundstation.sim.runner import run_simulation

    if (foxglove or no_dashboard) and not realtime:
        _fail(f"{'--foxglove' if foxglove else '--no-dashboard'} needs --realtime")
    try:
        setup = load_setup(
            mission,
            config=config,
            controller=controller,
            controllers_file=controllers_file,
            scenario=scenario,
            model=model,
        )
    except (InputError, ValueError) as exc:
        _fail(str(exc))
        return
    m = setup.require_mission()
    from groundstation.mission.checks import refuse_link_faults

    try:
        refuse_link_faults(m)  # sim has no MAVLink links
    except InputError as exc:
        _fail(str(exc))
        return
    if not quiet:
        console.print(
            f"[bold]groundstation sim[/] {m.source} — controller [cyan]{setup.controller.name}[/], seed {seed}"
            + (", real time" if realtime else "")
        )
    if realtime:
        from groundstation.dashboard import keys_note, sim_realtime, terminal_setup

        log = log or Path("logs") / f"{m.name}-sim-{_time.strftime('%Y%m%d-%H%M%S')}"
        sinks = _foxglove_sinks(setup, foxglove_port) if foxglove else []
        term = terminal_setup(console, no_dashboard=no_dashboard)
        console.print(keys_note(term), highlight=False)
        console.print(f"flight log: {log}/", highlight=False)
        try:
            result = sim_realtime(setup, console, term, seed=seed, log_dir=log, sink_factories=sinks)
        except KeyboardInterrupt:
            console.print(f"[bold red]interrupted[/]: flight log: {log}/")
            raise typer.Exit(130) from None
        except OSError as exc:
            _fail(str(exc))
            return
    else:
        result = _sim_fast(setup, seed, log, quiet, run_simulation)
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


def _sim_fast(setup: Any, seed: int, log: Path | None, quiet: bool, run_simulation: Any) -> Any:
    """``sim`` without --realtime: as fast as it goes, with a progress bar on a terminal."""
    prog = None
    if not quiet and console.is_terminal:
        from rich.progress import Progress

        prog = Progress(transient=True, console=console)
        task = prog.add_task("flying", total=1.0)
        prog.start()
    try:
        return run_simulation(
            setup,
            seed=seed,
            log_dir=log,
            progress=(lambda t, total: prog.update(task, completed=t / total)) if prog is not None else None,
            keep_series=False,  # memory flat in flight length: the rows go to the log only
        )
    finally:
        if prog is not None:
            prog.stop()


def _foxglove_sinks(setup: Any, port: int) -> list[Any]:
    """The live Foxglove server as a flight-log sink (made once the log knows its columns)."""
    from groundstation.log.foxglove_live import FoxgloveLiveSink

    if not 0 < port < 65536:
        _fail(f"--foxglove-port: must be 1-65535, got {port}")
    console.print(f"Foxglove: open ws://127.0.0.1:{port} (Open connection > Foxglove WebSocket)", highlight=False)
    return [lambda columns: FoxgloveLiveSink(columns, geometry=setup.geometry, port=port)]


@app.command()
def check(
    mission: str = typer.Argument(..., help="Mission file (YAML) or shipped mission name (paper/task1)."),
    scenario: str | None = typer.Option(None, "--scenario", help="Scenario file to check with it."),
    config: str | None = typer.Option(None, "--config", help="Vehicle-pair config (limits, bar, cables)."),
    real: bool = typer.Option(False, "--real", help="Check for a real flight: simulation events are errors."),
    model: Path | None = typer.Option(
        None, "--model", help="Identified model (groundstation identify --out FILE): the controller's initial A, B."
    ),
) -> None:
    """Check MISSION: syntax, limits (acceleration, tilt, speed, floor, room) and, with --real, flyability."""
    from groundstation.mission import check_mission, trajectory_stats
    from groundstation.setup import load_setup

    try:
        setup = load_setup(mission, config=config, scenario=scenario, model=model, simulated=not real)
    except (InputError, ValueError) as exc:
        _fail(str(exc))
        return
    m = setup.require_mission()
    limits = setup.limits
    findings = check_mission(m, limits, real_flight=real)
    st = trajectory_stats(m.trajectory, limits.bar_length_m, limits.cable_length_m, limits.sample_dt_s)
    console.print(
        f"[bold]{m.name}[/] ({m.source}): {len(m.trajectory.segments)} segments, {m.duration_s:.1f} s, "
        f"max payload acceleration {st.max_payload_acc_m_s2[0]:.2f} m/s^2, max speed {st.max_payload_speed_m_s[0]:.2f} m/s, "
        f"{len(m.events)} simulation events"
    )
    errors = 0
    for f in findings:
        colour = "red" if f.severity == "error" else "yellow"
        when = f" at t = {f.t_s:.2f} s" if f.t_s is not None else ""
        console.print(f"[{colour}]{f.severity}[/]{when}: {f.message}", highlight=False)
        errors += f.severity == "error"
    if errors:
        raise typer.Exit(1)
    console.print("[green]ok[/]")


_MOCAP_HELP = (
    "odometry, natnet[:HOST[:PORT]] (our OptiTrack client), vicon|qualisys|vrpn|optitrack[:HOST[:PORT]] "
    "(through motioncapture) or mock"
)


def _parse_mocap(value: str | None, cfg: Any) -> Any:
    """``--mocap``: ``odometry``; ``natnet`` (the config's NatNet settings) or ``natnet:HOST[:PORT]``;
    ``vicon``, ``qualisys``, ``vrpn`` or ``optitrack`` (motioncapture's backends), alone (the
    config's ``hostname``/``port``) or ``SYSTEM:HOST[:PORT]``; ``mock`` (the config's options).
    The frame and bodies always come from the config (``links.mocap``)."""
    from dataclasses import replace

    from groundstation.mocap.config import LIBMOCAP_SYSTEMS

    if value is None:
        return cfg.links.mocap if cfg.links.state_source == "mocap" else None
    if value == "odometry":
        return None
    system, _, rest = value.partition(":")
    host, _, port = rest.partition(":")
    if system not in ("natnet", *LIBMOCAP_SYSTEMS) or (system == "mock" and rest):
        raise InputError(f"--mocap {value!r}: use {_MOCAP_HELP}")
    if port and not port.isdigit():
        raise InputError(f"--mocap {value}: the port must be a number")
    mocap = cfg.links.mocap
    try:
        if system == "natnet":
            natnet = mocap.natnet
            if host:
                natnet = replace(natnet, server_address=host)
            if port:
                natnet = replace(natnet, command_port=int(port), data_port=int(port) + 1)
            return replace(mocap, system="natnet", natnet=natnet)
        return replace(mocap, system=system, hostname=host or mocap.hostname, port=int(port) if port else mocap.port)
    except ValueError as exc:
        raise InputError(f"--mocap {value}: {exc} (links.mocap in the config)") from None


@app.command()
def fly(
    mission: str = typer.Argument(..., help="Mission file (YAML) or shipped name. Simulation-only events are refused."),
    config: str | None = typer.Option(
        None, "--config", help="Vehicle-pair config file or shipped name (default px4-pair)."
    ),
    vehicle: list[str] | None = typer.Option(
        None,
        "--vehicle",
        help="MAVLink connection string, once per vehicle "
        "(udpin:0.0.0.0:14540, udpout:HOST:PORT, tcp:HOST:PORT, serial:DEV:BAUD).",
    ),
    mocap: str | None = typer.Option(None, "--mocap", help="State source: " + _MOCAP_HELP + "; default odometry."),
    controller: str | None = typer.Option(
        None, "--controller", help="Controller preset: paper, adaptive (default) or pid."
    ),
    controllers_file: Path | None = typer.Option(None, "--controllers", help="Controller presets file."),
    model: Path | None = typer.Option(
        None, "--model", help="Identified model (groundstation identify --out FILE): the controller's initial A, B."
    ),
    log: Path | None = typer.Option(None, "--log", help="Flight log directory (default logs/<mission>-<time>)."),
    no_log: bool = typer.Option(False, "--no-log", help="Do not write a flight log."),
    dry_run: bool = typer.Option(False, "--dry-run", help="Connect and run the pre-flight checks; do not arm."),
    no_dashboard: bool = typer.Option(False, "--no-dashboard", help="Plain messages instead of the live dashboard."),
    vehicle_clock: bool = typer.Option(False, "--vehicle-clock", help="Use the vehicles' clock (lockstep simulator)."),
    connect_timeout: float = typer.Option(10.0, "--connect-timeout", help="Seconds to wait for both vehicles."),
    simulator_events: bool = typer.Option(
        False,
        "--simulator-events",
        help="Only against groundstation sitl --mission "
        "of the same file: the simulator applies its simulation events, fly ignores them.",
    ),
    foxglove: bool = typer.Option(False, "--foxglove", help="Serve the flight live to Foxglove (ws://127.0.0.1:PORT)."),
    foxglove_port: int = typer.Option(8765, "--foxglove-port", help="Port of the live Foxglove server."),
) -> None:
    """Fly MISSION with two real (or SITL) PX4 vehicles in OFFBOARD: take off, lift the bar, fly, land."""
    import asyncio
    import time as _time

    from groundstation.config import DEFAULT_LIVE_CONFIG
    from groundstation.mission import simulation_only_items
    from groundstation.runtime.flight import FlyOptions
    from groundstation.setup import load_setup

    try:
        setup = load_setup(
            mission,
            config=config,
            controller=controller,
            controllers_file=controllers_file,
            model=model,
            default_config=DEFAULT_LIVE_CONFIG,
            simulated=simulator_events,
        )
        m = setup.require_mission()
        cfg = setup.pair
        ctrl = setup.controller
        blocking = [it for it in simulation_only_items(m) if it.blocking]
        if blocking and simulator_events:
            console.print(f"[yellow]{len(blocking)} simulation events left to the simulator (--simulator-events)[/]")
        elif blocking:
            first = blocking[0]
            where = f"{first.source}:{first.line}: " if first.line else f"{first.source}: "
            raise InputError(
                f"{where}{first.description}: simulation-only events cannot be flown "
                f"({len(blocking)} in this mission); fly a mission without events"
            )
        urls = tuple(vehicle) if vehicle else cfg.links.vehicle_urls
        if len(urls) != 2:
            raise InputError(f"--vehicle: give it twice (one connection string per vehicle), got {len(urls)}")
        mocap_cfg = _parse_mocap(mocap, cfg)
    except (InputError, ValueError) as exc:
        _fail(str(exc))
        return
    log_dir = None if no_log or dry_run else (log or Path("logs") / f"{m.name}-{_time.strftime('%Y%m%d-%H%M%S')}")
    options = FlyOptions(
        setup=setup,
        vehicle_urls=(urls[0], urls[1]),
        mocap=mocap_cfg,
        log_dir=log_dir,
        dry_run=dry_run,
        vehicle_clock=vehicle_clock,
        connect_timeout_s=connect_timeout,
        simulator_events=simulator_events,
    )
    console.print(
        f"[bold]groundstation fly[/] {m.source} — controller [cyan]{ctrl.name}[/], "
        f"{'motion capture' if mocap_cfg else 'vehicle odometry'}, vehicles {urls[0]} / {urls[1]}"
        + (" [yellow](dry run)[/]" if dry_run else "")
    )
    if foxglove and log_dir is None:
        _fail(
            "--foxglove serves the flight log live: drop --no-log" if no_log else "--foxglove: a dry run flies nothing"
        )
    from groundstation.dashboard import fly_with_operator, keys_note, terminal_setup

    term = terminal_setup(console, no_dashboard=no_dashboard or dry_run)
    if not dry_run:
        console.print(
            keys_note(term).replace("Ctrl-C is the only way to stop", "Ctrl-C lands both (AUTO.LAND)"), highlight=False
        )
    sinks = _foxglove_sinks(setup, foxglove_port) if foxglove else []
    try:
        report = asyncio.run(fly_with_operator(options, console, term, sinks))
    except KeyboardInterrupt:
        console.print(
            "[bold red]interrupted[/]: if the vehicles were armed, both were commanded to AUTO.LAND"
            + (f"; flight log: {log_dir}/" if log_dir is not None else "")
        )
        raise typer.Exit(130) from None
    for line in report.checks:
        colour = "green" if line.ok else "red"
        console.print(f"[{colour}]{line}[/]", highlight=False)
    summary = {
        "checked": "[green]pre-flight checks passed (dry run, nothing armed)[/]",
        "landed": f"[green]flown and landed[/] ({report.cycles} control cycles)",
        "failsafe": f"[bold red]FAILSAFE landing[/]: {report.reason}",
        "killed": f"[bold red]KILLED[/]: {report.reason}",
        "aborted": f"[bold red]not flown[/]: {report.reason}",
    }[report.outcome]
    console.print(summary, highlight=False)
    if report.log_dir is not None and report.outcome in ("landed", "failsafe", "killed"):
        console.print(f"flight log: {report.log_dir}/")
    if report.outcome not in ("checked", "landed"):
        raise typer.Exit(1)


@app.command()
def sitl(
    config: str | None = typer.Option(
        None, "--config", help="Vehicle pair to simulate: file or shipped name (default px4-pair)."
    ),
    scenario: str | None = typer.Option(
        None,
        "--scenario",
        help="Scenario file: start items and timed events (simulator "
        "clock; with --mission it replaces the mission's scenario, mission clock).",
    ),
    speed: float = typer.Option(1.0, "--speed", help="Real-time factor."),
    lockstep: bool = typer.Option(
        False, "--lockstep", help="Advance physics only as the ground station's setpoints arrive."
    ),
    no_payload: bool = typer.Option(False, "--no-payload", help="Vehicles without the bar."),
    mission: str | None = typer.Option(
        None,
        "--mission",
        help="Take this mission's start pose, cables and simulation "
        "events (applied at mission time after arming; fly it with --simulator-events).",
    ),
    natnet: bool = typer.Option(
        True, "--natnet/--no-natnet", help="Stream simulated mocap as NatNet on 127.0.0.1:1510/1511."
    ),
    seed: int = typer.Option(0, "--seed", help="Physics and noise seed."),
    duration: float | None = typer.Option(None, "--duration", help="Stop after this much simulated time [s]."),
    signing_key: Path | None = typer.Option(
        None, "--signing-key", help="MAVLink 2 signing key file (default: the config's links.signing.key_file)."
    ),
    frames: str = typer.Option(
        "spawn",
        "--frames",
        help="Local frames: 'spawn' (as PX4: each vehicle's origin where it spawned) or 'shared' "
        "(both on the mocap origin, as with external vision only).",
    ),
    spawn: list[str] = typer.Option(
        [],
        "--spawn",
        help="Spawn position X,Y of instance i (given twice, in instance order, as PX4_GZ_MODEL_POSE): "
        "the bar's two ends on the floor [m, ENU].",
    ),
) -> None:
    """Run the software vehicles as two PX4 SITL instances (UDP 14580+i -> 14540+i, GCS 18570+i -> 14550)."""
    import asyncio
    import math as _math

    from groundstation.config import DEFAULT_LIVE_CONFIG
    from groundstation.setup import load_setup
    from groundstation.sim.sitl_service import SitlServiceOptions, serve_sitl

    if lockstep and speed != 1.0:
        _fail("--speed and --lockstep exclude each other")
    if not (_math.isfinite(speed) and speed > 0):
        _fail(f"--speed: must be a positive number, got {speed}")
    try:
        setup = load_setup(mission, config=config, scenario=scenario, default_config=DEFAULT_LIVE_CONFIG)
    except (InputError, ValueError) as exc:
        _fail(str(exc))
        return
    cfg = setup.pair
    if frames not in ("spawn", "shared"):
        _fail(f"--frames: 'spawn' or 'shared', got {frames!r}")
    spawn_positions = None
    if spawn:
        try:
            xy = [tuple(float(c) for c in item.split(",")) for item in spawn]
        except ValueError:
            xy = []
        if len(xy) != 2 or any(len(p) != 2 or not all(_math.isfinite(c) for c in p) for p in xy):
            _fail(f"--spawn: give X,Y twice (vehicle 0, then vehicle 1), got {' '.join(spawn)}")
        spawn_positions = ((xy[0][0], xy[0][1], 0.0), (xy[1][0], xy[1][1], 0.0))
    opts = SitlServiceOptions(
        setup=setup,
        local_frames=frames,
        spawn_positions_m=spawn_positions,
        speed=speed,
        lockstep=lockstep,
        no_payload=no_payload,
        natnet=natnet,
        seed=seed,
        duration_s=duration,
        signing_key_file=str(signing_key) if signing_key is not None else None,
    )

    def ready(server: Any) -> None:
        console.print(
            f"[bold]groundstation sitl[/]: {cfg.name}; "
            f"{'lockstep' if lockstep else f'{speed:g}x real time'}"
            f"{', no payload' if no_payload else ''}; local frames: "
            f"{'each at its spawn point' if frames == 'spawn' else 'shared (mocap origin)'}"
        )
        key_file = opts.signing_key_file or cfg.links.signing.key_file
        if key_file:
            console.print(f"  MAVLink 2 signing on every link (key {key_file}); unsigned packets are dropped")
        for i, v in enumerate(cfg.vehicles):
            console.print(
                f"  vehicle {i} ({v.name}): sysid {i + 1}, API udp 127.0.0.1:{14580 + i} -> {14540 + i}, "
                f"GCS {18570 + i} -> 14550"
            )
        if natnet:
            console.print(
                "  motion capture: NatNet on 127.0.0.1:1510/1511, bodies 1 vehicle0, 2 vehicle1, 3 payload "
                "(y-up, east = +x)"
            )
        console.print("Ctrl-C to stop.")

    try:
        asyncio.run(serve_sitl(opts, on_ready=ready))
    except KeyboardInterrupt:
        console.print("stopped")
    except OSError as exc:
        _fail(f"cannot open the simulator's ports: {exc}")
    except ValueError as exc:  # e.g. an unusable signing key file (one line naming it)
        _fail(str(exc))


def _register_commands() -> None:
    """Commands defined beside what they drive (flight logs)."""
    from groundstation import identify, sweep
    from groundstation.link import signing
    from groundstation.log import commands as log_commands
    from groundstation.log import replay

    signing.register(app)
    log_commands.register(app)
    replay.register(app)
    identify.register(app)
    sweep.register(app)


_register_commands()


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
