"""Symplectic Euler time integration and the speeds that the time step and the blow-up check
read ("tutorial": Koschier et al. 2019, "Smoothed particle hydrodynamics techniques for the
physics based simulation of fluids and solids", Eurographics tutorial, eq. 15-16):

    v(t + dt) = v(t) + dt a(t),   x(t + dt) = x(t) + dt v(t + dt)
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, parallel=True)
def max_speed(velocity):
    """max_i |v_i| (NaN propagates, so a blow-up is seen)."""
    n, dim = velocity.shape
    best = 0.0
    bad = 0
    for i in nb.prange(n):
        s = 0.0
        for k in range(dim):
            s += velocity[i, k] * velocity[i, k]
        if not (s == s):
            bad += 1
        best = max(best, s)
    if bad > 0:
        return np.nan
    return np.sqrt(best)


@nb.njit(cache=True, parallel=True)
def max_predicted_speed(velocity, acceleration, dt):
    """max_i |v_i + dt a_i|, the speed bound of the CFL condition (tutorial eq. 17), without a
    temporary array."""
    n, dim = velocity.shape
    best = 0.0
    for i in nb.prange(n):
        s = 0.0
        for k in range(dim):
            v = velocity[i, k] + dt * acceleration[i, k]
            s += v * v
        best = max(best, s)
    return np.sqrt(best)


@nb.njit(cache=True, parallel=True)
def integrate_positions(position, velocity, dt, lower, period):
    """x += dt v (symplectic Euler, tutorial eq. 16), wrapped back into [lower, lower + period)
    on periodic axes."""
    n, dim = position.shape
    for i in nb.prange(n):
        for k in range(dim):
            x = position[i, k] + dt * velocity[i, k]
            if period[k] > 0.0:
                x = lower[k] + (x - lower[k]) - period[k] * np.floor((x - lower[k]) / period[k])
            position[i, k] = x


@nb.njit(cache=True, parallel=True)
def add_to_velocity(velocity, acceleration, dt):
    """v += dt a (symplectic Euler, tutorial eq. 15)."""
    n, dim = velocity.shape
    for i in nb.prange(n):
        for k in range(dim):
            velocity[i, k] += dt * acceleration[i, k]


@nb.njit(cache=True, parallel=True)
def mark_outside(position, lower, upper, periodic, outside):
    """outside[i] = particle i is non-finite or outside [lower, upper] on a non-periodic axis;
    returns how many are (one pass, no temporaries)."""
    n, dim = position.shape
    count = 0
    for i in nb.prange(n):
        out = False
        for k in range(dim):
            x = position[i, k]
            if not np.isfinite(x):
                out = True
            elif not periodic[k] and (x < lower[k] or x > upper[k]):
                out = True
        outside[i] = out
        count += out
    return count
