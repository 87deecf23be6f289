"""Surface tension against empty space and adhesion to walls: Akinci, Akinci & Teschner 2013.

"Versatile surface tension and adhesion for SPH fluids", ACM Trans. Graph. 32(6), 182. The force
on particle i from a neighbour j is a cohesion term and a curvature (surface-minimising) term,

    F_coh_ij  = -gamma m_i m_j C(|x_ij|) x_ij / |x_ij|                (cohesion)
    F_curv_ij = -gamma m_i (n_i - n_j),  n_i = h sum_j (m_j / rho_j) grad_i W_ij  (curvature)
    F_ij      = K_ij (F_coh_ij + F_curv_ij),  K_ij = 2 rho0 / (rho_i + rho_j)

with x_ij = x_i - x_j, h the kernel support radius and the cohesion spline (3D)

    C(r) = 32 / (pi h^9) * { (h - r)^3 r^3                 h/2 < r <= h
                           { 2 (h - r)^3 r^3 - h^6 / 64    0 < r <= h/2
                           { 0                             otherwise.

The cohesion term attracts particles at distances beyond h/2 and repels them closer in; the
curvature term is a discrete surface area minimisation (n_i is a scaled colour gradient that only
differs from zero near the surface). K_ij >= 1 strengthens the force where particles are
under-dense, i.e. at the surface, which counters the clustering of surface particles. The
acceleration is a_i = sum_j F_ij / m_i.

Decisions of this implementation:

* 2D: the same radial shape with the normalisation 25280 / (627 pi h^8), chosen so that the 2D
  spline has the same integral over its support as the paper's 3D one,
  int C dA = int C dV = 79 / 336 (the paper's constant does not make the 3D integral 1, so
  "the same integral" is the closest analogue). The shape is unchanged: repulsive below
  r = 0.27 h, attractive beyond, strongest at r = h/2.
* gamma is the material's ``surface_tension``, used as the paper's gamma. Akinci's gamma is a
  model coefficient, not a tension in N/m: per unit mass the cohesion term is gamma m_j C
  (gamma in m^4 / (kg s^2) in 3D) and the curvature term gamma (n_i - n_j) (gamma in m / s^2),
  so the tension it produces in N/m depends on the resolution and the density and has to be
  calibrated (e.g. with a Laplace-pressure run) where a physical value matters.
* Forces act between particles of the same material only, with that material's gamma, and the
  normal n_i sums over neighbours of the same material only: to each material, every other
  fluid reads as empty space. At an interface between two fluids with this model the two
  surface tensions then add up (sigma_ab = sigma_a + sigma_b, Dupre's relation without
  adhesion between the fluids); an interfacial tension model adds its own term on top.
* Particles of one material share one mass (one particle volume, m = rho0 V), so the pair
  forces are antisymmetric and the total linear momentum is conserved.
* Adhesion to walls (the paper's eq. 6-7), with the material's ``adhesion`` as beta:

      F_adh_ik = -beta m_i Psi_k A(|x_ik|) x_ik / |x_ik|,  Psi_k = rho0_i V_k (Akinci 2012)
      A(r) = 0.007 / h^3.25 * (-4 r^2 / h + 6 r - 2 h)^(1/4)   h/2 < r <= h, else 0 (3D),

  an attraction towards every boundary particle k between h/2 and h. In 2D the constant is
  0.0108333 / h^2.25, chosen as for cohesion so that int A dA equals the 3D int A dV
  (4 pi 0.007 int_{1/2}^1 g(u) u^2 du = 2 pi c int_{1/2}^1 g(u) u du, g the bracket^(1/4) in
  units of h). Like gamma, beta is a model coefficient to calibrate, not a physical constant.
  Boundary particles take no part in the normals.
* Densities are the physical densities ``sim.state.density``; rho0 the material's rest density.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from multisph.geometry import separation
from multisph.kernels import FASTMATH
from multisph.tension.base import TensionModel

if TYPE_CHECKING:
    from multisph.simulation import Simulation

COHESION_2D = 25280.0 / 627.0  # C(r) = COHESION_2D / (pi h^8) * shape(r) in 2D
COHESION_3D = 32.0  # C(r) = 32 / (pi h^9) * shape(r) in 3D (Akinci et al. 2013)
ADHESION_3D = 0.007  # A(r) = 0.007 / h^3.25 * shape(r) in 3D (Akinci et al. 2013, eq. 7)
# A(r) = ADHESION_2D / h^2.25 * shape(r): the 2D spline with the 3D one's integral over its
# support, 2 * 0.007 * int g u^2 du / int g u du over u in [1/2, 1] (module docstring)
ADHESION_2D = 0.0108333


@nb.njit(cache=True, inline="always")
def adhesion_spline(r, h, normalisation):
    """A(r) of Akinci et al. 2013 (eq. 7): ``normalisation`` (0.007 / h^3.25 in 3D) times
    (-4 r^2 / h + 6 r - 2 h)^(1/4) for h/2 < r <= h, else 0."""
    if r > h or 2.0 * r <= h:
        return 0.0
    bracket = -4.0 * r * r / h + 6.0 * r - 2.0 * h
    if bracket <= 0.0:
        return 0.0
    return normalisation * math.sqrt(math.sqrt(bracket))


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def akinci_adhesion(position, rest_density, material, beta, boundary_position, b_volume,
                    b_start, b_end, b_index, h, normalisation, period, out):
    """a_i += -beta rho0_i sum_k V_k A(|x_ik|) x_ik / |x_ik| over the boundary neighbours k
    (Akinci et al. 2013, eq. 6, divided by m_i, with Psi_k = rho0_i V_k)."""
    n, dim = position.shape
    for i in nb.prange(n):
        b = beta[material[i]]
        if b <= 0.0:
            continue
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for s in range(b_start[i], b_end[i]):
            k = b_index[s]
            d0, d1, d2, r = separation(position, i, boundary_position, k, period)
            if r <= 0.0:
                continue
            w = b_volume[k] * adhesion_spline(r, h, normalisation) / r
            a0 += w * d0
            a1 += w * d1
            a2 += w * d2
        scale = b * rest_density[i]
        out[i, 0] -= scale * a0
        if dim > 1:
            out[i, 1] -= scale * a1
        if dim > 2:
            out[i, 2] -= scale * a2


@nb.njit(cache=True, inline="always")
def cohesion_spline(r, h, normalisation):
    """C(r) of Akinci et al. 2013: ``normalisation`` (32 / (pi h^9) in 3D) times
    (h - r)^3 r^3 for h/2 < r <= h, 2 (h - r)^3 r^3 - h^6 / 64 for 0 < r <= h/2, else 0."""
    if r > h or r <= 0.0:
        return 0.0
    s = h - r
    t = s * s * s * r * r * r
    if 2.0 * r > h:
        return normalisation * t
    h3 = h * h * h
    return normalisation * (2.0 * t - h3 * h3 / 64.0)


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def akinci_normals(mass, density, material, gamma, f_start, f_end, f_index, f_grad, h, normal):
    """n_i = h sum_j (m_j / rho_j) grad_i W_ij over the neighbours of i's material (Akinci et al.
    2013); 0 for materials without surface tension."""
    n = f_start.shape[0] - 1
    dim = f_grad.shape[1]
    for i in nb.prange(n):
        mi = material[i]
        n0 = 0.0
        n1 = 0.0
        n2 = 0.0
        if gamma[mi] > 0.0:
            for s in range(f_start[i], f_end[i]):
                j = f_index[s]
                if material[j] != mi:
                    continue
                v = mass[j] / density[j]
                n0 += v * f_grad[s, 0]
                if dim > 1:
                    n1 += v * f_grad[s, 1]
                if dim > 2:
                    n2 += v * f_grad[s, 2]
        normal[i, 0] = h * n0
        if dim > 1:
            normal[i, 1] = h * n1
        if dim > 2:
            normal[i, 2] = h * n2


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def akinci_acceleration(position, mass, density, rest_density, material, gamma, normal, f_start,
                        f_end, f_index, h, normalisation, period, out):
    """a_i += sum_j K_ij (-gamma m_j C(r_ij) x_ij / r_ij - gamma (n_i - n_j)),
    K_ij = 2 rho0 / (rho_i + rho_j), over neighbours j of i's material (Akinci et al. 2013,
    the pair force divided by m_i); ``normalisation`` is the constant of C (with its 1 / pi h^k)."""
    n, dim = position.shape
    for i in nb.prange(n):
        mi = material[i]
        g = gamma[mi]
        if g <= 0.0:
            continue
        rho0 = rest_density[i]
        n0 = normal[i, 0]
        n1 = normal[i, 1] if dim > 1 else 0.0
        n2 = normal[i, 2] if dim > 2 else 0.0
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for s in range(f_start[i], f_end[i]):
            j = f_index[s]
            if material[j] != mi:
                continue
            d0, d1, d2, r = separation(position, i, position, j, period)
            k = 2.0 * rho0 / (density[i] + density[j])
            coh = 0.0
            if r > 0.0:
                coh = mass[j] * cohesion_spline(r, h, normalisation) / r
            a0 -= k * (coh * d0 + (n0 - normal[j, 0]))
            if dim > 1:
                a1 -= k * (coh * d1 + (n1 - normal[j, 1]))
            if dim > 2:
                a2 -= k * (coh * d2 + (n2 - normal[j, 2]))
        out[i, 0] += g * a0
        if dim > 1:
            out[i, 1] += g * a1
        if dim > 2:
            out[i, 2] += g * a2


def adhesion_normalisation(h: float, dim: int) -> float:
    """The constant of A(r): 0.007 / h^3.25 in 3D (the paper), 0.0108333 / h^2.25 in 2D."""
    if dim == 3:
        return ADHESION_3D / h**3.25
    if dim == 2:
        return ADHESION_2D / h**2.25
    raise ValueError(f"akinci2013 adhesion needs a 2D or 3D scene, got dimension {dim}")


def cohesion_normalisation(h: float, dim: int) -> float:
    """The constant of C(r): 32 / (pi h^9) in 3D (the paper), 25280 / (627 pi h^8) in 2D."""
    if dim == 3:
        return COHESION_3D / (math.pi * h**9)
    if dim == 2:
        return COHESION_2D / (math.pi * h**8)
    raise ValueError(f"akinci2013 surface tension needs a 2D or 3D scene, got dimension {dim}")


class Akinci2013(TensionModel):
    """Cohesion and curvature forces with the per-material coefficient gamma
    (``surface_tension``); adhesion to walls is :class:`Akinci2013Adhesion`."""

    name = "akinci2013"

    def __init__(self, scene_settings: dict) -> None:
        super().__init__(scene_settings)
        self.gamma = np.array([float(m.get("surface_tension", 0.0))
                               for m in scene_settings["materials"]])
        self.normal: np.ndarray | None = None

    @property
    def active(self) -> bool:
        return bool(np.any(self.gamma > 0.0))

    def accelerate(self, sim: Simulation) -> None:
        s, fl = sim.state, sim.fluid_neighbors
        h = sim.support_radius
        gamma = self.gamma.astype(s.density.dtype)
        normal = sim.scratch("akinci_normal", s.acceleration)
        akinci_normals(s.mass, s.density, s.material, gamma, fl.start, fl.end, fl.index,
                       fl.gradient, h, normal)
        sim.halo_refresh(normal)  # under MPI: the ghosts' normals, which the force reads
        akinci_acceleration(s.position, s.mass, s.density, s.rest_density, s.material, gamma,
                            normal, fl.start, fl.end, fl.index, h,
                            cohesion_normalisation(h, sim.dim), sim.period, s.acceleration)
        self.normal = normal


class Akinci2013Adhesion(TensionModel):
    """Adhesion to walls (Akinci et al. 2013, eq. 6-7) with the per-material coefficient beta
    (``adhesion``), selected with the surface tension of ``[surface_tension] method =
    "akinci2013"``."""

    name = "akinci2013"

    def __init__(self, scene_settings: dict) -> None:
        super().__init__(scene_settings)
        self.beta = np.array([float(m.get("adhesion", 0.0))
                              for m in scene_settings["materials"]])

    @property
    def active(self) -> bool:
        return bool(np.any(self.beta > 0.0))

    def accelerate(self, sim: Simulation) -> None:
        s, b, bl = sim.state, sim.boundary, sim.boundary_neighbors
        if not b.position.shape[0]:
            return
        h = sim.support_radius
        akinci_adhesion(s.position, s.rest_density, s.material,
                        self.beta.astype(s.density.dtype), b.position, b.volume, bl.start,
                        bl.end, bl.index, h, adhesion_normalisation(h, sim.dim), sim.period,
                        s.acceleration)
