"""Heat conduction and species diffusion against analytic solutions, particles held still.

Every case is a 1D-like strip: ``cells`` particle spacings along x, 4 across y (periodic, the
smallest period the neighbour search allows is two support radii), ``[simulation] flow =
false``. Material: rho = 1000 kg/m^3, c = 1000 J/(kg K), so alpha = k / (rho c) = k 1e-6 m^2/s.

- ``heat_gaussian``: a Gaussian T - T_b = A (4 pi alpha t)^(-1/2) exp(-x^2 / (4 alpha t)) (the
  1D heat kernel) from t0 (width 5 spacings at the coarsest lattice) to t1 (width 7);
  relative L2 error at t1, on 2-3 lattices at fixed h / spacing, and the measured order.
- ``heat_slabs``: two slabs of conductivity k1 (next to the wall held at 0) and k2 (next to the
  wall held at 1), equal thickness. In steady state the flux k1 (T_int - 0) / L = k2 (1 -
  T_int) / L is continuous, so T_int = k2 / (k1 + k2): 10 / 11 = 0.9091 for k2 / k1 = 10 and
  0.9901 for 100, near the hot wall, since the low-conductivity slab carries most of the
  drop. The profile is linear in each slab.
- ``heat_contact``: two half-spaces at T1 = 1 (k = 10) and T2 = 0 (k = 1), equal rho c: the
  contact temperature is T_c = (e1 T1 + e2 T2) / (e1 + e2), e = sqrt(k rho c), = sqrt(10) /
  (sqrt(10) + 1) = 0.7597 at every t > 0, with T = T_c + (T1 - T_c) erf(x / sqrt(4 alpha1 t))
  on side 1 and T = T_c erfc(-x / sqrt(4 alpha2 t)) on side 2 (Carslaw & Jaeger 1959, section
  2.15). The interface lies half a spacing from the nearest rows; its temperature is read by
  matching the fluxes of those rows, k1 (T_a - T_c) = k2 (T_c - T_b).
- ``concentration_step``: a step C1 = 0 | C2 = 1 diffuses as C = (C1 + C2) / 2 + (C2 - C1) / 2
  erf(x / sqrt(4 D t)); the species' total sum V_i C_i stays constant.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import erf, erfc

from multisph.validation.case import CaseResult, Figure, case, subplots

RHO = 1000.0  # kg/m^3
C = 1000.0  # J/(kg K)
ACROSS = 4  # particle rows across the strip (periodic)


def strip_scene(spacing: float, x_min: float, x_max: float, materials: list[dict],
                blocks: list[dict], boundaries=(), periodic_x: bool = True, dt: float = 1.0,
                heat: dict | None = None, concentration: dict | None = None,
                precision: str = "float64", pad: float = 0.0):
    """A strip [x_min, x_max] x [0, 4 spacings], periodic across (and along x if
    ``periodic_x``), particles held still, fixed step ``dt``; ``pad`` widens the domain along
    x beyond the strip (for walls)."""
    from multisph import Scene

    width = ACROSS * spacing
    data = {
        "name": "diffusion_strip",
        "simulation": {"dimension": 2, "particle_radius": spacing / 2.0, "gravity": [0.0, 0.0],
                       "periodic": [periodic_x, True], "flow": False, "precision": precision,
                       "domain_min": [x_min - pad, 0.0], "domain_max": [x_max + pad, width]},
        "time": {"mode": "fixed", "dt": min(dt, 1000.0)},
        "materials": materials,
        "fluid_blocks": [{**b, "min": [b["min"], 0.0], "max": [b["max"], width]}
                         for b in blocks],
        "boundaries": list(boundaries),
    }
    if heat is not None:
        data["heat"] = heat
    if concentration is not None:
        data["concentration"] = concentration
    return Scene.from_dict(data)


def material(name: str, conductivity: float = 1.0, **extra) -> dict:
    return {"name": name, "density": RHO, "conductivity": conductivity, "specific_heat": C,
            **extra}


def row_profile(sim, values) -> tuple[np.ndarray, np.ndarray]:
    """Per column of particles along x: the x and the mean of ``values``."""
    x = sim.state.position[:, 0].astype(np.float64)
    d = sim.particle_diameter
    column = np.round((x - x.min()) / d).astype(int)
    counts = np.bincount(column)
    keep = counts > 0
    return ((np.bincount(column, x) / np.maximum(counts, 1))[keep],
            (np.bincount(column, np.asarray(values, np.float64)) / np.maximum(counts, 1))[keep])


# ------------------------------------------------------------------ Gaussian
GAUSS_K = 1.0  # W/(m K): alpha = 1e-6 m^2/s
GAUSS_LENGTH = 1.0  # m, the strip
GAUSS_WIDTH0 = 0.05  # m, sigma at t0
GAUSS_WIDTH1 = 0.07  # m, sigma at t1
GAUSS_AMPLITUDE = 1.0  # K m: the integral of T - T_b


def gaussian(x, t, alpha=GAUSS_K / (RHO * C)):
    return GAUSS_AMPLITUDE * (4.0 * math.pi * alpha * t) ** -0.5 * np.exp(-x**2 / (4.0 * alpha
                                                                                   * t))


def gaussian_error(cells: int, substep_factor: float = 0.1) -> tuple[float, object]:
    """Relative L2 error of T - T_b against the 1D heat kernel at t1, ``cells`` spacings
    along the strip (periodic), from the exact profile at t0."""
    from multisph import Simulation

    alpha = GAUSS_K / (RHO * C)
    t0 = GAUSS_WIDTH0**2 / (2.0 * alpha)
    t1 = GAUSS_WIDTH1**2 / (2.0 * alpha)
    spacing = GAUSS_LENGTH / cells
    half = 0.5 * GAUSS_LENGTH
    steps = math.ceil((t1 - t0) / 500.0)  # [time] dt is at most 1000 s
    scene = strip_scene(spacing, -half, half, [material("a", GAUSS_K, temperature=300.0)],
                        [{"material": "a", "min": -half, "max": half}], dt=(t1 - t0) / steps,
                        heat={"method": "cleary1999", "substep_factor": substep_factor})
    sim = Simulation(scene)
    sim.prepare()  # the cell sort reorders the particles: positions after it
    x = sim.state.position[:, 0].astype(np.float64)
    sim.state.temperature[:] = 300.0 + gaussian(x, t0)
    for _ in range(steps):
        sim.step()
    exact = gaussian(x, t0 + sim.time)
    got = sim.state.temperature - 300.0
    return float(np.sqrt(np.sum((got - exact) ** 2) / np.sum(exact**2))), sim


# -------------------------------------------------------------------- slabs
def slab_scene(cells: int, k_cold: float, k_hot: float, spacing: float = 0.01,
               dt: float = 50.0):
    """Slab k_cold on [0, L/2] next to the wall held at 0 (x < 0), slab k_hot on [L/2, L]
    next to the wall held at 1 (x > L); L = 2 ``cells`` spacings."""
    length = 2 * cells * spacing
    wall = 3 * spacing
    walls = [{"type": "box_obstacle", "min": [-wall, 0.0], "max": [0.0, ACROSS * spacing],
              "layers": 3, "volume": "lattice", "thermal": "temperature", "temperature": 0.0},
             {"type": "box_obstacle", "min": [length, 0.0],
              "max": [length + wall, ACROSS * spacing], "layers": 3, "volume": "lattice",
              "thermal": "temperature", "temperature": 1.0}]
    return strip_scene(spacing, 0.0, length,
                       [material("cold", k_cold, temperature=0.5),
                        material("hot", k_hot, temperature=0.5)],
                       [{"material": "cold", "min": 0.0, "max": 0.5 * length},
                        {"material": "hot", "min": 0.5 * length, "max": length}],
                       boundaries=walls, periodic_x=False, dt=dt, heat={"method": "cleary1999"},
                       pad=wall + 2 * spacing)


def slab_steady(cells: int, k_cold: float, k_hot: float, tolerance: float = 1e-7,
                max_steps: int = 100_000):
    """Run the slabs to steady state (the largest change per step below ``tolerance``);
    returns (T_int, max |T - piecewise linear|, the same against walls acting on their planes,
    sim). T_int: the cold slab's profile extrapolated to the interface."""
    from multisph import Simulation

    sim = Simulation(slab_scene(cells, k_cold, k_hot))
    previous = sim.state.temperature.copy()
    for _ in range(max_steps):
        sim.step()
        change = float(np.max(np.abs(sim.state.temperature - previous)))
        if change < tolerance:
            break
        previous[:] = sim.state.temperature
    x, t = row_profile(sim, sim.state.temperature)
    d = sim.particle_diameter
    length = 2 * cells * d
    # the cold slab's last two rows, extrapolated half a spacing to the interface: where
    # the gradient is steep, so a wrong pair conductivity at the interface shows most
    t_int = t[cells - 1] + 0.5 * (t[cells - 1] - t[cells - 2])
    linear = slab_profile(x, length, k_cold, k_hot, 0.5 * d)
    plane = slab_profile(x, length, k_cold, k_hot, 0.0)
    return (t_int, float(np.max(np.abs(t - linear))), float(np.max(np.abs(t - plane))), sim)


def slab_profile(x, length, k_cold, k_hot, offset):
    """The steady piecewise-linear profile with the held temperatures acting at ``offset``
    behind the wall planes x = 0 and x = L (the innermost wall particles: half a spacing)."""
    exact_int = k_hot / (k_cold + k_hot)
    half = 0.5 * length + offset
    return np.where(x < 0.5 * length, exact_int * (x + offset) / half,
                    exact_int + (1.0 - exact_int) * (x - 0.5 * length) / half)


# ------------------------------------------------------------------ contact
CONTACT_K = (10.0, 1.0)  # side 1 (x > 0, T = 1), side 2 (x < 0, T = 0)


def contact_temperature() -> float:
    e1, e2 = (math.sqrt(k * RHO * C) for k in CONTACT_K)
    return e1 / (e1 + e2)


def contact_exact(x, t):
    tc = contact_temperature()
    a1, a2 = (k / (RHO * C) for k in CONTACT_K)
    return np.where(x > 0.0, tc + (1.0 - tc) * erf(x / np.sqrt(4.0 * a1 * t)),
                    tc * erfc(-x / np.sqrt(4.0 * a2 * t)))


def contact_run(cells: int, steps: int, dt: float, spacing: float = 0.01):
    """Half-spaces in a periodic strip of 2 ``cells`` spacings (interfaces at 0 and at the
    period's end, far apart); yields (t, T_c measured, relative L2 of the profile within
    the diffused region) after each step."""
    from multisph import Simulation

    half = cells * spacing
    scene = strip_scene(spacing, -half, half,
                        [material("hot", CONTACT_K[0], temperature=1.0),
                         material("cold", CONTACT_K[1], temperature=0.0)],
                        [{"material": "cold", "min": -half, "max": 0.0},
                         {"material": "hot", "min": 0.0, "max": half}],
                        dt=dt, heat={"method": "cleary1999"})
    sim = Simulation(scene)
    out = []
    for _ in range(steps):
        sim.step()
        x, t = row_profile(sim, sim.state.temperature)
        a = t[np.argmin(np.abs(x + 0.5 * spacing))]  # the cold row next to x = 0
        b = t[np.argmin(np.abs(x - 0.5 * spacing))]
        k1, k2 = CONTACT_K
        tc = (k2 * a + k1 * b) / (k1 + k2)
        near = np.abs(x) < 0.5 * half
        exact = contact_exact(x[near], sim.time)
        l2 = float(np.sqrt(np.sum((t[near] - exact) ** 2) / np.sum(exact**2)))
        out.append((sim.time, tc, l2))
    return out, sim


# ------------------------------------------------------------ concentration
STEP_D = 1.0e-6  # m^2/s


def concentration_step(cells: int, end: float, spacing: float = 0.01):
    """A step 0 | 1 of species ``dye`` in a periodic strip of 2 ``cells`` spacings; returns
    (relative L2 error near x = 0 at ``end``, relative change of sum V C, sim)."""
    from multisph import Simulation

    half = cells * spacing
    materials = [{"name": "a", "density": RHO, "diffusivity": {"dye": STEP_D}}]
    scene = strip_scene(spacing, -half, half, materials,
                        [{"material": "a", "min": -half, "max": 0.0, "concentration": {"dye": 0.0}},
                         {"material": "a", "min": 0.0, "max": half, "concentration": {"dye": 1.0}}],
                        dt=end, concentration={"method": "cleary1999", "species": ["dye"]})
    sim = Simulation(scene)
    sim.prepare()
    volume = sim.transport.volumes(sim)
    total0 = float(np.sum(volume * sim.state.concentration_dye))
    steps = math.ceil(end / 500.0)
    sim.fixed_dt = end / steps
    for _ in range(steps):
        sim.step()
    total1 = float(np.sum(volume * sim.state.concentration_dye))
    x = sim.state.position[:, 0].astype(np.float64)
    near = np.abs(x) < 0.5 * half
    exact = 0.5 + 0.5 * erf(x[near] / math.sqrt(4.0 * STEP_D * sim.time))
    got = sim.state.concentration_dye[near]
    l2 = float(np.sqrt(np.sum((got - exact) ** 2) / np.sum(exact**2)))
    return l2, abs(total1 - total0) / total0, sim


# -------------------------------------------------------------------- cases

def laplacian_bias(cells: int = 50) -> float:
    """The relative error of the pair form's Laplacian of T = x^2 (exactly 2) on the strip's
    lattice, away from its ends: the bias that a finer lattice at fixed h / spacing keeps."""
    from multisph import Simulation
    from multisph.scalars.kernels import scalar_rates

    spacing = GAUSS_LENGTH / cells
    half = 0.5 * GAUSS_LENGTH
    sim = Simulation(strip_scene(spacing, -half, half, [material("a", 1.0)],
                                 [{"material": "a", "min": -half, "max": half}],
                                 heat={"method": "cleary1999"}))
    sim.prepare()
    s, fl, bl, b = sim.state, sim.fluid_neighbors, sim.boundary_neighbors, sim.boundary
    x = s.position[:, 0].astype(np.float64)
    volume = sim.transport.volumes(sim)
    power = np.empty(s.count)
    none = np.zeros((s.count, 0))
    scalar_rates(s.position, volume, np.zeros(s.count, dtype=np.int32), np.ones(1), x**2,
                 np.zeros((1, 0)), none, fl.start, fl.end,
                 fl.index, fl.gradient, b.position, b.volume, bl.start, bl.end, bl.index,
                 bl.gradient, np.zeros(b.count, dtype=np.bool_), np.zeros(b.count), False,
                 0.01 * sim.smoothing_length**2, sim.period, power, none.copy())
    middle = np.abs(x) < 0.25 * GAUSS_LENGTH
    return float(np.mean(power[middle] / volume[middle]) / 2.0 - 1.0)


@case("heat_gaussian", "Heat: a Gaussian diffuses (1D heat kernel), convergence order",
      "Brookshaw 1985; Cleary & Monaghan 1999, J. Comput. Phys. 148", expected_seconds=15.0,
      quick_seconds=5.0)
def run_gaussian(quick: bool) -> CaseResult:
    lattices = (25, 50, 100) if quick else (25, 50, 100, 200, 400)
    errors = []
    sims = []
    for cells in lattices:
        error, sim = gaussian_error(cells)
        errors.append(error)
        sims.append(sim)
    orders = [math.log(errors[i] / errors[i + 1]) / math.log(lattices[i + 1] / lattices[i])
              for i in range(len(lattices) - 1)]
    bias = laplacian_bias()
    figures = [Figure(f"relative L2 error, {cells} spacings (sigma0 = {cells / 20:g})", e,
                      0.02, note="T - T_b against the 1D heat kernel at t1")
               for cells, e in zip(lattices, errors, strict=True)]
    figures.append(Figure("convergence order, 25 -> 50 spacings", orders[0], 1.8, ">",
                          note="at fixed h / spacing; the further pairs: "
                               + ", ".join(f"{o:.2f}" for o in orders[1:])))
    figures.append(Figure("relative bias of the lattice Laplacian (T = x^2)", bias, None,
                          note="independent of the lattice at fixed h / spacing (the eta^2 "
                               "term and the lattice sum): the error floor of the finer "
                               "lattices"))
    fig, (ax, bx) = subplots(1, 2, figsize=(10.0, 4.0))
    sim = sims[1]
    x = sim.state.position[:, 0].astype(np.float64)
    xs = np.linspace(-0.3, 0.3, 400)
    alpha = GAUSS_K / (RHO * C)
    ax.plot(xs, gaussian(xs, GAUSS_WIDTH1**2 / (2.0 * alpha)) + 300.0, "k-", label="exact at t1")
    o = np.argsort(x)
    ax.plot(x[o], sim.state.temperature[o], ".", markersize=3, label=f"{lattices[1]} spacings")
    ax.set_xlim(-0.3, 0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("T [K]")
    ax.legend(fontsize=8)
    bx.loglog(lattices, errors, "o-", label="relative L2 error")
    bx.loglog(lattices[:2], [errors[0], errors[0] / 4.0], "k--", label="second order")
    bx.axhline(abs(bias), color="0.6", lw=0.8, label="|Laplacian bias|")
    bx.set_xlabel("spacings along the strip")
    bx.legend(fontsize=8)
    fig.tight_layout()
    setup = (f"strips of {', '.join(map(str, lattices))} x {ACROSS} particles (periodic), "
             f"alpha = 1e-6 m^2/s, sigma {GAUSS_WIDTH0} -> {GAUSS_WIDTH1} m, "
             f"{sims[-1].step_count} steps of {sims[-1].dt:.4g} s, "
             f"{sims[-1].transport.substeps} sub-steps each at the finest lattice")
    return CaseResult(figures, setup, [("temperature at t1 and convergence", fig)])


@case("heat_slabs", "Heat: two slabs between held walls, steady interface temperature",
      "Cleary & Monaghan 1999, J. Comput. Phys. 148 (harmonic-mean conductivity)",
      expected_seconds=20.0, quick_seconds=5.0)
def run_slabs(quick: bool) -> CaseResult:
    cells = 5 if quick else 20
    figures = []
    fig, ax = subplots(figsize=(6.0, 4.0))
    for ratio in (10.0, 100.0):
        t_int, profile, plane, sim = slab_steady(cells, 1.0, ratio)
        exact = ratio / (1.0 + ratio)
        figures.append(Figure(f"T_int / exact - 1, k ratio {ratio:g}", t_int / exact - 1.0,
                              0.01, "abs<", note=f"T_int = {t_int:.5f}, exact {exact:.4f}"))
        figures.append(Figure(f"max |T - piecewise linear|, k ratio {ratio:g}", profile, 0.02,
                              note="of the wall difference 1; held temperature at the "
                                   "innermost wall particles (half a spacing behind the "
                                   "wall planes)"))
        figures.append(Figure(f"the same against the wall planes, k ratio {ratio:g}", plane,
                              None, note="the held temperature taken at x = 0 and x = L"))
        x, t = row_profile(sim, sim.state.temperature)
        ax.plot(x, t, "o", markersize=3, label=f"k2 / k1 = {ratio:g}")
        length = 2 * cells * sim.particle_diameter
        ax.plot([0.0, 0.5 * length, length], [0.0, exact, 1.0], "k-", lw=0.8)
    ax.set_xlabel("x [m] (wall at 0 K left, 1 K right)")
    ax.set_ylabel("T [K]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    setup = (f"{2 * cells} x {ACROSS} particles, slabs of {cells} spacings, k1 = 1 next to the "
             "cold wall, held walls of 3 lattice layers, run to a change below 1e-7 K per step")
    return CaseResult(figures, setup, [("steady profiles", fig)])


@case("heat_contact", "Heat: two half-spaces in contact (erf profiles, contact temperature)",
      "Carslaw & Jaeger 1959, Conduction of Heat in Solids, section 2.15",
      expected_seconds=5.0, quick_seconds=5.0)
def run_contact(quick: bool) -> CaseResult:
    cells = 100 if quick else 200
    steps = 20
    dt = 200.0 if quick else 100.0
    history, sim = contact_run(cells, steps, dt, spacing=1.0 / cells)
    exact = contact_temperature()
    worst = max(abs(tc / exact - 1.0) for _, tc, _ in history[2:])
    figures = [
        Figure("|T_c / exact - 1|, worst from step 3 on", worst, 0.02,
               note=f"exact {exact:.4f}; at the end {history[-1][1]:.4f}"),
        Figure("relative L2 of the profile at the end", history[-1][2], 0.02,
               note="erf on both sides, |x| < L / 4"),
    ]
    fig, ax = subplots(figsize=(6.0, 4.0))
    x, t = row_profile(sim, sim.state.temperature)
    ax.plot(x, contact_exact(x, sim.time), "k-", label="exact")
    ax.plot(x, t, ".", markersize=3, label="particles")
    ax.set_xlim(-0.25, 0.25)
    ax.set_xlabel("x [m] (k = 1 left, 10 right)")
    ax.set_ylabel("T [K]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    setup = (f"{2 * cells} x {ACROSS} particles (periodic), {steps} steps of {dt:g} s, "
             f"{sim.transport.substeps} sub-steps each")
    return CaseResult(figures, setup, [("temperature profile", fig)])


@case("concentration_step", "Concentration: a step diffuses as erf, species conserved",
      "Crank 1975, The Mathematics of Diffusion, chapter 2 (extended initial distributions)",
      expected_seconds=5.0,
      quick_seconds=5.0)
def run_step(quick: bool) -> CaseResult:
    cells = 100 if quick else 200
    l2, drift, sim = concentration_step(cells, 2000.0, spacing=1.0 / cells)
    figures = [Figure("relative L2 error of C near the step", l2, 0.02),
               Figure("relative change of sum V C", drift, 1e-12)]
    fig, ax = subplots(figsize=(6.0, 4.0))
    x = sim.state.position[:, 0].astype(np.float64)
    o = np.argsort(x)
    ax.plot(x[o], 0.5 + 0.5 * erf(x[o] / math.sqrt(4.0 * STEP_D * sim.time)), "k-",
            label="exact")
    ax.plot(x[o], sim.state.concentration_dye[o], ".", markersize=3, label="particles")
    ax.set_xlim(-0.25, 0.25)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("C")
    ax.legend(fontsize=8)
    fig.tight_layout()
    setup = (f"{2 * cells} x {ACROSS} particles (periodic), D = {STEP_D} m^2/s, "
             f"{sim.step_count} steps of {sim.dt:g} s, {sim.transport.substeps} sub-steps each")
    return CaseResult(figures, setup, [("concentration profile", fig)])
