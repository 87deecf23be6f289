"""SPH smoothing kernels, 2D and 3D, written for Numba.

All kernels take the *support radius* ``h`` (the distance beyond which W vanishes), as in
SPlisHSPlasH and the Koschier et al. 2019 tutorial. ``kind`` selects the kernel:

* ``CUBIC_SPLINE`` (0): Monaghan 1992 cubic B-spline, rescaled to support h
  (tutorial eq. 4; Monaghan, Ann. Rev. Astron. Astrophys. 30, 1992).
* ``WENDLAND_C2`` (1): Wendland 1995 C2 kernel, W = alpha (1 - q)^4 (1 + 4 q)
  (Dehnen & Aly 2012, Table 1).

``kernel_value`` returns W(r, h); ``kernel_gradient_factor`` returns (dW/dr) / r, so that
grad W(x_ij) = kernel_gradient_factor(|x_ij|, h) * x_ij; it is finite at r = 0.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

CUBIC_SPLINE = 0
WENDLAND_C2 = 1

KERNELS = {"cubic_spline": CUBIC_SPLINE, "wendland_c2": WENDLAND_C2}

# Fast-math flags of the hot pair loops: reassociation lets LLVM vectorise the sums (about 1.7x
# on the DFSPH passes). No 'nnan'/'ninf': NaNs must still reach the blow-up check.
FASTMATH = {"contract", "reassoc", "nsz", "arcp"}


@nb.njit(cache=True, inline="always")
def kernel_normalisation(h, kind, dim):
    """Normalisation constant sigma_d of the kernel for support radius h."""
    if kind == CUBIC_SPLINE:
        if dim == 3:
            return 8.0 / (math.pi * h * h * h)
        return 40.0 / (7.0 * math.pi * h * h)
    if dim == 3:
        return 21.0 / (2.0 * math.pi * h * h * h)
    return 7.0 / (math.pi * h * h)


@nb.njit(cache=True, inline="always")
def kernel_value_normalised(r, h, sigma, kind):
    """W(r, h) given the normalisation ``sigma`` (hoisted out of loops over pairs)."""
    q = r / h
    if q >= 1.0:
        return 0.0
    if kind == CUBIC_SPLINE:
        if q <= 0.5:
            return sigma * (6.0 * q * q * q - 6.0 * q * q + 1.0)
        s = 1.0 - q
        return sigma * 2.0 * s * s * s
    s = 1.0 - q
    return sigma * s * s * s * s * (1.0 + 4.0 * q)


@nb.njit(cache=True, inline="always")
def kernel_gradient_factor_normalised(r, h, sigma, kind):
    """(dW/dr) / r given the normalisation ``sigma``."""
    q = r / h
    if q >= 1.0:
        return 0.0
    if kind == CUBIC_SPLINE:
        # dW/dq = 6 sigma q (3q - 2) for q <= 1/2 and -6 sigma (1 - q)^2 beyond.
        if q <= 0.5:
            return 6.0 * sigma * (3.0 * q - 2.0) / (h * h)
        if r <= 0.0:
            return 0.0
        s = 1.0 - q
        return -6.0 * sigma * s * s / (h * r)
    # Wendland C2: dW/dq = -20 sigma q (1 - q)^3.
    s = 1.0 - q
    return -20.0 * sigma * s * s * s / (h * h)


def pair_constants(h: float, kind: int, dim: int, dtype) -> np.ndarray:
    """Constants of :func:`kernel_pair` in the precision of the positions.

    Numba evaluates a float32 expression with a float literal in float64; passing every
    constant as an element of a float32 array keeps the neighbour search's kernel evaluation
    in float32 (1 / h, sigma / h^2, sigma, then the polynomials' coefficients).
    """
    h = float(h)
    sigma = float(kernel_normalisation(h, kind, dim))
    return np.array([1.0 / h, sigma / (h * h), sigma, 0.5, 1.0, 2.0, 3.0, 6.0, 20.0, 4.0],
                    dtype=dtype)


@nb.njit(cache=True, inline="always")
def kernel_pair(r, kind, c):
    """((dW/dr) / r, W) at distance r, from the constants ``c`` of :func:`pair_constants`.

    The same kernels as :func:`kernel_gradient_factor_normalised` and
    :func:`kernel_value_normalised`, in the precision of ``c``.
    """
    q = r * c[0]
    one = c[4]
    s = one - q
    if q >= one:
        return q * 0, q * 0
    if kind == CUBIC_SPLINE:
        if q <= c[3]:
            return c[7] * c[1] * (c[6] * q - c[5]), c[2] * (c[7] * q * q * (q - one) + one)
        return -c[7] * c[1] * s * s / q, c[2] * c[5] * s * s * s
    # Wendland C2: dW/dq = -20 sigma q (1 - q)^3
    return -c[8] * c[1] * s * s * s, c[2] * s * s * s * s * (one + c[9] * q)


@nb.njit(cache=True, inline="always")
def kernel_value(r, h, kind, dim):
    """W(r, h): the kernel value at distance r."""
    return kernel_value_normalised(r, h, kernel_normalisation(h, kind, dim), kind)


@nb.njit(cache=True, inline="always")
def kernel_gradient_factor(r, h, kind, dim):
    """(dW/dr) / r, so that grad_i W_ij = factor * (x_i - x_j)."""
    return kernel_gradient_factor_normalised(r, h, kernel_normalisation(h, kind, dim), kind)


@nb.njit(cache=True, parallel=True)
def evaluate_kernel(r, h, kind, dim, out_value, out_factor):
    """Vectorised evaluation over an array of distances (tests and tabulation)."""
    for i in nb.prange(r.shape[0]):
        out_value[i] = kernel_value(r[i], h, kind, dim)
        out_factor[i] = kernel_gradient_factor(r[i], h, kind, dim)


def kernel(r: np.ndarray, h: float, name: str = "cubic_spline", dim: int = 3):
    """Python helper: (W, dW/dr / r) for an array of distances."""
    r = np.ascontiguousarray(r, dtype=np.float64)
    value = np.empty_like(r)
    factor = np.empty_like(r)
    evaluate_kernel(r, float(h), KERNELS[name], int(dim), value, factor)
    return value, factor


def lattice_volume(spacing: float, h: float, name: str = "cubic_spline", dim: int = 3) -> float:
    """Particle volume that makes a regular lattice of the given spacing sit at rest density.

    V = 1 / sum_j W(x_j) over the lattice points within the support. Setting m = rho0 V (rather
    than rho0 spacing^d) removes the initial density error of the kernel's discretisation
    (about 0.1 % for the cubic spline at h = 4 r in 2D, several % for wider supports); the
    same volume for every phase keeps m_a / rho_a = m_b / rho_b.
    """
    n = int(np.ceil(h / spacing)) + 1
    axis = np.arange(-n, n + 1) * spacing
    grids = np.meshgrid(*([axis] * dim), indexing="ij")
    r = np.sqrt(sum(g**2 for g in grids)).ravel()
    value, _ = kernel(r, h, name, dim)
    return float(1.0 / value.sum())
