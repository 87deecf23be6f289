"""Heat-driven buoyancy as the Boussinesq approximation, ``[heat] buoyancy = "boussinesq"``:
constant rest density and mass, and the body force -beta (T - T_ref) g per unit mass
(Gray & Giorgini 1976, Int. J. Heat Mass Transfer 19, eq. 1)."""

import numpy as np
import pytest

from multisph import Scene, Simulation
from multisph.scene import SceneError
from multisph.validation import phase_change as P


def _lamp(buoyancy: str, expansion: float = 1e-2, split: str = "auto") -> Simulation:
    data = P.lava_lamp_data(12, 1.0, expansion=expansion, max_dt=0.002)
    data["heat"]["buoyancy"] = buoyancy
    data["pressure"]["hydrostatic_split"] = split
    return Simulation(Scene.from_dict(data))


def test_boussinesq_force_is_minus_beta_dT_g_and_keeps_rest_density():
    """After one step on the hot plate: a_i = g (1 - beta (T_i - T_ref)) for every wax
    particle, exactly, without any pressure; rest densities and masses are those of the
    start. Under ``expansion`` the same wax has rest densities 1000 (1 - beta dT) instead.
    With the hydrostatic split of the closed lamp, gravity is the reduced gravity
    g (1 - rho_ref / rho_i) and the Boussinesq force comes on top."""
    split = _lamp("boussinesq")
    split.step()
    split.viscosity.accelerate = lambda _sim: None
    split.non_pressure_acceleration()
    w = split.state.material == 1
    reduced = 1.0 - 1000.0 / split.state.density[w]
    dT_split = split.state.temperature[w] - 300.0
    assert np.allclose(split.state.acceleration[w],
                       np.outer(reduced - 1e-2 * dT_split, split.gravity), rtol=1e-12, atol=1e-12)
    sim = _lamp("boussinesq", split="off")
    mass0 = np.sort(sim.state.mass.copy())
    sim.step()
    s = sim.state
    wax = s.material == 1
    sim.viscosity.accelerate = lambda _sim: None  # isolate gravity and buoyancy
    sim.non_pressure_acceleration()
    dT = s.temperature[wax] - 300.0
    assert np.ptp(dT) > 1.0  # the plate has heated the bottom of the blob
    expected = np.outer(1.0 - 1e-2 * dT, sim.gravity)
    assert np.allclose(s.acceleration[wax], expected, rtol=1e-12, atol=1e-12)
    assert np.all(s.rest_density == 1000.0)
    assert np.array_equal(np.sort(s.mass), mass0)  # the particles may be reordered
    mass_based = _lamp("expansion", split="off")
    mass_based.step()
    m = mass_based.state
    assert np.allclose(m.rest_density[m.material == 1],
                       1000.0 * (1.0 - 1e-2 * (m.temperature[m.material == 1] - 300.0)))


def test_boussinesq_lamp_rises_like_the_expansion_lamp():
    """The hot wax rises under both buoyancy forms by a similar height in 1 s, and does not
    move without expansion (the Boussinesq term switched off)."""
    rises = {}
    for form, beta in (("boussinesq", 1e-2), ("expansion", 1e-2), ("boussinesq", 0.0)):
        sim = _lamp(form, beta)
        start = P.wax_centroid(sim)
        sim.run_until(1.0)
        rises[form, beta] = P.wax_centroid(sim) - start
    assert rises["boussinesq", 1e-2] > 0.005
    assert abs(rises["boussinesq", 0.0]) < 0.002
    ratio = rises["boussinesq", 1e-2] / rises["expansion", 1e-2]
    assert 0.5 < ratio < 2.0


def test_boussinesq_needs_the_enthalpy_method():
    data = P.lava_lamp_data(12, 1.0)
    data["heat"]["buoyancy"] = "boussinesq"
    data["phase_change"] = {"method": "none"}
    for m in data["materials"]:
        m.pop("thermal_expansion", None)
        m.pop("reference_temperature", None)
    with pytest.raises(SceneError, match="buoyancy"):
        Scene.from_dict(data)
