"""Volume maps of solid boundaries (after Bender, Kugelstadt, Weiler & Koschier 2019, "Volume
maps: an implicit boundary representation for SPH", MIG '19): precomputed fields of a solid's
signed distance phi (positive in the fluid) on a grid.

At a point x and for the support radius h the map holds

    V_B(x)     = int_{|y| < h} chi(x + y) dy              (the solid's volume in the support),
    Psi(x)     = int_{|y| < h} chi(x + y) W(|y|) dy        (its kernel mass: the boundary's
                                                            part of sum_j V_j W_ij),
    grad Psi   = int_{|y| < h} chi(x + y) (-W'(|y|)) y / |y| dy,

chi the indicator of the solid (phi < 0). They are integrated along rays from x: directions
evenly spread on the circle (2D) or a Fibonacci sphere (3D); the solid intervals of each ray
come exactly from the analytic solids (the slabs of boxes, the sphere's quadratic) or, for a
grid of distances, from sampling phi and bisecting its sign changes; the radial integrals of
r^(d-1), W r^(d-1) and W' r^(d-1) over each interval by Gauss-Legendre quadrature on the
kernel's polynomial pieces (exact for the cubic spline and Wendland C2). So the only error is
the angular one: for a plane at distance d, V_B / (4/3 pi h^3) is the spherical cap's
(1 - d/h)^2 (2 + d/h) / 4 to 6e-5 with 1000 directions (3D), the circular segment's to 1e-4
with 256 (2D) (tests/boundary/test_volume_map.py).

Solids: the analytic signed distances of ``box`` (fluid inside), ``box_obstacle`` and
``sphere`` entries, a half-space (``plane``) for checks, and a grid of signed distances
(``GRID``, trilinear: meshes, whose distances libigl computes on the grid's nodes). The grids of
these fields that the solvers read are :mod:`multisph.boundary.maps`.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from multisph.kernels import (
    kernel_gradient_factor_normalised,
    kernel_normalisation,
    kernel_value_normalised,
)

PLANE, BOX, BOX_OBSTACLE, SPHERE, GRID = 0, 1, 2, 3, 4
SOLIDS = {"plane": PLANE, "box": BOX, "box_obstacle": BOX_OBSTACLE, "sphere": SPHERE}

# Gauss-Legendre nodes and weights on [-1, 1], 4 points (exact to degree 7)
_GL_X = np.array([-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                  0.8611363115940526])
_NO_FIELD = np.zeros(1)
_GL_W = np.array([0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                  0.3478548451374538])


@nb.njit(cache=True)
def solid_distance(kind, params, x):
    """phi(x) of a solid (positive outside it, in the fluid). ``params``: plane (normal
    axis, offset: the solid is x[axis] < offset); box and box_obstacle (lower[3], upper[3]);
    sphere (centre[3], radius)."""
    if kind == PLANE:
        return x[int(params[0])] - params[1]
    if kind == SPHERE:
        d = 0.0
        for k in range(x.shape[0]):
            d += (x[k] - params[k]) ** 2
        return math.sqrt(d) - params[3]
    # boxes: q = |x - c| - e per axis
    outside = 0.0
    inside = -1e300
    for k in range(x.shape[0]):
        c = 0.5 * (params[k] + params[3 + k])
        e = 0.5 * (params[3 + k] - params[k])
        q = abs(x[k] - c) - e
        if q > 0.0:
            outside += q * q
        if q > inside:
            inside = q
    box = math.sqrt(outside) + min(inside, 0.0)  # the box's own signed distance
    if kind == BOX_OBSTACLE:
        return box
    return -box  # a container: the solid is outside the box


@nb.njit(cache=True)
def grid_distance(field, lower, spacing, shape, x):
    """phi(x) interpolated (multilinear) in a grid of signed distances ``field`` (flattened,
    the last axis fastest) with its first node at ``lower`` and ``shape`` nodes per axis (1
    on the axes beyond the dimension); points beyond the grid take its nearest cell."""
    dim = x.shape[0]
    base = np.zeros(3, dtype=np.int64)
    frac = np.zeros(3)
    for k in range(dim):
        u = (x[k] - lower[k]) / spacing
        cell = min(max(int(math.floor(u)), 0), shape[k] - 2)
        base[k] = cell
        frac[k] = u - cell
    total = 0.0
    corners = 1 << dim
    for corner in range(corners):
        w = 1.0
        flat = 0
        for k in range(3):
            node = base[k]
            if k < dim:
                bit = (corner >> k) & 1
                node += bit
                w *= frac[k] if bit else 1.0 - frac[k]
            flat = flat * shape[k] + node
        total += w * field[flat]
    return total


@nb.njit(cache=True)
def _distance(kind, params, field, lower, spacing, shape, x):
    if kind == GRID:
        return grid_distance(field, lower, spacing, shape, x)
    return solid_distance(kind, params, x)


@nb.njit(cache=True)
def _radial(a, b, h, sigma, kernel_kind, dim, gl_x, gl_w, out):
    """out += (int_a^b r^(d-1), int W r^(d-1), int (-W') r^(d-1)) dr, on the kernel's
    polynomial pieces (split at h / 2)."""
    out[0] += (b ** dim - a ** dim) / dim
    cuts = (a, min(max(0.5 * h, a), b), b)
    for piece in range(2):
        lo, hi = cuts[piece], cuts[piece + 1]
        if hi <= lo:
            continue
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        for g in range(gl_x.shape[0]):
            r = mid + half * gl_x[g]
            power = r ** (dim - 1)
            out[1] += half * gl_w[g] * kernel_value_normalised(r, h, sigma, kernel_kind) * power
            out[2] -= half * gl_w[g] * kernel_gradient_factor_normalised(
                r, h, sigma, kernel_kind) * r * power


@nb.njit(cache=True)
def _slab(params, x, omega, dim):
    """(t0, t1): the ray x + t omega inside the box params (lower[3], upper[3]); t0 > t1
    where it misses."""
    t0, t1 = -np.inf, np.inf
    for c in range(dim):
        lo, hi = params[c], params[3 + c]
        if omega[c] == 0.0:
            if x[c] < lo or x[c] > hi:
                return 1.0, 0.0
            continue
        a, b = (lo - x[c]) / omega[c], (hi - x[c]) / omega[c]
        t0 = max(t0, min(a, b))
        t1 = min(t1, max(a, b))
    return t0, t1


@nb.njit(cache=True)
def _add_solid_intervals(kind, params, x, omega, h, sigma, kernel_kind, dim, gl_x, gl_w, ray):
    """The radial integrals of the solid along the ray x + t omega, t in [0, h], from the
    analytic solids' intersections (box slabs, the sphere's quadratic, the plane)."""
    if kind == PLANE:
        axis = int(params[0])
        s, d = omega[axis], x[axis] - params[1]
        lo, hi = 0.0, 0.0
        if s < 0.0:
            lo, hi = min(max(0.0, d / -s), h), h
        elif s > 0.0:
            lo, hi = 0.0, (min(h, -d / s) if d < 0.0 else 0.0)
        elif d < 0.0:
            lo, hi = 0.0, h
        if hi > lo:
            _radial(lo, hi, h, sigma, kernel_kind, dim, gl_x, gl_w, ray)
        return
    if kind == SPHERE:
        b, c = 0.0, -params[3] * params[3]
        for k in range(dim):
            b += omega[k] * (x[k] - params[k])
            c += (x[k] - params[k]) ** 2
        disc = b * b - c
        if disc <= 0.0:
            return
        root = math.sqrt(disc)
        lo, hi = max(-b - root, 0.0), min(-b + root, h)
        if hi > lo:
            _radial(lo, hi, h, sigma, kernel_kind, dim, gl_x, gl_w, ray)
        return
    t0, t1 = _slab(params, x, omega, dim)
    if kind == BOX_OBSTACLE:
        lo, hi = max(t0, 0.0), min(t1, h)
        if hi > lo:
            _radial(lo, hi, h, sigma, kernel_kind, dim, gl_x, gl_w, ray)
        return
    # a container: the solid is the ray outside the box
    if t0 > t1 or t1 <= 0.0 or t0 >= h:
        _radial(0.0, h, h, sigma, kernel_kind, dim, gl_x, gl_w, ray)
        return
    if t0 > 0.0:
        _radial(0.0, t0, h, sigma, kernel_kind, dim, gl_x, gl_w, ray)
    if t1 < h:
        _radial(t1, h, h, sigma, kernel_kind, dim, gl_x, gl_w, ray)


@nb.njit(cache=True)
def _subtract_plane(plane, omega, h, sigma, kernel_kind, dim, gl_x, gl_w, ray):
    """ray -= the radial integrals of the half-space n . y < -d along the ray t omega."""
    s = 0.0
    for c in range(dim):
        s += plane[c] * omega[c]
    d = plane[dim]
    lo, hi = 0.0, 0.0
    if s > 0.0:
        lo, hi = 0.0, min(h, -d / s) if d < 0.0 else 0.0
    elif s < 0.0:
        lo, hi = min(max(0.0, d / -s), h), h
    elif d < 0.0:
        lo, hi = 0.0, h
    if hi > lo:
        part = np.zeros(3)
        _radial(lo, hi, h, sigma, kernel_kind, dim, gl_x, gl_w, part)
        for c in range(3):
            ray[c] -= part[c]


@nb.njit(cache=True, parallel=True)
def map_values(points, kind, params, field, lower, spacing, shape, h, kernel_kind, directions,
               weights, samples, gl_x, gl_w, planes, volume, psi, gradient):
    """V_B, Psi and grad Psi (module docstring) at ``points`` (n, dim); ``field``, ``lower``,
    ``spacing``, ``shape``: the distance grid of a ``GRID`` solid (:func:`grid_distance`),
    unused by the others. With ``planes`` (n, dim + 1: a unit normal n and a distance d per
    point), the fields less those of the half-space n . (y - x) < -d, by the same rays: the
    residuals of :mod:`multisph.boundary.maps`, in which the quadrature's error on the flat
    parts of a surface cancels."""
    n, dim = points.shape
    sigma = kernel_normalisation(h, kernel_kind, dim)
    for i in nb.prange(n):
        acc = np.zeros(3)
        g = np.zeros(dim)
        x = np.empty(dim)
        for k in range(directions.shape[0]):
            omega = directions[k]
            ray = np.zeros(3)
            if kind != GRID:
                for c in range(dim):
                    x[c] = points[i, c]
                _add_solid_intervals(kind, params, x, omega, h, sigma, kernel_kind, dim, gl_x,
                                     gl_w, ray)
                samples_here = 0
            else:
                samples_here = samples
            # a grid's solid: sign changes of phi along the ray, refined by bisection
            start = 0.0
            for c in range(dim):
                x[c] = points[i, c]
            inside = (_distance(kind, params, field, lower, spacing, shape, x) < 0.0
                      and kind == GRID)
            previous = 0.0
            for m in range(1, samples_here + 1):
                r = h * m / samples_here
                for c in range(dim):
                    x[c] = points[i, c] + r * omega[c]
                now = _distance(kind, params, field, lower, spacing, shape, x) < 0.0
                if now != inside:
                    lo, hi = previous, r
                    for _ in range(40):
                        mid = 0.5 * (lo + hi)
                        for c in range(dim):
                            x[c] = points[i, c] + mid * omega[c]
                        solid = _distance(kind, params, field, lower, spacing, shape, x) < 0.0
                        if solid == inside:
                            lo = mid
                        else:
                            hi = mid
                    cross = 0.5 * (lo + hi)
                    if inside:
                        _radial(start, cross, h, sigma, kernel_kind, dim, gl_x, gl_w, ray)
                    start = cross
                    inside = now
                previous = r
            if inside:
                _radial(start, h, h, sigma, kernel_kind, dim, gl_x, gl_w, ray)
            if planes.shape[0] > 0:
                _subtract_plane(planes[i], omega, h, sigma, kernel_kind, dim, gl_x, gl_w, ray)
            acc[0] += weights[k] * ray[0]
            acc[1] += weights[k] * ray[1]
            for c in range(dim):
                g[c] += weights[k] * ray[2] * omega[c]
        volume[i] = acc[0]
        psi[i] = acc[1]
        for c in range(dim):
            gradient[i, c] = g[c]


def ray_directions(dim: int, count: int) -> tuple[np.ndarray, np.ndarray]:
    """(unit directions, solid-angle weights): evenly spaced angles (2D) or a Fibonacci
    sphere (3D), weights 2 pi / n or 4 pi / n."""
    if dim == 2:
        phi = 2.0 * np.pi * (np.arange(count) + 0.5) / count
        return np.stack([np.cos(phi), np.sin(phi)], axis=1), np.full(count, 2 * np.pi / count)
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    phi = np.pi * (1.0 + 5.0**0.5) * i
    s = np.sqrt(1.0 - z * z)
    return (np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1),
            np.full(count, 4 * np.pi / count))


def solid_params(spec: dict, dim: int) -> tuple[int, np.ndarray]:
    """(kind, params) of :func:`solid_distance` for a ``[[boundaries]]`` entry (or
    ``{"type": "plane", "axis": k, "offset": y0}``)."""
    kind = SOLIDS[spec["type"]]
    if kind == PLANE:
        return kind, np.array([float(spec["axis"]), float(spec["offset"])])
    if kind == SPHERE:
        centre = np.zeros(3)
        centre[:dim] = spec["center"]
        return kind, np.array([*centre, float(spec["radius"])])
    lower, upper = np.zeros(3), np.zeros(3)
    lower[:dim], upper[:dim] = spec["min"], spec["max"]
    return kind, np.concatenate([lower, upper])


def volume_map_values(spec: dict, points: np.ndarray, support_radius: float,
                      kernel_kind: int = 0, directions: int | None = None,
                      samples: int = 32) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(V_B, Psi, grad Psi) of the solid of ``spec`` at ``points`` (n, dim)."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    dim = points.shape[1]
    kind, params = solid_params(spec, dim)
    count = directions or (256 if dim == 2 else 1000)
    omega, weights = ray_directions(dim, count)
    n = points.shape[0]
    volume, psi, gradient = np.empty(n), np.empty(n), np.empty((n, dim))
    map_values(points, kind, params, _NO_FIELD, np.zeros(3), 1.0, np.ones(3, dtype=np.int64),
               float(support_radius), kernel_kind, omega, weights, samples, _GL_X, _GL_W,
               np.zeros((0, dim + 1)), volume, psi, gradient)
    return volume, psi, gradient
