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
:func:`multisph.operators.add_pressure_acceleration`: a_ii is (dt^2 times) the inverse DFSPH
factor of Bender & Koschier 2017 eq. 11, which is exactly the diagonal of A for this
pressure force (:func:`multisph.operators.dfsph_factor`), and the velocities carry the
pressure acceleration of the current iterate, so rho_i^l is one continuity pass. The only
differences from DFSPH's constant-density solver are IISPH's: no divergence-free solve,
omega = 0.5, and the clamp p >= 0 on the pressure itself rather than on each iteration's
source (clamp_negative = false drops it for closed and periodic domains). Multiphase: the
passes read the formulation's fields (:mod:`multisph.multiphase`), so IISPH runs the density-
contrast formulation like DFSPH.
"""

from __future__ import annotations

import numba as nb

from multisph.operators import FASTMATH, _density_change, pressure_passes
from multisph.pressure.dfsph import DFSPH


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def iisph_jacobi_update(velocity, density, mass, rest_density, factor, f_start, f_end, f_index,
                        f_grad, b_volume, b_start, b_end, b_index, b_grad, dt, clamp_negative,
                        relaxation, stiffness, change):
    """One relaxed Jacobi sweep of IISPH (Ihmsen et al. 2014, eq. 13-14) in k = p / rho^2.

    The residual rho0_i - rho_i^l with rho_i^l = rho_i + dt D rho_i / Dt of the current
    velocities; k_i += omega residual alpha_i / dt^2 (alpha_i = 1 / a_ii up to dt^2), clamped
    at k_i >= 0 when ``clamp_negative``. ``change`` receives the change of k_i, ``stiffness``
    the new k_i. Returns the mean relative compression (the mean |error| when not clamped).
    """
    n = velocity.shape[0]
    error = 0.0
    scale = relaxation / (dt * dt)
    for i in nb.prange(n):
        rate = _density_change(i, velocity, mass, rest_density, f_start, f_end, f_index, f_grad,
                               b_volume, b_start, b_end, b_index, b_grad)
        compression = density[i] + dt * rate - rest_density[i]  # rho_i^l - rho0_i
        k = stiffness[i] + compression * factor[i] * scale
        if clamp_negative:
            if k < 0.0:
                k = 0.0
            if compression > 0.0:
                error += compression / rest_density[i]
        else:
            error += abs(compression) / rest_density[i]
        change[i] = k - stiffness[i]
        stiffness[i] = k
    return error / max(n, 1)


class IISPH(DFSPH):
    """Implicit incompressible SPH: relaxed Jacobi (omega = 0.5) on the pressure Poisson
    equation, pressures clamped at zero, warm-started with half the last step's."""

    name = "iisph"

    def __init__(self, settings: dict) -> None:
        super().__init__({**settings, "relaxation": settings.get("relaxation") or 0.5})
        self.divergence_solver = False

    def _solve_pressure(self, sim, dt: float) -> tuple[int, float]:
        s, f = sim.state, sim.fields
        pairs = sim.pair_arrays()
        accelerate = pressure_passes(f).accelerate
        k = s.density_stiffness
        if self.warm_start:
            k *= 0.5  # p_i^0 = 0.5 p_i(t - dt), Ihmsen et al. 2014 sec. 3.3
            accelerate(k, f.weight, f.rest, f.scale, *pairs, dt, s.velocity)
        else:
            k[:] = 0.0
        wall = sim.wall_pressure  # the wall pressures follow the iterate (adami2012)
        wall.start(sim, k, dt, s.velocity, hydrostatic=True)
        change = sim.scratch("iisph_change", k)
        iterations = 0
        while True:
            error = iisph_jacobi_update(s.velocity, f.density, f.weight, f.rest, s.dfsph_factor,
                                        *pairs, dt, self.clamp_negative, self.relaxation, k,
                                        change)
            # the velocities now lag the pressures by this sweep's change: apply it
            accelerate(change, f.weight, f.rest, f.scale, *pairs, dt, s.velocity)
            wall.update(sim, k, dt, s.velocity)
            iterations += 1
            converged = error <= self.max_density_error and iterations >= self.min_iterations
            if converged or iterations >= self.max_iterations:
                return iterations, error

    def step(self, sim) -> dict:
        s = sim.state
        s.divergence_stiffness[:] = 0.0
        with sim.timer("other"):
            sim.non_pressure_acceleration()
            dt = sim.choose_time_step()
            sim.add_acceleration(dt)  # v* = v + dt a_nonpressure
        with sim.timer("pressure"):
            iterations, error = self._solve_pressure(sim, dt)
            # p = k rho^2 in the formulation's density
            s.pressure[:] = s.density_stiffness
            s.pressure *= sim.fields.density
            s.pressure *= sim.fields.density
        with sim.timer("other"):
            sim.viscosity.correct_velocity(sim)
        sim.advance_positions(dt)
        return {"pressure_iterations": iterations, "divergence_iterations": 0,
                "density_error": error, "converged": error <= self.max_density_error}
