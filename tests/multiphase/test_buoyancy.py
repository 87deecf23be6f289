"""Buoyancy emerges from the rest densities alone: a light blob rises, a heavy blob sinks.

A 2D circular blob (radius 6 spacings) of density 500 or 2000 in a closed box of fluid of
density 1000, kinematic viscosity 0.05 m^2/s in both (Reynolds number ~0.1). Its terminal speed
is compared with a low-Reynolds estimate: buoyancy Delta rho g pi R^2 against Faxen's drag on a
cylinder between two walls (see ``faxen_terminal_speed``). The estimate is for a rigid cylinder,
so the blob, whose inside also flows, may move somewhat faster; we require the sign and a
factor of 3 (an order of magnitude is what such an estimate can promise).
"""

from __future__ import annotations

import numpy as np

from multisph.validation.buoyancy import (
    AMBIENT,
    blob_simulation,
    blob_velocity,
    faxen_terminal_speed,
)


def test_light_blob_rises_at_its_terminal_speed():
    """Density 500 in 1000 (``multisph validate buoyancy`` adds a heavy blob, 2000, that
    sinks)."""
    blob_density = 500.0
    sim = blob_simulation(blob_density)
    masses = {m: sim.state.mass[sim.state.material == m].sum() for m in (0, 1)}
    velocity = blob_velocity(sim, 0.3, 0.8)
    estimate = -faxen_terminal_speed(blob_density - AMBIENT)  # upwards positive
    assert np.sign(velocity) == np.sign(estimate), (velocity, estimate)
    assert 1.0 / 3.0 < velocity / estimate < 3.0, (velocity, estimate)
    # each phase's mass is conserved exactly, and no particle left the box
    assert sim.removed_count == 0
    for m, mass in masses.items():
        assert sim.state.mass[sim.state.material == m].sum() == mass
    x = sim.state.position
    assert np.all((x > 0.0) & (x < np.array([0.4, 0.6])))


def test_equal_density_blob_is_much_slower():
    """Control: a blob of the ambient density has no buoyancy. It still drifts with the box's
    settling flow (about 1.2 cm/s here, between 0.3 and 0.8 s: a tank started without
    pressure sloshes for seconds, see test_two_layer.py), which must stay well below the
    buoyant speeds (3.3 and 4.0 cm/s measured)."""
    sim = blob_simulation(AMBIENT)
    velocity = blob_velocity(sim, 0.3, 0.8)
    assert abs(velocity) < 0.4 * faxen_terminal_speed(500.0), velocity
