"""Mass of each phase is conserved exactly and no particle crosses a wall, in a violent
multiphase flow: the oil and water dam break (examples/oil_water_dam_break_2d.toml, coarser)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from multisph import Scene, Simulation

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "oil_water_dam_break_2d.toml"


def test_oil_water_dam_break_conserves_phases_and_stays_inside():
    scene = Scene.from_toml(EXAMPLE)
    scene.settings["simulation"]["particle_radius"] = 0.01
    sim = Simulation(scene)
    s = sim.state
    counts = np.bincount(s.material, minlength=2)
    masses = [s.mass[s.material == m].sum() for m in range(2)]
    sim.run_until(0.6)
    s = sim.state
    assert sim.removed_count == 0
    assert np.array_equal(np.bincount(s.material, minlength=2), counts)
    for m in range(2):
        assert s.mass[s.material == m].sum() == masses[m]
        assert np.all(s.rest_density[s.material == m] == scene.settings["materials"][m]["density"])
    # the box is [0, 1] x [0, 0.8]: every particle centre stays inside it
    assert np.all((s.position > 0.0) & (s.position < np.array([1.0, 0.8])))
    # the columns have met: water reached the right half and oil the left half
    assert s.position[s.material == 0, 0].max() > 0.5
    assert s.position[s.material == 1, 0].min() < 0.5
