"""Pressure solvers, selected by ``[pressure] solver`` in the scene.

Every solver runs the step of :meth:`multisph.pressure.base.PressureSolver.step` and fills in
its hooks (``solve_divergence``, ``explicit_pressure``, ``solve_pressure``). To add one
(PCISPH), subclass :class:`~multisph.pressure.base.PressureSolver`, implement the hooks it
needs and register it here; a non-pressure model is an effect instead (:mod:`multisph.effects`).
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
