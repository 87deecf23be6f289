"""Hydrostatic tank (2D): pressure profile rho0 g (H - y) and density error after settling.

Reference: hydrostatics, p(y) = rho0 g (H - y) below a free surface at H (shared/reference).
"""

from __future__ import annotations

import numpy as np
import pytest

from multisph.validation.hydrostatic import (
    RADIUS,
    SOLVERS,
    interior_pressure_error,
    settle,
    tank_scene,
)


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_hydrostatic_tank(name):
    solver, density_tolerance = SOLVERS[name]
    position, pressure, density, rest, _ = settle(tank_scene(solver, support_factor=4.0))
    spacing, support = 2.0 * RADIUS, 4.0 * RADIUS
    mean_density_error = np.mean(np.abs(density / rest - 1.0))
    assert mean_density_error <= density_tolerance, mean_density_error

    per_particle, bands = interior_pressure_error(position, pressure, spacing, support)
    assert len(bands) >= 5
    assert np.all(np.abs(bands) < 0.05), bands
    assert abs(per_particle.mean()) < 0.05, per_particle.mean()


def test_hydrostatic_check_detects_wrong_gravity():
    """The profile check fails for a tank settled under the wrong gravity (g = 8)."""
    scene = tank_scene({"solver": "dfsph", "max_density_error": 0.01}, support_factor=4.0)
    scene.settings["simulation"]["gravity"] = [0.0, -8.0]
    position, pressure, *_ = settle(scene, settle_time=1.0, average_time=0.3)
    _, bands = interior_pressure_error(position, pressure, 2.0 * RADIUS, 4.0 * RADIUS)
    assert np.any(np.abs(bands) > 0.05), bands
