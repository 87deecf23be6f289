"""Cost of the density-contrast formulation with two phases against a single-phase step.

    python benchmarks/contrast_overhead.py [--radius 0.0125] [--steps 200] [--rounds 3]
        [--second-density 500]

The scene is the single-phase benchmark dam break (examples/benchmark_dam_break_r0.0125.toml;
another --radius, e.g. 0.02 for a quick check, edits its particle radius). Three variants run
for the same number of steps, each from t = 0 after one untimed warm-up step:

* ``single``: the scene as it is (one phase; the default formulation, density contrast);
* ``two_phase``: the left half of the water block (x below the block's middle, on a lattice
  line) becomes a second fluid of rest density --second-density, mass rho0 V with the same
  particle volume V, formulation density contrast. The block is split into two fluid blocks of
  the scene: a light column next to the wall and the heavy water in front of it, so the run is
  a physically meaningful two-fluid dam break, and the particle count and lattice are those of
  the single-phase run;
* ``standard``: the single-phase scene with the standard formulation (mass-weighted sums).

The rounds alternate the variants (rotating their order), each run in a fresh Simulation in
this process (the kernels are compiled once, before the first round). Per run: wall ms per step
and the phase times of Simulation.timings, and the time per solver iteration (pressure-solve
time / pressure iterations): the two-phase flow differs, so its iteration counts may, and the
per-iteration figure compares the work of equal iterations. The overheads are the medians over
the rounds of the per-round ratios two_phase / single (and two_phase / standard), against the
target of 5 %. The figures go to benchmarks/results/contrast_overhead_r<radius>.json.
"""

from __future__ import annotations

import argparse
import copy
import gc
import json
import os
import platform
import sys
import time
import tomllib
from datetime import date
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from double_dam_break_benchmark import QUIET, OtherLoad, wait_for_quiet  # noqa: E402

TARGET_PERCENT = 5.0
VARIANTS = ("single", "two_phase", "standard")


def scene_dicts(radius: float, second_density: float) -> dict[str, dict]:
    """The three variants of the benchmark dam break as scene dicts."""
    path = ROOT / "examples" / "benchmark_dam_break_r0.0125.toml"
    base = tomllib.loads(path.read_text(encoding="utf-8"))
    base["simulation"]["particle_radius"] = radius
    base.setdefault("multiphase", {})["formulation"] = "density_contrast"
    (block,) = base["fluid_blocks"]
    spacing = 2.0 * radius
    # the lattice of the block as multisph fills it (scene.block_counts): whole spacings
    counts = np.floor((np.array(block["max"]) - np.array(block["min"])) / spacing + 1e-6)
    block["max"] = [lo + n * spacing for lo, n in zip(block["min"], counts, strict=True)]
    single = copy.deepcopy(base)
    single["name"] = f"contrast_overhead_single_r{radius}"

    two = copy.deepcopy(base)
    two["name"] = f"contrast_overhead_two_phase_r{radius}"
    water = two["materials"][0]
    two["materials"].append({"name": "light", "density": float(second_density),
                             "viscosity": water.get("viscosity", 0.0)})
    left = copy.deepcopy(block)
    right = copy.deepcopy(block)
    # split on the lattice line nearest to the middle: floor(n / 2) columns are light
    split = block["min"][0] + (counts[0] // 2) * spacing
    left["material"], left["max"][0] = "light", split
    right["min"][0] = split
    two["fluid_blocks"] = [left, right]

    standard = copy.deepcopy(base)
    standard["name"] = f"contrast_overhead_standard_r{radius}"
    standard["multiphase"]["formulation"] = "standard"
    return {"single": single, "two_phase": two, "standard": standard}


def run_variant(scene_dict: dict, steps: int, wait_s: float = 0.0) -> dict:
    """One fresh run: a warm-up step, then ``steps`` timed steps."""
    from multisph import Scene, Simulation

    sim = Simulation(Scene.from_dict(copy.deepcopy(scene_dict), source=scene_dict["name"]))
    sim.prepare()
    sim.step()  # first step: one-off costs (first neighbour lists, page faults), not counted
    for key in sim.timings:
        sim.timings[key] = 0.0
    waited = wait_for_quiet(wait_s) if wait_s > 0 else 0.0
    load_before = os.getloadavg()
    others = OtherLoad().start()
    pressure_it = divergence_it = 0
    step_ms = []
    for _ in range(steps):
        start = time.perf_counter()
        info = sim.step()
        step_ms.append(1e3 * (time.perf_counter() - start))
        pressure_it += info["pressure_iterations"]
        divergence_it += info["divergence_iterations"]
    others_share = others.stop()
    seconds = sum(step_ms) / 1e3
    t = sim.timings
    materials = np.bincount(sim.state.material, minlength=len(scene_dict["materials"]))
    result = {
        "fluid_particles": sim.state.count,
        "particles_per_material": materials.tolist(),
        "steps": steps,
        "simulated_time": sim.time,
        "ms_per_step": 1e3 * seconds / steps,
        "median_step_ms": float(np.median(step_ms)),
        "neighbor_ms": 1e3 * t["neighbors"] / steps,
        "pressure_ms": 1e3 * t["pressure"] / steps,
        "divergence_ms": 1e3 * t["divergence"] / steps,
        "other_ms": 1e3 * t["other"] / steps,
        "rest_ms": 1e3 * (seconds - t["neighbors"] - t["pressure"] - t["divergence"]) / steps,
        "mean_pressure_iterations": pressure_it / steps,
        "mean_divergence_iterations": divergence_it / steps,
        "pressure_ms_per_iteration": 1e3 * t["pressure"] / max(pressure_it, 1),
        "divergence_ms_per_iteration": 1e3 * t["divergence"] / max(divergence_it, 1),
        "removed": sim.removed_count,
        "others_cpu_share": others_share,
        "waited_for_quiet_s": waited,
        "load_before": load_before,
        "load_after": os.getloadavg(),
    }
    del sim
    gc.collect()
    return result


ROWS = [
    ("fluid particles", "fluid_particles", "{:,.0f}"),
    ("simulated time s", "simulated_time", "{:.3f}"),
    ("ms / step", "ms_per_step", "{:.1f}"),
    ("median step ms", "median_step_ms", "{:.1f}"),
    ("neighbour search ms", "neighbor_ms", "{:.1f}"),
    ("pressure solve ms", "pressure_ms", "{:.1f}"),
    ("divergence solve ms", "divergence_ms", "{:.1f}"),
    ("rest ms", "rest_ms", "{:.1f}"),
    ("mean pressure iterations", "mean_pressure_iterations", "{:.2f}"),
    ("mean divergence iterations", "mean_divergence_iterations", "{:.2f}"),
    ("pressure ms / iteration", "pressure_ms_per_iteration", "{:.2f}"),
    ("divergence ms / iteration", "divergence_ms_per_iteration", "{:.2f}"),
]
OVERHEADS = [
    ("per step", "ms_per_step"),
    ("per pressure iteration", "pressure_ms_per_iteration"),
    ("per divergence iteration", "divergence_ms_per_iteration"),
    ("neighbour search per step", "neighbor_ms"),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radius", type=float, default=0.0125)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--second-density", type=float, default=500.0)
    parser.add_argument("--wait-quiet", type=float, default=0.0, metavar="SECONDS",
                        help="before each run wait up to this long for other processes to "
                             "use under 10 %% of the cores")
    parser.add_argument("--output", type=Path, default=None)
    args = parser.parse_args()
    scenes = scene_dicts(args.radius, args.second_density)
    load_start = os.getloadavg()
    print(f"# contrast overhead, benchmark dam break r = {args.radius}, {args.steps} steps after "
          f"a warm-up step, {args.rounds} rounds; second rest density {args.second_density}; "
          f"{date.today()}, {platform.node()}, {os.cpu_count()} cores; "
          f"load average (1 min) at the start {load_start[0]:.2f}", flush=True)
    for name in VARIANTS:  # compile every kernel once, outside the timed rounds
        run_variant(scenes[name], 1)
    runs: dict[str, list[dict]] = {name: [] for name in VARIANTS}
    for i in range(args.rounds):
        order = VARIANTS[i % 3:] + VARIANTS[:i % 3]  # rotate who runs first
        for name in order:
            r = run_variant(scenes[name], args.steps, args.wait_quiet)
            runs[name].append(r)
            print(f"round {i + 1} {name:9s}: {r['ms_per_step']:6.1f} ms/step, "
                  f"{r['pressure_ms_per_iteration']:.2f} ms/pressure iteration "
                  f"({r['mean_pressure_iterations']:.2f} it/step), t = "
                  f"{r['simulated_time']:.3f} s, load {r['load_before'][0]:.2f} -> "
                  f"{r['load_after'][0]:.2f}, other processes used "
                  f"{100 * r['others_cpu_share']:.0f} % of the cores", flush=True)
    load_end = os.getloadavg()
    print(f"\nload average (1 min) at the end {load_end[0]:.2f}\n")
    quiet = [i for i in range(args.rounds)
             if max(runs[n][i]["others_cpu_share"] for n in VARIANTS) < QUIET]
    used = quiet or list(range(args.rounds))
    which = f"the {len(used)} quiet rounds" if quiet else f"all {len(used)} rounds (none quiet)"
    print(f"## Median over {which} (quiet: other processes used under {100 * QUIET:.0f} % of "
          "the cores during all three runs of the round)")
    print("| figure | " + " | ".join(VARIANTS) + " |")
    print("|---|" + "---|" * len(VARIANTS))
    for label, key, fmt in ROWS:
        cells = [fmt.format(float(np.median([runs[n][i][key] for i in used])))
                 for n in VARIANTS]
        print(f"| {label} | " + " | ".join(cells) + " |")
    overheads: dict[str, dict] = {"rounds_used": used}
    print(f"\n## Overhead of two_phase (density contrast), median of the per-round ratios over "
          f"{which}; per round: every round")
    print("| figure | vs single (density contrast) | vs standard (single phase) | per round (%) |")
    print("|---|---|---|---|")
    for label, key in OVERHEADS:
        per = {}
        for base in ("single", "standard"):
            per[base] = [100.0 * (b[key] / a[key] - 1.0)
                         for a, b in zip(runs[base], runs["two_phase"], strict=True)]
        med = {base: float(np.median([v[i] for i in used])) for base, v in per.items()}
        overheads[key] = {"per_round_percent": per, "median_percent": med}
        rounds = "; ".join(f"{b}: " + ", ".join(f"{x:+.1f}" for x in per[b]) for b in per)
        print(f"| {label} | {med['single']:+.1f} % | {med['standard']:+.1f} % | {rounds} |")
    step = overheads["ms_per_step"]["median_percent"]["single"]
    iteration = overheads["pressure_ms_per_iteration"]["median_percent"]["single"]
    verdict = "met" if step <= TARGET_PERCENT else "MISSED"
    print(f"\ntarget: a two-phase density_contrast step costs at most {TARGET_PERCENT:.0f} % more "
          f"than a single-phase step: {step:+.1f} % per step, {iteration:+.1f} % per pressure "
          f"iteration -> {verdict}")
    out = args.output or ROOT / "benchmarks" / "results" / f"contrast_overhead_r{args.radius}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({
        "radius": args.radius, "steps": args.steps, "rounds": args.rounds,
        "second_density": args.second_density, "date": str(date.today()),
        "cpu_count": os.cpu_count(), "load_start": load_start, "load_end": load_end,
        "target_percent": TARGET_PERCENT, "overheads": overheads, "runs": runs,
        "scenes": scenes}, indent=1))
    print(f"written: {out}")


if __name__ == "__main__":
    main()
