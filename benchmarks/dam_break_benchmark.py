"""Benchmark dam break: multisph against SPlisHSPlasH on the same scene, in the same run.

    python benchmarks/dam_break_benchmark.py [--radius 0.0125] [--stop-at 1.0] [--max-steps N]

The scene is SPlisHSPlasH's DamBreakModel (benchmarks/peers/README.md), as
benchmarks/scenes/benchmark_dam_break_r*.toml for multisph and the peers' JSON for SPlisHSPlasH.
Each
simulator runs in its own process (so peak memory is its own); figures count fluid particles
only and steps after the first.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
from datetime import date
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PEERS = ROOT / "benchmarks" / "peers" / "scenes"


DENSITY_SAMPLE_EVERY = 10
"""Every this many steps both runs sample the density error (outside the timed steps)."""


def compression_error(density, rest_density) -> float:
    """Mean over the particles of max(rho_i / rho0_i - 1, 0): the density error that DFSPH's
    tolerance (max_density_error, in percent) bounds, here of the summation densities that
    the step leaves for the next one. Both simulators report it, so their solves can be
    compared by what they achieve, not only by their iteration counts."""
    ratio = np.asarray(density, dtype=np.float64) / np.asarray(rest_density, dtype=np.float64)
    return float(np.mean(np.maximum(ratio - 1.0, 0.0))) if ratio.size else 0.0


def run_multisph(scene_path: Path, stop_at: float, max_steps: int | None) -> dict:
    """Run multisph in this process and return its figures."""
    import numpy as np

    from multisph import Scene, Simulation

    sim = Simulation(Scene.from_toml(scene_path))
    sim.prepare()
    sim.step()  # the first step includes compilation; it is not counted
    for key in sim.timings:
        sim.timings[key] = 0.0
    sim.volume_maps.query_seconds, sim.volume_maps.queries = 0.0, 0
    steps, pressure_it, divergence_it, particle_steps = 0, 0, 0, 0
    density_errors = []
    sampling = 0.0
    start = time.perf_counter()
    while sim.time < stop_at and (max_steps is None or steps < max_steps):
        particle_steps += sim.state.count  # the particles this step moves (emitters add)
        info = sim.step()
        steps += 1
        pressure_it += info["pressure_iterations"]
        divergence_it += info["divergence_iterations"]
        if (steps + 1) % DENSITY_SAMPLE_EVERY == 0:  # SPlisHSPlasH's steps count the first
            t0 = time.perf_counter()
            density_errors.append(compression_error(sim.state.density, sim.state.rest_density))
            sampling += time.perf_counter() - t0
    seconds = time.perf_counter() - start - sampling
    n = sim.state.count
    t = sim.timings
    return {
        "simulator": "multisph",
        "fluid_particles": n,
        "steps": steps,
        "simulated_time": sim.time,
        "ms_per_step": 1e3 * seconds / steps,
        "particle_steps_per_s": particle_steps / seconds,
        "neighbor_ms": 1e3 * t["neighbors"] / steps,
        "pressure_ms": 1e3 * t["pressure"] / steps,
        "divergence_ms": 1e3 * t["divergence"] / steps,
        "rest_ms": 1e3 * (seconds - t["neighbors"] - t["pressure"] - t["divergence"]) / steps,
        "mean_pressure_iterations": pressure_it / steps,
        "mean_divergence_iterations": divergence_it / steps,
        "density_error_mean": float(np.mean(density_errors)) if density_errors else None,
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "bytes_per_particle_state": sim.state.nbytes() / n,
        "neighbor_pairs_per_particle": sim.fluid_neighbors.pair_count / n,
        "removed": sim.removed_count,
        # particles outside the container at the end (leaked through a wall)
        "outside_container": int(sum(
            np.any((sim.state.position < np.array(b["min"]))
                   | (sim.state.position > np.array(b["max"])), axis=1).sum()
            for b in sim.scene.settings["boundaries"] if b["type"] == "box")),
        "max_speed": float(np.max(np.linalg.norm(sim.state.velocity, axis=1))),
        # volume maps (multisph.boundary.maps): their query's time and virtual particles
        **({"map_query_ms": 1e3 * sim.volume_maps.query_seconds / steps,
            "virtual_per_step": sim.volume_maps.queries / steps} if sim.volume_maps else {}),
    }


def _child(scene: Path, stop_at: float, max_steps: int | None) -> dict:
    cmd = [sys.executable, __file__, "--child", str(scene), "--stop-at", str(stop_at)]
    if max_steps:
        cmd += ["--max-steps", str(max_steps)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


ROWS = [
    ("fluid particles", "fluid_particles", "{:,}"),
    ("steps", "steps", "{}"),
    ("ms / step", "ms_per_step", "{:.1f}"),
    ("M particle-steps / s", "mps", "{:.3f}"),
    ("neighbour search ms", "neighbor_ms", "{:.1f}"),
    ("pressure solve ms", "pressure_ms", "{:.1f}"),
    ("divergence solve ms", "divergence_ms", "{:.1f}"),
    ("rest ms", "rest_ms", "{:.1f}"),
    ("mean pressure iterations", "mean_pressure_iterations", "{:.2f}"),
    ("mean divergence iterations", "mean_divergence_iterations", "{:.2f}"),
    ("pressure ms / iteration", "pressure_ms_per_iteration", "{:.2f}"),
    ("divergence ms / iteration", "divergence_ms_per_iteration", "{:.2f}"),
    ("mean density error % (every 10th step)", "density_error_pct", "{:.4f}"),
    ("peak memory MiB", "peak_rss_mib", "{:.0f}"),
    ("other processes' share of the cores %", "others_percent", "{:.0f}"),
]


def _round(wait_s: float, run, *args) -> dict:
    """One simulator's run, with the share of the cores that other processes used during it
    (after waiting up to ``wait_s`` for a quiet moment)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from _machine import OtherLoad, wait_for_quiet

    waited = wait_for_quiet(wait_s) if wait_s > 0 else 0.0
    others = OtherLoad().start()
    r = run(*args)
    r["others_percent"] = 100.0 * others.stop()
    r["waited_for_quiet_s"] = waited
    for phase, iterations in (("pressure", "mean_pressure_iterations"),
                              ("divergence", "mean_divergence_iterations")):
        if r.get(f"{phase}_ms") is not None and r.get(iterations):
            r[f"{phase}_ms_per_iteration"] = r[f"{phase}_ms"] / r[iterations]
    return r


def _peer(radius: str, stop_at: float, max_steps: int | None) -> dict:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from _splishsplash_runner import run_splishsplash

    peer = run_splishsplash(PEERS / f"DamBreakModel_DFSPH_r{radius}.json", stop_at, max_steps)
    return peer_figures(peer)


def peer_figures(peer: dict) -> dict:
    """SPlisHSPlasH's figures (from _splishsplash_runner) under the names of run_multisph."""
    return {
        "simulator": "SPlisHSPlasH",
        "fluid_particles": peer.get("fluid_particles"),
        "steps": peer.get("steps"),
        "simulated_time": peer.get("sim_time_s"),
        "ms_per_step": peer.get("ms_per_step"),
        "particle_steps_per_s": peer.get("fluid_particle_steps_per_s"),
        "neighbor_ms": peer.get("neighbour_search_ms"),
        "pressure_ms": peer.get("pressure_solve_ms"),
        "divergence_ms": peer.get("divergence_solve_ms"),
        "rest_ms": peer.get("rest_ms"),
        "mean_pressure_iterations": peer.get("pressure_iterations_mean"),
        "mean_divergence_iterations": peer.get("divergence_iterations_mean"),
        "density_error_mean": peer.get("density_error_mean"),
        "peak_rss_mib": peer.get("peak_rss_mib"),
        "raw": peer,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radius", default="0.0125", choices=["0.0125", "0.01"])
    parser.add_argument("--stop-at", type=float, default=1.0)
    parser.add_argument("--max-steps", type=int, default=None)
    parser.add_argument("--repeat", type=int, default=1,
                        help="alternate the two simulators this many times (the machine is "
                             "shared: each round gives a ratio, the median is reported)")
    parser.add_argument("--skip-splash", action="store_true")
    parser.add_argument("--wait-quiet", type=float, default=0.0,
                        help="wait up to this many seconds for a quiet machine before each run")
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(run_multisph(args.child, args.stop_at, args.max_steps)))
        return
    scene = ROOT / "benchmarks" / "scenes" / f"benchmark_dam_break_r{args.radius}.toml"
    rounds = []
    for _ in range(args.repeat):
        pair = [_round(args.wait_quiet, _child, scene, args.stop_at, args.max_steps)]
        if not args.skip_splash:
            pair.append(_round(args.wait_quiet, _peer, args.radius, args.stop_at,
                               args.max_steps))
        rounds.append(pair)
    ratios = [p[0]["particle_steps_per_s"] / p[1]["particle_steps_per_s"]
              for p in rounds if len(p) == 2 and p[1]["particle_steps_per_s"]]
    # the round whose ratio is the median (the first round without a peer)
    median_round = rounds[int(np.argsort(ratios)[len(ratios) // 2])] if ratios else rounds[0]
    results = median_round
    print(f"# DamBreakModel r = {args.radius}, to t = {args.stop_at} s"
          f"{'' if args.max_steps is None else f' or {args.max_steps} steps'}; "
          f"{date.today()}, {platform.node()}, {platform.processor() or platform.machine()}"
          f"; round with the median ratio of {len(rounds)}")
    print("| figure | " + " | ".join(r["simulator"] for r in results) + " |")
    print("|---|" + "---|" * len(results))
    for r in results:
        r["mps"] = (r["particle_steps_per_s"] or 0.0) / 1e6
        error = r.get("density_error_mean")
        r["density_error_pct"] = None if error is None else 100.0 * error
    for label, key, fmt in ROWS:
        cells = [fmt.format(r[key]) if r.get(key) is not None else "n/a" for r in results]
        print(f"| {label} | " + " | ".join(cells) + " |")
    if ratios:
        print("\nratio multisph / SPlisHSPlasH particle-steps per second, per round: "
              + ", ".join(f"{r:.2f}" for r in ratios)
              + f"; median {float(np.median(ratios)):.2f}")
        print("other processes' share of the cores per round (multisph / SPlisHSPlasH) %: "
              + ", ".join("/".join(f"{r.get('others_percent', 0):.0f}" for r in p)
                          for p in rounds))
    out = ROOT / "benchmarks" / "results"
    out.mkdir(exist_ok=True)
    (out / f"dam_break_r{args.radius}.json").write_text(json.dumps(rounds, indent=1, default=str))


if __name__ == "__main__":
    main()
