"""``Px4Vehicle``: the protocol state machine of one simulated PX4 autopilot, without sockets.

``handle_message(msg, now_s, link)`` takes one decoded pymavlink message and returns the replies
(:class:`~sitl.px4.types.Outgoing`, each naming its link); ``tick(now_s, wall_s)`` advances the
commander (failsafes, auto-disarm, land detector, auto modes) and returns the telemetry that is
due. ``update_truth(truth)`` feeds the physics state in, ``setpoint`` is what goes to the physics
(``None``: motors off). Time is simulated time in seconds since the vehicle booted.

Frames: every message in or out goes through :mod:`groundstation.frames`; inside, ENU/FLU.
What follows PX4 and what is simplified is listed in docs/sitl.md.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from groundstation import frames  # noqa: E402

from . import streams  # noqa: E402
from .autopilot import ControllerLimits, MotionTarget, PositionController  # noqa: E402
from .mathutil import euler_from_quat, finite, quat_from_euler  # noqa: E402
from .modes import FlightMode  # noqa: E402
from .parameters import ParamStore, decode_value, encode_value  # noqa: E402
from .interfaces import AttitudeSetpoint, Link, Outgoing, SetpointInput, VehicleConfig, VehicleTruth  # noqa: E402

COMP_ID = 1  # MAV_COMP_ID_AUTOPILOT1
FORCE_MAGIC = 21196.0

LANDED_UNDEFINED = mavlink.MAV_LANDED_STATE_UNDEFINED
ON_GROUND = mavlink.MAV_LANDED_STATE_ON_GROUND
IN_AIR = mavlink.MAV_LANDED_STATE_IN_AIR
TAKEOFF = mavlink.MAV_LANDED_STATE_TAKEOFF
LANDING = mavlink.MAV_LANDED_STATE_LANDING

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
TEMPORARILY_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
DENIED = mavlink.MAV_RESULT_DENIED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
FAILED = mavlink.MAV_RESULT_FAILED

SEV_EMERGENCY = mavlink.MAV_SEVERITY_EMERGENCY
SEV_CRITICAL = mavlink.MAV_SEVERITY_CRITICAL
SEV_WARNING = mavlink.MAV_SEVERITY_WARNING
SEV_INFO = mavlink.MAV_SEVERITY_INFO

# ODOMETRY estimator types PX4 hands to EKF2 as visual odometry (mavlink_receiver.cpp)
_FUSED_ODOMETRY_ESTIMATORS = (
    mavlink.MAV_ESTIMATOR_TYPE_UNKNOWN,
    mavlink.MAV_ESTIMATOR_TYPE_NAIVE,
    mavlink.MAV_ESTIMATOR_TYPE_VISION,
    mavlink.MAV_ESTIMATOR_TYPE_VIO,
)

# COM_OBL_RC_ACT -> mode (simplified: position-like actions hold position)
_OFFBOARD_LOSS_ACTIONS = {
    0: "Position", 1: "Altitude", 2: "Stabilized", 3: "Return", 4: "Land", 5: "Hold", 6: "Terminate", 7: "Disarm",
}

_LIFTOFF_HEIGHT_M = 0.10      # above the boot ground height: in the air
_CONTACT_HEIGHT_M = 0.08      # below it (without a physics contact flag): touching the ground
_LANDED_SPEED_M_S = 0.20
_LANDED_CONFIRM_S = 0.35
_TAKEOFF_DONE_M = 0.10        # AUTO.TAKEOFF -> Hold when this close to the take-off altitude
_RTL_ARRIVED_M = 0.30
_EARTH_RADIUS_M = 6371000.0
_INT32_MAX = 2147483647


@dataclass(frozen=True)
class Estimate:
    """What the simulated EKF2 reports [ENU/FLU]. ``xy_valid``: horizontal position usable."""

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    quat_wxyz: np.ndarray
    omega_rad_s: np.ndarray
    xy_valid: bool
    z_valid: bool
    source: str  # "gps" (SITL truth), "vision", or "none"


@dataclass
class _Vision:
    t_rx_s: float
    pos_enu: np.ndarray
    vel_enu: np.ndarray | None


@dataclass
class _Command:
    command: int
    params: tuple[float, float, float, float, float, float, float]
    target_system: int
    target_component: int
    src_system: int
    src_component: int


class Px4Vehicle:
    """One PX4 SITL instance's MAVLink behaviour (sysid ``instance + 1``, compid 1)."""

    def __init__(self, config: VehicleConfig = VehicleConfig(), *, boot_s: float = 0.0) -> None:
        self.config = config
        self.sysid = config.sysid
        self.compid = COMP_ID
        overrides = {"MAV_SYS_ID": float(self.sysid)}
        overrides.update(dict(config.params))
        self.params = ParamStore(overrides)
        self._boot_s = boot_s
        self.armed = False
        self.terminated = False
        self.user_mode = FlightMode.AUTO_LOITER
        self.failsafe_mode: FlightMode | None = None
        self.landed_state = ON_GROUND
        self._nav_prev: FlightMode | None = None
        self._truth: VehicleTruth | None = None
        self._ground_z: float | None = None
        self._home_pos: np.ndarray | None = None
        self._home_yaw = 0.0
        self._last_proof_s = -math.inf
        self._proof_kind: str | None = None  # "attitude" | "position"
        self._offboard_att: AttitudeSetpoint | None = None
        self._offboard_target: MotionTarget | None = None
        self._vision: _Vision | None = None
        self._arm_time_s = 0.0
        self._took_off = False
        self._landed_since_s: float | None = None
        self._contact_since_s: float | None = None
        self._target: MotionTarget | None = None
        self._takeoff_alt_rel_m: float | None = None
        self._rtl_phase = "return"
        self._descend_only = False
        self._ctrl = PositionController(config.setpoint_input)
        self._setpoint: AttitudeSetpoint | None = None
        self._last_tick_s: float | None = None
        self._last_wall_heartbeat: float | None = None
        self._last_sim_heartbeat: float | None = None
        self._streams = {
            Link.API: streams.StreamSchedule(Link.API),
            Link.GCS: streams.StreamSchedule(Link.GCS, raised_gcs_rates=config.gcs_link_raised_rates),
        }
        self._statustext_out: list[Outgoing] = []
        self._hover_est = self.params["MPC_THR_HOVER"]
        self._prev_vz: float | None = None
        self._battery_used_mah = 0.0
        self._battery_current_a = 0.0
        self.counters: dict[str, int] = {
            "messages_in": 0, "ignored_wrong_target": 0, "vision_in": 0, "vision_rejected": 0,
            "setpoints_in": 0, "commands_in": 0,
        }

    # ------------------------------------------------------------------ state read-outs
    @property
    def nav_mode(self) -> FlightMode:
        """The mode PX4 flies (and reports): the failsafe's fallback if one is active."""
        if self.terminated:
            return FlightMode.TERMINATION
        return self.failsafe_mode or self.user_mode

    @property
    def setpoint(self) -> AttitudeSetpoint | None:
        """Inner-loop setpoint for the physics now; ``None`` = motors off."""
        if not self.armed or self.terminated:
            return None
        return self._setpoint

    @property
    def failsafe_active(self) -> bool:
        return self.failsafe_mode is not None and self.armed

    @property
    def home_pos_m(self) -> np.ndarray | None:
        return None if self._home_pos is None else self._home_pos.copy()

    def offboard_signal_fresh(self, now_s: float) -> bool:
        return now_s - self._last_proof_s <= self.params["COM_OF_LOSS_T"]

    def offboard_available(self, now_s: float) -> bool:
        """PX4's offboardCheck: a fresh stream, and the estimate its control level needs."""
        if not self.offboard_signal_fresh(now_s):
            return False
        if self._proof_kind == "position":
            return self.estimate(now_s).xy_valid
        return True

    def time_boot_ms(self, now_s: float) -> int:
        return max(0, int(round((now_s - self._boot_s) * 1000.0))) & 0xFFFFFFFF

    def time_usec(self, now_s: float) -> int:
        return max(0, int(round((now_s - self._boot_s) * 1e6)))

    # ------------------------------------------------------------------ physics in
    def update_truth(self, truth: VehicleTruth) -> None:
        self._truth = truth
        if self._ground_z is None:
            self._ground_z = float(truth.pos_m[2])
        if self._home_pos is None:
            self._home_pos = np.array(truth.pos_m, dtype=float)
            self._home_yaw = euler_from_quat(truth.quat_wxyz)[2]

    def estimate(self, now_s: float) -> Estimate:
        """The simulated EKF2 output: SITL truth, or the external vision input when configured."""
        t = self._truth
        if t is None:
            z3 = np.zeros(3)
            return Estimate(z3, z3.copy(), np.array([1.0, 0, 0, 0]), z3.copy(), False, False, "none")
        ev_ctrl = self.params.int("EKF2_EV_CTRL")
        gps_ctrl = self.params.int("EKF2_GPS_CTRL")
        hgt_ref = self.params.int("EKF2_HGT_REF")
        v = self._vision
        vision_fresh = v is not None and now_s - v.t_rx_s <= self.config.vision_timeout_s
        pos = np.array(t.pos_m, dtype=float)
        vel = np.array(t.vel_m_s, dtype=float)
        source = "none"
        xy_valid = False
        if vision_fresh and ev_ctrl & 1:
            pos[:2] = v.pos_enu[:2]
            if v.vel_enu is not None and ev_ctrl & 4:
                vel = v.vel_enu.copy()
            xy_valid, source = True, "vision"
        elif gps_ctrl & 1:
            xy_valid, source = True, "gps"
        if hgt_ref == 3:
            if vision_fresh and ev_ctrl & 2:
                pos[2] = v.pos_enu[2]
                z_valid = True
            else:
                z_valid = False
        else:
            z_valid = True  # baro / GPS height: SITL truth
        return Estimate(pos, vel, np.array(t.quat_wxyz, dtype=float), np.array(t.omega_rad_s, dtype=float),
                        xy_valid and z_valid, z_valid, source)

    # ------------------------------------------------------------------ messages in
    def handle_message(self, msg, now_s: float, link: Link = Link.API) -> list[Outgoing]:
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

    def _target_ok(self, target_system: int, target_component: int) -> bool:
        return target_system == self.sysid and target_component in (self.compid, 0)

    def _setpoint_target_ok(self, target_system: int, target_component: int) -> bool:
        return target_system in (self.sysid, 0) and target_component in (self.compid, 0)

    def _on_command_long(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        cmd = _Command(msg.command, p, msg.target_system, msg.target_component,
                       msg.get_srcSystem(), msg.get_srcComponent())
        if not self._command_target_ok(cmd):
            self.counters["ignored_wrong_target"] += 1
            return []
        lim = float(np.nextafter(np.float32(_INT32_MAX), np.float32(0)))
        if finite(msg.param5) and finite(msg.param6) and msg.param5 >= lim and msg.param6 >= lim:
            return [self._ack(link, cmd, DENIED)]  # INT32_MAX sent in a COMMAND_LONG (PX4 check)
        return self._on_command(cmd, now_s, link)

    def _on_command_int(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if msg.x == 0x7FF80000 and msg.y == 0x7FF80000:  # NaN sent as int (PX4 check)
            cmd = _Command(msg.command, (0,) * 7, msg.target_system, msg.target_component,
                           msg.get_srcSystem(), msg.get_srcComponent())
            return [self._ack(link, cmd, DENIED)] if self._command_target_ok(cmd) else []
        if msg.x == _INT32_MAX and msg.y == _INT32_MAX:
            p5 = p6 = math.nan
        else:
            p5, p6 = msg.x / 1e7, msg.y / 1e7
        p = (msg.param1, msg.param2, msg.param3, msg.param4, p5, p6, msg.z)
        cmd = _Command(msg.command, p, msg.target_system, msg.target_component,
                       msg.get_srcSystem(), msg.get_srcComponent())
        if not self._command_target_ok(cmd):
            self.counters["ignored_wrong_target"] += 1
            return []
        return self._on_command(cmd, now_s, link)

    def _command_target_ok(self, cmd: _Command) -> bool:
        if cmd.command in (mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION):
            return cmd.target_system in (0, self.sysid)
        return self._target_ok(cmd.target_system, cmd.target_component)

    def _ack(self, link: Link, cmd: _Command, result: int) -> Outgoing:
        return Outgoing(link, mavlink.MAVLink_command_ack_message(
            cmd.command, result, 0, 0, cmd.src_system, cmd.src_component))

    def _on_command(self, cmd: _Command, now_s: float, link: Link) -> list[Outgoing]:
        self.counters["commands_in"] += 1
        c = cmd.command
        p = cmd.params
        extra: list[Outgoing] = []
        if c == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            result = self._cmd_arm(p[0], p[1], now_s)
        elif c == mavlink.MAV_CMD_DO_SET_MODE:
            result = self._cmd_set_mode(p[0], p[1], p[2], now_s)
        elif c == mavlink.MAV_CMD_NAV_LAND:
            result = self._request_mode(FlightMode.AUTO_LAND, now_s)
        elif c == mavlink.MAV_CMD_NAV_TAKEOFF:
            result = self._cmd_takeoff(p[6], now_s)
        elif c == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            result = self._request_mode(FlightMode.AUTO_RTL, now_s)
        elif c == mavlink.MAV_CMD_DO_FLIGHTTERMINATION:
            result = ACCEPTED
            if finite(p[0]) and p[0] > 0.5:
                self._terminate(now_s)
        elif c == mavlink.MAV_CMD_REQUEST_MESSAGE:
            if not finite(p[0]):
                result = DENIED
            else:
                extra, result = self._request_message(int(round(p[0])), now_s, link)
        elif c == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            extra, result = self._request_message(streams.AUTOPILOT_VERSION, now_s, link)
        elif c == mavlink.MAV_CMD_GET_HOME_POSITION:
            extra, result = self._request_message(streams.HOME_POSITION, now_s, link)
        elif c == mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION:
            result = DENIED  # PROTOCOL_VERSION is not in pymavlink's common dialect
        elif c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._cmd_set_message_interval(p, link)
        elif c == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL:
            result = ACCEPTED
            if finite(p[0]):
                msg_id = int(p[0] + 0.5)
                iv = self._streams[link].interval_s(msg_id)
                us = -1 if iv is None else int(round(iv * 1e6))
                extra = [Outgoing(link, mavlink.MAVLink_message_interval_message(msg_id, us))]
        else:
            result = UNSUPPORTED
        return extra + [self._ack(link, cmd, result)]

    def _cmd_set_message_interval(self, p, link: Link) -> int:
        if not finite(p[0]):
            return FAILED
        msg_id = int(p[0] + 0.5)
        if msg_id == streams.HEARTBEAT:
            return FAILED
        for extra_param in (p[2], p[3], p[6]):  # PX4 refuses param3/4/7 it does not support
            if finite(extra_param) and int(extra_param + 0.5) != 0:
                return FAILED
        interval = p[1] if finite(p[1]) else 0.0
        return ACCEPTED if self._streams[link].set_interval_us(msg_id, interval) else FAILED

    def _request_message(self, msg_id: int, now_s: float, link: Link) -> tuple[list[Outgoing], int]:
        if msg_id == streams.AUTOPILOT_VERSION:
            return [Outgoing(link, self._msg_autopilot_version())], ACCEPTED
        if msg_id in streams.STREAMABLE and msg_id != streams.TIMESYNC:
            m = self._build(msg_id, now_s, self.estimate(now_s))
            if m is not None:
                return [Outgoing(link, m)], ACCEPTED
        return [], DENIED

    # ------------------------------------------------------------------ commander
    def _statustext(self, severity: int, text: str) -> None:
        data = text.encode("ascii", "replace")[:50]
        for lk in Link:
            self._statustext_out.append(Outgoing(lk, mavlink.MAVLink_statustext_message(severity, data)))

    def notify(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT (all links) for the next reply or tick, e.g. a simulation event."""
        self._statustext(severity, text)

    def _take_statustexts(self) -> list[Outgoing]:
        out, self._statustext_out = self._statustext_out, []
        return out

    def _arming_refusal(self, now_s: float) -> str | None:
        mode = self.nav_mode
        est = self.estimate(now_s)
        if self.terminated:
            return "Arming denied: flight termination active"
        if mode is FlightMode.OFFBOARD and not self.offboard_available(now_s):
            return "Arming denied: offboard control signal lost"
        if mode in (FlightMode.AUTO_LAND, FlightMode.AUTO_RTL):
            return f"Arming denied: not possible in {mode.label}"
        if mode in (FlightMode.AUTO_LOITER, FlightMode.AUTO_TAKEOFF) and not est.xy_valid:
            return "Arming denied: local position estimate invalid"
        if not est.z_valid:
            return "Arming denied: height estimate invalid"
        if self._battery_remaining() < 0.05:
            return "Arming denied: battery critically low"
        return None

    def _cmd_arm(self, p1: float, p2: float, now_s: float) -> int:
        if not finite(p1):
            return DENIED
        action = int(round(p1))
        force = finite(p2) and abs(p2 - FORCE_MAGIC) < 0.5
        if action == 1:
            if self.armed:
                return ACCEPTED
            reason = self._arming_refusal(now_s)  # preflight checks run also when forced
            if reason is not None:
                self._statustext(SEV_CRITICAL, reason)
                return TEMPORARILY_REJECTED
            self._arm(now_s)
            return ACCEPTED
        if action == 0:
            if not self.armed:
                return ACCEPTED
            if self.landed_state != ON_GROUND and not force:
                self._statustext(SEV_CRITICAL, "Disarming denied: not landed")
                return TEMPORARILY_REJECTED
            self._disarm(now_s, "Disarmed by external command")
            return ACCEPTED
        return DENIED

    def _arm(self, now_s: float) -> None:
        self.armed = True
        self._arm_time_s = now_s
        self._took_off = self.landed_state != ON_GROUND
        self._landed_since_s = None
        self._ctrl.reset()
        self._hover_est = self.params["MPC_THR_HOVER"]
        if self._truth is not None and self.landed_state == ON_GROUND:
            self._home_pos = np.array(self._truth.pos_m, dtype=float)  # PX4 sets home on arming
            self._home_yaw = euler_from_quat(self._truth.quat_wxyz)[2]
        self._enter_nav(self.nav_mode, now_s)
        self._statustext(SEV_INFO, "Armed by external command")

    def _disarm(self, now_s: float, why: str) -> None:
        self.armed = False
        self.failsafe_mode = None
        self.user_mode = FlightMode.AUTO_LOITER  # PX4 returns to Hold after disarming
        self._setpoint = None
        self._ctrl.reset()
        self._enter_nav(self.nav_mode, now_s)
        self._statustext(SEV_INFO, why)

    def _terminate(self, now_s: float) -> None:
        self.terminated = True
        self.armed = False
        self._setpoint = None
        self._statustext(SEV_EMERGENCY, "Flight termination active")

    def _mode_refusal(self, mode: FlightMode, now_s: float) -> str | None:
        if self.terminated:
            return "Flight termination active"
        if mode.needs_manual_input:
            return f"Switching to {mode.label} is currently not possible: no manual control input"
        if mode is FlightMode.AUTO_MISSION:
            return "Switching to AUTO.MISSION is currently not possible: no valid mission"
        if mode in (FlightMode.AUTO_FOLLOW_TARGET, FlightMode.AUTO_PRECLAND, FlightMode.TERMINATION):
            return f"Switching to {mode.label} is not supported by this simulator"
        if mode is FlightMode.OFFBOARD:
            if not self.offboard_signal_fresh(now_s):
                return "Switching to Offboard is currently not possible: no offboard signal"
            if not self.offboard_available(now_s):
                return "Switching to Offboard is currently not possible: no local position"
        if mode in (FlightMode.AUTO_LOITER, FlightMode.AUTO_TAKEOFF, FlightMode.AUTO_RTL):
            if not self.estimate(now_s).xy_valid:
                return f"Switching to {mode.label} is currently not possible: no local position"
        return None

    def _request_mode(self, mode: FlightMode, now_s: float) -> int:
        reason = self._mode_refusal(mode, now_s)
        if reason is not None:
            self._statustext(SEV_CRITICAL, reason)
            return TEMPORARILY_REJECTED
        self._set_user_mode(mode, now_s)
        return ACCEPTED

    def _cmd_set_mode(self, p1: float, p2: float, p3: float, now_s: float) -> int:
        if not finite(p1) or not (int(p1) & 1):
            return DENIED  # only custom modes (PX4's base-mode-only requests are not simulated)
        main_mode = int(round(p2)) if finite(p2) else 0
        sub_mode = int(round(p3)) if finite(p3) else 0
        mode = FlightMode.from_main_sub(main_mode, sub_mode)
        if mode is None:
            return DENIED
        if mode is self.user_mode and self.failsafe_mode is None:
            return ACCEPTED
        return self._request_mode(mode, now_s)

    def _cmd_takeoff(self, p7: float, now_s: float) -> int:
        reason = self._mode_refusal(FlightMode.AUTO_TAKEOFF, now_s)
        if reason is not None:
            self._statustext(SEV_CRITICAL, reason)
            return TEMPORARILY_REJECTED
        rel = None
        if finite(p7) and self._home_pos is not None:
            rel = p7 - (self.config.home_alt_m + float(self._home_pos[2]))
            if rel < 0.5:
                rel = None
        self._takeoff_alt_rel_m = rel
        self._set_user_mode(FlightMode.AUTO_TAKEOFF, now_s, keep_takeoff_alt=True)
        return ACCEPTED

    def _set_user_mode(self, mode: FlightMode, now_s: float, *, keep_takeoff_alt: bool = False) -> None:
        if not keep_takeoff_alt:
            self._takeoff_alt_rel_m = None
        self.user_mode = mode
        self.failsafe_mode = None
        self._enter_nav(self.nav_mode, now_s)

    def _enter_nav(self, mode: FlightMode, now_s: float) -> None:
        """Set up the target of the mode PX4 now flies (called on every change of nav mode)."""
        self._nav_prev = mode
        self._ctrl.reset()
        self._descend_only = False
        est = self.estimate(now_s)
        yaw = euler_from_quat(est.quat_wxyz)[2] if self._truth is not None else 0.0
        if mode is FlightMode.AUTO_LOITER:
            self._target = MotionTarget.hold(est.pos_m, yaw)
        elif mode is FlightMode.AUTO_TAKEOFF:
            alt = self._takeoff_alt_rel_m if self._takeoff_alt_rel_m is not None else self.params["MIS_TAKEOFF_ALT"]
            ground = self._home_pos[2] if self._home_pos is not None else est.pos_m[2]
            self._target = MotionTarget.hold(np.array([est.pos_m[0], est.pos_m[1], ground + alt]), yaw)
        elif mode is FlightMode.AUTO_LAND:
            self._target = MotionTarget.hold(est.pos_m, yaw)
            self._descend_only = not est.xy_valid
        elif mode is FlightMode.AUTO_RTL:
            self._rtl_phase = "return"
            home = self._home_pos if self._home_pos is not None else est.pos_m
            self._target = MotionTarget.hold(np.array([home[0], home[1], est.pos_m[2]]), yaw)
        else:
            self._target = None

    # ------------------------------------------------------------------ setpoints and vision in
    def _on_set_attitude_target(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if not self._setpoint_target_ok(msg.target_system, msg.target_component):
            self.counters["ignored_wrong_target"] += 1
            return []
        mask = int(msg.type_mask)
        prev = self._offboard_att
        if mask & 128:  # attitude ignored: keep the last attitude setpoint (rate control simplified)
            if prev is not None:
                roll, pitch, yaw = prev.roll_rad, prev.pitch_rad, prev.yaw_rad
            elif self._truth is not None:
                roll, pitch, yaw = euler_from_quat(self._truth.quat_wxyz)
            else:
                roll = pitch = yaw = 0.0
        else:
            q = np.array(msg.q, dtype=float)
            if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-6:
                return []
            roll, pitch, yaw = euler_from_quat(frames.quat_ned_frd_to_enu_flu(q / np.linalg.norm(q)))
        if mask & 64:  # thrust ignored: keep the last one
            if prev is not None:
                sp_thrust, sp_climb = prev.thrust, prev.climb_rate_m_s
            else:
                sp_thrust, sp_climb = self._hover_thrust_or_zero_climb()
        else:
            if not finite(msg.thrust):
                return []
            t = frames.thrust_to_px4(msg.thrust)  # clamp to [0, 1]
            if self.config.setpoint_input is SetpointInput.CLIMB_RATE:
                sp_thrust, sp_climb = None, (t - 0.5) * 2.0 * self.config.climb_rate_max_m_s
            else:
                sp_thrust, sp_climb = t, None
        self._offboard_att = AttitudeSetpoint(roll, pitch, yaw, climb_rate_m_s=sp_climb, thrust=sp_thrust)
        self._last_proof_s = now_s
        self._proof_kind = "attitude"
        self.counters["setpoints_in"] += 1
        if self.nav_mode is FlightMode.OFFBOARD and self.armed:
            self._setpoint = self._offboard_att  # applied at once, as PX4's attitude controller does
        return []

    def _hover_thrust_or_zero_climb(self) -> tuple[float | None, float | None]:
        if self.config.setpoint_input is SetpointInput.CLIMB_RATE:
            return None, 0.0
        return self.params["MPC_THR_HOVER"], None

    def _on_set_position_target_local_ned(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if not self._setpoint_target_ok(msg.target_system, msg.target_component):
            self.counters["ignored_wrong_target"] += 1
            return []
        frame = int(msg.coordinate_frame)
        if frame not in (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_NED):
            return []  # PX4 supports LOCAL_NED and BODY_NED only
        mask = int(msg.type_mask)

        def vec(values, bits):
            return np.array([v if not (mask & b) and finite(v) else np.nan for v, b in zip(values, bits)])

        pos = vec((msg.x, msg.y, msg.z), (1, 2, 4))
        vel = vec((msg.vx, msg.vy, msg.vz), (8, 16, 32))
        acc = vec((msg.afx, msg.afy, msg.afz), (64, 128, 256))
        yaw_ned = msg.yaw if not (mask & 1024) and finite(msg.yaw) else math.nan
        yaw_rate_ned = msg.yaw_rate if not (mask & 2048) and finite(msg.yaw_rate) else math.nan
        if not (np.isfinite(pos).any() or np.isfinite(vel).any() or np.isfinite(acc).any()):
            return []
        if frame == mavlink.MAV_FRAME_BODY_NED:
            # axes rotated by the current heading, position relative to the vehicle
            est = self.estimate(now_s)
            q_ned = frames.quat_enu_flu_to_ned_frd(est.quat_wxyz)
            psi = euler_from_quat(q_ned)[2]
            c, s = math.cos(psi), math.sin(psi)

            def rot(v):
                return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])

            pos = rot(pos) + frames.enu_to_ned(est.pos_m)
            vel, acc = rot(vel), rot(acc)
        yaw_enu = frames.euler_ned_frd_to_enu_flu(0.0, 0.0, yaw_ned)[2] if finite(yaw_ned) else math.nan
        self._offboard_target = MotionTarget(
            frames.ned_to_enu(pos), frames.ned_to_enu(vel), frames.ned_to_enu(acc), yaw_enu,
            -yaw_rate_ned if finite(yaw_rate_ned) else math.nan)
        self._last_proof_s = now_s
        self._proof_kind = "position"
        self.counters["setpoints_in"] += 1
        return []

    def _on_vision_position_estimate(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        p = np.array([msg.x, msg.y, msg.z], dtype=float)
        if not np.all(np.isfinite(p)):
            self.counters["vision_rejected"] += 1
            return []
        self._vision = _Vision(now_s, frames.ned_to_enu(p), None)
        self.counters["vision_in"] += 1
        return []

    def _on_odometry(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if int(msg.estimator_type) not in _FUSED_ODOMETRY_ESTIMATORS or int(msg.frame_id) not in (
                mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_FRD):
            self.counters["vision_rejected"] += 1  # e.g. MOCAP: not fused by EKF2 in current PX4
            return []
        p = np.array([msg.x, msg.y, msg.z], dtype=float)
        if not np.all(np.isfinite(p)):
            self.counters["vision_rejected"] += 1
            return []
        v = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
        vel = None
        if np.all(np.isfinite(v)) and int(msg.child_frame_id) in (mavlink.MAV_FRAME_LOCAL_NED,
                                                                   mavlink.MAV_FRAME_LOCAL_FRD):
            vel = frames.ned_to_enu(v)
        self._vision = _Vision(now_s, frames.ned_to_enu(p), vel)
        self.counters["vision_in"] += 1
        return []

    # ------------------------------------------------------------------ other protocols
    def _on_param_request_list(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if not self._target_ok(msg.target_system, msg.target_component):
            return []
        return [Outgoing(link, self._param_value(i)) for i in range(len(self.params))]

    def _on_param_request_read(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if not self._target_ok(msg.target_system, msg.target_component):
            return []
        if msg.param_index >= 0:
            i = msg.param_index if msg.param_index < len(self.params) else None
        else:
            i = self.params.index_of(_param_name(msg.param_id))
        return [] if i is None else [Outgoing(link, self._param_value(i))]

    def _on_param_set(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if not self._target_ok(msg.target_system, msg.target_component):
            return []
        name = _param_name(msg.param_id)
        i = self.params.index_of(name)
        if i is None:
            self._statustext(SEV_WARNING, f"[pm] unknown param: {name}")
            return []
        self.params.set(name, decode_value(int(msg.param_type), msg.param_value))
        # PX4 announces the (new or unchanged) value on every link
        return [Outgoing(lk, self._param_value(i)) for lk in Link]

    def _param_value(self, i: int):
        spec = self.params.spec(i)
        return mavlink.MAVLink_param_value_message(
            spec.name.encode(), encode_value(spec, self.params.value_at(i)), spec.param_type, len(self.params), i)

    def _on_mission_request_list(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if not self._target_ok(msg.target_system, msg.target_component):
            return []
        return [Outgoing(link, mavlink.MAVLink_mission_count_message(
            msg.get_srcSystem(), msg.get_srcComponent(), 0, getattr(msg, "mission_type", 0)))]

    def _on_mission_count(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if not self._target_ok(msg.target_system, msg.target_component):
            return []
        result = mavlink.MAV_MISSION_ACCEPTED if msg.count == 0 else mavlink.MAV_MISSION_UNSUPPORTED
        return [Outgoing(link, mavlink.MAVLink_mission_ack_message(
            msg.get_srcSystem(), msg.get_srcComponent(), result, getattr(msg, "mission_type", 0)))]

    def _on_mission_clear_all(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if not self._target_ok(msg.target_system, msg.target_component):
            return []
        return [Outgoing(link, mavlink.MAVLink_mission_ack_message(
            msg.get_srcSystem(), msg.get_srcComponent(), mavlink.MAV_MISSION_ACCEPTED,
            getattr(msg, "mission_type", 0)))]

    def _on_set_mode(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        # legacy SET_MODE: PX4 turns it into DO_SET_MODE and acks that command
        if msg.target_system != self.sysid:
            return []
        mode = FlightMode.from_custom_mode(int(msg.custom_mode))
        cmd = _Command(mavlink.MAV_CMD_DO_SET_MODE, (0,) * 7, self.sysid, 0,
                       msg.get_srcSystem(), msg.get_srcComponent())
        if not int(msg.base_mode) & 1 or mode is None:
            return [self._ack(link, cmd, DENIED)]
        result = ACCEPTED if (mode is self.user_mode and self.failsafe_mode is None) else self._request_mode(mode, now_s)
        return [self._ack(link, cmd, result)]

    def _on_timesync(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if msg.tc1 == 0:  # a request: answer with our clock, echoing ts1
            return [Outgoing(link, mavlink.MAVLink_timesync_message(max(1, self.time_usec(now_s) * 1000), msg.ts1))]
        return []

    def _on_ping(self, msg, now_s: float, link: Link) -> list[Outgoing]:
        if msg.target_system == self.sysid and msg.target_component == self.compid:
            return [Outgoing(link, mavlink.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(),
                                                                msg.get_srcComponent()))]
        return []

    # ------------------------------------------------------------------ time step
    def tick(self, now_s: float, wall_s: float | None = None) -> list[Outgoing]:
        """Advance the commander and the flight modes to ``now_s``; return the telemetry due.

        ``wall_s`` (optional, monotonic wall clock) keeps heartbeats at >= 1 Hz of wall time even
        when simulated time runs slower than real time, so clients do not time the vehicle out.
        """
        dt = 0.0 if self._last_tick_s is None else max(0.0, now_s - self._last_tick_s)
        self._last_tick_s = now_s
        est = self.estimate(now_s)
        self._update_failsafe(now_s, est)
        nav = self.nav_mode
        if nav is not self._nav_prev:
            self._enter_nav(nav, now_s)
        self._update_land_detector(now_s, dt)
        self._update_auto_disarm(now_s)
        self._update_hover_estimate(dt)
        self._update_flight(now_s, dt, est)
        self._update_battery(dt)
        out = self._take_statustexts()
        out.extend(self._telemetry(now_s, wall_s, est))
        return out

    def _update_failsafe(self, now_s: float, est: Estimate) -> None:
        if not self.armed or self.user_mode is not FlightMode.OFFBOARD:
            return
        available = self.offboard_available(now_s)
        if self.failsafe_mode is None and not available:
            action = self.params.int("COM_OBL_RC_ACT")
            name = _OFFBOARD_LOSS_ACTIONS.get(action, "Position")
            self._statustext(SEV_WARNING, f"Failsafe activated: offboard lost, {name}")
            if action == 6:
                self._terminate(now_s)
            elif action == 7:
                self._disarm(now_s, "Disarmed by failsafe: offboard lost")
            elif action == 4:
                self.failsafe_mode = FlightMode.AUTO_LAND
            elif action == 3 and est.xy_valid:
                self.failsafe_mode = FlightMode.AUTO_RTL
            elif est.xy_valid:
                self.failsafe_mode = FlightMode.AUTO_LOITER
            else:
                self.failsafe_mode = FlightMode.AUTO_LAND  # no position: descend
        elif self.failsafe_mode is not None and available:
            self.failsafe_mode = None  # PX4 clears a mode fallback when its condition clears
            self._statustext(SEV_INFO, "Failsafe cleared: offboard regained")

    def _update_land_detector(self, now_s: float, dt: float) -> None:
        t = self._truth
        if t is None or self._ground_z is None:
            return
        height = float(t.pos_m[2]) - self._ground_z
        speed = float(np.linalg.norm(t.vel_m_s))
        contact = t.on_ground if t.on_ground is not None else height < _CONTACT_HEIGHT_M
        if self.landed_state == ON_GROUND:
            if height > _LIFTOFF_HEIGHT_M and not (t.on_ground is True):
                self.landed_state = IN_AIR
                self._landed_since_s = None
                if self.armed:
                    self._took_off = True
            return
        # in the air
        if contact and speed < _LANDED_SPEED_M_S:
            if self._contact_since_s is None:
                self._contact_since_s = now_s
            if now_s - self._contact_since_s >= _LANDED_CONFIRM_S or not self.armed:
                self.landed_state = ON_GROUND
                self._landed_since_s = now_s
                self._contact_since_s = None
                return
        else:
            self._contact_since_s = None
        nav = self.nav_mode
        if nav is FlightMode.AUTO_TAKEOFF and self.armed:
            self.landed_state = TAKEOFF
        elif self.armed and (nav is FlightMode.AUTO_LAND or (nav is FlightMode.AUTO_RTL and self._rtl_phase == "land")):
            self.landed_state = LANDING
        else:
            self.landed_state = IN_AIR

    def _update_auto_disarm(self, now_s: float) -> None:
        if not self.armed:
            return
        if self.landed_state == ON_GROUND:
            if not self._took_off:
                t_prflt = self.params["COM_DISARM_PRFLT"]
                if t_prflt > 0 and now_s - self._arm_time_s > t_prflt:
                    self._disarm(now_s, "Disarmed: no take-off after arming")
            else:
                t_land = self.params["COM_DISARM_LAND"]
                since = self._landed_since_s if self._landed_since_s is not None else now_s
                if t_land > 0 and now_s - since > t_land:
                    self._disarm(now_s, "Landing detected: disarmed")

    def _update_hover_estimate(self, dt: float) -> None:
        """PX4's hover-thrust estimator, simplified: while flying, low-pass of the thrust that would
        balance gravity given the measured vertical acceleration (carries payload changes)."""
        t = self._truth
        if t is None:
            return
        vz = float(t.vel_m_s[2])
        prev, self._prev_vz = self._prev_vz, vz
        if (prev is None or dt <= 0 or not self.armed or self.landed_state == ON_GROUND
                or self.config.setpoint_input is not SetpointInput.THRUST):
            return
        thrust = t.thrust if t.thrust is not None else (self._setpoint.thrust if self._setpoint else None)
        if thrust is None or thrust <= 0.05:
            return
        az = (vz - prev) / dt
        roll, pitch, _ = euler_from_quat(t.quat_wxyz)
        c = math.cos(roll) * math.cos(pitch)
        g = 9.81
        if c < 0.7 or g + az < 2.0:
            return
        measured = thrust * c * g / (g + az)
        self._hover_est += min(1.0, dt / 2.0) * (measured - self._hover_est)
        self._hover_est = min(0.8, max(0.1, self._hover_est))

    @property
    def hover_thrust_estimate(self) -> float:
        return self._hover_est

    def _limits(self) -> ControllerLimits:
        return ControllerLimits(
            vel_xy_max_m_s=min(2.0, self.params["MPC_XY_VEL_MAX"]),
            vel_up_max_m_s=min(1.5, self.params["MPC_Z_VEL_MAX_UP"]),
            vel_down_max_m_s=self.params["MPC_Z_VEL_MAX_DN"],
            tilt_max_rad=math.radians(min(self.config.max_tilt_deg, self.params["MPC_TILTMAX_AIR"])),
            hover_thrust=self._hover_est,
            thrust_min=self.params["MPC_THR_MIN"],
        )

    def _update_flight(self, now_s: float, dt: float, est: Estimate) -> None:
        if not self.armed or self.terminated:
            self._setpoint = None
            return
        mode = self.nav_mode
        yaw = euler_from_quat(est.quat_wxyz)[2]
        limits = self._limits()
        on_ground = self.landed_state == ON_GROUND
        if mode is FlightMode.OFFBOARD:
            if self._proof_kind == "attitude" and self._offboard_att is not None:
                self._setpoint = self._offboard_att
            elif self._offboard_target is not None:
                self._setpoint = self._ctrl.update(dt, est.pos_m, est.vel_m_s, yaw, self._offboard_target, limits)
            else:
                self._setpoint = self._ctrl.idle(yaw, limits)
            return
        if self._target is None:
            self._setpoint = self._ctrl.idle(yaw, limits)
            return
        if mode is FlightMode.AUTO_TAKEOFF:
            up = min(limits.vel_up_max_m_s, self.params["MPC_TKO_SPEED"])
            limits = ControllerLimits(limits.vel_xy_max_m_s, up, limits.vel_down_max_m_s, limits.tilt_max_rad,
                                      limits.hover_thrust, limits.thrust_min)
            self._setpoint = self._ctrl.update(dt, est.pos_m, est.vel_m_s, yaw, self._target, limits)
            if abs(est.pos_m[2] - self._target.pos_m[2]) < _TAKEOFF_DONE_M:
                target = self._target
                self._set_user_mode(FlightMode.AUTO_LOITER, now_s)  # PX4 holds after the take-off
                self._target = MotionTarget.hold(np.array([est.pos_m[0], est.pos_m[1], target.pos_m[2]]),
                                                 target.yaw_rad)
            return
        if on_ground and mode in (FlightMode.AUTO_LOITER, FlightMode.AUTO_LAND, FlightMode.AUTO_RTL):
            # PX4 does not take off from Hold/Land: spin at idle until auto-disarm
            if mode is not FlightMode.AUTO_RTL or self._rtl_phase == "land" or not self._took_off:
                self._setpoint = self._ctrl.idle(yaw, limits)
                return
        if mode is FlightMode.AUTO_LOITER:
            self._setpoint = self._ctrl.update(dt, est.pos_m, est.vel_m_s, yaw, self._target, limits)
            return
        if mode is FlightMode.AUTO_RTL and self._rtl_phase == "return":
            d = math.hypot(est.pos_m[0] - self._target.pos_m[0], est.pos_m[1] - self._target.pos_m[1])
            if d < _RTL_ARRIVED_M:
                self._rtl_phase = "land"
            else:
                self._setpoint = self._ctrl.update(dt, est.pos_m, est.vel_m_s, yaw, self._target, limits)
                return
        # AUTO.LAND, or RTL's landing phase: hold xy (if the estimate allows), descend at MPC_LAND_SPEED
        nan3 = np.full(3, np.nan)
        land_speed = self.params["MPC_LAND_SPEED"]
        if self._descend_only or not est.xy_valid:
            target = MotionTarget(nan3, np.array([np.nan, np.nan, -land_speed]), np.array([0.0, 0.0, np.nan]),
                                  self._target.yaw_rad)
        else:
            target = MotionTarget(np.array([self._target.pos_m[0], self._target.pos_m[1], np.nan]),
                                  np.array([np.nan, np.nan, -land_speed]), nan3, self._target.yaw_rad)
        self._setpoint = self._ctrl.update(dt, est.pos_m, est.vel_m_s, yaw, target, limits)

    # ------------------------------------------------------------------ battery
    def _battery_remaining(self) -> float:
        return max(0.0, 1.0 - self._battery_used_mah / self.config.battery_capacity_mah)

    def _update_battery(self, dt: float) -> None:
        current = 0.4  # electronics
        if self.armed and self._setpoint is not None:
            thrust = None
            if self._truth is not None and self._truth.thrust is not None:
                thrust = self._truth.thrust
            elif self._setpoint.thrust is not None:
                thrust = self._setpoint.thrust
            else:
                thrust = self.params["MPC_THR_HOVER"]
            current += 30.0 * max(0.0, float(thrust)) ** 1.5
        self._battery_current_a = current
        self._battery_used_mah += current * dt / 3.6

    def _battery_voltage_v(self) -> float:
        cell = 3.5 + 0.7 * self._battery_remaining() - 0.004 * self._battery_current_a
        return self.config.battery_cells * max(3.0, cell)

    # ------------------------------------------------------------------ telemetry out
    def _telemetry(self, now_s: float, wall_s: float | None, est: Estimate) -> list[Outgoing]:
        out: list[Outgoing] = []
        hb_due = self._last_sim_heartbeat is None or now_s - self._last_sim_heartbeat >= 1.0 - 1e-9
        if wall_s is not None:
            if self._last_wall_heartbeat is None:
                self._last_wall_heartbeat = wall_s
            elif wall_s - self._last_wall_heartbeat >= 1.0:
                hb_due = True
        if hb_due:
            self._last_sim_heartbeat = now_s
            self._last_wall_heartbeat = wall_s
            hb = self.heartbeat()
            out.extend(Outgoing(lk, hb) for lk in Link)
        for lk, schedule in self._streams.items():
            for msg_id in schedule.due(now_s):
                m = self._build(msg_id, now_s, est)
                if m is not None:
                    out.append(Outgoing(lk, m))
        return out

    def heartbeat(self):
        mode = self.nav_mode
        if self.terminated:
            status = mavlink.MAV_STATE_FLIGHT_TERMINATION
        elif self.armed:
            status = mavlink.MAV_STATE_CRITICAL if self.failsafe_active else mavlink.MAV_STATE_ACTIVE
        else:
            status = mavlink.MAV_STATE_STANDBY
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, mode.base_mode(self.armed), mode.custom_mode,
            status, 3)

    def _build(self, msg_id: int, now_s: float, est: Estimate):
        builder = _BUILDERS.get(msg_id)
        if builder is None or (self._truth is None and msg_id != streams.SYS_STATUS):
            return None
        return builder(self, now_s, est)

    def _msg_attitude(self, now_s: float, est: Estimate):
        q_ned = frames.quat_enu_flu_to_ned_frd(est.quat_wxyz)
        roll, pitch, yaw = euler_from_quat(q_ned)
        p, q, r = frames.flu_to_frd(est.omega_rad_s)
        return mavlink.MAVLink_attitude_message(self.time_boot_ms(now_s), roll, pitch, yaw, p, q, r)

    def _msg_attitude_quaternion(self, now_s: float, est: Estimate):
        q_ned = frames.quat_enu_flu_to_ned_frd(est.quat_wxyz)
        if q_ned[0] < 0:
            q_ned = -q_ned
        p, q, r = frames.flu_to_frd(est.omega_rad_s)
        return mavlink.MAVLink_attitude_quaternion_message(
            self.time_boot_ms(now_s), *(float(c) for c in q_ned), p, q, r, (0.0, 0.0, 0.0, 0.0))

    def _msg_local_position_ned(self, now_s: float, est: Estimate):
        if not est.xy_valid:
            return None  # PX4 sends it only with valid horizontal position and velocity
        x, y, z = frames.enu_to_ned(est.pos_m)
        vx, vy, vz = frames.enu_to_ned(est.vel_m_s)
        return mavlink.MAVLink_local_position_ned_message(self.time_boot_ms(now_s), x, y, z, vx, vy, vz)

    def _msg_odometry(self, now_s: float, est: Estimate):
        if not est.xy_valid:
            return None
        x, y, z = frames.enu_to_ned(est.pos_m)
        vx, vy, vz = frames.enu_to_ned(est.vel_m_s)
        q_ned = frames.quat_enu_flu_to_ned_frd(est.quat_wxyz)
        if q_ned[0] < 0:
            q_ned = -q_ned
        p, q, r = frames.flu_to_frd(est.omega_rad_s)
        pose_cov = [math.nan] * 21
        vel_cov = [math.nan] * 21
        pos_var = 1e-4 if est.source == "vision" else 1e-2
        for k in (0, 6, 11):
            pose_cov[k] = pos_var
            vel_cov[k] = 1e-3
        for k in (15, 18, 20):
            pose_cov[k] = 1e-4
        return mavlink.MAVLink_odometry_message(
            self.time_usec(now_s), mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_NED,
            x, y, z, [float(c) for c in q_ned], vx, vy, vz, p, q, r, pose_cov, vel_cov, 0,
            mavlink.MAV_ESTIMATOR_TYPE_AUTOPILOT, 100)

    def _geodetic(self, pos_enu: np.ndarray) -> tuple[int, int, int]:
        lat0 = math.radians(self.config.home_lat_deg)
        lat = self.config.home_lat_deg + math.degrees(pos_enu[1] / _EARTH_RADIUS_M)
        lon = self.config.home_lon_deg + math.degrees(pos_enu[0] / (_EARTH_RADIUS_M * math.cos(lat0)))
        alt_mm = (self.config.home_alt_m + pos_enu[2]) * 1000.0
        return int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt_mm))

    def _global_valid(self, est: Estimate) -> bool:
        return est.xy_valid and bool(self.params.int("EKF2_GPS_CTRL") & 1)

    def _msg_global_position_int(self, now_s: float, est: Estimate):
        if not self._global_valid(est):
            return None
        lat, lon, alt = self._geodetic(est.pos_m)
        home_z = self._home_pos[2] if self._home_pos is not None else 0.0
        vn, ve, vd = frames.enu_to_ned(est.vel_m_s)
        yaw_ned = euler_from_quat(frames.quat_enu_flu_to_ned_frd(est.quat_wxyz))[2]
        hdg = int(round(math.degrees(yaw_ned) % 360.0 * 100.0)) % 36000
        return mavlink.MAVLink_global_position_int_message(
            self.time_boot_ms(now_s), lat, lon, alt, int(round((est.pos_m[2] - home_z) * 1000.0)),
            _i16(vn * 100), _i16(ve * 100), _i16(vd * 100), hdg)

    def _prearm_ok(self, now_s: float) -> bool:
        return self._arming_refusal(now_s) is None

    def _msg_sys_status(self, now_s: float, est: Estimate):
        m = mavlink
        present = (m.MAV_SYS_STATUS_SENSOR_3D_GYRO | m.MAV_SYS_STATUS_SENSOR_3D_ACCEL | m.MAV_SYS_STATUS_SENSOR_3D_MAG
                   | m.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | m.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
                   | m.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | m.MAV_SYS_STATUS_SENSOR_YAW_POSITION
                   | m.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | m.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
                   | m.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | m.MAV_SYS_STATUS_AHRS | m.MAV_SYS_STATUS_SENSOR_BATTERY
                   | m.MAV_SYS_STATUS_PREARM_CHECK)
        if self.params.int("EKF2_GPS_CTRL") & 1:
            present |= m.MAV_SYS_STATUS_SENSOR_GPS
        if self.params.int("EKF2_EV_CTRL"):
            present |= m.MAV_SYS_STATUS_SENSOR_VISION_POSITION
        enabled = present
        health = present
        if not est.xy_valid:
            health &= ~(m.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | m.MAV_SYS_STATUS_SENSOR_GPS)
        if est.source != "vision":
            health &= ~m.MAV_SYS_STATUS_SENSOR_VISION_POSITION
        if not self._prearm_ok(now_s):
            health &= ~m.MAV_SYS_STATUS_PREARM_CHECK
        remaining = int(round(self._battery_remaining() * 100))
        return m.MAVLink_sys_status_message(
            present, enabled, health, 200, int(self._battery_voltage_v() * 1000),
            int(self._battery_current_a * 100), remaining, 0, 0, 0, 0, 0, 0)

    def _msg_extended_sys_state(self, now_s: float, est: Estimate):
        return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_UNDEFINED, self.landed_state)

    def _msg_battery_status(self, now_s: float, est: Estimate):
        v_mv = int(self._battery_voltage_v() * 1000)
        cell_mv = v_mv // self.config.battery_cells
        voltages = [cell_mv] * min(10, self.config.battery_cells) + [65535] * (10 - min(10, self.config.battery_cells))
        return mavlink.MAVLink_battery_status_message(
            0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 32767, voltages,
            int(self._battery_current_a * 100), int(self._battery_used_mah), -1,
            int(round(self._battery_remaining() * 100)), 0, mavlink.MAV_BATTERY_CHARGE_STATE_OK)

    def _msg_home_position(self, now_s: float, est: Estimate):
        if self._home_pos is None:
            return None
        lat, lon, alt = self._geodetic(self._home_pos)
        x, y, z = frames.enu_to_ned(self._home_pos)
        q_ned = frames.quat_enu_flu_to_ned_frd(np.array([math.cos(self._home_yaw / 2), 0, 0,
                                                          math.sin(self._home_yaw / 2)]))
        return mavlink.MAVLink_home_position_message(
            lat, lon, alt, x, y, z, [float(c) for c in q_ned], 0.0, 0.0, 0.0, self.time_usec(now_s))

    def _msg_vfr_hud(self, now_s: float, est: Estimate):
        speed = float(math.hypot(est.vel_m_s[0], est.vel_m_s[1]))
        yaw_ned = euler_from_quat(frames.quat_enu_flu_to_ned_frd(est.quat_wxyz))[2]
        sp = self.setpoint
        throttle = int(round(100 * sp.thrust)) if sp is not None and sp.thrust is not None else 0
        return mavlink.MAVLink_vfr_hud_message(
            speed, speed, int(round(math.degrees(yaw_ned))) % 360, throttle,
            self.config.home_alt_m + float(est.pos_m[2]), float(est.vel_m_s[2]))

    def _msg_altitude(self, now_s: float, est: Estimate):
        home_z = self._home_pos[2] if self._home_pos is not None else 0.0
        amsl = self.config.home_alt_m + float(est.pos_m[2])
        rel = float(est.pos_m[2] - home_z)
        return mavlink.MAVLink_altitude_message(
            self.time_usec(now_s), amsl, amsl, float(est.pos_m[2]), rel,
            float(est.pos_m[2] - (self._ground_z or 0.0)), -1.0)

    def _msg_attitude_target(self, now_s: float, est: Estimate):
        sp = self.setpoint
        if sp is None:
            return None
        q_ned = frames.quat_enu_flu_to_ned_frd(quat_from_euler(sp.roll_rad, sp.pitch_rad, sp.yaw_rad))
        if sp.thrust is not None:
            thrust = sp.thrust
        else:
            thrust = 0.5 + 0.5 * float(sp.climb_rate_m_s or 0.0) / self.config.climb_rate_max_m_s
        return mavlink.MAVLink_attitude_target_message(
            self.time_boot_ms(now_s), 7, [float(c) for c in q_ned], 0.0, 0.0, 0.0, frames.thrust_to_px4(thrust))

    def _msg_timesync(self, now_s: float, est: Estimate):
        return mavlink.MAVLink_timesync_message(0, max(1, self.time_usec(now_s) * 1000))

    def _msg_autopilot_version(self):
        m = mavlink
        caps = (m.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | m.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | m.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | m.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE | m.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                | m.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | m.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION | m.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
        version = (1 << 24) | (15 << 16) | (0 << 8) | 0xFF  # 1.15.0 release, PX4's encoding
        return m.MAVLink_autopilot_version_message(
            caps, version, version, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x5349544C00000000 + self.sysid)


def _i16(x: float) -> int:
    return int(max(-32768, min(32767, round(x))))


def _param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


_HANDLERS = {
    "COMMAND_LONG": Px4Vehicle._on_command_long,
    "COMMAND_INT": Px4Vehicle._on_command_int,
    "SET_MODE": Px4Vehicle._on_set_mode,
    "SET_ATTITUDE_TARGET": Px4Vehicle._on_set_attitude_target,
    "SET_POSITION_TARGET_LOCAL_NED": Px4Vehicle._on_set_position_target_local_ned,
    "VISION_POSITION_ESTIMATE": Px4Vehicle._on_vision_position_estimate,
    "ODOMETRY": Px4Vehicle._on_odometry,
    "PARAM_REQUEST_LIST": Px4Vehicle._on_param_request_list,
    "PARAM_REQUEST_READ": Px4Vehicle._on_param_request_read,
    "PARAM_SET": Px4Vehicle._on_param_set,
    "MISSION_REQUEST_LIST": Px4Vehicle._on_mission_request_list,
    "MISSION_COUNT": Px4Vehicle._on_mission_count,
    "MISSION_CLEAR_ALL": Px4Vehicle._on_mission_clear_all,
    "TIMESYNC": Px4Vehicle._on_timesync,
    "PING": Px4Vehicle._on_ping,
}

_BUILDERS = {
    streams.ATTITUDE: Px4Vehicle._msg_attitude,
    streams.ATTITUDE_QUATERNION: Px4Vehicle._msg_attitude_quaternion,
    streams.LOCAL_POSITION_NED: Px4Vehicle._msg_local_position_ned,
    streams.ODOMETRY: Px4Vehicle._msg_odometry,
    streams.GLOBAL_POSITION_INT: Px4Vehicle._msg_global_position_int,
    streams.SYS_STATUS: Px4Vehicle._msg_sys_status,
    streams.EXTENDED_SYS_STATE: Px4Vehicle._msg_extended_sys_state,
    streams.BATTERY_STATUS: Px4Vehicle._msg_battery_status,
    streams.HOME_POSITION: Px4Vehicle._msg_home_position,
    streams.VFR_HUD: Px4Vehicle._msg_vfr_hud,
    streams.ALTITUDE: Px4Vehicle._msg_altitude,
    streams.ATTITUDE_TARGET: Px4Vehicle._msg_attitude_target,
    streams.TIMESYNC: Px4Vehicle._msg_timesync,
}
