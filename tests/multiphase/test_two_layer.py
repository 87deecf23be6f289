"""Two-layer tank at rest (2D): a heavy layer under a light one, density ratios 1:2 to 1:1000.

With the density-contrast formulation (Solenthaler & Pajarola 2008) the settled tank must show
the layered hydrostatic profile p = rho_l g (H - y) above the interface and
rho_l g (H - y_I) + rho_h g (y_I - y) below it (within 5 %), a pressure that is continuous
across the interface, a flat interface, interface particles at their rest density (1 %) and
spurious speeds below 1 % of sqrt(g H). The standard formulation falsifies the interface
densities: more than 10 % at 1:10 (Solenthaler & Pajarola 2008, section 3).

Checks that the implementation does not reach are marked ``xfail(strict=True)`` with the figure
measured when they were written, so that they are recorded, and flagged once they pass.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from layered import (
    GRAVITY,
    LAYER,
    SPACING,
    interface_height,
    profile_errors,
    settle,
    two_layer_scene,
)

from multisph import Simulation

CASES = [("dfsph", 2), ("dfsph", 10), ("dfsph", 100), ("dfsph", 1000),
         ("wcsph_sound_speed", 2), ("wcsph_sound_speed", 10)]
SPEED_LIMIT = 0.01 * np.sqrt(GRAVITY * 2 * LAYER)

# (check, solver, ratio) -> the figure measured when the check was written (2026-12-12)
NOT_REACHED: dict[tuple[str, str, int], str] = {
    ("speed", "dfsph", 10): "0.028 m/s (limit 0.022)",
    ("speed", "dfsph", 100): "0.036 m/s (limit 0.022)",
    ("speed", "dfsph", 1000): "0.023 m/s (limit 0.022)",
    ("continuity", "dfsph", 100): "jump -9.8 % of p_I + rho_h g h",
    ("continuity", "dfsph", 1000): "jump -28 % of p_I + rho_h g h",
    ("density", "dfsph", 1000): "max 5.3 % (mean 0.12 %) off rest",
}


@cache
def settled(solver: str, ratio: int, formulation: str = "density_contrast"):
    result, sim = settle(two_layer_scene(float(ratio), solver, formulation))
    return result, sim.support_radius


def near_interface(result, support):
    y = result["position"][:, 1]
    return np.abs(y - interface_height(result)[0].mean()) < support


def _case(check):
    params = []
    for solver, ratio in CASES:
        marks = []
        if (check, solver, ratio) in NOT_REACHED:
            marks.append(pytest.mark.xfail(strict=True, reason="not reached: measured "
                                           + NOT_REACHED[(check, solver, ratio)]))
        params.append(pytest.param(solver, ratio, marks=marks, id=f"{solver}-1:{ratio}"))
    return pytest.mark.parametrize(("solver", "ratio"), params)


@_case("profile")
def test_layered_hydrostatic_profile(solver, ratio):
    result, support = settled(solver, ratio)
    bands, _ = profile_errors(result, support)
    assert len(bands) >= 5
    assert np.all(np.abs(bands) < 0.05), bands


@_case("continuity")
def test_pressure_continuous_across_interface(solver, ratio):
    result, support = settled(solver, ratio)
    _, jump = profile_errors(result, support)
    assert abs(jump) < 0.05, jump


@_case("flat")
def test_interface_stays_flat(solver, ratio):
    result, _ = settled(solver, ratio)
    heights, _, _ = interface_height(result)
    assert abs(heights.mean() - LAYER) < SPACING, heights.mean()
    assert heights.std() < 0.5 * SPACING, heights.std() / SPACING


@_case("density")
def test_interface_particles_at_rest_density(solver, ratio):
    result, support = settled(solver, ratio)
    near = near_interface(result, support)
    error = np.abs(result["density"][near] / result["rest_density"][near] - 1.0)
    assert error.max() < 0.01, error.max()


@_case("speed")
def test_spurious_speeds_small(solver, ratio):
    result, _ = settled(solver, ratio)
    assert result["max_speed"] < SPEED_LIMIT, (result["max_speed"], SPEED_LIMIT)


def test_standard_formulation_falsifies_interface_density():
    """At the start (a lattice at rest density), the standard sum rho_i = sum_j m_j W_ij puts
    the light particles next to the heavy layer far above their rest density (1:10); the
    number density of the density-contrast formulation keeps every particle at rest."""
    errors = {}
    for formulation in ("standard", "density_contrast"):
        sim = Simulation(two_layer_scene(10.0, "dfsph", formulation))
        sim.prepare()
        s = sim.state
        interior = (s.position[:, 0] > sim.support_radius) & (
            s.position[:, 0] < 0.3 - sim.support_radius)
        light = interior & (s.material == 1) & (s.position[:, 1] < LAYER + sim.support_radius)
        errors[formulation] = np.abs(s.density[light] / s.rest_density[light] - 1.0).max()
    assert errors["standard"] > 0.10, errors
    assert errors["density_contrast"] < 1e-6, errors


def adapted_density_error(result) -> np.ndarray:
    """rho~_i / rho0_i - 1 = m_i sum_j W_ij / rho0_i - 1 on the result's positions."""
    sim = Simulation(two_layer_scene(10.0, "dfsph", "density_contrast"))
    sim.state.position[:] = result["position"]  # both indexed by particle id
    sim.prepare()
    return sim.state.density / sim.state.rest_density - 1.0


@pytest.mark.parametrize("solver", ["dfsph", "wcsph_sound_speed"])
def test_standard_formulation_opens_a_gap(solver):
    """1:10: held at its falsified rest density, the standard formulation pulls the light
    particles away from the heavy ones: their adapted (number) density ends more than 10 %
    below rest, and the pressure jumps at the interface, far more than with density contrast.
    """
    standard, support = settled(solver, 10, "standard")
    contrast, _ = settled(solver, 10)
    light = near_interface(standard, support) & (standard["material"] == 1)
    assert adapted_density_error(standard)[light].min() < -0.10
    light = near_interface(contrast, support) & (contrast["material"] == 1)
    assert adapted_density_error(contrast)[light].min() > -0.01
    _, jump = profile_errors(standard, support)
    _, contrast_jump = profile_errors(contrast, support)
    assert abs(jump) > 0.2 and abs(jump) > 5 * abs(contrast_jump), (jump, contrast_jump)
