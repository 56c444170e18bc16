"""Seeded random feasible missions and scenarios (the generalization benchmark, issue 7 item 6).

:func:`generate_case` turns a seed and a vehicle-pair config into a :class:`GeneratedCase`: a
mission file's text (every generated mission is a valid file: it is loaded with the loader), the
loaded :class:`~groundstation.mission.Mission`, the pair config with the measurement variations of
this case (motion-capture latency and noise, made with :func:`dataclasses.replace`, never by
editing a file), and the features the case has (for the benchmark's report). The same seed and
config give the same case, always.

What is drawn, over the whole mission language (docs/missions.md):

* segments: ``hold``, ``goto``, ``waypoints`` (stopping or passing through), ``lissajous``,
  ``lemniscate``, ``lemniscate28`` and ``circle`` (ramped in and out, or starting/stopping at full
  speed), joined by the loader's ``transition_s`` moves; yaw ``constant``, ``ramp`` (up to full
  turns while moving), ``tangent`` and ``radial``; pitch ``constant`` and ``ramp``;
* payload: cables 0.5-1.3 m, bar 0.8-2 m (at least two vehicle collision radii plus 0.3 m), a
  payload-to-vehicles mass ratio of 0.1-0.6 split between the bar (known to the controller, the
  mission's ``payload.bar_mass_kg``) and unknown masses, centred or off-centre, on the bar from
  the start (``scenario.extra_masses``) or added in flight (``add_mass`` events); each vehicle's
  static share must leave 10 % of its simulated thrust at the tilt limit;
* environment: wind with gusts from the start and/or set in flight;
* model error: the ground station's identified A and B scaled by 0.6-1.4 (``model_error``);
* measurement: mocap latency 5-40 ms, position noise 0.2-3 mm, attitude noise 1-10 mrad.

Everything is scaled to the pair config: the room (walls, ceiling, margin), the motion limits
(acceleration, speed, bar yaw rate) and the vehicles' tilt limit, so that the X500 pair in its
10 m hall flies larger and faster curves than the Bebop pair in its 6 m room. Curve periods are
chosen from a probe of the curve's shape at unit phase rate (peak payload and vehicle
acceleration, speed and yaw rate scale with the rate and its square). Every candidate is
resolved with :func:`groundstation.setup.resolve_setup` and checked with
:func:`groundstation.mission.check_mission` against the setup's limits; one with errors (or that
the loader refuses) is rejected and a new one drawn from the same random stream.

The periodic curves and the small draws are in :mod:`groundstation.mission.generate_curves`. Pure:
no files, no clock; the only outputs are the returned objects. The benchmark that flies the cases
is ``bench/generalize.py`` (docs/generalization.md).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from groundstation.config import PairConfig
from groundstation.core.params import ControllerParams
from groundstation.core.types import GRAVITY_M_S2
from groundstation.errors import InputError
from groundstation.mission.checks import check_mission, trajectory_stats
from groundstation.mission.generate_curves import (
    YAW_MODES,
    Draws,
    Envelope,
    load_doc,
    mission_from_text,
    round_to,
    round_vec,
    wrap_deg,
)
from groundstation.mission.loader import Mission
from groundstation.mission.trajectories import Pose
from groundstation.mission.trajectories.polynomials import rest_to_rest_duration
from groundstation.setup import FlightSetup, resolve_setup

__all__ = [
    "CURVES",
    "PITCH_MODES",
    "SEGMENT_KINDS",
    "YAW_MODES",
    "GeneratedCase",
    "GenerationError",
    "GeneratorRanges",
    "generate_case",
    "mission_from_text",
]

SEGMENT_KINDS = ("hold", "goto", "waypoints", "lissajous", "lemniscate", "lemniscate28", "circle")
CURVES = ("lissajous", "lemniscate", "lemniscate28", "circle")
PITCH_MODES = ("constant", "ramp")
_TWO_PI = 2.0 * math.pi
_PAD_M = 0.1
"""Extra distance of the payload box from the room's limits (beyond the wall margin) [m]."""


class GenerationError(RuntimeError):
    """No feasible candidate within the allowed number of attempts (the limits leave no room)."""


@dataclass(frozen=True)
class GeneratorRanges:
    """What the generator draws from (SI units unless the name says otherwise).

    Attributes:
        cable_length_m, bar_length_m: uniform ranges [m] (the bar's lower end is raised to two
            vehicle collision radii plus 0.3 m, the upper end lowered to what the room allows).
        mass_ratio: payload (bar plus every added mass) over both vehicles' mass.
        model_error: largest relative error of the identified A and B (0.4: scaled 0.6-1.4).
        wind_m_s, gust_std_m_s: mean wind speed and gust standard deviation ranges [m/s].
        mocap_latency_s, mocap_pos_noise_m, mocap_att_noise_rad: measurement ranges (the noises
            log-uniform).
        max_pitch_deg: largest |bar pitch| a mission uses [deg].
        duration_s: range of the mission's target duration [s].
        middle_segments: how many segments between the first hold and the final goto/hold (at
            least the first, at most the second: added until the target duration is reached).
        max_attempts: candidates drawn before giving up.
    """

    cable_length_m: tuple[float, float] = (0.5, 1.3)
    bar_length_m: tuple[float, float] = (0.8, 2.0)
    mass_ratio: tuple[float, float] = (0.1, 0.6)
    model_error: float = 0.4
    wind_m_s: tuple[float, float] = (0.2, 1.5)
    gust_std_m_s: tuple[float, float] = (0.05, 0.5)
    mocap_latency_s: tuple[float, float] = (0.005, 0.04)
    mocap_pos_noise_m: tuple[float, float] = (0.0002, 0.003)
    mocap_att_noise_rad: tuple[float, float] = (0.001, 0.01)
    max_pitch_deg: float = 25.0
    duration_s: tuple[float, float] = (30.0, 50.0)
    middle_segments: tuple[int, int] = (1, 4)
    max_attempts: int = 200


@dataclass(frozen=True)
class GeneratedCase:
    """One generated case: a mission (its file text and the loaded object) and a pair config.

    Attributes:
        seed: the seed it was drawn from.
        yaml_text: the mission file (valid: ``mission`` is this text loaded).
        mission: the loaded mission (with its scenario and events).
        pair: the vehicle-pair config with this case's measurement variations.
        features: feature name -> value (0/1 for present/absent, else a number): what the
            benchmark relates the errors to.
        attempts: candidates drawn (1: the first was feasible).
        rejections: why each rejected candidate was rejected (finding kinds, or ``load``/``thrust``).
        warnings: the accepted mission's check warnings.
    """

    seed: int
    yaml_text: str
    mission: Mission
    pair: PairConfig
    features: Mapping[str, float] = field(repr=False)
    attempts: int = 1
    rejections: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()


def generate_case(
    seed: int,
    pair: PairConfig,
    *,
    ranges: GeneratorRanges | None = None,
    controller: ControllerParams | None = None,
) -> GeneratedCase:
    """Draw feasible candidates from ``seed`` until one passes the checks (module docstring).

    ``controller``: the preset the setup is resolved with for the checks (the limits do not depend
    on it; default an unbounded one, which accepts any model error).

    Raises:
        GenerationError: no candidate was feasible within ``ranges.max_attempts``.
    """
    rg = ranges or GeneratorRanges()
    ctrl = controller or ControllerParams(name="checks")
    base = resolve_setup(pair, ctrl, None)
    rng = np.random.default_rng(seed)
    rejections: list[str] = []
    for attempt in range(1, rg.max_attempts + 1):
        ctx = _Context(rng, rg, pair, base)
        try:
            doc, varied = ctx.candidate(seed)
            text = _yaml_text(doc, seed, pair.name)
            mission = mission_from_text(text, f"generated/{doc['name']}.yaml")
            setup = resolve_setup(varied, ctrl, mission)
        except (InputError, ValueError, _Infeasible) as exc:
            rejections.append(exc.kind if isinstance(exc, _Infeasible) else "load")
            continue
        findings = check_mission(mission, setup.limits)
        errors = [f for f in findings if f.severity == "error"]
        if errors:
            rejections.append("+".join(sorted({f.kind for f in errors})))
            continue
        features = ctx.features | _trajectory_features(mission, setup)
        features["attempts"] = float(attempt)
        return GeneratedCase(
            seed,
            text,
            mission,
            varied,
            features,
            attempt,
            tuple(rejections),
            tuple(f.message for f in findings if f.severity == "warning"),
        )
    raise GenerationError(
        f"seed {seed}, {pair.name}: no feasible mission in {rg.max_attempts} attempts "
        f"(rejections: {', '.join(sorted(set(rejections)))})"
    )


# ----------------------------------------------------------------------------------------------
# drawing one candidate


class _Infeasible(Exception):
    def __init__(self, kind: str) -> None:
        super().__init__(kind)
        self.kind = kind


class _Context(Draws):
    """The draws of one candidate: its payload, segments, world and measurements."""

    def __init__(self, rng: np.random.Generator, rg: GeneratorRanges, pair: PairConfig, base: FlightSetup) -> None:
        super().__init__(rng)
        self.rg, self.pair, self.base = rg, pair, base
        self.segments: list[dict[str, Any]] = []
        for name in (
            *(f"seg_{k}" for k in SEGMENT_KINDS),
            *(f"yaw_{m}" for m in YAW_MODES),
            *(f"pitch_{m}" for m in PITCH_MODES),
        ):
            self.features[name] = 0.0
        for name in ("pass_through", "full_turn", "curve_ramped", "curve_abrupt", "transition"):
            self.features[name] = 0.0

    # --- the candidate -----------------------------------------------------------------------
    def candidate(self, seed: int) -> tuple[dict[str, Any], PairConfig]:
        payload, masses = self._payload()
        env = self._envelope(payload["bar_length_m"], payload["cable_length_m"])
        self.segments = [self._first_hold(env)]
        end, duration = self._end(env)
        target = self.u(*self.rg.duration_s)
        lo, hi = self.rg.middle_segments
        for count in range(hi):
            remaining = target - duration - 6.0  # leave room for the final goto and hold
            if remaining < 4.0 and count >= lo:
                break
            remaining = max(remaining, 4.0)
            kind = self.pick(SEGMENT_KINDS, (1.0, 0.8, 1.0, 1.0, 1.0, 1.0, 1.0))
            kind, seg = self._segment(kind, env, end, min(remaining, 0.5 * target))  # room for more than a curve
            self.segments.append(seg)
            self.mark(f"seg_{kind}")
            end, duration = self._end(env, end, duration)
        self.segments.append(self._goto(env, end, final=True))
        end, duration = self._end(env, end, duration)
        self.segments.append({"type": "hold", "name": "final hold", "duration_s": round_to(self.u(1.5, 3.0), 2)})
        duration += self.segments[-1]["duration_s"]
        scenario, events = self._world(masses, duration)
        doc: dict[str, Any] = {
            "name": f"gen-{seed}",
            "description": "Generated by groundstation.mission.generate (bench/generalize.py).",
            "payload": payload,
            "segments": self.segments,
        }
        if scenario:
            doc["scenario"] = scenario
        if events:
            doc["events"] = events
        return doc, self._measurement()

    def _end(self, env: Envelope, start: Pose | None = None, duration: float = 0.0) -> tuple[Pose, float]:
        """End pose and mission duration [s] after the last segment (from ``start``, the end of the
        segments before it, at ``duration``; None: load them all)."""
        doc = self._partial(env, self.segments if start is None else self.segments[-1:], start)
        traj = load_doc(doc).trajectory
        return Pose.of(traj.sample(traj.duration_s)), duration + traj.duration_s

    # --- payload and masses ------------------------------------------------------------------
    def _payload(self) -> tuple[dict[str, float], list[tuple[float, float, bool]]]:
        rg = self.rg
        radius = max(v.collision_radius_m for v in self.base.truth.world.vehicles)
        lim = self.base.limits
        span = min(lim.room_x_m[1] - lim.room_x_m[0], lim.room_y_m[1] - lim.room_y_m[0]) - 2 * lim.wall_margin_m
        bar_lo = max(rg.bar_length_m[0], 2.0 * radius + 0.3)
        bar_hi = min(rg.bar_length_m[1], 0.5 * span)
        head = lim.ceiling_z_m - lim.wall_margin_m - lim.floor_z_m - lim.min_clearance_m - 0.6
        cable_hi = min(rg.cable_length_m[1], head)
        if bar_hi < bar_lo or cable_hi < rg.cable_length_m[0]:
            raise GenerationError(f"{self.pair.name}: the room leaves no bar or cable length in the generator's ranges")
        bar = round_to(self.u(bar_lo, bar_hi), 2)
        cable = round_to(self.u(rg.cable_length_m[0], cable_hi), 2)
        m_veh = sum(v.model.mass_kg for v in self.pair.vehicles)
        ratio = self.u(*rg.mass_ratio)
        total = ratio * m_veh
        n_start = int(self.rng.integers(1, 3)) if self.chance(0.45) else 0
        n_flight = int(self.rng.integers(1, 3)) if self.chance(0.35) else 0
        share = self.u(0.25, 0.7) if n_start + n_flight else 1.0
        bar_mass = max(round_to(total * share, 3), 0.02)
        split = self.rng.dirichlet(np.ones(n_start + n_flight)) if n_start + n_flight else np.zeros(0)
        masses: list[tuple[float, float, bool]] = []  # (offset, mass, in flight)
        for k, frac in enumerate(split):
            offset = 0.0 if self.chance(0.35) else self.u(-0.45, 0.45) * bar
            masses.append((round_to(offset), max(round_to((total - bar_mass) * float(frac)), 0.005), k >= n_start))
        self._thrust_margin(bar_mass, masses, bar)
        moment = sum(m * o for o, m, _ in masses)
        payload_mass = bar_mass + sum(m for _, m, _ in masses)
        f = self.features
        f.update(
            bar_length_m=bar,
            cable_length_m=cable,
            mass_ratio=payload_mass / m_veh,
            bar_mass_kg=bar_mass,
            start_masses=float(n_start > 0),
            flight_masses=float(n_flight > 0),
            off_centre=float(any(abs(o) > 0.05 * bar for o, _, _ in masses)),
            imbalance=abs(moment) / (payload_mass * 0.5 * bar),
        )
        return {"bar_length_m": bar, "cable_length_m": cable, "bar_mass_kg": bar_mass}, masses

    def _thrust_margin(self, bar_mass: float, masses: list[tuple[float, float, bool]], bar: float) -> None:
        """Each vehicle's static share (bar, every mass) must leave 10 % of its thrust at the tilt limit."""
        for i, (truth, cfg) in enumerate(zip(self.base.truth.world.vehicles, self.pair.vehicles)):
            sign = 1.0 if i == 0 else -1.0  # offsets are + towards vehicle 0
            load = 0.5 * bar_mass + sum(m * (0.5 + sign * o / bar) for o, m, _ in masses)
            need = (cfg.model.mass_kg + load) * GRAVITY_M_S2 / math.cos(math.radians(cfg.model.max_tilt_deg))
            if need > 0.9 * truth.max_thrust_n * truth.thrust_scale:
                raise _Infeasible("thrust")

    # --- the space and the budget ------------------------------------------------------------
    def _envelope(self, bar: float, cable: float) -> Envelope:
        lim = self.base.limits
        half = 0.5 * bar
        pitch_max = self.u(8.0, self.rg.max_pitch_deg) if self.chance(0.5) else 0.0
        rise = half * math.sin(math.radians(pitch_max))
        side = lim.wall_margin_m + half + _PAD_M
        lo = np.array(
            [lim.room_x_m[0] + side, lim.room_y_m[0] + side, lim.floor_z_m + lim.min_clearance_m + rise + 0.1]
        )
        hi = np.array(
            [lim.room_x_m[1] - side, lim.room_y_m[1] - side, lim.ceiling_z_m - lim.wall_margin_m - cable - rise - 0.1]
        )
        if np.any(hi - lo < np.array([0.4, 0.4, 0.1])):
            raise _Infeasible("room")
        tilt = min(v.model.max_tilt_deg for v in self.pair.vehicles)
        budget = min(lim.max_acc_m_s2, GRAVITY_M_S2 * math.tan(math.radians(tilt)))
        aggressiveness = self.u(0.2, 1.0)
        self.features.update(aggressiveness=aggressiveness, pitch_budget_deg=pitch_max)
        return Envelope(
            lo,
            hi,
            acc=0.8 * aggressiveness * budget,
            speed=0.75 * lim.max_speed_m_s,
            yaw_rate=0.7 * math.radians(lim.max_yaw_rate_deg_s),
            pitch_max_deg=pitch_max,
            bar_m=bar,
            cable_m=cable,
        )

    # --- segments ----------------------------------------------------------------------------
    def _first_hold(self, env: Envelope) -> dict[str, Any]:
        return {
            "type": "hold",
            "name": "start",
            "duration_s": round_to(self.u(2.0, 4.0), 2),
            "position_m": self._point(env),
            "yaw": {"mode": "constant", "value_deg": round_to(self.u(-180.0, 180.0), 1)},
        }

    def _segment(self, kind: str, env: Envelope, end: Pose, remaining: float) -> tuple[str, dict[str, Any]]:
        """A segment of ``kind`` (a curve that does not fit the time left becomes a goto)."""
        if kind == "hold":
            return kind, self._hold(env, end)
        if kind == "goto":
            return kind, self._goto(env, end)
        if kind == "waypoints":
            return kind, self._waypoints(env, end)
        seg = self.curve(kind, env, end, remaining)
        return (kind, seg) if seg is not None else ("goto", self._goto(env, end))

    def _hold(self, env: Envelope, end: Pose) -> dict[str, Any]:
        seg: dict[str, Any] = {"type": "hold", "duration_s": round_to(self.u(1.0, 4.0), 2)}
        need = 0.0
        if self.chance(0.2):  # hold elsewhere: the loader inserts the move
            target = self._point(env)
            dist = math.dist(target, end.position_m)
            seg["position_m"] = target
            seg["transition_s"] = round_to(
                max(1.5, rest_to_rest_duration(dist, 0.6 * env.speed, 0.5 * env.acc)) + 0.05, 2
            )
            self.mark("transition")
        if self.chance(0.45):
            by = self.u(30.0, 180.0) * (1 if self.chance(0.5) else -1)
            seg["yaw"] = {"mode": "ramp", "by_deg": round_to(by, 1)}
            need = max(need, self._turn_time(math.radians(by), env))
            self.mark("yaw_ramp")
        if env.pitch_max_deg > 0 and self.chance(0.5):
            to = self._pitch(env)
            seg["pitch"] = {"mode": "ramp", "to_deg": to}
            need = max(need, self._turn_time(math.radians(to) - end.pitch_rad, env))
            self.mark("pitch_ramp")
        seg["duration_s"] = round_to(max(seg["duration_s"], need + 0.1), 2)
        return seg

    def _goto(self, env: Envelope, end: Pose, *, final: bool = False) -> dict[str, Any]:
        target = self._point(env)
        dist = math.dist(target, end.position_m)
        vmax = self.u(0.4, 1.0) * env.speed
        amax = self.u(0.5, 1.0) * env.acc
        seg: dict[str, Any] = {"type": "goto", "position_m": target}
        if final:
            seg["name"] = "level and home"
            seg["pitch_deg"] = 0.0
        elif self.chance(0.4):  # a turn (up to two) while moving
            by = self.u(240.0, 420.0) * (1 if self.chance(0.5) else -1)
            seg["yaw"] = {"mode": "ramp", "by_deg": round_to(by, 1)}
            t = max(rest_to_rest_duration(dist, vmax, amax), self._turn_time(math.radians(by), env))
            seg["duration_s"] = round_to(t + 0.1, 2)
            self.mark("yaw_ramp")
            if abs(by) >= 300.0:
                self.mark("full_turn")
        elif self.chance(0.3):  # radial about a point off the line, continuing the present yaw
            centre = round_vec(self.rng.uniform(env.lo[:2] - 1.0, env.hi[:2] + 1.0))
            x, y = end.position_m[0] - centre[0], end.position_m[1] - centre[1]
            if math.hypot(x, y) > 0.3:
                offset = wrap_deg(math.degrees(end.yaw_rad - math.atan2(y, x)))  # unrounded: starts exactly there
                seg["yaw"] = {"mode": "radial", "offset_deg": offset, "centre_m": centre}
                self.mark("yaw_radial")
        elif self.chance(0.5):
            seg["yaw_deg"] = round_to(wrap_deg(math.degrees(end.yaw_rad) + self.u(-150.0, 150.0)), 1)
        if not final and env.pitch_max_deg > 0 and self.chance(0.5):
            seg["pitch_deg"] = self._pitch(env)
            self.mark("pitch_ramp")
        if "duration_s" not in seg:
            seg["max_speed_m_s"] = round_to(vmax)
            seg["max_acc_m_s2"] = round_to(amax)
            seg["max_angular_rate_deg_s"] = round_to(math.degrees(self.u(0.4, 0.7) * env.yaw_rate), 1)
        return seg

    def _waypoints(self, env: Envelope, end: Pose) -> dict[str, Any]:
        passing = self.chance(0.5)
        points = []
        yaw = math.degrees(end.yaw_rad)
        for _ in range(int(self.rng.integers(2, 4))):
            p: dict[str, Any] = {"position_m": self._point(env)}
            if self.chance(0.5):  # a turn of up to 120 deg on the leg
                yaw += self.u(-120.0, 120.0)
                p["yaw_deg"] = round_to(wrap_deg(yaw), 1)
            if env.pitch_max_deg > 0 and self.chance(0.3):
                p["pitch_deg"] = self._pitch(env)
                self.mark("pitch_ramp")
            points.append(p)
        slow = 0.6 if passing else 1.0  # passing through the points is faster than rest-to-rest legs
        if passing:
            self.mark("pass_through")
        return {
            "type": "waypoints",
            "pass_through": passing,
            "max_speed_m_s": round_to(slow * self.u(0.4, 1.0) * env.speed),
            "max_acc_m_s2": round_to(slow * self.u(0.5, 1.0) * env.acc),
            "max_angular_rate_deg_s": round_to(math.degrees(slow * self.u(0.4, 0.7) * env.yaw_rate), 1),
            "points": points,
        }

    # --- the simulated world and the measurements --------------------------------------------
    def _world(
        self, masses: list[tuple[float, float, bool]], duration: float
    ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        scenario: dict[str, Any] = {}
        events: list[dict[str, Any]] = []
        start = [{"offset_m": o, "mass_kg": m} for o, m, flight in masses if not flight]
        if start:
            scenario["extra_masses"] = start
        for o, m, flight in masses:
            if flight:
                events.append(
                    {"type": "add_mass", "t_s": round_to(self.u(0.2, 0.8) * duration, 2), "offset_m": o, "mass_kg": m}
                )
        wind, gust = 0.0, 0.0
        if self.chance(0.4):
            v, g = self._wind()
            scenario["wind"] = {"velocity_m_s": v, "gust_std_m_s": g}
            wind, gust = math.hypot(v[0], v[1]), g
        if self.chance(0.25):
            v, g = self._wind()
            events.append(
                {
                    "type": "set_wind",
                    "t_s": round_to(self.u(0.2, 0.7) * duration, 2),
                    "velocity_m_s": v,
                    "gust_std_m_s": g,
                }
            )
            wind, gust = max(wind, math.hypot(v[0], v[1])), max(gust, g)
        error = 0.0
        if self.chance(0.6):
            e = self.rg.model_error
            scales = []
            for _ in range(2):  # a_scale, b_scale: a common factor, a little spread per axis
                c = self.u(1.0 - e, 1.0 + e)
                scales.append([round_to(min(max(c * self.u(0.92, 1.08), 1.0 - e), 1.0 + e)) for _ in range(3)])
            scenario["model_error"] = {"a_scale": scales[0], "b_scale": scales[1]}
            error = max(abs(s - 1.0) for row in scales for s in row)
        self.features.update(
            wind=float(wind > 0), wind_m_s=wind, gust_std_m_s=gust, model_error=error, model_error_any=float(error > 0)
        )
        events.sort(key=lambda ev: ev["t_s"])
        return scenario, events

    def _wind(self) -> tuple[list[float], float]:
        speed = self.u(*self.rg.wind_m_s)
        heading = self.u(0.0, _TWO_PI)
        gust = self.u(*self.rg.gust_std_m_s) if self.chance(0.7) else 0.0
        return [round_to(speed * math.cos(heading)), round_to(speed * math.sin(heading)), 0.0], round_to(gust)

    def _measurement(self) -> PairConfig:
        rg, sim = self.rg, self.pair.simulation
        mocap = sim.mocap
        if self.chance(0.5):
            mocap = dataclasses.replace(mocap, latency_s=round_to(self.u(*rg.mocap_latency_s), 4))
        if self.chance(0.5):
            mocap = dataclasses.replace(
                mocap,
                pos_noise_m=round_to(self.log_u(*rg.mocap_pos_noise_m), 5),
                att_noise_rad=round_to(self.log_u(*rg.mocap_att_noise_rad), 5),
            )
        self.features.update(
            mocap_latency_s=mocap.latency_s,
            mocap_pos_noise_m=mocap.pos_noise_m,
            mocap_att_noise_rad=mocap.att_noise_rad,
        )
        return dataclasses.replace(self.pair, simulation=dataclasses.replace(sim, mocap=mocap))


# ----------------------------------------------------------------------------------------------
# helpers


def _trajectory_features(mission: Mission, setup: FlightSetup) -> dict[str, float]:
    lim = setup.limits
    st = trajectory_stats(mission.trajectory, lim.bar_length_m, lim.cable_length_m, 0.05)  # coarse: for reports
    return {
        "duration_s": mission.duration_s,
        "peak_payload_acc_m_s2": st.max_payload_acc_m_s2[0],
        "peak_vehicle_acc_m_s2": st.max_vehicle_acc_m_s2[0],
        "tilt_fraction": st.max_tilt_deg[0] / lim.max_tilt_deg,
        "peak_speed_m_s": st.max_payload_speed_m_s[0],
        "peak_yaw_rate_deg_s": st.max_yaw_rate_deg_s[0],
        "max_pitch_deg": st.max_abs_pitch_deg[0],
    }


def _yaml_text(doc: dict[str, Any], seed: int, pair_name: str) -> str:
    head = (
        f"# Generated mission, seed {seed}, scaled to {pair_name!r} (groundstation.mission.generate).\n"
        "# Measurement variations (mocap latency, noise) are in the pair config of the case, not here.\n\n"
    )
    return head + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=110)
