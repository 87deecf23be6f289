"""Three-fluid double dam break: multisph against SPlisHSPlasH on the same scene, in the same run.

    python benchmarks/double_dam_break_benchmark.py [--stop-at 1.0] [--repeat N] [--max-steps N]

The scene is SPlisHSPlasH's DoubleDamBreakMultiPhase as it ships (``--variant emitter``, the
default: two fluids start as blocks, the third enters through an emitter) or its blocks variant
(``--variant blocks``: the third fluid starts as a block): examples/double_dam_break_3d.toml or
examples/double_dam_break_blocks_3d.toml for multisph (density contrast formulation) and
benchmarks/peers/scenes/DoubleDamBreakMultiPhase.json or ..._blocks.json for SPlisHSPlasH. Both
fill the blocks with the same particles at the same positions (8,112 plus the emitted rows, or
8,596). Particle-steps sum each step's particle count, as the counts grow with the emitter. Each
simulator runs in its own process (so peak memory is its own); the rounds alternate the order of
the two. Figures count fluid particles only and steps after the first; the load average of the
machine is recorded before and after every run. The per-round figures and ratios go to
benchmarks/results/double_dam_break.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from datetime import date, datetime
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _splishsplash_runner import run_splishsplash  # noqa: E402
from dam_break_benchmark import PEERS, ROOT, ROWS, _child, _round, peer_figures  # noqa: E402

QUIET = 0.1  # a run is "quiet" when other processes used under 10 % of the cores
# variant: (multisph scene, SPlisHSPlasH scene)
VARIANTS = {
    "emitter": (ROOT / "examples" / "double_dam_break_3d.toml",
                PEERS / "DoubleDamBreakMultiPhase.json"),
    "blocks": (ROOT / "examples" / "double_dam_break_blocks_3d.toml",
               PEERS / "DoubleDamBreakMultiPhase_blocks.json"),
}

EXTRA_ROWS = [
    ("simulated time s", "simulated_time", "{:.3f}"),
    ("wall s to the end (steps after the first)", "wall_s", "{:.1f}"),
    ("particles outside the box at the end", "outside_container", "{}"),
    ("particles removed", "removed", "{}"),
]


def _peer(peer_scene: Path, stop_at: float, max_steps: int | None) -> dict:
    """SPlisHSPlasH's figures under the names of dam_break_benchmark.run_multisph."""
    return peer_figures(run_splishsplash(peer_scene, stop_at, max_steps))


def _derived(r: dict) -> dict:
    """Figures both simulators get from the common ones."""
    steps = r.get("steps") or 0
    # multisph counts the steps after the first; SPlisHSPlasH's count includes the first
    timed = steps if r["simulator"] == "multisph" else steps - 1
    r["mps"] = (r.get("particle_steps_per_s") or 0.0) / 1e6
    error = r.get("density_error_mean")
    r["density_error_pct"] = None if error is None else 100.0 * error
    if r.get("ms_per_step") is not None:
        r["wall_s"] = r["ms_per_step"] * timed / 1e3
    return r


def _timed(wait_s: float, run, *args) -> dict:
    """One run with its machine state (:func:`dam_break_benchmark._round`) and load averages."""
    before = os.getloadavg()
    start = datetime.now().isoformat(timespec="seconds")
    r = _derived(_round(wait_s, run, *args))
    r["others_cpu_share"] = r["others_percent"] / 100.0
    r["started"] = start
    r["load_before"] = before
    r["load_after"] = os.getloadavg()
    return r


def _median_table(rounds: list[list[dict]]) -> list[dict]:
    """Per simulator, the median over the rounds of every numeric figure."""
    out = []
    for simulator in ("multisph", "SPlisHSPlasH"):
        runs = [r for pair in rounds for r in pair if r["simulator"] == simulator]
        if not runs:
            continue
        med: dict = {"simulator": simulator}
        for key in {k for r in runs for k, v in r.items() if isinstance(v, int | float)}:
            values = [r[key] for r in runs if isinstance(r.get(key), int | float)]
            med[key] = float(np.median(values))
        out.append(med)
    return out


def _print_table(results: list[dict]) -> None:
    print("| figure | " + " | ".join(r["simulator"] for r in results) + " |")
    print("|---|" + "---|" * len(results))
    for label, key, fmt in ROWS + EXTRA_ROWS:
        cells = []
        for r in results:
            value = r.get(key)
            if value is None:
                cells.append("n/a")
            elif fmt == "{}" or fmt.endswith(",}"):
                cells.append(fmt.format(int(round(value))))
            else:
                cells.append(fmt.format(value))
        print(f"| {label} | " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-at", type=float, default=1.0)
    parser.add_argument("--max-steps", type=int, default=None)
    parser.add_argument("--repeat", type=int, default=1,
                        help="alternate the two simulators this many times (the machine is "
                             "shared: each round gives a ratio, the median is reported)")
    parser.add_argument("--variant", choices=sorted(VARIANTS), default="emitter",
                        help="emitter: the scene as SPlisHSPlasH ships it (the third fluid "
                             "enters through an emitter); blocks: the third fluid starts as a "
                             "block")
    parser.add_argument("--skip-splash", action="store_true")
    parser.add_argument("--wait-quiet", type=float, default=0.0, metavar="SECONDS",
                        help="before each run wait up to this long for other processes to "
                             "use under 10 %% of the cores")
    parser.add_argument("--output", type=Path,
                        default=ROOT / "benchmarks" / "results" / "double_dam_break.json")
    args = parser.parse_args()
    scene, peer_scene = VARIANTS[args.variant]
    wait = args.wait_quiet
    runners = [("multisph", lambda: _timed(wait, _child, scene, args.stop_at, args.max_steps))]
    if not args.skip_splash:
        runners.append(("SPlisHSPlasH",
                        lambda: _timed(wait, _peer, peer_scene, args.stop_at, args.max_steps)))
    load_start = os.getloadavg()
    rounds = []
    for i in range(args.repeat):
        order = runners if i % 2 == 0 else runners[::-1]  # alternate who runs first
        pair = {name: run() for name, run in order}
        rounds.append([pair[name] for name, _ in runners])
        print(f"round {i + 1}: " + ", ".join(
            f"{r['simulator']} {r['ms_per_step']:.1f} ms/step ({r['steps']} steps, load "
            f"{r['load_before'][0]:.2f} -> {r['load_after'][0]:.2f}, other processes used "
            f"{100 * r['others_cpu_share']:.0f} % of the cores)"
            for r in rounds[-1]), flush=True)
    load_end = os.getloadavg()
    ratios = [p[0]["particle_steps_per_s"] / p[1]["particle_steps_per_s"]
              for p in rounds if len(p) == 2 and p[1]["particle_steps_per_s"]]
    print(f"\n# Double dam break (three fluids, {args.variant} variant), to t = {args.stop_at} s"
          f"{'' if args.max_steps is None else f' or {args.max_steps} steps'}; "
          f"{date.today()}, {platform.node()}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores; load average (1 min) {load_start[0]:.2f} at the start, "
          f"{load_end[0]:.2f} at the end")
    quiet_rounds = [p for p in rounds if max(r["others_cpu_share"] for r in p) < QUIET]
    table_rounds = quiet_rounds or rounds
    which = "quiet " if quiet_rounds else ""
    print(f"\n## Median over the {len(table_rounds)} {which}round(s) of every figure (of "
          f"{len(rounds)}; quiet: other processes used under {100 * QUIET:.0f} % of the cores "
          "during both runs of the round)")
    _print_table(_median_table(table_rounds))
    quiet_ratios = []
    if ratios:
        median_round = rounds[int(np.argsort(ratios)[len(ratios) // 2])]
        print("\n## The round with the median ratio (of all rounds)")
        _print_table(median_round)
        print("\nratio multisph / SPlisHSPlasH fluid particle-steps per second, per round: "
              + ", ".join(f"{r:.3f}" for r in ratios)
              + f"; median {float(np.median(ratios)):.3f}")
        quiet_ratios = [ratio for ratio, p in zip(ratios, rounds, strict=True)
                        if max(r["others_cpu_share"] for r in p) < QUIET]
        print(f"quiet rounds: {len(quiet_ratios)}"
              + (f", their ratios {', '.join(f'{r:.3f}' for r in quiet_ratios)}, median "
                 f"{float(np.median(quiet_ratios)):.3f}" if quiet_ratios else ""))
        to_end = [p[1]["wall_s"] / p[0]["wall_s"] for p in table_rounds if len(p) == 2]
        print(f"wall time to the end, SPlisHSPlasH / multisph ({which}rounds; multisph takes "
              "its own number of steps): " + ", ".join(f"{r:.3f}" for r in to_end)
              + f"; median {float(np.median(to_end)):.3f}")
    args.output.parent.mkdir(exist_ok=True)
    args.output.write_text(json.dumps({
        "scene": str(scene.relative_to(ROOT)), "peer_scene": str(peer_scene),
        "stop_at": args.stop_at, "max_steps": args.max_steps, "date": str(date.today()),
        "cpu_count": os.cpu_count(), "load_start": load_start, "load_end": load_end,
        "quiet_share": QUIET, "ratios": ratios,
        "median_ratio": float(np.median(ratios)) if ratios else None,
        "quiet_ratios": quiet_ratios,
        "median_quiet_ratio": float(np.median(quiet_ratios)) if quiet_ratios else None,
        "rounds": rounds}, indent=1, default=str))
    print(f"\nwritten: {args.output}")


if __name__ == "__main__":
    main()
