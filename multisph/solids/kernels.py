"""The Numba passes of the elastic solids (:mod:`multisph.solids`), over the solids' own
numbering: particle e of the solids has its reference position X_e, volume V_e and reference
neighbours (a CSR list ``start``, ``index`` in the same numbering, fixed at the start), and
``alive[e]`` is false once the particle has left the domain.

The discretisation is the total Lagrangian one of the tutorial (Koschier et al. 2019, sec. 6;
Peer et al. 2018, eq. 8-10), written as the gradient of an energy so that every pair's forces
are equal and opposite:

- corrected reference gradients a_ej = L_e grad W(X_e - X_j) with the correction
  L_e = (sum_j V_j (X_j - X_e) grad W(X_e - X_j)^T)^-1 (Bonet & Lok 1999, eq. 44), so that
  the deformation gradient F_e = sum_j V_j (x_j - x_e) a_ej^T is exact for every affine
  motion, at free surfaces too;
- the energy E = sum_e V_e Psi(F_e) with the corotated linear Psi
  = mu |sym(R^T F) - I|^2 + lambda / 2 tr(sym(R^T F) - I)^2, whose stress is
  P = R (2 mu eps + lambda tr(eps) I), eps = sym(R^T F) - I, for the rotation R of the method;
- the force f_e = -dE/dx_e = sum_j V_e V_j (P_e L_e + P_j L_j) grad W(X_e - X_j);
- the zero-energy-mode control: the energy k / 2 sum_e sum_j w_ej |x_j - x_e - F_e X_je|^2
  with w_ej = V_e V_j W(X_ej) / |X_ej|^2 and F held (Kugelstadt et al. 2021, eq. 17), whose
  force is f_e = k sum_j w_ej (2 (x_j - x_e) - (F_e + F_j) (X_j - X_e)), or its part along
  each pair (Ganzenmueller 2015, "An hourglass control algorithm for Lagrangian SPH", CMAME
  286), which conserves angular momentum as well; zero for every affine motion.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from multisph.kernels import kernel_gradient_factor, kernel_value


@nb.njit(cache=True, parallel=True)
def reference_pairs(rest, volume, start, index, h, kind, grad, value, weight, correction):
    """The reference pairs' kernel gradients grad W(X_e - X_j), kernel values W(X_ej), the
    zero-energy weights
    w_ej = V_e V_j W(X_ej) / |X_ej|^2 and the gradient corrections L_e (Bonet & Lok 1999,
    eq. 44; the pseudo-inverse where a particle's neighbours span fewer dimensions)."""
    n, dim = rest.shape
    for e in nb.prange(n):
        m = np.zeros((dim, dim))
        for p in range(start[e], start[e + 1]):
            j = index[p]
            r2 = 0.0
            for a in range(dim):
                d = rest[e, a] - rest[j, a]
                r2 += d * d
            r = np.sqrt(r2)
            factor = kernel_gradient_factor(r, h, kind, dim)
            for a in range(dim):
                grad[p, a] = factor * (rest[e, a] - rest[j, a])
            value[p] = kernel_value(r, h, kind, dim)
            weight[p] = volume[e] * volume[j] * value[p] / r2
            for a in range(dim):
                for b in range(dim):
                    m[a, b] += volume[j] * (rest[j, a] - rest[e, a]) * grad[p, b]
        # L^T = M^-1 (F = I at the reference); M is symmetric (X_je X_je^T |W'| / r)
        inverse = np.linalg.pinv(m)
        for a in range(dim):
            for b in range(dim):
                correction[e, a, b] = inverse[b, a]


@nb.njit(cache=True, inline="always")
def _corrected(correction, e, grad, p, dim, out):
    for a in range(dim):
        s = 0.0
        for b in range(dim):
            s += correction[e, a, b] * grad[p, b]
        out[a] = s


@nb.njit(cache=True, parallel=True)
def material_gradients(values, alive, volume, start, index, grad, correction, dead_identity,
                       out):
    """G_e = sum_j V_j (q_j - q_e) (L_e grad W(X_e - X_j))^T of a field q on the particles:
    the deformation gradient F_e of the positions (Peer et al. 2018, eq. 10; the tutorial's
    eq. 97) or its rate of the velocities; the identity (``dead_identity``) or zero for
    particles that have left."""
    n, dim = values.shape
    for e in nb.prange(n):
        a_ej = np.zeros(dim)
        for a in range(dim):
            for b in range(dim):
                out[e, a, b] = 1.0 if (a == b and dead_identity and not alive[e]) else 0.0
        if not alive[e]:
            continue
        for p in range(start[e], start[e + 1]):
            j = index[p]
            if not alive[j]:
                continue
            _corrected(correction, e, grad, p, dim, a_ej)
            for a in range(dim):
                d = volume[j] * (values[j, a] - values[e, a])
                for b in range(dim):
                    out[e, a, b] += d * a_ej[b]


def deformation_gradients(x, alive, volume, start, index, grad, correction, out):
    """F_e of the positions x (:func:`material_gradients`); the identity where left."""
    material_gradients(x, alive, volume, start, index, grad, correction, True, out)


@nb.njit(cache=True, parallel=True)
def moment_matrices(x, rest, alive, volume, start, index, value, out):
    """A_e = sum_j V_j W(X_ej) (x_j - x_e) (X_j - X_e)^T, whose rotation is the body's local
    rotation (Becker, Ihmsen & Teschner 2009, "Corotated SPH for deformable solids", eq. 5;
    volumes instead of masses, which only scales A); ``value`` the pairs' W(X_ej)."""
    n, dim = x.shape
    for e in nb.prange(n):
        for a in range(dim):
            for b in range(dim):
                out[e, a, b] = 1.0 if (a == b and not alive[e]) else 0.0
        if not alive[e]:
            continue
        for p in range(start[e], start[e + 1]):
            j = index[p]
            if not alive[j]:
                continue
            w = volume[j] * value[p]
            for a in range(dim):
                for b in range(dim):
                    out[e, a, b] += w * (x[j, a] - x[e, a]) * (rest[j, b] - rest[e, b])


@nb.njit(cache=True, inline="always")
def _polar_rotation(m, dim, out):
    """The rotation of the polar decomposition m = R S (S symmetric positive semi-definite):
    closed form in 2D, from the SVD in 3D (with the reflection removed)."""
    if dim == 2:
        angle = np.arctan2(m[1, 0] - m[0, 1], m[0, 0] + m[1, 1])
        c, s = np.cos(angle), np.sin(angle)
        out[0, 0], out[0, 1], out[1, 0], out[1, 1] = c, -s, s, c
        return
    u, _, vt = np.linalg.svd(m)
    rot = u @ vt
    if np.linalg.det(rot) < 0.0:
        for a in range(3):
            u[a, 2] = -u[a, 2]
        rot = u @ vt
    for a in range(3):
        for b in range(3):
            out[a, b] = rot[a, b]


@nb.njit(cache=True, parallel=True)
def rotations(matrices, out):
    """R_e of the polar decomposition of each matrix (F_e for peer2018 and kugelstadt2021,
    Peer et al. 2018 sec. 4.2; A_e for becker2009)."""
    n, dim = matrices.shape[0], matrices.shape[1]
    for e in nb.prange(n):
        _polar_rotation(np.ascontiguousarray(matrices[e]), dim, out[e])


@nb.njit(cache=True, inline="always")
def _product(first, second, dim, transpose_first, out):
    """out = first second, or first^T second (small dense matrices)."""
    for a in range(dim):
        for b in range(dim):
            s = 0.0
            for c in range(dim):
                s += (first[c, a] if transpose_first else first[a, c]) * second[c, b]
            out[a, b] = s


@nb.njit(cache=True, parallel=True)
def stresses(deformation, rotation, mu, lam, offset, stress, strain):
    """eps_e = sym(R_e^T F_e) - offset I and P_e = R_e (2 mu eps + lambda tr(eps) I): the
    corotated linear stress (Becker et al. 2009, eq. 6-7; Peer et al. 2018, eq. 4). ``offset``
    is 1 for the stress of the positions and 0 for the linear operator on velocities
    (:func:`elastic_operator`). ``strain`` receives eps (in the rotated frame)."""
    n, dim = deformation.shape[0], deformation.shape[1]
    for e in nb.prange(n):
        rf = np.zeros((dim, dim))
        _product(rotation[e], deformation[e], dim, True, rf)
        trace = 0.0
        for a in range(dim):
            for b in range(dim):
                strain[e, a, b] = 0.5 * (rf[a, b] + rf[b, a]) - (offset if a == b else 0.0)
            trace += strain[e, a, a]
        sigma = np.zeros((dim, dim))
        for a in range(dim):
            for b in range(dim):
                sigma[a, b] = 2.0 * mu[e] * strain[e, a, b] + (lam[e] * trace if a == b else 0.0)
        _product(rotation[e], sigma, dim, False, stress[e])


@nb.njit(cache=True, parallel=True)
def elastic_forces(stress, correction, alive, volume, start, index, grad, out):
    """f_e = sum_j V_e V_j (P_e L_e + P_j L_j) grad W(X_e - X_j): minus the gradient of the
    energy sum_e V_e Psi(F_e) (the form of Peer et al. 2018, eq. 12, and of the tutorial's
    eq. 101, which conserves linear and angular momentum)."""
    n, dim = out.shape
    for e in nb.prange(n):
        for a in range(dim):
            out[e, a] = 0.0
        if not alive[e]:
            continue
        pl = np.zeros((dim, dim))
        _product(stress[e], correction[e], dim, False, pl)
        for p in range(start[e], start[e + 1]):
            j = index[p]
            if not alive[j]:
                continue
            vv = volume[e] * volume[j]
            for a in range(dim):
                s = 0.0
                for b in range(dim):
                    pj = 0.0
                    for c in range(dim):
                        pj += stress[j, a, c] * correction[j, c, b]
                    s += (pl[a, b] + pj) * grad[p, b]
                out[e, a] += vv * s


@nb.njit(cache=True, parallel=True)
def zero_energy_forces(x, rest, deformation, alive, start, index, weight, stiffness, central,
                       out):
    """Adds the zero-energy-mode force to ``out``: with d_ej = x_j - x_e - F_e (X_j - X_e),
    f_e = k sum_j w_ej (d_ej - d_je), the gradient of the energy of the module docstring with
    F held (Kugelstadt et al. 2021, eq. 17), or where ``central[e]`` its part along the pair,
    k sum_j w_ej ((d_ej - d_je) . e_ej) e_ej with e_ej = x_je / |x_je| (Ganzenmueller 2015,
    eq. 23-25), whose pair forces conserve angular momentum too; k = (k_e + k_j) / 2."""
    n, dim = x.shape
    for e in nb.prange(n):
        if not alive[e]:
            continue
        error = np.zeros(dim)
        for p in range(start[e], start[e + 1]):
            j = index[p]
            if not alive[j]:
                continue
            k = 0.5 * (stiffness[e] + stiffness[j]) * weight[p]
            if k == 0.0:
                continue
            length2 = 0.0
            for a in range(dim):
                predicted = 0.0
                for b in range(dim):
                    predicted += (deformation[e, a, b] + deformation[j, a, b]) * (
                        rest[j, b] - rest[e, b])
                error[a] = 2.0 * (x[j, a] - x[e, a]) - predicted
                length2 += (x[j, a] - x[e, a]) ** 2
            if central[e]:
                along = 0.0
                for a in range(dim):
                    along += error[a] * (x[j, a] - x[e, a])
                for a in range(dim):
                    out[e, a] += k * along * (x[j, a] - x[e, a]) / length2
            else:
                for a in range(dim):
                    out[e, a] += k * error[a]


def velocity_gradients(v, alive, volume, start, index, grad, correction, out):
    """F_e(v): the deformation gradient's rate, the linear part of F in the positions
    (:func:`material_gradients`; zero where left)."""
    material_gradients(v, alive, volume, start, index, grad, correction, False, out)


@nb.njit(cache=True, parallel=True)
def zero_energy_operator(v, x, alive, start, index, weight, stiffness, central, out):
    """Adds the derivative of :func:`zero_energy_forces` (F and the pair directions held)
    applied to v: 2 k sum_j w_ej (v_j - v_e), or where ``central[e]`` 2 k sum_j w_ej
    e_ej e_ej^T (v_j - v_e) (negative semi-definite)."""
    n, dim = v.shape
    for e in nb.prange(n):
        if not alive[e]:
            continue
        for p in range(start[e], start[e + 1]):
            j = index[p]
            if not alive[j]:
                continue
            k = (stiffness[e] + stiffness[j]) * weight[p]
            if central[e]:
                along = 0.0
                length2 = 0.0
                for a in range(dim):
                    along += (v[j, a] - v[e, a]) * (x[j, a] - x[e, a])
                    length2 += (x[j, a] - x[e, a]) ** 2
                for a in range(dim):
                    out[e, a] += k * along * (x[j, a] - x[e, a]) / length2
            else:
                for a in range(dim):
                    out[e, a] += k * (v[j, a] - v[e, a])


@nb.njit(cache=True, parallel=True)
def masked_dot(a, b, free):
    """sum over free rows of a . b."""
    n, dim = a.shape
    total = 0.0
    for e in nb.prange(n):
        if free[e]:
            s = 0.0
            for c in range(dim):
                s += a[e, c] * b[e, c]
            total += s
    return total


def elastic_operator(v, x, rotation, correction, alive, volume, start, index, grad, mu, lam,
                     weight, zem_stiffness, central, work_f, work_p, work_eps, out):
    """K v: the derivative of the elastic and zero-energy forces in the positions, with the
    rotations held (Peer et al. 2018, eq. 15-16), applied to v; out = K v."""
    velocity_gradients(v, alive, volume, start, index, grad, correction, work_f)
    stresses(work_f, rotation, mu, lam, 0.0, work_p, work_eps)
    elastic_forces(work_p, correction, alive, volume, start, index, grad, out)
    zero_energy_operator(v, x, alive, start, index, weight, zem_stiffness, central, out)
    return out
