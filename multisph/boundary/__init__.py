"""Boundary handling. ``akinci2012``: static walls sampled with particles of volume V_b.

Shapes (``[[boundaries]] type``): ``box`` (a container, fluid inside), ``box_obstacle`` (fluid
outside), ``sphere`` (fluid outside) and ``mesh`` (a triangle mesh, OBJ/STL, sampled on its
surface). Each entry has a wall condition for the viscosity, ``wall = "free_slip" | "no_slip"``
(default ``[viscosity] boundary``), and a box one per face (``wall_faces``); every boundary
particle carries its entry's (face's) condition in :attr:`WallParticles.no_slip`. To add a
boundary method, add a module next to ``akinci2012.py`` and register it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from multisph.boundary.akinci2012 import compute_boundary_volumes
from multisph.boundary.shapes import SHAPES, sample_boundary
from multisph.neighbors import Grid
from multisph.scene.scene import box_faces
from multisph.state import BoundaryParticles

BOUNDARY_METHODS = {"akinci2012": compute_boundary_volumes}


@dataclass
class BoundarySamples:
    """Sampled wall particles of all ``[[boundaries]]`` entries, concatenated."""

    position: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    lattice: np.ndarray  # bool: the particle belongs to an entry with ``volume = "lattice"``
    no_slip: np.ndarray  # bool: the particle's wall is no-slip (else free-slip)
    # int32: the particle's [[boundaries]] entry (0, 1, ...); -1 for emitter walls
    entry: np.ndarray | None = None


@dataclass
class WallParticles(BoundaryParticles):
    """Boundary particles with their wall condition: ``no_slip[b]`` (bool) says whether b
    enters the viscosity as a no-slip wall (Morris et al. 1997, section 3.3); ``entry[b]`` is
    the index of b's ``[[boundaries]]`` entry (-1: an emitter's walls), from which plug-ins
    read their per-boundary keys (``table_keys``). ``velocity[b]`` and ``acceleration[b]``
    are the wall's motion at b: zero on static walls, a moving body's point velocity and
    acceleration (:mod:`multisph.bodies`)."""

    no_slip: np.ndarray
    entry: np.ndarray | None = None
    velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.entry is None:
            self.entry = np.full(self.count, -1, dtype=np.int32)
        for name in ("velocity", "acceleration"):
            if getattr(self, name) is None:
                setattr(self, name, np.zeros_like(self.position))


def wall_flags(spec: dict, normal: np.ndarray, default: str = "free_slip") -> np.ndarray:
    """The no-slip flag of each particle of one entry (``normal``: its particles' normals).

    A box container's particle belongs to the face whose plane it lies deepest behind (its
    normal is that face's, pointing into the box: +e_k below min[k], -e_k beyond max[k]), so
    the faces' conditions meet at the edges and corners without overlap; a particle as deep
    behind two planes (the diagonal of an edge) takes the face of the earlier axis (x, y, z).
    """
    wall = spec.get("wall") or default
    faces = spec.get("wall_faces")
    if spec["type"] != "box" or not faces:
        return np.full(len(normal), wall == "no_slip")
    dim = normal.shape[1]
    axis = np.argmax(np.abs(normal), axis=1)
    side = (normal[np.arange(len(normal)), axis] < 0.0).astype(int)  # 0: min face, 1: max
    no_slip = np.array([faces.get(name, wall) == "no_slip" for name in box_faces(dim)])
    return no_slip[2 * axis + side]


def _no_samples(dim: int) -> tuple:
    """An entry given by a volume map (multisph.boundary.maps) has no boundary particles."""
    return np.zeros((0, dim)), np.zeros((0, dim)), np.zeros(0)


def sample_boundaries(specs: list[dict], spacing: float, periodic, dim: int,
                      extra=(), extra_wall: str = "free_slip") -> BoundarySamples:
    """Sample every boundary entry of a scene at the fluid's particle spacing; ``extra``:
    further (points, normals, depths) samples with Akinci volumes (emitter walls), whose wall
    condition is ``extra_wall``."""
    parts = [sample_boundary(spec, spacing, periodic)
             if spec.get("representation") != "volume_map" else _no_samples(dim)
             for spec in specs] + list(extra)
    if not parts:
        empty = np.zeros((0, dim))
        none = np.zeros(0, dtype=bool)
        return BoundarySamples(empty, empty.copy(), np.zeros(0), none, none.copy(),
                               np.zeros(0, dtype=np.int32))
    flags = [spec["volume"] == "lattice" for spec in specs] + [False] * len(extra)
    lattice = [np.full(len(p[0]), flag) for p, flag in zip(parts, flags, strict=True)]
    no_slip = ([wall_flags(spec, p[1]) for spec, p in zip(specs, parts, strict=False)]
               + [np.full(len(p[0]), extra_wall == "no_slip") for p in extra])
    entry = [np.full(len(p[0]), i if i < len(specs) else -1, dtype=np.int32)
             for i, p in enumerate(parts)]
    return BoundarySamples(*(np.concatenate([p[k] for p in parts]) for k in range(3)),
                           np.concatenate(lattice), np.concatenate(no_slip).astype(bool),
                           np.concatenate(entry))


def build_boundary(samples: BoundarySamples, method: str, grid: Grid, kernel_kind: int,
                   particle_volume: float, dtype) -> WallParticles:
    """Boundary particles with volumes from ``method`` (all entries together, since entries
    that touch share their neighbourhoods). Entries with ``volume = "lattice"`` are thick walls
    that continue the fluid lattice, so their particles get the fluid particles' volume."""
    position = samples.position.astype(dtype)
    volume = BOUNDARY_METHODS[method](position, grid, kernel_kind, dtype)
    volume[samples.lattice] = particle_volume
    entry = (samples.entry.copy() if samples.entry is not None
             else np.full(len(position), -1, dtype=np.int32))
    return WallParticles(position, volume, samples.normal.astype(dtype),
                         samples.depth.astype(dtype), samples.no_slip.copy(), entry)


__all__ = ["BOUNDARY_METHODS", "SHAPES", "BoundarySamples", "WallParticles", "build_boundary",
           "compute_boundary_volumes", "sample_boundaries", "sample_boundary", "wall_flags"]
