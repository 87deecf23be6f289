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
    """Control: a blob of the ambient density has no buoyancy; in the closed box (hydrostatic
    split) nothing moves. With clamped solves the box's settling flow carries it at about
    1.2 cm/s between 0.3 and 0.8 s, which still stays below the buoyant speeds."""
    sim = blob_simulation(AMBIENT)
    velocity = blob_velocity(sim, 0.3, 0.8)
    assert abs(velocity) < 1e-6 * faxen_terminal_speed(500.0), velocity
    clamped = blob_simulation(AMBIENT, clamp_negative=True)
    assert abs(blob_velocity(clamped, 0.3, 0.8)) < 0.4 * faxen_terminal_speed(500.0)


def test_one_percent_blob_rises_in_proportion_to_its_buoyancy():
    """Stokes regime: the speed is proportional to the density difference. The 1 % blob's
    speed per Faxen estimate is within 10 % of the 50 % blob's (measured 1.206 against 1.127:
    +7 %). With clamped solves (no hydrostatic split) the background pressure holds it, and
    the box's settling flow carries it down at 9 mm/s, 12 times its estimate the wrong way."""
    def ratio(density, clamp=False):
        sim = blob_simulation(density, clamp_negative=clamp)
        return blob_velocity(sim, 0.3, 0.8) / -faxen_terminal_speed(density - AMBIENT)

    reference = ratio(500.0)
    assert abs(ratio(990.0) / reference - 1.0) < 0.1
    assert ratio(990.0, clamp=True) < 0.0
