"""The pair's failsafe state machine (groundstation/runtime/failsafe.py), without a vehicle:
every fault class to its action, escalation on timeout, resume only by the operator and only
once the cause has cleared, and the ``failsafe:`` section of the pair config."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import pytest

from groundstation import resources
from groundstation.config import FailsafeConfig, load_pair_config
from groundstation.errors import InputError
from groundstation.mission.checks import RoomLimits
from groundstation.runtime.failsafe import (
    Action,
    FailsafeMonitor,
    FaultClass,
    Observation,
    VehicleFacts,
    tilt_from_quat,
)

PERIOD = 0.01
BAR = 1.45
CFG = FailsafeConfig()
LIMITS = RoomLimits()


def _vehicle(name: str, x: float, **kw: Any) -> VehicleFacts:
    base: dict[str, Any] = dict(
        heartbeat_age_s=0.2,
        mode="OFFBOARD",
        armed=True,
        pos_m=(x, 0.0, 1.5),
        vel_m_s=(0.0, 0.0, 0.0),
        tilt_rad=math.radians(3.0),
        battery_pct=80.0,
        max_tilt_rad=math.radians(35.0),
    )
    base.update(kw)
    return VehicleFacts(name, **base)


def _obs(t: float, v1: dict[str, Any] | None = None, **kw: Any) -> Observation:
    base: dict[str, Any] = dict(
        state_age_s=0.01,
        state_source="motion capture",
        measurement_age_s=0.005,
        payload_age_s=0.01,
        cycle_time_s=0.001,
        since_send_s=0.01,
        loop_gap_s=0.01,
        formation=True,
        bar_length_m=BAR,
    )
    base.update(kw)
    return Observation(t, (_vehicle("uav1", -BAR / 2), _vehicle("uav2", BAR / 2, **(v1 or {}))), **base)


def _monitor(config: FailsafeConfig = CFG, **kw: Any) -> FailsafeMonitor:
    return FailsafeMonitor(config, period_s=PERIOD, limits=LIMITS, **kw)


def _action(m: FailsafeMonitor) -> Action:
    """The action in force (read through a call: it changes between the asserts)."""
    return m.action


def test_a_healthy_pair_raises_nothing() -> None:
    m = _monitor()
    for k in range(100):
        assert m.observe(_obs(k * PERIOD)) == []
    assert m.action is Action.NONE and m.describe() == ""


CASES = [
    # (fault class, vehicle-1 facts, observation facts, expected action, words in the cause)
    (FaultClass.LINK, {"heartbeat_age_s": 3.0}, {}, Action.AUTO_LAND, "uav2: link lost"),
    (FaultClass.LINK, {"heartbeat_age_s": math.inf}, {}, Action.AUTO_LAND, "no heartbeat"),
    (FaultClass.MODE, {"mode": "AUTO.LOITER"}, {}, Action.AUTO_LAND, "left OFFBOARD (now AUTO.LOITER)"),
    (FaultClass.DISARMED, {"armed": False}, {}, Action.AUTO_LAND, "uav2: disarmed in flight"),
    (FaultClass.STATE, {}, {"state_age_s": 0.6}, Action.AUTO_LAND, "motion capture: no fresh measurement"),
    (FaultClass.AGE, {}, {"measurement_age_s": 0.025}, Action.WARN, "25.0 ms old"),
    (FaultClass.AGE, {}, {"measurement_age_s": 0.2}, Action.HOLD, "200.0 ms old"),
    (FaultClass.PAYLOAD, {}, {"payload_age_s": 0.7}, Action.WARN, "payload not measured"),
    (FaultClass.FORMATION, {"pos_m": (BAR / 2 + 0.5, 0.0, 1.5)}, {}, Action.HOLD, "1.95 m apart for a 1.45 m bar"),
    (FaultClass.FORMATION, {"pos_m": (BAR / 2 + 1.0, 0.0, 1.5)}, {}, Action.LAND, "2.45 m apart"),
    (FaultClass.FORMATION, {"pos_m": (-BAR / 2 + 0.1, 0.0, 1.5)}, {}, Action.LAND, "0.10 m apart"),
    (FaultClass.TILT, {"tilt_rad": math.radians(55.0)}, {}, Action.LAND, "uav2: tilted 55 deg"),
    (FaultClass.SPEED, {"vel_m_s": (3.5, 0.0, 0.0)}, {}, Action.HOLD, "uav2: 3.50 m/s"),
    (FaultClass.GEOFENCE, {"pos_m": (BAR / 2, 0.0, 3.5)}, {}, Action.LAND, "outside the room"),
    (FaultClass.BATTERY, {"battery_pct": 25.0}, {}, Action.WARN, "uav2: battery 25 % remaining"),
    (FaultClass.BATTERY, {"battery_pct": 15.0}, {}, Action.LAND, "uav2: battery 15 % remaining"),
    (FaultClass.OVERRUN, {}, {"cycle_time_s": 0.015}, Action.WARN, "cycle took 15.0 ms"),
    (FaultClass.STALL, {}, {"loop_gap_s": 0.4}, Action.AUTO_LAND, "loop stalled for 0.40 s; streaming stopped"),
    (FaultClass.STALL, {}, {"since_send_s": 0.4}, Action.AUTO_LAND, "setpoint rate too low"),
]


@pytest.mark.parametrize("fault, v1, facts, action, words", CASES, ids=[f"{c[0].value}-{c[3].value}" for c in CASES])
def test_every_fault_class_leads_to_its_action(
    fault: FaultClass, v1: dict[str, Any], facts: dict[str, Any], action: Action, words: str
) -> None:
    m = _monitor()
    m.observe(_obs(0.0))
    events = m.observe(_obs(0.01, v1, **facts))
    assert [e.fault for e in events] == [fault], events
    ev = events[0]
    assert ev.action is action and words in ev.cause, ev
    assert ev.text == f"failsafe: {fault.value}: {ev.cause} -> {action.value}"
    assert m.action is (Action.NONE if action is Action.WARN else action)


def test_overrunning_cycles_hold_only_when_they_repeat() -> None:
    m = _monitor()
    slow = 6 * PERIOD  # beyond cycle_failsafe_periods (5)
    actions = [e.action for k in range(3) for e in m.observe(_obs(k * PERIOD, cycle_time_s=slow))]
    assert actions == [Action.WARN, Action.HOLD], actions  # one warning (rate-limited), then the hold
    # one slow cycle, then a normal one: the count starts again
    m2 = _monitor()
    for k in range(10):
        m2.observe(_obs(k * PERIOD, cycle_time_s=slow if k % 2 == 0 else 0.001))
    assert m2.action is Action.NONE


def test_timing_is_not_judged_on_a_lockstep_simulators_clock() -> None:
    m = _monitor(timing=False)
    events = m.observe(_obs(0.0, measurement_age_s=1.0, cycle_time_s=1.0, loop_gap_s=1.0, since_send_s=1.0))
    assert events == [] and m.action is Action.NONE


def test_the_formation_is_not_judged_once_landed() -> None:
    m = _monitor()
    assert m.observe(_obs(0.0, {"pos_m": (3.0, 0.0, 0.0)}, formation=False)) == []


def test_a_payload_hanging_away_from_both_cables_lands_the_pair() -> None:
    """eq. (2): with taut cables the payload hangs below the vehicles' midpoint at the cable length;
    a snapped cable moves it far from there."""
    m = _monitor()
    held = (0.0, 0.0, 1.5 - 1.0)
    assert m.observe(_obs(0.0, payload_pos_m=held, cables_taut=True, cable_length_m=1.0)) == []
    swung = (0.25, 0.0, 0.5 + 0.03)  # a 15 deg swing: not a fault
    caught = (0.6, 0.0, 0.5 + 0.1)  # held back sideways: the formation check's business
    assert _monitor().observe(_obs(0.05, payload_pos_m=caught, cables_taut=True, cable_length_m=1.0)) == []
    assert m.observe(_obs(0.1, payload_pos_m=swung, cables_taut=True, cable_length_m=1.0)) == []
    propped = (0.0, 0.0, 0.5 - 0.3)  # one end on the floor: straight below, but lower
    events = m.observe(_obs(0.15, payload_pos_m=propped, cables_taut=True, cable_length_m=1.0))
    assert [(e.fault, e.action) for e in events] == [(FaultClass.HANG, Action.LAND)]
    m = _monitor()
    fallen = (BAR / 2, 0.0, 1.5 - 1.0 - BAR / 2)  # hanging from one cable
    assert m.observe(_obs(0.2, payload_pos_m=fallen, cables_taut=False, cable_length_m=1.0)) == []  # slack: not judged
    events = m.observe(_obs(0.3, payload_pos_m=fallen, cables_taut=True, cable_length_m=1.0))
    assert [(e.fault, e.action) for e in events] == [(FaultClass.HANG, Action.LAND)]


def test_a_worse_fault_overrides_a_milder_one_never_the_other_way() -> None:
    m = _monitor()
    far = {"pos_m": (BAR / 2 + 0.5, 0.0, 1.5)}
    assert [e.action for e in m.observe(_obs(0.0, far))] == [Action.HOLD]
    assert [e.action for e in m.observe(_obs(0.1, {**far, "battery_pct": 10.0}))] == [Action.LAND]
    assert m.observe(_obs(0.2, far)) == []  # the hold-level fault does not lower the landing
    assert m.action is Action.LAND
    events = m.observe(_obs(0.3, {"mode": "POSCTL"}))
    assert [(e.fault, e.action) for e in events] == [(FaultClass.MODE, Action.AUTO_LAND)]
    assert m.observe(_obs(0.4)) == [] and _action(m) is Action.AUTO_LAND  # cleared: still landing
    # two faults at once: the worse one is in force
    m2 = _monitor()
    m2.observe(_obs(0.0, {**far, "heartbeat_age_s": 5.0}))
    assert m2.action is Action.AUTO_LAND and m2.latched is not None and m2.latched.fault is FaultClass.LINK


def test_a_hold_whose_cause_stays_becomes_a_landing_after_the_timeout() -> None:
    cfg = dataclasses.replace(CFG, hold_timeout_s=2.0)
    m = _monitor(cfg)
    far = {"pos_m": (BAR / 2 + 0.5, 0.0, 1.5)}
    m.observe(_obs(10.0, far))
    assert m.action is Action.HOLD
    assert m.observe(_obs(11.9, far)) == []
    events = m.observe(_obs(12.05, far))
    assert [e.action for e in events] == [Action.LAND]
    assert "still active after 2.1 s" in events[0].text and events[0].fault is FaultClass.FORMATION


def test_a_hold_whose_cause_cleared_stays_a_hold_until_the_operator() -> None:
    cfg = dataclasses.replace(CFG, hold_timeout_s=2.0)
    m = _monitor(cfg)
    m.observe(_obs(0.0, {"vel_m_s": (3.5, 0.0, 0.0)}))
    for k in range(1, 100):
        assert m.observe(_obs(0.1 * k)) == []
    assert m.action is Action.HOLD  # 10 s later: still holding, no landing (the cause cleared)
    assert "r resumes" in m.describe()


def test_a_coordinated_landing_not_down_in_time_becomes_auto_land() -> None:
    m = _monitor(landing_timeout_s=5.0)
    m.observe(_obs(0.0, {"battery_pct": 10.0}))
    assert m.action is Action.LAND
    assert m.observe(_obs(4.9, {"battery_pct": 10.0})) == []
    events = m.observe(_obs(5.1, {"battery_pct": 10.0}))
    assert [e.action for e in events] == [Action.AUTO_LAND]
    assert "not down after 5.1 s" in events[0].cause


def test_resume_only_by_the_operator_only_from_hold_only_when_cleared() -> None:
    m = _monitor()
    ok, ev = m.recover(0.0)
    assert not ok and ev.text == "failsafe: resume refused: not holding"
    far = {"pos_m": (BAR / 2 + 0.5, 0.0, 1.5)}
    m.observe(_obs(1.0, far))
    ok, ev = m.recover(1.1)
    assert not ok and "formation" in ev.text and "still active" in ev.text and m.action is Action.HOLD
    assert "holding until cleared" in m.describe()
    m.observe(_obs(2.0))  # the cause cleared ...
    assert m.action is Action.HOLD  # ... nothing resumes by itself
    ok, ev = m.recover(2.1)
    assert ok and ev.text.startswith("failsafe: resume by operator") and _action(m) is Action.NONE
    # from a landing there is no resume
    m.observe(_obs(3.0, {"battery_pct": 10.0}))
    m.observe(_obs(3.1))
    ok, ev = m.recover(3.2)
    assert not ok and "land cannot be resumed" in ev.text and _action(m) is Action.LAND


def test_warnings_are_logged_at_most_every_warn_repeat_s() -> None:
    m = _monitor(dataclasses.replace(CFG, warn_repeat_s=1.0))
    low = {"battery_pct": 25.0}
    counts = [len(m.observe(_obs(0.1 * k, low))) for k in range(25)]
    assert sum(counts) == 3, counts  # at 0.0, 1.0 and 2.0 s
    assert m.action is Action.NONE


def test_one_off_reports_for_nan_and_exceptions() -> None:
    m = _monitor()
    events = m.report(FaultClass.NAN, Action.AUTO_LAND, "control: vehicles[1].pos_m is not finite", 1.0)
    assert events[0].text == "failsafe: nan: control: vehicles[1].pos_m is not finite -> auto_land"
    assert m.action is Action.AUTO_LAND


def test_tilt_from_quaternion() -> None:
    assert tilt_from_quat((1.0, 0.0, 0.0, 0.0)) == pytest.approx(0.0)
    half = math.radians(40.0) / 2
    assert tilt_from_quat((math.cos(half), math.sin(half), 0.0, 0.0)) == pytest.approx(math.radians(40.0))
    assert tilt_from_quat((math.cos(1.0), 0.0, 0.0, math.sin(1.0))) == pytest.approx(0.0, abs=1e-9)  # yaw only
    assert tilt_from_quat(None) is None


def test_the_shipped_configs_have_failsafe_defaults() -> None:
    for name in ("px4-pair", "bebop2-pair", "x500-pair", "px4-250-pair"):
        cfg = load_pair_config(name).failsafe
        assert cfg.battery_land_pct < cfg.battery_warn_pct and cfg.stall_timeout_s < 1.0, name


def test_a_failsafe_section_is_read_and_checked(tmp_path: Path) -> None:
    base = resources.config_file("px4-pair")
    text = base.read_text(encoding="utf-8")
    good = tmp_path / "good.yaml"
    good.write_text(text + "\nfailsafe:\n  hold_timeout_s: 4.0\n  battery_land_pct: 25\n", encoding="utf-8")
    cfg = load_pair_config(good).failsafe
    assert cfg.hold_timeout_s == 4.0 and cfg.battery_land_pct == 25.0 and cfg.link_timeout_s == CFG.link_timeout_s
    bad = tmp_path / "bad.yaml"
    bad.write_text(text + "\nfailsafe:\n  hold_timout_s: 4.0\n", encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_pair_config(bad)
    message = str(info.value)
    assert "hold_timout_s" in message and "bad.yaml" in message and "\n" not in message.strip(), message
    worse = tmp_path / "worse.yaml"
    worse.write_text(text + "\nfailsafe:\n  battery_land_pct: 40\n", encoding="utf-8")
    with pytest.raises(InputError, match="battery_land_pct"):
        load_pair_config(worse)
