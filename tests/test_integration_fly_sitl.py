"""Loopback integration: the live ground station flies paper tasks against the lockstep simulator.

Everything goes over real UDP sockets on 127.0.0.1: MAVLink (PX4 SITL ports, shifted to avoid
clashes) and NatNet motion capture. The simulator applies the mission's simulation events itself
(``sitl --mission``), the ground station flies the same file (``fly --simulator-events``). The
payload error is the one the ground station measured through the NatNet stream (the bar's pose,
0.5 mm noise), over the mission's evaluation window.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.log.flightlog import read_timeseries
from groundstation.mission import load_mission
from groundstation.runtime.flight import FlyOptions, fly
from groundstation.setup import resolve_setup
from groundstation.sim.runner import run_simulation
from groundstation.sim.sitl_service import SitlServiceOptions, serve_sitl

pytestmark = pytest.mark.mavlink

ROOT = Path(__file__).resolve().parent.parent
API_BIND, API_REMOTE, GCS_BIND, GCS_REMOTE, NATNET = 23580, 23540, 23590, 23550, 23510


async def _fly_against_sitl(task: str, tmp_path: Path) -> tuple[object, dict[str, np.ndarray], list[object]]:
    mission = load_mission(ROOT / "missions" / "paper" / f"{task}.yaml")
    cfg = load_pair_config(DEFAULT_LIVE_CONFIG)
    mocap = cfg.links.mocap
    mocap = dataclasses.replace(
        mocap,
        natnet=dataclasses.replace(mocap.natnet, server_address="127.0.0.1", command_port=NATNET, data_port=NATNET + 1),
    )
    setup = resolve_setup(cfg, load_controller("adaptive"), mission)
    sitl_opts = SitlServiceOptions(
        setup=setup,
        lockstep=True,
        natnet_ports=(NATNET, NATNET + 1),
        api_base_port=API_BIND,
        api_remote_base_port=API_REMOTE,
        gcs_base_port=GCS_BIND,
        gcs_remote_port=GCS_REMOTE,
    )
    servers: list[object] = []
    sim = asyncio.create_task(serve_sitl(sitl_opts, on_ready=servers.append))
    try:
        while not servers:
            await asyncio.sleep(0.01)
        options = FlyOptions(
            setup=setup,
            vehicle_urls=(f"udpin:127.0.0.1:{API_REMOTE}", f"udpin:127.0.0.1:{API_REMOTE + 1}"),
            mocap=mocap,
            log_dir=tmp_path / "log",
            vehicle_clock=True,
            connect_timeout_s=15.0,
            state_timeout_s=2.0,
            simulator_events=True,
        )
        report = await asyncio.wait_for(fly(options), timeout=400.0)
        server = servers[0]
        armed = [v.armed for v in server.vehicles]  # type: ignore[attr-defined]  # test-only access
        mass = server.backend.world.payload_mass_kg  # type: ignore[attr-defined]  # test-only access
    finally:
        sim.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await sim
    assert report.outcome != "aborted", (report.reason, report.checks)  # type: ignore[attr-defined]  # test-only access
    series = {k: np.asarray(v) for k, v in read_timeseries(tmp_path / "log").items()}
    return report, series, [armed, mass, mission]


def _evaluation_rms(series: dict[str, np.ndarray], mission: object) -> float:
    mt = series["mission_t_s"]
    window = (mt >= mission.evaluation_start_s) & (mt <= mission.evaluation_end_s)  # type: ignore[attr-defined]  # test-only access
    assert window.sum() > 100
    err = series["payload_error_norm_m"][window]
    assert np.all(np.isfinite(err))
    return float(np.sqrt(np.mean(err**2)))


def test_fly_task1_against_lockstep_sitl(tmp_path: Path) -> None:
    report, series, (armed, mass, mission) = asyncio.run(_fly_against_sitl("task1", tmp_path))
    assert report.outcome == "landed", report.reason
    assert armed == [False, False]
    assert mass == pytest.approx(0.335, abs=1e-6)  # the scenario's 180 g at the centre, applied by the simulator
    rms = _evaluation_rms(series, mission)
    # The same task and config flown by `groundstation sim` (no MAVLink, but with its command and
    # mocap latency models): over real UDP the error must be of the same size.
    sim = run_simulation(resolve_setup(load_pair_config(DEFAULT_LIVE_CONFIG), load_controller("adaptive"), mission))
    sim_rms = sim.metrics["payload_error_norm_m"]["rms"]
    assert rms < 0.26, rms
    assert rms < 1.5 * sim_rms + 0.03, (rms, sim_rms)
    assert (tmp_path / "log" / "events.log").read_text().count("disarmed") >= 1


def test_fly_task5_against_lockstep_sitl_with_masses_added(tmp_path: Path) -> None:
    report, series, (armed, mass, mission) = asyncio.run(_fly_against_sitl("task5", tmp_path))
    assert report.outcome == "landed", report.reason
    assert armed == [False, False]
    assert mass == pytest.approx(0.155 + 0.180 + 0.240, abs=1e-6)
    assert _evaluation_rms(series, mission) < 0.26
