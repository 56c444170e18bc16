"""The small MAVLink services of the simulated PX4: parameters, an empty mission, TIMESYNC, PING.

Parameters follow PX4's parameter protocol (PARAM_REQUEST_LIST / _READ, PARAM_SET, every value
announced with PARAM_VALUE; INT32 values bytewise, :mod:`sitl.px4.parameters`). The mission
protocol only knows the empty mission: uploads of items are refused, as this simulator flies
no missions.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from .interfaces import Link, MavMessage, Outgoing
from .parameters import ParamStore, decode_value, encode_value

if TYPE_CHECKING:
    from .vehicle import Px4Vehicle


def param_value(params: ParamStore, i: int) -> MavMessage:
    """PARAM_VALUE of parameter index ``i``."""
    spec = params.spec(i)
    return mavlink.MAVLink_param_value_message(
        spec.name.encode(), encode_value(spec, params.value_at(i)), spec.param_type, len(params), i
    )


def _param_name(raw: bytes | str) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


def on_param_request_list(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    if not v.target_ok(msg.target_system, msg.target_component):
        return []
    return [Outgoing(link, param_value(v.params, i)) for i in range(len(v.params))]


def on_param_request_read(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    if not v.target_ok(msg.target_system, msg.target_component):
        return []
    if msg.param_index >= 0:
        i = msg.param_index if msg.param_index < len(v.params) else None
    else:
        i = v.params.index_of(_param_name(msg.param_id))
    return [] if i is None else [Outgoing(link, param_value(v.params, i))]


def on_param_set(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    if not v.target_ok(msg.target_system, msg.target_component):
        return []
    name = _param_name(msg.param_id)
    i = v.params.index_of(name)
    if i is None:
        v.notify(mavlink.MAV_SEVERITY_WARNING, f"[pm] unknown param: {name}")
        return []
    v.params.set(name, decode_value(int(msg.param_type), msg.param_value))
    # PX4 announces the (new or unchanged) value on every link
    return [Outgoing(lk, param_value(v.params, i)) for lk in Link]


def on_mission_request_list(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    if not v.target_ok(msg.target_system, msg.target_component):
        return []
    return [
        Outgoing(
            link,
            mavlink.MAVLink_mission_count_message(
                msg.get_srcSystem(), msg.get_srcComponent(), 0, getattr(msg, "mission_type", 0)
            ),
        )
    ]


def on_mission_count(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    if not v.target_ok(msg.target_system, msg.target_component):
        return []
    result = mavlink.MAV_MISSION_ACCEPTED if msg.count == 0 else mavlink.MAV_MISSION_UNSUPPORTED
    return [
        Outgoing(
            link,
            mavlink.MAVLink_mission_ack_message(
                msg.get_srcSystem(), msg.get_srcComponent(), result, getattr(msg, "mission_type", 0)
            ),
        )
    ]


def on_mission_clear_all(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    if not v.target_ok(msg.target_system, msg.target_component):
        return []
    return [
        Outgoing(
            link,
            mavlink.MAVLink_mission_ack_message(
                msg.get_srcSystem(),
                msg.get_srcComponent(),
                mavlink.MAV_MISSION_ACCEPTED,
                getattr(msg, "mission_type", 0),
            ),
        )
    ]


def on_timesync(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    if msg.tc1 == 0:  # a request: answer with our clock, echoing ts1
        return [Outgoing(link, mavlink.MAVLink_timesync_message(max(1, v.time_usec(now_s) * 1000), msg.ts1))]
    return []


def on_ping(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    if msg.target_system == v.sysid and msg.target_component == v.compid:
        return [
            Outgoing(
                link, mavlink.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent())
            )
        ]
    return []
