"""The pressure of a pair of particles of different phases, ``[multiphase] interface_pressure``.

``solenthaler2008``: p_i + p_j (Solenthaler & Pajarola 2008, eq. 6), symmetric in i and j;
``hu_adams2006``: 2 (rho0_j p_i + rho0_i p_j) / (rho0_i + rho0_j) (Hu & Adams 2006, eq. 9),
continuous across interfaces. The formulation reads the choice (``density_weighted``) and the
pressure passes of :mod:`multisph.pressure.passes` apply it.
"""

from __future__ import annotations

from typing import Any


class PairPressure:
    """p_i + p_j (Solenthaler & Pajarola 2008)."""

    name = "solenthaler2008"


class HuAdams2006(PairPressure):
    """The density-weighted pair pressure of Hu & Adams 2006."""

    name = "hu_adams2006"

    @classmethod
    def check(cls, scene: dict) -> list[tuple[str, str, Any, str]]:
        from multisph.multiphase import FORMULATIONS
        from multisph.pressure import PRESSURE_SOLVERS

        if not FORMULATIONS[scene["multiphase"]["formulation"]].weighted_pairs:
            names = " or ".join(repr(name) for name, formulation in FORMULATIONS.items()
                                if formulation.weighted_pairs)
            return [("multiphase", "interface_pressure", cls.name,
                     f"applies to formulation = {names} only")]
        solver = PRESSURE_SOLVERS[scene["pressure"]["solver"]]
        if not solver.weighted_pairs_unclamped and not scene["pressure"]["clamp_negative"]:
            return [("multiphase", "interface_pressure", cls.name,
                     "needs [pressure] clamp_negative = true: the conjugate-gradient solve of "
                     "clamp_negative = false needs the symmetric pair pressure "
                     f"{PairPressure.name!r}")]
        return []
