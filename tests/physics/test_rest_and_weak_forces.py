"""The core at rest and under weak forces (multisph.validation.rest and lock_exchange run the
full sizes): the default time step in a filled box, a closed tank at rest, and a lock exchange
of 1 % density difference, each with the wrong variant that fails."""

import json

import numpy as np
import pytest

from multisph import Scene, Simulation
from multisph.pressure import dfsph
from multisph.simulation import BlowUpError
from multisph.validation import lock_exchange as L
from multisph.validation.rest import run_at_rest, tank_scene


def _filled_box(time: dict) -> Scene:
    """A closed 1 m box filled with water, 40 across, nu = 7.1e-3 m^2/s, g = 7.1 m/s^2,
    max_dt = 0.05 s (the CFL step and the viscous limit choose the step), clamped solves."""
    return Scene.from_dict({
        "name": "box", "simulation": {"dimension": 2, "particle_radius": 0.0125,
                                      "gravity": [0.0, -7.1]},
        "time": {"max_dt": 0.05, **time}, "pressure": {"solver": "dfsph"},
        "viscosity": {"method": "morris1997", "boundary": "no_slip"},
        "materials": [{"name": "water", "density": 1000.0, "viscosity": 7.1e-3}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [1.0, 1.0]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [1.0, 1.0]}]})


def test_default_time_step_runs_the_filled_box_that_the_cfl_step_blows_up(monkeypatch):
    """Under the CFL step and the viscous limit alone (no growth limit, no convergence or
    body-force limit) the box blows up at step 301 (149 m/s, after unconverged solves); the
    default controls run it to 1 s without an unconverged solve."""
    r = run_at_rest(_filled_box({}), 1.0, 0.0)
    assert r["blowup"] == 0 and r["unconverged"] == 0, r["error"]
    monkeypatch.setattr(dfsph, "BODY_FORCE_LIMIT", np.inf)
    sim = Simulation(_filled_box({"max_growth": 1000.0}))
    sim.solver.iteration_target = 0.0
    with pytest.raises(BlowUpError):
        sim.run_until(1.0)


def test_body_force_limit_runs_the_deep_box_at_high_gravity(monkeypatch):
    """A half-filled 1 m box at g = 100 m/s^2, 20 across (d = 5 cm), max_dt = 0.05 s: its
    solves converge within 25 iterations, yet without the body-force limit the step grows to
    8.7 ms (g dt^2 = 0.15 d) and the water explodes by t = 0.2 s (150 m/s); with it (2.2 ms)
    its largest speed stays near 1 m/s, below sqrt(2 g H) = 10 m/s, the speed of a fall from
    the surface to the floor."""
    scene = tank_scene("dfsph", 10, 0.5, 1.0, 1.0, 100.0, 1e-6, "no_slip", max_dt=0.05,
                       clamp=True)
    bound = np.sqrt(2.0 * 100.0 * 0.5)
    r = run_at_rest(scene, 0.5, 0.0)
    assert r["blowup"] == 0 and r["late_speed"] < 0.3 * bound, r
    monkeypatch.setattr(dfsph, "BODY_FORCE_LIMIT", np.inf)
    r = run_at_rest(scene, 0.5, 0.0)
    assert r["blowup"] == 1 or r["late_speed"] > bound


def test_convergence_limit_shortens_the_step_after_a_slow_solve():
    """follow_convergence: a solve of n > n* iterations caps the next step at
    dt max(0.5, sqrt(n* / n)), an unconverged one at dt / 2; a lowering that did not lower the
    count is not repeated (the limit is held); the cap grows back by 5 % per step and is
    lifted above max_dt; the body-force limit 0.1 sqrt(d / g) remains."""
    sim = Simulation(_filled_box({}))
    solver = sim.solver
    assert solver.iteration_target == 50.0
    solver.follow_convergence(sim, 0.004, 80, True)
    first = 0.004 * np.sqrt(50.0 / 80.0)
    assert solver.step_cap == pytest.approx(first)
    solver.follow_convergence(sim, first, 60, True)  # fewer, still above the target
    second = first * np.sqrt(50.0 / 60.0)
    assert solver.step_cap == pytest.approx(second)
    solver.follow_convergence(sim, second, 70, True)  # the lowering did not help: held
    assert solver.step_cap == pytest.approx(second)
    solver.follow_convergence(sim, second, 10, True)
    assert solver.step_cap == pytest.approx(1.05 * second)
    assert solver.time_step_limit(sim) == pytest.approx(1.05 * second)
    solver.follow_convergence(sim, 0.004, 100, False)
    assert solver.step_cap == pytest.approx(0.002)
    # a resumed run continues with the same limit (checkpoint metadata, JSON)
    resumed = Simulation(_filled_box({})).solver
    resumed.restore_meta(json.loads(json.dumps(solver.checkpoint_meta())))
    assert (resumed.step_cap, resumed._shrunk_at) == (solver.step_cap, 100)
    solver.step_cap = 0.049
    solver.follow_convergence(sim, 0.049, 10, True)
    assert solver.step_cap == float("inf")
    assert solver.time_step_limit(sim) == pytest.approx(0.1 * np.sqrt(0.025 / 7.1))


def test_closed_tank_at_rest_stays_at_rest():
    """A closed tank the water fills (clamp_negative = false, so the hydrostatic split
    applies), 20 rows deep, DFSPH defaults, cubic spline: no speed above 1e-6 m/s in 1 s
    (1 % of sqrt(g H) is 1.4e-2 m/s)."""
    scene = tank_scene("dfsph", 20, 0.2, 0.6, 0.2, 9.81, 1e-6, "free_slip")
    r = run_at_rest(scene, 1.0, 0.0)
    assert r["blowup"] == 0
    assert r["late_speed"] < 1e-6


def _lock_front(split: str, end: float) -> float:
    sim = Simulation(L.lock_scene(0.01, "materials", 20,
                                  {"pressure": {"hydrostatic_split": split}}))
    sim.run_until(end)
    heavy = L.heavy_mask(sim, "materials") & (sim.state.position[:, 1] < 0.25 * L.DEPTH)
    return (float(sim.state.position[heavy, 0].max()) - 0.5 * L.LENGTH * L.DEPTH) / L.DEPTH


def test_one_percent_lock_exchange_runs_with_the_hydrostatic_split():
    """1 % density difference, 20 particles over H = 0.2 m: in 3 s (2.1 H / sqrt(g' H)) the
    heavy front runs 0.78 H from the lock (Fr = 0.36 over its run at this resolution, 0.43 at
    40 over H in the validation case; theory 0.5). Without the split the background pressure
    holds it at 0.12 H."""
    assert _lock_front("auto", 3.0) > 0.6
    assert _lock_front("off", 3.0) < 0.2
