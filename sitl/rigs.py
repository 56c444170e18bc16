"""Standard situations for checks and benchmarks (no controller involved).

* :func:`lift_with_holds`: both vehicles on ideal mounts, raised vertically until the bar hangs
  at rest (checks of the cable-bar physics apart from the autopilots).
* :func:`hover_with_payload`: the real autopilots (climb-rate: climb, then hold zero climb rate;
  thrust: a crude vertical-speed loop here) lift the bar and hover.
"""

from __future__ import annotations

from .params import AutopilotKind
from .state import AttitudeSetpoint
from .world import World


def lift_with_holds(world: World, height_m: float, *, speed_m_s: float = 0.5, settle_s: float = 2.0) -> None:
    """Raise both vehicles, held, from where they are to ``height_m`` and wait ``settle_s``."""
    rate = world.params.physics_rate_hz
    snap = world.snapshot()
    z0 = max(float(v.pos_m[2]) for v in snap.vehicles)
    if height_m <= z0:
        raise ValueError(f"height_m: must be above the vehicles' {z0:.3f} m, got {height_m!r}")
    ticks = int(round((height_m - z0) / speed_m_s * rate))
    speed = (height_m - z0) / (ticks / rate)
    for i, v in enumerate(snap.vehicles):
        world.hold_vehicle(i, (float(v.pos_m[0]), float(v.pos_m[1]), z0), (0.0, 0.0, speed))
    world.step(ticks)
    snap = world.snapshot()
    for i, v in enumerate(snap.vehicles):
        world.hold_vehicle(i, (float(v.pos_m[0]), float(v.pos_m[1]), height_m))
    world.step(int(round(settle_s * rate)))


def hover_with_payload(
    world: World, height_m: float = 1.3, *, climb_rate_m_s: float = 0.5, settle_s: float = 3.0
) -> None:
    """Fly both vehicles up with their own autopilots until the bar hangs, then hover.

    Climb-rate vehicles get a climb-rate setpoint while below ``height_m`` (the vehicles'
    height), 0 afterwards. Thrust vehicles get a proportional vertical-speed loop on truth
    (feed-forward of their own hover thrust). Attitude setpoints are level, heading 0.
    """
    rate = world.params.physics_rate_hz
    period = max(1, int(round(rate / 100.0)))  # setpoints at 100 Hz
    climb_ticks = int(round((height_m / climb_rate_m_s + 1.0) * rate))
    end = world.tick + climb_ticks + int(round(settle_s * rate))
    while world.tick < end and world.crash is None:
        snap = world.snapshot()
        for i, v in enumerate(snap.vehicles):
            p = world.params.vehicles[i]
            z, vz = float(v.pos_m[2]), float(v.vel_m_s[2])
            want = climb_rate_m_s if z < height_m - 0.05 else max(-0.3, min(0.3, 2.0 * (height_m - z)))
            if p.autopilot is AutopilotKind.CLIMB_RATE:
                sp = AttitudeSetpoint(0.0, 0.0, 0.0, climb_rate_m_s=want)
            else:
                mass = p.mass_kg + snap.payload_mass_kg / 2.0
                thrust = mass * world.params.environment.gravity_m_s2 / (p.thrust_scale * p.max_thrust_n)
                sp = AttitudeSetpoint(0.0, 0.0, 0.0, thrust=thrust + 0.2 * (want - vz))
            world.set_setpoint(i, sp)
        world.step(period)
