"""Per-vehicle local frames, as PX4 gives them, and the one world frame ``fly`` flies in.

* the geodetic conversion (:mod:`groundstation.geodesy`): round trips, known distances, and the
  simulator's own, separately written projection (:mod:`sitl.px4.geodesy`);
* the alignment (:mod:`groundstation.runtime.alignment`): from global origins (GPS_GLOBAL_ORIGIN,
  HOME_POSITION), from the config's offsets, auto's fall-back to a shared frame;
* the pre-flight checks refuse frames that put the vehicles where the bar cannot be;
* the simulator's messages agree: GPS_GLOBAL_ORIGIN + local position = GLOBAL_POSITION_INT;
* two lockstep loopback flights with state from odometry: the simulator's default per-vehicle
  origins (both vehicles report ~0 at start) and one shared frame. UDP ports 31000-31999.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from loopback import Ports, fly_options, lockstep_sitl, run_bounded
from pymavlink.dialects.v20 import common as mavlink

from groundstation.config import (
    DEFAULT_LIVE_CONFIG,
    FrameAlignment,
    FrameOffset,
    FramesConfig,
    load_controller,
    load_pair_config,
)
from groundstation.core.quaternion import quat_from_euler, yaw_from_quat
from groundstation.core.types import VehicleCommand, VehicleState
from groundstation.geodesy import EARTH_RADIUS_M, GeodeticPoint, distance_m, from_enu, to_enu
from groundstation.link.errors import CommandRejected
from groundstation.link.telemetry import global_origin, home_position
from groundstation.log.flightlog import read_timeseries
from groundstation.mission import load_mission
from groundstation.runtime import alignment
from groundstation.runtime.alignment import FrameTransform
from groundstation.runtime.flight import fly
from groundstation.runtime.preflight import preflight_checks
from groundstation.setup import resolve_setup
from sitl.px4 import geodesy as sitl_geodesy
from sitl.px4.backend import PointMassBackend
from sitl.px4.interfaces import VehicleConfig
from sitl.px4.server import SitlOptions, make_backend, vehicle_configs_for
from sitl.px4.testing import GcsCodec, VehicleHarness, acks, of_type

CFG = load_pair_config(DEFAULT_LIVE_CONFIG)
CONTROLLER = load_controller("adaptive")
REF = GeodeticPoint(47.397742, 8.545594, 488.0)  # PX4 SITL's home, the default room reference
BAR_M = CFG.payload.bar_length_m

MISSION = """\
name: short-move
segments:
  - type: hold
    duration_s: 0.5
    position_m: [0.0, 0.0, 0.6]
  - type: goto
    position_m: [0.3, 0.0, 0.6]
    duration_s: 1.5
"""


# ---------------------------------------------------------------------------------------- geodesy
@pytest.mark.parametrize("lat0", [-60.0, 0.0, 47.397742, 78.0])
def test_geodetic_round_trip(lat0: float) -> None:
    ref = GeodeticPoint(lat0, 8.5, 300.0)
    rng = np.random.default_rng(1)
    for e, n, u in rng.uniform(-1000.0, 1000.0, size=(50, 3)):
        p = from_enu(e, n, u, ref)
        np.testing.assert_allclose(to_enu(p, ref), (e, n, u), atol=1e-6)
        q = from_enu(*to_enu(p, ref), ref)
        assert (q.lat_deg, q.lon_deg, q.alt_m) == pytest.approx((p.lat_deg, p.lon_deg, p.alt_m), abs=1e-10)


def test_geodetic_known_offsets() -> None:
    # one degree of latitude and, on the equator, of longitude: R pi / 180 on PX4's sphere
    one_degree = EARTH_RADIUS_M * math.pi / 180.0
    assert one_degree == pytest.approx(111194.93, abs=0.01)
    assert to_enu(GeodeticPoint(1.0, 0.0, 10.0), GeodeticPoint(0.0, 0.0, 0.0)) == pytest.approx(
        (0.0, one_degree, 10.0), abs=1e-6
    )
    assert to_enu(GeodeticPoint(0.0, 1.0, 0.0), GeodeticPoint(0.0, 0.0, 0.0)) == pytest.approx(
        (one_degree, 0.0, 0.0), abs=1e-6
    )
    # the bar's two ends at PX4 SITL's home: 1.45 m east is 1.45 / (R cos lat) rad of longitude
    east = from_enu(BAR_M, 0.0, 0.0, REF)
    d_lon = math.degrees(BAR_M / (EARTH_RADIUS_M * math.cos(math.radians(REF.lat_deg))))
    assert east.lon_deg - REF.lon_deg == pytest.approx(d_lon, rel=1e-9)
    assert east.lat_deg == pytest.approx(REF.lat_deg, abs=1e-9)  # a great circle: 0.2 um south of the parallel
    assert distance_m(REF, east) == pytest.approx(BAR_M, abs=1e-9)


def test_geodesy_agrees_with_the_simulators_own_projection() -> None:
    rng = np.random.default_rng(2)
    for e, n in rng.uniform(-500.0, 500.0, size=(50, 2)):
        lat, lon = sitl_geodesy.reproject(REF.lat_deg, REF.lon_deg, n, e)
        p = from_enu(e, n, 0.0, REF)
        assert (p.lat_deg, p.lon_deg) == pytest.approx((lat, lon), abs=1e-11)


def test_geodetic_point_refuses_nonsense() -> None:
    for args in ((math.nan, 0.0, 0.0), (95.0, 0.0, 0.0), (0.0, math.inf, 0.0)):
        with pytest.raises(ValueError):
            GeodeticPoint(*args)


# ---------------------------------------------------------------------------------------- alignment
def _origin_msg(point: GeodeticPoint) -> Any:
    return mavlink.MAVLink_gps_global_origin_message(
        *sitl_geodesy.to_mavlink(point.lat_deg, point.lon_deg, point.alt_m)
    )


def test_alignment_from_global_origins() -> None:
    # each vehicle's origin 0.725 m west / east of the reference, 5 cm up: as the simulator sends them
    west, east = from_enu(-0.725, 0.0, 0.05, REF), from_enu(0.725, 0.0, 0.05, REF)
    origins = [global_origin(_origin_msg(p)) for p in (west, east)]
    assert all(o is not None for o in origins)
    a = alignment.from_origins([o for o in origins if o is not None], FramesConfig(), ["uav1", "uav2"])
    assert a.method == "global_origin" and a.problem is None
    np.testing.assert_allclose(a.transforms[0].offset_m, (-0.725, 0.0, 0.05), atol=0.01)  # degE7: ~1 cm
    np.testing.assert_allclose(a.transforms[1].offset_m, (0.725, 0.0, 0.05), atol=0.01)
    assert a.transforms[0].yaw_rad == 0.0  # PX4's local frames are north-aligned
    # both report ~(0, 0, 0): in the world frame they stand a bar length apart
    at_origin = VehicleState(1.0, np.zeros(3), np.zeros(3), 0.0, np.array([1.0, 0, 0, 0]))
    s0, s1 = a.apply((at_origin, at_origin))
    assert s0 is not None and s1 is not None
    assert float(np.linalg.norm(s1.pos_m - s0.pos_m)) == pytest.approx(BAR_M, abs=0.01)
    # an origin far from the reference: refused with what to set
    far = alignment.from_origins([from_enu(5000.0, 0.0, 0.0, REF), east], FramesConfig(), ["uav1", "uav2"])
    assert far.problem is not None and "frames.reference_lat_deg" in far.problem and "uav1" in far.problem


def test_home_position_gives_the_same_origin() -> None:
    home = from_enu(0.725 + 0.3, -0.2, 0.1, REF)  # home 0.3 m east, 0.2 m south, 0.1 m up of the origin
    msg = mavlink.MAVLink_home_position_message(
        *sitl_geodesy.to_mavlink(home.lat_deg, home.lon_deg, home.alt_m),
        -0.2,  # local NED: north, east, down
        0.3,
        -0.1,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
    )
    decoded = home_position(msg)
    assert decoded is not None and decoded.local_enu_m == pytest.approx((0.3, -0.2, 0.1))
    np.testing.assert_allclose(to_enu(decoded.origin(), REF), (0.725, 0.0, 0.0), atol=0.01)
    assert global_origin(mavlink.MAVLink_gps_global_origin_message(0, 0, 0)) is None  # PX4's "no origin"


def test_offsets_transform_states_and_commands() -> None:
    cfg = FramesConfig(
        alignment=FrameAlignment.OFFSETS,
        offsets=(FrameOffset((0.0, 1.0, 0.0), 90.0), FrameOffset((0.5, 0.0, 0.0), 0.0)),
    )
    a = alignment.from_offsets(cfg, ["uav1", "uav2"])
    t0 = a.transforms[0]
    q = quat_from_euler(0.0, 0.0, 0.2)
    local = VehicleState(2.0, np.array([1.0, 0.0, 0.3]), np.array([0.5, 0.0, 0.0]), 0.2, q)
    world = t0.apply(local)
    np.testing.assert_allclose(world.pos_m, (0.0, 2.0, 0.3), atol=1e-12)  # x local -> y world, then + offset
    np.testing.assert_allclose(world.vel_m_s, (0.0, 0.5, 0.0), atol=1e-12)
    assert world.yaw_rad == pytest.approx(0.2 + math.pi / 2)
    assert world.quat_wxyz is not None and yaw_from_quat(world.quat_wxyz) == pytest.approx(0.2 + math.pi / 2)
    assert world.t_s == 2.0
    # the commanded heading goes back into the vehicle's frame; roll and pitch stay
    cmd = VehicleCommand(2.0, 0.1, -0.05, math.pi / 2, thrust=0.5)
    back = t0.command_to_vehicle(cmd)
    assert (back.roll_rad, back.pitch_rad, back.yaw_rad, back.thrust) == pytest.approx((0.1, -0.05, 0.0, 0.5))
    assert a.transforms[1].command_to_vehicle(cmd) is cmd
    # velocity not reported (NaN) stays NaN in its own axis without rotation
    partial = VehicleState(0.0, np.zeros(3), np.array([np.nan, np.nan, 0.2]))
    assert FrameTransform((1.0, 0.0, 0.0)).apply(partial).vel_m_s[2] == pytest.approx(0.2)


class _FakeLink:
    """What the alignment reads of a link: its cached messages and MAV_CMD_REQUEST_MESSAGE."""

    def __init__(self, answers: dict[int, Any]) -> None:
        self.answers = answers
        self.cache: dict[str, Any] = {}
        self.requested: list[int] = []

    def latest(self, mtype: str) -> Any:
        return self.cache.get(mtype)

    async def request_message(self, msg_id: int) -> Any:
        self.requested.append(msg_id)
        msg = self.answers.get(msg_id)
        if msg is None:
            raise CommandRejected("denied", command=512, vehicle="fake", result=2, reason=None)
        self.cache[msg.get_type()] = msg
        return SimpleNamespace(result=0)


def test_auto_requests_origins_and_falls_back_to_a_shared_frame() -> None:
    names = ["uav1", "uav2"]
    with_origin = [
        _FakeLink({alignment.GPS_GLOBAL_ORIGIN_ID: _origin_msg(from_enu(x, 0.0, 0.0, REF))}) for x in (-0.725, 0.725)
    ]
    a = asyncio.run(alignment.resolve(FramesConfig(), with_origin, names))
    assert a.method == "global_origin" and with_origin[0].requested == [alignment.GPS_GLOBAL_ORIGIN_ID]
    assert a.transforms[1].offset_m[0] == pytest.approx(0.725, abs=0.01)
    # no GNSS (both requests refused): auto is a shared frame at once, global_origin a refusal
    silent = [_FakeLink({}), _FakeLink({})]
    a = asyncio.run(alignment.resolve(FramesConfig(origin_timeout_s=30.0), silent, names))
    assert a.method == "shared" and a.problem is None and "no vehicle reports" in a.text
    assert silent[0].requested == [alignment.GPS_GLOBAL_ORIGIN_ID, alignment.HOME_POSITION_ID]
    cfg = FramesConfig(alignment=FrameAlignment.GLOBAL_ORIGIN, origin_timeout_s=0.2)
    a = asyncio.run(alignment.resolve(cfg, [with_origin[0], _FakeLink({})], names))
    assert a.problem is not None and "uav2 reported no GPS_GLOBAL_ORIGIN" in a.problem
    a = asyncio.run(alignment.resolve(FramesConfig(), [with_origin[0], _FakeLink({})], names))
    assert a.method == "shared" and "only uav1" in a.text


# ---------------------------------------------------------------------------------------- pre-flight
def _preflight(frames: FramesConfig, local: tuple[np.ndarray, np.ndarray], tmp_path: Path) -> list[Any]:
    """The checks for two vehicles at ``local`` positions in their own frames, aligned by ``frames``."""
    (tmp_path / "m.yaml").write_text(MISSION, encoding="utf-8")
    pair = dataclasses.replace(CFG, frames=frames)
    setup = resolve_setup(pair, CONTROLLER, load_mission(tmp_path / "m.yaml"), simulated=False)
    names = [v.name for v in pair.vehicles]
    a = alignment.from_offsets(frames, names) if frames.alignment is FrameAlignment.OFFSETS else alignment.shared()
    states = a.apply([VehicleState(0.0, p, np.zeros(3)) for p in local])
    source = SimpleNamespace(description="vehicle odometry", age_s=lambda: 0.01, states=lambda: states, alignment=a)
    links = tuple(
        SimpleNamespace(who=n, connected=True, heartbeat_age_s=0.1, autopilot=12, armed=False, landed_state=None)
        for n in names
    )
    return preflight_checks(setup, links, source, real_flight=True)  # type: ignore[arg-type]


def _failed(checks: list[Any]) -> list[str]:
    return [c.text for c in checks if not c.ok]


def test_preflight_refuses_frames_that_put_the_vehicles_together(tmp_path: Path) -> None:
    both_at_zero = (np.zeros(3), np.zeros(3))  # as two PX4 report their own origins
    # shared frame, but per-vehicle origins: 0 m apart
    failed = _failed(_preflight(FramesConfig(alignment=FrameAlignment.SHARED), both_at_zero, tmp_path))
    assert len(failed) == 1 and "vehicles 0.00 m apart for a 1.45 m bar" in failed[0]
    assert "frames.alignment global_origin or offsets" in failed[0]
    # a wrong offset (both at the same place): refused, naming frames.offsets
    wrong = FramesConfig(alignment=FrameAlignment.OFFSETS, offsets=(FrameOffset(), FrameOffset()))
    failed = _failed(_preflight(wrong, both_at_zero, tmp_path))
    assert len(failed) == 1 and "0.00 m apart" in failed[0] and "check frames.offsets" in failed[0]
    # the right offsets: every check passes, and the frames are one of them
    right = FramesConfig(
        alignment=FrameAlignment.OFFSETS,
        offsets=(FrameOffset((-0.725, 0.0, 0.0)), FrameOffset((0.725, 0.0, 0.0))),
    )
    checks = _preflight(right, both_at_zero, tmp_path)
    assert _failed(checks) == [] and any(c.text.startswith("frames: offsets") for c in checks)
    # offsets swapped: the distance is right, the heading is not (180 deg off the bar's start)
    swapped = dataclasses.replace(right, offsets=(right.offsets[1], right.offsets[0]))
    failed = _failed(_preflight(swapped, both_at_zero, tmp_path))
    assert len(failed) == 1 and "180 deg off" in failed[0] and "vehicles swapped?" in failed[0]
    # an alignment that could not be made is a failed check of its own
    lone = SimpleNamespace(alignment=alignment.Alignment("global_origin", (alignment.IDENTITY,) * 2, "", "no fix"))
    assert alignment.source_alignment(lone) is lone.alignment


# ---------------------------------------------------------------------------------------- simulator
def _harness(local_frames: str, **options: Any) -> VehicleHarness:
    opts = SitlOptions(physics="point_mass", local_frames=local_frames, **options)
    backend = make_backend(opts)
    return VehicleHarness(vehicle_configs_for(opts, backend), backend=backend)


def _last(h: VehicleHarness, i: int, mtype: str) -> Any:
    msgs = of_type(h.outputs[i], mtype)
    assert msgs, mtype
    return msgs[-1]


def test_sitl_global_messages_are_consistent() -> None:
    spawn = ((3.0, -2.0, 0.0), (4.45, -2.0, 0.0))
    h = _harness("spawn", start_positions_m=spawn)
    gcs = GcsCodec()
    takeoff = mavlink.MAV_CMD_NAV_TAKEOFF
    for i in range(2):
        assert acks(h.send(gcs.command_long(400, 1, target_system=i + 1), i)) == [0]  # arm
        assert acks(h.send(gcs.command_long(takeoff, target_system=i + 1), i)) == [0]
    h.run(4.0)
    for i in range(2):
        lpos = _last(h, i, "LOCAL_POSITION_NED")
        origin = global_origin(_last(h, i, "GPS_GLOBAL_ORIGIN"))
        gpos = _last(h, i, "GLOBAL_POSITION_INT")
        assert origin is not None and lpos.time_boot_ms == gpos.time_boot_ms
        assert -lpos.z > 2.0  # in the air: the check below covers height too
        # GPS_GLOBAL_ORIGIN + local position = GLOBAL_POSITION_INT (the ground station's projection)
        expected = from_enu(lpos.y, lpos.x, -lpos.z, origin)
        got = GeodeticPoint.from_mavlink(gpos.lat, gpos.lon, gpos.alt)
        np.testing.assert_allclose(to_enu(got, expected), (0.0, 0.0, 0.0), atol=0.02)
        # the origin is the spawn point in the room's frame, and local = truth - spawn
        np.testing.assert_allclose(to_enu(origin, REF), spawn[i], atol=0.01)
        truth = h.truth(i).pos_m
        np.testing.assert_allclose((lpos.y, lpos.x, -lpos.z), truth - np.array(spawn[i]), atol=0.05)
        # HOME_POSITION: global home = origin + its local x, y, z
        home = home_position(_last(h, i, "HOME_POSITION"))
        assert home is not None
        np.testing.assert_allclose(to_enu(home.origin(), origin), (0.0, 0.0, 0.0), atol=0.02)
    # MAV_CMD_REQUEST_MESSAGE 49: answered with the origin and ACCEPTED
    outs = h.send(gcs.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, 49, target_system=2), 1)
    assert acks(outs) == [0] and len(of_type(outs, "GPS_GLOBAL_ORIGIN")) == 1


def test_sitl_frames_side_by_side_shared_and_vision_only() -> None:
    # default (PX4): both report ~0 locally; their origins are a bar length apart
    h = _harness("spawn")
    h.run(0.2)
    origins = []
    for i in range(2):
        lpos = _last(h, i, "LOCAL_POSITION_NED")
        assert (lpos.x, lpos.y, lpos.z) == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
        origin = global_origin(_last(h, i, "GPS_GLOBAL_ORIGIN"))
        assert origin is not None
        origins.append(origin)
    assert distance_m(origins[0], origins[1]) == pytest.approx(BAR_M, abs=0.02)
    # shared: the world frame for both, one origin at the room's reference
    h = _harness("shared", reference_lat_deg=10.0, reference_lon_deg=20.0, reference_alt_m=30.0)
    h.run(0.2)
    for i, east in enumerate((-0.725, 0.725)):
        lpos = _last(h, i, "LOCAL_POSITION_NED")
        assert (lpos.x, lpos.y) == pytest.approx((0.0, east), abs=1e-6)
        origin = global_origin(_last(h, i, "GPS_GLOBAL_ORIGIN"))
        assert origin is not None
        assert (origin.lat_deg, origin.lon_deg, origin.alt_m) == pytest.approx((10.0, 20.0, 30.0), abs=1e-6)
    # external vision alone (no GNSS): the vision frame, no global origin to give
    cfg = VehicleConfig(0, origin_at_spawn=True, params=(("EKF2_GPS_CTRL", 0.0),))
    h = VehicleHarness([cfg], backend=PointMassBackend([(1.0, 2.0, 0.0)]))
    gcs = GcsCodec()
    vpe = gcs.wire(mavlink.MAVLink_vision_position_estimate_message(0, 2.0, 1.0, 0.0, 0, 0, 0))
    outs = h.run(0.3, lambda t: [(0, vpe)])
    lpos = of_type(outs, "LOCAL_POSITION_NED")[-1]
    assert (lpos.x, lpos.y) == pytest.approx((2.0, 1.0))  # the vision frame, not the spawn point
    assert not of_type(h.outputs[0], "GPS_GLOBAL_ORIGIN")
    outs = h.send(gcs.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, 49))
    assert acks(outs) == [mavlink.MAV_RESULT_DENIED]


def test_spawn_positions_place_the_bar_and_are_checked() -> None:
    opts = SitlOptions(start_positions_m=((1.0, 1.0, 0.0), (1.0, 1.0 + BAR_M, 0.0)))
    snap = make_backend(opts).snapshot()
    np.testing.assert_allclose(snap.vehicles[0].pos_m, (1.0, 1.0, 0.0), atol=1e-9)
    np.testing.assert_allclose(snap.vehicles[1].pos_m, (1.0, 1.0 + BAR_M, 0.0), atol=1e-9)
    with pytest.raises(ValueError, match="spawn at its ends"):
        make_backend(SitlOptions(start_positions_m=((0.0, 0.0, 0.0), (0.5, 0.0, 0.0))))
    with pytest.raises(ValueError, match="local_frames"):
        SitlOptions(local_frames="gps")


def test_sitl_command_line_refuses_bad_frames_and_spawns() -> None:
    from typer.testing import CliRunner

    from groundstation.cli import app

    runner = CliRunner()
    for args, expected in (
        (["--frames", "gps"], "--frames: 'spawn' or 'shared'"),
        (["--spawn", "1,2"], "--spawn: give X,Y twice"),
        (["--spawn", "0,0", "--spawn", "1,x"], "--spawn: give X,Y twice"),
        (["--spawn", "0,0", "--spawn", "1,0", "--no-natnet", "--duration", "0"], "1.45 m apart"),
    ):
        result = runner.invoke(app, ["sitl", *args])
        assert result.exit_code != 0 and expected in result.output, (args, result.output)
        assert "Traceback" not in result.output


# ---------------------------------------------------------------------------------------- flights
def _fly(tmp_path: Path, ports: Ports, frames: FramesConfig, local_frames: str) -> tuple[Any, Any, list[str]]:
    path = tmp_path / "short-move.yaml"
    path.write_text(MISSION, encoding="utf-8")
    mission = load_mission(path)
    short_plan = dataclasses.replace(
        CFG.flight_plan, takeoff_s=2.5, settle_s=0.3, lift_s=2.0, hold_s=0.5, setdown_s=2.0, land_s=2.0
    )
    pair = dataclasses.replace(CFG, frames=frames, flight_plan=short_plan)
    setup = resolve_setup(pair, CONTROLLER, mission, simulated=False)
    options = fly_options(setup, ports, tmp_path / "log", idle_stream_s=0.3)
    messages: list[str] = []
    seen: dict[str, Any] = {}

    async def main() -> Any:
        sim_setup = resolve_setup(pair, CONTROLLER, mission)
        async with lockstep_sitl(sim_setup, ports, natnet=False, local_frames=local_frames) as server:
            seen["local_at_start"] = [v.estimate(server.backend.t_s).pos_m.copy() for v in server.vehicles]
            report = await fly(options, on_message=messages.append)
            seen["truth"] = [np.array(v.pos_m) for v in server.backend.snapshot().vehicles]
            return report

    report = run_bounded(main(), 90.0)
    return report, seen, messages


def _check_landed_flight(tmp_path: Path, report: Any, seen: dict[str, Any], method: str) -> None:
    assert report.outcome == "landed", report.reason
    cols = {k: np.asarray(v) for k, v in read_timeseries(tmp_path / "log").items()}
    flying = ~np.isnan(cols["mission_t_s"])
    assert flying.sum() > 30
    err = np.sqrt(sum((cols[f"q_{a}_m"][flying] - cols[f"q_des_{a}_m"][flying]) ** 2 for a in "xyz"))
    assert float(np.sqrt(np.mean(err**2))) < 0.15  # formation tracking during the mission [m]
    # the ground station's world frame is the simulator's: the logged last positions are the truth
    for i in range(2):
        logged = np.array([cols[f"v{i}_{a}_m"][-1] for a in "xyz"])
        np.testing.assert_allclose(logged[:2], seen["truth"][i][:2], atol=0.1)
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert f"frames: {method}" in events


@pytest.mark.mavlink
def test_fly_odometry_against_per_vehicle_origins(tmp_path: Path) -> None:
    ports = Ports(api_bind=31580, api_remote=31540, gcs_bind=31590, gcs_remote=31550)
    report, seen, messages = _fly(tmp_path, ports, FramesConfig(), "spawn")
    # what the issue describes: both vehicles report ~(0, 0, 0) at start ...
    for local in seen["local_at_start"]:
        assert float(np.linalg.norm(local[:2])) < 0.01
    # ... and fly aligned them from their global origins, said so, and flew
    assert any(m.startswith("frames: global_origin") for m in messages)
    _check_landed_flight(tmp_path, report, seen, "global_origin")


@pytest.mark.mavlink
def test_fly_odometry_with_one_shared_frame(tmp_path: Path) -> None:
    ports = Ports(api_bind=31680, api_remote=31640, gcs_bind=31690, gcs_remote=31650)
    report, seen, messages = _fly(tmp_path, ports, FramesConfig(alignment=FrameAlignment.SHARED), "shared")
    assert [float(p[0]) for p in seen["local_at_start"]] == pytest.approx([-0.725, 0.725], abs=0.01)
    assert any(m.startswith("frames: shared") for m in messages)
    _check_landed_flight(tmp_path, report, seen, "shared")
