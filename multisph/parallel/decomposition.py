"""Domain decomposition along the Morton order of the neighbour grid's cells.

The pieces are runs of whole grid cells (:mod:`multisph.neighbors.grid`) in Morton (Z) order,
cut where the running particle count reaches k / P of the total (Warren & Salmon 1993,
"A parallel hashed oct-tree N-body algorithm", SC'93: space-filling-curve cuts). Whole cells
keep every cell's particles on one process, which is what makes the neighbour order of a
piece the order of one process (:mod:`multisph.parallel.domain`). Morton cuts rather than
recursive coordinate bisection: a cut is one threshold per piece, any process finds the owner
of any cell from the P - 1 thresholds without communication, and re-cutting after the fluid
moved changes the pieces locally along the curve. Pieces of a Morton run have more surface
than bisection boxes (about 1.5x a cube's in the model of docs/benchmarks.md), which the halo
pays for.

Everything here is plain NumPy on the cells, independent of MPI, so it is tested on its own.
"""

from __future__ import annotations

import numpy as np

from multisph.neighbors.grid import Grid

HALO_CELLS = 1
"""Depth of the halo in grid cells (a cell is at least one support radius wide): one, as every
value a pass reads from a neighbour is brought to the ghosts from their owners after the pass
that writes it (:mod:`multisph.parallel.domain`). Measured on the scenes of
tests/parallel/test_mpi.py: without the refresh of the densities after the density pass the
particles differ from one process's; with it and the refreshes of the solvers' iterates, one
cell gives the particles of one process for WCSPH, DFSPH, IISPH, density contrast with CSF
tension and, with its normals refreshed, Akinci's surface tension."""

_BITS = 21  # bits per axis of a 3D Morton key (63 in all)


def _spread(v: np.ndarray) -> np.ndarray:
    """The bits of ``v`` (< 2^21) spread to every third bit."""
    x = v.astype(np.uint64) & np.uint64(0x1FFFFF)
    x = (x | (x << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    x = (x | (x << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    x = (x | (x << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    x = (x | (x << np.uint64(2))) & np.uint64(0x1249249249249249)
    return x


def cell_coordinates(cells: np.ndarray, grid: Grid) -> np.ndarray:
    """(n, 3) integer coordinates of the grid's linear cell indices (x slowest, as
    :func:`multisph.neighbors.grid.build_cells` numbers them)."""
    d1, d2 = int(grid.dims[1]), int(grid.dims[2])
    cells = np.asarray(cells, dtype=np.int64)
    return np.stack([cells // (d1 * d2), (cells // d2) % d1, cells % d2], axis=1)


def morton_keys(coords: np.ndarray) -> np.ndarray:
    """Morton (Z-order) keys of (n, 3) cell coordinates, as uint64."""
    if np.any(coords >= (1 << _BITS)):
        raise ValueError(f"the grid has more than 2^{_BITS} cells along an axis")
    return (_spread(coords[:, 0]) << np.uint64(2)) | (_spread(coords[:, 1]) << np.uint64(1)) \
        | _spread(coords[:, 2])


def equal_cuts(keys: np.ndarray, counts: np.ndarray, parts: int) -> np.ndarray:
    """The P - 1 Morton thresholds that cut the cells ``keys`` (unique, any order) with
    ``counts`` particles each into ``parts`` runs of nearly equal particle counts: piece k
    holds the cells with cuts[k - 1] <= key < cuts[k]. A cut falls between cells, at the
    cell boundary nearest to k N / P."""
    order = np.argsort(keys, kind="stable")
    keys, counts = keys[order], counts[order]
    total = int(counts.sum())
    before = np.concatenate([[0], np.cumsum(counts)])  # particles before cell i
    cuts = np.empty(parts - 1, dtype=np.uint64)
    for k in range(1, parts):
        target = k * total / parts
        i = int(np.searchsorted(before, target))  # first boundary at or past the target
        if i > 0 and target - before[i - 1] < before[i] - target:
            i -= 1
        cuts[k - 1] = keys[i] if i < keys.size else np.iinfo(np.uint64).max
    return np.maximum.accumulate(cuts) if cuts.size else cuts


def owners(keys: np.ndarray, cuts: np.ndarray) -> np.ndarray:
    """The piece of every Morton key."""
    return np.searchsorted(cuts, keys, side="right").astype(np.int64)


def halo_targets(cells: np.ndarray, grid: Grid, cuts: np.ndarray, me: int,
                 depth: int = HALO_CELLS) -> np.ndarray:
    """(len(cells), P) booleans: piece p needs cell i (within ``depth`` cells of a cell of
    p, across periodic axes) and is not ``me``."""
    parts = cuts.size + 1
    coords = cell_coordinates(cells, grid)
    need = np.zeros((coords.shape[0], parts), dtype=bool)
    dims = grid.dims.astype(np.int64)
    periodic = grid.period > 0.0
    reach = [range(-depth, depth + 1) if dims[k] > 1 else range(1) for k in range(3)]
    rows = np.arange(coords.shape[0])
    for ox in reach[0]:
        for oy in reach[1]:
            for oz in reach[2]:
                other = coords + np.array([ox, oy, oz], dtype=np.int64)
                inside = np.ones(coords.shape[0], dtype=bool)
                for k in range(3):
                    if periodic[k]:
                        other[:, k] %= dims[k]
                    else:
                        inside &= (other[:, k] >= 0) & (other[:, k] < dims[k])
                if not inside.any():
                    continue
                piece = owners(morton_keys(other[inside]), cuts)
                need[rows[inside], piece] = True
    need[:, me] = False
    return need
