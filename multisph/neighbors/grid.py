"""Uniform-grid neighbourhood search with a counting sort and CSR neighbour lists.

The grid's cells are at least one support radius wide, so every neighbour of a particle lies in
its own cell or one of the 3^d adjacent cells (Ihmsen et al. 2014, "A parallel SPH
implementation on multi-core CPUs", section 4; tutorial section 3.1). Particles are bucketed by a
serial counting sort (no atomics are needed on the CPU); the lists are compressed sparse rows
(``start``, ``end``, ``index``) with the kernel gradient of every pair stored alongside, so
that every later pass of a time step reuses them. The first list is built in two parallel
passes, a count and a fill; later lists of the same particles in one pass, with each work
item's capacity taken from the last list's counts (rows then have gaps between work items; an
item that overflows sends the build back to two passes).

Particles outside the grid are clamped into its border cells: clamping moves cell coordinates
by at most the distance moved, so neighbours remain in adjacent cells and no pair is lost.
Periodic axes wrap cells and use minimum-image displacements.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from multisph.kernels import (
    FASTMATH,
    kernel_gradient_factor,
    kernel_pair,
    kernel_value,
    pair_constants,
)

MAX_CELLS = 1 << 26


@dataclass(frozen=True)
class Grid:
    """Grid geometry, always padded to three axes (a 2D grid has one cell along z)."""

    lower: np.ndarray  # (3,) float64
    inverse_cell_size: np.ndarray  # (3,) float64
    dims: np.ndarray  # (3,) int64
    period: np.ndarray  # (3,) float64, 0 on non-periodic axes
    offset_low: np.ndarray  # (3,) int64, first neighbour-cell offset per axis
    offset_high: np.ndarray  # (3,) int64, last neighbour-cell offset per axis
    support_radius: float
    dim: int

    @property
    def cell_count(self) -> int:
        return math.prod(int(d) for d in self.dims)


def make_grid(
    lower: np.ndarray,
    upper: np.ndarray,
    support_radius: float,
    periodic: tuple[bool, ...] | None = None,
    max_cells: int = MAX_CELLS,
) -> Grid:
    """A grid covering [lower, upper] with cells at least ``support_radius`` wide.

    On periodic axes [lower, upper) is the period, which must be at least two support radii so
    that a particle meets at most one image of another.
    """
    lower = np.asarray(lower, dtype=np.float64)
    upper = np.asarray(upper, dtype=np.float64)
    dim = lower.shape[0]
    periodic = tuple(periodic) if periodic is not None else (False,) * dim
    h = float(support_radius)
    if h <= 0.0:
        raise ValueError(f"support radius must be positive, got {h}")
    extent = np.maximum(upper - lower, 0.0)
    dims = np.ones(3, dtype=np.int64)
    cell = np.full(3, h)
    period = np.zeros(3)
    for k in range(dim):
        if periodic[k]:
            if extent[k] < 2.0 * h:
                raise ValueError(
                    f"periodic axis {k}: period {extent[k]} is shorter than two support radii "
                    f"({2.0 * h})"
                )
            dims[k] = int(np.floor(extent[k] / h))
            cell[k] = extent[k] / dims[k]
            period[k] = extent[k]
        else:
            dims[k] = max(1, int(min(np.ceil(extent[k] / h), 2**40)))
    # A huge, sparse domain would allocate too many cells: coarsen (open axes first; cells
    # only grow, so no pair is lost). Products in Python integers: int64 would overflow.
    while math.prod(int(c) for c in dims) > max_cells:
        open_axes = [k for k in range(dim) if not periodic[k] and dims[k] > 1]
        axes = open_axes or [k for k in range(dim) if dims[k] > 1]
        for k in axes:
            if periodic[k]:
                dims[k] = max(1, int(dims[k]) // 2)
                cell[k] = extent[k] / dims[k]
            else:
                cell[k] *= 2.0
                dims[k] = max(1, int(min(np.ceil(extent[k] / cell[k]), 2**40)))
    lo = np.zeros(3)
    lo[:dim] = lower
    offset_low = np.zeros(3, dtype=np.int64)
    offset_high = np.zeros(3, dtype=np.int64)
    for k in range(dim):
        if dims[k] == 1:
            continue
        if period[k] > 0.0 and dims[k] == 2:
            offset_high[k] = 1  # both cells, each once
        else:
            offset_low[k], offset_high[k] = -1, 1
    return Grid(lo, 1.0 / cell, dims, period, offset_low, offset_high, h, dim)


@nb.njit(cache=True, inline="always")
def _axis_cell(x, lower, inverse_cell_size, dims):
    c = int(np.floor((x - lower) * inverse_cell_size))
    if c < 0:
        return 0
    if c >= dims:
        return dims - 1
    return c


@nb.njit(cache=True, parallel=True)
def _cell_of(positions, lower, inverse_cell_size, dims, cells):
    n, dim = positions.shape
    for i in nb.prange(n):
        c = np.int64(0)
        for k in range(3):
            ck = 0
            if k < dim:
                ck = _axis_cell(positions[i, k], lower[k], inverse_cell_size[k], dims[k])
            c = c * dims[k] + ck
        cells[i] = c


@nb.njit(cache=True)
def _counting_sort(cells, cell_count, cell_start, order):
    cell_start[:] = 0
    for i in range(cells.shape[0]):
        cell_start[cells[i] + 1] += 1
    for c in range(cell_count):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    for i in range(cells.shape[0]):
        c = cells[i]
        order[fill[c]] = i
        fill[c] += 1


def build_cells(positions: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Counting sort of particles into grid cells.

    Returns ``(cells, cell_start, order)``: the cell of every particle, the CSR offsets of every
    cell into ``order``, and the particle indices sorted by cell (stable).
    """
    n = positions.shape[0]
    cells = np.empty(n, dtype=np.int64)
    if n:
        _cell_of(positions, grid.lower, grid.inverse_cell_size, grid.dims, cells)
    cell_start = np.zeros(grid.cell_count + 1, dtype=np.int64)
    order = np.empty(n, dtype=np.int32)
    _counting_sort(cells, grid.cell_count, cell_start, order)
    return cells, cell_start, order


@nb.njit(cache=True, inline="always")
def _wrap(c, dims, period):
    if period > 0.0:
        if c < 0:
            return c + dims
        if c >= dims:
            return c - dims
        return c
    if c < 0 or c >= dims:
        return -1
    return c


@nb.njit(cache=True, parallel=True)
def _neighbor_pass(
    query, source, lower, inverse_cell_size, dims, period, offset_low, offset_high,
    cell_start, order, h, kind, exclude_self, weights, start, index, gradient, kernel_sum, fill,
):
    """One pass over all query particles: count neighbours (fill=False) or write them.

    When writing, ``kernel_sum[i] = sum_j weights[j] W_ij`` is accumulated on the way if
    ``weights`` is not empty (the summation density costs no extra pass over pairs).
    """
    use_weights = weights.shape[0] > 0
    nq, dim = query.shape
    h2 = h * h
    for i in nb.prange(nq):
        c0 = _axis_cell(query[i, 0], lower[0], inverse_cell_size[0], dims[0])
        c1 = 0
        c2 = 0
        if dim > 1:
            c1 = _axis_cell(query[i, 1], lower[1], inverse_cell_size[1], dims[1])
        if dim > 2:
            c2 = _axis_cell(query[i, 2], lower[2], inverse_cell_size[2], dims[2])
        count = 0
        slot = start[i] if fill else 0
        weighted = 0.0
        for o0 in range(offset_low[0], offset_high[0] + 1):
            n0 = _wrap(c0 + o0, dims[0], period[0])
            if n0 < 0:
                continue
            for o1 in range(offset_low[1], offset_high[1] + 1):
                n1 = _wrap(c1 + o1, dims[1], period[1])
                if n1 < 0:
                    continue
                for o2 in range(offset_low[2], offset_high[2] + 1):
                    n2 = _wrap(c2 + o2, dims[2], period[2])
                    if n2 < 0:
                        continue
                    cell = (n0 * dims[1] + n1) * dims[2] + n2
                    for s in range(cell_start[cell], cell_start[cell + 1]):
                        j = order[s]
                        if exclude_self and j == i:
                            continue
                        r2 = 0.0
                        for k in range(dim):
                            d = query[i, k] - source[j, k]
                            if period[k] > 0.0:
                                d -= period[k] * np.floor(d / period[k] + 0.5)
                            r2 += d * d
                        if r2 >= h2:
                            continue
                        if fill:
                            index[slot] = j
                            r = np.sqrt(r2)
                            factor = kernel_gradient_factor(r, h, kind, dim)
                            for k in range(dim):
                                d = query[i, k] - source[j, k]
                                if period[k] > 0.0:
                                    d -= period[k] * np.floor(d / period[k] + 0.5)
                                gradient[slot, k] = factor * d
                            if use_weights:
                                weighted += weights[j] * kernel_value(r, h, kind, dim)
                            slot += 1
                        else:
                            count += 1
        if not fill:
            index[i] = count
        elif use_weights:
            kernel_sum[i] = weighted


# Particles per parallel work item of the list fill, and the candidate buffers of each thread
FILL_BLOCK = 64
CANDIDATES = 1024


@nb.njit(cache=True, inline="always")
def _column_ranges(c0, c1, c2, dims, cell_start):
    """Neighbour-cell ranges of cell (c0, c1, c2): x range, y range, z range, and the number
    of candidates in them (9 cell columns; a 2D grid has one cell along z)."""
    x_lo, x_hi = max(c0 - 1, 0), min(c0 + 2, dims[0])
    y_lo, y_hi = max(c1 - 1, 0), min(c1 + 2, dims[1])
    z_lo, z_hi = max(c2 - 1, 0), min(c2 + 2, dims[2])
    total = 0
    for n0 in range(x_lo, x_hi):
        for n1 in range(y_lo, y_hi):
            column = (n0 * dims[1] + n1) * dims[2]
            total += cell_start[column + z_hi] - cell_start[column + z_lo]
    return x_lo, x_hi, y_lo, y_hi, z_lo, z_hi, total


@nb.njit(cache=True, inline="always")
def _gather_candidates(dim, source, dims, cell_start, order, cells, zero, cx, cy, cz, cj):
    """Copy the candidates of a cell's 9 columns, in cell order, into contiguous buffers: their
    coordinates (``cx``, ``cy``, ``cz``; z = ``zero`` in 2D) and indices (``cj``)."""
    x_lo, x_hi, y_lo, y_hi, z_lo, z_hi = cells
    m = 0
    for n0 in range(x_lo, x_hi):
        for n1 in range(y_lo, y_hi):
            column = (n0 * dims[1] + n1) * dims[2]
            for s in range(cell_start[column + z_lo], cell_start[column + z_hi]):
                j = order[s]
                cj[m] = j
                cx[m] = source[j, 0]
                cy[m] = source[j, 1]
                cz[m] = source[j, 2] if dim == 3 else zero
                m += 1


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _squared_distances(xi, yi, zi, cx, cy, cz, total, d2):
    """d2[m] = |x_i - x_m|^2 over the gathered candidates (contiguous buffers: the loop
    vectorises)."""
    for m in range(total):
        dx = xi - cx[m]
        dy = yi - cy[m]
        dz = zi - cz[m]
        d2[m] = dx * dx + dy * dy + dz * dz


@nb.njit(cache=True, inline="always")
def _select(i, exclude_self, cj, d2, total, h2, selected):
    """Write the buffer positions of the candidates closer than h (not i itself with
    ``exclude_self``) to ``selected``; returns their count.

    No branch per candidate: every candidate is written and the write position advances only
    for those within the support (about 15 % of them, in no predictable order). Against a
    branch per candidate this halved the selection's cost.
    """
    count = 0
    for m in range(total):
        selected[count] = m
        count += (d2[m] < h2) & ((not exclude_self) | (cj[m] != i))
    return count


@nb.njit(cache=True, inline="always")
def _write_pairs(xi, yi, zi, dim, cx, cy, cz, cj, constants, kind, weights, selected, count,
                 slot, index, gradient):
    """Store ``count`` selected neighbours from ``slot`` on, with their kernel gradients;
    returns sum_j weights_j W_ij (0 without weights). Kernels in the positions' precision
    (:func:`multisph.kernels.kernel_pair`)."""
    weighted = constants[0] * 0
    for k in range(count):
        m = selected[k]
        j = cj[m]
        s = slot + k
        dx = xi - cx[m]
        dy = yi - cy[m]
        dz = zi - cz[m]
        factor, value = kernel_pair(np.sqrt(dx * dx + dy * dy + dz * dz), kind, constants)
        index[s] = j
        gradient[s, 0] = factor * dx
        gradient[s, 1] = factor * dy
        if dim == 3:
            gradient[s, 2] = factor * dz
        if weights.shape[0] > 0:
            weighted += weights[j] * value
    return weighted


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def _open_pass(query, source, lower, inverse_cell_size, dims, cell_start, order, h, constants,
               kind, exclude_self, weights, query_order, start, end, index, gradient,
               kernel_sum, counts, mode, work_real, work_index):
    """:func:`_neighbor_pass` for grids without periodic axes, about 6x faster.

    Cells are numbered with z fastest, so the three z-neighbours of a cell column are one
    contiguous range of ``order``: 9 ranges per particle instead of 27 cells (a 2D grid has one
    cell along z). Consecutive query particles mostly share a cell (the particles are kept in
    cell order): the candidates of a cell are gathered once into contiguous per-thread buffers
    (``work_real[thread]``: x, y, z, squared distance; ``work_index[thread]``: index,
    selection; each ``CANDIDATES`` long, a larger set gets its own), and the distance tests of
    every particle of the cell run over them in vector registers. Distances are computed in
    the positions' precision. The query particles are visited in ``query_order`` (their cell
    order, from the counting sort), so that consecutive ones share a cell whatever the
    particles' memory order: between two reorderings of the particle arrays the gathers stay
    about as few as right after one (benchmark dam break, 10 steps after a reordering: 29.8 ms
    per list visited in memory order, 23.8 in cell order, 21.4 right after a reordering).

    Every mode writes the neighbour counts to ``counts``; mode 0 only counts. Modes 1 and 2
    write row i from ``start[i]`` on and set ``end[i]``. In mode 1 the offsets come from the
    counts; in mode 2 they are capacities from the last list (``start[i + 1] - start[i]``),
    and a row that does not fit is left unwritten with ``end[i] = -1`` (the caller writes it
    elsewhere). Rows are thus in particle order whatever the order of the visits, and the
    neighbours within a row in the order of the cell columns, as gathered.
    """
    dim = query.shape[1]
    h2 = h * h
    zero = h - h  # 0 in the positions' precision (a literal 0 would promote to float64)
    use_weights = weights.shape[0] > 0
    n = query_order.shape[0]  # the particles visited (all, or the rows still to write)
    blocks = (n + FILL_BLOCK - 1) // FILL_BLOCK
    for block in nb.prange(blocks):
        thread = nb.get_thread_id()
        cx = work_real[thread, 0]
        cy = work_real[thread, 1]
        cz = work_real[thread, 2]
        d2 = work_real[thread, 3]
        cj = work_index[thread, 0]
        selected = work_index[thread, 1]
        first = block * FILL_BLOCK
        last = min(n, first + FILL_BLOCK)
        gathered = -1  # the cell whose candidates the buffers hold
        total = 0
        for visit in range(first, last):
            i = query_order[visit]
            xi = query[i, 0]
            yi = query[i, 1]
            zi = query[i, 2] if dim == 3 else zero
            c0 = _axis_cell(xi, lower[0], inverse_cell_size[0], dims[0])
            c1 = _axis_cell(yi, lower[1], inverse_cell_size[1], dims[1])
            c2 = _axis_cell(zi, lower[2], inverse_cell_size[2], dims[2]) if dim == 3 else 0
            cell = (c0 * dims[1] + c1) * dims[2] + c2
            if cell != gathered:
                x_lo, x_hi, y_lo, y_hi, z_lo, z_hi, total = _column_ranges(c0, c1, c2, dims,
                                                                           cell_start)
                if total > cx.shape[0]:  # a dense clump: buffers of its own
                    cx = np.empty(total, dtype=query.dtype)
                    cy = np.empty(total, dtype=query.dtype)
                    cz = np.empty(total, dtype=query.dtype)
                    d2 = np.empty(total, dtype=query.dtype)
                    cj = np.empty(total, dtype=np.int32)
                    selected = np.empty(total, dtype=np.int32)
                _gather_candidates(dim, source, dims, cell_start, order,
                                   (x_lo, x_hi, y_lo, y_hi, z_lo, z_hi), zero, cx, cy, cz, cj)
                gathered = cell
            _squared_distances(xi, yi, zi, cx, cy, cz, total, d2)
            count = _select(i, exclude_self, cj, d2, total, h2, selected)
            counts[i] = count
            if mode == 0:
                continue
            slot = start[i]
            if mode == 2 and slot + count > start[i + 1]:
                end[i] = -1
                continue
            weighted = _write_pairs(xi, yi, zi, dim, cx, cy, cz, cj, constants, kind, weights,
                                    selected, count, slot, index, gradient)
            end[i] = slot + count
            if use_weights:
                kernel_sum[i] = weighted


def candidate_buffers(dtype) -> tuple[np.ndarray, np.ndarray]:
    """Per-thread candidate buffers of :func:`_open_pass`: (x, y, z, d2) and (index,
    selection), ``CANDIDATES`` long, for every thread Numba may run."""
    threads = nb.config.NUMBA_NUM_THREADS
    return (np.empty((threads, 4, CANDIDATES), dtype=dtype),
            np.empty((threads, 2, CANDIDATES), dtype=np.int32))


class PairBuffers:
    """Storage reused by successive neighbour lists of the same particle set.

    A fresh 26 MB list every step costs about 7 ms of page faults at 60 k particles; the
    buffers grow (with 10 % headroom) only when a list outgrows them. They also keep every
    particle's neighbour count of the last list, from which the next list is built in one
    pass (:func:`_open_pass`, mode 2); :meth:`reorder` carries the counts along when the
    particles are reordered.
    """

    def __init__(self, margin: float = 0.05) -> None:
        self.margin = margin  # relative headroom of a one-pass list's rows
        self._index = np.empty(0, dtype=np.int32)
        self._gradient: np.ndarray | None = None
        self.counts: np.ndarray | None = None  # (n,) neighbours of every particle, last list
        self._candidates: tuple[np.ndarray, np.ndarray] | None = None

    def candidates(self, dtype) -> tuple[np.ndarray, np.ndarray]:
        """The per-thread candidate buffers of the list build (:func:`candidate_buffers`)."""
        if self._candidates is None or self._candidates[0].dtype != dtype:
            self._candidates = candidate_buffers(dtype)
        return self._candidates

    def get(self, pairs: int, dim: int, dtype) -> tuple[np.ndarray, np.ndarray]:
        """Storage for ``pairs`` pairs (its contents are whatever the last list left)."""
        g = self._gradient
        if g is None or g.shape[1] != dim or g.dtype != dtype:
            self._allocate(pairs, dim, dtype, kept=0)
        return self.grow(pairs, kept=0)

    def grow(self, pairs: int, kept: int) -> tuple[np.ndarray, np.ndarray]:
        """Storage for ``pairs`` pairs that keeps the first ``kept`` of the current one (the
        same arrays while they have room)."""
        if pairs > self._index.shape[0]:
            self._allocate(pairs, self._gradient.shape[1], self._gradient.dtype, kept)
        return self._index[:pairs], self._gradient[:pairs]

    def _allocate(self, pairs: int, dim: int, dtype, kept: int) -> None:
        capacity = int(pairs * 1.1) + 16
        index = np.empty(capacity, dtype=np.int32)
        gradient = np.empty((capacity, dim), dtype=dtype)
        if kept:
            index[:kept] = self._index[:kept]
            gradient[:kept] = self._gradient[:kept]
        self._index, self._gradient = index, gradient

    def reorder(self, order: np.ndarray) -> None:
        """The particles were reordered by ``order`` (new i is old order[i])."""
        if self.counts is not None and self.counts.shape[0] == order.shape[0]:
            self.counts = self.counts[order]
        else:
            self.counts = None

    def row_capacities(self, n: int) -> np.ndarray | None:
        """Row offsets of a one-pass fill in particle order, or None without counts.

        Each row gets its particle's last count plus ``margin`` (5 %) and 1 pair: in a time
        step a particle moves at most 0.4 particle diameters. Boundary lists change in bursts,
        when fluid reaches a wall, and take 50 %. Particles appended after the last list
        (emitted rows, at the end of the arrays) count as the last list's largest row; after a
        removal there are no counts. Rows that outgrow their capacity are written after all
        rows (:func:`find_neighbors`).
        """
        if self.counts is None or self.counts.shape[0] > n or self.counts.shape[0] == 0:
            return None
        known = self.counts.shape[0]
        capacity = np.empty(n, dtype=np.int64)
        capacity[:known] = self.counts
        # particles appended since (an emitter's rows) get the largest count of the last list
        capacity[known:] = self.counts.max()
        capacity += (self.margin * capacity).astype(np.int64) + 1
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(capacity, out=offsets[1:])
        return offsets


@dataclass
class NeighborList:
    """Neighbours of every query particle in (possibly gapped) compressed sparse rows.

    The neighbours of query particle i are ``index[start[i]:end[i]]`` and the kernel gradients
    grad_i W(x_i - x_j) of those pairs are the matching rows of ``gradient``. A list built in
    two passes has its rows one after another in particle order; one built in one pass has
    them in the order the particles were visited (their cell order) with gaps after some
    (entries of ``index`` and ``gradient`` outside every row are unused), so passes over pairs
    loop from ``start[i]`` to ``end[i]``, never to ``start[i + 1]``. ``start[n]`` is the end
    of the storage used.
    """

    start: np.ndarray  # (n + 1,) int64
    end: np.ndarray  # (n,) int64
    index: np.ndarray  # (storage,) int32
    gradient: np.ndarray  # (storage, dim)
    kernel_sum: np.ndarray | None = None  # (n,) sum_j weights_j W_ij, if weights were given

    def padded(self, count: int) -> NeighborList:
        """The list with empty rows for query particles n..count-1 appended (an MPI piece's
        ghosts, multisph.parallel.domain)."""
        n = self.end.shape[0]
        extra = count - n
        if extra <= 0:
            return self
        used = self.start[n]
        kernel_sum = None if self.kernel_sum is None else np.concatenate(
            [self.kernel_sum, np.zeros(extra, dtype=self.kernel_sum.dtype)])
        return NeighborList(np.concatenate([self.start[:n], np.full(extra + 1, used)]),
                            np.concatenate([self.end, np.full(extra, used)]), self.index,
                            self.gradient, kernel_sum)

    @property
    def pair_count(self) -> int:
        return int(self.counts().sum())

    def counts(self) -> np.ndarray:
        return self.end - self.start[:-1]

    def used(self) -> np.ndarray:
        """Storage positions of all listed pairs, row after row."""
        counts = self.counts()
        first = np.repeat(self.start[:-1] - np.concatenate(([0], np.cumsum(counts)[:-1])),
                          counts)
        return first + np.arange(int(counts.sum()), dtype=np.int64)

    def pairs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All pairs as flat arrays: (query particle, neighbour, kernel gradient)."""
        used = self.used()
        rows = np.repeat(np.arange(self.end.shape[0]), self.counts())
        return rows, self.index[used].astype(np.int64), self.gradient[used]

    def neighbors_of(self, i: int) -> np.ndarray:
        return self.index[self.start[i]:self.end[i]]

    def gradients_of(self, i: int) -> np.ndarray:
        return self.gradient[self.start[i]:self.end[i]]


def find_neighbors(
    query: np.ndarray,
    source: np.ndarray,
    grid: Grid,
    cell_start: np.ndarray,
    order: np.ndarray,
    kernel_kind: int = 0,
    exclude_self: bool = False,
    weights: np.ndarray | None = None,
    buffers: PairBuffers | None = None,
    query_order: np.ndarray | None = None,
) -> NeighborList:
    """All source particles within the support radius of every query particle.

    ``cell_start`` and ``order`` come from :func:`build_cells` on ``source``; ``query_order``
    (``order`` of :func:`build_cells` on ``query``; by default the query's memory order) is
    the order in which the query particles are visited, which changes the list's speed, not
    its rows. With
    ``exclude_self`` (query and source are the same set) a particle is not its own neighbour.
    With ``weights`` (one per source particle) the list also carries
    ``kernel_sum[i] = sum_j weights[j] W_ij`` over the listed pairs. With ``buffers`` the
    list's arrays are views into them (valid until the next list built with the same buffers),
    and once the buffers know the last list's counts the list is built in one pass over the
    candidates instead of two (a count and a fill), with gaps between rows.
    """
    nq = query.shape[0]
    dim = grid.dim
    h = query.dtype.type(grid.support_radius)  # distances in the positions' precision
    counts = np.zeros(nq, dtype=np.int32)
    start = np.zeros(nq + 1, dtype=np.int64)
    end = np.zeros(nq, dtype=np.int64)
    kernel_sum = None if weights is None else np.zeros(nq, dtype=query.dtype)
    if nq == 0 or source.shape[0] == 0:
        if buffers is not None:
            buffers.counts = None
        return NeighborList(start, end, np.empty(0, dtype=np.int32),
                            np.empty((0, dim), dtype=query.dtype), kernel_sum)
    if weights is None:
        weights = np.empty(0, dtype=query.dtype)
        kernel_sum_out = weights
    else:
        kernel_sum_out = kernel_sum
    if np.any(grid.period > 0.0) or dim == 1:
        args = (grid.lower, grid.inverse_cell_size, grid.dims, grid.period, grid.offset_low,
                grid.offset_high, cell_start, order, float(h), kernel_kind, exclude_self,
                weights)
        no_gradient = np.empty((0, dim), dtype=query.dtype)
        _neighbor_pass(query, source, *args, start, counts, no_gradient, kernel_sum_out, False)
        np.cumsum(counts, out=start[1:])
        index, gradient = _storage(int(start[-1]), dim, query.dtype, buffers)
        _neighbor_pass(query, source, *args, start, index, gradient, kernel_sum_out, True)
        end[:] = start[1:]  # periodic grids build every list in two passes
        return NeighborList(start, end, index, gradient, kernel_sum)
    # cells in float64, exactly as build_cells computes them, or a particle near a cell face
    # could be looked up one cell away from where it was stored
    constants = pair_constants(grid.support_radius, kernel_kind, dim, query.dtype)
    if query_order is None:
        query_order = np.arange(nq, dtype=np.int32)
    args = (grid.lower, grid.inverse_cell_size, grid.dims, cell_start, order, h, constants,
            kernel_kind, exclude_self, weights, query_order)
    work = buffers.candidates(query.dtype) if buffers is not None else candidate_buffers(
        query.dtype)
    offsets = buffers.row_capacities(nq) if buffers is not None else None
    if offsets is not None:
        # one pass into the rows' capacities, then the rows that outgrew theirs after all
        # rows, in the buffers' headroom (grown, the rows written kept, if they need more)
        rows_end = int(offsets[-1])
        index, gradient = _storage(rows_end, dim, query.dtype, buffers)
        start[:] = offsets
        _open_pass(query, source, *args, start, end, index, gradient, kernel_sum_out, counts,
                   2, *work)
        outgrown = np.flatnonzero(end < 0).astype(np.int32)
        spill_end = rows_end + int(counts[outgrown].sum())
        if outgrown.size:
            index, gradient = buffers.grow(spill_end, rows_end)
            start[outgrown] = rows_end + np.cumsum(counts[outgrown]) - counts[outgrown]
            _open_pass(query, source, *args[:-1], outgrown, start, end, index, gradient,
                       kernel_sum_out, counts, 1, *work)
        start[nq] = spill_end
        buffers.counts = counts
        return NeighborList(start, end, index, gradient, kernel_sum)
    no_gradient = np.empty((0, dim), dtype=query.dtype)
    _open_pass(query, source, *args, start, end, counts, no_gradient, kernel_sum_out, counts,
               0, *work)
    np.cumsum(counts, out=start[1:])
    index, gradient = _storage(int(start[-1]), dim, query.dtype, buffers)
    _open_pass(query, source, *args, start, end, index, gradient, kernel_sum_out, counts, 1,
               *work)
    if buffers is not None:
        buffers.counts = counts
    return NeighborList(start, end, index, gradient, kernel_sum)


def _storage(pairs: int, dim: int, dtype, buffers: PairBuffers | None):
    if buffers is not None:
        return buffers.get(pairs, dim, dtype)
    return np.empty(pairs, dtype=np.int32), np.empty((pairs, dim), dtype=dtype)
