"""Would neighbour lists with a skin pay on the benchmark dam break? Measured, not assumed.

    python benchmarks/neighbour_skin.py [--radius 0.0125] [--skins 0.1 0.2 0.3 0.5]

A list with a skin s (a Verlet list) holds every pair closer than h + s and is rebuilt only
once the particles have moved far enough that a pair outside it may have come within h: when
twice the largest displacement since the last build exceeds s. Every step then still needs the
pairs within h and their kernel gradients: a filter pass over the skin list's candidates.

The script runs the benchmark dam break (benchmarks/scenes/benchmark_dam_break_r*.toml) to
t = 1 s, records every step's largest displacement, and counts the rebuilds each skin would
need. On one state (t = 0.4 s) it times the list build multisph uses (cell gathers, one pass
from the last counts), a build of the candidates within h + s, and a filter pass over those
candidates that writes the pairs within h with their gradients (a prototype written here, in
the style of the engine's passes). The estimated cost per step with a skin is the filter pass
plus the build at h + s times the share of steps that rebuild; printed beside the cost of
rebuilding every step. Results go to benchmarks/results/neighbour_skin_r*.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from datetime import date
from pathlib import Path

import numba as nb
import numpy as np

from multisph import Scene, Simulation
from multisph.kernels import CUBIC_SPLINE, FASTMATH, kernel_pair, pair_constants
from multisph.neighbors import PairBuffers, build_cells, find_neighbors, make_grid

ROOT = Path(__file__).resolve().parents[1]


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def _filter_pass(position, h2, constants, c_start, c_end, c_index, weights, start, end, index,
                 gradient, kernel_sum):
    """The pairs within h of a candidate list, with kernel gradients and kernel sums, into
    rows of the candidate list's capacities (``start`` = ``c_start``); cubic spline."""
    for i in nb.prange(position.shape[0]):
        xi = position[i, 0]
        yi = position[i, 1]
        zi = position[i, 2]
        slot = start[i]
        weighted = 0.0
        for s in range(c_start[i], c_end[i]):
            j = c_index[s]
            dx = xi - position[j, 0]
            dy = yi - position[j, 1]
            dz = zi - position[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < h2:
                factor, value = kernel_pair(np.sqrt(r2), CUBIC_SPLINE, constants)
                index[slot] = j
                gradient[slot, 0] = factor * dx
                gradient[slot, 1] = factor * dy
                gradient[slot, 2] = factor * dz
                weighted += weights[j] * value
                slot += 1
        end[i] = slot
        kernel_sum[i] = weighted


def _median_ms(fn, repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radius", type=float, default=0.0125)
    parser.add_argument("--skins", type=float, nargs="+", default=[0.1, 0.2, 0.3, 0.5],
                        help="skins in units of the support radius h")
    parser.add_argument("--state-time", type=float, default=0.4)
    parser.add_argument("--repeat", type=int, default=10)
    args = parser.parse_args()

    scene = ROOT / "benchmarks" / "scenes" / f"benchmark_dam_break_r{args.radius:g}.toml"
    sim = Simulation(Scene.from_toml(scene))
    sim.prepare()
    h = sim.support_radius
    displacement = []  # the largest displacement of every step, in units of h
    timings = {}
    while sim.time < 1.0 - 1e-12:
        before = sim.state.particle_id.copy(), sim.state.position.astype(np.float64)
        sim.step()
        ids = sim.state.particle_id
        back = np.empty_like(before[0])
        back[before[0]] = np.arange(before[0].shape[0])
        moved = sim.state.position.astype(np.float64) - before[1][back[ids]]
        displacement.append(float(np.sqrt((moved ** 2).sum(axis=1)).max()) / h)
        if not timings and sim.time >= args.state_time:
            timings = _time_lists(sim, args)
    displacement = np.array(displacement)
    rows = []
    for skin in args.skins:
        rebuilds, moved = 0, 0.0
        for d in displacement:
            moved += d
            if 2.0 * moved > skin:
                rebuilds += 1
                moved = 0.0
        share = rebuilds / displacement.size
        t = timings[skin]
        estimate = t["filter_ms"] + share * t["build_ms"]
        rows.append({"skin_h": skin, "candidates_per_pair": t["candidates_per_pair"],
                     "rebuild_share": share, "build_ms": t["build_ms"],
                     "filter_ms": t["filter_ms"], "estimate_ms": estimate})
    result = {"date": date.today().isoformat(), "fluid_particles": sim.state.count,
              "steps": int(displacement.size),
              "largest_displacement_h": {"median": float(np.median(displacement)),
                                         "p90": float(np.percentile(displacement, 90)),
                                         "max": float(displacement.max())},
              "rebuild_every_step_ms": timings["rebuild_ms"], "skins": rows}
    print(f"{result['date']}: {result['fluid_particles']} particles, {result['steps']} steps; "
          f"largest displacement per step / h: median "
          f"{result['largest_displacement_h']['median']:.3f}, 90 % "
          f"{result['largest_displacement_h']['p90']:.3f}, max "
          f"{result['largest_displacement_h']['max']:.3f}")
    print(f"the list multisph builds every step: {timings['rebuild_ms']:.1f} ms")
    print(f"{'skin/h':>6s} {'cand/pair':>9s} {'rebuilds':>8s} {'build ms':>8s} "
          f"{'filter ms':>9s} {'per step ms':>11s}")
    for r in rows:
        print(f"{r['skin_h']:6.2f} {r['candidates_per_pair']:9.2f} "
              f"{100 * r['rebuild_share']:7.0f}% {r['build_ms']:8.1f} {r['filter_ms']:9.1f} "
              f"{r['estimate_ms']:11.1f}")
    out = ROOT / "benchmarks" / "results" / f"neighbour_skin_r{args.radius:g}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(result, indent=1))


def _time_lists(sim, args) -> dict:
    """On the current state: the engine's list, and per skin the build within h + s and the
    filter pass to h."""
    pos = sim.state.position
    h = sim.support_radius
    weights = sim.state.mass
    _, cell_start, order = build_cells(pos, sim.grid)
    buffers = PairBuffers()
    find_neighbors(pos, pos, sim.grid, cell_start, order, sim.kernel_kind, True, weights,
                   buffers, order)
    out = {"rebuild_ms": _median_ms(lambda: find_neighbors(
        pos, pos, sim.grid, cell_start, order, sim.kernel_kind, True, weights, buffers, order),
        args.repeat)}
    exact = find_neighbors(pos, pos, sim.grid, cell_start, order, sim.kernel_kind, True,
                           weights)
    constants = pair_constants(h, sim.kernel_kind, sim.dim, pos.dtype)
    h2 = pos.dtype.type(h * h)
    for skin in args.skins:
        grid = make_grid(sim.domain_lower, sim.domain_upper, h * (1.0 + skin))
        _, cs, od = build_cells(pos, grid)
        wide_buffers = PairBuffers()
        find_neighbors(pos, pos, grid, cs, od, sim.kernel_kind, True, weights, wide_buffers, od)
        build_ms = _median_ms(lambda g=grid, c=cs, o=od, b=wide_buffers: find_neighbors(
            pos, pos, g, c, o, sim.kernel_kind, True, weights, b, o), args.repeat)
        wide = find_neighbors(pos, pos, grid, cs, od, sim.kernel_kind, True, weights)
        start = wide.start.copy()
        end = np.empty_like(wide.end)
        index = np.empty_like(wide.index)
        gradient = np.empty_like(wide.gradient)
        kernel_sum = np.empty(pos.shape[0], dtype=pos.dtype)

        def run(w=wide, s=start, e=end, ix=index, g=gradient, k=kernel_sum):
            _filter_pass(pos, h2, constants, w.start, w.end, w.index, weights, s, e, ix, g, k)

        filter_ms = _median_ms(run, args.repeat)
        # the prototype rounds r^2 its own way: pairs at r = h exactly (lattice rows) may differ
        differing = int(np.abs((end - start[:-1]) - exact.counts()).sum())
        if differing > 1e-3 * exact.pair_count:
            sys.exit(f"the filter pass lost or added {differing} pairs")
        out[skin] = {"build_ms": build_ms, "filter_ms": filter_ms,
                     "candidates_per_pair": wide.pair_count / exact.pair_count,
                     "pairs_differing_at_r_equal_h": differing}
    return out


if __name__ == "__main__":
    main()
