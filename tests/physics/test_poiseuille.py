"""Poiseuille flow between plates (2D, periodic along x), Morris, Fox & Zhu 1997, section 4:
the start-up series of multisph.validation.poiseuille against the particles' velocities."""

from __future__ import annotations

import pytest

from multisph import Simulation
from multisph.validation.poiseuille import channel_scene, relative_l2


@pytest.fixture(scope="module", params=[True, False], ids=["jacobi_clamped", "cg_both_signs"])
def channel_errors(request):
    """One run to t = 1 s, the relative L2 error recorded at three times.

    Runs with compression-only sources (DFSPH's Jacobi iteration) and with both signs (the
    conjugate-gradient path): a closed channel has no free surface, so both apply.
    """
    sim = Simulation(channel_scene(clamp=request.param))
    errors = {}
    for t in (0.1, 0.4, 1.0):
        sim.run_until(t)
        errors[t] = relative_l2(sim)
    return errors


@pytest.mark.parametrize("check_time", [0.1, 0.4, 1.0])
def test_poiseuille_profile(check_time, channel_errors):
    assert channel_errors[check_time] < 0.05, channel_errors


def test_poiseuille_wrong_viscosity_fails():
    """The check can fail: an inviscid run does not develop the parabolic profile."""
    sim = Simulation(channel_scene(viscosity="none"))
    sim.run_until(0.1)
    assert relative_l2(sim) > 0.5
