"""The default time-step control on a tall column: a density solve that stops above its
tolerance is redone with half the time step (Simulation.solve_density)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from multisph import Scene, Simulation
from multisph.io.checkpoint import load_checkpoint, save_checkpoint
from multisph.scene import SceneError
from multisph.validation.tall_column import column_scene


def _steps(sim: Simulation, count: int) -> list[dict]:
    return [dict(sim.step()) for _ in range(count)]


def test_tall_column_first_steps_converge_only_with_retries():
    """80 particles across, 160 rows: with the default [time] every density solve of the
    first steps converges, some only after halving dt; with the retries switched off the
    first 5 ms steps stop at max_iterations (measured: steps 2 and 3 of 6, and the column
    blows up at step 18)."""
    steps = 6
    on = _steps(Simulation(column_scene(80)), steps)
    assert all(info["converged"] for info in on), [info["density_error"] for info in on]
    assert sum(info["retries"] for info in on) > 0
    off = _steps(Simulation(column_scene(80, max_retries=0)), steps)
    assert sum(not info["converged"] for info in off) >= 1
    assert all(info["retries"] == 0 for info in off)


def test_redone_step_is_the_step_at_the_halved_dt():
    """A redone step leaves the state of a step taken at the halved dt from the start: the
    velocities and the stiffness go back exactly, and the positions have not moved."""
    redone = Simulation(column_scene(40))
    redone.step()
    info = redone.step()
    assert info["retries"] >= 1 and info["converged"]
    direct = Simulation(column_scene(40, max_retries=0))
    direct.step()
    direct.dt_cap = info["dt"]  # the CFL step here is max_dt; the cap makes it the halved one
    again = direct.step()
    assert again["dt"] == info["dt"] and again["retries"] == 0
    for name in ("position", "velocity", "density_stiffness", "divergence_stiffness"):
        np.testing.assert_array_equal(getattr(redone.state, name), getattr(direct.state, name))


def test_time_step_grows_back_after_a_redone_step():
    """After a redone step dt grows by at most retry_growth per step, and the bound is
    dropped once it passes max_dt."""
    sim = Simulation(column_scene(40))
    growth = sim.retry_growth
    infos = _steps(sim, 40)
    dts = np.array([info["dt"] for info in infos])
    last = max(k for k, info in enumerate(infos) if info["retries"])
    for j in range(1, len(dts) - last):
        assert dts[last + j] <= dts[last] * growth ** (j - 1) * (1.0 + 1e-12)
    cap = dts[last]
    for _ in range(len(dts) - 1 - last):
        cap *= growth
    assert sim.dt_cap == (cap if cap < sim.max_dt else float("inf"))


def _small_dam(solver: str, max_retries: int | None = None) -> Scene:
    """A column of 20 x 20 particles: its solves converge at the default max_dt."""
    time_table = {} if max_retries is None else {"max_retries": max_retries}
    return Scene.from_dict({
        "name": "small_dam", "simulation": {"dimension": 2, "particle_radius": 0.005},
        "time": time_table, "pressure": {"solver": solver},
        "viscosity": {"method": "xsph", "xsph_factor": 0.01},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [0.2, 0.2]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [0.6, 0.4], "layers": 2}],
    })


@pytest.mark.parametrize("solver", ["dfsph", "iisph"])
def test_converging_scene_steps_as_without_retries(solver):
    """Where every solve converges the control is inactive: the run is bit-identical to one
    with max_retries = 0."""
    runs = []
    for retries in (None, 0):
        sim = Simulation(_small_dam(solver, retries))
        infos = _steps(sim, 60)
        assert all(info["converged"] and info["retries"] == 0 for info in infos)
        assert sim.dt_cap == float("inf")
        runs.append((sim.state.position.copy(), [info["dt"] for info in infos]))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]


def test_resume_with_the_bound_active_is_bit_identical(tmp_path):
    """The bound left by a redone step is part of the checkpoint: a run resumed while it is
    active takes the same steps as the uninterrupted run."""
    whole = Simulation(column_scene(40))
    _steps(whole, 2)
    meta = whole.checkpoint_meta()
    assert meta["dt_cap"] is not None
    path = tmp_path / "checkpoint.h5"
    save_checkpoint(path, whole.state.arrays(), json.loads(json.dumps(meta)))
    ahead = _steps(whole, 4)
    resumed = Simulation(column_scene(40))
    resumed.restore(*load_checkpoint(path))
    again = _steps(resumed, 4)
    assert [i["dt"] for i in again] == [i["dt"] for i in ahead]
    np.testing.assert_array_equal(resumed.state.position, whole.state.position)
    np.testing.assert_array_equal(resumed.state.velocity, whole.state.velocity)


def test_time_keys_defaults_and_bounds():
    sim_settings = column_scene(40).settings["time"]
    assert sim_settings["max_retries"] == 8 and sim_settings["retry_growth"] == 1.25
    base = column_scene(40).settings
    for key, value in (("max_retries", -1), ("max_retries", 31), ("retry_growth", 0.9),
                       ("retry_growth", 5.0)):
        data = {"simulation": {"dimension": 2, "particle_radius": 0.01},
                "materials": [{"name": "water", "density": 1000.0}],
                "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [0.1, 0.1]}],
                "time": {key: value}}
        with pytest.raises(SceneError, match=key):
            Scene.from_dict(data)
    assert base["time"]["mode"] == "cfl"
    fixed = Scene.from_dict({"simulation": {"dimension": 2, "particle_radius": 0.01},
                             "materials": [{"name": "water", "density": 1000.0}],
                             "fluid_blocks": [{"material": "water", "min": [0.0, 0.0],
                                               "max": [0.1, 0.1]}],
                             "time": {"mode": "fixed", "dt": 1e-3}})
    assert Simulation(fixed).max_retries == 0  # a fixed step is never changed
