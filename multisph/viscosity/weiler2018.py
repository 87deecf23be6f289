"""Implicit viscosity of Weiler, Koschier, Brand & Bender 2018, "A Physically Consistent
Implicit Viscosity Solver for SPH Fluids" (Computer Graphics Forum 37(2)), the method for
highly viscous fluids of the SPH tutorial (Koschier, Bender, Solenthaler & Teschner 2019).

The velocity Laplacian of Weiler et al. 2018 (the one of their viscosity force)

    (grad^2 v)_i = 2 (d + 2) sum_j (m_j / rho_j) (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) grad W_ij,

d the dimension, h the smoothing length, gives the viscous acceleration
a_i = (1 / rho_i) sum_j ... with the pair viscosity mu_ij = (mu_i + mu_j) / 2, mu = rho0 nu per
particle (the arithmetic mean of Morris et al. 1997, eq. 8, as in ``morris1997``; Weiler et
al. 2018 let mu vary in space for melting). The operator projects v_ij on x_ij, so a
rigid rotation feels no viscosity and each pair's force acts along x_ij: the pair forces are
equal and opposite and conserve linear and angular momentum.

On a square or cubic lattice at the default support the projected form's shear viscosity
depends on the direction (0.65 nu along a lattice axis, 1.33 nu along a diagonal in 2D; their
mean is nu). ``implicit_laplacian = "morris1997"``, the default, integrates Morris et al.'s
form (x_ij . grad W_ij) v_ij instead (factor 2), which is within 3 % (2D) and 5 % (3D) of nu
in both directions but damps rigid rotation (docs/methods.md); ``"weiler2018"`` selects the
paper's projected form.

The velocities are integrated implicitly (backward Euler, as in the paper):

    (I - dt A) v_new = v*,   (A v)_i = the acceleration above for the velocity field v,

so the step is stable for any dt, where the explicit step needs dt <= 0.125 h^2 / nu (Morris et
al. 1997, eq. 11). Each row i is multiplied by the mass m_i = w_i / s_i of the formulation
(weights w and force scales s of :mod:`multisph.multiphase`): M A is then symmetric and negative
semi-definite (each pair adds -c_ij (x_ij x_ij^T) blocks with c_ij = c_ji >= 0), so
(M - dt M A) is symmetric positive definite for any density ratio, and conjugate gradients
solve it, in the variable u = M^(1/2) v (whose residual norm is the kinetic-energy norm of the
velocity error), with the paper's block-Jacobi preconditioner (the inverse of each particle's
d x d diagonal block), written here rather than taken from SciPy so that its dot products are
exact sums (:mod:`multisph.parallel.reduction`): the iterations are then the same bits on any
number of threads and MPI processes. The solve starts from v* + dt a_prev, the viscous
acceleration of the particle's last step (the paper warm-starts with the last solution;
a field of the particle state, reordered with the particles).

The new velocity is applied as v = v* + dt A v_new, one more operator pass: with the pair
forces of A that conserves momentum to round-off whether or not the solve met its tolerance,
and differs from v_new by the residual over the mass.

Walls (boundary particles enter the sum with their volume, as in the paper's boundary term): a
boundary particle b with ``no_slip[b]`` adds the term of a particle of mass rho0_i V_b, density
rho0_i and the fluid's viscosity whose velocity is the extrapolation of Morris et al. 1997
(sec. 3.3), v_ib = beta v_i, beta = min(1.5, 1 + d_b / d_i), so that the velocity vanishes on
the wall plane (``morris1997`` does the same); free-slip walls add no term (no shear stress
across the wall).

Where in the step: after the pressure solve (``correct_velocity``), on the projected
velocities, with the step's own dt (``sim.dt``, chosen just before). Two reasons. With the solve
before the pressure solve, the projection of each step's v + dt g is what moves the particles:
a block at rest on a floor gets the dam-break velocity field of its free sides, O(g dt), every
step, whatever the viscosity; a 20 x 20 block at nu = 100 m^2/s then loses 15 % of its height
in 0.5 s at the CFL step, and 0.7 % with the solve after the pressure solve (docs/methods.md).
And SPlisHSPlasH's placement, inside the non-pressure forces with the last step's size and
(v_new - v) / dt_last added to the accelerations, scales the implicit change by dt / dt_last,
which is no longer unconditionally stable for a step more than twice the last. The price: the
velocity that moves the particles is not exactly divergence-free; the next step's pressure
solve removes the density error this leaves. The CFL step is chosen before the solve, which
only removes kinetic energy (A is negative semi-definite in the mass norm). There is no viscous
time-step limit.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from multisph.fields import ParticleField
from multisph.geometry import minimum_image, pair_r2, wall_pair
from multisph.kernels import FASTMATH
from multisph.viscosity.base import ViscosityModel
from multisph.viscosity.morris1997 import no_slip_extrapolation

if TYPE_CHECKING:
    from multisph.simulation import Simulation


LAPLACIANS = ("weiler2018", "morris1997")


def laplacian_factor(dim: int) -> float:
    """2 (d + 2): the factor of the Laplacian of Weiler et al. 2018 in d dimensions,
    which makes the projected pair sum the velocity Laplacian of a divergence-free field."""
    return 2.0 * (dim + 2)


@nb.njit(cache=True, inline="always")
def add_pair_block(block, position, i, other, j, grad, s, period, coefficient, projected):
    """block_i += coefficient grad W_ij x_ij^T (``projected``: Weiler et al. 2018) or
    coefficient (x_ij . grad W_ij) I (Morris et al. 1997), x_ij = position_i - other_j."""
    dim = position.shape[1]
    if projected:
        for c in range(dim):
            d = minimum_image(position[i, c] - other[j, c], period[c])
            for a in range(dim):
                block[i, a, c] += coefficient * grad[s, a] * d
    else:
        dot = 0.0
        for c in range(dim):
            dot += minimum_image(position[i, c] - other[j, c], period[c]) * grad[s, c]
        for a in range(dim):
            block[i, a, a] += coefficient * dot


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def viscous_blocks(position, per_density, volume, mu, f_start, f_end, f_index, f_grad,
                   b_position, b_volume, b_normal, b_depth, b_start, b_end, b_index, b_grad,
                   b_no_slip, smoothing_length, spacing, any_no_slip, period, factor, projected,
                   wall_block, diagonal_block):
    """The d x d blocks of the viscous operator A of Weiler et al. 2018 that act on
    v_i itself: ``wall_block`` the no-slip walls' term and ``diagonal_block`` the whole diagonal,

        D_i = s_i / rho_i [ sum_j (w_j / rho_j) k mu_ij grad W_ij x_ij^T / (r_ij^2 + 0.01 h^2)
                            + sum_b V_b k mu_i beta_ib grad W_ib x_ib^T / (r_ib^2 + 0.01 h^2) ],

    k = ``factor`` = 2 (d + 2), ``per_density`` = s_i / rho_i, ``volume`` = w_j / rho_j, the sum
    over b only over no-slip boundary particles, beta_ib = min(1.5, 1 + d_b / d_i) the velocity
    extrapolation of Morris et al. 1997 (sec. 3.3). grad W_ij is parallel to x_ij, so the
    blocks are symmetric and negative semi-definite. Without ``projected`` (Morris' operator,
    :func:`viscous_acceleration`) the outer product grad W x^T becomes (x . grad W) I.
    """
    n, dim = position.shape
    eps = 0.01 * smoothing_length * smoothing_length
    for i in nb.prange(n):
        for a in range(dim):
            for c in range(dim):
                wall_block[i, a, c] = 0.0
                diagonal_block[i, a, c] = 0.0
        mu_i = mu[i]
        for s in range(f_start[i], f_end[i]):
            j = f_index[s]
            r2 = pair_r2(position, i, position, j, period)
            coefficient = factor * volume[j] * 0.5 * (mu_i + mu[j]) / (r2 + eps)
            add_pair_block(diagonal_block, position, i, position, j, f_grad, s, period,
                           coefficient, projected)
        if any_no_slip:
            for s in range(b_start[i], b_end[i]):
                b = b_index[s]
                if not b_no_slip[b]:
                    continue
                r2, _, front = wall_pair(position, i, b_position, b, b_normal, b_grad, s,
                                         period)
                beta = no_slip_extrapolation(front, b_depth[b], spacing)
                coefficient = factor * beta * b_volume[b] * mu_i / (r2 + eps)
                add_pair_block(wall_block, position, i, b_position, b, b_grad, s, period,
                               coefficient, projected)
        for a in range(dim):
            for c in range(dim):
                wall_block[i, a, c] *= per_density[i]
                diagonal_block[i, a, c] = (per_density[i] * diagonal_block[i, a, c]
                                           + wall_block[i, a, c])


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def wall_drive(position, per_density, mu, b_position, b_volume, b_normal, b_depth, b_start,
               b_end, b_index, b_grad, b_no_slip, b_velocity, smoothing_length, spacing, period,
               factor, projected, out):
    """out_i = sum_b B_ib v_b, the moving no-slip walls' part of the viscous acceleration:
    B_ib the term of b in ``wall_block`` (:func:`viscous_blocks`), so that the walls' term of
    A is sum_b B_ib (v_i - v_b) = W_i v_i - out_i (the velocity extrapolation of Morris et al.
    1997, sec. 3.3, relative to the wall's velocity v_b)."""
    n, dim = position.shape
    eps = 0.01 * smoothing_length * smoothing_length
    for i in nb.prange(n):
        mu_i = mu[i]
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for s in range(b_start[i], b_end[i]):
            b = b_index[s]
            if not b_no_slip[b]:
                continue
            r2, dot, front = wall_pair(position, i, b_position, b, b_normal, b_grad, s, period)
            beta = no_slip_extrapolation(front, b_depth[b], spacing)
            coefficient = factor * beta * b_volume[b] * mu_i / (r2 + eps) * per_density[i]
            if projected:  # grad W_ib (x_ib . v_b)
                along = 0.0
                for c in range(dim):
                    along += minimum_image(position[i, c] - b_position[b, c],
                                           period[c]) * b_velocity[b, c]
                a0 += coefficient * b_grad[s, 0] * along
                if dim > 1:
                    a1 += coefficient * b_grad[s, 1] * along
                if dim > 2:
                    a2 += coefficient * b_grad[s, 2] * along
            else:  # (x_ib . grad W_ib) v_b
                a0 += coefficient * dot * b_velocity[b, 0]
                if dim > 1:
                    a1 += coefficient * dot * b_velocity[b, 1]
                if dim > 2:
                    a2 += coefficient * dot * b_velocity[b, 2]
        out[i, 0] = a0
        if dim > 1:
            out[i, 1] = a1
        if dim > 2:
            out[i, 2] = a2


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def viscous_acceleration(velocity, position, per_density, volume, mu, f_start, f_end, f_index,
                         f_grad, wall_block, smoothing_length, period, factor, projected, out):
    """out = A v: the viscous acceleration of Weiler et al. 2018 for the velocities
    ``velocity``,

        (A v)_i = s_i / rho_i sum_j (w_j / rho_j) k mu_ij (v_ij . x_ij) / (r_ij^2 + 0.01 h^2)
                  grad W_ij + W_i v_i,

    with mu_ij = (mu_i + mu_j) / 2, k = ``factor`` and W_i the no-slip walls' block of
    :func:`viscous_blocks`. Without ``projected``, Morris et al. 1997 (eq. 8) instead:
    (v_ij . x_ij) grad W_ij becomes (x_ij . grad W_ij) v_ij (with k = 2). Components are spelled
    out as in ``morris_viscosity``.
    """
    n, dim = position.shape
    eps = 0.01 * smoothing_length * smoothing_length
    for i in nb.prange(n):
        mu_i = mu[i]
        x0 = position[i, 0]
        x1 = position[i, 1] if dim > 1 else 0.0
        x2 = position[i, 2] if dim > 2 else 0.0
        v0 = velocity[i, 0]
        v1 = velocity[i, 1] if dim > 1 else 0.0
        v2 = velocity[i, 2] if dim > 2 else 0.0
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for s in range(f_start[i], f_end[i]):
            j = f_index[s]
            u0 = v0 - velocity[j, 0]
            u1 = v1 - velocity[j, 1] if dim > 1 else 0.0
            u2 = v2 - velocity[j, 2] if dim > 2 else 0.0
            g0 = f_grad[s, 0]
            g1 = f_grad[s, 1] if dim > 1 else 0.0
            g2 = f_grad[s, 2] if dim > 2 else 0.0
            d0 = minimum_image(x0 - position[j, 0], period[0])
            d1 = minimum_image(x1 - position[j, 1], period[1]) if dim > 1 else 0.0
            d2 = minimum_image(x2 - position[j, 2], period[2]) if dim > 2 else 0.0
            c = volume[j] * 0.5 * (mu_i + mu[j]) / (d0 * d0 + d1 * d1 + d2 * d2 + eps)
            if projected:
                c *= d0 * u0 + d1 * u1 + d2 * u2
                a0 += c * g0
                a1 += c * g1
                a2 += c * g2
            else:
                c *= d0 * g0 + d1 * g1 + d2 * g2
                a0 += c * u0
                a1 += c * u1
                a2 += c * u2
        scale = factor * per_density[i]
        out[i, 0] = scale * a0
        if dim > 1:
            out[i, 1] = scale * a1
        if dim > 2:
            out[i, 2] = scale * a2
        for a in range(dim):
            wall = 0.0
            for c in range(dim):
                wall += wall_block[i, a, c] * velocity[i, c]
            out[i, a] += wall


@nb.njit(cache=True, parallel=True)
def invert_blocks(diagonal_block, dt, out):
    """out_i = (I - dt D_i)^-1 for the symmetric d x d blocks D_i (d = 1, 2, 3; cofactors):
    the block-Jacobi preconditioner of Weiler et al. 2018."""
    n, dim, _ = diagonal_block.shape
    for i in nb.prange(n):
        if dim == 1:
            out[i, 0, 0] = 1.0 / (1.0 - dt * diagonal_block[i, 0, 0])
        elif dim == 2:
            a = 1.0 - dt * diagonal_block[i, 0, 0]
            b = -dt * diagonal_block[i, 0, 1]
            c = -dt * diagonal_block[i, 1, 0]
            d = 1.0 - dt * diagonal_block[i, 1, 1]
            inv = 1.0 / (a * d - b * c)
            out[i, 0, 0] = d * inv
            out[i, 0, 1] = -b * inv
            out[i, 1, 0] = -c * inv
            out[i, 1, 1] = a * inv
        else:
            # M = I - dt B in scalars (no array per particle inside the parallel loop)
            m00 = 1.0 - dt * diagonal_block[i, 0, 0]
            m01 = -dt * diagonal_block[i, 0, 1]
            m02 = -dt * diagonal_block[i, 0, 2]
            m10 = -dt * diagonal_block[i, 1, 0]
            m11 = 1.0 - dt * diagonal_block[i, 1, 1]
            m12 = -dt * diagonal_block[i, 1, 2]
            m20 = -dt * diagonal_block[i, 2, 0]
            m21 = -dt * diagonal_block[i, 2, 1]
            m22 = 1.0 - dt * diagonal_block[i, 2, 2]
            c00 = m11 * m22 - m12 * m21
            c01 = m12 * m20 - m10 * m22
            c02 = m10 * m21 - m11 * m20
            inv = 1.0 / (m00 * c00 + m01 * c01 + m02 * c02)
            out[i, 0, 0] = c00 * inv
            out[i, 1, 0] = c01 * inv
            out[i, 2, 0] = c02 * inv
            out[i, 0, 1] = (m02 * m21 - m01 * m22) * inv
            out[i, 1, 1] = (m00 * m22 - m02 * m20) * inv
            out[i, 2, 1] = (m01 * m20 - m00 * m21) * inv
            out[i, 0, 2] = (m01 * m12 - m02 * m11) * inv
            out[i, 1, 2] = (m02 * m10 - m00 * m12) * inv
            out[i, 2, 2] = (m00 * m11 - m01 * m10) * inv


@nb.njit(cache=True)
def apply_blocks(block, vector, out):
    """out_i = B_i x_i for per-particle d x d blocks B and vectors x (n, d); serial: a parallel
    loop per iteration costs more than this little work."""
    n, dim, _ = block.shape
    for i in range(n):
        for a in range(dim):
            total = 0.0
            for c in range(dim):
                total += block[i, a, c] * vector[i, c]
            out[i, a] = total


class Weiler2018(ViscosityModel):
    """Implicit viscosity for highly viscous fluids, kinematic viscosity nu in m^2/s per
    particle (``state.kinematic_viscosity``, read every step); each boundary particle is a
    no-slip or a free-slip wall by its flag ``sim.boundary.no_slip``. Equations, the place in
    the step and the solver: the module docstring."""

    name = "weiler2018"
    scene_keys = {
        "implicit_tolerance": ("float", 1e-4, (1e-12, 1.0), (
            "Tolerance of `weiler2018`'s conjugate-gradient solve: the residual of the "
            "mass-weighted system over its right-hand side, both in the kinetic-energy norm "
            "(relative error of the new velocities).")),
        "implicit_max_iterations": ("int", 500, (1, 100_000), (
            "Most conjugate-gradient iterations of one `weiler2018` solve. A solve that stops "
            "here keeps momentum (its velocity change acts in equal and opposite pairs); "
            "`log.csv` gives the mean iterations per step (`mean_viscosity_iterations`).")),
        "implicit_laplacian": ("choice", "morris1997", LAPLACIANS, (
            "The velocity Laplacian that `weiler2018` integrates implicitly: `morris1997` (the "
            "default), Morris' (x_ij . grad W_ij) v_ij / (r^2 + 0.01 h^2) form, whose shear "
            "viscosity on a square or cubic lattice at the default support is within 3 % (2D) "
            "and 5 % (3D) of nu along a lattice axis and a diagonal, but which damps rigid "
            "rotation; or `weiler2018`, the paper's 2 (d + 2) sum (v_ij . x_ij) grad W_ij / "
            "(r^2 + 0.01 h^2), whose pair forces act along x_ij (rigid rotation feels no "
            "viscosity, angular momentum is kept) but whose shear viscosity depends on the "
            "direction there (0.65 nu along an axis, 1.33 nu along a diagonal in 2D; "
            "docs/methods.md).")),
    }
    # the viscous acceleration of the last step, the warm start of the next solve; 3 components
    # in 2D and 3D (the third unused in 2D)
    particle_fields = (ParticleField("viscous_acceleration", components=3, frame=False),)

    def __init__(self, settings: dict) -> None:
        super().__init__(settings)
        self.tolerance = float(settings.get("implicit_tolerance", 1e-4))
        self.max_iterations = int(settings.get("implicit_max_iterations", 500))
        self.projected = settings.get("implicit_laplacian", "morris1997") == "weiler2018"

    def operator(self, sim: Simulation) -> ViscousOperator:
        """A of the current neighbour lists, densities and viscosities."""
        s, fl, bl, b, f = (sim.state, sim.fluid_neighbors, sim.boundary_neighbors, sim.boundary,
                           sim.fields)
        n, dim = s.count, sim.dim
        per_density = f.scale.astype(np.float64) / f.density
        volume = f.weight.astype(np.float64) / f.density
        mu = s.rest_density.astype(np.float64) * s.kinematic_viscosity
        factor = laplacian_factor(dim) if self.projected else 2.0
        wall = sim.work_array("weiler_wall_blocks", (n, dim, dim), np.float64)
        diagonal = sim.work_array("weiler_diagonal_blocks", (n, dim, dim), np.float64)
        viscous_blocks(s.position, per_density, volume, mu, fl.start, fl.end, fl.index,
                       fl.gradient, b.position, b.volume, b.normal, b.depth, bl.start, bl.end,
                       bl.index, bl.gradient, b.no_slip, sim.smoothing_length,
                       sim.particle_diameter, bool(b.no_slip.any()), sim.period, factor,
                       self.projected, wall, diagonal)
        return ViscousOperator(sim, per_density, volume, mu, factor, self.projected, wall,
                               diagonal)

    def moving_walls(self, sim: Simulation, accelerate) -> np.ndarray | None:
        """The drive of :func:`wall_drive` where a no-slip wall moves (None where none does)."""
        b, bl, s = sim.boundary, sim.boundary_neighbors, sim.state
        moving = b.no_slip & np.any(b.velocity != 0.0, axis=1)
        if not moving.any():
            return None
        per_density, _, mu = accelerate.arrays
        drive = np.empty((s.count, sim.dim))
        wall_drive(s.position, per_density, mu, b.position, b.volume, b.normal, b.depth,
                   bl.start, bl.end, bl.index, bl.gradient, b.no_slip,
                   b.velocity.astype(np.float64), sim.smoothing_length, sim.particle_diameter,
                   sim.period, accelerate.factor, accelerate.projected, drive)
        return drive

    def correct_velocity(self, sim: Simulation) -> dict:
        """v = v* + dt A v_new with (I - dt A) v_new = v*, v* the velocities after the pressure
        solve and dt = ``sim.dt`` the step's (module docstring); returns the solve's
        ``viscosity_iterations`` and whether it met its tolerance (``viscosity_converged``)."""
        s, dt = sim.state, sim.dt
        n, dim = s.count, sim.dim
        if n == 0:
            return {"viscosity_iterations": 0}
        accelerate = self.operator(sim)
        preconditioner = sim.work_array("weiler_preconditioner", accelerate.diagonal.shape,
                                        np.float64)
        invert_blocks(accelerate.diagonal, dt, preconditioner)
        root_mass = np.sqrt(sim.fields.weight.astype(np.float64) / sim.fields.scale)[:, None]

        owned = sim.owned_count  # under MPI: the dot products over the owned particles

        def applied(u):  # A M^(-1/2) u, the ghosts' rows of the argument from their owners
            v = u / root_mass
            sim.halo_refresh(v)
            return accelerate(v)

        def system(u):  # M^(1/2) (I - dt A) M^(-1/2) u
            return u - dt * root_mass * applied(u)

        def precondition(r):
            z = np.empty((n, dim))
            apply_blocks(preconditioner, r, z)
            return z

        def dot(a, b) -> float:
            return sim.exact_sum((a[:owned] * b[:owned]).ravel())

        predicted = s.velocity.astype(np.float64)
        # moving no-slip walls: A v = A0 v - drive, an affine operator; the solve takes the
        # drive to its right-hand side, (I - dt A0) v_new = v* - dt drive
        drive = self.moving_walls(sim, accelerate)
        right = predicted if drive is None else predicted - dt * drive
        guess = root_mass * (predicted + dt * s.viscous_acceleration[:, :dim])
        solution, iterations, converged = conjugate_gradients(
            system, precondition, dot, root_mass * right, guess, self.tolerance,
            self.max_iterations)
        change = applied(solution)
        if drive is not None:
            change = change - drive
        s.viscous_acceleration[:, :dim] = change
        s.velocity[:] = predicted + dt * change
        return {"viscosity_iterations": iterations, "viscosity_converged": converged}


def conjugate_gradients(system, precondition, dot, right, guess, tolerance: float,
                        max_iterations: int):
    """Preconditioned conjugate gradients (Hestenes & Stiefel 1952; Saad 2003, "Iterative
    Methods for Sparse Linear Systems", alg. 9.1) for ``system`` u = ``right`` from ``guess``,
    until |r| <= ``tolerance`` |right| (SciPy's ``rtol`` test); ``dot`` is the inner product.
    Returns (u, iterations, converged)."""
    u = guess.copy()
    residual = right - system(u)
    limit = tolerance * np.sqrt(dot(right, right))
    if np.sqrt(dot(residual, residual)) <= limit:
        return u, 0, True
    z = precondition(residual)
    direction = z.copy()
    rz = dot(residual, z)
    for iteration in range(1, max_iterations + 1):
        image = system(direction)
        step = rz / dot(direction, image)
        u += step * direction
        residual -= step * image
        if np.sqrt(dot(residual, residual)) <= limit:
            return u, iteration, True
        z = precondition(residual)
        rz_next = dot(residual, z)
        direction = z + (rz_next / rz) * direction
        rz = rz_next
    return u, max_iterations, False


class ViscousOperator:
    """v (n, d) -> A v, the viscous acceleration of :func:`viscous_acceleration` for one state
    (``diagonal``: the blocks of :func:`viscous_blocks`)."""

    def __init__(self, sim: Simulation, per_density, volume, mu, factor, projected, wall,
                 diagonal) -> None:
        self.sim = sim
        self.arrays = (per_density, volume, mu)
        self.factor, self.projected, self.wall, self.diagonal = factor, projected, wall, diagonal
        self.out = sim.work_array("weiler_operator_out", (sim.state.count, sim.dim), np.float64)

    def __call__(self, velocity: np.ndarray) -> np.ndarray:
        sim, fl = self.sim, self.sim.fluid_neighbors
        viscous_acceleration(np.ascontiguousarray(velocity, dtype=np.float64),
                             sim.state.position, *self.arrays, fl.start, fl.end, fl.index,
                             fl.gradient, self.wall, sim.smoothing_length, sim.period,
                             self.factor, self.projected, self.out)
        return self.out
