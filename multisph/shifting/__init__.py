"""Particle-shifting plug-ins, selected by ``[shifting] method`` in the scene."""

from __future__ import annotations

from multisph.shifting.base import NoShifting, ShiftingModel
from multisph.shifting.lind2012 import Lind2012

SHIFTING_MODELS: dict[str, type[ShiftingModel]] = {cls.name: cls for cls in (NoShifting, Lind2012)}

__all__ = ["SHIFTING_MODELS", "ShiftingModel", "NoShifting", "Lind2012"]
