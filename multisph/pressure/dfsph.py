"""Divergence-free SPH (Bender & Koschier 2015, SCA; 2017, IEEE TVCG 23(3)).

Two solvers per step: a divergence-free solver that makes D rho / Dt vanish and a
constant-density solver that removes the density error predicted after the step. Both iterate
a Jacobi-like update with the precomputed DFSPH factor alpha_i and are warm-started with the
stiffness accumulated in the previous step. Tolerances are in percent, as in SPlisHSPlasH:
the mean relative density error ``max_density_error`` and the mean relative density change per
step ``max_divergence_error``, each measured, as there, on the residual an iteration starts from
(the iteration's update is applied after the check, so the state left is one update further).

``linear_solver`` picks the iteration of both solves: ``"jacobi"``, DFSPH's own update, or
``"cg"``, preconditioned conjugate gradients (:mod:`multisph.pressure.conjugate_gradient`) on
the same equations for sources of both signs, for closed and periodic domains where nothing is
clamped. ``"auto"``, the default, is ``"cg"`` where ``clamp_negative = false``
(:func:`linear_solver`).

With the divergence solver and warm starts on (the defaults), the factor alpha_i is computed in
the divergence solve's warm-start pass instead of a pass of its own: after :meth:`prepare`,
``state.dfsph_factor`` is current only once a step has begun.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from multisph.pressure.base import PressureSolver
from multisph.pressure.conjugate_gradient import solve_conjugate_gradient
from multisph.pressure.passes import dfsph_jacobi_update, pressure_passes

if TYPE_CHECKING:
    from multisph.simulation import Simulation

LINEAR_SOLVERS = ("jacobi", "cg")
BODY_FORCE_LIMIT = 0.1
"""C of the body-force limit dt <= C sqrt(d / |g|) of DFSPH and IISPH
(:meth:`DFSPH.time_step_limit`)."""


def linear_solver(settings: dict) -> str:
    """The ``[pressure] linear_solver`` of DFSPH settings; ``"auto"`` (the default): conjugate
    gradients for unclamped sources (a linear problem), Jacobi for clamped ones."""
    chosen = settings.get("linear_solver", "auto")
    if chosen == "auto":
        return "jacobi" if settings.get("clamp_negative", True) else "cg"
    return chosen


class DFSPH(PressureSolver):
    """Divergence-free SPH with warm starts and SPlisHSPlasH's error measures."""

    name = "dfsph"
    scene_keys = {
        "min_iterations": ("int", 2, (0, 10_000),
                           "Fewest iterations of the constant-density solve."),
        "max_iterations": ("int", 100, (1, 10_000), (
            "Most iterations per solve. A solve that stops here above its tolerance is counted "
            "in `log.csv` (`unconverged_solves`) and warned about.")),
        "max_density_error": ("float", 0.05, "positive", (
            "Tolerance of the constant-density solve: the mean compression in percent, measured "
            "as SPlisHSPlasH measures it (an iteration checks the residual it starts from, then "
            "applies its update).")),
        "max_divergence_error": ("float", 0.1, "positive", (
            "Tolerance of the divergence-free solve: the mean density change per step in "
            "percent, measured the same way.")),
        "divergence_solver": ("bool", True, None, "Run the divergence-free solve in every step."),
        "warm_start": ("bool", True, None, "Start each solve from half the last step's stiffness."),
        "relaxation": ("float", 1.0, (0.05, 1.0),
                       "Relaxation factor of the Jacobi update (1: DFSPH's own update)."),
        "iteration_target": ("float", 0.5, (0.0, 1.0), (
            "The time step follows the solve's convergence: a density solve that needs more "
            "than this fraction of `max_iterations` (or does not converge) shortens the next "
            "step, to at most half; the step then grows back by at most 5 % per step "
            "(`[time] mode = \"cfl\"` only; 0: off).")),
        "linear_solver": ("choice", "auto", ("auto", *LINEAR_SOLVERS), (
            "The iteration of both solves: `jacobi`, DFSPH's own update (Bender & Koschier "
            "2017), or `cg`, conjugate gradients preconditioned with the DFSPH factor, for "
            "sources of both signs (needs `clamp_negative = false`); `auto`: `cg` with "
            "`clamp_negative = false`, else `jacobi`. Unclamped Jacobi converges slowly on "
            "smooth pressure modes (a vortex, a closed box).")),
    }
    # unclamped, the solves run conjugate gradients (unless linear_solver = "jacobi"), whose
    # operator takes symmetric pair pressures and Akinci's wall term alone
    weighted_pairs_unclamped = False
    wall_pressure_unclamped = False

    @classmethod
    def check(cls, scene: dict) -> list[tuple[str, str, Any, str]]:
        p = scene["pressure"]
        if p.get("linear_solver") == "cg" and p["clamp_negative"]:
            return [("pressure", "linear_solver", "cg",
                     "needs clamp_negative = false (conjugate gradients solve the linear "
                     "equations of unclamped sources)")]
        return []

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
        self.linear_solver = linear_solver(settings)
        self._factor_pending = False  # alpha still to be computed by the divergence warm start
        self.iteration_target = float(settings.get("iteration_target", 0.5)) * self.max_iterations
        self.step_cap = float("inf")  # the convergence limit of the next step (time_step_limit)
        self._shrunk_at: int | None = None  # the iterations of the solve that last lowered it
        self._divergence_dt = 0.0  # the dt of the step's divergence solve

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
            sim.bodies.react(sim, total, dt)
            sim.halo_refresh(s.velocity)
        else:
            total[:] = 0.0
        tolerance = self.max_density_error if use_density else self.max_divergence_error
        # min_iterations applies to the density solve; the divergence solve makes at least one
        # iteration, as SPlisHSPlasH's does
        min_iterations = self.min_iterations if use_density else 1
        min_neighbors = 20 if sim.dim == 3 else 7
        if self.linear_solver == "cg":  # the scene refuses adami2012 wall pressures here
            return solve_conjugate_gradient(sim, dt, use_density, tolerance, total,
                                            min_iterations, self.max_iterations)
        # the wall pressures follow the iterate (adami2012; the hydrostatic part belongs to
        # the density solve only)
        sim.bodies.extend_factor(sim)  # strong coupling: the bodies' response (once a step)
        wall = sim.wall_pressure
        wall.start(sim, total, dt, s.velocity, hydrostatic=use_density)
        # One iteration, as SPlisHSPlasH counts it (TimeStepDFSPH::pressureSolveIteration):
        # the residual of the current velocities gives the error and the update, and the update
        # is applied; the solve stops once an iteration's error is within tolerance. The last
        # update is applied without a further check, which saves one pass over the pairs per
        # solve against checking after each update.
        iterations = 0
        errors = sim.work_array("pressure_errors", (s.count,), np.float64)
        count = max(sim.particle_count, 1)
        while True:
            dfsph_jacobi_update(
                s.velocity, f.density, f.weight, f.rest, s.dfsph_factor, *pairs,
                sim.boundary.velocity, dt, use_density, self.clamp_negative, min_neighbors,
                self.relaxation, k, sim.volume_maps.extra_count, errors,
            )
            error = sim.exact_sum(errors[:sim.owned_count]) / count
            sim.halo_refresh(k)  # the neighbours' stiffness, then the velocities it changed
            passes.accelerate(k, f.weight, f.rest, f.scale, *pairs, dt, s.velocity)
            sim.bodies.react(sim, k, dt)
            sim.halo_refresh(s.velocity)
            total += k
            wall.update(sim, total, dt, s.velocity)
            iterations += 1
            converged = error <= tolerance and iterations >= min_iterations
            if converged or iterations >= self.max_iterations:
                return iterations, error

    def follow_convergence(self, sim: Simulation, dt: float, iterations: int,
                           converged: bool) -> None:
        """The limit of the next step from this density solve's convergence, after the
        iteration-count control of implicit SPH solvers (Ihmsen, Akinci, Gissler & Teschner
        2010, "Boundary handling and adaptive time-stepping for PCISPH", sec. 5).

        A Jacobi iteration's count grows with the step: the source it removes is the density
        change that the step's velocities predict (about dt |v| / d plus g dt^2 / d), and the
        smooth pressure modes of a deep fluid converge slowly (measured: a 2D tank at rest 40
        rows deep needs 10, 45 and 89 iterations at 0.71, 1.67 and 2.64 ms). The CFL condition
        sees none of this, and a solve that stops at ``max_iterations`` leaves compression that
        the next steps turn into speed (that tank, at rest, blows up at t = 0.23 s under the
        CFL step alone). So a solve with n iterations above the target n* (``iteration_target``
        times ``max_iterations``) or unconverged limits the next step to
        dt max(0.5, sqrt(n* / n)) (iterations grow about as dt^2 at rest, as dt^1.7 measured),
        and the limit grows back by 5 % per step once the solves are within the target. Only the
        part of the source that the step adds shrinks with the step; compression already in the
        positions must be removed within a shorter step faster, which kicks harder (measured: a
        column 100 rows high at max_iterations = 20, unconverged from its fourth step on, halved
        its step five times and blew up at step 18). So a limit is lowered again only if the
        last lowering reduced the count; otherwise it is held.
        """
        if self.iteration_target <= 0.0 or sim.time_mode != "cfl":
            return
        if not converged or iterations > self.iteration_target:
            if self._shrunk_at is not None and iterations >= self._shrunk_at:
                return  # the last shortening did not lower the count: hold the limit
            shrink = 0.5 if not converged else max(0.5, np.sqrt(self.iteration_target
                                                                / iterations))
            self.step_cap = shrink * dt
            self._shrunk_at = iterations
            return
        self._shrunk_at = None
        if self.step_cap < float("inf"):
            self.step_cap *= 1.05
            if self.step_cap > sim.max_dt:
                self.step_cap = float("inf")

    def time_step_limit(self, sim: Simulation) -> float:
        """The convergence limit of :meth:`follow_convergence` (inf while the solves converge
        within their target) and the body-force limit dt <= C sqrt(d / |g|).

        The body-force limit is Monaghan's (1992, Annu. Rev. Astron. Astrophys. 30, sec. 10:
        dt <= 0.25 sqrt(h / |f|)) with the constant measured for a projection under gravity:
        with its solves converged within a few iterations, a half-filled 1 m box at
        g = 100 m/s^2 (20 across, d = 5 cm, max_dt = 0.05 s) blows up once g dt^2 reaches 0.15 d
        (dt = 8.7 ms) and filled boxes at 0.034-0.07 d, while g dt^2 <= 0.025 d runs; C = 0.1
        (g dt^2 <= 0.01 d) holds in `multisph validate time_step_sweep`. Under the hydrostatic
        split |g| is that of the reduced gravity. Mode ``fixed`` keeps its step.
        """
        if sim.time_mode != "cfl":
            return float("inf")
        return min(self.step_cap, BODY_FORCE_LIMIT * np.sqrt(sim.particle_diameter
                                                             / sim.body_force_magnitude()))

    def checkpoint_meta(self) -> dict:
        """The convergence limit's state (:meth:`follow_convergence`)."""
        return {"step_cap": self.step_cap, "shrunk_at": self._shrunk_at}

    def restore_meta(self, meta: dict) -> None:
        self.step_cap = float(meta.get("step_cap", float("inf")))
        self._shrunk_at = meta.get("shrunk_at")

    def solve_divergence(self, sim: Simulation) -> int:
        """The divergence-free solve on the velocities, with the last step's dt (Bender &
        Koschier 2017), or no divergence stiffness when it is off."""
        if not self.divergence_solver:
            sim.state.divergence_stiffness[:] = 0.0
            return 0
        self._divergence_dt = sim.dt
        with sim.timer("divergence"):
            iterations, _ = self._solve(sim, sim.dt, use_density=False)
        return iterations

    def boundary_stiffness(self, sim: Simulation):
        """The base's p / rho^2, with the divergence solve's share weighted by its own dt (the
        last step's, :meth:`solve_divergence`): k = k_density + k_divergence dt_div / dt (+ the
        hydrostatic reference)."""
        k = super().boundary_stiffness(sim)
        if self.divergence_solver and sim.dt > 0.0:
            k = k + (self._divergence_dt / sim.dt - 1.0) * sim.state.divergence_stiffness
        return k

    def solve_pressure(self, sim: Simulation, dt: float) -> dict:
        """The constant-density solve; p = (k_density + k_divergence) rho^2."""
        s = sim.state
        iterations, error = self._solve(sim, dt, use_density=True)
        self.follow_convergence(sim, dt, iterations, error <= self.max_density_error)
        # p = k rho^2 in the formulation's density (the relative density for density contrast)
        np.add(s.density_stiffness, s.divergence_stiffness, out=s.pressure)
        s.pressure *= sim.fields.density
        s.pressure *= sim.fields.density
        return {
            "pressure_iterations": iterations,
            "density_error": error,
            # False: the density solve stopped at max_iterations above its tolerance
            "converged": error <= self.max_density_error,
        }
