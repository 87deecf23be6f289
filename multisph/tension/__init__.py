"""Surface tension (fluid against empty space) and interfacial tension (between fluids).

Selected by ``[surface_tension] method`` and ``[interfacial_tension] method`` in the scene; the
coefficients are per material (``surface_tension``) and per pair of materials
(``[[interfaces]] tension``), in N/m.
"""

from __future__ import annotations

from multisph.tension.akinci2013 import Akinci2013, Akinci2013Adhesion
from multisph.tension.base import TensionModel
from multisph.tension.morris2000 import Morris2000

SURFACE_TENSION_MODELS: dict[str, type[TensionModel]] = {"none": TensionModel,
                                                          Akinci2013.name: Akinci2013}
INTERFACIAL_TENSION_MODELS: dict[str, type[TensionModel]] = {"none": TensionModel,
                                                              Morris2000.name: Morris2000}
# the adhesion to walls that comes with each surface tension model
ADHESION_MODELS: dict[str, type[TensionModel]] = {"none": TensionModel,
                                                  Akinci2013.name: Akinci2013Adhesion}


def build_tension_models(settings: dict) -> list[TensionModel]:
    """The active tension models of a scene, in the order their accelerations add up:
    surface tension, adhesion, interfacial tension."""
    surface = settings["surface_tension"]["method"]
    models = [
        SURFACE_TENSION_MODELS[surface](settings),
        ADHESION_MODELS[surface](settings),
        INTERFACIAL_TENSION_MODELS[settings["interfacial_tension"]["method"]](settings),
    ]
    return [m for m in models if m.active]


__all__ = ["ADHESION_MODELS", "INTERFACIAL_TENSION_MODELS", "SURFACE_TENSION_MODELS",
           "Akinci2013", "Akinci2013Adhesion", "Morris2000", "TensionModel",
           "build_tension_models"]
