"""The shipped missions: they all load and pass the checks; the paper tasks say what the paper says."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from groundstation.config import load_controller, load_pair_config
from groundstation.mission import (
    AddMass,
    MissionLimits,
    ModelError,
    PointMass,
    check_mission,
    load_mission,
    load_scenario,
    max_acceleration,
)
from groundstation.mission.loader import Mission
from groundstation.setup import resolve_setup

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = sorted(p for p in (ROOT / "missions").rglob("*.yaml") if p.parent.name != "scenarios")
SCENARIOS = sorted((ROOT / "missions" / "scenarios").glob("*.yaml"))
PAPER = ROOT / "missions" / "paper"


AIRFRAME_PREFIXES = {"x500-": "x500-pair", "px4-250-": "px4-250-pair"}
"""Example missions written for another shipped pair say so in their file name."""


def limits_for(m: Mission) -> MissionLimits:
    """The limits a flight of ``m`` with its pair (the paper's, unless the file is named for
    another shipped pair) is checked against (overrides applied)."""
    stem = Path(m.source).stem
    pair = next((cfg for prefix, cfg in AIRFRAME_PREFIXES.items() if stem.startswith(prefix)), "bebop2-pair")
    return resolve_setup(load_pair_config(pair), load_controller("adaptive"), m).limits


def test_there_are_missions() -> None:
    names = {p.name for p in MISSIONS}
    for n in ("task1.yaml", "task1-fast.yaml", "task2.yaml", "task3.yaml", "task4.yaml", "task5.yaml"):
        assert n in names
    assert any(p.parent.name == "examples" for p in MISSIONS)


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_shipped_mission_loads_and_has_no_check_errors(path: Path) -> None:
    m = load_mission(path)
    assert m.duration_s > 0
    assert 0 <= m.evaluation_start_s < m.evaluation_end_s <= m.duration_s
    errors = [f for f in check_mission(m, limits_for(m)) if f.severity == "error"]
    assert errors == []
    text = path.read_text()
    assert text.lstrip().startswith("#"), "mission files start with a comment saying what they are"


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_every_shipped_scenario_loads(path: Path) -> None:
    s = load_scenario(path)
    assert not s.is_empty


def _w(T: float) -> float:
    return 2 * math.pi / T


def test_task1() -> None:
    m = load_mission(PAPER / "task1.yaml")
    assert m.payload is not None and m.payload.cable_length_m == 0.8
    (seg,) = m.trajectory.segments
    info = dict(seg.info)
    assert (info["period_s"], info["ramp_in_s"], info["ramp_out_s"]) == (16.0, 10.0, 5.0)
    assert m.evaluation_start_s == 10.0
    assert m.scenario is not None and m.scenario.extra_masses == (PointMass(0.0, 0.18),)
    assert 0.155 + m.scenario.extra_mass_kg == pytest.approx(0.335)
    assert m.events == ()
    # eq. (26) at full speed, in the paper's time for the same phase
    prof = seg.path.profile  # type: ignore[attr-defined]  # test-only access
    for t in np.linspace(10.0, 58.0, 25):
        phi = prof.eval(t)[0]
        r = m.trajectory.sample(t)
        np.testing.assert_allclose(
            r.pos_m, [math.cos(phi), math.sin(2 * phi), 0.55 + 0.35 * math.sin(2 * phi)], atol=1e-12
        )
        np.testing.assert_allclose(np.linalg.norm(r.vel_m_s[:2]) > 0, True)
        assert r.yaw_rad == 0.0 and r.pitch_rad == 0.0
    r0 = m.trajectory.sample(0.0)
    np.testing.assert_allclose(r0.pos_m, [1.0, 0.0, 0.55])
    np.testing.assert_allclose(r0.vel_m_s, 0.0)


def test_task1_fast_max_acceleration_is_about_1_6() -> None:
    m = load_mission(PAPER / "task1-fast.yaml")
    assert dict(m.trajectory.segments[0].info)["period_s"] == 10.0
    horizontal = max_acceleration(m.trajectory, horizontal=True)
    total = max_acceleration(m.trajectory)
    assert horizontal == pytest.approx(1.6, abs=0.03)  # the paper's "1.6 m/s^2"
    assert total == pytest.approx(1.70, abs=0.02)  # with the vertical part of eq. (26)
    # the slow task 1 is (16 / 10)^2 gentler
    slow = max_acceleration(load_mission(PAPER / "task1.yaml").trajectory, horizontal=True)
    assert slow == pytest.approx(horizontal * (10 / 16) ** 2, rel=0.02)


def test_task2_is_task1_with_a_20_percent_model_error() -> None:
    t1 = load_mission(PAPER / "task1.yaml")
    t2 = load_mission(PAPER / "task2.yaml")
    for t in np.linspace(0, t1.duration_s, 50):
        np.testing.assert_allclose(t1.trajectory.sample(t).pos_m, t2.trajectory.sample(t).pos_m)
    assert t2.scenario is not None
    me = t2.scenario.model_error
    assert isinstance(me, ModelError)
    for s in me.a_scale + me.b_scale:
        assert abs(s - 1.0) == pytest.approx(0.2)
    a, b = me.apply((0.39, 0.40, 0.25), (0.21, 0.20, 1.01))
    assert a == pytest.approx((0.312, 0.32, 0.2)) and b[2] == pytest.approx(0.808)
    assert t2.scenario.extra_masses == t1.scenario.extra_masses  # type: ignore[union-attr]  # known to be set here


def test_task3_circle_with_drag_plates() -> None:
    m = load_mission(PAPER / "task3.yaml")
    (seg,) = m.trajectory.segments
    assert seg.kind == "circle" and dict(seg.info)["period_s"] == 5.0
    assert m.scenario is not None and m.scenario.drag_plates is not None
    plates = m.scenario.drag_plates
    assert plates.area_m2 == pytest.approx(0.25 * 0.25)
    assert 0.155 + 2 * plates.mass_kg == pytest.approx(0.275)  # the paper's combined load
    assert m.scenario.extra_masses == ()
    assert max_acceleration(m.trajectory) == pytest.approx(4 * math.pi**2 / 25, rel=1e-3)  # "up to 1.6 m/s^2"
    r = m.trajectory.sample(0.0)
    np.testing.assert_allclose(r.pos_m, [0.0, 1.0, 0.55])  # eq. (27) at t = 0


def test_task4_tangent_yaw_and_pitch() -> None:
    m = load_mission(PAPER / "task4.yaml")
    kinds = [s.kind for s in m.trajectory.segments]
    assert kinds == ["hold", "hold", "circle", "hold"]
    t_circle = m.trajectory.start_times_s[2]
    circle = m.trajectory.segments[2]
    assert dict(circle.info)["period_s"] == 9.0
    for t in np.linspace(t_circle + 1.0, t_circle + circle.duration_s - 1.0, 60):
        r = m.trajectory.sample(t)
        assert r.pitch_rad == pytest.approx(math.radians(20.0))
        heading = math.atan2(r.vel_m_s[1], r.vel_m_s[0])
        # the bar's yaw points backwards along the path: vehicle 0 leads
        assert math.remainder(r.yaw_rad - (heading - math.pi), 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        # and it is not the radial direction of the paper's formula
        radial = math.atan2(r.pos_m[1], r.pos_m[0]) - math.pi
        assert abs(math.remainder(r.yaw_rad - radial, 2 * math.pi)) == pytest.approx(math.pi / 2, abs=1e-6)
    full = m.trajectory.sample(t_circle + 20.0)
    assert abs(math.degrees(full.yaw_rate_rad_s)) == pytest.approx(40.0, rel=1e-6)  # 360 deg / 9 s
    assert m.trajectory.sample(0.0).pitch_rad == 0.0 and m.trajectory.sample(m.duration_s).pitch_rad == pytest.approx(
        0.0
    )
    assert m.evaluation_end_s == pytest.approx(m.trajectory.end_times_s[2])


def test_task5_masses_and_position_hold() -> None:
    m = load_mission(PAPER / "task5.yaml")
    assert m.payload is not None and m.payload.cable_length_m == 1.15
    assert m.events == (AddMass(30.0, 0.725, 0.18), AddMass(60.0, -0.725, 0.24))
    assert 0.155 + sum(e.mass_kg for e in m.events) == pytest.approx(0.575)  # type: ignore[union-attr]  # known to be set here
    lem = m.trajectory.segments[0]
    assert lem.kind == "lemniscate28" and dict(lem.info)["period_s"] == 30.0
    for t in np.linspace(0, m.duration_s, 40):
        r = m.trajectory.sample(t)
        assert r.yaw_rad == pytest.approx(math.radians(90)) and r.pitch_rad == 0.0
    end = m.trajectory.sample(m.duration_s)
    np.testing.assert_allclose(end.pos_m, [0.0, 0.0, 0.6], atol=1e-12)
    np.testing.assert_allclose(end.vel_m_s, 0.0, atol=1e-12)
    assert m.trajectory.segments[-1].kind == "hold"
    np.testing.assert_allclose(m.trajectory.sample(0.0).pos_m, [0.0, 1.0, 0.45])  # eq. (28) at t = 0


def test_task5_abrupt_follows_eq28_from_t0_and_warns() -> None:
    m = load_mission(PAPER / "task5-abrupt.yaml")
    w = _w(30.0)
    for t in np.linspace(0, 90, 31):
        np.testing.assert_allclose(
            m.trajectory.sample(t).pos_m,
            [math.sin(2 * w * t), math.cos(w * t), 0.45 + 0.35 * math.sin(2 * w * t)],
            atol=1e-12,
        )
    kinds = {f.kind for f in check_mission(m, limits_for(m)) if f.severity == "warning"}
    assert "velocity_jump" in kinds
