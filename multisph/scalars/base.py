"""Scalar transport: the temperature and named concentrations that particles carry and diffuse.

Selected by ``[heat] method`` and ``[concentration] method`` in the scene. When either is
active, the simulation holds one :class:`ScalarTransport` effect (the last of
``Simulation.effects``), which updates every scalar once per step with the step's dt, in the
effects' hook :meth:`multisph.effects.Effect.transport` (after the pressure solve and the
velocity corrections, before the position update, on the neighbour lists of the step).

One step of transport:

1. per-step quantities from the step's neighbour lists: the formulation's volumes V_i = w_i /
   rho_i (``sim.fields``: m_i / rho_i, or 1 / delta_i with density contrast), the per-particle
   conductivity, heat capacity C_i and diffusivities from the materials, the held wall
   temperatures, and the constant power P_i of flux walls and heat sources (W);
2. n = ceil(dt / dt_d) explicit sub-steps of dt / n, dt_d the diffusion bound (below); each
   sub-step is one fused pass over the pairs (:func:`multisph.scalars.kernels.scalar_rates`)
   for the temperature and every species, then the updates

       heat:           Q_i = pairs + walls + P_i - lambda C_i (T_i - T_amb)   (W)
                       ``temperature_update(sim, Q, dt_sub)``: T_i += dt_sub Q_i / C_i
       concentration:  C_i += dt_sub (V_i / V0) dC_i/dt,

   dC_i/dt the pair rate per unit of the step's volume V_i and V0 the particle's own volume
   (m_i = rho0_i V0), so that the species amount sum_i V0 C_i is kept to round-off also while
   the particles move (the step's volumes change, at a free surface by tens of per cent).

The heat capacity C_i (J/K) has one owner: the heat model (m_i c_i), or a model that replaces
the temperature update (phase change, an enthalpy method: M_i c_i on the fixed thermal mass
M_i), which sets both :attr:`ScalarTransport.temperature_update` (by default the heat model's
:meth:`HeatModel.apply_heat`) and :attr:`ScalarTransport.heat_capacity`; the update, the
diffusion bound and the ambient exchange all read it. The update receives the heat power Q_i
of the sub-step in W per particle (J/s; in 2D per metre of depth). Material laws that follow
the temperature go in an effect after this one (its ``transport`` hook runs right after).

The diffusion bound of explicit integration is dt_d = f min_i(rho_i c_i h^2 / k_i) with
rho_i c_i = C_i / V (V the particle volume) for heat and
f min_i(h^2 / D_i) for every species (h the smoothing length, f = ``substep_factor`` of the
section, 0.2 by default and at most 0.3: measured on random fields on the lattice, the update
is stable up to f = 0.3 and grows from 0.35 in 3D and 0.4 in 2D, with and without free
surfaces; compare the 0.125 of Morris et al. 1997, eq. 11, for the viscous term).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Protocol

import numpy as np

from multisph.effects import Effect
from multisph.scalars.kernels import scalar_rates, wall_contact

if TYPE_CHECKING:
    from multisph.simulation import Simulation

ETA_FACTOR = 0.01
"""eta^2 = 0.01 h^2 in the pair denominator |x_ij|^2 + eta^2 (Monaghan 1992; Morris et al.
1997, eq. 8): it keeps coincident particles finite."""


class TemperatureOwner(Protocol):
    """What owns the temperature update of the heat transport: the heat model itself, or a
    model that replaces it (phase change)."""

    def apply_heat(self, sim: Simulation, power: np.ndarray, dt: float) -> None: ...

    def heat_capacity(self, sim: Simulation) -> np.ndarray: ...


class HeatModel:
    """A ``[heat]`` plug-in: declares keys and fields; ``active`` models take part in
    :class:`ScalarTransport`."""

    name = "none"
    kind = "heat"
    active = False

    def __init__(self, settings: dict) -> None:
        self.settings = settings

    def apply_heat(self, sim: Simulation, power: np.ndarray, dt: float) -> None:
        """Turn the heat power Q_i (W) of a sub-step of length dt into temperature."""

    def heat_capacity(self, sim: Simulation) -> np.ndarray:
        """C_i (J/K): the heat a particle takes per kelvin, what :meth:`apply_heat` divides a
        power by; the diffusion bound and the ambient exchange read the same array."""
        raise NotImplementedError


class ConcentrationModel:
    """A ``[concentration]`` plug-in; the ``none`` one carries no species."""

    name = "none"
    kind = "concentration"
    active = False

    def __init__(self, settings: dict) -> None:
        self.settings = settings
        self.species: list[str] = []


def species_field(name: str) -> str:
    """The particle field that holds species ``name``."""
    return f"concentration_{name}"


class ScalarTransport(Effect):
    """Advances the temperature and the concentrations (module docstring)."""

    name = "scalar_transport"
    kind = "heat"
    order = 40

    def owned(self) -> tuple[str, ...]:
        """The temperature (with [heat]) and every species' concentration field."""
        arrays = ("temperature",) if self.heat is not None else ()
        return arrays + tuple(species_field(name) for name in self.species)

    def __init__(self, settings: dict, heat: HeatModel | None,
                 concentration: ConcentrationModel | None) -> None:
        self.scene_settings = settings
        self.heat = heat if heat is not None and heat.active else None
        # the temperature update of a sub-step, (sim, Q, dt) -> None: the heat model's, unless
        # a phase-change model takes it over (multisph.phase_change)
        # the owner of the temperature update and of the heat capacity C_i (J/K) it divides a
        # power by: the heat model (m_i c_i), or a phase-change model (M_i c_i) that
        # set_temperature_owner installs; the update, the sub-step bound and the ambient
        # exchange all read the one owner
        self.temperature_owner = self.heat
        self.concentration = (concentration if concentration is not None
                              and concentration.active else None)
        self.species = self.concentration.species if self.concentration else []
        materials = settings["materials"]
        # per-material tables (float64); zeros without [heat], where the kernels skip them
        self.conductivity = np.zeros(len(materials))
        self.specific_heat = np.zeros(len(materials))
        if self.heat is not None:
            self.conductivity[:] = [m["conductivity"] for m in materials]
            self.specific_heat[:] = [m["specific_heat"] for m in materials]
        self._empty = np.empty(0)  # the temperature and powers of a run without [heat]
        self._walls_off: tuple[np.ndarray, np.ndarray] | None = None
        self.diffusivity = np.array(
            [[(m.get("diffusivity") or {}).get(name, 0.0) for name in self.species]
             for m in materials], dtype=float).reshape(len(materials), len(self.species))
        self.substeps = 0  # of the last step
        self.last_power: np.ndarray | None = None  # the constant power P_i of the last step

    def set_temperature_owner(self, owner: TemperatureOwner) -> None:
        """Hand the temperature update and the heat capacity to ``owner`` (phase change: the
        enthalpy method updates h and from it T, the phase, rest density and mass)."""
        self.temperature_owner = owner

    def temperature_update(self, sim: Simulation, power: np.ndarray, dt: float) -> None:
        """The owner's update of a sub-step's heat power Q_i (W) into temperature."""
        self.temperature_owner.apply_heat(sim, power, dt)

    def heat_capacity(self, sim: Simulation) -> np.ndarray:
        """The owner's C_i (J/K)."""
        return self.temperature_owner.heat_capacity(sim)

    # ------------------------------------------------------------ per-step parts
    def _no_walls(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """No held walls (a run without [heat]): flags and temperatures of ``count`` boundary
        particles, made once."""
        if self._walls_off is None or self._walls_off[0].size != count:
            self._walls_off = np.zeros(count, dtype=np.bool_), np.zeros(count)
        return self._walls_off

    def volumes(self, sim: Simulation) -> np.ndarray:
        """V_i = w_i / rho_i of the multiphase formulation (m_i / rho_i, or 1 / delta_i)."""
        f = sim.fields
        out = sim.scratch("scalar_volume", sim.state.density)
        np.divide(f.weight, f.density, out=out)
        return out

    def diffusion_bound(self, sim: Simulation) -> float:
        """dt_d: the largest stable explicit sub-step (module docstring)."""
        s = sim.state
        h2 = sim.smoothing_length**2
        bound = math.inf
        if self.heat is not None and s.count:
            k = self.conductivity[s.material]
            conducting = k > 0.0
            if conducting.any():
                # rho_i c_i = C_i / V: the heat capacity the update divides by, per volume
                rho_c = self.heat_capacity(sim)[conducting] / sim.particle_volume
                bound = self.heat.substep_factor * float(np.min(rho_c * h2 / k[conducting]))
        if self.species and s.count:
            d = self.diffusivity[s.material].max()
            if d > 0.0:
                bound = min(bound, self.concentration.substep_factor * h2 / float(d))
        return bound

    def substep_count(self, sim: Simulation, dt: float) -> int:
        bound = sim.global_min(self.diffusion_bound(sim))
        return max(1, math.ceil(dt / bound * (1.0 - 1e-12))) if bound < math.inf else 1

    # ------------------------------------------------------------------ the hook
    def transport(self, sim: Simulation, dt: float) -> None:
        s = sim.state
        if dt <= 0.0 or (not s.count and sim.parallel is None):
            return  # (an MPI piece without particles still joins the exchanges)
        fl, bl, b = sim.fluid_neighbors, sim.boundary_neighbors, sim.boundary
        volume = self.volumes(sim)
        dtype = np.float64  # the scalars are float64 in either precision (cleary1999)
        period = sim.period
        eta2 = ETA_FACTOR * sim.smoothing_length**2
        heat = self.heat
        if heat is not None:
            temperature = s.temperature
            held, wall_temperature = heat.wall_temperatures(sim)
            power = heat.constant_power(sim, volume)
            self.last_power = power
            q = sim.scratch("scalar_heat_power", s.temperature)
        else:
            temperature = q = power = self._empty
            held, wall_temperature = self._no_walls(b.count)
        species = len(self.species)
        concentration = sim.work_array("scalar_concentration", (s.count, species), dtype)
        for k, name in enumerate(self.species):
            concentration[:, k] = s.extra[species_field(name)]
        rate = sim.work_array("scalar_concentration_rate", (s.count, species), dtype)
        volume_ratio = sim.scratch("scalar_volume_ratio", volume) if species else volume
        if species:
            np.divide(volume, sim.particle_volume, out=volume_ratio)
        n = self.substep_count(sim, dt)
        self.substeps = n
        h = dt / n
        any_held = bool(held.any())
        for _ in range(n):
            scalar_rates(s.position, volume, s.material, self.conductivity, temperature,
                         self.diffusivity,
                         concentration, fl.start, fl.end, fl.index, fl.gradient, b.position,
                         b.volume, bl.start, bl.end, bl.index, bl.gradient, held,
                         wall_temperature, any_held, float(eta2), period, q, rate)
            if heat is not None:
                q += power
                if heat.ambient_coefficient > 0.0:  # on the capacity of this sub-step's phase
                    q -= heat.ambient_coefficient * self.heat_capacity(sim) * (
                        temperature - heat.ambient_temperature)
                self.temperature_update(sim, q, h)
            if species:
                # the pair rates are per unit of the step's volume V_i; on the particle's own
                # volume V0 (m_i = rho0_i V0) the species amount sum_i V0 C_i is kept exactly
                # while the particles move and their kernel volumes change
                concentration += h * rate * volume_ratio[:, None]
            # under MPI: the ghosts' temperatures and concentrations from their owners
            sim.halo_refresh(*[a for a in (temperature, concentration) if a.size])
        for k, name in enumerate(self.species):
            s.extra[species_field(name)][:] = concentration[:, k]

    def step_figures(self, sim: Simulation) -> dict:
        """The explicit sub-steps of the step (``log.csv``: mean_scalar_substeps)."""
        return {"scalar_substeps": self.substeps}

    def state_problem(self, sim: Simulation) -> str | None:
        """A temperature that is not finite or below 0 K, or a concentration that is
        not finite: the heat or species brought in outran the particles' capacity."""
        s = sim.state
        if not s.count:
            return None
        if self.heat is not None:
            t = s.temperature
            bad = ~np.isfinite(t) | (t < 0.0)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                name = self.scene_settings["materials"][int(s.material[i])]["name"]
                return (f"a particle of {name!r} reached a temperature of {float(t[i]):.4g} K: "
                        "the heat brought in ([heat] sources, heat_flux of the walls, the "
                        "ambient exchange) outruns the particles' heat capacity")
        for name in self.species:
            c = s.extra[species_field(name)]
            if not np.all(np.isfinite(c)):
                return f"the concentration {name!r} became non-finite"
        return None

    def time_step_limit(self, sim: Simulation) -> float:
        """No limit: the transport sub-steps instead (module docstring)."""
        return float("inf")


def wall_areas(spec: dict, periodic, dim: int) -> float:
    """The surface area of a ``[[boundaries]]`` entry (m^2; in 2D the length of its outline, per
    metre of depth): a box container's faces across its non-periodic axes (the faces of
    periodic axes are not walls), a box obstacle's faces, a sphere's (circle's) surface, a
    mesh's triangles."""
    kind = spec["type"]
    if kind in ("box", "box_obstacle"):
        extent = np.asarray(spec["max"], dtype=float) - np.asarray(spec["min"], dtype=float)
        area = 0.0
        for k in range(dim):
            if kind == "box" and periodic[k]:
                continue
            area += 2.0 * float(np.prod(np.delete(extent, k)))
        return area
    if kind == "sphere":
        r = spec["radius"]
        return 2.0 * math.pi * r if dim == 2 else 4.0 * math.pi * r * r
    from multisph.boundary.shapes import load_mesh

    return float(load_mesh(spec["file"], spec["scale"] or (1.0, 1.0, 1.0),
                           spec["translation"] or (0.0, 0.0, 0.0)).area)


def flux_power(sim: Simulation, slots: list[tuple[int, float]], b_slot: np.ndarray,
               out: np.ndarray) -> None:
    """Add the power of the flux walls to ``out`` (W per particle).

    Flux wall e (a ``[[boundaries]]`` entry with ``thermal = "flux"``, q_e = ``heat_flux`` in
    W/m^2, area A_e) delivers the power q_e A_e into the fluid, shared out over the fluid
    particles in contact with it in proportion to their contact weights s_ie
    (:func:`multisph.scalars.kernels.wall_contact`): P_i = q_e A_e s_ie / sum_k s_ke. The sum of
    the shares is q_e A_e exactly; a wall that no fluid particle touches delivers nothing.
    """
    s, bl, b = sim.state, sim.boundary_neighbors, sim.boundary
    contact = np.empty((s.count, len(slots)), dtype=s.dtype)
    wall_contact(s.position, b.position, b.volume, bl.start, bl.end, bl.index, bl.gradient,
                 b_slot, len(slots), sim.period, contact)
    owned = sim.owned_count  # under MPI the shares are summed over the owned particles
    for e, (_, total) in enumerate(slots):
        weight = contact[:, e].astype(np.float64)
        norm = sim.exact_sum(weight[:owned])  # the same bits on any number of processes
        if norm > 0.0:
            out += (total * weight / norm).astype(out.dtype)
