"""The mixture model of Ren et al. 2014 (ACM TOG 33(5)) on WCSPH: diffusion, unmixing,
miscibility groups and rest.

* ``mixture_diffusion``: two phases of equal density in one group, no gravity, slip 0, a step
  in alpha on a periodic strip; with sigma = 1e-3 m^2/s at t = 1 s the profile is
  alpha(x) = 1/2 + 1/2 erf(x / sqrt(4 sigma t)) (plus the periodic images of the other step).
* ``mixture_unmixing``: a 50/50 mixture of immiscible phases of 1000 and 500 kg/m^3 in a
  column of height H = 0.5 m with slip tau = 5e-5 m^3 s/kg separates in about
  t* = H / (tau (rho_1 - rho_2) g) = 2.04 s; by 1.5 t* the heavy phase's mean fraction is above
  0.9 in the lower half and below 0.1 in the upper half; every phase keeps its volume.
* ``mixture_groups``: red and green in one group, blue its own, side by side on a periodic
  strip with diffusion: red and green mix, blue stays below 1 % outside its band.
* ``mixture_rest``: a layered immiscible tank at hydrostatic equilibrium keeps its fractions.

The test suite runs the same scenes smaller (tests/mixture).
"""

from __future__ import annotations

import math

import numpy as np

from multisph.validation.case import CaseResult, Figure, case, subplots

G = 9.81
SIGMA = 1.0e-3  # m^2/s
TAU = 5.0e-5  # m^3 s / kg
HEAVY, LIGHT = 1000.0, 500.0
HEIGHT = 0.5  # m


def separation_time(height: float = HEIGHT, slip: float = TAU) -> float:
    """t* = H / (tau (rho_1 - rho_2) g)."""
    return height / (slip * (HEAVY - LIGHT) * G)


def periodic_step(x, half_length: float, t: float, sigma: float = SIGMA) -> np.ndarray:
    """alpha(x, t) of a periodic strip [-L, L) that starts with alpha = 1 on x > 0 and 0 on
    x < 0 (steps at 0 and at +-L), diffusing with sigma: the erf solution with its images."""
    x = np.asarray(x, dtype=np.float64)
    width = math.sqrt(4.0 * sigma * t)
    from scipy.special import erf

    total = np.zeros_like(x)
    for n in range(-3, 4):
        shift = 2.0 * half_length * n
        total += 0.5 * (erf((x - shift) / width) - erf((x - shift - half_length) / width))
    return total


def _base(dim_spacing: float, end_time: float, gravity, periodic, lo, hi, mixture: dict,
          materials: list, blocks: list, boundaries: list | None = None,
          sound_speed: float = 20.0) -> dict:
    return {
        "simulation": {"dimension": 2, "particle_radius": dim_spacing / 2.0,
                       "gravity": gravity, "periodic": periodic, "domain_min": lo,
                       "domain_max": hi, "end_time": end_time},
        "pressure": {"solver": "wcsph", "sound_speed": sound_speed},
        "multiphase": {"formulation": "standard"},
        "viscosity": {"method": "morris1997"},
        "mixture": {"model": "ren2014", **mixture},
        "materials": materials,
        "fluid_blocks": blocks,
        "boundaries": boundaries or [],
    }


def diffusion_scene(spacing: float = 0.005, half_length: float = 0.2, end_time: float = 1.0,
                    diffusion: float = SIGMA, **mixture):
    """The periodic strip [-L, L) x [0, 4 spacings), alpha_b = 1 on x > 0."""
    from multisph import Scene

    width = 4 * spacing
    return Scene.from_dict(_base(
        spacing, end_time, [0.0, 0.0], [True, True], [-half_length, 0.0], [half_length, width],
        {"groups": [["a", "b"]], "diffusion": diffusion, **mixture},
        [{"name": "a", "density": 1000.0, "viscosity": 1e-3, "color": [0.1, 0.3, 0.9]},
         {"name": "b", "density": 1000.0, "viscosity": 1e-3, "color": [0.9, 0.2, 0.1]}],
        [{"material": "a", "min": [-half_length, 0.0], "max": [0.0, width]},
         {"material": "b", "min": [0.0, 0.0], "max": [half_length, width]}],
        sound_speed=0.5))


def unmixing_scene(spacing: float = 0.025, height: float = HEIGHT, end_time: float | None = None,
                   slip: float = TAU, **mixture):
    """The 50/50 column of ``height``, 4 spacings wide (periodic along x), in a box."""
    from multisph import Scene

    width = 4 * spacing
    end = 1.5 * separation_time(height, slip) if end_time is None else end_time
    return Scene.from_dict(_base(
        spacing, end, [0.0, -G], [True, False], [0.0, -0.1 * height - 4 * spacing],
        [width, 1.3 * height], {"slip": slip, **mixture},
        [{"name": "heavy", "density": HEAVY, "viscosity": 1e-3, "color": [0.8, 0.2, 0.1]},
         {"name": "light", "density": LIGHT, "viscosity": 1e-3, "color": [0.95, 0.85, 0.3]}],
        [{"fractions": {"heavy": 0.5, "light": 0.5}, "min": [0.0, 0.0],
          "max": [width, height]}],
        [{"type": "box", "min": [0.0, 0.0], "max": [width, 1.2 * height]}]))


def groups_scene(spacing: float = 0.005, band: float = 0.06, end_time: float = 0.5,
                 groups=(("red", "green"), ("blue",)), diffusion: float = SIGMA):
    """Bands red | green | blue along a periodic strip, no gravity."""
    from multisph import Scene

    width = 4 * spacing
    names = ("red", "green", "blue")
    colors = ([0.9, 0.1, 0.1], [0.1, 0.8, 0.2], [0.1, 0.2, 0.9])
    return Scene.from_dict(_base(
        spacing, end_time, [0.0, 0.0], [True, True], [0.0, 0.0], [3 * band, width],
        {"groups": [list(g) for g in groups], "diffusion": diffusion},
        [{"name": n, "density": 1000.0, "viscosity": 1e-3, "color": c}
         for n, c in zip(names, colors, strict=True)],
        [{"material": n, "min": [i * band, 0.0], "max": [(i + 1) * band, width]}
         for i, n in enumerate(names)], sound_speed=0.5))


def layered_scene(spacing: float = 0.02, depth: float = 0.2, end_time: float = 0.5,
                  fractions_below=None, fractions_above=None, groups=None, diffusion=SIGMA):
    """A tank, heavy layer below a light one (pure phases unless fractions are given), at
    rest under gravity (no gravity-driven flow once hydrostatic)."""
    from multisph import Scene

    width = 4 * spacing
    below = ({"fractions": fractions_below} if fractions_below is not None
             else {"material": "heavy"})
    above = ({"fractions": fractions_above} if fractions_above is not None
             else {"material": "light"})
    mixture = {"slip": TAU, "diffusion": diffusion}
    if groups is not None:
        mixture["groups"] = groups
    return Scene.from_dict(_base(
        spacing, end_time, [0.0, -G], [True, False], [0.0, -4 * spacing],
        [width, 2.5 * depth], mixture,
        [{"name": "heavy", "density": HEAVY, "viscosity": 1e-3},
         {"name": "light", "density": LIGHT, "viscosity": 1e-3}],
        [{**below, "min": [0.0, 0.0], "max": [width, depth]},
         {**above, "min": [0.0, depth], "max": [width, 2 * depth]}],
        [{"type": "box", "min": [0.0, 0.0], "max": [width, 2.4 * depth]}]))


def diffusion_profile(sim) -> tuple[np.ndarray, np.ndarray]:
    """Particle x (sorted) and alpha_b of the strip."""
    x = sim.state.position[:, 0].astype(np.float64)
    order = np.argsort(x, kind="stable")
    return x[order], sim.state.volume_fraction[order, 1].astype(np.float64)


def phase_volumes(sim) -> np.ndarray:
    """sum_i V alpha_ik of every phase."""
    return sim.particle_volume * sim.state.volume_fraction.astype(np.float64).sum(axis=0)


def halves(sim, height: float = HEIGHT) -> tuple[float, float]:
    """The heavy phase's mean fraction in the lower and the upper half of the column."""
    y = sim.state.position[:, 1]
    heavy = sim.state.volume_fraction[:, 0].astype(np.float64)
    return float(heavy[y < 0.5 * height].mean()), float(heavy[y >= 0.5 * height].mean())


def separation_rate(times, lower) -> float:
    """t_sep / t* from the lower half's mean heavy fraction at times t / t* < 1: the kinematic
    wave of a 50/50 column (Kynch 1952; the phases' relative drift U = tau (rho_1 - rho_2) g is
    independent of alpha, so the flux alpha (1 - alpha) U carries two shocks, pure light from
    the top and pure heavy from the bottom, at U / 2 each) gives lower(t) = 0.5 + 0.5 t / t*
    until they meet at t*; the fitted slope s gives t_sep = 0.5 t* / s."""
    slope = np.polyfit(np.asarray(times, dtype=float), np.asarray(lower, dtype=float), 1)[0]
    return float(0.5 / slope)


def run_unmixing(sim, height: float = HEIGHT, samples: int = 30):
    """Step to the end time; (times, lower, upper, largest relative phase-volume change)."""
    start = phase_volumes(sim)
    times, lower, upper = [0.0], [], []
    lo, hi = halves(sim, height)
    lower.append(lo)
    upper.append(hi)
    end = sim.end_time
    drift = 0.0
    for t in np.linspace(end / samples, end, samples):
        sim.run_until(t)
        lo, hi = halves(sim, height)
        times.append(sim.time)
        lower.append(lo)
        upper.append(hi)
        drift = max(drift, float(np.max(np.abs(phase_volumes(sim) / start - 1.0))))
    return np.array(times), np.array(lower), np.array(upper), drift


@case("mixture_diffusion", "Mixture model: Brownian diffusion of a step in volume fraction",
      "Ren et al. 2014, ACM TOG 33(5) (Brownian drift term); erf solution of diffusion",
      expected_seconds=15.0, quick_seconds=5.0)
def run_diffusion(quick: bool) -> CaseResult:
    from multisph import Simulation

    spacing = 0.005 if quick else 0.0025
    sim = Simulation(diffusion_scene(spacing))
    start = phase_volumes(sim)
    sim.run_until(1.0)
    x, alpha = diffusion_profile(sim)
    figures = []
    for probe, single in ((0.02, 0.6726), (0.05, 0.8682)):
        measured = float(np.interp(probe, x, alpha))
        exact = float(periodic_step(probe, 0.2, sim.time))
        figures.append(Figure(f"alpha({probe} m) relative error", measured / exact - 1.0, 0.03,
                              "abs<", note=f"measured {measured:.4f}, erf {exact:.4f} "
                              f"(single step {single})"))
    figures.append(Figure("phase-volume change", float(np.max(np.abs(
        phase_volumes(sim) / start - 1.0))), 0.005, "<"))
    fig, ax = subplots(figsize=(6.0, 4.0))
    xx = np.linspace(-0.2, 0.2, 400)
    ax.plot(xx, periodic_step(xx, 0.2, sim.time), "k-", label="erf solution")
    ax.plot(x, alpha, ".", markersize=2, label="particles")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("alpha_b")
    ax.legend()
    fig.tight_layout()
    setup = (f"periodic strip 0.4 m x 4 spacings, spacing {spacing} m, sigma = {SIGMA} m^2/s, "
             f"WCSPH, t = {sim.time:.3g} s, {sim.step_count} steps")
    return CaseResult(figures, setup, [("alpha profile vs erf", fig)])


@case("mixture_unmixing", "Mixture model: a 50/50 mixture of immiscible phases separates",
      "Ren et al. 2014, ACM TOG 33(5) (slip drift term); t* = H / (tau (rho_1 - rho_2) g)",
      expected_seconds=30.0, quick_seconds=5.0)
def run_unmixing_case(quick: bool) -> CaseResult:
    from multisph import Simulation

    spacing = 0.025 if quick else 0.01
    sim = Simulation(unmixing_scene(spacing))
    times, lower, upper, drift = run_unmixing(sim)
    star = separation_time()
    figures = [
        Figure("heavy fraction, lower half, at 1.5 t*", lower[-1], 0.9, ">"),
        Figure("heavy fraction, upper half, at 1.5 t*", upper[-1], 0.1, "<"),
        Figure("heavy fraction, lower half, at t*", float(np.interp(star, times, lower)), None),
        Figure("heavy fraction, upper half, at t*", float(np.interp(star, times, upper)), None),
        Figure("largest phase-volume change", drift, 0.005, "<",
               note="max over the run of |sum_i V alpha_ik / start - 1|"),
    ]
    early = (times / star >= 0.1) & (times / star <= 0.6)
    rate = separation_rate(times[early] / star, lower[early])
    figures.append(Figure("separation time / t* - 1 (kinematic wave: lower half "
                          "0.5 + 0.5 t / t*)", rate - 1.0, 0.2, "abs<",
                          note=f"t_sep = {rate:.3f} t*, fitted over 0.1-0.6 t*"))
    fig, ax = subplots(figsize=(6.0, 4.0))
    ax.plot(times / star, 0.5 + 0.5 * np.minimum(times / star, 1.0), ":", color="0.4",
            label="kinematic wave, lower half")
    ax.plot(times / star, lower, "-", label="lower half")
    ax.plot(times / star, upper, "-", label="upper half")
    ax.axvline(1.0, color="0.5", ls=":")
    ax.set_xlabel("t / t*")
    ax.set_ylabel("heavy phase's mean fraction")
    ax.legend()
    fig.tight_layout()
    setup = (f"column H = {HEIGHT} m, 4 periodic columns, spacing {spacing} m, tau = {TAU}, "
             f"densities {HEAVY:g}/{LIGHT:g}, WCSPH c = 20 m/s, t* = {star:.3g} s, "
             f"{sim.step_count} steps")
    return CaseResult(figures, setup, [("heavy phase per half", fig)])


@case("mixture_groups", "Mixture model: miscibility groups (red + green miscible, blue not)",
      "Ren et al. 2014, ACM TOG 33(5) (miscible phases), the tutorial's fourth case",
      expected_seconds=10.0, quick_seconds=5.0)
def run_groups(quick: bool) -> CaseResult:
    from multisph import Simulation

    spacing = 0.005 if quick else 0.0025
    sim = Simulation(groups_scene(spacing))
    sim.run_until(sim.end_time)
    x = sim.state.position[:, 0]
    alpha = sim.state.volume_fraction
    outside_blue = (x < 0.12 - 2 * spacing) | (x > 0.18 + 2 * spacing)
    near = np.abs(x - 0.06) < 0.01
    figures = [
        Figure("blue fraction outside its band (max)", float(alpha[outside_blue, 2].max()),
               0.01, "<"),
        Figure("green fraction within 1 cm of the red/green interface (min)",
               float(alpha[near, 1].min()), 0.2, ">"),
    ]
    setup = f"3 bands of 6 cm, spacing {spacing} m, sigma = {SIGMA} m^2/s, t = {sim.time:.3g} s"
    return CaseResult(figures, setup)


@case("mixture_rest", "Mixture model: a layered immiscible tank at rest keeps its fractions",
      "Ren et al. 2014, ACM TOG 33(5)", expected_seconds=15.0, quick_seconds=5.0)
def run_rest(quick: bool) -> CaseResult:
    from multisph import Simulation

    sim = Simulation(layered_scene(0.02 if quick else 0.01, end_time=1.0))
    start = sim.state.volume_fraction.copy()
    ids = sim.state.particle_id.copy()
    sim.run_until(sim.end_time)
    order = np.argsort(sim.state.particle_id)
    change = float(np.max(np.abs(sim.state.volume_fraction[order] - start[np.argsort(ids)])))
    return CaseResult([Figure("largest fraction change", change, 1e-9, "<")],
                      f"two layers of 0.2 m, t = {sim.time:.3g} s, {sim.step_count} steps")
