"""Commands in: COMMAND_LONG, COMMAND_INT and the legacy SET_MODE, each answered with COMMAND_ACK.

The checks PX4 applies before it runs a command (target, INT32_MAX / NaN sent as integers) are
here; what a command does is the commander's (arming, modes) or the telemetry's (message
intervals, requested messages).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from ..validation import is_finite
from . import streams, telemetry
from .interfaces import Link, MavMessage, Outgoing
from .modes import FlightMode

if TYPE_CHECKING:
    from .vehicle import Px4Vehicle

ACCEPTED: int = mavlink.MAV_RESULT_ACCEPTED
DENIED: int = mavlink.MAV_RESULT_DENIED
UNSUPPORTED: int = mavlink.MAV_RESULT_UNSUPPORTED
FAILED: int = mavlink.MAV_RESULT_FAILED

_INT32_MAX = 2147483647
_NO_PARAMS = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass
class Command:
    """One command, from COMMAND_LONG or COMMAND_INT (params 5 and 6 as degrees for the latter)."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    target_system: int
    target_component: int
    src_system: int
    src_component: int


def _ack(link: Link, cmd: Command, result: int) -> Outgoing:
    return Outgoing(
        link, mavlink.MAVLink_command_ack_message(cmd.command, result, 0, 0, cmd.src_system, cmd.src_component)
    )


def _target_ok(v: Px4Vehicle, cmd: Command) -> bool:
    if cmd.command in (mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION):
        return cmd.target_system in (0, v.sysid)
    return v.target_ok(cmd.target_system, cmd.target_component)


def on_command_long(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
    cmd = Command(msg.command, p, msg.target_system, msg.target_component, msg.get_srcSystem(), msg.get_srcComponent())
    if not _target_ok(v, cmd):
        v.counters["ignored_wrong_target"] += 1
        return []
    lim = float(np.nextafter(np.float32(_INT32_MAX), np.float32(0)))
    if is_finite(msg.param5) and is_finite(msg.param6) and msg.param5 >= lim and msg.param6 >= lim:
        return [_ack(link, cmd, DENIED)]  # INT32_MAX sent in a COMMAND_LONG (PX4 check)
    return _run(v, cmd, now_s, link)


def on_command_int(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    if msg.x == 0x7FF80000 and msg.y == 0x7FF80000:  # NaN sent as int (PX4 check)
        cmd = Command(
            msg.command,
            _NO_PARAMS,
            msg.target_system,
            msg.target_component,
            msg.get_srcSystem(),
            msg.get_srcComponent(),
        )
        return [_ack(link, cmd, DENIED)] if _target_ok(v, cmd) else []
    if msg.x == _INT32_MAX and msg.y == _INT32_MAX:
        p5 = p6 = math.nan
    else:
        p5, p6 = msg.x / 1e7, msg.y / 1e7
    p = (msg.param1, msg.param2, msg.param3, msg.param4, p5, p6, msg.z)
    cmd = Command(msg.command, p, msg.target_system, msg.target_component, msg.get_srcSystem(), msg.get_srcComponent())
    if not _target_ok(v, cmd):
        v.counters["ignored_wrong_target"] += 1
        return []
    return _run(v, cmd, now_s, link)


def on_set_mode(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    """Legacy SET_MODE: PX4 turns it into DO_SET_MODE and acks that command."""
    if msg.target_system != v.sysid:
        return []
    mode = FlightMode.from_custom_mode(int(msg.custom_mode))
    cmd = Command(mavlink.MAV_CMD_DO_SET_MODE, _NO_PARAMS, v.sysid, 0, msg.get_srcSystem(), msg.get_srcComponent())
    if not int(msg.base_mode) & 1 or mode is None:
        return [_ack(link, cmd, DENIED)]
    c = v.commander
    result = ACCEPTED if (mode is c.user_mode and c.failsafe_mode is None) else c.request_mode(mode, now_s)
    return [_ack(link, cmd, result)]


def _run(v: Px4Vehicle, cmd: Command, now_s: float, link: Link) -> list[Outgoing]:
    v.counters["commands_in"] += 1
    c = cmd.command
    p = cmd.params
    commander = v.commander
    extra: list[Outgoing] = []
    if c == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
        result = commander.cmd_arm(p[0], p[1], now_s)
    elif c == mavlink.MAV_CMD_DO_SET_MODE:
        result = commander.cmd_set_mode(p[0], p[1], p[2], now_s)
    elif c == mavlink.MAV_CMD_NAV_LAND:
        result = commander.request_mode(FlightMode.AUTO_LAND, now_s)
    elif c == mavlink.MAV_CMD_NAV_TAKEOFF:
        result = commander.cmd_takeoff(p[6], now_s)
    elif c == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        result = commander.request_mode(FlightMode.AUTO_RTL, now_s)
    elif c == mavlink.MAV_CMD_DO_FLIGHTTERMINATION:
        result = ACCEPTED
        if is_finite(p[0]) and p[0] > 0.5:
            commander.terminate(now_s)
    elif c == mavlink.MAV_CMD_REQUEST_MESSAGE:
        if not is_finite(p[0]):
            result = DENIED
        else:
            extra, result = _request_message(v, int(round(p[0])), now_s, link)
    elif c == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        extra, result = _request_message(v, streams.AUTOPILOT_VERSION, now_s, link)
    elif c == mavlink.MAV_CMD_GET_HOME_POSITION:
        extra, result = _request_message(v, streams.HOME_POSITION, now_s, link)
    elif c == mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION:
        result = DENIED  # PROTOCOL_VERSION is not in pymavlink's common dialect
    elif c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
        result = _set_message_interval(v, p, link)
    elif c == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL:
        result = ACCEPTED
        if is_finite(p[0]):
            msg_id = int(p[0] + 0.5)
            iv = v.telemetry.streams[link].interval_s(msg_id)
            us = -1 if iv is None else int(round(iv * 1e6))
            extra = [Outgoing(link, mavlink.MAVLink_message_interval_message(msg_id, us))]
    else:
        result = UNSUPPORTED
    return extra + [_ack(link, cmd, result)]


def _set_message_interval(v: Px4Vehicle, p: tuple[float, ...], link: Link) -> int:
    if not is_finite(p[0]):
        return FAILED
    msg_id = int(p[0] + 0.5)
    if msg_id == streams.HEARTBEAT:
        return FAILED
    for extra_param in (p[2], p[3], p[6]):  # PX4 refuses param3/4/7 it does not support
        if is_finite(extra_param) and int(extra_param + 0.5) != 0:
            return FAILED
    interval = p[1] if is_finite(p[1]) else 0.0
    return ACCEPTED if v.telemetry.streams[link].set_interval_us(msg_id, interval) else FAILED


def _request_message(v: Px4Vehicle, msg_id: int, now_s: float, link: Link) -> tuple[list[Outgoing], int]:
    if msg_id == streams.AUTOPILOT_VERSION:
        return [Outgoing(link, telemetry.autopilot_version(v))], ACCEPTED
    if msg_id in streams.STREAMABLE and msg_id != streams.TIMESYNC:
        m = telemetry.build(v, msg_id, now_s, v.estimate(now_s))
        if m is not None:
            return [Outgoing(link, m)], ACCEPTED
    return [], DENIED
