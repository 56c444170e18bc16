"""State types of the physics world: its input (:class:`AttitudeSetpoint`) and what it tells
(:class:`WorldSnapshot` with :class:`VehicleSnapshot` and :class:`BarSnapshot`, :class:`CrashInfo`,
:class:`Energy`).

Frames and units as in :mod:`sitl.world`: world ENU (z up), body FLU, SI units, quaternions
``(w, x, y, z)`` body -> world. Snapshot arrays are read-only views (copy to modify).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AttitudeSetpoint:
    """What one autopilot receives (ENU/FLU, the same fields as the core's VehicleCommand).

    Attributes:
        roll_rad, pitch_rad, yaw_rad: desired attitude [rad; ZYX Euler, FLU body in ENU].
        climb_rate_m_s: desired vertical speed [m/s; up] (climb-rate autopilots).
        thrust: normalized collective thrust [0, 1] (thrust autopilots).
    """

    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    climb_rate_m_s: float | None = None
    thrust: float | None = None


@dataclass(frozen=True)
class CrashInfo:
    """Why and when the flight ended.

    Attributes:
        kind: one of ``ground_impact``, ``vehicle_collision``, ``tilt``, ``cable_overload``,
            ``divergence``.
        reason: a sentence for people.
        t_s: simulated time of the crash [s].
        vehicle: the vehicle concerned, if one is (None for the pair or the payload).
    """

    kind: str
    reason: str
    t_s: float
    vehicle: int | None = None


@dataclass(frozen=True)
class VehicleSnapshot:
    """Truth state of one vehicle.

    Attributes:
        pos_m: centre of mass [m; world ENU]; vel_m_s [m/s; world ENU].
        quat_wxyz: attitude, body FLU -> world ENU.
        euler_rad: (roll, pitch, yaw) [rad; ZYX].
        omega_rad_s: angular velocity [rad/s; body FLU].
        thrust_n: collective thrust produced now [N].
        thrust_command: normalized motor command [0, 1] (the autopilot's output, or the
            thrust setpoint of a thrust autopilot); produced thrust follows it with the motor lag.
        on_ground: resting on (or touching) the floor.
        motors_on: a setpoint is active (False after ``set_setpoint(i, None)``).
        held: held by the test rig (``World.hold_vehicle``).
        mass_kg: the vehicle's mass including a drag plate [kg].
    """

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    quat_wxyz: np.ndarray
    euler_rad: np.ndarray
    omega_rad_s: np.ndarray
    thrust_n: float
    thrust_command: float
    on_ground: bool
    motors_on: bool
    held: bool
    mass_kg: float


@dataclass(frozen=True)
class BarSnapshot:
    """Truth state of the payload bar (with its point masses).

    Attributes:
        pos_m, vel_m_s: centre of mass [m, m/s; world ENU].
        centre_m: geometric centre of the bar [m; world ENU] (where mocap markers are centred).
        axis: unit vector from end 0 (vehicle 0's) to end 1.
        quat_wxyz: bar frame -> world: x along ``axis``, y horizontal, no roll (a slender bar
            has none to speak of).
        yaw_rad, pitch_rad: the paper's alpha and beta of the bar (pitch > 0 when end 1 is
            higher).
        omega_rad_s: angular velocity [rad/s; world], normal to the axis.
        end_pos_m: (2, 3) positions of end 0 and end 1 (the cable attachments).
        end_vel_m_s: (2, 3) velocities of the ends.
        mass_kg: bar plus point masses [kg].
        inertia_kg_m2: moment of inertia about an axis through the centre of mass normal to the bar.
        com_offset_m: centre of mass along the bar from the geometric centre, + towards end 0.
        ends_on_ground: (end 0, end 1) touching the floor.
    """

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    centre_m: np.ndarray
    axis: np.ndarray
    quat_wxyz: np.ndarray
    yaw_rad: float
    pitch_rad: float
    omega_rad_s: np.ndarray
    end_pos_m: np.ndarray
    end_vel_m_s: np.ndarray
    mass_kg: float
    inertia_kg_m2: float
    com_offset_m: float
    ends_on_ground: tuple[bool, bool]


@dataclass(frozen=True)
class WorldSnapshot:
    """Everything true about the world at one tick (built only when asked).

    Attributes:
        t_s: simulated time [s] = ``tick / physics_rate_hz``.
        tick: integer physics tick.
        vehicles: (vehicle 0, vehicle 1).
        bar: the payload.
        cable_tension_n: (2,) tension of cable 0 and cable 1 [N] at this state.
        cable_taut: stretched beyond the rest length.
        cable_attached: whether each cable is attached.
        payload_mass_kg: bar plus point masses (drag plates are counted with the vehicles).
        wind_m_s: (3,) wind now, constant + gust [m/s; world ENU].
        crash: the crash, if the flight has ended.
    """

    t_s: float
    tick: int
    vehicles: tuple[VehicleSnapshot, VehicleSnapshot]
    bar: BarSnapshot
    cable_tension_n: np.ndarray
    cable_taut: tuple[bool, bool]
    cable_attached: tuple[bool, bool]
    payload_mass_kg: float
    wind_m_s: np.ndarray
    crash: CrashInfo | None


@dataclass(frozen=True)
class Energy:
    """Mechanical energy of the whole world [J] (gravity potential zero at z = 0)."""

    kinetic_j: float
    potential_j: float
    elastic_j: float

    @property
    def total_j(self) -> float:
        """Kinetic + potential + elastic [J]."""
        return self.kinetic_j + self.potential_j + self.elastic_j
