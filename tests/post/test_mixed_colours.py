"""Volume fractions are drawn as the phases' colours mixed by fraction (issue 4)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
from matplotlib.colors import to_rgb

from multisph.io import PvdIndex, write_vtp
from multisph.post.picture import CATEGORY_COLORS
from multisph.post.render import mixed_colors, render_run


def test_mixed_colors_weights_the_palette():
    c0, c1 = np.array(to_rgb(CATEGORY_COLORS[0])), np.array(to_rgb(CATEGORY_COLORS[1]))
    rgb = mixed_colors(np.array([[1.0, 0.0], [0.0, 1.0], [0.25, 0.75], [2.0, 2.0], [0.0, 0.0]]))
    np.testing.assert_allclose(rgb[0], c0)
    np.testing.assert_allclose(rgb[1], c1)
    np.testing.assert_allclose(rgb[2], 0.25 * c0 + 0.75 * c1)
    np.testing.assert_allclose(rgb[3], 0.5 * (c0 + c1))  # normalised
    np.testing.assert_allclose(rgb[4], 0.5 * (c0 + c1))  # no information: equal weights


def test_render_volume_fractions(tmp_path: Path):
    run = tmp_path / "run"
    (run / "frames").mkdir(parents=True)
    points = np.array([[0.2, 0.5], [0.5, 0.5], [0.8, 0.5]])
    fractions = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]])
    write_vtp(run / "frames" / "frame_00000.vtp", points,
              {"volume_fraction": fractions, "speed": np.zeros(3)})
    pvd = PvdIndex(run / "mix.pvd")
    pvd.add(0.0, "frames/frame_00000.vtp")
    result = render_run(run, "volume_fraction", tmp_path / "out", movie=False)
    image = mpimg.imread(result.frames[0])[..., :3]
    pixels = image.reshape(-1, 3)
    for expected in mixed_colors(fractions):
        distance = np.min(np.abs(pixels - expected).max(axis=1))
        assert distance < 2.0 / 255.0, (expected, distance)
