"""The interface of a non-pressure effect of the time step: viscosity, surface and interfacial
tension, adhesion, particle shifting, and the models that follow them.

A simulation holds its effects in one ordered list (``Simulation.effects``) and calls each hook
on every effect in that order at its place in the step of
:meth:`multisph.pressure.base.PressureSolver.step`:

0. ``prepare_particles(sim)``: set per-particle properties (mass, rest density, viscosity)
   from the plug-in's fields, before every neighbour search (the density sums read the
   masses);
1. ``accelerate(sim)``: add to ``sim.state.acceleration`` (gravity is already there), before
   the time step is chosen and before the pressure solve;
2. ``time_step_limit(sim)``: the largest stable step the effect allows;
3. ``predict_velocity(sim, dt)``: after v* = v + dt a, before the pressure solve, change
   ``sim.state.velocity`` with the step's dt (the implicit elastic solids); may return
   figures for the step's info;
   ``correct_velocity(sim)``: change ``sim.state.velocity`` after the pressure solve (XSPH,
   the implicit viscosity of weiler2018, with the step's ``sim.dt``); may return figures for
   the step's info (iterations);
4. ``transport(sim, dt)``: update the scalars the particles carry (temperature,
   concentrations; :mod:`multisph.scalars`) over the step dt, on the neighbour lists of the
   step that ends, before any particle moves; with ``[simulation] flow = false`` this is the
   only hook a step calls;
5. ``correct_positions(sim, dt)``: move particles before x += dt v (shifting), on the
   neighbour lists of the step that ends;
6. ``begin_projection(sim)`` and ``end_projection(sim)``: around each velocity projection of
   the pressure solver (DFSPH's divergence and density solves), turn ``sim.state.velocity``
   into the velocity the projection is to act on and back (a mixture's volume-averaged
   velocity).

7. ``step_figures(sim)``: after the step, the effect's figures of it for ``log.csv`` (what it
   had to repair or split: sub-steps, phase switches, clamped fractions), or an empty dict;
8. ``update_output(sim)``: before a frame reads the fields, bring the effect's output
   fields (a solid's stress) to the current positions;
   ``state_problem(sim)``: after the step, a message if a quantity the effect owns left its
   physical range (a temperature below 0 K, a rest density or mass at or below zero),
   which stops the run like a blow-up (:class:`multisph.simulation.BlowUpError`), or None.

Every hook does nothing by default, so a model implements only the ones it needs.

**Ownership of the particle state.** Each effect class declares which state arrays it sets
(``writes``: it owns them, e.g. a mixture sets mass, rest density and material from its
fractions) and which it adds to (``adds_to``: contributions that compose by summation, e.g.
an acceleration or a shift of the positions). Two effects of one simulation may not own one
array, unless the second declares in ``takes_over`` that it replaces the first's writes of it,
and how (phase change takes over the temperature update of the heat transport through
:meth:`multisph.scalars.base.ScalarTransport.set_temperature_owner`); :func:`check_owners`
refuses any other overlap with both effects named. The effects run in the order of their
class attribute ``order`` (a number per kind; ties keep their listed order), which is the
order of the floating-point sums into the accelerations and velocities.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from multisph.simulation import Simulation


class Effect:
    """A plug-in that acts on the fluid besides gravity and pressure; hooks as in the module
    docstring. ``kind`` names the scene section it comes from, for messages."""

    name = "base"
    kind = "effect"
    order = 100  # the place in the step's list of effects (ascending)
    writes: tuple[str, ...] = ()  # state arrays the effect sets (owns)
    adds_to: tuple[str, ...] = ()  # state arrays it adds contributions to
    takes_over: dict[str, str] = {}  # array -> how it replaces another owner's writes

    def owned(self) -> tuple[str, ...]:
        """The state arrays this instance sets (``writes``, plus fields of the scene)."""
        return self.writes

    def prepare_particles(self, sim: Simulation) -> None:  # noqa: B027
        """Set per-particle properties before the neighbour search and the densities."""

    def accelerate(self, sim: Simulation) -> None:  # noqa: B027
        """Add this effect's acceleration to ``sim.state.acceleration``."""

    def time_step_limit(self, sim: Simulation) -> float:
        """The largest time step this effect stays stable with (inf: no limit)."""
        return float("inf")

    def predict_velocity(self, sim: Simulation, dt: float) -> dict | None:  # noqa: B027
        """After v* = v + dt a and before the pressure solve: change the velocities with the
        step's dt (implicit elasticity); returns figures for the step's info, or None."""

    def update_output(self, sim: Simulation) -> None:  # noqa: B027
        """Before the particles' fields are read for a frame: bring the effect's output
        fields up to the current positions."""

    def correct_velocity(self, sim: Simulation) -> dict | None:  # noqa: B027
        """Change the velocities after the pressure solve (the step's dt is ``sim.dt``);
        returns figures for the step's info, or None."""

    def transport(self, sim: Simulation, dt: float) -> None:  # noqa: B027
        """Advance the particles' scalars (temperature, concentrations) by dt."""

    def correct_positions(self, sim: Simulation, dt: float) -> None:  # noqa: B027
        """Move particles (and correct their velocities) before the position update."""

    def begin_projection(self, sim: Simulation) -> None:  # noqa: B027
        """Before a projection of the velocities (divergence or density solve)."""

    def end_projection(self, sim: Simulation) -> None:  # noqa: B027
        """After a projection of the velocities, undoing :meth:`begin_projection`."""

    def step_figures(self, sim: Simulation) -> dict:
        """The effect's figures of the step that ends, for the step's info and ``log.csv``."""
        return {}

    def state_problem(self, sim: Simulation) -> str | None:
        """After the step: what left its physical range (a message naming the quantity, its
        value and the cause where known), or None."""
        return None


def check_owners(effects: list[Effect]) -> None:
    """Refuse two owners of one state array (``writes``) unless the later one ``takes_over``
    that array; raises ValueError naming the array and both effects."""
    owners: dict[str, Effect] = {}
    for effect in effects:
        for array in effect.owned():
            first = owners.get(array)
            if first is not None and array not in effect.takes_over:
                raise ValueError(
                    f"the particle array {array!r} is set by both {first.kind} "
                    f"{first.name!r} and {effect.kind} {effect.name!r}; one model must own it "
                    "(or declare that it takes over the other's writes, and how)")
            owners[array] = effect


def ordered(effects: list[Effect | None]) -> list[Effect]:
    """The effects present, in the order of their ``order`` (stable for ties)."""
    present = [e for e in effects if e is not None]
    return sorted(present, key=lambda e: e.order)
