"""The project installs like a package: a normal (non-editable) install into a fresh virtual
environment, without the motion-capture extras, flies a shipped mission from any directory."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tomllib
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _source_packages() -> set[str]:
    found = set()
    for top in ("groundstation", "sitl"):
        for init in (ROOT / top).rglob("__init__.py"):
            found.add(".".join(init.parent.relative_to(ROOT).parts))
    return found


def test_pyproject_lists_every_package_and_the_data_packages() -> None:
    """``pyproject.toml`` lists its packages (configs/ and missions/ are mapped into the package),
    so a new subpackage must be listed too, or a normal install would lack it."""
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    data = {"groundstation.configs", "groundstation.missions"} | {
        f"groundstation.missions.{d.name}"
        for d in (ROOT / "missions").iterdir()
        if d.is_dir() and d.name != "__pycache__"
    }
    assert listed == _source_packages() | data
    for package in data - {"groundstation.configs"}:
        assert setuptools["package-data"][package] == ["*.yaml"], package
    assert setuptools["package-dir"] == {"groundstation.configs": "configs", "groundstation.missions": "missions"}


def _copy_checkout(dest: Path) -> Path:
    """The project's files without the local environment and build leftovers (pip builds in the
    source folder; a copy keeps the checkout clean)."""
    ignore = shutil.ignore_patterns(
        ".git",
        ".venv",
        "venv",
        "build",
        "dist",
        "*.egg-info",
        "__pycache__",
        ".pytest_cache",
        ".mypy_cache",
        ".ruff_cache",
        "logs",
    )
    return Path(shutil.copytree(ROOT, dest / "src", ignore=ignore))


@pytest.mark.install
def test_normal_install_without_mocap_extras_flies_a_shipped_mission(tmp_path: Path) -> None:
    source = _copy_checkout(tmp_path)
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    environ = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    install = subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check", str(source)],
        capture_output=True,
        text=True,
        env=environ,
        timeout=600,
    )
    assert install.returncode == 0, install.stderr[-3000:]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    no_mocap = subprocess.run(
        [str(python), "-c", "import natnet"], capture_output=True, text=True, cwd=elsewhere, env=environ
    )
    assert no_mocap.returncode != 0, "the [mocap] extra must not be installed by default"
    out = elsewhere / "metrics.json"
    fly = subprocess.run(
        [str(env_dir / "bin" / "groundstation"), "sim", "paper/task1", "--quiet", "--json", str(out)],
        capture_output=True,
        text=True,
        cwd=elsewhere,
        env=environ,
        timeout=600,
    )
    assert fly.returncode == 0, fly.stdout[-2000:] + fly.stderr[-3000:]
    metrics = json.loads(out.read_text(encoding="utf-8"))
    assert metrics["crashed"] is False and metrics["landed"] is True
    assert metrics["payload_error_norm_m"]["rms"] < 0.05
    # The installed package, not this checkout, was used.
    where = subprocess.run(
        [str(python), "-c", "import groundstation, sys; print(groundstation.__file__)"],
        capture_output=True,
        text=True,
        cwd=elsewhere,
        env=environ,
    )
    assert str(env_dir) in where.stdout and str(ROOT) not in where.stdout
    # A packaged config by name.
    check = subprocess.run(
        [str(env_dir / "bin" / "groundstation"), "check", "paper/task5", "--config", "px4-pair"],
        capture_output=True,
        text=True,
        cwd=elsewhere,
        env=environ,
        timeout=120,
    )
    assert check.returncode == 0, check.stdout + check.stderr
