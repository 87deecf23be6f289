"""Run a SPlisHSPlasH scene and report step timings: the reference half of the benchmark.

SPlisHSPlasH (C++, OpenMP) is used through its Python wheel ``pysplishsplash``.
The wheel lives in its own virtual environment, ``benchmarks/.venv-splash``,
which this module creates on first use (and reuses afterwards). The
simulation runs in a subprocess of that environment's Python, with the system
GL libraries preloaded because the wheel's bundled ones make ``import
pysplishsplash`` segfault on this kind of machine. The child script is
``benchmarks/_splash_child.py``.

The scene is copied into a temporary directory with every relative file
reference (``geometryFile`` and similar keys) made absolute with respect to
the original scene's folder, so the run works from any working directory.
SPlisHSPlasH writes its volume-map cache and log into that temporary
directory, which is removed afterwards.

Timings come from two sources, both over the steps after the first:

* wall-clock time per step, measured from Python in the time-step callback;
* SPlisHSPlasH's own ``Utilities.Timing`` accumulators (the ``START_TIMING``
  / ``STOP_TIMING_AVG`` blocks in its C++ code: ``SimStep``,
  ``neighborhood_search``, ``pressureSolve``, ``divergenceSolve``, ...),
  snapshotted after step 1 and after the run.

Command line::

    python benchmarks/_splishsplash_runner.py SCENE.json --stop-at 1.0 \
        [--max-steps N] [--threads T] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

SPLASH_VERSION = "2.19.0"
"""The pinned ``pysplishsplash`` release."""

BENCH_DIR = Path(__file__).resolve().parent
VENV_DIR = BENCH_DIR / ".venv-splash"
CHILD_SCRIPT = BENCH_DIR / "_splash_child.py"

GL_PRELOAD = ":".join(
    [
        "/lib/x86_64-linux-gnu/libGLdispatch.so.0",
        "/lib/x86_64-linux-gnu/libGLX.so.0",
        "/lib/x86_64-linux-gnu/libOpenGL.so.0",
    ]
)
"""System GL libraries to preload; without them the wheel segfaults on import."""

# SPlisHSPlasH timer names (Utilities.Timing) used for the breakdown.
TIMER_STEP = "SimStep"
TIMER_NEIGHBOURS = "neighborhood_search"
TIMER_PRESSURE = "pressureSolve"
TIMER_DIVERGENCE = "divergenceSolve"


def _venv_python(venv_dir: Path = VENV_DIR) -> Path:
    """Return the path of the virtual environment's Python interpreter."""
    return venv_dir / "bin" / "python"


def _venv_is_ready(python: Path) -> bool:
    """Tell whether ``python`` exists and has the pinned wheel and psutil."""
    if not python.exists():
        return False
    check = (
        "import importlib.metadata as m, sys; import psutil; "
        f"sys.exit(m.version('pySPlisHSPlasH') != {SPLASH_VERSION!r})"
    )
    proc = subprocess.run([str(python), "-c", check], capture_output=True, text=True, check=False)
    return proc.returncode == 0


def ensure_venv(venv_dir: Path = VENV_DIR, base_python: str | None = None) -> Path:
    """Create the SPlisHSPlasH virtual environment if needed; return its Python.

    Args:
        venv_dir: where the environment lives (``benchmarks/.venv-splash``).
        base_python: interpreter used to create it (default: the current one).
            The wheel needs a Python version it is published for (3.11 works).

    Returns:
        Path of the environment's ``python``.

    Raises:
        RuntimeError: if creating the environment or installing fails.
    """
    python = _venv_python(venv_dir)
    if _venv_is_ready(python):
        return python
    if not python.exists():
        subprocess.run([base_python or sys.executable, "-m", "venv", str(venv_dir)], check=True)
    proc = subprocess.run(
        [
            str(python),
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            f"pysplishsplash=={SPLASH_VERSION}",
            "psutil",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0 or not _venv_is_ready(python):
        raise RuntimeError(
            f"installing pysplishsplash=={SPLASH_VERSION} into {venv_dir} failed:\n"
            + proc.stdout[-4000:]
            + proc.stderr[-4000:]
        )
    return python


def _absolutise_paths(node: Any, scene_dir: Path) -> Any:
    """Return a copy of a scene JSON tree with relative file references made absolute.

    A string value is treated as a file reference when its key ends in
    ``File`` (``geometryFile``, ``particleFile``, ``mapFile``, ...) or is
    ``visMesh``; it is resolved against the original scene's folder.
    """
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            is_file_key = key.endswith("File") or key == "visMesh"
            if is_file_key and isinstance(value, str) and value:
                path = Path(value)
                out[key] = value if path.is_absolute() else str((scene_dir / path).resolve())
            else:
                out[key] = _absolutise_paths(value, scene_dir)
        return out
    if isinstance(node, list):
        return [_absolutise_paths(item, scene_dir) for item in node]
    return node


def prepare_scene(scene_json: str | Path, work_dir: Path) -> Path:
    """Copy a scene into ``work_dir`` with absolute file references.

    Args:
        scene_json: the SPlisHSPlasH scene file.
        work_dir: folder to write the copy into.

    Returns:
        Absolute path of the copied scene.

    Raises:
        FileNotFoundError: if the scene or a file it references is missing.
    """
    src = Path(scene_json).expanduser().resolve()
    scene = json.loads(src.read_text(encoding="utf-8"))
    fixed = _absolutise_paths(scene, src.parent)
    for body in fixed.get("RigidBodies", []):
        geometry = body.get("geometryFile")
        if geometry and not Path(geometry).exists():
            raise FileNotFoundError(f"{src}: geometryFile {geometry} does not exist")
    dst = work_dir / src.name
    dst.write_text(json.dumps(fixed, indent=1), encoding="utf-8")
    return dst


def _per_step_timer_ms(
    first: dict[str, dict[str, float]],
    final: dict[str, dict[str, float]],
    name: str,
    steps: int,
) -> float | None:
    """Milliseconds per step of timer ``name`` over the steps after the first.

    Returns None when the timer never ran in those steps or ``steps`` is 0.
    """
    if steps <= 0 or name not in final:
        return None
    before = first.get(name, {"total_ms": 0.0, "calls": 0.0})
    calls = final[name]["calls"] - before["calls"]
    if calls <= 0:
        return None
    return (final[name]["total_ms"] - before["total_ms"]) / steps


def _mean(values: list[int | None]) -> float | None:
    """Mean of the non-None values, or None if there are none."""
    present = [v for v in values if v is not None]
    return sum(present) / len(present) if present else None


def summarise(raw: dict[str, Any], notes: list[str]) -> dict[str, Any]:
    """Turn the child's raw measurements into the benchmark's result dict.

    Args:
        raw: the JSON the child script wrote.
        notes: list to append explanations to (missing figures, caveats).

    Returns:
        The summary; see :func:`run_splishsplash` for the keys.
    """
    wall = raw["wall_step_ms"]
    steps = len(wall)
    later = wall[1:]
    n_later = len(later)
    seconds_later = sum(later) / 1e3
    fluid = raw["fluid_particles"]
    ms_per_step = sum(later) / n_later if n_later else None
    particle_steps = sum(fluid[1:])
    rate = particle_steps / seconds_later if n_later and seconds_later > 0 else None
    if steps < 2:
        notes.append("fewer than 2 steps ran: no figures over the steps after the first")

    timers: dict[str, float] = {}
    first = raw.get("after_first") or {}
    if first and n_later:
        first_t = first["timing"]
        final_t = raw["final"]["timing"]
        for name in sorted(final_t):
            value = _per_step_timer_ms(first_t, final_t, name, n_later)
            if value is not None:
                timers[name] = value
        step_calls = final_t.get(TIMER_STEP, {}).get("calls", 0.0) - first_t.get(
            TIMER_STEP, {}
        ).get("calls", 0.0)
        if step_calls != n_later:
            notes.append(
                f"SPlisHSPlasH timer {TIMER_STEP} ran {step_calls:g} times over "
                f"{n_later} callback steps; per-phase figures may be off"
            )

    neighbour = timers.get(TIMER_NEIGHBOURS)
    pressure = timers.get(TIMER_PRESSURE)
    divergence = timers.get(TIMER_DIVERGENCE)
    sim_step = timers.get(TIMER_STEP)
    phases = (
        ("neighbour_search_ms", neighbour, TIMER_NEIGHBOURS),
        ("pressure_solve_ms", pressure, TIMER_PRESSURE),
        ("divergence_solve_ms", divergence, TIMER_DIVERGENCE),
    )
    for label, value, timer in phases if n_later else ():
        if value is None:
            notes.append(
                f"{label}: SPlisHSPlasH's Timing has no '{timer}' entry for the "
                "steps after the first (the time-step method has no such phase)"
            )
    rest = None
    if sim_step is not None and None not in (neighbour, pressure, divergence):
        rest = sim_step - neighbour - pressure - divergence
    outside = None
    if sim_step is not None and ms_per_step is not None:
        outside = ms_per_step - sim_step

    counters: dict[str, float] = {}
    if first and n_later:
        first_c = first["counting"]
        for name, entry in raw["final"]["counting"].items():
            before = first_c.get(name, {"calls": 0.0, "sum": 0.0})
            calls = entry["calls"] - before["calls"]
            if calls > 0:
                counters[name] = (entry["sum"] - before["sum"]) / calls

    sim_times = raw["sim_times"]
    mean_dt = (sim_times[-1] - sim_times[0]) / n_later if n_later else None

    pressure_iters = _mean(raw["pressure_iterations"][1:])
    divergence_iters = _mean(raw["divergence_iterations"][1:])
    if pressure_iters is None and n_later:
        notes.append(
            f"pressure iterations: time step {raw.get('method')} has no SOLVER_ITERATIONS parameter"
        )
    if divergence_iters is None and n_later:
        notes.append(
            f"divergence iterations: time step {raw.get('method')} has no "
            "SOLVER_ITERATIONS_V parameter (only DFSPH has a divergence solver)"
        )
    if len(set(fluid)) > 1:
        notes.append(
            f"fluid particle count changed during the run ({min(fluid)}..{max(fluid)}); "
            "particle-steps/s sums the active count of each step"
        )

    return {
        "fluid_particles": fluid[-1] if fluid else None,
        "steps": steps,
        "sim_time_s": sim_times[-1] if sim_times else None,
        "mean_dt_s": mean_dt,
        "ms_per_step": ms_per_step,
        "fluid_particle_steps_per_s": rate,
        "neighbour_search_ms": neighbour,
        "pressure_solve_ms": pressure,
        "divergence_solve_ms": divergence,
        "rest_ms": rest,
        "sim_step_ms": sim_step,
        "outside_sim_step_ms": outside,
        "pressure_iterations_mean": pressure_iters,
        # mean over every 10th step of mean_i max(rho_i / rho0 - 1, 0), the summation
        # densities of the step (SPlisHSPlasH computes them at the step's start)
        "density_error_mean": _mean(raw.get("density_errors") or []),
        "divergence_iterations_mean": divergence_iters,
        "first_step_ms": wall[0] if wall else None,
        "timers_ms_per_step": timers,
        "counters_mean_per_call": counters,
        "peak_rss_bytes": raw["peak_rss_bytes"],
        "peak_rss_mib": raw["peak_rss_bytes"] / 2**20,
        "rss_end_bytes": raw["rss_end_bytes"],
        "time_step_method": raw.get("method"),
        "import_s": raw["import_s"],
        "init_s": raw["init_s"],
        "run_s": raw["run_s"],
        "omp_num_threads": raw.get("omp_num_threads"),
        "cpu_count": raw.get("cpu_count"),
        "version": raw["version"],
    }


def _link_resources(python: Path, notes: list[str]) -> None:
    """SPlisHSPlasH loads resources (the emitter's boundary box, resources/emitter_boundary/
    EmitterBox.obj) from next to the running executable's real path, which for a venv is the
    base interpreter's folder, not the venv's bin/ where the wheel put them. Link them there
    once if they are missing (scenes with emitters fail without them)."""
    wheel = python.parent / "resources"
    target = Path(os.path.realpath(python)).parent / "resources"
    if wheel.is_dir() and not target.exists():
        try:
            target.symlink_to(wheel.resolve(), target_is_directory=True)
            notes.append(f"linked SPlisHSPlasH's resources: {target} -> {wheel.resolve()}")
        except OSError as exc:
            notes.append(f"could not link SPlisHSPlasH's resources to {target}: {exc}")


def splash_env(threads: int | None = None) -> dict[str, str]:
    """The environment for a child in the wheel's venv: the system GL libraries preloaded (see
    GL_PRELOAD) and, if given, ``OMP_NUM_THREADS``."""
    env = dict(os.environ)
    preload = env.get("LD_PRELOAD")
    env["LD_PRELOAD"] = f"{GL_PRELOAD}:{preload}" if preload else GL_PRELOAD
    if threads is not None:
        env["OMP_NUM_THREADS"] = str(threads)
    return env


def run_splishsplash(
    scene_json: str | Path,
    stop_at: float,
    max_steps: int | None = None,
    threads: int | None = None,
    timeout_s: float | None = None,
) -> dict[str, Any]:
    """Run a scene in SPlisHSPlasH and return its timings.

    The simulation stops at simulated time ``stop_at`` or after ``max_steps``
    steps, whichever comes first. Figures "per step" are over the steps after
    the first (the first step pays one-off setup costs).

    Args:
        scene_json: SPlisHSPlasH scene file; relative paths in it are resolved
            against its own folder.
        stop_at: simulated time to stop at (seconds, > 0).
        max_steps: optional step limit.
        threads: optional OpenMP thread count (``OMP_NUM_THREADS``); by
            default SPlisHSPlasH uses all cores.
        timeout_s: optional wall-clock limit for the subprocess.

    Returns:
        A dict with, among others:

        * ``fluid_particles``: active fluid particles at the end, all phases;
        * ``steps``: time steps run (including the first);
        * ``ms_per_step``: Python-measured wall ms per step;
        * ``fluid_particle_steps_per_s``: sum over steps of the fluid particle
          count, divided by their wall seconds;
        * ``neighbour_search_ms``, ``pressure_solve_ms``,
          ``divergence_solve_ms``: ms per step from SPlisHSPlasH's timers
          ``neighborhood_search``, ``pressureSolve``, ``divergenceSolve``;
        * ``rest_ms``: timer ``SimStep`` minus those three;
        * ``outside_sim_step_ms``: ``ms_per_step`` minus ``SimStep`` (work the
          simulator does per step outside ``TimeStep::step``);
        * ``pressure_iterations_mean``, ``divergence_iterations_mean``: mean of
          the time step's ``SOLVER_ITERATIONS`` / ``SOLVER_ITERATIONS_V``;
        * ``timers_ms_per_step``: every SPlisHSPlasH timer, ms per step;
        * ``counters_mean_per_call``: SPlisHSPlasH's ``Utilities.Counting``
          values (e.g. ``DFSPH - iterations``), mean per call over the steps
          after the first: a cross-check of the iteration means;
        * ``first_step_ms``: wall time of ``SimulatorBase.run()`` up to the
          first callback, which includes the scene setup that ``run()`` does
          (particle sampling, volume maps), so it is not a step cost;
        * ``peak_rss_bytes``: peak resident memory of the child process;
        * ``wall_s``: total wall time including venv check, setup and import;
        * ``version``, ``notes``, ``measured``.

    Raises:
        ValueError: on a bad ``stop_at`` / ``max_steps``.
        RuntimeError: if the subprocess fails (its output tail is included).
    """
    if stop_at <= 0:
        raise ValueError("stop_at must be > 0")
    if max_steps is not None and max_steps < 1:
        raise ValueError("max_steps must be >= 1")
    t_begin = time.perf_counter()
    python = ensure_venv()
    notes: list[str] = []
    _link_resources(python, notes)
    env = splash_env(threads)

    with tempfile.TemporaryDirectory(prefix="splash-bench-") as tmp:
        work = Path(tmp)
        scene = prepare_scene(scene_json, work)
        result_file = work / "result.json"
        log_file = work / "child.log"
        cmd = [
            str(python),
            str(CHILD_SCRIPT),
            str(scene),
            str(work / "output"),
            str(result_file),
            repr(float(stop_at)),
            str(max_steps or 0),
        ]
        with open(log_file, "w", encoding="utf-8") as log:
            try:
                proc = subprocess.run(
                    cmd,
                    cwd=work,
                    env=env,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    timeout=timeout_s,
                    check=False,
                )
                returncode: int | None = proc.returncode
            except subprocess.TimeoutExpired:
                returncode = None
        tail = log_file.read_text(encoding="utf-8", errors="replace")[-3000:]
        if returncode != 0 or not result_file.exists():
            why = "timed out" if returncode is None else f"exited with {returncode}"
            raise RuntimeError(f"SPlisHSPlasH child {why}; output tail:\n{tail}")
        raw = json.loads(result_file.read_text(encoding="utf-8"))

    summary = summarise(raw, notes)
    summary["wall_s"] = time.perf_counter() - t_begin
    summary["scene"] = str(Path(scene_json).resolve())
    summary["stop_at"] = stop_at
    summary["max_steps"] = max_steps
    summary["measured"] = (
        "ms_per_step: time.perf_counter() between SPlisHSPlasH's time-step "
        "callbacks (callback cost excluded), steps after the first; phase "
        "figures: SPlisHSPlasH Utilities.Timing totals (ms) accumulated over "
        "the steps after the first, divided by their number; iterations: "
        "TimeStep SOLVER_ITERATIONS / SOLVER_ITERATIONS_V read after each "
        "step; peak RSS: getrusage(RUSAGE_SELF).ru_maxrss of the child "
        "(includes setup such as volume-map construction); wall_s: whole call "
        "including the venv check and the child's scene setup"
    )
    summary["notes"] = notes
    return summary


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point: run a scene and print the result as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", type=Path, help="SPlisHSPlasH scene JSON file")
    parser.add_argument("--stop-at", type=float, default=1.0, help="simulated seconds")
    parser.add_argument("--max-steps", type=int, default=None, help="step limit")
    parser.add_argument("--threads", type=int, default=None, help="OMP_NUM_THREADS")
    parser.add_argument("--timeout", type=float, default=None, help="wall seconds")
    parser.add_argument("--json", type=Path, default=None, help="also write here")
    args = parser.parse_args(argv)
    result = run_splishsplash(
        args.scene,
        args.stop_at,
        args.max_steps,
        threads=args.threads,
        timeout_s=args.timeout,
    )
    text = json.dumps(result, indent=2)
    print(text)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
