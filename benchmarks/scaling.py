"""Cost per particle-step and memory per particle of the benchmark dam break, 60 k to 1 M.

    python benchmarks/scaling.py [--steps 10] [--sizes 39 63 100]

Each size runs in its own process: the DamBreakModel scene (benchmarks/scenes/benchmark_dam_break_*)
with the block filled by n^3 particles (radius 0.5 / (n + 1)), DFSPH, float32. Reported per
size: fluid particles, ms per step (after ``--warmup`` steps), ns per particle-step, peak
process memory and the bytes per fluid particle that the simulation's own arrays hold.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def child(n: int, steps: int, warmup: int) -> dict:
    import tomllib

    from multisph import Scene, Simulation

    path = ROOT / "benchmarks" / "scenes" / "benchmark_dam_break_r0.0125.toml"
    data = tomllib.loads(path.read_text())
    radius = 0.5 / (n + 1)
    data["simulation"]["particle_radius"] = radius
    block = data["fluid_blocks"][0]
    block["max"] = [lo + n * 2 * radius for lo in block["min"]]
    scene = Scene.from_dict(data, source=f"{path} (n = {n})")
    sim = Simulation(scene)
    sim.prepare()
    # the first steps carry the start-up transient of the pressure solve (up to its maximum
    # iterations while the pressure field builds up): measure after it
    for _ in range(warmup):
        sim.step()
    for key in sim.timings:
        sim.timings[key] = 0.0
    start = time.perf_counter()
    for _ in range(steps):
        sim.step()
    seconds = time.perf_counter() - start
    phase_ns = {f"{key}_ns_per_particle_step": 1e9 * value / (steps * sim.state.count)
                for key, value in sim.timings.items()}
    count = sim.state.count
    own = (sim.state.nbytes() + sum(a.nbytes for a in vars(sim.fluid_neighbors).values())
           + sum(a.nbytes for a in vars(sim.boundary_neighbors).values())
           + sum(a.nbytes for a in vars(sim.boundary).values())
           + sum(a.nbytes for a in sim._scratch.values()))
    return {
        "fluid_particles": count,
        "boundary_particles": sim.boundary.count,
        "ms_per_step": 1e3 * seconds / steps,
        "ns_per_particle_step": 1e9 * seconds / (steps * count),
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "peak_rss_bytes_per_particle": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        * 1024.0 / count,
        "array_bytes_per_particle": own / count,
        "pairs_per_particle": sim.fluid_neighbors.pair_count / count,
        "boundary_pairs_per_particle": sim.boundary_neighbors.pair_count / count,
        # the walls grow with the surface, the fluid with the volume: per fluid and boundary
        # particle the cost shows the algorithm, per fluid particle also the geometry
        "ns_per_total_particle_step": 1e9 * seconds / (steps * (count + sim.boundary.count)),
        **phase_ns,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--sizes", type=int, nargs="+", default=[39, 63, 100])
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.steps, args.warmup)))
        return
    rows = []
    for n in args.sizes:
        out = subprocess.run([sys.executable, __file__, "--child", str(n), "--steps",
                              str(args.steps), "--warmup", str(args.warmup)], check=True,
                             capture_output=True, text=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
        print(rows[-1], flush=True)
    base = rows[0]["ns_per_particle_step"]
    total_base = rows[0]["ns_per_total_particle_step"]
    print("| fluid particles | boundary particles | ms / step | ns / particle-step | relative | "
          "ns / (fluid + boundary) particle-step | relative | peak RSS MiB | "
          "peak RSS B / particle | array B / particle |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['fluid_particles']:,} | {r['boundary_particles']:,} | "
              f"{r['ms_per_step']:.0f} | "
              f"{r['ns_per_particle_step']:.0f} | {r['ns_per_particle_step'] / base:.2f} | "
              f"{r['ns_per_total_particle_step']:.0f} | "
              f"{r['ns_per_total_particle_step'] / total_base:.2f} | "
              f"{r['peak_rss_mib']:.0f} | {r['peak_rss_bytes_per_particle']:.0f} | "
              f"{r['array_bytes_per_particle']:.0f} |")
    print("\nns per fluid particle-step by phase:")
    for r in rows:
        print(f"  {r['fluid_particles']:,}: " + ", ".join(
            f"{key.split('_ns_')[0]} {value:.0f}" for key, value in r.items()
            if key.endswith("_ns_per_particle_step") and key != "ns_per_particle_step")
            + f"; pairs per particle {r['pairs_per_particle']:.1f} fluid, "
              f"{r['boundary_pairs_per_particle']:.1f} boundary")


if __name__ == "__main__":
    main()
