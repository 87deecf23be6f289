"""Volume maps on grids and the fluid's pairs with them (Bender, Kugelstadt, Weiler & Koschier
2019, "Volume maps: an implicit boundary representation for SPH", MIG '19).

A ``[[boundaries]]`` entry with ``representation = "volume_map"`` has no boundary particles.
Its map holds, on a regular grid in the entry's own frame (the scene's coordinates of its start
pose), the kernel mass of the solid in the support, its gradient and the signed distance
(:mod:`multisph.boundary.volume_map`):

    Psi(x) = int chi(x + y) W(|y|) dy,   grad Psi(x),   phi(x),

computed once per geometry and resolution by ray quadrature on the nodes within a support
radius of the surface (the others are 0 outside and 1 deep inside the solid) and cached on
disk under a hash of the geometry and the settings. The grid holds phi, grad phi and the
residuals of Psi and grad Psi from a half-space's at the same distance,

    R = Psi - F(phi),   G = grad Psi - F'(phi) grad phi,

F(d) the kernel mass of the half-space at distance d (F(0) = 1/2, F' = -(the kernel integrated
over the plane at d), tabulated once); between the nodes all are interpolated by cubic
convolution (Catmull-Rom, Keys 1981; C1, third-order) and Psi = F(phi) + R,
grad Psi = F'(phi) grad phi + G. A flat wall is so represented to the ray quadrature's
accuracy at any grid spacing (``h / cells``), and only edges, corners and curvature are
interpolated. Where grad phi turns by more than ``KINK`` within a stencil the nodes' whole
fields are interpolated instead (the residuals jump there); a cell whose whole stencil lies on
one plane is marked flat and read from its corners alone (multilinear phi is exact there). The
queries add the lattice's correction C(phi) = F_L - F (:func:`lattice_correction`), so that a
block of the fluid's lattice on a flat map wall starts at rest density.

The fluid sees a map through one **virtual boundary particle** per fluid particle i and map,
made every neighbour search where Psi(x_i) > 0: it sits on the line through x_i along
g = grad Psi (towards the solid) at the distance r, with the volume V, for which

    V W(r) = Psi(x_i)   and   V |W'(r)| = |grad Psi(x_i)|,

i.e. W(r) / |W'(r)| = Psi / |grad Psi| (W / |W'| falls monotonically from infinity at r = 0 to
0 at r = h, so r is unique; from a table), V = Psi / W(r), and the pair's kernel gradient is
stored as grad Psi / V exactly. Then the particle's pair with
it gives exactly the map's density term rho0_i Psi (Bender et al. 2019, eq. 9) and the map's
gradient sum_b V_b grad W_ib = grad Psi (their eq. 10) in every pass over boundary pairs, the
pressure force, the density change with the wall's velocity (v_b = v + omega x (x_b - c) of a
moving body), viscosity, and the two-way coupling's reaction, unchanged: the virtual particles
follow the real boundary samples in :class:`multisph.boundary.WallParticles`, each fluid
particle's own in its row of the boundary neighbour list, and a body receives the opposite of
the forces on the fluid from its virtual particles, as from its samples. The virtual particle's
normal is -g / |g| and its depth behind the surface r - phi(x_i) (Morris' no-slip wall).

Limits: a wall thinner than the support has a smaller Psi than a half-space and a gradient
that turns over inside it, so a particle pushed past its middle is pushed through; walls
thinner than ``MIN_THICKNESS`` support radii are refused (scene validation). Periodic axes and
Adami's wall pressure (which extrapolates the fluid's pressure onto boundary particles) are not
combined with maps.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numba as nb
import numpy as np

from multisph.boundary.volume_map import (
    _GL_W,
    _GL_X,
    GRID,
    map_values,
    ray_directions,
    solid_distance,
    solid_params,
)
from multisph.kernels import (
    kernel_normalisation,
    kernel_value_normalised,
)

MAP_VERSION = 6  # the cache's format and quadrature; a change invalidates the cached maps
MIN_THICKNESS = 1.0  # the thinnest solid a map represents, in support radii
# fields per node: R, phi, G (3), grad phi (3), V_B's residual, and whether the cell with this
# node as its lower corner is flat (its whole stencil on one plane: no residuals, one normal);
# in map_sample's output the residuals become Psi, grad Psi and V_B
PSI, PHI, GRADIENT, NORMAL, VOLUME, FLAT = 0, 1, 2, 5, 8, 9
FIELDS = 10
KINK = 0.3  # grad phi varies more than this within a stencil: a kink (edge, corner, axis)
PROFILE_POINTS = 4097  # the half-space profile's table over [-h, h]
WORK = 9 + FIELDS + 24  # the scratch of virtual_particles per particle
Q_MIN = 1e-3  # the nearest a virtual particle comes to its fluid particle, in support radii


@dataclass
class MapGrid:
    """A volume map's fields on its grid (module docstring)."""

    lower: np.ndarray  # (3,) the first node, in the entry's frame
    spacing: float
    shape: np.ndarray  # (3,) int64 nodes per axis (1 beyond the dimension); last axis fastest
    # per node: its row of ``fields`` (the nodes near the surface), or -1 (beyond it in the
    # fluid: nothing of the solid) or -2 (deep in the solid)
    index: np.ndarray
    fields: np.ndarray  # (stored nodes, FIELDS)
    # twice the deepest phi inside the solid: the diameter of its largest inscribed ball, an
    # upper bound of its thickness
    thickness: float
    seconds: float = 0.0  # the precompute's time (0 when it came from the cache)
    cached: bool = False

    @property
    def nodes(self) -> int:
        return int(self.fields.shape[0])


def map_region(spec: dict, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """The box (in the entry's frame) beyond which the solid's fields are constant."""
    kind = spec["type"]
    if kind in ("box", "box_obstacle"):
        return np.asarray(spec["min"], float), np.asarray(spec["max"], float)
    if kind == "sphere":
        c, r = np.asarray(spec["center"], float), float(spec["radius"])
        return c - r, c + r
    mesh = _mesh(spec)
    return np.asarray(mesh.bounds[0], float), np.asarray(mesh.bounds[1], float)


def _mesh(spec: dict):
    from multisph.boundary.shapes import load_mesh

    return load_mesh(spec["file"], spec.get("scale") or (1.0, 1.0, 1.0),
                     spec.get("translation") or (0.0, 0.0, 0.0))


@nb.njit(cache=True, parallel=True)
def _solid_distances(points, kind, params, out):
    for i in nb.prange(points.shape[0]):
        out[i] = solid_distance(kind, params, points[i])


def _node_points(flat: np.ndarray, lower: np.ndarray, shape: np.ndarray, spacing: float,
                 dim: int) -> np.ndarray:
    """The positions of lattice nodes by their flat index (last axis fastest)."""
    out = np.empty((flat.size, dim))
    rest = flat.astype(np.int64)
    for k in range(2, -1, -1):
        if k < dim:
            out[:, k] = lower[k] + spacing * (rest % shape[k])
        rest = rest // shape[k]
    return out


def _lattice(lower: np.ndarray, shape: np.ndarray, spacing: float, dim: int) -> np.ndarray:
    axes = [lower[k] + spacing * np.arange(shape[k]) for k in range(dim)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.ascontiguousarray(np.stack([m.ravel() for m in mesh], axis=1))


def _geometry_key(spec: dict) -> dict:
    key = {k: spec.get(k) for k in ("type", "min", "max", "center", "radius", "scale",
                                    "translation")}
    if spec["type"] == "mesh":
        key["file"] = hashlib.sha256(Path(spec["file"]).read_bytes()).hexdigest()
    return key


def cache_directory() -> Path:
    """Where maps are cached: ``$MULTISPH_CACHE`` or ``~/.cache/multisph``, ``volume_maps``."""
    root = os.environ.get("MULTISPH_CACHE") or Path.home() / ".cache" / "multisph"
    return Path(root) / "volume_maps"


def build_map(spec: dict, dim: int, support_radius: float, kernel_kind: int, cells: int,
              directions: int | None = None, samples: int = 32, cache: bool = True,
              label: str = "volume map") -> MapGrid:
    """The volume map of one entry (module docstring), from the disk cache when it holds the
    same geometry and settings; a progress bar on stderr while it is computed."""
    h = float(support_radius)
    spacing = h / cells
    count = directions or (128 if dim == 2 else 200)
    settings = {"version": MAP_VERSION, "geometry": _geometry_key(spec), "dim": dim, "h": h,
                "kernel": kernel_kind, "cells": cells, "directions": count,
                "samples": samples}
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:24]
    path = cache_directory() / f"{digest}.npz"
    if cache and path.exists():
        try:
            with np.load(path) as data:
                return MapGrid(data["lower"], float(data["spacing"]), data["shape"],
                               data["index"], data["fields"], float(data["thickness"]), 0.0,
                               True)
        except (OSError, ValueError, KeyError):
            pass  # a damaged cache file is recomputed (and replaced)
    start = _time.perf_counter()
    lo, hi = map_region(spec, dim)
    pad = h + 3.0 * spacing
    lower = np.zeros(3)
    lower[:dim] = lo[:dim] - pad
    shape = np.ones(3, dtype=np.int64)
    shape[:dim] = np.ceil((hi[:dim] - lo[:dim] + 2.0 * pad) / spacing).astype(np.int64) + 1
    kind, params, field, f_lower, f_shape = _distance_field(spec, dim, lower, shape, spacing, h)
    # phi on the lattice slab by slab (first axis): the nodes within the band |phi| < h + 4
    # spacings keep fields (a stencil about a point with |phi| < h stays inside it), the
    # others only their side (index -1: fluid, -2: solid)
    reach = h + 4.0 * spacing
    index = np.empty(int(np.prod(shape)), dtype=np.int32)
    slab = int(np.prod(shape[1:]))
    kept, kept_phi, deepest = [], [], 0.0
    for a in range(int(shape[0])):
        sub_lower = lower.copy()
        sub_lower[0] += a * spacing
        sub_shape = shape.copy()
        sub_shape[0] = 1
        points = _lattice(sub_lower, sub_shape, spacing, dim)
        phi = _distances(spec, kind, params, points, dim)
        deepest = min(deepest, float(phi.min()))
        near = np.abs(phi) < reach
        block = np.where(phi >= reach, -1, -2).astype(np.int32)
        rows = np.flatnonzero(near)
        block[rows] = sum(len(r) for r in kept) + np.arange(rows.size, dtype=np.int32)
        index[a * slab:(a + 1) * slab] = block
        kept.append(a * slab + rows)
        kept_phi.append(phi[rows])
    stored = np.concatenate(kept)
    phi = np.concatenate(kept_phi)
    fields = np.zeros((stored.size, FIELDS))
    fields[:, PHI] = phi
    step = 1e-5 * h  # grad phi by central differences (averages at the medial axis)
    piece = 1 << 18  # nodes at a time (the precompute's memory)
    for first in range(0, stored.size, piece):
        part = slice(first, min(first + piece, stored.size))
        nodes = _node_points(stored[part], lower, shape, spacing, dim)
        for k in range(dim):
            shift = np.zeros(dim)
            shift[k] = step
            fields[part, NORMAL + k] = (_distances(spec, kind, params, nodes + shift, dim)
                                        - _distances(spec, kind, params, nodes - shift, dim)
                                        ) / (2 * step)
    # unit normals (central differences are shorter on a kink, e.g. a box's diagonal)
    length = np.linalg.norm(fields[:, NORMAL:NORMAL + dim], axis=1)
    fields[:, NORMAL:NORMAL + dim] /= np.where(length > 0.0, length, 1.0)[:, None]
    band = np.flatnonzero(np.abs(phi) < h)
    omega, weights = ray_directions(dim, count)
    volume, psi, gradient = np.empty(band.size), np.empty(band.size), np.empty((band.size, dim))
    from tqdm import tqdm

    chunk = 4096
    with tqdm(total=band.size, desc=label, unit=" nodes", file=sys.stderr, leave=False,
              disable=band.size < 8 * chunk or None) as bar:
        for first in range(0, band.size, chunk):
            part = slice(first, min(first + chunk, band.size))
            rows = band[part]
            points = _node_points(stored[rows], lower, shape, spacing, dim)
            # each node's tangent half-space (grad phi, phi): the rays give the residuals
            planes = np.ascontiguousarray(np.concatenate(
                [fields[rows, NORMAL:NORMAL + dim], phi[rows, None]], axis=1))
            map_values(points, kind, params, field, f_lower, spacing, f_shape, h, kernel_kind,
                       omega, weights, samples, _GL_X, _GL_W, planes, volume[part],
                       psi[part], gradient[part])
            bar.update(points.shape[0])
    fields[band, PSI] = psi
    fields[band, GRADIENT:GRADIENT + dim] = gradient
    fields[band, VOLUME] = volume  # V_B's residual from the half-space's (cap_volume)
    _mark_flat_cells(index, stored, shape, dim, fields)
    thickness = 2.0 * max(-deepest, 0.0)
    grid = MapGrid(lower, spacing, shape, index, fields, thickness,
                   _time.perf_counter() - start)
    if cache:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            partial = path.with_suffix(f".{os.getpid()}.tmp.npz")
            np.savez(partial, lower=lower, spacing=spacing, shape=shape, index=index,
                     fields=fields, thickness=thickness)
            os.replace(partial, path)  # whole or not at all, for runs side by side
        except OSError:
            pass  # a read-only cache: the map is recomputed next time
    return grid


def mesh_thickness(mesh, step: float, max_points: int = 200_000) -> float:
    """An upper bound of a closed mesh's thickness: the diameter of its largest inscribed ball
    found on a lattice of ``step`` (coarser where that would exceed ``max_points`` points)
    over its bounds, plus a cell diagonal (the deepest point lies within one of a node)."""
    from multisph.bodies.contacts import mesh_signed_distance

    lo, hi = np.asarray(mesh.bounds[0], float), np.asarray(mesh.bounds[1], float)
    step = max(step, float(np.prod(hi - lo + step) / max_points) ** (1.0 / 3.0))
    shape = np.ceil((hi - lo) / step).astype(np.int64) + 1
    points = _lattice(np.append(lo, 0.0)[:3], shape, step, 3)
    phi, _ = mesh_signed_distance(np.ascontiguousarray(mesh.vertices, dtype=np.float64),
                                  np.ascontiguousarray(mesh.faces, dtype=np.int64), points)
    return 2.0 * max(-float(np.min(phi)), 0.0) + math.sqrt(3.0) * step


@nb.njit(cache=True)
def cap_volume(d, h, dim):
    """The volume of the half-space beyond a plane at distance d in the support: the spherical
    cap pi (h - d)^2 (2 h + d) / 3 (3D), the circular segment h^2 (acos q - q sqrt(1 - q^2)),
    q = d / h (2D); 0 for d >= h, the whole support for d <= -h."""
    q = min(max(d / h, -1.0), 1.0)
    if dim == 3:
        return math.pi * h ** 3 * (1.0 - q) ** 2 * (2.0 + q) / 3.0
    return h * h * (math.acos(q) - q * math.sqrt(1.0 - q * q))


def _distance_field(spec, dim, lower, shape, spacing, h):
    """(kind, params, field, field lower, field shape) for :func:`map_values`: the analytic
    solids' parameters, or for a mesh its signed distances on the map's lattice extended by a
    support radius (the rays reach that far)."""
    if spec["type"] != "mesh":
        kind, params = solid_params(spec, dim)
        return kind, params, np.zeros(1), np.zeros(3), np.ones(3, dtype=np.int64)
    extra = int(math.ceil(h / spacing)) + 1
    f_lower = lower.copy()
    f_lower[:dim] -= extra * spacing
    f_shape = shape.copy()
    f_shape[:dim] += 2 * extra
    points = _lattice(f_lower, f_shape, spacing, dim)
    return GRID, np.zeros(1), _mesh_distances(spec, points, dim), f_lower, f_shape


def _distances(spec, kind, params, points, dim) -> np.ndarray:
    if kind == GRID:
        return _mesh_distances(spec, points, dim)
    out = np.empty(len(points))
    _solid_distances(np.ascontiguousarray(points), kind, params, out)
    return out


def _mesh_distances(spec: dict, points: np.ndarray, dim: int) -> np.ndarray:
    from multisph.bodies.contacts import mesh_signed_distance

    mesh = _mesh(spec)
    phi, _ = mesh_signed_distance(np.ascontiguousarray(mesh.vertices, dtype=np.float64),
                                  np.ascontiguousarray(mesh.faces, dtype=np.int64), points)
    return phi


def half_space_profile(support_radius: float, kernel_kind: int, dim: int) -> np.ndarray:
    """(F(d), F'(d)) at d = -h ... h (``PROFILE_POINTS``): F the kernel mass of the half-space
    behind a plane at distance d, F' = -A(d), A(z) = the kernel's integral over the plane at
    height z (3D: 2 pi int_|z|^h W r dr; 2D: 2 int_0^sqrt(h^2 - z^2) W(sqrt(z^2 + x^2)) dx),
    by Gauss-Legendre quadrature on the kernel's pieces, F(d) = int_d^h A."""
    from multisph.kernels import KERNELS, kernel

    h = float(support_radius)
    name = {v: k for k, v in KERNELS.items()}[kernel_kind]
    x16, w16 = np.polynomial.legendre.leggauss(16)

    def plane_integral(z: np.ndarray) -> np.ndarray:
        z = np.abs(z)
        total = np.zeros_like(z)
        if dim == 3:  # in r from |z| to h, split at h / 2
            cuts = [z, np.clip(0.5 * h, z, h), np.full_like(z, h)]
            for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
                mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
                r = mid[:, None] + half[:, None] * x16
                w, _ = kernel(r.ravel(), h, name, dim)
                total += half * np.sum(w16 * w.reshape(r.shape) * r, axis=1)
            return 2.0 * np.pi * total
        reach = np.sqrt(np.maximum(h * h - z * z, 0.0))
        kink = np.sqrt(np.maximum(0.25 * h * h - z * z, 0.0))
        for lo, hi in ((np.zeros_like(z), kink), (kink, reach)):
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            x = mid[:, None] + half[:, None] * x16
            w, _ = kernel(np.sqrt(z[:, None] ** 2 + x**2).ravel(), h, name, dim)
            total += half * np.sum(w16 * w.reshape(x.shape), axis=1)
        return 2.0 * total

    d = np.linspace(-h, h, PROFILE_POINTS)
    # F between consecutive points by 4-point Gauss-Legendre of A, summed from d = h down
    lo, hi = d[:-1], d[1:]
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    pieces = np.zeros(lo.size)
    for xg, wg in zip(_GL_X, _GL_W, strict=True):
        pieces += half * wg * plane_integral(mid + half * xg)
    mass = np.zeros(PROFILE_POINTS)
    mass[:-1] = np.cumsum(pieces[::-1])[::-1]
    return np.ascontiguousarray(np.stack([mass, -plane_integral(d)], axis=1))


def lattice_correction(support_radius: float, kernel_kind: int, dim: int, spacing: float,
                       volume: float) -> np.ndarray:
    """(C(d), C'(d)) at d = -h ... h (``PROFILE_POINTS``): C = F_L - F, F_L(d) the density
    term of a wall that continues the fluid's lattice behind a plane at distance d (rows at
    d + (k + 1/2) spacing, k >= 0, the sites in line with the particle, each of the fluid's
    ``volume`` V = 1 / sum W of the lattice), F the continuous half-space's.

    The fluid's own sum near a wall is a lattice sum, not an integral: against the continuous
    F, the first row of a lattice block on a flat wall sums 3.5 % above the rest density (2D,
    cubic spline, h = 2 spacings); against F_L, a block on a flat wall starts at rest, as on a
    wall of boundary particles on the lattice. The maps add C(phi) to Psi (and C' grad phi to
    grad Psi)."""
    from multisph.kernels import KERNELS, kernel

    h = float(support_radius)
    name = {v: k for k, v in KERNELS.items()}[kernel_kind]
    d = np.linspace(-h, h, PROFILE_POINTS)
    reach = int(np.ceil(h / spacing)) + 1
    across = np.arange(-reach, reach + 1) * spacing
    tangential = (across**2 if dim == 2
                  else (across[:, None] ** 2 + across[None, :] ** 2).ravel())
    value, slope = np.zeros(d.size), np.zeros(d.size)
    for k in range(2 * reach + 2):
        normal = d + (k + 0.5) * spacing
        r = np.sqrt(normal[:, None] ** 2 + tangential[None, :])
        w, factor = kernel(r.ravel(), h, name, dim)  # factor: W'(r) / r
        value += volume * w.reshape(r.shape).sum(axis=1)
        slope += volume * (factor.reshape(r.shape) * normal[:, None]).sum(axis=1)
    continuous = half_space_profile(h, kernel_kind, dim)
    return np.ascontiguousarray(np.stack([value - continuous[:, 0],
                                          slope - continuous[:, 1]], axis=1))


@nb.njit(cache=True)
def profile_value(profile, h, d, column=0):
    """(value, slope) at d of the tabulated profile in ``profile[:, column:column + 2]``
    (:func:`half_space_profile`, :func:`lattice_correction`), by cubic Hermite
    interpolation; constant beyond [-h, h] (F: 1 inside, 0 outside; C: 0)."""
    if d >= h:
        return 0.0, 0.0
    if d <= -h:
        return (1.0 if column == 0 else 0.0), 0.0
    step = 2.0 * h / (profile.shape[0] - 1)
    u = (d + h) / step
    k = min(int(u), profile.shape[0] - 2)
    t = u - k
    f0, f1 = profile[k, column], profile[k + 1, column]
    m0, m1 = profile[k, column + 1] * step, profile[k + 1, column + 1] * step
    t2 = t * t
    t3 = t2 * t
    value = ((2 * t3 - 3 * t2 + 1) * f0 + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * f1
             + (t3 - t2) * m1)
    slope = ((6 * t2 - 6 * t) * f0 + (3 * t2 - 4 * t + 1) * m0 + (-6 * t2 + 6 * t) * f1
             + (3 * t2 - 2 * t) * m1) / step
    return value, slope


@nb.njit(cache=True)
def _cubic_weights(t, out):
    """Catmull-Rom weights of the nodes -1, 0, 1, 2 at t in [0, 1) (Keys 1981, a = -1/2)."""
    t2 = t * t
    t3 = t2 * t
    out[0] = 0.5 * (-t3 + 2.0 * t2 - t)
    out[1] = 0.5 * (3.0 * t3 - 5.0 * t2 + 2.0)
    out[2] = 0.5 * (-3.0 * t3 + 4.0 * t2 + t)
    out[3] = 0.5 * (t3 - t2)


@nb.njit(cache=True, parallel=True)
def _mark_flat_cells(index, stored, shape, dim, fields):
    """fields[:, FLAT] = 1 where the cell with the node as its lower corner has its whole
    stencil (nodes -1 .. 2 per axis) stored, without residuals (1e-12) and with one normal
    (1e-9): a flat wall, where phi and its gradient are linear and the multilinear
    interpolation of the cell's corners is exact."""
    for r in nb.prange(stored.shape[0]):
        flat = stored[r]
        c = flat % shape[2]
        b = (flat // shape[2]) % shape[1]
        a = flat // (shape[2] * shape[1])
        ok = True
        reach_z = (-1, 3) if dim > 2 else (0, 1)
        for da in range(-1, 3):
            for db in range(-1, 3):
                for dc in range(reach_z[0], reach_z[1]):
                    aa, bb, cc = a + da, b + db, c + dc
                    if not (0 <= aa < shape[0] and 0 <= bb < shape[1] and 0 <= cc < shape[2]):
                        ok = False
                        break
                    row = index[(aa * shape[1] + bb) * shape[2] + cc]
                    if row < 0:
                        ok = False
                        break
                    if abs(fields[row, PSI]) > 1e-12 or abs(fields[row, VOLUME]) > 1e-18:
                        ok = False
                        break
                    for k in range(3):
                        if (abs(fields[row, GRADIENT + k]) > 1e-9
                                or abs(fields[row, NORMAL + k] - fields[r, NORMAL + k]) > 1e-9):
                            ok = False
                    if not ok:
                        break
                if not ok:
                    break
            if not ok:
                break
        fields[r, FLAT] = 1.0 if ok else 0.0


@nb.njit(cache=True)
def _node_row(index, index_first, shape, a, b, c):
    return index[index_first + (a * shape[1] + b) * shape[2] + c]


@nb.njit(cache=True)
def map_sample(index, index_first, fields, row_first, lower, spacing, shape, profile, h, y,
               dim, out, work):
    """Psi, phi, grad Psi, grad phi and V_B (``out[PSI]``, ``out[PHI]``, ``out[GRADIENT:]``,
    ``out[NORMAL:]``, ``out[VOLUME]``) at the point y of the map's frame (module docstring);
    False where the point is beyond the map or more than h + 2 spacings from the solid (its
    Psi is 0 there). Deep in the solid: Psi = 1, V_B the support's, no gradient. ``work``: 24
    floats of scratch (no allocation per call)."""
    weights = work[:12]  # (axis, node) of the stencil
    low, high = work[12:15], work[15:18]
    c0, c1, c2 = 0, 0, 0
    for k in range(dim):
        u = (y[k] - lower[k]) / spacing
        cell = int(math.floor(u))
        if cell < 1 or cell > shape[k] - 3:
            return False
        if k == 0:
            c0 = cell
        elif k == 1:
            c1 = cell
        else:
            c2 = cell
        work[18 + k] = u - cell
    # the cell's corners first: beyond the band (-1) or farther than h + 2 spacings by their
    # multilinear phi, the solid is out of reach
    near = 0.0
    n2 = 2 if dim > 2 else 1
    for k in range(3):
        out[NORMAL + k] = 0.0
    deep = False
    for a in range(2):
        for b in range(2):
            for c in range(n2):
                row = _node_row(index, index_first, shape, c0 + a, c1 + b, c2 + c)
                if row == -1:
                    return False
                if row < 0:
                    deep = True
                    continue
                w = ((work[18] if a else 1.0 - work[18]) * (work[19] if b else 1.0 - work[19])
                     * ((work[20] if c else 1.0 - work[20]) if dim > 2 else 1.0))
                row += row_first
                near += w * fields[row, PHI]
                for k in range(3):
                    out[NORMAL + k] += w * fields[row, NORMAL + k]
    if not deep and near > h + 2.0 * spacing:
        return False
    corner = _node_row(index, index_first, shape, c0, c1, c2)
    if not deep and fields[row_first + corner, FLAT] > 0.0:
        # a flat wall: the cell's multilinear phi and normal are exact, no residuals
        out[PHI] = near
        out[VOLUME] = cap_volume(near, h, dim)
        value, slope = profile_value(profile, h, near, 0)
        if profile.shape[1] > 2:
            extra, extra_slope = profile_value(profile, h, near, 2)
            value += extra
            slope += extra_slope
        out[PSI] = value
        for k in range(3):
            out[GRADIENT + k] = slope * out[NORMAL + k]
        out[FLAT] = 1.0
        return True
    for k in range(dim):
        _cubic_weights(work[18 + k], weights[4 * k:4 * k + 4])
    for f in range(FIELDS):
        out[f] = 0.0
    for k in range(3):
        low[k] = np.inf
        high[k] = -np.inf
    n4 = 4 if dim > 2 else 1
    z0 = c2 - 1 if dim > 2 else 0
    for a in range(4):
        for b in range(4):
            for c in range(n4):
                row = _node_row(index, index_first, shape, c0 - 1 + a, c1 - 1 + b, z0 + c)
                if row == -1:
                    return False
                if row < 0:  # deep in the solid
                    for f in range(FIELDS):
                        out[f] = 0.0
                    out[PSI] = 1.0
                    out[PHI] = -h
                    out[VOLUME] = math.pi * h * h if dim == 2 else 4.0 / 3.0 * math.pi * h ** 3
                    return True
                w = weights[a] * weights[4 + b] * (weights[8 + c] if dim > 2 else 1.0)
                row += row_first
                for f in range(FIELDS):
                    out[f] += w * fields[row, f]
                for k in range(3):
                    low[k] = min(low[k], fields[row, NORMAL + k])
                    high[k] = max(high[k], fields[row, NORMAL + k])
    kink = False
    for k in range(3):
        kink = kink or high[k] - low[k] > KINK
    if kink:
        # the whole fields' interpolation (the nodes' R + F(phi), G + F' grad phi, V_B): the
        # residuals jump across the kink
        out[PSI] = 0.0
        for k in range(3):
            out[GRADIENT + k] = 0.0
        for a in range(4):
            for b in range(4):
                for c in range(n4):
                    row = row_first + _node_row(index, index_first, shape, c0 - 1 + a,
                                                c1 - 1 + b, z0 + c)
                    w = weights[a] * weights[4 + b] * (weights[8 + c] if dim > 2 else 1.0)
                    phi = fields[row, PHI]
                    value, slope = profile_value(profile, h, phi, 0)
                    out[PSI] += w * (fields[row, PSI] + value)
                    out[VOLUME] += w * cap_volume(phi, h, dim)
                    for k in range(3):
                        out[GRADIENT + k] += w * (fields[row, GRADIENT + k]
                                                  + slope * fields[row, NORMAL + k])
    else:
        out[VOLUME] += cap_volume(out[PHI], h, dim)
        value, slope = profile_value(profile, h, out[PHI], 0)
        out[PSI] += value
        for k in range(3):
            out[GRADIENT + k] += slope * out[NORMAL + k]
    if profile.shape[1] > 2:  # the lattice's correction (lattice_correction)
        value, slope = profile_value(profile, h, out[PHI], 2)
        out[PSI] += value
        for k in range(3):
            out[GRADIENT + k] += slope * out[NORMAL + k]
    return True


def distance_table(support_radius: float, kernel_kind: int, dim: int,
                   points: int = 2048) -> np.ndarray:
    """W(r) / |W'(r)| at r = Q_MIN h ... h (``points``, falling): the table that
    :func:`virtual_distance` inverts."""
    from multisph.kernels import KERNELS, kernel

    h = float(support_radius)
    name = {v: k for k, v in KERNELS.items()}[kernel_kind]
    r = np.linspace(Q_MIN * h, h, points)
    w, factor = kernel(r, h, name, dim)  # factor = W'(r) / r
    slope = np.maximum(-factor * r, 1e-300)
    return np.ascontiguousarray(np.where(r < h, w / slope, 0.0))


@nb.njit(cache=True)
def virtual_distance(ratio, h, table):
    """r in [Q_MIN h, h] with W(r) / |W'(r)| = ratio (module docstring), from ``table``
    (:func:`distance_table`) by bisection and linear interpolation; Q_MIN h where the ratio
    is beyond the table's largest."""
    n = table.shape[0]
    if ratio >= table[0]:
        return Q_MIN * h
    lo, hi = 0, n - 1  # table[lo] > ratio >= table[hi]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if table[mid] > ratio:
            lo = mid
        else:
            hi = mid
    t = (table[lo] - ratio) / (table[lo] - table[hi])
    step = (1.0 - Q_MIN) * h / (n - 1)
    return Q_MIN * h + (lo + t) * step


@nb.njit(cache=True, parallel=True)
def virtual_particles(position, index, index_first, fields, row_first, lowers, spacings, shapes,
                      profile, table, rotations, centres, origins, h, kernel_kind, found,
                      v_position,
                      v_volume, v_gradient, v_normal, v_depth, v_psi, v_solid, work):
    """For every fluid particle i and map m: whether it has a virtual boundary particle
    (``found[i, m]``) and its position, volume, kernel gradient grad W_ib = grad Psi / V,
    normal, depth, Psi and V_B (module docstring). Map m's frame: y = R_m^T (x - c_m) + o_m.
    ``work``: (n, WORK) scratch."""
    n, dim = position.shape
    maps = index_first.shape[0]
    sigma = kernel_normalisation(h, kernel_kind, dim)
    for i in nb.prange(n):
        scratch = work[i]  # no allocation per particle
        x, y, g = scratch[:3], scratch[3:6], scratch[6:9]
        values = scratch[9:9 + FIELDS]
        sample_work = scratch[9 + FIELDS:]
        for k in range(3):
            x[k] = position[i, k] if k < dim else 0.0
        for m in range(maps):
            found[i, m] = False
            for k in range(3):
                acc = 0.0
                for c in range(3):
                    acc += rotations[m, c, k] * (x[c] - centres[m, c])
                y[k] = acc + origins[m, k]
            if not map_sample(index, index_first[m], fields, row_first[m], lowers[m],
                              spacings[m], shapes[m], profile, h, y, dim, values,
                              sample_work):
                continue
            psi = values[PSI]
            if psi <= 1e-9:
                continue
            # grad Psi in the world frame: R g_local
            length = 0.0
            for k in range(3):
                acc = 0.0
                for c in range(3):
                    acc += rotations[m, k, c] * values[GRADIENT + c]
                g[k] = acc
                length += acc * acc
            length = math.sqrt(length)
            if length > 1e-12 * psi / h:
                r = virtual_distance(psi / length, h, table)
                for k in range(3):
                    g[k] /= length
            else:  # no direction (deep in the solid): the density term alone
                r = Q_MIN * h
                length = 0.0
                for k in range(3):
                    g[k] = 1.0 if k == 0 else 0.0
            w = kernel_value_normalised(r, h, sigma, kernel_kind)
            volume = psi / w
            found[i, m] = True
            v_volume[i, m] = volume
            v_psi[i, m] = psi
            v_solid[i, m] = values[VOLUME]
            v_depth[i, m] = max(r - values[PHI], 0.0)
            for k in range(dim):
                v_position[i, m, k] = x[k] + r * g[k]
                v_normal[i, m, k] = -g[k]
                # the pair's grad W_ib = grad Psi / V exactly (the table's r gives it to its
                # interpolation, the volume makes the density term exact)
                v_gradient[i, m, k] = length * g[k] / volume


@nb.njit(cache=True, parallel=True)
def merge_pairs(start, end, index, gradient, offsets, v_gradient, first_virtual, new_start,
                new_end, new_index, new_gradient):
    """The boundary neighbour list with each fluid particle's virtual particles (rows
    ``offsets[i]:offsets[i + 1]`` of ``v_gradient``, numbered from ``first_virtual``) after
    its real boundary neighbours."""
    n = end.shape[0]
    dim = gradient.shape[1]
    for i in nb.prange(n):
        o = new_start[i]
        for s in range(start[i], end[i]):
            new_index[o] = index[s]
            for k in range(dim):
                new_gradient[o, k] = gradient[s, k]
            o += 1
        for v in range(offsets[i], offsets[i + 1]):
            new_index[o] = first_virtual + v
            for k in range(dim):
                new_gradient[o, k] = v_gradient[v, k]
            o += 1
        new_end[i] = o


__all__ = ["MAP_VERSION", "MIN_THICKNESS", "MapGrid", "build_map", "cache_directory",
           "distance_table", "map_region", "map_sample", "merge_pairs", "mesh_thickness",
           "virtual_distance", "virtual_particles"]


class VolumeMaps:
    """The scene's entries with ``representation = "volume_map"`` and, every neighbour search,
    their virtual boundary particles (module docstring). A moving entry's map moves with its
    body (:mod:`multisph.bodies`): the map's frame is the body's at the start."""

    def __init__(self, sim) -> None:
        s = sim.scene.settings
        self.dim = sim.dim
        self.support_radius = float(sim.support_radius)
        self.kernel_kind = sim.kernel_kind
        cells = s["boundary_handling"]["map_cells"] or (8 if sim.dim == 2 else 3)
        self.cells = cells
        self.entries: list[int] = []
        self.specs: list[dict] = []
        self.grids: list[MapGrid] = []
        for number, spec in enumerate(s["boundaries"]):
            if spec.get("representation") != "volume_map":
                continue
            grid = build_map(spec, sim.dim, self.support_radius, sim.kernel_kind, cells,
                             label=f"volume map of [[boundaries]] #{number + 1}")
            self.entries.append(number)
            self.specs.append(spec)
            self.grids.append(grid)
        m = len(self.grids)
        self.index_first = np.zeros(m, dtype=np.int64)
        self.row_first = np.zeros(m, dtype=np.int64)
        if m:
            self.index_first[1:] = np.cumsum([g.index.size for g in self.grids])[:-1]
            self.row_first[1:] = np.cumsum([g.nodes for g in self.grids])[:-1]
        self.index = (np.ascontiguousarray(np.concatenate([g.index for g in self.grids]))
                      if m else np.zeros(0, dtype=np.int32))
        self.fields = (np.ascontiguousarray(np.concatenate([g.fields for g in self.grids]))
                       if m else np.zeros((0, FIELDS)))
        self.lowers = np.array([g.lower for g in self.grids]).reshape(m, 3)
        self.spacings = np.array([g.spacing for g in self.grids], dtype=np.float64)
        self.shapes = np.array([g.shape for g in self.grids], dtype=np.int64).reshape(m, 3)
        self.profile = np.ascontiguousarray(np.concatenate([
            half_space_profile(self.support_radius, sim.kernel_kind, sim.dim),
            lattice_correction(self.support_radius, sim.kernel_kind, sim.dim,
                               sim.particle_diameter, sim.particle_volume)], axis=1))
        self.table = distance_table(self.support_radius, sim.kernel_kind, sim.dim)
        self.virtual_count = 0
        self.virtual_entry = np.zeros(0, dtype=np.int32)
        self.particle_volume = float(sim.particle_volume)
        # per fluid particle: the boundary neighbours its maps stand for beyond their one
        # virtual particle each (empty without maps; see extend)
        self.extra_count = np.zeros(0, dtype=sim.dtype)
        self._surface: list | None = None  # the entries' surface points (output)
        self.query_seconds = 0.0  # the time of extend so far, and the virtual particles made
        self.queries = 0

    def __bool__(self) -> bool:
        return bool(self.grids)

    def summary(self) -> list[str]:
        """One line per map: its grid, and the precompute's time or the cache."""
        lines = []
        for number, grid in zip(self.entries, self.grids, strict=True):
            made = "from the cache" if grid.cached else f"computed in {grid.seconds:.3g} s"
            shape = " x ".join(str(int(n)) for n in grid.shape[:self.dim])
            lines.append(f"[[boundaries]] #{number + 1}: volume map on {shape} nodes "
                         f"(spacing h / {self.cells}), {grid.nodes} near the surface, "
                         f"{grid.fields.nbytes / 2**20:.3g} MiB, {made}")
        return lines

    def surfaces(self, sim, samples):
        """The samples followed by the maps' surface points (sampled at the particle spacing;
        a body's at its pose), with their velocities and entries, volume 0 (output)."""
        from multisph.boundary import WallParticles
        from multisph.boundary.shapes import sample_boundary

        if self._surface is None:
            self._surface = [sample_boundary(spec, sim.particle_diameter, sim.periodic)
                             for spec in self.specs]
        parts = [samples]
        dim, dtype = self.dim, samples.position.dtype
        for number, (points, normals, depth) in zip(self.entries, self._surface, strict=True):
            body = sim.bodies.body_of_entry(number)
            velocity = np.zeros_like(points)
            if body is not None:
                r = body.rigid
                padded = np.zeros((points.shape[0], 3))
                padded[:, :dim] = points - body.origin[:dim]
                world = padded @ r.rotation.T + r.position
                points = world[:, :dim]
                velocity = r.point_velocity(world)[:, :dim]
            parts.append(WallParticles(points.astype(dtype), np.zeros(len(points), dtype),
                                       normals.astype(dtype), depth.astype(dtype),
                                       np.zeros(len(points), dtype=bool),
                                       np.full(len(points), number, dtype=np.int32),
                                       velocity.astype(dtype),
                                       np.zeros_like(points, dtype=dtype)))
        return WallParticles(*(np.concatenate([getattr(p, name) for p in parts])
                               for name in ("position", "volume", "normal", "depth", "no_slip",
                                            "entry", "velocity", "acceleration")))

    def _poses(self, sim) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
        """(R, c, o) per map (y = R^T (x - c) + o) and the body of each (None: a wall)."""
        m = len(self.grids)
        rotations = np.tile(np.eye(3), (m, 1, 1))
        centres, origins = np.zeros((m, 3)), np.zeros((m, 3))
        bodies = [sim.bodies.body_of_entry(e) for e in self.entries]
        for k, body in enumerate(bodies):
            if body is not None:
                rotations[k] = body.rigid.rotation
                centres[k] = body.rigid.position
                origins[k] = body.origin
        return rotations, centres, origins, bodies

    def extend(self, sim, samples, pairs):
        """(boundary, boundary neighbour list): the real samples followed by the step's
        virtual particles, and each fluid particle's pairs with both."""
        from multisph.boundary import WallParticles, wall_flags
        from multisph.neighbors.grid import NeighborList

        started = _time.perf_counter()
        position = sim.state.position
        n, dim, m = position.shape[0], self.dim, len(self.grids)
        dtype = position.dtype
        rotations, centres, origins, bodies = self._poses(sim)
        # the outputs are written where found (kept from step to step: no page faults)
        found = sim.work_array("map_found", (n, m), np.bool_)
        v_position, v_gradient, v_normal = (sim.work_array(f"map_{name}", (n, m, dim),
                                                           np.float64)
                                            for name in ("position", "gradient", "normal"))
        v_volume, v_depth, v_psi, v_solid = (sim.work_array(f"map_{name}", (n, m), np.float64)
                                             for name in ("volume", "depth", "psi", "solid"))
        virtual_particles(position.astype(np.float64), self.index, self.index_first,
                          self.fields, self.row_first, self.lowers,
                          self.spacings, self.shapes, self.profile, self.table, rotations,
                          centres,
                          origins, self.support_radius, self.kernel_kind, found, v_position,
                          v_volume, v_gradient, v_normal, v_depth, v_psi, v_solid,
                          sim.work_array("map_work", (n, WORK), np.float64))
        # the boundary particles a wall of samples would have in each support: V_B / V, of
        # which the virtual particle counts one (DFSPH's neighbour count)
        solid = np.where(found, v_solid, self.particle_volume)  # unwritten slots count 0
        self.extra_count = np.sum(solid / self.particle_volume - 1.0, axis=1).astype(dtype)
        rows, maps = np.nonzero(found)  # particle-major: each particle's virtual ones in a row
        count = rows.size
        self.virtual_count = count
        entry = np.asarray(self.entries, dtype=np.int32)[maps]
        self.virtual_entry = entry
        x = v_position[rows, maps]
        normal = v_normal[rows, maps]
        velocity = np.zeros((count, dim))
        for k, body in enumerate(bodies):
            mine = maps == k
            if body is None or not mine.any():
                continue
            arm = np.zeros((int(mine.sum()), 3))
            arm[:, :dim] = x[mine] - centres[k, :dim]
            velocity[mine] = (body.rigid.velocity
                              + np.cross(body.rigid.angular_velocity, arm))[:, :dim]
        no_slip = np.zeros(count, dtype=bool)
        for k, spec in enumerate(self.specs):
            mine = maps == k
            if mine.any():
                local = normal[mine]
                if bodies[k] is not None:  # the body frame's normals for a box's faces
                    padded = np.zeros((local.shape[0], 3))
                    padded[:, :dim] = local
                    local = (padded @ rotations[k])[:, :dim]
                no_slip[mine] = wall_flags(spec, local)
        real = samples.count
        boundary = WallParticles(
            np.concatenate([samples.position, x.astype(dtype)]),
            np.concatenate([samples.volume, v_volume[rows, maps].astype(dtype)]),
            np.concatenate([samples.normal, normal.astype(dtype)]),
            np.concatenate([samples.depth, v_depth[rows, maps].astype(dtype)]),
            np.concatenate([samples.no_slip, no_slip]),
            np.concatenate([samples.entry, entry]),
            np.concatenate([samples.velocity, velocity.astype(dtype)]),
            np.concatenate([samples.acceleration, np.zeros((count, dim), dtype=dtype)]))
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(found.sum(axis=1), out=offsets[1:])
        per_row = (pairs.end - pairs.start[:-1]) + np.diff(offsets)
        start = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(per_row, out=start[1:])
        end = np.empty(n, dtype=np.int64)
        index = np.empty(int(start[-1]), dtype=np.int32)
        gradient = np.empty((int(start[-1]), dim), dtype=pairs.gradient.dtype)
        merge_pairs(pairs.start, pairs.end, pairs.index, pairs.gradient, offsets,
                    v_gradient[rows, maps].astype(pairs.gradient.dtype), real, start, end,
                    index, gradient)
        kernel_sum = pairs.kernel_sum
        if kernel_sum is not None:
            psi = np.where(found, v_psi, 0.0).sum(axis=1)
            kernel_sum = kernel_sum + psi.astype(kernel_sum.dtype)
        self.query_seconds += _time.perf_counter() - started
        self.queries += count
        return boundary, NeighborList(start, end, index, gradient, kernel_sum)
