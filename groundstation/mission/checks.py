"""Pre-flight checks of a mission: sample the trajectory and compare with limits.

:func:`check_mission` returns :class:`Finding` s (``error`` blocks the flight, ``warning``
informs). The vehicles' positions are derived from the payload pose the way the formation holds
them in equilibrium (cables vertical, paper eq. (2) inverted): vehicle ``i`` sits at
``payload -/+ (L/2) u(yaw, pitch) + l z`` with ``u = [c_pitch c_yaw, c_pitch s_yaw, s_pitch]``
(index 0 at the minus end, the paper's ``x_1``). Their accelerations include the bar's rotation.
The tilt an acceleration needs is ``atan2(|a_xy|, g + a_z)``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from groundstation.core.types import GRAVITY_M_S2, PayloadReference
from groundstation.core.validation import non_negative, number, numbers, positive, validate_fields
from groundstation.errors import InputError
from groundstation.mission.events import AddMass, is_link_fault
from groundstation.mission.loader import Mission
from groundstation.mission.trajectories import Trajectory
from groundstation.mission.trajectories.sequence import Sequence as SegmentSequence

__all__ = [
    "Finding",
    "MissionLimits",
    "RoomLimits",
    "SimulationOnlyItem",
    "TrajectoryStats",
    "check_mission",
    "max_acceleration",
    "refuse_link_faults",
    "simulation_only_items",
    "trajectory_stats",
]


@dataclass(frozen=True)
class RoomLimits:
    """Limits of the room and of the motion, as a vehicle-pair config states them (``limits:``).

    The geometry (bar, cables) and the vehicles' tilt limit are not here: they have one source
    each (the config's ``payload`` and ``vehicles[i].model``, after the mission's overrides), and
    :class:`MissionLimits` adds them when the flight setup is resolved.

    Attributes:
        max_acc_m_s2: largest payload/vehicle acceleration [m/s^2].
        tilt_warning_fraction: warn above this fraction of the tilt limit (feedback needs margin).
        max_speed_m_s: largest payload/vehicle speed [m/s].
        max_yaw_rate_deg_s: largest bar yaw rate [deg/s].
        yaw_rate_warning_deg_s: warn above this bar yaw rate [deg/s]: the formation's turn lags
            behind a faster one (docs/missions.md, "Checks before flying").
        max_pitch_deg: largest |bar pitch| [deg].
        min_clearance_m: the bar's lowest point stays this high above the floor [m] (paper task 5
            flies it 0.10 m above the floor).
        floor_z_m: floor height [m; world z].
        ceiling_z_m: ceiling height [m; world z].
        room_x_m, room_y_m: room extent (min, max) [m; world x / y].
        wall_margin_m: vehicles keep this distance from walls and ceiling [m].
        sample_dt_s: sampling step of the checks [s].
        max_velocity_jump_m_s, max_acceleration_jump_m_s2: warn about steps this large at
            segment joins and at the start/end (the flight plan holds still before and after).
    """

    max_acc_m_s2: float = positive(2.5)
    tilt_warning_fraction: float = number(0.8, gt=0.0, le=1.0)
    max_speed_m_s: float = positive(2.0)
    max_yaw_rate_deg_s: float = positive(90.0)
    yaw_rate_warning_deg_s: float = positive(45.0)
    max_pitch_deg: float = positive(60.0, lt=90.0)
    min_clearance_m: float = number(0.05)
    floor_z_m: float = number(0.0)
    ceiling_z_m: float = number(3.0)
    room_x_m: tuple[float, float] = numbers((-3.0, 3.0), length=2)
    room_y_m: tuple[float, float] = numbers((-3.0, 3.0), length=2)
    wall_margin_m: float = non_negative(0.3)
    sample_dt_s: float = positive(0.02, le=1.0)
    max_velocity_jump_m_s: float = non_negative(0.05)
    max_acceleration_jump_m_s2: float = non_negative(0.25)

    def __post_init__(self) -> None:
        validate_fields(self)
        for name in ("room_x_m", "room_y_m"):
            lo, hi = getattr(self, name)
            if lo >= hi:
                raise ValueError(f"{name}: (min, max) with min < max")
        if self.ceiling_z_m <= self.floor_z_m:
            raise ValueError("ceiling_z_m: must be above floor_z_m")


@dataclass(frozen=True, kw_only=True)
class MissionLimits(RoomLimits):
    """Everything a mission is checked against: the room limits plus the vehicles' tilt limit
    and the payload geometry of this flight (built by ``groundstation.setup.resolve_setup``).

    Attributes:
        max_tilt_deg: largest tilt the vehicles may need (the controller's u = 1) [deg].
        bar_length_m, cable_length_m: the flight's geometry, the mission's overrides applied.
    """

    max_tilt_deg: float = number(gt=0.0, lt=90.0)
    bar_length_m: float = positive()
    cable_length_m: float = positive()

    @classmethod
    def for_geometry(
        cls, room: RoomLimits, *, max_tilt_deg: float, bar_length_m: float, cable_length_m: float
    ) -> MissionLimits:
        """``room`` with the tilt limit and the geometry of one flight."""
        values = {f.name: getattr(room, f.name) for f in dataclasses.fields(RoomLimits)}
        return cls(**values, max_tilt_deg=max_tilt_deg, bar_length_m=bar_length_m, cable_length_m=cable_length_m)


@dataclass(frozen=True)
class Finding:
    """One result of :func:`check_mission`.

    Attributes:
        severity: ``"error"`` (do not fly) or ``"warning"``.
        t_s: mission time of the worst case (or first occurrence), None when not about a time.
        message: one line for the operator.
        kind: machine-readable topic (``acceleration``, ``tilt``, ``speed``, ``yaw_rate``,
            ``pitch``, ``floor``, ``ceiling``, ``room``, ``velocity_jump``,
            ``acceleration_jump``, ``event``, ``simulation_only``).
    """

    severity: Literal["error", "warning"]
    t_s: float | None
    message: str
    kind: str = ""

    def __str__(self) -> str:
        when = f" at t={self.t_s:.2f} s" if self.t_s is not None else ""
        return f"{self.severity}{when}: {self.message}"


@dataclass(frozen=True)
class SimulationOnlyItem:
    """Something in a mission that exists only in simulation.

    Attributes:
        kind: ``event``, ``extra_mass``, ``wind``, ``drag_plates``, ``truth`` or ``model_error``.
        description: what it does, for people.
        source, line: where it was written (line when known).
        blocking: True for timed events (``fly`` must refuse the mission); False for scenario
            items that describe the simulated world (ignored by a real flight: the real bar,
            weights and air are what they are) or the deliberate model error.
        t_s: the event's mission time (None for scenario items, which hold from the start).
    """

    kind: str
    description: str
    source: str | None
    line: int | None
    blocking: bool
    t_s: float | None = None

    def __str__(self) -> str:
        where = ""
        if self.source:
            where = f"{self.source}:{self.line}: " if self.line else f"{self.source}: "
        return f"{where}{self.kind}: {self.description} (simulation only)"


def simulation_only_items(mission: Mission) -> list[SimulationOnlyItem]:
    """Everything in ``mission`` that a real flight cannot do; ``fly`` rejects the blocking ones."""
    items: list[SimulationOnlyItem] = []
    sc = mission.scenario
    lines = dict(zip(map(id, mission.mission_events), mission.mission_event_lines))
    if sc is not None:
        lines.update(zip(map(id, sc.events), sc.event_lines))
    scenario_ids = {id(e) for e in sc.events} if sc is not None else set()
    for ev in mission.events:
        src = sc.source if id(ev) in scenario_ids and sc is not None else mission.source
        items.append(
            SimulationOnlyItem("event", f"{type(ev).yaml_type}: {ev.describe()}", src, lines.get(id(ev)), True, ev.t_s)
        )
    if sc is not None:
        for m in sc.extra_masses:
            items.append(
                SimulationOnlyItem(
                    "extra_mass",
                    f"{m.mass_kg * 1000:.0f} g at {m.offset_m:+.3f} m on the bar from the start",
                    sc.source,
                    None,
                    False,
                )
            )
        if sc.wind is not None:
            v = ", ".join(f"{c:g}" for c in sc.wind.velocity_m_s)
            items.append(
                SimulationOnlyItem(
                    "wind", f"wind ({v}) m/s, gusts {sc.wind.gust_std_m_s:g} m/s", sc.source, None, False
                )
            )
        if sc.drag_plates is not None:
            p = sc.drag_plates
            items.append(
                SimulationOnlyItem(
                    "drag_plates",
                    f"plates {p.area_m2:g} m^2, Cd {p.drag_coefficient:g}, {p.mass_kg * 1000:.0f} g on each vehicle",
                    sc.source,
                    None,
                    False,
                )
            )
        if sc.truth is not None:
            items.append(SimulationOnlyItem("truth", sc.truth.describe(), sc.source, None, False))
        if sc.model_error is not None:
            me = sc.model_error
            items.append(
                SimulationOnlyItem(
                    "model_error",
                    f"identified model scaled: a x {list(me.a_scale)}, b x {list(me.b_scale)}",
                    sc.source,
                    None,
                    False,
                )
            )
    return items


# ----------------------------------------------------------------------------------------------
# sampling


def _times(duration: float, dt: float, extra: tuple[float, ...] = ()) -> np.ndarray:
    n = max(int(math.ceil(duration / dt)), 1)
    base = np.linspace(0.0, duration, n + 1)
    eps = min(1e-6, duration * 1e-6)
    pts = [base]
    for t in extra:
        pts.append(np.array([max(t - eps, 0.0), t, min(t + eps, duration)]))
    return np.unique(np.concatenate(pts))


def _boundaries(trajectory: Trajectory) -> tuple[float, ...]:
    return tuple(getattr(trajectory, "start_times_s", ())) + (trajectory.duration_s,)


def max_acceleration(
    trajectory: Trajectory,
    *,
    start_s: float | None = None,
    end_s: float | None = None,
    horizontal: bool = False,
    dt_s: float = 0.01,
) -> float:
    """Largest desired payload acceleration norm [m/s^2] over ``[start_s, end_s]`` (default all).

    ``horizontal=True`` takes the xy part only (the paper's "1.6 m/s^2" for task 1 at T = 10 s
    is the horizontal figure; the 3-D norm there is about 1.7).
    """
    a = 0.0 if start_s is None else max(0.0, start_s)
    b = trajectory.duration_s if end_s is None else min(end_s, trajectory.duration_s)
    if b <= a:
        return 0.0
    times = np.unique(np.concatenate([np.arange(a, b, dt_s), [b]]))
    best = 0.0
    # in chunks: a long flight's samples as one list of tuples would cost ~130 bytes each (an
    # hour at 10 ms: ~50 MB at the end of the run)
    for k in range(0, len(times), _ACC_CHUNK):
        acc = np.array(_accelerations(trajectory, times[k : k + _ACC_CHUNK].tolist()), dtype=float).reshape(-1, 3)
        sq = acc[:, 0] * acc[:, 0] + acc[:, 1] * acc[:, 1]
        if not horizontal:
            sq += acc[:, 2] * acc[:, 2]
        best = max(best, float(np.sqrt(sq).max(initial=0.0)))
    return best


_ACC_CHUNK = 4096
"""Samples per chunk of :func:`max_acceleration` (memory flat in the mission's length)."""


def _accelerations(trajectory: Trajectory, times: list[float]) -> list[Any]:
    """The desired acceleration [m/s^2] at each of ``times`` [s]. A mission's segment sequence is
    evaluated on its paths alone (the same numbers as ``sample(t).acc_m_s2``, without the yaw and
    pitch profiles and the reference records: a tenth of the cost)."""
    if not isinstance(trajectory, SegmentSequence):
        return [trajectory.sample(t).acc_m_s2 for t in times]
    out: list[Any] = []
    segments, starts, duration = trajectory.segments, trajectory.start_times_s, trajectory.duration_s
    for t in times:
        t = min(max(t, 0.0), duration)
        i = trajectory.index_at(t)
        seg = segments[i]
        out.append(seg.path.eval(min(t - starts[i], seg.duration_s))[0][2])
    return out


def _bar_vectors(
    yaw: float, pitch: float, yr: float, pr: float, ya: float, pa: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ca, sa, cb, sb = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    u = np.array([cb * ca, cb * sa, sb])
    u_a = np.array([-cb * sa, cb * ca, 0.0])
    u_b = np.array([-sb * ca, -sb * sa, cb])
    u_aa = np.array([-cb * ca, -cb * sa, 0.0])
    u_ab = np.array([sb * sa, -sb * ca, 0.0])
    u_bb = -u
    du = u_a * yr + u_b * pr
    ddu = u_a * ya + u_b * pa + u_aa * yr * yr + 2.0 * u_ab * yr * pr + u_bb * pr * pr
    return u, du, ddu


def _tilt_deg(acc: np.ndarray) -> float:
    return math.degrees(math.atan2(math.hypot(acc[0], acc[1]), GRAVITY_M_S2 + acc[2]))


@dataclass(frozen=True)
class TrajectoryStats:
    """Worst values over a trajectory, each with its time [s]."""

    max_payload_acc_m_s2: tuple[float, float]
    max_payload_horizontal_acc_m_s2: tuple[float, float]
    max_vehicle_acc_m_s2: tuple[float, float]
    max_tilt_deg: tuple[float, float]
    max_payload_speed_m_s: tuple[float, float]
    max_vehicle_speed_m_s: tuple[float, float]
    max_yaw_rate_deg_s: tuple[float, float]
    max_abs_pitch_deg: tuple[float, float]
    min_bar_bottom_z_m: tuple[float, float]
    max_vehicle_z_m: tuple[float, float]
    min_xy_m: tuple[tuple[float, float], float]
    max_xy_m: tuple[tuple[float, float], float]


def trajectory_stats(
    trajectory: Trajectory, bar_length_m: float, cable_length_m: float, dt_s: float = 0.02
) -> TrajectoryStats:
    """Sample ``trajectory`` and collect the worst values the checks compare with limits."""
    half = 0.5 * bar_length_m
    lift = np.array([0.0, 0.0, cable_length_m])
    worst: dict[str, tuple[float, float]] = {}

    def upd(key: str, value: float, t: float, lower: bool = False) -> None:
        cur = worst.get(key)
        if cur is None or (value < cur[0] if lower else value > cur[0]):
            worst[key] = (value, t)

    min_xy = [math.inf, math.inf, 0.0]
    max_xy = [-math.inf, -math.inf, 0.0]
    for t in _times(trajectory.duration_s, dt_s, _boundaries(trajectory)):
        t = float(t)
        r: PayloadReference = trajectory.sample(t)
        u, du, ddu = _bar_vectors(
            r.yaw_rad, r.pitch_rad, r.yaw_rate_rad_s, r.pitch_rate_rad_s, r.yaw_acc_rad_s2, r.pitch_acc_rad_s2
        )
        acc = r.acc_m_s2
        upd("pacc", float(np.linalg.norm(acc)), t)
        upd("pacc_h", math.hypot(acc[0], acc[1]), t)
        upd("pspeed", float(np.linalg.norm(r.vel_m_s)), t)
        upd("tilt", _tilt_deg(acc), t)
        upd("yaw_rate", abs(math.degrees(r.yaw_rate_rad_s)), t)
        upd("pitch", abs(math.degrees(r.pitch_rad)), t)
        upd("bottom", float(r.pos_m[2] - half * abs(math.sin(r.pitch_rad))), t, lower=True)
        for sign in (-1.0, 1.0):
            pos = r.pos_m + sign * half * u + lift
            vel = r.vel_m_s + sign * half * du
            va = acc + sign * half * ddu
            upd("vacc", float(np.linalg.norm(va)), t)
            upd("vspeed", float(np.linalg.norm(vel)), t)
            upd("tilt", _tilt_deg(va), t)
            upd("vz", float(pos[2]), t)
            for k in (0, 1):
                if pos[k] < min_xy[k]:
                    min_xy[k] = float(pos[k])
                    min_xy[2] = t
                if pos[k] > max_xy[k]:
                    max_xy[k] = float(pos[k])
                    max_xy[2] = t
    return TrajectoryStats(
        max_payload_acc_m_s2=worst["pacc"],
        max_payload_horizontal_acc_m_s2=worst["pacc_h"],
        max_vehicle_acc_m_s2=worst["vacc"],
        max_tilt_deg=worst["tilt"],
        max_payload_speed_m_s=worst["pspeed"],
        max_vehicle_speed_m_s=worst["vspeed"],
        max_yaw_rate_deg_s=worst["yaw_rate"],
        max_abs_pitch_deg=worst["pitch"],
        min_bar_bottom_z_m=worst["bottom"],
        max_vehicle_z_m=worst["vz"],
        min_xy_m=((min_xy[0], min_xy[1]), min_xy[2]),
        max_xy_m=((max_xy[0], max_xy[1]), max_xy[2]),
    )


# ----------------------------------------------------------------------------------------------
# the checks


def check_mission(mission: Mission, limits: MissionLimits, *, real_flight: bool = False) -> list[Finding]:
    """Check ``mission`` against ``limits``; errors first, then warnings, each by time.

    With ``real_flight=True`` timed simulation events are errors and scenario items warnings.
    """
    lim = limits
    bar = lim.bar_length_m  # the flight's geometry: the mission's overrides are already in the limits
    cable = lim.cable_length_m
    traj = mission.trajectory
    st = trajectory_stats(traj, bar, cable, lim.sample_dt_s)
    out: list[Finding] = []

    def err(kind: str, t: float | None, msg: str) -> None:
        out.append(Finding("error", t, msg, kind))

    def warn(kind: str, t: float | None, msg: str) -> None:
        out.append(Finding("warning", t, msg, kind))

    pa, t_pa = st.max_payload_acc_m_s2
    va, t_va = st.max_vehicle_acc_m_s2
    if max(pa, va) > lim.max_acc_m_s2:
        who, v, t = ("payload", pa, t_pa) if pa >= va else ("a vehicle", va, t_va)
        err("acceleration", t, f"{who} acceleration {v:.2f} m/s^2 exceeds the limit {lim.max_acc_m_s2:g} m/s^2")
    tilt, t_tilt = st.max_tilt_deg
    if tilt > lim.max_tilt_deg:
        err(
            "tilt", t_tilt, f"the accelerations need a tilt of {tilt:.1f} deg, above the limit {lim.max_tilt_deg:g} deg"
        )
    elif tilt > lim.tilt_warning_fraction * lim.max_tilt_deg:
        warn(
            "tilt",
            t_tilt,
            f"the accelerations need a tilt of {tilt:.1f} deg: little margin left for feedback "
            f"(limit {lim.max_tilt_deg:g} deg)",
        )
    ps, t_ps = st.max_payload_speed_m_s
    vs, t_vs = st.max_vehicle_speed_m_s
    if max(ps, vs) > lim.max_speed_m_s:
        who, v, t = ("payload", ps, t_ps) if ps >= vs else ("a vehicle", vs, t_vs)
        err("speed", t, f"{who} speed {v:.2f} m/s exceeds the limit {lim.max_speed_m_s:g} m/s")
    yr, t_yr = st.max_yaw_rate_deg_s
    if yr > lim.max_yaw_rate_deg_s:
        err("yaw_rate", t_yr, f"bar yaw rate {yr:.1f} deg/s exceeds the limit {lim.max_yaw_rate_deg_s:g} deg/s")
    elif yr > lim.yaw_rate_warning_deg_s:
        warn(
            "yaw_rate",
            t_yr,
            f"bar yaw rate {yr:.1f} deg/s: above {lim.yaw_rate_warning_deg_s:g} deg/s the bar's yaw lags the turn "
            f"by degrees (simulated spin in place: 1 deg RMS at 60 deg/s, 3.4 at 90, 10 at the peak)",
        )
    pitch, t_p = st.max_abs_pitch_deg
    if pitch >= lim.max_pitch_deg:
        err("pitch", t_p, f"bar pitch {pitch:.1f} deg reaches the limit {lim.max_pitch_deg:g} deg")
    bottom, t_b = st.min_bar_bottom_z_m
    if bottom - lim.floor_z_m < lim.min_clearance_m:
        where = "below the floor" if bottom < lim.floor_z_m else "too close to the floor"
        err(
            "floor",
            t_b,
            f"the bar's lowest point is at z={bottom:.2f} m, {where} (needs {lim.min_clearance_m:g} m of clearance)",
        )
    vz, t_vz = st.max_vehicle_z_m
    if vz > lim.ceiling_z_m - lim.wall_margin_m:
        err(
            "ceiling",
            t_vz,
            f"a vehicle reaches z={vz:.2f} m (payload + cable {cable:g} m + bar tilt); the ceiling is at "
            f"{lim.ceiling_z_m:g} m with a {lim.wall_margin_m:g} m margin",
        )
    (xmin, ymin), t_min = st.min_xy_m
    (xmax, ymax), t_max = st.max_xy_m
    m = lim.wall_margin_m
    room_bad = []
    if xmin < lim.room_x_m[0] + m or xmax > lim.room_x_m[1] - m:
        room_bad.append(f"x from {xmin:.2f} to {xmax:.2f} m (room {lim.room_x_m[0]:g} to {lim.room_x_m[1]:g} m)")
    if ymin < lim.room_y_m[0] + m or ymax > lim.room_y_m[1] - m:
        room_bad.append(f"y from {ymin:.2f} to {ymax:.2f} m (room {lim.room_y_m[0]:g} to {lim.room_y_m[1]:g} m)")
    if room_bad:
        t_room = t_min if (xmin < lim.room_x_m[0] + m or ymin < lim.room_y_m[0] + m) else t_max
        err("room", t_room, "vehicles leave the room (with a " + f"{m:g} m margin): " + "; ".join(room_bad))

    _check_joins(traj, lim, warn)
    _check_events(mission, bar, err)
    for item in simulation_only_items(mission):
        if real_flight:
            if item.blocking:
                err("simulation_only", item.t_s, f"{item}: cannot fly a mission with simulation events")
            else:
                warn("simulation_only", None, f"{item}: ignored in a real flight")
    if not real_flight:
        for ev in mission.events:
            if is_link_fault(ev):
                warn(
                    "link_fault",
                    ev.t_s,
                    f"{type(ev).yaml_type}: acts on the MAVLink links only: inject it with 'groundstation sitl'"
                    " and fly with 'groundstation fly'; 'groundstation sim' has no links and refuses it",
                )
    out.sort(key=lambda f: (f.severity != "error", f.t_s if f.t_s is not None else -1.0))
    return out


def _check_joins(traj: Trajectory, lim: MissionLimits, warn: Callable[[str, float | None, str], None]) -> None:
    starts = tuple(getattr(traj, "start_times_s", (0.0,)))
    segments = getattr(traj, "segments", None)
    first = traj.sample(0.0)
    last = traj.sample(traj.duration_s)
    pairs: list[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, str]] = [
        (
            0.0,
            np.zeros(3),
            first.vel_m_s,
            np.zeros(3),
            first.acc_m_s2,
            "at the start (the flight plan holds still before)",
        ),
    ]
    if segments is not None:
        for i in range(1, len(segments)):
            a = segments[i - 1].sample(segments[i - 1].duration_s)
            b = segments[i].sample(0.0)
            pairs.append(
                (
                    starts[i],
                    a.vel_m_s,
                    b.vel_m_s,
                    a.acc_m_s2,
                    b.acc_m_s2,
                    f"between {segments[i - 1].label} and {segments[i].label}",
                )
            )
    pairs.append(
        (
            traj.duration_s,
            last.vel_m_s,
            np.zeros(3),
            last.acc_m_s2,
            np.zeros(3),
            "at the end (the flight plan holds still after)",
        )
    )
    for t, v0, v1, a0, a1, where in pairs:
        dv = float(np.linalg.norm(v1 - v0))
        da = float(np.linalg.norm(a1 - a0))
        if dv > lim.max_velocity_jump_m_s:
            warn(
                "velocity_jump",
                t,
                f"desired velocity jumps by {dv:.2f} m/s {where}; a ramp or transition avoids the kick",
            )
        elif da > lim.max_acceleration_jump_m_s2:
            warn("acceleration_jump", t, f"desired acceleration jumps by {da:.2f} m/s^2 {where}")


def _check_events(mission: Mission, bar_length_m: float, err: Callable[[str, float | None, str], None]) -> None:
    half = 0.5 * bar_length_m
    masses: list[tuple[float, float | None]] = [
        (ev.offset_m, ev.t_s) for ev in mission.events if isinstance(ev, AddMass)
    ]
    if mission.scenario is not None:
        masses += [(m.offset_m, None) for m in mission.scenario.extra_masses]
    for offset, t in masses:
        if abs(offset) > half + 1e-9:
            err("event", t, f"a mass at {offset:+.3f} m is off the bar (half length {half:g} m)")


def refuse_link_faults(mission: Mission) -> None:
    """``groundstation sim`` has no MAVLink links: refuse a mission with link faults (packet loss,
    latency, silence) with one line naming the file and line of the first.

    Raises:
        InputError: ``file:line: events[i]: <type> acts on the MAVLink links only ...``.
    """
    sc = mission.scenario
    lines = dict(zip(map(id, mission.mission_events), mission.mission_event_lines))
    sources = dict.fromkeys(map(id, mission.mission_events), mission.source)
    if sc is not None:
        lines.update(zip(map(id, sc.events), sc.event_lines))
        sources.update(dict.fromkeys(map(id, sc.events), sc.source or mission.source))
    for ev in mission.events:
        if is_link_fault(ev):
            raise InputError(
                f"{type(ev).yaml_type}: acts on the MAVLink links only, which 'groundstation sim' does not have;"
                " fly it against 'groundstation sitl' with 'groundstation fly --simulator-events'",
                sources.get(id(ev), mission.source),
                lines.get(id(ev)),
            )
