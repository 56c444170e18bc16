"""Pre-flight checks: the floor, the ceiling, the room, tilt, speed, and simulation-only items."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from groundstation.config import load_controller, load_pair_config
from groundstation.mission import (
    MissionLimits,
    check_mission,
    load_mission,
    max_acceleration,
    simulation_only_items,
    trajectory_stats,
)
from groundstation.mission.loader import Mission
from groundstation.setup import resolve_setup

ROOT = Path(__file__).resolve().parents[1]
GEOMETRY = {"max_tilt_deg": 15.0, "bar_length_m": 1.45, "cable_length_m": 0.8}
"""The paper's pair: what the flight setup resolves for the shipped configs."""


def limits(**overrides: float) -> MissionLimits:
    """Default room limits with the paper's geometry (``overrides`` replace any of them)."""
    return MissionLimits(**{**GEOMETRY, **overrides})  # type: ignore[arg-type]  # all floats or tuples


def mission(tmp_path: Path, text: str, name: str = "m.yaml") -> Mission:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return load_mission(p)


def kinds(findings, severity: str = "error") -> set[str]:  # type: ignore[no-untyped-def]  # parametrized test
    return {f.kind for f in findings if f.severity == severity}


SAFE = """\
segments:
  - type: hold
    duration_s: 2
    position_m: [0, 0, 0.6]
  - type: goto
    position_m: [0.5, 0.0, 0.7]
    duration_s: 5
"""


def test_a_gentle_mission_passes(tmp_path: Path) -> None:
    assert check_mission(mission(tmp_path, SAFE), limits()) == []


def test_payload_driven_into_the_floor(tmp_path: Path) -> None:
    m = mission(tmp_path, SAFE + "  - type: goto\n    position_m: [0.5, 0.0, -0.1]\n    duration_s: 4\n")
    findings = check_mission(m, limits())
    floor = [f for f in findings if f.kind == "floor"]
    assert len(floor) == 1 and floor[0].severity == "error"
    assert "below the floor" in floor[0].message
    assert floor[0].t_s == pytest.approx(m.duration_s, abs=0.03)
    assert findings[0].severity == "error"  # errors first


def test_pitched_bar_end_touches_the_floor(tmp_path: Path) -> None:
    # centre at 0.4 m is fine level, but at 40 deg pitch the low end is 0.4 - 0.725 sin 40 = -0.07 m
    m = mission(
        tmp_path,
        """\
        segments:
          - type: hold
            duration_s: 4
            position_m: [0, 0, 0.4]
            pitch: {mode: ramp, to_deg: 40}
        """,
    )
    assert "floor" in kinds(check_mission(m, limits()))
    assert "floor" not in kinds(check_mission(m, limits(bar_length_m=0.5)))


def test_ceiling_uses_cable_length_and_pitch(tmp_path: Path) -> None:
    m = mission(tmp_path, "segments:\n  - type: hold\n    duration_s: 2\n    position_m: [0, 0, 1.6]\n")
    assert "ceiling" not in kinds(check_mission(m, limits()))  # 1.6 + 0.8 = 2.4 < 3 - 0.3
    assert "ceiling" in kinds(check_mission(m, limits(cable_length_m=1.15)))  # 2.75
    m2 = mission(
        tmp_path,
        "payload: {cable_length_m: 1.15}\nsegments:\n  - type: hold\n    duration_s: 2\n    position_m: [0, 0, 1.6]\n",
    )
    setup = resolve_setup(load_pair_config("bebop2-pair"), load_controller("adaptive"), m2)
    assert setup.limits.cable_length_m == 1.15  # the mission's override wins, resolved once
    assert "ceiling" in kinds(check_mission(m2, setup.limits))


def test_room_bounds_include_the_vehicles(tmp_path: Path) -> None:
    # payload at x = 2.1 is inside a +-3 m room, but a vehicle is 0.725 m further: 2.825 > 3 - 0.3
    m = mission(tmp_path, "segments:\n  - type: hold\n    duration_s: 2\n    position_m: [2.1, 0, 1]\n")
    f = [x for x in check_mission(m, limits()) if x.kind == "room"]
    assert f and "x from" in f[0].message
    # turned by 90 deg, the bar lies along y: x is fine
    m = mission(
        tmp_path,
        "segments:\n  - type: hold\n    duration_s: 2\n    position_m: [2.1, 0, 1]\n    yaw: {mode: constant, value_deg: 90}\n",
    )
    assert "room" not in kinds(check_mission(m, limits()))


def test_too_fast_and_too_much_tilt(tmp_path: Path) -> None:
    m = mission(
        tmp_path,
        "segments:\n  - type: circle\n    z0_m: 1\n    period_s: 3\n    ramp_in_s: 3\n    cycles: 1\n    ramp_out_s: 3\n",
    )
    k = kinds(check_mission(m, limits()))
    assert {"acceleration", "tilt", "speed"} <= k  # 4 pi^2 / 9 = 4.4 m/s^2, 2.1 m/s


def test_tilt_warning_when_close_to_the_limit(tmp_path: Path) -> None:
    # task-1-fast-like lemniscate: 1.7 m/s^2 needs ~ 10 deg; warn above 80 % of a 12 deg limit
    m = load_mission(ROOT / "missions" / "paper" / "task1-fast.yaml")
    assert "tilt" in kinds(check_mission(m, limits(max_tilt_deg=12.0)), "warning")
    assert "tilt" not in kinds(check_mission(m, limits()), "warning")


def test_pitch_and_yaw_rate_limits(tmp_path: Path) -> None:
    m = mission(
        tmp_path,
        "segments:\n  - type: hold\n    duration_s: 3\n    position_m: [0, 0, 1.5]\n    pitch: {mode: ramp, to_deg: 65}\n",
    )
    assert "pitch" in kinds(check_mission(m, limits()))
    m = mission(
        tmp_path,
        "segments:\n  - type: hold\n    duration_s: 2\n    position_m: [0, 0, 1]\n    yaw: {mode: ramp, by_deg: 180}\n",
    )
    assert "yaw_rate" in kinds(check_mission(m, limits()))  # peak 2.46 * 90 deg/s


@pytest.mark.parametrize(("by_deg", "warned"), [(360, False), (720, True)])
def test_fast_yaw_warning(tmp_path: Path, by_deg: int, warned: bool) -> None:
    # a spin in place over 30 s: peak 2.46 x the mean rate, 30 / 59 deg/s (warned above 45)
    text = (
        "segments:\n  - type: hold\n    duration_s: 30\n    position_m: [0, 0, 1]\n    yaw: {mode: ramp, by_deg: %d}\n"
    )
    findings = check_mission(mission(tmp_path, text % by_deg), limits())
    assert "yaw_rate" not in kinds(findings)
    assert ("yaw_rate" in kinds(findings, "warning")) is warned
    assert "yaw_rate" not in kinds(
        check_mission(mission(tmp_path, text % 720), limits(yaw_rate_warning_deg_s=60.0)), "warning"
    )


def test_velocity_jump_warnings(tmp_path: Path) -> None:
    m = mission(tmp_path, "segments:\n  - type: circle\n    z0_m: 1\n    period_s: 10\n    cycles: 1\n")
    w = [f for f in check_mission(m, limits()) if f.kind == "velocity_jump"]
    assert len(w) == 2 and all(f.severity == "warning" for f in w)  # start and end


def test_mass_off_the_bar(tmp_path: Path) -> None:
    m = mission(tmp_path, SAFE + "events:\n  - {type: add_mass, t_s: 1, offset_m: 0.9, mass_kg: 0.1}\n")
    f = [x for x in check_mission(m, limits()) if x.kind == "event"]
    assert f and "off the bar" in f[0].message and f[0].t_s == 1.0


def test_simulation_only_items(tmp_path: Path) -> None:
    m = load_mission(ROOT / "missions" / "paper" / "task5.yaml")
    items = simulation_only_items(m)
    assert [i.kind for i in items] == ["event", "event"]
    assert all(i.blocking for i in items)
    assert items[0].line is not None and str(items[0]).startswith(f"{m.source}:{items[0].line}: event: add_mass")
    m2 = load_mission(ROOT / "missions" / "paper" / "task2.yaml")
    kinds2 = sorted(i.kind for i in simulation_only_items(m2))
    assert kinds2 == ["extra_mass", "model_error"]
    assert not any(i.blocking for i in simulation_only_items(m2))
    assert simulation_only_items(mission(tmp_path, SAFE)) == []


def test_real_flight_rejects_events(tmp_path: Path) -> None:
    m = load_mission(ROOT / "missions" / "paper" / "task5.yaml")
    assert "simulation_only" not in kinds(check_mission(m, limits()))
    assert "simulation_only" in kinds(check_mission(m, limits(), real_flight=True))
    m3 = load_mission(ROOT / "missions" / "paper" / "task3.yaml")
    real = check_mission(m3, limits(), real_flight=True)
    assert "simulation_only" not in kinds(real) and "simulation_only" in kinds(real, "warning")


def test_max_acceleration_window_and_stats() -> None:
    m = load_mission(ROOT / "missions" / "paper" / "task1-fast.yaml")
    ramp_only = max_acceleration(m.trajectory, end_s=2.0)
    assert ramp_only < 0.2 < max_acceleration(m.trajectory, start_s=10.0)
    st = trajectory_stats(m.trajectory, 1.45, 0.8)
    assert st.max_payload_horizontal_acc_m_s2[0] == pytest.approx(1.6, abs=0.03)
    assert st.min_bar_bottom_z_m[0] == pytest.approx(0.2, abs=1e-3)  # z0 - rz, bar level
    assert st.max_vehicle_z_m[0] == pytest.approx(0.9 + 0.8, abs=1e-3)


def test_limits_validate() -> None:
    with pytest.raises(ValueError, match="room_x_m"):
        limits(room_x_m=(3.0, -3.0))  # type: ignore[arg-type]  # a tuple on purpose
    with pytest.raises(ValueError, match="max_tilt_deg"):
        limits(max_tilt_deg=95.0)
    with pytest.raises(TypeError, match="bar_length_m"):
        MissionLimits(max_tilt_deg=15.0, cable_length_m=0.8)  # type: ignore[call-arg]  # no default geometry
