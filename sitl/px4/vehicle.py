"""``Px4Vehicle``: the protocol state machine of one simulated PX4 autopilot, without sockets.

``handle_message(msg, now_s, link)`` takes one decoded pymavlink message and returns the replies
(:class:`~sitl.px4.interfaces.Outgoing`, each naming its link); ``tick(now_s, wall_s)`` advances
the commander (failsafes, auto-disarm, land detector, auto modes) and returns the telemetry that
is due. ``update_truth(truth)`` feeds the physics state in, ``setpoint`` is what goes to the
physics (``None``: motors off). Time is simulated time in seconds since the vehicle booted.

The vehicle is put together from its parts, one module each:

* :mod:`~sitl.px4.estimator` - what it believes of its state (EKF2, home, hover thrust);
* :mod:`~sitl.px4.commander` - arming, modes, failsafe, land detector, auto-disarm;
* :mod:`~sitl.px4.navigator` - what each mode flies, the setpoint;
* :mod:`~sitl.px4.offboard`, :mod:`~sitl.px4.commands`, :mod:`~sitl.px4.services` - messages in;
* :mod:`~sitl.px4.telemetry` - heartbeat and streams out; :mod:`~sitl.px4.battery`.

Frames: every message in or out goes through :mod:`sitl.px4.frames`; inside, ENU/FLU.
What follows PX4 and what is simplified is listed in docs/sitl.md.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from . import commands, offboard, services
from .battery import Battery
from .commander import Commander
from .estimator import Estimate, Estimator, HoverThrustEstimator
from .interfaces import (
    AttitudeSetpoint,
    Link,
    MavMessage,
    Outgoing,
    SetpointInput,
    VehicleConfig,
    VehicleTruth,
)
from .modes import FlightMode
from .navigator import Navigator
from .offboard import OffboardInput
from .parameters import ParamStore
from .telemetry import Telemetry, heartbeat

COMP_ID = 1  # MAV_COMP_ID_AUTOPILOT1

__all__ = ["COMP_ID", "Estimate", "Px4Vehicle"]

Handler = Callable[["Px4Vehicle", MavMessage, float, Link], list[Outgoing]]


class Px4Vehicle:
    """One PX4 SITL instance's MAVLink behaviour (sysid ``instance + 1``, compid 1)."""

    def __init__(self, config: VehicleConfig = VehicleConfig(), *, boot_s: float = 0.0) -> None:
        self.config = config
        self.sysid = config.sysid
        self.compid = COMP_ID
        overrides = {"MAV_SYS_ID": float(self.sysid)}
        overrides.update(dict(config.params))
        self.params = ParamStore(overrides)
        self.counters: dict[str, int] = {
            "messages_in": 0,
            "ignored_wrong_target": 0,
            "vision_in": 0,
            "vision_rejected": 0,
            "setpoints_in": 0,
            "commands_in": 0,
        }
        self._boot_s = boot_s
        self._last_tick_s: float | None = None
        self._statustext_out: list[Outgoing] = []
        self.estimator = Estimator(self.params, config, self.counters)
        self.hover = HoverThrustEstimator(self.params["MPC_THR_HOVER"])
        self.battery = Battery(config)
        self.offboard = OffboardInput()
        self.navigator = Navigator(self.params, config, self.estimator, self.offboard, self.hover)
        self.commander = Commander(
            self.params,
            config,
            estimator=self.estimator,
            battery=self.battery,
            offboard=self.offboard,
            hover=self.hover,
            navigator=self.navigator,
            say=self.notify,
        )
        self.telemetry = Telemetry(config)

    # ------------------------------------------------------------------ state read-outs
    @property
    def armed(self) -> bool:
        return self.commander.armed

    @property
    def terminated(self) -> bool:
        return self.commander.terminated

    @property
    def user_mode(self) -> FlightMode:
        """The mode the user asked for."""
        return self.commander.user_mode

    @property
    def failsafe_mode(self) -> FlightMode | None:
        """The failsafe's fallback mode while one is active."""
        return self.commander.failsafe_mode

    @property
    def landed_state(self) -> int:
        """MAV_LANDED_STATE of the land detector."""
        return self.commander.landed_state

    @property
    def nav_mode(self) -> FlightMode:
        """The mode PX4 flies (and reports): the failsafe's fallback if one is active."""
        return self.commander.nav_mode

    @property
    def setpoint(self) -> AttitudeSetpoint | None:
        """Inner-loop setpoint for the physics now; ``None`` = motors off."""
        if not self.armed or self.terminated:
            return None
        return self.navigator.setpoint

    @property
    def failsafe_active(self) -> bool:
        return self.commander.failsafe_active

    @property
    def home_pos_m(self) -> np.ndarray | None:
        """Home position [m; local ENU] (a copy), None before the first truth."""
        home = self.estimator.home_pos
        return None if home is None else home.copy()

    @property
    def hover_thrust_estimate(self) -> float:
        return self.hover.value

    def offboard_signal_fresh(self, now_s: float) -> bool:
        return self.commander.offboard_signal_fresh(now_s)

    def offboard_available(self, now_s: float) -> bool:
        """PX4's offboardCheck: a fresh stream, and the estimate its control level needs."""
        return self.commander.offboard_available(now_s)

    def time_boot_ms(self, now_s: float) -> int:
        return max(0, int(round((now_s - self._boot_s) * 1000.0))) & 0xFFFFFFFF

    def time_usec(self, now_s: float) -> int:
        return max(0, int(round((now_s - self._boot_s) * 1e6)))

    def target_ok(self, target_system: int, target_component: int) -> bool:
        """Addressed to this autopilot (component 0: any)."""
        return target_system == self.sysid and target_component in (self.compid, 0)

    def setpoint_target_ok(self, target_system: int, target_component: int) -> bool:
        """Setpoints may also be broadcast (system 0)."""
        return target_system in (self.sysid, 0) and target_component in (self.compid, 0)

    # ------------------------------------------------------------------ physics in
    def update_truth(self, truth: VehicleTruth) -> None:
        self.estimator.update_truth(truth)

    def estimate(self, now_s: float) -> Estimate:
        """The simulated EKF2 output: SITL truth, or the external vision input when configured."""
        return self.estimator.estimate(now_s)

    # ------------------------------------------------------------------ messages in
    def handle_message(self, msg: MavMessage, now_s: float, link: Link = Link.API) -> list[Outgoing]:
        """React to one decoded message; returns replies (addressed to the sender where it applies)."""
        self.counters["messages_in"] += 1
        try:
            mtype = msg.get_type()
        except Exception:  # not a MAVLink message object
            return []
        handler = _HANDLERS.get(mtype)
        if handler is None:
            return []
        out = handler(self, msg, now_s, link)
        out.extend(self._take_statustexts())
        return out

    def notify(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT (all links) for the next reply or tick, e.g. a simulation event."""
        data = text.encode("ascii", "replace")[:50]
        for lk in Link:
            self._statustext_out.append(Outgoing(lk, mavlink.MAVLink_statustext_message(severity, data)))

    def _take_statustexts(self) -> list[Outgoing]:
        out, self._statustext_out = self._statustext_out, []
        return out

    # ------------------------------------------------------------------ time step
    def tick(self, now_s: float, wall_s: float | None = None) -> list[Outgoing]:
        """Advance the commander and the flight modes to ``now_s``; return the telemetry due.

        ``wall_s`` (optional, monotonic wall clock) keeps heartbeats at >= 1 Hz of wall time even
        when simulated time runs slower than real time, so clients do not time the vehicle out.
        """
        dt = 0.0 if self._last_tick_s is None else max(0.0, now_s - self._last_tick_s)
        self._last_tick_s = now_s
        est = self.estimate(now_s)
        commander = self.commander
        commander.update(now_s, dt, est)
        sp = self.navigator.setpoint
        flying = (
            commander.armed
            and commander.landed_state != mavlink.MAV_LANDED_STATE_ON_GROUND
            and self.config.setpoint_input is SetpointInput.THRUST
        )
        self.hover.update(dt, self.estimator.truth, flying, sp.thrust if sp else None)
        commander.fly(now_s, dt, est)
        self.battery.update(dt, self._motor_thrust())
        out = self._take_statustexts()
        out.extend(self.telemetry.due(self, now_s, wall_s, est))
        return out

    def heartbeat(self) -> MavMessage:
        """HEARTBEAT now."""
        return heartbeat(self)

    def _motor_thrust(self) -> float | None:
        """Thrust drawing battery current: the physics' if it tells, else the setpoint's, else
        the hover thrust; None while the motors are off."""
        sp = self.navigator.setpoint
        if not self.armed or sp is None:
            return None
        truth = self.estimator.truth
        if truth is not None and truth.thrust is not None:
            return truth.thrust
        if sp.thrust is not None:
            return sp.thrust
        return self.params["MPC_THR_HOVER"]


def _on_vision_position_estimate(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    v.estimator.on_vision_position_estimate(msg, now_s)
    return []


def _on_odometry(v: Px4Vehicle, msg: MavMessage, now_s: float, link: Link) -> list[Outgoing]:
    v.estimator.on_odometry(msg, now_s)
    return []


_HANDLERS: dict[str, Handler] = {
    "COMMAND_LONG": commands.on_command_long,
    "COMMAND_INT": commands.on_command_int,
    "SET_MODE": commands.on_set_mode,
    "SET_ATTITUDE_TARGET": offboard.on_set_attitude_target,
    "SET_POSITION_TARGET_LOCAL_NED": offboard.on_set_position_target_local_ned,
    "VISION_POSITION_ESTIMATE": _on_vision_position_estimate,
    "ODOMETRY": _on_odometry,
    "PARAM_REQUEST_LIST": services.on_param_request_list,
    "PARAM_REQUEST_READ": services.on_param_request_read,
    "PARAM_SET": services.on_param_set,
    "MISSION_REQUEST_LIST": services.on_mission_request_list,
    "MISSION_COUNT": services.on_mission_count,
    "MISSION_CLEAR_ALL": services.on_mission_clear_all,
    "TIMESYNC": services.on_timesync,
    "PING": services.on_ping,
}
