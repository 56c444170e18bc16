"""The mission's events that act on the simulated physics alone, shared by ``groundstation sim``
(:class:`groundstation.sim.runner.SimFaults`) and ``groundstation sitl``
(:class:`groundstation.sim.sitl_service.SitlFaults`), which add what only they have (links,
batteries, the motion-capture stream)."""

from __future__ import annotations

from typing import Any


class WorldFaults:
    """Forwards the physical events and faults to ``world`` (a :class:`sitl.world.World`)."""

    world: Any

    def add_point_mass(self, offset_m: float, mass_kg: float) -> None:
        self.world.add_point_mass(offset_m, mass_kg)

    def set_wind(self, velocity_m_s: tuple[float, float, float], gust_std_m_s: float = 0.0) -> None:
        self.world.set_wind(velocity_m_s, gust_std_m_s)

    def set_drag_plates(
        self, enabled: bool, area_m2: float = 0.0625, drag_coefficient: float = 1.2, mass_kg: float = 0.06
    ) -> None:
        self.world.set_drag_plates(enabled, area_m2=area_m2, drag_coefficient=drag_coefficient, mass_kg=mass_kg)

    def fail_motor(self, vehicle: int, motor: int, thrust_loss: float) -> None:
        self.world.fail_motor(vehicle, motor, thrust_loss)

    def add_gust(self, velocity_m_s: tuple[float, float, float], duration_s: float) -> None:
        self.world.add_gust(velocity_m_s, duration_s)

    def snap_cable(self, cable: int) -> None:
        self.world.snap_cable(cable)

    def snag_bar(self, end: int, duration_s: float | None, release_force_n: float | None, stiffness_n_m: float) -> None:
        self.world.snag_bar(end, duration_s, release_force_n, stiffness_n_m)
