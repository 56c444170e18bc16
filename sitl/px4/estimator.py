"""What the simulated PX4 believes of its own state: EKF2's output, home, the hover thrust.

* :class:`Estimator` - the SITL truth as EKF2 would report it, with external vision
  (VISION_POSITION_ESTIMATE / ODOMETRY in) replacing the horizontal position, velocity or height
  as the ``EKF2_*`` parameters ask; the ground height at boot and the home position.
* The local frame: ENU axes (NED on the wire) with its origin where the estimator started
  (``VehicleConfig.origin_at_spawn``: the vehicle's first truth position, as EKF2 initialises
  where the vehicle boots; else the world origin). GNSS is the horizontal reference while
  ``EKF2_GPS_CTRL`` bit 0 is set (the origin stays where it was and vision is fused relative to
  it, with the vision frame taken as the world frame); with external vision alone the local frame
  is the vision frame (origin at the world origin horizontally; vertically too with
  ``EKF2_HGT_REF`` = vision). Positions here (estimate, home) are local; the world position of
  a local one is ``local + local_origin()``.
* :class:`HoverThrustEstimator` - PX4's hover-thrust estimator, simplified.

Everything is ENU/FLU inside; incoming NED vectors are converted with :mod:`sitl.px4.frames`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from ..params import GRAVITY_M_S2
from ..rotations import euler_from_quat
from . import frames
from .interfaces import MavMessage, VehicleConfig, VehicleTruth
from .parameters import ParamStore

# ODOMETRY estimator types PX4 hands to EKF2 as visual odometry (mavlink_receiver.cpp)
_FUSED_ODOMETRY_ESTIMATORS = (
    mavlink.MAV_ESTIMATOR_TYPE_UNKNOWN,
    mavlink.MAV_ESTIMATOR_TYPE_NAIVE,
    mavlink.MAV_ESTIMATOR_TYPE_VISION,
    mavlink.MAV_ESTIMATOR_TYPE_VIO,
)
_LOCAL_FRAMES = (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_FRD)


@dataclass(frozen=True)
class Estimate:
    """What the simulated EKF2 reports [ENU/FLU]. ``xy_valid``: horizontal position usable.

    Attributes:
        pos_m [m; local ENU: from the local origin, see the module docstring], vel_m_s [m/s; ENU],
        quat_wxyz (body FLU -> ENU), omega_rad_s [rad/s; FLU].
        xy_valid: horizontal position (and velocity) usable; also needs a valid height.
        z_valid: height usable.
        source: ``"gps"`` (SITL truth), ``"vision"``, or ``"none"``.
    """

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    quat_wxyz: np.ndarray
    omega_rad_s: np.ndarray
    xy_valid: bool
    z_valid: bool
    source: str


@dataclass
class VisionFix:
    """The last external vision input: when it arrived [s], position [m; ENU], velocity [m/s; ENU]."""

    t_rx_s: float
    pos_enu: np.ndarray
    vel_enu: np.ndarray | None


class Estimator:
    """The simulated EKF2 of one vehicle, with its home position.

    Args:
        params: the vehicle's parameters (``EKF2_EV_CTRL``, ``EKF2_GPS_CTRL``, ``EKF2_HGT_REF``).
        config: the vehicle's configuration (``vision_timeout_s``).
        counters: the vehicle's message counters (``vision_in``, ``vision_rejected`` counted here).
    """

    def __init__(self, params: ParamStore, config: VehicleConfig, counters: dict[str, int]) -> None:
        self._params = params
        self._config = config
        self._counters = counters
        self.truth: VehicleTruth | None = None
        self.ground_z: float | None = None
        """Height of the ground under the vehicle at boot [m; ENU]."""
        self.home_pos: np.ndarray | None = None
        """Home position [m; local ENU]: the first truth, then where the vehicle arms on the ground."""
        self.home_yaw = 0.0
        """Heading at home [rad; ENU]."""
        self.vision: VisionFix | None = None
        self.origin_m: np.ndarray | None = None
        """Where the estimator started [m; world ENU]: the first truth (``origin_at_spawn``) or 0."""

    def update_truth(self, truth: VehicleTruth) -> None:
        """New physics truth; the first one also fixes the origin, the ground height and the home."""
        self.truth = truth
        if self.origin_m is None:
            at_spawn = self._config.origin_at_spawn
            self.origin_m = np.array(truth.pos_m, dtype=float) if at_spawn else np.zeros(3)
        if self.ground_z is None:
            self.ground_z = float(truth.pos_m[2])
        if self.home_pos is None:
            self.set_home_here()

    def local_origin(self) -> np.ndarray:
        """The local frame's origin now [m; world ENU], per axis: the estimator's start while GNSS
        (horizontally) or a non-vision height reference (vertically) anchors it, else the world
        origin (the external vision frame)."""
        start = self.origin_m if self.origin_m is not None else np.zeros(3)
        xy = start[:2] if self._params.int("EKF2_GPS_CTRL") & 1 else np.zeros(2)
        z = 0.0 if self._params.int("EKF2_HGT_REF") == 3 else float(start[2])
        return np.array([float(xy[0]), float(xy[1]), z])

    def amsl_m(self, local_z_m: float) -> float:
        """Altitude above mean sea level of a local height [m]."""
        return self._config.home_alt_m + float(self.local_origin()[2]) + float(local_z_m)

    def set_home_here(self) -> None:
        """Home = the current position, local (PX4 sets home on arming)."""
        assert self.truth is not None
        self.home_pos = np.array(self.truth.pos_m, dtype=float) - self.local_origin()
        self.home_yaw = euler_from_quat(self.truth.quat_wxyz)[2]

    def estimate(self, now_s: float) -> Estimate:
        """The simulated EKF2 output: SITL truth, or the external vision input when configured."""
        t = self.truth
        if t is None:
            z3 = np.zeros(3)
            return Estimate(z3, z3.copy(), np.array([1.0, 0, 0, 0]), z3.copy(), False, False, "none")
        ev_ctrl = self._params.int("EKF2_EV_CTRL")
        gps_ctrl = self._params.int("EKF2_GPS_CTRL")
        hgt_ref = self._params.int("EKF2_HGT_REF")
        v = self.vision
        fresh = v if v is not None and now_s - v.t_rx_s <= self._config.vision_timeout_s else None
        origin = self.local_origin()
        pos = np.array(t.pos_m, dtype=float) - origin
        vel = np.array(t.vel_m_s, dtype=float)
        source = "none"
        xy_valid = False
        if fresh is not None and ev_ctrl & 1:
            pos[:2] = fresh.pos_enu[:2] - origin[:2]
            if fresh.vel_enu is not None and ev_ctrl & 4:
                vel = fresh.vel_enu.copy()
            xy_valid, source = True, "vision"
        elif gps_ctrl & 1:
            xy_valid, source = True, "gps"
        if hgt_ref == 3:
            if fresh is not None and ev_ctrl & 2:
                pos[2] = fresh.pos_enu[2] - origin[2]
                z_valid = True
            else:
                z_valid = False
        else:
            z_valid = True  # baro / GPS height: SITL truth
        return Estimate(
            pos,
            vel,
            np.array(t.quat_wxyz, dtype=float),
            np.array(t.omega_rad_s, dtype=float),
            xy_valid and z_valid,
            z_valid,
            source,
        )

    # ------------------------------------------------------------------ external vision in
    def on_vision_position_estimate(self, msg: MavMessage, now_s: float) -> None:
        """VISION_POSITION_ESTIMATE (NED position) -> the vision fix."""
        p = np.array([msg.x, msg.y, msg.z], dtype=float)
        if not np.all(np.isfinite(p)):
            self._counters["vision_rejected"] += 1
            return
        self.vision = VisionFix(now_s, frames.ned_to_enu(p), None)
        self._counters["vision_in"] += 1

    def on_odometry(self, msg: MavMessage, now_s: float) -> None:
        """ODOMETRY -> the vision fix, as PX4 fuses it (vision-like estimator types, local frames)."""
        if int(msg.estimator_type) not in _FUSED_ODOMETRY_ESTIMATORS or int(msg.frame_id) not in _LOCAL_FRAMES:
            self._counters["vision_rejected"] += 1  # e.g. MOCAP: not fused by EKF2 in current PX4
            return
        p = np.array([msg.x, msg.y, msg.z], dtype=float)
        if not np.all(np.isfinite(p)):
            self._counters["vision_rejected"] += 1
            return
        v = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
        vel = None
        if np.all(np.isfinite(v)) and int(msg.child_frame_id) in _LOCAL_FRAMES:
            vel = frames.ned_to_enu(v)
        self.vision = VisionFix(now_s, frames.ned_to_enu(p), vel)
        self._counters["vision_in"] += 1


class HoverThrustEstimator:
    """PX4's hover-thrust estimator, simplified: while flying, a low-pass of the thrust that would
    balance gravity given the measured vertical acceleration (it carries payload changes).

    Args:
        initial: the first estimate (MPC_THR_HOVER) [0, 1].
    """

    def __init__(self, initial: float) -> None:
        self.value = initial
        """The estimate, normalized thrust in [0.1, 0.8]."""
        self._prev_vz: float | None = None

    def reset(self, value: float) -> None:
        """Start again from ``value`` (on arming)."""
        self.value = value

    def update(self, dt: float, truth: VehicleTruth | None, flying: bool, thrust_command: float | None) -> None:
        """One step of ``dt`` [s]; ``flying``: armed, in the air, with a thrust (not climb-rate)
        input; ``thrust_command``: the setpoint's thrust, used when the truth has none."""
        if truth is None:
            return
        vz = float(truth.vel_m_s[2])
        prev, self._prev_vz = self._prev_vz, vz
        if prev is None or dt <= 0 or not flying:
            return
        thrust = truth.thrust if truth.thrust is not None else thrust_command
        if thrust is None or thrust <= 0.05:
            return
        az = (vz - prev) / dt
        roll, pitch, _ = euler_from_quat(truth.quat_wxyz)
        c = math.cos(roll) * math.cos(pitch)
        g = GRAVITY_M_S2
        if c < 0.7 or g + az < 2.0:
            return
        measured = thrust * c * g / (g + az)
        self.value += min(1.0, dt / 2.0) * (measured - self.value)
        self.value = min(0.8, max(0.1, self.value))
