"""What one control cycle writes to a flight log, the same for ``sim`` and ``fly``.

Column names end with their unit (see :mod:`groundstation.log.flightlog`). The simulator logs the
true payload and vehicle states; the live ground station logs what it measured (motion capture
or odometry), and NaN where nothing was measured (e.g. no payload body in the mocap).

What a replay (:mod:`groundstation.log.replay`) needs is written with every digit (``exact``
columns): the plan clock ``t_s``, the commands sent (``cmd{i}_roll_rad`` ... ``cmd{i}_thrust_1``)
and the two vehicle states the control core stepped on (``meas{i}_*``, :func:`measured_columns`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from groundstation.core.controller import ControlTelemetry
from groundstation.core.types import VehicleCommand, VehicleState
from groundstation.log.flightlog import Column
from groundstation.mission.flightplan import PHASE_CODES, FlightPlan, PlanSample

_NAN3 = (math.nan, math.nan, math.nan)


Vector3 = Sequence[float] | np.ndarray
"""Three values: a tuple, a list or a numpy array."""


@dataclass(frozen=True)
class BodyRecord:
    """A vehicle or the payload as logged: position [m], velocity [m/s], ZYX Euler angles [rad]."""

    pos_m: Vector3 = _NAN3
    vel_m_s: Vector3 = _NAN3
    euler_rad: Vector3 = _NAN3


def control_columns(theta_names: tuple[str, ...], *, truth: bool) -> list[Column]:
    """Columns of one control cycle; ``truth`` says whether states are simulated truth or measured."""
    what = "true" if truth else "measured"
    cols = [
        Column("t_s", "s", "plan clock (0 = start of take-off)", exact=True),
        Column("mission_t_s", "s", "mission clock (0 = first segment)"),
        Column("phase_1", "1", "flight phase code: " + ", ".join(f"{c}={p.value}" for p, c in PHASE_CODES.items())),
    ]
    for axis in "xyz":
        cols.append(Column(f"payload_des_{axis}_m", "m", f"desired payload position {axis} (world ENU)"))
    cols += [
        Column("payload_des_yaw_rad", "rad", "desired payload yaw"),
        Column("payload_des_pitch_rad", "rad", "desired payload pitch"),
    ]
    for axis in "xyz":
        cols.append(Column(f"payload_{axis}_m", "m", f"{what} payload centre {axis} (world ENU)"))
    cols += [
        Column("payload_yaw_rad", "rad", f"{what} bar yaw (end 0 -> end 1)"),
        Column("payload_pitch_rad", "rad", f"{what} bar pitch"),
        Column("payload_error_norm_m", "m", f"|desired - {what} payload position|"),
    ]
    for i in range(2):
        for axis in "xyz":
            cols.append(Column(f"v{i}_{axis}_m", "m", f"vehicle {i} {what} position {axis}"))
        for axis in "xyz":
            cols.append(Column(f"v{i}_v{axis}_m_s", "m/s", f"vehicle {i} {what} velocity {axis}"))
        for ang in ("roll", "pitch", "yaw"):
            cols.append(Column(f"v{i}_{ang}_rad", "rad", f"vehicle {i} {what} {ang} (ZYX, FLU in ENU)"))
    for prefix, desc in (("q", "measured formation"), ("q_des", "desired formation")):
        for name, unit in (("x", "m"), ("y", "m"), ("z", "m"), ("alpha", "rad"), ("beta", "rad"), ("rho", "m")):
            cols.append(Column(f"{prefix}_{name}_{unit}", unit, f"{desc} {name} (eq. (1))"))
    for i in range(2):
        cols += [
            Column(f"cmd{i}_roll_rad", "rad", f"vehicle {i} commanded roll", exact=True),
            Column(f"cmd{i}_pitch_rad", "rad", f"vehicle {i} commanded pitch", exact=True),
            Column(f"cmd{i}_yaw_rad", "rad", f"vehicle {i} commanded yaw", exact=True),
            Column(
                f"cmd{i}_climb_rate_m_s",
                "m/s",
                f"vehicle {i} commanded climb rate (NaN for thrust autopilots)",
                exact=True,
            ),
            Column(
                f"cmd{i}_thrust_1",
                "1",
                f"vehicle {i} commanded collective thrust (NaN for climb-rate autopilots)",
                exact=True,
            ),
            Column(f"cmd{i}_u_theta_1", "1", f"vehicle {i} normalized pitch command u_theta"),
            Column(f"cmd{i}_u_phi_1", "1", f"vehicle {i} normalized roll command u_phi"),
            Column(f"cmd{i}_u_z_1", "1", f"vehicle {i} normalized vertical command u_z"),
        ]
        for name in theta_names:
            cols.append(Column(f"theta{i}_{name}_1", "1", f"vehicle {i} adapted parameter {name}"))
    horizon = Column(
        "horizon_s", "s", "delay compensation: how far ahead of the measurement the controller acted (0: none)"
    )
    return cols + measured_columns() + [horizon]


_MEASURED = (
    ("t_s", "s", "time of validity (measurement clock)"),
    *((f"{a}_m", "m", f"position {a} (world ENU)") for a in "xyz"),
    *((f"v{a}_m_s", "m/s", f"velocity {a} (world ENU)") for a in "xyz"),
    ("yaw_rad", "rad", "heading (ENU)"),
    *((f"q{c}_1", "1", f"attitude quaternion {c} (body FLU -> world ENU; NaN: not measured)") for c in "wxyz"),
)
MEASURED_FIELDS = tuple(name for name, _, _ in _MEASURED)
"""Suffixes of the ``meas{i}_`` columns: one :class:`VehicleState`, in this order."""


def measured_columns() -> list[Column]:
    """The vehicle states the control core stepped on, every digit (the inputs of a replay)."""
    return [
        Column(f"meas{i}_{name}", unit, f"vehicle {i} state the controller stepped on: {what}", exact=True)
        for i in range(2)
        for name, unit, what in _MEASURED
    ]


MEASUREMENT_AGE_COLUMN = Column(
    "measurement_age_s",
    "s",
    "live flights: age of the measurement the cycle acted on, from capture (queueing included) to the "
    "cycle's start, on the ground station's clock (NaN: a lockstep simulator's clock)",
)
"""Appended by the live ground station after :func:`control_columns` (``groundstation fly``)."""


def _nan(x: float | None) -> float:
    return math.nan if x is None else float(x)


def control_row(
    ps: PlanSample,
    tel: ControlTelemetry,
    cmds: tuple[VehicleCommand, VehicleCommand],
    vehicles: tuple[BodyRecord, BodyRecord],
    payload: BodyRecord | None,
    *,
    measured: tuple[VehicleState, VehicleState] | None = None,
) -> list[float]:
    """The values of :func:`control_columns` for one cycle (``payload`` None: not measured).

    ``measured``: the vehicle states the control core stepped on this cycle (what a replay needs).
    """
    ref = ps.reference
    centre: Vector3
    if payload is None:
        centre, yaw, pitch, err = _NAN3, math.nan, math.nan, math.nan
    else:
        centre = payload.pos_m
        yaw, pitch = payload.euler_rad[2], payload.euler_rad[1]
        err = float(np.linalg.norm(np.asarray(ref.pos_m) - np.asarray(centre)))
    row = [
        ps.t_s,
        ps.mission_t_s,
        float(PHASE_CODES[ps.phase]),
        *ref.pos_m,
        ref.yaw_rad,
        ref.pitch_rad,
        *centre,
        yaw,
        pitch,
        err,
    ]
    for v in vehicles:
        row += [*v.pos_m, *v.vel_m_s, *v.euler_rad]
    row += [*tel.q, *tel.q_des]
    for i in range(2):
        c = cmds[i]
        row += [c.roll_rad, c.pitch_rad, c.yaw_rad, _nan(c.climb_rate_m_s), _nan(c.thrust), *c.u_normalized]
        row += list(tel.theta[i])
    for state in measured if measured is not None else (None, None):
        row += _state_values(state)
    row.append(float(tel.horizon_s))
    return row


def _state_values(state: VehicleState | None) -> list[float]:
    """One vehicle's :data:`MEASURED_FIELDS` (all NaN: not given)."""
    if state is None:
        return [math.nan] * len(MEASURED_FIELDS)
    q = state.quat_wxyz if state.quat_wxyz is not None else (math.nan,) * 4
    return [
        float(state.t_s),
        *(float(v) for v in state.pos_m),
        *(float(v) for v in state.vel_m_s),
        float(state.yaw_rad),
        *(float(v) for v in q),
    ]


def measured_state(values: Sequence[float]) -> VehicleState:
    """The :class:`VehicleState` of one vehicle's :data:`MEASURED_FIELDS` values, as logged."""
    t, x, y, z, vx, vy, vz, yaw, qw, qx, qy, qz = (float(v) for v in values)
    quat = None if all(math.isnan(v) for v in (qw, qx, qy, qz)) else np.array([qw, qx, qy, qz])
    return VehicleState(t, np.array([x, y, z]), np.array([vx, vy, vz]), yaw, quat)


def plan_record(plan: FlightPlan) -> str:
    """``plan.json`` of a flight log: what the flight plan was built from beyond the mission and the
    config (where the bar lay before take-off, measured in a live flight), every float exact."""
    bar = plan.floor_start
    return (
        json.dumps(
            {
                "bar_start": {
                    "position_m": [float(v) for v in bar.position_m],
                    "yaw_rad": float(bar.yaw_rad),
                    "pitch_rad": float(bar.pitch_rad),
                },
                "mission_start_s": float(plan.mission_start_s),
                "duration_s": float(plan.duration_s),
            },
            indent=1,
        )
        + "\n"
    )
