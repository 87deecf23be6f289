"""``multisph render``: PNG frames and MP4 movies of tiny 2D and 3D runs, and the 3D fallback."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as iio
import numpy as np
import pytest

from multisph import cli
from multisph.io import read_vtp, write_vtp
from multisph.post import render
from multisph.post.results import ResultsError, load_run


def _movie_frames(path: Path) -> tuple[int, tuple[int, int]]:
    reader = iio.get_reader(path, format="FFMPEG")
    try:
        return reader.count_frames(), tuple(reader.get_meta_data()["size"])
    finally:
        reader.close()


def test_read_vtp_reads_what_write_vtp_wrote(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    for dim, n in ((2, 17), (3, 9), (3, 0)):
        pts = rng.random((n, dim)).astype(np.float32)
        fields = {"velocity": rng.random((n, dim)), "speed": rng.random(n),
                  "material": rng.integers(0, 3, n).astype(np.int32),
                  "particle_id": np.arange(n, dtype=np.int64)}
        write_vtp(tmp_path / "f.vtp", pts, fields)
        points, back = read_vtp(tmp_path / "f.vtp")
        assert points.shape == (n, 3) and points.dtype == np.float32
        np.testing.assert_array_equal(points[:, :dim], pts)
        assert list(back) == list(fields)
        for name, values in fields.items():
            assert back[name].dtype == values.dtype
            np.testing.assert_array_equal(back[name][..., :dim] if values.ndim == 2
                                          else back[name], values)


def test_read_vtp_refuses_other_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.vtp"
    bad.write_text("<VTKFile type='UnstructuredGrid'></VTKFile>")
    with pytest.raises(ValueError, match="not a VTK PolyData"):
        read_vtp(bad)


def test_render_2d_frames_and_movie(run_2d: Path, tmp_path: Path, check_picture) -> None:
    frames = load_run(run_2d).frames
    result = render.render_run(run_2d, "speed", tmp_path / "speed")
    assert result.backend == "matplotlib" and len(result.frames) == len(frames) == 6
    for png in result.frames:
        check_picture(png)
    assert result.movie == tmp_path / "speed" / "tiny_2d_speed.mp4"
    count, size = _movie_frames(result.movie)
    assert count == len(frames) and size == (800, 600)
    lo, hi = result.value_range
    assert lo == 0.0 and hi > 0.0  # one scale for the whole series, from rest to the fastest


def test_render_2d_material_pressure_density_components(run_2d: Path, tmp_path: Path,
                                                        check_picture) -> None:
    for name in ("material", "pressure", "density", "velocity_y", "particle_id"):
        result = render.render_run(run_2d, name, tmp_path / name, movie=False, every=5)
        assert [p.name for p in result.frames] == ["frame_00000.png", "frame_00005.png"]
        check_picture(result.frames[-1])
        assert result.movie is None
    img = check_picture(tmp_path / "material" / "frame_00005.png")[..., :3]
    # Both materials' categorical colours are on the picture (tab10 blue and orange).
    for colour in ((0x1F, 0x77, 0xB4), (0xFF, 0x7F, 0x0E)):
        close = np.all(np.abs(img * 255 - np.array(colour)) < 6, axis=-1)
        assert close.sum() > 200, colour


def test_cli_render_to_an_mp4_file(run_2d: Path, tmp_path: Path, capsys) -> None:
    movie = tmp_path / "movies" / "density.mp4"
    assert cli.main(["render", str(run_2d), "--field", "density", "--out", str(movie),
                     "--every", "2", "--fps", "10"]) == 0
    assert "rendered 4 frames of density" in capsys.readouterr().out
    assert _movie_frames(movie)[0] == 4  # frames 0, 2, 4 and the last
    assert len(list((tmp_path / "movies" / "density_frames").glob("frame_*.png"))) == 4


def test_cli_render_errors(run_2d: Path, tmp_path: Path, capsys) -> None:
    assert cli.main(["render", str(run_2d), "--field", "temperature"]) == 2
    err = capsys.readouterr().err
    assert "no point field 'temperature'" in err and "speed" in err and "velocity_x" in err
    assert cli.main(["render", str(tmp_path / "nothing")]) == 2
    assert "is not a directory" in capsys.readouterr().err
    assert cli.main(["render", str(tmp_path)]) == 2
    assert "no .pvd frame index" in capsys.readouterr().err
    with pytest.raises(ResultsError):
        render.render_run(run_2d, "speed", tmp_path / "x", backend="pyvista")


def test_run_with_render_flag(tmp_path: Path, capsys) -> None:
    scene = tmp_path / "s.toml"
    scene.write_text(
        'name = "flagged"\n[simulation]\ndimension = 2\nparticle_radius = 0.02\n'
        'end_time = 0.02\n[output]\nfps = 100.0\n[[materials]]\nname = "water"\n'
        'density = 1000.0\n[[fluid_blocks]]\nmaterial = "water"\nmin = [0.0, 0.0]\n'
        'max = [0.2, 0.2]\n[[boundaries]]\ntype = "box"\nmin = [0.0, 0.0]\nmax = [0.4, 0.4]\n')
    out = tmp_path / "run"
    assert cli.main(["run", str(scene), "--out", str(out), "--no-progress", "--render"]) == 0
    assert "rendered 3 frames of speed" in capsys.readouterr().out
    assert len(list((out / "render" / "speed").glob("frame_*.png"))) == 3
    assert _movie_frames(out / "render" / "flagged_speed.mp4")[0] == 3
    # rendered while it ran: one live picture per frame, written as the frames came
    live = sorted((out / "render" / "live").glob("frame_*.png"))
    assert [p.name for p in live] == [f"frame_{i:05d}.png" for i in range(3)]
    assert all(p.stat().st_mtime <= (out / "render" / "flagged_speed.mp4").stat().st_mtime
               for p in live)


def test_render_3d_pyvista(run_3d: Path, tmp_path: Path, check_picture) -> None:
    ok, reason = render.probe_pyvista()
    if not ok:
        pytest.skip(f"no off-screen OpenGL here: {reason}")
    result = render.render_run(run_3d, "speed", tmp_path, every=5, backend="pyvista")
    assert result.backend == "pyvista" and len(result.frames) == 2
    for png in result.frames:
        check_picture(png)
    assert _movie_frames(result.movie)[0] == 2
    surf = render.render_run(run_3d, "material", tmp_path / "s", every=5, movie=False,
                             surface=True)
    check_picture(surf.frames[-1])


@pytest.fixture
def no_opengl(monkeypatch):
    """Make the pyvista probe fail the way it does without OpenGL: the subprocess dies."""
    monkeypatch.setattr(render, "_PROBE_CODE", "import os; os.abort()")
    monkeypatch.setattr(render, "_probe_cache", None)
    monkeypatch.delenv(render.NO_OPENGL_ENV, raising=False)


def test_3d_without_opengl_falls_back_with_one_line(no_opengl, run_3d: Path, tmp_path: Path,
                                                    capsys, check_picture) -> None:
    ok, reason = render.probe_pyvista()
    assert not ok and "killed by signal" in reason
    result = render.render_run(run_3d, "pressure", tmp_path, every=5)
    assert result.backend == "matplotlib"
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1
    assert "pyvista is unavailable" in lines[0] and "matplotlib x-y projection" in lines[0]
    for png in result.frames:
        check_picture(png)
    assert _movie_frames(result.movie)[0] == 2
    surf = render.render_run(run_3d, "speed", tmp_path / "s", every=5, movie=False, surface=True)
    check_picture(surf.frames[-1])


def test_3d_pyvista_demanded_without_opengl_is_a_clear_error(no_opengl, run_3d: Path,
                                                             tmp_path: Path, capsys) -> None:
    assert cli.main(["render", str(run_3d), "--backend", "pyvista", "--out",
                     str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert err.startswith("multisph: error: 3D rendering with pyvista needs OpenGL")
    assert "--backend matplotlib" in err
    assert not list(tmp_path.glob("*.mp4"))


def test_no_opengl_environment_variable(monkeypatch) -> None:
    monkeypatch.setenv(render.NO_OPENGL_ENV, "1")
    assert render.probe_pyvista() == (False, f"{render.NO_OPENGL_ENV} is set")
