"""The Python API by name: fields of the particles, material names, frames written from a
script, and the example script that uses them."""

import runpy
import sys

import numpy as np
import pytest

from multisph import Scene, Simulation
from multisph.io.vtk import read_vtp


def two_fluids(mixture: bool = False) -> Simulation:
    scene = {"name": "api", "simulation": {"dimension": 2, "particle_radius": 0.01},
             "materials": [{"name": "water", "density": 1000.0},
                           {"name": "oil", "density": 800.0}],
             "fluid_blocks": [{"material": "water", "min": [0, 0], "max": [0.1, 0.05]},
                              {"material": "oil", "min": [0, 0.05], "max": [0.1, 0.1]}],
             "boundaries": [{"type": "box", "min": [0, 0], "max": [0.1, 0.2]}]}
    if mixture:
        scene.update(mixture={"model": "ren2014"}, multiphase={"formulation": "standard"},
                     pressure={"solver": "wcsph", "sound_speed": 20.0})
    return Simulation(Scene.from_dict(scene))


def test_fields_by_name_are_copies_of_the_frames_fields():
    sim = two_fluids()
    assert sim.scene.material_names == ["water", "oil"]
    speed = sim.field("speed")
    assert speed.shape == (sim.state.count,)
    position = sim.field("position")
    position[:] = 0.0  # a copy: the state keeps its positions
    assert np.abs(sim.state.position).max() > 0.0
    oil = sim.field("material") == sim.scene.material_names.index("oil")
    assert np.all(sim.field("position")[oil, 1] > 0.05)
    with pytest.raises(KeyError, match="no particle field 'temprature'.*pressure"):
        sim.field("temprature")
    with pytest.raises(KeyError, match="no column per material"):
        sim.field("density", phase="oil")


def test_a_mixtures_fraction_of_one_phase_by_its_name():
    sim = two_fluids(mixture=True)
    oil = sim.field("volume_fraction", phase="oil")
    material = sim.field("material")
    assert np.allclose(oil[material == 1], 1.0) and np.allclose(oil[material == 0], 0.0)
    with pytest.raises(KeyError, match="no material 'air'.*water, oil"):
        sim.field("volume_fraction", phase="air")


def test_write_frame_writes_what_a_run_frame_holds(tmp_path):
    sim = two_fluids()
    sim.step()
    sim.write_frame(tmp_path / "now.vtp")
    points, data = read_vtp(tmp_path / "now.vtp")
    assert np.allclose(points[:, :2], sim.state.position)
    assert np.allclose(data["pressure"], sim.field("pressure"))
    assert set(sim.point_fields()) <= set(data)


def test_the_python_example_runs_and_writes_its_picture(tmp_path, monkeypatch):
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "python_api.py"
    monkeypatch.setattr(sys, "argv", [str(script), "--out", str(tmp_path), "--until", "0.02"])
    runpy.run_path(str(script), run_name="__main__")
    assert (tmp_path / "pressure.png").stat().st_size > 1000
    assert (tmp_path / "last.vtp").is_file()
