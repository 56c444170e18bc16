"""The live Foxglove view (``groundstation/log/foxglove_live.py``): a WebSocket client connects to
the sink's server on 127.0.0.1, sees the channels advertised, subscribes, and receives the rows
fed to the sink; NaN rows do not break it; the server stops on close.

The client is a few lines of RFC 6455 over a socket (no third-party WebSocket package is
installed), speaking the Foxglove WebSocket protocol (subprotocol ``foxglove.sdk.v1``): text frames
are JSON (``serverInfo``, ``advertise``, ``subscribe``), binary frames start with an opcode byte
(1: message data, then the subscription id and the log time, little-endian).
"""

from __future__ import annotations

import base64
import json
import math
import os
import socket
import struct
import time
from collections.abc import Iterator
from typing import Any

import pytest

from groundstation.log.flightlog import Column
from groundstation.log.foxglove_live import FoxgloveLiveSink
from groundstation.log.records import control_columns

LIVE = control_columns(("a1", "b1"), truth=False)
WAIT_S = 20.0  # generous: a shared, slow machine


class FoxgloveClient:
    """A minimal Foxglove WebSocket client (blocking socket, tests only)."""

    def __init__(self, port: int, *, timeout_s: float = WAIT_S) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=timeout_s)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            (
                f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
            ).encode()
        )
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            self._fill()
        head, self.buf = self.buf.split(b"\r\n\r\n", 1)
        self.status = head.split(b"\r\n", 1)[0].decode()

    def _fill(self) -> None:
        chunk = self.sock.recv(65536)
        if not chunk:
            raise ConnectionError("server closed the connection")
        self.buf += chunk

    def _read(self, n: int) -> bytes:
        while len(self.buf) < n:
            self._fill()
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def recv(self) -> tuple[int, bytes]:
        """(opcode, payload) of the next data or close frame; pings are answered."""
        parts: list[bytes] = []
        first = 0
        while True:
            b0, b1 = self._read(2)
            op, n = b0 & 0x0F, b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            payload = self._read(n)
            if op == 0x9:
                self._send(0xA, payload)
                continue
            if op == 0x8:
                return op, payload
            first = op or first
            parts.append(payload)
            if b0 & 0x80:
                return first, b"".join(parts)

    def _send(self, op: int, data: bytes) -> None:
        mask = os.urandom(4)
        n = len(data)
        head = bytes([0x80 | op]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def send_json(self, obj: dict[str, Any]) -> None:
        self._send(0x1, json.dumps(obj).encode())

    def json_until(self, op: str) -> dict[str, Any]:
        """The next JSON message with ``op``."""
        while True:
            kind, data = self.recv()
            if kind == 0x1 and json.loads(data)["op"] == op:
                return dict(json.loads(data))
            if kind == 0x8:
                raise ConnectionError("closed")

    def messages(self) -> Iterator[tuple[int, int, bytes]]:
        """(subscription id, log time, payload) of message-data frames, until the socket times out."""
        try:
            while True:
                kind, data = self.recv()
                if kind == 0x8:
                    return
                if kind == 0x2 and data[0] == 1:
                    sub, log_time = struct.unpack_from("<IQ", data, 1)
                    yield sub, log_time, data[13:]
        except (TimeoutError, ConnectionError, OSError):
            return

    def close(self) -> None:
        self.sock.close()


def _row(columns: list[Column], **values: float) -> list[float]:
    return [float(values.get(c.name, 0.0)) for c in columns]


@pytest.fixture
def sink() -> Iterator[FoxgloveLiveSink]:
    s = FoxgloveLiveSink(LIVE, port=0)  # a free port on 127.0.0.1
    yield s
    s.close()


def _subscribe_all(client: FoxgloveClient) -> dict[int, str]:
    """Subscribe to every advertised channel; subscription id -> topic."""
    info = client.json_until("serverInfo")
    assert "time" in info["capabilities"]
    channels = client.json_until("advertise")["channels"]
    subs = {k + 1: ch for k, ch in enumerate(channels)}
    client.send_json({"op": "subscribe", "subscriptions": [{"id": k, "channelId": ch["id"]} for k, ch in subs.items()]})
    return {k: ch["topic"] for k, ch in subs.items()}


def _wait_subscribed(sink: FoxgloveLiveSink, topic_channel: Any) -> None:
    deadline = time.monotonic() + WAIT_S
    while not topic_channel.has_sinks():
        assert time.monotonic() < deadline, "the subscription never reached the server"
        time.sleep(0.01)


def test_rows_reach_a_client(sink: FoxgloveLiveSink) -> None:
    assert sink.url == f"ws://127.0.0.1:{sink.port}"
    client = FoxgloveClient(sink.port)
    try:
        assert client.status.startswith("HTTP/1.1 101")
        topics = _subscribe_all(client)
        assert {
            "/tf",
            "/vehicle0/pose",
            "/payload/pose",
            "/scene",
            "/errors",
            "/commands",
            "/parameters",
            "/events",
        } <= set(topics.values())
        assert "/tensions" not in topics.values()  # a live log has no tensions
        _wait_subscribed(sink, sink._publisher.errors)
        n = 30
        nan = math.nan
        for k in range(n):
            payload = dict(payload_x_m=nan, payload_y_m=nan, payload_z_m=nan) if k % 3 == 0 else {}
            sink.append(_row(LIVE, t_s=0.02 * k, v0_x_m=float(k), payload_des_x_m=1.0, **payload))
        sink.event(0.5, "segment 1: hold")
        client.sock.settimeout(2.0)  # the end of the stream: no more frames for 2 s
        got: dict[str, list[tuple[int, bytes]]] = {}
        for sub, log_time, data in client.messages():
            got.setdefault(topics[sub], []).append((log_time, data))
            if len(got.get("/events", ())) and len(got.get("/tf", ())) == n:
                break
        assert len(got["/tf"]) == n
        assert [t for t, _ in got["/tf"]] == [round(0.02 * k * 1e9) for k in range(n)]
        assert len(got["/payload/pose"]) == n - len(range(0, n, 3))  # NaN rows: no pose
        errors = [json.loads(d) for _, d in got["/errors"]]
        assert errors[0]["x_m"] is None and errors[1]["x_m"] == 1.0
        assert got["/events"][0][1].find(b"segment 1: hold") >= 0
    finally:
        client.close()


def test_without_clients_append_is_cheap_and_close_stops_the_server() -> None:
    s = FoxgloveLiveSink(LIVE, port=0)
    port = s.port
    for k in range(100):
        s.append(_row(LIVE, t_s=0.01 * k, payload_x_m=math.nan))
    s.event(1.0, "no one listens")
    assert not s._publisher.tf.has_sinks()
    s.close()
    s.close()  # idempotent
    s.append(_row(LIVE, t_s=2.0))  # ignored after close
    with pytest.raises(OSError):
        FoxgloveClient(port, timeout_s=2.0).recv()


def test_busy_port_is_one_clear_error(sink: FoxgloveLiveSink) -> None:
    with pytest.raises(OSError, match=f"127.0.0.1:{sink.port}"):
        FoxgloveLiveSink(LIVE, port=sink.port)
