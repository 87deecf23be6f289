"""The interface of a pressure solver."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from multisph.simulation import Simulation


class PressureSolver:
    """One time step of a pressure solver; see :class:`multisph.pressure.wcsph.WCSPH`."""

    name = "base"

    def __init__(self, settings: dict) -> None:
        self.settings = settings
        self.clamp_negative = bool(settings.get("clamp_negative", True))

    def prepare(self, sim: Simulation) -> None:
        """Quantities that depend on positions only (after every neighbour search)."""
        sim.compute_density()

    def step(self, sim: Simulation) -> dict:
        """Advance ``sim`` by one time step; return per-step figures (iterations...)."""
        raise NotImplementedError

    def time_step_limit(self, sim: Simulation) -> float:
        return float("inf")
