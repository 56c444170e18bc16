"""Test-session setup: how the suite splits over two processes (``pytest -n 2 --dist loadgroup``).

Every test file that opens sockets, runs a live loop against the wall clock or starts processes
(loopback MAVLink and NatNet on fixed ports, the built-in SITL, ``fly``) runs in one process,
one test after another, as it does without ``-n``. The files below only compute (the pure core,
the simulator, missions, logs on disk); each goes to a process as a whole, so that its
module-level fixtures (the paper missions flown once) are built once. A new file runs with the
serial group until it is listed here.
"""

from __future__ import annotations

import pytest

COMPUTE_ONLY = frozenset(
    {
        "test_airframes.py",
        "test_cli.py",
        "test_core_adaptive.py",
        "test_core_command_mapping.py",
        "test_core_compensator.py",
        "test_core_controller.py",
        "test_core_disturbance.py",
        "test_core_estimator.py",
        "test_core_formation.py",
        "test_core_geometry.py",
        "test_core_kinematic.py",
        "test_core_latency.py",
        "test_core_params.py",
        "test_core_pid.py",
        "test_core_quaternion.py",
        "test_core_scaling.py",
        "test_core_shaping.py",
        "test_core_validation.py",
        "test_e2e_paper_missions.py",
        "test_flightplan.py",
        "test_frames.py",
        "test_generate.py",
        "test_identify.py",
        "test_identify_fit.py",
        "test_identify_fragment.py",
        "test_latency_e2e.py",
        "test_latency_setup.py",
        "test_link_messages.py",
        "test_log_reader.py",
        "test_metrics.py",
        "test_mission_checks.py",
        "test_mission_loader.py",
        "test_mission_paper.py",
        "test_mission_trajectories.py",
        "test_operator_sim.py",
        "test_replay.py",
        "test_schema_build.py",
        "test_setup.py",
        "test_sitl_crashes.py",
        "test_sitl_faults.py",
        "test_sitl_identification.py",
        "test_sitl_rotations.py",
        "test_sitl_sensors.py",
        "test_sitl_world.py",
    }
)
"""Test files that neither open sockets nor race the wall clock (safe beside another process)."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        name = item.path.name
        item.add_marker(pytest.mark.xdist_group(name if name in COMPUTE_ONLY else "serial"))
