"""Task 1 with 100 ms more command latency (a Wi-Fi link): the default controller, its delay
compensation derived from the configured latency, flies it without a crash or a limit cycle.

Measured (seed 0): 0.027 m RMS, 0.071 m max, tilt oscillation 0.02 deg; the same preset with its
fixed 50 ms / 0.1 s compensation crashes (0.75 m RMS, cable overload at 24 s). Margins: 0.075 m
RMS, 1 deg of tilt oscillation (the 1.1 Hz limit cycle of an unstable loop is 3-15 deg).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from groundstation.setup import load_setup
from groundstation.sim.runner import SimulationResult, run_simulation

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "configs" / "bebop2-pair.yaml"
TASK1 = ROOT / "missions" / "paper" / "task1.yaml"


def _fly(tmp_path: Path, *, derived: bool) -> SimulationResult:
    text = SHIPPED.read_text(encoding="utf-8")
    old = "command_latency_s: 0.03 "
    assert old in text
    cfg = tmp_path / "slow-link.yaml"
    cfg.write_text(text.replace(old, "command_latency_s: 0.13 ", 1), encoding="utf-8")
    setup = load_setup(TASK1, config=cfg, controller="adaptive")
    if not derived:  # the preset as it was: latency and horizon fixed for the 49 ms loop
        preset = setup.preset
        assert preset is not None
        dc = replace(preset.delay_compensation, horizon_from_latency=False)
        setup = replace(setup, controller=replace(preset, delay_compensation=dc))
    return run_simulation(setup, seed=0)


def _tilt_oscillation_deg(result: SimulationResult) -> float:
    """Largest spectral amplitude of the vehicles' tilt commands in 0.4-4 Hz over the evaluation
    window [deg]: a limit cycle is a sustained oscillation there."""
    s = result.series
    t0, t1 = result.metrics["evaluation_window_s"]
    m = (s["mission_t_s"] >= t0) & (s["mission_t_s"] <= t1)
    rate = 1.0 / float(np.median(np.diff(s["t_s"][m])))
    worst = 0.0
    for key in ("cmd0_u_theta_1", "cmd0_u_phi_1", "cmd1_u_theta_1", "cmd1_u_phi_1"):
        u = s[key][m] - np.mean(s[key][m])
        amp = 2.0 * np.abs(np.fft.rfft(u * np.hanning(u.size))) / (u.size / 2.0)
        f = np.fft.rfftfreq(u.size, 1.0 / rate)
        worst = max(worst, float(amp[(f >= 0.4) & (f <= 4.0)].max()))
    return worst * 15.0  # u = 1 <-> 15 deg of tilt


@pytest.mark.e2e
def test_task1_with_100_ms_more_latency_flies_with_the_derived_compensation(tmp_path: Path) -> None:
    result = _fly(tmp_path, derived=True)
    m = result.metrics
    assert not m["crashed"], m["crash_reason"]
    assert m["evaluation_covered"] > 0.99
    assert m["payload_error_norm_m"]["rms"] < 0.075, m["payload_error_norm_m"]
    assert _tilt_oscillation_deg(result) < 1.0


@pytest.mark.e2e
def test_the_fixed_compensation_of_the_49_ms_loop_does_not(tmp_path: Path) -> None:
    """What the derived one is measured against: the same flight with the preset's fixed numbers."""
    m = _fly(tmp_path, derived=False).metrics
    assert m["crashed"] or m["payload_error_norm_m"]["rms"] > 0.2, m["payload_error_norm_m"]
