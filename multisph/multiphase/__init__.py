"""Multiphase formulations, selected by ``[multiphase] formulation`` in the scene.

A formulation decides how the SPH sums weigh neighbours of other phases. Every solver and force
works on the :class:`~multisph.multiphase.base.SolverFields` it provides, so one code path serves
every formulation: ``standard`` (mass-weighted sums) and ``density_contrast`` (Solenthaler &
Pajarola 2008, number-density sums).
"""

from __future__ import annotations

from multisph.multiphase.base import Formulation, SolverFields
from multisph.multiphase.density_contrast import DensityContrast
from multisph.multiphase.standard import Standard

FORMULATIONS: dict[str, type[Formulation]] = {cls.name: cls for cls in (Standard, DensityContrast)}

__all__ = ["FORMULATIONS", "Formulation", "SolverFields", "Standard", "DensityContrast"]
