"""Divergence-free SPH (Bender & Koschier 2015, SCA; 2017, IEEE TVCG 23(3)).

Two solvers per step: a divergence-free solver that makes D rho / Dt vanish and a
constant-density solver that removes the density error predicted after the step. Both iterate
a Jacobi-like update with the precomputed DFSPH factor alpha_i and are warm-started with the
stiffness accumulated in the previous step. Tolerances are in percent, as in SPlisHSPlasH:
the mean relative density error ``max_density_error`` and the mean relative density change per
step ``max_divergence_error``, each measured, as there, on the residual an iteration starts from
(the iteration's update is applied after the check, so the state left is one update further).

With the divergence solver and warm starts on (the defaults), the factor alpha_i is computed in
the divergence solve's warm-start pass instead of a pass of its own: after :meth:`prepare`,
``state.dfsph_factor`` is current only once a step has begun.
"""

from __future__ import annotations

import numpy as np

from multisph.operators import (
    add_pressure_acceleration,
    density_change,
    dfsph_stiffness,
    pressure_passes,
)
from multisph.pressure.base import PressureSolver


class DFSPH(PressureSolver):
    """Divergence-free SPH with warm starts and SPlisHSPlasH's error measures."""

    name = "dfsph"

    def __init__(self, settings: dict) -> None:
        super().__init__(settings)
        self.min_iterations = int(settings.get("min_iterations", 2))
        self.max_iterations = int(settings.get("max_iterations", 100))
        self.max_density_error = float(settings.get("max_density_error", 0.05)) * 0.01
        self.max_divergence_error = float(settings.get("max_divergence_error", 0.1)) * 0.01
        self.divergence_solver = bool(settings.get("divergence_solver", True))
        self.warm_start = bool(settings.get("warm_start", True))
        # omega of the Jacobi update: 1 as in SPlisHSPlasH; < 1 damps it (IISPH uses 0.5)
        self.relaxation = float(settings.get("relaxation") or 1.0)
        self._factor_pending = False  # alpha still to be computed by the divergence warm start

    def prepare(self, sim) -> None:
        f = sim.compute_density()
        # The factor alpha comes with the next pass over the pairs: the divergence solve's warm
        # start computes it on the way (one pass fewer per step); otherwise it is computed here.
        self._factor_pending = self.divergence_solver and self.warm_start
        if not self._factor_pending:
            pressure_passes(f).factor(f.weight, f.rest, f.scale, *sim.pair_arrays(),
                                      sim.state.dfsph_factor)

    def _solve(self, sim, dt: float, use_density: bool) -> tuple[int, float]:
        """Iterate until the mean error is below tolerance; returns (iterations, error)."""
        s = sim.state
        f = sim.fields
        total = s.density_stiffness if use_density else s.divergence_stiffness
        k = sim.scratch("dfsph_stiffness", total)
        pairs = sim.pair_arrays()
        passes = pressure_passes(f)
        if self.warm_start:
            # Half of the last step's stiffness, as in SPlisHSPlasH: a full warm start cannot be
            # undone by the compression-only (clamped) source at a free surface.
            total *= 0.5
            if self._factor_pending:
                passes.accelerate_and_factor(total, f.weight, f.rest, f.scale, *pairs, dt,
                                             s.velocity, s.dfsph_factor)
                self._factor_pending = False
            else:
                passes.accelerate(total, f.weight, f.rest, f.scale, *pairs, dt, s.velocity)
        else:
            total[:] = 0.0
        tolerance = self.max_density_error if use_density else self.max_divergence_error
        # min_iterations applies to the density solve; the divergence solve makes at least one
        # iteration, as SPlisHSPlasH's does
        min_iterations = self.min_iterations if use_density else 1
        min_neighbors = 20 if sim.dim == 3 else 7
        if not self.clamp_negative:  # the scene refuses adami2012 wall pressures here
            return self._solve_conjugate_gradient(sim, dt, use_density, tolerance, total,
                                                  min_iterations)
        # the wall pressures follow the iterate (adami2012; the hydrostatic part belongs to
        # the density solve only)
        wall = sim.wall_pressure
        wall.start(sim, total, dt, s.velocity, hydrostatic=use_density)
        # One iteration, as SPlisHSPlasH counts it (TimeStepDFSPH::pressureSolveIteration):
        # the residual of the current velocities gives the error and the update, and the update
        # is applied; the solve stops once an iteration's error is within tolerance. The last
        # update is applied without a further check, which saves one pass over the pairs per
        # solve against checking after each update.
        iterations = 0
        while True:
            error = dfsph_stiffness(
                s.velocity, f.density, f.weight, f.rest, s.dfsph_factor, *pairs, dt,
                use_density, self.clamp_negative, min_neighbors, self.relaxation, k,
            )
            passes.accelerate(k, f.weight, f.rest, f.scale, *pairs, dt, s.velocity)
            total += k
            wall.update(sim, total, dt, s.velocity)
            iterations += 1
            converged = error <= tolerance and iterations >= min_iterations
            if converged or iterations >= self.max_iterations:
                return iterations, error

    def _solve_conjugate_gradient(self, sim, dt, use_density, tolerance, total,
                                  min_iterations):
        """Both-signs sources: preconditioned conjugate gradients on the same equations.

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

        def operator(k):
            velocity_change[:] = 0.0
            add_pressure_acceleration(k, f.weight, f.rest, f.scale, *pairs, -dt,
                                      velocity_change)
            density_change(velocity_change, f.weight, f.rest, *pairs, change)
            return change / dt

        density_change(s.velocity, f.weight, f.rest, *pairs, change)
        source = dt * change.astype(np.float64)
        if use_density:
            source += f.density - f.rest
        enclosed = sim.boundary.position.shape[0] == 0 and all(sim.periodic[:sim.dim])

        def project(a):  # P: onto zero mean where the constant is a null vector, else identity
            return a - a.mean() if enclosed else a

        source = project(source)
        inverse_rest = 1.0 / f.rest.astype(np.float64)
        residual = source / dt**2
        error = float(np.mean(np.abs(source) * inverse_rest))
        k = np.zeros(n)
        z = project(s.dfsph_factor * residual)
        direction = z.copy()
        rz = float(residual @ z)
        iterations = 0
        while ((error > tolerance or iterations < min_iterations)
               and iterations < self.max_iterations and rz > 0.0):
            m_direction = project(operator(direction.astype(s.density.dtype))
                                  .astype(np.float64))  # P M P
            curvature = float(direction @ m_direction)
            if curvature <= 0.0:
                break
            step = rz / curvature
            k += step * direction
            residual -= step * m_direction
            error = float(np.mean(np.abs(residual) * dt**2 * inverse_rest))
            z = project(s.dfsph_factor * residual)
            rz_next = float(residual @ z)
            direction = z + (rz_next / rz) * direction
            rz = rz_next
            iterations += 1
        k_typed = k.astype(s.density.dtype)
        add_pressure_acceleration(k_typed, f.weight, f.rest, f.scale, *pairs, dt, s.velocity)
        total += k_typed
        return iterations, error

    def step(self, sim) -> dict:
        s = sim.state
        divergence_iterations = 0
        if self.divergence_solver:
            with sim.timer("divergence"):
                divergence_iterations, _ = self._solve(sim, sim.dt, use_density=False)
        else:
            s.divergence_stiffness[:] = 0.0
        with sim.timer("other"):
            sim.non_pressure_acceleration()
            dt = sim.choose_time_step()
            sim.add_acceleration(dt)
        with sim.timer("pressure"):
            pressure_iterations, error = self._solve(sim, dt, use_density=True)
            # p = k rho^2 in the formulation's density (the relative density for density contrast)
            np.add(s.density_stiffness, s.divergence_stiffness, out=s.pressure)
            s.pressure *= sim.fields.density
            s.pressure *= sim.fields.density
        with sim.timer("other"):
            sim.viscosity.correct_velocity(sim)
        sim.advance_positions(dt)
        return {
            "pressure_iterations": pressure_iterations,
            "divergence_iterations": divergence_iterations,
            "density_error": error,
            # False: the density solve stopped at max_iterations above its tolerance
            "converged": error <= self.max_density_error,
        }
