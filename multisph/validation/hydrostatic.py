"""Hydrostatic tank (2D): pressure profile rho0 g (H - y) and density error after settling.

Reference: hydrostatics, p(y) = rho0 g (H - y) below a free surface at H.
"""

from __future__ import annotations

import time

import numpy as np

from multisph import Scene, Simulation
from multisph.validation.case import CaseResult, Figure, case

RADIUS = 0.01
DEPTH = 0.5
WIDTH = 0.3
GRAVITY = 9.81
RHO0 = 1000.0


def tank_scene(solver: dict, support_factor: float = 5.0) -> Scene:
    return Scene.from_dict({
        "name": "hydrostatic_tank",
        "simulation": {"dimension": 2, "particle_radius": RADIUS,
                       "support_factor": support_factor},
        "time": {"max_dt": 0.002},
        "pressure": solver,
        "viscosity": {"method": "xsph", "xsph_factor": 0.05},
        "materials": [{"name": "water", "density": RHO0}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [WIDTH, DEPTH]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [WIDTH, 1.0], "layers": 3,
                        "volume": "lattice"}],
    })


def settle(scene: Scene, settle_time: float = 1.5, average_time: float = 0.5):
    """Run to rest, then average each particle's pressure over ``average_time``.

    Returns (position, mean pressure, density, rest density) indexed by particle id.
    """
    sim = Simulation(scene)
    sim.run_until(settle_time)
    total = np.zeros(sim.state.count)
    samples = 0
    while sim.time < settle_time + average_time:
        sim.step()
        total[sim.state.particle_id] += sim.state.pressure
        samples += 1
    order = np.argsort(sim.state.particle_id)
    s = sim.state
    return s.position[order], total / samples, s.density[order], s.rest_density[order], sim


def interior_pressure_error(position, pressure, spacing, support, band=0.05):
    """Relative error of the pressure against rho0 g (H - y) away from walls and surface.

    H is the top particle's centre plus one radius. Particles within one support radius of
    a wall (whose pressure carries the wall's reaction in the Akinci model) and the top three
    layers are excluded. Returns (per-particle errors, errors of ``band``-high layer averages):
    the per-particle SPH pressure is noisy, the profile is not.
    """
    x, y = position[:, 0], position[:, 1]
    surface = y.max() + 0.5 * spacing
    exact = RHO0 * GRAVITY * (surface - y)
    inside = ((y > support) & (x > support) & (x < WIDTH - support)
              & (y < surface - 3.0 * spacing))
    per_particle = (pressure[inside] - exact[inside]) / exact[inside]
    bands = []
    for lo in np.arange(y[inside].min(), y[inside].max() - 0.5 * band, band):
        layer = inside & (y >= lo) & (y < lo + band)
        bands.append(pressure[layer].mean() / exact[layer].mean() - 1.0)
    return per_particle, np.array(bands)


# solver settings and the mean density error each must reach
SOLVERS = {
    # tolerance 0.01 %: the per-particle pressure of DFSPH is the accumulated stiffness,
    # which only converges with the density error
    "dfsph": ({"solver": "dfsph", "max_density_error": 0.01}, 0.001),
    "wcsph": ({"solver": "wcsph", "stiffness": 300000.0}, 0.01),
    # relaxed Jacobi (omega 0.5) without a divergence solve needs about 100 iterations per
    # step at 0.01 %; with a cap of 100 the top band is 5.1 % off
    "iisph": ({"solver": "iisph", "max_density_error": 0.01, "max_iterations": 500}, 0.001),
}
SPACING, SUPPORT = 2.0 * RADIUS, 4.0 * RADIUS


def row_means(y: np.ndarray, values: np.ndarray, mask: np.ndarray,
              spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """The mean height and mean value of the particles selected by ``mask`` in each particle
    row (bins of one ``spacing`` in y), bottom to top."""
    rows = np.floor(y / spacing).astype(int)
    chosen = [mask & (rows == r) for r in np.unique(rows[mask])]
    return (np.array([y[sel].mean() for sel in chosen]),
            np.array([values[sel].mean() for sel in chosen]))


def wall_rows(solver: dict, wall_pressure: str):
    """Settled tank with the given ``[boundary_handling] pressure``: the mean of
    p / rho0 g (H - y) and the mean distance from the wall face (in spacings) of the left,
    right and floor rows (below the top four layers), and the settled arrays.

    Hydrostatics asks p(y) = rho0 g (H - y) in the rows next to the walls too, at one particle
    radius (half a spacing) from the wall face. Akinci et al. 2012's wall term alone leaves
    these rows at 1.74-1.83 times the hydrostatic pressure, 0.26-0.29 spacings from the wall;
    with the wall pressure of Adami, Hu & Adams 2012 they carry 1.02-1.03 times it at
    0.48-0.52 spacings (DFSPH, IISPH, WCSPH)."""
    scene = tank_scene(solver, support_factor=4.0)
    scene.settings["boundary_handling"]["pressure"] = wall_pressure
    position, pressure, density, rest, _ = settle(scene)
    x, y = position[:, 0].astype(np.float64), position[:, 1].astype(np.float64)
    surface = y.max() + RADIUS
    exact = RHO0 * GRAVITY * (surface - y)
    below = y < surface - 4.0 * SPACING
    rows = {"left": (x < SPACING) & below, "right": (x > WIDTH - SPACING) & below,
            "floor": y < SPACING}
    ratio = {k: float(np.mean(pressure[r] / exact[r])) for k, r in rows.items()}
    gap = {"left": float(np.mean(x[rows["left"]])),
           "right": float(np.mean(WIDTH - x[rows["right"]])),
           "floor": float(np.mean(y[rows["floor"]]))}
    return ratio, {k: v / SPACING for k, v in gap.items()}, (position, pressure, density, rest)


def tank_figures(name: str, settle_time: float = 1.5, average_time: float = 0.5) -> dict:
    solver, density_tolerance = SOLVERS[name]
    position, pressure, density, rest, sim = settle(tank_scene(solver, support_factor=4.0),
                                                    settle_time, average_time)
    per_particle, bands = interior_pressure_error(position, pressure, SPACING, SUPPORT)
    return {"density_error": float(np.mean(np.abs(density / rest - 1.0))),
            "density_tolerance": density_tolerance, "bands": bands,
            "mean_error": float(per_particle.mean()), "position": position,
            "pressure": pressure, "steps": sim.step_count}


def _plot(runs: dict):
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(6.4, 4.2), dpi=100)
    ax = fig.add_subplot()
    for name, run in runs.items():
        x, y = run["position"][:, 0], run["position"][:, 1]
        ys, ps = row_means(y, run["pressure"], (x > SUPPORT) & (x < WIDTH - SUPPORT), SPACING)
        ax.plot(ps, ys, ".", label=name)
    surface = max(run["position"][:, 1].max() for run in runs.values()) + RADIUS
    grid = np.linspace(0.0, surface, 50)
    ax.plot(RHO0 * GRAVITY * (surface - grid), grid, "k--", label="rho0 g (H - y)")
    ax.set_xlabel("row-averaged pressure (Pa)")
    ax.set_ylabel("y (m)")
    ax.legend()
    return fig


@case("hydrostatic", "Hydrostatic tank", "hydrostatics: p(y) = rho0 g (H - y)",
      expected_seconds=60.0, quick_seconds=15.0)
def run_case(quick: bool) -> CaseResult:
    runs, figures = {}, []
    for name in SOLVERS:
        start = time.perf_counter()
        run = runs[name] = tank_figures(name, 1.0 if quick else 1.5, 0.3 if quick else 0.5)
        figures += [
            Figure(f"{name}: mean density error", run["density_error"],
                   run["density_tolerance"], "<="),
            Figure(f"{name}: largest band error of p", float(np.abs(run["bands"]).max()),
                   0.05, "<", note=f"{len(run['bands'])} bands of 5 cm"),
            Figure(f"{name}: mean per-particle error of p", run["mean_error"], 0.05, "abs<"),
            Figure(f"{name}: run time", time.perf_counter() - start, unit="s",
                   note=f"{run['steps']} steps"),
        ]
    for name, (solver, _) in ({} if quick else SOLVERS).items():
        start = time.perf_counter()
        ratio, gap, _ = wall_rows(solver, "adami2012")
        for side in ratio:
            figures += [
                Figure(f"{name}, adami2012: {side} wall row p / hydrostatic - 1",
                       ratio[side] - 1.0, 0.05, "abs<"),
                Figure(f"{name}, adami2012: {side} wall row distance - 0.5", gap[side] - 0.5,
                       0.05, "abs<", "spacings")]
        figures.append(Figure(f"{name}, adami2012: run time", time.perf_counter() - start,
                              unit="s"))
    return CaseResult(figures, setup=f"tank 0.3 m wide, water 0.5 m deep, r = {RADIUS} m, "
                      "walls of 3 lattice layers, XSPH 0.05, settled 1.5 s, averaged 0.5 s; "
                      "again with the adami2012 wall pressure",
                      plots=[("Pressure against height", _plot(runs))])
