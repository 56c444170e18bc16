"""Physics behind the PX4 endpoints: a small Protocol, the real ``sitl.World`` adapter, and a tiny
point-mass backend (no payload) used by the protocol tests and while ``sitl.World`` is not there.

A backend advances in fixed steps of ``dt_s``; ``t_s`` is an integer tick count times ``dt_s``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..params import GRAVITY_M_S2
from ..rotations import quat_from_euler
from ..validation import positive, validate_fields
from .interfaces import AttitudeSetpoint, VehicleTruth


@dataclass(frozen=True)
class BackendSnapshot:
    """Truth of every vehicle at ``t_s`` (index = PX4 instance)."""

    t_s: float
    vehicles: tuple[VehicleTruth, ...]


@runtime_checkable
class PhysicsBackend(Protocol):
    """What the PX4 endpoint needs from a physics engine (``sitl.World`` fits through WorldBackend)."""

    @property
    def t_s(self) -> float: ...

    @property
    def dt_s(self) -> float: ...

    @property
    def n_vehicles(self) -> int: ...

    def set_setpoint(self, i: int, sp: AttitudeSetpoint | None) -> None: ...

    def step(self, n: int = 1) -> None: ...

    def snapshot(self) -> BackendSnapshot: ...


# ---------------------------------------------------------------------------------------- point mass
@dataclass(frozen=True)
class PointMassParams:
    """Each vehicle a point mass with first-order attitude and thrust lags, linear drag, a floor.

    Attributes:
        physics_rate_hz: integration rate.
        attitude_tau_s: time constant of roll/pitch/yaw towards the setpoint.
        thrust_tau_s: motor lag of the collective thrust.
        hover_thrust: normalized thrust that balances gravity (thrust input).
        climb_rate_gain_1_s: vertical loop of a climb-rate autopilot (holds the rate, with integral).
        drag_1_s: linear drag coefficient (acceleration = -drag * velocity).
        ground_z_m: floor height.
    """

    physics_rate_hz: float = positive(500.0)
    attitude_tau_s: float = positive(0.08)
    thrust_tau_s: float = positive(0.03)
    hover_thrust: float = positive(0.5)
    climb_rate_gain_1_s: float = positive(3.0)
    drag_1_s: float = 0.25
    ground_z_m: float = 0.0

    def __post_init__(self) -> None:
        validate_fields(self)


class PointMassBackend:
    """Independent point-mass vehicles (no cables, no bar): enough to fly the protocol."""

    def __init__(
        self,
        start_positions_m: Sequence[Sequence[float]],
        params: PointMassParams = PointMassParams(),
        start_yaws_rad: Sequence[float] | None = None,
    ) -> None:
        n = len(start_positions_m)
        self.params = params
        self._dt = 1.0 / params.physics_rate_hz
        self._ticks = 0
        self._pos = np.array(start_positions_m, dtype=float).reshape(n, 3)
        self._pos[:, 2] = np.maximum(self._pos[:, 2], params.ground_z_m)
        self._vel = np.zeros((n, 3))
        self._att = np.zeros((n, 3))  # roll, pitch, yaw [rad, ENU/FLU]
        if start_yaws_rad is not None:
            self._att[:, 2] = np.asarray(start_yaws_rad, dtype=float)
        self._att_rate = np.zeros((n, 3))
        self._thrust = np.zeros(n)  # normalized collective thrust actually produced
        self._climb_int = np.zeros(n)
        self._sp: list[AttitudeSetpoint | None] = [None] * n
        self._on_ground = np.ones(n, dtype=bool)

    @property
    def t_s(self) -> float:
        return self._ticks * self._dt

    @property
    def dt_s(self) -> float:
        return self._dt

    @property
    def n_vehicles(self) -> int:
        return len(self._sp)

    def set_setpoint(self, i: int, sp: AttitudeSetpoint | None) -> None:
        self._sp[i] = sp

    def step(self, n: int = 1) -> None:
        for _ in range(int(n)):
            self._step_once()
            self._ticks += 1

    def _step_once(self) -> None:
        p = self.params
        dt = self._dt
        g = GRAVITY_M_S2
        for i, sp in enumerate(self._sp):
            if sp is None:
                target_att = np.array([0.0, 0.0, self._att[i, 2]])
                thrust_cmd = 0.0
            else:
                target_att = np.array([sp.roll_rad, sp.pitch_rad, sp.yaw_rad], dtype=float)
                if sp.thrust is not None:
                    thrust_cmd = float(np.clip(sp.thrust, 0.0, 1.0))
                else:
                    # climb-rate autopilot: PI loop on vertical speed, output as thrust
                    err = float(sp.climb_rate_m_s or 0.0) - self._vel[i, 2]
                    if not self._on_ground[i] or err > 0:
                        self._climb_int[i] = float(np.clip(self._climb_int[i] + 1.5 * err * dt, -0.5, 0.5))
                    tilt = max(0.3, math.cos(self._att[i, 0]) * math.cos(self._att[i, 1]))
                    thrust_cmd = p.hover_thrust * (1.0 + (p.climb_rate_gain_1_s * err) / g + self._climb_int[i]) / tilt
                    thrust_cmd = float(np.clip(thrust_cmd, 0.0, 1.0))
            err_att = target_att - self._att[i]
            err_att[2] = (err_att[2] + math.pi) % (2 * math.pi) - math.pi
            rate = err_att / p.attitude_tau_s
            self._att_rate[i] = rate
            self._att[i] += rate * dt
            self._att[i, 2] = (self._att[i, 2] + math.pi) % (2 * math.pi) - math.pi
            self._thrust[i] += (thrust_cmd - self._thrust[i]) * min(1.0, dt / p.thrust_tau_s)
            roll, pitch, yaw = self._att[i]
            # body z axis in the world: Rz(yaw) Ry(pitch) Rx(roll) e_z
            bz = np.array(
                [
                    math.cos(yaw) * math.sin(pitch) * math.cos(roll) + math.sin(yaw) * math.sin(roll),
                    math.sin(yaw) * math.sin(pitch) * math.cos(roll) - math.cos(yaw) * math.sin(roll),
                    math.cos(pitch) * math.cos(roll),
                ]
            )
            acc = bz * (self._thrust[i] / p.hover_thrust * g) - np.array([0.0, 0.0, g]) - p.drag_1_s * self._vel[i]
            if self._on_ground[i] and acc[2] <= 0.0:
                self._vel[i] = 0.0
                continue
            self._vel[i] += acc * dt
            self._pos[i] += self._vel[i] * dt
            if self._pos[i, 2] <= p.ground_z_m:
                self._pos[i, 2] = p.ground_z_m
                self._vel[i] = 0.0
                self._on_ground[i] = True
            else:
                self._on_ground[i] = False

    def snapshot(self) -> BackendSnapshot:
        vehicles = []
        for i in range(self.n_vehicles):
            r, pch, y = self._att[i]
            vehicles.append(
                VehicleTruth(
                    pos_m=self._pos[i].copy(),
                    vel_m_s=self._vel[i].copy(),
                    quat_wxyz=np.array(quat_from_euler(r, pch, y)),
                    omega_rad_s=self._euler_rates_to_body(i),
                    thrust=float(self._thrust[i]),
                    on_ground=bool(self._on_ground[i]),
                )
            )
        return BackendSnapshot(self.t_s, tuple(vehicles))

    def _euler_rates_to_body(self, i: int) -> np.ndarray:
        roll, pitch, _ = self._att[i]
        dr, dp, dy = self._att_rate[i]
        return np.array(
            [
                dr - math.sin(pitch) * dy,
                math.cos(roll) * dp + math.sin(roll) * math.cos(pitch) * dy,
                -math.sin(roll) * dp + math.cos(roll) * math.cos(pitch) * dy,
            ]
        )


# ---------------------------------------------------------------------------------------- sitl.World
def _first_attr(obj: Any, names: Sequence[str], default: Any = None) -> Any:
    for name in names:
        if hasattr(obj, name):
            return getattr(obj, name)
    return default


class WorldBackend:
    """Adapter from ``sitl.World`` (docs/architecture.md) to :class:`PhysicsBackend`.

    After a crash the world stops stepping; this backend's clock keeps running (the vehicles
    keep talking, frozen where the crash left them) and :attr:`crash` tells why.
    """

    def __init__(self, world: Any, n_vehicles: int = 2) -> None:
        self.world = world
        self._n = n_vehicles
        rate = _first_attr(getattr(world, "params", None), ("physics_rate_hz",), None)
        dt = _first_attr(world, ("dt_s", "dt"), None)
        if dt is None:
            dt = 1.0 / float(rate) if rate else 1e-3
        self._dt = float(dt)
        self._ticks = int(round(float(world.t_s) / self._dt))

    @property
    def t_s(self) -> float:
        return self._ticks * self._dt

    @property
    def dt_s(self) -> float:
        return self._dt

    @property
    def n_vehicles(self) -> int:
        return self._n

    @property
    def crash(self) -> Any:
        return getattr(self.world, "crash", None)

    def set_setpoint(self, i: int, sp: AttitudeSetpoint | None) -> None:
        self.world.set_setpoint(i, sp)

    def step(self, n: int = 1) -> None:
        self._ticks += int(n)
        if self.crash is None:
            self.world.step(int(n))

    def snapshot(self) -> BackendSnapshot:
        vehicle_snapshots = getattr(self.world, "vehicle_snapshots", None)
        if vehicle_snapshots is not None:  # sitl.World: the vehicles without the rest of the world
            snaps = vehicle_snapshots()
        else:
            snaps = _first_attr(self.world.snapshot(), ("vehicles",), ())
        vehicles = tuple(_truth_from(v) for v in snaps[: self._n])
        return BackendSnapshot(self.t_s, vehicles)


def _truth_from(v: Any) -> VehicleTruth:
    pos = np.asarray(_first_attr(v, ("pos_m", "position_m", "pos")), dtype=float)
    vel = np.asarray(_first_attr(v, ("vel_m_s", "velocity_m_s", "vel")), dtype=float)
    quat = np.asarray(_first_attr(v, ("quat_wxyz", "quat")), dtype=float)
    omega = _first_attr(v, ("omega_rad_s", "omega", "body_rates_rad_s"), None)
    thrust = _first_attr(v, ("thrust_command", "thrust", "thrust_normalized"), None)
    on_ground = _first_attr(v, ("on_ground", "ground_contact"), None)
    return VehicleTruth(
        pos,
        vel,
        quat,
        np.zeros(3) if omega is None else np.asarray(omega, dtype=float),
        None if thrust is None else float(thrust),
        None if on_ground is None else bool(on_ground),
    )


def default_world_params(kind: str = "thrust") -> Any:
    """The physics of ``groundstation sitl`` without a config: the paper's airframes flown by a
    PX4-like (thrust) or Bebop-like (climb rate) autopilot."""
    from sitl import params as p

    vehicles = (p.BEBOP_VEHICLE_0, p.BEBOP_VEHICLE_1)
    if kind == "thrust":
        vehicles = (p.px4_like(vehicles[0]), p.px4_like(vehicles[1]))
    return p.WorldParams(vehicles=vehicles)


def make_world_backend(
    *,
    seed: int,
    no_payload: bool,
    world_params: Any = None,
    kind: str = "thrust",
    bar_centre_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    bar_yaw_rad: float = 0.0,
    room: Any = None,
) -> WorldBackend:
    """The real physics (``sitl.World``); ``no_payload`` detaches both cables (the bar stays on
    the floor); ``room``: its walls and ceiling (``sitl.params.RoomParams``, None: none)."""
    from sitl.world import World

    params = world_params if world_params is not None else default_world_params(kind)
    world = World(params, seed=seed, bar_centre_m=bar_centre_m, bar_yaw_rad=bar_yaw_rad, room=room)
    if no_payload:
        for i in range(2):
            world.set_cable_attached(i, False)
    return WorldBackend(world, 2)


def vehicle_limits_from_world(world_params: Any, i: int) -> dict[str, Any]:
    """What the simulated autopilot takes from the airframe: input kind, climb-rate scale, hover
    thrust (PX4's MPC_THR_HOVER, nominal: PX4 learns the rest), tilt limit of the inner loop."""
    q = world_params.vehicles[i]
    hover = q.mass_kg * world_params.environment.gravity_m_s2 / q.max_thrust_n
    return {
        "setpoint_input": str(getattr(q.autopilot, "value", q.autopilot)),
        "climb_rate_max_m_s": float(q.max_climb_rate_m_s),
        "hover_thrust": min(0.8, max(0.1, hover)),
        "max_tilt_deg": float(q.max_tilt_deg),
    }
