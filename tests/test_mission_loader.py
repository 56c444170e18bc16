"""Mission files: what loads, and one-line errors with file and line for what does not."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from groundstation.errors import InputError
from groundstation.mission import (
    AddMass,
    DragPlates,
    Mission,
    ModelError,
    PlateSpec,
    PointMass,
    Scenario,
    SetWind,
    load_mission,
    load_scenario,
)

HOLD = """\
segments:
  - type: hold
    duration_s: 2
    position_m: [0, 0, 1]
"""


def write(tmp_path: Path, text: str | bytes, name: str = "m.yaml") -> Path:
    p = tmp_path / name
    p.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(textwrap.dedent(text))
    return p


def bad(tmp_path: Path, text: str | bytes, line: int | None, *fragments: str, name: str = "m.yaml") -> str:
    """Load ``text``; assert a one-line InputError naming the file and ``line``; return it."""
    p = write(tmp_path, text, name)
    with pytest.raises(InputError) as info:
        load_mission(p)
    msg = str(info.value)
    assert "\n" not in msg
    prefix = f"{p}:{line}: " if line is not None else f"{p}: "
    assert msg.startswith(prefix), msg
    for f in fragments:
        assert f in msg, msg
    return msg


# ------------------------------------------------------------------------------------------- good files


def test_minimal_mission(tmp_path: Path) -> None:
    m = load_mission(write(tmp_path, HOLD, "hover.yaml"))
    assert m.name == "hover"  # file stem when no name
    assert m.duration_s == 2.0
    assert (m.evaluation_start_s, m.evaluation_end_s) == (0.0, 2.0)
    assert m.events == () and m.scenario is None and m.payload is None
    np.testing.assert_allclose(m.trajectory.sample(1.0).pos_m, [0, 0, 1])


def test_full_mission(tmp_path: Path) -> None:
    m = load_mission(
        write(
            tmp_path,
            """\
        name: demo
        description: a demo
        payload: {cable_length_m: 1.15, bar_length_m: 1.2}
        start: {position_m: [0, 0, 0.6], yaw_deg: 90}
        segments:
          - type: goto
            position_m: [1, 0, 0.6]
            duration_s: 4
          - type: lemniscate
            rx_m: 1
            ry_m: 1
            z0_m: 0.6
            period_s: 10
            ramp_in_s: 5
            cycles: 1
            ramp_out_s: 5
            transition_s: 3
            yaw: {mode: tangent, offset_deg: 0}
          - type: hold
            duration_s: 2
            yaw: {mode: ramp, to_deg: 0}
        evaluation: {start_s: 5, end_s: 20}
        events:
          - {type: set_wind, t_s: 8, velocity_m_s: [1, 0, 0]}
          - {type: add_mass, t_s: 6, offset_m: 0.3, mass_kg: 0.1}
        scenario:
          extra_masses: [{offset_m: 0, mass_kg: 0.18}]
          drag_plates: true
          model_error: {a_scale: [0.8, 0.8, 0.8], b_scale: [1.2, 1.2, 1.2]}
          events:
            - {type: drag_plates, t_s: 10, enabled: false}
        """,
        )
    )
    assert m.name == "demo" and m.description == "a demo"
    assert m.payload is not None and m.payload.cable_length_m == 1.15 and m.payload.bar_mass_kg is None
    kinds = [s.kind for s in m.trajectory.segments]
    # lemniscate starts at (1, 0, 0.6) with yaw 90 (tangent +y) -- the goto ends at (1, 0, 0.6) yaw 90: no transition needed
    assert kinds == ["goto", "lemniscate", "hold"]
    assert m.duration_s == pytest.approx(4 + 20 + 2)
    assert [type(e) for e in m.events] == [AddMass, SetWind, DragPlates]  # sorted by time
    assert m.mission_events == (AddMass(6.0, 0.3, 0.1), SetWind(8.0, (1.0, 0.0, 0.0)))
    sc = m.scenario
    assert sc is not None and sc.source == m.source
    assert sc.extra_masses == (PointMass(0.0, 0.18),) and sc.drag_plates == PlateSpec()
    assert sc.model_error == ModelError((0.8, 0.8, 0.8), (1.2, 1.2, 1.2))
    # the last hold turns the bar back to 0 deg the shortest way from wherever the tangent left it
    assert math.remainder(m.trajectory.sample(m.duration_s).yaw_rad, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_transition_is_inserted_when_asked(tmp_path: Path) -> None:
    m = load_mission(
        write(
            tmp_path,
            """\
        segments:
          - type: hold
            duration_s: 1
            position_m: [0, 0, 0.8]
          - type: circle
            z0_m: 0.6
            period_s: 8
            ramp_in_s: 4
            cycles: 1
            transition_s: 3.5
            yaw: {mode: tangent}
        """,
        )
    )
    segs = m.trajectory.segments
    assert [s.kind for s in segs] == ["hold", "goto", "circle"]
    assert segs[1].duration_s == 3.5
    assert m.trajectory.start_times_s[2] == pytest.approx(4.5)
    # the goto ends exactly where the circle starts (position and yaw)
    a, b = segs[1].end_pose, segs[2].start_pose
    assert a.position_m == pytest.approx(b.position_m) and a.yaw_rad == pytest.approx(b.yaw_rad)
    np.testing.assert_allclose(segs[2].start_pose.position_m, [0, 1, 0.6])


def _kicks(m: object) -> list[str]:
    from groundstation.mission.checks import MissionLimits, check_mission

    limits = MissionLimits(max_tilt_deg=15.0, bar_length_m=1.0, cable_length_m=0.8)
    return [f.message for f in check_mission(m, limits) if f.kind in ("velocity_jump", "acceleration_jump")]  # type: ignore[arg-type]


def test_transition_into_a_curve_at_full_speed_joins_its_motion(tmp_path: Path) -> None:
    """A curve that starts (and ends) at full speed, reached by transition_s: the transition
    arrives with the curve's velocity and acceleration, the next one leaves with them (no kick
    for check to warn about), instead of a rest-to-rest move that the curve then jumps out of."""
    m = load_mission(
        write(
            tmp_path,
            """\
        segments:
          - type: hold
            duration_s: 1
            position_m: [0, 0, 0.8]
          - type: circle
            z0_m: 0.6
            period_s: 8
            ramp_in_s: 0
            ramp_out_s: 0
            cycles: 1.25
            transition_s: 4
            yaw: {mode: tangent}
          - type: hold
            duration_s: 1
            position_m: [0.5, 0.5, 0.8]
            transition_s: 4
        """,
        )
    )
    segs = m.trajectory.segments
    assert [s.kind for s in segs] == ["hold", "goto", "circle", "goto", "hold"]
    into, circle, out = segs[1], segs[2], segs[3]
    speed = np.linalg.norm(circle.sample(0.0).vel_m_s)
    assert speed == pytest.approx(2 * math.pi / 8, rel=1e-6)  # the curve starts at full speed
    for a, b in (
        (into.sample(into.duration_s), circle.sample(0.0)),
        (circle.sample(circle.duration_s), out.sample(0.0)),
    ):
        np.testing.assert_allclose(a.vel_m_s, b.vel_m_s, atol=1e-9)
        np.testing.assert_allclose(a.acc_m_s2, b.acc_m_s2, atol=1e-9)
        assert a.yaw_rate_rad_s == pytest.approx(b.yaw_rate_rad_s, abs=1e-9)
    assert _kicks(m) == []


def _circle_stopping_at_full_speed_then(
    tmp_path: Path, goto: str, *, start_yaw_deg: float = 0.0, yaw: str = ""
) -> Mission:
    """A mission: a circle about the origin that ends at full speed (no ramp out), then ``goto``
    (its YAML lines); ``yaw``: the circle's yaw line, if any."""
    circle_yaw = f"\n    yaw: {yaw}" if yaw else ""
    text = f"""\
start: {{position_m: [0, 1, 0.6], yaw_deg: {start_yaw_deg!r}}}
segments:
  - type: circle
    z0_m: 0.6
    period_s: 8
    ramp_in_s: 3
    ramp_out_s: 0
    cycles: 1{circle_yaw}
  - type: goto
{textwrap.indent(textwrap.dedent(goto), "    ")}"""
    return load_mission(write(tmp_path, text))


def test_goto_after_a_curve_at_full_speed_starts_from_its_motion(tmp_path: Path) -> None:
    m = _circle_stopping_at_full_speed_then(tmp_path, "position_m: [0, 0, 1.0]\nduration_s: 5\n")
    circle, goto = m.trajectory.segments
    a, b = circle.sample(circle.duration_s), goto.sample(0.0)
    assert np.linalg.norm(a.vel_m_s) > 0.5
    np.testing.assert_allclose(b.vel_m_s, a.vel_m_s, atol=1e-9)
    np.testing.assert_allclose(goto.sample(5.0).pos_m, [0, 0, 1.0], atol=1e-12)
    np.testing.assert_allclose(goto.sample(5.0).vel_m_s, 0.0, atol=1e-12)
    assert goto.duration_s == 5.0 and _kicks(m) == []


def test_goto_with_a_radial_yaw_after_a_curve_keeps_its_profile(tmp_path: Path) -> None:
    radial = "{mode: radial, centre_m: [3, 0]}"
    m = _circle_stopping_at_full_speed_then(
        tmp_path,
        f"position_m: [1.5, 0, 1.0]\nduration_s: 5\nyaw: {radial}\n",
        start_yaw_deg=161.56505117707798,  # radial about (3, 0) at the start (0, 1)
        yaw=radial,
    )
    circle, goto = m.trajectory.segments
    a, b = circle.sample(circle.duration_s), goto.sample(0.0)
    np.testing.assert_allclose(b.vel_m_s, a.vel_m_s, atol=1e-9)
    for t in (1.0, 2.5, 4.0):  # the yaw still points away from the centre (radial)
        r = goto.sample(t)
        want = math.atan2(r.pos_m[1] - 0.0, r.pos_m[0] - 3.0)
        assert math.cos(r.yaw_rad - want) == pytest.approx(1.0, abs=1e-9)
    assert _kicks(m) == []


def test_yaw_constant_equal_modulo_360_is_continuous(tmp_path: Path) -> None:
    m = load_mission(
        write(
            tmp_path,
            """\
        segments:
          - type: hold
            duration_s: 1
            position_m: [0, 0, 1]
            yaw: {mode: ramp, by_deg: 450}
          - type: hold
            duration_s: 1
            yaw: {mode: constant, value_deg: 90}
        """,
        )
    )
    assert m.trajectory.sample(2.0).yaw_rad == pytest.approx(math.radians(450))


def test_scenario_file_relative_to_mission(tmp_path: Path) -> None:
    write(
        tmp_path,
        """\
        # comment
        model_error:
          a_scale: [0.8, 0.9, 1.0]
        events:
          - {type: add_mass, t_s: 1.5, offset_m: -0.7, mass_kg: 0.24}
        """,
        "scenarios/s.yaml",
    )
    m = load_mission(write(tmp_path, HOLD + "scenario: ../scenarios/s.yaml\n", "missions/m.yaml"))
    assert m.scenario is not None and m.scenario.name == "s"
    assert m.scenario.source is not None and m.scenario.source.endswith("scenarios/s.yaml")
    assert m.scenario.model_error == ModelError((0.8, 0.9, 1.0))
    assert m.events == (AddMass(1.5, -0.7, 0.24),)
    assert m.mission_events == ()


def test_load_scenario_and_with_scenario(tmp_path: Path) -> None:
    m = load_mission(write(tmp_path, HOLD + "events:\n  - {type: set_wind, t_s: 1, velocity_m_s: [0, 1, 0]}\n"))
    s = load_scenario(write(tmp_path, "events:\n  - {type: add_mass, t_s: 0.5, offset_m: 0, mass_kg: 0.1}\n", "s.yaml"))
    assert isinstance(s, Scenario) and s.name == "s"
    m2 = m.with_scenario(s)
    assert m2.events == (AddMass(0.5, 0.0, 0.1), SetWind(1.0, (0.0, 1.0, 0.0)))
    assert m2.with_scenario(None).events == m.events
    late = load_scenario(
        write(tmp_path, "events:\n\n  - {type: add_mass, t_s: 9, offset_m: 0, mass_kg: 0.1}\n", "late.yaml")
    )
    with pytest.raises(
        InputError, match=r"late\.yaml:3: events\[0\]\.t_s: add_mass at t=9 s is after the mission ends \(2 s\)"
    ):
        m.with_scenario(late)


def test_degrees_in_the_file_radians_inside(tmp_path: Path) -> None:
    m = load_mission(
        write(
            tmp_path,
            """\
        start: {position_m: [0, 0, 1], yaw_deg: 30, pitch_deg: 10}
        segments:
          - type: goto
            yaw_deg: 60
            pitch_deg: -10
            duration_s: 2
        """,
        )
    )
    r0, r1 = m.trajectory.sample(0.0), m.trajectory.sample(2.0)
    assert r0.yaw_rad == pytest.approx(math.radians(30)) and r0.pitch_rad == pytest.approx(math.radians(10))
    assert r1.yaw_rad == pytest.approx(math.radians(60)) and r1.pitch_rad == pytest.approx(math.radians(-10))


def test_lissajous_segment(tmp_path: Path) -> None:
    m = load_mission(
        write(
            tmp_path,
            """\
        segments:
          - type: lissajous
            period_s: 12
            cycles: 1
            x: {amplitude_m: 1.0, harmonic: 1, function: cos}
            y: {amplitude_m: 0.5, harmonic: 2, phase_deg: 90}
            z: {centre_m: 1.0}
        """,
        )
    )
    w = 2 * math.pi / 12
    for t in (0.0, 1.0, 7.5):
        np.testing.assert_allclose(
            m.trajectory.sample(t).pos_m, [math.cos(w * t), 0.5 * math.sin(2 * w * t + math.pi / 2), 1.0], atol=1e-12
        )


# ------------------------------------------------------------------------------------------- bad files


def test_typo_key_with_did_you_mean(tmp_path: Path) -> None:
    bad(
        tmp_path,
        """\
        segments:
          - type: lemniscate
            z0_m: 0.55
            perod_s: 16
        """,
        4,
        "segments[0].perod_s: unknown key (did you mean 'period_s'?)",
        "allowed keys:",
        "ramp_in_s",
    )


def test_typo_top_level_key(tmp_path: Path) -> None:
    bad(tmp_path, HOLD + "evaluaton: {start_s: 1}\n", 5, "evaluaton: unknown key (did you mean 'evaluation'?)")


def test_string_for_a_period(tmp_path: Path) -> None:
    bad(
        tmp_path,
        """\
        segments:
          - type: circle
            z0_m: 0.55
            period_s: sixteen
        """,
        4,
        "segments[0].period_s: expected a number, got 'sixteen'",
    )


@pytest.mark.parametrize("key, value", [("period_s", "-5"), ("period_s", "0"), ("ramp_in_s", "-1"), ("cycles", "-2")])
def test_negative_or_zero_curve_numbers(tmp_path: Path, key: str, value: str) -> None:
    text = "segments:\n  - type: circle\n    z0_m: 0.55\n    period_s: 5\n"
    text = text.replace("    period_s: 5\n", "") + f"    {key}: {value}\n"
    if key != "period_s":
        text += "    period_s: 5\n"
    msg = bad(tmp_path, text, 4, f"segments[0].{key}: must be")
    assert value in msg


@pytest.mark.parametrize("value", ["-3", "0"])
def test_negative_or_zero_duration(tmp_path: Path, value: str) -> None:
    bad(
        tmp_path,
        f"segments:\n  - type: hold\n    position_m: [0, 0, 1]\n    duration_s: {value}\n",
        4,
        f"segments[0].duration_s: must be > 0, got {value}",
    )


def test_missing_field(tmp_path: Path) -> None:
    bad(
        tmp_path,
        "name: x\nsegments:\n  - type: circle\n    z0_m: 0.5\n",
        3,
        "segments[0]: missing required key 'period_s'",
    )
    bad(tmp_path, "name: x\n", 1, "missing required key 'segments'")


def test_empty_and_comment_only_files(tmp_path: Path) -> None:
    bad(tmp_path, "", None, "file is empty")
    bad(tmp_path, "# a comment\n", None, "no content")


def test_binary_file(tmp_path: Path) -> None:
    bad(tmp_path, b"\x00\x01\x02binary", 1, "binary file")


def test_non_utf8_file(tmp_path: Path) -> None:
    bad(tmp_path, b"name: caf\xe9\n" + HOLD.encode(), 1, "not UTF-8")


def test_yaml_syntax_error(tmp_path: Path) -> None:
    bad(tmp_path, "segments:\n  - type: hold\n    position_m: [0, 0, 1\n    duration_s: 2\n", 4, "YAML syntax error")


def test_unknown_segment_type(tmp_path: Path) -> None:
    bad(
        tmp_path,
        "segments:\n  - type: hold\n    duration_s: 1\n    position_m: [0,0,1]\n  - type: circel\n    z0_m: 1\n",
        5,
        "segments[1].type: unknown type 'circel' (did you mean 'circle'?)",
        "'lemniscate28'",
    )


def test_missing_segment_type(tmp_path: Path) -> None:
    bad(tmp_path, "segments:\n  - duration_s: 1\n", 2, "segments[0]: missing key 'type'")


def test_wrong_enum(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "    yaw: {mode: tangnet}\n",
        5,
        "segments[0].yaw.mode: unknown value 'tangnet' (did you mean 'tangent'?); allowed: 'constant', 'ramp', 'tangent', 'radial'",
    )


def test_wrong_fixed_length(tmp_path: Path) -> None:
    bad(
        tmp_path,
        "segments:\n  - type: hold\n    duration_s: 1\n    position_m: [0, 1]\n",
        4,
        "segments[0].position_m: expected a list of exactly 3 values, got 2",
    )


def test_events_after_the_mission_ends(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "events:\n  - {type: add_mass, t_s: 1, offset_m: 0, mass_kg: 0.1}\n  - type: add_mass\n"
        "    offset_m: 0\n    mass_kg: 0.1\n    t_s: 2.5\n",
        10,
        "events[1].t_s: add_mass at t=2.5 s is after the mission ends (2 s)",
    )


def test_events_in_a_scenario_file_after_the_end(tmp_path: Path) -> None:
    write(tmp_path, "events:\n  - {type: set_wind, t_s: 30, velocity_m_s: [1, 0, 0]}\n", "sc.yaml")
    p = write(tmp_path, HOLD + "scenario: sc.yaml\n")
    with pytest.raises(InputError, match=r"sc\.yaml:2: events\[0\]\.t_s: set_wind at t=30 s is after the mission ends"):
        load_mission(p)


def test_negative_event_time(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "events:\n  - {type: add_mass, t_s: -1, offset_m: 0, mass_kg: 0.1}\n",
        6,
        "events[0].t_s: must be >= 0",
    )


def test_bad_event_values(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "events:\n  - {type: add_mass, t_s: 1, offset_m: 0, mass_kg: -0.1}\n",
        6,
        "events[0].mass_kg: must be > 0",
    )
    bad(
        tmp_path,
        HOLD + "events:\n  - {type: add_mas, t_s: 1}\n",
        6,
        "events[0].type: unknown type 'add_mas' (did you mean 'add_mass'?)",
    )


def test_evaluation_window_outside_the_mission(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "evaluation:\n  start_s: 5\n",
        6,
        "evaluation.start_s: 5 s is not inside the mission (0 to 2 s)",
    )
    bad(
        tmp_path,
        HOLD + "evaluation:\n  start_s: 0.5\n  end_s: 3\n",
        7,
        "evaluation.end_s: 3 s is after the mission ends (2 s)",
    )
    bad(tmp_path, HOLD + "evaluation:\n  start_s: 1.5\n  end_s: 1\n", 7, "evaluation.end_s: must be after start_s")
    bad(tmp_path, HOLD + "evaluation:\n  start_s: -1\n", 6, "evaluation.start_s: must be >= 0")


def test_curve_not_starting_at_previous_end(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "  - type: circle\n    z0_m: 1\n    period_s: 5\n",
        5,
        "segments[1]: does not start where the previous segment ends",
        "[0.000, 1.000, 1.000]",
        "transition_s",
    )


def test_hold_at_another_position(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "  - type: hold\n    duration_s: 1\n    position_m: [1, 0, 1]\n",
        5,
        "segments[1]: does not start where the previous segment ends",
    )


def test_yaw_jump_is_reported(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "  - type: hold\n    duration_s: 1\n    yaw: {mode: constant, value_deg: 45}\n",
        5,
        "yaw 45.0 vs 0.0 deg",
    )


def test_first_goto_needs_a_start(tmp_path: Path) -> None:
    bad(
        tmp_path,
        "segments:\n  - type: goto\n    position_m: [0, 0, 1]\n",
        2,
        "segments[0]: a goto cannot be the first segment",
        "start:",
    )


def test_tangent_yaw_on_a_hold(tmp_path: Path) -> None:
    bad(tmp_path, HOLD + "    yaw: {mode: tangent}\n", 5, "segments[0].yaw: mode 'tangent' needs a periodic curve")


def test_mode_with_wrong_keys(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "    yaw: {mode: ramp, value_deg: 4}\n",
        5,
        "segments[0].yaw.value_deg: not used by mode 'ramp'",
    )
    bad(tmp_path, HOLD + "    yaw: {mode: ramp}\n", 5, "needs exactly one of to_deg")


def test_goto_both_duration_and_limits(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "  - type: goto\n    position_m: [1, 0, 1]\n    duration_s: 3\n    max_speed_m_s: 1\n",
        8,
        "segments[1].max_speed_m_s: give either duration_s or max_* limits",
    )


def test_waypoint_leg_with_nothing_to_do(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "  - type: waypoints\n    points:\n      - {position_m: [1, 0, 1]}\n      - {position_m: [1, 0, 1]}\n",
        8,
        "segments[1].points[1]: nothing moves on this leg",
    )


def test_missing_scenario_file(tmp_path: Path) -> None:
    bad(tmp_path, HOLD + "scenario: ../nowhere.yaml\n", 5, "scenario: file not found: ../nowhere.yaml")


def test_bad_scenario_file_names_that_file(tmp_path: Path) -> None:
    sc = write(tmp_path, "model_eror: {}\n", "sc.yaml")
    p = write(tmp_path, HOLD + "scenario: sc.yaml\n")
    with pytest.raises(InputError) as info:
        load_mission(p)
    assert str(info.value).startswith(f"{sc}:1: model_eror: unknown key (did you mean 'model_error'?)")


def test_bad_payload_override(tmp_path: Path) -> None:
    bad(tmp_path, HOLD + "payload:\n  cable_length_m: -0.8\n", 6, "payload.cable_length_m: must be > 0")


def test_bad_model_error(tmp_path: Path) -> None:
    bad(
        tmp_path,
        HOLD + "scenario:\n  model_error:\n    a_scale: [0.8, 0, 1]\n",
        7,
        "scenario.model_error.a_scale[1]: must be > 0",
    )


def test_the_example_in_the_docs_loads(tmp_path: Path) -> None:
    doc = (Path(__file__).resolve().parents[1] / "docs" / "missions.md").read_text()
    block = doc.split("## A complete example", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0]
    m = load_mission(write(tmp_path, block, "demo.yaml"))
    assert m.name == "demo" and [s.kind for s in m.trajectory.segments] == ["hold", "lemniscate", "goto", "hold"]
    assert m.evaluation_start_s == 11.0 and len(m.events) == 1


# ------------------------------------------------------------------------------------------- hostile files


def refused(path: Path, load: Callable[[Path], object], *fragments: str) -> str:
    """``load(path)`` raises one line ``path[:line]: ...`` containing ``fragments``."""
    with pytest.raises(InputError) as info:
        load(path)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{path}:"), msg
    for f in fragments:
        assert f in msg, msg
    return msg


def test_huge_file_is_refused_before_parsing(tmp_path: Path) -> None:
    p = write(tmp_path, HOLD + "description: " + "x" * 1_200_000 + "\n")
    refused(p, load_mission, "too large")
    s = write(tmp_path, "# padding\n" * 150_000 + "events: []\n", "s.yaml")
    refused(s, load_scenario, "too large")


def test_deep_nesting_is_refused(tmp_path: Path) -> None:
    p = write(tmp_path, HOLD + "description: " + "[" * 60 + "]" * 60 + "\n")
    refused(p, load_mission, "nested")
    block = "".join("  " * i + f"k{i}:\n" for i in range(60)) + "  " * 60 + "v: 1\n"
    refused(write(tmp_path, HOLD + "scenario:\n" + textwrap.indent(block, "  "), "b.yaml"), load_mission, "nested")


def test_very_deep_nesting_is_refused_with_one_line(tmp_path: Path) -> None:
    refused(write(tmp_path, HOLD + "description: " + "[" * 5000 + "]" * 5000 + "\n"), load_mission, "nested")


@pytest.mark.parametrize(
    "text",
    [
        "name: !!python/object/apply:os.system ['true']\n" + HOLD,
        HOLD.replace("  - type: hold", "  - !!python/object:groundstation.mission.Mission\n    type: hold"),
        HOLD.replace("duration_s: 2", "duration_s: !seconds 2"),
        "description: !!binary aGk=\n" + HOLD,
        "!mission\n" + HOLD,
        HOLD + "events: !!set {a, b}\n",
    ],
    ids=["python-apply", "python-object", "local-tag", "binary", "root-tag", "set"],
)
def test_yaml_tags_are_refused(tmp_path: Path, text: str) -> None:
    refused(write(tmp_path, text), load_mission, "tag")


def test_yaml_tag_in_a_scenario_file_names_that_file(tmp_path: Path) -> None:
    sc = write(tmp_path, "wind: !!python/object:sitl.World {}\n", "sc.yaml")
    refused(sc, load_scenario, "tag")
    with pytest.raises(InputError) as info:
        load_mission(write(tmp_path, HOLD + "scenario: sc.yaml\n"))
    assert str(info.value).startswith(f"{sc}:1: ") and "tag" in str(info.value)


def test_explicit_core_tag_on_a_bad_value(tmp_path: Path) -> None:
    refused(write(tmp_path, HOLD.replace("duration_s: 2", "duration_s: !!int abc")), load_mission)


def test_alias_bomb_is_refused(tmp_path: Path) -> None:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 7)]
    refused(write(tmp_path, "\n".join(lines) + "\n" + HOLD), load_mission, "aliases")
