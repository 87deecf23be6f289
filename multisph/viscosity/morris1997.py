"""Physical viscosity of Morris, Fox & Zhu 1997 (J. Comput. Phys. 136, eq. 8)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from multisph.bodies.forces import sum_pairs
from multisph.geometry import pair_r2_dot, wall_pair
from multisph.kernels import FASTMATH
from multisph.viscosity.base import ViscosityModel

if TYPE_CHECKING:
    from multisph.simulation import Simulation


@nb.njit(cache=True, inline="always")
def no_slip_extrapolation(front, depth, spacing):
    """beta = min(1.5, 1 + d_b / d_i) of the extrapolated wall velocity v_ib = beta v_i (Morris
    et al. 1997, section 3.3): ``front`` the fluid particle's distance along the wall normal to
    the boundary particle, ``depth`` d_b the boundary particle's depth behind the wall plane,
    so d_i = front - d_b, kept at least half a ``spacing`` (a particle on the wall plane)."""
    return min(1.5, 1.0 + depth / max(front - depth, 0.5 * spacing))


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def morris_viscosity(
    position, velocity, density, weight, force_scale, rest_density, nu, f_start, f_end, f_index,
    f_grad, b_position, b_volume, b_normal, b_depth, b_start, b_end, b_index, b_grad,
    b_no_slip, b_velocity, smoothing_length, spacing, any_no_slip, period, out, mass,
    reaction,
):
    """a_i += s_i sum_j w_j (mu_i + mu_j) / (rho_i rho_j) (x_ij . grad W_ij) / (r_ij^2 + 0.01 h^2)
    v_ij.

    Morris et al. 1997, eq. 8, with dynamic viscosity mu = rho0 nu per particle. ``density``,
    ``weight`` (w) and s = ``force_scale`` are the multiphase formulation's fields (weights w and
    densities; in the density-contrast formulation this is the viscosity force of Solenthaler
    & Pajarola 2008, eq. 8, with m_j / rho_j = 1 / delta_j). The boundary particles b with
    ``b_no_slip[b]`` (no-slip walls) enter with mass rho0_i V_b, density rho0_i and the
    fluid's viscosity, and with the extrapolated velocity of Morris et al. 1997 (section 3.3):
    v_i - v_ib = beta (v_i - v_b), beta = min(1.5, 1 + d_b / d_i), v_b the wall's velocity at b
    (zero on static walls, :mod:`multisph.bodies`), where d_b is the boundary particle's depth
    behind the wall plane and d_i the fluid particle's distance in front of it, so that the
    velocity vanishes on the wall plane itself rather than on the boundary particles. The
    others (free-slip walls) do not enter: no shear stress acts across the wall, so the
    velocity gradient normal to it vanishes there. ``any_no_slip`` (some b is no-slip) skips
    the walls' pairs where none is.

    ``reaction`` (one row per boundary pair, or none) receives the force on each no-slip
    boundary particle, -m_i s_i c_ib (v_i - v_b), the exact opposite of its term here (the
    bodies' viscous force, :mod:`multisph.bodies.layer`).

    Components are spelled out (a loop over a run-time dim is not unrolled) and 1 / rho_i is
    taken out of the sum: 12 to 8 ms per call on the benchmark dam break.
    """
    n, dim = position.shape
    eps = 0.01 * smoothing_length * smoothing_length
    for i in nb.prange(n):
        mu_i = rest_density[i] * nu[i]
        x0 = position[i, 0]
        x1 = position[i, 1] if dim > 1 else 0.0
        x2 = position[i, 2] if dim > 2 else 0.0
        v0 = velocity[i, 0]
        v1 = velocity[i, 1] if dim > 1 else 0.0
        v2 = velocity[i, 2] if dim > 2 else 0.0
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for s in range(f_start[i], f_end[i]):
            j = f_index[s]
            r2, dot = pair_r2_dot(x0, x1, x2, position, j, f_grad, s, period)
            mu_j = rest_density[j] * nu[j]
            c = weight[j] * (mu_i + mu_j) / density[j] * dot / (r2 + eps)
            a0 += c * (v0 - velocity[j, 0])
            if dim > 1:
                a1 += c * (v1 - velocity[j, 1])
            if dim > 2:
                a2 += c * (v2 - velocity[j, 2])
        inv_rho = 1.0 / density[i]
        a0 *= inv_rho
        a1 *= inv_rho
        a2 *= inv_rho
        if any_no_slip:
            for s in range(b_start[i], b_end[i]):
                b = b_index[s]
                if not b_no_slip[b]:
                    continue
                r2, dot, front = wall_pair(position, i, b_position, b, b_normal, b_grad, s,
                                           period)
                beta = no_slip_extrapolation(front, b_depth[b], spacing)
                c = beta * b_volume[b] * 2.0 * mu_i / density[i] * dot / (r2 + eps)
                a0 += c * (v0 - b_velocity[b, 0])
                if dim > 1:
                    a1 += c * (v1 - b_velocity[b, 1])
                if dim > 2:
                    a2 += c * (v2 - b_velocity[b, 2])
                if reaction.shape[0] > 0:  # the force on b: -m_i s_i c (v_i - v_b)
                    w = -mass[i] * force_scale[i] * c
                    for k in range(dim):
                        reaction[s, k] = w * (velocity[i, k] - b_velocity[b, k])
        si = force_scale[i]
        out[i, 0] += si * a0
        if dim > 1:
            out[i, 1] += si * a1
        if dim > 2:
            out[i, 2] += si * a2


class Morris1997(ViscosityModel):
    """Laplacian viscosity with kinematic viscosity in m^2/s per material; each boundary
    particle is a no-slip or a free-slip wall by its flag ``sim.boundary.no_slip``."""

    name = "morris1997"

    def accelerate(self, sim: Simulation) -> None:
        s, fl, bl, b, f = (sim.state, sim.fluid_neighbors, sim.boundary_neighbors, sim.boundary,
                           sim.fields)
        # dynamic bodies with no-slip walls: the exact opposite of the walls' viscous force
        # per pair, written by the same pass
        react = bool(sim.bodies.dynamic) and bool(b.no_slip.any())
        pair = np.zeros((bl.index.shape[0] if react else 0, sim.dim), dtype=s.velocity.dtype)
        morris_viscosity(
            s.position, s.velocity, f.density, f.weight, f.scale, s.rest_density,
            s.kinematic_viscosity,
            fl.start, fl.end, fl.index, fl.gradient, b.position, b.volume, b.normal, b.depth,
            bl.start, bl.end, bl.index, bl.gradient, b.no_slip, b.velocity,
            sim.smoothing_length, sim.particle_diameter, bool(b.no_slip.any()), sim.period,
            s.acceleration, s.mass, pair,
        )
        if react:
            forces = np.zeros((b.count, sim.dim))
            sum_pairs(bl.start, bl.end, bl.index, pair, forces)
            sim.body_viscous_forces = forces
            sim.body_viscous_pairs = pair  # the bodies' totals are exact sums over pairs

    def time_step_limit(self, sim: Simulation) -> float:
        """Explicit viscous stability, dt <= 0.125 h^2 / nu (Morris et al. 1997, eq. 11).

        Between phases a pair carries (mu_i + mu_j) / 2, so a light particle next to a viscous
        heavy one diffuses momentum with nu_eff = (mu_i + mu_max) / (2 rho0_i): the bound uses
        the largest such nu_eff (nu itself for one phase).
        """
        s = sim.state
        if not s.count:
            return float("inf")
        mu = s.rest_density * s.kinematic_viscosity
        nu = float(np.max((mu + sim.global_max(float(mu.max()))) / (2.0 * s.rest_density)))
        if nu <= 0.0:
            return float("inf")
        return 0.125 * sim.smoothing_length**2 / nu
