"""Cost of the density-contrast formulation with two phases against a single-phase step.

    python benchmarks/contrast_overhead.py [--radius 0.0125] [--steps 200] [--rounds 3]
        [--chunk 10] [--second-density 500] [--wait-quiet SECONDS]

The scene is the single-phase benchmark dam break
(benchmarks/scenes/benchmark_dam_break_r0.0125.toml;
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

Every round makes a fresh Simulation of each variant in this process (the kernels are compiled
once, before the first round) and steps them in turn, --chunk steps each (rotating who goes
first), so that the load of other processes on this shared machine hits all of them alike; each
chunk records the share of the cores other processes used meanwhile (/proc/stat), and a chunk is
"quiet" when that share stays under 10 % in all of its runs. Per chunk and per run: wall
ms per step, the phase times of Simulation.timings, and the time per solver iteration
(pressure-solve time / pressure iterations): the two-phase flow differs, so its iteration counts
may, and the per-iteration figure compares the work of equal iterations. A solve of n
iterations makes 2 n + 1 passes (a residual and a pressure acceleration per iteration, and the
warm start), so the time per pass, solve time / (2 n + 1), is given too: with fewer iterations
the fixed pass weighs more per iteration. A fourth variant, ``two_phase_hu_adams``, is
``two_phase`` with Hu & Adams' density-weighted pair pressure
(``[multiphase] interface_pressure = "hu_adams2006"``); its cost against ``two_phase`` is
printed last. The overheads
two_phase / single (and two_phase / standard) are given as the median of the per-chunk ratios
over the quiet chunks (the headline figure, against the target of 5 %), the ratio of the sums
over those chunks, and the median of the per-round ratios of the whole runs. The figures go to
benchmarks/results/contrast_overhead_r<radius>.json.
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
VARIANTS = ("single", "two_phase", "standard", "two_phase_hu_adams")


def scene_dicts(radius: float, second_density: float) -> dict[str, dict]:
    """The variants of the benchmark dam break as scene dicts."""
    path = ROOT / "benchmarks" / "scenes" / "benchmark_dam_break_r0.0125.toml"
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

    hu = copy.deepcopy(two)
    hu["name"] = f"contrast_overhead_two_phase_hu_adams_r{radius}"
    hu["multiphase"]["interface_pressure"] = "hu_adams2006"
    return {"single": single, "two_phase": two, "standard": standard, "two_phase_hu_adams": hu}


class Run:
    """One variant's fresh simulation, stepped chunk by chunk; keeps the figures of each chunk.

    The first step (one-off costs: first neighbour lists, page faults) is not counted.
    """

    def __init__(self, scene_dict: dict) -> None:
        from multisph import Scene, Simulation

        self.materials = len(scene_dict["materials"])
        self.sim = Simulation(Scene.from_dict(copy.deepcopy(scene_dict),
                                              source=scene_dict["name"]))
        self.sim.prepare()
        self.sim.step()
        self.chunks: list[dict] = []

    def advance(self, steps: int) -> dict:
        """``steps`` timed steps; returns (and keeps) their figures."""
        sim = self.sim
        before = dict(sim.timings)
        others = OtherLoad().start()
        pressure_it = divergence_it = 0
        step_ms = []
        for _ in range(steps):
            start = time.perf_counter()
            info = sim.step()
            step_ms.append(1e3 * (time.perf_counter() - start))
            pressure_it += info["pressure_iterations"]
            divergence_it += info["divergence_iterations"]
        chunk = {
            "steps": steps,
            "seconds": sum(step_ms) / 1e3,
            "step_ms": step_ms,
            "timings": {k: sim.timings[k] - before[k] for k in sim.timings},
            "pressure_iterations": pressure_it,
            "divergence_iterations": divergence_it,
            "others_cpu_share": others.stop(),
            "time": sim.time,
        }
        self.chunks.append(chunk)
        return chunk

    def result(self, chunks: list[dict] | None = None) -> dict:
        """Figures over ``chunks`` (default: all of them)."""
        chunks = self.chunks if chunks is None else chunks
        return figures(chunks) | {
            "fluid_particles": self.sim.state.count,
            "particles_per_material": np.bincount(self.sim.state.material,
                                                  minlength=self.materials).tolist(),
            "simulated_time": self.sim.time,
            "removed": self.sim.removed_count,
        }


def figures(chunks: list[dict]) -> dict:
    """Per-step and per-iteration figures summed over some chunks."""
    steps = sum(c["steps"] for c in chunks)
    seconds = sum(c["seconds"] for c in chunks)
    t = {k: sum(c["timings"][k] for c in chunks) for k in chunks[0]["timings"]}
    pressure_it = sum(c["pressure_iterations"] for c in chunks)
    divergence_it = sum(c["divergence_iterations"] for c in chunks)
    return {
        "steps": steps,
        "ms_per_step": 1e3 * seconds / steps,
        "median_step_ms": float(np.median([ms for c in chunks for ms in c["step_ms"]])),
        "neighbor_ms": 1e3 * t["neighbors"] / steps,
        "pressure_ms": 1e3 * t["pressure"] / steps,
        "divergence_ms": 1e3 * t["divergence"] / steps,
        "other_ms": 1e3 * t["other"] / steps,
        "rest_ms": 1e3 * (seconds - t["neighbors"] - t["pressure"] - t["divergence"]) / steps,
        "mean_pressure_iterations": pressure_it / steps,
        "mean_divergence_iterations": divergence_it / steps,
        "pressure_ms_per_iteration": 1e3 * t["pressure"] / max(pressure_it, 1),
        "divergence_ms_per_iteration": 1e3 * t["divergence"] / max(divergence_it, 1),
        # a solve of n iterations makes 2 n + 1 passes over the pairs (n residuals, n pressure
        # accelerations and the warm start): the work per pass
        "pressure_ms_per_pass": 1e3 * t["pressure"] / (2 * pressure_it + steps),
        "divergence_ms_per_pass": 1e3 * t["divergence"] / (2 * divergence_it + steps),
        "others_cpu_share": float(np.mean([c["others_cpu_share"] for c in chunks])),
    }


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
    ("pressure ms / pass (2 n + 1 per solve)", "pressure_ms_per_pass", "{:.2f}"),
    ("divergence ms / pass (2 n + 1 per solve)", "divergence_ms_per_pass", "{:.2f}"),
]
OVERHEADS = [
    ("per step", "ms_per_step"),
    ("per pressure iteration", "pressure_ms_per_iteration"),
    ("per divergence iteration", "divergence_ms_per_iteration"),
    ("per pressure pass (2 n + 1 per solve)", "pressure_ms_per_pass"),
    ("per divergence pass (2 n + 1 per solve)", "divergence_ms_per_pass"),
    ("neighbour search per step", "neighbor_ms"),
]


def _percent(b: dict, a: dict, key: str) -> float:
    return 100.0 * (b[key] / a[key] - 1.0)


def _table(results: dict[str, dict]) -> None:
    print("| figure | " + " | ".join(VARIANTS) + " |")
    print("|---|" + "---|" * len(VARIANTS))
    for label, key, fmt in ROWS:
        cells = [fmt.format(results[n][key]) if key in results[n] else "n/a" for n in VARIANTS]
        print(f"| {label} | " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radius", type=float, default=0.0125)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--chunk", type=int, default=10,
                        help="steps each variant makes before the next one's turn")
    parser.add_argument("--second-density", type=float, default=500.0)
    parser.add_argument("--wait-quiet", type=float, default=0.0, metavar="SECONDS",
                        help="before each chunk of the variants wait up to this long for "
                             "other processes to use under 10 %% of the cores")
    parser.add_argument("--output", type=Path, default=None)
    args = parser.parse_args()
    scenes = scene_dicts(args.radius, args.second_density)
    load_start = os.getloadavg()
    print(f"# contrast overhead, benchmark dam break r = {args.radius}, {args.steps} steps after "
          f"a warm-up step, {args.rounds} rounds, the variants alternating every {args.chunk} "
          f"steps; second rest density {args.second_density}; {date.today()}, "
          f"{platform.node()}, {os.cpu_count()} cores; load average (1 min) at the start "
          f"{load_start[0]:.2f}", flush=True)
    for name in VARIANTS:  # compile every kernel once, outside the timed rounds
        Run(scenes[name]).advance(1)
    gc.collect()
    runs: dict[str, list[dict]] = {name: [] for name in VARIANTS}
    triples: list[dict[str, dict]] = []  # the variants' figures of one chunk
    sizes = [args.chunk] * (args.steps // args.chunk) + [args.steps % args.chunk] * bool(
        args.steps % args.chunk)
    for i in range(args.rounds):
        load_before = os.getloadavg()
        active = {name: Run(scenes[name]) for name in VARIANTS}
        for c, size in enumerate(sizes):
            if args.wait_quiet > 0:
                wait_for_quiet(args.wait_quiet)
            shift = (i + c) % len(VARIANTS)
            order = VARIANTS[shift:] + VARIANTS[:shift]  # rotate who goes first
            triple = {name: active[name].advance(size) for name in order}
            triples.append({"round": i, "chunk": c} | triple)
        for name in VARIANTS:
            r = active[name].result()
            r["load_before"], r["load_after"] = load_before, os.getloadavg()
            runs[name].append(r)
            print(f"round {i + 1} {name:9s}: {r['ms_per_step']:6.1f} ms/step, "
                  f"{r['pressure_ms_per_iteration']:.2f} ms/pressure iteration "
                  f"({r['mean_pressure_iterations']:.2f} it/step), t = "
                  f"{r['simulated_time']:.3f} s, load {load_before[0]:.2f} -> "
                  f"{r['load_after'][0]:.2f}, other processes used "
                  f"{100 * r['others_cpu_share']:.0f} % of the cores", flush=True)
        del active
        gc.collect()
    load_end = os.getloadavg()
    print(f"\nload average (1 min) at the end {load_end[0]:.2f}")
    quiet = [t for t in triples if max(t[n]["others_cpu_share"] for n in VARIANTS) < QUIET]
    used = quiet or triples
    which = (f"the {len(quiet)} quiet chunks (of {len(triples)})" if quiet
             else f"all {len(triples)} chunks (none quiet)")
    print(f"(a chunk is quiet when other processes used under {100 * QUIET:.0f} % of the cores "
          "during each of its runs)\n")

    print(f"## Sum over {which}")
    totals = {n: figures([t[n] for t in used]) for n in VARIANTS}
    _table(totals)
    print(f"\n## Median over the {args.rounds} rounds of the whole runs (all chunks)")
    medians = {n: {key: float(np.median([r[key] for r in runs[n]])) for _, key, _ in ROWS}
               for n in VARIANTS}
    _table(medians)

    overheads: dict[str, dict] = {"quiet_chunks": len(quiet), "chunks": len(triples)}
    print("\n## Overhead of two_phase (density contrast): vs single (density contrast, one "
          "phase) / vs standard (standard formulation, one phase)")
    print(f"| figure | median of the per-chunk ratios ({which}) | ratio of the sums over them "
          "| median of the per-round ratios (whole runs) |")
    print("|---|---|---|---|")
    for label, key in OVERHEADS:
        row = {}
        for base in ("single", "standard"):
            per_chunk = []
            for t in used:
                a, b = figures([t[base]]), figures([t["two_phase"]])
                per_chunk.append(_percent(b, a, key))
            row[base] = {
                "median_chunk_percent": float(np.median(per_chunk)),
                "sum_percent": _percent(totals["two_phase"], totals[base], key),
                "per_round_percent": [_percent(b, a, key) for a, b in
                                      zip(runs[base], runs["two_phase"], strict=True)],
            }
        overheads[key] = row
        cells = [" / ".join(f"{row[b][k]:+.1f} %" for b in ("single", "standard"))
                 for k in ("median_chunk_percent", "sum_percent")]
        rounds = " / ".join(f"{float(np.median(row[b]['per_round_percent'])):+.1f} % ("
                            + ", ".join(f"{x:+.1f}" for x in row[b]["per_round_percent"]) + ")"
                            for b in ("single", "standard"))
        print(f"| {label} | {cells[0]} | {cells[1]} | {rounds} |")
    print("\n## two_phase_hu_adams against two_phase (median of the per-chunk ratios over "
          f"{which} / ratio of the sums)")
    for label, key in OVERHEADS:
        per_chunk = [_percent(figures([t["two_phase_hu_adams"]]), figures([t["two_phase"]]),
                              key) for t in used]
        hu = {"median_chunk_percent": float(np.median(per_chunk)),
              "sum_percent": _percent(totals["two_phase_hu_adams"], totals["two_phase"], key)}
        overheads.setdefault("hu_adams_vs_two_phase", {})[key] = hu
        print(f"| {label} | {hu['median_chunk_percent']:+.1f} % | {hu['sum_percent']:+.1f} % |")
    step = overheads["ms_per_step"]["single"]["median_chunk_percent"]
    iteration = overheads["pressure_ms_per_iteration"]["single"]["median_chunk_percent"]
    verdict = "met" if step <= TARGET_PERCENT else "MISSED"
    print(f"\ntarget: a two-phase density_contrast step costs at most {TARGET_PERCENT:.0f} % more "
          f"than a single-phase step: {step:+.1f} % per step, {iteration:+.1f} % per pressure "
          f"iteration (medians of the per-chunk ratios over {which}) -> {verdict}")
    out = args.output or ROOT / "benchmarks" / "results" / f"contrast_overhead_r{args.radius}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({
        "radius": args.radius, "steps": args.steps, "rounds": args.rounds, "chunk": args.chunk,
        "second_density": args.second_density, "date": str(date.today()),
        "cpu_count": os.cpu_count(), "load_start": load_start, "load_end": load_end,
        "quiet_share": QUIET, "target_percent": TARGET_PERCENT, "overheads": overheads,
        "totals_over_used_chunks": totals, "runs": runs, "chunks": triples,
        "scenes": scenes}, indent=1))
    print(f"written: {out}")


if __name__ == "__main__":
    main()
