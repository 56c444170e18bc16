"""``groundstation sweep SPEC [--workers K] [--ray [ADDRESS]] [--out DIR] [--resume]`` and ``--report DIR``."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from groundstation.errors import InputError


def _fail(message: str, code: int = 2) -> None:
    from rich.console import Console

    Console(stderr=True).print(f"[bold red]error:[/] {message}", highlight=False, markup=True, soft_wrap=True)
    raise typer.Exit(code)


def sweep(
    spec: Path | None = typer.Argument(None, metavar="SPEC", help="The sweep spec (YAML, docs/sweeps.md)."),
    workers: int | None = typer.Option(
        None, "--workers", min=1, help="Worker processes (or CPUs of a local Ray instance); default all cores."
    ),
    ray: bool = typer.Option(
        False,
        "--ray",
        help="Run the flights as Ray tasks (pip install 'groundstation\\[ray]'): alone, on a local Ray instance "
        "started for the sweep; followed by ADDRESS (host:port, ray://host:port, auto), on that cluster.",
    ),
    address: str | None = typer.Argument(
        None, metavar="ADDRESS", help="With --ray: the Ray cluster to join (default: a local instance)."
    ),
    out: Path | None = typer.Option(None, "--out", help="Output directory (default sweeps/NAME)."),
    resume: bool = typer.Option(False, "--resume", help="Go on with an interrupted sweep: fly only the missing runs."),
    parquet: bool = typer.Option(False, "--parquet", help="Also write results.parquet at the end (needs pyarrow)."),
    report_dir: Path | None = typer.Option(
        None, "--report", help="Only report the results already in this directory (no flight)."
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar and no printed report."),
) -> None:
    """Fly a study of many simulated flights (missions x configs x presets x seeds x parameter draws) and report it."""
    from groundstation.sweep.engine import SweepError, run_sweep
    from groundstation.sweep.report import markdown, write_report
    from groundstation.sweep.results import RESULTS_FILE, read_rows
    from groundstation.sweep.spec import expand, load_spec

    if report_dir is not None:
        if spec is not None:
            _fail("give either SPEC (fly and report) or --report DIR (report only), not both")
        path = report_dir / RESULTS_FILE
        if not path.is_file():
            _fail(f"{report_dir}: no {RESULTS_FILE} to report")
        _header, rows = read_rows(path)
        if not rows:
            _fail(f"{path}: no finished flight to report")
        name = report_dir.name
        try:
            name = json.loads((report_dir / "sweep.json").read_text(encoding="utf-8")).get("name", name)
        except (OSError, ValueError):
            pass
        rep = write_report(rows, report_dir, name=name)
        if not quiet:
            print(markdown(rep), end="")
        print(f"report written to {report_dir / 'report.md'} and report.json")
        return
    if spec is None:
        _fail("give a sweep spec (SPEC), or --report DIR")
        return
    try:
        loaded = load_spec(spec)
        runs = expand(loaded)
    except InputError as exc:
        _fail(str(exc))
        return
    out_dir = out if out is not None else Path("sweeps") / loaded.name
    if address is not None and not ray:
        _fail(f"unexpected argument {address!r} (a Ray address goes after --ray)")
    backend = "ray" if ray else "pool"
    written: list[str] = []
    try:
        outcome = run_sweep(
            runs,
            backend=backend,
            workers=workers,
            ray_address=address,
            out_dir=out_dir,
            resume=resume,
            parquet=parquet,
            name=loaded.name,
            spec_text=spec.read_text(encoding="utf-8"),
            progress=not quiet,
            on_row=lambda row: written.append(row["run_id"]),
        )
    except SweepError as exc:
        _fail(str(exc))
        return
    except KeyboardInterrupt:
        _fail(
            f"interrupted: {len(written)} new rows are in {out_dir / RESULTS_FILE}; "
            f"groundstation sweep {spec} --out {out_dir} --resume goes on",
            130,
        )
        return
    rep = write_report(outcome.rows, out_dir, name=loaded.name, wall_s=outcome.wall_s)
    if not quiet:
        print(markdown(rep), end="")
    rate = len(outcome.flown) / outcome.wall_s * 60.0 if outcome.wall_s > 0 and outcome.flown else 0.0
    print(
        f"{len(outcome.flown)} flights flown ({outcome.skipped} already done) in {outcome.wall_s:.0f} s on "
        f"{outcome.backend} with {outcome.workers} worker(s), {rate:.1f} flights/min; "
        f"results in {out_dir / RESULTS_FILE}, report in {out_dir / 'report.md'}"
    )


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` command to ``app``."""
    app.command("sweep")(sweep)
