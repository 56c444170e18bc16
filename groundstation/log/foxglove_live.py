"""A live flight in Foxglove: the messages of ``flight.mcap`` served over the Foxglove WebSocket.

:class:`FoxgloveLiveSink` is a LogSink (``append``, ``event``, ``close``) for ``fly --foxglove``
and ``sim --realtime --foxglove``: it starts the foxglove-sdk WebSocket server (bound to
127.0.0.1 unless told otherwise) on a context of its own and publishes every row through the same
mapping as :class:`groundstation.log.mcap.McapSink` (:class:`groundstation.log.mcap.FoxglovePublisher`),
so the live view and the file show the same channels. A message is built only while a client
subscribes to its channel, so with nobody connected a row costs a few channel checks. The server
tells clients the flight's time (the plan clock, the same log times as the file) at the scene rate.

Connect Foxglove to ``ws://127.0.0.1:8765`` (Open connection > Foxglove WebSocket).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from groundstation.core.params import PayloadGeometry
from groundstation.log.flightlog import Column
from groundstation.log.mcap import SCENE_RATE_HZ, FoxglovePublisher, next_slot

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765


class FoxgloveLiveSink:
    """Serve a flight live to Foxglove (WebSocket server of foxglove-sdk).

    ``columns``: the log's columns (looked up by name). ``geometry``: the bar length for the scene.
    ``host``/``port``: where the server listens (``port=0``: a free port, see :attr:`port`).
    Raises ``OSError`` with the address when the port cannot be bound.
    """

    def __init__(
        self,
        columns: Sequence[Column],
        *,
        geometry: PayloadGeometry | None = None,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        scene_rate_hz: float = SCENE_RATE_HZ,
        name: str = "groundstation",
    ) -> None:
        import foxglove
        from foxglove.websocket import Capability

        self._context = foxglove.Context()
        self._publisher = FoxglovePublisher(
            columns, self._context, geometry=geometry, scene_rate_hz=scene_rate_hz, only_subscribed=True
        )
        try:
            self._server: Any = foxglove.start_server(
                name=name, host=host, port=port, context=self._context, capabilities=[Capability.Time]
            )
        except Exception as exc:  # the SDK raises its own error type for a busy port
            raise OSError(f"Foxglove server: cannot listen on {host}:{port}: {exc}") from exc
        self.host = host
        self._closed = False
        self._next_time_ns = 0
        self._time_period_ns = int(1e9 / scene_rate_hz) if scene_rate_hz > 0 else 0

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self._server.port)

    @property
    def url(self) -> str:
        """``ws://host:port`` to give to Foxglove."""
        return f"ws://{self.host}:{self.port}"

    def append(self, row: Sequence[float]) -> None:
        """Publish one control cycle (values in the order of the columns)."""
        if self._closed:
            return
        self._publisher.publish_row(row)
        now = self._publisher.last_log_time_ns
        if now >= self._next_time_ns:
            self._next_time_ns = next_slot(now, self._time_period_ns)
            self._server.broadcast_time(now)

    def event(self, t_s: float, text: str) -> None:
        """Publish an operator event at plan-clock time ``t_s`` [s] on ``/events``."""
        if not self._closed:
            self._publisher.publish_event(t_s, text)

    def close(self) -> None:
        """Stop the server (clients are disconnected); idempotent."""
        if not self._closed:
            self._closed = True
            self._server.stop()

    def __enter__(self) -> FoxgloveLiveSink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
