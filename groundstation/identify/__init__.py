"""``groundstation identify``: the paper's model ``A``, ``B`` (Section V) from flight logs.

The workflow for a new airframe (docs/identify.md): fly ``missions/examples/excitation.yaml``,
``groundstation identify LOGDIR --out model.yaml``, then ``check``, ``sim`` and ``fly`` with
``--model model.yaml``.

* :mod:`~groundstation.identify.fit`: the least-squares fit (pure numpy), its delay and its quality;
* :mod:`~groundstation.identify.logs`: flight logs -> the fit's samples;
* :mod:`~groundstation.identify.identification`: both vehicles from several logs;
* :mod:`~groundstation.identify.fragment`: the config fragment, :func:`apply_identified_model`;
* :mod:`~groundstation.identify.command`: the command line.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

import typer

if TYPE_CHECKING:
    from groundstation.identify.fit import AxisFit, FitSettings, VehicleFit
    from groundstation.identify.fragment import apply_identified_model, fragment_text, load_model_fragment
    from groundstation.identify.identification import Identification, identify_logs

_EXPORTS = {
    "AxisFit": "fit",
    "FitSettings": "fit",
    "VehicleFit": "fit",
    "apply_identified_model": "fragment",
    "fragment_text": "fragment",
    "load_model_fragment": "fragment",
    "Identification": "identification",
    "identify_logs": "identification",
}

__all__ = [
    "AxisFit",
    "FitSettings",
    "Identification",
    "VehicleFit",
    "apply_identified_model",
    "fragment_text",
    "identify_logs",
    "load_model_fragment",
    "register",
]


def __getattr__(name: str) -> Any:
    """The public names, imported on first use (the CLI registers the command without numpy)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"groundstation.identify.{module}"), name)


def register(app: typer.Typer) -> None:
    """Add the ``identify`` command to ``app``."""
    from groundstation.identify.command import register as register_command

    register_command(app)
