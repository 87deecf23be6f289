"""Phase change with latent heat by the enthalpy method, on per-particle arrays.

The state variable of a particle is its specific enthalpy h (J/kg); its temperature and its
phase follow from h (Voller & Prakash 1987, Int. J. Heat Mass Transfer 30, eq. 2-4; Alexiades
& Solomon 1993, "Mathematical Modeling of Melting and Freezing Processes", section 4.1). The
materials of a scene that change into each other form a chain m_0 -> m_1 -> ... (``changes_to``
on each material), with transition temperatures T_1 < T_2 < ... and latent heats L_k. Along
the chain the enthalpy is the piecewise-linear curve

    h(T) = hb_k + c_k (T - Tb_k)          in the range of material k,
    hb_{k+1} = hb_k + c_k (T_{k+1} - Tb_k) + L_{k+1},   Tb_{k+1} = T_{k+1},

(hb_0 = 0 and Tb_0 = T_1: a chain's root has zero enthalpy at its first transition), so that
between hs = hb_{k+1} - L_{k+1} and he = hb_{k+1} the temperature stays at T_{k+1} while the
particle absorbs (or releases) the latent heat: the plateau. T(h) is the inverse of this curve,
a function of h alone, continuous and non-decreasing.

The phase (the particle's material id, whose parameters the solvers use) is hysteretic: a
particle of m_k switches up to m_{k+1} once h >= he + c_{k+1} dT_k (it has absorbed the whole
latent heat and warmed by the hysteresis band dT_k above T_{k+1}) and back down once
h <= hs - c_k dT_k. Between those two thresholds it keeps the phase it came with, so a particle
held near the transition cannot switch back and forth: it has to take or give L + (c_k +
c_{k+1}) dT_k per kilogram between switches. The rest density blends linearly in h over the
same window [hs - c_k dT_k, he + c_{k+1} dT_k] (from the lower to the upper material's rest
density at T), so it is continuous through a switch.

Energy is bookkept with a fixed thermal mass M_i per particle: dh_i = P_i dt / M_i for a heat
power P_i (W), so sum_i M_i h_i changes by exactly sum_i P_i dt (docs/methods.md, "Phase change
and temperature-dependent materials").
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from multisph.effects import Effect
from multisph.fields import ParticleField
from multisph.phase_change.laws import viscosity_of_temperature, viscosity_tables


class ChainTables(NamedTuple):
    """Per-material arrays of the enthalpy curve (index = material id; float64 and int32).

    ``up``/``down``: the material it changes into on heating / cooling (-1: none);
    ``up_temperature``, ``up_latent``, ``up_band``: the transition to ``up`` (T, L, dT);
    ``base_enthalpy``/``base_temperature``: hb and Tb of the module docstring.
    """

    specific_heat: np.ndarray
    base_enthalpy: np.ndarray
    base_temperature: np.ndarray
    up: np.ndarray
    up_temperature: np.ndarray
    up_latent: np.ndarray
    up_band: np.ndarray
    down: np.ndarray


def chain_tables(specific_heat, changes_to, transition_temperature, latent_heat,
                 hysteresis) -> ChainTables:
    """The tables of the module docstring from per-material lists: ``changes_to[k]`` is the
    target's index or -1; the transition arrays are read where ``changes_to[k] >= 0``. The
    chains must be acyclic with rising transition temperatures (the scene checks it)."""
    count = len(specific_heat)
    c = np.asarray(specific_heat, dtype=np.float64)
    up = np.asarray(changes_to, dtype=np.int32)
    t_up = np.asarray(transition_temperature, dtype=np.float64)
    latent = np.asarray(latent_heat, dtype=np.float64)
    band = np.asarray(hysteresis, dtype=np.float64)
    down = np.full(count, -1, dtype=np.int32)
    for k in range(count):
        if up[k] >= 0:
            down[up[k]] = k
    hb = np.zeros(count)
    tb = np.zeros(count)
    for k in range(count):
        if down[k] >= 0:
            continue  # not a root: set when its chain is walked
        tb[k] = t_up[k] if up[k] >= 0 else 0.0
        m = k
        while up[m] >= 0:
            n = up[m]
            tb[n] = t_up[m]
            hb[n] = hb[m] + c[m] * (t_up[m] - tb[m]) + latent[m]
            m = n
    return ChainTables(c, hb, tb, up, t_up, latent, band, down)


@nb.njit(cache=True)
def enthalpy_of(temperature, m, c, hb, tb):
    """h = hb_m + c_m (T - Tb_m): the specific enthalpy of material m at T (module
    docstring)."""
    return hb[m] + c[m] * (temperature - tb[m])


@nb.njit(cache=True)
def temperature_of(h, m, c, hb, tb, up, t_up, latent, down):
    """T(h), the inverse of the chain's enthalpy curve, found from material m's range by
    walking the chain up or down (module docstring); on a plateau T is the transition
    temperature."""
    while True:
        if up[m] >= 0 and h > hb[up[m]] - latent[m]:
            if h <= hb[up[m]]:
                return t_up[m]
            m = up[m]
            continue
        if down[m] >= 0 and h < hb[m]:
            k = down[m]
            if h >= hb[m] - latent[k]:
                return t_up[k]
            m = k
            continue
        return tb[m] + (h - hb[m]) / c[m]


@nb.njit(cache=True)
def phase_of(h, m, c, hb, up, latent, band, down):
    """The phase of a particle of material m with enthalpy h, with hysteresis: up to m' =
    up[m] once h >= hb_m' + c_m' dT_m, down to k = down[m] once h <= hb_m - L_k - c_k dT_k
    (module docstring); repeated while a threshold is passed."""
    while True:
        n = up[m]
        if n >= 0 and h >= hb[n] + c[n] * band[m]:
            m = n
            continue
        k = down[m]
        if k >= 0 and h <= hb[m] - latent[k] - c[k] * band[k]:
            m = k
            continue
        return m


@nb.njit(cache=True)
def blended_rest_density(h, temperature, m, c, hb, up, latent, band, down, density,
                         expansion, reference):
    """rho0 of a particle: the material's rho0_m (1 - beta_m (T - T_ref,m)) (linear thermal
    expansion), blended linearly in h with the neighbouring material's over the window
    [hs - c_k dT, he + c_k' dT] of a transition that h lies in (module docstring)."""
    own = density[m] * (1.0 - expansion[m] * (temperature - reference[m]))
    low = -1
    high = -1
    n = up[m]
    if n >= 0 and h > hb[n] - latent[m] - c[m] * band[m]:
        low, high = m, n
    else:
        k = down[m]
        if k >= 0 and h < hb[m] + c[m] * band[k]:
            low, high = k, m
    if low < 0:
        return own
    start = hb[high] - latent[low] - c[low] * band[low]
    end = hb[high] + c[high] * band[low]
    f = (h - start) / (end - start)
    f = min(1.0, max(0.0, f))
    rho_low = density[low] * (1.0 - expansion[low] * (temperature - reference[low]))
    rho_high = density[high] * (1.0 - expansion[high] * (temperature - reference[high]))
    return rho_low + f * (rho_high - rho_low)


@nb.njit(cache=True, parallel=True)
def enthalpy_step(enthalpy, temperature, material, rest_density, mass, switches, power,
                  thermal_mass, dt, volume, c, hb, tb, up, t_up, latent, band, down, density,
                  expansion, reference):
    """The enthalpy update of one step, per particle i:

        h_i += P_i dt / M_i,   phase_i = phase_of(h_i, phase_i),   T_i = T(h_i),
        rho0_i = blended_rest_density(h_i, T_i, phase_i),   m_i = rho0_i V,

    (Voller & Prakash 1987, eq. 2-4, explicit in time); ``switches`` counts each particle's
    phase changes. No fast-math: the energy sums must stay exact."""
    for i in nb.prange(enthalpy.shape[0]):
        h = enthalpy[i] + power[i] * dt / thermal_mass[i]
        enthalpy[i] = h
        m = phase_of(h, material[i], c, hb, up, latent, band, down)
        if m != material[i]:
            switches[i] += 1
            material[i] = m
        t = temperature_of(h, m, c, hb, tb, up, t_up, latent, down)
        temperature[i] = t
        rho = blended_rest_density(h, t, m, c, hb, up, latent, band, down, density, expansion,
                                   reference)
        rest_density[i] = rho
        mass[i] = rho * volume


@nb.njit(cache=True, parallel=True)
def initial_enthalpy(temperature, material, c, hb, tb, out):
    """h_i = hb_m + c_m (T_i - Tb_m) for particles of material m = material[i] at T_i: a
    particle starts on its own material's branch of the curve (a solid at its melting
    temperature starts at the plateau's lower end)."""
    for i in nb.prange(temperature.shape[0]):
        out[i] = enthalpy_of(temperature[i], material[i], c, hb, tb)


# ---------------------------------------------------------------------------- the plug-in

@nb.njit(cache=True, parallel=True)
def boussinesq_force(temperature, material, expansion, reference, gravity, acceleration):
    """a_i += -beta_m (T_i - T_ref,m) g (:meth:`EnthalpyMethod.accelerate`)."""
    n, dim = acceleration.shape
    for i in nb.prange(n):
        m = material[i]
        factor = -expansion[m] * (temperature[i] - reference[m])
        for k in range(dim):
            acceleration[i, k] += factor * gravity[k]


MAX_DENSITY_RATIO = 1000.0
"""The largest rest-density ratio between two materials that change into each other. The
multiphase solvers carry density ratios to 1:1000 (air and water, Solenthaler & Pajarola 2008
and the air-water dam break of examples/); a real water-to-steam ratio (about 1:1600 at 1 bar)
does not fit one particle volume (docs/methods.md)."""


def _thermal_mass(settings, position, material):
    """M_i = rho0_m V: the mass of the particle's material at its rest density, fixed for the
    particle's life (the energy bookkeeping's mass, module docstring)."""
    from multisph.kernels import lattice_volume

    sim = settings["simulation"]
    spacing = 2.0 * sim["particle_radius"]
    volume = lattice_volume(spacing, sim["support_factor"] * sim["particle_radius"],
                            sim["kernel"], sim["dimension"])
    return np.array([m["density"] for m in settings["materials"]])[material] * volume


class PhaseChangeModel(Effect):
    """A ``[phase_change]`` plug-in; ``none`` does nothing (no material laws of the
    temperature, no phase change)."""

    order = 50
    # from the enthalpy (enthalpy_step) and the material laws of the temperature
    writes = ("enthalpy", "temperature", "material", "rest_density", "mass",
              "kinematic_viscosity", "phase_switches")
    adds_to = ("acceleration",)  # the Boussinesq force
    takes_over = {"temperature": "the heat transport's temperature update and heat capacity "
                                 "(ScalarTransport.set_temperature_owner)"}

    name = "none"
    kind = "phase_change"
    active = False

    def __init__(self, settings: dict) -> None:
        self.settings = settings


def _law_keys() -> dict:
    return {
        "thermal_expansion": (
            "float", 0.0, (-0.01, 0.01),
            "beta of the linear thermal expansion rho0(T) = density (1 - beta (T - "
            "reference_temperature)), 1/K; the particle volume stays, the mass follows "
            "rho0(T) V."),
        "reference_temperature": (
            "float", None, "positive",
            "T_ref of thermal_expansion and of the Arrhenius viscosity, K (default: the "
            "material's initial temperature)."),
        "viscosity_table": (
            "list", None, None,
            "kinematic viscosity of the temperature, [[T, nu], ...] (K, m^2/s) with rising T, "
            "piecewise linear and constant beyond the ends; replaces viscosity."),
        "viscosity_activation_temperature": (
            "float", 0.0, "non-negative",
            "T_a = E/R of the Arrhenius viscosity nu = viscosity exp(T_a (1/T - 1/T_ref)), K "
            "(0: constant viscosity)."),
        "changes_to": (
            "str", None, None,
            "the material this one turns into when heated through transition_temperature "
            "(and back on cooling): e.g. \"water\" for ice."),
        "transition_temperature": (
            "float", None, "positive",
            "the temperature of the change into changes_to, K (melting or boiling point)."),
        "latent_heat": (
            "float", 0.0, "non-negative",
            "latent heat of the change into changes_to, J/kg, absorbed at "
            "transition_temperature before the particle changes (released on the way back)."),
        "hysteresis": (
            "float", 0.5, "non-negative",
            "dT of the change: the particle changes up once it holds the whole latent heat and "
            "is dT above transition_temperature, and back once it has released it and is dT "
            "below, K."),
    }


class EnthalpyMethod(PhaseChangeModel):
    """Temperature-dependent materials and phase change by the enthalpy method (module
    docstring). It takes over the transport's temperature update (``temperature_update``: the heat
    power of a sub-step goes into the specific enthalpy) and, in its ``transport`` hook after
    the scalar transport, writes each particle's viscosity of its temperature and phase."""

    name = "enthalpy"
    active = True
    table_keys = {"materials": _law_keys()}
    particle_fields = (
        # float64 whatever the precision: increments of dt Q / M on h ~ 1e5-1e6 J/kg
        ParticleField("enthalpy", dtype="float64", default=np.nan),  # NaN: set at first use
        ParticleField("thermal_mass", dtype="float64", initial=_thermal_mass, frame=False),
        ParticleField("phase_switches", dtype="int32", default=0, frame=False),
    )

    def __init__(self, settings: dict) -> None:
        super().__init__(settings)
        materials = settings["materials"]
        names = [m["name"] for m in materials]
        changes_to = [names.index(m["changes_to"]) if m["changes_to"] else -1
                      for m in materials]
        self.tables = chain_tables(
            [m["specific_heat"] for m in materials], changes_to,
            [m["transition_temperature"] or 0.0 for m in materials],
            [m["latent_heat"] for m in materials], [m["hysteresis"] for m in materials])
        self.density = np.array([m["density"] for m in materials], dtype=np.float64)
        self.expansion = np.array([m["thermal_expansion"] for m in materials], dtype=np.float64)
        # [heat] buoyancy = "boussinesq": rest densities and masses stay, and the expansion
        # acts as a body force (accelerate); "expansion": it changes rest density and mass
        self.boussinesq = settings.get("heat", {}).get("buoyancy") == "boussinesq"
        self.density_expansion = np.zeros_like(self.expansion) if self.boussinesq \
            else self.expansion
        reference = [m["reference_temperature"] if m["reference_temperature"] is not None
                     else m["temperature"] for m in materials]
        self.reference = np.array(reference, dtype=np.float64)
        with_reference = [{**m, "reference_temperature": t}
                          for m, t in zip(materials, reference, strict=True)]
        self.viscosity_tables = viscosity_tables(with_reference)
        self.energy_in = 0.0  # J: sum of the heat powers times their sub-steps so far
        self._switches_logged: int | None = None  # phase switches counted into log.csv

    @classmethod
    def check(cls, scene: dict) -> list:
        heat = scene.get("heat", {}).get("method", "none")
        if heat == "none":
            return [("phase_change", "method", "enthalpy",
                     "needs a temperature: select [heat] method = 'cleary1999'")]
        return []

    @classmethod
    def check_complete(cls, scene: dict) -> list:
        mixture = scene.get("mixture", {}).get("model", "none")
        if mixture != "none":
            # the mixture model sets every particle's material, rest density and mass from its
            # volume fractions each step, which would overwrite the phase the enthalpy chose
            # (ice at 400 K stayed ice, switching back and forth every step)
            return [("[phase_change]", "method", "enthalpy",
                     f"does not work with [mixture] model = {mixture!r}: the mixture sets each "
                     "particle's material, rest density and mass from its volume fractions, "
                     "which would undo every phase change; use one of the two (phase change "
                     "inside a mixture, between the phases' fractions, is not implemented)")]
        return check_materials(scene) or check_expansion(scene)

    # ------------------------------------------------------------------ wiring
    def attach(self, transport) -> None:
        """Take over the heat model's temperature update and heat capacity
        (:meth:`multisph.scalars.base.ScalarTransport.set_temperature_owner`)."""
        transport.set_temperature_owner(self)

    def initialise(self, sim) -> None:
        """Enthalpy, rest density, mass and viscosity of the particles that have no enthalpy
        yet (the start, emitted and reused particles) from their temperature and material."""
        s = sim.state
        fresh = np.flatnonzero(~np.isfinite(s.enthalpy))
        if fresh.size:
            t = s.temperature[fresh].astype(np.float64)
            h = np.empty_like(t)
            initial_enthalpy(t, s.material[fresh], self.tables.specific_heat,
                             self.tables.base_enthalpy, self.tables.base_temperature, h)
            s.enthalpy[fresh] = h
            self._update(sim, np.zeros(s.count), 0.0)
            self.apply_laws(sim)

    def _update(self, sim, power, dt) -> None:
        s = sim.state
        tab = self.tables
        enthalpy_step(s.enthalpy, s.temperature, s.material, s.rest_density, s.mass,
                      s.phase_switches, power, s.thermal_mass, dt, sim.particle_volume,
                      tab.specific_heat, tab.base_enthalpy, tab.base_temperature, tab.up,
                      tab.up_temperature, tab.up_latent, tab.up_band, tab.down, self.density,
                      self.density_expansion, self.reference)

    # ----------------------------------------------------------------- the step
    def prepare_particles(self, sim) -> None:
        """Before every neighbour search: the enthalpy of new particles (the start, emitted
        and reused ones), so the densities of the step see their rest densities and masses."""
        self.initialise(sim)
        if self._switches_logged is None:  # the first preparation (a start or a resume)
            self._switches_logged = self._switches(sim)

    @staticmethod
    def _switches(sim) -> int:
        """The phase switches of every particle so far (the owned ones, over every MPI
        process)."""
        owned = sim.state.phase_switches[:sim.owned_count]
        return int(sim.global_sum(int(np.sum(owned, dtype=np.int64))))

    def step_figures(self, sim) -> dict:
        """The phase switches since the last step's figures (``log.csv``: phase_switches)."""
        total = self._switches(sim)
        before = total if self._switches_logged is None else self._switches_logged
        self._switches_logged = total
        return {"phase_switches": max(0, total - before)}

    def apply_heat(self, sim, power: np.ndarray, dt: float) -> None:
        """h_i += dt Q_i / M_i, then phase, temperature, rest density and mass
        (:func:`enthalpy_step`)."""
        self._update(sim, power, dt)
        # under MPI: this process's share (its owned particles)
        self.energy_in += float(np.sum(power[:sim.owned_count], dtype=np.float64)) * dt

    def heat_capacity(self, sim) -> np.ndarray:
        """C_i = M_i c_m (J/K): the fixed thermal mass M_i that :meth:`apply_heat` divides by,
        times the specific heat of the particle's phase m (dT/dh off a plateau), so that the
        diffusion bound and the ambient exchange see the capacity the update uses, not the
        inertial mass m_i = rho0_i V (which follows the phase and the expansion)."""
        s = sim.state
        out = sim.scratch("heat_capacity", s.temperature)
        np.multiply(s.thermal_mass, self.tables.specific_heat[s.material], out=out)
        return out

    def apply_laws(self, sim) -> None:
        """nu_i = nu_m(T_i) of the particle's phase m (:mod:`multisph.phase_change.laws`)."""
        s = sim.state
        viscosity_of_temperature(s.temperature, s.material, *self.viscosity_tables,
                                 s.kinematic_viscosity)

    def transport(self, sim, dt: float) -> None:
        self.apply_laws(sim)

    def accelerate(self, sim) -> None:
        """``[heat] buoyancy = "boussinesq"``: a_i += -beta_m (T_i - T_ref,m) g, the
        Boussinesq body force per unit mass (Boussinesq 1903; Gray & Giorgini 1976, Int. J.
        Heat Mass Transfer 19, eq. 1: density constant except in the gravity term, where
        rho = rho0 (1 - beta (T - T_ref)), so that (rho - rho0) g / rho0 = -beta (T - T_ref) g).
        """
        if not self.boussinesq:
            return
        s = sim.state
        boussinesq_force(s.temperature, s.material, self.expansion, self.reference,
                         sim.gravity, s.acceleration)

    def state_problem(self, sim) -> str | None:
        """A rest density or mass at or below zero, or a temperature that is not finite or
        below 0 K (heat sources, flux walls or expansion beyond what the scene check can
        know): the message names the material, the value and the expansion law."""
        s = sim.state
        if not s.count:
            return None
        bad_t = ~np.isfinite(s.temperature) | (s.temperature < 0.0)
        bad_rho = ~(s.rest_density > 0.0) | ~(s.mass > 0.0)
        if not (bad_t.any() or bad_rho.any()):
            return None
        i = int(np.flatnonzero(bad_t | bad_rho)[0])
        m = int(s.material[i])
        name = self.settings["materials"][m]["name"]
        t = float(s.temperature[i])
        if bad_t[i]:
            return (f"a particle of {name!r} reached a temperature of {t:.4g} K: the heat "
                    "brought in (sources, flux walls, ambient exchange) outruns the material's "
                    "heat capacity")
        beta, ref = float(self.density_expansion[m]), float(self.reference[m])
        law = (f" (thermal_expansion = {beta:g} 1/K about {ref:g} K: rho0 = density (1 - beta "
               f"(T - T_ref)) stays positive below {ref + 1.0 / beta:.4g} K)" if beta > 0.0
               else f" (thermal_expansion = {beta:g} 1/K about {ref:g} K)" if beta < 0.0
               else "")
        return (f"a particle of {name!r} at {t:.4g} K has a rest density of "
                f"{float(s.rest_density[i]):.4g} kg/m^3 and a mass of {float(s.mass[i]):.4g} kg"
                f"{law}")

    def total_energy(self, sim) -> float:
        """sum_i M_i h_i (J; per metre of depth in 2D): changes only by the heat the walls,
        sources and ambient exchange bring (``energy_in``)."""
        s, n = sim.state, sim.owned_count  # under MPI: this process's share
        return float(np.sum(s.thermal_mass[:n].astype(np.float64) * s.enthalpy[:n]))


def _known_temperatures(scene: dict) -> list[tuple[str, str, float]]:
    """(where, key, T) of every temperature a scene sets: the start temperatures of materials,
    blocks and emitters, held walls and the ambient of an active exchange. Without heat sources
    and flux walls the temperatures stay within their range (the maximum principle of the heat
    equation), so the range bounds what thermal expansion can reach."""
    known = [(f"[[materials]] #{i}", "temperature", m["temperature"])
             for i, m in enumerate(scene["materials"], 1)]
    known += [(f"[[fluid_blocks]] #{i}", "temperature", b["temperature"])
              for i, b in enumerate(scene["fluid_blocks"], 1) if b.get("temperature")]
    known += [(f"[[emitters]] #{i}", "temperature", e["temperature"])
              for i, e in enumerate(scene["emitters"], 1) if e.get("temperature")]
    known += [(f"[[boundaries]] #{i}", "temperature", b["temperature"])
              for i, b in enumerate(scene["boundaries"], 1)
              if b.get("thermal") == "temperature" and b.get("temperature")]
    heat = scene.get("heat", {})
    if heat.get("ambient_coefficient", 0.0) > 0.0:
        known.append(("heat", "ambient_temperature", heat["ambient_temperature"]))
    return [(w, k, float(t)) for w, k, t in known if t is not None]


def check_expansion(scene: dict) -> list:
    """Refuse a thermal expansion whose rest density rho0 = density (1 - beta (T - T_ref))
    falls to zero or below at a temperature the scene sets (``_known_temperatures``) within
    the material's own temperature range; what heat sources and flux walls reach is checked at
    run time (:meth:`EnthalpyMethod.state_problem`)."""
    if scene.get("heat", {}).get("buoyancy") == "boussinesq":
        return []  # rest densities stay
    materials = scene["materials"]
    known = _known_temperatures(scene)
    lower = {m["changes_to"]: m["transition_temperature"] for m in materials
             if m["changes_to"]}
    out = []
    for i, m in enumerate(materials, 1):
        beta = m["thermal_expansion"]
        if beta == 0.0:
            continue
        ref = m["reference_temperature"] if m["reference_temperature"] is not None \
            else m["temperature"]
        top = m["transition_temperature"] if m["changes_to"] else math.inf
        bottom = lower.get(m["name"], 0.0)
        for where, key, t in known:
            t = min(max(t, bottom), top)
            factor = 1.0 - beta * (t - ref)
            if factor <= 0.0:
                limit = ref + 1.0 / beta
                side = "below" if beta > 0.0 else "above"
                out.append((f"[[materials]] #{i}", "thermal_expansion", beta,
                            f"gives {m['name']!r} a rest density of {m['density'] * factor:.4g} "
                            f"kg/m^3 at {t:g} K ({where} {key}): density (1 - beta (T - "
                            f"{ref:g} K)) must stay positive, so every temperature of the "
                            f"material must lie {side} {limit:.4g} K"))
                break
    return out


def check_materials(scene: dict) -> list:
    """The refusals of the material laws' and phase changes' keys (scene reference)."""
    out = []
    materials = scene["materials"]
    names = [m["name"] for m in materials]
    by_name = {m["name"]: (i, m) for i, m in enumerate(materials, 1)}
    for i, m in enumerate(materials, 1):
        where = f"[[materials]] #{i}"
        table = m["viscosity_table"]
        if table is not None:
            rows_ok = all(isinstance(r, list) and len(r) == 2 and all(
                isinstance(x, int | float) and not isinstance(x, bool) and np.isfinite(x)
                for x in r) for r in table)
            if not rows_ok or len(table) < 2:
                out.append((where, "viscosity_table", table,
                            "must be a list of at least 2 rows [T, nu] of finite numbers"))
            elif any(b[0] <= a[0] for a, b in zip(table, table[1:], strict=False)):
                out.append((where, "viscosity_table", table,
                            "the temperatures (first entries) must rise from row to row"))
            elif any(r[0] <= 0.0 or r[1] < 0.0 for r in table):
                out.append((where, "viscosity_table", table,
                            "temperatures must be > 0 K and viscosities >= 0"))
            else:
                m["viscosity_table"] = [[float(t), float(nu)] for t, nu in table]
            if m["viscosity_activation_temperature"] > 0.0:
                out.append((where, "viscosity_activation_temperature",
                            m["viscosity_activation_temperature"],
                            "give either viscosity_table or the Arrhenius law, not both"))
        target = m["changes_to"]
        if target is None:
            for key in ("transition_temperature",):
                if m[key] is not None:
                    out.append((where, key, m[key], "is only used with changes_to"))
            if m["latent_heat"] > 0.0:
                out.append((where, "latent_heat", m["latent_heat"],
                            "is only used with changes_to"))
            continue
        if target not in names:
            out.append((where, "changes_to", target,
                        "allowed material names are " + ", ".join(map(repr, names))))
            continue
        if target == m["name"]:
            out.append((where, "changes_to", target, "must name another material"))
            continue
        if m["transition_temperature"] is None:
            out.append((where, "transition_temperature", None,
                        "is missing: changes_to needs the transition temperature (K)"))
            continue
        if m["latent_heat"] == 0.0 and m["hysteresis"] == 0.0:
            out.append((where, "hysteresis", 0.0,
                        "must be > 0 when latent_heat is 0: without either band a particle at "
                        "the transition temperature switches back and forth"))
        sources = [n for n in materials if n["changes_to"] == target]
        if len(sources) > 1:
            out.append((where, "changes_to", target,
                        f"{', '.join(repr(n['name']) for n in sources)} all change to "
                        f"{target!r}: a material can be the target of one change only (its "
                        "way back on cooling must be unique)"))
            continue
        j, other = by_name[target]
        ratio = max(m["density"], other["density"]) / min(m["density"], other["density"])
        if ratio > MAX_DENSITY_RATIO:
            out.append((where, "density", m["density"],
                        f"{m['name']!r} and {target!r} (density {other['density']:g}) change "
                        f"into each other with a density ratio of 1:{ratio:.4g}; the solvers "
                        f"carry at most 1:{MAX_DENSITY_RATIO:g} within one particle volume "
                        "(a real water/steam ratio, about 1:1600, does not fit)"))
        if other["changes_to"] is not None:
            upper = other["transition_temperature"]
            if upper is not None and (upper - other["hysteresis"]
                                      <= m["transition_temperature"] + m["hysteresis"]):
                out.append((f"[[materials]] #{j}", "transition_temperature", upper,
                            f"must exceed the transition temperature of {m['name']!r} into "
                            f"{target!r} ({m['transition_temperature']:g} K) by more than "
                            "both hysteresis bands: temperatures rise along a chain of "
                            "changes (no cycle)"))
    if out:
        return out
    # a cycle a -> b -> ... -> a has no rising temperatures; found by walking every chain
    for i, m in enumerate(materials, 1):
        seen, name = set(), m["name"]
        while name is not None and name not in seen:
            seen.add(name)
            name = by_name[name][1]["changes_to"]
        if name is not None:
            out.append((f"[[materials]] #{i}", "changes_to", m["changes_to"],
                        f"the changes from {m['name']!r} lead back to {name!r}: a cycle"))
            return out
    # particles start on their own material's side of its transitions
    starts = [(f"[[materials]] #{i}", "temperature", m["temperature"], m["name"])
              for i, m in enumerate(materials, 1)]
    starts += [(f"[[fluid_blocks]] #{i}", "temperature", b["temperature"], b["material"])
               for i, b in enumerate(scene["fluid_blocks"], 1) if b.get("temperature")]
    starts += [(f"[[emitters]] #{i}", "temperature", e["temperature"], e["material"])
               for i, e in enumerate(scene["emitters"], 1) if e.get("temperature")]
    for where, key, t, name in starts:
        m = by_name[name][1]
        if m["changes_to"] is not None and t > m["transition_temperature"]:
            out.append((where, key, t,
                        f"{name!r} changes to {m['changes_to']!r} at "
                        f"{m['transition_temperature']:g} K: start it at or below that, or "
                        f"use the material {m['changes_to']!r}"))
        lower = [n for n in materials if n["changes_to"] == name]
        if lower and t < lower[0]["transition_temperature"]:
            out.append((where, key, t,
                        f"{lower[0]['name']!r} changes to {name!r} at "
                        f"{lower[0]['transition_temperature']:g} K: start {name!r} at or "
                        f"above that, or use the material {lower[0]['name']!r}"))
    return out
