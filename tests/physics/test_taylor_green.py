"""Taylor-Green vortex, 2D, periodic unit square, Re = 100 (shared/reference/README.md):
u = -U e^{bt} cos(2 pi x) sin(2 pi y), v = U e^{bt} sin(2 pi x) cos(2 pi y), b = -8 pi^2 / Re.

The issue's check: the maximum speed decays within 10 % of exp(-8 pi^2 t / Re) up to t = 0.5.
Setup (see examples/taylor_green_2d.toml): DFSPH with both-signs sources (CG), Wendland C2
with a support of 3 spacings, Fickian particle shifting (Lind et al. 2012) and a lattice
jittered by 0.1 spacings. On a perfect lattice the flow's strain squeezes lattice rows at the
stagnation points; the summation density of those rows drifts (mean 1.24 rho0 by t = 0.2 with
the cubic spline) and the vortex decays 20 % too fast by t = 0.5.
"""

from __future__ import annotations

import numpy as np

from multisph import Simulation
from multisph.validation.taylor_green import decay, mode_amplitude, vortex_scene


def test_taylor_green_decay_of_the_maximum_speed():
    """64^2 particles to t = 0.5 s: the maximum speed within 10 % of the analytic decay at
    every 0.05 s (measured within 2.3 %), the mode amplitude too (0.935), and the mean density
    regular (1.003). ``multisph validate taylor_green`` adds 100^2 particles. Without
    viscosity the same check fails by 30-400 % (measured on 50^2)."""
    run = decay(1.0 / 128.0)
    table = dict(zip(run["times"].round(2), run["ratios"].round(3), strict=True))
    assert np.all(np.abs(run["ratios"] - 1.0) < 0.10), table
    # the coherent vortex, not only its fastest particle, follows the analytic decay
    assert abs(run["amplitude"] - 1.0) < 0.10, run["amplitude"]
    # shifting keeps the distribution regular: without it the mean summation density of the
    # disordered particles drifts to 1.035 rho0 by t = 0.5 (100^2), with it 1.002
    assert abs(run["mean_density"] - 1.0) < 0.01, run["mean_density"]


def test_decay_check_fails_without_viscosity():
    """The check can fail: the same vortex without viscosity does not decay, and its maximum
    speed leaves the 10 % band within 0.1 s."""
    run = decay(1.0 / 128.0, end=0.1, viscosity={"method": "none"})
    assert np.any(np.abs(run["ratios"] - 1.0) > 0.10), run["ratios"]


def test_enclosed_periodic_cg_does_not_chase_the_mean_density():
    """In a fully periodic domain without walls no motion changes the mean density, and a
    uniform stiffness moves no particle on a lattice. Before the solver removed the mean of
    its source, CG answered a 0.1 % mean density error with stiffnesses of 7e3 and reversed
    this vortex in one step (amplitude -1.18 after 5 steps)."""
    sim = Simulation(vortex_scene(0.01, jitter=0.0,
                                  simulation={"kernel": "cubic_spline", "support_factor": 4.0},
                                  shifting={"method": "none"}, viscosity={"method": "none"}))
    for _ in range(10):
        sim.step()
    assert np.abs(sim.state.density_stiffness).max() < 10.0
    assert mode_amplitude(sim) > 0.95
