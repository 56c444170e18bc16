"""The control core imports numpy and the standard library only (architecture.md).

Note: the interpreter itself loads ``time`` at start-up (``'time' in sys.modules`` is already
true in ``python -I -S -c ...``), so for ``time`` the meaningful checks are the source's own
import statements and that importing the core loads nothing beyond numpy, a few stdlib modules
and itself. The same holds for modules an interpreter loads before any user code (a ``.pth`` file
of the site-packages may import ``threading``, for example): the check is on what importing the
core adds to ``sys.modules``, and the source check covers the rest.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "groundstation" / "core"
FORBIDDEN = {
    "asyncio",
    "socket",
    "time",
    "rich",
    "pymavlink",
    "yaml",
    "threading",
    "select",
    "selectors",
    "datetime",
    "io",
    "os",
    "pathlib",
    "random",
    "logging",
}
ALLOWED_TOP = {"__future__", "dataclasses", "enum", "math", "typing", "numpy", "groundstation"}


def test_core_sources_import_only_numpy_and_pure_stdlib() -> None:
    files = sorted(CORE.glob("*.py"))
    assert len(files) >= 11
    for path in files:
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            for name in names:
                top = name.split(".")[0]
                assert top in ALLOWED_TOP, f"{path.name} imports {name}"
                assert top not in FORBIDDEN
                if top == "groundstation":
                    assert name.startswith("groundstation.core"), f"{path.name} imports {name} (upward)"


def test_importing_core_loads_no_io_clock_or_ui_module() -> None:
    code = (
        "import sys\n"
        "import numpy\n"
        "before = set(sys.modules)\n"
        "import groundstation.core, groundstation.core.estimator, groundstation.core.shaping\n"
        "new = sorted(set(sys.modules) - before)\n"
        "bad = [m for m in ('asyncio', 'socket', 'rich', 'pymavlink', 'yaml', 'threading') if m in new]\n"
        "print(';'.join(bad))\n"
        "print(';'.join(m for m in new if not m.startswith('groundstation')))\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONPATH": str(ROOT)},
    )
    bad, extra = (res.stdout.splitlines() + ["", ""])[:2]
    assert bad == "", f"core pulled in: {bad}"
    # pure stdlib modules the core (or dataclasses) imports; an interpreter may have some of them loaded already
    pure = {"__future__", "copy", "dataclasses", "enum", "inspect", "math", "typing"}
    assert set(filter(None, extra.split(";"))) <= pure, extra


def test_core_package_exports() -> None:
    import groundstation.core as core

    for name in (
        "FormationController",
        "ControllerParams",
        "VehicleModel",
        "PayloadGeometry",
        "ControlOutput",
        "NonFiniteInputError",
        "formation_from_positions",
        "inverse_jacobian",
    ):
        assert hasattr(core, name), name
