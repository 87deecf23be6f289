"""Poiseuille flow between plates (2D, periodic along x), Morris, Fox & Zhu 1997, section 4.

u(y, t) = F / (2 nu) y (L - y) - sum_n 4 F L^2 / (nu pi^3 (2n+1)^3) sin(pi y (2n+1) / L)
          exp(-(2n+1)^2 pi^2 nu t / L^2)

The paper's case: nu = 1e-6 m^2/s, L = 1e-3 m, F = 2e-4 m/s^2 (u_max = 2.5e-5 m/s).
"""

from __future__ import annotations

import time

import numpy as np

from multisph import Scene, Simulation
from multisph.validation.case import CaseResult, Figure, case

NU = 1.0e-6
L = 1.0e-3
F = 2.0e-4
TIMES = (0.1, 0.4, 1.0)
LIMIT = 0.05


def poiseuille(y, t, terms=200, nu=NU, width=L, force=F):
    """The start-up series of Morris et al. 1997, eq. (23), for viscosity ``nu``, plates
    ``width`` apart and body force ``force`` (t = inf: the steady profile)."""
    u = force / (2.0 * nu) * y * (width - y)
    if np.isinf(t):
        return u
    for n in range(terms):
        k = 2 * n + 1
        u -= (4.0 * force * width**2 / (nu * np.pi**3 * k**3) * np.sin(np.pi * y * k / width)
              * np.exp(-(k**2) * np.pi**2 * nu * t / width**2))
    return u


def channel_scene(solver="dfsph", viscosity="morris1997", layers=3, clamp=True,
                  rows: int = 20, nu=NU, width=L, force=F, max_dt=1.0e-3,
                  precision="float64", viscosity_keys=None) -> Scene:
    """``rows`` particle rows across the channel; no-slip walls of ``layers`` lattice layers;
    ``viscosity_keys``: further keys of the ``[viscosity]`` section."""
    spacing = width / rows
    length = 10 * spacing
    margin = (layers + 1) * spacing
    return Scene.from_dict({
        "name": "poiseuille",
        "simulation": {"dimension": 2, "particle_radius": spacing / 2.0,
                       "gravity": [force, 0.0], "precision": precision,
                       "periodic": [True, False], "domain_min": [0.0, -margin],
                       "domain_max": [length, width + margin], "end_time": 1.0},
        "time": {"max_dt": max_dt},
        "pressure": {"solver": solver, "clamp_negative": clamp},
        "viscosity": {"method": viscosity, "boundary": "no_slip", **(viscosity_keys or {})},
        "materials": [{"name": "water", "density": 1000.0, "viscosity": nu}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [length, width]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [length, width],
                        "layers": layers, "volume": "lattice"}],
    })


def relative_l2(sim, t=None, **series):
    """Relative L2 error of the particles' x velocity against the series at ``t`` (default
    sim.time); ``series``: ``nu``, ``width``, ``force`` of :func:`poiseuille`."""
    y = sim.state.position[:, 1].astype(np.float64)
    u = sim.state.velocity[:, 0].astype(np.float64)
    exact = poiseuille(y, sim.time if t is None else t, **series)
    return float(np.sqrt(np.sum((u - exact) ** 2) / np.sum(exact**2)))


def channel_errors(times=TIMES, **scene) -> tuple[dict, Simulation]:
    sim = Simulation(channel_scene(**scene))
    errors = {}
    for t in times:
        sim.run_until(t)
        errors[t] = relative_l2(sim)
    return errors, sim


@case("poiseuille", "Poiseuille flow between plates", "Morris, Fox & Zhu 1997, eq. 23",
      expected_seconds=30.0, quick_seconds=5.0)
def run_case(quick: bool) -> CaseResult:
    figures, plots = [], []
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(6.4, 4.2), dpi=100)
    ax = fig.add_subplot()
    variants = {"DFSPH Jacobi (clamped)": {"clamp": True},
                "DFSPH CG (both signs)": {"clamp": False}}
    if quick:
        variants = dict(list(variants.items())[:1])
    for label, options in variants.items():
        start = time.perf_counter()
        errors, sim = channel_errors(**options)
        for t, e in errors.items():
            figures.append(Figure(f"{label}: relative L2 error at t = {t} s", e, LIMIT, "<"))
        figures.append(Figure(f"{label}: run time", time.perf_counter() - start, unit="s"))
        y = sim.state.position[:, 1]
        ax.plot(sim.state.velocity[:, 0] * 1e6, y * 1e3, ".", ms=3, label=f"{label}, t = 1 s")
    grid = np.linspace(0.0, L, 100)
    for t in TIMES:
        ax.plot(poiseuille(grid, t) * 1e6, grid * 1e3, "k--", lw=0.8)
    ax.set_xlabel("u (um/s)")
    ax.set_ylabel("y (mm)")
    ax.set_title("dashed: Morris et al. series at t = 0.1, 0.4, 1 s")
    ax.legend()
    plots.append(("Velocity profile", fig))
    return CaseResult(figures, setup="20 rows across L = 1 mm, 10 columns periodic, Morris "
                      "viscosity, no-slip walls, max dt 1 ms, to t = 1 s", plots=plots)
