"""Normalized command -> attitude + climb rate / thrust: limits, NaN, hover thrust."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.core.command_mapping import limit_tilt, map_command, update_hover_thrust
from groundstation.core.geometry import tilt_from_roll_pitch
from groundstation.core.params import ThrustEmulation, VehicleModel
from groundstation.core.types import AutopilotKind, NonFiniteInputError

CLIMB = VehicleModel()
THRUST = VehicleModel(autopilot=AutopilotKind.THRUST, hover_thrust=0.5, min_thrust=0.1, max_thrust=0.9)
EMU = ThrustEmulation()


def test_climb_rate_mapping_values() -> None:
    m = map_command(np.array([0.5, -0.2, 0.4]), CLIMB, EMU, t_s=1.5, yaw_cmd_rad=0.3)
    c = m.command
    assert c.t_s == 1.5 and c.yaw_rad == 0.3 and c.thrust is None
    assert math.isclose(c.pitch_rad, 0.5 * math.radians(15))
    assert math.isclose(c.roll_rad, -0.2 * math.radians(15))
    assert math.isclose(c.climb_rate_m_s, 0.4 * CLIMB.max_climb_rate_m_s)
    np.testing.assert_allclose(c.u_normalized, [0.5, -0.2, 0.4])
    assert m.saturated_axes == (False, False, False)


def test_clipping_and_combined_tilt_limit() -> None:
    m = map_command(np.array([3.0, 3.0, -7.0]), CLIMB, EMU, t_s=0.0, yaw_cmd_rad=0.0)
    c = m.command
    max_tilt = math.radians(15)
    assert tilt_from_roll_pitch(c.roll_rad, c.pitch_rad) <= max_tilt + 1e-12
    assert math.isclose(tilt_from_roll_pitch(c.roll_rad, c.pitch_rad), max_tilt, rel_tol=1e-9)
    # direction of the horizontal thrust component kept: n = [s_p c_r, -s_r] before and after
    ratio_before = math.sin(max_tilt) * math.cos(max_tilt) / math.sin(max_tilt)
    ratio_after = math.sin(c.pitch_rad) * math.cos(c.roll_rad) / math.sin(c.roll_rad)
    assert math.isclose(ratio_after, ratio_before, rel_tol=1e-9)
    assert c.climb_rate_m_s == -CLIMB.max_climb_rate_m_s
    assert m.saturated_axes == (True, True, True)


def test_limit_tilt_leaves_small_commands() -> None:
    r, p, limited = limit_tilt(0.1, -0.1, 0.3)
    assert (r, p, limited) == (0.1, -0.1, False)


finite = st.floats(-1e6, 1e6)


@settings(max_examples=300, deadline=None)
@given(
    finite,
    finite,
    finite,
    st.floats(-10, 10),
    st.floats(-20, 20),
    st.floats(0.1, 0.9),
    st.floats(0.0, 0.2),
    st.sampled_from([CLIMB, THRUST]),
    st.integers(-1, 1),
)
def test_outputs_always_finite_and_in_range(
    ut: float, up: float, uz: float, yaw: float, zdot: float, hover: float, dt: float, vehicle: VehicleModel, sat: int
) -> None:
    m = map_command(
        np.array([ut, up, uz]),
        vehicle,
        EMU,
        t_s=0.0,
        yaw_cmd_rad=yaw,
        z_dot_m_s=zdot,
        hover_thrust=hover,
        dt_s=dt,
        previous_thrust_saturation=sat,
    )
    c = m.command
    max_tilt = vehicle.max_tilt_rad
    vals = [c.roll_rad, c.pitch_rad, c.yaw_rad, *c.u_normalized]
    assert all(math.isfinite(v) for v in vals)
    assert abs(c.roll_rad) <= max_tilt + 1e-12 and abs(c.pitch_rad) <= max_tilt + 1e-12
    assert tilt_from_roll_pitch(c.roll_rad, c.pitch_rad) <= max_tilt + 1e-12
    assert np.all(np.abs(c.u_normalized) <= 1.0 + 1e-12)
    assert -math.pi <= c.yaw_rad <= math.pi
    if vehicle.autopilot is AutopilotKind.THRUST:
        assert c.climb_rate_m_s is None and c.thrust is not None
        assert vehicle.min_thrust <= c.thrust <= vehicle.max_thrust
        assert EMU.hover_thrust_min <= m.hover_thrust <= EMU.hover_thrust_max
    else:
        assert c.thrust is None and c.climb_rate_m_s is not None
        assert abs(c.climb_rate_m_s) <= vehicle.max_climb_rate_m_s


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_raises(bad: float) -> None:
    with pytest.raises(NonFiniteInputError, match="u is not finite"):
        map_command(np.array([0.0, bad, 0.0]), CLIMB, EMU, t_s=0.0, yaw_cmd_rad=0.0)
    with pytest.raises(NonFiniteInputError, match="z_dot_m_s"):
        map_command(np.zeros(3), THRUST, EMU, t_s=0.0, yaw_cmd_rad=0.0, z_dot_m_s=bad)
    with pytest.raises(NonFiniteInputError, match="hover_thrust"):
        map_command(np.zeros(3), THRUST, EMU, t_s=0.0, yaw_cmd_rad=0.0, hover_thrust=bad)
    assert issubclass(NonFiniteInputError, ValueError)


def test_zero_command_gives_hover_thrust() -> None:
    m = map_command(np.zeros(3), THRUST, EMU, t_s=0.0, yaw_cmd_rad=0.0, z_dot_m_s=0.0)
    assert m.command.thrust == THRUST.hover_thrust
    assert m.command.roll_rad == 0.0 and m.command.pitch_rad == 0.0
    m = map_command(np.zeros(3), THRUST, EMU, t_s=0.0, yaw_cmd_rad=0.0, hover_thrust=0.62)
    assert math.isclose(m.command.thrust, 0.62)


def test_tilt_compensation_of_thrust() -> None:
    m = map_command(np.array([1.0, 0.0, 0.0]), THRUST, EMU, t_s=0.0, yaw_cmd_rad=0.0)
    assert math.isclose(m.command.thrust, 0.5 / math.cos(math.radians(15)))


def test_climb_rate_emulation_and_thrust_saturation() -> None:
    # climbing command with zero vertical speed: a_z = c / tau_z
    m = map_command(np.array([0.0, 0.0, 0.5]), THRUST, EMU, t_s=0.0, yaw_cmd_rad=0.0)
    a_z = min(0.5 * THRUST.max_climb_rate_m_s / EMU.tau_z_s, EMU.max_vertical_acc_m_s2)
    assert math.isclose(m.command.thrust, 0.5 * (9.81 + a_z) / 9.81)
    m = map_command(np.array([0.0, 0.0, 1.0]), THRUST, EMU, t_s=0.0, yaw_cmd_rad=0.0, z_dot_m_s=-5.0, hover_thrust=0.85)
    assert m.command.thrust == THRUST.max_thrust and m.thrust_saturation == 1 and m.saturated_axes[2]


def test_hover_thrust_adapts_to_payload_weight() -> None:
    """Vertical plant z_dd = g (thrust / T_true - 1): the estimate converges to the true hover thrust."""
    t_true = 0.68  # vehicle + half the task-5 payload
    hover = THRUST.hover_thrust
    z_dot, sat, dt = 0.0, 0, 0.01
    for _ in range(3000):
        m = map_command(
            np.zeros(3),
            THRUST,
            EMU,
            t_s=0.0,
            yaw_cmd_rad=0.0,
            z_dot_m_s=z_dot,
            hover_thrust=hover,
            dt_s=dt,
            previous_thrust_saturation=sat,
        )
        hover, sat = m.hover_thrust, m.thrust_saturation
        z_dot += dt * 9.81 * (m.command.thrust / t_true - 1.0)
    assert abs(hover - t_true) < 0.005
    assert abs(z_dot) < 0.01


def test_hover_thrust_anti_windup() -> None:
    assert update_hover_thrust(0.5, 1.0, 0.1, EMU, previous_thrust_saturation=1) == 0.5
    assert update_hover_thrust(0.5, -1.0, 0.1, EMU, previous_thrust_saturation=-1) == 0.5
    assert update_hover_thrust(0.5, -1.0, 0.1, EMU, previous_thrust_saturation=1) < 0.5
    assert update_hover_thrust(0.5, 100.0, 10.0, EMU) == EMU.hover_thrust_max
    assert update_hover_thrust(0.5, 1.0, 0.0, EMU) == 0.5
