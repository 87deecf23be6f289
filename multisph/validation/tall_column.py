"""Tall water column: the default ``[time]`` control against a run with max_dt = 0.5 ms.

The scene has the geometry of Martin & Moyce's 2D dam break (1952, Phil. Trans. R. Soc. A
244, 312-324), a column of water a wide and 2a high released in a tank 5.6 a long, here with
a = 0.146 m: DFSPH (Bender & Koschier 2017) with XSPH smoothing, on Akinci et al. 2012 walls.
The surge front is Z = x_front / a against T = t sqrt(2 g / a).

A column of water at rest gives the CFL condition no speed to act on, so without a start-up
rule its first steps are max_dt = 5 ms long; the density solve then leaves the rows over the
floor compressed, and removing that compression kicks the column (with [time] startup_speed
= 0: 160 rows blow up at step 18, and with 80 rows the front runs 11-17 % ahead). The case
checks that the default time-step control (the CFL condition of Koschier et al. 2019 eq. 17
with the start-up speed 2 sqrt(g H) of
:meth:`multisph.simulation.Simulation.choose_time_step`) runs the column at 40, 80 and 160
particles across without an unconverged solve or a blow-up, and that its front over
1.1 <= T <= 2.7 stays within 2 % of the front of the same scene at max_dt = 0.5 ms (plain CFL
condition, no start-up speed), a step at which the front is converged (40, 80 and 160 across
agree to about 1 %).
"""

from __future__ import annotations

import time as _time

import numpy as np

from multisph.scene import Scene
from multisph.simulation import BlowUpError, Simulation
from multisph.validation.case import CaseResult, Figure, case

WIDTH = 0.146  # column width a, m
GRAVITY = 9.81
REFERENCE_DT = 0.0005  # s, max_dt of the reference runs
T_POINTS = np.round(np.arange(1.1, 2.7 + 1e-9, 0.1), 6)  # where the fronts are compared
RESOLUTIONS = (40, 80, 160)  # particles across the column
QUICK_RESOLUTIONS = (40,)
DEVIATION_LIMIT = 2.0  # percent


def column_scene(across: int, max_dt: float | None = None,
                 startup_speed: float | None = None, **time_keys) -> Scene:
    """The column of width a and height 2a, ``across`` particles across; ``[time]`` at its
    defaults except the keys given."""
    radius = WIDTH / across / 2.0
    time_table = dict(time_keys)
    if max_dt is not None:
        time_table["max_dt"] = max_dt
    if startup_speed is not None:
        time_table["startup_speed"] = startup_speed
    return Scene.from_dict({
        "name": f"tall_column_{across}",
        "simulation": {"dimension": 2, "particle_radius": radius},
        "time": time_table,
        "pressure": {"solver": "dfsph"},
        "viscosity": {"method": "xsph", "xsph_factor": 0.01},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0],
                          "max": [WIDTH, 2.0 * WIDTH]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0],
                        "max": [5.6 * WIDTH, 3.0 * WIDTH], "layers": 2}],
    })


def surge_front(sim: Simulation) -> float:
    """The front x: the largest x of the particles within four diameters of the floor, plus a
    radius (the fluid's edge)."""
    x, y = sim.state.position[:, 0], sim.state.position[:, 1]
    near_floor = y < 4.0 * sim.particle_diameter
    return float(x[near_floor].max() + sim.particle_radius)


def run_column(scene: Scene, T_points=T_POINTS) -> dict:
    """Step the scene to the last of ``T_points``; the front Z at each (NaN after a blow-up),
    the unconverged density solves, the steps and the wall time."""
    sim = Simulation(scene)
    time_scale = np.sqrt(2.0 * GRAVITY / WIDTH)
    front = np.full(len(T_points), np.nan)
    result = {"unconverged": 0, "blowup": 0, "steps": 0, "error": ""}
    start = _time.perf_counter()
    try:
        for k, T in enumerate(T_points):
            while sim.time < T / time_scale - 1e-12:
                info = sim.step()
                result["steps"] += 1
                result["unconverged"] += not info.get("converged", True)
            front[k] = surge_front(sim) / WIDTH
    except BlowUpError as exc:
        result["blowup"] = 1
        result["error"] = str(exc)
    result["wall"] = _time.perf_counter() - start
    result["Z"] = front
    return result


def front_deviation(front: np.ndarray, reference: np.ndarray) -> float:
    """max |Z / Z_ref - 1| in percent (inf where a run did not reach a point)."""
    ratio = np.abs(front / reference - 1.0)
    return float(100.0 * np.max(np.where(np.isfinite(ratio), ratio, np.inf)))


def _plot(runs: dict, references: dict):
    from matplotlib.figure import Figure as PlotFigure

    fig = PlotFigure(figsize=(6.4, 4.4))
    ax = fig.add_subplot()
    for across, run in runs.items():
        ax.plot(T_POINTS, run["Z"], "-o", ms=3, label=f"{across} across, default [time]")
    for across, run in references.items():
        ax.plot(T_POINTS, run["Z"], "k" + {40: ":", 80: "--"}.get(across, "-."), lw=1,
                label=f"{across} across, max_dt = {1e3 * REFERENCE_DT:g} ms")
    ax.set_xlabel("T = t sqrt(2 g / a)")
    ax.set_ylabel("Z = x_front / a")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


@case("tall_column", "Tall water column: default time step control",
      reference="Martin & Moyce 1952 geometry; CFL condition Koschier et al. 2019 eq. 17 "
                "with the start-up speed 2 sqrt(g H) (Ritter 1892)",
      expected_seconds=450.0, quick_seconds=5.0)
def run(quick: bool) -> CaseResult:
    resolutions = QUICK_RESOLUTIONS if quick else RESOLUTIONS
    # the plain CFL condition at max_dt = 0.5 ms, without the start-up speed
    references = {n: run_column(column_scene(n, max_dt=REFERENCE_DT, startup_speed=0.0))
                  for n in resolutions}
    runs = {n: run_column(column_scene(n)) for n in resolutions}
    figures = []
    for n, result in runs.items():
        reference = references[n]
        deviation = front_deviation(result["Z"], reference["Z"])
        figures += [
            Figure(f"unconverged density solves, {n} across", result["unconverged"], 0, "<=",
                   note="solves stopped at max_iterations above max_density_error"),
            Figure(f"blow-up, {n} across", result["blowup"], 0, "<=", note=result["error"]),
            Figure(f"front deviation, {n} across", deviation, DEVIATION_LIMIT, "<", "%",
                   note=f"max |Z / Z_ref - 1| over {T_POINTS[0]:g} <= T <= {T_POINTS[-1]:g}, "
                        f"Z_ref: max_dt = {1e3 * REFERENCE_DT:g} ms, "
                        f"{reference['unconverged']} unconverged solves"),
            Figure(f"steps, {n} across", result["steps"],
                   note=f"reference: {reference['steps']} steps"),
            Figure(f"wall time, {n} across", result["wall"], unit="s"),
        ]
    setup = (f"DFSPH, XSPH 0.01, a = {WIDTH} m, {', '.join(map(str, resolutions))} particles "
             f"across, to T = {T_POINTS[-1]:g}; reference max_dt = {1e3 * REFERENCE_DT:g} ms")
    return CaseResult(figures, setup, [("surge front Z(T)", _plot(runs, references))])
