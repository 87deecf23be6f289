"""Per-particle fields that plug-ins declare (a temperature, a volume fraction...).

A plug-in class lists its fields in ``particle_fields``::

    class HeatTransfer:
        particle_fields = (ParticleField("temperature", default=293.15),)

and the :class:`~multisph.state.ParticleState` of a scene that selects it carries one array per
field: allocated with the particles, reordered and filtered with them (cell sort, particles
that leave the domain), given their initial values for emitted and reused particles, written to
checkpoints (``checkpoint``) and VTK frames (``frame``). Plug-in code reads and writes the array
as ``sim.state.temperature`` (or ``sim.state.extra["temperature"]``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

Initial = Callable[[dict, np.ndarray, np.ndarray], np.ndarray]
"""``initial(scene_settings, position, material) -> values``: the values of new particles
(blocks, emitted rows, reused particles), broadcastable to the field's shape."""


@dataclass(frozen=True)
class ParticleField:
    """One per-particle array.

    ``dtype``: ``"float"`` for the scene's precision, else a NumPy type (``"int32"``, ``"bool"``);
    ``components``: 1 for an array of shape (n,), k for (n, k); ``default``: the value of new
    particles unless ``initial`` computes them; ``frame`` and ``checkpoint``: whether frames and
    checkpoints hold it (a field left out of checkpoints starts from its initial values on
    resume, so only a quantity recomputed before it is read may be left out).
    """

    name: str
    dtype: str = "float"
    components: int = 1
    default: float | Sequence[float] = 0.0
    initial: Initial | None = None
    frame: bool = True
    checkpoint: bool = True

    def numpy_dtype(self, float_dtype) -> np.dtype:
        return np.dtype(float_dtype if self.dtype == "float" else self.dtype)

    def shape(self, count: int) -> tuple[int, ...]:
        return (count,) if self.components == 1 else (count, self.components)

    def values(self, settings: dict | None, position: np.ndarray, material: np.ndarray,
               float_dtype) -> np.ndarray:
        """The field's array for new particles at ``position`` of ``material``."""
        shape = self.shape(len(position))
        values = self.default if self.initial is None else self.initial(settings, position,
                                                                        material)
        return np.array(np.broadcast_to(values, shape), dtype=self.numpy_dtype(float_dtype))


def declared_fields(plugins: Sequence[type], reserved: Sequence[str] = ()) -> tuple[
        ParticleField, ...]:
    """The fields the ``plugins`` declare, in order; a name twice or a ``reserved`` name (the
    state's own arrays) is refused."""
    out: dict[str, ParticleField] = {}
    for cls in plugins:
        for spec in getattr(cls, "particle_fields", ()):
            if out.get(spec.name) == spec:  # one plug-in selected by two sections
                continue
            if spec.name in reserved or spec.name in out:
                raise ValueError(f"particle field {spec.name!r} of {cls.__name__} is declared "
                                 "twice (or is one of the particle state's own arrays)")
            out[spec.name] = spec
    return tuple(out.values())
