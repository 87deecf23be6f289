"""Implicit linear elasticity (Peer, Gissler, Band & Teschner 2018, "An implicit SPH
formulation for incompressible linearly elastic solids", Computer Graphics Forum 37(6)).

The deformation gradient with the kernel-gradient correction, F_i = sum_j V_j x_ji
(L_i grad W_ij(X))^T (their eq. 10), gives the rotation R_i of its polar decomposition (their
sec. 4.2); with R held through the step the corotated linear force f(x) is linear in the
positions, f(x + dt v) = f(x) + dt K v, and the velocities of the step solve

    (M - dt^2 K) v = M v* + dt f(x)

(their eq. 15-17; M the masses, v* the velocities after the other accelerations), matrix-free
by conjugate gradients: K v is the force of the stress of the velocity gradient
(:func:`multisph.solids.kernels.elastic_operator`), with the zero-energy springs included (held
F). M - dt^2 K is symmetric positive definite because K is the negated Hessian of a convex
quadratic energy. Clamped particles are fixed rows (Dirichlet). The pressure solve that
follows keeps the solid's volume (their incompressible solids).
"""

from __future__ import annotations

import numpy as np

from multisph.solids import kernels as k
from multisph.solids.base import ElasticMethod, conjugate_gradient


class Peer2018(ElasticMethod):
    """Implicit corotated linear elasticity by matrix-free conjugate gradients."""

    name = "peer2018"
    rotation = "deformation"
    implicit = True

    def solve(self, solids, sim, dt: float, members: np.ndarray) -> dict:
        return implicit_solve(solids, dt, members, solids.mu, solids.lam, solids.zem,
                              solids.force, self.settings, "elastic_iterations")


def implicit_solve(solids, dt: float, members: np.ndarray, mu, lam, zem, force,
                   settings: dict, figure: str) -> dict:
    """(M - dt^2 K) v = M v* + dt f on the free ``members`` (K with the Lame parameters mu,
    lam and the zero-energy stiffness zem per particle, f = ``force``); sets
    ``solids.velocity``."""
    n, dim = solids.velocity.shape
    free = members & ~solids.clamped
    if not free.any():
        return {figure: 0, "elastic_unconverged": 0}
    work_f = np.empty((n, dim, dim))
    work_p = np.empty((n, dim, dim))
    work_e = np.empty((n, dim, dim))
    out = np.empty((n, dim))
    mass = solids.mass[:, None]
    alive = solids.alive & members
    dt2 = dt * dt

    def apply(v):
        k.elastic_operator(v, solids.position, solids.rotation, solids.correction, alive,
                           solids.volume, solids.start, solids.index, solids.grad, mu, lam,
                           solids.weight, zem, solids.central, work_f, work_p, work_e, out)
        return mass * v - dt2 * out

    rhs = mass * solids.velocity + dt * force
    v, iterations, residual = conjugate_gradient(apply, rhs, solids.velocity, free,
                                                 settings["tolerance"],
                                                 settings["max_iterations"])
    solids.velocity[free] = v[free]
    return {figure: iterations, "elastic_unconverged": int(residual > settings["tolerance"])}
