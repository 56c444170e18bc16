"""``groundstation replay`` of a live flight log: ``fly`` against the lockstep simulator (two PX4
SITL instances + NatNet) in-process over real UDP on 127.0.0.1, then the control core re-run over
the log's measurements gives the sent commands exactly.

Ports (distinct from the other loopback tests): API 27680+i -> 27640+i, GCS 27690+i -> 27650,
NatNet 27610/27611. The flight is bounded with ``asyncio.wait_for``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from loopback import Ports, fly_options, lockstep_sitl, natnet_mocap, run_bounded
from typer.testing import CliRunner

from groundstation import cli
from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.log.flightlog import read_timeseries
from groundstation.log.replay import load_flight, replay_flight
from groundstation.mission import load_mission
from groundstation.runtime.flight import FlightReport, fly
from groundstation.setup import resolve_setup

pytestmark = pytest.mark.mavlink

PORTS = Ports(api_bind=27680, api_remote=27640, gcs_bind=27690, gcs_remote=27650, natnet=27610)
CFG = load_pair_config(DEFAULT_LIVE_CONFIG)
CONTROLLER = load_controller("adaptive")

TINY_MISSION = """\
name: tiny-hold
segments:
  - type: hold
    duration_s: 2.0
    position_m: [0.0, 0.0, 0.6]
"""


@pytest.fixture(scope="module")
def live_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("live")
    (d / "tiny.yaml").write_text(TINY_MISSION, encoding="utf-8")
    mission = load_mission(d / "tiny.yaml")
    setup = resolve_setup(CFG, CONTROLLER, mission, simulated=False)
    options = fly_options(setup, PORTS, d / "log", mocap=natnet_mocap(setup, PORTS))

    async def main() -> FlightReport:
        async with lockstep_sitl(resolve_setup(CFG, CONTROLLER, mission), PORTS):
            return await fly(options)

    report = run_bounded(main(), 120.0)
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
