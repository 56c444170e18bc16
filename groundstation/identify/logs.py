"""Flight logs -> the samples of the identification (:class:`~groundstation.identify.fit.Run`).

What a log holds (``columns.json``; :mod:`groundstation.log.records`), and what is taken:

* ``cmd{i}_u_theta_1``, ``cmd{i}_u_phi_1``, ``cmd{i}_u_z_1``: the normalized command that was
  sent (after the clip and the combined-tilt limit): ``u_theta = pitch / max_tilt``,
  ``u_phi = roll / max_tilt``, ``u_z = climb_rate / max_climb_rate``; for thrust autopilots ``u_z``
  is the command of the ground station's emulated climb-rate loop. The heading-frame command is
  ``[u_theta, -u_phi, u_z]`` (positive roll tilts the thrust to -y). Logs without them: the
  commanded roll, pitch and climb rate divided by the config's limits.
* ``v{i}_vx_m_s`` ... : the vehicle's velocity, world ENU (a simulated log: the truth; a live log:
  what was measured).
* the heading of ``R_psi``: the one the controller used (``groundstation.core.controller``): the
  measured yaw ``v{i}_yaw_rad`` for climb-rate autopilots, the commanded ``cmd{i}_yaw_rad`` for
  thrust autopilots (their roll and pitch are defined in the setpoint's heading).
* ``phase_1``: only the mission and hold phases are used (airborne, cables taut); not the take-off,
  the lift, the set-down or the landing, and not the last second before a crash.
* the time base: a live log's ``t_s`` (the measurements' time of validity); a simulated log's rows
  are one per control tick, so their times are the ticks (``t_s`` there is the measurement time,
  which moves within a motion-capture frame from row to row).
* ``config.yaml``: the autopilot kind, the limits that normalize ``u``, the cable length (the
  horizontal window of the fit), the motion limits (what "excited" is measured against) and the
  model the flight started from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from groundstation.core.types import AutopilotKind
from groundstation.errors import InputError
from groundstation.identify.fit import MotionScales, Run
from groundstation.log.reader import FlightLogData, LogError, read_log
from groundstation.mission.flightplan import PHASE_CODES, Phase

AIRBORNE_PHASES = (Phase.MISSION, Phase.HOLD)
"""Phases whose rows are fitted: airborne with the cables taut."""
BEFORE_CRASH_S = 1.0
"""Rows this close before a crash are not used [s]."""
GAP_FACTOR = 3.0
"""A step between rows longer than this many median steps splits a run."""
MIN_RUN_S = 1.0
"""Shorter airborne stretches are dropped [s]."""


@dataclass(frozen=True)
class VehicleInfo:
    """One vehicle as the log's config knew it.

    Attributes:
        name: the vehicle's name.
        autopilot: its command style.
        max_tilt_deg, max_climb_rate_m_s: the limits that normalize ``u``.
        identified_a, identified_b: the model the flight started from.
        load_kg: what the vehicle carried beyond its own mass: half the config's bar [kg].
        scales: how much the pair may move (the config's limits): what "excited" is measured against.
    """

    name: str
    autopilot: AutopilotKind
    max_tilt_deg: float
    max_climb_rate_m_s: float
    identified_a: tuple[float, float, float]
    identified_b: tuple[float, float, float]
    load_kg: float
    scales: MotionScales


@dataclass(frozen=True)
class FlightSamples:
    """The identification samples of one flight log.

    Attributes:
        directory: the log.
        vehicles: both vehicles from the config (None: the log has no readable config).
        runs: per vehicle, the airborne stretches.
        cable_length_m: the cables of the flight (None: unknown).
        airborne_s: length of the airborne stretches [s].
        notes: what the reader noticed (cut off, crash, no config).
    """

    directory: Path
    vehicles: tuple[VehicleInfo, VehicleInfo] | None
    runs: tuple[tuple[Run, ...], tuple[Run, ...]]
    cable_length_m: float | None
    airborne_s: float
    notes: tuple[str, ...]


def read_flight(directory: str | Path) -> FlightSamples:
    """Read one flight log and cut it into the airborne runs of each vehicle.

    Raises:
        InputError: not a flight log, a column the fit needs is missing, or no airborne data
            (one line naming the log).
    """
    data = read_log(directory)
    d = str(data.directory)
    notes: list[str] = []
    if not data.complete:
        notes.append(f"cut off ({data.truncated_reason}): used as far as it goes")
    if data.rows == 0:
        raise LogError("timeseries.csv has no rows", d)
    vehicles, cable, config_note = _config(data)
    if config_note:
        notes.append(config_note)
    t = _time_base(data, notes)
    phase = data.column("phase_1")
    airborne = np.isin(phase, [PHASE_CODES[p] for p in AIRBORNE_PHASES])
    crash_t = _crash_time(data)
    if crash_t is not None:
        airborne &= data.column("t_s") < crash_t - BEFORE_CRASH_S
        notes.append(f"crashed at {crash_t:.1f} s: rows from {BEFORE_CRASH_S:g} s before are not used")
    if not np.any(airborne):
        raise LogError("no airborne rows (phase_1 never mission or hold): nothing to identify", d)
    runs = []
    for i in range(2):
        info = vehicles[i] if vehicles is not None else None
        runs.append(tuple(_runs(data, i, info, t, airborne)))
    airborne_s = sum(r.duration_s for r in runs[0])
    if not runs[0] and not runs[1]:
        raise LogError(f"no airborne stretch of at least {MIN_RUN_S:g} s with finite commands and velocities", d)
    return FlightSamples(data.directory, vehicles, (runs[0], runs[1]), cable, airborne_s, tuple(notes))


def _config(data: FlightLogData) -> tuple[tuple[VehicleInfo, VehicleInfo] | None, float | None, str | None]:
    """Vehicles and cable length from the log's ``config.yaml`` (None: unreadable), and a note."""
    from groundstation.config import load_pair_config

    path = data.directory / "config.yaml"
    if not path.is_file():
        return None, None, "no config.yaml: measured yaw for R_psi, default limits"
    try:
        pair = load_pair_config(path)
    except InputError as exc:
        return None, None, f"config.yaml not readable ({exc}): measured yaw for R_psi, default limits"
    infos = tuple(
        VehicleInfo(
            v.name,
            v.model.autopilot,
            v.model.max_tilt_deg,
            v.model.max_climb_rate_m_s,
            v.model.identified_a,
            v.model.identified_b,
            0.5 * pair.payload.bar_mass_kg,
            MotionScales(pair.limits.max_acc_m_s2, pair.limits.max_speed_m_s, v.model.max_climb_rate_m_s),
        )
        for v in pair.vehicles
    )
    return (infos[0], infos[1]), pair.payload.cable_length_m, None


def _time_base(data: FlightLogData, notes: list[str]) -> np.ndarray:
    """Row times [s]: a live log's ``t_s``; a simulated log's control ticks (a straight line fitted
    through ``t_s`` against the row number, since the rows are one per tick)."""
    t = data.column("t_s")
    if data.simulated and t.size > 10 and np.all(np.isfinite(t)):
        k = np.arange(t.size, dtype=float)
        period, start = (float(v) for v in np.polyfit(k, t, 1))
        ticks: np.ndarray = start + period * k
        if period > 0.0 and float(np.max(np.abs(ticks - t))) < 0.05:
            return ticks
        notes.append("simulated, but the rows are not one per control tick: t_s used as the time base")
    return t


def _crash_time(data: FlightLogData) -> float | None:
    for ev in data.events:
        if ev.text.startswith("CRASH"):
            return ev.t_s
    return None


def _u_columns(data: FlightLogData, i: int, info: VehicleInfo | None) -> np.ndarray:
    """Heading-frame normalized commands ``[u_theta, -u_phi, u_z]`` of vehicle ``i`` (n, 3)."""
    names = (f"cmd{i}_u_theta_1", f"cmd{i}_u_phi_1", f"cmd{i}_u_z_1")
    if all(data.has(n) for n in names) and np.any(np.isfinite(data.series[names[0]])):
        return np.column_stack((data.series[names[0]], -data.series[names[1]], data.series[names[2]]))
    d = str(data.directory)
    if info is None:
        raise LogError(f"no {names[0]} column and no config.yaml to normalize the commands with", d)
    tilt = math.radians(info.max_tilt_deg)
    pitch, roll = data.column(f"cmd{i}_pitch_rad"), data.column(f"cmd{i}_roll_rad")
    if info.autopilot is AutopilotKind.THRUST:
        raise LogError(f"no {names[2]} column: the emulated climb-rate command of a thrust autopilot is not logged", d)
    climb = data.column(f"cmd{i}_climb_rate_m_s")
    return np.column_stack((pitch / tilt, -roll / tilt, climb / info.max_climb_rate_m_s))


def _runs(data: FlightLogData, i: int, info: VehicleInfo | None, t: np.ndarray, airborne: np.ndarray) -> list[Run]:
    u = _u_columns(data, i, info)
    vel = np.column_stack([data.column(f"v{i}_v{a}_m_s") for a in "xyz"])
    thrust = info is not None and info.autopilot is AutopilotKind.THRUST
    yaw = data.column(f"cmd{i}_yaw_rad" if thrust else f"v{i}_yaw_rad")
    ok = airborne & np.isfinite(t) & np.all(np.isfinite(u), axis=1) & np.all(np.isfinite(vel), axis=1)
    ok &= np.isfinite(yaw)
    segment = np.cumsum(~ok)  # rows not used split the flight
    steps = np.diff(t)
    positive = steps[np.isfinite(steps) & (steps > 0)]
    median = float(np.median(positive)) if positive.size else 0.0
    runs = []
    for seg in np.unique(segment[ok]):
        rows = np.flatnonzero(ok & (segment == seg))
        # a repeated or older time (the same measurement twice) holds its command for no time: dropped
        tr = t[rows]
        rows = rows[tr > np.maximum.accumulate(np.concatenate(([-np.inf], tr[:-1])))]
        jumps = np.flatnonzero(np.diff(t[rows]) > GAP_FACTOR * median) + 1
        for part in np.split(rows, jumps):
            if part.size < 3:
                continue
            run = Run(t[part], u[part], vel[part], yaw[part], str(data.directory))
            if run.duration_s >= MIN_RUN_S:
                runs.append(run)
    return runs
