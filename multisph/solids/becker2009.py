"""Corotated SPH with explicit stress (Becker, Ihmsen & Teschner 2009, "Corotated SPH for
deformable solids", Eurographics Workshop on Natural Phenomena).

Per particle, the rotation R_i of the polar decomposition of the moment matrix
A_i = sum_j V_j W(X_ij) x_ji X_ji^T (their eq. 5), the displacement gradient of the unrotated
displacements, grad u_i = R_i^T F_i - I (their eq. 4 with R_i^T x_ji - X_ji), the linear
(Cauchy) strain eps_i = sym(grad u_i) and Hooke's stress sigma_i = 2 mu eps_i + lambda tr(eps_i)
I (their eq. 6-7), rotated back, P_i = R_i sigma_i, and the pair forces of
:func:`multisph.solids.kernels.elastic_forces` (their eq. 8-9 in the energy form, which
conserves momentum). Unlike the paper, the kernel gradients carry the correction of Bonet &
Lok 1999, so that a free surface carries the stress of its strain (a beam's outer fibres bend
with their true stiffness).

The force is explicit: the step is limited to 0.4 d / c_p (d the particle spacing,
c_p = sqrt((lambda + 2 mu (1 + zero_energy)) / rho0) the pressure-wave speed with the
zero-energy springs), the CFL condition of the elastic waves.
"""

from __future__ import annotations

import numpy as np

from multisph.solids.base import ElasticMethod, lame_parameters


class Becker2009(ElasticMethod):
    """Explicit corotated linear elasticity."""

    name = "becker2009"
    rotation = "moment"
    implicit = False

    def time_step_limit(self, sim, material: dict) -> float:
        el = material["elastic"]
        mu, lam = lame_parameters(el["youngs_modulus"], el["poisson_ratio"])
        stiffness = lam + 2.0 * mu + 2.0 * el["zero_energy"] * el["youngs_modulus"]
        return 0.4 * sim.particle_diameter / float(np.sqrt(stiffness / material["density"]))
