"""A square drop with interfacial tension (morris2000) relaxes to a circle.

A 0.2 x 0.2 square of fluid a in fluid b (periodic box, no walls, no gravity). Tension minimises
the interface length at fixed area, so the outline becomes a circle; without tension nothing
drives the drop and it stays square. The outline is measured by the spread of the outermost
drop particle's distance from the centroid over 24 angular sectors (0.13 for the square).
"""

from __future__ import annotations

import numpy as np
import pytest

from multisph.validation.drops import outline_spread, phase_masses, square_drop

SIDE = 0.2
END = 0.3  # s; the relaxation time mu R / sigma is about 0.1 s here (spread 0.012 at 0.3 s)


@pytest.mark.parametrize("sigma", [5.0, 0.0])
def test_square_drop_becomes_round(sigma):
    sim = square_drop(sigma, SIDE, nu=0.005)
    start, _ = outline_spread(sim.state.position[sim.state.material == 0])
    before = phase_masses(sim)
    sim.run_until(END)
    spread, mean_radius = outline_spread(sim.state.position[sim.state.material == 0])
    assert start > 0.12, start
    if sigma > 0.0:
        # a circle: the spread of lattice points inside a circle (0.01-0.02) or less
        assert spread < 0.02, spread
        # of the drop's area-equivalent radius, less the half spacing of the outermost ring
        area_radius = np.sqrt(SIDE**2 / np.pi)
        assert abs(mean_radius - area_radius) < 0.01, (mean_radius, area_radius)
    else:
        assert spread > 0.9 * start, (spread, start)
    assert sim.removed_count == 0
    assert phase_masses(sim) == before
