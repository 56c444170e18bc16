"""What the ground station streams to one vehicle: attitude setpoints and mocap (vision) poses.

Both are checked before anything is sent (:mod:`groundstation.link.messages` raises
:class:`~groundstation.link.errors.SetpointError` for a non-finite or out-of-range value) and
counted in the link's stats.
"""

from __future__ import annotations

from collections.abc import Callable

from numpy.typing import ArrayLike

from groundstation.core.types import AutopilotKind, VehicleCommand

from .connection import MavConnection, Message
from .messages import (
    AttitudeTarget,
    VisionMessage,
    attitude_target,
    set_attitude_target_msg,
    vision_odometry_msg,
    vision_position_estimate_msg,
)
from .vehicle_config import VehicleLinkConfig, VehicleLinkStats


class SetpointStreams:
    """SET_ATTITUDE_TARGET and vision messages to one vehicle.

    Args:
        connection: the vehicle's connection.
        config: target ids, setpoint limits, vision encoding.
        who: the vehicle's name in errors.
        stats: the link's counters (``setpoints_sent``, ``setpoints_refused``, ``vision_sent``).
    """

    def __init__(self, connection: MavConnection, config: VehicleLinkConfig, who: str, stats: VehicleLinkStats) -> None:
        self.connection = connection
        self.config = config
        self.who = who
        self.stats = stats
        self.clock: Callable[[], float] = connection.clock
        self._t0 = self.clock()
        self._vision_reset_counter = 0

    def time_boot_ms(self) -> int:
        """Our "time since boot" [ms] for outgoing ``time_boot_ms`` fields (since this was created)."""
        return int((self.clock() - self._t0) * 1000.0)

    def send_attitude_setpoint(self, cmd: VehicleCommand, autopilot: AutopilotKind) -> AttitudeTarget:
        """Send ``cmd`` as SET_ATTITUDE_TARGET (NED/FRD quaternion; thrust, or climb rate encoded in it).

        Raises :class:`SetpointError` (and sends nothing) for non-finite or out-of-range commands.
        Returns the encoded fields (for logs).
        """
        target, packet = self.prepare_attitude_setpoint(cmd, autopilot)
        self.send_prepared(packet)
        return target

    def prepare_attitude_setpoint(self, cmd: VehicleCommand, autopilot: AutopilotKind) -> tuple[AttitudeTarget, bytes]:
        """:meth:`send_attitude_setpoint` up to the wire: the checked fields and the encoded packet
        (:meth:`send_prepared` sends it). Raises :class:`SetpointError` as that does."""
        try:
            target = attitude_target(cmd, autopilot, self.config.limits, who=self.who)
        except Exception:
            self.stats.setpoints_refused += 1
            raise
        packet = self.connection.encode(
            set_attitude_target_msg(target, self.time_boot_ms(), self.config.system_id, self.config.component_id)
        )
        return target, packet

    def send_prepared(self, packet: bytes) -> None:
        """Send a setpoint packet from :meth:`prepare_attitude_setpoint`."""
        self.connection.transmit(packet, target_system=self.config.system_id)
        self.stats.setpoints_sent += 1

    def send_vision_pose(
        self, t_s: float, pos_enu: ArrayLike, quat_enu_flu: ArrayLike, *, vel_enu: ArrayLike | None = None
    ) -> None:
        """Send a mocap pose (capture time ``t_s`` [s] on our monotonic clock) as configured.

        ``pos_enu`` [m, world ENU], ``quat_enu_flu`` ``(w, x, y, z)`` body FLU -> ENU, ``vel_enu``
        [m/s, world ENU] or None. VISION_POSITION_ESTIMATE (usec, NED position, NED/FRD Euler) or
        ODOMETRY (estimator VISION, frame LOCAL_FRD/LOCAL_NED, NED/FRD quaternion). PX4 maps
        ``usec`` to its clock with TIMESYNC. Raises :class:`SetpointError` for a non-finite pose.
        """
        c = self.config
        msg: Message
        if c.vision_message == VisionMessage.ODOMETRY:
            msg = vision_odometry_msg(
                t_s,
                pos_enu,
                quat_enu_flu,
                vel_enu=vel_enu,
                frame=c.vision_frame,
                reset_counter=self._vision_reset_counter,
                pos_var_m2=c.vision_pos_var_m2,
                att_var_rad2=c.vision_att_var_rad2,
                who=self.who,
            )
        else:
            msg = vision_position_estimate_msg(
                t_s,
                pos_enu,
                quat_enu_flu,
                reset_counter=self._vision_reset_counter,
                pos_var_m2=c.vision_pos_var_m2,
                att_var_rad2=c.vision_att_var_rad2,
                who=self.who,
            )
        self.connection.send(msg, target_system=c.system_id)
        self.stats.vision_sent += 1

    def reset_vision(self) -> None:
        """Tell the vehicle the vision frame jumped (mocap re-calibrated): increments reset_counter."""
        self._vision_reset_counter = (self._vision_reset_counter + 1) % 256


__all__ = ["SetpointStreams"]
