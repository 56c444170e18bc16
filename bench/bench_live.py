"""The live loop, as a user runs it: a motion-capture frame leaving a NatNet server on 127.0.0.1
-> the ground station (``fly``, px4-pair config) -> both SET_ATTITUDE_TARGET datagrams arriving at
two PX4-like endpoints.

Two processes, as in the field: the *rig* (``groundstation sitl`` in real time: the PX4-like
endpoints, the physics, the NatNet server) and the ground station (``fly`` with a flight log).
Both take ``time.perf_counter_ns`` (CLOCK_MONOTONIC, one clock for the whole machine). The rig
records each NatNet frame as it leaves (the time after ``sendto`` and the positions it carried,
noise included) and each SET_ATTITUDE_TARGET as it arrives at an endpoint (time, quaternion,
thrust). Matching is by content, never by "the latest frame before":

* log row -> frame: the row's measured position of vehicle 0 (logged with every digit) is the
  frame's position of that body (float32 on the wire; the noise makes every frame's unique);
* log row -> datagram: the row's commands (every digit) turned into the SET_ATTITUDE_TARGET
  fields the ground station sends (NED quaternion, PX4 thrust; float32 on the wire).

Latency of a cycle = the later of its two datagrams' arrivals - its frame's departure. A rate is
*sustained* when at least 95 % of the cycles of the mission reached both endpoints and the p99
latency is below the control period.

    python bench/bench_live.py [--rates 250 500 1000] [--seconds 8]

Loopback ports 45610-45699 (``--port-base B``, or the environment variable
``GS_BENCH_LIVE_PORT_BASE``: B+10 to B+99; the rig inherits it). The config is px4-pair with ``control_rate_hz`` and the mocap rate
set to the rate measured.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import dataclasses
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PORT_BASE_ENV = "GS_BENCH_LIVE_PORT_BASE"


def _ports(base: int) -> dict[str, int]:
    """The loopback ports from ``base`` (B+10 to B+99)."""
    return {"api": base + 80, "api_remote": base + 40, "gcs": base + 90, "gcs_remote": base + 50, "natnet": base + 10}


PORTS = _ports(int(os.environ.get(PORT_BASE_ENV, "45600")))

MISSION = """\
name: live-hold
description: Lift the bar and hold it (live-loop latency benchmark).
segments:
  - type: hold
    duration_s: {seconds}
    position_m: [0.0, 0.0, 1.0]
"""


def _config(rate_hz: float, directory: Path) -> Path:
    """px4-pair with the control and mocap rates set to ``rate_hz``."""
    text = (ROOT / "configs" / "px4-pair.yaml").read_text(encoding="utf-8")
    old_rate = "control_rate_hz: 100.0"
    old_mocap = "mocap: {rate_hz: 120.0,"
    if old_rate not in text or old_mocap not in text:
        raise RuntimeError("configs/px4-pair.yaml: control or mocap rate not where expected")
    text = text.replace(old_rate, f"control_rate_hz: {rate_hz:.1f}", 1)
    text = text.replace(old_mocap, f"mocap: {{rate_hz: {rate_hz:.1f},", 1)
    path = directory / f"px4-pair-{rate_hz:g}hz.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _setup(config: Path, mission: Path) -> Any:
    from groundstation.config import load_controller, load_pair_config
    from groundstation.mission import load_mission
    from groundstation.setup import resolve_setup

    return resolve_setup(load_pair_config(config), load_controller("adaptive"), load_mission(mission))


# ---------------------------------------------------------------------------------------------- rig


def _rig(config: Path, mission: Path, out: Path, seconds: float) -> None:
    """The PX4-like endpoints, physics and NatNet server in real time, with the taps."""
    from groundstation.sim.sitl_service import SitlServiceOptions, serve_sitl
    from sitl.natnet_server import NatNetServer
    from sitl.px4.server import SitlServer

    frames: list[tuple[int, list[list[float]]]] = []
    setpoints: list[tuple[int, int, list[float], float]] = []
    collected: list[list[float]] = []
    matrix: list[list[list[float]]] = []

    to_mocap = NatNetServer._to_mocap

    def _to_mocap(self: Any, pose: Any) -> Any:
        r = to_mocap(self, pose)
        collected.append([float(np.float32(x)) for x in r[0]])
        return r

    send_frame = NatNetServer._send_frame

    def _send_frame(self: Any, sample: Any) -> None:
        if not matrix:
            matrix.append(np.asarray(self.enu_to_mocap).tolist())
        collected.clear()
        before = self.frames_sent
        send_frame(self, sample)
        t = time.perf_counter_ns()  # after sendto: the frame has left
        if self.frames_sent != before:
            frames.append((t, list(collected)))

    handler = SitlServer._handler

    def _handler(self: Any, i: int, link: Any) -> Any:
        on_message = handler(self, i, link)

        def tapped(msg: Any) -> None:
            if msg.get_type() == "SET_ATTITUDE_TARGET":
                setpoints.append((time.perf_counter_ns(), i, [float(x) for x in msg.q], float(msg.thrust)))
            on_message(msg)

        return tapped

    NatNetServer._to_mocap = _to_mocap  # type: ignore[method-assign]
    NatNetServer._send_frame = _send_frame  # type: ignore[method-assign]
    SitlServer._handler = _handler  # type: ignore[method-assign]
    nat = PORTS["natnet"]
    opts = SitlServiceOptions(
        setup=_setup(config, mission),
        speed=1.0,
        natnet_ports=(nat, nat + 1),
        api_base_port=PORTS["api"],
        api_remote_base_port=PORTS["api_remote"],
        gcs_base_port=PORTS["gcs"],
        gcs_remote_port=PORTS["gcs_remote"],
        duration_s=seconds,
    )
    with contextlib.suppress(KeyboardInterrupt):
        asyncio.run(serve_sitl(opts))
    out.write_text(
        json.dumps({"frames": frames, "setpoints": setpoints, "enu_to_mocap": matrix[0] if matrix else None})
    )


# ------------------------------------------------------------------------------------ ground station


async def _fly(config: Path, mission: Path, log_dir: Path, loop_cpu: dict[str, float] | None = None) -> str:
    from groundstation.runtime.flight import FlyOptions, LiveFlight, fly

    if loop_cpu is not None:  # the CPU (all threads) and wall time of the control loop itself
        run = LiveFlight.run

        async def timed_run(self: Any) -> Any:
            cpu0, wall0 = time.process_time(), time.perf_counter()
            try:
                return await run(self)
            finally:
                loop_cpu["cpu_s"] = time.process_time() - cpu0
                loop_cpu["wall_s"] = time.perf_counter() - wall0
                loop_cpu["cycles"] = self.cycles

        LiveFlight.run = timed_run  # type: ignore[method-assign]

    setup = _setup(config, mission)
    nat = PORTS["natnet"]
    mocap = setup.pair.links.mocap
    mocap = dataclasses.replace(
        mocap, natnet=dataclasses.replace(mocap.natnet, server_address="127.0.0.1", command_port=nat, data_port=nat + 1)
    )
    options = FlyOptions(
        setup=setup,
        vehicle_urls=(f"udpin:127.0.0.1:{PORTS['api_remote']}", f"udpin:127.0.0.1:{PORTS['api_remote'] + 1}"),
        mocap=mocap,
        log_dir=log_dir,
        connect_timeout_s=20.0,
    )
    try:
        report = await asyncio.wait_for(fly(options), timeout=300.0)
    finally:
        if loop_cpu is not None:
            LiveFlight.run = run  # type: ignore[method-assign]
    return str(report.outcome)


# ----------------------------------------------------------------------------------------- matching


def _expected_fields(roll: float, pitch: float, yaw: float, thrust: float) -> tuple[float, ...]:
    """The SET_ATTITUDE_TARGET fields (q NED, thrust) the ground station sends for a command, as float32."""
    from groundstation import frames
    from groundstation.core.quaternion import quat_from_euler, quat_normalize

    q_ned = quat_normalize(frames.quat_enu_flu_to_ned_frd(quat_from_euler(roll, pitch, yaw)))
    fields = [float(c) for c in q_ned] + [float(frames.thrust_to_px4(thrust))]
    return tuple(float(np.float32(x)) for x in fields)


def match(log_dir: Path, rig: dict[str, Any], window: tuple[float, float] | None = None) -> dict[str, Any]:
    """Per log row: its frame's departure and both datagrams' arrivals; the latencies [us]."""
    from groundstation.log.flightlog import read_timeseries

    s = {k: np.asarray(v, dtype=float) for k, v in read_timeseries(log_dir).items()}
    a = np.asarray(rig["enu_to_mocap"], dtype=float)
    by_pos: dict[tuple[float, ...], int] = {}
    for t, bodies in rig["frames"]:
        for p in bodies:  # float32 values, exactly as on the wire
            by_pos.setdefault(tuple(p), t)
    arrivals: list[dict[tuple[float, ...], list[int]]] = [{}, {}]
    for t, i, q, thrust in rig["setpoints"]:
        key = tuple(float(np.float32(x)) for x in [*q, thrust])
        arrivals[i].setdefault(key, []).append(t)
    rows = len(s["t_s"])
    keep = np.ones(rows, dtype=bool)
    if window is not None and "mission_t_s" in s:
        mt = s["mission_t_s"]
        keep = (mt >= window[0]) & (mt <= window[1])
    latencies = []
    unmatched_frame = unmatched_cmd = 0
    considered = 0
    for k in np.nonzero(keep)[0]:
        pos = a @ np.array([s["meas0_x_m"][k], s["meas0_y_m"][k], s["meas0_z_m"][k]])
        considered += 1
        t_frame = by_pos.get(tuple(float(np.float32(x)) for x in pos))
        if t_frame is None:
            unmatched_frame += 1
            continue
        t_arr: list[int] = []
        for i in (0, 1):
            fields = _expected_fields(
                s[f"cmd{i}_roll_rad"][k], s[f"cmd{i}_pitch_rad"][k], s[f"cmd{i}_yaw_rad"][k], s[f"cmd{i}_thrust_1"][k]
            )
            # the first datagram with exactly these fields after the frame left (a hover can repeat a command)
            t_arr += [t for t in arrivals[i].get(fields, []) if t >= t_frame][:1]
        if len(t_arr) < 2:
            unmatched_cmd += 1
            continue
        latencies.append((max(t_arr) - t_frame) / 1e3)
    t = s["t_s"][keep]
    return {
        "latencies_us": latencies,
        "flight_s": float(t[-1] - t[0]) if t.size > 1 else 0.0,
        "rows": considered,
        "unmatched_frame": unmatched_frame,
        "unmatched_command": unmatched_cmd,
    }


def live_latency(rate_hz: float, seconds: float = 8.0, keep_log: Path | None = None) -> dict[str, Any]:
    """Fly a hold at ``rate_hz`` and return median / p99 latency [us] and whether it was sustained
    (``keep_log``: copy the ground station's flight log there)."""
    with tempfile.TemporaryDirectory() as d:
        dd = Path(d)
        config = _config(rate_hz, dd)
        mission = dd / "live-hold.yaml"
        mission.write_text(MISSION.format(seconds=seconds), encoding="utf-8")
        rig_out = dd / "rig.json"
        children0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        rig_started = time.perf_counter()
        rig = subprocess.Popen(
            [sys.executable, __file__, "--rig", str(config), str(mission), str(rig_out), str(seconds + 60.0)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            time.sleep(1.5)  # the rig binds its ports
            loop_cpu: dict[str, float] = {}
            outcome = asyncio.run(_fly(config, mission, dd / "log", loop_cpu))
        finally:
            rig.send_signal(2)  # SIGINT: the rig writes what it recorded
            try:
                _, err = rig.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                rig.kill()
                raise
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        rig_cpu_s = children.ru_utime + children.ru_stime - children0.ru_utime - children0.ru_stime
        rig_wall_s = time.perf_counter() - rig_started
        if not rig_out.is_file():
            raise RuntimeError(f"rig wrote nothing: {err.strip()[-300:]}")
        data = json.loads(rig_out.read_text())
        m = match(dd / "log", data)  # every cycle of the flight (a failsafe hold still cycles)
        if keep_log is not None:
            shutil.copytree(dd / "log", keep_log / f"{rate_hz:g}hz", dirs_exist_ok=True)
            shutil.copy(rig_out, keep_log / f"{rate_hz:g}hz" / "rig.json")
    lat = m["latencies_us"]
    if not lat:
        raise RuntimeError(f"no cycle matched ({m['rows']} rows, {m['unmatched_frame']} without frame)")
    period_us = 1e6 / rate_hz
    expected = int(round(m["flight_s"] * rate_hz))
    p99 = float(np.percentile(lat, 99))
    return {
        "rate_hz": rate_hz,
        "median": round(statistics.median(lat), 1),
        "p99": round(p99, 1),
        "matched_cycles": len(lat),
        "expected_cycles": expected,
        "unmatched_frame": m["unmatched_frame"],
        "unmatched_command": m["unmatched_command"],
        "outcome": outcome,
        # the ground station's CPU (all threads) while the control loop ran: per cycle, and as a
        # share of the wall time
        "gcs_cpu_us_per_cycle": round(1e6 * loop_cpu["cpu_s"] / max(loop_cpu["cycles"], 1), 1),
        "gcs_cpu_share": round(loop_cpu["cpu_s"] / loop_cpu["wall_s"], 3),
        "rig_cpu_share": round(rig_cpu_s / rig_wall_s, 3),  # the rig's whole run, start-up included
        "sustained": bool(len(lat) >= 0.95 * expected and p99 < period_us),
    }


def max_loop_hz(rates: list[float], seconds: float = 6.0) -> tuple[float | None, list[dict[str, Any]]]:
    """The highest of ``rates`` sustained (see the module docstring), and every rate's figures."""
    results = []
    best: float | None = None
    for rate in rates:
        try:
            r = live_latency(rate, seconds)
        except Exception as exc:  # a rate that cannot be flown is not sustained
            r = {"rate_hz": rate, "sustained": False, "error": f"{type(exc).__name__}: {exc}"}
        results.append(r)
        if r.get("sustained"):
            best = rate if best is None else max(best, rate)
    return best, results


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", type=float, nargs="*", default=[250.0])
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--keep-log", type=Path, default=None, help="copy each rate's flight log to DIR/<rate>hz")
    ap.add_argument("--port-base", type=int, default=None, help="loopback ports B+10 to B+99 (default 45600)")
    ap.add_argument("--rig", nargs=4, metavar=("CONFIG", "MISSION", "OUT", "SECONDS"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.port_base is not None:
        os.environ[PORT_BASE_ENV] = str(a.port_base)  # the rig subprocess inherits it
        PORTS.update(_ports(a.port_base))
    if a.rig:
        _rig(Path(a.rig[0]), Path(a.rig[1]), Path(a.rig[2]), float(a.rig[3]))
        return
    for rate in a.rates:
        r = live_latency(rate, a.seconds, a.keep_log)
        print(
            f"{rate:g} Hz: frame -> both setpoints median {r['median']:.0f} us, p99 {r['p99']:.0f} us "
            f"({r['matched_cycles']} of {r['expected_cycles']} cycles matched; sustained: {r['sustained']}; "
            f"ground station CPU {r['gcs_cpu_us_per_cycle']:.0f} us a cycle, {100 * r['gcs_cpu_share']:.0f} % of a core, "
            f"rig {100 * r['rig_cpu_share']:.0f} %; "
            f"outcome {r['outcome']})"
        )


if __name__ == "__main__":
    main()
