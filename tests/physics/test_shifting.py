"""Particle shifting (lind2012) next to a free surface and walls: the hydrostatic tank.

Shifting moves particles down their concentration gradient; at a free surface that gradient
points out of the fluid, so particles whose kernel sum is below ``free_surface_threshold`` are
not shifted. The tank must then settle as without shifting: layered pressure within 5 % of
rho g (H - y) and no particle lifted off the surface. (With the threshold at 0 every surface
particle is pushed outwards each step, and this tank blew up at t = 0.96 s, measured.)
"""

from __future__ import annotations

import numpy as np

from multisph.validation.hydrostatic import (
    DEPTH,
    RADIUS,
    interior_pressure_error,
    settle,
    tank_scene,
)


def test_shifting_leaves_a_tank_at_rest():
    scene = tank_scene({"solver": "dfsph", "max_density_error": 0.01}, support_factor=4.0)
    scene.settings["shifting"] = {"method": "lind2012", "coefficient": 2.0, "max_shift": 0.1,
                                  "free_surface_threshold": 0.95, "velocity_correction": True}
    position, pressure, density, rest, sim = settle(scene)
    _, bands = interior_pressure_error(position, pressure, 2.0 * RADIUS, 4.0 * RADIUS)
    assert np.all(np.abs(bands) < 0.05), bands  # measured: 2.5 % (3.0 % without shifting)
    assert position[:, 1].max() < DEPTH  # the top row stays at 0.485 m (0.483 m without)
    # at rest: rms speed below 1 % of sqrt(g H), as the two-layer tanks are asked (measured
    # 0.37 cm/s, 0.89 without shifting; the single fastest particle is chaotic: 1.9 cm/s in
    # one run, 12.9 in a fresh clone)
    rms = float(np.sqrt(np.mean(np.sum(sim.state.velocity**2, axis=1))))
    assert rms < 0.01 * np.sqrt(9.81 * DEPTH), rms
    # the shift moves particles after the density solve: the mean density error is 0.20 %
    # against 0.010 % without shifting (recorded; the next solve removes it again)
    assert np.mean(np.abs(density / rest - 1.0)) < 0.005
