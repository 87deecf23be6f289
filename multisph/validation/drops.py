"""Drops of one fluid in another in a periodic box, and the Laplace pressure of a 2D drop with
interfacial tension (morris2000): at rest the pressure inside exceeds the pressure outside by
sigma / R (Laplace's law in 2D, one principal curvature).

Fluid blocks are boxes, so a drop is painted in after the simulation is built: the particles
inside the shape get material a, with its rest density, mass rho0 V and viscosity.
"""

from __future__ import annotations

import math
import time

import numpy as np

from multisph import Scene, Simulation
from multisph.validation.case import CaseResult, Figure, case

RADIUS = 0.005  # particle radius: spacing 0.01, support 0.02
BOX = 0.6  # side of the periodic box of the drop scenes
CENTRE = np.array([0.5 * BOX, 0.5 * BOX])


def drop_scene(sigma: float, *, rho_a: float = 1000.0, rho_b: float = 1000.0, nu: float = 0.02,
               sound_speed: float = 10.0, method: str = "morris2000") -> Scene:
    """A periodic box without walls or gravity full of fluid b, WCSPH with negative pressures
    allowed, Morris viscosity, and interfacial tension ``sigma`` between a and b."""
    return Scene.from_dict({
        "name": "drop",
        "simulation": {"dimension": 2, "particle_radius": RADIUS, "gravity": [0.0, 0.0],
                       "periodic": [True, True], "domain_min": [0.0, 0.0],
                       "domain_max": [BOX, BOX], "max_speed": 10.0},
        "time": {"max_dt": 0.001},
        "pressure": {"solver": "wcsph", "sound_speed": sound_speed, "clamp_negative": False},
        "viscosity": {"method": "morris1997"},
        "interfacial_tension": {"method": method},
        "materials": [{"name": "a", "density": rho_a, "viscosity": nu},
                      {"name": "b", "density": rho_b, "viscosity": nu}],
        "interfaces": [{"materials": ["a", "b"], "tension": sigma}],
        "fluid_blocks": [{"material": "b", "min": [0.0, 0.0], "max": [BOX, BOX]}],
    })


def relabel(sim: Simulation, inside: np.ndarray, material: int = 0) -> None:
    """Give the particles where ``inside`` holds ``material``: its id, rest density, mass
    (rho0 V with the scene's particle volume) and kinematic viscosity."""
    m = sim.scene.settings["materials"][material]
    s = sim.state
    s.material[inside] = material
    s.rest_density[inside] = m["density"]
    s.density[inside] = m["density"]
    s.mass[inside] = m["density"] * sim.scene.particle_volume
    s.kinematic_viscosity[inside] = m["viscosity"]
    sim.state_changed()


def distance_from(sim: Simulation, centre=CENTRE) -> np.ndarray:
    """|x - centre| with the minimum image on periodic axes."""
    d = sim.state.position - centre
    period = np.asarray(sim.period[:sim.dim], dtype=float)
    d -= np.where(period > 0, period * np.round(d / np.where(period > 0, period, 1.0)), 0.0)
    return np.linalg.norm(d, axis=1)


def circle_drop(sigma: float, radius: float, **kwargs) -> Simulation:
    sim = Simulation(drop_scene(sigma, **kwargs))
    relabel(sim, distance_from(sim) < radius)
    return sim


def square_drop(sigma: float, side: float, **kwargs) -> Simulation:
    sim = Simulation(drop_scene(sigma, **kwargs))
    relabel(sim, np.all(np.abs(sim.state.position - CENTRE) < 0.5 * side, axis=1))
    return sim


def outline_spread(position: np.ndarray, sectors: int = 24) -> tuple[float, float]:
    """Shape of a blob of particles: the outermost particle's distance from the centroid in each
    of ``sectors`` equal angular sectors; returns (std / mean, mean) of those radii.

    A square of side s gives 0.13 (radii from s/2 to s/sqrt(2)); lattice points inside a circle
    give 0.01 to 0.02 at 10 particles per radius.
    """
    d = position - position.mean(axis=0)
    r = np.linalg.norm(d, axis=1)
    sector = ((np.arctan2(d[:, 1], d[:, 0]) + np.pi) / (2.0 * np.pi) * sectors).astype(int)
    sector %= sectors
    outer = np.array([r[sector == k].max() for k in range(sectors)])
    return float(outer.std() / outer.mean()), float(outer.mean())


def phase_masses(sim: Simulation) -> dict[int, tuple[int, float]]:
    """Particle count and total mass of every material."""
    s = sim.state
    return {int(m): (int(np.sum(s.material == m)), float(np.sum(s.mass[s.material == m])))
            for m in np.unique(s.material)}


SETTLE = 0.3  # s before averaging
AVERAGE = 0.3  # s of averaging


def laplace_run(radius: float, sigma: float, rho_a: float = 1000.0, settle: float = SETTLE,
                average: float = AVERAGE) -> dict:
    """Mean pressure inside (r < R - support) minus outside (r > R + 2 support), averaged over
    time, the area-equivalent drop radius, and the checks' side figures. The drop starts at rest
    with zero pressure; tension compresses it and the acoustic ringing decays with the
    viscosity before the average."""
    sim = circle_drop(sigma, radius, rho_a=rho_a)
    before = phase_masses(sim)
    support = sim.support_radius
    sim.run_until(settle)
    jumps = []
    while sim.time < settle + average:
        sim.step()
        r = distance_from(sim)
        p = sim.state.pressure
        jumps.append(p[r < radius - support].mean() - p[r > radius + 2.0 * support].mean())
    count = before[0][0]
    return {
        "jump": float(np.mean(jumps)),
        "radius": math.sqrt(count * sim.scene.particle_volume / math.pi),
        "max_speed": float(np.max(np.linalg.norm(sim.state.velocity, axis=1))),
        "masses": (before, phase_masses(sim)),
        "removed": sim.removed_count,
        "steps": sim.step_count,
    }


@case("laplace", "Laplace pressure of a 2D drop (morris2000)",
      "Laplace's law: dp = sigma / R in 2D", expected_seconds=600.0, quick_seconds=10.0)
def run_case(quick: bool) -> CaseResult:
    setups = [(0.1, 1.0, 1000.0)] if quick else [(0.1, 1.0, 1000.0), (0.1, 2.0, 1000.0),
                                                 (0.2, 1.0, 2000.0)]
    figures, points = [], []
    for radius, sigma, rho_a in setups:
        start = time.perf_counter()
        run = laplace_run(radius, sigma, rho_a)
        expected = sigma / run["radius"]
        label = f"R = {radius} m, sigma = {sigma} N/m, drop {rho_a:g} in 1000"
        points.append((sigma / run["radius"], run["jump"]))
        figures += [
            Figure(f"{label}: jump / (sigma / R) - 1", run["jump"] / expected - 1.0, 0.10,
                   "abs<"),
            Figure(f"{label}: largest speed at the end", run["max_speed"], 0.02, "<", "m/s"),
            Figure(f"{label}: phase masses changed", float(run["masses"][0] != run["masses"][1]),
                   0.5, "<"),
            Figure(f"{label}: run time", time.perf_counter() - start, unit="s",
                   note=f"{run['steps']} steps"),
        ]
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(6.4, 4.2), dpi=100)
    ax = fig.add_subplot()
    x = np.array([0.0, max(p[0] for p in points) * 1.2])
    ax.plot(x, x, "k--", label="sigma / R")
    ax.fill_between(x, 0.9 * x, 1.1 * x, color="0.9", label="10 %")
    ax.plot(*zip(*points, strict=True), "o", label="multisph")
    ax.set_xlabel("sigma / R (Pa)")
    ax.set_ylabel("measured pressure jump (Pa)")
    ax.legend()
    return CaseResult(figures, setup=f"periodic box {BOX} m, r = {RADIUS} m, WCSPH c = 10 m/s "
                      "with negative pressures, Morris viscosity 0.02 m^2/s, settled 0.3 s, "
                      "averaged 0.3 s", plots=[("Jump against sigma / R", fig)])
