"""Sums that do not depend on the order of their terms: the same on one process and on any
number of MPI processes, bit for bit.

A float64 term x = M 2^(e - 53) (M an integer below 2^53, from ``frexp``) is added exactly to
integer bins indexed by e, its mantissa split into a high part below 2^27 and a low part
below 2^26 so that 2^36 terms fit an int64 bin. Integer addition is associative, so the bins
of the pieces add up (an MPI allreduce) to the bins of the whole in any order, and the sum is
rounded to float64 once, from the exact integer total (Demmel & Hida 2004, "Accurate and
efficient floating point summation", SIAM J. Sci. Comput. 25, and the superaccumulators of
Collange et al. 2015, fixed-point bins per exponent). Used by the conjugate-gradient solve,
whose dot products would otherwise change with the pieces and grow through its iterations.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numba as nb
import numpy as np

OFFSET = 1100  # bin of exponent e is e + OFFSET (frexp exponents run from -1073 to 1024)
BINS = 2200
_SPLIT = 26


@nb.njit(cache=True)
def accumulate(values, bins):
    """Add every finite term of ``values`` exactly into ``bins`` (2, BINS) int64; returns the
    count of non-finite terms (which the sum then is NaN for)."""
    bad = 0
    for v in values:
        if v == 0.0:
            continue
        if not np.isfinite(v):
            bad += 1
            continue
        m, e = math.frexp(v)  # v = m 2^e, 0.5 <= |m| < 1
        whole = np.int64(m * 9007199254740992.0)  # m 2^53, exact
        high = whole >> _SPLIT
        bins[0, e + OFFSET] += high
        bins[1, e + OFFSET] += whole - (high << _SPLIT)
    return bad


def new_bins() -> np.ndarray:
    return np.zeros((2, BINS), dtype=np.int64)


def bins_value(bins: np.ndarray, bad: int = 0) -> float:
    """The float64 nearest to the exact sum held by ``bins``."""
    if bad:
        return float("nan")
    total = 0
    for index in np.flatnonzero(bins[0] | bins[1]):
        total += ((int(bins[0, index]) << _SPLIT) + int(bins[1, index])) << int(index)
    return float(Fraction(total, 1 << (OFFSET + 53)))


def exact_sum(values: np.ndarray) -> float:
    """The correctly rounded sum of ``values`` (float64), independent of their order."""
    bins = new_bins()
    bad = accumulate(np.ascontiguousarray(values, dtype=np.float64).ravel(), bins)
    return bins_value(bins, bad)
