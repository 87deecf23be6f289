"""Two-layer tank at rest (2D): a heavy layer under a light one, density ratios 1:2 to 1:1000.

The settled tank must show the layered hydrostatic profile p = rho_l g (H - y) above the
interface and rho_l g (H - y_I) + rho_h g (y_I - y) below it (bands within 5 %), a pressure
that is continuous across the interface, a flat interface, interface particles at their rest
density (1 %) and spurious speeds below 1 % of sqrt(g H) (Solenthaler & Pajarola 2008,
section 3, for the density-contrast formulation).

Continuity is measured on the layers: each phase's hydrostatic line is fitted to the
row-averaged pressures more than one support radius from the interface (and from the free
surface and the walls), both lines are extrapolated to the interface height, and their jump
must be within 5 % of p_I + rho_h g h. On a lattice the first particle row on each side of
the interface carries the kink of the pair pressure (see ``interface_row_offset`` in
docs/methods.md), so those rows are left out of the fit. Flatness leaves out the columns
within one support radius of a wall; the wall climb is reported.
"""

from __future__ import annotations

import time

import numpy as np

from multisph import Scene, Simulation
from multisph.validation.case import CaseResult, Figure, case
from multisph.validation.hydrostatic import row_means

RADIUS = 0.01
SPACING = 2.0 * RADIUS
WIDTH = 0.3
LAYER = 0.24  # height of each layer (12 spacings: adjacent lattices); interface at y = LAYER
GRAVITY = 9.81
HEAVY = 1000.0

SOLVERS = {
    # 0.001 %: the mean-error criterion otherwise stops while light particles at the interface
    # still jitter (0.1-0.3 m/s at 1:1000 with 0.01 %, measured)
    "dfsph": {"solver": "dfsph", "max_density_error": 0.001},
    # the same tolerance; IISPH needs 90-150 iterations per step there
    "iisph": {"solver": "iisph", "max_density_error": 0.001, "max_iterations": 500},
    # one Tait B for all phases (c = 40 m/s in the heavy one): the light phase is as stiff in
    # pressure and its sound speed sets the time step. One sound speed for all phases
    # (sound_speed = 40) blew up at 1:1000.
    "wcsph": {"solver": "wcsph", "stiffness": HEAVY * 40.0**2 / 7.0},
    # one speed of sound for all phases: a 3x (1:10) larger time step than one B
    "wcsph_sound_speed": {"solver": "wcsph", "sound_speed": 40.0},
}
# the same solvers with Hu & Adams' (2006) density-weighted pair pressure
INTERFACE_PRESSURE = {f"{name}_hu_adams": "hu_adams2006" for name in ("dfsph", "iisph", "wcsph")}
SOLVERS["dfsph_hu_adams"] = SOLVERS["dfsph"]
SOLVERS["iisph_hu_adams"] = SOLVERS["iisph"]
SOLVERS["wcsph_hu_adams"] = SOLVERS["wcsph_sound_speed"]
# DFSPH with the wall pressure of Adami, Hu & Adams 2012 ([boundary_handling] pressure)
WALL_PRESSURE = {"dfsph_adami": "adami2012"}
SOLVERS["dfsph_adami"] = SOLVERS["dfsph"]
# both: Hu & Adams' pair pressure and Adami et al.'s wall pressure (one per phase)
INTERFACE_PRESSURE["dfsph_hu_adams_adami"] = "hu_adams2006"
WALL_PRESSURE["dfsph_hu_adams_adami"] = "adami2012"
SOLVERS["dfsph_hu_adams_adami"] = SOLVERS["dfsph"]


def two_layer_scene(ratio: float, solver: str, formulation: str = "density_contrast",
                    viscosity: float = 0.0) -> Scene:
    """``viscosity`` > 0: Morris viscosity with that kinematic viscosity (m^2/s) in both
    phases instead of XSPH smoothing."""
    return Scene.from_dict({
        "name": f"two_layer_{solver}_{ratio:g}",
        "simulation": {"dimension": 2, "particle_radius": RADIUS},
        "time": {"max_dt": 0.001},  # 2 ms leaves DFSPH jittering at ~1.5 cm/s
        "pressure": SOLVERS[solver],
        "viscosity": ({"method": "morris1997"} if viscosity > 0.0
                      else {"method": "xsph", "xsph_factor": 0.05}),
        "multiphase": {"formulation": formulation,
                       "interface_pressure": INTERFACE_PRESSURE.get(solver, "solenthaler2008")},
        "boundary_handling": {"pressure": WALL_PRESSURE.get(solver, "akinci2012")},
        "materials": [{"name": "heavy", "density": HEAVY, "viscosity": viscosity},
                      {"name": "light", "density": HEAVY / ratio, "viscosity": viscosity}],
        "fluid_blocks": [
            {"material": "heavy", "min": [0.0, 0.0], "max": [WIDTH, LAYER]},
            {"material": "light", "min": [0.0, LAYER], "max": [WIDTH, 2 * LAYER]},
        ],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [WIDTH, 1.0], "layers": 3,
                        "volume": "lattice"}],
    })


def settle(scene: Scene, settle_time: float = 3.0, average_time: float = 0.3):
    """Run to rest, then average each particle's pressure and density over ``average_time``.

    Returns a dict of arrays indexed by particle id, and the simulation.
    """
    sim = Simulation(scene)
    sim.run_until(settle_time)
    pressure = np.zeros(sim.state.count)
    density = np.zeros(sim.state.count)
    samples = 0
    max_speed = 0.0
    while sim.time < settle_time + average_time:
        info = sim.step()
        pressure[sim.state.particle_id] += sim.state.pressure
        density[sim.state.particle_id] += sim.state.density
        max_speed = max(max_speed, info["max_speed"])
        samples += 1
    order = np.argsort(sim.state.particle_id)
    s = sim.state
    return {
        "position": s.position[order].astype(np.float64),
        "pressure": pressure / samples,
        "density": density / samples,
        "rest_density": s.rest_density[order].astype(np.float64),
        "material": s.material[order],
        "max_speed": max_speed,
    }, sim


def layered_pressure(y, interface, surface, heavy, light):
    """p(y) = rho_l g (H - y) above the interface y_I, rho_l g (H - y_I) + rho_h g (y_I - y)
    below it."""
    above = light * GRAVITY * (surface - y)
    below = light * GRAVITY * (surface - interface) + heavy * GRAVITY * (interface - y)
    return np.where(y >= interface, above, below)


def interface_height(result, support: float = 0.0):
    """Mean of the top heavy particle's and the bottom light particle's height per column.

    Columns whose centre lies within ``support`` of a side wall are left out."""
    x, y, m = result["position"][:, 0], result["position"][:, 1], result["material"]
    columns = np.floor(x / SPACING).astype(int)
    tops, bottoms = [], []
    for c in np.unique(columns):
        centre = (c + 0.5) * SPACING
        if centre < support or centre > WIDTH - support:
            continue
        heavy = (columns == c) & (m == 0)
        light = (columns == c) & (m == 1)
        if heavy.any() and light.any():
            tops.append(y[heavy].max())
            bottoms.append(y[light].min())
    return 0.5 * (np.array(tops) + np.array(bottoms)), np.array(tops), np.array(bottoms)


def wall_climb(result, support: float) -> float:
    """How far the interface at the wall columns stands above the interior's mean, in
    spacings (the wall columns are those :func:`interface_height` leaves out)."""
    interior = interface_height(result, support)[0].mean()
    every = interface_height(result)[0]
    columns = np.arange(len(every))
    centre = (columns + 0.5) * SPACING
    at_wall = (centre < support) | (centre > WIDTH - support)
    return float((every[at_wall].mean() - interior) / SPACING) if at_wall.any() else 0.0


def _surface_and_interface(result, support):
    y = result["position"][:, 1]
    return y.max() + RADIUS, interface_height(result, support)[0].mean()


def profile_errors(result, support, band=0.05):
    """The settled pressure against the layered hydrostatic profile.

    Bands of height ``band`` more than a support radius from the walls, the interface and the
    free surface (3 spacings, as for one phase) are averaged and compared with the exact band
    average. Returns the relative band errors.
    """
    y = result["position"][:, 1]
    p, m = result["pressure"], result["material"]
    heavy_rho, light_rho = result["rest_density"][m == 0][0], result["rest_density"][m == 1][0]
    surface, interface = _surface_and_interface(result, support)
    exact = layered_pressure(y, interface, surface, heavy_rho, light_rho)
    inside = _fit_region(result, support, surface, interface)
    errors = []
    for phase, lo, hi in ((0, support, interface - support),
                          (1, interface + support, surface - 3.0 * SPACING)):
        count = max(1, int(round((hi - lo) / band)))
        edges = np.linspace(lo, hi, count + 1)
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            layer = inside & (m == phase) & (y >= a) & (y < b)
            if layer.sum() > 10:
                errors.append(p[layer].mean() / exact[layer].mean() - 1.0)
    return np.array(errors)


def _fit_region(result, support, surface, interface):
    x, y = result["position"][:, 0], result["position"][:, 1]
    return ((x > support) & (x < WIDTH - support) & (y > support)
            & (y < surface - 3.0 * SPACING) & (np.abs(y - interface) > support))


def layer_fits(result, support):
    """Each phase's hydrostatic line p = a + b y, fitted by least squares to the row-averaged
    pressures of its rows in the fit region (more than a support radius from the walls, the
    floor and the interface, 3 spacings below the free surface). Returns {phase: (a, b)}, the
    interface height and the surface height."""
    y, p, m = result["position"][:, 1], result["pressure"], result["material"]
    surface, interface = _surface_and_interface(result, support)
    inside = _fit_region(result, support, surface, interface)
    fits = {}
    for phase in (0, 1):
        ys, ps = row_means(y, p, inside & (m == phase), SPACING)
        slope, intercept = np.polyfit(ys, ps, 1)
        fits[phase] = (float(intercept), float(slope))
    return fits, interface, surface


def interface_jump(result, support):
    """The jump p_heavy(y_I) - p_light(y_I) of the two layers' hydrostatic fits extrapolated
    to the interface, relative to p_I + rho_h g h: the interface pressure plus the heavy
    pressure change over one support radius h, the finest change the kernel resolves."""
    fits, interface, surface = layer_fits(result, support)
    m = result["material"]
    heavy_rho, light_rho = result["rest_density"][m == 0][0], result["rest_density"][m == 1][0]
    p_heavy = fits[0][0] + fits[0][1] * interface
    p_light = fits[1][0] + fits[1][1] * interface
    p_interface = light_rho * GRAVITY * (surface - interface)
    return float((p_heavy - p_light) / (p_interface + heavy_rho * GRAVITY * support))


# (solver variant, density ratios) of the full matrix; the first entry of each is the quick one
MATRIX = {
    "dfsph": (2, 10, 100, 1000),
    "iisph": (2, 10, 100, 1000),
    "wcsph_sound_speed": (2, 10, 100, 1000),
    "dfsph_hu_adams": (2, 10, 100, 1000),
    "wcsph_hu_adams": (2, 10, 100, 1000),
    "dfsph_adami": (2, 10, 100, 1000),
    "dfsph_hu_adams_adami": (2, 10, 100, 1000),
}
SPEED_LIMIT = 0.01 * float(np.sqrt(GRAVITY * 2 * LAYER))


def figures_of(result, support: float) -> dict:
    """Every figure of the two-layer checks for one settled tank."""
    m = result["material"]
    heights = interface_height(result, support)[0]
    y = result["position"][:, 1]
    near = np.abs(y - heights.mean()) < support
    density_error = np.abs(result["density"][near] / result["rest_density"][near] - 1.0)
    bands = profile_errors(result, support)
    return {
        "band_error": float(np.abs(bands).max()) if len(bands) else float("nan"),
        "bands": len(bands),
        "jump": interface_jump(result, support),
        "flat_std": float(heights.std() / SPACING),
        "flat_offset": float((heights.mean() - LAYER) / SPACING),
        "wall_climb": wall_climb(result, support),
        "density_error": float(density_error.max()),
        "max_speed": float(result["max_speed"]),
        "light_count": int(np.sum(m == 1)),
    }


def _figure_list(label: str, f: dict) -> list[Figure]:
    return [
        Figure(f"{label}: band error of the layered profile", f["band_error"], 0.05, "<"),
        Figure(f"{label}: pressure jump at the interface", f["jump"], 0.05, "abs<",
               note="of p_I + rho_h g h"),
        Figure(f"{label}: interface height std", f["flat_std"], 0.5, "<", "spacings",
               note=f"mean offset {f['flat_offset']:+.2f}; wall climb "
                    f"{f['wall_climb']:+.2f} spacings"),
        Figure(f"{label}: interface density error (max)", f["density_error"], 0.01, "<"),
        Figure(f"{label}: largest speed while averaging", f["max_speed"], SPEED_LIMIT, "<",
               "m/s"),
    ]


def _pressure_plot(title: str, results: dict):
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(6.4, 4.2), dpi=100)
    ax = fig.add_subplot()
    for ratio, (result, support) in results.items():
        _, interface, surface = layer_fits(result, support)
        m = result["material"]
        heavy, light = (result["rest_density"][m == k][0] for k in (0, 1))
        scale = layered_pressure(np.array([0.0]), interface, surface, heavy, light)[0]
        x, y = result["position"][:, 0], result["position"][:, 1]
        ys, ps = row_means(y, result["pressure"], (x > support) & (x < WIDTH - support),
                           SPACING)
        line = ax.plot(ps / scale, ys, ".", label=f"1:{ratio:g}")[0]
        grid = np.linspace(0.0, surface, 100)
        ax.plot(layered_pressure(grid, interface, surface, heavy, light) / scale, grid, "--",
                color=line.get_color(), lw=0.8)
    ax.set_xlabel("row-averaged pressure / exact floor pressure")
    ax.set_ylabel("y (m)")
    ax.set_title(title + " (dashed: layered hydrostatic profile)")
    ax.legend()
    return fig


def _run_matrix(matrix: dict, settle_time: float) -> CaseResult:
    figures, plots = [], []
    for solver, ratios in matrix.items():
        results = {}
        for ratio in ratios:
            start = time.perf_counter()
            result, sim = settle(two_layer_scene(float(ratio), solver), settle_time)
            results[ratio] = (result, sim.support_radius)
            label = f"{solver} 1:{ratio}"
            figures += _figure_list(label, figures_of(result, sim.support_radius))
            figures.append(Figure(f"{label}: run time", time.perf_counter() - start, unit="s",
                                  note=f"{sim.step_count} steps"))
        plots.append((f"Pressure profiles, {solver}", _pressure_plot(solver, results)))
    return CaseResult(figures, setup=f"tank 0.3 m wide, layers 0.24 m (12 rows each), r = "
                      f"{RADIUS} m, settled {settle_time} s then averaged 0.3 s; XSPH 0.05",
                      plots=plots)


# one validation case per solver variant, so that the report shows a line each; the run
# times are those measured on the 2-core reference machine
VARIANTS = {
    "two_layer": ("dfsph", "DFSPH", 240.0),
    "two_layer_iisph": ("iisph", "IISPH", 300.0),
    "two_layer_wcsph": ("wcsph_sound_speed", "WCSPH (one speed of sound)", 900.0),
    "two_layer_hu_adams": ("dfsph_hu_adams", "DFSPH, Hu & Adams pair pressure", 60.0),
    "two_layer_wcsph_hu_adams": ("wcsph_hu_adams", "WCSPH, Hu & Adams pair pressure", 90.0),
    "two_layer_adami": ("dfsph_adami", "DFSPH, adami2012 wall pressure", 60.0),
    "two_layer_hu_adams_adami": ("dfsph_hu_adams_adami",
                                 "DFSPH, Hu & Adams pair and adami2012 walls", 60.0),
}


def _register(name: str, solver: str, title: str, seconds: float) -> None:
    @case(name, f"Two-layer tank at rest, {title}, 1:2 to 1:1000",
          "hydrostatics of stacked fluids; Solenthaler & Pajarola 2008, section 3",
          expected_seconds=seconds, quick_seconds=20.0)
    def run_case(quick: bool) -> CaseResult:
        if quick:
            return _run_matrix({solver: (10,)}, 1.5)
        return _run_matrix({solver: MATRIX[solver]}, 3.0)


for _name, (_solver, _title, _seconds) in VARIANTS.items():
    _register(_name, _solver, _title, _seconds)
