"""The mixture model of Ren, Li, Yan, Lin, Bonet & Hu 2014 ("Multiple-fluid SPH simulation using
a mixture model", ACM TOG 33(5), article 171) on weakly compressible SPH.

The phases are the scene's ``[[materials]]`` in their order; every particle carries their
volume fractions (the field ``volume_fraction``, one column per material) and moves with the
mixture velocity v_m. A step follows the paper's three loops over the particles:

1. density and pressure: the particle's mass m = V rho_m, rest density rho_m and viscosity
   (:func:`~multisph.mixture.kernels.mixture_properties`, before the neighbour search), then the
   WCSPH solver's summation density and Tait pressure on them;
2. the drift velocities u_mk (:func:`~multisph.mixture.kernels.drift_velocities`), then the
   diffusion tensor's force and the rate of the volume fractions
   (:func:`~multisph.mixture.kernels.fraction_rate_and_drift_force`), in ``accelerate``;
3. the pressure force and the advection (the WCSPH step), after which the fractions advance
   with the step's dt, clamped and renormalised
   (:func:`~multisph.mixture.kernels.advance_fractions`, in ``correct_positions``).

The paper's pressure correction for the change of volume fractions (dp = -K sum_k rho_k
d alpha_k for p = K (rho - rho_m)) is the state equation itself here: the next step's Tait
pressure is evaluated with the updated rest density rho_m and the updated masses.

Where this departs from the paper's discretisation, for reasons measured in docs/methods.md
("Mixture model"): the slip and pressure drifts move the fractions with an upwind pair flux
that returns the pair's net volume flux (``fraction_flux = "upwind"``; Ren et al.'s symmetric
form is ``"central"``), the Brownian term is a flux inside a miscibility group, and the
diffusion tensor leaves out the Brownian part of the drift.

Miscibility comes in groups of phases (``[mixture] groups``): phases in one group are miscible
and share the pressure by volume, p_k = (alpha_k / alpha_G) p; phases in different groups are
immiscible, p_k = p. A pair table that is not transitive (a miscible with b, b with c, but a not
with c) cannot be written as groups, and the model does not take one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from multisph.fields import ParticleField
from multisph.mixture.base import MixtureModel
from multisph.mixture.kernels import (
    advance_fractions,
    drift_velocities,
    exchange_momentum,
    fraction_rate_and_drift_force,
    group_fractions,
    mixture_properties,
    neighbourhood_mean,
    phase_pressures,
)
from multisph.mixture.solid_phases import (
    SolidPhases,
    solid_phase_fields,
    solid_phase_refusals,
)

if TYPE_CHECKING:
    from multisph.simulation import Simulation

REPAIR_ROUND_OFF = 1e-9
"""A particle's fractions count as repaired when the clamping and renormalisation moved more
than this (a fraction of its volume) in a step, or 100 times the precision's epsilon if that is
larger: above the round-off of fluxes that keep the sum."""
FRACTION_TOLERANCE = 1e-6
"""How far the fractions of a ``[[fluid_blocks]]`` or ``[[emitters]]`` entry may sum from 1."""

_FRACTIONS_KEY = ("table", None, None, (
    "With [mixture] model = \"ren2014\" or \"jiang2020\": the volume fractions of the "
    "particles, a table of material names and fractions >= 0 that sum to 1, e.g. "
    "{ oil = 0.5, water = 0.5 } "
    "(materials left out have 0). Give `material` or `fractions`; `material` = \"x\" is the "
    "pure phase x, and with `fractions` it may be left out (it is the phase of largest "
    "fraction)."))


def fraction_refusals(scene: dict, table: dict, where: str) -> list[tuple[str, str, Any, str]]:
    """Why the ``fractions`` of a block or emitter entry cannot be used (empty: they can)."""
    fractions = table.get("fractions")
    if fractions is None:
        return []
    names = [m["name"] for m in scene["materials"]]
    for name, value in fractions.items():
        if name not in names:
            return [(where, f"fractions.{name}", value,
                     "unknown material; allowed are " + ", ".join(map(repr, names)))]
        if (not isinstance(value, int | float) or isinstance(value, bool)
                or not np.isfinite(value) or value < 0.0):
            return [(where, f"fractions.{name}", value, "must be a finite number >= 0")]
    total = float(sum(fractions.values()))
    if abs(total - 1.0) > FRACTION_TOLERANCE:
        return [(where, "fractions", fractions,
                 f"the fractions sum to {total:.9g}; they must sum to 1 (within "
                 f"{FRACTION_TOLERANCE:g})")]
    return []


def fraction_vector(scene: dict, table: dict) -> np.ndarray:
    """The fractions of a block or emitter entry in material order, normalised to sum 1."""
    names = [m["name"] for m in scene["materials"]]
    values = np.array([float(table["fractions"].get(name, 0.0)) for name in names])
    return values / values.sum()


def dominant_material(scene: dict, table: dict) -> str:
    """The material of largest fraction of an entry with ``fractions`` (the first on a tie)."""
    names = [m["name"] for m in scene["materials"]]
    return names[int(np.argmax(fraction_vector(scene, table)))]


def phase_groups(scene: dict) -> list[list[str]]:
    """The miscibility groups of a validated scene: ``[mixture] groups`` or one per phase."""
    groups = scene["mixture"].get("groups")
    if groups is None:
        return [[m["name"]] for m in scene["materials"]]
    return groups


class Ren2014(MixtureModel):
    """Volume fractions with drift velocities (slip, pressure and Brownian diffusion terms),
    the diffusion tensor in the momentum equation and miscibility groups, on WCSPH."""

    name = "ren2014"
    # the momentum the fractions' mass takes along between particles (exchange_momentum);
    # switched off only to show what it does (tests)
    conserve_momentum = True
    scene_keys = {
        "groups": ("list", None, None, (
            "The miscibility groups: a list of lists of material names, every material in "
            "exactly one group, e.g. [[\"red\", \"green\"], [\"blue\"]]. Phases in one group "
            "are miscible (they share the pressure by volume, p_k = alpha_k / alpha_group p); "
            "phases in different groups are immiscible (p_k = p). Unset: every material its "
            "own group (all immiscible). A non-transitive pair table cannot be expressed.")),
        "slip": ("float", 0.0, "non-negative", (
            "The slip coefficient tau of the drift velocity in m^3 s / kg (Ren et al. 2014): "
            "the drift of phase k is tau (rho_k - sum c rho) (g - a) - tau (grad p_k - "
            "sum c grad p). A 50/50 column of height H with densities rho_1 > rho_2 separates "
            "in about H / (tau (rho_1 - rho_2) g). One value for all phases: the paper's form "
            "keeps sum_k c_k u_mk = 0 only with a common tau.")),
        "diffusion": ("float", 0.0, "non-negative", (
            "The Brownian diffusion coefficient sigma in m^2/s (Ren et al. 2014): the "
            "drift term -sigma (grad alpha_k / alpha_k - grad rho_m / rho_m). It acts between "
            "the phases of one group (immiscible phases do not diffuse into each other). One "
            "value for all phases, as for slip.")),
        "fraction_epsilon": ("float", 1e-5, (0.0, 0.1), (
            "A phase whose volume fraction in a particle is below this has no drift velocity "
            "there (u_mk = 0); the other phases' drifts keep sum_k c_k u_mk = 0.")),
        "acceleration_limit": ("float", 100.0, "non-negative", (
            "The largest mixture acceleration |a_m| in m/s^2 that the slip term tau (rho_k - "
            "sum c rho) (g - a_m) takes: a safeguard at about 10 g against a solver's impulse "
            "(a_m itself is defined below).")),
        "acceleration_time": ("float", 0.02, "non-negative", (
            "a_m of the slip term is the mean acceleration of the particle's kernel "
            "neighbourhood (sum_j m_j W_ij a_j / sum_j m_j W_ij, in which the pair forces "
            "inside it cancel), a_j the particle's whole velocity change per step over dt, "
            "averaged exponentially over this time in s (0: the last step's). A mixture in "
            "free fall then has g - a_m = 0, one spun at omega slips outward at tau drho "
            "omega^2 r.")),
        "fraction_flux": ("choice", "upwind", ("upwind", "central"), (
            "How the slip and pressure drifts move the volume fractions between two "
            "particles. \"upwind\": each phase's flux takes the fraction of the particle it "
            "leaves, and the pair's net volume flux flows back as the upwind mixture, so "
            "every phase keeps its volume and alpha stays >= 0 (docs/methods.md). "
            "\"central\": Ren et al.'s symmetric form (alpha_i u_i + alpha_j u_j) . grad W, "
            "which takes phases from particles that have none (they are clamped to 0 and "
            "renormalised: 15 % of a phase's volume moved in the unmixing column of "
            "multisph validate mixture_unmixing). The Brownian flux is central in both.")),
    }
    table_keys = {"fluid_blocks": {"fractions": _FRACTIONS_KEY},
                  "emitters": {"fractions": _FRACTIONS_KEY}}

    @classmethod
    def check(cls, scene: dict) -> list[tuple[str, str, Any, str]]:
        if scene["pressure"]["solver"] != "wcsph":
            return [("pressure", "solver", scene["pressure"]["solver"],
                     "[mixture] model = 'ren2014' runs on the weakly compressible solver: "
                     "set [pressure] solver = 'wcsph'")]
        return []

    @classmethod
    def check_complete(cls, scene: dict) -> list[tuple[str, str, Any, str]]:
        names = [m["name"] for m in scene["materials"]]
        if len(names) < 2:
            return [("[[materials]]", "name", names,
                     f"[mixture] model = '{cls.name}' needs at least two materials (the phases)")]
        groups = scene["mixture"]["groups"]
        if groups is not None:
            seen: list[str] = []
            for group in groups:
                if (not isinstance(group, list) or not group
                        or not all(isinstance(name, str) for name in group)):
                    return [("[mixture]", "groups", groups,
                             "must be a list of non-empty lists of material names")]
                for name in group:
                    if name not in names:
                        return [("[mixture]", "groups", groups,
                                 f"{name!r} is no material; allowed are "
                                 + ", ".join(map(repr, names)))]
                    if name in seen:
                        return [("[mixture]", "groups", groups,
                                 f"{name!r} is in two groups; every material must be in "
                                 "exactly one")]
                    seen.append(name)
            missing = [name for name in names if name not in seen]
            if missing:
                return [("[mixture]", "groups", groups,
                         f"{', '.join(map(repr, missing))} in no group; every material must "
                         "be in exactly one")]
        out: list[tuple[str, str, Any, str]] = []
        for table in ("fluid_blocks", "emitters"):
            for i, entry in enumerate(scene[table], 1):
                where = f"[[{table}]] #{i}"
                refused = fraction_refusals(scene, entry, where)
                if refused:
                    return refused
                if entry.get("fractions") is not None:
                    dominant = dominant_material(scene, entry)
                    if entry["material"] != dominant:
                        out.append((where, "material", entry["material"],
                                    f"with fractions the material is the phase of largest "
                                    f"fraction, {dominant!r}: leave material out"))
        out.extend(solid_phase_refusals(scene))
        return out

    @classmethod
    def entry_material(cls, scene: dict, table: dict, where: str) -> tuple[str | None, list]:
        """The material of a block or emitter entry that gives ``fractions`` and no
        ``material``: the phase of largest fraction (or the refusal of its fractions)."""
        if table.get("fractions") is None:
            return None, []
        refused = fraction_refusals(scene, table, where)
        if refused:
            return None, refused
        return dominant_material(scene, table), []

    @classmethod
    def scene_fields(cls, settings: dict) -> tuple[ParticleField, ...]:
        phases = len(settings["materials"])
        dim = settings["simulation"]["dimension"]

        def pure(_settings, _position, material):
            return np.eye(phases)[material]

        return (
            ParticleField("volume_fraction", components=phases, initial=pure,
                          source_key="fractions", from_source=fraction_vector),
            # a_m of the last step, for the slip term of the next one (NaN: not measured yet)
            ParticleField("mixture_acceleration", components=dim, default=float("nan"),
                          frame=False),
            # the velocity at the end of the last step (NaN: none yet, a new particle), from
            # which a_m is the whole velocity change of a step, every solve included
            ParticleField("mixture_last_velocity", components=dim, default=float("nan"),
                          frame=False),
            *solid_phase_fields(settings),
        )

    # ------------------------------------------------------------------ the step
    def __init__(self, settings: dict) -> None:
        super().__init__(settings)
        self.slip = float(settings["slip"])
        self.diffusion = float(settings["diffusion"])
        self.epsilon = float(settings["fraction_epsilon"])
        self.acceleration_limit = float(settings["acceleration_limit"])
        self.acceleration_time = float(settings["acceleration_time"])
        self.upwind = settings["fraction_flux"] == "upwind"
        self._phases: tuple | None = None
        self._solids: SolidPhases | None = None
        self.drift: np.ndarray | None = None
        self.repaired = (0, 0.0)  # (particles, volume) the last step's repair moved

    def phases(self, sim: Simulation) -> tuple:
        """(rho_k, mu_k, group index per phase, miscible per phase), built on first use."""
        if self._phases is None:
            scene = sim.scene.settings
            materials = scene["materials"]
            names = [m["name"] for m in materials]
            density = np.array([m["density"] for m in materials], dtype=sim.dtype)
            viscosity = np.array([m["density"] * m["viscosity"] for m in materials],
                                 dtype=sim.dtype)
            group = np.zeros(len(names), dtype=np.int32)
            miscible = np.zeros(len(names), dtype=np.bool_)
            for g, members in enumerate(phase_groups(scene)):
                for name in members:
                    group[names.index(name)] = g
                    miscible[names.index(name)] = len(members) > 1
            self._phases = (density, viscosity, group, miscible)
        return self._phases

    def solids(self, sim: Simulation) -> SolidPhases | None:
        """The scene's solid phases (Yan et al. 2016), or None where it has none."""
        if self._solids is None:
            self._solids = SolidPhases(sim.scene.settings, self.epsilon)
        return self._solids if self._solids.setup.any else None

    def prepare_particles(self, sim: Simulation) -> None:
        """Mass, rest density, viscosity and material of every particle from its fractions."""
        s = sim.state
        density, viscosity, _, _ = self.phases(sim)
        solids = self.solids(sim)
        if solids is not None and solids.setup.porous:
            solids.place_skeleton(sim)  # the fixed skeleton's fractions at the positions
        mixture_properties(s.volume_fraction, density, viscosity,
                           s.dtype.type(sim.particle_volume), s.rest_density, s.mass,
                           s.kinematic_viscosity, s.material)

    def accelerate(self, sim: Simulation) -> None:
        """Drift velocities, the diffusion tensor's acceleration and D alpha / Dt."""
        stress = self._drift_pass(sim)
        self._fraction_pass(sim, sim.state.velocity, self.drift, stress)

    def _drift_pass(self, sim: Simulation) -> np.ndarray:
        """The first pass over the pairs: the drift velocities (``self.drift``), the Brownian
        fluxes (``self.diffusive_flux``); returns the diffusion tensor's stress."""
        s = sim.state
        density, _, group, miscible = self.phases(sim)
        n, phases, dim = s.count, density.size, s.dim
        real = s.dtype.type
        alpha = s.volume_fraction
        pk = sim.work_array("mixture_phase_pressure", (n, phases), s.dtype)
        phase_pressures(alpha, s.pressure, group, miscible, real(self.epsilon), pk)
        body = sim.work_array("mixture_body_force", (n, dim), s.dtype)
        fl = sim.fluid_neighbors
        # a_m: the mean acceleration of the particle's kernel neighbourhood (its own time-
        # averaged velocity change, averaged over the neighbours' mass), then g - a_m
        measured = sim.work_array("mixture_measured_acceleration", (n, dim), s.dtype)
        np.copyto(measured, s.mixture_acceleration)
        measured[~np.isfinite(measured)] = 0.0  # not measured yet: taken as at rest
        neighbourhood_mean(s.position, sim.period, s.mass, measured, real(sim.support_radius),
                           sim.kernel_kind, fl.start, fl.end, fl.index, body)
        self._cap(body)
        np.subtract(sim.gravity, body, out=body)
        grad_alpha = sim.work_array("mixture_grad_alpha", (n, phases, dim), s.dtype)
        grad_pressure = sim.work_array("mixture_grad_pressure", (n, phases, dim), s.dtype)
        self.drift = sim.work_array("mixture_drift", (n, phases, dim), s.dtype)
        stress = sim.work_array("mixture_stress", (n, dim, dim), s.dtype)
        self.settling = sim.work_array("mixture_settling", (n, phases, dim), s.dtype)
        self.diffusive_flux = sim.work_array("mixture_diffusive_flux", (n, phases, dim),
                                             s.dtype)
        drift_velocities(alpha, pk, density, group, real(sim.particle_volume), body,
                         real(self.slip), real(self.diffusion), real(self.epsilon), fl.start,
                         fl.end, fl.index, fl.gradient, grad_alpha, grad_pressure, self.drift,
                         self.diffusive_flux, stress, self.settling)
        solids = self.solids(sim)
        if solids is not None:
            solids.after_drift(sim, self.drift, stress)
        # under MPI: the ghosts' drift, fluxes and stress, which the fraction pass reads
        sim.halo_refresh(self.drift, self.diffusive_flux, stress, self.settling)
        return stress

    def _fraction_pass(self, sim: Simulation, velocity: np.ndarray, drift: np.ndarray,
                       stress: np.ndarray) -> None:
        """The second pass: D alpha_k / Dt (``self.rate``) of the fractions moved by
        ``velocity`` and ``drift``, and the diffusion tensor's acceleration."""
        s = sim.state
        n, phases = s.volume_fraction.shape
        fl = sim.fluid_neighbors
        self.rate = sim.work_array("mixture_rate", (n, phases), s.dtype)
        pair_flux = sim.work_array("mixture_pair_flux", (n, phases), s.dtype)
        self.mass_rate = sim.work_array("mixture_mass_rate", (n,), s.dtype)
        self.momentum_rate = sim.work_array("mixture_momentum_rate", s.velocity.shape, s.dtype)
        density, _, group, _ = self.phases(sim)
        present = sim.work_array("mixture_group_fraction", (n, phases), s.dtype)
        group_fractions(s.volume_fraction, group, present)
        fraction_rate_and_drift_force(velocity, s.volume_fraction, drift, self.diffusive_flux,
                                      stress, s.rest_density, s.dtype.type(sim.particle_volume),
                                      self.upwind, fl.start, fl.end, fl.index, fl.gradient,
                                      pair_flux, self.rate, s.acceleration, density, s.velocity,
                                      self.mass_rate, self.momentum_rate, present,
                                      self.settling, s.dtype.type(self.epsilon))

    def time_step_limit(self, sim: Simulation) -> float:
        """dt <= 0.125 h^2 / D for the diffusion of the fractions (as Morris et al. 1997,
        eq. 11, for momentum), D = sigma plus, in a group of miscible phases, tau max p (the
        pressure term -tau grad(alpha_k p) diffuses alpha_k with tau p); and the drift's CFL
        condition dt <= 0.4 d / max |u_mk|."""
        limit = float("inf")
        spread = 0.0
        _, _, _, miscible = self.phases(sim)
        if miscible.any() and sim.state.count:
            spread = self.diffusion + self.slip * max(float(np.max(sim.state.pressure)), 0.0)
        if spread > 0.0:
            limit = 0.125 * sim.smoothing_length**2 / spread
        if self.drift is not None and self.drift.size:
            fastest = float(np.sqrt(np.max(np.sum(self.drift.astype(np.float64) ** 2,
                                                  axis=2))))
            if fastest > 0.0:
                limit = min(limit, sim.cfl_factor * 0.4 * sim.particle_diameter / fastest)
        return min(limit, self.solid_time_step_limit(sim))

    def solid_time_step_limit(self, sim: Simulation) -> float:
        """The solid phases' limit (:meth:`SolidPhases.time_step_limit`), inf without."""
        solids = self.solids(sim)
        return float("inf") if solids is None else solids.time_step_limit(sim)

    def correct_velocity(self, sim: Simulation) -> dict | None:
        """The solid phases after the pressure solve: Darcy velocities in porous skeletons,
        the elastic phases' stress update."""
        solids = self.solids(sim)
        if solids is not None:
            solids.correct_velocity(sim)
        return None

    def transport(self, sim: Simulation, dt: float) -> None:
        """The dissolving solid phases dissolve over the step (also with [simulation] flow =
        false, where only this hook runs)."""
        solids = self.solids(sim)
        if solids is not None and solids.setup.dissolving:
            solids.dissolve(sim, dt)

    def correct_positions(self, sim: Simulation, dt: float) -> None:
        """The fractions advance with the step's dt; a_m of the step for the next one."""
        s = sim.state
        repaired = sim.work_array("mixture_repaired", (s.count,), np.float64)
        advance_fractions(s.volume_fraction, self.rate, s.dtype.type(dt), repaired)
        # what the clamping and renormalisation moved (log.csv), beyond round-off
        fixed = repaired > max(REPAIR_ROUND_OFF, 100.0 * float(np.finfo(s.dtype).eps))
        fixed[sim.owned_count:] = False  # under MPI: the owned particles, summed over pieces
        self.repaired = (int(sim.global_sum(int(np.count_nonzero(fixed)))),
                         float(sim.global_sum(float(np.sum(repaired[fixed]))))
                         * sim.particle_volume)
        if self.conserve_momentum:
            density, _, _, _ = self.phases(sim)
            exchange_momentum(s.volume_fraction, density, s.dtype.type(sim.particle_volume),
                              s.mass, self.mass_rate, self.momentum_rate, s.dtype.type(dt),
                              s.velocity)
        accel = s.mixture_acceleration
        step = sim.work_array("mixture_step_acceleration", accel.shape, accel.dtype)
        last = s.mixture_last_velocity
        np.subtract(s.velocity, last, out=step)  # the step's whole velocity change
        step /= dt
        last[:] = s.velocity
        # exponential average over acceleration_time: WCSPH's step-to-step accelerations
        # carry the acoustic noise of the pressure; a particle's first measured step starts
        # it (a new particle has no last velocity, its a_m stays unmeasured: NaN)
        weight = 1.0 if self.acceleration_time <= 0.0 else min(1.0, dt / self.acceleration_time)
        first = ~np.isfinite(accel[:, 0])
        accel += weight * (step - accel)
        accel[first] = step[first]

    def step_figures(self, sim: Simulation) -> dict:
        """The particles whose fractions the clamping and renormalisation repaired in the step,
        and the volume it moved between phases (``log.csv``)."""
        count, volume = self.repaired
        self.repaired = (0, 0.0)
        figures = {"mixture_repaired_particles": count, "mixture_repaired_volume": volume}
        solids = self.solids(sim)
        if solids is not None and solids.setup.dissolving:
            figures["dissolved_volume"] = solids.dissolved_volume
        return figures

    def _cap(self, accel: np.ndarray) -> None:
        """Cut the mixture accelerations longer than ``acceleration_limit`` to that length."""
        length = np.sqrt(np.sum(accel.astype(np.float64) ** 2, axis=1))
        too_long = length > self.acceleration_limit
        if too_long.any():
            accel[too_long] *= (self.acceleration_limit / length[too_long])[:, None]
