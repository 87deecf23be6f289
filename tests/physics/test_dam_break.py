"""2D dam break against Martin & Moyce 1952 (Phil. Trans. R. Soc. A 244), surge front Z(T).

T = t sqrt(2 g / a), Z = x_front / a for a column of width a and height 2a
(multisph/validation/data/dam_break_martin_moyce_1952.csv). The check compares the front's
speed: the least-squares slope dZ/dT over the data points with 1.2 <= T <= 3.0 within 10 % of
the data's. The start delay of the experiment is reported by ``multisph validate dam_break``,
which also runs the column at 50 particles across.
"""

from __future__ import annotations

import numpy as np
import pytest

from multisph import Simulation
from multisph.validation.dam_break import (
    SLOPE_LIMIT,
    A,
    G,
    dam_scene,
    front_figures,
    slope,
    surge_front,
    window_points,
)


def test_surge_front_speed_matches_martin_moyce():
    """25 particles across, DFSPH: the slope is within 10 % of the data's (measured +7 %), no
    particle leaks, and the front leads the late-starting experiment."""
    run = front_figures(0.005, 0.005)
    assert abs(run["slope_error"]) < SLOPE_LIMIT, run["slope_error"]
    assert np.all(run["lead"] > 0.0), run["lead"]
    assert run["removed"] == 0
    assert run["x_range"][0] >= 0.0 and run["x_range"][1] <= 5.6 * A and run["y_min"] >= 0.0


def test_slope_check_fails_under_the_wrong_gravity():
    """The check can fail: under g = 5 m/s^2 (T still scaled with 9.81) the front is slower
    than the data's by far more than 10 %."""
    scene = dam_scene()
    scene.settings["simulation"]["gravity"] = [0.0, -5.0]
    sim = Simulation(scene)
    points = window_points()
    Z = []
    for T in points[:, 0]:
        sim.run_until(T / np.sqrt(2.0 * G / A))
        Z.append(surge_front(sim) / A)
    error = slope(points[:, 0], np.array(Z)) / slope(points[:, 0], points[:, 1]) - 1.0
    assert error < -SLOPE_LIMIT, error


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
