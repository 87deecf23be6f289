"""Versatile rigid-fluid coupling (Akinci et al. 2012, ACM TOG 31(4)): boundary volumes."""

from __future__ import annotations

import numpy as np

from multisph.neighbors import Grid, build_cells, find_neighbors
from multisph.operators import boundary_volumes


def compute_boundary_volumes(positions: np.ndarray, grid: Grid, kernel_kind: int,
                             dtype=np.float64) -> np.ndarray:
    """V_b = 1 / sum_k W_bk over neighbouring boundary particles (Akinci 2012, eq. 4).

    Sampling that is denser than the fluid gets smaller volumes, so the boundary's contribution
    to the fluid density does not depend on how finely it was sampled.
    """
    volume = np.empty(positions.shape[0], dtype=dtype)
    if positions.shape[0] == 0:
        return volume
    _, cell_start, order = build_cells(positions, grid)
    pairs = find_neighbors(positions, positions, grid, cell_start, order, kernel_kind, True)
    boundary_volumes(positions, pairs.start, pairs.end, pairs.index, grid.support_radius,
                     kernel_kind, grid.period, volume)
    return volume
