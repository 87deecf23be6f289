"""The standard SPH formulation: mass-weighted sums (tutorial eq. 6, 34).

rho_i = sum_j m_j W_ij with every particle's own mass and rest density. At an interface between
phases of different rest density the sum mixes the masses of both sides, so the density (and
the pressure of the state equation) is falsified there: a light particle next to heavy ones
looks compressed (Solenthaler & Pajarola 2008, section 3). Kept as the baseline to compare with.
"""

from __future__ import annotations

import numpy as np

from multisph.multiphase.base import Formulation, SolverFields


class Standard(Formulation):
    """w = m, rest = rho0, scale = 1."""

    name = "standard"

    def neighbor_weights(self, sim) -> np.ndarray:
        return sim.state.mass

    def update(self, sim) -> SolverFields:
        s = sim.state
        scale = sim.scratch("formulation_scale", s.density)
        scale[:] = 1.0
        self._density(sim, s.mass, s.rest_density, s.density)
        return SolverFields(s.mass, s.density, s.rest_density, scale)
