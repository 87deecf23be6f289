"""Morton cuts of the grid's cells (multisph.parallel.decomposition), without MPI."""

from __future__ import annotations

import numpy as np

from multisph.neighbors import build_cells, make_grid
from multisph.parallel.decomposition import (
    cell_coordinates,
    equal_cuts,
    halo_targets,
    morton_keys,
    owners,
)


def _grid(periodic=(False, False)):
    return make_grid(np.zeros(2), np.array([1.0, 0.5]), 0.05, periodic)


def test_morton_keys_interleave_the_coordinates():
    coords = np.array([[0, 0, 0], [0, 0, 1], [0, 1, 0], [1, 0, 0], [1, 1, 1], [2, 0, 0]])
    assert morton_keys(coords).tolist() == [0, 1, 2, 4, 7, 32]


def test_cell_coordinates_invert_the_grid_numbering():
    grid = _grid()
    points = np.random.default_rng(1).uniform([0, 0], [1.0, 0.5], (200, 2))
    cells = build_cells(points, grid)[0]
    coords = cell_coordinates(cells, grid)
    expected = np.floor(points / 0.05).astype(int)
    np.testing.assert_array_equal(coords[:, :2], expected)
    assert np.all(coords[:, 2] == 0)


def test_equal_cuts_share_the_particles_within_a_cell():
    rng = np.random.default_rng(2)
    keys = rng.choice(10_000, size=800, replace=False).astype(np.uint64)
    counts = rng.integers(1, 9, size=800)
    for parts in (2, 3, 4, 7):
        piece = owners(keys, equal_cuts(keys, counts, parts))
        sizes = np.bincount(piece, weights=counts, minlength=parts)
        assert sizes.sum() == counts.sum()
        assert np.max(np.abs(sizes - counts.sum() / parts)) <= counts.max()  # one cell


def test_halo_targets_reach_depth_cells_and_wrap_periodic_axes():
    grid = _grid((True, False))  # 20 x 10 cells, periodic along x
    cells = np.arange(200)
    coords = cell_coordinates(cells, grid)
    keys = morton_keys(coords)
    cuts = equal_cuts(keys, np.ones(200, dtype=int), 2)
    piece = owners(keys, cuts)
    need = halo_targets(cells[piece == 0], grid, cuts, 0, depth=2)
    assert not need[:, 0].any()
    # brute force: a cell of piece 0 is needed by piece 1 when a piece-1 cell lies within
    # two cells (x wrapped)
    mine, theirs = coords[piece == 0], coords[piece == 1]
    dx = np.abs(mine[:, None, 0] - theirs[None, :, 0])
    dx = np.minimum(dx, 20 - dx)
    dy = np.abs(mine[:, None, 1] - theirs[None, :, 1])
    expected = np.any((dx <= 2) & (dy <= 2), axis=1)
    np.testing.assert_array_equal(need[:, 1], expected)
    assert expected.any() and not expected.all()


def test_exact_sum_is_correctly_rounded_and_independent_of_order():
    """multisph.parallel.reduction: the sum of terms over 60 orders of magnitude equals
    math.fsum (correctly rounded) for every order and every split into pieces, where NumPy's
    pairwise sum changes with the order."""
    import math

    from multisph.parallel.reduction import accumulate, bins_value, exact_sum, new_bins

    rng = np.random.default_rng(3)
    x = rng.standard_normal(20_000) * np.exp(rng.uniform(-70, 70, 20_000))
    assert exact_sum(x) == math.fsum(x)
    shuffled = x[rng.permutation(x.size)]
    assert exact_sum(shuffled) == exact_sum(x)
    assert float(np.sum(shuffled)) != float(np.sum(x))  # the plain sum does depend on it
    bins = new_bins()
    for piece in np.array_split(shuffled, 7):  # pieces' bins add up to the whole's
        part = new_bins()
        accumulate(piece, part)
        bins += part
    assert bins_value(bins) == math.fsum(x)
    assert exact_sum(np.array([0.1, 0.2, 0.3])) == math.fsum([0.1, 0.2, 0.3])
    assert math.isnan(exact_sum(np.array([1.0, np.nan])))
