"""Liquid surfaces: closed meshes whose volume matches the fluid's."""

from __future__ import annotations

import numpy as np
import plyfile
import trimesh

from multisph import cli
from multisph.post.results import load_run
from multisph.post.surface import reconstruct_surface, reconstruct_surfaces


def _check_closed(mesh: trimesh.Trimesh, volume: float, tolerance: float) -> float:
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0.0  # outward faces
    error = mesh.volume / volume - 1.0
    assert abs(error) < tolerance, f"surface volume {mesh.volume:.6g} vs {volume:.6g}"
    return error


def test_resting_box_surface_is_closed_with_the_fluid_volume(resting_box, tmp_path) -> None:
    run_dir, scene = resting_box
    assert cli.main(["export", str(run_dir), "--format", "surface", "--out", str(tmp_path)]) == 0
    fluid_volume = scene.fluid_count() * scene.particle_volume
    run = load_run(run_dir)
    files = sorted((tmp_path / "surface").glob("*.obj"))
    assert [f.name for f in files] == [f"frame_{f.index:05d}_water.obj" for f in run.frames]
    for path in files:
        mesh = trimesh.load(path, process=True)
        _check_closed(mesh, fluid_volume, 0.05)  # measured: -2.4 %, -2.2 %, -1.2 %
        # Vertex normals point outwards, away from the block's centre.
        normals = np.asarray(trimesh.load(path, process=False).vertex_normals)
        outward = np.einsum("ij,ij->i", normals, mesh.vertices - mesh.centroid) > 0
        assert outward.mean() > 0.99
    assert cli.main(["export", str(run_dir), "--format", "surface", "--surface-format", "ply",
                     "--out", str(tmp_path / "p"), "--every", "10"]) == 0
    ply_files = sorted((tmp_path / "p" / "surface").glob("*.ply"))
    assert len(ply_files) == 2
    ply = plyfile.PlyData.read(str(ply_files[-1]))
    assert [p.name for p in ply["vertex"].properties] == ["x", "y", "z", "nx", "ny", "nz"]
    _check_closed(trimesh.load(ply_files[-1]), fluid_volume, 0.05)


def test_two_fluids_get_one_surface_each() -> None:
    r, d = 0.01, 0.02
    axis = (np.arange(10) + 0.5) * d
    block = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    points = np.concatenate([block, block + [0.3, 0.0, 0.0]])
    material = np.repeat([0, 1], len(block))
    surfaces = reconstruct_surfaces(points, material, r)
    assert sorted(surfaces) == [0, 1]
    from multisph.kernels import lattice_volume

    volume = len(block) * lattice_volume(d, 4 * r, "cubic_spline", 3)
    for code, surface in surfaces.items():
        mesh = trimesh.Trimesh(surface.vertices, surface.faces)
        _check_closed(mesh, volume, 0.05)
        assert abs(surface.volume - mesh.volume) < 1e-12
        assert (mesh.bounds[0][0] > 0.25) == (code == 1)


def test_empty_and_sparse_inputs() -> None:
    assert len(reconstruct_surface(np.zeros((0, 3)), 0.01).faces) == 0
    lone = reconstruct_surface(np.zeros((1, 3)), 0.01)  # one particle: c < 1/2 everywhere
    assert len(lone.faces) == 0 and lone.volume == 0.0

