"""Liquid surfaces: a triangle mesh per fluid (material) from its particles, by marching cubes.

Each material's particles are splatted onto a regular grid as the SPH colour field
``c(x) = sum_j V W(|x - x_j|, h)`` (cubic spline with support ``h = 4 r`` and the lattice volume
``V`` of the scene, so that ``c = 1`` inside a resting fluid and ``c = 1/2`` on the plane half a
particle spacing beyond its outermost particles, where the fluid's volume ends). The iso-surface
``c = 1/2`` is extracted with scikit-image's marching cubes (Lewiner et al. 2003). The grid has
an empty margin on every side, so every surface is closed; the faces are oriented outwards.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numba as nb
import numpy as np

from multisph.io._atomic import atomic_open
from multisph.kernels import CUBIC_SPLINE, kernel_normalisation, kernel_value_normalised
from multisph.kernels import lattice_volume as _lattice_volume

__all__ = ["SurfaceMesh", "colour_field", "reconstruct_surface", "reconstruct_surfaces",
           "write_obj"]

ISO_LEVEL = 0.5
SUPPORT_FACTOR = 4.0  # h = 4 r, the scenes' default
CELL_FACTOR = 0.5  # grid cell = 0.5 r (a quarter of the particle spacing)


@dataclass
class SurfaceMesh:
    """A triangle mesh: ``vertices`` (M, 3), ``faces`` (K, 3) indices, ``normals`` (M, 3)."""

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray

    @property
    def volume(self) -> float:
        """Enclosed volume (divergence theorem; positive for outward faces)."""
        if not len(self.faces):
            return 0.0
        a, b, c = (self.vertices[self.faces[:, k]] for k in range(3))
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


@nb.njit(cache=True)
def _splat(points, origin, cell, field, h, volume):
    """Add ``volume * W(|x_node - x_p|, h)`` of every particle to the grid nodes it reaches."""
    sigma = kernel_normalisation(h, CUBIC_SPLINE, 3)
    nx, ny, nz = field.shape
    reach = int(math.ceil(h / cell))
    for p in range(points.shape[0]):
        fx = (points[p, 0] - origin[0]) / cell
        fy = (points[p, 1] - origin[1]) / cell
        fz = (points[p, 2] - origin[2]) / cell
        i0, j0, k0 = int(math.floor(fx)), int(math.floor(fy)), int(math.floor(fz))
        for i in range(max(i0 - reach, 0), min(i0 + reach + 2, nx)):
            dx = origin[0] + i * cell - points[p, 0]
            for j in range(max(j0 - reach, 0), min(j0 + reach + 2, ny)):
                dy = origin[1] + j * cell - points[p, 1]
                dxy = dx * dx + dy * dy
                if dxy >= h * h:
                    continue
                for k in range(max(k0 - reach, 0), min(k0 + reach + 2, nz)):
                    dz = origin[2] + k * cell - points[p, 2]
                    r = math.sqrt(dxy + dz * dz)
                    if r < h:
                        field[i, j, k] += volume * kernel_value_normalised(r, h, sigma,
                                                                           CUBIC_SPLINE)


def colour_field(points: np.ndarray, radius: float, *, cell: float | None = None,
                 support: float | None = None, volume: float | None = None):
    """The colour field of ``points`` (N, 3) on a grid: ``(field, origin, cell)``.

    Node ``(i, j, k)`` sits at ``origin + cell * (i, j, k)``; the grid reaches one support
    radius plus two cells beyond the particles, where the field is zero.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    if not radius > 0:
        raise ValueError(f"the particle radius must be > 0, got {radius}")
    h = SUPPORT_FACTOR * radius if support is None else float(support)
    cell = CELL_FACTOR * radius if cell is None else float(cell)
    if volume is None:
        volume = _lattice_volume(2.0 * radius, h, "cubic_spline", 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    margin = h + 2.0 * cell
    origin = lo - margin
    shape = tuple(int(math.ceil(s)) + 1 for s in (hi - lo + 2.0 * margin) / cell)
    if math.prod(shape) > 400_000_000:
        raise ValueError(f"the surface grid {shape} is too large; use a coarser cell")
    field = np.zeros(shape, dtype=np.float64)
    _splat(pts, origin, cell, field, h, float(volume))
    return field, origin, cell


def reconstruct_surface(points: np.ndarray, radius: float, *, iso: float = ISO_LEVEL,
                        cell: float | None = None) -> SurfaceMesh:
    """The closed iso-surface ``c = iso`` of the colour field of ``points`` (N, 3)."""
    from skimage.measure import marching_cubes

    pts = np.asarray(points, dtype=np.float64)
    if pts.shape[0] == 0:
        return SurfaceMesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3)))
    field, origin, cell = colour_field(pts, radius, cell=cell)
    if field.max() <= iso:  # too sparse to enclose anything
        return SurfaceMesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3)))
    verts, faces, normals, _ = marching_cubes(field, level=iso, spacing=(cell, cell, cell),
                                              method="lewiner", allow_degenerate=False)
    # scikit-image's normals point down the field's gradient: outwards, as they should.
    mesh = SurfaceMesh(verts.astype(np.float64) + origin, faces.astype(np.int64),
                       normals.astype(np.float64))
    if mesh.volume < 0.0:
        mesh.faces = mesh.faces[:, ::-1].copy()
    return mesh


def reconstruct_surfaces(points: np.ndarray, material: np.ndarray | None,
                         radius: float) -> dict[int, SurfaceMesh]:
    """One surface per material code present in ``material`` (all points if it is None)."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError("surfaces are reconstructed for 3D runs only")
    if not radius or radius <= 0:
        raise ValueError("the particle radius is unknown (the run has no checkpoint recording "
                         "its scene)")
    if material is None:
        return {0: reconstruct_surface(pts, radius)}
    material = np.asarray(material).reshape(-1)
    return {int(code): reconstruct_surface(pts[material == code], radius)
            for code in np.unique(material)}


def write_obj(path: str | os.PathLike[str], mesh: SurfaceMesh, name: str = "surface") -> None:
    """Write a Wavefront OBJ file with vertices, vertex normals and faces (atomically)."""
    lines = [f"# multisph surface: {len(mesh.vertices)} vertices, {len(mesh.faces)} faces",
             f"o {name}"]
    body = [np.char.add("v ", _rows(mesh.vertices)), np.char.add("vn ", _rows(mesh.normals))]
    if len(mesh.faces):
        f = mesh.faces + 1
        faces = np.char.add(np.char.add(np.char.add("f ", _pair(f[:, 0])), " "),
                            np.char.add(np.char.add(_pair(f[:, 1]), " "), _pair(f[:, 2])))
        body.append(faces)
    text = "\n".join(lines + [line for block in body for line in block.tolist()]) + "\n"
    with atomic_open(path) as fh:
        fh.write(text.encode("ascii"))


def _rows(values: np.ndarray) -> np.ndarray:
    if not len(values):
        return np.zeros(0, dtype=str)
    cols = [np.char.mod("%.7g", values[:, k]) for k in range(values.shape[1])]
    out = cols[0]
    for col in cols[1:]:
        out = np.char.add(np.char.add(out, " "), col)
    return out


def _pair(index: np.ndarray) -> np.ndarray:
    """``v//vn`` with the same index for the vertex and its normal."""
    s = index.astype(str)
    return np.char.add(np.char.add(s, "//"), s)
