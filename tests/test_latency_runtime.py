"""The live loop latency, measured from synthetic timestamps, and the controller that follows it
(groundstation/runtime/latency.py; no clock, no socket)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from groundstation.config import load_controller, load_pair_config
from groundstation.core.controller import FormationController
from groundstation.core.types import VehicleState
from groundstation.cycle import ControlCycle
from groundstation.link.clock import TimesyncEstimator
from groundstation.log.flightlog import FlightLog
from groundstation.log.records import control_columns
from groundstation.mission import load_mission
from groundstation.runtime.flight import FlyOptions, LiveFlight
from groundstation.runtime.latency import HorizonUpdater, LatencyEstimator, LatencyFollower
from groundstation.setup import resolve_setup

TASK1 = Path(__file__).resolve().parents[1] / "missions" / "paper" / "task1.yaml"

PERIOD_S = 0.01  # 100 Hz cycles


def _cycles(est: LatencyEstimator, n: int, age_s: float, jitter_s: float = 0.0, seed: int = 0) -> None:
    """``n`` cycles whose setpoints go out ``age_s`` (+ uniform jitter) after their measurement."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        t_capture = 100.0 + k * PERIOD_S
        est.observe_cycle(t_capture, t_capture + age_s + float(rng.uniform(0.0, jitter_s)))


def test_the_latency_is_capture_to_send_plus_half_the_slower_round_trip() -> None:
    est = LatencyEstimator(min_cycles=50)
    _cycles(est, 49, age_s=0.012)
    est.observe_round_trip(0, 0.06)
    est.observe_round_trip(1, 0.20)
    assert est.latency_s is None  # not yet enough cycles
    _cycles(est, 1, age_s=0.012)
    assert est.capture_to_send_s == pytest.approx(0.012)
    assert est.link_s == pytest.approx(0.10)  # the slower link's half round trip
    assert est.latency_s == pytest.approx(0.112)
    assert "112.0 ms" in est.describe() and "link 100.0 ms" in est.describe()


def test_the_estimate_is_a_median_one_late_cycle_does_not_move_it() -> None:
    est = LatencyEstimator(window=100, min_cycles=10)
    _cycles(est, 100, age_s=0.010, jitter_s=0.004)
    est.observe_cycle(200.0, 200.5)  # one cycle half a second late
    for rtt in (0.05, 0.05, 0.9, 0.05):  # and one slow exchange
        est.observe_round_trip(0, rtt)
        est.observe_round_trip(1, rtt)
    assert est.capture_to_send_s == pytest.approx(0.012, abs=0.001)
    assert est.link_s == pytest.approx(0.025)


def test_a_clock_that_does_not_match_is_counted_not_used() -> None:
    est = LatencyEstimator(min_cycles=1)
    est.observe_cycle(10.0, 9.0)  # sent before it was captured
    est.observe_cycle(math.nan, 9.0)
    est.observe_round_trip(0, -0.1)
    est.observe_round_trip(1, None)
    assert est.rejected == 2 and est.cycles == 0
    assert est.latency_s is None and est.link_s is None


def test_no_link_round_trip_gives_no_latency() -> None:
    est = LatencyEstimator(min_cycles=1)
    _cycles(est, 10, age_s=0.01)
    est.observe_round_trip(0, 0.02)
    assert est.latency_s is None  # vehicle 1's link not measured yet


def test_timesync_gives_the_median_round_trip() -> None:
    ts = TimesyncEstimator()
    assert ts.rtt_median_s is None
    for k, rtt in enumerate((0.02, 0.30, 0.04, 0.03)):
        t = 10.0 + k
        ts.observe(t, 5.0 + k, t + rtt)
    assert ts.rtt_s == pytest.approx(0.02)
    assert ts.rtt_median_s == pytest.approx(0.035)


def test_the_controller_follows_a_measured_latency_once_it_differs() -> None:
    """Configured 49 ms, measured 150 ms: one update to the controller for 150 ms, then none while
    the measurement stays; a small change (within 15 %) does not retune; a large one does, but not
    within 2 s of the previous update."""
    preset = load_controller("adaptive")
    up = HorizonUpdater(preset, 0.0492)
    assert up.update(None, 0.0) is None
    assert up.update(0.03, 0.0) is None  # below the reference: the tuned preset, already in force
    first = up.update(0.150, 1.0)
    assert first is not None
    dc = first.params.delay_compensation
    assert dc.latency_s == pytest.approx(0.150) and dc.horizon_s == pytest.approx(0.25)
    assert first.params.kappa_d[0] == pytest.approx(0.4)
    assert "150 ms" in first.describe() and "horizon 250 ms" in first.describe()
    assert up.update(0.155, 5.0) is None  # within 15 %
    assert up.update(0.300, 2.5) is None  # too soon after the last update
    second = up.update(0.300, 3.5)
    assert second is not None and second.params.delay_compensation.latency_s == pytest.approx(0.3)
    assert up.update(0.96, 10.0) is None  # beyond what the compensation takes: keep the current
    assert up.updates == 2
    # the new parameters step on the old controller's state (what a live flight does between cycles)
    setup = resolve_setup(load_pair_config("bebop2-pair"), preset, load_mission(TASK1))
    cycle = ControlCycle(FormationController(preset, setup.vehicle_models, setup.geometry), setup.flight_plan())
    names = cycle.controller.theta_names
    for k in range(60):
        if k == 30:
            cycle.controller = FormationController(second.params, setup.vehicle_models, setup.geometry)
        t = 0.01 * k
        states = tuple(
            VehicleState(t, np.array([x, 0.0, 0.01 * k]), np.array([0.0, 0.0, 0.3]), 0.0) for x in (-0.725, 0.725)
        )
        result = cycle.step((states[0], states[1]))
        assert all(np.isfinite(c.roll_rad) and np.isfinite(c.pitch_rad) for c in result.output.commands)
    assert cycle.controller.theta_names == names
    assert result.output.telemetry.horizon_s == pytest.approx(0.4)  # 0.3 s + the 50 ms lead at half the gains


def test_the_follower_measures_only_on_the_ground_stations_clock() -> None:
    preset = load_controller("adaptive")
    lockstep = LatencyFollower(preset, 0.0492, measure=False)
    for k in range(200):
        assert lockstep.cycle(k * PERIOD_S, k * PERIOD_S + 0.2, (0.1, 0.1)) is None
    assert lockstep.estimator.cycles == 0
    fixed = LatencyFollower(load_controller("pid"), None, measure=True)
    assert fixed.updater is None
    live = LatencyFollower(preset, 0.0492, measure=True)
    updates = [live.cycle(k * PERIOD_S, k * PERIOD_S + 0.02, (0.26, 0.24)) for k in range(300)]
    got = [u for u in updates if u is not None]
    assert len(got) == 1  # once the estimate rests on 50 cycles, then the measurement holds
    assert got[0].measured_s == pytest.approx(0.02 + 0.13)
    assert got[0].params.delay_compensation.horizon_s == pytest.approx(0.25)


def test_a_live_flight_hands_the_new_controller_to_its_cycle_and_logs_it(tmp_path: Path) -> None:
    """The wiring of ``fly``: the update reaches the control cycle, the event log says what was
    measured and derived, and ``latency.json`` keeps the controller a replay steps with from then on."""
    preset = load_controller("adaptive")
    setup = resolve_setup(load_pair_config("bebop2-pair"), preset, load_mission(TASK1), simulated=False)
    flight = LiveFlight(FlyOptions(setup))
    assert flight.latency.updater is not None  # measured on the ground station's clock
    flight.cycle = ControlCycle(flight.controller, setup.flight_plan())
    flight.cycle.clock_origin_s = 100.0
    flight.cycle.cycles = 250
    flight.log = FlightLog(tmp_path / "log", control_columns(flight.controller.theta_names, truth=False), mcap=False)
    update = HorizonUpdater(preset, 0.0492).update(0.15, 0.0)
    assert update is not None
    flight._follow_latency(update, 102.5)
    assert flight.cycle.controller is flight.controller
    assert flight.controller.params.delay_compensation.horizon_s == pytest.approx(0.25)
    flight.log.close()
    events = (tmp_path / "log" / "events.log").read_text(encoding="utf-8")
    assert "measured loop latency" in events and "horizon 250 ms" in events
    (record,) = json.loads((tmp_path / "log" / "latency.json").read_text(encoding="utf-8"))
    assert record["from_cycle"] == 250 and record["t_s"] == pytest.approx(2.5)
    assert record["measured_latency_s"] == 0.15 and record["horizon_s"] == pytest.approx(0.25)
    assert record["controller"]["delay_compensation"]["latency_s"] == pytest.approx(0.15)
    lockstep = LiveFlight(FlyOptions(setup, vehicle_clock=True))
    assert lockstep.latency.updater is None and not lockstep.latency.measure
