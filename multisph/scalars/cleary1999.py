"""Heat conduction and species diffusion in the conservative pair form of Cleary & Monaghan
(1999, "Conduction modelling using smoothed particle hydrodynamics", J. Comput. Phys. 148,
section 2: the SPH conduction equation with the harmonic-mean conductivity), on Brookshaw's
(1985) second derivative; the kernels are in :mod:`multisph.scalars.kernels`, the step in
:mod:`multisph.scalars.base`.

Heat (``[heat] method = "cleary1999"``): the field ``temperature`` (K), per material
``conductivity`` k (W/(m K)), ``specific_heat`` c (J/(kg K)) and the initial ``temperature``
(fluid blocks and emitters may override it). Walls (``[[boundaries]] thermal``):

- ``"insulated"`` (default): the wall's particles exchange no heat;
- ``"temperature"``: its particles are held at the entry's ``temperature`` and exchange heat
  with the fluid in the same pair form, with their volumes V_b and the fluid's conductivity;
- ``"flux"``: ``heat_flux`` q (W/m^2, positive into the fluid) over the entry's area A delivers
  q A into the fluid particles that touch it (:func:`multisph.scalars.base.flux_power`).

Sources (``[heat] sources``): boxes ``{min, max, power}`` (W in all, shared over the particles
inside by volume, P_i = P V_i / sum V) or ``{min, max, power_density}`` (W/m^3, P_i = p V_i); a
negative value is a sink. Ambient exchange (``ambient_coefficient`` lambda in 1/s,
``ambient_temperature``): Newton cooling of every particle, dT_i/dt = -lambda (T_i - T_amb).

Concentration (``[concentration] method = "cleary1999"``): the species of ``species``, each a
field ``concentration_<name>`` (amount per unit volume), per material ``diffusivity = {name =
D}`` (m^2/s) and initial ``concentration = {name = C}``, overridden by fluid blocks and
emitters. dC_i/dt = sum_j V_j D_ij 2 (C_i - C_j) F_ij conserves sum_i V_i C_i; with equal
diffusivities it is the colour diffusion dC_i/dt = D sum_j V_j (C_j - C_i) lap W_ij with
Brookshaw's lap W_ij = -2 F_ij (Mueller et al. 2005). Walls are impermeable.

The phase-change API: :meth:`Cleary1999Heat.apply_heat` turns the heat power of a sub-step
into temperature (T += dt Q / (m c)); an enthalpy model subclasses this class and overrides it.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

import numpy as np

from multisph.fields import ParticleField
from multisph.scalars.base import (
    ConcentrationModel,
    HeatModel,
    flux_power,
    species_field,
    wall_areas,
)

if TYPE_CHECKING:
    from multisph.simulation import Simulation

THERMAL_CONDITIONS = ("insulated", "temperature", "flux")
SPECIES_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}")
MAX_SPECIES = 16
MAX_SUBSTEPS = 10_000
"""The most diffusion sub-steps a step of ``[time] max_dt`` (or ``dt``) may need: beyond, a
conductivity or diffusivity is refused on load (a step would take minutes, or never end)."""


def _substep_refusal(scene: dict, where: str, key: str, value, rate: float,
                     factor: float, what: str = "diffusivity") -> list:
    """Refuse a material whose diffusion bound ``factor`` h^2 / rate (rate = k / (rho c) or D,
    m^2/s) needs more than MAX_SUBSTEPS sub-steps per step of the scene's largest step."""
    if rate <= 0.0:
        return []
    sim, time = scene["simulation"], scene["time"]
    h = 0.5 * sim["support_factor"] * sim["particle_radius"]
    step = time["dt"] if time["mode"] == "fixed" else time["max_dt"]
    bound = factor * h * h / rate
    if step / bound <= MAX_SUBSTEPS:
        return []
    return [(where, key, value,
             f"its {what} {rate:.3g} m^2/s needs {step / bound:.3g} sub-steps of "
             f"{bound:.3g} s per step of {step:g} s (the bound substep_factor h^2 / diffusivity); "
             f"at most {MAX_SUBSTEPS}: lower it, or [time] max_dt / dt")]


def _material_temperature(settings, position, material):
    return np.array([m["temperature"] for m in settings["materials"]])[material]


def _block_temperature(settings, table):
    return table["temperature"]


SUBSTEP_FACTOR = 0.2
"""The default f of the scalars' diffusion bound (``substep_factor``)."""
SUBSTEP_LIMIT = 0.3
"""The largest f allowed: measured stable on random fields of temperature and concentration
(2D and 3D, periodic and with free surfaces); 0.35 grew in 3D, 0.4 in 2D."""


def _substep_key(what: str) -> tuple:
    return ("float", SUBSTEP_FACTOR, (1e-4, SUBSTEP_LIMIT),
            f"f of the diffusion bound dt_d = f min({what}): the step is split into ceil(dt / "
            "dt_d) explicit sub-steps on its neighbour lists. Measured on random fields on the "
            "lattice, 2D and 3D, periodic and with free surfaces: stable up to 0.3, unstable "
            "from 0.35 (3D) and 0.4 (2D); the default leaves a margin of 1.5.")


class Cleary1999Heat(HeatModel):
    """Heat conduction, T per particle (module docstring)."""

    name = "cleary1999"
    active = True
    scene_keys = {
        "substep_factor": _substep_key("rho c h^2 / k"),
        "sources": ("list", [], None,
                    "heat sources and sinks: a list of boxes {min = [...], max = [...], power = "
                    "W} (shared over the particles inside by volume) or {min, max, "
                    "power_density = W/m^3}; negative values are sinks."),
        "ambient_temperature": ("float", 293.15, "positive",
                                "T_amb of the ambient (Newton) exchange, K."),
        "ambient_coefficient": ("float", 0.0, "non-negative",
                                "lambda of the ambient exchange dT/dt = -lambda (T - T_amb), "
                                "1/s (0: none)."),
        "buoyancy": ("choice", "expansion", ("expansion", "boussinesq"), (
            "how a material's `thermal_expansion` (with `[phase_change] method = "
            "\"enthalpy\"`) makes buoyancy: `expansion`, the rest density and mass follow "
            "rho0 (1 - beta (T - T_ref)); `boussinesq`, rest density and mass stay and every "
            "particle feels the body force -beta (T - T_ref) g per unit mass (the Boussinesq "
            "approximation).")),
    }
    table_keys = {
        "materials": {
            "conductivity": ("float", 0.0, "non-negative",
                             "thermal conductivity k, W/(m K) (0: does not conduct)."),
            "specific_heat": ("float", None, "positive",
                              "specific heat capacity c, J/(kg K) (required)."),
            "temperature": ("float", 293.15, "non-negative",
                            "initial temperature of the material's particles, K."),
        },
        "fluid_blocks": {
            "temperature": ("float", None, "non-negative",
                            "initial temperature of the block's particles, K (default: the "
                            "material's)."),
        },
        "emitters": {
            "temperature": ("float", None, "non-negative",
                            "temperature of the emitted particles, K (default: the "
                            "material's)."),
        },
        "boundaries": {
            "thermal": ("choice", "insulated", THERMAL_CONDITIONS,
                        "the wall's thermal condition: no exchange, held at temperature, or "
                        "heat_flux into the fluid."),
            "temperature": ("float", None, "non-negative",
                            "the wall temperature of thermal = \"temperature\", K."),
            "heat_flux": ("float", None, None,
                          "the heat flux of thermal = \"flux\" into the fluid, W/m^2 "
                          "(negative: out of it), over the entry's whole surface."),
        },
    }
    # float64 in either precision: near 300 K a float32 resolves only 2e-5 K, less than what
    # a sub-step of slow conduction adds
    particle_fields = (ParticleField("temperature", dtype="float64", default=293.15,
                                     initial=_material_temperature, source_key="temperature",
                                     from_source=_block_temperature),)

    def __init__(self, settings: dict) -> None:
        super().__init__(settings)
        heat = settings["heat"]
        self.substep_factor = heat["substep_factor"]
        self.ambient_temperature = heat["ambient_temperature"]
        self.ambient_coefficient = heat["ambient_coefficient"]
        self.sources = heat["sources"]
        self.specific_heat = np.array([m["specific_heat"] or 0.0 for m in settings["materials"]])
        self._walls = None
        self._walls_of = None  # the boundary entries the walls were made for
        self._areas: dict[int, float] = {}  # the flux walls' areas

    @classmethod
    def check_complete(cls, scene: dict) -> list:
        out = []
        if (scene["heat"].get("buoyancy") == "boussinesq"
                and scene.get("phase_change", {}).get("method", "none") == "none"):
            out.append(("[heat]", "buoyancy", "boussinesq",
                        "needs the materials' thermal_expansion, which [phase_change] method = "
                        "'enthalpy' provides"))
        for i, m in enumerate(scene["materials"], 1):
            if m["specific_heat"] is None:
                out.append((f"[[materials]] #{i}", "specific_heat", None,
                            "required with [heat] method = 'cleary1999': the material's "
                            "specific heat capacity in J/(kg K)"))
        for i, b in enumerate(scene["boundaries"], 1):
            where = f"[[boundaries]] #{i}"
            thermal = b["thermal"]
            if thermal == "temperature" and b["temperature"] is None:
                out.append((where, "temperature", None,
                            "required with thermal = 'temperature': the wall temperature in K"))
            if thermal == "flux" and b["heat_flux"] is None:
                out.append((where, "heat_flux", None,
                            "required with thermal = 'flux': the heat flux in W/m^2"))
            if thermal != "temperature" and b["temperature"] is not None:
                out.append((where, "temperature", b["temperature"],
                            f"is only used with thermal = 'temperature' (this wall is "
                            f"{thermal!r})"))
            if thermal != "flux" and b["heat_flux"] is not None:
                out.append((where, "heat_flux", b["heat_flux"],
                            f"is only used with thermal = 'flux' (this wall is {thermal!r})"))
        for i, m in enumerate(scene["materials"], 1):
            if m["specific_heat"]:
                out += _substep_refusal(scene, f"[[materials]] #{i}", "conductivity",
                                        m["conductivity"],
                                        m["conductivity"] / (m["density"] * m["specific_heat"]),
                                        scene["heat"]["substep_factor"],
                                        "thermal diffusivity k / (rho c)")
        dim = scene["simulation"]["dimension"]
        for i, src in enumerate(scene["heat"]["sources"], 1):
            out += _check_source(src, i, dim)
        return out

    # ---------------------------------------------------------------- per step
    def _wall_data(self, sim: Simulation):
        """Per boundary particle: held flag and temperature; the flux walls' slots (again
        after each neighbour search where volume maps add virtual particles)."""
        if self._walls is None or self._walls_of is not sim.boundary.entry:
            b = sim.boundary
            self._walls_of = b.entry
            specs = self.settings["boundaries"]
            held = np.zeros(b.count, dtype=np.bool_)
            temperature = np.zeros(b.count, dtype=np.float64)
            slot = np.full(b.count, -1, dtype=np.int32)
            slots = []
            for e, spec in enumerate(specs):
                mine = b.entry == e
                if spec["thermal"] == "temperature":
                    held[mine] = True
                    temperature[mine] = spec["temperature"]
                elif spec["thermal"] == "flux" and mine.any():
                    slot[mine] = len(slots)
                    if e not in self._areas:
                        self._areas[e] = wall_areas(spec, sim.periodic, sim.dim)
                    area = self._areas[e]
                    slots.append((e, spec["heat_flux"] * area))
            self._walls = held, temperature, slot, slots
        return self._walls

    def wall_temperatures(self, sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
        held, temperature, _, _ = self._wall_data(sim)
        return held, temperature

    def constant_power(self, sim: Simulation, volume: np.ndarray) -> np.ndarray:
        """P_i (W) of the flux walls and the sources, for the step's positions."""
        s = sim.state
        out = sim.scratch("scalar_constant_power", s.temperature)
        out[:] = 0.0
        _, _, slot, slots = self._wall_data(sim)
        if slots:
            flux_power(sim, slots, slot, out)
        x = s.position
        owned = sim.owned_count  # under MPI a source is shared over the owned particles
        for src in self.sources:
            inside = np.all((x >= np.asarray(src["min"])) & (x <= np.asarray(src["max"])),
                            axis=1)
            inside[owned:] = False
            v = volume[inside].astype(np.float64)
            if "power" in src:
                total = sim.exact_sum(v)  # the same bits on any number of processes
                if total > 0.0:
                    out[inside] += (src["power"] * v / total).astype(out.dtype)
            elif v.size:
                out[inside] += (src["power_density"] * v).astype(out.dtype)
        return out

    def apply_heat(self, sim: Simulation, power: np.ndarray, dt: float) -> None:
        """T_i += dt Q_i / (m_i c_i): the explicit Euler update of the heat equation."""
        s = sim.state
        temperature = s.extra["temperature"]  # in place: ``s.temperature +=`` would rebind
        temperature += dt * power / self.heat_capacity(sim)

    def heat_capacity(self, sim: Simulation) -> np.ndarray:
        """C_i = m_i c_i of the particle's material (J/K)."""
        s = sim.state
        out = sim.scratch("heat_capacity", s.temperature)
        np.multiply(s.mass, self.specific_heat[s.material], out=out)
        return out


def _check_source(src, i: int, dim: int) -> list:
    where = "[heat]"
    key = f"sources #{i}"
    if not isinstance(src, dict):
        return [(where, key, src, "must be a table {min = [...], max = [...], power = W}")]
    allowed = {"min", "max", "power", "power_density"}
    unknown = sorted(set(src) - allowed)
    if unknown:
        return [(where, key, src, f"unknown key {unknown[0]!r}; allowed keys are "
                 + ", ".join(sorted(allowed)))]
    for corner in ("min", "max"):
        value = src.get(corner)
        if (not isinstance(value, list) or len(value) != dim or not all(
                isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v)
                for v in value)):
            return [(where, f"{key} {corner}", value, f"must be a list of {dim} finite numbers")]
    if any(a >= b for a, b in zip(src["min"], src["max"], strict=True)):
        return [(where, f"{key} max", src["max"], f"must exceed min {src['min']} on every axis")]
    given = [k for k in ("power", "power_density") if k in src]
    if len(given) != 1:
        return [(where, key, src, "give exactly one of power (W) and power_density (W/m^3)")]
    value = src[given[0]]
    if not isinstance(value, int | float) or isinstance(value, bool) or not np.isfinite(value):
        return [(where, f"{key} {given[0]}", value, "must be a finite number")]
    src[given[0]] = float(value)
    src["min"] = [float(v) for v in src["min"]]
    src["max"] = [float(v) for v in src["max"]]
    return []


def _species_initial(name: str):
    def initial(settings, position, material):
        return np.array([(m["concentration"] or {}).get(name, 0.0)
                         for m in settings["materials"]])[material]
    return initial


def _species_source(name: str):
    def from_source(settings, table):
        given = table["concentration"]
        if name in given:
            return given[name]
        for m in settings["materials"]:
            if m["name"] == table["material"]:
                return (m["concentration"] or {}).get(name, 0.0)
        return 0.0
    return from_source


class Cleary1999Concentration(ConcentrationModel):
    """Diffusion of named species (module docstring)."""

    name = "cleary1999"
    active = True
    scene_keys = {
        "species": ("list", [], None,
                    "the names of the species, e.g. [\"dye\"]: each is a particle field "
                    "concentration_<name> (amount per unit volume)."),
        "substep_factor": _substep_key("h^2 / D"),
    }
    table_keys = {
        "materials": {
            "diffusivity": ("table", None, None,
                            "diffusivity per species, m^2/s, e.g. {dye = 1e-9} (default 0)."),
            "concentration": ("table", None, None,
                              "initial concentration per species, e.g. {dye = 0.0} (default "
                              "0)."),
        },
        "fluid_blocks": {
            "concentration": ("table", None, None,
                              "initial concentration per species of the block's particles "
                              "(default: the material's)."),
        },
        "emitters": {
            "concentration": ("table", None, None,
                              "concentration per species of the emitted particles (default: "
                              "the material's)."),
        },
    }

    def __init__(self, settings: dict) -> None:
        super().__init__(settings)
        section = settings["concentration"]
        self.species = list(section["species"])
        self.substep_factor = section["substep_factor"]

    @classmethod
    def scene_fields(cls, settings: dict) -> tuple[ParticleField, ...]:
        return tuple(ParticleField(species_field(name), dtype="float64", default=0.0,
                                   initial=_species_initial(name), source_key="concentration",
                                   from_source=_species_source(name))
                     for name in settings["concentration"]["species"])

    @classmethod
    def check_complete(cls, scene: dict) -> list:
        out = []
        species = scene["concentration"]["species"]
        where = "[concentration]"
        if not species:
            return [(where, "species", species,
                     "must name at least one species with method = 'cleary1999'")]
        if len(species) > MAX_SPECIES:
            return [(where, "species", species, f"at most {MAX_SPECIES} species")]
        for name in species:
            if not isinstance(name, str) or not SPECIES_NAME.fullmatch(name):
                return [(where, "species", species,
                         "must be a list of names (a letter, then letters, digits or _; at "
                         "most 64 characters)")]
        if len(set(species)) != len(species):
            return [(where, "species", species, "names must be unique")]
        tables = ([(f"[[materials]] #{i}", m, ("diffusivity", "concentration"))
                   for i, m in enumerate(scene["materials"], 1)]
                  + [(f"[[fluid_blocks]] #{i}", b, ("concentration",))
                     for i, b in enumerate(scene["fluid_blocks"], 1)]
                  + [(f"[[emitters]] #{i}", e, ("concentration",))
                     for i, e in enumerate(scene["emitters"], 1)])
        for where_t, table, keys in tables:
            for key in keys:
                values = table.get(key)
                if values is None:
                    continue
                for name, value in values.items():
                    if name not in species:
                        out.append((where_t, key, values,
                                    f"unknown species {name!r}; [concentration] species are "
                                    + ", ".join(map(repr, species))))
                    elif (not isinstance(value, int | float) or isinstance(value, bool)
                          or not np.isfinite(value) or value < 0.0):
                        out.append((where_t, key, values,
                                    f"the value of {name!r} must be a finite number >= 0"))
                    else:
                        values[name] = float(value)
                        if key == "diffusivity":
                            out += _substep_refusal(scene, where_t, key, values, values[name],
                                                    scene["concentration"]["substep_factor"])
        return out
