"""Child process for :mod:`benchmarks._splishsplash_runner`.

Runs one SPlisHSPlasH scene through the ``pysplishsplash`` wheel and writes the
raw measurements as JSON to a file. It must run inside the dedicated virtual
environment (``benchmarks/.venv-splash``) with the system GL libraries in
``LD_PRELOAD``; the parent process takes care of both. It only imports the
standard library, ``psutil`` and ``pysplishsplash``.

Usage::

    python _splash_child.py SCENE.json OUTPUT_DIR RESULT.json STOP_AT MAX_STEPS

``MAX_STEPS`` <= 0 means "no step limit". All times in the result are
milliseconds unless the key says ``_s``.

What is measured (per step ``i``, in the time-step callback that SPlisHSPlasH
calls after each step):

* ``wall_step_ms``: ``time.perf_counter()`` from the end of the previous
  callback to the start of this one (so the callback's own Python cost is
  excluded); the first step is measured from just before
  ``SimulatorBase.run()``.
* ``sim_times``: ``TimeManager.getTime()`` after the step.
* ``fluid_particles``: sum of ``FluidModel.numActiveParticles()`` over models.
* ``pressure_iterations`` / ``divergence_iterations``: the time step object's
  ``SOLVER_ITERATIONS`` / ``SOLVER_ITERATIONS_V`` parameters (the iteration
  counts of the step just finished), where the method has them.
* Snapshots of SPlisHSPlasH's own ``Utilities.Timing`` accumulators
  (``m_averageTimes``: name, call counter, total milliseconds) and
  ``Utilities.Counting`` accumulators after step 1 and after the run, so the
  parent can compute per-step phase times over the steps after the first.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import time
from importlib import metadata
from typing import Any

# this script's folder is on sys.path: the benchmark's shared definitions (numpy only)
from dam_break_benchmark import DENSITY_SAMPLE_EVERY, compression_error


def _timing_totals(utilities: Any) -> dict[str, dict[str, float]]:
    """Return SPlisHSPlasH's timer accumulators summed by timer name."""
    totals: dict[str, dict[str, float]] = {}
    for entry in utilities.Timing.m_averageTimes.values():
        slot = totals.setdefault(entry.name, {"calls": 0.0, "total_ms": 0.0})
        slot["calls"] += float(entry.counter)
        slot["total_ms"] += float(entry.totalTime)
    return totals


def _counting_totals(utilities: Any) -> dict[str, dict[str, float]]:
    """Return SPlisHSPlasH's counter accumulators (sum and number of calls)."""
    totals: dict[str, dict[str, float]] = {}
    for name, entry in utilities.Counting.m_averageCounts.items():
        totals[str(name)] = {
            "calls": float(entry.numberOfCalls),
            "sum": float(entry.sum),
        }
    return totals


def _int_param(obj: Any, attr: str) -> int | None:
    """Read integer parameter ``attr`` of a ParameterObject, or None."""
    param_id = getattr(obj, attr, None)
    if param_id is None:
        return None
    try:
        return int(obj.getValueInt(param_id))
    except Exception:  # noqa: BLE001 - wheel raises various binding errors
        return None


def _compression_error(sim: Any) -> float:
    """The benchmark's density error (:func:`dam_break_benchmark.compression_error`) over all
    fluid models, from the summation densities SPlisHSPlasH computed for the step."""
    import numpy as np

    density, rest = [], []
    for m in range(sim.numberOfFluidModels()):
        fm = sim.getFluidModel(m)
        n = int(fm.numActiveParticles())
        density.append(np.asarray(fm.getFieldBuffer("density"), dtype=np.float64).ravel()[:n])
        rest.append(np.full(n, fm.getDensity0()))
    return compression_error(np.concatenate(density), np.concatenate(rest))


def main(argv: list[str]) -> int:
    """Run the scene given on the command line and write the result file."""
    scene, output_dir, result_path = argv[1], argv[2], argv[3]
    stop_at = float(argv[4])
    max_steps = int(argv[5])

    t_start = time.perf_counter()
    import psutil
    import pysplishsplash as sph

    utilities = sph.Utilities
    t_imported = time.perf_counter()

    base = sph.Exec.SimulatorBase()
    wall_step_ms: list[float] = []
    fluid_particles: list[int] = []
    pressure_iterations: list[int | None] = []
    divergence_iterations: list[int | None] = []
    sim_times: list[float] = []
    density_errors: list[float] = []
    state: dict[str, Any] = {"last": 0.0, "after_first": None, "method": None}

    def on_step() -> None:
        now = time.perf_counter()
        wall_step_ms.append((now - state["last"]) * 1e3)
        state["last"] = now
        sim = sph.Simulation.getCurrent()
        n_fluid = 0
        for i in range(sim.numberOfFluidModels()):
            n_fluid += int(sim.getFluidModel(i).numActiveParticles())
        fluid_particles.append(n_fluid)
        sim_times.append(float(sph.TimeManager.getCurrent().getTime()))
        ts = sim.getTimeStep()
        pressure_iterations.append(_int_param(ts, "SOLVER_ITERATIONS"))
        divergence_iterations.append(_int_param(ts, "SOLVER_ITERATIONS_V"))
        if len(wall_step_ms) % DENSITY_SAMPLE_EVERY == 0:
            density_errors.append(_compression_error(sim))
        if len(wall_step_ms) == 1:
            state["method"] = type(ts).__name__
            state["after_first"] = {
                "timing": _timing_totals(utilities),
                "counting": _counting_totals(utilities),
            }
        if max_steps > 0 and len(wall_step_ms) >= max_steps:
            base.setValueFloat(base.STOP_AT, 1e-12)
        # Exclude this callback's own cost from the next step's wall time.
        state["last"] = time.perf_counter()

    args = [
        "SPlisHSPlasH",
        "--no-gui",
        "--no-initial-pause",
        "--stopAt",
        repr(stop_at),
        "--output-dir",
        output_dir,
        scene,
    ]
    base.init(args, "multisph-bench")
    base.setTimeStepCB(on_step)
    t_initialised = time.perf_counter()
    state["last"] = t_initialised
    base.run()
    t_done = time.perf_counter()

    rss_now = psutil.Process().memory_info().rss
    peak_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss

    result = {
        "version": metadata.version("pySPlisHSPlasH"),
        "method": state["method"],
        "wall_step_ms": wall_step_ms,
        "fluid_particles": fluid_particles,
        "pressure_iterations": pressure_iterations,
        "divergence_iterations": divergence_iterations,
        "sim_times": sim_times,
        "density_errors": density_errors,
        "after_first": state["after_first"],
        "final": {
            "timing": _timing_totals(utilities),
            "counting": _counting_totals(utilities),
        },
        "import_s": t_imported - t_start,
        "init_s": t_initialised - t_imported,
        "run_s": t_done - t_initialised,
        "peak_rss_bytes": int(peak_kib) * 1024,
        "rss_end_bytes": int(rss_now),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "cpu_count": os.cpu_count(),
    }
    with open(result_path, "w", encoding="utf-8") as fh:
        json.dump(result, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
