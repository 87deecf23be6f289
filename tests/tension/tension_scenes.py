"""Shared set-up of the tension checks: drops of one fluid in another in a periodic box, and
blobs of fluid in empty space.

Fluid blocks are boxes, so a drop is painted in after the simulation is built: the particles
inside the shape get material a, with its rest density, mass rho0 V and viscosity.
"""

from __future__ import annotations

import numpy as np

from multisph import Scene, Simulation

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
