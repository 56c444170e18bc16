"""LibMocapSource: Vicon / Qualisys / VRPN / OptiTrack / mock through the ``motioncapture`` package.

The ``mock`` backend streams real frames through the real library. The unreachable-server tests run
in a child process with a hard timeout: ``motioncapture.connect`` holds the GIL, so if our probe
ever failed to stop it, an in-process test would freeze pytest itself instead of failing.
"""

from __future__ import annotations

import asyncio
import dataclasses
import itertools
import json
import math
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("motioncapture")

from groundstation.cli import _parse_mocap
from groundstation.config import DEFAULT_LIVE_CONFIG, load_pair_config
from groundstation.errors import InputError
from groundstation.mocap import (
    LibMocapConfig,
    LibMocapSource,
    MocapConnectError,
    MocapFrameConfig,
    RigidBodyConfig,
    mock_rigid_bodies,
)
from groundstation.runtime import flight as flight_module
from groundstation.runtime.mocap_open import open_mocap

ROOT = Path(__file__).resolve().parent.parent
CFG = load_pair_config(DEFAULT_LIVE_CONFIG)
ZUP_EAST_Y = MocapFrameConfig("zup", east_axis="+y", origin_offset_m=(0.5, 0.0, 0.0))
S = math.sqrt(0.5)


def _same_rotation(q1, q2, tol=1e-6) -> bool:
    q1, q2 = np.asarray(q1, dtype=float), np.asarray(q2, dtype=float)
    return min(np.linalg.norm(q1 - q2), np.linalg.norm(q1 + q2)) < tol


def _mock(poses, frequency: int = 100) -> LibMocapConfig:
    return LibMocapConfig("mock", options={"rigid_bodies": mock_rigid_bodies(poses), "frequency": str(frequency)})


def _closed_tcp_port() -> int:
    """A port nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# -- the mock backend, end to end --------------------------------------------------------------


async def test_mock_frames_come_out_in_enu_with_the_configured_frame():
    # Mocap frame z-up with mocap +y along our east: up = +z, east = +y, north = up x east = -x,
    # so (e, n, u) = (y, -x, z) + origin offset (0.5, 0, 0).
    poses = {
        "cf1": ((1.0, 2.0, 3.0), (S, 0.0, 0.0, S)),  # yawed +90 deg about mocap z
        "cf2": ((-1.0, 0.5, 0.25), (S, S, 0.0, 0.0)),  # rolled +90 deg about mocap x
        "stranger": ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)),
    }
    bodies = [
        RigidBodyConfig(0, "vehicle0", yaw_offset_deg=30.0, mocap_name="cf1"),
        RigidBodyConfig(0, "vehicle1", mocap_name="cf2"),
    ]
    t0 = time.monotonic()
    source = await LibMocapSource.connect(_mock(poses), ZUP_EAST_Y, bodies)
    try:
        frames = [await asyncio.wait_for(source.__anext__(), 2.0) for _ in range(5)]
    finally:
        await source.close()
    t1 = time.monotonic()
    f = frames[-1]
    assert set(f.bodies) == {"vehicle0", "vehicle1"} and f.untracked == ()
    assert source.stats.unknown_names == {"stranger"}
    v0, v1 = f.bodies["vehicle0"], f.bodies["vehicle1"]
    # positions by hand: cf1 (1, 2, 3) -> (2, -1, 3) + (0.5, 0, 0); cf2 (-1, 0.5, 0.25) -> (0.5, 1, 0.25) + ...
    np.testing.assert_allclose(v0.pos_m, [2.5, -1.0, 3.0], atol=1e-6)
    np.testing.assert_allclose(v1.pos_m, [1.0, 1.0, 0.25], atol=1e-6)
    # cf1: a yaw about up stays a yaw (+90 deg), then the rigid body's creation heading (+30 deg):
    # ENU yaw 120 deg -> (cos 60, 0, 0, sin 60).
    assert _same_rotation(v0.quat_wxyz, [0.5, 0.0, 0.0, math.sqrt(3) / 2])
    # cf2: mocap +x is our south (north = -x), so +90 deg about mocap x is +90 deg about ENU -y.
    assert _same_rotation(v1.quat_wxyz, [S, 0.0, -S, 0.0])
    # receive timestamps on our monotonic clock, increasing, one per frame at ~100 Hz
    ts = [fr.t_s for fr in frames]
    assert t0 <= ts[0] and ts[-1] <= t1 and all(b > a for a, b in itertools.pairwise(ts))
    assert [fr.frame_number for fr in frames] == sorted({fr.frame_number for fr in frames})
    assert 0.005 < float(np.median(np.diff(ts))) < 0.03
    assert source.latest() is f or source.latest().frame_number >= f.frame_number


async def test_untracked_bodies_are_listed_not_reported():
    source = LibMocapSource(_mock({}), ZUP_EAST_Y, [RigidBodyConfig(0, "vehicle0", mocap_name="cf1")])

    class _Q:
        w, x, y, z = 1.0, 0.0, 0.0, 0.0

    class _RB:
        position = np.array([math.nan, 0.0, 0.0], dtype=np.float32)
        rotation = _Q()

    frame = source._convert({"cf1": _RB()}, 12.5)
    assert frame.bodies == {} and frame.untracked == ("vehicle0",) and frame.t_s == 12.5
    await source.close()


async def test_close_joins_the_reader_thread_and_ends_iteration():
    before = set(threading.enumerate())
    source = await LibMocapSource.connect(
        _mock({"cf1": ((0, 0, 1), (1, 0, 0, 0))}, frequency=50),
        ZUP_EAST_Y,
        [RigidBodyConfig(0, "vehicle0", mocap_name="cf1")],
    )
    await asyncio.wait_for(source.__anext__(), 2.0)
    reader = source._thread
    assert reader is not None and reader.is_alive() and source.reader_alive
    t = time.monotonic()
    await source.close()
    assert time.monotonic() - t < 1.0
    assert not reader.is_alive() and not source.reader_alive and not source.reader_left_running
    assert reader not in threading.enumerate()
    assert source._mc is None
    with pytest.raises(StopAsyncIteration):
        await asyncio.wait_for(source.__anext__(), 1.0)
    await source.close()  # twice is fine
    assert [th for th in threading.enumerate() if th not in before and th.name.startswith("motioncapture reader")] == []


def test_interpreter_exits_cleanly_with_a_closed_source():
    # The shared pitfall: a daemon thread still inside motioncapture at shutdown aborted the
    # interpreter. With close() joining the reader, the exit code must be 0, without a core dump.
    code = textwrap.dedent("""
        import asyncio
        from groundstation.mocap import LibMocapConfig, LibMocapSource, MocapFrameConfig, RigidBodyConfig, mock_rigid_bodies
        async def main():
            cfg = LibMocapConfig("mock", options={"rigid_bodies": mock_rigid_bodies({"cf1": ((0, 0, 1), (1, 0, 0, 0))}),
                                                  "frequency": "1000"})
            s = await LibMocapSource.connect(cfg, MocapFrameConfig("zup", east_axis="+x"),
                                             [RigidBodyConfig(0, "vehicle0", mocap_name="cf1")])
            for _ in range(20):
                await s.__anext__()
            await s.close()
            print("ok", s.stats.frames)
        asyncio.run(main())
    """)
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and "terminate called" not in r.stderr, r.stderr
    assert r.stdout.startswith("ok 20")
    # Nobody closes it (an exception path): the atexit safety net joins the reader. Without it this
    # aborted with "terminate called without an active exception" (SIGABRT).
    r = subprocess.run(
        [sys.executable, "-c", code.replace("await s.close()", "pass")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert r.returncode == 0 and "terminate called" not in r.stderr, (r.returncode, r.stderr)


# -- unreachable servers: fail fast, never freeze ---------------------------------------------

_CHILD = textwrap.dedent("""
    import asyncio, json, sys, time
    from groundstation.mocap import LibMocapConfig, LibMocapSource, MocapConnectError, MocapFrameConfig, RigidBodyConfig
    system, port = sys.argv[1], int(sys.argv[2])
    async def main():
        cfg = LibMocapConfig(system, hostname="127.0.0.1", port=port, probe_timeout_s=1.5)
        t = time.monotonic()
        try:
            await LibMocapSource.connect(cfg, MocapFrameConfig("zup", east_axis="+x"), [RigidBodyConfig(0, "vehicle0")])
        except MocapConnectError as exc:
            return {"error": str(exc), "elapsed_s": time.monotonic() - t}
        return {"error": None, "elapsed_s": time.monotonic() - t}
    print(json.dumps(asyncio.run(main())))
""")


@pytest.mark.parametrize("system", ["vicon", "qualisys", "vrpn", "optitrack"])
def test_unreachable_server_fails_fast_with_a_clear_error(system: str):
    port = _closed_tcp_port()
    cfg_port = port - 1 if system == "qualisys" else port  # Qualisys: base port, the SDK connects to base + 1
    try:
        r = subprocess.run(
            [sys.executable, "-c", _CHILD, system, str(cfg_port)], cwd=ROOT, capture_output=True, text=True, timeout=20
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"{system}: the process froze (motioncapture.connect reached without a server)")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["error"] is not None, out
    assert f"{system} at 127.0.0.1:{cfg_port}" in out["error"]
    assert f"127.0.0.1:{port}" in out["error"]  # the address actually probed
    # TCP: refused at once; NatNet (UDP): no answer until the 1.5 s probe timeout
    assert out["elapsed_s"] < (3.0 if system == "optitrack" else 1.0), out


async def test_unreachable_qualisys_in_process_raises_mocap_connect_error():
    port = _closed_tcp_port()
    t = time.monotonic()
    with pytest.raises(
        MocapConnectError, match=r"qualisys at 127\.0\.0\.1:\d+: TCP connect to 127\.0\.0\.1:\d+ failed"
    ):
        await LibMocapSource.connect(
            LibMocapConfig("qualisys", "127.0.0.1", port=port - 1),
            MocapFrameConfig("zup", east_axis="+x"),
            [RigidBodyConfig(0, "vehicle0")],
        )
    assert time.monotonic() - t < 1.0
    assert not [th for th in threading.enumerate() if th.name.startswith("motioncapture")]


def test_pitfall_vicon_connect_without_server_freezes_the_whole_process():
    # Why the probe exists: motioncapture 1.1's connect("vicon") retries forever holding the GIL, so
    # even a thread with a timeout cannot rescue the process. If this ever starts passing quickly,
    # the library changed and docs/link.md should say so.
    port = _closed_tcp_port()
    code = textwrap.dedent(f"""
        import threading, motioncapture
        th = threading.Thread(target=motioncapture.connect, args=("vicon", {{"hostname": "127.0.0.1:{port}"}}),
                              daemon=True)
        th.start()
        th.join(1.0)            # never returns while connect holds the GIL
        print("join returned", flush=True)
    """)
    with pytest.raises(subprocess.TimeoutExpired) as info:
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=4)
    out = info.value.stdout or b""
    assert "join returned" not in (out.decode() if isinstance(out, bytes) else out)


def test_config_checks():
    assert LibMocapConfig("vicon", "10.0.0.1").probe_address == ("tcp", "10.0.0.1", 801)
    assert LibMocapConfig("qualisys", "10.0.0.1").probe_address == ("tcp", "10.0.0.1", 22223)
    assert LibMocapConfig("vrpn", "10.0.0.1").probe_address == ("tcp", "10.0.0.1", 3883)
    assert LibMocapConfig("optitrack", "10.0.0.1").probe_address == ("natnet", "10.0.0.1", 1510)
    assert LibMocapConfig("mock").probe_address is None
    assert LibMocapConfig("vicon", "h", port=802).sdk_options() == {"hostname": "h:802"}
    assert LibMocapConfig("qualisys", "h", port=23000).sdk_options() == {"hostname": "h", "port": "23000"}
    assert LibMocapConfig("optitrack", "h", port=1600, options={"interface_ip": "10.0.0.2"}).sdk_options() == {
        "interface_ip": "10.0.0.2",
        "hostname": "h",
        "port_command": "1600",
    }
    for kw, msg in [
        (dict(system="vicon"), "hostname: required"),
        (dict(system="vicon", hostname="h:801"), "the port goes in `port`"),
        (dict(system="vicon", hostname="h", probe=False), "cannot be off for vicon"),
        (dict(system="optitrack", hostname="h", probe=False), "cannot be off for optitrack"),
        (dict(system="foo", hostname="h"), "system: one of"),
        (dict(system="vrpn", hostname="h", options={"hostname": "x"}), "set from hostname"),
        (dict(system="mock", options={"frequency": "fast"}), "positive integer"),
        (dict(system="mock", options={"rigid_bodies": "x" * 150 + "(0,0,0,1,0,0,0)"}), "1..99 characters"),
    ]:
        with pytest.raises(ValueError, match=msg):
            LibMocapConfig(**kw)
    assert LibMocapConfig("vrpn", "h", probe=False).probe_address is None
    with pytest.raises(ValueError, match="none of"):
        mock_rigid_bodies({"a(b": ((0, 0, 0), (1, 0, 0, 0))})
    with pytest.raises(ValueError, match="unique"):
        LibMocapSource(
            LibMocapConfig("mock"),
            ZUP_EAST_Y,
            [RigidBodyConfig(0, "vehicle0", mocap_name="cf"), RigidBodyConfig(1, "vehicle1", mocap_name="cf")],
        )


# -- CLI and flight wiring -------------------------------------------------------------------------


def _zup_cfg():
    mocap = dataclasses.replace(CFG.links.mocap, frame=MocapFrameConfig("zup", east_axis="+x"))
    return dataclasses.replace(CFG, links=dataclasses.replace(CFG.links, mocap=mocap))


def test_cli_parses_vicon_host_into_the_config():
    cfg = _zup_cfg()
    m = _parse_mocap("vicon:127.0.0.1", cfg)
    assert (m.system, m.hostname, m.port) == ("vicon", "127.0.0.1", 0)
    assert m.frame == cfg.links.mocap.frame and m.bodies == cfg.links.mocap.bodies
    lm = m.libmocap()
    assert lm.probe_address == ("tcp", "127.0.0.1", 801) and lm.sdk_options() == {"hostname": "127.0.0.1"}
    m = _parse_mocap("qualisys:192.168.1.4:22300", cfg)
    assert (m.system, m.hostname, m.port) == ("qualisys", "192.168.1.4", 22300)
    assert m.libmocap().probe_address == ("tcp", "192.168.1.4", 22301)
    assert _parse_mocap("vrpn:mocap.lab", cfg).libmocap().probe_address == ("tcp", "mocap.lab", 3883)
    n = _parse_mocap("natnet:10.0.0.9:1600", cfg)
    assert n.system == "natnet" and (n.natnet.server_address, n.natnet.command_port, n.natnet.data_port) == (
        "10.0.0.9",
        1600,
        1601,
    )
    assert _parse_mocap("natnet", cfg).system == "natnet"
    assert _parse_mocap("odometry", cfg) is None


def test_cli_refuses_what_it_cannot_fly():
    with pytest.raises(InputError, match="motioncapture's Vicon backend streams z-up"):
        _parse_mocap("vicon:127.0.0.1", CFG)  # the default config's frame is OptiTrack's y-up
    with pytest.raises(InputError, match="hostname: required for vrpn"):
        _parse_mocap("vrpn", _zup_cfg())
    with pytest.raises(InputError, match="use odometry, natnet"):
        _parse_mocap("phasespace:1.2.3.4", CFG)
    with pytest.raises(InputError, match="port must be a number"):
        _parse_mocap("vicon:1.2.3.4:x", _zup_cfg())


async def test_open_mocap_dispatches_on_the_system():
    poses = mock_rigid_bodies({"cf1": ((0.0, 0.0, 1.0), (1, 0, 0, 0)), "cf2": ((1.0, 0.0, 1.0), (1, 0, 0, 0))})
    mocap = dataclasses.replace(
        CFG.links.mocap,
        system="mock",
        options={"rigid_bodies": poses, "frequency": "100"},
        frame=MocapFrameConfig("zup", east_axis="+x"),
        forward_rate_hz=0.0,
        bodies=(RigidBodyConfig(0, "vehicle0", mocap_name="cf1"), RigidBodyConfig(0, "vehicle1", mocap_name="cf2")),
    )
    source = await open_mocap(mocap, (None, None), CFG, server_clock=False)
    try:
        assert isinstance(source.source, LibMocapSource)
        deadline = time.monotonic() + 3.0
        while None in source.states() and time.monotonic() < deadline:
            await asyncio.sleep(0.02)
        s0, s1 = source.states()
        assert s0 is not None and s1 is not None
        np.testing.assert_allclose(s0.pos_m, [0.0, 0.0, 1.0], atol=1e-6)
        np.testing.assert_allclose(s1.pos_m, [1.0, 0.0, 1.0], atol=1e-6)
    finally:
        await source.close()
    assert not source.source.reader_alive
    with pytest.raises(flight_module.FlightAborted, match="vehicle-clock"):
        await open_mocap(mocap, (None, None), CFG, server_clock=True)
    unreachable = dataclasses.replace(mocap, system="vicon", hostname="127.0.0.1", port=_closed_tcp_port(), options={})
    with pytest.raises(flight_module.FlightAborted, match=r"motion capture: vicon at 127\.0\.0\.1"):
        await open_mocap(unreachable, (None, None), CFG, server_clock=False)
