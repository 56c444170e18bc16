"""Hostile input stays harmless.

A running ``fly`` against the lockstep ``sitl``, on NatNet motion capture, is sent 100,000 seeded
hostile MAVLink datagrams on its two vehicle ports and 20,000 hostile NatNet datagrams on its
NatNet socket (tests/fuzzgen.py: valid packets of foreign systems with random fields, packets of
the configured systems with bytes changed, truncated, wrong CRC, huge lengths, junk signatures,
random bytes, MAVLink 1 and 2; NatNet frames of unknown bodies with random poses and stamps,
frames with headers or counts changed, truncated, random bytes), from the moment its links are up
until it has landed, and flies the same mission once without fuzz.

What holds, and how it is checked: the same flight without fuzz is *not* bit-reproducible (which
mocap frame a cycle meets varies by one; odometry flights are reproducible to 1e-13 on an idle
machine, but no longer once the loop is loaded, because it drops superseded measurements), so the
commands cannot be compared one for one. The fuzzed flight must instead land as the clean one did:
the same number of cycles (within 10 %), the payload error within 25 % + 1 cm, the commands at the
same plan times within 0.05 (95th percentile), every command finite and within the vehicles' tilt
and thrust limits, no callback error and no traceback, and no system id but the configured ones
anywhere in the flight log or the operator's messages.

The fuzz comes from other processes (each makes its datagrams from the seed while the clean flight
flies), paced to at most RATE_HZ and at most WINDOW datagrams ahead of what the ground station has
read, so that a slow machine slows the fuzz instead of overflowing socket buffers (a flood drops
genuine packets in the kernel too: that is a denial of service, not what this test is about).

Also here: pair configs, controller presets and identified models that are huge, deeply nested,
tagged or alias bombs are refused with one line naming the file, also through ``sim`` and
``check``. Ports 32500-32999.
"""

from __future__ import annotations

import asyncio
import multiprocessing
import re
import socket
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from loopback import Ports, fly_options, lockstep_sitl, natnet_mocap, run_bounded

from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.link.connection import MavConnection
from groundstation.log.flightlog import read_timeseries
from groundstation.mission import load_mission
from groundstation.mocap.natnet_source import NatNetSource
from groundstation.runtime.flight import fly
from groundstation.setup import resolve_setup

pytestmark = pytest.mark.mavlink

PORTS = Ports(api_bind=32580, api_remote=32540, gcs_bind=32590, gcs_remote=32550, natnet=32510)
SEED = 20261221
N_MAVLINK = 100_000
N_NATNET = 20_000
RATE_HZ = 20_000.0  # sent per second at most (the loop takes ~8 us per datagram) ...
WINDOW = 480  # ... and at most this many ahead of what it has read (~240 per socket; one holds ~270)

# long enough for the fuzzers to send everything while the vehicles fly: they are paced by what
# the ground station reads (~3,700 MAVLink datagrams a second on this 2-core machine, 100,000 in
# ~27 s), and a 35 s hold left a loaded machine a few seconds short
MISSION = """\
name: fuzz-hold
segments:
  - type: hold
    duration_s: 50.0
    position_m: [0.0, 0.0, 0.6]
"""


def _send_fuzz(kind: str, seed: int, n: int, aim: Any, go: Any, stop: Any, result: Any, handled: Any) -> None:
    """Child process: make ``n`` datagrams, wait for ``go``, send them round-robin, paced at
    RATE_HZ and never more than WINDOW ahead of what the ground station has handled (``handled``,
    a shared counter the parent keeps up to date), so that a slow machine slows the fuzz instead
    of overflowing the receive queues."""
    import fuzzgen

    data = fuzzgen.mavlink_datagrams(seed, n) if kind == "mavlink" else fuzzgen.natnet_datagrams(seed, n)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    targets: list[tuple[str, int]] = aim.get(True, 120.0)
    go.wait(120.0)
    if not targets or stop.is_set():  # the flight ended before the fuzz could start
        result.put(("done", 0, 0.0))
        return
    sent = errors = 0
    t0 = time.monotonic()
    base = handled.value
    for i, d in enumerate(data):
        while i - (handled.value - base) > WINDOW and not stop.is_set():
            time.sleep(0.002)
        if stop.is_set():  # the flight has ended
            break
        try:
            sock.sendto(d, targets[i % len(targets)])
            sent += 1
        except OSError:  # e.g. ICMP refused after the flight closed a port
            errors += 1
        if i % 200 == 199:
            ahead = t0 + (i + 1) / RATE_HZ - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
    sock.close()
    result.put(("done", sent, time.monotonic() - t0))


class Fuzzer:
    """The sending process; :meth:`start` when the targets listen, :meth:`finish` for (sent, seconds)."""

    def __init__(self, kind: str, n: int) -> None:
        ctx = multiprocessing.get_context("spawn")
        self.kind, self.n = kind, n
        self.go = ctx.Event()
        self.stop = ctx.Event()
        self.handled = ctx.Value("q", 0, lock=False)
        self.result = ctx.Queue()
        self.targets = ctx.Queue()
        self.ctx = ctx
        self.proc: Any = None
        self.started_at: float | None = None

    def launch(self) -> None:
        """Start the process: it makes its datagrams, then waits for :meth:`aim` and :meth:`start`."""
        self.proc = self.ctx.Process(
            target=_send_fuzz,
            args=(self.kind, SEED, self.n, self.targets, self.go, self.stop, self.result, self.handled),
            daemon=True,
        )
        self.proc.start()

    def aim(self, targets: list[tuple[str, int]]) -> None:
        self.targets.put(targets)

    def start(self) -> None:
        if self.started_at is None:
            self.started_at = time.monotonic()
            self.go.set()

    async def finish(self) -> tuple[int, float]:
        """Stop sending (if not done yet); how many were sent, in how long [s]."""
        self.stop.set()
        self.go.set()
        self.targets.put([])
        loop = asyncio.get_running_loop()
        tag, sent, seconds = await loop.run_in_executor(None, self.result.get, True, 60.0)
        assert tag == "done"
        self.proc.join(5.0)
        return sent, seconds

    def kill(self) -> None:
        if self.proc is not None and self.proc.is_alive():
            self.proc.kill()


def _udp_drops() -> str:
    """The kernel's UDP receive-buffer drop counter (diagnostics only)."""
    try:
        lines = Path("/proc/net/snmp").read_text().splitlines()
    except OSError:
        return "?"
    udp = [line.split() for line in lines if line.startswith("Udp:")]
    if len(udp) < 2 or "RcvbufErrors" not in udp[0]:
        return "?"
    return f"RcvbufErrors {udp[1][udp[0].index('RcvbufErrors')]}"


def _setup(tmp_path: Path) -> Any:
    (tmp_path / "m.yaml").write_text(MISSION, encoding="utf-8")
    return resolve_setup(
        load_pair_config(DEFAULT_LIVE_CONFIG), load_controller("adaptive"), load_mission(tmp_path / "m.yaml")
    )


async def _flight(
    setup: Any, log_dir: Path, fuzzers: list[Fuzzer], natnet_sources: list[Any], connections: list[Any]
) -> dict[str, Any]:
    """One flight on NatNet motion capture; the fuzzers start as soon as a vehicle link is up
    (pre-flight checks, OFFBOARD and arming happen under fuzz too)."""
    messages: list[str] = []
    first_connection, first_source = len(connections), len(natnet_sources)

    def handled(kind: str) -> int:
        """Fuzz datagrams the ground station has read from its sockets (what frees their buffers)."""
        if kind == "natnet":
            return sum(s.foreign_datagrams for s in natnet_sources[first_source:])
        return sum(c.foreign_datagrams for c in connections[first_connection:])

    async def track() -> None:
        while True:
            for f in fuzzers:
                f.handled.value = handled(f.kind)
            await asyncio.sleep(0.002)

    def on_message(text: str) -> None:
        messages.append(text)
        if "link up" in text or "connected" in text:  # the ground station's sockets are open
            for f in fuzzers:
                f.start()

    async with lockstep_sitl(setup, PORTS) as server:
        options = fly_options(setup, PORTS, log_dir, mocap=natnet_mocap(setup, PORTS))
        flying = asyncio.create_task(fly(options, on_message=on_message))
        tracking = asyncio.create_task(track())
        while len(natnet_sources) == first_source and not flying.done():
            await asyncio.sleep(0.01)
        if len(natnet_sources) > first_source:
            natnet = natnet_sources[-1]._cmd.get_extra_info("sockname")[:2]
            mavlink = [("127.0.0.1", PORTS.api_remote), ("127.0.0.1", PORTS.api_remote + 1)]
            for f in fuzzers:
                f.aim(mavlink if f.kind == "mavlink" else [natnet])
        report = await flying
        ended = time.monotonic()
        tracking.cancel()
        armed = [v.armed for v in server.vehicles]
    sent = {f.kind: await f.finish() for f in fuzzers}
    return {"report": report, "messages": messages, "armed": armed, "ended": ended, "sent": sent}


def _commands(log_dir: Path) -> dict[str, np.ndarray]:
    series = read_timeseries(log_dir)
    return {
        k: np.asarray(v, dtype=float)
        for k, v in series.items()
        if k.startswith(("cmd", "q_")) or k in ("t_s", "payload_error_norm_m")
    }


def _assert_commands_safe(cmds: dict[str, np.ndarray], setup: Any) -> None:
    """Every command sent finite and within the vehicle's tilt and thrust limits."""
    for i, vehicle in enumerate(setup.vehicle_models):
        roll, pitch, thrust = cmds[f"cmd{i}_roll_rad"], cmds[f"cmd{i}_pitch_rad"], cmds[f"cmd{i}_thrust_1"]
        assert np.all(np.isfinite(roll)) and np.all(np.isfinite(pitch)) and np.all(np.isfinite(thrust))
        tilt = np.degrees(np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0)))
        assert tilt.max() <= vehicle.max_tilt_deg + 1e-6, tilt.max()
        assert thrust.min() >= 0.0 and thrust.max() <= vehicle.max_thrust + 1e-9, (thrust.min(), thrust.max())


def _tracking_error_rms(run: dict[str, np.ndarray]) -> float:
    """RMS of the payload error (motion capture), else of the formation's position error |q - q_des| [m]."""
    err = run["payload_error_norm_m"]
    if not np.any(np.isfinite(err)):
        err = np.sqrt(sum((run[f"q_{a}_m"] - run[f"q_des_{a}_m"]) ** 2 for a in "xyz"))
    return float(np.sqrt(np.nanmean(err**2)))


def _assert_same_flight(clean: dict[str, np.ndarray], fuzzed: dict[str, np.ndarray]) -> None:
    """The fuzzed flight flew as the clean one: cycles, payload error and the commands at the same plan times."""
    n_clean, n_fuzzed = len(clean["t_s"]), len(fuzzed["t_s"])
    rms = [_tracking_error_rms(run) for run in (clean, fuzzed)]
    common, ia, ib = np.intersect1d(np.round(clean["t_s"], 6), np.round(fuzzed["t_s"], 6), return_indices=True)
    diffs = {
        k: float(np.nanpercentile(np.abs(fuzzed[k][ib] - clean[k][ia]), 95))
        for k in ("cmd0_thrust_1", "cmd1_thrust_1", "cmd0_roll_rad", "cmd0_pitch_rad")
    }
    print(f"cycles {n_clean} / {n_fuzzed}, payload error rms {rms}, p95 command differences {diffs}")
    assert abs(n_fuzzed - n_clean) <= 0.1 * n_clean, (n_clean, n_fuzzed)
    assert len(common) > 0.8 * n_clean
    assert rms[1] < 1.25 * rms[0] + 0.01, rms
    assert all(d < 0.05 for d in diffs.values()), diffs


def _assert_nothing_foreign(log_dir: Path, messages: list[str]) -> None:
    text = "\n".join(messages) + "\n" + (log_dir / "events.log").read_text(encoding="utf-8")
    assert "Traceback" not in text and "failed on" not in text, text
    sysids = {int(s) for s in re.findall(r"sysid\D{0,3}(\d+)", text)}
    assert sysids <= {1, 2}, sysids


@pytest.fixture(autouse=True)
def connections(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The MAVLink connections ``fly`` opens (for their counters)."""
    opened: list[Any] = []
    original = MavConnection.open

    async def open_(*args: Any, **kw: Any) -> Any:
        conn = await original(*args, **kw)
        on_datagram = conn.transport._on_datagram
        conn.foreign_datagrams = 0

        def counting(data: bytes, peer: tuple[str, int]) -> None:
            if peer[1] not in (PORTS.api_bind, PORTS.api_bind + 1):  # not from a simulated vehicle
                conn.foreign_datagrams += 1
            on_datagram(data, peer)

        conn.transport._on_datagram = counting
        opened.append(conn)
        return conn

    monkeypatch.setattr(MavConnection, "open", staticmethod(open_))
    return opened


@pytest.fixture
def natnet_capture(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The NatNet sources ``fly`` opens (to aim the NatNet fuzz at the socket it listens on)."""
    sources: list[Any] = []
    original = NatNetSource.connect

    async def connect(*args: Any, **kw: Any) -> Any:
        source = await original(*args, **kw)
        protocol = source._cmd.get_protocol()
        on_datagram = protocol.datagram_received
        source.foreign_datagrams = 0

        def counting(data: bytes, addr: tuple[Any, ...]) -> None:
            if addr[1] not in (PORTS.natnet, PORTS.natnet + 1):  # not from the simulator's NatNet server
                source.foreign_datagrams += 1
            on_datagram(data, addr)

        protocol.datagram_received = counting
        sources.append(source)
        return source

    monkeypatch.setattr(NatNetSource, "connect", staticmethod(connect))
    return sources


def test_hostile_datagrams_change_nothing(tmp_path: Path, natnet_capture: list[Any], connections: list[Any]) -> None:
    setup = _setup(tmp_path)
    fuzzers = [Fuzzer("mavlink", N_MAVLINK), Fuzzer("natnet", N_NATNET)]
    try:
        for f in fuzzers:  # each makes its datagrams (on the other core) while the clean flight flies
            f.launch()
        clean = run_bounded(_flight(setup, tmp_path / "clean", [], natnet_capture, connections), 120.0)
        n_clean_links = len(connections)
        fuzzed = run_bounded(_flight(setup, tmp_path / "fuzzed", fuzzers, natnet_capture, connections), 180.0)
    finally:
        for f in fuzzers:
            f.kill()
    stats = [(c.transport.stats, c.stats) for c in connections]
    for run in (clean, fuzzed):
        assert run["report"].outcome == "landed", (run["report"].reason, run["messages"][-8:], stats)
        assert run["armed"] == [False, False]
    # every datagram was sent while the flight was in the air ...
    assert fuzzed["sent"]["mavlink"][0] == N_MAVLINK and fuzzed["sent"]["natnet"][0] == N_NATNET, fuzzed["sent"]
    for f in fuzzers:
        assert f.started_at is not None and f.started_at + fuzzed["sent"][f.kind][1] < fuzzed["ended"]
    # ... and reached the ground station's sockets (the kernel may drop a few on a busy machine)
    links = stats[n_clean_links:]
    received = sum(c.foreign_datagrams for c in connections[n_clean_links:])
    print(f"fuzz: {fuzzed['sent']} (sent, seconds); MAVLink datagrams received {received}, kernel {_udp_drops()}")
    assert received > 0.95 * N_MAVLINK, stats
    assert natnet_capture[-1].foreign_datagrams > 0.95 * N_NATNET
    assert all(t.rx_dropped == 0 and c.callback_errors == 0 for t, c in links), links
    assert sum(c.rx_bad + c.rx_unknown for _, c in links) > 0.5 * N_MAVLINK
    assert natnet_capture[-1].stats.bad_packets > 0.3 * N_NATNET
    clean_cmds, fuzzed_cmds = _commands(tmp_path / "clean"), _commands(tmp_path / "fuzzed")
    _assert_commands_safe(fuzzed_cmds, setup)
    _assert_same_flight(clean_cmds, fuzzed_cmds)
    _assert_nothing_foreign(tmp_path / "fuzzed", fuzzed["messages"])


# -- hostile files: pair configs, controller presets, identified models, through the command line --

HOSTILE_FILES = {
    "huge": ("# padding\n" * 120_000, "too large"),
    "deep": ("description: " + "[" * 5000 + "]" * 5000 + "\n", "nested"),
    "deep-block": ("".join("  " * i + f"k{i}:\n" for i in range(60)) + "  " * 60 + "v: 1\n", "nested"),
    "python-tag": ("name: !!python/object/apply:os.system ['true']\n", "tag"),
    "local-tag": ("name: !pair x\n", "tag"),
    "alias-bomb": (
        "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n"
        + "".join(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]\n" for i in range(1, 7)),
        "aliases",
    ),
}


def _hostile(tmp_path: Path, kind: str) -> tuple[Path, str]:
    text, why = HOSTILE_FILES[kind]
    path = tmp_path / f"{kind}.yaml"
    path.write_text(text, encoding="utf-8")
    return path, why


@pytest.mark.parametrize("kind", sorted(HOSTILE_FILES))
def test_hostile_config_files_are_refused_in_one_line(tmp_path: Path, kind: str) -> None:
    from groundstation.config import load_controller_presets
    from groundstation.errors import InputError
    from groundstation.identify.fragment import load_model_fragment

    path, why = _hostile(tmp_path, kind)
    for loader in (load_pair_config, load_controller_presets, load_model_fragment):
        with pytest.raises(InputError) as info:
            loader(path)
        text = str(info.value)
        assert text.startswith(str(path)) and why in text and "\n" not in text, (loader.__name__, text)


@pytest.mark.parametrize("option", ["--config", "--model", "--controllers"])
@pytest.mark.parametrize("kind", ["huge", "python-tag", "alias-bomb"])
def test_hostile_files_on_the_command_line_end_in_one_red_line(tmp_path: Path, kind: str, option: str) -> None:
    from typer.testing import CliRunner

    from groundstation.cli import app

    path, why = _hostile(tmp_path, kind)
    mission = tmp_path / "m.yaml"
    mission.write_text(MISSION, encoding="utf-8")
    commands = [["sim", str(mission), "--quiet"]] + ([["check", str(mission)]] if option != "--controllers" else [])
    for command in commands:
        result = CliRunner().invoke(app, [*command, option, str(path)])
        assert result.exit_code == 2, (command, result.output)
        assert "Traceback" not in result.output and str(path) in result.output and why in result.output
        assert result.output.count("error:") == 1


def test_many_senders_do_not_grow_the_ground_stations_memory() -> None:
    """A flood from 10,000 source addresses: per-peer parsers and remembered peers stay bounded,
    and the genuine vehicle (the latest sender) is still answered."""
    import fuzzgen

    from groundstation.link.connection import MAX_PARSERS
    from groundstation.link.transport import MAX_PEERS, Datagram, UdpInTransport, parse_connection_string

    now = [0.0]
    transport = UdpInTransport(parse_connection_string("udpin:127.0.0.1:32999"), clock=lambda: now[0])
    conn = MavConnection(transport, heartbeat_rate_hz=0.0)
    data = fuzzgen.mavlink_datagrams(SEED, 2000)
    for i in range(10_000):
        now[0] += 1e-4
        peer = ("10.0.0.1", 1024 + i)
        transport._on_datagram(b"\x00", peer)
        conn.feed(Datagram(data[i % len(data)], peer, now[0]))
    assert len(conn._parsers) <= MAX_PARSERS
    assert len(transport._peers) <= MAX_PEERS
    transport._on_datagram(b"\x00", ("127.0.0.1", PORTS.api_bind))
    assert transport.peers[-1] == ("127.0.0.1", PORTS.api_bind)
