"""The particle state: one structure of arrays for every fluid particle, in 2D or 3D.

Every particle carries its own mass, rest density, kinematic viscosity and material id, so that
several fluid phases live in the same arrays (the multiphase models build on this). The solver
arrays (DFSPH stiffness of the last step, used as warm start) are part of the state because a
resumed run must continue exactly where it stopped.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

VECTOR_FIELDS = ("position", "velocity", "acceleration")
SCALAR_FIELDS = (
    "mass",
    "rest_density",
    "kinematic_viscosity",
    "density",
    "pressure",
    "dfsph_factor",
    "density_stiffness",
    "divergence_stiffness",
)
INTEGER_FIELDS = ("material", "particle_id")


@dataclass
class ParticleState:
    """Fluid particles as arrays; row i of every array is particle i."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    mass: np.ndarray
    rest_density: np.ndarray
    kinematic_viscosity: np.ndarray
    density: np.ndarray
    pressure: np.ndarray
    dfsph_factor: np.ndarray
    density_stiffness: np.ndarray
    divergence_stiffness: np.ndarray
    material: np.ndarray
    particle_id: np.ndarray

    @classmethod
    def create(
        cls,
        position: np.ndarray,
        velocity: np.ndarray,
        mass: np.ndarray,
        rest_density: np.ndarray,
        kinematic_viscosity: np.ndarray,
        material: np.ndarray,
        dtype: type = np.float64,
    ) -> ParticleState:
        n, dim = np.shape(position)
        # copies: the state owns writable arrays (broadcast views would be read-only)
        vec = lambda a: np.array(np.reshape(a, (n, dim)), dtype=dtype)  # noqa: E731
        sca = lambda a: np.array(np.broadcast_to(a, (n,)), dtype=dtype)  # noqa: E731
        return cls(
            position=vec(position),
            velocity=vec(velocity),
            acceleration=np.zeros((n, dim), dtype=dtype),
            mass=sca(mass),
            rest_density=sca(rest_density),
            kinematic_viscosity=sca(kinematic_viscosity),
            density=sca(rest_density).copy(),
            pressure=np.zeros(n, dtype=dtype),
            dfsph_factor=np.zeros(n, dtype=dtype),
            density_stiffness=np.zeros(n, dtype=dtype),
            divergence_stiffness=np.zeros(n, dtype=dtype),
            material=np.array(np.broadcast_to(material, (n,)), dtype=np.int32),
            particle_id=np.arange(n, dtype=np.int64),
        )

    @property
    def count(self) -> int:
        return int(self.position.shape[0])

    @property
    def dim(self) -> int:
        return int(self.position.shape[1])

    @property
    def dtype(self) -> np.dtype:
        return self.position.dtype

    def arrays(self) -> dict[str, np.ndarray]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> ParticleState:
        return cls(**{f.name: np.ascontiguousarray(arrays[f.name]) for f in fields(cls)})

    def take(self, index: np.ndarray) -> None:
        """Keep the particles ``index`` (a permutation or a subset), in that order."""
        for f in fields(self):
            setattr(self, f.name, np.ascontiguousarray(getattr(self, f.name)[index]))

    def append(self, other: ParticleState) -> None:
        """Add the particles of ``other`` after these (emitters)."""
        for f in fields(self):
            setattr(self, f.name, np.concatenate([getattr(self, f.name), getattr(other, f.name)]))

    def nbytes(self) -> int:
        return sum(a.nbytes for a in self.arrays().values())


@dataclass
class BoundaryParticles:
    """Static boundary particles (Akinci et al. 2012): positions and volumes V_b.

    ``normal`` (into the fluid) and ``depth`` (distance behind the wall plane) locate the wall
    surface for no-slip conditions (Morris et al. 1997).
    """

    position: np.ndarray
    volume: np.ndarray
    normal: np.ndarray
    depth: np.ndarray

    @property
    def count(self) -> int:
        return int(self.position.shape[0])
