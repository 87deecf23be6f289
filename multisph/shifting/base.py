"""The interface every particle-shifting model implements."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from multisph.simulation import Simulation


class ShiftingModel:
    """Moves particles off the flow's path lines to keep their distribution regular.

    ``shift`` runs in the position update, before x += dt v, on the neighbour lists of the step
    that just ended; it may correct the velocities to the shifted positions.
    """

    name = "base"

    def __init__(self, settings: dict) -> None:
        self.settings = settings

    def shift(self, sim: Simulation, dt: float) -> None:  # noqa: B027
        pass


class NoShifting(ShiftingModel):
    """Particles move with the flow (the default)."""

    name = "none"
