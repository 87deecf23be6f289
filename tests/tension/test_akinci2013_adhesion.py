"""Adhesion to walls (akinci2013, the material's ``adhesion`` as the paper's beta).

Akinci, Akinci & Teschner 2013, eq. 6-7: F_adh_ik = -beta m_i rho0_i V_k A(|x_ik|) x_ik /
|x_ik| with A(r) = 0.007 / h^3.25 (-4 r^2 / h + 6 r - 2 h)^(1/4) for h/2 < r <= h (3D). The
checks: the spline and its 2D constant (the same integral over the support as in 3D), the
acceleration of one particle next to a wall against the paper's sum evaluated here in NumPy,
and the effect on a drop resting on a floor: adhesion spreads it, and without it the drop
keeps its width.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from multisph import Scene, Simulation
from multisph.tension.akinci2013 import (
    ADHESION_2D,
    ADHESION_3D,
    adhesion_normalisation,
    adhesion_spline,
)

H = 0.04


def paper_spline(r: float, h: float, dim: int) -> float:
    """A(r) written out from the paper (3D) and with the 2D constant."""
    if not h / 2 < r <= h:
        return 0.0
    constant = 0.007 / h**3.25 if dim == 3 else ADHESION_2D / h**2.25
    return constant * max(-4.0 * r * r / h + 6.0 * r - 2.0 * h, 0.0) ** 0.25


def test_spline_matches_the_paper_and_its_2d_integral_the_3d_one():
    for dim in (2, 3):
        c = adhesion_normalisation(H, dim)
        for r in np.linspace(0.0, 1.2 * H, 49):
            assert adhesion_spline(r, H, c) == pytest.approx(paper_spline(r, H, dim), rel=1e-12,
                                                             abs=1e-300)
    assert adhesion_spline(0.5 * H, H, 1.0) == 0.0 and adhesion_spline(0.51 * H, H, 1.0) > 0.0
    volume, _ = quad(lambda r: 4.0 * math.pi * r * r * paper_spline(r, H, 3), H / 2, H)
    area, _ = quad(lambda r: 2.0 * math.pi * r * paper_spline(r, H, 2), H / 2, H)
    # the integrals in units of the support: A ~ h^-3 (3D) and h^-2 (2D) at fixed r / h
    assert area == pytest.approx(volume, rel=1e-5), (area, volume)
    assert ADHESION_3D == 0.007


def wall_scene(beta: float, dim: int = 2, gamma: float = 0.0, gravity: float = 0.0,
               block=None) -> Scene:
    lo, hi = (block or ([0.28, 0.006], [0.32, 0.046]))
    return Scene.from_dict({
        "name": "adhesion",
        "simulation": {"dimension": dim, "particle_radius": 0.005,
                       "gravity": [0.0, -gravity] if dim == 2 else [0.0, -gravity, 0.0]},
        "time": {"max_dt": 0.0005},
        "pressure": {"solver": "dfsph"},
        "viscosity": {"method": "morris1997"},
        "surface_tension": {"method": "akinci2013"},
        "materials": [{"name": "water", "density": 1000.0, "viscosity": 0.002,
                       "surface_tension": gamma, "adhesion": beta}],
        "fluid_blocks": [{"material": "water", "min": lo, "max": hi}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0] if dim == 2 else [0.0] * 3,
                        "max": [0.6, 0.3] if dim == 2 else [0.6, 0.3, 0.6]}],
    })


@pytest.mark.parametrize("dim", [2, 3])
def test_one_particle_next_to_a_wall_feels_the_papers_sum(dim):
    block = ([0.295, 0.005], [0.305, 0.015]) if dim == 2 else (
        [0.295, 0.005, 0.295], [0.305, 0.015, 0.305])
    sim = Simulation(wall_scene(2.5, dim, block=block))
    assert sim.state.count == 1
    sim.prepare()
    s, b = sim.state, sim.boundary
    s.acceleration[:] = 0.0
    for model in sim.tension:
        model.accelerate(sim)
    x = s.position[0].astype(np.float64)
    h = sim.support_radius
    expected = np.zeros(dim)
    for k in range(b.count):
        d = x - b.position[k].astype(np.float64)
        r = float(np.linalg.norm(d))
        if r > 0.0:
            expected -= 2.5 * 1000.0 * float(b.volume[k]) * paper_spline(r, h, dim) * d / r
    assert expected[1] < 0.0  # towards the floor
    np.testing.assert_allclose(s.acceleration[0], expected, rtol=1e-4,
                               atol=1e-6 * np.abs(expected).max())


def contact_width(sim) -> float:
    """The x extent of the particles in the row on the floor (0 if none is there)."""
    x, y = sim.state.position[:, 0], sim.state.position[:, 1]
    row = y < 1.5 * sim.particle_diameter
    return float(x[row].max() - x[row].min()) if row.any() else 0.0


def test_adhesion_holds_and_spreads_a_drop_on_the_floor():
    """An 8 x 8 cm block of fluid with surface tension (gamma = 1) on the floor, no gravity,
    to t = 1 s. Without adhesion the rounding drop pushes off the floor and drifts away (its
    lowest particle measured at 8.0 cm); with beta = 3 it stays on the floor (0.5 cm) with a
    foot 6 cm wide; with beta = 10 it wets the floor further (11.5 cm)."""
    lowest, width = {}, {}
    for beta in (0.0, 3.0, 10.0):
        sim = Simulation(wall_scene(beta, gamma=1.0, block=([0.26, 0.0], [0.34, 0.08])))
        sim.run_until(1.0)
        lowest[beta] = float(sim.state.position[:, 1].min())
        width[beta] = contact_width(sim)
    d = sim.particle_diameter
    assert lowest[0.0] > 2.0 * d and width[0.0] == 0.0, (lowest, width)
    assert lowest[3.0] < d and lowest[10.0] < d, lowest
    assert width[10.0] > width[3.0] + 3.0 * d, width
