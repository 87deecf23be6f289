"""The interface every viscosity model implements."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from multisph.simulation import Simulation


class ViscosityModel:
    """A viscosity method: adds to accelerations and/or corrects velocities.

    ``add_acceleration`` runs with the other non-pressure forces; ``correct_velocity`` runs after
    the pressure solve (XSPH-style smoothing). Both default to doing nothing. A model that
    couples the fluid to walls reads each boundary particle's wall condition from
    ``sim.boundary.no_slip`` (from the scene's ``[[boundaries]] wall`` and ``wall_faces``,
    whose default is ``[viscosity] boundary``).
    """

    name = "base"

    def __init__(self, settings: dict) -> None:
        self.settings = settings

    def add_acceleration(self, sim: Simulation) -> None:  # noqa: B027
        pass

    def correct_velocity(self, sim: Simulation) -> None:  # noqa: B027
        pass

    def time_step_limit(self, sim: Simulation) -> float:
        return float("inf")
