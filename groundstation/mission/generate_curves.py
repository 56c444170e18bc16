"""Periodic curves for the mission generator, and the small draws it is made of.

:class:`Draws` holds one candidate's random stream (``numpy.random.Generator``) and the features
collected while drawing; its curve methods draw a ``lissajous``, ``lemniscate``, ``lemniscate28`` or
``circle`` segment (as the mapping a mission file has) that fits an :class:`Envelope` (the
payload's box and motion budget) and the time left. The period comes from a probe of the curve at
a phase rate of 1 rad/s: at full speed, speeds and the yaw rate scale with the phase rate and
accelerations (the bar's rotation included) with its square; a curve too large to fly that fast in
the time left is shrunk about its centre. :mod:`groundstation.mission.generate` builds whole
missions from these. Pure: no files, no clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml
from yaml.nodes import MappingNode

from groundstation.errors import InputError
from groundstation.mission.checks import trajectory_stats
from groundstation.mission.loader import Mission, mission_from_node
from groundstation.mission.trajectories import Pose
from groundstation.mission.trajectories.polynomials import rest_to_rest_duration
from groundstation.yamlnodes import compose_yaml

__all__ = ["YAW_MODES", "Draws", "Envelope", "load_doc", "mission_from_text", "round_to", "round_vec", "wrap_deg"]

YAW_MODES = ("constant", "ramp", "tangent", "radial")
_TWO_PI = 2.0 * math.pi


def mission_from_text(text: str, source: str) -> Mission:
    """Load a mission from its YAML text (``source`` names it in messages), as the loader does a file.

    Raises:
        InputError: one line ``source:line: key: what is wrong``.
    """
    root = compose_yaml(text, source)
    if not isinstance(root, MappingNode):
        raise InputError("the top level must be a mapping", source, None)
    return mission_from_node(root, source)


def round_to(x: float, nd: int = 3) -> float:
    """``x`` rounded to ``nd`` decimals, a plain float (what a mission file states)."""
    return float(round(float(x), nd))


def round_vec(v: Any, nd: int = 3) -> list[float]:
    """Each element of ``v`` rounded (:func:`round_to`)."""
    return [round_to(c, nd) for c in v]


@dataclass(frozen=True)
class Envelope:
    """The space one candidate's payload moves in and its motion budget.

    Attributes:
        lo, hi: corners of the box the bar's centre stays in [m; ENU] (the room minus its wall
            margin, half the bar and 0.1 m; the floor clearance and the ceiling with the cables
            and the largest pitch).
        acc: target peak acceleration of the payload and the vehicles [m/s^2].
        speed: cap of the peak speed [m/s].
        yaw_rate: cap of the bar's yaw rate [rad/s].
        pitch_max_deg: largest |bar pitch| [deg]; 0: no pitch in this mission.
        bar_m, cable_m: this candidate's bar and cable lengths [m].
    """

    lo: np.ndarray
    hi: np.ndarray
    acc: float
    speed: float
    yaw_rate: float
    pitch_max_deg: float
    bar_m: float
    cable_m: float

    @property
    def half_bar(self) -> float:
        return 0.5 * self.bar_m


class Draws:
    """The random draws of one candidate and the features collected on the way (name -> value)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.features: dict[str, float] = {}

    def u(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi))

    def chance(self, p: float) -> bool:
        return bool(self.rng.random() < p)

    def pick(self, options: tuple[str, ...], weights: tuple[float, ...]) -> str:
        w = np.asarray(weights, dtype=float)
        return options[int(self.rng.choice(len(options), p=w / w.sum()))]

    def log_u(self, lo: float, hi: float) -> float:
        return float(math.exp(self.rng.uniform(math.log(lo), math.log(hi))))

    def mark(self, name: str) -> None:
        self.features[name] = 1.0

    def _point(self, env: Envelope) -> list[float]:
        return round_vec(self.rng.uniform(env.lo, env.hi))

    def _pitch(self, env: Envelope) -> float:
        return round_to(self.u(-env.pitch_max_deg, env.pitch_max_deg), 1)

    def _phase(self) -> float:
        """A Lissajous axis phase [deg]: 0, 90 or any."""
        kind = self.pick(("0", "90", "any"), (1.0, 1.0, 1.0))
        return round_to(self.u(0.0, 360.0), 1) if kind == "any" else float(kind)

    def _turn_time(self, angle_rad: float, env: Envelope) -> float:
        """Shortest smoothstep duration [s] turning ``angle_rad`` within the yaw-rate cap and half
        the acceleration budget at the bar's ends."""
        t = rest_to_rest_duration(angle_rad, 0.6 * env.yaw_rate)
        return max(t, math.sqrt(9.37 * abs(angle_rad) * env.half_bar / (0.5 * env.acc)))

    def _partial(self, env: Envelope, segments: list[dict[str, Any]], start: Pose | None) -> dict[str, Any]:
        """A mission of ``segments`` alone, starting at ``start`` (loads faster than the prefix)."""
        doc: dict[str, Any] = {"payload": {"bar_length_m": env.bar_m, "cable_length_m": env.cable_m}}
        if start is not None:
            doc["start"] = {
                "position_m": list(start.position_m),
                "yaw_deg": math.degrees(start.yaw_rad),
                "pitch_deg": math.degrees(start.pitch_rad),
            }
        doc["segments"] = segments
        return doc

    def _shape(self, kind: str, env: Envelope) -> dict[str, Any]:
        """Size and place of a curve inside the box (timing is added by :meth:`_curve`)."""
        half = 0.5 * (env.hi - env.lo)
        ax, ay = (self.u(0.35, 0.95) * h for h in half[:2])
        cz_room = 0.5 * float(env.hi[2] - env.lo[2])
        az = self.u(0.0, min(0.35, 0.8 * cz_room)) if self.chance(0.5) else 0.0
        cx = self.u(env.lo[0] + ax, env.hi[0] - ax)
        cy = self.u(env.lo[1] + ay, env.hi[1] - ay)
        z0 = self.u(env.lo[2] + az, env.hi[2] - az)
        if kind == "lissajous":

            def axis(amp: float, centre: float) -> dict[str, Any]:
                return {
                    "amplitude_m": round_to(amp),
                    "harmonic": int(self.rng.integers(1, 4)),
                    "phase_deg": self._phase(),
                    "function": self.pick(("sin", "cos"), (1, 1)),
                    "centre_m": round_to(centre),
                }

            z = axis(az, z0) | {"harmonic": int(self.rng.integers(1, 3))}
            return {"type": "lissajous", "x": axis(ax, cx), "y": axis(ay, cy), "z": z}
        seg: dict[str, Any] = {
            "type": kind,
            "rx_m": round_to(ax),
            "ry_m": round_to(ay),
            "z0_m": round_to(z0),
            "centre_xy_m": [round_to(cx), round_to(cy)],
        }
        if kind == "circle" and self.chance(0.5):
            seg["ry_m"] = seg["rx_m"] = round_to(min(ax, ay))
        if kind != "circle":
            seg["rz_m"] = round_to(az)
        return seg

    def curve(self, kind: str, env: Envelope, end: Pose, remaining: float) -> dict[str, Any] | None:
        """A periodic curve of ``kind`` starting after ``end`` (the loader's transition from there)
        that fits ``remaining`` seconds (a few tries; None if none fits)."""
        for _ in range(4):
            drawn = self._curve_once(kind, env, remaining)
            if drawn is not None:
                seg, marks = drawn
                for name in marks:
                    self.mark(name)
                seg["transition_s"] = self._transition(seg, env, end)
                return seg
        return None

    def _curve_once(self, kind: str, env: Envelope, remaining: float) -> tuple[dict[str, Any], list[str]] | None:
        seg = self._shape(kind, env)
        yaw_mode = self.pick(YAW_MODES, (1.0, 0.8, 1.4, 1.2))
        if yaw_mode == "constant":
            seg["yaw"] = {"mode": "constant", "value_deg": round_to(self.u(-180.0, 180.0), 1)}
        elif yaw_mode == "tangent":
            seg["yaw"] = {"mode": "tangent", "offset_deg": float(self.pick(("0", "90", "-90", "180"), (1, 1, 1, 1)))}
            self._gentle_turns(seg)
        elif yaw_mode == "radial":  # about the centre (circles) or a point beside the curve
            seg["yaw"] = {"mode": "radial", "offset_deg": float(self.pick(("0", "90", "-90"), (1, 1, 1)))}
        gap = self.u(0.5, 1.5) if yaw_mode == "radial" and (kind != "circle" or self.chance(0.3)) else None
        marks = [f"yaw_{yaw_mode}"]
        pitch_mode = self.pick(("none", "constant", "ramp"), (1, 1, 1)) if env.pitch_max_deg > 0 else "none"
        if pitch_mode == "constant":
            seg["pitch"] = {"mode": "constant", "value_deg": self._pitch(env)}
        elif pitch_mode == "ramp":
            seg["pitch"] = {"mode": "ramp", "to_deg": self._pitch(env)}
        if pitch_mode != "none":
            marks.append(f"pitch_{pitch_mode}")
        # timing: the period from the shape's rates at unit phase rate; a curve too large to fly
        # as fast as the budget allows in the time left is shrunk (acceleration ~ size / T^2)
        goal = min(max(self.u(0.2, 0.45) * remaining, 3.0), 25.0)
        period = 0.0
        for _ in range(3):
            if gap is not None:
                _radial_centre(seg, gap)
            try:
                acc1, speed1, yaw1 = _unit_rates(seg, env)
            except InputError:  # e.g. a tangent yaw undefined where the curve stops: draw again
                return None
            t_acc = _TWO_PI / min(math.sqrt(env.acc / max(acc1, 1e-9)), env.speed / max(speed1, 1e-9))
            t_yaw = _TWO_PI * yaw1 / env.yaw_rate if yaw_mode in ("tangent", "radial") else 0.0
            period = max(t_acc, t_yaw, 2.0)
            if period <= 1.02 * goal or t_yaw >= goal or not _shrink(seg, max((goal / t_acc) ** 2, 0.3)):
                break
        ramp_in = max(self.u(0.5, 1.2) * period, 2.5) if self.chance(0.88) else 0.0
        ramp_out = max(self.u(0.5, 1.2) * period, 2.5) if self.chance(0.88) else 0.0
        n = min(
            float(self.pick(("0.5", "1", "1.5", "2", "3"), (0.5, 1, 1, 1, 0.5))),
            (remaining - ramp_in - ramp_out) / period,
        )
        if n < 0.5 or period > 30.0:
            return None  # too slow for the time left
        marks.append("curve_ramped" if ramp_in and ramp_out else "curve_abrupt")
        seg.update(
            period_s=round_to(period, 2),
            ramp_in_s=round_to(ramp_in, 2),
            cycles=round_to(n, 2),
            ramp_out_s=round_to(ramp_out, 2),
        )
        if self.chance(0.3):
            seg["start_phase_deg"] = round_to(self.u(0.0, 360.0), 1)
        if yaw_mode == "ramp":  # over the whole curve, within the yaw-rate cap
            cap = math.degrees(0.6 * env.yaw_rate * (ramp_in + n * period + ramp_out) / 2.46)
            by = min(self.u(90.0, 400.0), cap) * (1 if self.chance(0.5) else -1)
            seg["yaw"] = {"mode": "ramp", "by_deg": round_to(by, 1)}
            if abs(by) >= 300.0:
                marks.append("full_turn")
        return seg, marks

    def _gentle_turns(self, seg: dict[str, Any]) -> None:
        """Make a curve's sharpest turns gentle enough for a tangent yaw within the yaw-rate cap.

        A lemniscate with equal radii turns 5.7 times faster than its phase at the ends of its
        lobes; with the doubled-frequency radius at 0.2-0.4 of the other it turns at most 2.3 times
        faster. A Lissajous curve becomes an ellipse or a 1:2 figure of that kind.
        """
        k = self.u(0.2, 0.4)
        if seg["type"] == "lemniscate":
            seg["ry_m"] = round_to(k * seg["rx_m"])
        elif seg["type"] == "lemniscate28":
            seg["rx_m"] = round_to(k * seg["ry_m"])
        elif seg["type"] == "lissajous":
            slow, fast = ("x", "y") if self.chance(0.5) else ("y", "x")
            seg[slow] |= {"harmonic": 1, "phase_deg": 0.0, "function": "sin"}
            if self.chance(0.5):  # an ellipse
                seg[fast] |= {"harmonic": 1, "phase_deg": 90.0, "function": "sin"}
            else:
                seg[fast] |= {"harmonic": 2, "phase_deg": 0.0, "function": "sin"}
                seg[fast]["amplitude_m"] = round_to(k * seg[slow]["amplitude_m"])

    def _transition(self, seg: dict[str, Any], env: Envelope, end: Pose) -> float:
        """Duration [s] of the loader's move from ``end`` to the curve's start."""
        segs = load_doc(self._partial(env, [seg | {"transition_s": 1.0}], end)).trajectory.segments
        if len(segs) < 2:  # no transition inserted: it starts where we are
            return 1.0
        move = segs[0]
        a, b = move.start_pose, move.end_pose
        dist = math.dist(a.position_m, b.position_m)
        t = max(
            1.5,
            rest_to_rest_duration(dist, 0.6 * env.speed, 0.5 * env.acc),
            self._turn_time(b.yaw_rad - a.yaw_rad, env),
            self._turn_time(b.pitch_rad - a.pitch_rad, env),
        )
        self.mark("transition")
        return round_to(t + 0.05, 2)


def wrap_deg(angle: float) -> float:
    """``angle`` [deg] in [-180, 180)."""
    return (angle + 180.0) % 360.0 - 180.0


def load_doc(doc: dict[str, Any]) -> Mission:
    """Load a mission given as the mapping of its file (part of a candidate, for its end pose)."""
    return mission_from_text(yaml.safe_dump(doc, sort_keys=False), "generated/partial.yaml")


def _amplitudes(seg: dict[str, Any]) -> list[tuple[dict[str, Any], str]]:
    """(mapping, key) of each size of the curve ``seg``."""
    if seg["type"] == "lissajous":
        return [(seg[a], "amplitude_m") for a in ("x", "y", "z")]
    return [(seg, k) for k in ("rx_m", "ry_m", "rz_m") if k in seg]


def _shrink(seg: dict[str, Any], factor: float) -> bool:
    """Scale the curve ``seg`` about its centre by ``factor``; False (unchanged) if it would get
    smaller than 0.2 m across."""
    sizes = _amplitudes(seg)
    if max(m[k] for m, k in sizes) * factor < 0.2:
        return False
    for m, k in sizes:
        m[k] = round_to(m[k] * factor)
    return True


def _radial_centre(seg: dict[str, Any], gap: float) -> None:
    """Put the radial yaw's centre ``gap`` [m] beside the curve ``seg`` (north of it)."""
    if seg["type"] == "lissajous":
        cx, cy, ry = seg["x"]["centre_m"], seg["y"]["centre_m"], seg["y"]["amplitude_m"]
    else:
        (cx, cy), ry = seg["centre_xy_m"], seg["ry_m"]
    seg["yaw"]["centre_m"] = [round_to(cx), round_to(cy + ry + gap)]


def _unit_rates(seg: dict[str, Any], env: Envelope) -> tuple[float, float, float]:
    """Peak acceleration (payload or vehicles) [m/s^2 per (rad/s)^2], speed [m/s per rad/s] and
    yaw rate [rad/s per rad/s] of the curve ``seg`` at a phase rate of 1 rad/s (no ramps).

    At full speed, speeds and the yaw rate scale with the phase rate, accelerations (the bar's
    rotation included) with its square.
    """
    probe = {k: v for k, v in seg.items() if k not in ("pitch",)}
    if probe.get("yaw", {}).get("mode") == "ramp":
        probe.pop("yaw")
    probe |= {"period_s": _TWO_PI, "cycles": 1.0}
    st = trajectory_stats(load_doc({"segments": [probe]}).trajectory, env.bar_m, env.cable_m, dt_s=0.02)
    acc = max(st.max_payload_acc_m_s2[0], st.max_vehicle_acc_m_s2[0])
    speed = max(st.max_payload_speed_m_s[0], st.max_vehicle_speed_m_s[0])
    return acc, speed, math.radians(st.max_yaw_rate_deg_s[0])
