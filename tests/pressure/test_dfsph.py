"""DFSPH solver contracts (Bender & Koschier 2017): the solves reach their tolerances."""

from __future__ import annotations

import numpy as np

from multisph import Scene, Simulation


def periodic_box(clamp: bool, **pressure) -> Simulation:
    scene = Scene.from_dict({
        "simulation": {"dimension": 2, "particle_radius": 0.01, "gravity": [0.0, 0.0],
                       "periodic": [True, True], "domain_min": [0.0, 0.0],
                       "domain_max": [0.5, 0.5], "precision": "float64"},
        "pressure": {"solver": "dfsph", "clamp_negative": clamp, "max_iterations": 500,
                     "warm_start": False, **pressure},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [0.5, 0.5]}],
    })
    sim = Simulation(scene)
    sim.prepare()
    x = sim.state.position
    # a smooth, strongly divergent field: the hardest case for a Jacobi iteration
    k = 2.0 * np.pi / 0.5
    sim.state.velocity[:, 0] = np.sin(k * x[:, 0])
    sim.state.velocity[:, 1] = np.sin(k * x[:, 1])
    return sim


def mean_divergence_error(sim, dt):
    from multisph.density import density_change

    s, f = sim.state, sim.fields
    out = np.empty(s.count)
    density_change(s.velocity, f.weight, f.rest, *sim.pair_arrays(), sim.boundary.velocity, out)
    return float(np.mean(np.abs(dt * out) / f.rest))


def test_divergence_solve_both_signs_reaches_tolerance():
    sim = periodic_box(clamp=False)
    dt = 1e-3
    before = mean_divergence_error(sim, dt)
    iterations, error = sim.solver._solve(sim, dt, use_density=False)
    after = mean_divergence_error(sim, dt)
    assert before > 10 * sim.solver.max_divergence_error
    assert after <= sim.solver.max_divergence_error * 1.01, (before, after, iterations)
    assert abs(after - error) <= 1e-3 * before  # the reported error is the real one
    assert iterations < 100


def test_jacobi_stalls_on_smooth_modes():
    """Why both-signs problems use CG: relaxed Jacobi needs far more iterations."""
    dt = 1e-3
    jacobi_iterations = _jacobi_iterations(periodic_box(clamp=False), dt)
    sim = periodic_box(clamp=False)
    cg_iterations, _ = sim.solver._solve(sim, dt, use_density=False)
    assert jacobi_iterations > 3 * cg_iterations, (jacobi_iterations, cg_iterations)


def _jacobi_iterations(sim, dt):
    from multisph.pressure.passes import add_pressure_acceleration, dfsph_jacobi_update

    s, f = sim.state, sim.fields
    pairs = sim.pair_arrays()
    k = np.empty(s.count)
    errors = np.empty(s.count)
    for iteration in range(2000):
        dfsph_jacobi_update(s.velocity, f.density, f.weight, f.rest, s.dfsph_factor,
                            *pairs, sim.boundary.velocity, dt, False, False, 7, 0.5, k,
                            sim.volume_maps.extra_count, errors)
        error = errors.mean()
        if error <= sim.solver.max_divergence_error:
            return iteration
        add_pressure_acceleration(k, f.weight, f.rest, f.scale, *pairs, dt, s.velocity)
    return 2000


def test_linear_solver_follows_clamp_negative_unless_given():
    """``clamp_negative = false`` without ``linear_solver`` selects conjugate gradients; an
    explicit ``linear_solver = "jacobi"`` keeps the Jacobi update for unclamped sources."""
    def solver(**keys):
        return Simulation(Scene.from_dict({
            "simulation": {"dimension": 2, "particle_radius": 0.01},
            "pressure": {"solver": "dfsph", **keys},
            "materials": [{"name": "water", "density": 1000.0}],
            "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [0.1, 0.1]}],
        })).solver

    assert solver().linear_solver == "jacobi"
    assert solver(clamp_negative=False).linear_solver == "cg"
    assert solver(clamp_negative=False, linear_solver="cg").linear_solver == "cg"
    unclamped = solver(clamp_negative=False, linear_solver="jacobi")
    assert unclamped.linear_solver == "jacobi" and not unclamped.clamp_negative


def test_unclamped_jacobi_is_the_jacobi_iteration():
    """The explicit Jacobi choice runs DFSPH's update on both signs: it needs many more
    iterations than CG on the smooth mode of :func:`periodic_box`."""
    dt = 1e-3
    sim = periodic_box(clamp=False, linear_solver="jacobi")
    jacobi_iterations, _ = sim.solver._solve(sim, dt, use_density=False)
    sim = periodic_box(clamp=False)
    cg_iterations, _ = sim.solver._solve(sim, dt, use_density=False)
    assert jacobi_iterations > 3 * cg_iterations, (jacobi_iterations, cg_iterations)
