"""The operator's terminal dashboard (rich): formation and payload errors, adapted parameters,
vehicle modes and links, and the last messages.

:func:`render` is a pure function of a snapshot; :class:`Dashboard` only keeps the latest one and
lets rich's own refresh thread draw it a few times per second, so the control loop never waits for
the terminal (rendering a table costs a few milliseconds: dependencies.md).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np
from rich.console import Console, Group
from rich.live import Live
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from groundstation.runtime.flight import CycleSnapshot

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
        widths = [max([len(name)] + [len(cells[k]) for _, cells in self.rows if k < len(cells)])
                  for k, name in enumerate(self.names)]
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


def render(snapshot: CycleSnapshot | None, messages: list[str]) -> Group:
    """The dashboard for one snapshot (None: waiting for the first cycle)."""
    parts: list[Any] = []
    if snapshot is None:
        parts.append(Text("waiting for the first control cycle...", style="dim"))
    else:
        s = snapshot
        head = Table.grid(padding=(0, 2))
        head.add_row(Text(f"phase {s.phase}", style="bold cyan"), f"plan t = {_num(s.t_s, '{:7.2f}')} s",
                     f"mission t = {_num(s.mission_t_s, '{:7.2f}')} s", f"{s.cycles} cycles",
                     f"loop {_num(s.loop_rate_hz, '{:5.1f}')} Hz",
                     f"payload error {_num(s.payload_error_m, '{:.3f}')} m" if math.isfinite(s.payload_error_m)
                     else "payload not tracked")
        parts.append(head)
        q = Table(title="formation error q_des - q", title_justify="left", show_edge=False)
        for name in _Q_NAMES:
            q.add_column(name, justify="right")
        qt = np.asarray(s.q_tilde, dtype=float)
        q.add_row(*[_num(float(np.degrees(v)) if k in (3, 4) else float(v), "{:+.2f}" if k in (3, 4) else "{:+.3f}")
                    for k, v in enumerate(qt)])
        parts.append(q)
        veh = Table(title="vehicles", title_justify="left", show_edge=False)
        for col in ("vehicle", "mode", "armed", "link", "x, y, z [m]", "roll, pitch [deg]", "thrust / climb"):
            veh.add_column(col, justify="right")
        for v in s.vehicles:
            c = v.command
            armed = "-" if v.armed is None else ("yes" if v.armed else "no")
            veh.add_row(v.name, "-" if v.mode is None else str(v.mode), armed,
                        f"{_num(v.link_age_s, '{:.1f}')} s",
                        ", ".join(_num(float(p), "{:+.2f}") for p in v.pos_m),
                        "-" if c is None else
                        f"{_num(_degrees(c.roll_rad), '{:+.1f}')}, {_num(_degrees(c.pitch_rad), '{:+.1f}')}",
                        _command_text(c))
        parts.append(veh)
        labels = [s.vehicles[i].name if i < len(s.vehicles) else str(i) for i in range(len(s.theta))]
        parts.append(_ParameterTables(tuple(s.theta_names), list(zip(labels, s.theta))))
    if messages:
        parts.append(Panel("\n".join(messages[-6:]), title="messages", title_align="left"))
    return Group(*parts)


class Dashboard:
    """Live view; ``update`` and ``message`` are cheap and never draw (rich's thread does)."""

    def __init__(self, console: Console | None = None, *, refresh_per_second: float = 4.0) -> None:
        self._snapshot: CycleSnapshot | None = None
        self._messages: deque[str] = deque(maxlen=50)
        self._live = Live(console=console, refresh_per_second=refresh_per_second, get_renderable=self._renderable)

    def _renderable(self) -> Group:
        return render(self._snapshot, list(self._messages))

    def update(self, snapshot: CycleSnapshot) -> None:
        self._snapshot = snapshot

    def message(self, text: str) -> None:
        self._messages.append(text)

    def __enter__(self) -> Dashboard:
        self._live.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self._live.__exit__(None, None, None)
