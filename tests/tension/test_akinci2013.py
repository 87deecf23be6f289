"""Surface tension against empty space (akinci2013): a square blob becomes round, momentum is
conserved.

A 0.2 x 0.2 square of fluid floats in empty space without gravity or walls (DFSPH, free
surface). Cohesion and the curvature force pull it towards a circle; with ``method = "none"``
nothing acts on it and it stays square. The outline is measured by the spread of the outermost
particle's distance from the centroid over 24 angular sectors (0.13 for the square). At this
resolution (10 particles per radius) the blob packs hexagonally and its outline stays faceted,
so its spread settles near 0.03-0.04 (0.034 averaged over the second half of the run), not at
the 0.01-0.02 of a lattice disc.

Every pair force of the model is antisymmetric (one material, one particle mass), as are
pressure and viscosity, so the total momentum stays at its initial zero to round-off.
"""

from __future__ import annotations

import numpy as np
import pytest

from multisph import Scene, Simulation
from multisph.tension import SURFACE_TENSION_MODELS, Akinci2013
from multisph.tension.akinci2013 import COHESION_2D, COHESION_3D, cohesion_spline
from multisph.validation.drops import outline_spread, phase_masses

END = 1.0
AVERAGE_FROM = 0.5


def blob(method: str, gamma: float = 1.0) -> Simulation:
    return Simulation(Scene.from_dict({
        "name": "blob",
        "simulation": {"dimension": 2, "particle_radius": 0.005, "gravity": [0.0, 0.0],
                       "domain_min": [-0.5, -0.5], "domain_max": [0.5, 0.5],
                       "max_speed": 10.0},
        "time": {"max_dt": 0.001},
        "pressure": {"solver": "dfsph"},
        "viscosity": {"method": "morris1997"},
        "surface_tension": {"method": method},
        "materials": [{"name": "water", "density": 1000.0, "viscosity": 0.002,
                       "surface_tension": gamma}],
        "fluid_blocks": [{"material": "water", "min": [-0.1, -0.1], "max": [0.1, 0.1]}],
    }))


@pytest.mark.parametrize("method", ["akinci2013", "none"])
def test_square_blob_becomes_round(method):
    sim = blob(method)
    start, _ = outline_spread(sim.state.position)
    before = phase_masses(sim)
    scale = 0.0
    spreads = []
    while sim.time < END:
        sim.step()
        if sim.time >= AVERAGE_FROM and sim.step_count % 50 == 0:
            spreads.append(outline_spread(sim.state.position)[0])
        scale = max(scale, float(np.sum(sim.state.mass[:, None] * np.abs(sim.state.velocity))))
    spread = float(np.mean(spreads))
    outer_radius = outline_spread(sim.state.position)[1]
    assert start > 0.12, start
    if method == "akinci2013":
        # measured 0.034 (faceted, see above); cohesion alone gives 0.051, the curvature term
        # with its sign flipped 0.063
        assert spread < 0.045, (spread, start)
        # the blob keeps its area: outer radius near sqrt(A / pi) = 0.113 less half a spacing
        # (the curvature term alone, without cohesion, inflates it to 0.17)
        assert abs(outer_radius - 0.2 / np.sqrt(np.pi)) < 0.01, outer_radius
        assert scale > 0.01  # the blob moved (sum m |v| in kg m/s per m of depth)
        momentum = sim.total_momentum()
        assert np.all(np.abs(momentum) < 1e-12 * scale), (momentum, scale)
        # no particle torn off: all within the square's half-diagonal of the centroid
        r = np.linalg.norm(sim.state.position - sim.state.position.mean(axis=0), axis=1)
        assert r.max() < 0.1 * np.sqrt(2.0), r.max()
    else:
        assert spread > 0.9 * start, (spread, start)
    assert sim.removed_count == 0
    assert phase_masses(sim) == before


def test_cohesion_spline():
    """C(r): continuous at h/2, repulsive (< 0) near 0, zero from h on; the 2D constant gives
    the spline the same integral over its support as the paper's 3D constant."""
    h = 0.02
    r = np.linspace(1e-6, 1.2 * h, 24001)
    c2 = np.array([cohesion_spline(x, h, COHESION_2D / (np.pi * h**8)) for x in r])
    c3 = np.array([cohesion_spline(x, h, COHESION_3D / (np.pi * h**9)) for x in r])
    dr = r[1] - r[0]
    assert np.sum(c2 * 2.0 * np.pi * r) * dr == pytest.approx(79.0 / 336.0, rel=1e-3)
    assert np.sum(c3 * 4.0 * np.pi * r**2) * dr == pytest.approx(79.0 / 336.0, rel=1e-3)
    assert c3[0] < 0.0 and np.all(c3[r >= h] == 0.0)
    below = cohesion_spline(0.5 * h - 1e-12, h, 1.0)
    above = cohesion_spline(0.5 * h + 1e-12, h, 1.0)
    assert below == pytest.approx(above, rel=1e-9)
    assert abs(r[np.argmax(c3)] - 0.5 * h) < 2.0 * dr  # strongest attraction at h/2


def test_same_material_only():
    """Two materials side by side with surface tension only on the first: the second gets no
    tension force, and the first none from the second."""
    scene = Scene.from_dict({
        "simulation": {"dimension": 2, "particle_radius": 0.005, "gravity": [0.0, 0.0],
                       "domain_min": [-0.5, -0.5], "domain_max": [0.5, 0.5]},
        "surface_tension": {"method": "akinci2013"},
        "materials": [{"name": "a", "density": 1000.0, "surface_tension": 1.0},
                      {"name": "b", "density": 1000.0}],
        "fluid_blocks": [{"material": "a", "min": [-0.1, -0.1], "max": [0.0, 0.1]},
                         {"material": "b", "min": [0.0, -0.1], "max": [0.1, 0.1]}],
    })
    assert SURFACE_TENSION_MODELS["akinci2013"] is Akinci2013
    sim = Simulation(scene)
    sim.prepare()
    sim.non_pressure_acceleration()
    s = sim.state
    b = s.material == 1
    assert np.all(s.acceleration[b] == 0.0)
    assert np.abs(s.acceleration[~b]).max() > 0.0
    # forces within material a sum to zero: none is exerted across to b
    total = np.sum(s.mass[~b, None] * s.acceleration[~b], axis=0)
    assert np.all(np.abs(total) < 1e-12 * np.sum(s.mass[~b, None] * np.abs(s.acceleration[~b])))
