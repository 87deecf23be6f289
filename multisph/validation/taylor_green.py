"""Taylor-Green vortex, 2D, periodic unit square, Re = 100:
u = -U e^{bt} cos(2 pi x) sin(2 pi y), v = U e^{bt} sin(2 pi x) cos(2 pi y), b = -8 pi^2 / Re
(Taylor & Green 1937). The maximum speed and the mode amplitude decay as exp(-8 pi^2 t / Re).

Setup (as examples/taylor_green_2d.toml): DFSPH with both-signs sources (CG), Wendland C2 with a
support of 3 spacings, Fickian particle shifting (Lind et al. 2012) and a lattice jittered by
0.1 spacings. On a perfect lattice the flow's strain squeezes lattice rows at the stagnation
points; the summation density of those rows drifts (mean 1.24 rho0 by t = 0.2 with the cubic
spline) and the vortex decays 20 % too fast by t = 0.5.
"""

from __future__ import annotations

import time

import numpy as np

from multisph import Scene, Simulation
from multisph.validation.case import CaseResult, Figure, case

RE = 100.0
LIMIT = 0.10


def vortex_scene(radius: float, jitter: float = 0.1, **changes) -> Scene:
    settings = {
        "name": "taylor_green",
        "simulation": {"dimension": 2, "particle_radius": radius, "gravity": [0.0, 0.0],
                       "periodic": [True, True], "domain_min": [0.0, 0.0],
                       "domain_max": [1.0, 1.0], "kernel": "wendland_c2",
                       "support_factor": 6.0},
        "time": {"max_dt": 0.005, "cfl_factor": 0.5},
        "pressure": {"solver": "dfsph", "clamp_negative": False},
        "viscosity": {"method": "morris1997"},
        "shifting": {"method": "lind2012"},
        "materials": [{"name": "fluid", "density": 1.0, "viscosity": 1.0 / RE}],
        "fluid_blocks": [{"material": "fluid", "min": [0.0, 0.0], "max": [1.0, 1.0],
                          "velocity_field": "taylor_green", "amplitude": 1.0,
                          "jitter": jitter, "seed": 0}],
    }
    for section, values in changes.items():
        settings[section] = {**settings[section], **values}
    return Scene.from_dict(settings)


def mode_amplitude(sim) -> float:
    """Least-squares amplitude of the Taylor-Green mode in the particle velocities."""
    x, v = sim.state.position.astype(np.float64), sim.state.velocity.astype(np.float64)
    k = 2.0 * np.pi
    bx = -np.cos(k * x[:, 0]) * np.sin(k * x[:, 1])
    by = np.sin(k * x[:, 0]) * np.cos(k * x[:, 1])
    return float((v[:, 0] * bx + v[:, 1] * by).sum() / (bx * bx + by * by).sum())


def decay(radius: float, end: float = 0.5, **changes) -> dict:
    """Ratios of the maximum speed to the analytic decay every 0.05 s up to ``end``, the mode
    amplitude's ratio and the mean density at the end."""
    sim = Simulation(vortex_scene(radius, **changes))
    u0 = float(np.linalg.norm(sim.state.velocity, axis=1).max())
    times = np.arange(0.05, end + 1e-4, 0.05)
    ratios = []
    for t in times:
        sim.run_until(t)
        analytic = np.exp(-8.0 * np.pi**2 * t / RE)
        ratios.append(float(np.linalg.norm(sim.state.velocity, axis=1).max()) / u0 / analytic)
    return {"times": times, "ratios": np.array(ratios),
            "amplitude": mode_amplitude(sim) / np.exp(-8.0 * np.pi**2 * sim.time / RE),
            "mean_density": float(sim.fields.density.mean()), "steps": sim.step_count}


@case("taylor_green", "Taylor-Green vortex, Re = 100", "Taylor & Green 1937 (analytic decay)",
      expected_seconds=90.0, quick_seconds=5.0)
def run_case(quick: bool) -> CaseResult:
    radii = (1.0 / 128.0,) if quick else (1.0 / 128.0, 0.005)
    figures = []
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(6.4, 4.2), dpi=100)
    ax = fig.add_subplot()
    for radius in radii:
        start = time.perf_counter()
        run = decay(radius)
        label = f"{round(1.0 / (2 * radius))}^2 particles"
        figures += [
            Figure(f"{label}: max speed / analytic, worst of t <= 0.5 s",
                   float(run["ratios"][np.argmax(np.abs(run["ratios"] - 1.0))] - 1.0), LIMIT,
                   "abs<"),
            Figure(f"{label}: mode amplitude / analytic at 0.5 s", run["amplitude"] - 1.0,
                   LIMIT, "abs<"),
            Figure(f"{label}: mean density / rho0 - 1", run["mean_density"] - 1.0, 0.01,
                   "abs<"),
            Figure(f"{label}: run time", time.perf_counter() - start, unit="s",
                   note=f"{run['steps']} steps"),
        ]
        ax.plot(run["times"], run["ratios"], "o-", label=label)
    ax.axhspan(1 - LIMIT, 1 + LIMIT, color="0.9", label="limit")
    ax.axhline(1.0, color="k", ls="--")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("max speed / U exp(-8 pi^2 t / Re)")
    ax.legend()
    return CaseResult(figures, setup="unit square, periodic, DFSPH (CG), Wendland C2 with 3 "
                      "spacings support, Lind shifting, jitter 0.1", plots=[("Decay", fig)])
