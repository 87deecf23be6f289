"""The interface every surface or interfacial tension model implements."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from multisph.simulation import Simulation


class TensionModel:
    """Adds tension accelerations with the other non-pressure forces.

    Built once per simulation from the scene settings (its section, the materials and the
    ``[[interfaces]]`` table); ``add_acceleration`` adds to ``sim.state.acceleration``.
    """

    name = "none"

    def __init__(self, scene_settings: dict) -> None:
        self.scene_settings = scene_settings

    @property
    def active(self) -> bool:
        return False

    def add_acceleration(self, sim: Simulation) -> None:  # noqa: B027
        pass

    def time_step_limit(self, sim: Simulation) -> float:
        return float("inf")
