"""``multisph export``: PLY frames (plyfile), the VTKHDF series (VTK's reader) and statistics."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import plyfile
import pytest
import pyvista as pv
import trimesh

from multisph import cli
from multisph.io import read_vtp
from multisph.post.export import export_run, write_ply, write_vtkhdf
from multisph.post.results import load_run


def _vector_names(fields: dict[str, np.ndarray]) -> list[str]:
    names = []
    for name, arr in fields.items():
        names += [name] if arr.ndim == 1 else [f"{name}_{c}" for c in "xyz"[: arr.shape[1]]]
    return names


@pytest.mark.parametrize("which", ["run_2d", "run_3d"])
def test_ply_frames_read_back(which: str, request, tmp_path: Path) -> None:
    run_dir = request.getfixturevalue(which)
    result = export_run(run_dir, "ply", tmp_path)
    run = load_run(run_dir)
    assert len(result.files) == len(run.frames)
    for frame, path in zip(run.frames, result.files, strict=True):
        ply = plyfile.PlyData.read(str(path))
        assert ply.header.startswith("ply\nformat binary_little_endian 1.0")
        vertex = ply["vertex"]
        points, fields = run.read(frame)
        assert vertex.count == len(points) > 0
        assert [p.name for p in vertex.properties] == ["x", "y", "z", *_vector_names(fields)]
        xyz = np.c_[vertex["x"], vertex["y"], vertex["z"]]
        np.testing.assert_array_equal(xyz[:, : run.dim], points)
        for name, arr in fields.items():
            if arr.ndim == 1:
                np.testing.assert_array_equal(vertex[name], arr)
            else:
                for k, c in enumerate("xyz"[: arr.shape[1]]):
                    np.testing.assert_array_equal(vertex[f"{name}_{c}"], arr[:, k])
        assert vertex["particle_id"].dtype.kind == "i"  # int64 ids fit PLY's int


def test_ply_mesh_with_faces(tmp_path: Path) -> None:
    box = trimesh.creation.box()
    write_ply(tmp_path / "box.ply", box.vertices, {"nx": box.vertex_normals[:, 0]},
              faces=box.faces)
    ply = plyfile.PlyData.read(str(tmp_path / "box.ply"))
    assert ply["vertex"].count == 8 and ply["face"].count == 12
    back = trimesh.load(tmp_path / "box.ply", process=False)
    assert back.is_watertight and back.volume == pytest.approx(1.0)


def _hdf_reader(path: Path):
    from vtkmodules.vtkIOHDF import vtkHDFReader

    reader = vtkHDFReader()
    reader.SetFileName(str(path))
    reader.UpdateInformation()
    return reader


def test_vtkhdf_series_reads_back_in_vtk(run_3d: Path, tmp_path: Path) -> None:
    assert cli.main(["export", str(run_3d), "--format", "vtkhdf", "--out", str(tmp_path)]) == 0
    path = tmp_path / "tiny3d.vtkhdf"
    run = load_run(run_3d)
    reader = _hdf_reader(path)
    assert reader.GetNumberOfSteps() == len(run.frames)
    for step, frame in enumerate(run.frames):
        reader.SetStep(step)
        reader.Update()
        mesh = pv.wrap(reader.GetOutput())
        points, fields = read_vtp(frame.path)
        assert mesh.n_points == len(points) and mesh.n_cells == len(points)
        np.testing.assert_array_equal(mesh.points, points)
        assert sorted(mesh.point_data.keys()) == sorted(fields)
        for name, arr in fields.items():
            np.testing.assert_array_equal(mesh.point_data[name], arr)
    assert pv.read(path).n_points == len(read_vtp(run.frames[0].path)[0])


def test_vtkhdf_with_changing_particle_counts(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    steps = [(0.1 * i, rng.random((n, 3)), {"p": rng.random(n), "v": rng.random((n, 3))})
             for i, n in enumerate([7, 5, 0, 9])]
    assert write_vtkhdf(tmp_path / "s.vtkhdf", iter(steps)) == 4
    reader = _hdf_reader(tmp_path / "s.vtkhdf")
    for step, (_, points, fields) in enumerate(steps):
        reader.SetStep(step)
        reader.Update()
        mesh = pv.wrap(reader.GetOutput())
        assert mesh.n_points == len(points)
        if len(points):
            np.testing.assert_array_equal(mesh.points, points)
            np.testing.assert_array_equal(mesh.point_data["v"], fields["v"])


def test_statistics_csv(run_2d: Path, tmp_path: Path) -> None:
    result = export_run(run_2d, "csv", tmp_path)
    with open(result.files[0], newline="") as fh:
        rows = list(csv.DictReader(fh))
    run = load_run(run_2d)
    assert len(rows) == len(run.frames)
    with open(run_2d / "log.csv", newline="") as fh:
        log = list(csv.DictReader(fh))
    from multisph.kernels import lattice_volume

    volume = lattice_volume(0.04, 0.08, "cubic_spline", 2)
    for row, line in zip(rows, log, strict=True):
        assert float(row["time"]) == float(line["time"])
        assert float(row["dt"]) == float(line["dt"])
        assert int(row["particles_water"]) == 25 and int(row["particles_oil"]) == 6
        assert float(row["volume_water"]) == pytest.approx(25 * volume)
        assert float(row["total_energy"]) == pytest.approx(
            float(row["kinetic_energy"]) + float(row["potential_energy"]))
    assert float(rows[0]["kinetic_energy"]) == 0.0 and float(rows[-1]["kinetic_energy"]) > 0.0


def test_export_errors(run_2d: Path, capsys) -> None:
    assert cli.main(["export", str(run_2d), "--format", "surface"]) == 2
    assert "3D runs" in capsys.readouterr().err
    assert cli.main(["export", str(run_2d), "--format", "gltf"]) == 2


def test_a_mixtures_statistics_count_its_phases_by_volume(tmp_path: Path) -> None:
    """A block of a 30 / 70 water-oil mixture: every particle is labelled oil (its largest
    fraction), but statistics.csv counts 0.3 and 0.7 of the particles in each phase."""
    from multisph import Scene
    from multisph.runner import run_scene

    scene = Scene.from_dict({
        "name": "mix", "simulation": {"dimension": 2, "particle_radius": 0.01,
                                      "end_time": 0.02},
        "output": {"fps": 100.0},
        "mixture": {"model": "ren2014"}, "multiphase": {"formulation": "standard"},
        "pressure": {"solver": "wcsph", "sound_speed": 20.0},
        "materials": [{"name": "water", "density": 1000.0}, {"name": "oil", "density": 800.0}],
        "fluid_blocks": [{"material": "oil", "min": [0, 0], "max": [0.1, 0.1],
                          "fractions": {"water": 0.3, "oil": 0.7}}],
        "boundaries": [{"type": "box", "min": [0, 0], "max": [0.1, 0.2]}]})
    run_scene(scene, tmp_path / "run", progress=False)
    result = export_run(tmp_path / "run", "csv", tmp_path / "csv")
    with open(result.files[0], newline="") as fh:
        first = next(csv.DictReader(fh))
    assert float(first["particles_water"]) == pytest.approx(0.3 * 25)
    assert float(first["particles_oil"]) == pytest.approx(0.7 * 25)
