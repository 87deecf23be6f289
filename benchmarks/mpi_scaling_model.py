"""A scaling model of a domain-decomposed DFSPH step, from measured per-pass costs.

    python benchmarks/mpi_scaling_model.py [--profile FILE] [--latency-us 2.0]
        [--bandwidth-gbs 2.0] [--pack-gbs 5.0] [--call-us 10] [--compute-scale 1.0]
        [--surface 1.5] [--imbalance 1.05]

The study on paper of how multisph's domain-decomposed DFSPH step (multisph.parallel) scales
on the machines this VM cannot be. Its inputs:

- **Compute:** the per-pass times of ``benchmarks/profile_passes.py`` on the benchmark dam break
  (59,319 particles, DFSPH, float32, 2 threads on 2 cores), with the calls per step of that run
  (pressure and divergence iterations). One process per core: a pass costs t_pass x 2 cores /
  N per particle on one core. ``--compute-scale`` multiplies it (0.4: the faster passes of the
  same VM on a quieter day).
- **Decomposition:** cuts along the Morton order of the cells into P pieces of equal particle
  count. A piece of n particles is taken as a cube of side a = n^(1/3) spacings whose surface
  is ``--surface`` times a cube's (Morton pieces are less compact than cubes; 1.5 assumed). It
  needs a halo of one support radius (2 spacings) around it: H = surface x ((a + 4)^3 - a^3)
  particles, received from up to 26 neighbouring pieces.
- **Exchanges per step** (one message to each neighbouring piece per exchange), as
  multisph.parallel.domain makes them: the halo rebuilt with every state array before the
  neighbour search (84 B per halo particle in float32); the densities and weights after the
  density pass (12 B); the velocities after each of the two warm starts and after v += dt a
  (12 B each); in every solver iteration the stiffness kappa (4 B) and then the velocities
  (12 B), as two exchanges; migration (84 B for 1 % of the halo). One allreduce per solver
  iteration (the mean density error) and five per step (the imbalance, the time step, the
  largest speed, the removed particles, the viscous step limit), each log2(P) latencies.
- **Network:** latency ``--latency-us`` per message and ``--bandwidth-gbs`` per process
  (defaults: 2 us and 2 GB/s, a 100-200 Gb/s InfiniBand or Slingshot link shared by the cores
  of a node, no overlap of communication with computation); packing and unpacking the halo
  buffers at ``--pack-gbs`` of memory bandwidth each way; ``--call-us`` of Python and mpi4py
  overhead per message and per reduction (a non-blocking send or receive called from Python).
- **Work on the halo:** none beyond the exchanges: the ghosts have empty neighbour rows
  (multisph.parallel.domain), so a pass over pairs costs what the owned particles cost.
- **Load balance:** the slowest piece sets the step: compute x ``--imbalance`` (1.05: within the
  re-cut threshold of 10 % the issue sets, on average halfway to it).

Printed: the halo fraction H / n, messages and bytes per step, and the predicted time per step
and parallel efficiency E = T_compute / (T_compute + T_comm) for strong scaling of the benchmark
(59 k) and of a 10 M-particle dam break from 8 to 1024 processes, E against the balanced
compute time, and for weak scaling at 100 k
particles per process. Results go to benchmarks/results/mpi_scaling_model.json.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NEIGHBOURS = 26  # pieces around a piece in 3D
SUPPORT = 2.0  # support radius in spacings


def step_compute_seconds(profile: dict, particles: float, scale: float) -> float:
    """Seconds of one step's passes for ``particles`` on one core (profile: 2 threads)."""
    threads = 2
    per_particle = sum(p["ms"] * p["calls_per_step"] for p in profile["passes"]) * 1e-3 \
        * threads / profile["fluid_particles"]
    return scale * per_particle * particles


def halo_particles(owned: float, surface: float) -> float:
    side = owned ** (1.0 / 3.0)
    return surface * ((side + 2.0 * SUPPORT) ** 3 - side**3)


def exchanges(profile: dict) -> list[tuple[str, float, float]]:
    """(what, bytes per halo particle, times per step) of the step's halo exchanges."""
    iterations = profile["mean_iterations"]["pressure"] + profile["mean_iterations"]["divergence"]
    return [("the halo rebuilt, every state array", 84.0, 1.0),
            ("densities and weights after the density pass", 12.0, 1.0),
            ("velocities after the warm starts and v += dt a", 12.0, 3.0),
            ("kappa, every solver iteration", 4.0, iterations),
            ("velocities, every solver iteration", 12.0, iterations),
            ("migration (1 % of the halo)", 0.84, 1.0)]


def predict(profile: dict, total: float, processes: int, args) -> dict:
    owned = total / processes
    compute = step_compute_seconds(profile, owned, args.compute_scale)
    balanced = compute
    if processes > 1:
        compute *= args.imbalance
    if processes == 1:
        return {"processes": 1, "owned": owned, "halo_fraction": 0.0, "messages": 0,
                "megabytes": 0.0, "compute_ms": 1e3 * compute, "comm_ms": 0.0,
                "step_ms": 1e3 * compute, "efficiency": 1.0}
    halo = halo_particles(owned, args.surface)
    neighbours = min(NEIGHBOURS, processes - 1)
    latency = args.latency_us * 1e-6
    bandwidth = args.bandwidth_gbs * 1e9
    messages = 0.0
    volume = 0.0
    for _, size, count in exchanges(profile):
        messages += count * neighbours
        volume += count * size * halo
    iterations = profile["mean_iterations"]["pressure"] + profile["mean_iterations"]["divergence"]
    reductions = (iterations + 5.0) * math.ceil(math.log2(processes))
    call = args.call_us * 1e-6
    comm = (messages * (latency + call) + volume / bandwidth + reductions * (latency + call)
            + 2.0 * volume / (args.pack_gbs * 1e9))
    return {"processes": processes, "owned": owned, "halo_fraction": halo / owned,
            "messages": messages, "megabytes": volume / 1e6, "compute_ms": 1e3 * compute,
            "comm_ms": 1e3 * comm, "step_ms": 1e3 * (compute + comm),
            "efficiency": balanced / (compute + comm)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", type=Path,
                        default=ROOT / "benchmarks" / "results" / "profile_passes_r0.0125.json")
    parser.add_argument("--latency-us", type=float, default=2.0)
    parser.add_argument("--bandwidth-gbs", type=float, default=2.0)
    parser.add_argument("--compute-scale", type=float, default=1.0)
    parser.add_argument("--surface", type=float, default=1.5)
    parser.add_argument("--pack-gbs", type=float, default=5.0)
    parser.add_argument("--call-us", type=float, default=10.0)
    parser.add_argument("--imbalance", type=float, default=1.05)
    args = parser.parse_args()
    profile = json.loads(args.profile.read_text())
    print(f"# per-pass costs of {profile['date']} ({profile['machine']}), "
          f"{profile['fluid_particles']} particles, "
          f"{profile['estimated_ms_per_step']:.1f} ms per step on 2 threads; compute x "
          f"{args.compute_scale:g}; latency {args.latency_us:g} us, {args.bandwidth_gbs:g} "
          f"GB/s per process, packing {args.pack_gbs:g} GB/s, {args.call_us:g} us per call, "
          f"surface factor "
          f"{args.surface:g}, imbalance {args.imbalance:g}")
    print("exchanges per step: " + "; ".join(f"{what} ({size:g} B x {count:.2f})"
                                             for what, size, count in exchanges(profile)))
    studies = {
        "strong, benchmark dam break (59 k)": [(59319, p) for p in (1, 2, 4, 8, 16, 32, 64)],
        "strong, 10 M particles": [(1e7, p) for p in (8, 16, 32, 64, 128, 256, 512, 1024)],
        "weak, 100 k per process": [(1e5 * p, p) for p in (1, 8, 64, 512, 1024)],
    }
    out = {"inputs": vars(args) | {"profile": str(args.profile)}, "studies": {}}
    for name, cases in studies.items():
        print(f"\n{name}")
        print("| P | particles / process | halo / owned | messages / step | MB / step | "
              "compute ms | comm ms | efficiency |")
        print("|---|---|---|---|---|---|---|---|")
        rows = []
        for total, processes in cases:
            r = predict(profile, total, processes, args)
            rows.append(r)
            print(f"| {processes} | {r['owned']:,.0f} | {r['halo_fraction']:.2f} | "
                  f"{r['messages']:.0f} | {r['megabytes']:.2f} | {r['compute_ms']:.1f} | "
                  f"{r['comm_ms']:.2f} | {100 * r['efficiency']:.0f} % |")
        out["studies"][name] = rows
    path = ROOT / "benchmarks" / "results" / "mpi_scaling_model.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
