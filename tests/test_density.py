"""Summation density (tutorial eq. 6, Akinci et al. 2012 eq. 6) against a brute-force sum."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from multisph import Scene, Simulation
from multisph.kernels import kernel


def brute_force_density(sim, formulation="standard"):
    """standard: rho_i = sum_j m_j W_ij; density_contrast: rho~_i = m_i sum_j W_ij (Solenthaler
    & Pajarola 2008, eq. 4); both plus rho0_i sum_b V_b W_ib."""
    s, b = sim.state, sim.boundary
    x = s.position.astype(np.float64)
    h = sim.support_radius
    name = {0: "cubic_spline", 1: "wendland_c2"}[sim.kernel_kind]
    box = sim.grid.period[: sim.dim]
    boxsize = None
    if np.any(box > 0):
        boxsize = np.where(box > 0, box, 1e3)
        x = np.where(box > 0, x - sim.grid.lower[: sim.dim], x + 10.0)
    fluid = cKDTree(x, boxsize=boxsize)
    density = np.zeros(s.count)
    for i, js in enumerate(fluid.query_ball_point(x, h)):
        js = np.asarray(js)
        d = x[i] - x[js]
        if boxsize is not None:
            d -= np.where(box > 0, box * np.round(d / np.where(box > 0, box, 1)), 0)
        w, _ = kernel(np.linalg.norm(d, axis=1), h, name, sim.dim)
        if formulation == "standard":
            density[i] = np.sum(s.mass[js] * w)
        else:
            density[i] = s.mass[i] * np.sum(w)
    if b.count:
        bx = b.position.astype(np.float64)
        if boxsize is not None:
            bx = np.where(box > 0, bx - sim.grid.lower[: sim.dim], bx + 10.0)
        tree = cKDTree(bx, boxsize=boxsize)
        for i, js in enumerate(tree.query_ball_point(x, h)):
            if js:
                d = x[i] - bx[js]
                if boxsize is not None:
                    d -= np.where(box > 0, box * np.round(d / np.where(box > 0, box, 1)), 0)
                w, _ = kernel(np.linalg.norm(d, axis=1), h, name, sim.dim)
                density[i] += s.rest_density[i] * np.sum(b.volume[js] * w)
    return density


SCENES = {
    "2d_walls": {"simulation": {"dimension": 2, "particle_radius": 0.02},
                 "fluid_blocks": [{"material": "a", "min": [0, 0], "max": [0.5, 0.4]},
                                  {"material": "b", "min": [0.5, 0], "max": [0.8, 0.3]}],
                 "boundaries": [{"type": "box", "min": [0, 0], "max": [1, 1], "layers": 2},
                                {"type": "sphere", "center": [0.6, 0.6], "radius": 0.1}]},
    "3d_walls": {"simulation": {"dimension": 3, "particle_radius": 0.03,
                                "kernel": "wendland_c2"},
                 "fluid_blocks": [{"material": "a", "min": [0, 0, 0], "max": [0.4, 0.3, 0.3]}],
                 "boundaries": [{"type": "box", "min": [0, 0, 0], "max": [0.6, 0.6, 0.3]}]},
    "2d_periodic": {"simulation": {"dimension": 2, "particle_radius": 0.02,
                                   "periodic": [True, False], "domain_min": [0, -0.2],
                                   "domain_max": [0.4, 0.64]},
                    "fluid_blocks": [{"material": "a", "min": [0, 0], "max": [0.4, 0.3]}],
                    "boundaries": [{"type": "box", "min": [0, 0], "max": [0.4, 0.48],
                                    "layers": 3, "volume": "lattice"}]},
}


@pytest.mark.parametrize("formulation", ["standard", "density_contrast"])
@pytest.mark.parametrize("name", sorted(SCENES))
def test_density_matches_brute_force(name, formulation):
    data = {"materials": [{"name": "a", "density": 1000.0}, {"name": "b", "density": 300.0}],
            "multiphase": {"formulation": formulation}, **SCENES[name]}
    data["simulation"] = {**data["simulation"], "precision": "float64"}
    sim = Simulation(Scene.from_dict(data))
    rng = np.random.default_rng(3)
    x = sim.state.position
    x += rng.uniform(-0.2, 0.2, x.shape) * sim.particle_radius
    for k in range(sim.dim):  # periodic axes: back into the period, as the integrator does
        if sim.grid.period[k] > 0:
            x[:, k] = np.mod(x[:, k] - sim.grid.lower[k], sim.grid.period[k]) + sim.grid.lower[k]
    sim.prepare()
    expected = brute_force_density(sim, formulation)
    np.testing.assert_allclose(sim.state.density, expected, rtol=1e-10)


def test_lattice_sits_at_rest_density():
    """With m = rho0 V (lattice volume), interior particles and those next to a thick lattice
    wall start at their rest density, for every phase."""
    data = {"materials": [{"name": "a", "density": 1000.0}, {"name": "b", "density": 300.0}],
            **SCENES["2d_periodic"]}
    data["fluid_blocks"] = [{"material": "a", "min": [0, 0], "max": [0.2, 0.3]},
                            {"material": "b", "min": [0.2, 0], "max": [0.4, 0.3]}]
    sim = Simulation(Scene.from_dict(data))
    sim.prepare()
    s = sim.state
    below_surface = s.position[:, 1] < 0.3 - sim.support_radius
    same_phase = np.abs(s.position[:, 0] - 0.1) < 0.1 - sim.support_radius
    sel = below_surface & same_phase
    np.testing.assert_allclose(s.density[sel], s.rest_density[sel], rtol=1e-9)
