"""Wall rows of the hydrostatic tank: Akinci et al. 2012's wall term against the wall pressure
of Adami, Hu & Adams 2012 ([boundary_handling] pressure = "adami2012").

Hydrostatics (shared/reference): p(y) = rho0 g (H - y), also in the particle rows next to the
walls, and those rows sit one particle radius from the wall face. With Akinci's term alone the
rows next to the walls carry 1.74-1.83 times the hydrostatic pressure and are squeezed to
0.26-0.29 spacings from the wall (measured, DFSPH, IISPH and WCSPH); with Adami's wall pressure
1.02-1.03 times, at 0.48-0.52 spacings.
"""

from __future__ import annotations

import numpy as np
import pytest

from multisph import Scene
from multisph.scene import SceneError
from multisph.validation.hydrostatic import (
    RADIUS,
    SOLVERS,
    interior_pressure_error,
    tank_scene,
    wall_rows,
)

SPACING = 2.0 * RADIUS


def test_adami_wall_rows_carry_the_hydrostatic_pressure():
    """DFSPH; ``multisph validate hydrostatic`` checks IISPH and WCSPH with it as well."""
    solver, density_tolerance = SOLVERS["dfsph"]
    ratio, gap, (position, pressure, density, rest) = wall_rows(solver, "adami2012")
    for side in ratio:
        assert abs(ratio[side] - 1.0) < 0.05, (side, ratio)
        assert abs(gap[side] - 0.5) < 0.05, (side, gap)
    # the rest of the tank as the hydrostatic test asks it
    assert np.mean(np.abs(density / rest - 1.0)) <= density_tolerance
    _, bands = interior_pressure_error(position, pressure, SPACING, 4.0 * RADIUS)
    assert len(bands) >= 5 and np.all(np.abs(bands) < 0.05), bands


def test_akinci_wall_rows_carry_about_twice_the_hydrostatic_pressure():
    """The contrast, recorded: Akinci's factor-1 term alone (the default, as SPlisHSPlasH's)
    leaves the wall rows at 1.76-1.82 times the hydrostatic pressure, squeezed toward the wall."""
    ratio, gap, _ = wall_rows(SOLVERS["dfsph"][0], "akinci2012")
    assert all(r > 1.5 for r in ratio.values()), ratio
    assert all(g < 0.35 for g in gap.values()), gap


def test_adami_wall_pressure_needs_the_jacobi_dfsph():
    scene = tank_scene({"solver": "dfsph", "clamp_negative": False}).settings
    data = {k: v for k, v in scene.items() if k in ("name", "pressure", "materials",
                                                    "fluid_blocks", "boundaries")}
    data["simulation"] = {"dimension": 2, "particle_radius": RADIUS}
    data["boundary_handling"] = {"pressure": "adami2012"}
    with pytest.raises(SceneError) as error:
        Scene.from_dict(data, source="tank.toml")
    assert str(error.value).startswith(
        "tank.toml: [boundary_handling] pressure = 'adami2012': needs [pressure] "
        "clamp_negative = true"), str(error.value)


@pytest.mark.parametrize("wall_pressure", ["akinci2012", "adami2012"])
def test_lone_particle_does_not_rebound_faster_than_it_arrived(wall_pressure):
    """One particle at 1 m/s against the floor, no gravity (DFSPH). A lone particle is the
    only fluid its wall particles see, so with Adami's wall pressure p_b = p_i: the DFSPH
    factor must include that dependence (multisph.boundary.adami2012, _extend_factor).
    Measured: a rebound of 0.76 m/s (akinci2012) and 0.75 m/s (adami2012); without the
    factor's extension adami2012 threw it back at 1.61 m/s."""
    from multisph import Simulation

    sim = Simulation(Scene.from_dict({
        "name": "lone",
        "simulation": {"dimension": 2, "particle_radius": 0.005, "gravity": [0.0, 0.0],
                       "max_speed": 10.0},
        "time": {"max_dt": 0.0005},
        "pressure": {"solver": "dfsph"},
        "boundary_handling": {"pressure": wall_pressure},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0.095, 0.045], "max": [0.105, 0.055]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [0.2, 0.2]}],
    }))
    assert sim.state.count == 1
    sim.state.velocity[:] = [0.0, -1.0]
    rebound = 0.0
    while sim.time < 0.1:
        sim.step()
        rebound = max(rebound, float(sim.state.velocity[0, 1]))
    assert 0.3 < rebound < 1.0, rebound
    assert sim.state.position[0, 1] > 0.0


def test_adami_wall_pressure_is_kept_per_phase():
    """Two phases side by side on a floor (1:1000, density contrast, no gravity so that only
    the Shepard part counts): pressure on the heavy particles only. The wall pushes the heavy
    particles next to it up and leaves the light ones alone, even where a wall particle sees
    both (multisph.boundary.adami2012: one wall pressure per phase); with the pressure on the
    light particles only, the reverse. Equal-density materials share one phase."""
    from multisph import Simulation

    def floor(light_density):
        sim = Simulation(Scene.from_dict({
            "simulation": {"dimension": 2, "particle_radius": 0.01, "gravity": [0.0, 0.0],
                           "precision": "float64"},
            "pressure": {"solver": "dfsph"},
            "multiphase": {"formulation": "density_contrast"},
            "boundary_handling": {"pressure": "adami2012"},
            "materials": [{"name": "heavy", "density": 1000.0},
                          {"name": "light", "density": light_density}],
            "fluid_blocks": [{"material": "heavy", "min": [0.0, 0.0], "max": [0.2, 0.1]},
                             {"material": "light", "min": [0.2, 0.0], "max": [0.4, 0.1]}],
            "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [0.4, 0.4]}],
        }))
        sim.prepare()
        return sim

    def wall_push(sim, pressured):
        s, f = sim.state, sim.fields
        k = np.where(s.material == pressured, 1000.0, 0.0) / f.density**2  # k = p / r^2
        out = np.zeros_like(s.velocity)
        sim.wall_pressure.start(sim, k, 1.0, out, hydrostatic=False)
        x, y = s.position[:, 0], s.position[:, 1]
        bottom = (y < 0.02) & (x > 0.16) & (x < 0.24)  # both sides of x = 0.2, on the floor
        return out[:, 1], bottom & (s.material == 0), bottom & (s.material == 1)

    sim = floor(1.0)
    push, heavy, light = wall_push(sim, 0)
    assert heavy.sum() == 2 and light.sum() == 2  # x = 0.17, 0.19 and 0.21, 0.23
    assert np.all(push[heavy] > 1.0) and np.all(push[light] == 0.0)
    push, heavy, light = wall_push(sim, 1)
    assert np.all(push[light] > 1.0) and np.all(push[heavy] == 0.0)
    # one phase: the light material's wall pressure now includes the heavy particles' share
    same = floor(1000.0)
    push, heavy, light = wall_push(same, 0)
    assert np.all(push[heavy] > 0.0) and np.all(push[light] > 0.0)
