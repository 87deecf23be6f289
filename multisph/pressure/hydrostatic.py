"""The hydrostatic split: in closed and periodic domains, the pressure solve works on the
deviation p' = p - p_ref from a reference hydrostatic field p_ref = rho_ref g . (x - x_top).

Why. The symmetric SPH pressure force (tutorial eq. 34) of a pressure p is
-sum_j V_j (p_i + p_j) grad W_ij / rho_i = -(grad p)_i / rho_i - 2 p_i S_i / rho_i with
S_i = sum_j V_j grad W_ij, zero on a perfect lattice and not elsewhere: the zeroth-order term
2 p_i S_i, which keeps the particles evenly spaced, makes the particle arrangement an elastic
solid whose stiffness grows with the background pressure. Under gravity that background is the
hydrostatic pressure rho g (H - y), thousands of times the pressure differences of a flow driven
by a small density difference: measured, a lock exchange of 1 % density difference in a closed
tank 0.2 m deep (20 particles over H, DFSPH) stops with its front 0.09-0.13 H from the lock
(cubic spline or Wendland C2 kernel, with or without particle shifting), where a current runs
at half of sqrt(g' H); with the hydrostatic part split off it runs at 0.39-0.42 sqrt(g' H).

What. In a domain without a free surface the hydrostatic field of the reference density
rho_ref (the lightest material's) is exact, and its force is the analytic -grad p_ref / rho_i =
-(rho_ref / rho_i) g: the gravity of the non-pressure accelerations becomes the reduced gravity
g (1 - rho_ref / rho_i) (the first-order-corrected SPH gradient of a linear field, Bonet & Lok
1999, Comput. Methods Appl. Mech. Engrg. 180, is exact, so this is the consistent form of the
reference's SPH force), and the solve finds p' with the same equations; the reported pressure is
p' + p_ref. A free surface has p = 0 on a moving boundary that no fixed reference follows (and
its compression-only clamp would act on p' instead of p), so the split needs
``clamp_negative = false``; it is not used with adami2012 wall pressures (their extrapolation
adds the full hydrostatic term), with a mixture model (its pressure drift reads the pressure),
or when gravity has a component along a periodic axis.
"""

from __future__ import annotations

import numba as nb
import numpy as np


def split_applies(settings: dict) -> bool:
    """Whether ``[pressure] hydrostatic_split = "auto"`` splits in this scene (module
    docstring)."""
    p = settings["pressure"]
    gravity = np.asarray(settings["simulation"]["gravity"], dtype=np.float64)
    periodic = settings["simulation"]["periodic"]
    along_periodic = any(flag and abs(g) > 0.0 for flag, g in zip(periodic, gravity,
                                                                    strict=False))
    return (p.get("hydrostatic_split", "auto") == "auto" and p["solver"] in ("dfsph", "iisph")
            and not p["clamp_negative"] and settings["mixture"]["model"] == "none"
            and settings["boundary_handling"]["pressure"] == "akinci2012"
            and float(np.linalg.norm(gravity)) > 0.0 and not along_periodic)


def reference_density(settings: dict) -> float:
    """rho_ref: the lightest material's rest density."""
    return float(min(m["density"] for m in settings["materials"]))


@nb.njit(cache=True, parallel=True)
def reduced_gravity(gravity, reference, density, out):
    """out_i = g (1 - rho_ref / rho_i): gravity and the exact force of the reference
    hydrostatic field (module docstring)."""
    n, dim = out.shape
    for i in nb.prange(n):
        factor = 1.0 - reference / density[i]
        for k in range(dim):
            out[i, k] = factor * gravity[k]


@nb.njit(cache=True, parallel=True)
def add_reference_pressure(position, gravity, reference, top, pressure):
    """pressure_i += rho_ref g . x_i - top, the reference field (``top`` = rho_ref g . x at
    the initial fluid's highest point, where p_ref = 0)."""
    n, dim = position.shape
    for i in nb.prange(n):
        height = 0.0
        for k in range(dim):
            height += gravity[k] * position[i, k]
        pressure[i] += reference * height - top
