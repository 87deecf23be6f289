"""Fickian particle shifting (Xu, Stansby & Laurence 2009, J. Comput. Phys. 228; Lind, Xu,
Stansby & Rogers 2012, J. Comput. Phys. 231, eq. 20-23).

Particles are moved down the gradient of their concentration, the kernel sum C_i = sum_j V_j W_ij:

    delta r_i = -D_i grad C_i,   grad C_i = sum_j V_j grad W_ij + sum_b V_b grad W_ib,
    D_i = A h |v_i| dt                                          (Lind et al. 2012, eq. 22)

with A of order 1 (Lind et al. use 2) and h the smoothing length (half the support radius
here). Walls count as neighbours, so particles are pushed away from them as from crowded
fluid. The velocity is then carried to the shifted position by a first-order Taylor step,
v_i += (grad v)_i . delta r_i with (grad v)_i = sum_j V_j (v_j - v_i) (x) grad W_ij (Lind et
al. 2012, eq. 24; the same correction they apply to the pressure is not needed here, the
solvers recompute it).

Two choices the papers leave open, made here:
- The anti-pairing term R (W_ij / W(dx))^n of Lind et al. eq. 23 is left out (R = 0, Xu et al.
  2009's form): the pressure solvers keep pairs apart.
- Free surfaces: Lind et al. remove the normal component near a free surface; here particles
  whose kernel sum rho_i / rho0_i is below ``free_surface_threshold`` are not shifted at all,
  so a surface is not smeared. Shifting is meant for confined and periodic flows.
- Each shift is bounded by ``max_shift`` particle diameters.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from multisph.kernels import FASTMATH
from multisph.shifting.base import ShiftingModel

if TYPE_CHECKING:
    from multisph.simulation import Simulation


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def fickian_shift(velocity, weight, density, rest, f_start, f_end, f_index, f_grad, b_volume,
                  b_start, b_end, b_index, b_grad, diffusion, max_shift, threshold, correct, shift,
                  change):
    """delta r_i = -A h |v_i| dt grad C_i for interior particles (Lind et al. 2012, eq. 20-22;
    ``diffusion`` = A h dt, |delta r_i| at most ``max_shift``) and, with ``correct``, the velocity
    change dv_i = (grad v)_i . delta r_i (eq. 24) in ``change``.

    One neighbour loop gathers grad C_i = sum_j V_j grad W_ij (+ walls) and the velocity
    gradient (grad v)_i = sum_j V_j (v_j - v_i) (x) grad W_ij, V_j = w_j / rho_j (m_j / rho_j, or
    1 / delta_j with density contrast). Particles below the free-surface threshold get no shift
    and no change. Axes beyond ``dim`` carry zeros.
    """
    n, dim = velocity.shape
    for i in nb.prange(n):
        for k in range(dim):
            shift[i, k] = 0.0
            change[i, k] = 0.0
        if density[i] < threshold * rest[i]:
            continue
        vi0 = velocity[i, 0]
        vi1 = velocity[i, 1] if dim > 1 else 0.0
        vi2 = velocity[i, 2] if dim > 2 else 0.0
        c0 = c1 = c2 = 0.0  # grad C
        g00 = g01 = g02 = g10 = g11 = g12 = g20 = g21 = g22 = 0.0  # grad v, g_ab = d v_a / d x_b
        for s in range(f_start[i], f_end[i]):
            j = f_index[s]
            v = weight[j] / density[j]
            w0 = v * f_grad[s, 0]
            w1 = v * f_grad[s, 1] if dim > 1 else 0.0
            w2 = v * f_grad[s, 2] if dim > 2 else 0.0
            c0 += w0
            c1 += w1
            c2 += w2
            if correct:
                u0 = velocity[j, 0] - vi0
                u1 = velocity[j, 1] - vi1 if dim > 1 else 0.0
                u2 = velocity[j, 2] - vi2 if dim > 2 else 0.0
                g00 += u0 * w0
                g01 += u0 * w1
                g02 += u0 * w2
                g10 += u1 * w0
                g11 += u1 * w1
                g12 += u1 * w2
                g20 += u2 * w0
                g21 += u2 * w1
                g22 += u2 * w2
        for s in range(b_start[i], b_end[i]):
            v = b_volume[b_index[s]]
            c0 += v * b_grad[s, 0]
            if dim > 1:
                c1 += v * b_grad[s, 1]
            if dim > 2:
                c2 += v * b_grad[s, 2]
        scale = -diffusion * np.sqrt(vi0 * vi0 + vi1 * vi1 + vi2 * vi2)
        d0 = scale * c0
        d1 = scale * c1
        d2 = scale * c2
        length = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if length > max_shift:
            f = max_shift / length
            d0 *= f
            d1 *= f
            d2 *= f
        shift[i, 0] = d0
        change[i, 0] = g00 * d0 + g01 * d1 + g02 * d2
        if dim > 1:
            shift[i, 1] = d1
            change[i, 1] = g10 * d0 + g11 * d1 + g12 * d2
        if dim > 2:
            shift[i, 2] = d2
            change[i, 2] = g20 * d0 + g21 * d1 + g22 * d2


class Lind2012(ShiftingModel):
    """Fickian shifting with coefficient ``coefficient`` (A), bounded by ``max_shift``
    particle diameters per step; ``velocity_correction`` carries v to the new position."""

    name = "lind2012"
    scene_keys = {
        "coefficient": ("float", 2.0, "positive",  # A of D = A h |v| dt
                        "A in the shift above."),
        "max_shift": ("float", 0.1, (0.0, 0.5),  # per step, in particle diameters
                      "Largest shift per step, in particle diameters."),
        "free_surface_threshold": ("float", 0.95, (0.0, 1.0), (
            "Particles whose kernel sum rho / rho0 is below this are not shifted, so free "
            "surfaces stay sharp.")),
        "velocity_correction": ("bool", True, None, (
            "Carry the velocity to the shifted position by a first-order Taylor step "
            "(Lind et al. 2012, eq. 24).")),
    }

    def __init__(self, settings: dict) -> None:
        super().__init__(settings)
        self.coefficient = float(settings.get("coefficient", 2.0))
        self.max_shift = float(settings.get("max_shift", 0.1))
        self.threshold = float(settings.get("free_surface_threshold", 0.95))
        self.velocity_correction = bool(settings.get("velocity_correction", True))

    def correct_positions(self, sim: Simulation, dt: float) -> None:
        s, f = sim.state, sim.fields
        delta = sim.scratch("shift", s.position)
        change = sim.scratch("shift_velocity", s.velocity)
        diffusion = self.coefficient * sim.smoothing_length * dt
        fickian_shift(s.velocity, f.weight, f.density, f.rest, *sim.pair_arrays(),
                      sim.dtype(diffusion),
                      sim.dtype(self.max_shift * sim.particle_diameter), sim.dtype(self.threshold),
                      self.velocity_correction, delta, change)
        s.velocity += change
        s.position += delta
