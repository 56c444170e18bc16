"""``groundstation sweep``: studies of many simulated flights, on a process pool or on Ray.

* :mod:`~groundstation.sweep.spec`: the YAML spec, its validation and its expansion into runs;
* :mod:`~groundstation.sweep.flight`: one run flown as ``groundstation sim`` flies it, as a row;
* :mod:`~groundstation.sweep.engine`: the backends (sequential, process pool, Ray), resume;
* :mod:`~groundstation.sweep.results`: the crash-safe result table (CSV, Parquet at the end);
* :mod:`~groundstation.sweep.report`: success rates, error percentiles, worst combinations, histogram;
* :mod:`~groundstation.sweep.command`: the command line.

See docs/sweeps.md.
"""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` command to ``app`` (imports nothing heavy until it runs)."""
    from groundstation.sweep.command import register as register_command

    register_command(app)
