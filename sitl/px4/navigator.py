"""What the vehicle flies in each mode: the targets of Hold, Take-off, Land and RTL, OFFBOARD's
setpoints, and the inner-loop setpoint that goes to the physics.

The commander decides the mode (:mod:`sitl.px4.commander`); :meth:`Navigator.enter` sets up the
target of a mode PX4 starts flying, :meth:`Navigator.fly` computes the setpoint every tick with
the position controller (:mod:`sitl.px4.autopilot`). Everything ENU/FLU.
"""

from __future__ import annotations

import math

import numpy as np

from ..rotations import euler_from_quat
from .autopilot import ControllerLimits, MotionTarget, PositionController
from .estimator import Estimate, Estimator, HoverThrustEstimator
from .interfaces import AttitudeSetpoint, VehicleConfig
from .modes import FlightMode
from .offboard import OffboardInput
from .parameters import ParamStore

TAKEOFF_DONE_M = 0.10  # AUTO.TAKEOFF -> Hold when this close to the take-off altitude
RTL_ARRIVED_M = 0.30


class Navigator:
    """Targets of the flight modes and the setpoint they produce.

    Args:
        params, config: the vehicle's parameters and configuration.
        estimator: the vehicle's estimate and home.
        offboard: the last OFFBOARD setpoints.
        hover: the hover-thrust estimate (the position controller's thrust feed-forward).
    """

    def __init__(
        self,
        params: ParamStore,
        config: VehicleConfig,
        estimator: Estimator,
        offboard: OffboardInput,
        hover: HoverThrustEstimator,
    ) -> None:
        self._params = params
        self._config = config
        self._estimator = estimator
        self._offboard = offboard
        self._hover = hover
        self.ctrl = PositionController(config.setpoint_input)
        self.setpoint: AttitudeSetpoint | None = None
        """The inner-loop setpoint of the last tick (None: motors off)."""
        self.target: MotionTarget | None = None
        self.takeoff_alt_rel_m: float | None = None
        """Take-off altitude above home from NAV_TAKEOFF [m] (None: MIS_TAKEOFF_ALT)."""
        self.rtl_phase = "return"
        """``"return"`` (flying home at the current altitude) or ``"land"``."""
        self._descend_only = False

    def enter(self, mode: FlightMode, now_s: float) -> None:
        """Set up the target of the mode PX4 now flies (on every change of the flown mode)."""
        self.ctrl.reset()
        self._descend_only = False
        est = self._estimator.estimate(now_s)
        yaw = euler_from_quat(est.quat_wxyz)[2] if self._estimator.truth is not None else 0.0
        home_pos = self._estimator.home_pos
        if mode is FlightMode.AUTO_LOITER:
            self.target = MotionTarget.hold(est.pos_m, yaw)
        elif mode is FlightMode.AUTO_TAKEOFF:
            alt = self.takeoff_alt_rel_m if self.takeoff_alt_rel_m is not None else self._params["MIS_TAKEOFF_ALT"]
            ground = home_pos[2] if home_pos is not None else est.pos_m[2]
            self.target = MotionTarget.hold(np.array([est.pos_m[0], est.pos_m[1], ground + alt]), yaw)
        elif mode is FlightMode.AUTO_LAND:
            self.target = MotionTarget.hold(est.pos_m, yaw)
            self._descend_only = not est.xy_valid
        elif mode is FlightMode.AUTO_RTL:
            self.rtl_phase = "return"
            home = home_pos if home_pos is not None else est.pos_m
            self.target = MotionTarget.hold(np.array([home[0], home[1], est.pos_m[2]]), yaw)
        else:
            self.target = None

    def limits(self) -> ControllerLimits:
        """The position controller's limits from the MPC_* parameters and the airframe."""
        p = self._params
        return ControllerLimits(
            vel_xy_max_m_s=min(2.0, p["MPC_XY_VEL_MAX"]),
            vel_up_max_m_s=min(1.5, p["MPC_Z_VEL_MAX_UP"]),
            vel_down_max_m_s=p["MPC_Z_VEL_MAX_DN"],
            tilt_max_rad=math.radians(min(self._config.max_tilt_deg, p["MPC_TILTMAX_AIR"])),
            hover_thrust=self._hover.value,
            thrust_min=p["MPC_THR_MIN"],
        )

    def fly(
        self, mode: FlightMode, dt: float, est: Estimate, *, on_ground: bool, took_off: bool
    ) -> MotionTarget | None:
        """Compute :attr:`setpoint` for one tick of ``dt`` [s] in ``mode`` (armed); ``on_ground``:
        the land detector's state, ``took_off``: the vehicle has left the ground since arming.

        Returns the take-off target once AUTO.TAKEOFF has reached its altitude (the commander
        then switches to Hold, see :meth:`hold_after_takeoff`), else None.
        """
        ctrl = self.ctrl
        yaw = euler_from_quat(est.quat_wxyz)[2]
        limits = self.limits()
        if mode is FlightMode.OFFBOARD:
            offboard = self._offboard
            if offboard.proof_kind == "attitude" and offboard.attitude is not None:
                self.setpoint = offboard.attitude
            elif offboard.target is not None:
                self.setpoint = ctrl.update(dt, est.pos_m, est.vel_m_s, yaw, offboard.target, limits)
            else:
                self.setpoint = ctrl.idle(yaw, limits)
            return None
        target = self.target
        if target is None:
            self.setpoint = ctrl.idle(yaw, limits)
            return None
        if mode is FlightMode.AUTO_TAKEOFF:
            up = min(limits.vel_up_max_m_s, self._params["MPC_TKO_SPEED"])
            limits = ControllerLimits(
                limits.vel_xy_max_m_s,
                up,
                limits.vel_down_max_m_s,
                limits.tilt_max_rad,
                limits.hover_thrust,
                limits.thrust_min,
            )
            self.setpoint = ctrl.update(dt, est.pos_m, est.vel_m_s, yaw, target, limits)
            return target if abs(est.pos_m[2] - target.pos_m[2]) < TAKEOFF_DONE_M else None
        # PX4 does not take off from Hold/Land (nor RTL before a take-off): spin at idle until auto-disarm
        if (
            on_ground
            and mode in (FlightMode.AUTO_LOITER, FlightMode.AUTO_LAND, FlightMode.AUTO_RTL)
            and (mode is not FlightMode.AUTO_RTL or self.rtl_phase == "land" or not took_off)
        ):
            self.setpoint = ctrl.idle(yaw, limits)
            return None
        if mode is FlightMode.AUTO_LOITER:
            self.setpoint = ctrl.update(dt, est.pos_m, est.vel_m_s, yaw, target, limits)
            return None
        if mode is FlightMode.AUTO_RTL and self.rtl_phase == "return":
            d = math.hypot(est.pos_m[0] - target.pos_m[0], est.pos_m[1] - target.pos_m[1])
            if d < RTL_ARRIVED_M:
                self.rtl_phase = "land"
            else:
                self.setpoint = ctrl.update(dt, est.pos_m, est.vel_m_s, yaw, target, limits)
                return None
        # AUTO.LAND, or RTL's landing phase: hold xy (if the estimate allows), descend at MPC_LAND_SPEED
        nan3 = np.full(3, np.nan)
        land_speed = self._params["MPC_LAND_SPEED"]
        if self._descend_only or not est.xy_valid:
            descend = MotionTarget(
                nan3, np.array([np.nan, np.nan, -land_speed]), np.array([0.0, 0.0, np.nan]), target.yaw_rad
            )
        else:
            descend = MotionTarget(
                np.array([target.pos_m[0], target.pos_m[1], np.nan]),
                np.array([np.nan, np.nan, -land_speed]),
                nan3,
                target.yaw_rad,
            )
        self.setpoint = ctrl.update(dt, est.pos_m, est.vel_m_s, yaw, descend, limits)
        return None

    def hold_after_takeoff(self, est: Estimate, takeoff: MotionTarget) -> None:
        """After the take-off: hold here at the take-off altitude and heading."""
        self.target = MotionTarget.hold(np.array([est.pos_m[0], est.pos_m[1], takeoff.pos_m[2]]), takeoff.yaw_rad)
