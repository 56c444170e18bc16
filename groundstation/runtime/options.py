"""What a live flight is given and what it reports: :class:`FlyOptions`, :class:`FlightReport`
(``groundstation fly``; :mod:`groundstation.runtime.flight` flies it)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from groundstation.log.flightlog import Column, LogSink
from groundstation.runtime.preflight import PreflightCheck
from groundstation.setup import FlightSetup

SinkFactory = Callable[[Sequence[Column]], LogSink]
"""Makes a further sink of the flight log (e.g. the live Foxglove server) from the log's columns."""


class FlightAborted(Exception):
    """The flight could not start (connection, pre-flight check, OFFBOARD or arming refused)."""


@dataclass(frozen=True)
class FlyOptions:
    """Everything a live flight depends on.

    Attributes:
        setup: what to fly, with which vehicles, geometry and gains (resolved once,
            :func:`groundstation.setup.resolve_setup`).
        vehicle_urls: MAVLink connection string of each vehicle (may be the same for both).
        mocap: motion-capture input (None: the vehicles' own odometry).
        log_dir: flight log directory (None: no log).
        dry_run: connect and check, do not arm.
        vehicle_clock: use the vehicles' (and the mocap server's) own clock as the control clock
            (lockstep simulation, where simulated time is the clock); default: their stamps mapped
            onto the ground station's monotonic clock.
        connect_timeout_s: wait this long for both heartbeats and states.
        state_timeout_s: in flight, measurements older than this (wall clock) trigger a landing
            (None: the pair config's ``failsafe.state_timeout_s``).
        idle_stream_s: idle setpoints streamed before OFFBOARD is requested.
        landing_timeout_s: how long the vehicles may take to touch down after the plan ends.
        simulator_events: the mission's simulation events are applied by the simulator
            (``groundstation sitl --mission``): accept them; never for real vehicles.
    """

    setup: FlightSetup
    vehicle_urls: tuple[str, str] = ("udpin:0.0.0.0:14540", "udpin:0.0.0.0:14541")
    mocap: Any = None
    log_dir: Path | None = None
    dry_run: bool = False
    vehicle_clock: bool = False
    connect_timeout_s: float = 10.0
    state_timeout_s: float | None = None
    idle_stream_s: float = 1.0
    landing_timeout_s: float = 30.0
    simulator_events: bool = False


@dataclass
class FlightReport:
    """How a live flight ended.

    Attributes:
        outcome: ``checked`` (dry run passed), ``landed``, ``failsafe`` (landed after a problem:
            by the ground station's coordinated landing, or by AUTO.LAND), ``killed`` (the operator's kill: both disarmed where they were) or
            ``aborted`` (never took off).
        reason: why it was not a plain landing.
        checks: the pre-flight checks, passed or not.
        cycles: control cycles run.
        log_dir: the flight log, if any.
    """

    outcome: str
    reason: str | None = None
    checks: list[PreflightCheck] = field(default_factory=list)
    cycles: int = 0
    log_dir: Path | None = None
