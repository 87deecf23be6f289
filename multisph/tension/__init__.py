"""Surface tension (fluid against empty space) and interfacial tension (between fluids).

Selected by ``[surface_tension] method`` and ``[interfacial_tension] method`` in the scene; the
coefficients are per material (``surface_tension``) and per pair of materials
(``[[interfaces]] tension``), in N/m.
"""

from __future__ import annotations

from multisph.tension.base import TensionModel

SURFACE_TENSION_MODELS: dict[str, type[TensionModel]] = {"none": TensionModel}
INTERFACIAL_TENSION_MODELS: dict[str, type[TensionModel]] = {"none": TensionModel}


def build_tension_models(settings: dict) -> list[TensionModel]:
    """The active tension models of a scene."""
    models = [
        SURFACE_TENSION_MODELS[settings["surface_tension"]["method"]](settings),
        INTERFACIAL_TENSION_MODELS[settings["interfacial_tension"]["method"]](settings),
    ]
    return [m for m in models if m.active]


__all__ = ["INTERFACIAL_TENSION_MODELS", "SURFACE_TENSION_MODELS", "TensionModel",
           "build_tension_models"]
