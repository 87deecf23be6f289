"""Tests for PNG snapshots."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from multisph.post.picture import write_picture


def _check_png(path: Path) -> None:
    assert path.is_file()
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    assert float(img[..., :3].std()) > 0.0


def test_picture_2d_with_boundary(tmp_path: Path) -> None:
    xy = np.mgrid[0:1:0.02, 0:0.5:0.02].reshape(2, -1).T
    wall = np.c_[np.linspace(-0.1, 1.1, 80), np.full(80, -0.04)]
    path = tmp_path / "frame.png"
    write_picture(
        path,
        xy,
        xy[:, 1],
        field_name="y",
        title="2D",
        boundary_points=wall,
        bounds=((-0.2, -0.2), (1.2, 1.0)),
    )
    _check_png(path)
    assert not list(tmp_path.glob("*.tmp"))


def test_picture_3d_projection(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    pts = rng.random((3000, 3))
    wall = rng.random((500, 3)) * [1.0, 0.05, 1.0]
    path = tmp_path / "frame3d.png"
    write_picture(path, pts, pts[:, 2], field_name="z", title="3D", boundary_points=wall)
    _check_png(path)


def test_picture_degenerate_inputs(tmp_path: Path) -> None:
    write_picture(
        tmp_path / "empty.png", np.zeros((0, 2)), np.zeros(0), field_name="p", title="empty"
    )
    assert (tmp_path / "empty.png").is_file()
    write_picture(tmp_path / "one.png", np.zeros((1, 2)), np.ones(1), field_name="p", title="one")
    _check_png(tmp_path / "one.png")
    with pytest.raises(ValueError):
        write_picture(
            tmp_path / "bad.png", np.zeros((3, 2)), np.zeros(2), field_name="p", title="bad"
        )
    assert not (tmp_path / "bad.png").exists()


def test_colour_bars_carry_the_unit_and_plain_numbers_for_a_nearly_constant_field():
    """A temperature of 400 K with round-off noise: the bar reads 400 [K], not an offset
    "1e-10+4e2", and its range opens to +-0.5 K."""
    from multisph.post.picture import picture_figure

    rng = np.random.default_rng(0)
    points = rng.uniform(0.0, 1.0, (50, 2))
    values = 400.0 + 1e-10 * rng.standard_normal(50)
    fig = picture_figure(points, values, field_name="temperature", title="t")
    bar_axes = fig.axes[-1]
    fig.canvas.draw()
    assert bar_axes.get_ylabel() == "temperature [K]"
    assert bar_axes.yaxis.get_offset_text().get_text() == ""
    low, high = bar_axes.get_ylim()
    assert low == pytest.approx(399.5) and high == pytest.approx(400.5)


def test_a_3d_projection_draws_an_obstacle_in_front_of_the_fluid_behind_it():
    """Without pyvista, 3D pictures project along z: an obstacle inside the tank (not its
    walls) is drawn in depth order with the fluid, so fluid behind it does not cover it (all
    fluid after all boundary points hid the dam break's sphere)."""
    from multisph.post.picture import picture_figure

    axis = np.linspace(0.0, 1.0, 11)
    walls = np.array([[x, y, z] for x in axis for y in axis for z in (0.0, 1.0)])
    u, v = np.meshgrid(np.linspace(0, np.pi, 12), np.linspace(0, 2 * np.pi, 24))
    sphere = np.stack([0.5 + 0.2 * np.sin(u) * np.cos(v), 0.5 + 0.2 * np.sin(u) * np.sin(v),
                       0.6 + 0.2 * np.cos(u)], axis=-1).reshape(-1, 3)
    grid = np.linspace(0.05, 0.95, 19)
    fluid = np.array([[x, y, z] for x in grid for y in grid for z in (0.1, 0.2)])  # behind
    fig = picture_figure(fluid, fluid[:, 0], field_name="speed", title="t",
                         boundary_points=np.concatenate([walls, sphere]))
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)
    obstacle = np.all(np.abs(rgb - 89) <= 3, axis=-1)
    assert obstacle.sum() > 500
