"""Steps scenes on the MPI processes it is started on (or on one process without mpiexec) and
writes, from process 0, every scene's particles after the steps and its per-step figures.

    mpiexec -n P python tests/parallel/mpi_driver.py OUT STEPS SCENE.toml [SCENE.toml ...]

OUT/<scene stem>.npz: position, velocity, density, pressure, particle_id (one process's
order), the pressure and divergence iterations and dt of every step, the particle count of
every step (summed over the pieces), the particles that migrated, the re-cuts, the imbalance
of every step and whether it blew up (its steps end there). With ``--skew`` the pieces are
first cut so that process 0 owns every particle (a run whose fluid starts on one process);
``--depth=N`` sets the halo's depth in cells and ``--no-field-refresh`` leaves the ghosts'
densities as their own (incomplete) sums.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from multisph.parallel import Domain, world
from multisph.scene import Scene
from multisph.simulation import BlowUpError, Simulation

DEPTH = None  # --depth=N: a halo of N cells instead of the default (to show a short one fails)


def run(path: Path, steps: int, out: Path, skew: bool) -> None:
    comm = world()
    sim = Simulation(Scene.from_toml(path))
    domain = None
    if comm is not None:
        domain = Domain(comm)
        domain.depth = domain.depth if DEPTH is None else DEPTH
        domain.pin_threads()
        sim.distribute(domain)
        if skew:  # every particle on process 0 (the pieces re-cut at the first step)
            whole = domain.gather(sim)
            whole = domain.broadcast(whole)
            sim.state = whole
            domain.key = np.arange(whole.count, dtype=np.int64)
            domain.owned = whole.count if domain.rank == 0 else 0
            if domain.rank != 0:
                sim.state.take(np.zeros(0, dtype=np.int64))
            domain.cuts = np.full(domain.size - 1, np.iinfo(np.uint64).max, dtype=np.uint64)
            sim.state_changed()
    figures = {"pressure_iterations": [], "divergence_iterations": [], "dt": [], "count": [],
               "imbalance": [], "scalar_substeps": [], "phase_switches_per_step": [],
               "viscosity_iterations": []}
    blew_up = False
    for _ in range(steps):
        try:
            info = sim.step()
        except BlowUpError:  # on every process at once (the speed is a global maximum)
            blew_up = True
            break
        figures["pressure_iterations"].append(info.get("pressure_iterations", 0))
        figures["divergence_iterations"].append(info.get("divergence_iterations", 0))
        figures["dt"].append(info["dt"])
        figures["scalar_substeps"].append(info.get("scalar_substeps", 0))
        figures["phase_switches_per_step"].append(info.get("phase_switches", 0))
        figures["viscosity_iterations"].append(info.get("viscosity_iterations", 0))
        figures["count"].append(sim.particle_count)
        figures["imbalance"].append(domain.imbalance if domain else 0.0)
    state = sim.state if domain is None else domain.gather(sim)
    migrated = recuts = 0
    if domain is not None:
        migrated, recuts = domain.sum(domain.migrated), domain.recuts
    if domain is None or domain.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        bodies = [np.concatenate([b["position"], b["orientation"], b["velocity"],
                                  b["angular_velocity"]]) for b in sim.bodies.state()]
        np.savez(out / f"{path.stem}.npz", position=state.position, velocity=state.velocity,
                 bodies=np.array(bodies) if bodies else np.zeros((0, 13)),
                 density=state.density, pressure=state.pressure, particle_id=state.particle_id,
                 migrated=migrated, recuts=recuts, blew_up=blew_up, **state.extra,
                 **{k: np.asarray(v) for k, v in figures.items()})


def main(argv: list[str]) -> None:
    skew = "--skew" in argv
    if "--no-field-refresh" in argv:  # the densities' refresh off (it must change the result)
        Domain.refresh_fields = lambda self, sim: None
    global DEPTH
    for a in argv:
        if a.startswith("--depth="):
            DEPTH = int(a.split("=")[1])
    argv = [a for a in argv if not a.startswith("--")]
    out, steps, scenes = Path(argv[0]), int(argv[1]), [Path(a) for a in argv[2:]]
    for scene in scenes:
        run(scene, steps, out, skew)


if __name__ == "__main__":
    main(sys.argv[1:])
