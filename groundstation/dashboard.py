"""The operator's terminal dashboard (rich): formation and payload errors, adapted parameters,
vehicle modes and links, a vehicle whose tilt has sat at its limit, the control loop's timing,
the keys, and the last messages.

:func:`render` is a pure function of a snapshot; :class:`Dashboard` only keeps the latest one and
draws it from a thread of its own at a bounded rate (10 Hz by default), never from the control
loop: ``update`` and ``message`` only store. It measures what drawing costs and shows it
(``ms/frame``, a moving average of the drawing thread's CPU time).

Drawing a frame costs several milliseconds of CPU and holds the GIL meanwhile: drawn by a thread
of the flight's own process, it made 5-10 % of a live flight's cycles late (measured:
docs/operator-tools.md). So ``fly`` and ``sim --realtime`` draw in a process of their own
(:class:`DashboardProcess`): the flight's process only sends the latest snapshot and the new
messages down a pipe, at most ``refresh_hz`` times a second, from a thread.

Around a flight (:func:`fly_with_operator` for ``groundstation fly``, :func:`sim_realtime` for
``groundstation sim --realtime``): the dashboard and the operator's keys
(:mod:`groundstation.runtime.keys`), read only with the dashboard on and stdin a terminal
(:func:`terminal_setup` says why not otherwise). The flight runs off the terminal: ``fly``'s
control loop in the asyncio loop, the simulator in a worker thread; the key reader only queues
actions (:class:`groundstation.cycle.OperatorInbox`).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console, Group
from rich.live import Live
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from groundstation.cycle import TILT_WINDOW_S, CycleSnapshot, OperatorInbox
from groundstation.runtime.keys import KEY_HELP, KeyReader
from groundstation.sim.metrics import SUSTAINED_TILT_AT_LIMIT

REFRESH_HZ = 10.0
"""Frames per second at most."""
DRAW_NICENESS = 10
"""The drawing process runs this much nicer than the flight's (Unix niceness)."""

_Q_NAMES = ("x [m]", "y [m]", "z [m]", "alpha [deg]", "beta [deg]", "rho [m]")


def _num(x: float | None, fmt: str = "{:+.3f}") -> str:
    """A number, or "-" when there is none (None, NaN, infinity): never "nan" on the operator's screen."""
    return "-" if x is None or not math.isfinite(x) else fmt.format(x)


def _command_text(c: Any) -> str:
    if c is None:
        return "-"
    if c.thrust is not None:
        return _num(c.thrust, "{:.3f}")
    return _num(c.climb_rate_m_s, "{:+.2f} m/s")


def _tilt_limit_warning(s: CycleSnapshot) -> Text | None:
    """One red line naming the vehicles whose commanded tilt sat at its limit for more than
    ``SUSTAINED_TILT_AT_LIMIT`` of the last ``TILT_WINDOW_S`` (None: no such vehicle)."""
    names = [
        f"{v.name} {100 * f:.0f} %"
        for v, f in zip(s.vehicles, s.tilt_at_limit)
        if math.isfinite(f) and f > SUSTAINED_TILT_AT_LIMIT
    ]
    if not names:
        return None
    return Text(
        f"TILT AT LIMIT {', '.join(names)} of the last {TILT_WINDOW_S:g} s: the loop is saturating"
        " (a limit cycle or too little tilt for the plan)",
        style="bold red",
    )


def _degrees(x: float | None) -> float | None:
    return None if x is None else math.degrees(x)


class _ParameterTables:
    """The adapted parameters, split into as many tables as the console's width needs, so that no
    value or name is cut to "0.4…" (ten parameters do not fit an 80-column terminal in one row)."""

    def __init__(self, names: tuple[str, ...], rows: list[tuple[str, Any]]) -> None:
        self.names = names
        self.rows = [(label, [_num(float(x), "{:.3f}") for x in values]) for label, values in rows]

    def __rich_console__(self, console: Console, options: Any) -> Any:
        label_w = max([len("vehicle")] + [len(label) for label, _ in self.rows])
        widths = [
            max([len(name)] + [len(cells[k]) for _, cells in self.rows if k < len(cells)])
            for k, name in enumerate(self.names)
        ]
        groups: list[list[int]] = [[]]
        used = label_w + 3  # each column: its width, 2 of padding, 1 of separator
        for k, w in enumerate(widths):
            if groups[-1] and used + w + 3 > options.max_width:
                groups.append([])
                used = label_w + 3
            groups[-1].append(k)
            used += w + 3
        for g, ks in enumerate(groups):
            th = Table(title="adapted parameters" if g == 0 else None, title_justify="left", show_edge=False)
            th.add_column("vehicle")
            for k in ks:
                th.add_column(self.names[k], justify="right")
            for label, cells in self.rows:
                th.add_row(label, *[cells[k] if k < len(cells) else "-" for k in ks])
            yield th


@dataclass(frozen=True)
class DashboardStatus:
    """The dashboard's own line: the keys and what drawing costs.

    Attributes:
        keys: the keys the operator has (None: no keys, ``keys_off`` says why).
        keys_off: why there are no keys (``--no-dashboard``, stdin not a terminal).
        frame_ms: CPU time of drawing one frame, moving average [ms] (NaN: none drawn yet).
        refresh_hz: frames per second at most.
    """

    keys: str | None = None
    keys_off: str = "no keys"
    frame_ms: float = math.nan
    refresh_hz: float = REFRESH_HZ


def render(snapshot: CycleSnapshot | None, messages: list[str], status: DashboardStatus | None = None) -> Group:
    """The dashboard for one snapshot (None: waiting for the first cycle)."""
    parts: list[Any] = []
    if snapshot is None:
        parts.append(Text("waiting for the first control cycle...", style="dim"))
    else:
        s = snapshot
        head = Table.grid(padding=(0, 2))
        resume = " (space resumes)" if status is not None and status.keys else ""
        if s.failsafe.startswith("HOLD"):
            resume = " by a failsafe (r resumes once cleared)"
        phase = (
            Text(f"PAUSED{resume}", style="bold yellow") if s.paused else Text(f"phase {s.phase}", style="bold cyan")
        )
        head.add_row(
            phase,
            f"plan t = {_num(s.t_s, '{:7.2f}')} s",
            f"mission t = {_num(s.mission_t_s, '{:7.2f}')} s",
            f"{s.cycles} cycles",
            f"payload error {_num(s.payload_error_m, '{:.3f}')} m"
            if math.isfinite(s.payload_error_m)
            else "payload not tracked",
        )
        loop = [f"loop {_num(s.loop_rate_hz, '{:5.1f}')} Hz"]
        if math.isfinite(s.latency_ms):
            loop.append(f"latency max {s.latency_ms:.1f} ms")
        loop.append(f"{s.late_cycles} late cycles")
        if math.isfinite(s.measurement_age_ms):
            loop.append(f"measurement age {s.measurement_age_ms:.1f} ms")
        if s.dropped_frames:
            loop.append(f"{s.dropped_frames} stale dropped")
        head.add_row(*loop)
        parts.append(head)
        if s.failsafe:
            parts.append(Text(f"FAILSAFE {s.failsafe}", style="bold red"))
        q = Table(title="formation error q_des - q", title_justify="left", show_edge=False)
        for name in _Q_NAMES:
            q.add_column(name, justify="right")
        qt = np.asarray(s.q_tilde, dtype=float)
        q.add_row(
            *[
                _num(float(np.degrees(v)) if k in (3, 4) else float(v), "{:+.2f}" if k in (3, 4) else "{:+.3f}")
                for k, v in enumerate(qt)
            ]
        )
        parts.append(q)
        veh = Table(title="vehicles", title_justify="left", show_edge=False)
        for col in ("vehicle", "mode", "armed", "link", "x, y, z [m]", "roll, pitch [deg]", "thrust / climb"):
            veh.add_column(col, justify="right")
        for v in s.vehicles:
            c = v.command
            armed = "-" if v.armed is None else ("yes" if v.armed else "no")
            veh.add_row(
                v.name,
                "-" if v.mode is None else str(v.mode),
                armed,
                f"{_num(v.link_age_s, '{:.1f}')} s",
                ", ".join(_num(float(p), "{:+.2f}") for p in v.pos_m),
                "-"
                if c is None
                else f"{_num(_degrees(c.roll_rad), '{:+.1f}')}, {_num(_degrees(c.pitch_rad), '{:+.1f}')}",
                _command_text(c),
            )
        parts.append(veh)
        saturated = _tilt_limit_warning(s)
        if saturated is not None:
            parts.append(saturated)
        labels = [s.vehicles[i].name if i < len(s.vehicles) else str(i) for i in range(len(s.theta))]
        parts.append(_ParameterTables(tuple(s.theta_names), list(zip(labels, s.theta))))
    if messages:
        parts.append(Panel(Text("\n".join(messages[-6:])), title="messages", title_align="left"))  # no markup
    if status is not None:
        keys = (
            Text(f"keys: {status.keys}", style="bold")
            if status.keys
            else Text(f"keys off: {status.keys_off}", style="dim")
        )
        cost = (
            f"dashboard {status.frame_ms:.1f} ms/frame, at most {status.refresh_hz:g} Hz"
            if math.isfinite(status.frame_ms)
            else f"dashboard at most {status.refresh_hz:g} Hz"
        )
        parts += [keys, Text(cost, style="dim")]
    return Group(*parts)


class Dashboard:
    """Live view drawn by its own thread at most ``refresh_hz`` times a second; ``update`` and
    ``message`` only store (the control loop never draws nor waits for the terminal).

    Args:
        console: where to draw.
        refresh_hz: frames per second at most (a frame is drawn only when something changed).
        keys: the keys to show (None: ``keys_off`` says why there are none).
    """

    def __init__(
        self,
        console: Console | None = None,
        *,
        refresh_hz: float = REFRESH_HZ,
        keys: str | None = None,
        keys_off: str = "no keys",
    ) -> None:
        self._snapshot: CycleSnapshot | None = None
        self._messages: deque[str] = deque(maxlen=50)
        self.refresh_hz = refresh_hz
        self.keys = keys
        self.keys_off = keys_off
        self.frame_ms = math.nan
        self.frames = 0
        self._dirty = True
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._live = Live(console=console, auto_refresh=False, get_renderable=self._renderable)

    def status(self) -> DashboardStatus:
        return DashboardStatus(self.keys, self.keys_off, self.frame_ms, self.refresh_hz)

    def _renderable(self) -> Group:
        return render(self._snapshot, list(self._messages), self.status())

    def update(self, snapshot: CycleSnapshot) -> None:
        self._snapshot = snapshot
        self._dirty = True

    def message(self, text: str) -> None:
        self._messages.append(text)
        self._dirty = True

    def draw(self) -> float:
        """Draw one frame now; its CPU cost [ms] (also folded into :attr:`frame_ms`)."""
        self._dirty = False
        t0 = time.thread_time()
        self._live.refresh()
        cost = 1000.0 * (time.thread_time() - t0)
        self.frame_ms = cost if not math.isfinite(self.frame_ms) else 0.9 * self.frame_ms + 0.1 * cost
        self.frames += 1
        return cost

    def _run(self) -> None:
        period = 1.0 / self.refresh_hz
        while not self._stop.wait(period):
            if self._dirty:
                self.draw()

    def __enter__(self) -> Dashboard:
        self._live.__enter__()
        self._thread = threading.Thread(target=self._run, name="dashboard", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.draw()
        self._live.__exit__(None, None, None)


class DashboardProcess:
    """The :class:`Dashboard` drawn by a process of its own, on the same terminal (stdout).

    The same interface: ``update`` and ``message`` only store; a thread sends the latest snapshot
    and the new messages to the drawing process at most ``refresh_hz`` times a second (a pickle of a
    few kB). That process ignores Ctrl-C (the flight's process handles it) and ends when told to or
    when its pipe closes (the flight's process gone), leaving the last frame on the screen.
    """

    def __init__(self, *, refresh_hz: float = REFRESH_HZ, keys: str | None = None, keys_off: str = "no keys") -> None:
        self.refresh_hz = refresh_hz
        self.keys = keys
        self.keys_off = keys_off
        self.sent = 0
        self._snapshot: CycleSnapshot | None = None
        self._messages: deque[str] = deque()
        self._dirty = False
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._conn: Any = None
        self._process: Any = None

    def update(self, snapshot: CycleSnapshot) -> None:
        self._snapshot = snapshot
        self._dirty = True

    def message(self, text: str) -> None:
        self._messages.append(text)
        self._dirty = True

    def _send(self) -> None:
        if not self._dirty or self._conn is None:
            return
        self._dirty = False
        with self._lock:
            messages = []
            while self._messages:
                messages.append(self._messages.popleft())
            try:
                self._conn.send((self._snapshot, messages))
                self.sent += 1
            except (OSError, EOFError):  # the drawing process is gone: the flight goes on without it
                self._conn = None

    def _run(self) -> None:
        period = 1.0 / self.refresh_hz
        while not self._stop.wait(period):
            self._send()

    def __enter__(self) -> DashboardProcess:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        receiver, sender = ctx.Pipe(duplex=False)
        self._process = ctx.Process(
            target=_draw_process,
            args=(receiver, self.refresh_hz, self.keys, self.keys_off),
            name="dashboard",
            daemon=True,
        )
        self._process.start()
        receiver.close()
        self._conn = sender
        self._thread = threading.Thread(target=self._run, name="dashboard sender", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._dirty = True
        self._send()
        if self._conn is not None:
            with contextlib.suppress(OSError):
                self._conn.send(None)
                self._conn.close()
        if self._process is not None:
            self._process.join(timeout=5.0)
            if self._process.is_alive():
                self._process.terminate()
                self._process.join(timeout=1.0)


def _draw_process(conn: Any, refresh_hz: float, keys: str | None, keys_off: str) -> None:
    """The drawing process of :class:`DashboardProcess`: receive, keep the latest, draw."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(DRAW_NICENESS)  # the flight's process first, when the cores are busy
    with Dashboard(Console(), refresh_hz=refresh_hz, keys=keys, keys_off=keys_off) as dash:
        while True:
            try:
                item = conn.recv()
            except (EOFError, OSError):
                break
            if item is None:
                break
            snapshot, messages = item
            for text in messages:
                dash.message(text)
            if snapshot is not None:
                dash.update(snapshot)


# -- around a flight -------------------------------------------------------------------------

STATUS_PERIOD_S = 1.0
"""Without the dashboard, ``sim --realtime`` prints a status line this often (simulated time) [s]."""


@dataclass(frozen=True)
class TerminalSetup:
    """What the terminal offers the operator.

    Attributes:
        dashboard: draw the live dashboard.
        keys: read the operator's keys from stdin.
        keys_off: why there are no keys (for the operator).
    """

    dashboard: bool
    keys: bool
    keys_off: str = ""


def terminal_setup(console: Console, *, no_dashboard: bool, stdin_fd: int | None = None) -> TerminalSetup:
    """Dashboard and keys for this terminal: keys need the dashboard and stdin a TTY."""
    try:
        stdin_tty = os.isatty(sys.stdin.fileno() if stdin_fd is None else stdin_fd)
    except (OSError, ValueError, AttributeError):  # no real stdin (closed, a test runner's buffer)
        stdin_tty = False
    if no_dashboard:
        return TerminalSetup(False, False, "--no-dashboard")
    if not console.is_terminal:
        return TerminalSetup(False, False, "the output is not a terminal")
    if not stdin_tty:
        return TerminalSetup(True, False, "stdin is not a terminal")
    return TerminalSetup(True, True)


def keys_note(term: TerminalSetup) -> str:
    """One line for the operator about the keys."""
    if term.keys:
        return f"keys: {KEY_HELP}"
    return f"keys off ({term.keys_off}): Ctrl-C is the only way to stop"


@contextlib.contextmanager
def _dashboard(console: Console, term: TerminalSetup) -> Iterator[Dashboard | DashboardProcess | None]:
    """The dashboard for ``term``: in a process of its own when drawing on this process's stdout."""
    if not term.dashboard:
        yield None
        return
    keys = KEY_HELP if term.keys else None
    view: Dashboard | DashboardProcess = (
        DashboardProcess(keys=keys, keys_off=term.keys_off)
        if console.file is sys.stdout
        else Dashboard(console, keys=keys, keys_off=term.keys_off)
    )
    with view as dash:
        yield dash


@contextlib.contextmanager
def _keys(
    term: TerminalSetup, inbox: OperatorInbox, say: Callable[[str], None], fd: int | None
) -> Iterator[KeyReader | None]:
    if not term.keys:
        yield None
        return
    with KeyReader(inbox.put, say, fd=fd) as reader:
        yield reader


def _printer(console: Console) -> Callable[[str], None]:
    return lambda text: console.print(text, highlight=False)


async def fly_with_operator(
    options: Any,
    console: Console,
    term: TerminalSetup,
    sink_factories: Sequence[Any] = (),
    *,
    key_fd: int | None = None,
) -> Any:
    """``groundstation fly``: the live flight with the dashboard and the keys (as ``term`` allows;
    ``key_fd``: where the keys come from, default stdin). Returns the
    :class:`~groundstation.runtime.flight.FlightReport`."""
    from groundstation.runtime.flight import fly

    inbox = OperatorInbox()
    with _dashboard(console, term) as dash:
        say = dash.message if dash is not None else _printer(console)
        with _keys(term, inbox, say, key_fd):
            return await fly(
                options,
                on_message=say,
                on_cycle=dash.update if dash is not None else None,
                inbox=inbox,
                sink_factories=sink_factories,
            )


def sim_realtime(
    setup: Any,
    console: Console,
    term: TerminalSetup,
    *,
    seed: int,
    log_dir: Path | None,
    sink_factories: Sequence[Any] = (),
    key_fd: int | None = None,
    speed: float = 1.0,
) -> Any:
    """``groundstation sim --realtime``: the built-in simulator paced to the wall clock (``speed``
    times real time), with the dashboard and the keys (``key_fd``: default stdin). Returns the
    :class:`~groundstation.sim.runner.SimulationResult`; Ctrl-C stops the simulation (the log is
    closed) and raises ``KeyboardInterrupt``."""
    from groundstation.sim.runner import RealTimePacer, SimulationInterrupted, run_simulation

    inbox = OperatorInbox()
    stop = threading.Event()
    pacer = RealTimePacer(speed=speed, stop=stop)

    async def main() -> Any:
        with _dashboard(console, term) as dash:
            say = dash.message if dash is not None else _printer(console)
            on_cycle = dash.update if dash is not None else _status_printer(console)
            with _keys(term, inbox, say, key_fd):
                try:
                    return await asyncio.to_thread(
                        run_simulation,
                        setup,
                        seed=seed,
                        log_dir=log_dir,
                        operator=lambda t: inbox.drain(),
                        pace=pacer,
                        on_cycle=on_cycle,
                        on_message=say,
                        sink_factories=sink_factories,
                    )
                finally:
                    stop.set()  # a cancelled wait (Ctrl-C) must also end the worker thread

    try:
        return asyncio.run(main())
    except SimulationInterrupted:
        raise KeyboardInterrupt from None


def _status_printer(console: Console) -> Callable[[CycleSnapshot], None]:
    """A status line per :data:`STATUS_PERIOD_S` of simulated time (no dashboard)."""
    next_t = [0.0]

    def on_cycle(s: CycleSnapshot) -> None:
        if s.t_s + 1e-9 < next_t[0]:
            return
        next_t[0] = s.t_s + STATUS_PERIOD_S
        err = f"{s.payload_error_m:.3f} m" if math.isfinite(s.payload_error_m) else "-"
        mission = f"{s.mission_t_s:7.2f} s" if math.isfinite(s.mission_t_s) else "      -"
        console.print(f"t = {s.t_s:7.2f} s  mission {mission}  {s.phase:8s}  payload error {err}", highlight=False)
        with contextlib.suppress(Exception):
            console.file.flush()

    return on_cycle
