"""``groundstation sim --realtime``: the pacing hook (a fake clock), the paced flight the same as
the fast one, keys reaching a paced simulation, and the command line's checks. (The SIGKILL of a
running ``sim --realtime`` is in tests/test_log_crash.py.)"""

from __future__ import annotations

import io
import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console
from typer.testing import CliRunner

from groundstation.cli import app
from groundstation.config import load_controller, load_pair_config
from groundstation.dashboard import TerminalSetup, sim_realtime
from groundstation.log.flightlog import read_timeseries
from groundstation.mission import load_mission
from groundstation.setup import FlightSetup, resolve_setup
from groundstation.sim.runner import RealTimePacer, SimulationInterrupted, run_simulation

runner = CliRunner()
TINY = "name: tiny\nsegments:\n  - type: hold\n    duration_s: 1.0\n    position_m: [0.0, 0.0, 0.6]\n"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> FlightSetup:
    path = tmp_path_factory.mktemp("mission") / "tiny.yaml"
    path.write_text(TINY, encoding="utf-8")
    return resolve_setup(load_pair_config("bebop2-pair"), load_controller("adaptive"), load_mission(path))


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, dt: float) -> None:
        self.sleeps.append(dt)
        self.now += dt


def test_pacer_sleeps_until_the_wall_clock_catches_up() -> None:
    clock = FakeClock()
    pace = RealTimePacer(clock=clock, sleep=clock.sleep)
    pace(5.0)  # the first call anchors simulated 5 s to now
    assert clock.sleeps == []
    pace(5.5)
    assert clock.sleeps == [pytest.approx(0.5)]
    clock.now += 2.0  # the simulation fell behind (a slow step): no sleep, the lag is known
    pace(6.0)
    assert len(clock.sleeps) == 1 and pace.lag_s == pytest.approx(1.5)
    pace(8.0)  # catches up: sleeps only what is left
    assert clock.sleeps[-1] == pytest.approx(0.5) and pace.lag_s == 0.0
    fast = RealTimePacer(speed=4.0, clock=clock, sleep=clock.sleep)
    fast(0.0)
    fast(2.0)
    assert clock.sleeps[-1] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="speed"):
        RealTimePacer(speed=0.0)


def test_pacer_stops_when_told() -> None:
    stop = threading.Event()
    clock = FakeClock()
    pace = RealTimePacer(stop=stop, clock=clock, sleep=clock.sleep)
    pace(0.0)
    stop.set()
    with pytest.raises(SimulationInterrupted):
        pace(0.01)


def test_a_paced_flight_is_the_fast_flight(tiny: FlightSetup) -> None:
    """The pacing hook and the dashboard's snapshots only watch: the same flight, bit for bit."""
    clock = FakeClock()
    snaps: list[object] = []
    fast = run_simulation(tiny, seed=5)
    paced = run_simulation(tiny, seed=5, pace=RealTimePacer(clock=clock, sleep=clock.sleep), on_cycle=snaps.append)
    for k in fast.series:
        assert np.array_equal(fast.series[k], paced.series[k], equal_nan=True), k
    assert len(snaps) == len(fast.series["t_s"])
    assert sum(clock.sleeps) == pytest.approx(fast.metrics["sim_time_s"], abs=0.1)  # paced over the whole flight


def test_keys_reach_a_paced_simulation(tiny: FlightSetup, tmp_path: Path) -> None:
    """``sim --realtime``'s own path (key reader, worker thread, inbox): an ``l`` typed before the
    take-off lands at once; the run is paced (4x real time here)."""
    r, w = os.pipe()
    out = io.StringIO()
    console = Console(file=out, width=120)
    os.write(w, b"l")
    t0 = time.monotonic()
    try:
        result = sim_realtime(
            tiny,
            console,
            TerminalSetup(dashboard=False, keys=True),
            seed=0,
            log_dir=tmp_path / "log",
            key_fd=r,
            speed=4.0,
        )
    finally:
        os.close(r)
        os.close(w)
    wall = time.monotonic() - t0
    m = result.metrics
    assert m["landed"] and m["operator_actions"][0].endswith(" land"), m
    assert m["sim_time_s"] < 10.0  # landed from the take-off, not after the mission
    assert wall >= m["sim_time_s"] / 4.0 - 0.2  # paced: never faster than asked
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "operator: land: land now, the bar on the floor" in events
    assert "operator: land" in out.getvalue() and "t =" in out.getvalue()  # messages and status lines printed
    assert len(read_timeseries(tmp_path / "log")["t_s"]) > 10


@pytest.mark.parametrize(
    "args, says",
    [
        (["--foxglove"], "--foxglove needs --realtime"),
        (["--no-dashboard"], "--no-dashboard needs --realtime"),
        (["--realtime", "--foxglove", "--foxglove-port", "0"], "--foxglove-port: must be 1-65535"),
    ],
)
def test_sim_realtime_options_are_checked(args: list[str], says: str, tmp_path: Path) -> None:
    result = runner.invoke(app, ["sim", "paper/task1", *args, "--log", str(tmp_path / "log")])
    assert result.exit_code == 2, result.output
    assert says in result.output
