"""``groundstation replay`` of a live flight log: ``fly`` against the lockstep simulator (two PX4
SITL instances + NatNet) in-process over real UDP on 127.0.0.1, then the control core re-run over
the log's measurements gives the sent commands exactly.

Ports (distinct from the other loopback tests): API 27680+i -> 27640+i, GCS 27690+i -> 27650,
NatNet 27610/27611. The flight is bounded with ``asyncio.wait_for``.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from groundstation import cli
from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.log.flightlog import read_timeseries
from groundstation.log.replay import load_flight, replay_flight
from groundstation.mission import load_mission
from groundstation.runtime.flight import FlightReport, FlyOptions, fly
from groundstation.setup import resolve_setup
from groundstation.sim.sitl_service import SitlServiceOptions, serve_sitl

pytestmark = pytest.mark.mavlink

API_BIND, API_REMOTE, GCS_BIND, GCS_REMOTE, NATNET = 27680, 27640, 27690, 27650, 27610
URLS = (f"udpin:127.0.0.1:{API_REMOTE}", f"udpin:127.0.0.1:{API_REMOTE + 1}")
CFG = load_pair_config(DEFAULT_LIVE_CONFIG)
CONTROLLER = load_controller("adaptive")

TINY_MISSION = """\
name: tiny-hold
segments:
  - type: hold
    duration_s: 2.0
    position_m: [0.0, 0.0, 0.6]
"""


def _mocap() -> Any:
    mocap = CFG.links.mocap
    return dataclasses.replace(
        mocap,
        natnet=dataclasses.replace(mocap.natnet, server_address="127.0.0.1", command_port=NATNET, data_port=NATNET + 1),
    )


@contextlib.asynccontextmanager
async def _running_sitl(mission: Any) -> AsyncIterator[Any]:
    opts = SitlServiceOptions(
        setup=resolve_setup(CFG, CONTROLLER, mission),
        lockstep=True,
        natnet=True,
        natnet_ports=(NATNET, NATNET + 1),
        api_base_port=API_BIND,
        api_remote_base_port=API_REMOTE,
        gcs_base_port=GCS_BIND,
        gcs_remote_port=GCS_REMOTE,
    )
    servers: list[Any] = []
    sim = asyncio.create_task(serve_sitl(opts, on_ready=servers.append))
    try:
        while not servers:
            if sim.done():
                sim.result()  # e.g. a port in use: raise it here
            await asyncio.sleep(0.01)
        yield servers[0]
    finally:
        sim.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await sim


@pytest.fixture(scope="module")
def live_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("live")
    (d / "tiny.yaml").write_text(TINY_MISSION, encoding="utf-8")
    mission = load_mission(d / "tiny.yaml")
    options = FlyOptions(
        setup=resolve_setup(CFG, CONTROLLER, mission, simulated=False),
        vehicle_urls=URLS,
        mocap=_mocap(),
        log_dir=d / "log",
        vehicle_clock=True,
        connect_timeout_s=8.0,
        state_timeout_s=0.5,
        landing_timeout_s=20.0,
    )

    async def main() -> FlightReport:
        async with _running_sitl(mission):
            return await fly(options)

    async def bounded() -> FlightReport:
        return await asyncio.wait_for(main(), 120.0)

    report = asyncio.run(bounded())
    assert report.outcome == "landed", (report.reason, report.checks)
    return d / "log"


def test_live_log_replays_exactly(live_log: Path) -> None:
    flight = load_flight(live_log)
    series = read_timeseries(live_log)
    assert flight.cycles == len(series["t_s"]) > 300
    assert flight.plan_t_s[0] == 0.0 and flight.states[0][0].t_s > 0.0  # the live plan clock starts anywhere
    assert flight.states[0][0].quat_wxyz is not None  # motion capture measures the attitude
    report = replay_flight(flight)
    assert report.own_controller and report.identical, report.channels
    channels = {c.channel for c in report.channels}
    assert channels == {"roll_rad", "pitch_rad", "yaw_rad", "thrust_1"}  # PX4: attitude + thrust
    for name, logged in flight.commands.items():
        mine = report.replayed[name]
        assert np.all((np.isnan(mine) & np.isnan(logged)) | (mine == logged)), name  # exact, not approx
    assert report.notes == ()


def test_live_log_cli_exit_0_and_other_preset(live_log: Path) -> None:
    runner = CliRunner()
    res = runner.invoke(cli.app, ["replay", str(live_log)])
    assert res.exit_code == 0 and "identical" in res.output, res.output
    res = runner.invoke(cli.app, ["replay", str(live_log), "--controller", "pid"])
    assert res.exit_code == 0 and "identical" not in res.output, res.output
