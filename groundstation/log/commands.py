"""The flight-log commands of the CLI: ``plot``, ``log``, ``compare`` (registered by ``groundstation.cli``).

Each reads one or more flight log directories (:func:`groundstation.log.reader.read_log`); a
directory that is not a readable flight log is one red line naming it, exit code 2. matplotlib is
imported by ``plot`` only.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import typer
from rich.console import Console

from groundstation.errors import InputError

console = Console()
err_console = Console(stderr=True)


def _fail(message: str, code: int = 2) -> None:
    from rich.text import Text

    err_console.print(Text.assemble(("error:", "bold red"), " ", message), highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def _read(directories: list[Path]) -> list[Any]:
    from groundstation.log.reader import read_log

    logs = []
    for d in directories:
        try:
            logs.append(read_log(d))
        except InputError as exc:
            _fail(str(exc))
    return logs


def _json_safe(x: Any) -> Any:
    """NaN and infinities as null (strict JSON)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    return x


def register(app: typer.Typer) -> None:
    """Add this module's commands to ``app`` (heavy imports stay inside the commands)."""

    @app.command("log")
    def log_command(
        logdir: Path = typer.Argument(..., help="Flight log directory (written by sim --log or fly)."),
        json_path: Path | None = typer.Option(
            None, "--json", help="Write the summary as one JSON object to this file ('-' for stdout, and no table)."
        ),
    ) -> None:
        """Summarise a flight log, simulated or live: the metrics of sim --json, phases, events, links; says
        whether the log was cut off."""
        from groundstation.log.summary import summarize, summary_table

        (data,) = _read([logdir])
        summary = summarize(data)
        if json_path is not None:
            text = json.dumps(_json_safe(summary), indent=2)
            if str(json_path) == "-":
                sys.stdout.write(text + "\n")
                return
            json_path.parent.mkdir(parents=True, exist_ok=True)
            json_path.write_text(text + "\n", encoding="utf-8")
        console.print(summary_table(summary))
        if not data.complete:
            console.print(f"[bold yellow]this log was cut off[/]: {data.truncated_reason}", highlight=False)

    @app.command("compare")
    def compare_command(
        logdirs: list[Path] = typer.Argument(..., help="Flight log directories."),
    ) -> None:
        """One table of several flights: mission, controller, errors, crash, recoveries, complete."""
        from groundstation.log.summary import compare_table, summarize

        logs = _read(logdirs)
        console.print(compare_table([summarize(d) for d in logs], [d.name for d in logs]))

    @app.command("plot")
    def plot_command(
        logdirs: list[Path] = typer.Argument(
            ..., help="Flight log directories (several: overlaid, legend from their names)."
        ),
        out: Path | None = typer.Option(
            None, "--out", help="Directory for the figures (default: LOGDIR/plots for one log, plots/ for several)."
        ),
        fmt: str = typer.Option("png", "--format", help="png or svg."),
    ) -> None:
        """Paper-style figures of flight logs: error.png, position.png, orientation.png, paths3d.png,
        parameters.png, commands.png."""
        from groundstation.log.plots import FIGURES, FORMATS

        if fmt not in FORMATS:
            _fail(f"--format {fmt}: use {' or '.join(FORMATS)}")
        logs = _read(logdirs)
        names = [d.name for d in logs]
        if len(set(names)) != len(names):
            _fail(
                f"two logs have the same name ({', '.join(names)}): the legend would not tell them apart; "
                "give the directories different names"
            )
        out_dir = out if out is not None else (logdirs[0] / "plots" if len(logdirs) == 1 else Path("plots"))
        import matplotlib

        matplotlib.use("Agg")
        from groundstation.log.plots import save_figures

        try:
            paths = save_figures(logs, out_dir, fmt, FIGURES)
        except InputError as exc:  # a log without a column a figure needs
            _fail(str(exc))
            return
        except OSError as exc:
            _fail(f"{out_dir}: cannot write the figures: {exc}")
            return
        for d in logs:
            if not d.complete:
                console.print(f"[yellow]{d.name}: cut off[/] ({d.truncated_reason})", highlight=False)
        console.print(f"{len(paths)} figures in {out_dir}/: " + ", ".join(p.name for p in paths), highlight=False)
