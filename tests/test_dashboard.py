"""The operator's dashboard, headless: the numbers it shows for a known state (live and
simulated), non-finite values, narrow terminals, the keys and its own cost, and that updating it
never draws (drawing is its own thread's job)."""

from __future__ import annotations

import dataclasses
import io
import math
import os
import pty
import time

import numpy as np
import pytest
from rich.console import Console

import groundstation.dashboard as dashboard_module
from groundstation.config import DEFAULT_LIVE_CONFIG, load_controller, load_pair_config
from groundstation.core.controller import FormationController
from groundstation.core.types import VehicleCommand
from groundstation.cycle import CycleSnapshot, VehicleSnapshot
from groundstation.dashboard import Dashboard, DashboardProcess, DashboardStatus, render, terminal_setup
from groundstation.mission import load_mission
from groundstation.runtime.keys import KEY_HELP
from groundstation.setup import resolve_setup

CFG = load_pair_config(DEFAULT_LIVE_CONFIG)
CONTROLLER = load_controller("adaptive")


def _render_text(
    snapshot: CycleSnapshot | None, messages: list[str], width: int = 120, status: DashboardStatus | None = None
) -> str:
    console = Console(record=True, width=width, force_terminal=False, color_system=None, file=io.StringIO())
    console.print(render(snapshot, messages, status))
    return console.export_text()


def _snapshot(*, nan: bool = False) -> CycleSnapshot:
    x = math.nan if nan else None
    names = ("theta_1", "theta_2", "hover_thrust")
    return CycleSnapshot(
        t_s=12.5,
        mission_t_s=x if nan else 3.25,
        phase="mission",
        q_tilde=np.full(6, math.nan) if nan else np.array([0.012, -0.034, 0.05, 0.02, -0.01, 0.003]),
        payload_error_m=math.nan if nan else 0.0421,
        vehicles=(
            VehicleSnapshot(
                "uav1",
                "OFFBOARD",
                True,
                math.nan if nan else 0.2,
                np.array([math.nan, 0.0, 0.6]) if nan else np.array([-0.72, 0.01, 1.4]),
                VehicleCommand(12.5, math.nan if nan else 0.01, 0.02, 0.0, thrust=0.52),
            ),
            VehicleSnapshot(
                "uav2",
                None if nan else "AUTO.LAND",
                False,
                math.inf,
                np.array([0.73, 0.0, 1.4]),
                VehicleCommand(12.5, 0.0, 0.0, 0.0, climb_rate_m_s=math.nan if nan else -0.2),
            ),
        ),
        theta_names=names,
        theta=(np.array([0.39, math.nan if nan else 0.40, 0.5]), np.array([0.38, 0.41, 0.52])),
        cycles=1250,
        loop_rate_hz=math.nan if nan else 99.8,
    )


def test_dashboard_renders_a_snapshot() -> None:
    text = _render_text(_snapshot(), ["uav1: link up", "both armed"])
    for what in (
        "phase mission",
        "formation error",
        "theta_1",
        "theta_2",
        "hover_thrust",
        "OFFBOARD",
        "AUTO.LAND",
        "uav1",
        "uav2",
        "0.042",
        "+0.012",
        "-0.034",
        "both armed",
        "1250 cycles",
    ):
        assert what in text, (what, text)


def test_dashboard_fits_an_80_column_terminal() -> None:
    """The adaptive controller's ten parameters, on the usual 80-column terminal: every name and
    value whole (rich would otherwise cut them to "0.4…" / "hov…")."""
    names = FormationController(CONTROLLER, CFG.vehicle_models, CFG.payload).theta_names
    assert len(names) >= 10
    theta = (np.linspace(0.1, 1.0, len(names)), np.linspace(-1.0, -0.1, len(names)))
    snap = dataclasses.replace(_snapshot(), theta_names=names, theta=theta)
    text = _render_text(snap, ["both armed"], width=80)
    assert "…" not in text, text
    assert max(len(line) for line in text.splitlines()) <= 80
    for name in names:
        assert f" {name} " in text, (name, text)
    for value in ("0.100", "1.000", "-1.000", "-0.100", "OFFBOARD", "AUTO.LAND"):
        assert value in text, (value, text)


def test_dashboard_renders_waiting_state() -> None:
    text = _render_text(None, ["uav1: link up"])
    assert "waiting" in text and "uav1: link up" in text
    assert _render_text(None, []).strip()


def test_dashboard_survives_nan_inf_and_missing_values() -> None:
    text = _render_text(_snapshot(nan=True), [])
    for what in ("phase mission", "formation error", "theta_1", "OFFBOARD", "uav2", "payload not tracked"):
        assert what in text, (what, text)
    assert "nan" not in text.lower() and "inf" not in text.lower(), text  # non-finite values shown as "-"


def test_dashboard_shows_the_numbers_of_a_known_state() -> None:
    snap = dataclasses.replace(_snapshot(), latency_ms=4.21, late_cycles=3)
    text = _render_text(snap, [])
    for what in (
        "plan t =   12.50 s",
        "mission t =    3.25 s",
        "1250 cycles",
        "loop  99.8 Hz",
        "payload error 0.042 m",
        "latency max 4.2 ms",
        "3 late cycles",
        # q_des - q: metres as they are, the two angles in degrees (0.02 rad = 1.15 deg)
        "+0.012",
        "-0.034",
        "+0.050",
        "+1.15",
        "-0.57",
        "+0.003",
        "-0.72, +0.01, +1.40",
        "+0.73, +0.00, +1.40",  # positions
        "+0.6, +1.1",  # uav1's commanded roll, pitch [deg]
        "0.520",
        "-0.20 m/s",
        "0.2 s",  # thrust, climb rate, link age
        "0.390",
        "0.400",
        "0.500",
        "0.380",
        "0.410",
        "0.520",
    ):  # adapted parameters
        assert what in text, (what, text)
    assert "PAUSED" not in text and "latency" in text


def test_dashboard_shows_the_pause_the_keys_and_its_own_cost() -> None:
    snap = dataclasses.replace(_snapshot(), paused=True, phase="paused")
    text = _render_text(snap, [], status=DashboardStatus(keys=KEY_HELP, frame_ms=2.345, refresh_hz=10.0))
    assert "PAUSED (space resumes)" in text
    assert f"keys: {KEY_HELP}" in text
    assert "dashboard 2.3 ms/frame, at most 10 Hz" in text
    off = _render_text(snap, [], status=DashboardStatus(keys=None, keys_off="stdin is not a terminal"))
    assert "keys off: stdin is not a terminal" in off and "space" not in off
    assert "dashboard at most 10 Hz" in off  # no frame drawn yet: no cost shown, never "nan"
    assert "latency" not in text  # not measured (NaN): not shown


def test_updating_the_dashboard_never_draws(monkeypatch: pytest.MonkeyPatch) -> None:
    """The control loop only stores its snapshot; only ``draw`` (the dashboard's thread) renders."""
    calls: list[int] = []
    real = dashboard_module.render

    def counting(*args: object, **kw: object) -> object:
        calls.append(1)
        return real(*args, **kw)  # type: ignore[arg-type]  # the same arguments, passed on

    monkeypatch.setattr(dashboard_module, "render", counting)
    out = io.StringIO()
    console = Console(file=out, width=100, force_terminal=True, color_system=None)
    with Dashboard(console, keys=KEY_HELP, refresh_hz=1e-3) as dash:  # its thread waits 1000 s for a frame
        calls.clear()
        for k in range(500):
            dash.update(dataclasses.replace(_snapshot(), cycles=k))
            dash.message(f"message {k}")
        assert calls == [] and dash.frames == 0
        cost = dash.draw()
        assert len(calls) == 1 and dash.frames == 1
        assert math.isfinite(cost) and cost >= 0.0 and dash.frame_ms == cost
        assert "499 cycles" in out.getvalue() and "message 499" in out.getvalue()


def test_dashboard_thread_draws_and_stops() -> None:
    out = io.StringIO()
    console = Console(file=out, width=100, force_terminal=True, color_system=None)
    with Dashboard(console, refresh_hz=50.0) as dash:
        dash.update(_snapshot())
        deadline = time.monotonic() + 10.0
        while dash.frames == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert dash.frames >= 1
        thread = dash._thread
    assert thread is not None and not thread.is_alive()
    assert "1250 cycles" in out.getvalue()


def test_dashboard_of_a_simulated_flight_shows_its_logged_numbers(tmp_path: object) -> None:
    """``sim`` builds the same snapshot as ``fly``: the last one shows what the log's last row says."""
    from pathlib import Path

    from groundstation.sim.runner import run_simulation

    d = Path(str(tmp_path))
    path = d / "tiny.yaml"
    path.write_text(
        "name: tiny\nsegments:\n  - type: hold\n    duration_s: 1.0\n    position_m: [0.0, 0.0, 0.6]\n",
        encoding="utf-8",
    )
    setup = resolve_setup(load_pair_config("bebop2-pair"), CONTROLLER, load_mission(path))
    snaps: list[CycleSnapshot] = []
    result = run_simulation(setup, seed=0, on_cycle=snaps.append)
    s = result.series
    last = snaps[-1]
    assert len(snaps) == len(s["t_s"]) == last.cycles
    assert last.t_s == s["t_s"][-1] and last.phase == "landed"
    assert last.payload_error_m == pytest.approx(s["payload_error_norm_m"][-1], abs=1e-12)
    text = _render_text(last, [])
    assert f"payload error {last.payload_error_m:.3f} m" in text
    assert f"plan t = {s['t_s'][-1]:7.2f} s" in text and f"{len(s['t_s'])} cycles" in text
    x, y, z = (s[f"meas0_{a}_m"][-1] for a in "xyz")  # vehicle 0 as measured (the motion capture)
    assert f"{x:+.2f}, {y:+.2f}, {z:+.2f}" in text


def test_terminal_setup_says_why_there_are_no_keys() -> None:
    piped = Console(file=io.StringIO())
    tty_console = Console(file=io.StringIO(), force_terminal=True)
    r, w = os.pipe()
    master, slave = pty.openpty()
    try:
        assert terminal_setup(tty_console, no_dashboard=True, stdin_fd=slave).keys_off == "--no-dashboard"
        t = terminal_setup(piped, no_dashboard=False, stdin_fd=slave)
        assert (t.dashboard, t.keys, t.keys_off) == (False, False, "the output is not a terminal")
        t = terminal_setup(tty_console, no_dashboard=False, stdin_fd=r)
        assert (t.dashboard, t.keys, t.keys_off) == (True, False, "stdin is not a terminal")
        t = terminal_setup(tty_console, no_dashboard=False, stdin_fd=slave)
        assert (t.dashboard, t.keys) == (True, True)
    finally:
        for fd in (r, w, master, slave):
            os.close(fd)


def test_messages_are_shown_as_written() -> None:
    """A vehicle's STATUSTEXT in brackets is text, not rich markup."""
    text = _render_text(None, ["uav1: [uav1 (sysid 1)] INFO: Armed by external command"])
    assert "[uav1 (sysid 1)] INFO: Armed" in text


def test_dashboard_in_a_process_of_its_own_shows_what_it_was_sent(capfd: pytest.CaptureFixture[str]) -> None:
    """``fly``'s dashboard draws in another process: what the flight's process stores reaches it
    (here its stdout is not a terminal: it prints its last frame when it ends)."""
    with DashboardProcess(keys=KEY_HELP) as dash:
        dash.message("uav1: link up")
        dash.update(dataclasses.replace(_snapshot(), cycles=4321))
        deadline = time.monotonic() + 20.0
        while dash.sent == 0 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert dash.sent >= 1
        process = dash._process
    assert process is not None and not process.is_alive() and process.exitcode == 0
    out = capfd.readouterr().out
    assert "4321 cycles" in out and "uav1: link up" in out and f"keys: {KEY_HELP}" in out, out


def test_dashboard_warns_of_a_vehicle_at_its_tilt_limit() -> None:
    """A vehicle whose commanded tilt sat at its limit for over 10 % of the last 5 s gets one red
    line by name; below that, or not known yet, nothing."""
    text = _render_text(dataclasses.replace(_snapshot(), tilt_at_limit=(0.43, 0.02)), [], width=80)
    assert "TILT AT LIMIT uav1 43 % of the last 5 s: the loop is saturating" in text, text
    assert "uav2 2 %" not in text
    for quiet in ((0.1, 0.02), (math.nan, math.nan)):
        assert "TILT AT LIMIT" not in _render_text(dataclasses.replace(_snapshot(), tilt_at_limit=quiet), [])
