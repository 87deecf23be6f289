"""Volume maps against boundary particles on the benchmark dam break, and against SPlisHSPlasH
(whose DamBreakModel scene uses volume maps), in the same run.

    python benchmarks/volume_map_benchmark.py [--stop-at 1.0] [--max-steps N] [--skip-splash]

Three processes one after the other: multisph with the tank as boundary particles
(benchmarks/scenes/benchmark_dam_break_r0.0125.toml), multisph with the tank as a volume map
(benchmark_dam_break_map_r0.0125.toml) and SPlisHSPlasH on its own scene. Printed: the figures
of benchmarks/dam_break_benchmark.py for each, the ratios of their step times, the map's
precompute (a fresh cache folder, so it is computed, not loaded) and the time of the virtual
particles' query per step and per virtual particle.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "benchmarks" / "scenes"
sys.path.insert(0, str(ROOT / "benchmarks"))


def child(scene: Path, stop_at: float, max_steps: int | None) -> dict:
    """run_multisph of dam_break_benchmark, with the volume maps' figures."""
    import dam_break_benchmark as bench

    from multisph import Scene, Simulation

    started = time.perf_counter()
    sim = Simulation(Scene.from_toml(scene))
    setup = time.perf_counter() - started
    maps = sim.volume_maps
    grids = [{"nodes_stored": g.nodes, "lattice": [int(n) for n in g.shape],
              "mib": g.fields.nbytes / 2**20, "seconds": g.seconds, "cached": g.cached}
             for g in maps.grids]
    del sim
    figures = bench.run_multisph(scene, stop_at, max_steps)
    figures["setup_s"] = setup
    figures["maps"] = grids
    return figures


def run_child(scene: Path, stop_at: float, max_steps: int | None, cache: str) -> dict:
    cmd = [sys.executable, __file__, "--child", str(scene), "--stop-at", str(stop_at)]
    if max_steps:
        cmd += ["--max-steps", str(max_steps)]
    env = {**os.environ, "MULTISPH_CACHE": cache}
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-at", type=float, default=1.0)
    parser.add_argument("--max-steps", type=int, default=None)
    parser.add_argument("--skip-splash", action="store_true")
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.stop_at, args.max_steps)))
        return
    import dam_break_benchmark as bench

    results = {}
    with tempfile.TemporaryDirectory() as cache:
        results["particles"] = bench._round(0.0, run_child,
                                            SCENES / "benchmark_dam_break_r0.0125.toml",
                                            args.stop_at, args.max_steps, cache)
        results["volume map"] = bench._round(0.0, run_child,
                                             SCENES / "benchmark_dam_break_map_r0.0125.toml",
                                             args.stop_at, args.max_steps, cache)
    if not args.skip_splash:
        results["SPlisHSPlasH"] = bench._round(0.0, bench._peer, "0.0125", args.stop_at,
                                               args.max_steps)
    names = list(results)
    print(f"# {date.today()} {platform.node()} {platform.processor() or platform.machine()}")
    print("| figure | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for label, key, fmt in bench.ROWS:
        cells = []
        for name in names:
            r = results[name]
            value = r.get(key)
            if key == "mps" and r.get("particle_steps_per_s"):
                value = r["particle_steps_per_s"] / 1e6
            if key == "density_error_pct" and r.get("density_error_mean") is not None:
                value = 100.0 * r["density_error_mean"]
            cells.append(fmt.format(value) if value is not None else "-")
        print(f"| {label} | " + " | ".join(cells) + " |")
    mapped = results["volume map"]
    grid = mapped["maps"][0]
    print(f"\nmap: {grid['nodes_stored']:,} nodes stored of the lattice {grid['lattice']}, "
          f"{grid['mib']:.0f} MiB, precomputed in {grid['seconds']:.1f} s "
          f"(scene set-up {mapped['setup_s']:.1f} s)")
    if "virtual_per_step" in mapped:
        print(f"query: {mapped['map_query_ms']:.2f} ms / step for "
              f"{mapped['virtual_per_step']:,.0f} virtual particles "
              f"({1e6 * mapped['map_query_ms'] / 1e3 / mapped['virtual_per_step']:.2f} us each)")
    base = results["particles"]["ms_per_step"]
    print(f"ms / step volume map / particles: {mapped['ms_per_step'] / base:.2f}")
    if "SPlisHSPlasH" in results:
        peer = results["SPlisHSPlasH"]
        print("M particle-steps / s, multisph volume map / SPlisHSPlasH: "
              f"{mapped['particle_steps_per_s'] / peer['particle_steps_per_s']:.2f}")
    out = ROOT / "benchmarks" / "results" / "volume_map_r0.0125.json"
    out.write_text(json.dumps(results, indent=1, default=str))


if __name__ == "__main__":
    main()
