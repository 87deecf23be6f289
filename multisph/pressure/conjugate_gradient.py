"""DFSPH's pressure solves by preconditioned conjugate gradients (``[pressure] solver = "dfsph"``,
``linear_solver = "cg"``): the divergence-free and constant-density equations of Bender &
Koschier 2017 for sources of both signs, with the DFSPH factor as Jacobi preconditioner.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from multisph.density import density_change
from multisph.pressure.passes import add_pressure_acceleration

if TYPE_CHECKING:
    from multisph.simulation import Simulation


def solve_conjugate_gradient(sim: Simulation, dt: float, use_density: bool, tolerance: float,
                             total: np.ndarray, min_iterations: int,
                             max_iterations: int) -> tuple[int, float]:
    """One DFSPH solve (constant density with ``use_density``, else divergence-free) for
    k = p / rho^2 by preconditioned conjugate gradients; returns (iterations, mean relative
    error). The solution is added to ``total`` (k of this solve so far, the warm start) and its
    pressure acceleration to the velocities.

    Without clamping the pressure equation M k = s / dt^2 is linear, with M k =
    (D rho / Dt of the velocity change dt G k) / dt and G the pressure acceleration of
    :func:`add_pressure_acceleration`; M is symmetric positive semi-definite for equal
    weights w (single phase, or any phases in the density-contrast formulation). The
    Jacobi iteration of DFSPH damps smooth pressure modes (a vortex, a closed
    box) only very slowly, and without clamping it was measured to diverge; CG with the
    DFSPH factor alpha as Jacobi preconditioner converges in a few tens of iterations. The
    velocity is updated once, with the converged stiffness. There is no free surface in
    such problems, so the few-neighbour rule of the divergence source is not applied.

    In a fully periodic domain without walls a uniform stiffness moves no particle (the
    symmetric pressure force of a constant field is the small shifting term 2 k sum grad W),
    and no motion changes the mean density of a fixed volume: M is (nearly) singular with
    the constant vector as null space, and the mean of the source cannot be removed. CG then
    chased that mean with stiffnesses of 1e4 and flipped a Taylor-Green vortex in one step.
    There CG runs on P M P with P the projection onto zero mean (source, operator output and
    preconditioned residual), the standard treatment of a pure-Neumann Poisson problem:
    pressure is defined up to a constant, and the solver removes density deviations from
    the mean.
    """
    s = sim.state
    f = sim.fields
    pairs = sim.pair_arrays()
    n = s.count
    velocity_change = sim.scratch("cg_velocity", s.velocity)
    change = sim.scratch("cg_change", s.density)
    # the walls keep their velocities within the solve: the operator's velocity change is the
    # fluid's alone
    still = np.zeros_like(sim.boundary.velocity)

    # the sums are exact (correctly rounded, independent of the order of their terms), so the
    # iterations are the same bits on any number of MPI processes (multisph.parallel); under
    # MPI they run over the owned particles, and the ghosts' rows of what the passes read come
    # from their owners
    owned = sim.owned_count
    total_count = sim.particle_count

    def dot(a, b) -> float:
        return sim.exact_sum(a[:owned] * b[:owned])

    def mean(a) -> float:
        return sim.exact_sum(a[:owned]) / max(total_count, 1)

    def operator(k):
        velocity_change[:] = 0.0
        sim.halo_refresh(k)
        add_pressure_acceleration(k, f.weight, f.rest, f.scale, *pairs, -dt,
                                  velocity_change)
        sim.halo_refresh(velocity_change)
        density_change(velocity_change, f.weight, f.rest, *pairs, still, change)
        return change / dt

    density_change(s.velocity, f.weight, f.rest, *pairs, sim.boundary.velocity, change)
    source = dt * change.astype(np.float64)
    if use_density:
        source += f.density - f.rest
    enclosed = sim.boundary.position.shape[0] == 0 and all(sim.periodic[:sim.dim])

    def project(a):  # P: onto zero mean where the constant is a null vector, else identity
        return a - mean(a) if enclosed else a

    source = project(source)
    inverse_rest = 1.0 / f.rest.astype(np.float64)
    residual = source / dt**2
    error = mean(np.abs(source) * inverse_rest)
    k = np.zeros(n)
    z = project(s.dfsph_factor * residual)
    direction = z.copy()
    rz = dot(residual, z)
    iterations = 0
    while ((error > tolerance or iterations < min_iterations)
           and iterations < max_iterations and rz > 0.0):
        m_direction = project(operator(direction.astype(s.density.dtype))
                              .astype(np.float64))  # P M P
        curvature = dot(direction, m_direction)
        if curvature <= 0.0:
            break
        step = rz / curvature
        k += step * direction
        residual -= step * m_direction
        error = mean(np.abs(residual) * dt**2 * inverse_rest)
        z = project(s.dfsph_factor * residual)
        rz_next = dot(residual, z)
        direction = z + (rz_next / rz) * direction
        rz = rz_next
        iterations += 1
    k_typed = k.astype(s.density.dtype)
    sim.halo_refresh(k_typed)
    add_pressure_acceleration(k_typed, f.weight, f.rest, f.scale, *pairs, dt, s.velocity)
    sim.halo_refresh(s.velocity)
    total += k_typed
    return iterations, error
