"""Why Solenthaler & Pajarola's pair force cannot hold the layered hydrostatic pressure.

A heavy layer under a light one, on the square lattice the tanks use (spacing d, support
h = 2 d). There the pressure gradient of a row involves only the rows right above and below it:
rows two apart sit at the support's edge, where the kernel gradient vanishes. Put the exact
layered profile p = rho_l g (H - y) above the interface y_I, rho_l g (H - y_I) + rho_h g (y_I - y)
below, on the lattice and evaluate the pressure acceleration of the first light row L1. Its
pair sum sees the first heavy row H1 below and the second light row L2 above:

    a_L1 = (p_H1 - p_L2) / (2 kappa d rho_l),   kappa = 1 / (2 d V sum_x |dW/dy|)  (~0.988),

and the profile has p_H1 - p_L2 = 1.5 d rho_l g + 0.5 d rho_h g, so the row is pushed up at
g (1.5 + 0.5 R) / (2 kappa) with R = rho_h / rho_l: 254 g at 1:1000 instead of g. In
equilibrium the first heavy row must therefore sit on the light slope, p_H1 = p_L2 + 2 kappa d
rho_l g, 0.5 d (rho_h - rho_l) g below the profile: the interface pressure jump the two-layer
tanks measure (tests/multiphase/test_two_layer.py, -10 % to -29 % of the test's normaliser;
-14 % to -25 % predicted here), whatever the solver and at every resolution.

Hu & Adams' (2006) pair pressure 2 (rho_j p_i + rho_i p_j) / (rho_i + rho_j) lets L1 feel
mostly its own pressure from H1: its pair with H1 carries 2 (p_L1 - p_H1) / (1 + R) =
-d rho_l g of pressure difference, exactly what one phase would, and the same profile pushes it
at g / kappa, as it does a single-phase row (the lattice's own discretisation error, 1.2 %).
"""

from __future__ import annotations

import numpy as np
import pytest

from multisph import Scene, Simulation
from multisph.kernels import kernel
from multisph.pressure.passes import add_pressure_acceleration, add_pressure_acceleration_weighted

D = 0.02
G = 9.81
HEAVY = 1000.0
INTERFACE = 0.2
SURFACE = 0.4


def layered_box(ratio: float, interface_pressure: str) -> Simulation:
    """Periodic 2D box on a lattice: heavy below y = 0.2, light above (no walls)."""
    sim = Simulation(Scene.from_dict({
        "simulation": {"dimension": 2, "particle_radius": D / 2, "gravity": [0.0, 0.0],
                       "periodic": [True, True], "domain_min": [0.0, 0.0],
                       "domain_max": [0.4, 0.4], "precision": "float64"},
        "pressure": {"solver": "dfsph"},
        "multiphase": {"formulation": "density_contrast",
                       "interface_pressure": interface_pressure},
        "materials": [{"name": "heavy", "density": HEAVY},
                      {"name": "light", "density": HEAVY / ratio}],
        "fluid_blocks": [
            {"material": "heavy", "min": [0.0, 0.0], "max": [0.4, INTERFACE]},
            {"material": "light", "min": [0.0, INTERFACE], "max": [0.4, SURFACE]},
        ],
    }))
    sim.prepare()
    return sim


def kappa(volume: float) -> float:
    """1 / (2 d V sum over the adjacent row's three neighbours of |dW/dy|)."""
    x = np.array([-D, 0.0, D])
    _, factor = kernel(np.hypot(x, D), 2 * D, "cubic_spline", 2)  # dW/dr / r
    return 1.0 / (2 * D * volume * np.sum(-factor * D))


def first_light_row_acceleration(ratio: float, interface_pressure: str):
    sim = layered_box(ratio, interface_pressure)
    s, f = sim.state, sim.fields
    y = s.position[:, 1]
    rho_l = HEAVY / ratio
    p = np.where(y >= INTERFACE, rho_l * G * (SURFACE - y),
                 rho_l * G * (SURFACE - INTERFACE) + HEAVY * G * (INTERFACE - y))
    k = p / f.density**2  # k = p / r^2 (multisph.multiphase.density_contrast)
    out = np.zeros_like(s.velocity)
    passes = (add_pressure_acceleration_weighted if interface_pressure == "hu_adams2006"
              else add_pressure_acceleration)
    passes(k, f.weight, f.rest, f.scale, *sim.pair_arrays(), 1.0, out)
    row = np.abs(y - (INTERFACE + D / 2)) < 1e-9
    assert row.sum() == 20
    return out[row, 1], kappa(sim.particle_volume)


@pytest.mark.parametrize("ratio", [1.0, 10.0, 1000.0])
def test_layered_profile_pushes_the_first_light_row_by_half_the_density_ratio(ratio):
    a, k = first_light_row_acceleration(ratio, "solenthaler2008")
    assert k == pytest.approx(0.988, abs=0.001)
    expected = G * (1.5 + 0.5 * ratio) / (2 * k)
    assert np.allclose(a, expected, rtol=1e-9), (a[0] / G, expected / G)


@pytest.mark.parametrize("ratio", [10.0, 1000.0])
def test_hu_adams_pair_pressure_holds_the_layered_profile(ratio):
    a, k = first_light_row_acceleration(ratio, "hu_adams2006")
    assert np.allclose(a, G / k, rtol=1e-9), a[0] / G
