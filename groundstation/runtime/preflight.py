"""Pre-flight checks of a live flight: the mission, both links, the state source, the frames it
was aligned with, where the vehicles stand in them (distance and heading from vehicle 0 to vehicle 1
against the bar) (``groundstation fly`` runs them before arming; ``--dry-run`` stops after them)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groundstation.link.px4 import LandedState
from groundstation.link.vehicle import VehicleLink
from groundstation.mission import check_mission
from groundstation.runtime.alignment import Alignment, source_alignment
from groundstation.runtime.sources import StateSource
from groundstation.setup import FlightSetup

MAV_AUTOPILOT_PX4 = 12
BAR_LENGTH_TOLERANCE_M = 0.35
"""Pre-flight: the vehicles' distance may differ this much from the bar length [m]."""
MAX_START_HEIGHT_M = 0.3
"""Pre-flight: both vehicles must be below this height (on the floor) [m]."""


@dataclass(frozen=True)
class PreflightCheck:
    """One pre-flight check: whether it passed and what it looked at, for the operator."""

    ok: bool
    text: str

    def __str__(self) -> str:
        return ("ok: " if self.ok else "FAIL: ") + self.text


def preflight_checks(
    setup: FlightSetup, links: tuple[VehicleLink, VehicleLink], source: StateSource, *, real_flight: bool
) -> list[PreflightCheck]:
    """Every check, passed or not (``real_flight``: the mission's simulation events are errors)."""
    lines: list[PreflightCheck] = []

    def check(ok: bool, text: str) -> None:
        lines.append(PreflightCheck(bool(ok), text))

    mission, cfg = setup.require_mission(), setup.pair
    # the state source's age first: the mission check below computes for ~0.5 s without letting
    # the event loop read a frame, and an age taken after it measured that, not the source
    age = source.age_s()
    errors = [f for f in check_mission(mission, setup.limits, real_flight=real_flight) if f.severity == "error"]
    check(
        not errors,
        "mission " + (f"{mission.name} passes its checks" if not errors else "; ".join(f.message for f in errors)),
    )
    ids = [v.sysid for v in cfg.vehicles]
    check(len(set(ids)) == 2, f"distinct system ids {ids}")
    for link in links:
        check(link.connected, f"{link.who}: link alive (heartbeat {link.heartbeat_age_s:.1f} s ago)")
        check(link.autopilot == MAV_AUTOPILOT_PX4, f"{link.who}: PX4 autopilot (MAV_AUTOPILOT {link.autopilot})")
        check(link.armed is False, f"{link.who}: disarmed")
        check(
            link.landed_state in (None, LandedState.ON_GROUND),
            f"{link.who}: landed state {link.landed_state.name if link.landed_state is not None else 'unknown'}",
        )
    check(age < 0.5, f"{source.description} fresh ({age * 1000:.0f} ms old)")
    alignment = source_alignment(source)
    if alignment is not None:
        check(alignment.problem is None, f"frames: {alignment.problem or alignment.method + ': ' + alignment.text}")
    states = source.states()
    if all(s is not None for s in states):
        p0, p1 = (np.asarray(s.pos_m) for s in states if s is not None)
        finite = bool(np.all(np.isfinite(p0)) and np.all(np.isfinite(p1)))
        check(finite, "states finite")
        if finite:
            for i, p in enumerate((p0, p1)):
                check(p[2] < MAX_START_HEIGHT_M, f"{cfg.vehicles[i].name} on the floor (z = {p[2]:.2f} m)")
            d = float(np.linalg.norm((p1 - p0)[:2]))
            hint = _frames_hint(alignment)
            ok = abs(d - cfg.payload.bar_length_m) < BAR_LENGTH_TOLERANCE_M
            text = f"vehicles {d:.2f} m apart for a {cfg.payload.bar_length_m:.2f} m bar"
            check(ok, text if ok else text + " (place them at the bar ends" + (f"; {hint})" if hint else ")"))
            tolerance_deg = cfg.frames.max_start_heading_error_deg
            if d > 0.1 and tolerance_deg < 180.0:
                heading = math.atan2(float(p1[1] - p0[1]), float(p1[0] - p0[0]))
                bar_yaw = float(mission.trajectory.sample(0.0).yaw_rad)
                error = math.degrees(abs((heading - bar_yaw + math.pi) % (2.0 * math.pi) - math.pi))
                ok = error <= tolerance_deg
                text = (
                    f"{cfg.vehicles[1].name} at heading {math.degrees(heading):.0f} deg from {cfg.vehicles[0].name}, "
                    f"the bar starts at {math.degrees(bar_yaw):.0f} deg"
                )
                if not ok:
                    text += (
                        f" ({error:.0f} deg off, more than frames.max_start_heading_error_deg = {tolerance_deg:g}: "
                        + ("vehicles swapped? " if error > 135.0 else "")
                        + (hint or "check where they stand")
                        + ")"
                    )
                check(ok, text)
    return lines


def _frames_hint(alignment: Alignment | None) -> str:
    """What to check in the frames when the vehicles do not stand where the bar says."""
    if alignment is None or alignment.method == "mocap":
        return ""
    return {
        "shared": "frames taken as shared: per-vehicle local origins (PX4 with GNSS) need "
        "frames.alignment global_origin or offsets",
        "offsets": "check frames.offsets",
        "global_origin": "frames from the vehicles' global origins: check their GNSS fix and frames.reference_*",
    }.get(alignment.method, "")
