"""The start-up of the CFL time step: during the first sqrt(2 H / g) its speed is at least
2 sqrt(g H) (Simulation.choose_time_step)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from multisph import Scene, Simulation
from multisph.io.checkpoint import load_checkpoint, save_checkpoint
from multisph.pressure import dfsph
from multisph.scene import SceneError
from multisph.validation.tall_column import WIDTH, column_scene

G = 9.81


def _steps(sim: Simulation, count: int) -> list[dict]:
    return [dict(sim.step()) for _ in range(count)]


def test_tall_column_start_converges_only_with_the_startup_speed(monkeypatch):
    """80 particles across, 160 rows, default [time]: every density solve of the first 10 ms
    converges. Without the start-up speed the body-force limit 0.1 sqrt(d / g) = 1.36 ms
    alone keeps the first three solves converged; without either, the first steps are 5 ms
    long and the second and third solves stop at max_iterations (measured; the column blows
    up at step 18)."""
    sim = Simulation(column_scene(80))
    infos = []
    while sim.time < 0.01:
        infos.append(sim.step())
    assert all(info["converged"] for info in infos), [info["density_error"] for info in infos]
    body_force_only = Simulation(column_scene(80, startup_speed=0.0))
    assert all(info["converged"] for info in _steps(body_force_only, 3))
    monkeypatch.setattr(dfsph, "BODY_FORCE_LIMIT", np.inf)
    off = Simulation(column_scene(80, startup_speed=0.0))
    assert sum(not info["converged"] for info in _steps(off, 3)) >= 1


def test_startup_speed_and_duration():
    """The first step of a fluid at rest is 0.4 d / (2 sqrt(g H)) (H: the fluid's height plus
    a diameter); from t = sqrt(2 H / g) on the plain CFL condition gives max_dt, here capped by
    DFSPH's body-force limit, reached by steps at most ``[time] max_growth`` (1.1) times longer
    than the one before."""
    sim = Simulation(column_scene(40))
    height = 2.0 * WIDTH  # the lattice spans 2a minus a diameter; H adds it back
    assert sim.startup_speed == pytest.approx(2.0 * np.sqrt(G * height), rel=1e-9)
    assert sim.startup_duration == pytest.approx(np.sqrt(2.0 * height / G), rel=1e-9)
    info = sim.step()
    assert info["dt"] == pytest.approx(0.4 * sim.particle_diameter / sim.startup_speed,
                                       rel=1e-12)
    sim.time = sim.startup_duration
    first = info["dt"]
    assert sim.choose_time_step() == pytest.approx(1.1 * first, rel=1e-12)
    # the body-force limit 0.1 sqrt(d / g) of DFSPH, 1.93 ms at d = 3.65 mm
    limit = 0.1 * np.sqrt(sim.particle_diameter / G)
    assert sim.solver.time_step_limit(sim) == pytest.approx(limit, rel=1e-6)
    while sim.dt < limit * (1.0 - 1e-9):  # the column barely moves in these steps
        before = sim.dt
        assert sim.choose_time_step() == pytest.approx(min(1.1 * before, limit), rel=1e-6)
    free = Simulation(column_scene(40, max_growth=1000.0))
    free.step()
    free.time = free.startup_duration
    assert free.choose_time_step() == pytest.approx(limit, rel=1e-6)
    halved = Simulation(column_scene(40, startup_speed=2.0))
    assert halved.step()["dt"] == pytest.approx(0.5 * info["dt"], rel=1e-12)


def _tank(startup_speed: float | None = None, gravity=(0.0, -G)) -> Scene:
    """20 x 15 particles of 2 cm in a box, max_dt = 2 ms: the start-up's dt (2.3 ms) is
    longer than max_dt."""
    time_table = {"max_dt": 0.002}
    if startup_speed is not None:
        time_table["startup_speed"] = startup_speed
    return Scene.from_dict({
        "name": "tank", "simulation": {"dimension": 2, "particle_radius": 0.01,
                                       "gravity": list(gravity)},
        "time": time_table, "viscosity": {"method": "xsph", "xsph_factor": 0.05},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [0.4, 0.3]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [0.4, 0.8], "layers": 2}],
    })


def test_startup_is_inactive_where_its_step_is_longer():
    """Where 0.4 d / (2 sqrt(g H)) exceeds the step the CFL condition and max_dt give, the
    run is bit-identical to one without the start-up speed."""
    runs = []
    for factor in (None, 0.0):
        sim = Simulation(_tank(factor))
        infos = _steps(sim, 25)
        runs.append((sim.state.position.copy(), [info["dt"] for info in infos]))
    assert 0.4 * 0.02 / (2.0 * np.sqrt(G * 0.3)) > 0.002
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]


def test_startup_off_without_gravity():
    sim = Simulation(_tank(gravity=(0.0, 0.0)))
    assert (sim.startup_speed, sim.startup_duration) == (0.0, 0.0)
    assert Simulation(_tank(0.0)).startup_duration == 0.0


def test_resume_during_the_startup_is_bit_identical(tmp_path):
    """The start-up depends on the scene's initial fluid and the clock only: a run resumed
    from a checkpoint inside it takes the same steps as the uninterrupted run."""
    whole = Simulation(column_scene(40))
    _steps(whole, 3)
    path = tmp_path / "checkpoint.h5"
    save_checkpoint(path, whole.state.arrays(), json.loads(json.dumps(whole.checkpoint_meta())))
    ahead = _steps(whole, 3)
    resumed = Simulation(column_scene(40))
    resumed.restore(*load_checkpoint(path))
    assert resumed.time < resumed.startup_duration
    again = _steps(resumed, 3)
    assert [i["dt"] for i in again] == [i["dt"] for i in ahead]
    np.testing.assert_array_equal(resumed.state.position, whole.state.position)
    np.testing.assert_array_equal(resumed.state.velocity, whole.state.velocity)


def test_startup_speed_key():
    assert column_scene(40).settings["time"]["startup_speed"] == 1.0
    for value in (-1.0, 10.5):
        with pytest.raises(SceneError, match="startup_speed"):
            _tank(value)
