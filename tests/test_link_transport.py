"""Connection strings and the byte transports (real sockets on 127.0.0.1, a pty for serial)."""

from __future__ import annotations

import asyncio
import os
import socket

import pytest
from pymavlink.dialects.v20 import common as mavlink

from groundstation.link.connection import MavConnection
from groundstation.link.errors import ConnectionStringError, TransportClosed
from groundstation.link.transport import (
    ConnectionSpec,
    SerialTransport,
    TcpTransport,
    UdpInTransport,
    UdpOutTransport,
    open_transport,
    parse_connection_string,
)

pytestmark = pytest.mark.mavlink


@pytest.mark.parametrize(
    "text, expected",
    [
        ("udpin:0.0.0.0:14540", ("udpin", "0.0.0.0", 14540, "", 0)),
        ("udpin://0.0.0.0:14541", ("udpin", "0.0.0.0", 14541, "", 0)),
        ("udp://:14540", ("udpin", "0.0.0.0", 14540, "", 0)),
        ("udp:127.0.0.1:14550", ("udpin", "127.0.0.1", 14550, "", 0)),
        ("udpin:127.0.0.1:0", ("udpin", "127.0.0.1", 0, "", 0)),
        ("udpout:127.0.0.1:14580", ("udpout", "127.0.0.1", 14580, "", 0)),
        ("UDPOUT:localhost:18570", ("udpout", "localhost", 18570, "", 0)),
        ("tcp:192.168.1.10:5760", ("tcp", "192.168.1.10", 5760, "", 0)),
        ("tcp://sitl.local:5760", ("tcp", "sitl.local", 5760, "", 0)),
        ("serial:/dev/ttyUSB0:921600", ("serial", "", 0, "/dev/ttyUSB0", 921600)),
        (
            "serial:/dev/serial/by-id/usb-3D_Robotics-if00:57600",
            ("serial", "", 0, "/dev/serial/by-id/usb-3D_Robotics-if00", 57600),
        ),
        ("  udpin:0.0.0.0:14540  ", ("udpin", "0.0.0.0", 14540, "", 0)),
    ],
)
def test_parse_good_connection_strings(text, expected):
    spec = parse_connection_string(text)
    assert (spec.kind, spec.host, spec.port, spec.device, spec.baud) == expected
    assert isinstance(spec, ConnectionSpec)


@pytest.mark.parametrize(
    "text, why",
    [
        ("", "empty"),
        ("14540", "no 'kind:' prefix"),
        ("/dev/ttyUSB0", "no 'kind:' prefix"),
        ("udpx:0.0.0.0:14540", "unknown kind"),
        ("udpin:0.0.0.0", "missing ':PORT'"),
        ("udpin:0.0.0.0:port", "not a number"),
        ("udpin:0.0.0.0:70000", "out of range"),
        ("udpout::14580", "missing host"),
        ("udpout:127.0.0.1:0", "port 0"),
        ("tcp:host name:5760", "not a host"),
        ("serial:/dev/ttyUSB0", "missing baud"),
        ("serial:/dev/ttyUSB0:fast", "not a number"),
        ("serial:/dev/ttyUSB0:12345", "not supported"),
    ],
)
def test_parse_bad_connection_strings_name_the_string(text, why):
    with pytest.raises(ConnectionStringError) as err:
        parse_connection_string(text)
    msg = str(err.value)
    assert repr(text.strip()) in msg or repr(text) in msg
    assert why in msg
    assert "udpin:HOST:PORT" in msg  # says what is accepted
    assert isinstance(err.value, ValueError)


async def test_udpin_udpout_loopback_and_reply_to_sender():
    server = await open_transport("udpin:127.0.0.1:0")
    assert isinstance(server, UdpInTransport)
    host, port = server.local_address
    client = await open_transport(f"udpout:{host}:{port}")
    assert isinstance(client, UdpOutTransport)
    try:
        assert not server.send(b"nobody yet")  # no peer has spoken: dropped and counted
        assert server.stats.tx_dropped == 1
        assert client.send(b"hello")
        got = await asyncio.wait_for(server.recv(), 2.0)
        assert got.data == b"hello" and got.peer == client.local_address and got.t_rx_s > 0
        assert server.peers == [client.local_address]
        assert server.send(b"answer")  # to the last sender
        back = await asyncio.wait_for(client.recv(), 2.0)
        assert back.data == b"answer"
    finally:
        await client.close()
        await server.close()
    with pytest.raises(TransportClosed):
        await server.recv()


async def test_udpin_answers_each_peer_separately():
    server = await open_transport("udpin:127.0.0.1:0")
    host, port = server.local_address
    a = await open_transport(f"udpout:{host}:{port}")
    b = await open_transport(f"udpout:{host}:{port}")
    try:
        a.send(b"a")
        b.send(b"b")
        peers = {(await asyncio.wait_for(server.recv(), 2.0)).peer for _ in range(2)}
        assert peers == {a.local_address, b.local_address}
        server.send(b"only-b", b.local_address)
        assert (await asyncio.wait_for(b.recv(), 2.0)).data == b"only-b"
        server.send(b"all")
        assert (await asyncio.wait_for(a.recv(), 2.0)).data == b"all"
        assert (await asyncio.wait_for(b.recv(), 2.0)).data == b"all"
    finally:
        for t in (a, b, server):
            await t.close()


async def test_udpin_busy_port_error_names_the_string():
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", 0))
    port = blocker.getsockname()[1]
    try:
        with pytest.raises(OSError, match=f"udpin:127.0.0.1:{port}"):
            await open_transport(f"udpin:127.0.0.1:{port}")
    finally:
        blocker.close()


async def test_udpout_to_nobody_does_not_raise():
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()  # nothing listens there now
    t = await open_transport(f"udpout:127.0.0.1:{port}")
    try:
        for _ in range(3):
            t.send(b"x")
            await asyncio.sleep(0.01)
        assert t.stats.tx_packets + t.stats.tx_dropped == 3  # ICMP refusals are counted, never raised
    finally:
        await t.close()


async def test_tcp_client_exchanges_and_reconnects():
    received: asyncio.Queue[bytes] = asyncio.Queue()
    writers: list[asyncio.StreamWriter] = []

    async def handle(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        writers.append(writer)
        writer.write(b"welcome")
        await writer.drain()
        data = await reader.read(100)
        if data:
            await received.put(data)

    server = await asyncio.start_server(handle, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    t = await open_transport(f"tcp:127.0.0.1:{port}")
    assert isinstance(t, TcpTransport)
    try:
        await t.wait_connected(2.0)
        assert (await asyncio.wait_for(t.recv(), 2.0)).data == b"welcome"
        assert t.send(b"ping")
        assert await asyncio.wait_for(received.get(), 2.0) == b"ping"
        writers[0].close()  # server drops the link: the transport reconnects
        assert (await asyncio.wait_for(t.recv(), 3.0)).data == b"welcome"
        assert t.stats.reconnects == 1
    finally:
        await t.close()
        server.close()
        await server.wait_closed()


async def test_serial_over_a_pty():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    t = await open_transport(f"serial:{path}:921600")
    assert isinstance(t, SerialTransport)
    try:
        os.write(master, b"from-vehicle")
        got = await asyncio.wait_for(t.recv(), 2.0)
        assert got.data == b"from-vehicle" and got.peer is None
        assert t.send(b"from-gcs")
        await asyncio.sleep(0.05)
        assert os.read(master, 100) == b"from-gcs"
    finally:
        await t.close()
        os.close(master)
        os.close(slave)


async def test_serial_missing_device_error_names_the_string():
    with pytest.raises(OSError, match="serial:/dev/does-not-exist:57600"):
        await open_transport("serial:/dev/does-not-exist:57600")


async def test_connection_skips_malformed_bytes_and_keeps_going():
    conn = await MavConnection.open("udpin:127.0.0.1:0", heartbeat_rate_hz=0)
    host, port = conn.transport.local_address
    got = []
    conn.subscribe(None, lambda m, t: got.append(m.get_type()))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    good = mavlink.MAVLink_heartbeat_message(2, 12, 1, 0, 3, 3).pack(mav)
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    try:
        for pkt in (b"\x00\x01garbage", bytes(bad_crc), b"\xfd\x09\x00", os.urandom(300), good):
            tx.sendto(pkt, (host, port))
        for _ in range(100):
            if got:
                break
            await asyncio.sleep(0.01)
        assert got == ["HEARTBEAT"]
        assert conn.stats.rx_bad >= 2
    finally:
        tx.close()
        await conn.close()


async def test_connection_subscriber_errors_are_contained():
    conn = await MavConnection.open("udpin:127.0.0.1:0", heartbeat_rate_hz=0)
    host, port = conn.transport.local_address
    got = []

    def broken(m, t):
        raise RuntimeError("boom")

    conn.subscribe(1, broken)
    conn.subscribe(1, lambda m, t: got.append(m))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    try:
        for _ in range(2):
            tx.sendto(mavlink.MAVLink_heartbeat_message(2, 12, 1, 0, 3, 3).pack(mav), (host, port))
        for _ in range(100):
            if len(got) == 2:
                break
            await asyncio.sleep(0.01)
        assert len(got) == 2 and conn.stats.callback_errors == 2
    finally:
        tx.close()
        await conn.close()
