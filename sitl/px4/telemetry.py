"""Telemetry out: HEARTBEAT and the MAVLink streams of one simulated PX4, per link.

:class:`Telemetry` decides what is due (heartbeat at 1 Hz of simulated time, and of wall time
when the simulation runs slow; the streams at their per-link rates, :mod:`sitl.px4.streams`);
:func:`build` makes one stream message from the vehicle's state and estimate. Every vector and
attitude is converted from ENU/FLU with :mod:`sitl.px4.frames`; timestamps are simulated time
since boot.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from ..rotations import euler_from_quat, quat_from_euler
from . import frames, geodesy, streams
from .estimator import Estimate
from .interfaces import Link, MavMessage, Outgoing, VehicleConfig

if TYPE_CHECKING:
    from .vehicle import Px4Vehicle


class Telemetry:
    """The stream schedules of both links and the heartbeat clock of one vehicle."""

    def __init__(self, config: VehicleConfig) -> None:
        self.streams = {
            Link.API: streams.StreamSchedule(Link.API),
            Link.GCS: streams.StreamSchedule(Link.GCS, raised_gcs_rates=config.gcs_link_raised_rates),
        }
        self._last_wall_heartbeat: float | None = None
        self._last_sim_heartbeat: float | None = None

    def due(self, v: Px4Vehicle, now_s: float, wall_s: float | None, est: Estimate) -> list[Outgoing]:
        """Everything due at ``now_s`` (``wall_s``: monotonic wall clock, optional)."""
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
            hb = heartbeat(v)
            out.extend(Outgoing(lk, hb) for lk in Link)
        for lk, schedule in self.streams.items():
            for msg_id in schedule.due(now_s):
                m = build(v, msg_id, now_s, est)
                if m is not None:
                    out.append(Outgoing(lk, m))
        return out


def heartbeat(v: Px4Vehicle) -> MavMessage:
    """HEARTBEAT as PX4 sends it (``mavlink/streams/HEARTBEAT.hpp``)."""
    mode = v.nav_mode
    if v.terminated:
        status = mavlink.MAV_STATE_FLIGHT_TERMINATION
    elif v.armed:
        status = mavlink.MAV_STATE_CRITICAL if v.failsafe_active else mavlink.MAV_STATE_ACTIVE
    else:
        status = mavlink.MAV_STATE_STANDBY
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, mode.base_mode(v.armed), mode.custom_mode, status, 3
    )


def build(v: Px4Vehicle, msg_id: int, now_s: float, est: Estimate) -> MavMessage | None:
    """Stream message ``msg_id`` now, or None (unknown, no truth yet, or not valid now)."""
    builder = _BUILDERS.get(msg_id)
    if builder is None or (v.estimator.truth is None and msg_id != streams.SYS_STATUS):
        return None
    return builder(v, now_s, est)


def autopilot_version(v: Px4Vehicle) -> MavMessage:
    """AUTOPILOT_VERSION: PX4 1.15.0's capabilities as far as they are simulated."""
    m = mavlink
    caps = (
        m.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
        | m.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | m.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        | m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | m.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | m.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        | m.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | m.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION
        | m.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    )
    version = (1 << 24) | (15 << 16) | (0 << 8) | 0xFF  # 1.15.0 release, PX4's encoding
    return m.MAVLink_autopilot_version_message(
        caps, version, version, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x5349544C00000000 + v.sysid
    )


def _positive_w(q_ned: np.ndarray) -> np.ndarray:
    """The same attitude with ``w >= 0`` (as PX4 sends ATTITUDE_QUATERNION and ODOMETRY)."""
    return -q_ned if q_ned[0] < 0 else q_ned


def _i16(x: float) -> int:
    return int(max(-32768, min(32767, round(x))))


def origin_geodetic(v: Px4Vehicle) -> tuple[float, float, float]:
    """Latitude, longitude [deg] and altitude AMSL [m] of the vehicle's local origin: its world
    position projected from the room's geodetic reference (``VehicleConfig.home_*``)."""
    c = v.config
    origin = v.estimator.local_origin()
    lat, lon = geodesy.reproject(c.home_lat_deg, c.home_lon_deg, float(origin[1]), float(origin[0]))
    return lat, lon, c.home_alt_m + float(origin[2])


def _global(v: Px4Vehicle, local_enu: np.ndarray) -> tuple[int, int, int]:
    """Latitude, longitude [degE7] and altitude AMSL [mm] of a local ENU position, as PX4 computes
    it: projected from the local origin's global position."""
    lat0, lon0, alt0 = origin_geodetic(v)
    lat, lon = geodesy.reproject(lat0, lon0, float(local_enu[1]), float(local_enu[0]))
    return geodesy.to_mavlink(lat, lon, alt0 + float(local_enu[2]))


def _home_z(v: Px4Vehicle) -> float:
    home = v.estimator.home_pos
    return float(home[2]) if home is not None else 0.0


def _attitude(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage:
    q_ned = frames.quat_enu_flu_to_ned_frd(est.quat_wxyz)
    roll, pitch, yaw = euler_from_quat(q_ned)
    p, q, r = frames.flu_to_frd(est.omega_rad_s)
    return mavlink.MAVLink_attitude_message(v.time_boot_ms(now_s), roll, pitch, yaw, p, q, r)


def _attitude_quaternion(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage:
    q_ned = _positive_w(frames.quat_enu_flu_to_ned_frd(est.quat_wxyz))
    p, q, r = frames.flu_to_frd(est.omega_rad_s)
    return mavlink.MAVLink_attitude_quaternion_message(
        v.time_boot_ms(now_s), *(float(c) for c in q_ned), p, q, r, (0.0, 0.0, 0.0, 0.0)
    )


def _local_position_ned(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage | None:
    if not est.xy_valid:
        return None  # PX4 sends it only with valid horizontal position and velocity
    x, y, z = frames.enu_to_ned(est.pos_m)
    vx, vy, vz = frames.enu_to_ned(est.vel_m_s)
    return mavlink.MAVLink_local_position_ned_message(v.time_boot_ms(now_s), x, y, z, vx, vy, vz)


def _odometry(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage | None:
    if not est.xy_valid:
        return None
    x, y, z = frames.enu_to_ned(est.pos_m)
    vx, vy, vz = frames.enu_to_ned(est.vel_m_s)
    q_ned = _positive_w(frames.quat_enu_flu_to_ned_frd(est.quat_wxyz))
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
        v.time_usec(now_s),
        mavlink.MAV_FRAME_LOCAL_NED,
        mavlink.MAV_FRAME_LOCAL_NED,
        x,
        y,
        z,
        [float(c) for c in q_ned],
        vx,
        vy,
        vz,
        p,
        q,
        r,
        pose_cov,
        vel_cov,
        0,
        mavlink.MAV_ESTIMATOR_TYPE_AUTOPILOT,
        100,
    )


def _global_position_int(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage | None:
    if not (est.xy_valid and v.params.int("EKF2_GPS_CTRL") & 1):
        return None
    lat, lon, alt = _global(v, est.pos_m)
    vn, ve, vd = frames.enu_to_ned(est.vel_m_s)
    yaw_ned = euler_from_quat(frames.quat_enu_flu_to_ned_frd(est.quat_wxyz))[2]
    hdg = int(round(math.degrees(yaw_ned) % 360.0 * 100.0)) % 36000
    return mavlink.MAVLink_global_position_int_message(
        v.time_boot_ms(now_s),
        lat,
        lon,
        alt,
        int(round((est.pos_m[2] - _home_z(v)) * 1000.0)),
        _i16(vn * 100),
        _i16(ve * 100),
        _i16(vd * 100),
        hdg,
    )


def _sys_status(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage:
    m = mavlink
    present = (
        m.MAV_SYS_STATUS_SENSOR_3D_GYRO
        | m.MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | m.MAV_SYS_STATUS_SENSOR_3D_MAG
        | m.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        | m.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | m.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | m.MAV_SYS_STATUS_SENSOR_YAW_POSITION
        | m.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
        | m.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | m.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        | m.MAV_SYS_STATUS_AHRS
        | m.MAV_SYS_STATUS_SENSOR_BATTERY
        | m.MAV_SYS_STATUS_PREARM_CHECK
    )
    if v.params.int("EKF2_GPS_CTRL") & 1:
        present |= m.MAV_SYS_STATUS_SENSOR_GPS
    if v.params.int("EKF2_EV_CTRL"):
        present |= m.MAV_SYS_STATUS_SENSOR_VISION_POSITION
    enabled = present
    health = present
    if not est.xy_valid:
        health &= ~(m.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | m.MAV_SYS_STATUS_SENSOR_GPS)
    if est.source != "vision":
        health &= ~m.MAV_SYS_STATUS_SENSOR_VISION_POSITION
    if v.commander.arming_refusal(now_s) is not None:
        health &= ~m.MAV_SYS_STATUS_PREARM_CHECK
    battery = v.battery
    remaining = int(round(battery.remaining() * 100))
    return m.MAVLink_sys_status_message(
        present,
        enabled,
        health,
        200,
        int(battery.voltage_v() * 1000),
        int(battery.current_a * 100),
        remaining,
        0,
        0,
        0,
        0,
        0,
        0,
    )


def _extended_sys_state(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage:
    return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_UNDEFINED, v.landed_state)


def _battery_status(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage:
    battery = v.battery
    cells = v.config.battery_cells
    v_mv = int(battery.voltage_v() * 1000)
    cell_mv = v_mv // cells
    voltages = [cell_mv] * min(10, cells) + [65535] * (10 - min(10, cells))
    return mavlink.MAVLink_battery_status_message(
        0,
        mavlink.MAV_BATTERY_FUNCTION_ALL,
        mavlink.MAV_BATTERY_TYPE_LIPO,
        32767,
        voltages,
        int(battery.current_a * 100),
        int(battery.used_mah),
        -1,
        int(round(battery.remaining() * 100)),
        0,
        battery.charge_state(),
    )


def _home_position(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage | None:
    home = v.estimator.home_pos
    if home is None:
        return None
    lat, lon, alt = _global(v, home)
    x, y, z = frames.enu_to_ned(home)
    yaw = v.estimator.home_yaw
    q_ned = frames.quat_enu_flu_to_ned_frd(np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]))
    return mavlink.MAVLink_home_position_message(
        lat, lon, alt, x, y, z, [float(c) for c in q_ned], 0.0, 0.0, 0.0, v.time_usec(now_s)
    )


def _gps_global_origin(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage | None:
    """GPS_GLOBAL_ORIGIN: the EKF2 origin, known once GNSS aids the estimate (PX4 has no global
    origin with external vision alone unless one is set)."""
    if not v.params.int("EKF2_GPS_CTRL") & 1:
        return None
    lat, lon, alt = origin_geodetic(v)
    return mavlink.MAVLink_gps_global_origin_message(*geodesy.to_mavlink(lat, lon, alt), v.time_usec(now_s))


def _vfr_hud(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage:
    speed = float(math.hypot(est.vel_m_s[0], est.vel_m_s[1]))
    yaw_ned = euler_from_quat(frames.quat_enu_flu_to_ned_frd(est.quat_wxyz))[2]
    sp = v.setpoint
    throttle = int(round(100 * sp.thrust)) if sp is not None and sp.thrust is not None else 0
    return mavlink.MAVLink_vfr_hud_message(
        speed,
        speed,
        int(round(math.degrees(yaw_ned))) % 360,
        throttle,
        v.estimator.amsl_m(float(est.pos_m[2])),
        float(est.vel_m_s[2]),
    )


def _altitude(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage:
    amsl = v.estimator.amsl_m(float(est.pos_m[2]))
    rel = float(est.pos_m[2] - _home_z(v))
    world_z = float(est.pos_m[2] + v.estimator.local_origin()[2])
    return mavlink.MAVLink_altitude_message(
        v.time_usec(now_s),
        amsl,
        amsl,
        float(est.pos_m[2]),
        rel,
        world_z - (v.estimator.ground_z or 0.0),
        -1.0,
    )


def _attitude_target(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage | None:
    sp = v.setpoint
    if sp is None:
        return None
    q_ned = frames.quat_enu_flu_to_ned_frd(quat_from_euler(sp.roll_rad, sp.pitch_rad, sp.yaw_rad))
    if sp.thrust is not None:
        thrust = sp.thrust
    else:
        thrust = 0.5 + 0.5 * float(sp.climb_rate_m_s or 0.0) / v.config.climb_rate_max_m_s
    return mavlink.MAVLink_attitude_target_message(
        v.time_boot_ms(now_s), 7, [float(c) for c in q_ned], 0.0, 0.0, 0.0, frames.clamp_thrust(thrust)
    )


def _timesync(v: Px4Vehicle, now_s: float, est: Estimate) -> MavMessage:
    return mavlink.MAVLink_timesync_message(0, max(1, v.time_usec(now_s) * 1000))


_BUILDERS: dict[int, Callable[[Px4Vehicle, float, Estimate], MavMessage | None]] = {
    streams.ATTITUDE: _attitude,
    streams.ATTITUDE_QUATERNION: _attitude_quaternion,
    streams.LOCAL_POSITION_NED: _local_position_ned,
    streams.ODOMETRY: _odometry,
    streams.GLOBAL_POSITION_INT: _global_position_int,
    streams.SYS_STATUS: _sys_status,
    streams.EXTENDED_SYS_STATE: _extended_sys_state,
    streams.BATTERY_STATUS: _battery_status,
    streams.HOME_POSITION: _home_position,
    streams.GPS_GLOBAL_ORIGIN: _gps_global_origin,
    streams.VFR_HUD: _vfr_hud,
    streams.ALTITUDE: _altitude,
    streams.ATTITUDE_TARGET: _attitude_target,
    streams.TIMESYNC: _timesync,
}
