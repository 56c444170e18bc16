"""A simulator that judges like a room: what ends a ``groundstation sim`` run as crashed.

* a fly-away (task 3's circle at T = 4.5 s in a gusty 1.5 m/s breeze, too fast for the
  Bebop-like pair's 15 deg) ends as crashed, with the kind and the reason in ``--json`` and in the
  flight log's events;
* the judge of the payload's distance from its plan (:class:`FarFromPlan`) on hand-made poses;
* the room comes from the flight setup's limits;
* the paper tasks flown by the default preset stay far from every threshold (so no check can
  trip on them with another seed or a slower machine).

The physics' own checks (walls, ceiling, vehicle-bar contact) are in tests/test_sitl_crashes.py.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from groundstation.cli import app
from groundstation.config import SimulationConfig
from groundstation.core.types import PayloadReference
from groundstation.mission.flightplan import PHASE_CODES, Phase, PlanSample
from groundstation.setup import load_setup
from groundstation.sim.judging import FAR_FROM_PLAN_M, FAR_FROM_PLAN_S, FarFromPlan, far_from_plan_judge, room_params
from groundstation.sim.runner import run_simulation
from groundstation.sim.sitl_service import SitlServiceOptions, sitl_options
from sitl import RoomParams, World, WorldParams
from sitl.px4.server import make_backend
from sitl.rigs import lift_with_holds

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "missions" / "paper"
runner = CliRunner()

GUSTY_FAST_CIRCLE = """\
name: gusty-fast-circle
description: paper task 3's circle at T = 4.5 s in a 1.5 m/s breeze with 0.8 m/s gusts.
payload:
  cable_length_m: 0.8
segments:
  - type: circle
    rx_m: 1.0
    ry_m: 1.0
    z0_m: 0.55
    period_s: 4.5
    ramp_in_s: 10.0
    cycles: 6
    ramp_out_s: 5.0
    yaw: {mode: constant, value_deg: 0.0}
    pitch: {mode: constant, value_deg: 0.0}
evaluation:
  start_s: 10.0
scenario:
  wind: {velocity_m_s: [1.5, 0.0, 0.0], gust_std_m_s: 0.8}
"""


def _sim(mission: Path, preset: str, tmp_path: Path) -> tuple[int, dict[str, Any], Path]:
    out, log = tmp_path / f"{preset}.json", tmp_path / f"{preset}-log"
    result = runner.invoke(
        app, ["sim", str(mission), "--controller", preset, "--quiet", "--json", str(out), "--log", str(log)]
    )
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    return result.exit_code, json.loads(out.read_text()), log


# --------------------------------------------------------------------------- fly-aways


@pytest.fixture(scope="module")
def gusty_circle(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("missions") / "gusty-fast-circle.yaml"
    path.write_text(GUSTY_FAST_CIRCLE)
    return path


def test_a_fly_away_far_from_its_plan_ends_as_crashed(gusty_circle: Path, tmp_path: Path) -> None:
    """The pid preset loses the circle (measured: the bar 2.9 m off its plan at t = 44 s, in the
    mission, before any wall): before issue 7 this run ended ``crashed: false``."""
    code, m, log = _sim(gusty_circle, "pid", tmp_path)
    assert code != 0 and m["crashed"] is True and m["landed"] is False
    reason = m["crash_reason"]
    assert reason.startswith("far_from_plan at t = "), reason
    assert f"payload more than {FAR_FROM_PLAN_M:g} m from its plan for {FAR_FROM_PLAN_S:g} s" in reason
    assert "phase mission" in reason
    t_crash = float(reason.split("t = ")[1].split(" s")[0])
    assert 20.0 < t_crash < m["sim_time_s"] + 0.01 < 60.0  # mid-flight, and the run stopped there
    events = (log / "events.log").read_text()
    assert "CRASH (far_from_plan): payload more than" in events
    assert json.loads((log / "metrics.json").read_text())["crash_reason"] == reason


def test_a_fly_away_into_a_wall_ends_as_crashed(gusty_circle: Path, tmp_path: Path) -> None:
    """The paper preset is carried downwind into the wall at x = 3 m (the default room)."""
    code, m, log = _sim(gusty_circle, "paper", tmp_path)
    assert code != 0 and m["crashed"] is True
    assert m["crash_reason"].startswith("left_room at t = "), m["crash_reason"]
    assert "hit the wall x = 3 m" in m["crash_reason"]
    assert "CRASH (left_room)" in (log / "events.log").read_text()


# --------------------------------------------------------------------------- the judge


def _plan(pos: Sequence[float], yaw_rad: float = 0.0, phase: Phase = Phase.MISSION) -> PlanSample:
    z3 = np.zeros(3)
    ref = PayloadReference(0.0, np.array(pos, dtype=float), z3, z3, yaw_rad=yaw_rad)
    return PlanSample(0.0, 0.0, phase, ref, 0.0, 0.0, 1.3)


@pytest.fixture(scope="module")
def hanging_bar() -> World:
    """The default bar (1.45 m) hanging level at rest, its centre at (0, 0, 0.5)."""
    world = World(WorldParams(), seed=0)
    lift_with_holds(world, 1.3)
    return world


def test_far_from_plan_needs_the_distance_for_the_whole_hold_time(hanging_bar: World) -> None:
    bar = hanging_bar.snapshot().bar
    centre = tuple(float(x) for x in bar.centre_m)
    judge = FarFromPlan(limit_m=1.0, hold_s=2.0)
    near = _plan((centre[0] + 0.9, centre[1], centre[2]))
    far = _plan((centre[0] + 1.2, centre[1], centre[2]))
    assert judge(10.0, near, bar) is None
    assert judge(10.1, far, bar) is None  # far since 10.1 s
    assert judge(12.0, far, bar) is None  # 1.9 s
    assert judge(12.05, near, bar) is None  # back: the clock restarts
    for t in (12.1, 13.0, 14.05):
        assert judge(t, far, bar) is None
    reason = judge(14.1, far, bar)
    assert reason is not None
    assert "more than 1 m from its plan for 2 s since t = 12.10 s" in reason
    assert "centre 1.20 m off" in reason and "phase mission" in reason


def test_far_from_plan_judges_the_bar_ends_so_a_spinning_bar_counts(hanging_bar: World) -> None:
    """Centre on its plan: a 90 deg yaw error puts each end sqrt(2) * 0.725 = 1.03 m off, 60 deg 0.725 m."""
    bar = hanging_bar.snapshot().bar
    centre = tuple(float(x) for x in bar.centre_m)
    judge = FarFromPlan()
    distance, _, centre_error = judge.distance_m(_plan(centre, yaw_rad=math.radians(90.0)), bar)
    assert centre_error == pytest.approx(0.0, abs=1e-3)
    assert distance == pytest.approx(math.sqrt(2.0) * 0.725, abs=2e-3)
    assert judge.distance_m(_plan(centre, yaw_rad=math.radians(60.0)), bar)[0] == pytest.approx(0.725, abs=2e-3)
    assert judge.distance_m(_plan(centre, yaw_rad=bar.yaw_rad), bar)[0] == pytest.approx(0.0, abs=2e-3)
    spinning = _plan(centre, yaw_rad=math.radians(90.0))
    assert judge(0.0, spinning, bar) is None
    reason = judge(FAR_FROM_PLAN_S, spinning, bar)
    assert reason is not None and "yaw error 90 deg" in reason


def test_far_from_plan_thresholds_come_from_the_simulation_config() -> None:
    judge = far_from_plan_judge(SimulationConfig(far_from_plan_m=0.5, far_from_plan_s=3.0))
    assert (judge.limit_m, judge.hold_s) == (0.5, 3.0)
    judge = far_from_plan_judge(SimulationConfig())
    assert (judge.limit_m, judge.hold_s) == (FAR_FROM_PLAN_M, FAR_FROM_PLAN_S)
    with pytest.raises(ValueError, match="far_from_plan_s"):
        SimulationConfig(far_from_plan_s=0.0)
    with pytest.raises(ValueError, match="hold_s"):
        FarFromPlan(1.0, 0.0)
    with pytest.raises(ValueError, match="limit_m"):
        FarFromPlan(math.nan, 1.0)


# --------------------------------------------------------------------------- the room


def test_the_room_comes_from_the_setup_limits() -> None:
    bebop = load_setup(PAPER / "task1.yaml", config="bebop2-pair")
    assert room_params(bebop.limits) == RoomParams(x_m=(-3.0, 3.0), y_m=(-3.0, 3.0), ceiling_z_m=3.0)
    x500 = load_setup(ROOT / "missions" / "examples" / "x500-hover-and-move.yaml", config="x500-pair")
    assert room_params(x500.limits) == RoomParams(x_m=(-5.0, 5.0), y_m=(-5.0, 5.0), ceiling_z_m=5.0)


def test_the_sitl_service_flies_in_the_same_room() -> None:
    setup = load_setup(ROOT / "missions" / "examples" / "x500-hover-and-move.yaml", config="x500-pair")
    backend = make_backend(sitl_options(SitlServiceOptions(setup=setup)))
    assert backend.world.room == room_params(setup.limits)  # type: ignore[attr-defined]  # the world backend


# --------------------------------------------------------------------------- the paper tasks


def _end_errors(s: dict[str, np.ndarray], half: float) -> np.ndarray:
    def axis(yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
        return np.stack([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)], axis=1)

    c = np.stack([s[f"payload_{a}_m"] for a in "xyz"], axis=1)
    cd = np.stack([s[f"payload_des_{a}_m"] for a in "xyz"], axis=1)
    du = half * (
        axis(s["payload_yaw_rad"], s["payload_pitch_rad"]) - axis(s["payload_des_yaw_rad"], s["payload_des_pitch_rad"])
    )
    return np.asarray(np.maximum(np.linalg.norm(c - cd - du, axis=1), np.linalg.norm(c - cd + du, axis=1)))


def _bar_distance(s: dict[str, np.ndarray], i: int, half: float) -> np.ndarray:
    """Distance of vehicle ``i``'s centre from the bar segment [m], per cycle."""
    c = np.stack([s[f"payload_{a}_m"] for a in "xyz"], axis=1)
    yaw, pitch = s["payload_yaw_rad"], s["payload_pitch_rad"]
    u = np.stack([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)], axis=1)
    p = np.stack([s[f"v{i}_{a}_m"] for a in "xyz"], axis=1) - c
    along = np.clip(np.sum(p * u, axis=1), -half, half)
    return np.asarray(np.linalg.norm(p - along[:, None] * u, axis=1))


@pytest.mark.parametrize("task", ["task1", "task1-fast", "task2", "task3", "task4", "task5", "task5-abrupt"])
def test_the_paper_tasks_stay_far_from_every_threshold(task: str) -> None:
    """The default preset on the Bebop-like pair: at most half of each threshold is used (measured:
    1.1 m from the walls, 0.8 m below the ceiling, the bar ends <= 0.25 m off their plan, vehicles
    >= 0.7 m from the bar in the air, cables <= 4.2 N of 60 N)."""
    setup = load_setup(PAPER / f"{task}.yaml", config="bebop2-pair", controller="adaptive")
    result = run_simulation(setup, seed=0)
    assert not result.crashed, result.metrics["crash_reason"]
    s = result.series
    room = room_params(setup.limits)
    radius = max(v.collision_radius_m for v in setup.truth.world.vehicles)
    half = setup.truth.world.bar.length_m / 2.0
    for i in (0, 1):
        x, y, z = (s[f"v{i}_{a}_m"] for a in "xyz")
        wall = np.min(np.minimum.reduce([x - room.x_m[0], room.x_m[1] - x, y - room.y_m[0], room.y_m[1] - y]))
        assert wall - radius > 0.5, (i, wall)
        assert room.ceiling_z_m - np.max(z) - radius > 0.5
    assert np.max(_end_errors(s, half)) < 0.5 * FAR_FROM_PLAN_M
    airborne = np.isin(s["phase_1"], [PHASE_CODES[Phase.MISSION], PHASE_CODES[Phase.HOLD]])
    contact = radius + setup.truth.world.bar.radius_m
    for i in (0, 1):
        assert np.min(_bar_distance(s, i, half)[airborne]) > 2.0 * contact
    limit = setup.truth.world.cables.max_tension_n
    assert max(np.max(s["tension0_n"]), np.max(s["tension1_n"])) < 0.25 * limit
