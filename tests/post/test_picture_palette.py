"""Materials' own colours (``[[materials]] color``) are the colours of the material picture."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np

from multisph.post.picture import CATEGORY_COLORS, category_color, write_picture


def test_category_color_uses_the_palette_and_falls_back():
    assert category_color(0, [[1.0, 0.0, 0.0], None]) == "#ff0000"
    assert category_color(1, [[1.0, 0.0, 0.0], None]) == CATEGORY_COLORS[1]
    assert category_color(3, None) == CATEGORY_COLORS[3]


def test_material_picture_is_drawn_in_material_colours(tmp_path):
    x = np.stack(np.meshgrid(np.linspace(0, 1, 30), np.linspace(0, 1, 30)), -1).reshape(-1, 2)
    material = (x[:, 0] > 0.5).astype(np.int32)
    path = tmp_path / "p.png"
    write_picture(path, x, material, field_name="material", title="t",
                  categories=["a", "b"], palette=[[0.0, 0.8, 0.0], [0.8, 0.0, 0.8]])
    image = iio.imread(path)[..., :3].reshape(-1, 3).astype(int)
    def share(rgb):
        return np.mean(np.all(np.abs(image - np.array(rgb)) <= 3, axis=1))
    assert share([0, 204, 0]) > 0.01 and share([204, 0, 204]) > 0.01
    # the default categorical colours are not used
    assert share([31, 119, 180]) < 0.001
