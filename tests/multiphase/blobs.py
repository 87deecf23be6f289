"""Shared set-up of the buoyancy checks: a circular blob of one phase in another (2D)."""

from __future__ import annotations

import numpy as np

from multisph import Scene, Simulation

RADIUS = 0.01
WIDTH = 0.4
HEIGHT = 0.6
BLOB_RADIUS = 0.06
BLOB_CENTRE = (0.2, 0.3)
GRAVITY = 9.81
NU = 0.05  # m^2/s: Stokes regime (Re ~ 0.1)
AMBIENT = 1000.0


def blob_simulation(blob_density: float, formulation: str = "density_contrast") -> Simulation:
    """Ambient fluid in a closed box; particles within BLOB_RADIUS of the centre get the blob's
    rest density (mass rho0 V, the shared particle volume)."""
    scene = Scene.from_dict({
        "name": "blob",
        "simulation": {"dimension": 2, "particle_radius": RADIUS},
        "time": {"max_dt": 0.001},
        "pressure": {"solver": "dfsph", "max_density_error": 0.01, "clamp_negative": True},
        "viscosity": {"method": "morris1997", "boundary": "no_slip"},
        "multiphase": {"formulation": formulation},
        "materials": [{"name": "ambient", "density": AMBIENT, "viscosity": NU},
                      {"name": "blob", "density": blob_density, "viscosity": NU}],
        "fluid_blocks": [{"material": "ambient", "min": [0.0, 0.0], "max": [WIDTH, HEIGHT]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [WIDTH, HEIGHT], "layers": 3,
                        "volume": "lattice"}],
    })
    sim = Simulation(scene)
    s = sim.state
    inside = np.hypot(s.position[:, 0] - BLOB_CENTRE[0],
                      s.position[:, 1] - BLOB_CENTRE[1]) < BLOB_RADIUS
    s.material[inside] = 1
    s.rest_density[inside] = blob_density
    s.mass[inside] = blob_density * scene.particle_volume
    return sim


def faxen_terminal_speed(density_difference: float, ambient: float = AMBIENT) -> float:
    """Terminal speed of a cylinder of radius R falling between walls a distance W apart at low
    Reynolds number: buoyancy per length dRho g pi R^2 against Faxen's drag (1946)
    F = 4 pi mu U / (ln(W / 2R) - 0.9157 + 1.7244 (2R / W)^2). Positive: downwards for a heavy
    blob. A rigid cylinder: a fluid blob of equal viscosity meets somewhat less drag."""
    ratio = 2.0 * BLOB_RADIUS / WIDTH
    correction = np.log(1.0 / ratio) - 0.9157 + 1.7244 * ratio**2
    mu = ambient * NU
    return density_difference * GRAVITY * BLOB_RADIUS**2 * correction / (4.0 * mu)


def blob_velocity(sim: Simulation, t0: float, t1: float) -> float:
    """Mean vertical velocity of the blob's centre of mass between t0 and t1 (m/s)."""
    def centre():
        s = sim.state
        return float(s.position[s.material == 1, 1].mean())

    sim.run_until(t0)
    y0 = centre()
    sim.run_until(t1)
    return (centre() - y0) / (sim.time - t0)
