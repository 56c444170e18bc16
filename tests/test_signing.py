"""MAVLink 2 signing: key files, the persisted timestamp, the two independent implementations
(groundstation/link/signing.py, sitl/px4/signing.py) against each other, and forgeries from another
socket against a signed simulator and a signed ground station over real UDP on 127.0.0.1.

Ports 32000-32499: the link tests 32080+i -> 32040+i, the flight 32180+i -> 32140+i (GCS link
32190+i -> 32150, NatNet 32110/32111).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import os
import socket
import time
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import pytest
from loopback import Ports, fly_options, lockstep_sitl, natnet_mocap, run_bounded
from pymavlink.dialects.v20 import common as mavlink
from typer.testing import CliRunner

from groundstation.cli import app
from groundstation.config import DEFAULT_LIVE_CONFIG, SigningConfig, load_controller, load_pair_config
from groundstation.core.types import AutopilotKind, VehicleCommand
from groundstation.errors import InputError
from groundstation.link import CommandError, MavConnection, VehicleLink, VehicleLinkConfig
from groundstation.link.signing import (
    NEW_STREAM_WINDOW,
    TIMESTAMP_SAVE_PERIOD_S,
    LinkSigning,
    SigningKeyError,
    load_key,
    read_timestamp,
    timestamp_now,
    timestamp_path,
    write_new_key,
    write_timestamp,
)
from groundstation.mission import load_mission
from groundstation.runtime.flight import fly
from groundstation.setup import resolve_setup
from sitl.px4 import server as sitl_server
from sitl.px4.interfaces import Link
from sitl.px4.signing import SigningError, VehicleSigning

LINK_BIND, LINK_REMOTE = 32080, 32040
FLIGHT_PORTS = Ports(api_bind=32180, api_remote=32140, gcs_bind=32190, gcs_remote=32150, natnet=32110)
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_DO_SET_MODE = 176
AUTO_LAND = (4 << 16) | (6 << 24)  # PX4 custom_mode of AUTO.LAND
OTHER_KEY = bytes(range(1, 33))


def _key(tmp_path: Path, name: str = "pair.key") -> Path:
    return write_new_key(tmp_path / name)


# -- key files -----------------------------------------------------------------------------------


def test_keygen_writes_a_private_hex_key_and_never_overwrites(tmp_path: Path) -> None:
    path = tmp_path / "k"
    result = CliRunner().invoke(app, ["keygen", str(path)])
    assert result.exit_code == 0, result.output
    assert os.stat(path).st_mode & 0o777 == 0o600
    text = path.read_text().strip()
    assert len(text) == 64 and int(text, 16) > 0
    key = load_key(path)
    assert key.secret == bytes.fromhex(text) and str(path) in repr(key) and text not in repr(key)
    again = CliRunner().invoke(app, ["keygen", str(path)])
    assert again.exit_code == 2 and "not overwritten" in again.output
    assert path.read_text().strip() == text
    assert load_key(write_new_key(tmp_path / "k2")).secret != key.secret


@pytest.mark.parametrize("loader", [load_key, lambda p: VehicleSigning(p).key], ids=["groundstation", "sitl"])
def test_key_file_formats(tmp_path: Path, loader: Any) -> None:
    secret = bytes(range(100, 132))
    for name, data in (
        ("hex", (secret.hex().upper() + "\n").encode()),
        ("raw", secret),
        ("px4", secret + (123456789).to_bytes(8, "little")),  # PX4's mavlink-signing-key.bin
    ):
        p = tmp_path / name
        p.write_bytes(data)
        p.chmod(0o600)
        got = loader(p)
        assert (got.secret if hasattr(got, "secret") else got) == secret, name
    assert load_key(tmp_path / "px4").file_timestamp == 123456789


@pytest.mark.parametrize("error", [SigningKeyError, SigningError], ids=["groundstation", "sitl"])
@pytest.mark.parametrize(
    ("data", "mode", "why"),
    [
        (b"ab" * 32, 0o644, "group or others"),
        (b"ab" * 32, 0o640, "group or others"),
        (b"\x01" * 31, 0o600, "31 bytes"),
        (b"\x01" * 33, 0o600, "33 bytes"),
        (b"zz" * 32, 0o600, "64 bytes"),
        (bytes(32), 0o600, "all zeros"),
        (None, 0o600, "not found"),
    ],
)
def test_unusable_key_files_are_refused_in_one_line_naming_the_file(
    tmp_path: Path, error: type[Exception], data: bytes | None, mode: int, why: str
) -> None:
    p = tmp_path / "bad.key"
    if data is not None:
        p.write_bytes(data)
        p.chmod(mode)
    with pytest.raises(error) as info:
        LinkSigning.open(p) if error is SigningKeyError else VehicleSigning(p)
    text = str(info.value)
    assert str(p) in text and why in text and "\n" not in text


# -- the timestamp -------------------------------------------------------------------------------


def test_timestamp_units_and_epoch() -> None:
    assert timestamp_now(1420070400.0) == 0  # 2015-01-01 00:00 UTC
    assert timestamp_now(1420070401.5) == 150_000  # 10 us units


def test_timestamp_survives_a_restart_and_never_goes_backwards(tmp_path: Path) -> None:
    key = _key(tmp_path)
    wall = [1.7e9]
    mono = [0.0]
    first = LinkSigning.open(key, wall_clock=lambda: wall[0], monotonic=lambda: mono[0])
    start = first.timestamp
    assert start == timestamp_now(wall[0]) + 1 or start >= timestamp_now(wall[0])
    assert read_timestamp(timestamp_path(key)) == start  # stored at once
    enc = first.encoder(255, 190)
    for _ in range(500):  # 500 packets within one clock tick: the timestamp still grows per packet
        first.before_send()
        mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(enc)
    assert first.timestamp == start + 500
    assert read_timestamp(timestamp_path(key)) == start  # not yet: one save per period
    mono[0] += TIMESTAMP_SAVE_PERIOD_S
    first.before_send()
    assert read_timestamp(timestamp_path(key)) == start + 500
    wall[0] += 3.0  # the clock moves on: the timestamp follows it
    first.before_send()
    assert first.timestamp == timestamp_now(wall[0])
    first.save()
    last = first.timestamp
    # next run, with the wall clock an hour *behind*: starts after the stored value
    second = LinkSigning.open(key, wall_clock=lambda: 1.7e9 - 3600.0)
    assert second.timestamp == last + 1
    write_timestamp(timestamp_path(key), 5)  # an older value never replaces a newer one
    assert read_timestamp(timestamp_path(key)) == last + 1
    # the simulator's implementation reads the same file the same way
    assert VehicleSigning(key).timestamp_path == timestamp_path(key)
    assert VehicleSigning(key).state.timestamp >= last + 1
    assert os.stat(timestamp_path(key)).st_mode & 0o777 == 0o600


def test_a_corrupt_timestamp_file_is_named(tmp_path: Path) -> None:
    key = _key(tmp_path)
    timestamp_path(key).write_text("yesterday\n")
    with pytest.raises(SigningKeyError, match=str(timestamp_path(key))):
        LinkSigning.open(key)


# -- the two implementations against each other --------------------------------------------------


def _packet(msg: Any, *, sysid: int, compid: int, key: bytes | None = None, timestamp: int | None = None) -> bytes:
    """``msg`` packed by an independent pymavlink codec: unsigned, or signed with ``key``."""
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = timestamp if timestamp is not None else timestamp_now() + 100
    return msg.pack(mav)


def _heartbeat() -> Any:
    return mavlink.MAVLink_heartbeat_message(2, 12, 0x81, AUTO_LAND, 4, 3)


def test_each_side_accepts_the_others_signatures_and_rejects_forgeries(tmp_path: Path) -> None:
    key = _key(tmp_path)
    gs, veh = LinkSigning.open(key), VehicleSigning(key)
    gs_rejects: list[str] = []
    veh_rejects: list[str] = []
    gs_parser, veh_parser = gs.parser(gs_rejects.append), veh.parser(veh_rejects.append)

    gs.before_send()
    out = _heartbeat().pack(gs.encoder(255, 190))
    assert out[2] & 1 and len(out) == 12 + 9 + 13  # signed: incompat flag, 13-byte signature
    assert [m.get_type() for m in veh_parser.parse_buffer(out)] == ["HEARTBEAT"]
    assert [m.get_type() for m in veh_parser.parse_buffer(out)] == ["BAD_DATA"]  # the same packet again
    assert veh_rejects == ["replayed"]

    veh.before_send()
    back = _heartbeat().pack(veh.encoder(None, 1, 1))
    assert [m.get_type() for m in gs_parser.parse_buffer(back)] == ["HEARTBEAT"]

    forgeries = {
        "unsigned": _packet(_heartbeat(), sysid=1, compid=1),
        "mavlink1": _packet(_heartbeat(), sysid=1, compid=1),
        "wrong key": _packet(_heartbeat(), sysid=1, compid=1, key=OTHER_KEY),
        "old stream": _packet(_heartbeat(), sysid=9, compid=1, key=gs.key.secret, timestamp=1000),
    }
    mav1 = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    forgeries["mavlink1"] = _heartbeat().pack(mav1, force_mavlink1=True)
    for name, pkt in forgeries.items():
        msgs = gs_parser.parse_buffer(pkt) or []
        assert [m.get_type() for m in msgs] == ["BAD_DATA"], name
    assert gs_rejects == ["unsigned", "unsigned", "bad signature", "replayed"]
    assert gs.state.stream_timestamps.keys() == {(0, 1, 1)}  # no forger became a stream


def test_a_forged_future_timestamp_does_not_lock_out_the_genuine_stream(tmp_path: Path) -> None:
    """pymavlink's own check records a stream's timestamp before checking the signature: one bad
    packet with a huge timestamp would make every genuine one look replayed. Ours checks first."""
    key = _key(tmp_path)
    gs, veh = LinkSigning.open(key), VehicleSigning(key)
    rejects: list[str] = []
    parser = gs.parser(rejects.append)
    encoder = veh.encoder(None, 1, 1)
    veh.before_send()
    assert [m.get_type() for m in parser.parse_buffer(_heartbeat().pack(encoder))] == ["HEARTBEAT"]
    poison = _packet(_heartbeat(), sysid=1, compid=1, key=OTHER_KEY, timestamp=(1 << 48) - 2)
    assert [m.get_type() for m in parser.parse_buffer(poison)] == ["BAD_DATA"]
    veh.before_send()
    assert [m.get_type() for m in parser.parse_buffer(_heartbeat().pack(encoder))] == ["HEARTBEAT"]
    assert rejects == ["bad signature"]
    assert NEW_STREAM_WINDOW == 6_000_000


# -- the pair config -----------------------------------------------------------------------------


def test_config_key_file_is_relative_to_the_config_file(tmp_path: Path) -> None:
    src = load_pair_config(DEFAULT_LIVE_CONFIG)
    cfg_dir = tmp_path / "site"
    cfg_dir.mkdir()
    from groundstation import resources

    text = resources.config_file(DEFAULT_LIVE_CONFIG).read_text(encoding="utf-8")
    assert "\nlinks:" not in text
    path = cfg_dir / "pair.yaml"
    path.write_text(text + "\nlinks:\n  signing:\n    key_file: keys/pair.key\n")
    cfg = load_pair_config(path)
    assert cfg.links.signing.key_file == str(cfg_dir / "keys" / "pair.key")
    assert src.links.signing == SigningConfig()  # off by default
    path.write_text(text + "\nlinks:\n  signing:\n    link_id: 300\n")
    with pytest.raises(InputError) as info:
        load_pair_config(path)
    assert str(path) in str(info.value) and "link_id" in str(info.value) and "\n" not in str(info.value)


# -- forgeries against the simulated vehicle and the ground station (link level) -----------------


@contextlib.asynccontextmanager
async def signed_pair(key: Path, *, gs_key: Path | None) -> AsyncIterator[tuple[Any, VehicleLink, MavConnection]]:
    """A signed one-vehicle simulator (point mass) and a ground-station link to it (signed with ``gs_key``)."""
    opts = sitl_server.SitlOptions(
        vehicles=1,
        api_bind_base_port=LINK_BIND,
        api_remote_base_port=LINK_REMOTE,
        gcs_link=False,
        physics="point_mass",
        signing_key_file=str(key),
    )
    signing = LinkSigning.open(gs_key) if gs_key is not None else None
    conn = await MavConnection.open(f"udpin:127.0.0.1:{LINK_REMOTE}", signing=signing)
    link = VehicleLink(conn, VehicleLinkConfig(system_id=1, name="vehicle0", command_timeout_s=0.3))
    try:
        async with sitl_server.SitlServer(opts) as server:
            yield server, link, conn
    finally:
        await link.close()
        await conn.close()


def _forger() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    return s


def _arm(target: int = 1) -> Any:
    return mavlink.MAVLink_command_long_message(target, 1, MAV_CMD_COMPONENT_ARM_DISARM, 0, 1.0, 21196.0, 0, 0, 0, 0, 0)


def _set_mode(custom_main: float, custom_sub: float, target: int = 1) -> Any:
    return mavlink.MAVLink_command_long_message(
        target, 1, MAV_CMD_DO_SET_MODE, 0, 1.0, custom_main, custom_sub, 0, 0, 0, 0
    )


def _odometry(x_ned: float) -> Any:
    nan = float("nan")
    return mavlink.MAVLink_odometry_message(
        int(time.monotonic() * 1e6), 1, 1, x_ned, 40.0, -5.0, [1.0, 0.0, 0.0, 0.0], 0, 0, 0, nan, nan, nan,
        [nan] * 21, [nan] * 21, 0, 0, 100,
    )  # fmt: skip


def _forgeries_to_vehicle() -> list[bytes]:
    out = []
    for key in (None, OTHER_KEY):
        for msg in (_arm(), _set_mode(4, 2), _set_mode(6, 0)):  # arm, AUTO.TAKEOFF, OFFBOARD
            out.append(_packet(msg, sysid=255, compid=190, key=key))
    return out


def _forgeries_to_ground_station() -> list[bytes]:
    out = []
    for key in (None, OTHER_KEY):
        out.append(_packet(mavlink.MAVLink_heartbeat_message(2, 12, 0x01, AUTO_LAND, 4, 3), sysid=1, compid=1, key=key))
        out.append(_packet(_odometry(50.0), sysid=1, compid=1, key=key))
        out.append(
            _packet(mavlink.MAVLink_heartbeat_message(2, 12, 0x81, AUTO_LAND, 4, 3), sysid=77, compid=1, key=key)
        )
    return out


async def test_signed_link_ignores_forged_commands_and_forged_telemetry(tmp_path: Path) -> None:
    key = _key(tmp_path)
    async with signed_pair(key, gs_key=key) as (server, link, conn):
        await link.wait_connected(5.0)
        for _ in range(100):
            if link.state() is not None:
                break
            await asyncio.sleep(0.02)
        assert link.mode == "AUTO.LOITER" and link.armed is False
        vehicle, endpoint = server.vehicles[0], server.links[0][Link.API]
        genuine_remote, mode0 = endpoint.remote, vehicle.nav_mode
        forger = _forger()
        try:
            for _ in range(5):  # (b) forged arm / mode commands from another socket: ignored
                for pkt in _forgeries_to_vehicle():
                    forger.sendto(pkt, ("127.0.0.1", LINK_BIND))
                for pkt in _forgeries_to_ground_station():  # (c) forged telemetry to our port
                    forger.sendto(pkt, ("127.0.0.1", LINK_REMOTE))
                await asyncio.sleep(0.05)
                assert not vehicle.armed and vehicle.nav_mode is mode0
                assert link.mode == "AUTO.LOITER" and link.armed is False
                state = link.state()
                assert state is not None and abs(state.pos_m[1]) < 5.0  # not the forged 50 m north
            await asyncio.sleep(0.1)
        finally:
            forger.close()
        assert not vehicle.armed and link.mode == "AUTO.LOITER"
        assert endpoint.remote == genuine_remote  # replies still go to the ground station
        assert endpoint.stats.rejected_unsigned >= 15 and endpoint.stats.rejected_signature >= 15
        assert conn.stats.rx_rejected_unsigned >= 15 and conn.stats.rx_rejected_signature >= 15
        assert 77 not in conn.heard_from()  # a forged system is never remembered (nor greeted)
        assert set(conn.heard_from()) == {1}

        # (a) the genuine, signed commands work: OFFBOARD and arm
        stop = asyncio.Event()

        async def stream() -> None:
            while not stop.is_set():
                link.send_attitude_setpoint(VehicleCommand(0.0, 0.0, 0.0, 0.0, thrust=0.2), AutopilotKind.THRUST)
                await asyncio.sleep(0.02)

        task = asyncio.create_task(stream())
        try:
            await asyncio.sleep(0.5)
            await link.set_mode("OFFBOARD")
            await link.arm()
            assert vehicle.armed and link.armed
        finally:
            stop.set()
            await task
        await link.disarm(force=True)
        assert endpoint.stats.rejected_unsigned + endpoint.stats.rejected_signature < 40  # ours all accepted


async def test_an_unsigned_ground_station_cannot_command_a_signed_vehicle(tmp_path: Path) -> None:
    key = _key(tmp_path)
    async with signed_pair(key, gs_key=None) as (server, link, _conn):
        await link.wait_connected(5.0)  # it hears the signed heartbeats (it does not check them) ...
        with pytest.raises(CommandError):  # ... but the vehicle drops every command it sends
            await link.arm()
        assert not server.vehicles[0].armed
        assert server.links[0][Link.API].stats.rejected_unsigned > 0


# -- a whole flight, signed, under forgeries -----------------------------------------------------

TINY_MISSION = """\
name: signed-hold
segments:
  - type: hold
    duration_s: 1.5
    position_m: [0.0, 0.0, 0.6]
"""


def test_signed_flight_lands_while_forgeries_are_ignored(tmp_path: Path) -> None:
    """`fly` against the lockstep `sitl`, both taking the key from the pair config; meanwhile
    another socket sends forged LAND / disarm commands to both vehicles and forged AUTO.LAND
    heartbeats and odometry to both ground-station ports. The flight lands normally; the log says
    signing was on and how many packets were rejected."""
    key = _key(tmp_path)
    base = load_pair_config(DEFAULT_LIVE_CONFIG)
    cfg = dataclasses.replace(base, links=dataclasses.replace(base.links, signing=SigningConfig(key_file=str(key))))
    (tmp_path / "m.yaml").write_text(TINY_MISSION)
    setup = resolve_setup(cfg, load_controller("adaptive"), load_mission(tmp_path / "m.yaml"))
    ports = FLIGHT_PORTS
    messages: list[str] = []

    async def forge(stop: asyncio.Event) -> int:
        forger = _forger()
        sent = 0
        try:
            while not stop.is_set():
                for i in range(2):
                    for k in (None, OTHER_KEY):
                        for msg in (_set_mode(4, 6, i + 1), _arm(i + 1)):
                            if msg.command == MAV_CMD_COMPONENT_ARM_DISARM:
                                msg.param1 = 0.0  # forced disarm in the air
                            forger.sendto(_packet(msg, sysid=255, compid=190, key=k), ("127.0.0.1", ports.api_bind + i))
                        hb = mavlink.MAVLink_heartbeat_message(2, 12, 0x01, AUTO_LAND, 4, 3)
                        forger.sendto(_packet(hb, sysid=i + 1, compid=1, key=k), ("127.0.0.1", ports.api_remote + i))
                        forger.sendto(
                            _packet(_odometry(9.0), sysid=i + 1, compid=1, key=k), ("127.0.0.1", ports.api_remote + i)
                        )
                        sent += 4
                await asyncio.sleep(0.03)
        finally:
            forger.close()
        return sent

    async def main() -> tuple[Any, list[bool], list[int], int]:
        async with lockstep_sitl(setup, ports) as server:
            stop = asyncio.Event()
            forging = asyncio.create_task(forge(stop))
            try:
                options = fly_options(setup, ports, tmp_path / "log", mocap=natnet_mocap(setup, ports))
                report = await fly(options, on_message=messages.append)
            finally:
                stop.set()
                sent = await forging
            armed = [v.armed for v in server.vehicles]
            rejected = [
                ep.stats.rejected_unsigned + ep.stats.rejected_signature
                for ep in (server.links[0][Link.API], server.links[1][Link.API])
            ]
        return report, armed, rejected, sent

    report, armed, rejected, sent = run_bounded(main(), 120.0)
    assert report.outcome == "landed", (report.reason, messages[-10:])
    assert armed == [False, False]
    assert sent > 100 and min(rejected) > 20, (sent, rejected)
    events = (tmp_path / "log" / "events.log").read_text()
    assert "MAVLink signing on" in " ".join(messages)
    assert "packet(s) rejected" in events
    assert report.cycles > 30


def test_fly_and_sitl_refuse_an_unusable_key_in_one_line(tmp_path: Path) -> None:
    key = _key(tmp_path)
    key.chmod(0o644)
    base = load_pair_config(DEFAULT_LIVE_CONFIG)
    cfg = dataclasses.replace(base, links=dataclasses.replace(base.links, signing=SigningConfig(key_file=str(key))))
    (tmp_path / "m.yaml").write_text(TINY_MISSION)
    setup = resolve_setup(cfg, load_controller("adaptive"), load_mission(tmp_path / "m.yaml"))
    report = run_bounded(fly(fly_options(setup, FLIGHT_PORTS, tmp_path / "log", connect_timeout_s=1.0)), 20.0)
    assert report.outcome == "aborted" and report.cycles == 0
    assert str(key) in report.reason and "chmod 600" in report.reason and "\n" not in report.reason
    assert not (tmp_path / "log").exists()
    result = CliRunner().invoke(app, ["sitl", "--lockstep", "--no-natnet", "--signing-key", str(key)])
    assert result.exit_code == 2 and str(key) in result.output and "Traceback" not in result.output
    assert result.output.count("error:") == 1
