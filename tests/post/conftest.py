"""Tiny runs shared by the rendering, export, surface and report tests (each runs once)."""

from __future__ import annotations

import copy
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from multisph.runner import run_scene
from multisph.scene import Scene

# 2D: two materials, 25 + 6 particles, 6 frames.
SCENE_2D = {
    "name": "tiny 2d",
    "simulation": {"dimension": 2, "particle_radius": 0.02, "end_time": 0.05},
    "output": {"fps": 100.0, "picture_field": "speed"},
    "materials": [{"name": "water", "density": 1000.0}, {"name": "oil", "density": 800.0}],
    "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [0.2, 0.2]},
                     {"material": "oil", "min": [0.2, 0.0], "max": [0.28, 0.12]}],
    "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [0.4, 0.4]}],
}
# 3D: 125 particles, 6 frames.
SCENE_3D = {
    "name": "tiny3d",
    "simulation": {"dimension": 3, "particle_radius": 0.03, "end_time": 0.05},
    "output": {"fps": 100.0},
    "materials": [{"name": "water", "density": 1000.0}],
    "fluid_blocks": [{"material": "water", "min": [0.0, 0.0, 0.0], "max": [0.3, 0.3, 0.3]}],
    "boundaries": [{"type": "box", "min": [0.0, 0.0, 0.0], "max": [0.6, 0.6, 0.4]}],
}
# A 10 x 10 x 10 block of water resting in a tank it fills to 2/3 (lattice walls), 3 frames.
SCENE_RESTING = {
    "name": "resting box",
    "simulation": {"dimension": 3, "particle_radius": 0.01, "end_time": 0.02},
    "time": {"max_dt": 0.002},
    "pressure": {"solver": "dfsph", "max_density_error": 0.01},
    "viscosity": {"method": "xsph", "xsph_factor": 0.05},
    "output": {"fps": 100.0},
    "materials": [{"name": "water", "density": 1000.0}],
    "fluid_blocks": [{"material": "water", "min": [0.0, 0.0, 0.0], "max": [0.2, 0.2, 0.2]}],
    "boundaries": [{"type": "box", "min": [0.0, 0.0, 0.0], "max": [0.2, 0.3, 0.2],
                    "layers": 3, "volume": "lattice"}],
}


def _run(tmp_path_factory, data: dict, name: str) -> Path:
    scene = Scene.from_dict(copy.deepcopy(data), source=f"<{name}>")
    out = tmp_path_factory.mktemp(name)
    run_scene(scene, out, progress=False)
    return out


@pytest.fixture(scope="session")
def run_2d(tmp_path_factory) -> Path:
    return _run(tmp_path_factory, SCENE_2D, "run2d")


@pytest.fixture(scope="session")
def run_3d(tmp_path_factory) -> Path:
    return _run(tmp_path_factory, SCENE_3D, "run3d")


@pytest.fixture(scope="session")
def resting_box(tmp_path_factory) -> tuple[Path, Scene]:
    return _run(tmp_path_factory, SCENE_RESTING, "resting"), Scene.from_dict(
        copy.deepcopy(SCENE_RESTING))


def assert_picture(path: Path) -> np.ndarray:
    """A PNG of a useful size whose pixels are not all the same colour."""
    assert path.is_file(), path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] >= 300 and img.shape[1] >= 400
    rgb = img[..., :3].reshape(-1, 3)
    assert float(rgb.std()) > 0.02
    assert len(np.unique(np.round(rgb * 255).astype(np.uint8), axis=0)) > 20
    return img


@pytest.fixture
def check_picture():
    """:func:`assert_picture`, for the test modules (conftest is not importable)."""
    return assert_picture
