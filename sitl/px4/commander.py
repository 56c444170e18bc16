"""The simulated PX4 commander: arming, flight modes, the offboard-loss failsafe, the land detector
and auto-disarm.

It owns the vehicle's state machine (``armed``, ``terminated``, the mode the user asked for and the
failsafe's fallback, the landed state) and tells the :class:`~sitl.px4.navigator.Navigator` which
mode to fly. Refusals go out as STATUSTEXT through the ``say`` callback, with PX4's wording where
PX4 has one. What is simplified is listed in docs/sitl.md.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from ..validation import is_finite
from .battery import Battery
from .estimator import Estimate, Estimator, HoverThrustEstimator
from .interfaces import VehicleConfig
from .modes import FlightMode
from .navigator import Navigator
from .offboard import OffboardInput
from .parameters import ParamStore

FORCE_MAGIC = 21196.0  # MAV_CMD_COMPONENT_ARM_DISARM param2: force

ON_GROUND: int = mavlink.MAV_LANDED_STATE_ON_GROUND
IN_AIR: int = mavlink.MAV_LANDED_STATE_IN_AIR
TAKEOFF: int = mavlink.MAV_LANDED_STATE_TAKEOFF
LANDING: int = mavlink.MAV_LANDED_STATE_LANDING

ACCEPTED: int = mavlink.MAV_RESULT_ACCEPTED
TEMPORARILY_REJECTED: int = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
DENIED: int = mavlink.MAV_RESULT_DENIED

SEV_EMERGENCY: int = mavlink.MAV_SEVERITY_EMERGENCY
SEV_CRITICAL: int = mavlink.MAV_SEVERITY_CRITICAL
SEV_WARNING: int = mavlink.MAV_SEVERITY_WARNING
SEV_INFO: int = mavlink.MAV_SEVERITY_INFO

# COM_OBL_RC_ACT -> mode (simplified: position-like actions hold position)
_OFFBOARD_LOSS_ACTIONS = {
    0: "Position",
    1: "Altitude",
    2: "Stabilized",
    3: "Return",
    4: "Land",
    5: "Hold",
    6: "Terminate",
    7: "Disarm",
}

_LIFTOFF_HEIGHT_M = 0.10  # above the boot ground height: in the air
_CONTACT_HEIGHT_M = 0.08  # below it (without a physics contact flag): touching the ground
_LANDED_SPEED_M_S = 0.20
_LANDED_CONFIRM_S = 0.35


class Commander:
    """Arming, modes, failsafe, land detector and auto-disarm of one vehicle.

    Args:
        params, config: the vehicle's parameters and configuration.
        estimator, battery, offboard, hover, navigator: the parts it reads and drives.
        say: ``say(severity, text)`` queues a STATUSTEXT.
    """

    def __init__(
        self,
        params: ParamStore,
        config: VehicleConfig,
        *,
        estimator: Estimator,
        battery: Battery,
        offboard: OffboardInput,
        hover: HoverThrustEstimator,
        navigator: Navigator,
        say: Callable[[int, str], None],
    ) -> None:
        self._params = params
        self._config = config
        self._estimator = estimator
        self._battery = battery
        self._offboard = offboard
        self._hover = hover
        self._nav = navigator
        self._say = say
        self.armed = False
        self.terminated = False
        self.user_mode = FlightMode.AUTO_LOITER
        """The mode the user asked for."""
        self.failsafe_mode: FlightMode | None = None
        """The failsafe's fallback mode while one is active."""
        self.landed_state: int = ON_GROUND
        """MAV_LANDED_STATE of the land detector."""
        self.took_off = False
        """Left the ground since arming."""
        self._nav_prev: FlightMode | None = None
        self._arm_time_s = 0.0
        self._landed_since_s: float | None = None
        self._contact_since_s: float | None = None

    # ------------------------------------------------------------------ state read-outs
    @property
    def nav_mode(self) -> FlightMode:
        """The mode PX4 flies (and reports): the failsafe's fallback if one is active."""
        if self.terminated:
            return FlightMode.TERMINATION
        return self.failsafe_mode or self.user_mode

    @property
    def failsafe_active(self) -> bool:
        return self.failsafe_mode is not None and self.armed

    def offboard_signal_fresh(self, now_s: float) -> bool:
        """An OFFBOARD setpoint arrived within COM_OF_LOSS_T."""
        return self._offboard.signal_fresh(now_s, self._params["COM_OF_LOSS_T"])

    def offboard_available(self, now_s: float) -> bool:
        """PX4's offboardCheck: a fresh stream, and the estimate its control level needs."""
        if not self.offboard_signal_fresh(now_s):
            return False
        if self._offboard.proof_kind == "position":
            return self._estimator.estimate(now_s).xy_valid
        return True

    def arming_refusal(self, now_s: float) -> str | None:
        """Why PX4's preflight checks refuse to arm now (None: arming allowed)."""
        mode = self.nav_mode
        est = self._estimator.estimate(now_s)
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
        if self._battery.remaining() < 0.05:
            return "Arming denied: battery critically low"
        return None

    # ------------------------------------------------------------------ commands
    def cmd_arm(self, p1: float, p2: float, now_s: float) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM; returns the MAV_RESULT."""
        if not is_finite(p1):
            return DENIED
        action = int(round(p1))
        force = is_finite(p2) and abs(p2 - FORCE_MAGIC) < 0.5
        if action == 1:
            if self.armed:
                return ACCEPTED
            reason = self.arming_refusal(now_s)  # preflight checks run also when forced
            if reason is not None:
                self._say(SEV_CRITICAL, reason)
                return TEMPORARILY_REJECTED
            self.arm(now_s)
            return ACCEPTED
        if action == 0:
            if not self.armed:
                return ACCEPTED
            if self.landed_state != ON_GROUND and not force:
                self._say(SEV_CRITICAL, "Disarming denied: not landed")
                return TEMPORARILY_REJECTED
            self.disarm(now_s, "Disarmed by external command")
            return ACCEPTED
        return DENIED

    def arm(self, now_s: float) -> None:
        self.armed = True
        self._arm_time_s = now_s
        self.took_off = self.landed_state != ON_GROUND
        self._landed_since_s = None
        self._nav.ctrl.reset()
        self._hover.reset(self._params["MPC_THR_HOVER"])
        if self._estimator.truth is not None and self.landed_state == ON_GROUND:
            self._estimator.set_home_here()  # PX4 sets home on arming
        self.enter_nav(self.nav_mode, now_s)
        self._say(SEV_INFO, "Armed by external command")

    def disarm(self, now_s: float, why: str) -> None:
        self.armed = False
        self.failsafe_mode = None
        self.user_mode = FlightMode.AUTO_LOITER  # PX4 returns to Hold after disarming
        self._nav.setpoint = None
        self._nav.ctrl.reset()
        self.enter_nav(self.nav_mode, now_s)
        self._say(SEV_INFO, why)

    def terminate(self, now_s: float) -> None:
        """Flight termination: motors off for good."""
        self.terminated = True
        self.armed = False
        self._nav.setpoint = None
        self._say(SEV_EMERGENCY, "Flight termination active")

    def mode_refusal(self, mode: FlightMode, now_s: float) -> str | None:
        """Why PX4 refuses to switch to ``mode`` now (None: allowed)."""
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
        needs_position = mode in (FlightMode.AUTO_LOITER, FlightMode.AUTO_TAKEOFF, FlightMode.AUTO_RTL)
        if needs_position and not self._estimator.estimate(now_s).xy_valid:
            return f"Switching to {mode.label} is currently not possible: no local position"
        return None

    def request_mode(self, mode: FlightMode, now_s: float) -> int:
        """Switch to ``mode`` if allowed; returns the MAV_RESULT."""
        reason = self.mode_refusal(mode, now_s)
        if reason is not None:
            self._say(SEV_CRITICAL, reason)
            return TEMPORARILY_REJECTED
        self.set_user_mode(mode, now_s)
        return ACCEPTED

    def cmd_set_mode(self, p1: float, p2: float, p3: float, now_s: float) -> int:
        """MAV_CMD_DO_SET_MODE (custom modes: param2 main mode, param3 sub mode)."""
        if not is_finite(p1) or not (int(p1) & 1):
            return DENIED  # only custom modes (PX4's base-mode-only requests are not simulated)
        main_mode = int(round(p2)) if is_finite(p2) else 0
        sub_mode = int(round(p3)) if is_finite(p3) else 0
        mode = FlightMode.from_main_sub(main_mode, sub_mode)
        if mode is None:
            return DENIED
        if mode is self.user_mode and self.failsafe_mode is None:
            return ACCEPTED
        return self.request_mode(mode, now_s)

    def cmd_takeoff(self, p7: float, now_s: float) -> int:
        """MAV_CMD_NAV_TAKEOFF; param7 the altitude AMSL (NaN: MIS_TAKEOFF_ALT above home)."""
        reason = self.mode_refusal(FlightMode.AUTO_TAKEOFF, now_s)
        if reason is not None:
            self._say(SEV_CRITICAL, reason)
            return TEMPORARILY_REJECTED
        rel = None
        home = self._estimator.home_pos
        if is_finite(p7) and home is not None:
            rel = p7 - self._estimator.amsl_m(float(home[2]))
            if rel < 0.5:
                rel = None
        self._nav.takeoff_alt_rel_m = rel
        self.set_user_mode(FlightMode.AUTO_TAKEOFF, now_s, keep_takeoff_alt=True)
        return ACCEPTED

    def set_user_mode(self, mode: FlightMode, now_s: float, *, keep_takeoff_alt: bool = False) -> None:
        if not keep_takeoff_alt:
            self._nav.takeoff_alt_rel_m = None
        self.user_mode = mode
        self.failsafe_mode = None
        self.enter_nav(self.nav_mode, now_s)

    def enter_nav(self, mode: FlightMode, now_s: float) -> None:
        """The flown mode changes to ``mode``: the navigator sets up its target."""
        self._nav_prev = mode
        self._nav.enter(mode, now_s)

    # ------------------------------------------------------------------ every tick
    def update(self, now_s: float, dt: float, est: Estimate) -> None:
        """Failsafe, a change of the flown mode, land detector, auto-disarm (in PX4's order)."""
        self._update_failsafe(now_s, est)
        nav = self.nav_mode
        if nav is not self._nav_prev:
            self.enter_nav(nav, now_s)
        self._update_land_detector(now_s, dt)
        self._update_auto_disarm(now_s)

    def fly(self, now_s: float, dt: float, est: Estimate) -> None:
        """Let the navigator compute the setpoint of this tick (None while disarmed); Hold after
        a completed take-off."""
        if not self.armed or self.terminated:
            self._nav.setpoint = None
            return
        done = self._nav.fly(self.nav_mode, dt, est, on_ground=self.landed_state == ON_GROUND, took_off=self.took_off)
        if done is not None:
            self.set_user_mode(FlightMode.AUTO_LOITER, now_s)  # PX4 holds after the take-off
            self._nav.hold_after_takeoff(est, done)

    def _update_failsafe(self, now_s: float, est: Estimate) -> None:
        if not self.armed or self.user_mode is not FlightMode.OFFBOARD:
            return
        available = self.offboard_available(now_s)
        if self.failsafe_mode is None and not available:
            action = self._params.int("COM_OBL_RC_ACT")
            name = _OFFBOARD_LOSS_ACTIONS.get(action, "Position")
            self._say(SEV_WARNING, f"Failsafe activated: offboard lost, {name}")
            if action == 6:
                self.terminate(now_s)
            elif action == 7:
                self.disarm(now_s, "Disarmed by failsafe: offboard lost")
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
            self._say(SEV_INFO, "Failsafe cleared: offboard regained")

    def _update_land_detector(self, now_s: float, dt: float) -> None:
        t = self._estimator.truth
        ground_z = self._estimator.ground_z
        if t is None or ground_z is None:
            return
        height = float(t.pos_m[2]) - ground_z
        speed = float(np.linalg.norm(t.vel_m_s))
        contact = t.on_ground if t.on_ground is not None else height < _CONTACT_HEIGHT_M
        if self.landed_state == ON_GROUND:
            if height > _LIFTOFF_HEIGHT_M and t.on_ground is not True:
                self.landed_state = IN_AIR
                self._landed_since_s = None
                if self.armed:
                    self.took_off = True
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
        elif self.armed and (
            nav is FlightMode.AUTO_LAND or (nav is FlightMode.AUTO_RTL and self._nav.rtl_phase == "land")
        ):
            self.landed_state = LANDING
        else:
            self.landed_state = IN_AIR

    def _update_auto_disarm(self, now_s: float) -> None:
        if not self.armed:
            return
        if self.landed_state == ON_GROUND:
            if not self.took_off:
                t_prflt = self._params["COM_DISARM_PRFLT"]
                if t_prflt > 0 and now_s - self._arm_time_s > t_prflt:
                    self.disarm(now_s, "Disarmed: no take-off after arming")
            else:
                t_land = self._params["COM_DISARM_LAND"]
                since = self._landed_since_s if self._landed_since_s is not None else now_s
                if t_land > 0 and now_s - since > t_land:
                    self.disarm(now_s, "Landing detected: disarmed")
