"""One vehicle seen through a :class:`~groundstation.link.connection.MavConnection`.

:class:`VehicleLink` is assembled from small parts, each readable on its own:

* heartbeat supervision (:mod:`groundstation.link.status`): ``connected`` while the autopilot's
  HEARTBEAT (sysid/compid from config) is younger than ``heartbeat_timeout_s``; ``mode`` and
  ``armed`` decoded from it (PX4 table in :mod:`groundstation.link.px4`); ``landed_state`` from
  EXTENDED_SYS_STATE;
* a latest-value telemetry cache (:mod:`groundstation.link.telemetry`): ``latest("ODOMETRY")``,
  ``time_since("ODOMETRY")``; ``state()``: our ENU :class:`VehicleState` from ODOMETRY, else
  LOCAL_POSITION_NED + attitude;
* STATUSTEXT to the operator (:mod:`groundstation.link.status`): ``on_statustext`` callback and
  the ``statustexts`` queue;
* commands (:mod:`groundstation.link.commands`): :meth:`VehicleLink.command_long` with retries
  (``confirmation`` counts up), waiting for the matching COMMAND_ACK; :class:`CommandRejected` /
  :class:`CommandTimeout`;
* setpoints out (:mod:`groundstation.link.streams`): ``send_attitude_setpoint`` (checked, never
  NaN or out of range) and ``send_vision_pose`` (mocap forwarding);
* clocks: vehicle stamps mapped to our monotonic timeline (:mod:`groundstation.link.clock`),
  TIMESYNC answered (so PX4 can map our vision stamps) and measured (here).

Nothing here reads the vehicle id from the first heartbeat: messages from other system ids on
the same connection are ignored. The configuration (:class:`VehicleLinkConfig`,
:class:`VehicleTimeBase`) lives in :mod:`groundstation.link.vehicle_config` and is re-exported here.
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import Callable
from types import TracebackType

from numpy.typing import ArrayLike
from pymavlink.dialects.v20 import common as mavlink

from groundstation.core.types import AutopilotKind, VehicleCommand, VehicleState

from .clock import TimesyncEstimator
from .commands import (
    FORCE_DISARM_MAGIC,
    MAV_CMD_COMPONENT_ARM_DISARM,
    MAV_CMD_DO_SET_MODE,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_REQUEST_MESSAGE,
    MAV_CMD_SET_MESSAGE_INTERVAL,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_IN_PROGRESS,
    CommandSender,
    message_interval_us,
)
from .connection import MavConnection, Message
from .errors import VehicleTimeout
from .messages import AttitudeTarget
from .px4 import (
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    LandedState,
    canonical_mode,
    is_armed,
    landed_state,
    message_id,
    px4_main_sub,
    px4_mode_name,
)
from .status import MAV_AUTOPILOT_INVALID, HeartbeatMonitor, StatusText, StatusTextCollector
from .streams import SetpointStreams
from .telemetry import MessageWaiters, Sample, TelemetryCache
from .vehicle_config import VehicleLinkConfig, VehicleLinkStats, VehicleTimeBase

log = logging.getLogger("groundstation.link")


class VehicleLink:
    """The ground station's view of one vehicle; see the module docstring.

    Create inside a running event loop; it subscribes to ``connection`` at once and starts its
    supervision task. ``await close()`` (or ``async with``) stops it; the connection stays open.

    Args:
        connection: an open :class:`MavConnection` (may be shared by several vehicles).
        config: ids, timeouts, limits.
        on_statustext: called with each :class:`StatusText` (in the receive task; must not block).
        on_connection_change: called with True/False when the heartbeat appears / is lost.
    """

    def __init__(
        self,
        connection: MavConnection,
        config: VehicleLinkConfig,
        *,
        on_statustext: Callable[[StatusText], None] | None = None,
        on_connection_change: Callable[[bool], None] | None = None,
    ) -> None:
        self.connection = connection
        self.config = config
        self.name = config.name or f"sysid {config.system_id}"
        self.who = f"{self.name} (sysid {config.system_id})" if config.name else self.name
        self.clock = connection.clock
        self.stats = VehicleLinkStats()
        self._texts = StatusTextCollector(self.who, config.statustext_queue_size, on_statustext)
        self.statustexts: asyncio.Queue[StatusText] = self._texts.queue
        self._streams = SetpointStreams(connection, config, self.who, self.stats)
        self._telemetry = TelemetryCache(self.clock, config.clock_window_s)
        self._heartbeat = HeartbeatMonitor(
            self.who, self.clock, config.heartbeat_timeout_s, self.stats, on_connection_change
        )
        self._waiters = MessageWaiters()
        self._commands = CommandSender(
            connection, config, self.who, self.stats, self._waiters, self._texts, self._link_hint
        )
        self.timesync = TimesyncEstimator()
        self._ts_pending: dict[int, float] = {}
        self._unsubscribe = connection.subscribe(config.system_id, self._on_message)
        self._task = asyncio.get_running_loop().create_task(self._supervise(), name=f"link {self.who}")
        self._closed = False

    # -- lifecycle ---------------------------------------------------------------------------

    async def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._unsubscribe()
        self._task.cancel()
        try:
            await self._task
        except asyncio.CancelledError:
            pass
        self._waiters.cancel_all()

    async def __aenter__(self) -> VehicleLink:
        return self

    async def __aexit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.close()

    # -- callbacks (may be replaced after construction) --------------------------------------

    @property
    def on_statustext(self) -> Callable[[StatusText], None] | None:
        return self._texts.on_statustext

    @on_statustext.setter
    def on_statustext(self, callback: Callable[[StatusText], None] | None) -> None:
        self._texts.on_statustext = callback

    @property
    def on_connection_change(self) -> Callable[[bool], None] | None:
        return self._heartbeat.on_connection_change

    @on_connection_change.setter
    def on_connection_change(self, callback: Callable[[bool], None] | None) -> None:
        self._heartbeat.on_connection_change = callback

    # -- status ------------------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        """True while the autopilot's last HEARTBEAT is younger than ``heartbeat_timeout_s``."""
        return self._heartbeat.connected

    @property
    def heartbeat_age_s(self) -> float:
        return self._heartbeat.age_s

    @property
    def mode(self) -> str | None:
        """PX4 mode name from the last heartbeat (``"OFFBOARD"``, ``"AUTO.LOITER"``...), None before one."""
        return self._heartbeat.mode

    @property
    def armed(self) -> bool | None:
        return self._heartbeat.armed

    @property
    def system_status(self) -> int | None:
        """MAV_STATE from the heartbeat (3 STANDBY, 4 ACTIVE, 5 CRITICAL ...)."""
        return self._heartbeat.system_status

    @property
    def autopilot(self) -> int | None:
        """MAV_AUTOPILOT from the heartbeat (12 = PX4)."""
        return self._heartbeat.autopilot

    @property
    def landed_state(self) -> LandedState | None:
        s = self._telemetry.get("EXTENDED_SYS_STATE")
        return None if s is None else landed_state(s.msg.landed_state)

    # -- telemetry cache ---------------------------------------------------------------------

    def latest(self, msg_type: str) -> Message | None:
        """The last message of that type (``"ODOMETRY"``) from the vehicle, or None."""
        return self._telemetry.latest(msg_type)

    def sample(self, msg_type: str) -> Sample | None:
        return self._telemetry.get(msg_type)

    def time_since(self, msg_type: str) -> float:
        """Seconds since the last message of that type arrived (inf if never)."""
        return self._telemetry.time_since(msg_type)

    def vehicle_time_to_local(self, t_vehicle_s: float, *, usec_epoch: bool = False) -> float | None:
        """A vehicle timestamp [s] on our monotonic timeline (None before any stamped message)."""
        return self._telemetry.to_local(t_vehicle_s, usec_epoch=usec_epoch)

    @property
    def clock_offset_s(self) -> float | None:
        """``t_local - t_vehicle_boot`` [s] from the telemetry stamps (see :mod:`groundstation.link.clock`)."""
        return self._telemetry.boot_clock.offset_s

    def state(self) -> VehicleState | None:
        """Latest ENU state: ODOMETRY if fresh, else LOCAL_POSITION_NED + ATTITUDE_QUATERNION/ATTITUDE.

        ``t_s`` is the vehicle's measurement time on the configured timeline (GROUND: our monotonic
        clock). Velocity the vehicle did not report is NaN. None before any position arrived.
        """
        return self._telemetry.state(self.config.time_base, self.config.state_max_age_s)

    # -- waiting -----------------------------------------------------------------------------

    async def wait_message(
        self, msg_type: str, timeout_s: float, predicate: Callable[[Message], bool] | None = None
    ) -> Message:
        """The next ``msg_type`` message (matching ``predicate``); :class:`VehicleTimeout` otherwise."""
        w = self._waiters.add(msg_type, predicate or (lambda m: True))
        try:
            return await asyncio.wait_for(w.future, timeout_s)
        except TimeoutError:
            raise VehicleTimeout(f"{self.who}: no {msg_type} within {timeout_s:g} s{self._link_hint()}") from None
        finally:
            self._waiters.drop(w)

    async def wait_connected(self, timeout_s: float = 10.0) -> None:
        """Return once the vehicle's heartbeat is seen; :class:`VehicleTimeout` naming what was heard."""
        if self.connected:
            return
        try:
            await asyncio.wait_for(self._heartbeat.wait(), timeout_s)
        except TimeoutError:
            raise VehicleTimeout(
                f"{self.who}: no HEARTBEAT from sysid {self.config.system_id} compid {self.config.component_id} "
                f"within {timeout_s:g} s on {self.connection.transport.spec}{self._link_hint()}"
            ) from None

    async def wait_mode(self, mode: str, timeout_s: float) -> None:
        """Until the heartbeat shows ``mode``; :class:`VehicleTimeout` otherwise."""
        want = canonical_mode(mode)
        if self.mode == want:
            return
        try:
            await self.wait_message(
                "HEARTBEAT", timeout_s, lambda m: bool(m.base_mode & 1) and px4_mode_name(m.custom_mode) == want
            )
        except VehicleTimeout:
            raise VehicleTimeout(f"{self.who}: mode still {self.mode} after {timeout_s:g} s, expected {want}") from None

    async def wait_armed(self, armed: bool, timeout_s: float) -> None:
        if self.armed is armed:
            return
        try:
            await self.wait_message("HEARTBEAT", timeout_s, lambda m: is_armed(m.base_mode) == armed)
        except VehicleTimeout:
            raise VehicleTimeout(
                f"{self.who}: still {'disarmed' if armed else 'armed'} after {timeout_s:g} s"
            ) from None

    async def wait_landed_state(self, state: LandedState, timeout_s: float) -> None:
        if self.landed_state == state:
            return
        try:
            await self.wait_message("EXTENDED_SYS_STATE", timeout_s, lambda m: m.landed_state == int(state))
        except VehicleTimeout:
            raise VehicleTimeout(
                f"{self.who}: landed state {self.landed_state} after {timeout_s:g} s, expected {state.name}"
            ) from None

    def _link_hint(self) -> str:
        age = self.heartbeat_age_s
        hb = "never had a heartbeat" if math.isinf(age) else f"last heartbeat {age:.1f} s ago"
        others = sorted(s for s in self.connection.heard_from() if s != self.config.system_id)
        heard = f"; this connection hears sysid(s) {others}" if others else ""
        return f" ({hb}{heard})"

    # -- commands ----------------------------------------------------------------------------

    async def command_long(
        self, command: int, *params: float, retries: int | None = None, timeout_s: float | None = None
    ) -> Message:
        """Send COMMAND_LONG and wait for its COMMAND_ACK; return the ACK when ACCEPTED.

        ``params`` are param1..param7 (missing ones are 0). Each attempt waits ``timeout_s``
        (config ``command_timeout_s``); up to ``retries`` resends with ``confirmation`` 1, 2, ...
        An IN_PROGRESS ack keeps waiting (no resend) up to ``command_in_progress_timeout_s``.
        One command id is in flight at a time (ACKs only carry the command id).

        Raises:
            CommandRejected: any final result other than ACCEPTED (with the vehicle's STATUSTEXT reason).
            CommandTimeout: no ACK after every attempt.
        """
        return await self._commands.send(command, *params, retries=retries, timeout_s=timeout_s)

    async def arm(self, *, confirm: bool = True) -> None:
        """MAV_CMD_COMPONENT_ARM_DISARM(1); with ``confirm`` also wait for the armed heartbeat."""
        await self.command_long(MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0)
        if confirm:
            await self.wait_armed(True, self.config.confirm_timeout_s)

    async def disarm(self, force: bool = False, *, confirm: bool = True) -> None:
        """Disarm; ``force`` (param2 = 21196) also disarms in the air: motors stop."""
        await self.command_long(MAV_CMD_COMPONENT_ARM_DISARM, 0.0, FORCE_DISARM_MAGIC if force else 0.0)
        if confirm:
            await self.wait_armed(False, self.config.confirm_timeout_s)

    async def set_mode(self, mode: str, *, confirm: bool = True) -> None:
        """MAV_CMD_DO_SET_MODE with the PX4 custom mode (``"OFFBOARD"``, ``"AUTO.LAND"``, ``"AUTO.LOITER"``...)."""
        main, sub = px4_main_sub(mode)
        base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        await self.command_long(MAV_CMD_DO_SET_MODE, float(base), float(main), float(sub))
        if confirm:
            await self.wait_mode(mode, self.config.confirm_timeout_s)

    async def land(self, *, confirm: bool = False) -> None:
        """MAV_CMD_NAV_LAND at the current position (PX4 switches to AUTO.LAND)."""
        nan = float("nan")
        await self.command_long(MAV_CMD_NAV_LAND, 0.0, 0.0, 0.0, nan, nan, nan, nan)
        if confirm:
            await self.wait_mode("AUTO.LAND", self.config.confirm_timeout_s)

    async def request_message(self, message: int | str, *params: float) -> Message:
        """MAV_CMD_REQUEST_MESSAGE (512) for a message id or name; returns the ACK (the message follows)."""
        if len(params) > 6:
            raise ValueError("request_message takes at most 6 extra params")
        return await self.command_long(MAV_CMD_REQUEST_MESSAGE, float(message_id(message)), *params)

    async def set_message_interval(self, message: int | str, rate_hz: float | None) -> Message:
        """MAV_CMD_SET_MESSAGE_INTERVAL: ``rate_hz`` > 0 sets the rate, 0 stops the stream, None restores the default."""
        interval_us = message_interval_us(rate_hz)
        return await self.command_long(MAV_CMD_SET_MESSAGE_INTERVAL, float(message_id(message)), interval_us)

    # -- setpoints and vision out ------------------------------------------------------------

    def send_attitude_setpoint(self, cmd: VehicleCommand, autopilot: AutopilotKind) -> AttitudeTarget:
        """Send ``cmd`` as SET_ATTITUDE_TARGET (NED/FRD quaternion; thrust, or climb rate encoded in it).

        Raises :class:`SetpointError` (and sends nothing) for non-finite or out-of-range commands.
        Returns the encoded fields (for logs).
        """
        return self._streams.send_attitude_setpoint(cmd, autopilot)

    def prepare_attitude_setpoint(self, cmd: VehicleCommand, autopilot: AutopilotKind) -> tuple[AttitudeTarget, bytes]:
        """:meth:`send_attitude_setpoint` without the send: the fields and the encoded packet, for
        :meth:`send_prepared_setpoint` (a cycle encodes both vehicles' setpoints, then sends both)."""
        return self._streams.prepare_attitude_setpoint(cmd, autopilot)

    def send_prepared_setpoint(self, packet: bytes) -> None:
        """Send a packet from :meth:`prepare_attitude_setpoint`."""
        self._streams.send_prepared(packet)

    def send_vision_pose(
        self, t_s: float, pos_enu: ArrayLike, quat_enu_flu: ArrayLike, *, vel_enu: ArrayLike | None = None
    ) -> None:
        """Send a mocap pose (capture time ``t_s`` [s] on our monotonic clock) as configured.

        VISION_POSITION_ESTIMATE (usec, NED position, NED/FRD Euler) or ODOMETRY (estimator VISION,
        frame LOCAL_FRD/LOCAL_NED, NED/FRD quaternion). PX4 maps ``usec`` to its clock with TIMESYNC.
        Raises :class:`SetpointError` for a non-finite pose.
        """
        self._streams.send_vision_pose(t_s, pos_enu, quat_enu_flu, vel_enu=vel_enu)

    def reset_vision(self) -> None:
        """Tell the vehicle the vision frame jumped (mocap re-calibrated): increments reset_counter."""
        self._streams.reset_vision()

    # -- receive path ------------------------------------------------------------------------

    def _on_message(self, msg: Message, t_rx: float) -> None:
        mtype = msg.get_type()
        if mtype == "STATUSTEXT":
            self._texts.on_message(msg, t_rx)
        if msg.get_srcComponent() != self.config.component_id:
            return
        if mtype == "HEARTBEAT":
            if msg.autopilot == MAV_AUTOPILOT_INVALID:
                return
            self._heartbeat.on_heartbeat(msg, t_rx)
        elif mtype == "TIMESYNC":
            self._on_timesync(msg, t_rx)
        self._telemetry.observe(mtype, msg, t_rx)
        if self._waiters:
            self._waiters.dispatch(mtype, msg)

    def _on_timesync(self, msg: Message, t_rx: float) -> None:
        if msg.tc1 == 0:
            # The vehicle asks: answer with our clock (the one our vision stamps use).
            self.connection.send(
                mavlink.MAVLink_timesync_message(int(self.clock() * 1e9), msg.ts1), target_system=self.config.system_id
            )
            self.stats.timesync_answered += 1
            return
        t_send = self._ts_pending.pop(msg.ts1, None)
        if t_send is not None:
            self.timesync.observe(t_send, msg.tc1 * 1e-9, t_rx)

    async def _supervise(self) -> None:
        period = min(0.1, self.config.heartbeat_timeout_s / 4)
        next_ts = self.clock()
        while True:
            await asyncio.sleep(period)
            self._heartbeat.check_lost()
            now = self.clock()
            if self.config.timesync_rate_hz > 0 and now >= next_ts and self._heartbeat.last is not None:
                next_ts = now + 1.0 / self.config.timesync_rate_hz
                ts1 = int(now * 1e9)
                self._ts_pending[ts1] = now
                for k in [k for k, t in self._ts_pending.items() if now - t > 5.0]:
                    del self._ts_pending[k]
                self.connection.send(mavlink.MAVLink_timesync_message(0, ts1), target_system=self.config.system_id)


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
    "Sample",
    "StatusText",
    "VehicleLink",
    "VehicleLinkConfig",
    "VehicleLinkStats",
    "VehicleTimeBase",
]
