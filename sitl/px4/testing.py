"""Helpers for tests of the PX4-compatible endpoint (and of code that talks to it).

* :class:`GcsCodec` - build messages "as sent by" a ground station (encoded then decoded, so
  ``get_srcSystem()`` and the wire format are real) and decode vehicle output.
* :class:`VehicleHarness` - one or more :class:`Px4Vehicle` on a :class:`PointMassBackend`,
  stepped exactly as the server steps them, without sockets or clocks.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from ..rotations import quat_from_euler
from . import frames
from .backend import PhysicsBackend, PointMassBackend
from .interfaces import Link, MavMessage, Outgoing, VehicleConfig, VehicleTruth
from .vehicle import Px4Vehicle


class _Sink:
    def __init__(self) -> None:
        self.data = b""

    def write(self, b: bytes) -> None:
        self.data = b


class GcsCodec:
    """Encode as system ``sysid``/``compid`` (MAVSDK's GCS: 245/190) and decode."""

    def __init__(self, sysid: int = 245, compid: int = 190) -> None:
        self._sink = _Sink()
        self._enc = mavlink.MAVLink(self._sink, srcSystem=sysid, srcComponent=compid)
        self._dec = mavlink.MAVLink(None)
        self._dec.robust_parsing = True

    def encode(self, msg: MavMessage) -> bytes:
        self._enc.send(msg)
        return self._sink.data

    def decode(self, data: bytes) -> list[MavMessage]:
        return self._dec.parse_buffer(data) or []

    def wire(self, msg: MavMessage) -> MavMessage:
        """``msg`` as the vehicle receives it: packed by this sender, parsed back."""
        return self.decode(self.encode(msg))[0]

    def command_long(
        self, command: int, *params: float, target_system: int = 1, target_component: int = 1
    ) -> MavMessage:
        p = list(params) + [math.nan] * (7 - len(params))
        return self.wire(mavlink.MAVLink_command_long_message(target_system, target_component, command, 0, *p))

    def attitude_target(
        self,
        roll_rad: float = 0.0,
        pitch_rad: float = 0.0,
        yaw_rad: float = 0.0,
        thrust: float = 0.5,
        *,
        target_system: int = 1,
        target_component: int = 1,
        type_mask: int = 7,
    ) -> MavMessage:
        """SET_ATTITUDE_TARGET from an ENU/FLU attitude (converted with :mod:`sitl.px4.frames`)."""
        q = frames.quat_enu_flu_to_ned_frd(quat_from_euler(roll_rad, pitch_rad, yaw_rad))
        return self.wire(
            mavlink.MAVLink_set_attitude_target_message(
                0, target_system, target_component, type_mask, [float(c) for c in q], 0.0, 0.0, 0.0, thrust
            )
        )


def of_type(outs: Iterable[Outgoing], mtype: str, link: Link | None = None) -> list[MavMessage]:
    return [o.msg for o in outs if o.msg.get_type() == mtype and (link is None or o.link is link)]


def acks(outs: Iterable[Outgoing], command: int | None = None) -> list[int]:
    return [m.result for m in of_type(outs, "COMMAND_ACK") if command is None or m.command == command]


def texts(outs: Iterable[Outgoing], link: Link = Link.API) -> list[str]:
    return [m.text for m in of_type(outs, "STATUSTEXT", link)]


class VehicleHarness:
    """Vehicles + physics stepped like :class:`~sitl.px4.server.SitlServer` does, in simulated time."""

    def __init__(
        self,
        configs: Sequence[VehicleConfig] = (VehicleConfig(0),),
        *,
        backend: PhysicsBackend | None = None,
        control_period_s: float = 0.01,
    ) -> None:
        self.backend = backend or PointMassBackend([(1.0 * i, 0.0, 0.0) for i in range(len(configs))])
        self.vehicles = [Px4Vehicle(c, boot_s=self.backend.t_s) for c in configs]
        self.steps = max(1, int(round(control_period_s / self.backend.dt_s)))
        self.outputs: list[list[Outgoing]] = [[] for _ in configs]
        self._sync()

    @property
    def t_s(self) -> float:
        return self.backend.t_s

    @property
    def vehicle(self) -> Px4Vehicle:
        return self.vehicles[0]

    def send(self, msg: MavMessage, i: int = 0, link: Link = Link.API) -> list[Outgoing]:
        outs = self.vehicles[i].handle_message(msg, self.t_s, link)
        self.outputs[i].extend(outs)
        return outs

    def truth(self, i: int = 0) -> VehicleTruth:
        return self.backend.snapshot().vehicles[i]

    def _sync(self) -> list[list[Outgoing]]:
        snap = self.backend.snapshot()
        new = []
        for i, v in enumerate(self.vehicles):
            v.update_truth(snap.vehicles[i])
            outs = v.tick(snap.t_s)
            self.outputs[i].extend(outs)
            new.append(outs)
        return new

    def run(
        self,
        duration_s: float,
        stream: Callable[[float], Sequence[tuple[int, object]]] | None = None,
        until: Callable[[], bool] | None = None,
    ) -> list[Outgoing]:
        """Advance ``duration_s``; ``stream(t)`` returns ``(vehicle, message)`` pairs sent before each
        tick (e.g. a setpoint stream). Returns vehicle 0's output of this run."""
        collected: list[Outgoing] = []
        n_ticks = int(round(duration_s / (self.steps * self.backend.dt_s)))
        for _ in range(n_ticks):
            if stream is not None:
                for i, msg in stream(self.t_s):
                    outs = self.send(msg, i)
                    if i == 0:
                        collected.extend(outs)
            for i, v in enumerate(self.vehicles):
                self.backend.set_setpoint(i, v.setpoint)
            self.backend.step(self.steps)
            collected.extend(self._sync()[0])
            if until is not None and until():
                break
        return collected
