"""Strong and weak scaling of the MPI domain decomposition on this machine, P = 1 and 2.

    python benchmarks/mpi_scaling.py [--radius 0.0125] [--steps 30] [--warmup 20] [--rounds 3]

The benchmark dam break (benchmarks/scenes/benchmark_dam_break_r0.0125.toml: DFSPH, float32,
59 k particles at r = 0.0125), each case in its own processes, one after the other:

- ``threads``: one process without MPI on all cores (Numba's threads), the reference;
- ``P=1``: ``mpiexec -n 1`` on all cores (the domain's own cost: the halo rebuild, the
  gathers are not made since nothing is written);
- ``P=2``: ``mpiexec -n 2``, one core each (strong scaling);
- ``1 core`` and ``P=2, 2N``: weak scaling, the block on one core without MPI against the
  block doubled along x (twice the particles) on two processes.

The cases alternate for ``--rounds`` rounds, and each figure is the case's median over them.
Per case: ms per step over ``--steps`` steps after ``--warmup``, the share of the step in the
domain's exchanges (messages, packing, the halo's plan; the slowest process), the ghosts per
owned particle, the peak and current memory of each process (VmHWM and VmRSS), and the model's
prediction for the implemented scheme (:mod:`benchmarks.mpi_scaling_model`, ``deep``).
Results go to benchmarks/results/mpi_scaling.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))


def _memory_kib() -> tuple[int, int]:
    fields = {}
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            key, _, value = line.partition(":")
            fields[key] = value.strip()
    return int(fields["VmHWM"].split()[0]), int(fields["VmRSS"].split()[0])


def child(radius: float, steps: int, warmup: int, double: bool) -> None:
    from multisph import Scene, Simulation
    from multisph.parallel import Domain, world

    path = ROOT / "benchmarks" / "scenes" / "benchmark_dam_break_r0.0125.toml"
    data = tomllib.loads(path.read_text())
    data["simulation"]["particle_radius"] = radius
    if double:  # the block twice as long along x (the tank is 4 m long)
        block = data["fluid_blocks"][0]
        block["max"][0] = block["min"][0] + 2.0 * (block["max"][0] - block["min"][0])
    sim = Simulation(Scene.from_dict(data, source=str(path)))
    comm = world()
    domain = None
    if comm is not None:
        domain = Domain(comm)
        domain.pin_threads()
        sim.distribute(domain)
    import numba

    sim.prepare()
    for _ in range(warmup):
        sim.step()
    if domain is not None:
        domain.comm.Barrier()
        domain.exchange_time = 0.0
    start = time.perf_counter()
    iterations = 0
    for _ in range(steps):
        info = sim.step()
        iterations += info["pressure_iterations"] + info["divergence_iterations"]
    wall = time.perf_counter() - start
    peak, now = _memory_kib()
    row = {"wall_s": wall, "exchange_s": domain.exchange_time if domain else 0.0,
           "owned": sim.owned_count, "ghosts": sim.state.count - sim.owned_count,
           "peak_kib": peak, "rss_kib": now, "threads": numba.get_num_threads(),
           "iterations_per_step": iterations / steps}
    rows = [row] if domain is None else domain.comm.gather(row, root=0)
    if domain is None or domain.rank == 0:
        print("RESULT " + json.dumps(rows))


def run_case(name: str, processes: int, threads: int, args, double: bool) -> dict:
    cmd = [sys.executable, __file__, "--child", "--radius", str(args.radius), "--steps",
           str(args.steps), "--warmup", str(args.warmup)] + (["--double"] if double else [])
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PMI_", "OMPI_"))}
    env["NUMBA_NUM_THREADS"] = str(threads)
    if processes:
        mpiexec = Path(sys.executable).parent / "mpiexec"
        cmd = [str(mpiexec if mpiexec.exists() else "mpiexec"), "-n", str(processes)] + cmd
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=3600)
    line = next((x for x in done.stdout.splitlines() if x.startswith("RESULT ")), None)
    if line is None:
        raise RuntimeError(f"{name} failed:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}")
    rows = json.loads(line[7:])
    slowest = max(rows, key=lambda r: r["wall_s"])
    particles = sum(r["owned"] for r in rows)
    return {"case": name, "processes": max(processes, 1), "threads_per_process": threads,
            "particles": particles, "ms_per_step": 1e3 * slowest["wall_s"] / args.steps,
            "exchange_share": max(r["exchange_s"] for r in rows) / slowest["wall_s"],
            "ghosts_per_owned": sum(r["ghosts"] for r in rows) / particles,
            "peak_mib": [r["peak_kib"] / 1024 for r in rows],
            "rss_mib": [r["rss_kib"] / 1024 for r in rows],
            "iterations_per_step": rows[0]["iterations_per_step"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radius", type=float, default=0.0125)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--child", action="store_true")
    parser.add_argument("--double", action="store_true")
    args = parser.parse_args()
    if args.child:
        child(args.radius, args.steps, args.warmup, args.double)
        return
    from _machine import OtherLoad, wait_for_quiet
    from mpi_scaling_model import predict

    cores = os.cpu_count() or 1
    cases = [("threads", 0, cores, False), ("P=1", 1, cores, False), ("P=2", 2, 1, False),
             ("1 core", 0, 1, False), ("P=2, 2N", 2, 1, True)]
    rounds: dict[str, list[dict]] = {name: [] for name, *_ in cases}
    wait_for_quiet(60.0)
    load = OtherLoad().start()
    for _ in range(args.rounds):
        for name, processes, threads, double in cases:
            rounds[name].append(run_case(name, processes, threads, args, double))
            print(json.dumps(rounds[name][-1]), flush=True)
    other = load.stop()
    rows = []
    for name, runs in rounds.items():  # the median round of each case, with every round's time
        runs = sorted(runs, key=lambda r: r["ms_per_step"])
        rows.append(runs[len(runs) // 2] | {"rounds_ms_per_step": [r["ms_per_step"]
                                                                   for r in rounds[name]]})
    by = {r["case"]: r for r in rows}
    strong = by["threads"]["ms_per_step"] / by["P=2"]["ms_per_step"]
    weak = by["1 core"]["ms_per_step"] / by["P=2, 2N"]["ms_per_step"]
    profile = json.loads((ROOT / "benchmarks" / "results"
                          / "profile_passes_r0.0125.json").read_text())
    model_args = argparse.Namespace(latency_us=2.0, bandwidth_gbs=2.0, compute_scale=1.0,
                                    surface=1.5, pack_gbs=5.0, call_us=10.0, imbalance=1.05,
                                    scheme="deep")
    predicted = {"strong_P2": predict(profile, by["P=2"]["particles"], 2, model_args),
                 "weak_P2": predict(profile, by["P=2, 2N"]["particles"], 2, model_args)}
    out = {"date": time.strftime("%Y-%m-%d"), "machine": f"{cores} cores",
           "other_load": other, "radius": args.radius, "steps": args.steps,
           "cases": rows, "strong_speedup_vs_threads": strong,
           "weak_efficiency": weak, "model": predicted}
    path = ROOT / "benchmarks" / "results" / "mpi_scaling.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"strong: threads / P=2 = {strong:.3f}; weak: 1 core N / P=2 2N = {weak:.3f}; "
          f"other load {100 * other:.0f} %; wrote {path}")


if __name__ == "__main__":
    main()
