"""``natnet`` and ``motioncapture`` are optional (``groundstation[mocap]``).

In a fresh interpreter where both packages cannot be imported, the mocap package, its
configuration and what ``groundstation sim`` needs import without trying to load them; connecting
a source then fails with an error that says what to install.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(
    """
    import asyncio, importlib, json, sys

    BLOCKED = ("natnet", "motioncapture")
    attempts = []

    class Blocker:
        def find_spec(self, name, path=None, target=None):
            if name.partition(".")[0] in BLOCKED:
                attempts.append(name)
                raise ImportError(f"No module named {name!r} (blocked by the test)")
            return None

    sys.meta_path.insert(0, Blocker())
    for m in [m for m in sys.modules if m.partition(".")[0] in BLOCKED]:
        del sys.modules[m]

    out = {}
    for module in ("groundstation.mocap", "groundstation.mocap.config", "groundstation.mocap.natnet_source",
                   "groundstation.mocap.libmocap_source", "groundstation.config", "groundstation.sim.runner"):
        importlib.import_module(module)
    out["import_attempts"] = list(attempts)

    from groundstation.mocap import (LibMocapConfig, LibMocapSource, MocapConnectError, MocapFrameConfig,
                                     MocapPackageMissing, NatNetConfig, NatNetSource, RigidBodyConfig)
    from groundstation.mocap.config import LIBMOCAP_SYSTEMS
    out["systems"] = list(LIBMOCAP_SYSTEMS)

    async def connect(source_cls, config):
        try:
            await source_cls.connect(config, MocapFrameConfig("zup", east_axis="+x"), [RigidBodyConfig(1, "vehicle0")])
        except MocapConnectError as exc:
            return [type(exc).__name__, isinstance(exc, MocapPackageMissing), str(exc)]
        return None

    out["natnet"] = asyncio.run(connect(NatNetSource, NatNetConfig(connect_timeout_s=0.2)))
    out["libmocap"] = asyncio.run(connect(LibMocapSource, LibMocapConfig("mock")))
    print(json.dumps(out))
    """
)


def _run() -> dict:
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_mocap_imports_and_clear_errors_without_the_mocap_extra():
    out = _run()
    assert out["import_attempts"] == []  # nothing even tried to import natnet or motioncapture
    assert out["systems"] == ["optitrack", "vicon", "qualisys", "vrpn", "mock"]
    name, missing, message = out["natnet"]
    assert name == "MocapPackageMissing" and missing
    assert "the natnet package is not installed" in message and 'pip install "groundstation[mocap]"' in message
    name, missing, message = out["libmocap"]
    assert name == "MocapPackageMissing" and missing
    assert "the motioncapture package is not installed" in message
    assert 'pip install "groundstation[mocap]"' in message
