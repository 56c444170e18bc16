"""Lockstep over MAVLink: the live ground station (``fly``) against the lockstep simulator
(``sitl --lockstep``) in one process, over real UDP on 127.0.0.1 (PX4 SITL's ports shifted to
45500-45699, away from the tests), NatNet motion capture included. The simulator advances only with the ground
station's setpoints, so the real-time factor is what the whole MAVLink loop sustains.

    python bench/bench_lockstep.py [--tasks task1 task2]

Prints, per paper task, simulated time / wall time of the whole flight (connect, checks, take-off,
mission, landing).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import dataclasses
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
PORTS = {"api": 45580, "api_remote": 45540, "gcs": 45590, "gcs_remote": 45550, "natnet": 45510}
"""Loopback ports of the lockstep flight (45500-45699, away from the tests)."""


async def _fly_lockstep(task: str, log_dir: Path) -> tuple[float, float, str]:
    from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
    from groundstation.mission import load_mission
    from groundstation.runtime.flight import FlyOptions, fly
    from groundstation.setup import resolve_setup
    from groundstation.sim.sitl_service import SitlServiceOptions, serve_sitl

    mission = load_mission(ROOT / "missions" / "paper" / f"{task}.yaml")
    cfg = load_pair_config(DEFAULT_LIVE_CONFIG)
    nat = PORTS["natnet"]
    mocap = cfg.links.mocap
    mocap = dataclasses.replace(
        mocap, natnet=dataclasses.replace(mocap.natnet, server_address="127.0.0.1", command_port=nat, data_port=nat + 1)
    )
    setup = resolve_setup(cfg, load_controller("adaptive"), mission)
    sitl_opts = SitlServiceOptions(
        setup=setup,
        lockstep=True,
        natnet_ports=(nat, nat + 1),
        api_base_port=PORTS["api"],
        api_remote_base_port=PORTS["api_remote"],
        gcs_base_port=PORTS["gcs"],
        gcs_remote_port=PORTS["gcs_remote"],
    )
    servers: list[Any] = []
    sim = asyncio.create_task(serve_sitl(sitl_opts, on_ready=servers.append))
    try:
        while not servers:
            await asyncio.sleep(0.01)
        options = FlyOptions(
            setup=setup,
            vehicle_urls=(f"udpin:127.0.0.1:{PORTS['api_remote']}", f"udpin:127.0.0.1:{PORTS['api_remote'] + 1}"),
            mocap=mocap,
            log_dir=log_dir,
            vehicle_clock=True,
            connect_timeout_s=15.0,
            state_timeout_s=2.0,
            simulator_events=True,
        )
        t0 = time.perf_counter()
        world = servers[0].backend.world
        sim0 = world.t_s
        report = await asyncio.wait_for(fly(options), timeout=900.0)
        wall = time.perf_counter() - t0
        sim_s = world.t_s - sim0
    finally:
        sim.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await sim
    return sim_s, wall, str(report.outcome)


def lockstep_rtf(tasks: list[str]) -> dict[str, float]:
    """Simulated / wall time of each paper task flown over MAVLink against the lockstep simulator."""
    out: dict[str, float] = {}
    for task in tasks:
        with tempfile.TemporaryDirectory() as d:
            sim_s, wall, outcome = asyncio.run(_fly_lockstep(task, Path(d) / "log"))
        if outcome != "landed":
            raise RuntimeError(f"lockstep {task}: {outcome}")
        out[task] = round(sim_s / wall, 2)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="*", default=["task1"])
    args = ap.parse_args()
    for task, f in lockstep_rtf(args.tasks).items():
        print(f"lockstep {task}: {f:.1f}x real time")


if __name__ == "__main__":
    main()
