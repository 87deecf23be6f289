"""The interface of a pressure solver."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from multisph.simulation import Simulation


class PressureSolver:
    """The time step of every solver, with the hooks in which the solvers differ.

    :meth:`step` is the skeleton (the simulation loop of Bender & Koschier 2017, as in
    SPlisHSPlasH's ``TimeStep`` classes): :meth:`solve_divergence` on the current velocities, the
    non-pressure accelerations of the simulation's effects, :meth:`explicit_pressure` into
    the accelerations, the time step, v += dt a, :meth:`solve_pressure` on the predicted
    velocities, the effects' velocity corrections (XSPH, implicit viscosity; their figures join
    the step's) and the position update; both solves run between the effects'
    ``begin_projection`` and ``end_projection``. A solver overrides
    the hooks it needs; the neighbour search and densities of the next step follow from
    :meth:`prepare`.
    """

    name = "base"
    # whether clamp_negative = false works with Hu & Adams' density-weighted pair pressure and
    # with Adami's wall pressure (multisph.multiphase.pair_pressure, multisph.boundary.adami2012)
    weighted_pairs_unclamped = True
    wall_pressure_unclamped = True

    def __init__(self, settings: dict) -> None:
        self.settings = settings
        self.clamp_negative = bool(settings.get("clamp_negative", True))

    def prepare(self, sim: Simulation) -> None:
        """Quantities that depend on positions only (after every neighbour search)."""
        sim.compute_density()

    def step(self, sim: Simulation) -> dict:
        """Advance ``sim`` by one time step; return per-step figures (iterations...)."""
        sim.begin_projection()
        divergence_iterations = self.solve_divergence(sim)
        sim.end_projection()
        with sim.timer("other"):
            sim.non_pressure_acceleration()
        with sim.timer("pressure"):
            self.explicit_pressure(sim)
        with sim.timer("other"):
            dt = sim.choose_time_step()
            sim.add_acceleration(dt)
            sim.bodies.predict(sim, dt)  # the bodies' v* (gravity, contacts, viscosity)
            predicted = sim.predict_velocities(dt)  # implicit elastic solids
        with sim.timer("pressure"):
            sim.begin_projection()
            figures = self.solve_pressure(sim, dt)
            sim.add_reference_pressure()
            sim.end_projection()
        with sim.timer("other"):
            effect_figures = sim.correct_velocities()
        sim.advance_positions(dt)
        return {"pressure_iterations": 0, "divergence_iterations": divergence_iterations,
                **figures, **predicted, **effect_figures}

    def solve_divergence(self, sim: Simulation) -> int:
        """Before the non-pressure forces: make the current velocities divergence-free (DFSPH);
        returns the iterations."""
        return 0

    def explicit_pressure(self, sim: Simulation) -> None:  # noqa: B027
        """Add the pressure acceleration of the current state to ``sim.state.acceleration``
        (explicit solvers: WCSPH), before the time step is chosen, so that the CFL condition
        sees it."""

    def solve_pressure(self, sim: Simulation, dt: float) -> dict:
        """After v += dt a: correct the velocities of the step dt with the pressure of an
        implicit solve (DFSPH, IISPH) and set ``sim.state.pressure``; returns the solve's
        figures (``pressure_iterations``, ``density_error``, ``converged``)."""
        return {}

    def time_step_limit(self, sim: Simulation) -> float:
        return float("inf")

    # the solver's pressure acts on velocities (an impulse scaled by its solve's dt: DFSPH,
    # IISPH), not on accelerations (WCSPH)
    applies_velocity = True

    def boundary_stiffness(self, sim: Simulation):
        """k_i = p_i / rho_i^2 that the boundary's pressure term of the step applied, per unit
        of the step's dt (the forces on bodies, :mod:`multisph.bodies`): ``state.pressure``
        (with the hydrostatic reference, which the fluid feels as reduced gravity, where the
        split applies) over the formulation's density squared."""
        density = sim.fields.density.astype("float64")
        return sim.state.pressure.astype("float64") / (density * density)

    def checkpoint_meta(self) -> dict:
        """The solver's state beyond the particle arrays that a resumed run needs to continue
        bit-identically (JSON-encodable)."""
        return {}

    def restore_meta(self, meta: dict) -> None:
        """Take back what :meth:`checkpoint_meta` gave."""
