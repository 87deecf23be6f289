"""Two-layer tank at rest (2D), the fast tier: a heavy layer under a light one at 1:10, settled
for 1 s with DFSPH and IISPH (multisph.validation.two_layer).

``multisph validate two_layer`` settles the whole matrix (three solvers and the pair-pressure
and wall-pressure options, 1:2 to 1:1000) for 3 s and reports every figure against its limit,
continuity and the spurious speeds included. Here the checks that hold with margin after 1 s
are asserted (measured figures in the docstrings), and each check is shown to fail on a wrong
answer.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from multisph import Simulation
from multisph.validation.two_layer import (
    LAYER,
    SPACING,
    figures_of,
    interface_height,
    profile_errors,
    settle,
    two_layer_scene,
)

SETTLE = 1.0  # s; the full settle of the validation suite is 3 s


@cache
def settled(solver: str, ratio: float = 10.0):
    result, sim = settle(two_layer_scene(ratio, solver), SETTLE)
    return result, sim.support_radius


def test_dfsph_layered_profile_flat_interface_rest_density():
    """DFSPH 1:10 after 1 s: band errors of the layered profile below 5 % (measured 2.8 %), the
    interface flat (std 0.09 spacings, limit 0.5) at its height, interface particles at rest
    density (1e-4, limit 1 %)."""
    result, support = settled("dfsph")
    f = figures_of(result, support)
    assert f["bands"] >= 5
    assert f["band_error"] < 0.05, f
    assert f["flat_std"] < 0.5 and abs(f["flat_offset"]) < 1.0, f
    assert f["density_error"] < 0.01, f


def test_iisph_keeps_the_layers():
    """IISPH 1:10 after 1 s: the interface flat (std 0.12 spacings) at its height and at rest
    density. Its band errors wander between 2.2 and 4.3 % while the tank settles (limit 5 %),
    too close to the limit to assert here; the validation suite reports them after 3 s. WCSPH
    needs 16 k steps per second of this tank and is settled there only."""
    result, support = settled("iisph")
    f = figures_of(result, support)
    assert f["flat_std"] < 0.5 and abs(f["flat_offset"]) < 1.0, f
    assert f["density_error"] < 0.01, f


def test_profile_check_fails_for_one_phase():
    """The profile check can fail: the settled 1:10 tank compared with the profile of a single
    heavy phase (both layers at 1000) misses by far more than 5 % in the light layer."""
    result, support = settled("dfsph")
    wrong = dict(result, rest_density=np.full_like(result["rest_density"], 1000.0))
    assert np.abs(profile_errors(wrong, support)).max() > 0.2


def test_interface_height_leaves_out_the_wall_columns():
    """The flatness check's columns: the wall columns (within one support radius of a side
    wall) are left out, the 11 interior columns remain."""
    result, support = settled("dfsph")
    heights = interface_height(result, support)[0]
    assert len(heights) == len(interface_height(result)[0]) - 4
    assert abs(heights.mean() - LAYER) < SPACING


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


def test_wcsph_density_contrast_time_step_couples_the_phases():
    """One speed of sound c0 = 40 m/s for all phases, 1:1000: with density contrast a light
    particle next to heavy ones feels their pressure stiffness over its own rest density, so
    the acoustic bound is 0.4 d / (c0 sqrt(rho_h / rho_l)) (:meth:`WCSPH.sound_speed`). With
    0.4 d / c0 this tank blows up at t = 0.026 s (125 m/s); with the coupled bound it stays
    calm (0.1 m/s at 0.05 s, while the heavy layer compresses under its weight)."""
    sim = Simulation(two_layer_scene(1000.0, "wcsph_sound_speed"))
    max_speed = 0.0
    while sim.time < 0.05:
        max_speed = max(max_speed, sim.step()["max_speed"])
    assert sim.dt == pytest.approx(0.4 * SPACING / (40.0 * np.sqrt(1000.0)), rel=1e-9)
    assert max_speed < 0.1 * np.sqrt(9.81 * 2 * LAYER), max_speed


def test_standard_formulation_blows_up_wcsph():
    """The falsified interface densities (2.4x rest for the light particles at 1:10) give the
    Tait equation pressures of (2.4^7 - 1) B: WCSPH with the standard formulation blows up in
    its first steps, where density contrast settles (the tests above)."""
    from multisph.simulation import BlowUpError

    sim = Simulation(two_layer_scene(10.0, "wcsph_sound_speed", "standard"))
    with pytest.raises(BlowUpError):
        sim.run_until(0.1)
