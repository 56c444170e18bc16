"""Lockstep over MAVLink: the live ground station (``fly``) against the lockstep simulator
(``sitl --lockstep``), over real UDP on 127.0.0.1 (PX4 SITL's ports shifted to 46600-46699, away
from the tests), NatNet motion capture included. The simulator advances only with the ground
station's setpoints, so the real-time factor is what the whole MAVLink loop sustains.

    python bench/bench_lockstep.py [--tasks task1 task2] [--one-process]

By default the two sides run as they do in the field, in two processes (the simulator is a child
process, so a 2-core machine runs both at once); ``--one-process`` runs both on one event loop
(what this benchmark measured before). Prints, per paper task, simulated time / wall time of the
whole flight (connect, checks, take-off, mission, landing).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import dataclasses
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
PORTS = {"api": 46680, "api_remote": 46640, "gcs": 46690, "gcs_remote": 46650, "natnet": 46610}
"""Loopback ports of the lockstep flight (46600-46699, away from the tests)."""
VERBOSE = False


def _setup(task: str) -> tuple[Any, Any]:
    """The flight setup of ``task`` (px4-pair, ``adaptive``) and its mocap config on our ports."""
    from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
    from groundstation.mission import load_mission
    from groundstation.setup import resolve_setup

    mission = load_mission(ROOT / "missions" / "paper" / f"{task}.yaml")
    cfg = load_pair_config(DEFAULT_LIVE_CONFIG)
    nat = PORTS["natnet"]
    mocap = cfg.links.mocap
    mocap = dataclasses.replace(
        mocap, natnet=dataclasses.replace(mocap.natnet, server_address="127.0.0.1", command_port=nat, data_port=nat + 1)
    )
    return resolve_setup(cfg, load_controller("adaptive"), mission), mocap


def _sitl_options(setup: Any) -> Any:
    from groundstation.sim.sitl_service import SitlServiceOptions

    nat = PORTS["natnet"]
    return SitlServiceOptions(
        setup=setup,
        lockstep=True,
        natnet_ports=(nat, nat + 1),
        api_base_port=PORTS["api"],
        api_remote_base_port=PORTS["api_remote"],
        gcs_base_port=PORTS["gcs"],
        gcs_remote_port=PORTS["gcs_remote"],
    )


async def _fly(setup: Any, mocap: Any, log_dir: Path) -> str:
    from groundstation.runtime.flight import FlyOptions, fly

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
    report = await asyncio.wait_for(fly(options), timeout=900.0)
    return str(report.outcome)


async def _fly_lockstep(task: str, log_dir: Path) -> tuple[float, float, str]:
    """Both sides on one event loop: (simulated s, wall s, outcome)."""
    from groundstation.sim.sitl_service import serve_sitl

    setup, mocap = _setup(task)
    servers: list[Any] = []
    sim = asyncio.create_task(serve_sitl(_sitl_options(setup), on_ready=servers.append))
    try:
        while not servers:
            await asyncio.sleep(0.01)
        t0 = time.perf_counter()
        world = servers[0].backend.world
        sim0 = world.t_s
        outcome = await _fly(setup, mocap, log_dir)
        wall = time.perf_counter() - t0
        sim_s = world.t_s - sim0
    finally:
        sim.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await sim
    return sim_s, wall, outcome


def _serve_child(task: str) -> None:
    """The simulator side in a process of its own: prints ``ready``, then answers each line on
    stdin with the simulated time [s]; stops when stdin closes."""
    from groundstation.sim.sitl_service import serve_sitl

    setup, _ = _setup(task)

    async def main() -> None:
        loop = asyncio.get_running_loop()
        done = asyncio.Event()

        def ready(server: Any) -> None:
            world = server.backend.world

            def answer() -> None:
                for _ in sys.stdin:
                    print(repr(world.t_s), flush=True)  # a float read from another thread: atomic
                loop.call_soon_threadsafe(done.set)

            threading.Thread(target=answer, daemon=True).start()
            print("ready", flush=True)

        sim = asyncio.create_task(serve_sitl(_sitl_options(setup), on_ready=ready))
        await done.wait()
        sim.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await sim

    asyncio.run(main())


def _fly_two_processes(task: str, log_dir: Path) -> tuple[float, float, str]:
    """The simulator in a child process, ``fly`` here: (simulated s, wall s, outcome)."""
    child = subprocess.Popen(
        [sys.executable, str(Path(__file__).resolve()), "--serve", task],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert child.stdin is not None and child.stdout is not None
    try:
        if child.stdout.readline().strip() != "ready":
            raise RuntimeError(f"lockstep {task}: the simulator did not start")

        def sim_time() -> float:
            assert child.stdin is not None and child.stdout is not None
            child.stdin.write("t\n")
            child.stdin.flush()
            return float(child.stdout.readline())

        setup, mocap = _setup(task)
        t0 = time.perf_counter()
        sim0 = sim_time()
        outcome = asyncio.run(_fly(setup, mocap, log_dir))
        wall = time.perf_counter() - t0
        sim_s = sim_time() - sim0
    finally:
        child.stdin.close()
        try:
            child.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
    if VERBOSE:
        ch = resource.getrusage(resource.RUSAGE_CHILDREN)
        print(
            f"  wall {wall:.1f} s, CPU: ground station {time.process_time():.1f} s, simulator {ch.ru_utime + ch.ru_stime:.1f} s (whole processes)"
        )
    return sim_s, wall, outcome


def lockstep_rtf(tasks: list[str], *, processes: int = 2) -> dict[str, float]:
    """Simulated / wall time of each paper task flown over MAVLink against the lockstep simulator,
    the two sides in two processes (``processes=1``: on one event loop)."""
    out: dict[str, float] = {}
    for task in tasks:
        with tempfile.TemporaryDirectory() as d:
            if processes == 1:
                sim_s, wall, outcome = asyncio.run(_fly_lockstep(task, Path(d) / "log"))
            else:
                sim_s, wall, outcome = _fly_two_processes(task, Path(d) / "log")
        if outcome != "landed":
            raise RuntimeError(f"lockstep {task}: {outcome}")
        out[task] = round(sim_s / wall, 2)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="*", default=["task1"])
    ap.add_argument("--one-process", action="store_true", help="both sides on one event loop")
    ap.add_argument("--serve", metavar="TASK", help=argparse.SUPPRESS)  # the child process
    args = ap.parse_args()
    global VERBOSE
    VERBOSE = True
    if args.serve:
        _serve_child(args.serve)
        return
    for task, f in lockstep_rtf(args.tasks, processes=1 if args.one_process else 2).items():
        print(f"lockstep {task}: {f:.1f}x real time")


if __name__ == "__main__":
    main()
