"""Growth of the bar's twist mode in a long hover, per controller variant (docs/tuning.md section 3).

    python bench/twist_growth.py                       # the variants of the table in docs/tuning.md
    python bench/twist_growth.py --config px4-pair --hold-s 150 --jobs 2

The pair hovers with paper task 1's bar (0.8 m cables, 180 g at the centre) for ``--hold-s``
seconds, the bar's yaw ramped by 5 deg on the way (a small, slow excitation). The twist is the bar's
yaw minus the yaw of the line through the vehicles (their truth); the script prints its RMS (mean
removed) per 10 s window of the mission and the payload RMS. A twist mode damped in closed loop
decays or stays at the noise floor; one the loop feeds grows window after window. On the
simulator's fixed mounts the same bar keeps its energy (``tests/test_sitl_pendulum.py``), so what
grows here is the controller's doing.

The variants (name: preset and overrides, as ``compare_presets.run_one`` takes them) are
``VARIANTS`` below. Seed 0; at most ``--jobs`` processes.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "adaptive (shipped)": ("adaptive", {}),
    "kappa_D 0.9, alpha/rho 1.25": (
        "adaptive",
        {"kappa_1": [1.0, 1.0, 3.0, 1.25, 2.0, 1.25], "kappa_d": [0.9, 0.9, 3.0]},
    ),
    "alpha/rho 0.5": ("adaptive", {"kappa_1": [1.0, 1.0, 3.0, 0.5, 2.0, 0.5]}),
    "kappa_D 0.5": ("adaptive", {"kappa_d": [0.5, 0.5, 3.0]}),
    "no prediction, kappa_D 0.4": ("adaptive", {"delay_compensation": {"enabled": False}, "kappa_d": [0.4, 0.4, 3.0]}),
    "pid": ("pid", {}),
}

MISSION = """
name: twist-hover
description: task 1's bar hovering; its yaw ramped by 5 deg (bench/twist_growth.py).
payload:
  cable_length_m: 0.8
segments:
  - type: hold
    duration_s: 5.0
    position_m: [0.0, 0.0, 0.8]
    yaw: {{mode: constant, value_deg: 0.0}}
  - type: hold
    duration_s: {hold_s}
    position_m: [0.0, 0.0, 0.8]
    yaw: {{mode: ramp, to_deg: 5.0}}
scenario:
  extra_masses:
    - {{offset_m: 0.0, mass_kg: 0.180}}
"""


def fly(name: str, preset: str, overrides: dict[str, Any], config: str, hold_s: float) -> dict[str, Any]:
    """One hover; the twist RMS per 10 s window [deg] and the payload RMS [m]."""
    from compare_presets import _build_controller

    from groundstation.config import load_pair_config
    from groundstation.mission import load_mission
    from groundstation.setup import resolve_setup
    from groundstation.sim.runner import run_simulation

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "twist-hover.yaml"
        path.write_text(MISSION.format(hold_s=hold_s))
        mission = load_mission(path)
    setup = resolve_setup(load_pair_config(config), _build_controller(preset, overrides), mission)
    result = run_simulation(setup, seed=0)
    s = result.series
    t = np.asarray(s["mission_t_s"], dtype=float)
    flying = np.isfinite(t) & (t >= 0.0)
    twist = np.degrees(np.angle(np.exp(1j * (np.asarray(s["payload_yaw_rad"]) - np.asarray(s["q_alpha_rad"])))))
    windows = []
    for k in range(0, int(math.floor(hold_s + 5.0)) // 10):
        sel = flying & (t >= 10.0 * k) & (t < 10.0 * (k + 1))
        if np.count_nonzero(sel) > 10:
            x = twist[sel] - twist[sel].mean()
            windows.append(float(np.sqrt(np.mean(x * x))))
    m = result.metrics
    return {
        "name": name,
        "crashed": bool(m["crashed"]),
        "rms": float(m["payload_error_norm_m"]["rms"]),
        "windows": windows,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="bebop2-pair", help="vehicle-pair config (name or path)")
    ap.add_argument("--hold-s", type=float, default=90.0, help="length of the hover after the first 5 s")
    ap.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2)")
    a = ap.parse_args()
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=max(1, a.jobs)) as ex:
        futs = [ex.submit(fly, n, p, ov, a.config, a.hold_s) for n, (p, ov) in VARIANTS.items()]
        rows = [f.result() for f in futs]
    print(f"Twist of the bar in a {a.hold_s + 5:.0f} s hover, {a.config}, seed 0")
    print("twist RMS per 10 s window of the mission [deg], payload RMS [m]\n")
    for r in rows:
        w = " ".join(f"{x:.2f}" for x in r["windows"])
        crash = "  CRASHED" if r["crashed"] else ""
        growth = r["windows"][-1] / max(r["windows"][1], 1e-9) if len(r["windows"]) > 2 else float("nan")
        print(f"{r['name']:30s} payload {r['rms']:.4f}  x{growth:5.1f} from 10 s to the end | {w}{crash}")
    print(f"\n{len(rows)} flights, {time.perf_counter() - t0:.0f} s wall")


if __name__ == "__main__":
    main()
