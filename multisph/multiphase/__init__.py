"""Multiphase formulations, selected by ``[multiphase] formulation`` in the scene.

A formulation decides how the SPH sums weigh neighbours of other phases. Every solver and force
works on the :class:`~multisph.multiphase.base.SolverFields` it provides, so one code path serves
every formulation: ``standard`` (mass-weighted sums) and ``density_contrast`` (Solenthaler &
Pajarola 2008, number-density sums).
"""

from __future__ import annotations

from multisph.multiphase.base import Formulation, SolverFields
from multisph.multiphase.density_contrast import DensityContrast
from multisph.multiphase.pair_pressure import HuAdams2006, PairPressure
from multisph.multiphase.standard import Standard

FORMULATIONS: dict[str, type[Formulation]] = {cls.name: cls for cls in (DensityContrast, Standard)}
PAIR_PRESSURES: dict[str, type[PairPressure]] = {
    cls.name: cls for cls in (PairPressure, HuAdams2006)
}

__all__ = ["FORMULATIONS", "PAIR_PRESSURES", "DensityContrast", "Formulation", "HuAdams2006",
           "PairPressure", "SolverFields", "Standard"]
