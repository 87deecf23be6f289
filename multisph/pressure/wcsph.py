"""Weakly compressible SPH (Becker & Teschner 2007, "Weakly compressible SPH for free surface
flows", SCA 2007)."""

from __future__ import annotations

import math
import sys
from typing import TYPE_CHECKING, Any

import numba as nb
import numpy as np

from multisph.pressure.base import PressureSolver
from multisph.pressure.passes import pressure_passes

if TYPE_CHECKING:
    from multisph.simulation import Simulation


@nb.njit(cache=True, parallel=True)
def tait_pressure(density, rest, tait_stiffness, exponent, clamp_negative, background,
                  pressure, p_over_rho2):
    """Tait equation p = B_i ((rho / rho0)^gamma - 1) (Becker & Teschner 2007, eq. 6), and
    k = (p + background) / rho^2 (``p_over_rho2``) for the pressure passes.

    ``density`` and ``rest`` are the formulation's (:mod:`multisph.multiphase`), so the ratio
    is rho~ / rho0 in the density-contrast formulation; B_i (``tait_stiffness``) is per
    particle.

    ``background`` is added to the pressure used in the momentum equation: a constant pressure
    does not accelerate a smooth fluid, but keeps particles ordered where the flow has
    negative pressure (the linear state equation p = c^2 rho of Morris et al. 1997 carries the
    background c^2 rho0 the same way). ``pressure`` reports the Tait part.
    """
    for i in nb.prange(density.shape[0]):
        p = tait_stiffness[i] * ((density[i] / rest[i]) ** exponent - 1.0)
        if clamp_negative and p < 0.0:
            p = 0.0
        pressure[i] = p
        p_over_rho2[i] = (p + background) / (density[i] * density[i])


class WCSPH(PressureSolver):
    """State-equation pressure with exponent gamma and either one stiffness B (Pa) for every
    phase or one speed of sound c (m/s), B_i = rho0_i c^2 / gamma.

    One B gives the light phases of a multiphase scene a higher sound speed (c^2 = B gamma /
    rho0), hence a smaller time step; one c gives every phase the same relative compression
    per pressure, like the state equation p = c^2 (rho - rho0) of Solenthaler & Pajarola 2008.
    """

    name = "wcsph"
    scene_keys = {
        # default 50000 Pa unless sound_speed is set
        "stiffness": ("float", None, "positive", (
            "One Tait B in Pa for every phase. Unset (and no `sound_speed`): 50000. Give "
            "`stiffness` or `sound_speed`, not both.")),
        "sound_speed": ("float", None, "positive", (
            "One speed of sound c in m/s for every phase: B_i = rho0_i c^2 / gamma. Under "
            "density contrast the step keeps dt <= 0.4 d / c with c = sqrt(gamma max B / "
            "min rho0).")),
        # Tait's gamma: 7 for water (Becker & Teschner 2007), 1 for a linear law; beyond 20
        # (rho / rho0)^gamma overflows at the compressions a start can have
        "exponent": ("float", 7.0, (1.0, 20.0),
                     "The Tait exponent gamma of p = B ((rho / rho0)^gamma - 1)."),
        "background_pressure": ("float", 0.0, "non-negative", (
            "A constant pressure in Pa added in the momentum equation (it keeps particles "
            "ordered under negative pressure); the output `pressure` is the Tait part.")),
    }

    @classmethod
    def check(cls, scene: dict) -> list[tuple[str, str, Any, str]]:
        p = scene["pressure"]
        if p["stiffness"] is not None and p["sound_speed"] is not None:
            return [("pressure", "sound_speed", p["sound_speed"],
                     "give either stiffness (one Tait B for all phases) or sound_speed, not both")]
        return []

    @classmethod
    def check_complete(cls, scene: dict) -> list[tuple[str, str, Any, str]]:
        p = scene["pressure"]
        densities = [m["density"] for m in scene["materials"]
                     if isinstance(m.get("density"), int | float) and m["density"] > 0.0]
        if not densities:
            return []  # the materials' own checks name the density
        gamma = p["exponent"]
        advice = ("a WCSPH speed of sound is about 10 times the largest flow speed "
                  "(10-100 m/s for water scenes; B = rho0 c^2 / gamma)")
        if p["sound_speed"] is not None:
            c = float(p["sound_speed"])
            key, value = "sound_speed", p["sound_speed"]
            squares = (c * c, min(densities) * c * c / gamma)
        else:
            b = float(p["stiffness"] if p["stiffness"] is not None else 50000.0)
            key, value = "stiffness", p["stiffness"]
            squares = (gamma * b / max(densities), gamma * b / min(densities))
        # c^2 and B must be normal, finite numbers: 0.4 d / c divides by them
        if not all(math.isfinite(x) and x >= sys.float_info.min for x in squares):
            return [("[pressure]", key, value,
                     f"gives a squared speed of sound of {min(squares):.3g} to "
                     f"{max(squares):.3g} (m/s)^2, which is not a finite positive number in "
                     f"double precision; {advice}")]
        return []

    def __init__(self, settings: dict) -> None:
        super().__init__(settings)
        self.tait_stiffness = float(settings.get("stiffness") or 50000.0)
        speed = settings.get("sound_speed")
        self.speed_of_sound = None if speed is None else float(speed)
        self.exponent = float(settings.get("exponent", 7.0))
        self.background_pressure = float(settings.get("background_pressure", 0.0))

    def particle_tait_stiffness(self, sim: Simulation) -> np.ndarray:
        """B_i of every particle: the scene's B, or rho0_i c^2 / gamma."""
        s = sim.state
        b = sim.scratch("wcsph_tait_b", s.density)
        if self.speed_of_sound is None:
            b[:] = self.tait_stiffness
        else:
            np.multiply(s.rest_density, self.speed_of_sound**2 / self.exponent, out=b)
        return b

    def prepare(self, sim) -> None:
        f = sim.compute_density()
        s = sim.state
        self._p_over_rho2 = sim.scratch("wcsph_p_over_rho2", s.density)
        tait_pressure(f.density, f.rest, self.particle_tait_stiffness(sim), self.exponent,
                      self.clamp_negative, self.background_pressure, s.pressure,
                      self._p_over_rho2)

    applies_velocity = False  # its pressure is an acceleration (explicit_pressure)

    def boundary_stiffness(self, sim: Simulation):
        """The Tait k = p / rho^2 that :meth:`explicit_pressure` applied."""
        return self._p_over_rho2.astype(np.float64)

    def sound_speed(self, sim) -> float:
        """The speed of sound that bounds the time step.

        Tait: c_i = sqrt(gamma B_i / rho0_i) per phase, so max over the phases. With the
        density-contrast formulation the phases are also coupled through the number density:
        moving a light particle i changes a heavy neighbour j's rho~_j = m_j delta_j, hence its
        pressure by gamma B_j d delta_j / delta_j, and that pressure accelerates i with
        1 / rho0_i (Solenthaler & Pajarola 2008, eq. 6 divided by m_i). The light particle
        then oscillates with c^2 = gamma B_j / rho0_i, and the bound is
        c = sqrt(gamma max B / min rho0): with one speed of sound c0 for all phases that is
        c0 sqrt(rho0_max / rho0_min), 31.6 c0 at 1:1000 (a step of 0.4 d / c0 blew up there
        within 0.03 s). The standard formulation's heavy neighbours enter the light particle's
        density by their mass, so each phase keeps its own sound speed, and so does Hu & Adams'
        pair pressure (``interface_pressure = "hu_adams2006"``), up to sqrt(beta) < sqrt(2).
        """
        rest = sim.state.rest_density
        lightest = sim.global_min(float(np.min(rest)) if sim.state.count else np.inf)
        heaviest = sim.global_max(float(np.max(rest)) if sim.state.count else -np.inf)
        if not np.isfinite(lightest):
            lightest = heaviest = 1.0
        if self.speed_of_sound is None:  # one B: gamma B / rho0 is largest in the lightest
            own = coupled = self.tait_stiffness * self.exponent / lightest
        else:  # one c: B_i = rho0_i c^2 / gamma
            own = self.speed_of_sound**2
            coupled = own * heaviest / lightest
        if sim.formulation.name != "density_contrast":
            c2 = own
        elif sim.formulation.density_weighted:
            # Hu & Adams: a light particle's own pressure weighs beta = 2 rho0_h /
            # (rho0_h + rho0_l) < 2 in its pairs, its heavy neighbours' 2 rho0_l / (...)
            c2 = own * 2.0 * heaviest / (heaviest + lightest)
        else:
            c2 = coupled
        return float(np.sqrt(c2))

    def time_step_limit(self, sim) -> float:
        """Acoustic CFL condition dt <= 0.4 d / c (Monaghan 1992), d the particle diameter."""
        return sim.cfl_factor * 0.4 * sim.particle_diameter / self.sound_speed(sim)

    def explicit_pressure(self, sim: Simulation) -> None:
        """The Tait pressure of :meth:`prepare` as an acceleration (and the wall pressures)."""
        f = sim.fields
        pressure_passes(f).accelerate(self._p_over_rho2, f.weight, f.rest, f.scale,
                                      *sim.pair_arrays(), 1.0, sim.state.acceleration)
        sim.wall_pressure.start(sim, self._p_over_rho2, 1.0, sim.state.acceleration,
                                hydrostatic=True)
