"""One vehicle seen through a :class:`~groundstation.link.connection.MavConnection`.

:class:`VehicleLink` is built from small parts, each readable on its own:

* heartbeat supervision: ``connected`` while the autopilot's HEARTBEAT (sysid/compid from config)
  is younger than ``heartbeat_timeout_s``; ``mode`` and ``armed`` decoded from it (PX4 table in
  :mod:`groundstation.link.px4`); ``landed_state`` from EXTENDED_SYS_STATE;
* a latest-value telemetry cache: ``latest("ODOMETRY")``, ``time_since("ODOMETRY")``;
* STATUSTEXT to the operator: ``on_statustext`` callback and the ``statustexts`` queue;
* commands: :meth:`VehicleLink.command_long` with retries (``confirmation`` counts up), waiting for
  the matching COMMAND_ACK; :class:`CommandRejected` / :class:`CommandTimeout`;
* ``state()``: our ENU :class:`VehicleState` from ODOMETRY, else LOCAL_POSITION_NED + attitude;
* setpoints out: ``send_attitude_setpoint`` (checked, never NaN or out of range) and
  ``send_vision_pose`` (mocap forwarding);
* clocks: vehicle stamps mapped to our monotonic timeline (:mod:`groundstation.link.clock`),
  TIMESYNC answered (so PX4 can map our vision stamps) and measured.

Nothing here reads the vehicle id from the first heartbeat: messages from other system ids on
the same connection are ignored.
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mavlink

from groundstation.core.types import AutopilotKind, VehicleCommand, VehicleState

from .clock import ClockMapper, TimesyncEstimator
from .connection import MavConnection, Message
from .errors import CommandRejected, CommandTimeout, VehicleTimeout
from .messages import (
    AttitudeTarget,
    SetpointLimits,
    VisionFrame,
    VisionMessage,
    attitude_enu,
    attitude_target,
    local_position_to_state,
    odometry_to_state,
    set_attitude_target_msg,
    vision_odometry_msg,
    vision_position_estimate_msg,
)
from .px4 import (
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    LandedState,
    canonical_mode,
    command_name,
    enum_name,
    is_armed,
    landed_state,
    message_id,
    px4_main_sub,
    px4_mode_name,
)
from .quat import yaw_from_quat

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
MAV_AUTOPILOT_INVALID = 8
_EPOCH_USEC = 10**15  # time_usec above this is UNIX time, below it time since boot


class VehicleTimeBase(str, Enum):
    """Which timeline ``state().t_s`` is on."""

    GROUND = "ground"
    """Vehicle stamps mapped onto the ground station's monotonic clock (live flight, real-time SITL)."""
    VEHICLE = "vehicle"
    """The vehicle's own time since boot [s], unmapped (lockstep simulation, where sim time is the clock)."""


@dataclass(frozen=True)
class VehicleLinkConfig:
    """How to talk to one vehicle.

    Attributes:
        system_id: the vehicle's MAV_SYS_ID (required; never learnt from the first heartbeat).
        component_id: the autopilot's component id (PX4: 1).
        name: shown in messages and errors, e.g. ``"vehicle0"``.
        heartbeat_timeout_s: the vehicle is "lost" when its last HEARTBEAT is older (MAVSDK: 3 s).
        command_timeout_s: wait for a COMMAND_ACK per attempt.
        command_retries: resends after the first attempt (``confirmation`` 1, 2, ...).
        command_in_progress_timeout_s: how long an IN_PROGRESS ack may keep a command pending.
        confirm_timeout_s: arm/disarm/set_mode wait this long for the heartbeat to show the change.
        time_base: timeline of ``state().t_s`` (see :class:`VehicleTimeBase`).
        clock_window_s: window of the vehicle-clock offset estimate.
        state_max_age_s: ODOMETRY older than this gives way to a fresher LOCAL_POSITION_NED.
        limits: what ``send_attitude_setpoint`` refuses.
        vision_message, vision_frame: how ``send_vision_pose`` encodes mocap.
        vision_pos_var_m2, vision_att_var_rad2: vision covariance (None: unknown, PX4 uses its EKF2_EV* noise).
        timesync_rate_hz: our TIMESYNC requests (0: none). PX4's requests are always answered.
        statustext_queue_size: bounded queue of operator messages (oldest dropped).
    """

    system_id: int
    component_id: int = 1
    name: str = ""
    heartbeat_timeout_s: float = 3.0
    command_timeout_s: float = 0.5
    command_retries: int = 3
    command_in_progress_timeout_s: float = 10.0
    confirm_timeout_s: float = 3.0
    time_base: VehicleTimeBase = VehicleTimeBase.GROUND
    clock_window_s: float = 10.0
    state_max_age_s: float = 0.5
    limits: SetpointLimits = field(default_factory=SetpointLimits)
    vision_message: VisionMessage = VisionMessage.VISION_POSITION_ESTIMATE
    vision_frame: VisionFrame = VisionFrame.LOCAL_FRD
    vision_pos_var_m2: float | None = None
    vision_att_var_rad2: float | None = None
    timesync_rate_hz: float = 1.0
    statustext_queue_size: int = 100

    def __post_init__(self) -> None:
        if not 1 <= self.system_id <= 255:
            raise ValueError(f"system_id: must be 1..255, got {self.system_id}")
        if not 0 <= self.component_id <= 255:
            raise ValueError(f"component_id: must be 0..255, got {self.component_id}")
        for name in ("heartbeat_timeout_s", "command_timeout_s", "command_in_progress_timeout_s",
                     "confirm_timeout_s", "clock_window_s", "state_max_age_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be > 0, got {v}")
        if self.command_retries < 0:
            raise ValueError(f"command_retries: must be >= 0, got {self.command_retries}")
        if not (math.isfinite(self.timesync_rate_hz) and self.timesync_rate_hz >= 0):
            raise ValueError(f"timesync_rate_hz: must be >= 0, got {self.timesync_rate_hz}")
        if self.statustext_queue_size < 1:
            raise ValueError(f"statustext_queue_size: must be >= 1, got {self.statustext_queue_size}")


class Sample(NamedTuple):
    """A cached message and its receive time [s, link clock]."""

    msg: Message
    t_rx_s: float


@dataclass(frozen=True)
class StatusText:
    """A STATUSTEXT for the operator (chunked texts already joined)."""

    vehicle: str
    t_s: float
    severity: int
    text: str

    @property
    def severity_name(self) -> str:
        return enum_name("MAV_SEVERITY", self.severity)

    def __str__(self) -> str:
        return f"[{self.vehicle}] {self.severity_name}: {self.text}"


@dataclass
class VehicleLinkStats:
    heartbeats: int = 0
    lost: int = 0
    commands: int = 0
    command_retries: int = 0
    setpoints_sent: int = 0
    setpoints_refused: int = 0
    vision_sent: int = 0
    timesync_answered: int = 0


class _Waiter(NamedTuple):
    msg_type: str
    predicate: Callable[[Message], bool]
    future: asyncio.Future


def _severity_level(severity: int) -> int:
    if severity <= 3:
        return logging.ERROR
    if severity == 4:
        return logging.WARNING
    return logging.INFO if severity <= 6 else logging.DEBUG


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
        self.statustexts: asyncio.Queue[StatusText] = asyncio.Queue(maxsize=config.statustext_queue_size)
        self.on_statustext = on_statustext
        self.on_connection_change = on_connection_change
        self._t0 = self.clock()
        self._cache: dict[str, Sample] = {}
        self._heartbeat: Sample | None = None
        self._connected = False
        self._connected_event = asyncio.Event()
        self._waiters: list[_Waiter] = []
        self._cmd_locks: dict[int, asyncio.Lock] = {}
        self._recent_text: deque[StatusText] = deque(maxlen=8)
        self._text_event = asyncio.Event()
        self._chunks: dict[int, list[str]] = {}
        self._boot_clock = ClockMapper(window_s=config.clock_window_s)
        self._epoch_clock = ClockMapper(window_s=config.clock_window_s)
        self.timesync = TimesyncEstimator()
        self._ts_pending: dict[int, float] = {}
        self._vision_reset_counter = 0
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
        for w in self._waiters:
            if not w.future.done():
                w.future.cancel()
        self._waiters.clear()

    async def __aenter__(self) -> VehicleLink:
        return self

    async def __aexit__(self, *exc) -> None:
        await self.close()

    # -- status ------------------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        """True while the autopilot's last HEARTBEAT is younger than ``heartbeat_timeout_s``."""
        return self._heartbeat is not None and self.clock() - self._heartbeat.t_rx_s < self.config.heartbeat_timeout_s

    @property
    def heartbeat_age_s(self) -> float:
        return math.inf if self._heartbeat is None else self.clock() - self._heartbeat.t_rx_s

    @property
    def mode(self) -> str | None:
        """PX4 mode name from the last heartbeat (``"OFFBOARD"``, ``"AUTO.LOITER"``...), None before one."""
        hb = self._heartbeat
        if hb is None:
            return None
        if not hb.msg.base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return f"BASE({hb.msg.base_mode})"
        return px4_mode_name(hb.msg.custom_mode)

    @property
    def armed(self) -> bool | None:
        return None if self._heartbeat is None else is_armed(self._heartbeat.msg.base_mode)

    @property
    def system_status(self) -> int | None:
        """MAV_STATE from the heartbeat (3 STANDBY, 4 ACTIVE, 5 CRITICAL ...)."""
        return None if self._heartbeat is None else self._heartbeat.msg.system_status

    @property
    def autopilot(self) -> int | None:
        """MAV_AUTOPILOT from the heartbeat (12 = PX4)."""
        return None if self._heartbeat is None else self._heartbeat.msg.autopilot

    @property
    def landed_state(self) -> LandedState | None:
        s = self._cache.get("EXTENDED_SYS_STATE")
        return None if s is None else landed_state(s.msg.landed_state)

    # -- telemetry cache ---------------------------------------------------------------------

    def latest(self, msg_type: str) -> Message | None:
        """The last message of that type (``"ODOMETRY"``) from the vehicle, or None."""
        s = self._cache.get(msg_type)
        return None if s is None else s.msg

    def sample(self, msg_type: str) -> Sample | None:
        return self._cache.get(msg_type)

    def time_since(self, msg_type: str) -> float:
        """Seconds since the last message of that type arrived (inf if never)."""
        s = self._cache.get(msg_type)
        return math.inf if s is None else self.clock() - s.t_rx_s

    def vehicle_time_to_local(self, t_vehicle_s: float, *, usec_epoch: bool = False) -> float | None:
        """A vehicle timestamp [s] on our monotonic timeline (None before any stamped message)."""
        return (self._epoch_clock if usec_epoch else self._boot_clock).to_local(t_vehicle_s)

    @property
    def clock_offset_s(self) -> float | None:
        """``t_local - t_vehicle_boot`` [s] from the telemetry stamps (see :mod:`groundstation.link.clock`)."""
        return self._boot_clock.offset_s

    # -- waiting -----------------------------------------------------------------------------

    def _add_waiter(self, msg_type: str, predicate: Callable[[Message], bool]) -> _Waiter:
        w = _Waiter(msg_type, predicate, asyncio.get_running_loop().create_future())
        self._waiters.append(w)
        return w

    def _drop_waiter(self, w: _Waiter) -> None:
        if w in self._waiters:
            self._waiters.remove(w)

    async def wait_message(self, msg_type: str, timeout_s: float,
                           predicate: Callable[[Message], bool] | None = None) -> Message:
        """The next ``msg_type`` message (matching ``predicate``); :class:`VehicleTimeout` otherwise."""
        w = self._add_waiter(msg_type, predicate or (lambda m: True))
        try:
            return await asyncio.wait_for(w.future, timeout_s)
        except asyncio.TimeoutError:
            raise VehicleTimeout(f"{self.who}: no {msg_type} within {timeout_s:g} s{self._link_hint()}") from None
        finally:
            self._drop_waiter(w)

    async def wait_connected(self, timeout_s: float = 10.0) -> None:
        """Return once the vehicle's heartbeat is seen; :class:`VehicleTimeout` naming what was heard."""
        if self.connected:
            return
        try:
            await asyncio.wait_for(self._wait_heartbeat(), timeout_s)
        except asyncio.TimeoutError:
            raise VehicleTimeout(
                f"{self.who}: no HEARTBEAT from sysid {self.config.system_id} compid {self.config.component_id} "
                f"within {timeout_s:g} s on {self.connection.transport.spec}{self._link_hint()}"
            ) from None

    async def _wait_heartbeat(self) -> None:
        while not self.connected:
            await self._connected_event.wait()
            if not self.connected:
                await asyncio.sleep(0.01)

    async def wait_mode(self, mode: str, timeout_s: float) -> None:
        """Until the heartbeat shows ``mode``; :class:`VehicleTimeout` otherwise."""
        want = canonical_mode(mode)
        if self.mode == want:
            return
        try:
            await self.wait_message("HEARTBEAT", timeout_s,
                                    lambda m: bool(m.base_mode & 1) and px4_mode_name(m.custom_mode) == want)
        except VehicleTimeout:
            raise VehicleTimeout(f"{self.who}: mode still {self.mode} after {timeout_s:g} s, expected {want}") from None

    async def wait_armed(self, armed: bool, timeout_s: float) -> None:
        if self.armed is armed:
            return
        try:
            await self.wait_message("HEARTBEAT", timeout_s, lambda m: is_armed(m.base_mode) == armed)
        except VehicleTimeout:
            raise VehicleTimeout(
                f"{self.who}: still {'disarmed' if armed else 'armed'} after {timeout_s:g} s") from None

    async def wait_landed_state(self, state: LandedState, timeout_s: float) -> None:
        if self.landed_state == state:
            return
        try:
            await self.wait_message("EXTENDED_SYS_STATE", timeout_s, lambda m: m.landed_state == int(state))
        except VehicleTimeout:
            raise VehicleTimeout(f"{self.who}: landed state {self.landed_state} after {timeout_s:g} s, "
                                 f"expected {state.name}") from None

    def _link_hint(self) -> str:
        age = self.heartbeat_age_s
        hb = "never had a heartbeat" if math.isinf(age) else f"last heartbeat {age:.1f} s ago"
        others = sorted(s for s in self.connection.heard_from() if s != self.config.system_id)
        heard = f"; this connection hears sysid(s) {others}" if others else ""
        return f" ({hb}{heard})"

    # -- commands ----------------------------------------------------------------------------

    async def command_long(self, command: int, *params: float, retries: int | None = None,
                           timeout_s: float | None = None) -> Message:
        """Send COMMAND_LONG and wait for its COMMAND_ACK; return the ACK when ACCEPTED.

        ``params`` are param1..param7 (missing ones are 0). Each attempt waits ``timeout_s``
        (config ``command_timeout_s``); up to ``retries`` resends with ``confirmation`` 1, 2, ...
        An IN_PROGRESS ack keeps waiting (no resend) up to ``command_in_progress_timeout_s``.
        One command id is in flight at a time (ACKs only carry the command id).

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
        lock = self._cmd_locks.setdefault(command, asyncio.Lock())
        async with lock:
            t_start = self.clock()
            w = self._add_waiter(
                "COMMAND_ACK",
                lambda m: m.command == command and getattr(m, "target_system", 0) in (0, me_sys)
                and getattr(m, "target_component", 0) in (0, me_comp),
            )
            try:
                attempts = retries + 1
                for attempt in range(attempts):
                    self.stats.commands += 1
                    if attempt:
                        self.stats.command_retries += 1
                        log.info("%s: %s: no ACK, retry %d/%d", self.who, name, attempt, retries)
                    self.connection.send(
                        mavlink.MAVLink_command_long_message(self.config.system_id, self.config.component_id,
                                                             command, min(attempt, 255), *p),
                        target_system=self.config.system_id,
                    )
                    deadline = timeout_s
                    while True:
                        try:
                            ack = await asyncio.wait_for(asyncio.shield(w.future), deadline)
                        except asyncio.TimeoutError:
                            break
                        if ack.result == MAV_RESULT_IN_PROGRESS:
                            w = self._rearm(w)
                            deadline = self.config.command_in_progress_timeout_s
                            continue
                        if ack.result == MAV_RESULT_ACCEPTED:
                            return ack
                        reason = await self._reason_since(t_start)
                        result = enum_name("MAV_RESULT", ack.result)
                        because = f" (vehicle says: {reason!r})" if reason else ""
                        raise CommandRejected(f"{self.who}: {name} rejected: {result}{because}",
                                              command=command, vehicle=self.who, result=ack.result, reason=reason)
                raise CommandTimeout(
                    f"{self.who}: no COMMAND_ACK for {name} after {attempts} attempt(s) "
                    f"({self.clock() - t_start:.1f} s){self._link_hint()}",
                    command=command, vehicle=self.who,
                )
            finally:
                self._drop_waiter(w)

    def _rearm(self, w: _Waiter) -> _Waiter:
        self._drop_waiter(w)
        return self._add_waiter(w.msg_type, w.predicate)

    async def _reason_since(self, t_start: float, grace_s: float = 0.15) -> str | None:
        """The latest STATUSTEXT since ``t_start``, waiting briefly (PX4 may send it just after the ACK)."""
        def latest() -> str | None:
            texts = [t for t in self._recent_text if t.t_s >= t_start]
            return texts[-1].text if texts else None

        if latest() is None:
            self._text_event.clear()
            try:
                await asyncio.wait_for(self._text_event.wait(), grace_s)
            except asyncio.TimeoutError:
                pass
        return latest()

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
        if rate_hz is None:
            interval_us = 0.0
        elif not math.isfinite(rate_hz) or rate_hz < 0:
            raise ValueError(f"rate_hz: must be >= 0 or None, got {rate_hz}")
        elif rate_hz == 0:
            interval_us = -1.0
        else:
            interval_us = 1e6 / rate_hz
        return await self.command_long(MAV_CMD_SET_MESSAGE_INTERVAL, float(message_id(message)), interval_us)

    # -- state -------------------------------------------------------------------------------

    def _vehicle_time(self, t_vehicle_s: float, t_rx_s: float, *, epoch: bool = False) -> float:
        if self.config.time_base == VehicleTimeBase.VEHICLE:
            return t_vehicle_s
        t = (self._epoch_clock if epoch else self._boot_clock).to_local(t_vehicle_s)
        return t_rx_s if t is None else t

    def state(self) -> VehicleState | None:
        """Latest ENU state: ODOMETRY if fresh, else LOCAL_POSITION_NED + ATTITUDE_QUATERNION/ATTITUDE.

        ``t_s`` is the vehicle's measurement time on the configured timeline (GROUND: our monotonic
        clock). Velocity the vehicle did not report is NaN. None before any position arrived.
        """
        odo = self._cache.get("ODOMETRY")
        lpos = self._cache.get("LOCAL_POSITION_NED")
        if odo is not None and (lpos is None or self.clock() - odo.t_rx_s <= self.config.state_max_age_s
                                or odo.t_rx_s >= lpos.t_rx_s):
            usec = odo.msg.time_usec
            st = odometry_to_state(odo.msg, self._vehicle_time(usec * 1e-6, odo.t_rx_s, epoch=usec >= _EPOCH_USEC))
            if st is not None:
                if st.quat_wxyz is None:
                    q = attitude_enu(self.latest("ATTITUDE_QUATERNION"), self.latest("ATTITUDE"))
                    if q is not None:
                        st = VehicleState(st.t_s, st.pos_m, st.vel_m_s, yaw_from_quat(q), q)
                return st
        if lpos is None:
            return None
        t = self._vehicle_time(lpos.msg.time_boot_ms * 1e-3, lpos.t_rx_s)
        return local_position_to_state(lpos.msg, t, self.latest("ATTITUDE_QUATERNION"), self.latest("ATTITUDE"))

    # -- setpoints and vision out ------------------------------------------------------------

    def _time_boot_ms(self) -> int:
        return int((self.clock() - self._t0) * 1000.0)

    def send_attitude_setpoint(self, cmd: VehicleCommand, autopilot: AutopilotKind) -> AttitudeTarget:
        """Send ``cmd`` as SET_ATTITUDE_TARGET (NED/FRD quaternion; thrust, or climb rate encoded in it).

        Raises :class:`SetpointError` (and sends nothing) for non-finite or out-of-range commands.
        Returns the encoded fields (for logs).
        """
        try:
            target = attitude_target(cmd, autopilot, self.config.limits, who=self.who)
        except Exception:
            self.stats.setpoints_refused += 1
            raise
        self.connection.send(
            set_attitude_target_msg(target, self._time_boot_ms(), self.config.system_id, self.config.component_id),
            target_system=self.config.system_id,
        )
        self.stats.setpoints_sent += 1
        return target

    def send_vision_pose(self, t_s: float, pos_enu, quat_enu_flu, *, vel_enu=None) -> None:  # noqa: ANN001
        """Send a mocap pose (capture time ``t_s`` on our monotonic clock) as configured.

        VISION_POSITION_ESTIMATE (usec, NED position, NED/FRD Euler) or ODOMETRY (estimator VISION,
        frame LOCAL_FRD/LOCAL_NED, NED/FRD quaternion). PX4 maps ``usec`` to its clock with TIMESYNC.
        Raises :class:`SetpointError` for a non-finite pose.
        """
        c = self.config
        if c.vision_message == VisionMessage.ODOMETRY:
            msg = vision_odometry_msg(t_s, pos_enu, quat_enu_flu, vel_enu=vel_enu, frame=c.vision_frame,
                                      reset_counter=self._vision_reset_counter, pos_var_m2=c.vision_pos_var_m2,
                                      att_var_rad2=c.vision_att_var_rad2, who=self.who)
        else:
            msg = vision_position_estimate_msg(t_s, pos_enu, quat_enu_flu, reset_counter=self._vision_reset_counter,
                                               pos_var_m2=c.vision_pos_var_m2, att_var_rad2=c.vision_att_var_rad2,
                                               who=self.who)
        self.connection.send(msg, target_system=c.system_id)
        self.stats.vision_sent += 1

    def reset_vision(self) -> None:
        """Tell the vehicle the vision frame jumped (mocap re-calibrated): increments reset_counter."""
        self._vision_reset_counter = (self._vision_reset_counter + 1) % 256

    # -- receive path ------------------------------------------------------------------------

    def _on_message(self, msg: Message, t_rx: float) -> None:
        mtype = msg.get_type()
        if mtype == "STATUSTEXT":
            self._on_statustext(msg, t_rx)
        if msg.get_srcComponent() != self.config.component_id:
            return
        if mtype == "HEARTBEAT":
            if msg.autopilot == MAV_AUTOPILOT_INVALID:
                return
            self._heartbeat = Sample(msg, t_rx)
            self.stats.heartbeats += 1
            if not self._connected:
                self._set_connected(True)
        elif mtype == "TIMESYNC":
            self._on_timesync(msg, t_rx)
        boot_ms = getattr(msg, "time_boot_ms", None)
        if boot_ms is not None:
            self._boot_clock.observe(boot_ms * 1e-3, t_rx)
        elif mtype == "ODOMETRY":
            if msg.time_usec >= _EPOCH_USEC:
                self._epoch_clock.observe(msg.time_usec * 1e-6, t_rx)
            else:
                self._boot_clock.observe(msg.time_usec * 1e-6, t_rx)
        self._cache[mtype] = Sample(msg, t_rx)
        if self._waiters:
            for w in tuple(self._waiters):
                if w.msg_type == mtype and not w.future.done() and w.predicate(msg):
                    w.future.set_result(msg)

    def _on_statustext(self, msg: Message, t_rx: float) -> None:
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("utf-8", "replace")
        text = text.rstrip("\x00")
        chunk_id = getattr(msg, "id", 0)
        if chunk_id:
            parts = self._chunks.setdefault(chunk_id, [])
            parts.append(text)
            if len(text) >= 50 and len(parts) < 20:
                return
            text = "".join(self._chunks.pop(chunk_id))
            if len(self._chunks) > 8:
                self._chunks.clear()
        st = StatusText(self.who, t_rx, int(msg.severity), text)
        self._recent_text.append(st)
        self._text_event.set()
        log.log(_severity_level(st.severity), "%s", st)
        if self.statustexts.full():
            self.statustexts.get_nowait()
        self.statustexts.put_nowait(st)
        if self.on_statustext is not None:
            self.on_statustext(st)

    def _on_timesync(self, msg: Message, t_rx: float) -> None:
        if msg.tc1 == 0:
            # The vehicle asks: answer with our clock (the one our vision stamps use).
            self.connection.send(mavlink.MAVLink_timesync_message(int(self.clock() * 1e9), msg.ts1),
                                 target_system=self.config.system_id)
            self.stats.timesync_answered += 1
            return
        t_send = self._ts_pending.pop(msg.ts1, None)
        if t_send is not None:
            self.timesync.observe(t_send, msg.tc1 * 1e-9, t_rx)

    def _set_connected(self, value: bool) -> None:
        self._connected = value
        if value:
            self._connected_event.set()
            log.info("%s: connected (%s, %s)", self.who, self.mode, "armed" if self.armed else "disarmed")
        else:
            self._connected_event.clear()
            self.stats.lost += 1
            log.warning("%s: LOST: no heartbeat for %.1f s", self.who, self.heartbeat_age_s)
        if self.on_connection_change is not None:
            try:
                self.on_connection_change(value)
            except Exception:  # noqa: BLE001 - a bad callback must not stop supervision
                log.exception("%s: on_connection_change failed", self.who)

    async def _supervise(self) -> None:
        period = min(0.1, self.config.heartbeat_timeout_s / 4)
        next_ts = self.clock()
        while True:
            await asyncio.sleep(period)
            if self._connected and not self.connected:
                self._set_connected(False)
            now = self.clock()
            if self.config.timesync_rate_hz > 0 and now >= next_ts and self._heartbeat is not None:
                next_ts = now + 1.0 / self.config.timesync_rate_hz
                ts1 = int(now * 1e9)
                self._ts_pending[ts1] = now
                for k in [k for k, t in self._ts_pending.items() if now - t > 5.0]:
                    del self._ts_pending[k]
                self.connection.send(mavlink.MAVLink_timesync_message(0, ts1), target_system=self.config.system_id)


__all__ = [
    "Sample",
    "StatusText",
    "VehicleLink",
    "VehicleLinkConfig",
    "VehicleLinkStats",
    "VehicleTimeBase",
]
