"""The interface of a multiphase formulation.

Every pass of the solvers is written once, for the generic SPH sums

    density:     rho_i = w_i W(0) + sum_j w_j W_ij + rest_i sum_b V_b W_ib
    continuity:  D rho_i / Dt = sum_j w_j (v_i - v_j) . grad W_ij
                                + rest_i sum_b V_b v_i . grad W_ib
    pressure:    a_i = -scale_i (sum_j w_j (k_i + k_j) grad W_ij
                                 + rest_i k_i sum_b V_b grad W_ib),   k = p / rho^2

over the arrays of :class:`SolverFields`. The standard formulation sets w = m, rest = rho0 and
scale = 1; the density-contrast formulation sets w = V, rest = 1 and scale = 1 / rho0 (see
:mod:`multisph.multiphase.density_contrast`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from multisph.density import summation_density


class SolverFields(NamedTuple):
    """The arrays the solver passes read, one entry per fluid particle."""

    weight: np.ndarray  # w_j, the weight of neighbour j in every sum
    density: np.ndarray  # the density the solvers keep at ``rest``
    rest: np.ndarray  # its rest value (also the weight of boundary volumes)
    scale: np.ndarray  # factor of force-per-mass terms (pressure, viscosity, tension)
    # pairs take Hu & Adams' density-weighted pressure (multisph.pressure.passes._pressure_pass)
    density_weighted: bool = False


class Formulation:
    """Provides the solver fields; computes the densities after each neighbour search."""

    name = "base"
    # whether pairs may take Hu & Adams' density-weighted pressure (interface_pressure)
    weighted_pairs = False

    def __init__(self, settings: dict) -> None:
        self.settings = settings
        # pairs take Hu & Adams' density-weighted pressure (density contrast only; the scene
        # refuses it elsewhere)
        self.density_weighted = settings.get("interface_pressure") == "hu_adams2006"

    def neighbor_weights(self, sim) -> np.ndarray:
        """The weights w_j the neighbour search sums its kernel values with."""
        raise NotImplementedError

    def update(self, sim) -> SolverFields:
        """Fields for the current particle order, and the densities from the kernel sums of
        the neighbour lists built with :meth:`neighbor_weights` (called first, every step)."""
        raise NotImplementedError

    @staticmethod
    def _density(sim, weight, rest, out) -> None:
        summation_density(weight, rest, sim.fluid_neighbors.kernel_sum,
                          sim.boundary_neighbors.kernel_sum, sim.kernel_at_zero, out)
