"""Loopback tests of the PX4-compatible simulator over real UDP, with raw pymavlink objects."""

from __future__ import annotations

import asyncio
import math
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from sitl.px4 import FlightMode, Link, SitlOptions, SitlServer
from sitl.px4.testing import GcsCodec

pytestmark = pytest.mark.mavlink

BASE = 34500  # non-default ports: API 34580+i -> 34540+i, GCS 34570+i -> 34550


def options(**kw) -> SitlOptions:
    base = dict(
        api_bind_base_port=BASE + 80,
        api_remote_base_port=BASE + 40,
        gcs_bind_base_port=BASE + 70,
        gcs_remote_port=BASE + 50,
        physics="point_mass",
    )
    base.update(kw)
    return SitlOptions(**base)


class Client(asyncio.DatagramProtocol):
    """A minimal ground-station socket: collects decoded messages with their source address."""

    def __init__(self) -> None:
        self.codec = GcsCodec()
        self.messages: list[tuple[object, tuple[str, int]]] = []
        self.event = asyncio.Event()
        self.transport = None

    def connection_made(self, transport) -> None:
        self.transport = transport

    def datagram_received(self, data, addr) -> None:
        for m in self.codec.decode(data):
            self.messages.append((m, addr))
        self.event.set()

    def send(self, msg, addr) -> None:
        self.transport.sendto(self.codec.encode(msg), addr)

    def raw(self, data: bytes, addr) -> None:
        self.transport.sendto(data, addr)

    def of(self, mtype, sysid=None):
        return [
            (m, a) for m, a in self.messages if m.get_type() == mtype and (sysid is None or m.get_srcSystem() == sysid)
        ]

    async def wait_for(self, pred, timeout=3.0, after=0):
        t_end = time.monotonic() + timeout
        start = after
        while time.monotonic() < t_end:
            for m, _a in self.messages[start:]:
                if pred(m):
                    return m
            start = len(self.messages)
            self.event.clear()
            try:
                await asyncio.wait_for(self.event.wait(), max(0.01, t_end - time.monotonic()))
            except TimeoutError:
                break
        raise AssertionError("timed out waiting for a message")

    def close(self):
        self.transport.close()


async def client(port: int | None = None) -> Client:
    loop = asyncio.get_running_loop()
    _, proto = await loop.create_datagram_endpoint(Client, local_addr=("127.0.0.1", port or 0))
    return proto


def cmd(c: int, *params, target_system=1):
    p = list(params) + [math.nan] * (7 - len(params))
    return mavlink.MAVLink_command_long_message(target_system, 1, c, 0, *p)


async def test_endpoints_ports_heartbeats_and_reply_address():
    async with SitlServer(options()) as sim:
        api0, api1, gcs = await client(BASE + 40), await client(BASE + 41), await client(BASE + 50)
        try:
            hb0 = await api0.wait_for(lambda m: m.get_type() == "HEARTBEAT")
            hb1 = await api1.wait_for(lambda m: m.get_type() == "HEARTBEAT")
            await gcs.wait_for(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 2)
            assert (hb0.get_srcSystem(), hb0.get_srcComponent(), hb1.get_srcSystem()) == (1, 1, 2)
            assert hb0.autopilot == mavlink.MAV_AUTOPILOT_PX4 and hb0.custom_mode == FlightMode.AUTO_LOITER.custom_mode
            assert api0.of("HEARTBEAT")[0][1] == ("127.0.0.1", BASE + 80)  # sent from 14580+i
            assert gcs.of("HEARTBEAT", 1)[0][1] == ("127.0.0.1", BASE + 70)  # GCS link from 18570+i
            assert not api0.of("HEARTBEAT", 2)  # instance 1 talks to its own port
            # a client on another (ephemeral) port: the vehicle answers there from now on (PX4)
            other = await client()
            try:
                other.send(cmd(400, 1), ("127.0.0.1", BASE + 80))
                ack = await other.wait_for(lambda m: m.get_type() == "COMMAND_ACK")
                assert ack.result == mavlink.MAV_RESULT_ACCEPTED and (ack.target_system, ack.target_component) == (
                    245,
                    190,
                )
                await other.wait_for(lambda m: m.get_type() == "ATTITUDE")
                n_before = len(api0.of("ATTITUDE"))
                await asyncio.sleep(0.2)
                assert len(api0.of("ATTITUDE")) - n_before <= 1  # the default remote no longer gets it
            finally:
                other.close()
            assert sim.vehicles[0].armed
        finally:
            for c in (api0, api1, gcs):
                c.close()


async def test_malformed_input_is_counted_and_ignored():
    async with SitlServer(options(gcs_link=False, vehicles=1)) as sim:
        c = await client(BASE + 40)
        try:
            addr = ("127.0.0.1", BASE + 80)
            good = c.codec.encode(cmd(511, 30, 20000))
            corrupt = bytearray(good)
            corrupt[-1] ^= 0xFF  # bad CRC
            for junk in (b"", b"\x00", b"hello world", bytes(corrupt), good[:7], b"\xfd" * 300, good[:-3] + good):
                c.raw(junk, addr)
            c.send(cmd(400, 1), addr)
            ack = await c.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == 400)
            assert ack.result == mavlink.MAV_RESULT_ACCEPTED
            stats = sim.links[0][Link.API].stats
            assert stats.malformed_in >= 4 and stats.handler_errors == 0
        finally:
            c.close()


async def test_param_list_over_udp():
    async with SitlServer(options(gcs_link=False, vehicles=2)) as sim:
        c = await client(BASE + 41)
        try:
            c.send(mavlink.MAVLink_param_request_list_message(2, 1), ("127.0.0.1", BASE + 81))
            first = await c.wait_for(lambda m: m.get_type() == "PARAM_VALUE")
            await c.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and m.param_index == first.param_count - 1)
            values = [m for m, _ in c.of("PARAM_VALUE")]
            assert sorted(m.param_index for m in values) == list(range(first.param_count))
            assert all(m.get_srcSystem() == 2 for m in values)
            assert len(sim.vehicles[1].params) == first.param_count
        finally:
            c.close()


async def test_lockstep_advances_one_period_per_setpoint():
    opts = options(gcs_link=False, vehicles=1, lockstep=True, control_period_s=0.01)
    async with SitlServer(opts) as sim:
        c = await client(BASE + 40)
        addr = ("127.0.0.1", BASE + 80)
        try:

            def sp(thrust=0.55):
                return mavlink.MAVLink_set_attitude_target_message(
                    0, 1, 1, 7, [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], 0, 0, 0, thrust
                )

            # not in lockstep yet (disarmed): real time while we stream, switch and arm
            for _ in range(20):
                c.send(sp(), addr)
                await asyncio.sleep(0.02)
            c.send(cmd(176, 1, 6, 0), addr)
            c.send(cmd(400, 1), addr)
            await c.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == 400)
            assert sim.vehicles[0].armed and sim.vehicles[0].nav_mode is FlightMode.OFFBOARD
            # lockstep handshake: one setpoint, then wait for the next ATTITUDE (100 Hz = one per period)
            n = 300
            t_sim0 = sim.backend.t_s
            adv0 = sim.lockstep_advances
            wall0 = time.monotonic()
            last = None
            for _ in range(n):
                seen = len(c.messages)
                c.send(sp(), addr)
                last = await c.wait_for(lambda m: m.get_type() == "ATTITUDE", timeout=1.0, after=seen)
            wall = time.monotonic() - wall0
            print(f"lockstep: {n} setpoints, sim {sim.backend.t_s - t_sim0:.3f} s in {wall:.3f} s wall")
            advanced = sim.backend.t_s - t_sim0
            assert sim.lockstep_advances - adv0 == pytest.approx(n, abs=3)
            assert advanced == pytest.approx(n * 0.01, abs=0.05)
            assert wall < n * 0.01  # faster than real time
            assert last.time_boot_ms / 1000 == pytest.approx(sim.backend.t_s, abs=0.02)
            # stream stops: back to real time, COM_OF_LOSS_T fallback (Hold) happens in ~1 s
            await asyncio.sleep(1.5)
            assert sim.vehicles[0].nav_mode is FlightMode.AUTO_LOITER
        finally:
            c.close()


def test_cli_main_runs_and_rejects_bad_input():
    from sitl.px4.server import main

    ports = ["--api-port", str(BASE + 180), "--api-remote-port", str(BASE + 140), "--no-gcs-link"]
    t0 = time.monotonic()
    assert main(["--duration", "0.3", "--physics", "point_mass", *ports]) == 0
    assert time.monotonic() - t0 < 5
    with pytest.raises(SystemExit) as exc:
        main(["--param", "NO_SUCH_PARAM=1", "--duration", "0.1", *ports])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["--speed", "-1"])
    assert exc.value.code == 2


async def test_a_busy_simulator_still_answers_at_once():
    """Ticks that take longer than their period (a loaded machine) must not starve the event loop:
    the simulator rests between them, so a command's ACK and the telemetry of a client sharing
    the loop are not held in the socket buffers (seconds late, before the rest)."""
    opts = options(gcs_link=False, vehicles=2, speed=4.0)
    async with SitlServer(opts) as sim:
        period_wall = opts.control_period_s / opts.speed
        advance = sim._advance
        turns = [0]  # passes of another task on the loop
        run = {"last_turns": -1, "without_a_turn": 0, "longest": 0}

        def slow_advance() -> None:
            advance()
            run["without_a_turn"] = run["without_a_turn"] + 1 if turns[0] == run["last_turns"] else 0
            run["last_turns"] = turns[0]
            run["longest"] = max(run["longest"], run["without_a_turn"])
            if run["longest"] < 20:  # (a starving loop would never end the test: stop overrunning)
                time.sleep(1.5 * period_wall)  # every tick overruns its period

        async def other_task() -> None:
            while True:
                turns[0] += 1
                await asyncio.sleep(0)

        sim._advance = slow_advance  # type: ignore[method-assign]
        other = asyncio.get_running_loop().create_task(other_task())
        clients = [await client(BASE + 40), await client(BASE + 41)]
        try:
            for c in clients:
                await c.wait_for(lambda m: m.get_type() == "HEARTBEAT")
            await asyncio.sleep(1.0)  # the telemetry of both vehicles flowing, the clock behind
            latencies = []
            for k in range(6):
                c = clients[k % 2]
                seen = len(c.messages)
                t0 = time.monotonic()
                c.send(cmd(512, 148, target_system=1 + k % 2), ("127.0.0.1", BASE + 80 + k % 2))  # AUTOPILOT_VERSION
                await c.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == 512, after=seen)
                latencies.append(time.monotonic() - t0)
            assert run["longest"] < 20, run  # ticks back to back, nothing else ran between them
            latencies.sort()
            assert latencies[len(latencies) // 2] < 0.15, latencies  # one overrun tick is ~4 ms
        finally:
            other.cancel()
            for c in clients:
                c.close()
