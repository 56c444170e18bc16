"""The configs and missions shipped with the package, found by name or by path.

The repository's ``configs/`` and ``missions/`` folders are installed as the packages
``groundstation.configs`` and ``groundstation.missions`` (``pyproject.toml`` maps them), and read
through :mod:`importlib.resources`, so that a normal ``pip install .`` works from any directory, as
an editable install of a checkout does.

A user names a file either by its path (``missions/paper/task1.yaml``, ``./my-pair.yaml``) or, for a
shipped one, by its name relative to the packaged folder with or without ``.yaml``
(``paper/task1``, ``px4-pair``; the checkout's ``missions/paper/task1.yaml`` and
``configs/px4-pair.yaml`` also name the shipped files from any directory). An existing path always
wins over a packaged name.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

from groundstation.errors import InputError

CONFIGS_PACKAGE = "groundstation.configs"
MISSIONS_PACKAGE = "groundstation.missions"


_CHECKOUT_FOLDERS = {CONFIGS_PACKAGE: "configs", MISSIONS_PACKAGE: "missions"}


def _packaged_root(package: str) -> Path:
    try:
        root = importlib.resources.files(package)
    except ModuleNotFoundError:
        # Not installed (a checkout on PYTHONPATH): the folder beside the package.
        return Path(__file__).resolve().parent.parent / _CHECKOUT_FOLDERS[package]
    # Installed from a wheel or a checkout, the package is a folder on disk (zip imports are not
    # supported: the loaders read files by path, for their error messages).
    return Path(str(root))


def packaged_configs_dir() -> Path:
    """The folder of the shipped vehicle-pair configs and controller presets."""
    return _packaged_root(CONFIGS_PACKAGE)


def packaged_missions_dir() -> Path:
    """The folder of the shipped missions (``paper/``, ``examples/``, ``scenarios/``)."""
    return _packaged_root(MISSIONS_PACKAGE)


def _resolve(spec: str | Path, root: Path, what: str) -> Path:
    path = Path(spec)
    if path.exists():
        return path
    text = str(spec)
    # "missions/paper/task1.yaml" as written from the checkout also names the packaged file
    inside = text.removeprefix(f"{root.name}/") if root.name in ("configs", "missions") else text
    inside = inside.removeprefix("missions/").removeprefix("configs/")
    candidates = [root / text, root / f"{text}.yaml", root / inside, root / f"{inside}.yaml"]
    for c in candidates:
        if c.is_file():
            return c
    shipped = ", ".join(sorted(p.relative_to(root).with_suffix("").as_posix() for p in root.rglob("*.yaml")))
    raise InputError(f"no such file, and no shipped {what} of that name (shipped: {shipped})", text)


def config_file(spec: str | Path) -> Path:
    """A config by path, or a shipped one by name (``px4-pair``, ``controllers``)."""
    return _resolve(spec, packaged_configs_dir(), "config")


def mission_file(spec: str | Path) -> Path:
    """A mission or scenario by path, or a shipped one by name (``paper/task1``)."""
    return _resolve(spec, packaged_missions_dir(), "mission")


def shipped_missions() -> list[str]:
    """Names of the shipped missions (``paper/task1``, ...), sorted."""
    root = packaged_missions_dir()
    return sorted(p.relative_to(root).with_suffix("").as_posix() for p in root.rglob("*.yaml"))
