"""Paper-style figures of flight logs (``groundstation plot``), one log or several overlaid.

Every figure function takes logs (:class:`~groundstation.log.reader.FlightLogData`) and returns a
matplotlib ``Figure`` (made without pyplot: no global state, saved with the Agg renderer), so that
tests can read the data on the axes. Time axes are the mission clock [s] (0 = first segment, the
phases around it negative or past the end); mission events (phase changes, added masses,
failsafes, links lost, a crash) are vertical lines on them. Several logs overlay with one line
each, labelled with the log's name (its directory name).

Lines carry a ``gid``: ``"data"`` for logged data, ``"event"`` for event marks and ``"limit"``
for command limits. Errors are desired minus actual.

==================  =========================================================================
file                figure
==================  =========================================================================
``error``           payload position error x, y, z and its norm [m] (the paper's Figures 4-7)
``position``        desired and actual payload position x, y, z [m] (Figure 12)
``orientation``     payload yaw and pitch error [deg] (Figure 13)
``paths3d``         both vehicles' and the payload's paths in 3D [m] (Figure 14)
``parameters``      the adapted parameters, one panel each, both vehicles
``commands``        roll and pitch [deg], climb rate [m/s] or thrust [1] sent, with their limits
==================  =========================================================================
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from groundstation.log.reader import FlightLogData
from groundstation.mission.flightplan import PHASE_CODES
from groundstation.sim.metrics import wrapped_difference

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FIGURES = ("error", "position", "orientation", "paths3d", "parameters", "commands")
"""The figures, in order; each is saved as ``NAME.png`` (or ``.svg``)."""

FORMATS = ("png", "svg")
DPI = 100

_CODE_PHASE = {code: phase.value for phase, code in PHASE_CODES.items()}
_MARKED = re.compile(r"^(event: |FAILSAFE|CRASH|ABORTED|\S+: link LOST)")
_MARK_COLOURS = {"phase": "0.75", "event": "tab:purple", "failsafe": "tab:red", "crash": "black", "link": "tab:orange"}


@dataclass(frozen=True)
class Mark:
    """A mission event on the time axis: mission time [s], short label, kind (its colour)."""

    t_s: float
    label: str
    kind: str


def event_marks(data: FlightLogData) -> list[Mark]:
    """Phase changes (from the ``phase_1`` column) and the events worth a line (added masses and
    other simulation events, failsafes, links lost, a crash), on the mission clock."""
    marks: list[Mark] = []
    s = data.series
    if data.has("phase_1") and data.has("mission_t_s") and data.rows > 1:
        codes = s["phase_1"]
        for i in np.flatnonzero(np.diff(codes) != 0) + 1:
            marks.append(Mark(float(s["mission_t_s"][i]), _CODE_PHASE.get(int(codes[i]), "?"), "phase"))
    offset = data.mission_clock_offset_s()
    if math.isfinite(offset) and data.rows:
        t0, t1 = float(s["t_s"][0]), float(s["t_s"][-1])
        for e in data.events:
            m = _MARKED.match(e.text)
            if m is None or not (t0 - 1.0 <= e.t_s <= t1 + 1.0):
                continue
            head = m.group(1)
            kind = (
                "event"
                if head.startswith("event")
                else "crash"
                if head == "CRASH"
                else "link"
                if "link LOST" in head
                else "failsafe"
            )
            marks.append(Mark(e.t_s - offset, _short(e.text), kind))
    return marks


def _short(text: str, n: int = 28) -> str:
    text = text.removeprefix("event: ")
    return text if len(text) <= n else text[: n - 1] + "…"


# -- figures ---------------------------------------------------------------------------------


def error_figure(logs: Sequence[FlightLogData]) -> Figure:
    """Payload position error (desired - actual) per axis and its norm over time [m]."""
    fig, axes = _figure(4, 1, (10, 9))
    for k, data in enumerate(logs):
        t = data.column("mission_t_s")
        for ax, axis in zip(axes[:3], "xyz"):
            _line(ax, t, data.column(f"payload_des_{axis}_m") - data.column(f"payload_{axis}_m"), data.name, k)
        _line(axes[3], t, data.column("payload_error_norm_m"), data.name, k)
    for ax, label in zip(axes, ("e_x [m]", "e_y [m]", "e_z [m]", "|e| [m]")):
        ax.set_ylabel(label)
    return _finish(fig, axes, logs, "Payload position error (desired - actual)")


def position_figure(logs: Sequence[FlightLogData]) -> Figure:
    """Desired (dashed) and actual payload position per axis over time [m]."""
    fig, axes = _figure(3, 1, (10, 8))
    for k, data in enumerate(logs):
        t = data.column("mission_t_s")
        des = _desired_label(logs, k, ("payload_des_x_m", "payload_des_y_m", "payload_des_z_m"))
        for ax, axis in zip(axes, "xyz"):
            if des is not None:
                _line(ax, t, data.column(f"payload_des_{axis}_m"), des, k, style="--", colour="0.35")
            _line(ax, t, data.column(f"payload_{axis}_m"), data.name, k)
    for ax, axis in zip(axes, "xyz"):
        ax.set_ylabel(f"{axis} [m]")
    return _finish(fig, axes, logs, "Payload position: desired (dashed) and actual")


def orientation_figure(logs: Sequence[FlightLogData]) -> Figure:
    """Payload yaw and pitch error (desired - actual) over time [deg]."""
    fig, axes = _figure(2, 1, (10, 6))
    for k, data in enumerate(logs):
        t = data.column("mission_t_s")
        yaw = np.degrees(wrapped_difference(data.column("payload_des_yaw_rad"), data.column("payload_yaw_rad")))
        pitch = np.degrees(data.column("payload_des_pitch_rad") - data.column("payload_pitch_rad"))
        _line(axes[0], t, yaw, data.name, k)
        _line(axes[1], t, pitch, data.name, k)
    axes[0].set_ylabel("yaw error [deg]")
    axes[1].set_ylabel("pitch error [deg]")
    return _finish(fig, axes, logs, "Payload orientation error (desired - actual)")


def paths3d_figure(logs: Sequence[FlightLogData]) -> Figure:
    """Both vehicles' and the payload's paths (and the desired payload path) in 3D, world ENU [m]."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 8), dpi=DPI)
    ax: Any = fig.add_subplot(projection="3d")
    many = len(logs) > 1
    for k, data in enumerate(logs):
        prefix = f"{data.name}: " if many else ""
        des = _desired_label(logs, k, ("payload_des_x_m", "payload_des_y_m", "payload_des_z_m"))
        if des is not None:
            ax.plot(
                *(data.column(f"payload_des_{a}_m") for a in "xyz"),
                "--",
                color="0.35",
                lw=1.0,
                label="desired payload" if des == "desired" else f"{des} payload",
                gid="data",
            )
        for what, cols, colour, style in (
            ("payload", "payload_{}_m", "C0", "-"),
            ("vehicle 0", "v0_{}_m", "C2", "-."),
            ("vehicle 1", "v1_{}_m", "C3", ":"),
        ):
            ax.plot(
                *(data.column(cols.format(a)) for a in "xyz"),
                style if many else "-",
                lw=1.2,
                label=f"{prefix}{what}",
                gid="data",
                color=f"C{k}" if many else colour,
                alpha=0.9,
            )
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_zlabel("z up [m]")
    fig.legend(loc="outside lower center", ncols=min(4, len(ax.get_legend_handles_labels()[1]) or 1), fontsize="small")
    fig.suptitle(f"Paths in the room — {_names(logs)}")
    return fig


def parameters_figure(logs: Sequence[FlightLogData]) -> Figure:
    """The adapted parameters over time: one panel each; vehicle 0 solid, vehicle 1 dashed."""
    names = tuple(dict.fromkeys(n for data in logs for i in range(2) for n in data.theta_names(i)))
    ncols = 3
    nrows = max(1, math.ceil(len(names) / ncols))
    fig, axes = _figure(nrows, ncols, (12, 2.4 * nrows + 1.0))
    for k, data in enumerate(logs):
        t = data.column("mission_t_s")
        for ax, name in zip(axes, names):
            for i, style in ((0, "-"), (1, "--")):
                col = f"theta{i}_{name}_1"
                if data.has(col):
                    _line(ax, t, data.column(col), f"{data.name} vehicle {i}", k, style=style)
    for ax, name in zip(axes, names):
        ax.set_title(name, fontsize="medium")
    for ax in axes[len(names) :]:
        ax.set_visible(False)
    return _finish(
        fig,
        axes[: max(1, len(names))],
        logs,
        "Adapted parameters (vehicle 0 solid, vehicle 1 dashed)",
        xlabel_axes=axes[max(0, len(names) - ncols) : len(names)],
    )


def commands_figure(logs: Sequence[FlightLogData]) -> Figure:
    """The commands sent to each vehicle: roll, pitch [deg] and climb rate [m/s] or collective
    thrust [1], with their limits from the logged config (grey dashed)."""
    fig, axes = _figure(3, 2, (12, 8))
    grid = [axes[0::2], axes[1::2]]  # per vehicle: roll, pitch, vertical
    vertical_unit = ["", ""]
    for k, data in enumerate(logs):
        t = data.column("mission_t_s")
        for i in range(2):
            roll_ax, pitch_ax, vert_ax = grid[i]
            _line(roll_ax, t, np.degrees(data.column(f"cmd{i}_roll_rad")), data.name, k)
            _line(pitch_ax, t, np.degrees(data.column(f"cmd{i}_pitch_rad")), data.name, k)
            climb = data.column(f"cmd{i}_climb_rate_m_s")
            if np.any(np.isfinite(climb)):
                _line(vert_ax, t, climb, data.name, k)
                vertical_unit[i] = vertical_unit[i] or "climb rate [m/s]"
            else:
                _line(vert_ax, t, data.column(f"cmd{i}_thrust_1"), data.name, k)
                vertical_unit[i] = vertical_unit[i] or "thrust [1]"
    if logs:
        for i in range(2):
            model = logs[0].vehicle_model(i)
            tilt = _number(model.get("max_tilt_deg"))
            for ax in grid[i][:2]:
                if tilt is not None:
                    _limits(ax, (-tilt, tilt))
            if vertical_unit[i].startswith("climb"):
                rate = _number(model.get("max_climb_rate_m_s"))
                if rate is not None:
                    _limits(grid[i][2], (-rate, rate))
            else:
                _limits(grid[i][2], (_number(model.get("min_thrust"), 0.0), _number(model.get("max_thrust"), 1.0)))
    for i in range(2):
        who = _vehicle_name(logs[0], i) if logs else f"vehicle {i}"
        grid[i][0].set_title(f"vehicle {i} ({who})", fontsize="medium")
        grid[i][0].set_ylabel("roll [deg]")
        grid[i][1].set_ylabel("pitch [deg]")
        grid[i][2].set_ylabel(vertical_unit[i] or "climb rate / thrust")
    return _finish(fig, axes, logs, "Commands sent (limits dashed)", xlabel_axes=axes[-2:])


FIGURE_FUNCTIONS: dict[str, Callable[[Sequence[FlightLogData]], Figure]] = {
    "error": error_figure,
    "position": position_figure,
    "orientation": orientation_figure,
    "paths3d": paths3d_figure,
    "parameters": parameters_figure,
    "commands": commands_figure,
}


def save_figures(
    logs: Sequence[FlightLogData], out_dir: Path, fmt: str = "png", names: Sequence[str] = FIGURES
) -> list[Path]:
    """Build each figure of ``names`` for ``logs`` and save it as ``out_dir/NAME.fmt``; the paths."""
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}: use one of {', '.join(FORMATS)}")
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in names:
        fig = FIGURE_FUNCTIONS[name](logs)
        path = out_dir / f"{name}.{fmt}"
        fig.savefig(path, format=fmt, dpi=DPI)
        paths.append(path)
    return paths


# -- helpers ---------------------------------------------------------------------------------


def _figure(nrows: int, ncols: int, size: tuple[float, float]) -> tuple[Figure, list[Axes]]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=DPI, layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    return fig, list(axes.ravel())


def _line(
    ax: Axes, t: np.ndarray, y: np.ndarray, label: str, k: int, *, style: str = "-", colour: str | None = None
) -> None:
    """Log number ``k``'s line (its colour ``Ck``; later logs a little transparent to show overlays)."""
    ax.plot(t, y, style, lw=1.0, label=label, gid="data", color=colour or f"C{k % 10}", alpha=1.0 if k == 0 else 0.8)


def _limits(ax: Axes, bounds: tuple[float | None, float | None]) -> None:
    for k, b in enumerate(bounds):
        if b is not None:
            ax.axhline(b, color="0.5", ls="--", lw=0.8, gid="limit", label="limit" if k == 0 else "_nolegend_")


def _finish(
    fig: Figure,
    axes: Sequence[Axes],
    logs: Sequence[FlightLogData],
    title: str,
    xlabel_axes: Sequence[Axes] | None = None,
) -> Figure:
    marks: dict[tuple[str, float], Mark] = {}
    for data in logs:
        for m in event_marks(data):
            marks.setdefault((m.label, round(m.t_s, 1)), m)
    for ax in axes:
        for m in marks.values():
            ax.axvline(
                m.t_s,
                color=_MARK_COLOURS[m.kind],
                lw=0.8,
                ls=":" if m.kind == "phase" else "-",
                gid="event",
                zorder=0.5,
            )
        ax.grid(True, alpha=0.3)
    if axes:
        top = axes[0]
        for m in marks.values():
            top.annotate(
                m.label,
                (m.t_s, 1.0),
                xycoords=("data", "axes fraction"),
                rotation=90,
                fontsize="x-small",
                va="top",
                ha="right",
                color="0.3" if m.kind == "phase" else _MARK_COLOURS[m.kind],
            )
        handles, labels = _legend_entries(axes)
        fig.legend(handles, labels, loc="outside lower center", fontsize="small", ncols=min(4, max(1, len(labels))))
    for ax in xlabel_axes if xlabel_axes is not None else axes[-1:]:
        ax.set_xlabel("mission time [s]")
    fig.suptitle(f"{title} — {_names(logs)}")
    return fig


def _legend_entries(axes: Sequence[Axes]) -> tuple[list[Any], list[str]]:
    """Every labelled line of ``axes`` once (by label), in drawing order."""
    seen: dict[str, Any] = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(label, h)
    return list(seen.values()), list(seen)


def _names(logs: Sequence[FlightLogData]) -> str:
    return ", ".join(d.name for d in logs)


def _desired_label(logs: Sequence[FlightLogData], k: int, cols: Sequence[str]) -> str | None:
    """``"desired"`` for the first log; for another, its name + ``desired`` if its plan differs
    from the first log's, else None (drawn once)."""
    if k == 0:
        return "desired"
    first, data = logs[0], logs[k]
    same = first.rows == data.rows and all(
        np.allclose(first.column(c), data.column(c), equal_nan=True, atol=1e-9) for c in ("mission_t_s", *cols)
    )
    return None if same else f"{data.name} desired"


def _vehicle_name(data: FlightLogData, i: int) -> str:
    try:
        return str(data.config()["vehicles"][i]["name"])
    except (KeyError, IndexError, TypeError):
        return f"vehicle {i}"


def _number(x: object, default: float | None = None) -> float | None:
    if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x):
        return float(x)
    return default
