"""The divergence-free mixture model on DFSPH (``[mixture] model = "jiang2020"``, after Jiang et
al. 2020): the checks of the mixture model at full size, 2D.

* ``mixture_df_unmixing``: a 50/50 column of 1000 and 500 kg/m^3, H = 0.5 m, tau = 5e-5 m^3 s/kg
  separates in t* = H / (tau (rho_1 - rho_2) g) = 2.04 s; by 1.5 t* the heavy phase's mean
  fraction in the lower half must exceed 0.9 and in the upper half stay below 0.1. Along the run:
  sum_k alpha_k = 1 and alpha_k >= 0 (1e-12, float64), sum_k c_k u_mk = 0 (round-off), each
  phase's volume within 0.1 %, and the mean compression of the mixture no larger than that of a
  single-phase DFSPH run of the same particles at the same tolerance (within 25 %).
* ``mixture_df_diffusion``: two phases of equal density, no slip, no gravity, a step in alpha,
  sigma = 1e-3 m^2/s: at t = 1 s, alpha(0.02 m) = 0.6726 and alpha(0.05 m) = 0.8682, the
  solution 1/2 (1 + erf(x / (2 sqrt(sigma t)))) of Fick's law, within 3 %.
* ``mixture_df_rest``: a layered immiscible tank keeps its fractions and a uniform mixture of
  equal densities stays uniform.
* ``mixture_df_groups``: red and green (miscible) above blue (immiscible with both): blue's
  fraction above its layer stays below 1 %.

The scene builders are shared with the fast tests (tests/mixture/test_jiang2020.py), which run
them coarser and shorter.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.special import erf

from multisph import Scene, Simulation
from multisph.validation.case import CaseResult, Figure, case

GRAVITY = 9.81
HEAVY, LIGHT = 1000.0, 500.0
HEIGHT = 0.5  # m, the unmixing column
SLIP = 5.0e-5  # m^3 s / kg
SEPARATION_TIME = HEIGHT / (SLIP * (HEAVY - LIGHT) * GRAVITY)  # t* = 2.04 s
SIGMA = 1.0e-3  # m^2/s, the diffusion case
DIFFUSION_POINTS = {0.02: 0.6726, 0.05: 0.8682}  # x (m) -> alpha at t = 1 s, step 0 -> 1
STEP_LEVELS = (0.01, 0.99)
"""The fraction of phase "a" on either side of the diffusion case's step. A pure particle has no
drift (only phases at or above ``fraction_epsilon`` drift, and a particle's only phase moves
with it), so a step between pure phases does not diffuse; from 0.01 to 0.99 the profile is
0.01 + 0.98 of the unit step's, 0.6693 and 0.8608 at the two points."""
ACCELERATION_LIMIT = 100.0  # m/s^2, the default of jiang2020 and ren2014 (docs/methods.md)


def tank_scene(radius: float, width: float, height: float, materials: list[dict],
               blocks: list[dict], mixture: dict, *, gravity: float = GRAVITY,
               model: str = "jiang2020", name: str = "mixture_tank", lid: float | None = None,
               max_dt: float = 0.002, precision: str = "float64",
               periodic_y: bool = False) -> Scene:
    """A 2D box [0, width] x [0, lid or height + 8 spacings] with the fluid ``blocks`` in it, on
    DFSPH (``model = "jiang2020"`` or ``"none"``) or WCSPH (``"ren2014"``). The box's sides
    are whole multiples of the spacing (a lid at 1.2 height off the lattice left the wall
    samples uneven and the first step's fluid 5 % compressed, measured)."""
    solver = {"solver": "wcsph", "stiffness": HEAVY * 40.0**2 / 7.0} if model == "ren2014" \
        else {"solver": "dfsph"}
    top = lid if lid is not None else height + 16.0 * radius
    settings = {
        "name": name,
        "simulation": {"dimension": 2, "particle_radius": radius, "precision": precision,
                       "gravity": [0.0, -gravity]},
        "time": {"max_dt": max_dt},
        "pressure": solver,
        "viscosity": {"method": "xsph", "xsph_factor": 0.05},
        "materials": materials,
        "fluid_blocks": blocks,
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [width, top]}],
    }
    if periodic_y:  # no walls along y: a box of walls at x = 0 and width only
        margin = 8.0 * radius
        settings["simulation"].update({"periodic": [False, True],
                                       "domain_min": [-margin, 0.0],
                                       "domain_max": [width + margin, top]})
        settings["boundaries"] = [{"type": "box", "min": [0.0, 0.0], "max": [width, top]}]
    if model != "none":
        settings["mixture"] = {"model": model, **mixture}
    return Scene.from_dict(settings)


def unmixing_scene(radius: float, width: float = 0.2, model: str = "jiang2020",
                   single_phase: bool = False, precision: str = "float64",
                   closed: bool = False, options: dict | None = None,
                   slip: float = SLIP) -> Scene:
    """The 50/50 column of heavy and light of the module docstring (``single_phase``: the same
    particles as one phase of the heavy density, no mixture; ``closed``: a lid on the
    column; ``options``: further [mixture] keys)."""
    lid = HEIGHT if closed else None
    materials = [{"name": "heavy", "density": HEAVY}, {"name": "light", "density": LIGHT}]
    if single_phase:
        return tank_scene(radius, width, HEIGHT, materials[:1],
                          [{"material": "heavy", "min": [0.0, 0.0], "max": [width, HEIGHT]}],
                          {}, model="none", name="unmixing_single_phase", precision=precision,
                          lid=lid)
    return tank_scene(radius, width, HEIGHT, materials,
                      [{"fractions": {"heavy": 0.5, "light": 0.5}, "min": [0.0, 0.0],
                        "max": [width, HEIGHT]}],
                      {"slip": slip, "acceleration_limit": ACCELERATION_LIMIT, **(options or {})},
                      model=model, name="unmixing", precision=precision, lid=lid)


def capped_scene(radius: float, width: float = 0.2, mixed: float = 0.25, cap: float = 0.15,
                 slip: float = SLIP, single_phase: bool = False) -> Scene:
    """A 50/50 mixture of heavy and light (height ``mixed``) under a pure light layer (``cap``):
    at the mixture's top the volume drift w = j - v_m drops from about tau (rho_1 - rho_2) g / 4
    to 0 within a spacing, where div w is largest (``single_phase``: the same particles, one
    phase)."""
    materials = [{"name": "heavy", "density": HEAVY}, {"name": "light", "density": LIGHT}]
    top = mixed + cap
    if single_phase:
        return tank_scene(radius, width, top, materials[:1],
                          [{"material": "heavy", "min": [0.0, 0.0], "max": [width, top]}],
                          {}, model="none", name="capped_single_phase")
    return tank_scene(radius, width, top, materials,
                      [{"fractions": {"heavy": 0.5, "light": 0.5}, "min": [0.0, 0.0],
                        "max": [width, mixed]},
                       {"material": "light", "min": [0.0, mixed], "max": [width, top]}],
                      {"slip": slip, "acceleration_limit": ACCELERATION_LIMIT}, name="capped")


def diffusion_scene(radius: float, half_width: float = 0.15, height: float = 0.04,
                    precision: str = "float64") -> Scene:
    """A channel [-half_width, half_width] between walls, periodic along y (walls along x would
    cut the kernel support of the rows next to them and slow the diffusion there), filled with
    two phases of equal
    density, mostly "b" for x < 0 and mostly "a" for x > 0 (:data:`STEP_LEVELS`); no gravity,
    no slip, sigma = 1e-3."""
    materials = [{"name": "a", "density": 1000.0}, {"name": "b", "density": 1000.0}]
    low, high = STEP_LEVELS
    scene = tank_scene(radius, 2 * half_width, height, materials,
                       [{"fractions": {"a": low, "b": 1.0 - low}, "min": [0.0, 0.0],
                         "max": [half_width, height]},
                        {"fractions": {"a": high, "b": 1.0 - high}, "min": [half_width, 0.0],
                         "max": [2 * half_width, height]}],
                       {"diffusion": SIGMA, "groups": [["a", "b"]]}, gravity=0.0, lid=height,
                       name="diffusion",
                       precision=precision, periodic_y=True)
    return scene


def phase_volumes(sim: Simulation) -> np.ndarray:
    """sum_i V alpha_ik of every phase (float64)."""
    return sim.particle_volume * sim.state.volume_fraction.sum(axis=0, dtype=np.float64)


def compression(sim: Simulation) -> float:
    """Mean over the particles of max(rho_i / rho0_i - 1, 0) (the benchmarks' density error):
    here the relative density of the density-contrast formulation the step leaves."""
    relative = np.asarray(sim.fields.density, dtype=np.float64) / np.asarray(
        sim.fields.rest, dtype=np.float64)
    return float(np.mean(np.maximum(relative - 1.0, 0.0)))


def mass_weighted_drift(sim: Simulation) -> float:
    """max_i |sum_k c_ik u_mk,i| / max_ik |c_ik u_mk,i| of the drift velocities of the current
    state, u_mk = drift_k + J_k / alpha_k (:func:`multisph.mixture.kernels.drift_velocities`),
    summed as sum_k rho_k (alpha_k drift_k + J_k) / rho_m
    (recomputed here: between steps, the state's fractions have advanced past those the step's
    drift was computed from; the next step computes them again)."""
    mixture = sim.mixture
    if not sim._prepared:
        sim.prepare()
    sim.non_pressure_acceleration()
    s = sim.state
    density = np.asarray(mixture.phases(sim)[0], dtype=np.float64)
    alpha = s.volume_fraction.astype(np.float64)
    flux = (alpha[:, :, None] * mixture.drift.astype(np.float64)
            + mixture.diffusive_flux.astype(np.float64))
    mass_flux = density[None, :, None] * flux / (alpha @ density)[:, None, None]
    largest = float(np.max(np.abs(mass_flux)))
    if largest == 0.0:
        return 0.0
    return float(np.max(np.abs(mass_flux.sum(axis=1)))) / largest


class Monitor:
    """The per-step figures of a mixture run: worst fraction sum, lowest fraction, worst phase
    volume change, worst relative sum_k c_k u_mk and the mean compression."""

    def __init__(self, sim: Simulation, drift_every: int = 10) -> None:
        self.drift_every = drift_every
        self.volume0 = phase_volumes(sim)
        self.sum_error = 0.0
        self.lowest = 1.0
        self.volume_error = 0.0
        self.drift_sum = 0.0
        self.compressions: list[float] = []

    def __call__(self, sim: Simulation) -> None:
        alpha = sim.state.volume_fraction.astype(np.float64)
        self.sum_error = max(self.sum_error, float(np.max(np.abs(alpha.sum(axis=1) - 1.0))))
        self.lowest = min(self.lowest, float(alpha.min()))
        change = np.abs(phase_volumes(sim) / self.volume0 - 1.0)
        self.volume_error = max(self.volume_error, float(change.max()))
        if sim.step_count % self.drift_every == 0:
            self.drift_sum = max(self.drift_sum, mass_weighted_drift(sim))
        self.compressions.append(compression(sim))

    @property
    def mean_compression(self) -> float:
        return float(np.mean(self.compressions)) if self.compressions else 0.0


def heavy_by_half(sim: Simulation) -> tuple[float, float]:
    """The heavy phase's mean fraction in the lower and the upper half of the column."""
    y = sim.state.position[:, 1]
    lower = y < 0.5 * HEIGHT
    heavy = sim.state.volume_fraction[:, 0]
    return float(heavy[lower].mean()), float(heavy[~lower].mean())


def run_unmixing(radius: float, end_time: float = 1.5 * SEPARATION_TIME,
                 mixture_class=None, precision: str = "float64", closed: bool = False,
                 options: dict | None = None, slip: float = SLIP) -> dict:
    """The unmixing column to ``end_time`` (and the single-phase run of the same particles);
    ``mixture_class``: a variant of the model (the checks of the wrong variants)."""
    sim = Simulation(unmixing_scene(radius, precision=precision, closed=closed,
                                    options=options, slip=slip))
    if mixture_class is not None:
        sim.mixture.__class__ = mixture_class
    monitor = Monitor(sim)
    sim.run_until(end_time, monitor)
    lower, upper = heavy_by_half(sim)
    single = Simulation(unmixing_scene(radius, single_phase=True, precision=precision,
                                       closed=closed))
    compressions: list[float] = []
    single.run_until(end_time, lambda s: compressions.append(compression(s)))
    return {"lower": lower, "upper": upper, "monitor": monitor, "sim": sim,
            "single_compression": float(np.mean(compressions)), "steps": sim.step_count}


def fraction_profile(sim: Simulation, phase: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The mean fraction of ``phase`` per particle column (x of the column centres)."""
    x = sim.state.position[:, 0].astype(np.float64)
    spacing = sim.particle_diameter
    column = np.floor(x / spacing).astype(int)
    columns = np.unique(column)
    centres = (columns + 0.5) * spacing
    alpha = sim.state.volume_fraction[:, phase].astype(np.float64)
    means = np.array([alpha[column == c].mean() for c in columns])
    return centres, means


def run_diffusion(radius: float, end_time: float = 1.0, half_width: float = 0.15) -> dict:
    """The diffusion box to ``end_time``; alpha of phase "a" at the points of the docstring,
    interpolated between column means (x measured from the initial step)."""
    sim = Simulation(diffusion_scene(radius, half_width))
    monitor = Monitor(sim)
    sim.run_until(end_time, monitor)
    centres, means = fraction_profile(sim)
    values = {x: float(np.interp(half_width + x, centres, means)) for x in DIFFUSION_POINTS}
    low, high = STEP_LEVELS
    exact = {x: low + (high - low) * 0.5 * (1.0 + float(erf(x / (2.0 * np.sqrt(SIGMA
                                                                               * end_time)))))
             for x in DIFFUSION_POINTS}
    return {"values": values, "exact": exact, "monitor": monitor, "sim": sim}


def layered_scene(radius: float, width: float = 0.2, layer: float = 0.1) -> Scene:
    """Heavy below light, pure layers, immiscible, slip tau = 5e-5."""
    materials = [{"name": "heavy", "density": HEAVY}, {"name": "light", "density": LIGHT}]
    return tank_scene(radius, width, 2 * layer, materials,
                      [{"material": "heavy", "min": [0.0, 0.0], "max": [width, layer]},
                       {"material": "light", "min": [0.0, layer], "max": [width, 2 * layer]}],
                      {"slip": SLIP, "acceleration_limit": ACCELERATION_LIMIT},
                      name="layered")


def uniform_scene(radius: float, width: float = 0.2, height: float = 0.2) -> Scene:
    """Three phases of equal density, 0.3 / 0.3 / 0.4 everywhere, immiscible, slip and diffusion
    on. (In one miscible group the pressure term -tau (grad p_k - sum c grad p_k) with
    p_k = alpha_k p is -tau (alpha_k - sum alpha^2) grad p for uniform fractions: the phase of
    largest fraction drifts up the hydrostatic gradient, 0.03 m/s here, so a miscible uniform
    mixture under gravity does not stay at rest in this model.)"""
    materials = [{"name": n, "density": 1000.0} for n in ("red", "green", "blue")]
    return tank_scene(radius, width, height, materials,
                      [{"fractions": {"red": 0.3, "green": 0.3, "blue": 0.4}, "min": [0.0, 0.0],
                        "max": [width, height]}],
                      {"slip": SLIP, "diffusion": 1e-4, "acceleration_limit": ACCELERATION_LIMIT},
                      name="uniform")


def on_dfsph(scene: Scene) -> Scene:
    """A scene of :mod:`multisph.validation.mixture` (ren2014 on WCSPH) switched to jiang2020 on
    DFSPH with the density-contrast formulation, its other settings kept."""
    settings = scene.settings
    settings["pressure"] = {"solver": "dfsph", "clamp_negative": True}
    settings["multiphase"] = {**settings["multiphase"], "formulation": "density_contrast"}
    settings["mixture"] = {**settings["mixture"], "model": "jiang2020"}
    return scene


def groups_scene(spacing: float) -> Scene:
    """The bands red | green | blue of :func:`multisph.validation.mixture.groups_scene` (red and
    green in one group, blue its own; sigma = 1e-3 m^2/s, periodic strip, no gravity), on
    DFSPH."""
    from multisph.validation.mixture import groups_scene as ren_groups_scene

    return on_dfsph(ren_groups_scene(spacing))


def run_rest(scene: Scene, end_time: float) -> dict:
    """Largest change of any fraction and the largest speed over the run."""
    sim = Simulation(scene)
    alpha0 = sim.state.volume_fraction.astype(np.float64).copy()
    ids = sim.state.particle_id.copy()
    order = np.argsort(ids)
    start = alpha0[order]
    monitor = Monitor(sim)
    sim.run_until(end_time, monitor)
    now = sim.state.volume_fraction.astype(np.float64)[np.argsort(sim.state.particle_id)]
    return {"change": float(np.max(np.abs(now - start))), "monitor": monitor, "sim": sim,
            "speed": float(np.max(np.linalg.norm(sim.state.velocity, axis=1)))}


def blue_outside(sim: Simulation) -> float:
    """The largest blue fraction more than two spacings outside blue's band (0.12 to 0.18 m)."""
    x = sim.state.position[:, 0]
    spacing = sim.particle_diameter
    outside = (x < 0.12 - 2 * spacing) | (x > 0.18 + 2 * spacing)
    return float(sim.state.volume_fraction[outside, 2].max())


def _monitor_figures(monitor: Monitor, tolerance: float) -> list[Figure]:
    return [
        Figure("max |sum_k alpha_k - 1|", monitor.sum_error, tolerance, "<="),
        Figure("min alpha_k", monitor.lowest, 0.0, ">="),
        Figure("max |sum_k c_k u_mk| / max |c_k u_mk|", monitor.drift_sum, 1e-10, "<"),
        Figure("max phase volume change", 100 * monitor.volume_error, 0.1, "<", "%"),
    ]


def projecting_mixture_velocity():
    """jiang2020 with the DFSPH solves on v_m instead of j (a wrong variant of the checks)."""
    from multisph.mixture.jiang2020 import Jiang2020

    class ProjectingMixtureVelocity(Jiang2020):
        project_volume_velocity = False

    return ProjectingMixtureVelocity


def uncorrected_drift():
    """jiang2020 with Ren et al.'s drift u_mk in the fluxes instead of u_jk = u_mk - w (a wrong
    variant of the checks)."""
    from multisph.mixture.jiang2020 import Jiang2020

    class UncorrectedDrift(Jiang2020):
        correct_drift = False

    return UncorrectedDrift


def capped_compression_ratio(radius: float, slip: float, end_time: float,
                             mixture_class=None) -> float:
    """Mean compression of :func:`capped_scene` over the run, over that of the single-phase
    run of the same particles."""
    means = []
    for single in (False, True):
        sim = Simulation(capped_scene(radius, slip=slip, single_phase=single))
        if mixture_class is not None and not single:
            sim.mixture.__class__ = mixture_class
        values: list[float] = []
        sim.run_until(end_time, lambda s, values=values: values.append(compression(s)))
        means.append(float(np.mean(values)))
    return means[0] / means[1]


@case("mixture_df_unmixing", "Divergence-free mixture: unmixing column",
      "Jiang et al. 2020; Ren et al. 2014 (drift velocity)", 300.0, 10.0)
def unmixing_case(quick: bool) -> CaseResult:
    # r = 2.5 mm (4000 particles) blew up at t = 0.38 s, when the start-up's CFL speed ended and
    # dt rose from 0.5 to max_dt = 2 ms (the tall-column kick of docs/methods.md, time
    # stepping); r = 5 mm, spacing 1 cm as the ren2014 case, runs through
    radius = 0.0125 if quick else 0.005
    start = time.perf_counter()
    out = run_unmixing(radius)
    monitor = out["monitor"]
    ratio = monitor.mean_compression / out["single_compression"]
    fast_slip = 2.0e-4  # t* = 0.51 s: the float32 run and the variants, coarse
    fast_end = 1.5 * HEIGHT / (fast_slip * (HEAVY - LIGHT) * GRAVITY)
    single32 = run_unmixing(0.0125, fast_end, precision="float32", slip=fast_slip)
    central = {"fraction_flux": "central"}
    # tau = 5e-5 for 0.15 s: no fraction reaches 0, so nothing is clamped
    short_central = run_unmixing(0.0125, 0.15, options=central)["monitor"]
    short_wrong = run_unmixing(0.0125, 0.15, uncorrected_drift(), options=central)["monitor"]
    central_wrong = run_unmixing(0.0125, fast_end, uncorrected_drift(), slip=fast_slip,
                                 options=central)["monitor"]
    capped = capped_compression_ratio(0.0125, fast_slip, 0.5)
    capped_wrong = capped_compression_ratio(0.0125, fast_slip, 0.5,
                                            projecting_mixture_velocity())
    figures = [
        Figure("heavy fraction, lower half, t = 1.5 t*", out["lower"], 0.9, ">"),
        Figure("heavy fraction, upper half, t = 1.5 t*", out["upper"], 0.1, "<"),
        *_monitor_figures(monitor, 1e-12),
        Figure("mean compression, mixture", 100 * monitor.mean_compression, None, unit="%"),
        Figure("mean compression, single phase", 100 * out["single_compression"], None,
               unit="%"),
        Figure("mean compression, mixture / single phase", ratio, 1.25, "<"),
        Figure("float32 (r = 0.0125, tau = 2e-4): max |sum_k alpha_k - 1|",
               single32["monitor"].sum_error, 1e-6, "<="),
        Figure("float32: max phase volume change", 100 * single32["monitor"].volume_error,
               0.1, "<", "%"),
        Figure("capped mixture (r = 0.0125, tau = 2e-4): compression / single phase", capped,
               1.25, "<"),
        Figure("wrong variant, DFSPH on v_m instead of j: compression / single phase",
               capped_wrong, None, note="for contrast: the check above fails for it"),
        Figure("central flux, tau = 5e-5, 0.15 s (nothing clamped): min alpha_k",
               short_central.lowest, 0.0, ">"),
        Figure("central flux, tau = 5e-5, 0.15 s: max phase volume change",
               100 * short_central.volume_error, 1e-10, "<", "%"),
        Figure("wrong variant, central flux with Ren et al.'s u_mk, tau = 5e-5, 0.15 s: max "
               "phase volume "
               "change", 100 * short_wrong.volume_error, None, unit="%",
               note="for contrast: the check above fails for it"),
        Figure("wrong variant, central flux with Ren et al.'s u_mk, 1.5 t*: max phase volume "
               "change", 100 * central_wrong.volume_error, None, unit="%",
               note="for contrast: the 0.1 % check fails for it"),
    ]
    setup = (f"2D, r = {radius} m, {out['sim'].state.count} particles, DFSPH, "
             f"{out['steps']} steps to {1.5 * SEPARATION_TIME:.2f} s, "
             f"{time.perf_counter() - start:.0f} s")
    return CaseResult(figures, setup=setup)


@case("mixture_df_diffusion", "Divergence-free mixture: diffusion of a step",
      "Ren et al. 2014, eq. 12 (Brownian drift); Fick's law", 60.0, 5.0)
def diffusion_case(quick: bool) -> CaseResult:
    radius = 0.005 if quick else 0.0025
    out = run_diffusion(radius)
    figures = []
    for x, expected in DIFFUSION_POINTS.items():
        value = out["values"][x]
        figures.append(Figure(f"alpha({x} m) at 1 s (exact {out['exact'][x]:.4f})",
                              100 * (value / expected - 1.0), 3.0, "abs<", "%",
                              note=f"alpha = {value:.4f}"))
    figures += _monitor_figures(out["monitor"], 1e-12)
    return CaseResult(figures, setup=f"2D, r = {radius} m, {out['sim'].state.count} "
                                     "particles, DFSPH, sigma = 1e-3 m^2/s, 1 s")


@case("mixture_df_rest", "Divergence-free mixture: at rest nothing moves",
      "Jiang et al. 2020; Ren et al. 2014", 60.0, 5.0)
def rest_case(quick: bool) -> CaseResult:
    radius = 0.005 if quick else 0.0025
    layered = run_rest(layered_scene(radius), 1.0)
    uniform = run_rest(uniform_scene(radius), 1.0)
    figures = [
        Figure("layered tank: max fraction change", layered["change"], 1e-6, "<"),
        Figure("uniform mixture: max fraction change", uniform["change"], 1e-3, "<"),
        Figure("layered tank: max speed", layered["speed"], None, unit="m/s"),
        Figure("uniform mixture: max speed", uniform["speed"], None, unit="m/s"),
        *_monitor_figures(uniform["monitor"], 1e-12),
    ]
    return CaseResult(figures, setup=f"2D, r = {radius} m, DFSPH, 1 s each")


@case("mixture_df_groups", "Divergence-free mixture: miscibility groups",
      "Ren et al. 2014 (miscible phases); the bands of mixture_groups on DFSPH", 60.0, 5.0)
def groups_case(quick: bool) -> CaseResult:
    spacing = 0.005 if quick else 0.0025
    out = run_rest(groups_scene(spacing), 0.5)
    sim = out["sim"]
    near = np.abs(sim.state.position[:, 0] - 0.06) < 0.01
    figures = [Figure("blue fraction outside its band (max)", 100 * blue_outside(sim), 1.0, "<",
                      "%"),
               Figure("green fraction within 1 cm of the red/green interface (min)",
                      float(sim.state.volume_fraction[near, 1].min()), 0.2, ">"),
               *_monitor_figures(out["monitor"], 1e-12)]
    return CaseResult(figures, setup=f"3 bands of 6 cm, spacing {spacing} m, DFSPH, 0.5 s")
