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
