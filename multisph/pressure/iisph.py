"""Implicit incompressible SPH (Ihmsen, Cornelis, Solenthaler, Horvath & Teschner 2014, IEEE
TVCG 20(3), "Implicit Incompressible SPH").

One pressure Poisson equation per step, from the continuity equation of the predicted
velocities (their eq. 4-9):

    A p = rho0 - rho_i^adv,   rho_i^adv = rho_i + dt sum_j m_j (v*_i - v*_j) . grad W_ij,

with v* = v + dt a_nonpressure, solved by relaxed Jacobi (their eq. 13-14):

    p_i <- max(0, p_i + omega (rho0 - rho_i^l) / a_ii),   omega = 0.5,

where rho_i^l is the density predicted with the current pressures and a_ii the diagonal of A.
Pressures start from half the last step's (their sec. 3.3: p_i^0 = 0.5 p_i(t - dt)), and the
iteration stops when the mean compression is below ``max_density_error`` percent, after at
least ``min_iterations`` (2) iterations.

Written on the same passes as DFSPH, in the stiffness k = p / rho^2 of
:func:`multisph.pressure.passes.add_pressure_acceleration`: a_ii is (dt^2 times) the inverse DFSPH
factor of Bender & Koschier 2017 eq. 11, which is exactly the diagonal of A for this
pressure force (:func:`multisph.pressure.passes.dfsph_factor`), and the velocities carry the
pressure acceleration of the current iterate, so rho_i^l is one continuity pass. The only
differences from DFSPH's constant-density solver are IISPH's: no divergence-free solve,
omega = 0.5, and the clamp p >= 0 on the pressure itself rather than on each iteration's
source (clamp_negative = false drops it for closed and periodic domains). Multiphase: the
passes read the formulation's fields (:mod:`multisph.multiphase`), so IISPH runs the density-
contrast formulation like DFSPH.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from multisph.density import particle_density_change
from multisph.kernels import FASTMATH
from multisph.pressure.dfsph import DFSPH
from multisph.pressure.passes import pressure_passes

if TYPE_CHECKING:
    from multisph.simulation import Simulation


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def iisph_jacobi_update(velocity, density, weight, rest, factor, f_start, f_end, f_index,
                        f_grad, b_volume, b_start, b_end, b_index, b_grad, b_velocity, dt,
                        clamp_negative, relaxation, p_over_rho2, change, errors):
    """One relaxed Jacobi sweep of IISPH (Ihmsen et al. 2014, eq. 13-14) in k = p / rho^2.

    The residual rest_i - rho_i^l with rho_i^l = rho_i + dt D rho_i / Dt of the current
    velocities; k_i += omega residual alpha_i / dt^2 (alpha_i = 1 / a_ii up to dt^2), clamped
    at k_i >= 0 when ``clamp_negative``. ``change`` receives the change of k_i, ``p_over_rho2``
    the new k_i, ``errors`` every particle's relative compression (|error| when not clamped),
    whose mean the solve checks as an exact sum.
    """
    n = velocity.shape[0]
    scale = relaxation / (dt * dt)
    for i in nb.prange(n):
        rate = particle_density_change(i, velocity, weight, rest, f_start, f_end, f_index,
                                       f_grad, b_volume, b_start, b_end, b_index, b_grad,
                                       b_velocity)
        compression = density[i] + dt * rate - rest[i]  # rho_i^l - rest_i
        k = p_over_rho2[i] + compression * factor[i] * scale
        if clamp_negative:
            if k < 0.0:
                k = 0.0
            errors[i] = max(compression, 0.0) / rest[i]
        else:
            errors[i] = abs(compression) / rest[i]
        change[i] = k - p_over_rho2[i]
        p_over_rho2[i] = k


class IISPH(DFSPH):
    """Implicit incompressible SPH: relaxed Jacobi (omega = 0.5) on the pressure Poisson
    equation, pressures clamped at zero, warm-started with half the last step's."""

    name = "iisph"
    scene_keys = {
        "min_iterations": ("int", 2, (0, 10_000), "Fewest iterations of the pressure solve."),
        "max_iterations": ("int", 100, (1, 10_000), (
            "Most iterations. A solve that stops here above its tolerance is counted in "
            "`log.csv` (`unconverged_solves`) and warned about.")),
        "max_density_error": ("float", 0.05, "positive",  # mean compression, percent
                              "Tolerance: the mean compression in percent."),
        "warm_start": ("bool", True, None,
                       "Start from half the last step's pressures (Ihmsen et al. 2014, sec. 3.3)."),
        "relaxation": ("float", 0.5, (0.05, 1.0),  # omega of the relaxed Jacobi iteration
                       "omega of the relaxed Jacobi iteration (Ihmsen et al. 2014, eq. 13-14)."),
        "iteration_target": DFSPH.scene_keys["iteration_target"],
    }
    weighted_pairs_unclamped = False
    wall_pressure_unclamped = True  # its unclamped path is Jacobi too

    def __init__(self, settings: dict) -> None:
        super().__init__({**settings, "relaxation": settings.get("relaxation") or 0.5})
        self.divergence_solver = False
        self.linear_solver = "jacobi"

    def _iterate(self, sim: Simulation, dt: float) -> tuple[int, float]:
        """Relaxed Jacobi sweeps from the warm start until the mean compression is within
        tolerance; returns (iterations, error)."""
        s, f = sim.state, sim.fields
        pairs = sim.pair_arrays()
        accelerate = pressure_passes(f).accelerate
        k = s.density_stiffness
        if self.warm_start:
            k *= 0.5  # p_i^0 = 0.5 p_i(t - dt), Ihmsen et al. 2014 sec. 3.3
            accelerate(k, f.weight, f.rest, f.scale, *pairs, dt, s.velocity)
            sim.bodies.react(sim, k, dt)
            sim.halo_refresh(s.velocity)
        else:
            k[:] = 0.0
        sim.bodies.extend_factor(sim)  # strong coupling: the bodies' response (once a step)
        wall = sim.wall_pressure  # the wall pressures follow the iterate (adami2012)
        wall.start(sim, k, dt, s.velocity, hydrostatic=True)
        change = sim.scratch("iisph_change", k)
        errors = sim.work_array("pressure_errors", (s.count,), np.float64)
        iterations = 0
        while True:
            error = iisph_jacobi_update(s.velocity, f.density, f.weight, f.rest, s.dfsph_factor,
                                        *pairs, sim.boundary.velocity, dt, self.clamp_negative,
                                        self.relaxation, k, change, errors)
            error = sim.exact_sum(errors[:sim.owned_count]) / max(sim.particle_count, 1)
            sim.halo_refresh(change, k)  # the neighbours' change, then the velocities
            # the velocities now lag the pressures by this sweep's change: apply it
            accelerate(change, f.weight, f.rest, f.scale, *pairs, dt, s.velocity)
            sim.bodies.react(sim, change, dt)
            sim.halo_refresh(s.velocity)
            wall.update(sim, k, dt, s.velocity)
            iterations += 1
            converged = error <= self.max_density_error and iterations >= self.min_iterations
            if converged or iterations >= self.max_iterations:
                return iterations, error

    def solve_pressure(self, sim: Simulation, dt: float) -> dict:
        """The pressure Poisson equation of the predicted velocities v* = v + dt a_nonpressure;
        p = k rho^2."""
        s = sim.state
        iterations, error = self._iterate(sim, dt)
        self.follow_convergence(sim, dt, iterations, error <= self.max_density_error)
        # p = k rho^2 in the formulation's density
        s.pressure[:] = s.density_stiffness
        s.pressure *= sim.fields.density
        s.pressure *= sim.fields.density
        return {"pressure_iterations": iterations, "density_error": error,
                "converged": error <= self.max_density_error}
