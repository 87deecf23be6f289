"""Pressure solvers, selected by ``[pressure] solver`` in the scene.

Each solver owns the order of operations of one time step, as in SPlisHSPlasH's ``TimeStep``
classes. To add one (PCISPH), copy ``wcsph.py`` or ``iisph.py``, implement ``step`` and register
it here.
"""

from __future__ import annotations

from multisph.pressure.base import PressureSolver
from multisph.pressure.dfsph import DFSPH
from multisph.pressure.iisph import IISPH
from multisph.pressure.wcsph import WCSPH

PRESSURE_SOLVERS: dict[str, type[PressureSolver]] = {
    cls.name: cls for cls in (DFSPH, IISPH, WCSPH)
}

__all__ = ["PRESSURE_SOLVERS", "PressureSolver", "DFSPH", "IISPH", "WCSPH"]
