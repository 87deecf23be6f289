"""The pressure passes of the solvers: one Numba pass over the pairs per equation.

Each pass loops over fluid particles i in parallel and over their neighbours from the CSR lists
of :mod:`multisph.neighbors` (``f_start``, ``f_index``, ``f_grad`` for fluid neighbours,
``b_start``, ``b_index``, ``b_grad`` for boundary neighbours), in a multiphase formulation's
fields (:mod:`multisph.multiphase.base`): neighbour weights w (``weight``), the relative rest
value (``rest``) and the force scale s. Boundary particles follow Akinci et al. 2012 (ACM TOG
31(4)): a boundary particle b of volume V_b acts on fluid particle i like a fluid particle of
weight rest_i V_b (their eq. 5-6 with psi_b = rho0_i V_b), so a boundary acts on every phase by
volume, not by one phase's density. "Tutorial" is Koschier et al. 2019, "Smoothed particle
hydrodynamics techniques for the physics based simulation of fluids and solids" (Eurographics).

Pressure enters every pass as k = p / rho^2 (``p_over_rho2``), the form of the symmetric
pressure force; WCSPH's state equation and DFSPH's and IISPH's iterations produce it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numba as nb

from multisph.density import particle_density_change
from multisph.kernels import FASTMATH

# Akinci et al. 2012, eq. 8: a boundary particle pushes with the fluid particle's own pressure,
# F = -m_i rho0_i V_b p_i / rho_i^2 grad W_ib (factor 1, as in SPlisHSPlasH). Mirroring the
# pressure symmetrically (factor 2) makes the wall row's pressure hydrostatic, but was measured
# to destabilise the Jacobi iteration of DFSPH here, so it is not used.
BOUNDARY_PRESSURE_FACTOR = 1.0


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def dfsph_factor(weight, rest, scale, f_start, f_end, f_index, f_grad, b_volume, b_start,
                 b_end, b_index, b_grad, factor):
    """alpha_i = 1 / (s_i (G_f + c G_b) . (G_f + G_b) + w_i sum_j s_j w_j |grad W_ij|^2).

    Bender & Koschier 2017, eq. 11 (the DFSPH factor, here without the 1/rho_i of their kappa,
    because the iterate is k_i = p_i / rho_i^2), with G_f = sum_j w_j grad W_ij,
    G_b = sum_b rest_i V_b grad W_ib and c the boundary pressure factor (the velocity change of
    i due to its own k_i is -dt s_i k_i (G_f + c G_b), that of j is dt s_j w_i k_i
    grad W_ij). s is the force scale of the formulation (:mod:`multisph.multiphase`): 1 for
    standard SPH, 1 / rho0 for density contrast, where it makes the factor the diagonal of a
    variable-density pressure equation. Boundary neighbours do not move, so they are absent
    from the last sum.
    """
    for i in nb.prange(factor.shape[0]):
        _pressure_pass(i, False, True, False, factor, weight, rest, scale, f_start,
                       f_end, f_index, f_grad, b_volume, b_start, b_end, b_index, b_grad, 0.0,
                       f_grad[:0], factor)


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def dfsph_factor_weighted(weight, rest, scale, f_start, f_end, f_index, f_grad, b_volume,
                          b_start, b_end, b_index, b_grad, factor):
    """:func:`dfsph_factor` of the density-weighted pair pressure (:func:`_pressure_pass`)."""
    for i in nb.prange(factor.shape[0]):
        _pressure_pass(i, False, True, True, factor, weight, rest, scale, f_start,
                       f_end, f_index, f_grad, b_volume, b_start, b_end, b_index, b_grad, 0.0,
                       f_grad[:0], factor)


@nb.njit(cache=True, inline="always")
def _factor_from_sums(scale_i, weight_i, g0, g1, g2, h0, h1, h2, b0, b1, b2, squares):
    """alpha_i of :func:`dfsph_factor` from its sums G_f, G_b and sum_j s_j w_j |grad W|^2,
    and H_f, the sum that k_i moves i with (G_f for the plain pass, see
    :func:`_pressure_pass` for the weighted one)."""
    c = BOUNDARY_PRESSURE_FACTOR
    total = scale_i * ((h0 + c * b0) * (g0 + b0) + (h1 + c * b1) * (g1 + b1)
                       + (h2 + c * b2) * (g2 + b2)) + weight_i * squares
    return 1.0 / total if total > 0.0 else 0.0


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def dfsph_jacobi_update(
    velocity, density, weight, rest, factor, f_start, f_end, f_index, f_grad, b_volume,
    b_start, b_end, b_index, b_grad, b_velocity, dt, use_density, clamp_negative, min_neighbors,
    relaxation, p_over_rho2, b_extra_count, errors,
):
    """One DFSPH source evaluation: ``errors`` receives every particle's relative error
    |s_i| / rest_i, whose mean the solve checks (an exact sum, the same on any number of
    threads and MPI processes: :func:`multisph.simulation.Simulation.exact_sum`).

    Constant-density solver (``use_density``): s_i = rho_i + dt D rho_i/Dt - rest_i, the
    density predicted after the step minus the rest density (Bender & Koschier 2017,
    eq. 12-13).
    Divergence-free solver: s_i = dt D rho_i / Dt (their eq. 9), set to zero for particles with
    fewer than ``min_neighbors`` neighbours, as SPlisHSPlasH does (``b_extra_count``, empty or
    one per particle: the boundary neighbours a volume map's virtual particle stands for beyond
    itself, multisph.boundary.maps). Compression-only sources are
    clamped at zero at a free surface. ``p_over_rho2`` receives this iteration's
    k_i = p_i / rho_i^2 = omega s_i alpha_i / dt^2, with the relaxation omega of a relaxed
    Jacobi iteration (Ihmsen et al. 2014, IISPH, eq. 14).
    """
    n = velocity.shape[0]
    scale = relaxation / (dt * dt)
    for i in nb.prange(n):
        change = particle_density_change(i, velocity, weight, rest, f_start, f_end, f_index,
                                         f_grad, b_volume, b_start, b_end, b_index, b_grad,
                                         b_velocity)
        if use_density:
            source = density[i] + dt * change - rest[i]
        else:
            source = dt * change
            count = f_end[i] - f_start[i] + b_end[i] - b_start[i]
            if b_extra_count.shape[0] > 0:
                count += b_extra_count[i]
            if count < min_neighbors:
                source = 0.0
        if clamp_negative and source < 0.0:
            source = 0.0
        p_over_rho2[i] = source * factor[i] * scale
        errors[i] = abs(source) / rest[i]


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def add_pressure_acceleration(
    p_over_rho2, weight, rest, force_scale, f_start, f_end, f_index, f_grad, b_volume, b_start,
    b_end, b_index, b_grad, scale, out,
):
    """out_i -= scale s_i (sum_j w_j (k_i + k_j) grad W_ij + c sum_b rest_i V_b k_i grad W_ib).

    The symmetric pressure acceleration with k = p / rho^2 (tutorial eq. 34; Akinci 2012 eq. 8
    for the boundary term, c = BOUNDARY_PRESSURE_FACTOR = 1); s_i = ``force_scale`` is the
    formulation's factor (:mod:`multisph.multiphase`). DFSPH applies it to velocities
    (scale = dt), WCSPH to accelerations (scale = 1).
    """
    for i in nb.prange(out.shape[0]):
        _pressure_pass(i, True, False, False, p_over_rho2, weight, rest, force_scale,
                       f_start, f_end, f_index, f_grad, b_volume, b_start, b_end, b_index, b_grad,
                       scale, out, out[:0, 0])


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def add_pressure_acceleration_weighted(
    p_over_rho2, weight, rest, force_scale, f_start, f_end, f_index, f_grad, b_volume, b_start,
    b_end, b_index, b_grad, scale, out,
):
    """:func:`add_pressure_acceleration` with Hu & Adams' (2006) density-weighted pair
    pressure (:func:`_pressure_pass`)."""
    for i in nb.prange(out.shape[0]):
        _pressure_pass(i, True, False, True, p_over_rho2, weight, rest, force_scale,
                       f_start, f_end, f_index, f_grad, b_volume, b_start, b_end, b_index, b_grad,
                       scale, out, out[:0, 0])


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def add_pressure_acceleration_and_factor(
    p_over_rho2, weight, rest, force_scale, f_start, f_end, f_index, f_grad, b_volume, b_start,
    b_end, b_index, b_grad, scale, out, factor,
):
    """:func:`add_pressure_acceleration`, computing the DFSPH factor alpha_i of
    :func:`dfsph_factor` (same weights, rest values and scales) on the way: DFSPH's first warm
    start of a step saves that pass over the pairs (7.6 to 4.5 ms for both at 60 k)."""
    for i in nb.prange(out.shape[0]):
        _pressure_pass(i, True, True, False, p_over_rho2, weight, rest, force_scale,
                       f_start, f_end, f_index, f_grad, b_volume, b_start, b_end, b_index, b_grad,
                       scale, out, factor)


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def add_pressure_acceleration_and_factor_weighted(
    p_over_rho2, weight, rest, force_scale, f_start, f_end, f_index, f_grad, b_volume, b_start,
    b_end, b_index, b_grad, scale, out, factor,
):
    """:func:`add_pressure_acceleration_and_factor` of the density-weighted pair pressure."""
    for i in nb.prange(out.shape[0]):
        _pressure_pass(i, True, True, True, p_over_rho2, weight, rest, force_scale,
                       f_start, f_end, f_index, f_grad, b_volume, b_start, b_end, b_index, b_grad,
                       scale, out, factor)


class PressurePasses(NamedTuple):
    """The pressure passes of one pair pressure: plain (k_i + k_j) or density-weighted."""

    accelerate: Callable
    accelerate_and_factor: Callable
    factor: Callable


PLAIN_PASSES = PressurePasses(add_pressure_acceleration, add_pressure_acceleration_and_factor,
                              dfsph_factor)
WEIGHTED_PASSES = PressurePasses(add_pressure_acceleration_weighted,
                                 add_pressure_acceleration_and_factor_weighted,
                                 dfsph_factor_weighted)


def pressure_passes(fields) -> PressurePasses:
    """The passes for a formulation's fields (``fields.density_weighted``)."""
    return WEIGHTED_PASSES if fields.density_weighted else PLAIN_PASSES


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _pressure_pass(i, accelerate, with_factor, weighted, p_over_rho2, weight, rest,
                   force_scale, f_start, f_end, f_index, f_grad, b_volume, b_start, b_end, b_index,
                   b_grad, scale, out, factor):
    """One particle of the passes over its pairs that :func:`add_pressure_acceleration`,
    :func:`add_pressure_acceleration_and_factor` and :func:`dfsph_factor` make: the pressure
    acceleration (``accelerate``), the DFSPH factor (``with_factor``) or both. The flags are
    constants of each caller, so the branches on them vanish (a run-time flag stopped the
    loop's vectorisation: 2.9 to 4.2 ms per pass). ``out`` gives the dimension even when empty.

    ``weighted``: the pair's k is Hu & Adams' (2006) inter-particle average
    2 (s_i k_i + s_j k_j) / (s_i + s_j) instead of k_i + k_j (with s = 1 / rho0 under density
    contrast: (rho0_j p_i + rho0_i p_j) / (rho0_i + rho0_j), their eq. 9 with the densities at
    rest), and the factor is the diagonal of that operator: k_i enters pair ij with
    beta_ij = 2 s_i / (s_i + s_j), so alpha_i = 1 / (s_i (H_f + c G_b) . (G_f + G_b)
    + w_i sum_j s_j beta_ij w_j |grad W_ij|^2) with H_f = sum_j beta_ij w_j grad W_ij. Equal
    scales give beta = 1 and the plain pass.
    """
    dim = out.shape[1]
    ki = p_over_rho2[i] if accelerate else 0.0
    si_pair = force_scale[i]
    h0 = 0.0
    h1 = 0.0
    h2 = 0.0
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    g0 = 0.0
    g1 = 0.0
    g2 = 0.0
    squares = 0.0
    for s in range(f_start[i], f_end[i]):
        j = f_index[s]
        gx = f_grad[s, 0]
        gy = f_grad[s, 1] if dim > 1 else gx * 0
        gz = f_grad[s, 2] if dim > 2 else gx * 0
        w = weight[j]
        if weighted:  # beta_ij, the weight of k_i in pair ij, and beta_ji that of k_j
            sj = force_scale[j]
            inverse = 1.0 / (si_pair + sj)
            beta = 2.0 * si_pair * inverse
            hw = beta * w
            sw = sj * hw
        else:
            sw = force_scale[j] * w
        if accelerate:
            if weighted:
                c = w * (beta * ki + 2.0 * sj * inverse * p_over_rho2[j])
            else:
                c = w * (ki + p_over_rho2[j])
            a0 += c * gx
            a1 += c * gy
            a2 += c * gz
        if with_factor:
            g0 += w * gx
            g1 += w * gy
            g2 += w * gz
            if weighted:
                h0 += hw * gx
                h1 += hw * gy
                h2 += hw * gz
            squares += sw * (gx * gx + gy * gy + gz * gz)
    cb = BOUNDARY_PRESSURE_FACTOR * rest[i] * ki
    b0 = 0.0
    b1 = 0.0
    b2 = 0.0
    for s in range(b_start[i], b_end[i]):
        w = rest[i] * b_volume[b_index[s]]
        gx = b_grad[s, 0]
        gy = b_grad[s, 1] if dim > 1 else gx * 0
        gz = b_grad[s, 2] if dim > 2 else gx * 0
        if accelerate:
            c = cb * b_volume[b_index[s]]
            a0 += c * gx
            a1 += c * gy
            a2 += c * gz
        if with_factor:
            b0 += w * gx
            b1 += w * gy
            b2 += w * gz
    if with_factor:
        if weighted:
            factor[i] = _factor_from_sums(force_scale[i], weight[i], g0, g1, g2, h0, h1, h2, b0,
                                          b1, b2, squares)
        else:
            factor[i] = _factor_from_sums(force_scale[i], weight[i], g0, g1, g2, g0, g1, g2, b0,
                                          b1, b2, squares)
    if accelerate:
        si = scale * force_scale[i]
        out[i, 0] -= si * a0
        if dim > 1:
            out[i, 1] -= si * a1
        if dim > 2:
            out[i, 2] -= si * a2
