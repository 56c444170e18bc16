"""Errors raised by the MAVLink link layer: each one says which vehicle and what to check."""

from __future__ import annotations


class LinkError(Exception):
    """Base class of everything the link layer raises on purpose."""


class ConnectionStringError(LinkError, ValueError):
    """A connection string that cannot be used; the message quotes it and says the accepted forms."""


class TransportClosed(LinkError):
    """``recv()`` on a transport that has been closed."""


class VehicleTimeout(LinkError):
    """A wait on the vehicle (heartbeat, mode, message) ran out of time."""


class CommandError(LinkError):
    """A COMMAND_LONG that did not succeed.

    Attributes:
        command: the MAV_CMD id.
        vehicle: the link's name, e.g. ``"vehicle0 (sysid 1)"``.
    """

    def __init__(self, message: str, *, command: int, vehicle: str) -> None:
        super().__init__(message)
        self.command = command
        self.vehicle = vehicle


class CommandRejected(CommandError):
    """The vehicle answered with a COMMAND_ACK whose result is not ACCEPTED.

    Attributes:
        result: the MAV_RESULT value (1 TEMPORARILY_REJECTED, 2 DENIED, 3 UNSUPPORTED, 4 FAILED, ...).
        reason: the vehicle's last STATUSTEXT received while the command was pending, if any.
    """

    def __init__(self, message: str, *, command: int, vehicle: str, result: int, reason: str | None) -> None:
        super().__init__(message, command=command, vehicle=vehicle)
        self.result = result
        self.reason = reason


class CommandTimeout(CommandError):
    """No matching COMMAND_ACK after every retry."""


class SetpointError(LinkError, ValueError):
    """A setpoint or vision pose that is non-finite or out of range; nothing was sent."""
