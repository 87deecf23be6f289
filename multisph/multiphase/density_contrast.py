"""Density contrast SPH (Solenthaler & Pajarola 2008, "Density contrast SPH interfaces", SCA).

The number density delta_i = sum_j W_ij (their eq. 3) counts neighbours regardless of their
phase, and the adapted density is rho~_i = m_i delta_i (eq. 4), so a particle's density depends
on its own mass only and stays at rest density on either side of an interface. Pressure follows
from rho~_i and the particle's own rest density, and the forces are (eq. 6 and 8)

    F_i^p = -sum_j (p_j / delta_j^2 + p_i / delta_i^2) grad W_ij,
    F_i^v = (1 / delta_i) sum_j ((mu_i + mu_j) / 2) (1 / delta_j) (v_j - v_i) lap W_ij.

All phases share the particle volume V = m_i / rho0_i, so with the relative density
r_i = rho~_i / rho0_i = V delta_i these become the standard equations written for r:

    r_i = V W(0) + V sum_j W_ij + sum_b V_b W_ib         (boundary volumes, Akinci et al. 2012)
    a_i = F_i^p / m_i = -(1 / rho0_i) sum_j V (k_i + k_j) grad W_ij,  k = p / r^2,

i.e. the single-phase passes with weights w = V, rest value 1 and the force-per-mass terms
scaled by 1 / rho0_i. That is what this class provides; the implicit solvers (DFSPH) then keep
r_i = 1 for every phase, which is the density-contrast formulation inside the implicit solver
that the tutorial describes (section 6.1). The viscosity of eq. 8 is evaluated with Morris'
gradient form of the Laplacian (Morris et al. 1997, eq. 8) on the same volumes.

``[multiphase] interface_pressure = "hu_adams2006"`` replaces the pair's p_i + p_j (eq. 6) by
Hu & Adams' (2006, J. Comput. Phys. 213, eq. 9) inter-particle pressure
2 (rho0_j p_i + rho0_i p_j) / (rho0_i + rho0_j): a light particle next to heavy ones then feels
its own pressure, not theirs, so the pressure stays continuous across an interface instead of
bending over a support radius (measured on the two-layer tanks, tests/multiphase). Equal
densities give eq. 6 back. The DFSPH factor follows the changed operator; the conjugate-gradient
path, which needs a symmetric operator, does not take it.
"""

from __future__ import annotations

import numpy as np

from multisph.multiphase.base import Formulation, SolverFields


class DensityContrast(Formulation):
    """w = V, rest = 1, scale = 1 / rho0."""

    name = "density_contrast"
    weighted_pairs = True

    def neighbor_weights(self, sim) -> np.ndarray:
        self._weight = weight = sim.scratch("formulation_volume", sim.state.density)
        weight[:] = sim.particle_volume
        return weight

    def update(self, sim) -> SolverFields:
        s = sim.state
        weight = self._weight  # filled by neighbor_weights for this step's particles
        ones = sim.scratch("formulation_ones", s.density)
        ones[:] = 1.0
        scale = sim.scratch("formulation_scale", s.density)
        np.divide(1.0, s.rest_density, out=scale)
        relative = sim.scratch("relative_density", s.density)
        self._density(sim, weight, ones, relative)
        np.multiply(relative, s.rest_density, out=s.density)  # rho~ = m delta = rho0 r
        return SolverFields(weight, relative, ones, scale, self.density_weighted)
