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

from functools import lru_cache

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

from multisph import Scene, Simulation

CASES = [("dfsph", 2), ("dfsph", 10), ("dfsph", 100), ("dfsph", 1000),
         ("wcsph_sound_speed", 2), ("wcsph_sound_speed", 10)]
SPEED_LIMIT = 0.01 * np.sqrt(GRAVITY * 2 * LAYER)

# (check, solver, ratio) -> the figure measured when the check was written (2026-12-12)
NOT_REACHED: dict[tuple[str, str, int], str] = {}


@lru_cache(maxsize=None)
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
    """WCSPH, 1:10: the standard sum rho_i = sum_j m_j W_ij puts the light particles next to the
    heavy layer more than 10 % above their rest density; density contrast keeps them at 1 %."""
    standard, support = settled("wcsph_sound_speed", 10, "standard")
    near = near_interface(standard, support)
    error = np.abs(standard["density"][near] / standard["rest_density"][near] - 1.0)
    assert error.max() > 0.10, error.max()
    contrast, _ = settled("wcsph_sound_speed", 10)
    near = near_interface(contrast, support)
    assert np.abs(contrast["density"][near] / contrast["rest_density"][near] - 1.0).max() < 0.01


def test_standard_formulation_dfsph_leaves_a_gap():
    """DFSPH, 1:10: the solver holds the falsified standard density at rest, which it can only
    do by pulling the light particles away from the heavy ones; their adapted (number)
    density m_i sum_j W_ij then lies more than 10 % below rest, and the pressure jumps."""
    standard, support = settled("dfsph", 10, "standard")
    scene = two_layer_scene(10.0, "dfsph", "density_contrast")
    sim = Simulation(Scene(scene.settings))
    sim.state.position[:] = standard["position"]  # both indexed by particle id
    sim.prepare()
    s = sim.state
    near = near_interface(standard, support)
    light = near & (standard["material"] == 1)
    adapted = s.density / s.rest_density - 1.0
    assert adapted[light].min() < -0.10, adapted[light].min()
    _, jump = profile_errors(standard, support)
    _, contrast_jump = profile_errors(settled("dfsph", 10)[0], support)
    assert abs(jump) > 5 * abs(contrast_jump), (jump, contrast_jump)
