"""Solid phases of the mixture models (Yan, Jiang, Li, Martin & Hu 2016, "Multiphase SPH
simulation for interactive fluids and solids", ACM TOG 35(4), article 79).

A phase of ``[mixture] model = "ren2014"`` or ``"jiang2020"`` is solid when its material has a
``solid_phase`` table (:data:`multisph.scene.keys.SOLID_PHASE_KEYS`). Its particles are mixture
particles like every other: they carry volume fractions, take part in the pressure solve and
move with the mixture. What a solid phase adds, each part a pass of
:mod:`multisph.mixture.solid_kernels`:

* **Elastic (and plastic) stress** (``shear_modulus``, ``yield_stress``): every particle
  carries the deviatoric stress tau_s of each such phase, advanced with the objective Jaumann
  rate from the corrected velocity gradient and returned to the von Mises yield surface; the
  mixture's momentum takes sum_k alpha_k (tau_k - rho_k u_mk u_mk^T), the second part being
  Ren et al.'s diffusion tensor. The pressure (the volume) stays with the solver.
* **Dissolution** (``dissolves_into``, ``dissolution_rate``, ``saturation``, ``fluid_below``):
  the phase passes into a miscible fluid phase, D alpha_k / Dt = D_dis sum_j F_ij
  (alpha_k,j - alpha_k,i) V_j, from solid particles to solution particles as long as the
  solution stays at or below the saturation fraction alpha_max, and by Fick's diffusion with
  the same D_dis between solution particles (the phase is swapped for the solvent, so every
  phase keeps its volume). A solid particle whose fraction of the phase falls below
  ``fluid_below`` becomes a solution particle for good (field ``solid_particle``), and the
  stress of the phase leaves it.
* **Porous** (``permeability``, or ``grain_diameter`` for Kozeny-Carman): a fixed porous
  skeleton through which the other phases flow by Darcy's law. Where a particle holds the
  phase (fraction alpha_p, porosity phi = 1 - alpha_p) its velocity is the superficial
  (volume-averaged) velocity q = -(k / mu) (grad p - rho_f g), with the pore fluid's density
  rho_f and viscosity mu (the particle's other phases). The skeleton does not move, so its
  fraction is a field fixed in space, alpha_p(x): the regions of the ``[[fluid_blocks]]``
  entries that hold the phase, with their fractions, ramped over one spacing across their
  faces. Every step sets each particle's alpha_p from its position and scales its other
  phases to fill the rest: the exact solution of the skeleton's transport (d alpha_p / dt = 0),
  with which the pore fluid's continuity, d phi / dt + div(phi u_f) = 0, reduces to div q = 0,
  the particles' own incompressibility (they move with the volume-averaged velocity q). The
  particles whose centre lies inside the skeleton move with the pore fluid's momentum
  equation, (rho_f / phi) dq/dt = -grad p + rho_f g - (mu / k) q, its drag implicit and its
  pressure force the solver's own, which relaxes q to Darcy's velocity at the rate
  mu phi / (k rho_f) (a prescribed q, without the inertia, is a pressure diffusion of
  coefficient rho c^2 k / mu on WCSPH and blew up at 2.5 mm; docs/methods.md); the
  skeleton's weight and its share of the pressure are carried by its support.

Decisions where the paper leaves the discretisation open are in docs/methods.md ("Solid
phases of the mixture").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from multisph.fields import ParticleField
from multisph.mixture.solid_kernels import (
    add_phase_stress,
    dissolution_rates,
    update_deviatoric_stress,
    velocity_gradients,
)

if TYPE_CHECKING:
    from multisph.simulation import Simulation

LAPLACIAN_ETA = 0.1
"""eta = 0.1 h in Brookshaw's Laplacian weight F_ij (it keeps the weight finite at r = 0)."""
KOZENY_CARMAN = 180.0
"""k = d^2 phi^3 / (180 (1 - phi)^2): the Kozeny-Carman permeability of a bed of spheres of
diameter d and porosity phi (Carman 1937)."""


@dataclass(frozen=True)
class SolidPhaseSetup:
    """The solid phases of a scene, by phase (material) index."""

    elastic: tuple[int, ...]  # phases with a shear modulus
    shear_modulus: tuple[float, ...]
    yield_stress: tuple[float, ...]
    dissolving: tuple[int, ...]  # phases that dissolve
    solvent: tuple[int, ...]
    diffusivity: tuple[float, ...]
    saturation: tuple[float, ...]
    fluid_below: tuple[float, ...]
    porous: tuple[int, ...]
    permeability: tuple[float, ...]  # m^2; nan: Kozeny-Carman from grain_diameter
    grain_diameter: tuple[float, ...]

    regions: tuple[tuple, ...] = ()  # per porous phase: ((shape, min, max, fraction), ...)

    @property
    def any(self) -> bool:
        return bool(self.elastic or self.dissolving or self.porous)


def solid_phase_setup(scene: dict) -> SolidPhaseSetup:
    """The :class:`SolidPhaseSetup` of a validated scene."""
    names = [m["name"] for m in scene["materials"]]
    parts: dict[str, list] = {key: [] for key in SolidPhaseSetup.__dataclass_fields__}
    for k, material in enumerate(scene["materials"]):
        table = material.get("solid_phase")
        if table is None:
            continue
        if table["shear_modulus"] > 0.0:
            parts["elastic"].append(k)
            parts["shear_modulus"].append(float(table["shear_modulus"]))
            parts["yield_stress"].append(float(table["yield_stress"]))
        if table["dissolves_into"] is not None:
            parts["dissolving"].append(k)
            parts["solvent"].append(names.index(table["dissolves_into"]))
            parts["diffusivity"].append(float(table["dissolution_rate"]))
            parts["saturation"].append(float(table["saturation"]))
            below = table["fluid_below"]
            parts["fluid_below"].append(float(table["saturation"] if below is None else below))
        if table["permeability"] is not None or table["grain_diameter"] is not None:
            parts["porous"].append(k)
            parts["permeability"].append(float("nan") if table["permeability"] is None
                                         else float(table["permeability"]))
            parts["grain_diameter"].append(float("nan") if table["grain_diameter"] is None
                                           else float(table["grain_diameter"]))
    regions = []
    for phase in parts["porous"]:
        mine = []
        for block in scene.get("fluid_blocks", []):
            fractions = block.get("fractions")
            if fractions is not None:
                total = float(sum(fractions.values()))
                fraction = float(fractions.get(names[phase], 0.0)) / total
            else:
                fraction = 1.0 if block["material"] == names[phase] else 0.0
            if fraction > 0.0:
                mine.append((block.get("shape", "box"), tuple(block["min"]),
                             tuple(block["max"]), fraction))
        regions.append(tuple(mine))
    parts.pop("regions")
    return SolidPhaseSetup(**{key: tuple(value) for key, value in parts.items()},
                           regions=tuple(regions))


def region_depth(position: np.ndarray, shape: str, low, high, periodic) -> np.ndarray:
    """The signed distance of every position into a block's region (positive inside): the
    box [low, high] (faces on an axis that the block spans periodically left out) or the
    sphere inscribed in it."""
    low = np.asarray(low, dtype=np.float64)
    high = np.asarray(high, dtype=np.float64)
    x = position.astype(np.float64)
    if shape == "sphere":
        centre = 0.5 * (low + high)
        radius = 0.5 * float(np.min(high - low))
        return radius - np.linalg.norm(x - centre, axis=1)
    inside = np.full(len(x), np.inf)
    outside = np.zeros(len(x))
    for axis in range(x.shape[1]):
        if periodic[axis]:
            continue
        below = x[:, axis] - low[axis]
        above = high[axis] - x[:, axis]
        inside = np.minimum(inside, np.minimum(below, above))
        gap = np.maximum(np.maximum(-below, -above), 0.0)
        outside += gap * gap
    return np.where(inside >= 0.0, inside, -np.sqrt(outside))


def kozeny_carman(grain_diameter: float, porosity):
    """k = d^2 phi^3 / (180 (1 - phi)^2) in m^2 (phi clipped below 1)."""
    phi = np.clip(porosity, 1e-6, 1.0 - 1e-6)
    return grain_diameter**2 * phi**3 / (KOZENY_CARMAN * (1.0 - phi) ** 2)


def solid_phase_refusals(scene: dict) -> list[tuple[str, str, Any, str]]:
    """Why the scene's solid phases cannot run (empty: they can): the solvent must be another
    material, not solid itself; the threshold must not exceed the saturation; a porous phase
    is neither elastic nor dissolving."""
    names = [m["name"] for m in scene["materials"]]
    out: list[tuple[str, str, Any, str]] = []
    for i, material in enumerate(scene["materials"]):
        table = material.get("solid_phase")
        if table is None:
            continue
        where = f"[[materials]] #{i + 1}"
        solvent = table["dissolves_into"]
        if solvent is not None:
            if solvent not in names or solvent == material["name"]:
                allowed = ", ".join(repr(n) for n in names if n != material["name"])
                out.append((where, "solid_phase.dissolves_into", solvent,
                            f"must name another material; allowed are {allowed}"))
            elif scene["materials"][names.index(solvent)].get("solid_phase") is not None:
                out.append((where, "solid_phase.dissolves_into", solvent,
                            "must name a fluid material (one without a solid_phase table)"))
            if table["dissolution_rate"] <= 0.0:
                out.append((where, "solid_phase.dissolution_rate", table["dissolution_rate"],
                            "a dissolving phase needs a dissolution rate D > 0 in m^2/s"))
            below = table["fluid_below"]
            if below is not None and below > table["saturation"]:
                out.append((where, "solid_phase.fluid_below", below,
                            f"must not exceed saturation = {table['saturation']} (a particle "
                            "that becomes fluid would hold more than the solution can)"))
        porous = table["permeability"] is not None or table["grain_diameter"] is not None
        if table["permeability"] is not None and table["grain_diameter"] is not None:
            out.append((where, "solid_phase.grain_diameter", table["grain_diameter"],
                        "give permeability or grain_diameter (Kozeny-Carman), not both"))
        if porous and (solvent is not None or table["shear_modulus"] > 0.0):
            out.append((where, "solid_phase.permeability", table["permeability"],
                        "a porous phase is a fixed skeleton: it cannot also dissolve or carry "
                        "a shear modulus"))
        if porous:
            for j, other in enumerate(scene["materials"]):
                if other.get("solid_phase") is None and other["viscosity"] <= 0.0:
                    out.append((f"[[materials]] #{j + 1}", "viscosity", other["viscosity"],
                                f"must be > 0: Darcy's flow through the porous phase "
                                f"{material['name']!r} needs the pore fluid's viscosity"))
    return out


def solid_phase_fields(settings: dict) -> tuple[ParticleField, ...]:
    """The particle fields the scene's solid phases need (none without solid phases)."""
    setup = solid_phase_setup(settings)
    dim = settings["simulation"]["dimension"]
    fields: list[ParticleField] = []
    if setup.elastic:
        # the deviatoric stress of every elastic phase, flat (phase, row, column)
        fields.append(ParticleField("phase_stress", components=len(setup.elastic) * dim * dim))
    if setup.dissolving:
        dissolving = setup.dissolving

        def solid(_settings, _position, material):
            return np.isin(material, dissolving)

        fields.append(ParticleField("solid_particle", dtype="bool", initial=solid))
    if setup.porous:
        # the Darcy velocity q of the step (recomputed before it is read)
        fields.append(ParticleField("darcy_velocity", components=dim, checkpoint=False))
        # 1 where the particle's centre is inside a porous skeleton (its velocity is q)
        fields.append(ParticleField("in_skeleton", dtype="bool", checkpoint=False))
    return tuple(fields)


class SolidPhases:
    """The solid phases' passes, called by the mixture model (:class:`~multisph.mixture.ren2014
    .Ren2014` and its divergence-free variant) at its hooks."""

    def __init__(self, scene: dict, epsilon: float) -> None:
        self.setup = solid_phase_setup(scene)
        self.epsilon = epsilon
        materials = scene["materials"]
        self.density = np.array([m["density"] for m in materials], dtype=np.float64)
        self.viscosity = np.array([m["density"] * m["viscosity"] for m in materials],
                                  dtype=np.float64)
        self._darcy_step: tuple = ()
        self.nominal = np.zeros((0, 0))  # the skeletons' nominal fractions (place_skeleton)
        self.dissolved_volume = 0.0  # of the last step, all dissolving phases (log.csv)

    # ------------------------------------------------------------------ per step
    def velocity_gradient(self, sim: Simulation) -> np.ndarray:
        """The velocity gradient of every particle (:func:`velocity_gradients`)."""
        s = sim.state
        fl = sim.fluid_neighbors
        grad_v = sim.work_array("solid_phase_grad_v", (s.count, s.dim * s.dim), s.dtype)
        velocity_gradients(s.velocity, s.dtype.type(sim.particle_volume), fl.start, fl.end,
                           fl.index, fl.gradient, grad_v)
        return grad_v

    def after_drift(self, sim: Simulation, drift: np.ndarray, stress: np.ndarray) -> None:
        """After the drift pass: the skeleton's particles keep their fractions (no drift;
        their diffusion tensor dropped, their velocity comes from :meth:`correct_velocity`),
        with what the pore fluid's step needs, and the solid phases' stress in the mixture's
        stress tensor."""
        s = sim.state
        setup = self.setup
        if setup.porous:
            inside = s.in_skeleton
            share, pore, drag = self.darcy_terms(sim)
            # the pore fluid's momentum replaces the solver's update inside the skeleton
            self._darcy_step = (s.velocity[inside].astype(np.float64), share[inside],
                                pore[inside], drag[inside])
            # the skeleton's fraction is set from its fixed field, not moved by fluxes
            holds = self._porous_fraction(s.volume_fraction) > 0.0
            drift[holds] = 0.0
            stress[inside] = 0.0
        if setup.elastic:
            add_phase_stress(stress, s.phase_stress, s.volume_fraction,
                             np.array(setup.elastic, dtype=np.int64))

    def _porous_fraction(self, alpha: np.ndarray) -> np.ndarray:
        """sum_p alpha_p over the porous phases of every particle."""
        return np.sum(alpha[:, list(self.setup.porous)], axis=1)

    def darcy_terms(self, sim: Simulation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per particle: the share of the mixture's pressure force that acts on the pore
        fluid, phi rho_m / rho_f, its pore fraction phi and the drag rate
        beta = mu phi / (k rho_f), with k of the porous phase the particle holds most of
        (Kozeny-Carman with the skeleton's porosity, 1 - alpha_p of its block), rho_f and mu
        the mean of its other phases (only the particles inside the skeleton are read)."""
        s = sim.state
        alpha = s.volume_fraction.astype(np.float64)
        setup = self.setup
        fluid = np.ones(alpha.shape[1], dtype=bool)
        fluid[list(setup.porous)] = False
        pore = np.maximum(alpha[:, fluid].sum(axis=1), 1e-12)
        rho_f = alpha[:, fluid] @ self.density[fluid] / pore
        mu_f = alpha[:, fluid] @ self.viscosity[fluid] / pore
        which = np.argmax(alpha[:, list(setup.porous)], axis=1)
        permeability = np.ones(s.count)
        for index in range(len(setup.porous)):
            mine = (which == index) & s.in_skeleton
            if np.isnan(setup.permeability[index]):
                permeability[mine] = kozeny_carman(setup.grain_diameter[index],
                                                   1.0 - self.nominal[mine, index])
            else:
                permeability[mine] = setup.permeability[index]
        share = pore * s.rest_density.astype(np.float64) / rho_f
        drag = mu_f * pore / (permeability * rho_f)
        return share, pore, drag

    def correct_velocity(self, sim: Simulation) -> None:
        """After the pressure solve: porous particles take the Darcy velocity; the elastic
        phases' stress advances with the step's velocity gradient."""
        s = sim.state
        if self.setup.porous:
            start, share, pore, drag = self._darcy_step
            inside = s.in_skeleton
            dt = float(sim.dt)
            g = sim.gravity.astype(np.float64)
            # the solver's acceleration of the step, a = -grad p / rho_m + g (+ the other
            # forces), gives the pressure force -grad p = rho_m (a - g); the pore fluid takes
            # phi / rho_f of it and its own weight: free = (phi rho_m / rho_f) (a - g) + phi g
            solver = (s.velocity[inside].astype(np.float64) - start) / dt
            free = share[:, None] * (solver - g) + pore[:, None] * g
            # implicit in the drag: stable at any beta dt; q = free / beta is Darcy's
            s.velocity[inside] = (start + dt * free) / (1.0 + dt * drag)[:, None]
            s.darcy_velocity[:] = 0.0
            s.darcy_velocity[inside] = free / drag[:, None]
        if self.setup.elastic:
            grad_v = self.velocity_gradient(sim)
            self.advance_stress(s.phase_stress, grad_v, s.volume_fraction, sim.dt)

    def advance_stress(self, tau: np.ndarray, grad_v: np.ndarray, alpha: np.ndarray,
                       dt: float) -> None:
        """tau of the elastic phases by dt (:func:`update_deviatoric_stress`)."""
        setup = self.setup
        real = tau.dtype.type
        update_deviatoric_stress(tau, grad_v, alpha, np.array(setup.elastic, dtype=np.int64),
                                 np.array(setup.shear_modulus, dtype=tau.dtype),
                                 np.array(setup.yield_stress, dtype=tau.dtype),
                                 real(self.epsilon), real(dt))

    def skeleton_fields(self, sim: Simulation, index: int) -> tuple[np.ndarray, np.ndarray]:
        """alpha_p(x) of porous phase ``index`` at every particle, from one evaluation of the
        blocks' depths: ramped (the largest fraction of the blocks that hold it, ramped
        linearly over one spacing d across each face, alpha clip(1/2 + depth / d, 0, 1)) and
        nominal (the block's fraction at a centre inside it, 0 outside)."""
        s = sim.state
        ramped = np.zeros(s.count)
        nominal = np.zeros(s.count)
        periodic = [bool(p > 0.0) for p in sim.period[: s.dim]]
        for shape, low, high, fraction in self.setup.regions[index]:
            spans = [periodic[a] and abs((high[a] - low[a]) - sim.period[a]) < 1e-9
                     for a in range(s.dim)]
            depth = region_depth(s.position, shape, low, high, spans)
            np.maximum(ramped, fraction * np.clip(0.5 + depth / sim.particle_diameter, 0.0,
                                                  1.0), out=ramped)
            np.maximum(nominal, np.where(depth > 0.0, fraction, 0.0), out=nominal)
        return ramped, nominal

    def place_skeleton(self, sim: Simulation) -> None:
        """Every particle's porous fractions from the skeleton's fixed field, its other
        phases scaled to fill the rest (a particle of none takes the first fluid phase), and
        which particles lie inside the skeleton (with the nominal fractions there, which the
        step's Darcy terms read: the positions do not change in between)."""
        s = sim.state
        setup = self.setup
        alpha = s.volume_fraction
        porous = list(setup.porous)
        fluid = np.ones(alpha.shape[1], dtype=bool)
        fluid[porous] = False
        field = np.empty((s.count, len(porous)))
        self.nominal = np.empty((s.count, len(porous)))
        for index in range(len(porous)):
            field[:, index], self.nominal[:, index] = self.skeleton_fields(sim, index)
        # only the rows whose porous fractions change (so that a second call, as on resume,
        # leaves the fractions bit for bit)
        rows = np.flatnonzero(np.any(alpha[:, porous] != field.astype(alpha.dtype), axis=1))
        total = np.minimum(field[rows].sum(axis=1), 1.0)
        share = alpha[np.ix_(rows, np.flatnonzero(fluid))].astype(np.float64)
        held = share.sum(axis=1)
        empty = held <= 0.0
        share[empty] = 0.0
        share[empty, 0] = 1.0
        held[empty] = 1.0
        alpha[np.ix_(rows, np.flatnonzero(fluid))] = share * ((1.0 - total) / held)[:, None]
        alpha[np.ix_(rows, porous)] = field[rows]
        s.in_skeleton[:] = np.any(self.nominal > 0.0, axis=1)

    def dissolve(self, sim: Simulation, dt: float) -> None:
        """The dissolving phases' exchange over the step dt (:func:`dissolution_rates`), then
        the solid particles whose fraction fell below the threshold become solution particles
        (their stress of the phase is dropped where they hold no more of it)."""
        s = sim.state
        setup = self.setup
        fl = sim.fluid_neighbors
        real = s.dtype.type
        rate = sim.work_array("solid_phase_dissolution_rate", (s.count,), s.dtype)
        scale = sim.work_array("solid_phase_dissolution_scale", (s.count,), s.dtype)
        eta2 = real((LAPLACIAN_ETA * sim.smoothing_length) ** 2)
        moved = 0.0
        for index, phase in enumerate(setup.dissolving):
            solvent = setup.solvent[index]
            dissolution_rates(s.position, sim.period, s.volume_fraction, phase, solvent,
                              s.solid_particle, real(sim.particle_volume),
                              real(setup.diffusivity[index]), real(setup.saturation[index]),
                              eta2, real(dt), fl.start, fl.end, fl.index, fl.gradient, scale,
                              rate)
            change = real(dt) * rate
            change = np.maximum(change, -s.volume_fraction[:, phase])
            change = np.minimum(change, s.volume_fraction[:, solvent])
            s.volume_fraction[:, phase] += change
            s.volume_fraction[:, solvent] -= change
            moved += float(np.sum(np.maximum(change[:sim.owned_count], 0.0)))
            below = s.solid_particle & (s.volume_fraction[:, phase]
                                        < setup.fluid_below[index])
            s.solid_particle[below] = False
            # under MPI: the ghosts' fractions from their owners (the next phase reads them)
            sim.halo_refresh(s.volume_fraction, s.solid_particle)
        # the volume moved by every process's owned particles
        self.dissolved_volume = sim.global_sum(moved) * sim.particle_volume

    def summary(self, sim: Simulation) -> list[str]:
        """One line per solid phase for ``multisph info``: what it is, its coefficients and
        the step limit its parts set."""
        setup = self.setup
        names = [m["name"] for m in sim.scene.settings["materials"]]
        parts: dict[int, list[str]] = {}
        for phase, modulus, strength in zip(setup.elastic, setup.shear_modulus,
                                            setup.yield_stress, strict=True):
            speed = float(np.sqrt(modulus / self.density[phase]))
            limit = sim.cfl_factor * 0.4 * sim.particle_diameter / speed
            text = f"G = {modulus:g} Pa" + (f", von Mises yield {strength:g} Pa"
                                            if strength > 0.0 else "")
            parts.setdefault(phase, []).append(
                f"elastic ({text}; shear wave {speed:.3g} m/s, step limit {limit:.3g} s)")
        for k, phase in enumerate(setup.dissolving):
            limit = 0.125 * sim.smoothing_length**2 / setup.diffusivity[k]
            parts.setdefault(phase, []).append(
                f"dissolves into {names[setup.solvent[k]]} (D = {setup.diffusivity[k]:g} "
                f"m^2/s, saturation {setup.saturation[k]:g}, fluid below "
                f"{setup.fluid_below[k]:g}; step limit {limit:.3g} s)")
        for k, phase in enumerate(setup.porous):
            law = (f"k = {setup.permeability[k]:g} m^2" if not np.isnan(setup.permeability[k])
                   else f"Kozeny-Carman, grains of {setup.grain_diameter[k]:g} m")
            parts.setdefault(phase, []).append(f"fixed porous skeleton ({law})")
        return [f"{names[phase]}: solid phase, " + "; ".join(texts)
                for phase, texts in sorted(parts.items())]

    def time_step_limit(self, sim: Simulation) -> float:
        """dt <= 0.125 h^2 / D_dis (the explicit diffusion of the dissolved phase, as Morris et
        al. 1997, eq. 11) and dt <= 0.4 d / c_s with the shear wave speed c_s = sqrt(G / rho)
        of every elastic phase."""
        setup = self.setup
        limit = float("inf")
        for diffusivity in setup.diffusivity:
            limit = min(limit, 0.125 * sim.smoothing_length**2 / diffusivity)
        for phase, modulus in zip(setup.elastic, setup.shear_modulus, strict=True):
            speed = float(np.sqrt(modulus / self.density[phase]))
            limit = min(limit, sim.cfl_factor * 0.4 * sim.particle_diameter / speed)
        return limit
