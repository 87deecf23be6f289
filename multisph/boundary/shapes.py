"""Sampling of wall shapes with boundary particles at the fluid's spacing."""

from __future__ import annotations

import math
from pathlib import Path

import numba as nb
import numpy as np


def _cells(lower, upper, spacing, extra=0):
    """Cell centres of [lower, upper] cut into cells of about ``spacing`` (at least one),
    continued by ``extra`` cells of the same size on either side."""
    count = max(1, int(round((upper - lower) / spacing)))
    return lower + (np.arange(-extra, count + extra) + 0.5) * ((upper - lower) / count)


def _lattice_axes(lower, upper, spacing, layers, periodic, pad):
    """Lattice coordinates per axis, aligned with [lower, upper], extended by ``layers``."""
    return [_cells(lower[k], upper[k], spacing, 0 if (periodic[k] or not pad) else layers)
            for k in range(len(lower))]


def box_container(lower, upper, spacing, layers=1, periodic=None):
    """Walls around the box [lower, upper] with the fluid inside: (points, normals, depths).

    Particles lie on the fluid lattice continued outward: layer l sits (l + 1/2) spacings
    outside the wall plane, so fluid particles at half a spacing inside see a regular lattice.
    Periodic axes get no walls.
    """
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    dim = lower.shape[0]
    periodic = periodic or (False,) * dim
    axes = _lattice_axes(lower, upper, spacing, layers, periodic, True)
    inside = [a[(a > lower[k]) & (a < upper[k])] for k, a in enumerate(axes)]
    # The shell, slab by slab without a volume lattice (which at 1 M particles would take
    # gigabytes): a point belongs to the slab of the first axis on which it lies outside,
    # so it is inside on every earlier axis and anywhere on the later ones.
    slabs = []
    for k in range(dim):
        if periodic[k]:
            continue
        outside = axes[k][(axes[k] < lower[k]) | (axes[k] > upper[k])]
        ranges = [inside[j] if j < k else axes[j] for j in range(dim)]
        ranges[k] = outside
        slabs.append(np.stack(np.meshgrid(*ranges, indexing="ij"), axis=-1).reshape(-1, dim))
    mesh = np.concatenate(slabs) if slabs else np.zeros((0, dim))
    # signed distance outside each wall plane; the deepest one gives depth and normal
    beyond = np.full((mesh.shape[0], dim), -np.inf)
    for k in range(dim):
        if not periodic[k]:
            beyond[:, k] = np.maximum(lower[k] - mesh[:, k], mesh[:, k] - upper[k])
    axis = np.argmax(beyond, axis=1)
    depth = beyond[np.arange(mesh.shape[0]), axis]
    keep = depth > 0.0
    mesh, axis, depth = mesh[keep], axis[keep], depth[keep]
    normal = np.zeros_like(mesh)
    below = mesh[np.arange(mesh.shape[0]), axis] < lower[axis]
    normal[np.arange(mesh.shape[0]), axis] = np.where(below, 1.0, -1.0)  # into the fluid
    return mesh, normal, depth


def box_obstacle(lower, upper, spacing, layers=1, periodic=None):
    """A solid box [lower, upper] with the fluid outside: ``layers`` layers inside its faces."""
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    dim = lower.shape[0]
    axes = _lattice_axes(lower, upper, spacing, layers, (True,) * dim, False)
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    to_faces = np.concatenate([mesh - lower, upper - mesh], axis=1)
    face = np.argmin(to_faces, axis=1)
    depth = to_faces[np.arange(mesh.shape[0]), face]
    keep = depth < layers * spacing
    mesh, face, depth = mesh[keep], face[keep], depth[keep]
    normal = np.zeros_like(mesh)
    normal[np.arange(mesh.shape[0]), face % dim] = np.where(face < dim, -1.0, 1.0)  # outward
    return mesh, normal, depth


def sphere(center, radius, spacing, layers=1, periodic=None):
    """A solid sphere (circle in 2D): ``layers`` shells inside its surface.

    Shells are sampled evenly, by angle in 2D and on a Fibonacci lattice in 3D.
    """
    center = np.asarray(center, float)
    dim = center.shape[0]
    points = []
    for layer in range(layers):
        r = radius - (layer + 0.5) * spacing
        if r <= 0.0:
            break
        if dim == 2:
            n = max(3, int(round(2.0 * math.pi * r / spacing)))
            phi = 2.0 * math.pi * np.arange(n) / n
            points.append(center + r * np.stack([np.cos(phi), np.sin(phi)], axis=1))
        else:
            n = max(4, int(round(4.0 * math.pi * r * r / spacing**2)))
            i = np.arange(n) + 0.5
            z = 1.0 - 2.0 * i / n
            phi = math.pi * (1.0 + 5.0**0.5) * i
            s = np.sqrt(1.0 - z * z)
            points.append(center + r * np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1))
    if not points:
        points.append(center[None, :])
    mesh = np.concatenate(points, axis=0)
    offset = mesh - center
    distance = np.linalg.norm(offset, axis=1)
    normal = offset / np.maximum(distance, 1e-300)[:, None]
    return mesh, normal, radius - distance


def mesh_surface(file, spacing, layers=1, periodic=None, scale=(1.0, 1.0, 1.0),
                 translation=(0.0, 0.0, 0.0)):
    """Particles on the surface of a triangle mesh (OBJ, STL...), read with trimesh.

    Random sequential sampling: candidates drawn uniformly on the surface (trimesh), 15 per
    spacing^2 of area, are kept in turn unless a kept one is closer than 0.6 spacings. That is
    close to saturation, so no hole is wider than about 1.2 spacings: with 0.75 spacings a
    dam break in a mesh box lost 9 of 1782 particles through the gaps. The sampling is denser
    than the fluid; Akinci volumes V_b = 1 / sum W compensate. One layer.
    """
    import trimesh

    mesh = load_mesh(file, scale, translation)
    count = int(math.ceil(15.0 * mesh.area / spacing**2))
    candidates, faces = trimesh.sample.sample_surface(mesh, count, seed=0)
    keep = _sequential_thinning(np.asarray(candidates, dtype=np.float64), 0.6 * spacing)
    points, faces = candidates[keep], faces[keep]
    points = np.asarray(points, dtype=float)
    return points, np.asarray(mesh.face_normals[faces], dtype=float), np.zeros(len(points))


def load_mesh(file, scale=(1.0, 1.0, 1.0), translation=(0.0, 0.0, 0.0)):
    """The triangle mesh in ``file``, scaled then translated; ValueError (one line) when the
    file holds no usable surface."""
    import trimesh

    try:
        mesh = trimesh.load(Path(file), force="mesh")
    except Exception as exc:  # trimesh's loaders raise anything from junk bytes
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ValueError(f"cannot read the file as a triangle mesh ({reason[:200]})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError("the file holds no triangles")
    with np.errstate(all="ignore"):
        mesh.apply_scale(np.asarray(scale, float))
        mesh.apply_translation(np.asarray(translation, float))
        area = float(mesh.area)
    if not (np.isfinite(mesh.vertices).all() and math.isfinite(area)):
        raise ValueError("the mesh has vertices that are not finite numbers (after scale and "
                         "translation)")
    if area <= 0.0:
        raise ValueError("the mesh has no surface area")
    return mesh


# SPlisHSPlasH's emitter boundary meshes (resources/emitter_boundary/EmitterBox.obj and
# EmitterCylinder.obj of pysplishsplash 2.19.0, in units of their scale): the inner surface is
# the box or cylinder of size 1 about the origin, open at +x = 0.5; the outer surface lies
# 0.557735 (box) or 0.6 (cylinder) from the axis and behind the back.
EMITTER_OUTER = {"box": 0.557735 / 0.5, "circle": 0.6 / 0.5}


def _face(ranges, spacing):
    """Lattice points of a flat face: one entry per local axis, a value (the face's plane) or a
    (lower, upper) range sampled by :func:`_cells`."""
    axes = [np.array([float(r)]) if np.isscalar(r) else _cells(r[0], r[1], spacing)
            for r in ranges]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(ranges))


def emitter_walls(center, direction, lateral_axes, lateral_sizes, length, spacing,
                  shape="box"):
    """The boundary SPlisHSPlasH puts around an emitter: a cup open in the emit direction,
    particles on its inner and outer surfaces: (points, normals, depths).

    In the emitter's frame (u along ``direction``, then ``lateral_axes``), the inner surface is
    the box u in [-length / 2, length / 2], |v_k| <= lateral_sizes[k] / 2 (``shape = "box"``;
    a line's two sides in 2D) or the cylinder of diameter lateral_sizes[0] (``"circle"``, 3D),
    without its face at u = length / 2. The outer surface is the same scaled by
    EMITTER_OUTER about the centre, still open at u = length / 2; the mesh's thin rim at the
    opening is left out. Faces are sampled on lattices of about ``spacing``; normals point
    away from the wall material (into the cup on the inner surface). Depths are 0, as for
    sampled meshes.
    """
    e = np.asarray(direction, float)
    axes = [np.asarray(a, float) for a in lateral_axes]
    local_points, local_normals = [], []

    def flat(pts, axis, sign):  # a flat face whose normal is sign along local ``axis``
        n = np.zeros_like(pts)
        n[:, axis] = sign
        local_points.append(pts)
        local_normals.append(n)

    front = 0.5 * length
    for inner in (True, False):
        f = 1.0 if inner else EMITTER_OUTER[shape]
        back = -0.5 * length * f
        half = [0.5 * s * f for s in lateral_sizes]
        inward = 1.0 if inner else -1.0
        if shape == "box":
            flat(_face([back] + [(-h, h) for h in half], spacing), 0, inward)
            for k in range(len(half)):
                for sign in (-1.0, 1.0):
                    ranges = [(back, front)] + [(-h, h) for h in half]
                    ranges[k + 1] = sign * half[k]
                    flat(_face(ranges, spacing), k + 1, -sign * inward)
        else:  # a cylinder about the u axis (3D)
            radius = half[0]
            pts = _face([back, (-radius, radius), (-radius, radius)], spacing)
            flat(pts[pts[:, 1] ** 2 + pts[:, 2] ** 2 <= radius * radius], 0, inward)
            ring = max(3, int(round(2.0 * math.pi * radius / spacing)))
            phi = 2.0 * math.pi * (np.arange(ring) + 0.5) / ring
            u = _cells(back, front, spacing)
            uu, pp = np.meshgrid(u, phi, indexing="ij")
            radial = np.stack([np.zeros(uu.size), np.cos(pp).ravel(), np.sin(pp).ravel()],
                              axis=1)
            pts = radial * radius
            pts[:, 0] = uu.ravel()
            local_points.append(pts)
            local_normals.append(-inward * radial)
    local = np.concatenate(local_points)
    normal = np.concatenate(local_normals)
    frame = np.stack([e] + axes)  # rows: the local axes in world coordinates
    points = np.asarray(center, float) + local @ frame
    return points, normal @ frame, np.zeros(len(points))


@nb.njit(cache=True)
def _sequential_thinning(points, radius):
    """Indices of a maximal subset of ``points`` (taken in order) with no two closer than
    ``radius``: random sequential adsorption, with a hash grid of cell size ``radius``."""
    n = points.shape[0]
    lower = np.empty(3)
    for k in range(3):
        lower[k] = points[:, k].min()
    dims = np.empty(3, dtype=np.int64)
    for k in range(3):
        dims[k] = int((points[:, k].max() - lower[k]) / radius) + 1
    table = 4 * n + 1
    head = np.full(table, -1, dtype=np.int64)  # buckets of a hash table of accepted points
    link = np.full(n, -1, dtype=np.int64)
    keep = np.zeros(n, dtype=np.bool_)
    r2 = radius * radius
    for i in range(n):
        c = np.empty(3, dtype=np.int64)
        for k in range(3):
            c[k] = int((points[i, k] - lower[k]) / radius)
        ok = True
        for a in range(-1, 2):
            for b in range(-1, 2):
                for d in range(-1, 2):
                    key = ((c[0] + a) * 73856093 ^ (c[1] + b) * 19349663
                           ^ (c[2] + d) * 83492791) % table
                    j = head[key]
                    while j >= 0 and ok:
                        dist = 0.0
                        for k in range(3):
                            t = points[i, k] - points[j, k]
                            dist += t * t
                        if dist < r2:
                            ok = False
                        j = link[j]
        if ok:
            keep[i] = True
            key = (c[0] * 73856093 ^ c[1] * 19349663 ^ c[2] * 83492791) % table
            link[i] = head[key]
            head[key] = i
    return np.flatnonzero(keep)


def _count(lower, upper, spacing) -> float:
    """The number of cells :func:`_cells` makes, as a float (inf for absurd extents)."""
    with np.errstate(all="ignore"):
        cells = float(np.rint((upper - lower) / spacing))
    return max(1.0, cells) if math.isfinite(cells) else math.inf


def sample_count(spec: dict, spacing: float, periodic) -> tuple[float, float]:
    """What :func:`sample_boundary` would make of ``spec``, without making it: (particles,
    points of the largest temporary lattice), as floats. Meshes: the expected count of the
    random sequential sampling (about 2 per spacing^2 of area, 15 candidates)."""
    kind = spec["type"]
    layers = int(spec.get("layers", 1))
    if kind in ("box", "box_obstacle"):
        n = [_count(a, b, spacing) for a, b in zip(spec["min"], spec["max"], strict=True)]
        if kind == "box":
            outer = [c if periodic[k] else c + 2 * layers for k, c in enumerate(n)]
            shell = math.prod(outer) - math.prod(n)
            return shell, shell
        core = math.prod(max(0.0, c - 2 * layers) for c in n)
        return math.prod(n) - core, math.prod(n)
    if kind == "sphere":
        radius, dim = spec["radius"], len(spec["center"])
        total = 0.0
        for layer in range(layers):
            r = radius - (layer + 0.5) * spacing
            if r <= 0.0:
                break
            total += (max(3.0, 2.0 * math.pi * r / spacing) if dim == 2
                      else max(4.0, 4.0 * math.pi * r * r / spacing**2))
        return max(total, 1.0), max(total, 1.0)
    mesh = load_mesh(spec["file"], spec.get("scale") or (1.0, 1.0, 1.0),
                     spec.get("translation") or (0.0, 0.0, 0.0))
    area = float(mesh.area) / spacing**2
    return 2.0 * area, 15.0 * area


SHAPES = {
    "box": box_container,
    "box_obstacle": box_obstacle,
    "sphere": sphere,
    "mesh": mesh_surface,
}


def sample_boundary(spec: dict, spacing: float, periodic):
    """Boundary particles of one ``[[boundaries]]`` entry: (positions, normals, depths).

    ``normal`` is the unit normal of the nearest wall plane pointing into the fluid side and
    ``depth`` the particle's distance behind that plane (used by no-slip viscosity).
    """
    kind = spec["type"]
    layers = int(spec.get("layers", 1))
    if kind in ("box", "box_obstacle"):
        return SHAPES[kind](spec["min"], spec["max"], spacing, layers, periodic)
    if kind == "sphere":
        return sphere(spec["center"], spec["radius"], spacing, layers)
    return mesh_surface(spec["file"], spacing, layers, scale=spec.get("scale") or (1.0, 1.0, 1.0),
                        translation=spec.get("translation") or (0.0, 0.0, 0.0))
