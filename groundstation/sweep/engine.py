"""Running a sweep's flights: sequentially, on a local process pool, or on Ray.

:func:`run_sweep` flies a list of :class:`~groundstation.sweep.spec.Run` with
:func:`~groundstation.sweep.flight.fly_run` on one of three backends and hands each row, as it
finishes, to the result file (:mod:`groundstation.sweep.results`) and the progress bar. Every
backend gives the same rows for the same runs (each flight is seeded by its run alone); only the
timing columns differ.

* ``sequential``: in this process (``--workers 1``).
* ``pool`` (default): a :class:`concurrent.futures.ProcessPoolExecutor` of ``workers`` processes
  (default: every core this process may use), at most one flight per worker in flight. A worker
  that dies (killed, out of memory) breaks the pool: the flights that were in flight are then
  flown again one at a time, each in a fresh process, and the one that kills its process again is
  a row with status ``died``; the sweep goes on.
* ``ray``: Ray tasks (``pip install 'groundstation[ray]'``), on a local Ray instance started for
  the sweep (``num_cpus=workers``, no dashboard) or on the cluster at ``ray_address``
  (``ray.init(address=...)``; every node needs the same groundstation installed). A task whose
  worker dies is a ``died`` row.

With an output directory, ``sweep.json`` records the runs (ids in order) and the table's columns;
``resume=True`` checks the runs are the same, skips those whose rows are in ``results.csv`` and
flies the rest.
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import multiprocessing.context
import os
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from groundstation.sweep import results
from groundstation.sweep.flight import STATUS_DIED, STATUS_OK, failed_row, fly_run
from groundstation.sweep.spec import Run, check_unique

MANIFEST_FILE = "sweep.json"
BACKENDS = ("sequential", "pool", "ray")
RAY_INSTALL_HINT = "Ray is not installed: pip install 'groundstation[ray]' (or pip install ray)"


class SweepError(Exception):
    """A sweep that cannot start or go on (one line for the operator)."""


def default_workers() -> int:
    """Every core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@dataclass
class SweepOutcome:
    """What a sweep did.

    Attributes:
        rows: every row of the table (this time's and resumed ones), in run order, as the file
            holds them.
        columns: the table's columns.
        flown: run ids flown this time, in the order they finished.
        skipped: runs whose rows were already in the file (``resume``).
        wall_s: wall time of this invocation [s].
        backend: which backend flew them; workers: how many workers it had.
    """

    rows: list[dict[str, Any]]
    columns: list[str]
    flown: list[str] = field(default_factory=list)
    skipped: int = 0
    wall_s: float = 0.0
    backend: str = "pool"
    workers: int = 1


# ----------------------------------------------------------------------------------------------
# backends: each yields the rows of ``todo`` as they finish


def _sequential(todo: Sequence[Run]) -> Iterator[dict[str, Any]]:
    for run in todo:
        yield fly_run(run)


WORKER_PRELOAD = ["groundstation.sweep.flight", "groundstation.setup", "groundstation.sim.runner"]
"""Modules the fork server imports once, so that each new worker starts in milliseconds."""


def _context() -> multiprocessing.context.BaseContext:
    """Worker processes forked from a clean fork server that has imported the simulator once
    (never forked from this process, whose threads, e.g. the progress bar's, a fork would copy
    mid-flight); a fresh interpreter each where there is no fork server."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(WORKER_PRELOAD)
        return ctx
    return multiprocessing.get_context("spawn")


def _new_pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers, mp_context=_context())


Fly = Callable[[Run], dict[str, Any]]
"""What a worker does with one run (:func:`~groundstation.sweep.flight.fly_run`)."""


def _lost(run: Run, exc: BaseException) -> dict[str, Any]:
    return failed_row(run, STATUS_DIED, f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}")


def _isolated(run: Run, fly: Fly) -> dict[str, Any]:
    """Fly one run in a process of its own; a row with status ``died`` if that process dies."""
    with _new_pool(1) as ex:
        try:
            return ex.submit(fly, run).result()
        except BrokenProcessPool:
            return failed_row(run, STATUS_DIED, "the worker process died while flying this run")
        except Exception as exc:  # e.g. a run that does not pickle
            return _lost(run, exc)


def _pool(todo: Sequence[Run], workers: int, fly: Fly = fly_run) -> Iterator[dict[str, Any]]:
    queue = list(reversed(todo))
    ex = _new_pool(workers)
    in_flight: dict[Future[dict[str, Any]], Run] = {}
    try:
        while queue or in_flight:
            while queue and len(in_flight) < workers:
                run = queue.pop()
                in_flight[ex.submit(fly, run)] = run
            done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            broken: list[Run] = []
            for fut in sorted(done, key=lambda f: in_flight[f].index):
                run = in_flight.pop(fut)
                try:
                    row = fut.result()
                except BrokenProcessPool:
                    broken.append(run)
                    continue
                except Exception as exc:  # e.g. a run that does not pickle
                    row = _lost(run, exc)
                yield row
            if broken:  # a worker died: every flight in flight is a suspect
                broken += list(in_flight.values())
                in_flight.clear()
                ex.shutdown(wait=False, cancel_futures=True)
                for run in sorted(broken, key=lambda r: r.index):
                    yield _isolated(run, fly)
                ex = _new_pool(workers)
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


def import_ray() -> Any:
    """The ``ray`` module, or a :class:`SweepError` saying how to install it."""
    try:
        import ray  # type: ignore[import-not-found, import-untyped, unused-ignore]
    except ImportError:
        raise SweepError(RAY_INSTALL_HINT) from None
    return ray


def _start_ray(workers: int, address: str | None) -> bool:
    """Connect to Ray (a local instance of ``workers`` CPUs, or the cluster at ``address``) unless
    this process already is; whether it started it (and so must shut it down)."""
    ray = import_ray()
    if ray.is_initialized():
        return False
    options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "logging_level": logging.WARNING}
    try:
        if address:
            ray.init(address=address, **options)
        else:
            ray.init(num_cpus=workers, **options)
    except Exception as exc:  # Ray's errors are many kinds; the operator gets one line
        where = f"the Ray cluster at {address}" if address else "a local Ray instance"
        raise SweepError(f"cannot start {where}: {type(exc).__name__}: {' '.join(str(exc).split())[:300]}") from None
    return True


def _ray(todo: Sequence[Run], workers: int) -> Iterator[dict[str, Any]]:
    """Ray tasks, at most as many in flight as the cluster has CPUs (Ray is initialized)."""
    ray = import_ray()
    capacity = max(1, int(ray.cluster_resources().get("CPU", workers)))
    remote = ray.remote(num_cpus=1, max_retries=0)(fly_run)
    queue = list(reversed(todo))
    pending: dict[Any, Run] = {}
    while queue or pending:
        while queue and len(pending) < capacity:
            run = queue.pop()
            pending[remote.remote(run)] = run
        done, _ = ray.wait(list(pending), num_returns=1)
        for ref in done:
            run = pending.pop(ref)
            try:
                row = ray.get(ref)
            except Exception as exc:  # the worker died, or the task could not run
                row = _lost(run, exc)
            yield row


# ----------------------------------------------------------------------------------------------
# the sweep


def _manifest(runs: Sequence[Run], columns: Sequence[str], name: str) -> dict[str, Any]:
    return {"name": name, "runs": [r.run_id for r in runs], "columns": list(columns)}


def _prepare_dir(
    out_dir: Path, runs: Sequence[Run], columns: Sequence[str], name: str, resume: bool, spec_text: str | None
) -> dict[str, dict[str, Any]]:
    """Create or check the output directory; the rows already there (run id -> row)."""
    manifest_path = out_dir / MANIFEST_FILE
    results_path = out_dir / results.RESULTS_FILE
    manifest = _manifest(runs, columns, name)
    if resume:
        if not manifest_path.is_file() or not results_path.is_file():
            raise SweepError(f"{out_dir}: nothing to resume (no {MANIFEST_FILE} and {results.RESULTS_FILE})")
        try:
            old = json.loads(manifest_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise SweepError(f"{manifest_path}: unreadable: {exc}") from None
        if old.get("runs") != manifest["runs"]:
            raise SweepError(
                f"{out_dir}: its results are of another spec (other runs); resume with the spec that made them, "
                "or choose another --out"
            )
        if old.get("columns") != manifest["columns"]:
            missing = [c for c in manifest["columns"] if c not in (old.get("columns") or [])]
            raise SweepError(
                f"{out_dir}: its results have other columns than this version writes"
                + (f" (without {', '.join(missing)})" if missing else "")
                + ": made by another version of groundstation; resume with that version, or choose another --out"
            )
        header, rows = results.read_rows(results_path)
        if header != list(columns):
            raise SweepError(f"{results_path}: its columns are not this spec's")
        wanted = set(manifest["runs"])
        return {r["run_id"]: r for r in rows if r.get("run_id") in wanted}
    if results_path.exists():
        raise SweepError(
            f"{out_dir} already holds {results.RESULTS_FILE}: add --resume to go on, or choose another --out"
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    manifest_path.write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    if spec_text is not None:
        (out_dir / "spec.yaml").write_text(spec_text, encoding="utf-8")
    return {}


def run_sweep(
    runs: Sequence[Run],
    *,
    backend: str = "pool",
    workers: int | None = None,
    ray_address: str | None = None,
    out_dir: str | Path | None = None,
    resume: bool = False,
    parquet: bool = False,
    name: str = "sweep",
    spec_text: str | None = None,
    progress: bool = False,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> SweepOutcome:
    """Fly ``runs`` and return their rows (module docstring).

    Args:
        runs: the runs (unique ids; ``index`` gives the table's order).
        backend: ``pool``, ``sequential`` or ``ray``.
        workers: processes of the pool / CPUs of a local Ray instance (default: all cores).
        ray_address: a Ray cluster to join (``backend="ray"``); None starts a local instance.
        out_dir: where ``results.csv`` (and ``sweep.json``, ``spec.yaml``) go; None: in memory.
        resume: skip the runs whose rows ``out_dir`` holds (same runs required).
        parquet: also write ``results.parquet`` at the end (needs pyarrow).
        progress: draw a progress bar on stderr.
        on_row: called with each new row as it finishes (after it is on disk).

    Raises:
        SweepError: the output directory cannot be used, Ray is missing, pyarrow is missing.
        InputError: two runs are the same flight.
    """
    if backend not in BACKENDS:
        raise SweepError(f"unknown backend {backend!r}; one of {', '.join(BACKENDS)}")
    check_unique(runs)
    n_workers = max(1, workers if workers is not None else default_workers())
    if backend == "pool" and n_workers == 1:
        backend = "sequential"
    started_ray = _start_ray(n_workers, ray_address) if backend == "ray" else False
    try:
        return _run(runs, backend, n_workers, out_dir, resume, parquet, name, spec_text, progress, on_row)
    finally:
        if started_ray:
            import_ray().shutdown()


def _run(
    runs: Sequence[Run],
    backend: str,
    n_workers: int,
    out_dir: str | Path | None,
    resume: bool,
    parquet: bool,
    name: str,
    spec_text: str | None,
    progress: bool,
    on_row: Callable[[dict[str, Any]], None] | None,
) -> SweepOutcome:
    if parquet:
        try:
            import pyarrow  # type: ignore[import-not-found, import-untyped, unused-ignore]  # noqa: F401
        except ImportError:
            raise SweepError("Parquet needs pyarrow: pip install 'groundstation[parquet]' (or pyarrow)") from None
    columns = results.columns_for(runs)
    t0 = time.perf_counter()
    done: dict[str, dict[str, Any]] = {}
    writer: results.ResultWriter | None = None
    results_path: Path | None = None
    if out_dir is not None:
        out = Path(out_dir)
        done = _prepare_dir(out, runs, columns, name, resume, spec_text)
        results_path = out / results.RESULTS_FILE
        writer = results.ResultWriter(results_path, columns, append=resume)
    todo = [r for r in runs if r.run_id not in done]
    outcome = SweepOutcome([], columns, skipped=len(runs) - len(todo), backend=backend, workers=n_workers)
    rows = dict(done)
    if backend == "sequential":
        stream = _sequential(todo)
    elif backend == "pool":
        stream = _pool(todo, n_workers)
    else:
        stream = _ray(todo, n_workers)
    bar = _Progress(len(runs), len(done), backend, n_workers) if progress else None
    try:
        for raw in stream:
            row = results.normalized(raw, columns)
            if writer is not None:
                writer.write(row)
            rows[row["run_id"]] = row
            outcome.flown.append(row["run_id"])
            if bar is not None:
                bar.advance(row)
            if on_row is not None:
                on_row(row)
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
    order = {r.run_id: r.index for r in runs}
    outcome.rows = sorted(rows.values(), key=lambda r: order[r["run_id"]])
    if results_path is not None:
        results.write_sorted(results_path, columns, outcome.rows)
        if parquet:
            results.write_parquet(results_path.with_name(results.PARQUET_FILE), columns, outcome.rows)
    outcome.wall_s = time.perf_counter() - t0
    return outcome


class _Progress:
    """A rich progress bar on stderr: flights done, failures, elapsed and remaining time."""

    def __init__(self, total: int, already: int, backend: str, workers: int) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.failed = 0
        self._progress = Progress(
            TextColumn("[bold]sweep[/] {task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[failed]} failed"),
            TimeElapsedColumn(),
            TextColumn("eta"),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=False,
        )
        where = f"{backend}, {workers} worker{'s' if workers != 1 else ''}"
        self._task = self._progress.add_task(where, total=total, completed=already, failed=0)
        self._progress.start()

    def advance(self, row: dict[str, Any]) -> None:
        if row.get("status") != STATUS_OK:
            self.failed += 1
        self._progress.update(self._task, advance=1, failed=self.failed)

    def close(self) -> None:
        self._progress.stop()


__all__ = [
    "BACKENDS",
    "MANIFEST_FILE",
    "SweepError",
    "SweepOutcome",
    "default_workers",
    "import_ray",
    "run_sweep",
]
