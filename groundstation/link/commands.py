"""COMMAND_LONG to one vehicle, with retries, waiting for the matching COMMAND_ACK.

:meth:`CommandSender.send` resends up to ``retries`` times (``confirmation`` 1, 2, ...), each
attempt waiting ``timeout_s`` for the ACK; an IN_PROGRESS ack keeps it waiting (no resend) up to
``command_in_progress_timeout_s``. One command id is in flight at a time (ACKs only carry the
command id). A rejection quotes the vehicle's STATUSTEXT reason when one arrives.
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

from .connection import MavConnection, Message
from .errors import CommandRejected, CommandTimeout
from .px4 import command_name, enum_name
from .status import StatusTextCollector
from .telemetry import MessageWaiters
from .vehicle_config import VehicleLinkConfig, VehicleLinkStats

log = logging.getLogger("groundstation.link")

MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_REQUEST_MESSAGE = 512
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5
FORCE_DISARM_MAGIC = 21196.0
"""ARM_DISARM param2 that disarms even in the air (motors stop)."""


def message_interval_us(rate_hz: float | None) -> float:
    """MAV_CMD_SET_MESSAGE_INTERVAL param2: ``rate_hz`` > 0 a rate, 0 stop the stream, None the default."""
    if rate_hz is None:
        return 0.0
    if not math.isfinite(rate_hz) or rate_hz < 0:
        raise ValueError(f"rate_hz: must be >= 0 or None, got {rate_hz}")
    if rate_hz == 0:
        return -1.0
    return 1e6 / rate_hz


class CommandSender:
    """Sends COMMAND_LONG to one vehicle and waits for its ACK (see the module docstring).

    Args:
        connection: the vehicle's connection (our ids are its ids).
        config: target ids, timeouts and retries.
        who: the vehicle's name in errors.
        stats: the link's counters (``commands``, ``command_retries``).
        waiters: where the link's receive path resolves COMMAND_ACKs.
        texts: the vehicle's STATUSTEXT, to quote a rejection's reason.
        link_hint: a short diagnosis of the link for timeout messages (heartbeat age, ids heard).
    """

    def __init__(
        self,
        connection: MavConnection,
        config: VehicleLinkConfig,
        who: str,
        stats: VehicleLinkStats,
        waiters: MessageWaiters,
        texts: StatusTextCollector,
        link_hint: Callable[[], str],
    ) -> None:
        self.connection = connection
        self.config = config
        self.who = who
        self.clock = connection.clock
        self.stats = stats
        self.waiters = waiters
        self.texts = texts
        self.link_hint = link_hint
        self._locks: dict[int, asyncio.Lock] = {}

    async def send(
        self, command: int, *params: float, retries: int | None = None, timeout_s: float | None = None
    ) -> Message:
        """Send COMMAND_LONG and wait for its COMMAND_ACK; return the ACK when ACCEPTED.

        ``params`` are param1..param7 (missing ones are 0). Each attempt waits ``timeout_s`` [s]
        (config ``command_timeout_s``); up to ``retries`` resends (config ``command_retries``).

        Raises:
            CommandRejected: any final result other than ACCEPTED (with the vehicle's STATUSTEXT reason).
            CommandTimeout: no ACK after every attempt.
        """
        if len(params) > 7:
            raise ValueError("command_long takes at most 7 params")
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        retries = self.config.command_retries if retries is None else retries
        timeout_s = self.config.command_timeout_s if timeout_s is None else timeout_s
        name = command_name(command)
        me_sys, me_comp = self.connection.system_id, self.connection.component_id
        lock = self._locks.setdefault(command, asyncio.Lock())
        async with lock:
            t_start = self.clock()
            w = self.waiters.add(
                "COMMAND_ACK",
                lambda m: (
                    m.command == command
                    and getattr(m, "target_system", 0) in (0, me_sys)
                    and getattr(m, "target_component", 0) in (0, me_comp)
                ),
            )
            try:
                attempts = retries + 1
                for attempt in range(attempts):
                    self.stats.commands += 1
                    if attempt:
                        self.stats.command_retries += 1
                        log.info("%s: %s: no ACK, retry %d/%d", self.who, name, attempt, retries)
                    self.connection.send(
                        mavlink.MAVLink_command_long_message(
                            self.config.system_id, self.config.component_id, command, min(attempt, 255), *p
                        ),
                        target_system=self.config.system_id,
                    )
                    deadline = timeout_s
                    while True:
                        try:
                            ack = await asyncio.wait_for(asyncio.shield(w.future), deadline)
                        except TimeoutError:
                            break
                        if ack.result == MAV_RESULT_IN_PROGRESS:
                            w = self.waiters.rearm(w)
                            deadline = self.config.command_in_progress_timeout_s
                            continue
                        if ack.result == MAV_RESULT_ACCEPTED:
                            return ack
                        reason = await self.texts.reason_since(t_start)
                        result = enum_name("MAV_RESULT", ack.result)
                        because = f" (vehicle says: {reason!r})" if reason else ""
                        raise CommandRejected(
                            f"{self.who}: {name} rejected: {result}{because}",
                            command=command,
                            vehicle=self.who,
                            result=ack.result,
                            reason=reason,
                        )
                raise CommandTimeout(
                    f"{self.who}: no COMMAND_ACK for {name} after {attempts} attempt(s) "
                    f"({self.clock() - t_start:.1f} s){self.link_hint()}",
                    command=command,
                    vehicle=self.who,
                )
            finally:
                self.waiters.drop(w)


__all__ = [
    "FORCE_DISARM_MAGIC",
    "MAV_CMD_COMPONENT_ARM_DISARM",
    "MAV_CMD_DO_SET_MODE",
    "MAV_CMD_NAV_LAND",
    "MAV_CMD_NAV_TAKEOFF",
    "MAV_CMD_REQUEST_MESSAGE",
    "MAV_CMD_SET_MESSAGE_INTERVAL",
    "MAV_RESULT_ACCEPTED",
    "MAV_RESULT_IN_PROGRESS",
    "CommandSender",
    "message_interval_us",
]
