"""The particle state: one structure of arrays for every fluid particle, in 2D or 3D.

Every particle carries its own mass, rest density, kinematic viscosity and material id, so that
several fluid phases live in the same arrays (the multiphase models build on this). The solver
arrays (DFSPH stiffness of the last step, used as warm start) are part of the state because a
resumed run must continue exactly where it stopped. Plug-ins add arrays of their own
(:mod:`multisph.fields`), carried in :attr:`ParticleState.extra`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from multisph.fields import ParticleField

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
    """Fluid particles as arrays; row i of every array is particle i.

    ``extra`` holds the arrays of the plug-ins' :class:`~multisph.fields.ParticleField`
    declarations (``field_specs``), also readable as attributes (``state.temperature``); write
    them in place (``state.temperature[:] = ...``), since sorting replaces the arrays.
    """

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
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    field_specs: tuple[ParticleField, ...] = ()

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
        fields: Sequence[ParticleField] = (),
        settings: dict | None = None,
    ) -> ParticleState:
        """New particles; the ``fields`` (declared by plug-ins) get their initial values for
        the scene ``settings``."""
        n, dim = np.shape(position)
        # copies: the state owns writable arrays (broadcast views would be read-only)
        vec = lambda a: np.array(np.reshape(a, (n, dim)), dtype=dtype)  # noqa: E731
        sca = lambda a: np.array(np.broadcast_to(a, (n,)), dtype=dtype)  # noqa: E731
        state = cls(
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
            field_specs=tuple(fields),
        )
        state.initialise(np.arange(n), settings)
        return state

    @classmethod
    def own_fields(cls) -> tuple[str, ...]:
        """The names of the arrays every state has (not the plug-ins')."""
        return tuple(f.name for f in fields(cls) if f.name not in ("extra", "field_specs"))

    def __getattr__(self, name: str) -> np.ndarray:
        # only called for names that are not attributes: the plug-ins' fields
        extra = self.__dict__.get("extra")
        if extra is not None and name in extra:
            return extra[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def initialise(self, index: np.ndarray, settings: dict | None) -> None:
        """Give the particles ``index`` the initial values of the plug-ins' fields (new and
        reused particles)."""
        for spec in self.field_specs:
            values = spec.values(settings, self.position[index], self.material[index],
                                 self.dtype)
            if spec.name not in self.extra:
                self.extra[spec.name] = values
            else:
                self.extra[spec.name][index] = values

    def apply_source(self, index: np.ndarray, table: dict, settings: dict | None) -> None:
        """Give the particles ``index`` the field values that ``table`` (a ``[[fluid_blocks]]``
        or ``[[emitters]]`` entry) sets through the fields' source keys."""
        for spec in self.field_specs:
            spec.apply_source(self.extra[spec.name], index, settings, table)

    def frame_fields(self) -> dict[str, np.ndarray]:
        """The plug-ins' fields that frames hold."""
        return {spec.name: self.extra[spec.name] for spec in self.field_specs if spec.frame}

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
        """What a checkpoint holds: the state's own arrays and the checkpointed fields."""
        out = {name: getattr(self, name) for name in self.own_fields()}
        out.update((spec.name, self.extra[spec.name]) for spec in self.field_specs
                   if spec.checkpoint)
        return out

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], fields: Sequence[ParticleField] = (),
                    settings: dict | None = None) -> ParticleState:
        """The state :meth:`arrays` gave; fields not checkpointed start from their initial
        values."""
        state = cls(**{name: np.ascontiguousarray(arrays[name]) for name in cls.own_fields()},
                    field_specs=tuple(fields))
        for spec in state.field_specs:
            if not spec.checkpoint:
                state.extra[spec.name] = spec.values(settings, state.position, state.material,
                                                     state.dtype)
            elif spec.name in arrays:
                state.extra[spec.name] = np.ascontiguousarray(arrays[spec.name])
            else:
                raise ValueError(f"the checkpoint has no particle field {spec.name!r}, which "
                                 "the scene's methods declare")
        return state

    def take(self, index: np.ndarray) -> None:
        """Keep the particles ``index`` (a permutation or a subset), in that order.

        The index is converted to the platform's index type once, not by every array's
        indexing (3.3 to 0.95 ms for a benchmark dam break's 13 fields at 60 k particles).
        """
        index = np.asarray(index)
        if index.dtype == bool:
            index = np.flatnonzero(index)
        index = index.astype(np.intp, copy=False)
        for name in self.own_fields():
            setattr(self, name, np.take(getattr(self, name), index, axis=0))
        for name, values in self.extra.items():
            self.extra[name] = np.take(values, index, axis=0)

    def append(self, other: ParticleState) -> None:
        """Add the particles of ``other`` after these (emitters)."""
        for name in self.own_fields():
            setattr(self, name, np.concatenate([getattr(self, name), getattr(other, name)]))
        for name, values in self.extra.items():
            self.extra[name] = np.concatenate([values, other.extra[name]])

    def nbytes(self) -> int:
        own = sum(getattr(self, name).nbytes for name in self.own_fields())
        return own + sum(a.nbytes for a in self.extra.values())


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
