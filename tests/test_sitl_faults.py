"""The fault models of the simulator, one by one, without the network or the ground station:
link faults (loss within binomial margins, latency and order, silence), a snapped cable, a failing
motor, a discrete gust, a snagged bar end, a sagging battery and its PX4 warnings; and the mission
side: the fault events' schema (one-line errors with file and line), ``check``'s note and ``sim``'s
refusal of link faults."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.errors import InputError
from groundstation.mission import check_mission, load_mission
from groundstation.mission.checks import MissionLimits, refuse_link_faults
from groundstation.mission.events import (
    BarSnag,
    BatterySag,
    CableSnap,
    Gust,
    LinkDirection,
    LinkLatency,
    LinkSilence,
    MocapBody,
    MocapDropout,
    MotorFailure,
    PacketLoss,
    is_link_fault,
)
from groundstation.setup import resolve_setup
from groundstation.sim.runner import SimFaults, run_simulation
from sitl import AttitudeSetpoint, World
from sitl.params import WorldParams
from sitl.px4.battery import CHARGE_CRITICAL, CHARGE_EMERGENCY, CHARGE_LOW, CHARGE_OK, Battery
from sitl.px4.interfaces import VehicleConfig
from sitl.px4.link_faults import DOWNLINK, UPLINK, LinkFaults

# -- link faults -----------------------------------------------------------------------------


@pytest.mark.parametrize("percent", [10.0, 30.0, 75.0])
def test_packet_loss_rate_within_binomial_margins(percent: float) -> None:
    faults = LinkFaults(2, seed=3)
    faults.set_loss(0, UPLINK, percent, now_s=0.0, duration_s=None)
    n = 20000
    lost = sum(faults.admit(0, UPLINK, 0.001 * k) is None for k in range(n))
    p = percent / 100.0
    sigma = math.sqrt(n * p * (1.0 - p))
    assert abs(lost - n * p) < 5.0 * sigma, (lost, n * p, sigma)
    # only that vehicle and direction
    assert all(faults.admit(0, DOWNLINK, 1.0) == 1.0 for _ in range(100))
    assert all(faults.admit(1, UPLINK, 1.0) == 1.0 for _ in range(100))
    assert faults.counters[(0, UPLINK)].dropped == lost


def test_packet_loss_window_ends() -> None:
    faults = LinkFaults(2, seed=1)
    faults.set_loss(1, "both", 100.0, now_s=2.0, duration_s=1.5)
    assert faults.admit(1, UPLINK, 1.99) == 1.99
    assert faults.admit(1, UPLINK, 2.0) is None and faults.admit(1, DOWNLINK, 3.49) is None
    assert faults.admit(1, DOWNLINK, 3.5) == 3.5


def test_latency_and_jitter_delay_in_order() -> None:
    faults = LinkFaults(2, seed=5)
    faults.set_latency(0, DOWNLINK, 0.2, 0.05, now_s=1.0, duration_s=None)
    # messages farther apart than the jitter: each delay is latency + uniform(0, jitter)
    offered = [1.0 + 0.1 * k for k in range(2000)]
    due = [faults.admit(0, DOWNLINK, t) for t in offered]
    delays = np.array([d - t for d, t in zip(due, offered, strict=True) if d is not None])
    assert delays.size == len(offered)
    assert delays.min() >= 0.2 - 1e-9 and delays.max() <= 0.25 + 1e-9
    assert 0.220 < delays.mean() < 0.230  # mean latency + jitter / 2 (sigma of the mean 0.3 ms)
    # messages closer than the jitter: never overtaking, so some wait longer than their draw
    dense = [300.0 + 0.001 * k for k in range(500)]
    due_dense = [faults.admit(0, DOWNLINK, t) for t in dense]
    assert all(d is not None for d in due_dense)
    assert all(b >= a for a, b in itertools.pairwise(due_dense))  # type: ignore[operator]
    assert faults.admit(0, UPLINK, 1.5) == 1.5  # the other direction is not delayed


def test_silence_drops_everything_for_its_window_only() -> None:
    faults = LinkFaults(2)
    faults.silence(1, UPLINK, now_s=5.0, duration_s=2.0)
    assert faults.admit(1, UPLINK, 4.99) == 4.99
    assert faults.admit(1, UPLINK, 5.0) is None and faults.admit(1, UPLINK, 6.99) is None
    assert faults.admit(1, UPLINK, 7.0) == 7.0
    assert faults.admit(1, DOWNLINK, 6.0) == 6.0
    assert faults.counters[(1, UPLINK)].silenced == 2


def test_link_faults_refuse_bad_values() -> None:
    faults = LinkFaults(2)
    with pytest.raises(ValueError, match="percent"):
        faults.set_loss(0, UPLINK, 120.0, 0.0, None)
    with pytest.raises(ValueError, match="direction"):
        faults.silence(0, "sideways", 0.0, 1.0)
    with pytest.raises(ValueError, match="vehicle"):
        faults.set_latency(2, UPLINK, 0.1, 0.0, 0.0, None)
    assert not faults.active


# -- physics faults --------------------------------------------------------------------------


def _hovering_world(**kw: float) -> World:
    """Both vehicles held 0.8 m above the bar's ends so the bar hangs in the air, still."""
    world = World(WorldParams(), seed=0)
    half = 0.725
    for i, x in enumerate((-half, half)):  # cables just taut, then up at 0.5 m/s for 2 s
        world.hold_vehicle(i, (x, 0.0, 0.8 + 0.006), (0.0, 0.0, 0.5))
    world.step(2000)
    for i, x in enumerate((-half, half)):
        world.hold_vehicle(i, (x, 0.0, 1.806))
    world.step(3000)
    assert world.crash is None and float(world.snapshot().bar.pos_m[2]) > 0.9
    return world


def test_snapped_cable_tension_zero_for_the_rest_of_the_flight() -> None:
    world = _hovering_world()
    before = world.snapshot().cable_tension_n
    assert before[1] > 0.5  # carries about half the bar
    world.snap_cable(1)
    for _ in range(20):
        world.step(50)
        snap = world.snapshot()
        assert snap.cable_tension_n[1] == 0.0 and not snap.cable_attached[1]
    assert snap.cable_tension_n[0] > 0.5  # the other one still holds the bar


def _free_vehicle_thrust(thrust_loss: float | None, command: float, motor: int = 1) -> tuple[float, float]:
    """Produced thrust [N] of vehicle 0 of a thrust autopilot after 0.5 s at ``command``, and the
    largest tilt [rad] on the way."""
    from sitl.params import AutopilotKind, QuadrotorParams

    qp = QuadrotorParams(autopilot=AutopilotKind.THRUST, max_thrust_n=20.0)
    params = WorldParams(vehicles=(qp, qp))
    world = World(params, seed=0)
    world.set_cable_attached(0, False)
    world.set_cable_attached(1, False)
    world.set_setpoint(0, AttitudeSetpoint(0.0, 0.0, 0.0, thrust=0.5))
    world.step(300)  # airborne
    if thrust_loss is not None:
        world.fail_motor(0, motor, thrust_loss)
    world.set_setpoint(0, AttitudeSetpoint(0.0, 0.0, 0.0, thrust=command))
    tilt = 0.0
    for _ in range(50):
        world.step(10)
        r, p, _ = world.snapshot().vehicles[0].euler_rad
        tilt = max(tilt, math.hypot(float(r), float(p)))
    return world.snapshot().vehicles[0].thrust_n, tilt


@pytest.mark.parametrize("loss", [0.2, 0.5])
def test_motor_loss_reduces_thrust_as_the_mixer_shares_it(loss: float) -> None:
    nominal, tilt0 = _free_vehicle_thrust(None, 0.4)
    failed, tilt = _free_vehicle_thrust(loss, 0.4)
    # after the rate loop trims the torque all four motors give the same thrust: u 4(1-f)/(4-3f)
    assert failed == pytest.approx(nominal * 4 * (1 - loss) / (4 - 3 * loss), rel=1e-3)
    assert failed < nominal * (1 - loss / 4) + 1e-9  # at least the motor's own share is gone
    assert tilt0 < 1e-9 < tilt  # the onset torque tilts the vehicle while the attitude loop fights it


def test_motor_loss_caps_the_reachable_thrust() -> None:
    nominal, _ = _free_vehicle_thrust(None, 1.0)
    failed, _ = _free_vehicle_thrust(0.5, 1.0)
    assert failed == pytest.approx(nominal * (1 - 0.5 / 2), rel=1e-3)  # yaw given up: 1 - f/2


def test_motor_loss_torque_direction_follows_the_motor() -> None:
    from sitl.params import AutopilotKind, QuadrotorParams

    qp = QuadrotorParams(autopilot=AutopilotKind.THRUST)
    signs = {}
    for motor in (1, 2, 3, 4):
        world = World(WorldParams(vehicles=(qp, qp)), seed=0)
        world.set_cable_attached(0, False)
        world.set_setpoint(0, AttitudeSetpoint(0.0, 0.0, 0.0, thrust=0.6))
        world.step(300)
        world.fail_motor(0, motor, 0.5)
        world.step(60)
        r, p, _ = world.snapshot().vehicles[0].euler_rad
        signs[motor] = (np.sign(r), np.sign(p))
    # PX4 quad-X: 1 front right, 2 rear left, 3 front left, 4 rear right (FLU roll right-down +, pitch nose-down +)
    assert signs == {1: (1, 1), 2: (-1, -1), 3: (-1, 1), 4: (1, -1)}


def test_motor_failure_refuses_bad_values() -> None:
    world = World(WorldParams(), seed=0)
    with pytest.raises(ValueError, match="motor"):
        world.fail_motor(0, 5, 0.5)
    with pytest.raises(ValueError, match="thrust_loss"):
        world.fail_motor(0, 1, 0.0)


def test_gust_rises_to_its_peak_and_falls_back() -> None:
    world = World(WorldParams(), seed=0)
    world.set_wind((1.0, 0.0, 0.0))
    world.add_gust((2.0, -1.0, 0.0), 1.0)
    seen = []
    for _ in range(12):
        world.step(100)
        seen.append(tuple(float(x) for x in world.snapshot().wind_m_s))
    peak = max(seen, key=lambda w: w[0])
    assert peak[0] == pytest.approx(3.0, abs=0.05) and peak[1] == pytest.approx(-1.0, abs=0.05)
    assert seen[-1] == pytest.approx((1.0, 0.0, 0.0), abs=1e-9)  # over: the steady wind alone
    world.set_wind((0.5, 0.0, 0.0))
    assert world.gust_offset_m_s() == (0.0, 0.0, 0.0)


def test_snagged_bar_end_is_held_until_the_pull_frees_it() -> None:
    world = _hovering_world()
    end0 = world.snapshot().bar.end_pos_m[0].copy()
    world.snag_bar(0, release_force_n=6.0)
    # vehicle 0 climbs: the tether holds the end down (slack cable), then the pull frees it
    for k in range(1, 200):
        world.hold_vehicle(0, (-0.725, 0.0, 1.806 + 0.002 * k))
        world.step(10)
        if world.snag_released_t_s is not None:
            break
    assert world.snag_released_t_s is not None
    assert world.snag_tension_n is None
    held_end = world.snapshot().bar.end_pos_m[0]
    assert float(held_end[2]) < float(end0[2]) + 0.05  # the end did not follow until it let go
    # without a release force, a duration lets go
    world2 = _hovering_world()
    world2.snag_bar(1, duration_s=0.5)
    world2.step(400)
    assert world2.snag_tension_n is not None and world2.snag_released_t_s is None
    world2.step(200)
    assert world2.snag_tension_n is None and world2.snag_released_t_s == pytest.approx(world2.t_s - 0.1, abs=0.01)


def test_battery_sag_reports_and_warns_as_px4() -> None:
    battery = Battery(VehicleConfig())
    assert battery.charge_state() == CHARGE_OK
    full_v = battery.voltage_v()
    battery.sag(0.12, voltage_drop_v=1.5)
    assert battery.remaining() == pytest.approx(0.12)
    assert battery.voltage_v() < full_v - 1.5
    assert battery.charge_state() == CHARGE_LOW
    assert battery.take_warnings() == [(4, "Low battery level! Return advised")]
    assert battery.take_warnings() == []  # once
    battery.sag(0.04)
    assert battery.charge_state() == CHARGE_EMERGENCY
    assert [s for s, _ in battery.take_warnings()] == [2, 0]  # critical, then emergency
    battery.update(1.0, 0.5)
    assert battery.take_warnings() == []
    assert CHARGE_CRITICAL == 3


def test_battery_sag_costs_thrust() -> None:
    world = World(WorldParams(), seed=0)
    world.set_cable_attached(0, False)
    world.set_setpoint(0, AttitudeSetpoint(0.0, 0.0, 0.0, climb_rate_m_s=0.0))
    world.step(200)
    world.derate_thrust(0, 0.2)
    world.derate_thrust(0, 0.25)  # replaces, does not compound
    q = world._vehicles[0]  # the model constant, no other read-out
    assert q.thrust_gain == pytest.approx(q.params.thrust_scale * q.params.max_thrust_n * 0.75)


# -- the mission side ------------------------------------------------------------------------

HOLD = """\
segments:
  - type: hold
    duration_s: 3
    position_m: [0.0, 0.0, 0.6]
events:
"""


def _mission_with(tmp_path: Path, *events: str) -> Path:
    path = tmp_path / "m.yaml"
    path.write_text(HOLD + "".join(f"  - {e}\n" for e in events), encoding="utf-8")
    return path


def test_every_fault_parses_with_its_defaults(tmp_path: Path) -> None:
    m = load_mission(
        _mission_with(
            tmp_path,
            "{type: packet_loss, t_s: 0.5, vehicle: 0, percent: 30}",
            "{type: link_latency, t_s: 0.5, vehicle: 1, latency_s: 0.2}",
            "{type: link_silence, t_s: 1, vehicle: 1, direction: downlink, duration_s: 2}",
            "{type: mocap_dropout, t_s: 1, body: payload, duration_s: 1.5}",
            "{type: motor_failure, t_s: 1, vehicle: 0, thrust_loss: 0.4}",
            "{type: gust, t_s: 1, velocity_m_s: [2, 0, 0], duration_s: 1}",
            "{type: cable_snap, t_s: 1, cable: 1}",
            "{type: bar_snag, t_s: 0, end: 0, release_force_n: 8}",
            "{type: battery_sag, t_s: 1, vehicle: 1, remaining_percent: 10}",
        )
    )
    by_type = {type(e): e for e in m.events}
    assert by_type[PacketLoss] == PacketLoss(0.5, 0, 30.0, LinkDirection.BOTH, None)
    assert by_type[LinkLatency].jitter_s == 0.0 and by_type[LinkLatency].direction is LinkDirection.BOTH
    assert by_type[LinkSilence].direction is LinkDirection.DOWNLINK
    assert by_type[MocapDropout].body is MocapBody.PAYLOAD
    assert by_type[MotorFailure].motor == 1
    assert by_type[Gust].velocity_m_s == (2.0, 0.0, 0.0)
    assert by_type[CableSnap].cable == 1
    assert by_type[BarSnag].duration_s is None and by_type[BarSnag].stiffness_n_m == 2000.0
    assert by_type[BatterySag].thrust_loss == 0.0 and by_type[BatterySag].voltage_drop_v == 0.0
    assert [is_link_fault(e) for e in m.events].count(True) == 3


@pytest.mark.parametrize(
    ("event", "message"),
    [
        ("{type: packet_loss, t_s: 1, vehicle: 2, percent: 10}", "events[0].vehicle: must be <= 1, got 2"),
        ("{type: packet_loss, t_s: 1, vehicle: 0, percent: 130}", "events[0].percent: must be <= 100"),
        ("{type: link_silence, t_s: 1, vehicle: 0, direction: sideways, duration_s: 1}", "unknown value 'sideways'"),
        ("{type: link_silence, t_s: 1, vehicle: 0, duration_s: 1}", "missing required key 'direction'"),
        ("{type: mocap_dropout, t_s: 1, body: vehicle2, duration_s: 1}", "events[0].body: unknown value 'vehicle2'"),
        ("{type: motor_failure, t_s: 1, vehicle: 0, thrust_loss: 1.5}", "events[0].thrust_loss: must be <= 1"),
        ("{type: motor_failure, t_s: 1, vehicle: 0, motor: 5, thrust_loss: 0.5}", "events[0].motor: must be <= 4"),
        ("{type: gust, t_s: 1, velocity_m_s: [1, 0], duration_s: 1}", "events[0].velocity_m_s"),
        ("{type: cable_snap, t_s: 1, cable: 0.5}", "events[0].cable: expected an integer"),
        ("{type: bar_snag, t_s: 1, end: 0, release_force_n: -1}", "events[0].release_force_n: must be > 0"),
        ("{type: battery_sag, t_s: 1, vehicle: 0, thrust_loss: 0.9}", "events[0].thrust_loss: must be <= 0.5"),
        ("{type: link_latency, t_s: 1, vehicle: 0, latency_s: 9}", "events[0].latency_s: must be <= 5"),
        ("{type: cable_snap, t_s: 9, cable: 0}", "events[0].t_s: cable_snap at t=9 s is after the mission ends"),
    ],
)
def test_bad_fault_values_are_one_line_with_file_and_line(tmp_path: Path, event: str, message: str) -> None:
    path = _mission_with(tmp_path, event)
    with pytest.raises(InputError) as err:
        load_mission(path)
    text = str(err.value)
    assert "\n" not in text and text.startswith(f"{path}:6: "), text
    assert message in text, text


def test_check_notes_link_faults_and_sim_refuses_them(tmp_path: Path) -> None:
    m = load_mission(
        _mission_with(tmp_path, "{type: link_silence, t_s: 1, vehicle: 1, direction: uplink, duration_s: 2}")
    )
    limits = MissionLimits(max_tilt_deg=15.0, bar_length_m=1.45, cable_length_m=0.8)
    findings = check_mission(m, limits)
    notes = [f for f in findings if f.kind == "link_fault"]
    assert len(notes) == 1 and notes[0].severity == "warning" and "groundstation sim" in notes[0].message
    with pytest.raises(InputError) as err:
        refuse_link_faults(m)
    assert str(err.value).startswith(f"{m.source}:6: link_silence: acts on the MAVLink links only"), err.value
    setup = resolve_setup(load_pair_config(DEFAULT_LIVE_CONFIG), load_controller("adaptive"), m)
    with pytest.raises(InputError):
        run_simulation(setup)
    real = check_mission(m, limits, real_flight=True)
    assert any(f.severity == "error" and f.kind == "simulation_only" for f in real)


def test_sim_applies_physical_faults_and_withholds_lost_mocap(tmp_path: Path) -> None:
    m = load_mission(
        _mission_with(
            tmp_path,
            "{type: cable_snap, t_s: 1, cable: 1}",
            "{type: mocap_dropout, t_s: 0.5, body: vehicle1, duration_s: 1}",
        )
    )
    setup = resolve_setup(load_pair_config(DEFAULT_LIVE_CONFIG), load_controller("adaptive"), m)
    result = run_simulation(setup, log_dir=tmp_path / "log")
    assert not result.metrics["crashed"], result.metrics["crash_reason"]
    t = result.series["tension1_n"]
    mt = result.series["mission_t_s"]
    assert np.all(t[mt > 1.01] == 0.0) and np.max(t[(mt > 0.0) & (mt < 1.0)]) > 0.3
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "event: cable 1 snaps" in events and "mocap loses vehicle1" in events
    faults = SimFaults(World(WorldParams(), seed=0))
    faults.drop_mocap("vehicle1", 1.0)
    assert faults.visible(0.5, {"vehicle0": 1, "vehicle1": 2}) == {"vehicle0": 1}
    assert faults.visible(1.0, {"vehicle0": 1, "vehicle1": 2}) == {"vehicle0": 1, "vehicle1": 2}
