"""Profile of one DFSPH step, pass by pass, on the benchmark dam break.

    python benchmarks/profile_passes.py [--radius 0.0125] [--steps 150] [--repeat 20]

Runs the benchmark dam break (benchmarks/scenes/benchmark_dam_break_r*.toml) for ``--steps``
steps, so that the fluid is in motion, then times every pass of a step on that state, each
``--repeat`` times (the median is printed), together with the bytes each pass reads and writes
per fluid particle (from the arrays it touches: per pair, the neighbour index and the stored
gradient; per particle, its own arrays and the neighbours' values it gathers) and the time of
an empty parallel region. The share of the cores other processes used during the timing
(benchmarks/_machine.py) is printed too. Results go to benchmarks/results/profile_passes_r*.json.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from datetime import date
from pathlib import Path

import numba as nb
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from _machine import OtherLoad  # noqa: E402


@nb.njit(parallel=True, cache=True)
def _empty_region(a):
    for i in nb.prange(a.shape[0]):
        a[i] += 1.0


def profile(radius: float, steps: int, repeat: int) -> dict:
    from multisph import Scene, Simulation
    from multisph.density import density_change
    from multisph.integrator import (
        add_to_velocity,
        integrate_positions,
        max_predicted_speed,
        max_speed,
    )
    from multisph.neighbors import build_cells, find_neighbors
    from multisph.pressure.passes import pressure_passes

    scene = ROOT / "benchmarks" / "scenes" / f"benchmark_dam_break_r{radius:g}.toml"
    sim = Simulation(Scene.from_toml(scene))
    sim.prepare()
    pressure_iterations, divergence_iterations = [], []
    for _ in range(steps):
        info = sim.step()
        pressure_iterations.append(info["pressure_iterations"])
        divergence_iterations.append(info["divergence_iterations"])
    s, f = sim.state, sim.fields
    n = s.count
    fl, bl = sim.fluid_neighbors, sim.boundary_neighbors
    fluid_pairs = fl.pair_count / n
    boundary_pairs = bl.pair_count / n
    real = s.position.dtype.itemsize
    dim = sim.dim
    pairs = sim.pair_arrays()
    passes = pressure_passes(f)
    dt = s.dtype.type(sim.dt)
    k = np.zeros(n, dtype=s.dtype)
    k[:] = s.density_stiffness
    velocity = s.velocity.copy()
    out = np.zeros_like(s.velocity)
    factor = np.zeros(n, dtype=s.dtype)
    change = np.zeros(n, dtype=s.dtype)
    pos = s.position

    # bytes per fluid particle: per pair the index (4 B) and the gradient (dim reals); per
    # gathered neighbour value one real (cell-ordered particles make these mostly cache hits,
    # so they are an upper bound of the memory traffic)
    pair_bytes = fluid_pairs * (4 + dim * real) + boundary_pairs * (4 + dim * real)
    vec = dim * real

    _, _, fluid_order = build_cells(pos, sim.grid)

    def neighbour_fluid():
        _, cell_start, order = build_cells(pos, sim.grid)
        find_neighbors(pos, pos, sim.grid, cell_start, order, sim.kernel_kind,
                       exclude_self=True, weights=sim.formulation.neighbor_weights(sim),
                       buffers=sim._fluid_pairs, query_order=order)

    def neighbour_boundary():
        find_neighbors(pos, sim.boundary.position, sim.grid, sim._b_cell_start,
                       sim._b_order, sim.kernel_kind, exclude_self=False,
                       weights=sim.boundary.volume, buffers=sim._boundary_pairs,
                       query_order=fluid_order)

    # the list build replaces the lists: time it last, on the same positions
    rows = []

    def row(name, fn, bytes_per_particle, calls_per_step):
        fn()  # compiled and warm
        rows.append({"pass": name, "fn": fn, "bytes_per_particle": bytes_per_particle,
                     "calls_per_step": calls_per_step, "times": []})

    others = OtherLoad().start()
    t0 = time.perf_counter()
    empty = np.zeros(2 * nb.get_num_threads())
    _empty_region(empty)
    reps = 20000
    ts = time.perf_counter()
    for _ in range(reps):
        _empty_region(empty)
    empty_us = 1e6 * (time.perf_counter() - ts) / reps

    # calls per step: the mean iterations of the steps run (both solves), plus the density
    # solve's warm start for the acceleration
    iterations = float(np.mean(pressure_iterations) + np.mean(divergence_iterations))
    row("density change + Jacobi update (per iteration)",
        lambda: pressure_dfsph_update(sim, velocity, k, dt, pairs),
        pair_bytes + fluid_pairs * (vec + real) + boundary_pairs * real + 6 * real + vec,
        iterations)
    row("pressure acceleration (per iteration)",
        lambda: passes.accelerate(k, f.weight, f.rest, f.scale, *pairs, dt, out),
        pair_bytes + fluid_pairs * 2 * real + boundary_pairs * real + 4 * real + 2 * vec,
        iterations + 1)
    row("pressure acceleration + DFSPH factor (warm start)",
        lambda: passes.accelerate_and_factor(k, f.weight, f.rest, f.scale, *pairs, dt, out,
                                             factor),
        pair_bytes + fluid_pairs * 2 * real + boundary_pairs * real + 5 * real + 2 * vec, 1)
    row("DFSPH factor alone",
        lambda: passes.factor(f.weight, f.rest, f.scale, *pairs, factor),
        pair_bytes + fluid_pairs * 2 * real + boundary_pairs * real + 3 * real, 0)
    row("density change alone",
        lambda: density_change(velocity, f.weight, f.rest, *pairs, sim.boundary.velocity,
                               change),
        pair_bytes + fluid_pairs * (vec + real) + boundary_pairs * real + 2 * real + vec, 0)
    row("viscosity (Morris 1997)", lambda: sim.viscosity.accelerate(sim),
        pair_bytes + fluid_pairs * (2 * vec + 3 * real) + boundary_pairs * (2 * vec + 2 * real)
        + 6 * real + 3 * vec, 1)
    row("summation density", lambda: sim.formulation.update(sim), 6 * real, 1)
    row("max predicted speed", lambda: max_predicted_speed(velocity, out, dt), 2 * vec, 1)
    row("v += dt a", lambda: add_to_velocity(velocity, out, s.dtype.type(0.0)), 3 * vec, 1)
    row("x += dt v", lambda: integrate_positions(pos, velocity, s.dtype.type(0.0),
                                               sim.wrap_lower, sim.period), 3 * vec, 1)
    row("max speed", lambda: max_speed(velocity), vec, 1)
    row("grid cells and counting sort", lambda: build_cells(pos, sim.grid), vec + 12, 1)
    state_bytes = sim.state.nbytes() / n
    row("reordering the particle arrays (every sort_interval steps)",
        lambda: sim.state.take(np.arange(n)), 2 * state_bytes, 1 / sim.sort_interval)
    row("neighbour list, fluid (with cells)", neighbour_fluid,
        fluid_pairs * (4 + vec) + 27 * vec, 1)
    row("neighbour list, boundary", neighbour_boundary,
        boundary_pairs * (4 + vec) + 27 * vec, 1)
    # rounds over all passes, so that a drift of the machine's speed affects all alike
    for _ in range(repeat):
        for r in rows:
            ts = time.perf_counter()
            r["fn"]()
            r["times"].append(time.perf_counter() - ts)
    for r in rows:
        del r["fn"]
        r["ms"] = 1e3 * float(np.median(r.pop("times")))
        r["GB_per_s"] = r["bytes_per_particle"] * n / (r["ms"] * 1e-3) / 1e9
    busy_share = others.stop()
    elapsed = time.perf_counter() - t0
    return {
        "date": date.today().isoformat(),
        "machine": f"{platform.machine()}, {nb.get_num_threads()} threads, "
                   f"threading layer {nb.threading_layer()}",
        "fluid_particles": n,
        "boundary_particles": int(sim.boundary.position.shape[0]),
        "fluid_pairs_per_particle": fluid_pairs,
        "boundary_pairs_per_particle": boundary_pairs,
        "empty_parallel_region_us": empty_us,
        "other_processes_share": busy_share,
        "seconds": elapsed,
        "steps_before": steps,
        "mean_iterations": {"pressure": float(np.mean(pressure_iterations)),
                            "divergence": float(np.mean(divergence_iterations))},
        "estimated_ms_per_step": sum(r["ms"] * r["calls_per_step"] for r in rows),
        "passes": rows,
    }


def pressure_dfsph_update(sim, velocity, k, dt, pairs):
    from multisph.pressure.passes import dfsph_jacobi_update

    f, s = sim.fields, sim.state
    errors = sim.work_array("pressure_errors", (s.count,), np.float64)
    dfsph_jacobi_update(velocity, f.density, f.weight, f.rest, s.dfsph_factor, *pairs,
                        sim.boundary.velocity, dt, True, True, 20, 1.0, k,
                        sim.volume_maps.extra_count, errors)
    return sim.exact_sum(errors) / max(s.count, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radius", type=float, default=0.0125)
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    result = profile(args.radius, args.steps, args.repeat)
    print(f"{result['date']}, {result['machine']}: {result['fluid_particles']} fluid particles, "
          f"{result['fluid_pairs_per_particle']:.1f} fluid + "
          f"{result['boundary_pairs_per_particle']:.1f} boundary pairs per particle; "
          f"empty parallel region {result['empty_parallel_region_us']:.1f} us; "
          f"other processes {100 * result['other_processes_share']:.0f} % of the cores")
    print(f"{'pass':58s} {'ms':>7s} {'B/particle':>10s} {'GB/s':>6s} {'calls/step':>10s}")
    for r in result["passes"]:
        print(f"{r['pass']:58s} {r['ms']:7.2f} {r['bytes_per_particle']:10.0f} "
              f"{r['GB_per_s']:6.1f} {r['calls_per_step']:10.2f}")
    print(f"sum of ms x calls per step: {result['estimated_ms_per_step']:.1f} ms "
          f"(mean iterations of the {args.steps} steps: pressure "
          f"{result['mean_iterations']['pressure']:.2f}, divergence "
          f"{result['mean_iterations']['divergence']:.2f})")
    out = ROOT / "benchmarks" / "results" / f"profile_passes_r{args.radius:g}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
