"""Boundary sampling: box walls, obstacles, spheres and triangle meshes (Akinci et al. 2012)."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from multisph import Scene, Simulation
from multisph.boundary.shapes import box_container, box_obstacle, mesh_surface, sphere


def test_box_container_is_the_lattice_shell():
    points, normal, depth = box_container([0, 0, 0], [1.0, 0.6, 0.4], 0.05, layers=2)
    # (20 + 4)(12 + 4)(8 + 4) lattice sites minus the 20 x 12 x 8 inside
    assert len(points) == 24 * 16 * 12 - 20 * 12 * 8
    assert len(np.unique(np.round(points, 9), axis=0)) == len(points)
    assert np.all(depth > 0) and np.all(depth < 2 * 0.05)
    # normals point back into the box: one step along them reduces the distance to it
    inside = (points + normal * depth[:, None] * 1.0001)
    clamp = np.clip(inside, [0, 0, 0], [1.0, 0.6, 0.4])
    outside_before = np.linalg.norm(points - np.clip(points, [0, 0, 0], [1.0, 0.6, 0.4]), axis=1)
    assert np.all(np.linalg.norm(inside - clamp, axis=1) < outside_before)


def test_obstacle_and_sphere_depths():
    points, normal, depth = box_obstacle([0, 0], [0.5, 0.3], 0.05, layers=2)
    assert np.all((points > 0) & (points < [0.5, 0.3]))
    assert np.all(depth < 2 * 0.05)
    points, normal, depth = sphere([0, 0, 0], 0.3, 0.05, layers=1)
    radius = np.linalg.norm(points, axis=1)
    np.testing.assert_allclose(radius, 0.3 - 0.025)
    # about one particle per spacing^2 of the shell's area
    assert abs(len(points) / (4 * np.pi * 0.275**2 / 0.05**2) - 1) < 0.02
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0)


def test_mesh_surface_sampling(tmp_path):
    path = tmp_path / "box.obj"
    trimesh.creation.box(extents=(1.0, 0.6, 0.4)).export(path)
    points, normal, depth = mesh_surface(path, 0.05, translation=(0.5, 0.3, 0.2))
    box = trimesh.creation.box(extents=(1.0, 0.6, 0.4))
    box.apply_translation((0.5, 0.3, 0.2))
    # on the surface: on every particle one coordinate sits on a face of the box
    to_face = np.minimum(np.abs(points), np.abs(points - [1.0, 0.6, 0.4])).min(axis=1)
    assert np.max(to_face) < 1e-9
    assert np.all((points > -1e-9) & (points < np.array([1.0, 0.6, 0.4]) + 1e-9))
    gaps, _ = cKDTree(points).query(points, k=2)
    assert np.min(gaps[:, 1]) >= 0.6 * 0.05 - 1e-12  # none closer than the rejection radius
    # no holes: every point of the surface has a particle within 1.2 spacings
    probe, _ = trimesh.sample.sample_surface(box, 20000, seed=1)
    hole, _ = cKDTree(points).query(probe)
    assert hole.max() < 1.2 * 0.05, hole.max()


def test_fluid_stays_inside_a_mesh_container(tmp_path):
    path = tmp_path / "tank.obj"
    trimesh.creation.box(extents=(0.4, 0.4, 0.4)).export(path)
    scene = Scene.from_dict({
        "simulation": {"dimension": 3, "particle_radius": 0.02, "end_time": 0.3},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0.04, 0.04, 0.04],
                          "max": [0.2, 0.24, 0.36]}],
        "boundaries": [{"type": "mesh", "file": str(path), "translation": [0.2, 0.2, 0.2]}],
    }, source=str(tmp_path / "scene.toml"))
    sim = Simulation(scene)
    count = sim.state.count
    sim.run_until(0.3)
    x = sim.state.position
    assert sim.state.count == count and sim.removed_count == 0
    assert np.all((x > -0.01) & (x < 0.41)), (x.min(axis=0), x.max(axis=0))
