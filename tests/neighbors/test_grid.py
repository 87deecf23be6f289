"""Tests for the uniform-grid neighbourhood search in :mod:`multisph.neighbors.grid`.

Every neighbour list is compared, pair by pair, with a brute-force distance matrix (strict
``r < h``, minimum-image displacements on periodic axes) and, where noted, with
``scipy.spatial.cKDTree``. Inputs are random float64 values, so pairs at a distance of exactly
``h`` have probability zero.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from multisph.kernels import CUBIC_SPLINE, WENDLAND_C2, kernel
from multisph.neighbors.grid import PairBuffers, build_cells, find_neighbors, make_grid

KIND_NAMES = {CUBIC_SPLINE: "cubic_spline", WENDLAND_C2: "wendland_c2"}


# --------------------------------------------------------------------------------- helpers
def _displacements(query: np.ndarray, source: np.ndarray, period: np.ndarray | None):
    """x_i - x_j for all pairs, minimum image on axes with period > 0, in float64."""
    d = query.astype(np.float64)[:, None, :] - source.astype(np.float64)[None, :, :]
    if period is not None:
        for k, p in enumerate(period[: query.shape[1]]):
            if p > 0.0:
                d[..., k] -= p * np.floor(d[..., k] / p + 0.5)
    return d


def _squared_distances(d: np.ndarray) -> np.ndarray:
    r2 = d[..., 0] * d[..., 0]
    for k in range(1, d.shape[-1]):
        r2 = r2 + d[..., k] * d[..., k]
    return r2


def _reference_mask(query, source, h, period=None, exclude_self=False):
    """Brute force: mask[i, j] is True where |x_i - x_j| < h."""
    mask = _squared_distances(_displacements(query, source, period)) < h * h
    if exclude_self:
        n = min(mask.shape)
        mask[np.arange(n), np.arange(n)] = False
    return mask


def _search(query, source, grid, kind=CUBIC_SPLINE, exclude_self=False):
    _, cell_start, order = build_cells(source, grid)
    return find_neighbors(query, source, grid, cell_start, order, kind, exclude_self)


def _pairs(nl, nq: int, ns: int):
    """(rows, cols) of the (possibly gapped) CSR lists after checking their structure and
    uniqueness."""
    start, end = nl.start, nl.end
    assert start.shape == (nq + 1,) and end.shape == (nq,)
    assert start[0] >= 0
    assert np.all(end >= start[:-1]), "a row ends before it starts"
    # rows may sit anywhere in the storage (rows that outgrew their capacity come last), but
    # never overlap and all end within start[n]
    by_start = np.argsort(start[:-1], kind="stable")
    assert np.all(start[:-1][by_start][1:] >= end[by_start][:-1]), "rows overlap"
    assert np.all(end <= start[-1]), "a row ends beyond the storage used"
    assert start[-1] <= nl.index.shape[0] == nl.gradient.shape[0]
    assert nl.index.dtype == np.int32
    np.testing.assert_array_equal(nl.counts(), end - start[:-1])
    rows, cols, _ = nl.pairs()
    assert rows.size == nl.pair_count
    if cols.size:
        assert cols.min() >= 0 and cols.max() < ns
    keys = rows * max(ns, 1) + cols
    assert np.unique(keys).size == keys.size, "a pair is listed more than once"
    return rows, cols


def _grad(nl):
    return nl.pairs()[2]


def _found_mask(nl, nq: int, ns: int) -> np.ndarray:
    rows, cols = _pairs(nl, nq, ns)
    found = np.zeros((nq, ns), dtype=bool)
    found[rows, cols] = True
    return found


def _assert_exact(query, source, grid, kind=CUBIC_SPLINE, exclude_self=False):
    """Neighbour sets equal brute force exactly; stored gradients equal grad_i W(x_i - x_j)."""
    nl = _search(query, source, grid, kind, exclude_self)
    nq, ns = query.shape[0], source.shape[0]
    expected = _reference_mask(query, source, grid.support_radius, grid.period, exclude_self)
    found = _found_mask(nl, nq, ns)
    missing = np.argwhere(expected & ~found)
    extra = np.argwhere(found & ~expected)
    assert missing.size == 0, f"{len(missing)} pairs missed, e.g. {missing[:5].tolist()}"
    assert extra.size == 0, f"{len(extra)} spurious pairs, e.g. {extra[:5].tolist()}"
    _assert_gradients(nl, query, source, grid, kind)
    return nl


def _assert_gradients(nl, query, source, grid, kind, rtol=1e-12):
    dim = query.shape[1]
    assert nl.gradient.shape[1] == dim
    assert nl.gradient.dtype == query.dtype
    rows, cols = _pairs(nl, query.shape[0], source.shape[0])
    if rows.size == 0:
        return
    d = _displacements(query, source, grid.period)[rows, cols]
    r = np.sqrt(_squared_distances(d))
    _, factor = kernel(r, grid.support_radius, KIND_NAMES[kind], dim)
    expected = factor[:, None] * d
    scale = np.abs(expected).max()
    np.testing.assert_allclose(_grad(nl), expected, rtol=rtol, atol=rtol * scale)


def _uniform(rng, n, lower, upper):
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    return lower + rng.random((n, lower.size)) * (upper - lower)


# ------------------------------------------------------------------------ random clouds
@pytest.mark.parametrize("exclude_self", [False, True])
@pytest.mark.parametrize("kind", [CUBIC_SPLINE, WENDLAND_C2])
@pytest.mark.parametrize("dim", [2, 3])
def test_random_points_match_brute_force_and_kdtree(dim, kind, exclude_self):
    rng = np.random.default_rng(100 + 10 * dim + kind)
    h = 0.08 if dim == 2 else 0.17
    n = 900
    lower, upper = np.full(dim, -0.4), np.full(dim, 0.75)
    x = _uniform(rng, n, lower, upper)
    grid = make_grid(lower, upper, h)
    nl = _assert_exact(x, x, grid, kind, exclude_self)
    assert nl.pair_count > 5 * n  # the test is not vacuous

    # cross-check the neighbour sets against a k-d tree (r <= nextafter(h, 0) is r < h)
    tree = cKDTree(x)
    for i, neighbours in enumerate(tree.query_ball_point(x, np.nextafter(h, 0.0))):
        expected = sorted(j for j in neighbours if not (exclude_self and j == i))
        got = sorted(nl.neighbors_of(i).tolist())
        assert got == expected, i


@pytest.mark.parametrize("dim", [2, 3])
def test_clustered_points_with_uneven_density(dim):
    rng = np.random.default_rng(5 + dim)
    h = 0.05
    centres = rng.random((6, dim))
    x = np.concatenate([c + 0.03 * rng.standard_normal((120, dim)) for c in centres])
    x = np.concatenate([x, rng.random((200, dim))])
    grid = make_grid(np.zeros(dim), np.ones(dim), h)
    _assert_exact(x, x, grid, WENDLAND_C2, exclude_self=True)


@pytest.mark.parametrize("dim", [2, 3])
def test_neighbour_relation_is_symmetric_and_gradient_antisymmetric(dim):
    rng = np.random.default_rng(21)
    h = 0.15
    x = rng.random((500, dim))
    grid = make_grid(np.zeros(dim), np.ones(dim), h)
    nl = _search(x, x, grid, CUBIC_SPLINE, exclude_self=True)
    n = len(x)
    rows, cols = _pairs(nl, n, n)
    keys = rows * n + cols
    sorter = np.argsort(keys)
    reverse = sorter[np.searchsorted(keys, cols * n + rows, sorter=sorter)]
    np.testing.assert_array_equal(keys[reverse], cols * n + rows)  # (j, i) listed with (i, j)
    np.testing.assert_array_equal(_grad(nl)[reverse], -_grad(nl))


# --------------------------------------------------------------------------------- dtypes
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("dim", [2, 3])
def test_float32_positions(dim, periodic):
    """float32 positions: exact away from r = h; borderline pairs (float32 rounding) may go
    either way. Gradients are float32 and match to float32 precision."""
    rng = np.random.default_rng(300 + dim)
    h = 0.1 if dim == 2 else 0.2
    lower, upper = np.full(dim, -0.5), np.full(dim, 0.55)
    x = _uniform(rng, 800, lower, upper).astype(np.float32)
    grid = make_grid(lower, upper, h, (periodic,) * dim)
    nl = _search(x, x, grid, CUBIC_SPLINE, exclude_self=True)
    assert nl.gradient.dtype == np.float32
    found = _found_mask(nl, len(x), len(x))
    r = np.sqrt(_squared_distances(_displacements(x, x, grid.period)))
    np.fill_diagonal(r, np.inf)
    band = 1e-5 * h
    assert np.all(found[r < h - band])
    assert not np.any(found[r > h + band])
    assert nl.pair_count > 3 * len(x)

    rows, cols = _pairs(nl, len(x), len(x))
    d = _displacements(x, x, grid.period)[rows, cols]
    _, factor = kernel(np.sqrt(_squared_distances(d)), h, "cubic_spline", dim)
    expected = factor[:, None] * d
    np.testing.assert_allclose(_grad(nl), expected, rtol=0, atol=1e-5 * np.abs(expected).max())


# ----------------------------------------------------------------------- dense and sparse
@pytest.mark.parametrize("dim", [2, 3])
def test_all_particles_in_one_cell(dim):
    rng = np.random.default_rng(40 + dim)
    h = 0.1
    n = 400
    x = 0.37 + 0.01 * rng.random((n, dim))
    x[-10:] = x[0]  # exact duplicates: r = 0 pairs have a zero gradient
    grid = make_grid(np.zeros(dim), np.ones(dim), h)
    cells, cell_start, _ = build_cells(x, grid)
    assert np.unique(cells).size == 1
    assert np.diff(cell_start).max() == n
    nl = _assert_exact(x, x, grid, CUBIC_SPLINE, exclude_self=True)
    np.testing.assert_array_equal(nl.counts(), n - 1)
    nl = _assert_exact(x, x, grid, CUBIC_SPLINE, exclude_self=False)
    np.testing.assert_array_equal(nl.counts(), n)
    rows, cols = _pairs(nl, n, n)
    np.testing.assert_array_equal(_grad(nl)[rows == cols], 0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_grid_of_a_single_cell(dim):
    """A domain narrower than h has one cell: every particle is checked against every other."""
    rng = np.random.default_rng(50 + dim)
    h = 0.5
    x = _uniform(rng, 300, np.full(dim, -0.2), np.full(dim, 0.8))
    grid = make_grid(np.zeros(dim), np.full(dim, 0.3), h)
    assert grid.cell_count == 1
    _assert_exact(x, x, grid, WENDLAND_C2, exclude_self=True)


@pytest.mark.parametrize("dim", [2, 3])
def test_particles_outside_the_grid_are_clamped_exactly(dim):
    rng = np.random.default_rng(60 + dim)
    h = 0.1
    inside = _uniform(rng, 300, np.zeros(dim), np.ones(dim))
    around = _uniform(rng, 500, np.full(dim, -0.6), np.full(dim, 1.6))
    far = np.concatenate([
        np.full(dim, 40.0) + 0.05 * rng.standard_normal((60, dim)),
        np.full(dim, -25.0) + 0.05 * rng.standard_normal((60, dim)),
        np.array([3.0] + [0.5] * (dim - 1)) + 0.05 * rng.standard_normal((60, dim)),
    ])
    x = np.concatenate([inside, around, far])
    grid = make_grid(np.zeros(dim), np.ones(dim), h)
    _assert_exact(x, x, grid, CUBIC_SPLINE, exclude_self=True)
    # queries outside, sources inside, and the other way round
    _assert_exact(far, inside, grid)
    _assert_exact(around, np.concatenate([inside, far]), grid)
    _assert_exact(inside, np.concatenate([around, far]), grid)


@pytest.mark.parametrize("dim", [2, 3])
def test_empty_and_single_particle_sets(dim):
    h = 0.2
    grid = make_grid(np.zeros(dim), np.ones(dim), h)
    empty = np.zeros((0, dim))
    one = np.full((1, dim), 0.5)
    some = np.random.default_rng(70).random((25, dim))

    cells, cell_start, order = build_cells(empty, grid)
    assert cells.shape == (0,) and order.shape == (0,)
    np.testing.assert_array_equal(cell_start, 0)
    assert cell_start.shape == (grid.cell_count + 1,)

    for exclude_self in (False, True):
        nl = _search(empty, empty, grid, exclude_self=exclude_self)
        np.testing.assert_array_equal(nl.start, [0])
        assert nl.pair_count == 0 and nl.gradient.shape == (0, dim)

    nl = _search(one, one, grid, exclude_self=True)
    np.testing.assert_array_equal(nl.start, [0, 0])
    assert nl.pair_count == 0 and nl.gradient.shape == (0, dim)
    nl = _search(one, one, grid, exclude_self=False)  # its own neighbour, at r = 0
    np.testing.assert_array_equal(nl.start, [0, 1])
    np.testing.assert_array_equal(nl.index, [0])
    np.testing.assert_array_equal(nl.gradient, np.zeros((1, dim)))

    nl = _search(some, empty, grid)  # fluid without boundary particles
    np.testing.assert_array_equal(nl.start, np.zeros(26))
    assert nl.pair_count == 0 and nl.gradient.shape == (0, dim)
    nl = _search(empty, some, grid)
    np.testing.assert_array_equal(nl.start, [0])
    assert nl.pair_count == 0

    _assert_exact(one, some, grid)
    _assert_exact(some, one, grid)


@pytest.mark.parametrize("kind", [CUBIC_SPLINE, WENDLAND_C2])
@pytest.mark.parametrize("dim", [2, 3])
def test_query_set_differs_from_source_set(dim, kind):
    """Fluid particles against boundary particles (a wall sampled densely on a plane)."""
    rng = np.random.default_rng(80 + dim)
    h = 0.12
    fluid = _uniform(rng, 600, np.zeros(dim), np.ones(dim))
    wall = _uniform(rng, 400, np.zeros(dim), np.ones(dim))
    wall[:, -1] = -0.02 * rng.random(400)  # a thin layer just below the domain
    boundary = np.concatenate([wall, _uniform(rng, 300, np.zeros(dim), np.ones(dim))])
    grid = make_grid(np.full(dim, -0.05), np.ones(dim), h)
    nl = _assert_exact(fluid, boundary, grid, kind, exclude_self=False)
    assert nl.pair_count > 0
    nl = _assert_exact(boundary, fluid, grid, kind, exclude_self=False)
    assert nl.pair_count > 0


def test_exclude_self_removes_exactly_the_diagonal():
    rng = np.random.default_rng(90)
    h = 0.1
    x = rng.random((400, 3))
    grid = make_grid(np.zeros(3), np.ones(3), h)
    with_self = _found_mask(_search(x, x, grid, exclude_self=False), 400, 400)
    without = _found_mask(_search(x, x, grid, exclude_self=True), 400, 400)
    assert np.all(np.diag(with_self))
    assert not np.any(np.diag(without))
    off = ~np.eye(400, dtype=bool)
    np.testing.assert_array_equal(with_self[off], without[off])


# --------------------------------------------------------------------------------- periodic
PERIODIC_CASES = [
    # (lower, upper, periodic, h); periods between 2h and 3h give two cells along that axis
    ((0.0, 0.0), (1.0, 1.0), (True, False), 0.1),
    ((-0.3, 0.1), (-0.05, 1.13), (True, True), 0.1),  # periods 0.25 (2 cells) and 1.03
    ((0.0, 0.0), (0.2, 0.2), (True, True), 0.1),  # period exactly 2h
    ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (True, True, True), 0.15),
    ((-1.0, 0.0, 0.5), (-0.72, 0.3, 1.5), (True, True, True), 0.12),  # 0.28, 0.3, 1.0
    ((0.0, 0.0, 0.0), (0.55, 1.0, 0.8), (True, False, True), 0.2),  # 0.55: 2 cells
    ((0.0, 0.0, 0.0), (1.0, 0.5, 1.0), (False, True, False), 0.2),  # 0.5: 2 cells
]


@pytest.mark.parametrize("lower, upper, periodic, h", PERIODIC_CASES)
def test_periodic_axes(lower, upper, periodic, h):
    dim = len(lower)
    lower, upper = np.array(lower), np.array(upper)
    rng = np.random.default_rng(int(1000 * h) + dim + 7 * sum(periodic))
    grid = make_grid(lower, upper, h, periodic)
    extent = upper - lower
    for k in range(dim):
        if periodic[k]:
            assert grid.period[k] == pytest.approx(extent[k])
            assert grid.dims[k] == int(np.floor(extent[k] / h))
            assert grid.dims[k] >= 2
        else:
            assert grid.period[k] == 0.0
        assert 1.0 / grid.inverse_cell_size[k] >= h * (1.0 - 1e-12)

    n = 700
    # on periodic axes positions lie in [lower, upper); elsewhere they may stray outside
    pad = np.where(periodic, 0.0, 0.3)
    x = _uniform(rng, n, lower - pad, upper + pad)
    for k in range(dim):
        if periodic[k]:
            x[:, k] = np.minimum(x[:, k], np.nextafter(upper[k], lower[k]))
    nl = _assert_exact(x, x, grid, CUBIC_SPLINE, exclude_self=True)
    assert nl.pair_count > n

    # the same sets from a periodic k-d tree (boxsize 0 marks an open axis)
    boxsize = np.where(periodic, extent, 0.0)
    shifted = x - np.where(periodic, lower, lower - 1.0)
    for k in range(dim):
        if periodic[k]:
            shifted[:, k] = np.mod(shifted[:, k], extent[k])
            shifted[shifted[:, k] >= extent[k], k] = 0.0
    tree = cKDTree(shifted, boxsize=boxsize)
    reference = tree.query_ball_point(shifted, np.nextafter(h, 0.0))
    for i in range(n):
        got = sorted(nl.neighbors_of(i).tolist())
        assert got == sorted(j for j in reference[i] if j != i), i

    # some pair really crosses a periodic boundary, so the minimum image was exercised
    rows, cols = _pairs(nl, n, n)
    raw = x[rows] - x[cols]
    crossing = np.abs(raw[:, np.array(periodic)]) >= h
    assert np.any(crossing)


@pytest.mark.parametrize("kind", [CUBIC_SPLINE, WENDLAND_C2])
def test_periodic_query_differs_from_source(kind):
    rng = np.random.default_rng(1234)
    h = 0.1
    lower, upper = np.array([0.0, 0.0, 0.0]), np.array([0.25, 0.6, 1.0])
    grid = make_grid(lower, upper, h, (True, True, False))
    fluid = _uniform(rng, 400, lower, upper)
    boundary = _uniform(rng, 300, lower, upper)
    boundary[:, 2] = rng.uniform(-0.05, 0.0, 300)
    nl = _assert_exact(fluid, boundary, grid, kind)
    assert nl.pair_count > 0


@pytest.mark.parametrize(
    "lower, upper, periodic",
    [
        ((0.0, 0.0), (0.19, 1.0), (True, False)),
        ((0.0, 0.0), (1.0, 0.1999), (False, True)),
        ((0.0, 0.0, 0.0), (1.0, 1.0, 0.05), (True, True, True)),
        ((0.0, 0.0, 0.0), (1.0, 0.0, 1.0), (False, True, False)),
    ],
)
def test_periodic_domain_shorter_than_two_support_radii_raises(lower, upper, periodic):
    with pytest.raises(ValueError):
        make_grid(np.array(lower), np.array(upper), 0.1, periodic)
    # the same extents are fine when the short axes are open
    open_axes = tuple(False for _ in periodic)
    make_grid(np.array(lower), np.array(upper), 0.1, open_axes)


def test_nonpositive_support_radius_raises():
    for h in (0.0, -0.1):
        with pytest.raises(ValueError):
            make_grid(np.zeros(2), np.ones(2), h)


# ------------------------------------------------------------------------------ build_cells
def _expected_cells(x, grid):
    n, dim = x.shape
    cells = np.zeros(n, dtype=np.int64)
    for k in range(3):
        ck = np.zeros(n, dtype=np.int64)
        if k < dim:
            ck = np.floor((x[:, k] - grid.lower[k]) * grid.inverse_cell_size[k]).astype(np.int64)
            ck = np.clip(ck, 0, grid.dims[k] - 1)
        cells = cells * grid.dims[k] + ck
    return cells


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("dim", [2, 3])
def test_build_cells_is_a_stable_counting_sort(dim, dtype):
    rng = np.random.default_rng(500 + dim)
    h = 0.25  # few cells, many particles each: stability matters
    x = _uniform(rng, 3000, np.full(dim, -0.3), np.full(dim, 1.3)).astype(dtype)
    x[::7] = x[0]  # repeated positions
    grid = make_grid(np.zeros(dim), np.ones(dim), h)
    cells, cell_start, order = build_cells(x, grid)

    assert cells.shape == (len(x),) and order.shape == (len(x),)
    assert order.dtype == np.int32
    assert cell_start.shape == (grid.cell_count + 1,)
    np.testing.assert_array_equal(cells, _expected_cells(x, grid))
    assert cells.min() >= 0 and cells.max() < grid.cell_count

    np.testing.assert_array_equal(order, np.argsort(cells, kind="stable"))
    np.testing.assert_array_equal(np.sort(order), np.arange(len(x)))  # a permutation
    sorted_cells = cells[order]
    assert np.all(np.diff(sorted_cells) >= 0)
    same_cell = np.diff(sorted_cells) == 0
    assert np.all(np.diff(order)[same_cell] > 0)  # ascending particle index within a cell

    counts = np.bincount(cells, minlength=grid.cell_count)
    np.testing.assert_array_equal(cell_start, np.concatenate([[0], np.cumsum(counts)]))
    for c in range(grid.cell_count):
        np.testing.assert_array_equal(
            order[cell_start[c]:cell_start[c + 1]], np.flatnonzero(cells == c))


def test_build_cells_periodic_grid():
    rng = np.random.default_rng(600)
    lower, upper = np.array([-0.5, 0.0, 2.0]), np.array([0.5, 0.27, 3.0])
    grid = make_grid(lower, upper, 0.11, (True, True, False))
    np.testing.assert_array_equal(grid.dims, [9, 2, 10])
    x = _uniform(rng, 2000, lower, upper)
    cells, cell_start, order = build_cells(x, grid)
    np.testing.assert_array_equal(cells, _expected_cells(x, grid))
    np.testing.assert_array_equal(order, np.argsort(cells, kind="stable"))
    np.testing.assert_array_equal(np.diff(cell_start), np.bincount(cells, minlength=180))


# ------------------------------------------------------------------------- huge domains
@pytest.mark.parametrize("dim", [2, 3])
def test_huge_sparse_domain_respects_the_cell_cap(dim):
    rng = np.random.default_rng(700 + dim)
    h = 0.05
    lower, upper = np.full(dim, -5e3), np.full(dim, 5e3)  # 2e5 cells per axis uncapped
    max_cells = 1000
    grid = make_grid(lower, upper, h, max_cells=max_cells)
    assert grid.cell_count <= max_cells
    assert np.all(1.0 / grid.inverse_cell_size[:dim] >= h)
    assert np.all(grid.dims[:dim] / grid.inverse_cell_size[:dim] >= upper - lower)

    centres = _uniform(rng, 8, lower, upper)
    x = np.concatenate([c + 0.04 * rng.standard_normal((60, dim)) for c in centres])
    x = np.concatenate([x, _uniform(rng, 100, lower, upper)])
    _, cell_start, _ = build_cells(x, grid)
    assert cell_start.shape[0] <= max_cells + 1
    nl = _assert_exact(x, x, grid, CUBIC_SPLINE, exclude_self=True)
    assert nl.pair_count > 100


@pytest.mark.parametrize(
    "lower, upper, h",
    [
        ((0.0, 0.0, 0.0), (1e6, 1e6, 1e6), 1e-3),  # 1e9 cells per axis, 1e27 in all
        ((0.0, 0.0), (1e12, 1e12), 1e-3),  # 1e15 cells per axis
    ],
)
def test_enormous_domain_respects_the_cell_cap(lower, upper, h):
    """The uncapped cell count does not fit in int64: the cap must still hold."""
    dim = len(lower)
    lower, upper = np.array(lower), np.array(upper)
    max_cells = 4096
    grid = make_grid(lower, upper, h, max_cells=max_cells)
    assert 0 < grid.cell_count <= max_cells
    rng = np.random.default_rng(800 + dim)
    centres = _uniform(rng, 5, lower, upper)
    x = np.concatenate([c + 5e-4 * rng.standard_normal((50, dim)) for c in centres])
    _assert_exact(x, x, grid, CUBIC_SPLINE, exclude_self=True)


@pytest.mark.timeout(3, method="signal")
def test_periodic_domain_over_the_cell_cap_terminates():
    """Periodic axes are never coarsened; when they alone exceed the cap, make_grid must
    either refuse (ValueError) or honour the cap — not loop for ever."""
    try:
        grid = make_grid(np.zeros(2), np.full(2, 10.0), 0.1, (True, True), max_cells=100)
    except ValueError:
        return
    assert grid.cell_count <= 100
    x = np.random.default_rng(900).random((300, 2)) * 10.0
    _assert_exact(x, x, grid, CUBIC_SPLINE, exclude_self=True)


# ------------------------------------------------------------- one-pass lists (reused buffers)
def _assert_list_exact(nl, query, source, grid, kind, exclude_self, weights):
    nq, ns = query.shape[0], source.shape[0]
    expected = _reference_mask(query, source, grid.support_radius, grid.period, exclude_self)
    np.testing.assert_array_equal(_found_mask(nl, nq, ns), expected)
    _assert_gradients(nl, query, source, grid, kind)
    r = np.sqrt(_squared_distances(_displacements(query, source, grid.period)))
    w = kernel(r.ravel(), grid.support_radius, KIND_NAMES[kind], query.shape[1])[0]
    w = w.reshape(r.shape)
    np.testing.assert_allclose(nl.kernel_sum, (np.where(expected, w, 0.0) * weights).sum(1),
                               rtol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_one_pass_list_from_the_last_counts_is_exact(dim):
    """With buffers that know the last list's counts, the list is built in one pass with gaps
    after the rows; it must equal brute force after particles moved, after a reorder, after
    particles were appended, when a few rows outgrow their capacities (they are written after
    all rows) and when a crowding move needs more room for those than is kept.
    """
    rng = np.random.default_rng(40 + dim)
    h = 0.09 if dim == 2 else 0.2
    n = 1500
    lower, upper = np.zeros(dim), np.ones(dim)
    grid = make_grid(lower, upper, h)
    x = _uniform(rng, n, lower, upper)
    weights = rng.random(n) + 0.5
    buffers = PairBuffers()

    def build(x):
        _, cell_start, order = build_cells(x, grid)
        return find_neighbors(x, x, grid, cell_start, order, CUBIC_SPLINE, True, weights,
                              buffers)

    first = build(x)
    assert first.start[-1] == first.pair_count  # no counts yet: two passes, no gaps
    _assert_list_exact(first, x, x, grid, CUBIC_SPLINE, True, weights)

    x = np.clip(x + 0.05 * h * rng.standard_normal(x.shape), 0.0, 1.0)
    moved = build(x)
    assert moved.start[-1] > moved.pair_count  # one pass: the capacities leave gaps
    _assert_list_exact(moved, x, x, grid, CUBIC_SPLINE, True, weights)

    order = rng.permutation(n)
    buffers.reorder(order)
    x, weights = x[order], weights[order]
    reordered = build(x)
    assert reordered.start[-1] > reordered.pair_count
    _assert_list_exact(reordered, x, x, grid, CUBIC_SPLINE, True, weights)

    x = np.concatenate([x, _uniform(rng, 40, lower, upper)])  # rows appended (an emitter)
    weights = np.concatenate([weights, rng.random(40) + 0.5])
    appended = build(x)
    assert appended.start[-1] > appended.pair_count
    _assert_list_exact(appended, x, x, grid, CUBIC_SPLINE, True, weights)

    # a few particles crowd together: their rows outgrow their capacities and are written
    # after all rows, in the room kept for them
    x[:5] = x[5]
    spilled = build(x)
    assert np.any(np.diff(spilled.start[:-1]) < 0)  # some rows out of particle order
    _assert_list_exact(spilled, x, x, grid, CUBIC_SPLINE, True, weights)

    # half of the particles crowd together: their rows need more room than is kept, which
    # grows with the rows written kept
    x[: n // 2] = 0.5 + 0.3 * (x[: n // 2] - 0.5)
    crowded = build(x)
    _assert_list_exact(crowded, x, x, grid, CUBIC_SPLINE, True, weights)
