"""Cost of the physics step: World.step alone, hovering with the bar lifted, 1 kHz.

Run: ``python bench/bench_physics.py`` (prints steps/s, us/step and the real-time factor).
The closed-loop simulation needs the 100 s paper tasks at >= 20x real time including the
controller, so the physics step should cost well under 30 us (target <= 20 us).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sitl import AttitudeSetpoint, MocapModel, StepMark, World, WorldParams
from sitl.identification import identify_vehicle
from sitl.params import BEBOP_VEHICLE_0, BEBOP_VEHICLE_1
from sitl.rigs import hover_with_payload


def _hovering_world(gusts: bool) -> World:
    world = World(WorldParams(), seed=1)
    if gusts:
        world.set_wind((0.3, 0.1, 0.0), gust_std_m_s=0.2)
    hover_with_payload(world, height_m=1.3)
    for i in (0, 1):
        world.set_setpoint(i, AttitudeSetpoint(0.0, 0.0, 0.0, climb_rate_m_s=0.0))
    snap = world.snapshot()
    assert world.crash is None and all(snap.cable_taut), "bench set-up failed: bar not lifted"
    return world


def _time_steps(world: World, chunk: int, total: int, repeats: int) -> float:
    """Best-of-``repeats`` cost per tick [s] of ``world.step(chunk)`` calls covering ``total`` ticks."""
    costs = []
    for _ in range(repeats):
        calls = total // chunk
        t0 = time.perf_counter()
        for _ in range(calls):
            world.step(chunk)
        costs.append((time.perf_counter() - t0) / (calls * chunk))
    return min(costs)


def physics_costs(ticks: int = 20_000, repeats: int = 3) -> dict[str, float]:
    """Costs [us] of the physics tick (calm and gusty, per chunk size), of a full snapshot, of the
    motion-capture pose snapshot, and of a tick with 120 Hz motion capture."""
    out: dict[str, float] = {}
    for gusts in (False, True):
        world = _hovering_world(gusts)
        for chunk in (1, 10, 1000):
            cost = _time_steps(world, chunk, ticks, repeats)
            out[f"{'gusts' if gusts else 'calm'}_step{chunk}_us"] = round(cost * 1e6, 2)
        assert world.crash is None
    world = _hovering_world(False)
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        world.snapshot()
    out["snapshot_us"] = round((time.perf_counter() - t0) / n * 1e6, 2)
    t0 = time.perf_counter()
    for _ in range(n):
        world.pose_snapshot()
    out["pose_snapshot_us"] = round((time.perf_counter() - t0) / n * 1e6, 2)
    mocap = MocapModel(seed=0)
    t0 = time.perf_counter()
    for _ in range(n):
        world.step(1)
        if mocap.is_capture_tick(world.tick):
            mocap.feed(world.pose_snapshot())
        mocap.pop_available(world.t_s)
    out["tick_with_mocap_us"] = round((time.perf_counter() - t0) / n * 1e6, 2)
    # a 100 Hz control period (10 ticks) with its 120 Hz capture ticks and a setpoint arrival:
    # stepping from stop to stop (what the runner did) against one call with marks
    sp = AttitudeSetpoint(0.0, 0.0, 0.0, climb_rate_m_s=0.0)
    periods = 300
    for key, marked in (("period_stop_to_stop_us", False), ("period_marks_us", True)):
        world = _hovering_world(False)
        mocap = MocapModel(seed=0)
        t0 = time.perf_counter()
        for _ in range(periods):
            start = world.tick
            stops = sorted({mocap.next_capture_tick(start + 1), start + 4} - {start + 10})
            stops = [k for k in stops if k < start + 10]
            if marked:
                marks = [
                    StepMark(k, capture=mocap.is_capture_tick(k), setpoints=((0, sp),) if k == start + 4 else ())
                    for k in stops
                ]
                for pose in world.step(10, marks):
                    mocap.feed(pose)
            else:
                for k in stops:
                    world.step(k - world.tick)
                    if mocap.is_capture_tick(k):
                        mocap.feed(world.pose_snapshot())
                    if k == start + 4:
                        world.set_setpoint(0, sp)
                world.step(start + 10 - world.tick)
        out[key] = round((time.perf_counter() - t0) / periods * 1e6, 2)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=20_000, help="ticks per measurement")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--identify", action="store_true", help="also run the paper-style identification")
    args = ap.parse_args()

    rate = WorldParams().physics_rate_hz
    print(f"World.step, hover with the bar lifted, {rate:.0f} Hz physics")
    costs = physics_costs(args.ticks, args.repeats)
    for gusts in ("calm", "gusts"):
        for chunk in (1, 10, 1000):
            cost = costs[f"{gusts}_step{chunk}_us"] / 1e6
            print(
                f"  {gusts:5s} step({chunk:>4}): {cost * 1e6:6.2f} us/tick  {1.0 / cost:9.0f} ticks/s  "
                f"real-time factor {1.0 / (cost * rate):6.1f}x"
            )
    print(
        f"  snapshot(): {costs['snapshot_us']:.1f} us; pose_snapshot(): {costs['pose_snapshot_us']:.1f} us; "
        f"step(1) + 120 Hz mocap feed + pop, per tick: {costs['tick_with_mocap_us']:.1f} us"
    )
    print(
        f"  a 10-tick control period with its capture ticks and a setpoint arrival: stepped stop to stop "
        f"{costs['period_stop_to_stop_us']:.0f} us, one call with marks {costs['period_marks_us']:.0f} us"
    )

    if args.identify:
        print(
            "identification (u = A x_dd + B x_d, one vehicle, no payload; paper A = (0.39, 0.40, 0.25), B = (0.21, 0.20, 1.01))"
        )
        for name, vehicle in (("vehicle 0", BEBOP_VEHICLE_0), ("vehicle 1", BEBOP_VEHICLE_1)):
            r = identify_vehicle(vehicle)
            a = ", ".join(f"{x:.3f}" for x in r.a)
            b = ", ".join(f"{x:.3f}" for x in r.b)
            print(f"  {name}: A = ({a}), B = ({b}), fit rms = {statistics.fmean(r.fit_rms):.4f}")


if __name__ == "__main__":
    main()
