"""``groundstation replay``: the control core re-run open loop over a flight log's measurements.

A flight log holds, every cycle, the two vehicle states the control core stepped on (the
``meas{i}_*`` columns) and the commands it sent (``cmd{i}_*``), both with every digit
(:mod:`groundstation.log.records`). A replay rebuilds the flight setup from the log directory
(``config.yaml``: the pair config as resolved for the flight, ``controller.yaml``, ``mission.yaml``,
``plan.json``: where the bar lay, ``operator.json``: the operator's actions, if any), runs
:class:`groundstation.cycle.ControlCycle` over the logged states row by row (each operator action
requested before the cycle it preceded, at that cycle's measurement time, as the flight did), and
compares its commands with the logged ones:

* with the controller that flew, they must be identical, bit for bit: any difference is a change
  of the control core's behaviour (a regression, unless it was meant);
* with another preset or gain set, the differences say what it would have commanded on the same
  measurements (open loop: the vehicles would then have flown differently, which no replay shows).

The setup is resolved with ``simulated=False``: ``config.yaml`` already holds the ground station's
models as they were (after a simulated model error), and resolving a resolved config changes
nothing (checked). A scenario file named by a relative path in ``mission.yaml`` is usually not next
to the log; the controller does not depend on the scenario, so the mission is then loaded without it
(and the report says so).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from groundstation.errors import InputError

if TYPE_CHECKING:  # the CLI imports this module at start-up: the control stack loads when a replay runs
    import numpy as np

    from groundstation.core.params import ControllerParams
    from groundstation.core.types import VehicleState
    from groundstation.mission.flightplan import FlightPlan
    from groundstation.mission.loader import Mission
    from groundstation.mission.trajectories import Pose
    from groundstation.setup import FlightSetup

COMMAND_CHANNELS: tuple[tuple[str, str], ...] = (
    ("roll_rad", "rad"),
    ("pitch_rad", "rad"),
    ("yaw_rad", "rad"),
    ("climb_rate_m_s", "m/s"),
    ("thrust_1", "1"),
)
"""The command columns compared, ``cmd{i}_<name>`` with their units (the vertical channel the
vehicle's autopilot does not take is NaN in the log and left out)."""


@dataclass(frozen=True)
class OperatorRequest:
    """One operator action of the flight (``operator.json``), requested before a cycle.

    Attributes:
        cycle: index of the cycle it preceded (the cycles run before it).
        requested: the action asked for (an :class:`~groundstation.mission.flightplan.OperatorAction`
            value: ``pause``, ``pause/resume``, ``land`` ...).
        t_s: plan clock of the request as logged [s].
        accepted: whether the plan took it.
    """

    cycle: int
    requested: str
    t_s: float
    accepted: bool


@dataclass(frozen=True)
class LoggedFlight:
    """What a replay needs from a flight log directory.

    Attributes:
        directory: the log directory.
        setup: the flight setup rebuilt from the log's files (``simulated=False``).
        plan: the flight plan, from the setup and ``plan.json``'s bar start.
        plan_t_s: the logged plan clock of every cycle [s].
        states: the two vehicle states the control core stepped on, every cycle.
        commands: the logged commands, ``cmd{i}_<channel>`` -> one value per cycle.
        notes: what the reader had to do that the operator should know (a scenario left out, a
            cut-off last row).
        operator: the operator's actions (pause, land ...), in order (none without ``operator.json``).
        phases: the logged flight phase code of every cycle (``PHASE_CODES``; empty: not given).
        retunes: the live delay compensation's updates (``latency.json``): ``(from_cycle,
            controller parameters)`` in order (none without the file).
    """

    directory: Path
    setup: FlightSetup
    plan: FlightPlan
    plan_t_s: np.ndarray
    states: tuple[tuple[VehicleState, VehicleState], ...]
    commands: dict[str, np.ndarray]
    notes: tuple[str, ...] = ()
    operator: tuple[OperatorRequest, ...] = ()
    phases: np.ndarray | None = None
    retunes: tuple[tuple[int, Any], ...] = ()

    @property
    def cycles(self) -> int:
        """Number of logged control cycles."""
        return len(self.states)


@dataclass(frozen=True)
class ChannelDifference:
    """Replayed minus logged command of one channel of one vehicle over the whole log.

    Attributes:
        vehicle: vehicle index (0 = the paper's vehicle 1).
        channel: the command (``roll_rad``, ``pitch_rad``, ``yaw_rad``, ``climb_rate_m_s``,
            ``thrust_1``).
        unit: its unit.
        rms: root mean square of the difference [unit] (yaw wrapped to [-pi, pi]).
        max_abs: largest absolute difference [unit] (inf where one side is NaN and the other not).
        differing: number of cycles whose two values are not the same float.
        first_cycle: index (from 0) of the first such cycle, None when none differs.
        first_t_s: its plan time [s], None when none differs.
    """

    vehicle: int
    channel: str
    unit: str
    rms: float
    max_abs: float
    differing: int
    first_cycle: int | None
    first_t_s: float | None


@dataclass(frozen=True)
class ReplayReport:
    """The outcome of one replay.

    Attributes:
        log_dir: the replayed log.
        controller: name of the controller replayed.
        logged_controller: name of the controller that flew.
        own_controller: the replayed controller's parameters are the logged ones (any difference
            is then a regression).
        cycles: cycles replayed.
        channels: the differences, per vehicle and command channel.
        notes: what the reader and the replay noticed (see :attr:`LoggedFlight.notes`).
        replayed: the replayed commands, ``cmd{i}_<channel>`` -> one value per cycle (NaN for
            the vertical channel a vehicle's autopilot does not take).
    """

    log_dir: Path
    controller: str
    logged_controller: str
    own_controller: bool
    cycles: int
    channels: tuple[ChannelDifference, ...]
    notes: tuple[str, ...] = ()
    replayed: dict[str, np.ndarray] = field(default_factory=dict, repr=False, compare=False)

    @property
    def identical(self) -> bool:
        """Every replayed command is the logged float."""
        return all(c.differing == 0 for c in self.channels)

    @property
    def first_cycle(self) -> int | None:
        """The first cycle where any channel differs (None: identical)."""
        firsts = [c.first_cycle for c in self.channels if c.first_cycle is not None]
        return min(firsts) if firsts else None

    @property
    def regression(self) -> bool:
        """The controller that flew no longer commands what it did."""
        return self.own_controller and not self.identical

    def as_dict(self) -> dict[str, Any]:
        """Plain data for ``--json`` (infinite and NaN differences as None)."""

        def number(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else x

        channels = []
        for c in self.channels:
            d = asdict(c)
            d["rms"], d["max_abs"] = number(c.rms), number(c.max_abs)
            channels.append(d)
        return {
            "log_dir": str(self.log_dir),
            "controller": self.controller,
            "logged_controller": self.logged_controller,
            "own_controller": self.own_controller,
            "cycles": self.cycles,
            "identical": self.identical,
            "regression": self.regression,
            "first_differing_cycle": self.first_cycle,
            "channels": channels,
            "notes": list(self.notes),
        }


# -- reading a log -------------------------------------------------------------------------------


def load_flight(directory: str | Path) -> LoggedFlight:
    """Read a flight log directory for a replay.

    Raises:
        InputError: a file is missing or wrong (named, with its line where there is one), or the
            log has no measured states (written before replays were possible).
    """
    from groundstation import schema
    from groundstation.config import load_pair_config, plain_data
    from groundstation.core.params import ControllerParams
    from groundstation.log.records import MEASURED_FIELDS, measured_state
    from groundstation.setup import resolve_setup

    d = Path(directory)
    if not d.is_dir():
        raise InputError("not a flight log directory (no such directory)", str(d))
    notes: list[str] = []
    for name in ("config.yaml", "controller.yaml", "mission.yaml", "plan.json", "timeseries.csv"):
        if not (d / name).is_file():
            raise InputError(f"{name} is missing: not a complete flight log", str(d))
    pair = load_pair_config(d / "config.yaml")
    controller = schema.build(
        ControllerParams, schema.load_yaml_file(d / "controller.yaml"), str(d / "controller.yaml")
    )
    mission = _load_mission(d / "mission.yaml", notes)
    setup = resolve_setup(pair, controller, mission, simulated=False)
    if plain_data(setup.pair) != plain_data(pair):
        raise InputError(
            "config.yaml is not the resolved config of this mission (its payload or models change when resolved again)",
            str(d / "config.yaml"),
        )
    plan = setup.flight_plan(bar_start=_bar_start(d / "plan.json"))
    names = (
        ["t_s", "phase_1"]
        + [f"meas{i}_{f}" for i in range(2) for f in MEASURED_FIELDS]
        + [f"cmd{i}_{c}" for i in range(2) for c, _ in COMMAND_CHANNELS]
    )
    cols = _read_columns(d / "timeseries.csv", names, notes)
    n = cols["t_s"].size
    states = []
    k = len(MEASURED_FIELDS)
    for row in range(n):
        pair_states = []
        for i in range(2):
            values = [float(cols[f"meas{i}_{f}"][row]) for f in MEASURED_FIELDS]
            if not all(math.isfinite(v) for v in values[: k - 4]):
                raise InputError(
                    f"row {row + 2}: vehicle {i}'s measured state is not finite (a replay needs the "
                    "states the controller stepped on)",
                    str(d / "timeseries.csv"),
                    row + 2,
                )
            pair_states.append(measured_state(values))
        states.append((pair_states[0], pair_states[1]))
    commands = {name: cols[name] for name in names if name.startswith("cmd")}
    operator = _operator_requests(d / "operator.json") if (d / "operator.json").is_file() else ()
    retunes = _latency_retunes(d / "latency.json") if (d / "latency.json").is_file() else ()
    return LoggedFlight(
        d, setup, plan, cols["t_s"], tuple(states), commands, tuple(notes), operator, cols["phase_1"], retunes
    )


def _json_list(path: Path, what: str) -> list[Any]:
    """A side file of the log holding a JSON list; one-line errors naming the file."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read: {exc}", str(path)) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"not JSON: {exc.msg}", str(path), exc.lineno) from None
    if not isinstance(data, list):
        raise InputError(f"expected a list of {what}", str(path))
    return data


def _latency_retunes(path: Path) -> tuple[tuple[int, Any], ...]:
    """``latency.json``: ``[{"from_cycle": int, "controller": {...plain ControllerParams...}, ...}]``,
    the controllers the live delay compensation switched to (see ``groundstation/runtime/latency.py``)."""
    from groundstation import schema
    from groundstation.core.params import ControllerParams

    data = _json_list(path, "updates")
    out = []
    for i, entry in enumerate(data):
        if not isinstance(entry, dict) or not isinstance(entry.get("from_cycle"), int):
            raise InputError(f"[{i}]: expected {{from_cycle: int, controller: {{...}}}}", str(path))
        params = schema.build(ControllerParams, entry.get("controller"), str(path), f"[{i}].controller")
        out.append((int(entry["from_cycle"]), params))
    return tuple(out)


def _operator_requests(path: Path) -> tuple[OperatorRequest, ...]:
    """``operator.json``: ``[{"cycle": int, "t_s": float, "requested": action, "accepted": bool, ...}]``."""
    from groundstation.mission.flightplan import OperatorAction

    data = _json_list(path, "operator actions")
    out = []
    for k, entry in enumerate(data):
        try:
            cycle, t_s, accepted = entry["cycle"], float(entry["t_s"]), entry["accepted"]
            requested = OperatorAction(entry["requested"]).value
            if not (isinstance(cycle, int) and cycle >= 0 and isinstance(accepted, bool)):
                raise ValueError("cycle must be a count, accepted true or false")
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"[{k}]: expected cycle, t_s, requested and accepted ({exc})", str(path)) from None
        out.append(OperatorRequest(cycle, requested, t_s, accepted))
    return tuple(out)


def _load_mission(path: Path, notes: list[str]) -> Mission:
    """The mission as flown; without its scenario file when that is not found next to the log."""
    import yaml

    from groundstation import schema
    from groundstation.mission.loader import load_mission, mission_from_node

    root = schema.load_yaml_file(path)
    node = schema.find_node(root, "scenario")
    if isinstance(node, yaml.ScalarNode) and node.tag == "tag:yaml.org,2002:str" and node.value.strip():
        rel = Path(node.value)
        target = rel if rel.is_absolute() else path.parent / rel
        if not target.is_file():
            kept = [(k, v) for k, v in root.value if not (isinstance(k, yaml.ScalarNode) and k.value == "scenario")]
            root = yaml.MappingNode(root.tag, kept, root.start_mark, root.end_mark, root.flow_style)
            notes.append(
                f"the mission's scenario file {node.value} is not next to the log: mission loaded without "
                "its scenario (the controller does not depend on it; a model error is in config.yaml)"
            )
            return mission_from_node(root, str(path))
    return load_mission(path)


def _bar_start(path: Path) -> Pose:
    from groundstation.mission.trajectories import Pose

    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        bar = data["bar_start"]
        x, y, z = (float(v) for v in bar["position_m"])
        return Pose((x, y, z), float(bar["yaw_rad"]), float(bar["pitch_rad"]))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read: {exc}", str(path)) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"not JSON: {exc.msg}", str(path), exc.lineno) from None
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(
            f"bar_start: expected position_m [x, y, z], yaw_rad and pitch_rad ({exc})", str(path)
        ) from None


def _read_columns(path: Path, names: Sequence[str], notes: list[str]) -> dict[str, np.ndarray]:
    """The named columns of ``timeseries.csv``; a cut-off last row (a crash) is left out, noted."""
    import numpy as np

    values: list[list[float]] = []
    bad: tuple[int, str] | None = None  # a row that did not parse: an error unless it is the last
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise InputError("empty file (no header)", str(path))
            missing = [n for n in names if n not in header]
            if any(n.startswith("meas") for n in missing):
                raise InputError(
                    "no measured-state columns (meas0_t_s ...): this log was written before replays were "
                    "possible; fly or simulate it again to replay it",
                    str(path),
                )
            if missing:
                raise InputError(f"column {missing[0]} is missing", str(path), 1)
            index = [header.index(n) for n in names]
            for line, row in enumerate(reader, start=2):
                if bad is not None:
                    raise InputError(f"row {bad[0]}: {bad[1]}", str(path), bad[0])
                try:
                    if len(row) != len(header):
                        raise ValueError(f"{len(row)} values for {len(header)} columns")
                    values.append([float(row[j]) for j in index])
                except ValueError as exc:
                    bad = (line, str(exc))
        with open(path, "rb") as fb:
            fb.seek(-1, 2)
            if bad is None and values and fb.read(1) != b"\n":  # every row ends with one: cut in its last value
                values.pop()
                bad = (0, "cut off")
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"cannot read: {exc}", str(path)) from None
    if bad is not None:
        notes.append(f"the last row of timeseries.csv is cut off (a crash?): replayed the {len(values)} complete rows")
    if not values:
        raise InputError("no control cycle logged", str(path))
    data = np.array(values, dtype=float)
    return {n: data[:, j] for j, n in enumerate(names)}


# -- the replay ----------------------------------------------------------------------------------


def replay_flight(flight: LoggedFlight, controller: ControllerParams | None = None) -> ReplayReport:
    """Run the control core over ``flight``'s logged states and compare its commands with the log.

    Args:
        flight: the log, read by :func:`load_flight`.
        controller: the parameters to replay with; None: the controller that flew.

    Raises:
        InputError: the control core refused a logged state (the message names the cycle).
    """
    import numpy as np

    from groundstation.core.controller import FormationController
    from groundstation.cycle import ControlCycle
    from groundstation.mission.flightplan import PHASE_CODES, OperatorAction

    setup = flight.setup
    params = controller if controller is not None else setup.controller
    core = FormationController(params, setup.vehicle_models, setup.geometry)
    first = flight.states[0]
    origin = min(first[0].t_s, first[1].t_s) - float(flight.plan_t_s[0])
    cycle = ControlCycle(core, flight.plan, clock_origin_s=origin)
    n = flight.cycles
    replayed = {name: np.empty(n) for name in flight.commands}
    plan_t = np.empty(n)
    phases = np.empty(n)
    notes = list(flight.notes)
    requests = list(flight.operator)
    retunes = list(flight.retunes) if controller is None else []  # another preset: not the flight's retunes
    for k, states in enumerate(flight.states):
        while retunes and retunes[0][0] <= k:  # the live delay compensation's update, as the flight did
            cycle.controller = FormationController(retunes.pop(0)[1], setup.vehicle_models, setup.geometry)
        while requests and requests[0].cycle <= k:  # as the flight did: before this cycle, at its time
            req = requests.pop(0)
            outcome = cycle.request(OperatorAction(req.requested), min(states[0].t_s, states[1].t_s))
            if outcome.t_s != req.t_s or outcome.accepted != req.accepted:
                notes.append(
                    f"operator action {req.requested!r} before cycle {k}: replayed at t = {outcome.t_s!r} s "
                    f"({'accepted' if outcome.accepted else 'refused'}), logged at t = {req.t_s!r} s "
                    f"({'accepted' if req.accepted else 'refused'})"
                )
        try:
            result = cycle.step(states)
        except ValueError as exc:  # NonFiniteInputError and friends
            raise InputError(
                f"cycle {k} (row {k + 2}): the control core refused the logged state: {exc}",
                str(flight.directory / "timeseries.csv"),
                k + 2,
            ) from None
        plan_t[k] = result.plan.t_s
        phases[k] = PHASE_CODES[result.plan.phase]
        for i, cmd in enumerate(result.output.commands):
            values = (cmd.roll_rad, cmd.pitch_rad, cmd.yaw_rad, cmd.climb_rate_m_s, cmd.thrust)
            for (name, _), v in zip(COMMAND_CHANNELS, values):
                replayed[f"cmd{i}_{name}"][k] = math.nan if v is None else v
    clock = np.flatnonzero(plan_t != flight.plan_t_s)
    if clock.size:
        k = int(clock[0])
        notes.append(
            f"the plan clock differs from the log's from cycle {k} (logged t = {flight.plan_t_s[k]!r} s, "
            f"replayed {plan_t[k]!r} s): the flight's clock did not run as its measurements say"
        )
    if flight.phases is not None and flight.phases.size == n:
        off = np.flatnonzero(phases != flight.phases)
        if off.size:
            k = int(off[0])
            names = {float(code): phase.value for phase, code in PHASE_CODES.items()}
            notes.append(
                f"the flight phase differs from the log's from cycle {k} (logged "
                f"{names.get(float(flight.phases[k]), flight.phases[k])}, replayed {names[float(phases[k])]}): "
                "an operator action missing from operator.json?"
            )
    channels = []
    for i in range(2):
        for name, unit in COMMAND_CHANNELS:
            logged, mine = flight.commands[f"cmd{i}_{name}"], replayed[f"cmd{i}_{name}"]
            if np.all(np.isnan(logged)) and np.all(np.isnan(mine)):
                continue  # the vertical channel this vehicle's autopilot does not take
            channels.append(_difference(i, name, unit, logged, mine, flight.plan_t_s))
    return ReplayReport(
        flight.directory,
        params.name,
        setup.controller.name,
        params == setup.controller,
        n,
        tuple(channels),
        tuple(notes),
        replayed,
    )


def _difference(
    vehicle: int, name: str, unit: str, logged: np.ndarray, mine: np.ndarray, plan_t_s: np.ndarray
) -> ChannelDifference:
    import numpy as np

    both_nan = np.isnan(logged) & np.isnan(mine)
    same = (logged == mine) | both_nan
    diff = np.where(both_nan, 0.0, mine - logged)
    if name == "yaw_rad":
        diff = (diff + math.pi) % (2.0 * math.pi) - math.pi
    diff = np.where(np.isnan(diff) & ~same, math.inf, diff)  # one side NaN, the other not
    differing = np.flatnonzero(~same)
    first = int(differing[0]) if differing.size else None
    return ChannelDifference(
        vehicle=vehicle,
        channel=name,
        unit=unit,
        rms=float(np.sqrt(np.mean(diff**2))) if diff.size else 0.0,
        max_abs=float(np.max(np.abs(diff))) if diff.size else 0.0,
        differing=int(differing.size),
        first_cycle=first,
        first_t_s=None if first is None else float(plan_t_s[first]),
    )


# -- the command ---------------------------------------------------------------------------------


_LABELS = {
    "roll_rad": "roll",
    "pitch_rad": "pitch",
    "yaw_rad": "yaw",
    "climb_rate_m_s": "climb rate",
    "thrust_1": "thrust",
}


def _table(report: ReplayReport) -> Any:
    from rich.table import Table

    if report.own_controller:
        title = f"replay of {report.log_dir} with its own controller '{report.controller}'"
    else:
        title = f"replay of {report.log_dir} with '{report.controller}' (flown with '{report.logged_controller}')"
    t = Table(title=f"{title}: {report.cycles} cycles", title_justify="left")
    t.add_column("vehicle")
    t.add_column("command")
    for col in ("rms", "max", "cycles differing", "first differing cycle"):
        t.add_column(col, justify="right")
    for c in report.channels:
        first = "-" if c.first_cycle is None else f"{c.first_cycle} (t = {c.first_t_s:.2f} s)"
        t.add_row(
            str(c.vehicle),
            f"{_LABELS[c.channel]} [{c.unit}]",
            f"{c.rms:.3g}",
            f"{c.max_abs:.3g}",
            str(c.differing),
            first,
        )
    return t


def register(app: typer.Typer) -> None:
    """Add the ``replay`` command to ``app``."""

    @app.command(
        help="Re-run the control core open loop over a log's measurements and compare its commands.\n\n"
        "With the controller that flew, every command must be the logged one, bit for bit (exit 1 if not: "
        "the control core changed). With --controller/--controllers, the differences show what another "
        "preset or gain set would have commanded on the same measurements (exit 0)."
    )
    def replay(
        log_dir: Path = typer.Argument(..., help="A flight log directory (written by sim --log or fly --log)."),
        controller: str | None = typer.Option(
            None, "--controller", "-c", help="Replay with this preset instead of the one that flew."
        ),
        controllers: Path | None = typer.Option(
            None, "--controllers", help="Controllers file for --controller (default: the shipped one)."
        ),
        json_out: Path | None = typer.Option(None, "--json", help="Also write the report as JSON here."),
    ) -> None:
        """Re-run the control core open loop over a log's measurements and compare its commands.

        With the controller that flew, the commands must be the logged ones bit for bit (exit 1 if
        not: the core changed). With --controller/--controllers, the differences show what another
        preset would have commanded on the same measurements (exit 0).
        """
        from rich.console import Console

        from groundstation.config import load_controller

        err = Console(stderr=True)

        def fail(message: str) -> None:
            err.print(f"[bold red]error:[/] {message}", highlight=False, markup=True, soft_wrap=True)
            raise typer.Exit(2)

        try:
            flight = load_flight(log_dir)
            other = (
                load_controller(controller, controllers) if controller is not None or controllers is not None else None
            )
            report = replay_flight(flight, other)
        except (InputError, ValueError) as exc:
            fail(str(exc))
            return
        console = Console()
        console.print(_table(report))
        for note in report.notes:
            console.print(f"[yellow]note:[/] {note}", highlight=False, soft_wrap=True)
        if report.identical:
            console.print(f"[green]identical:[/] every command of the {report.cycles} cycles is the logged one")
        elif report.regression:
            console.print(
                f"[bold red]REGRESSION:[/] the controller that flew commands differently from cycle "
                f"{report.first_cycle}",
                highlight=False,
            )
        else:
            console.print(f"differs from the logged commands from cycle {report.first_cycle}", highlight=False)
        if json_out is not None:
            try:
                json_out.write_text(json.dumps(report.as_dict(), indent=2) + "\n", encoding="utf-8")
            except OSError as exc:
                fail(f"{json_out}: cannot write: {exc.strerror or exc}")
        raise typer.Exit(1 if report.regression else 0)
