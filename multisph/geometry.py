"""Displacements between particles in a box with periodic axes (minimum-image convention)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def minimum_image(d, period):
    """Displacement component on an axis with the given period (0: not periodic)."""
    if period > 0.0:
        return d - period * np.floor(d / period + 0.5)
    return d


@nb.njit(cache=True, inline="always")
def separation(a, i, b, j, period):
    """(x, y, z, r): the minimum-image displacement a_i - b_j (zeros beyond the dimension) and
    its length; components spelled out, since a loop over a run-time dimension is not
    unrolled."""
    dim = a.shape[1]
    d0 = minimum_image(a[i, 0] - b[j, 0], period[0])
    d1 = minimum_image(a[i, 1] - b[j, 1], period[1]) if dim > 1 else 0.0 * d0
    d2 = minimum_image(a[i, 2] - b[j, 2], period[2]) if dim > 2 else 0.0 * d0
    return d0, d1, d2, math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
