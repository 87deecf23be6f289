"""The forces the fluid exerts on boundary entries (walls and bodies): the exact opposite of
the boundary part of each fluid particle's pressure force.

Fluid particle i feels from boundary particle b the pressure acceleration
a_ib = -s_i rest_i c k_i V_b grad W_ib (Akinci et al. 2012, eq. 8; k_i = p_i / rho_i^2 in the
multiphase formulation's density, s and rest its scale and rest value, c the boundary pressure
factor of :mod:`multisph.pressure.passes`), so b receives F_ib = -m_i a_ib. Each pair's force is
computed in parallel into the pair's slot of the boundary neighbour list, and the slots are
summed per boundary particle in one serial pass in particle order: deterministic, whatever
the thread count. Summed per ``[[boundaries]]`` entry they give its force and its torque about
a point.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from multisph.pressure.passes import BOUNDARY_PRESSURE_FACTOR


@nb.njit(cache=True, parallel=True)
def pair_pressure_forces(stiffness, mass, rest, scale, b_volume, b_start, b_end, b_index, b_grad,
                         factor, out):
    """out[s] = m_i s_i rest_i c k_i V_b grad W_ib for every fluid-boundary pair s (the force
    on b; module docstring)."""
    n = stiffness.shape[0]
    dim = b_grad.shape[1]
    for i in nb.prange(n):
        c = factor * mass[i] * scale[i] * rest[i] * stiffness[i]
        for s in range(b_start[i], b_end[i]):
            w = c * b_volume[b_index[s]]
            for k in range(dim):
                out[s, k] = w * b_grad[s, k]


@nb.njit(cache=True, parallel=True)
def add_pair_wall_pressure_forces(wall_pressure, phase, mass, rest, scale, b_volume, b_start,
                                  b_end, b_index, b_grad, out):
    """out[s] += m_i s_i V_b (p_b / rest_i) grad W_ib: the mirrored wall pressure p_b of i's
    phase (Adami et al. 2012, :mod:`multisph.boundary.adami2012`) in pair s."""
    n = mass.shape[0]
    dim = b_grad.shape[1]
    for i in nb.prange(n):
        c = mass[i] * scale[i] / rest[i]
        q = phase[i]
        for s in range(b_start[i], b_end[i]):
            b = b_index[s]
            w = c * b_volume[b] * wall_pressure[b, q]
            for k in range(dim):
                out[s, k] += w * b_grad[s, k]


def boundary_forces(sim, stiffness=None) -> np.ndarray:
    """The pressure force (N; per metre of depth in 2D) on every boundary particle:
    ``stiffness`` k_i = p_i / rho_i^2 of the fluid (default: from ``sim.state.pressure``,
    with the hydrostatic reference where the split applies, and the formulation's densities
    of the step), plus the wall pressures of the wall-pressure model where it has them."""
    bl, b = sim.boundary_neighbors, sim.boundary
    pair = boundary_pair_forces(sim, stiffness)
    forces = np.zeros((b.count, sim.state.dim))
    sum_pairs(bl.start, bl.end, bl.index, pair, forces)
    return forces


def boundary_pair_forces(sim, stiffness=None) -> np.ndarray:
    """The forces of :func:`boundary_forces` per fluid-boundary pair (the slots of the
    boundary neighbour list)."""
    s, f, bl, b = sim.state, sim.fields, sim.boundary_neighbors, sim.boundary
    if stiffness is None:
        density = f.density.astype(np.float64)
        stiffness = s.pressure.astype(np.float64) / (density * density)
    pair = np.zeros((bl.index.shape[0], s.dim))
    mass, rest, scale = (s.mass.astype(np.float64), f.rest.astype(np.float64),
                         f.scale.astype(np.float64))
    volume, gradient = b.volume.astype(np.float64), bl.gradient.astype(np.float64)
    pair_pressure_forces(np.asarray(stiffness, dtype=np.float64), mass, rest, scale, volume,
                         bl.start, bl.end, bl.index, gradient, BOUNDARY_PRESSURE_FACTOR, pair)
    wall = sim.wall_pressure.effective_pressure(sim)
    if wall is not None:
        phase, pressure = wall
        add_pair_wall_pressure_forces(pressure, phase, mass, rest, scale, volume, bl.start,
                                      bl.end, bl.index, gradient, pair)
    return pair


def pair_slots(b_start: np.ndarray, b_end: np.ndarray) -> np.ndarray:
    """The occupied slots of a (possibly gapped) neighbour list, in particle order."""
    counts = b_end - b_start[:-1]
    total = int(counts.sum())
    first = np.cumsum(counts) - counts
    return np.repeat(b_start[:-1], counts) + np.arange(total) - np.repeat(first, counts)


@nb.njit(cache=True)
def sum_pairs(b_start, b_end, b_index, pair, out):
    """out[b] += pair[s] over the rows of the (possibly gapped) neighbour list, in particle
    order: one serial pass, the same sums whatever the thread count."""
    dim = pair.shape[1]
    for i in range(b_end.shape[0]):
        for s in range(b_start[i], b_end[i]):
            b = b_index[s]
            for k in range(dim):
                out[b, k] += pair[s, k]


def entry_forces(sim, point=None) -> tuple[np.ndarray, np.ndarray]:
    """(force (E, dim), torque (E, 3)) on each ``[[boundaries]]`` entry; the torque about
    ``point`` (default: the origin), in 2D its z-component in the last column."""
    forces = boundary_forces(sim)
    b = sim.boundary
    entries = len(sim.scene.settings["boundaries"])
    total = np.zeros((entries, sim.dim))
    torque = np.zeros((entries, 3))
    arm = b.position.astype(np.float64) - (np.zeros(sim.dim) if point is None
                                             else np.asarray(point, dtype=np.float64))
    arm3 = np.zeros((b.count, 3))
    arm3[:, :sim.dim] = arm
    force3 = np.zeros((b.count, 3))
    force3[:, :sim.dim] = forces
    moments = np.cross(arm3, force3)
    for e in range(entries):
        mine = b.entry == e
        total[e] = forces[mine].sum(axis=0)
        torque[e] = moments[mine].sum(axis=0)
    return total, torque


@nb.njit(cache=True, parallel=True)
def body_gradients(position, b_position, b_volume, b_start, b_end, b_index, b_grad, body_of,
                   centre, period, gradient, moment, near):
    """Per fluid particle i and body e: gradient[i, e] = sum_b V_b grad W_ib and
    moment[i, e] = sum_b V_b (x_b - c_e) x grad W_ib over i's boundary neighbours b of body e
    (``body_of[b]``, -1 for static walls), 3 components (the strong coupling's sums,
    :mod:`multisph.bodies.layer`); ``near[i, e]``: i has a neighbour of body e."""
    n, dim = position.shape
    for i in nb.prange(n):
        for e in range(gradient.shape[1]):
            near[i, e] = False
            for k in range(3):
                gradient[i, e, k] = 0.0
                moment[i, e, k] = 0.0
        for s in range(b_start[i], b_end[i]):
            b = b_index[s]
            e = body_of[b]
            if e < 0:
                continue
            near[i, e] = True
            g0 = b_volume[b] * b_grad[s, 0]
            g1 = b_volume[b] * b_grad[s, 1]
            g2 = b_volume[b] * b_grad[s, 2] if dim > 2 else 0.0
            r0 = b_position[b, 0] - centre[e, 0]
            r1 = b_position[b, 1] - centre[e, 1]
            r2 = b_position[b, 2] - centre[e, 2] if dim > 2 else 0.0
            gradient[i, e, 0] += g0
            gradient[i, e, 1] += g1
            gradient[i, e, 2] += g2
            moment[i, e, 0] += r1 * g2 - r2 * g1
            moment[i, e, 1] += r2 * g0 - r0 * g2
            moment[i, e, 2] += r0 * g1 - r1 * g0
