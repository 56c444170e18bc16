"""``groundstation identify LOGDIR... [--out FILE]``: the command line of the identification."""

from __future__ import annotations

import datetime
import json
import math
from dataclasses import asdict
from pathlib import Path
from typing import Any

import typer

from groundstation.errors import InputError


def _fail(message: str, code: int = 2) -> None:
    from rich.console import Console

    Console(stderr=True).print(f"[bold red]error:[/] {message}", highlight=False, markup=True, soft_wrap=True)
    raise typer.Exit(code)


def identify(
    logs: list[Path] = typer.Argument(..., help="Flight log directories (sim --log or fly --log), fitted together."),
    out: Path | None = typer.Option(
        None,
        "--out",
        help="Write the model as a config fragment (YAML) to this file; load it with --model FILE (default: print it).",
    ),
    json_path: Path | None = typer.Option(
        None,
        "--json",
        help="Write the fit (every axis, its quality and warnings) as JSON to this file ('-' for stdout).",
    ),
    xy_delay: float | None = typer.Option(
        None,
        "--xy-delay-s",
        help="Command delay of x and y in seconds (default: estimated; 0: the paper's fit without a delay).",
    ),
    z_delay: float = typer.Option(
        0.0, "--z-delay-s", help="Command delay of z in seconds (default 0: a3 includes the latency)."
    ),
    xy_window: float | None = typer.Option(
        None,
        "--xy-window-s",
        help="Smoothing window of x and y in seconds (default: one pendulum period of the cables).",
    ),
    smoothing: float = typer.Option(
        0.4, "--smoothing-s", help="Smoothing window of every axis in seconds (against noise)."
    ),
) -> None:
    """Identify the model A, B of each vehicle (paper Section V) from flight logs, with the fit quality."""
    from rich.console import Console

    from groundstation.identify.fit import FitSettings
    from groundstation.identify.fragment import fragment_text
    from groundstation.identify.identification import identify_logs

    to_stdout = json_path is not None and str(json_path) == "-"
    console = Console(stderr=to_stdout)  # stdout carries the JSON alone
    try:
        settings = FitSettings(smoothing_s=smoothing, xy_window_s=xy_window, xy_delay_s=xy_delay, z_delay_s=z_delay)
    except ValueError as exc:
        _fail(f"option: {exc}")
        return
    try:
        ident = identify_logs(logs, settings)
    except InputError as exc:
        _fail(str(exc))
        return
    date = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    text = fragment_text(ident, date=date)
    _print_fit(console, ident)
    if json_path is not None:
        payload = json.dumps(_as_json(ident), indent=1, allow_nan=False) + "\n"
        if to_stdout:
            print(payload, end="")
        else:
            _write(json_path, payload)
    if out is not None:
        _write(out, text)
        console.print(f"wrote {out}: load it with [bold]--model {out}[/] (sim, check, fly)", highlight=False)
    elif not to_stdout:
        print(text, end="")


def _write(path: Path, text: str) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        _fail(f"{path}: cannot write: {exc.strerror or exc}")


def _print_fit(console: Any, ident: Any) -> None:
    from rich.table import Table

    console.print(
        f"[bold]groundstation identify[/]: {len(ident.sources)} log(s), {ident.airborne_s:.0f} s airborne",
        highlight=False,
    )
    for note in ident.notes:
        console.print(f"[dim]{note}[/]", highlight=False)
    for v in ident.vehicles:
        t = Table(title=f"vehicle {v.index} ({v.name})", title_justify="left")
        for col in ("axis", "a", "b", "trim c", "delay s", "R^2", "rms", "cond"):
            t.add_column(col, justify="left" if col == "axis" else "right")
        for ax in v.axes:
            style = None if ax.usable and not ax.warnings else "yellow"
            t.add_row(
                ax.axis,
                f"{ax.a:.4f} ±{ax.a_se:.4f}",
                f"{ax.b:.4f} ±{ax.b_se:.4f}",
                f"{ax.c:+.3f}",
                f"{ax.delay_s:.3f}" + ("" if ax.delay_estimated else "*"),
                f"{ax.r2:.3f}",
                f"{ax.residual_rms:.4f}",
                f"{ax.condition:.1f}",
                style=style,
            )
        console.print(t)
    console.print(
        "[dim]±: standard error. delay: estimated; * given (--xy-delay-s, --z-delay-s). rms: residual, "
        "normalized command. cond: condition number of the regressor. Reading them: docs/identify.md[/]",
        highlight=False,
    )
    for w in ident.warnings:
        console.print(f"[bold yellow]warning:[/] {w}", highlight=False, soft_wrap=True)


def _clean(x: Any) -> Any:
    if isinstance(x, float):
        return None if not math.isfinite(x) else x
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def _as_json(ident: Any) -> dict[str, Any]:
    data: dict[str, Any] = _clean(
        {
            "logs": [str(s) for s in ident.sources],
            "airborne_s": ident.airborne_s,
            "cable_length_m": ident.cable_length_m,
            "settings": asdict(ident.settings),
            "notes": list(ident.notes),
            "vehicles": [
                {
                    "index": v.index,
                    "name": v.name,
                    "identified_a": list(v.a),
                    "identified_b": list(v.b),
                    "axes": [dict(asdict(ax), usable=ax.usable) for ax in v.axes],
                }
                for v in ident.vehicles
            ],
            "warnings": list(ident.warnings),
        }
    )
    return data


def register(app: typer.Typer) -> None:
    """Add the ``identify`` command to ``app``."""
    app.command("identify")(identify)
