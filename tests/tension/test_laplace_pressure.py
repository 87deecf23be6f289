"""Laplace pressure of a 2D drop with interfacial tension (morris2000).

A circular drop of fluid a of radius R in fluid b, periodic box, no walls, no gravity. At rest
the pressure inside exceeds the pressure outside by sigma / R (Laplace's law in 2D, one
principal curvature). The drop starts at rest with zero pressure; tension compresses it, the
acoustic ringing decays with the viscosity, and the pressure is averaged over the second half
of the run.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from multisph import Scene, Simulation
from multisph.tension import INTERFACIAL_TENSION_MODELS, Morris2000, build_tension_models
from multisph.validation.drops import circle_drop, distance_from, laplace_run

laplace_run = cache(laplace_run)


def test_laplace_pressure_jump():
    """Within 10 % of sigma / R (R = 0.1 m; ``multisph validate laplace`` adds R = 0.2 m with
    a drop twice as dense)."""
    radius, sigma = 0.1, 1.0
    run = laplace_run(radius, sigma, 1000.0)
    expected = sigma / run["radius"]
    assert abs(run["jump"] / expected - 1.0) < 0.10, (run["jump"], expected)
    assert run["max_speed"] < 0.02, run["max_speed"]  # settled (spurious currents ~2 mm/s)
    # mass of each phase conserved exactly: no particle changes phase or leaves the box
    before, after = run["masses"]
    assert run["removed"] == 0
    assert before == after


def test_laplace_pressure_scales_with_sigma():
    """Control: twice the tension gives twice the jump (and zero tension, none at all)."""
    single, double = laplace_run(0.1, 1.0, 1000.0), laplace_run(0.1, 2.0, 1000.0)
    assert abs(double["jump"] / single["jump"] - 2.0) < 0.2, (single["jump"], double["jump"])
    assert abs(double["jump"] / (2.0 / double["radius"]) - 1.0) < 0.10
    # sigma = 0 switches the model off: no force, no motion, no jump
    sim = circle_drop(0.0, 0.1)
    assert sim.tension == []
    for _ in range(20):
        sim.step()
    r = distance_from(sim)
    p = sim.state.pressure
    assert abs(p[r < 0.08].mean() - p[r > 0.14].mean()) < 1e-9


def test_curvature_of_a_sphere_3d():
    """Static check in 3D: the curvature kappa = 2 / R of a spherical drop, weighted by |n|
    across the interface band, within 5 %, and the colour gradient integrates to 1 across it."""
    side, radius = 0.36, 0.1
    scene = Scene.from_dict({
        "simulation": {"dimension": 3, "particle_radius": 0.01, "gravity": [0.0, 0.0, 0.0],
                       "periodic": [True, True, True], "domain_min": [0.0, 0.0, 0.0],
                       "domain_max": [side, side, side]},
        "pressure": {"solver": "wcsph", "clamp_negative": False},
        "interfacial_tension": {"method": "morris2000"},
        "materials": [{"name": "a", "density": 1000.0}, {"name": "b", "density": 1000.0}],
        "interfaces": [{"materials": ["a", "b"], "tension": 1.0}],
        "fluid_blocks": [{"material": "b", "min": [0.0, 0.0, 0.0],
                          "max": [side, side, side]}],
    })
    sim = Simulation(scene)
    centre = np.full(3, 0.5 * side)
    sim.state.material[np.linalg.norm(sim.state.position - centre, axis=1) < radius] = 0
    sim.prepare()  # may reorder the particles
    sim.non_pressure_acceleration()
    model = sim.tension[0]
    d = sim.state.position - centre
    r = np.linalg.norm(d, axis=1)
    inward = -np.sum(model.normal * d, axis=1) / np.maximum(r, 1e-12)
    volume = sim.state.mass / sim.state.density
    area_radius = (np.sum(sim.state.material == 0) * sim.scene.particle_volume * 3.0
                   / (4.0 * np.pi)) ** (1.0 / 3.0)
    band = model.curvature != 0.0
    weight = (inward * volume)[band]
    kappa = np.sum(model.curvature[band] * weight) / np.sum(weight)
    assert abs(kappa * area_radius / 2.0 - 1.0) < 0.05, kappa * area_radius / 2.0
    assert abs(np.sum(inward * volume) / (4.0 * np.pi * area_radius**2) - 1.0) < 0.05
    # the tension pulls inwards: the radial acceleration is negative in the band
    radial = np.sum(sim.state.acceleration * d, axis=1) / np.maximum(r, 1e-12)
    assert np.sum(radial[band] * volume[band]) < 0.0


def test_registry_and_capillary_time_step():
    """Both plug-ins are registered by name; dt <= 0.25 sqrt(rho_min h^3 / (2 pi sigma_max))."""
    scene = circle_drop(2.0, 0.1, rho_a=500.0).scene
    assert INTERFACIAL_TENSION_MODELS["morris2000"] is Morris2000
    models = build_tension_models(scene.settings)
    assert [type(m) for m in models] == [Morris2000]

    class Fake:
        smoothing_length = 0.01

    expected = 0.25 * math.sqrt(500.0 * 0.01**3 / (2.0 * math.pi * 2.0))
    assert models[0].time_step_limit(Fake()) == pytest.approx(expected, rel=1e-12)
