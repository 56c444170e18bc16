"""The simulator stands alone: importing every module of ``sitl`` loads nothing of ``groundstation``.

The loopback tests between the ground station and the simulator are only worth something if the
two sides share no code (frames, rotations, validation): this pins the layering. The check runs
in a fresh interpreter with the repository root put on ``sys.path`` explicitly, so it holds both
when the project is installed (editable) and when it runs from a plain checkout on PYTHONPATH.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_SCRIPT = """
import importlib, json, pkgutil, sys
sys.path.insert(0, sys.argv[1])
import sitl
assert sitl.__file__.startswith(sys.argv[1]), sitl.__file__
names = ["sitl"]
for info in pkgutil.walk_packages(sitl.__path__, prefix="sitl."):
    if info.name.endswith(".__main__"):
        continue  # runs the server when imported
    importlib.import_module(info.name)
    names.append(info.name)
loaded = sorted(m for m in sys.modules if m == "groundstation" or m.startswith("groundstation."))
print(json.dumps({"modules": names, "groundstation": loaded, "sitl_file": sitl.__file__}))
"""


def _run(env_extra: dict[str, str]) -> dict[str, list[str]]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(env_extra)
    out = subprocess.run(
        [sys.executable, "-c", _SCRIPT, str(ROOT)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT / "tests",
        timeout=120,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    result: dict[str, list[str]] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def test_no_sitl_module_loads_groundstation_installed() -> None:
    result = _run({})
    assert result["groundstation"] == [], result["groundstation"]
    # the walk covers the package: every module file was imported
    files = {
        ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        for p in (ROOT / "sitl").rglob("*.py")
    }
    assert files - {"sitl.px4.__main__"} == set(result["modules"])


def test_no_sitl_module_loads_groundstation_from_pythonpath() -> None:
    result = _run({"PYTHONPATH": str(ROOT), "PYTHONNOUSERSITE": "1"})
    assert "sitl.world" in result["modules"] and "sitl.px4.vehicle" in result["modules"], result["modules"]
    assert result["groundstation"] == [], result["groundstation"]
