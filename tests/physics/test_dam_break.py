"""2D dam break against Martin & Moyce 1952 (Phil. Trans. R. Soc. A 244) and SPlisHSPlasH.

T = t sqrt(2 g / a), Z = x_front / a for a column of width a and height 2a
(multisph/validation/data/dam_break_martin_moyce_1952.csv). The fast tier checks the front
against SPlisHSPlasH 2.19.0's on the same scene (recorded in
multisph/validation/data/dam_break_splishsplash_r0.005.csv): within 5 % for 1 <= T <= 3.
``multisph validate dam_break`` reports the front's slope dZ/dT over 1.2 <= T <= 3.0 against
the data's (limit 10 %; measured +12.1 % at 25 across, +10.1 % at 50, SPlisHSPlasH +4.9 %)
and the experiment's start delay.
"""

from __future__ import annotations

import numpy as np
import pytest

from multisph import Simulation
from multisph.validation.dam_break import (
    PEER_LIMIT,
    A,
    G,
    dam_scene,
    fronts,
    slope,
    stored_peer_fronts,
    surge_front,
    window_points,
)


def test_surge_front_follows_splishsplash():
    """25 particles across, DFSPH: the front within 5 % of SPlisHSPlasH's at T = 1.22, 2.00,
    2.55 (measured -2.4, +0.8, +2.0 %), ahead of the late-starting experiment, and no particle
    leaves the box."""
    peer = stored_peer_fronts()
    sim = Simulation(dam_scene())
    Z = fronts(sim, peer["T"])
    deviation = Z / peer["Z"] - 1.0
    assert np.all(np.abs(deviation) < PEER_LIMIT), deviation
    assert np.all(Z > window_points(1.0, 3.0)[:, 1]), Z
    assert sim.removed_count == 0
    x, y = sim.state.position[:, 0], sim.state.position[:, 1]
    assert x.min() >= 0.0 and x.max() <= 5.6 * A and y.min() >= 0.0


def test_front_check_fails_under_the_wrong_gravity():
    """The check can fail: under g = 5 m/s^2 (T still scaled with 9.81) the front falls behind
    SPlisHSPlasH's by far more than 5 %, and its slope is far below the data's."""
    peer = stored_peer_fronts()
    scene = dam_scene()
    scene.settings["simulation"]["gravity"] = [0.0, -5.0]
    Z = fronts(Simulation(scene), peer["T"])
    assert np.all(Z / peer["Z"] - 1.0 < -PEER_LIMIT), Z / peer["Z"] - 1.0
    points = window_points()
    assert slope(points[:, 0], Z) / slope(points[:, 0], points[:, 1]) - 1.0 < -0.10


def test_slope_of_the_data():
    """The data's slope over the three points 1.219 <= T <= 2.547 (least squares)."""
    points = window_points()
    assert points[:, 0].tolist() == [1.219, 1.997, 2.547]
    assert slope(points[:, 0], points[:, 1]) == pytest.approx(1.1391, abs=1e-4)


def test_iisph_dam_break_walls_hold():
    """IISPH (Ihmsen et al. 2014) on the same dam break: no particle removed, none past the
    first row of wall particles (one radius behind the wall face), and the surge crosses the
    floor (data: Z(3) = 3.6)."""
    sim = Simulation(dam_scene(solver="iisph"))
    count = sim.state.count
    sim.run_until(3.0 / np.sqrt(2.0 * G / A))
    assert sim.removed_count == 0 and sim.state.count == count
    x, y = sim.state.position[:, 0], sim.state.position[:, 1]
    r = sim.particle_radius
    assert x.min() > -r and x.max() < 5.6 * A + r and y.min() > -r
    assert surge_front(sim) / A > 3.0
