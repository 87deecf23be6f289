"""Elastic beam: multisph's three elastic-solid methods against SPlisHSPlasH's, in the same run.

    python benchmarks/elastic_beam_benchmark.py [--steps 100] [--warmup 20] [--rounds 1]
        [--skip-splash] [--methods becker2009 peer2018 kugelstadt2021] [--wait-quiet S]
        [--pressure wcsph|dfsph] [--tolerance 1e-4] [--max-iterations 100]
        [--splash-peer-dt DT] [--max-neighbors 15]

The scene is SPlisHSPlasH's Beam_2D (a cantilever, Kugelstadt et al. 2021 elasticity, E = 5 MPa,
nu = 0.33, zero-energy coefficient 0.1, clamped over x <= -1.5, fixed dt 5 ms) made 3D at radius
0.02: benchmarks/peers/scenes/ElasticBeam3D_r0.02.json for SPlisHSPlasH (``--write-scene``
derives it from the wheel's Beam_2D.json) and benchmarks/scenes/elastic_beam_3d_r0.02.toml for
multisph, 99 x 9 x 9 = 8019 particles on the same lattice in both, 972 of them clamped.

Each run is its own child process: multisph becker2009 (explicit, ``[time] mode = "cfl"`` with
max_dt 5 ms, so it runs at its limit 0.4 d / c_p), peer2018 and kugelstadt2021 (implicit, fixed
dt 5 ms), and SPlisHSPlasH's Becker 2009 (elasticityMethod 1, at multisph's explicit step:
SPlisHSPlasH has no step limit of its own for it), Peer 2018 (2) and Kugelstadt 2021 (3) at 5 ms.
Every run takes ``--warmup`` untimed steps (compilation, the factorization, SPlisHSPlasH's
set-up in its first step), then ``--steps`` timed ones, so that runs of one step size time the
same stretch of the swing; ``--rounds`` alternates all runs that many times and the table shows
each run's round of median ms / step and the medians of the per-round ratios.

Printed per run: ms / step, the step, the wall seconds to simulate 1 s of beam (ms / step / dt),
CG iterations per step (multisph: ``elastic_iterations`` of the step; SPlisHSPlasH: the
``elasticityIterations`` / ``volumeIterations`` parameter), the elastic part of the step, ratios
against becker2009 and against SPlisHSPlasH's same method, and the tip deflection after the timed
steps (the mean y displacement of the particles of largest rest x) as a check that the runs
simulate the same beam (a run whose tip is off by more than the beam's length or whose fastest
particle exceeds 50 m/s is marked as blown up). Results go to
benchmarks/results/elastic_beam_r0.02.json.

SPlisHSPlasH's Peer 2018 blows up on this beam at the scene's 5 ms: it adds the zero-energy force
(alpha E) to the right-hand side explicitly, outside its implicit matrix (Elasticity_Peer2018::
computeRHS / matrixVecProd), and at alpha 0.1 the speeds grow tenfold a step from about step 10
(with alpha 0 it held over 25 steps, at dt 1 ms over 0.1 s); ``--splash-peer-dt 0.001`` runs it
at a step where it holds, to compare by wall seconds per simulated second. SPlisHSPlasH's Becker
2009 has no step limit of its own (NaN within 0.1 s at 1 ms); it runs at multisph's 0.4 d / c_p.
Three more differences of the peer's scene, kept as Beam_2D has them: Kugelstadt 2021 takes the
15 nearest neighbours (``maxNeighbors``; ``--max-neighbors -1`` takes all, as multisph does), its
alpha scales mu where Peer's and Becker's scale E, and SPlisHSPlasH runs its standard viscosity
(0.01), multisph none.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
SCENE_TOML = BENCH / "scenes" / "elastic_beam_3d_r0.02.toml"
PEER_JSON = BENCH / "peers" / "scenes" / "ElasticBeam3D_r0.02.json"
RESULT_JSON = BENCH / "results" / "elastic_beam_r0.02.json"
sys.path.insert(0, str(BENCH))

METHODS = ("becker2009", "peer2018", "kugelstadt2021")
SPLASH_METHODS = {  # multisph method: (SPlisHSPlasH elasticityMethod, its parameter block)
    "becker2009": (1, "Becker et al. 2009"),
    "peer2018": (2, "Peer et al. 2018"),
    "kugelstadt2021": (3, "Kugelstadt et al. 2021"),
}
SPLASH_SIMULATION_METHODS = {"wcsph": 0, "dfsph": 4}
CHILD_TIMEOUT_S = 3600.0
BLOW_UP_SPEED = 50.0
"""m/s: a run whose fastest particle is faster at the end has blown up (the tip of a beam
that falls 4 m reaches 9 m/s)."""
BEAM_LENGTH = 4.0


# ---------------------------------------------------------------------------------- scenes
def peer_scene_from_beam_2d() -> dict:
    """SPlisHSPlasH's Beam_2D.json (from the wheel) made 3D: sim2D false, radius 0.02 and the
    block [-2, 2] x [-0.2, 0.2] x [-0.2, 0.2]; every other setting as in Beam_2D."""
    from _splishsplash_runner import ensure_venv

    python = ensure_venv()
    beam_2d = python.parent / "data" / "Scenes" / "Beam_2D.json"
    scene = json.loads(beam_2d.read_text(encoding="utf-8"))
    scene["Configuration"]["sim2D"] = False
    scene["Configuration"]["particleRadius"] = 0.02
    (block,) = scene["FluidBlocks"]
    block["start"] = [-2.0, -0.2, -0.2]
    block["end"] = [2.0, 0.2, 0.2]
    return scene


def write_peer_scene() -> Path:
    PEER_JSON.parent.mkdir(parents=True, exist_ok=True)
    PEER_JSON.write_text(json.dumps(peer_scene_from_beam_2d(), indent=1) + "\n", encoding="utf-8")
    return PEER_JSON


def splash_lattice_count(scene: dict) -> int:
    """SPlisHSPlasH's particle count of its FluidBlocks with denseMode 0: round(extent / d) - 1
    particles per axis (at start + d, ..., end - d; checked against 'Number of fluid particles'
    of its log)."""
    d = 2.0 * scene["Configuration"]["particleRadius"]
    total = 0
    for block in scene["FluidBlocks"]:
        count = 1
        for lo, hi, scale in zip(block["start"], block["end"], block.get("scale", [1, 1, 1]),
                                 strict=True):
            count *= max(round((hi - lo) * scale / d) - 1, 0)
        total += count
    return total


def splash_variant(base: dict, method: str, dt: float, pressure: str, tolerance: float,
                   max_iterations: int, max_neighbors: int) -> dict:
    """The committed Kugelstadt scene with SPlisHSPlasH's elasticity method of ``method``, the
    step ``dt`` and its CG tolerance / iteration cap set to multisph's."""
    scene = copy.deepcopy(base)
    config = scene["Configuration"]
    config["timeStepSize"] = dt
    config["cflMethod"] = 0
    config["simulationMethod"] = SPLASH_SIMULATION_METHODS[pressure]
    (material,) = scene["Materials"]
    common = material.pop("Kugelstadt et al. 2021")
    number, block_name = SPLASH_METHODS[method]
    block = {key: common[key] for key in ("youngsModulus", "poissonsRatio", "alpha",
                                          "fixedBoxMin", "fixedBoxMax")}
    if method == "peer2018":
        block.update(elasticityMaxError=tolerance, elasticityMaxIter=max_iterations)
    elif method == "kugelstadt2021":
        block.update(volumeMaxError=tolerance, volumeMaxIter=max_iterations,
                     maxNeighbors=max_neighbors)
    material["elasticityMethod"] = number
    material[block_name] = block
    return scene


def multisph_scene(method: str, pressure: str, tolerance: float | None = None,
                   max_iterations: int | None = None) -> dict:
    """The benchmark's TOML with ``method``; becker2009 gets ``[time] mode = "cfl"`` (max_dt the
    TOML's dt), ``pressure = "dfsph"`` SPlisHSPlasH's Beam_2D DFSPH settings."""
    import tomllib

    with open(SCENE_TOML, "rb") as fh:
        data = tomllib.load(fh)
    (material,) = data["materials"]
    elastic = material["elastic"]
    elastic["method"] = method
    if tolerance is not None:
        elastic["tolerance"] = tolerance
    if max_iterations is not None:
        elastic["max_iterations"] = max_iterations
    if method == "becker2009":
        data["time"] = {"mode": "cfl", "max_dt": data["time"]["dt"]}
    if pressure == "dfsph":
        data["pressure"] = {"solver": "dfsph", "min_iterations": 2, "max_iterations": 100,
                            "max_density_error": 0.1, "max_divergence_error": 0.1}
    return data


def becker_step(pressure: str) -> float:
    """multisph becker2009's explicit step on the beam, 0.4 d / c_p (multisph.solids.becker2009),
    which SPlisHSPlasH's Becker 2009 run takes as its fixed step."""
    from types import SimpleNamespace

    from multisph import Scene
    from multisph.solids.becker2009 import Becker2009

    scene = Scene.from_dict(multisph_scene("becker2009", pressure), str(SCENE_TOML))
    material = scene.settings["materials"][0]
    stub = SimpleNamespace(particle_diameter=scene.spacing)
    return Becker2009(material["elastic"]).time_step_limit(stub, material)


# ---------------------------------------------------------------------------------- multisph
def run_multisph(method: str, steps: int, warmup: int, pressure: str, tolerance: float | None,
                 max_iterations: int | None) -> dict:
    """One multisph run in this process: ``warmup`` untimed steps, then ``steps`` timed."""
    import numpy as np

    from multisph import Scene, Simulation
    from multisph.validation.solids import TipProbe

    started = time.perf_counter()
    scene = Scene.from_dict(multisph_scene(method, pressure, tolerance, max_iterations),
                            str(SCENE_TOML), SCENE_TOML.parent)
    sim = Simulation(scene)
    sim.prepare()
    setup_s = time.perf_counter() - started
    solids = sim.elastic
    probe = TipProbe(sim)
    elastic_s = [0.0]

    def timed(hook):  # the elastic hooks' own time (forces in accelerate, solves after)
        def call(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return hook(*args, **kwargs)
            finally:
                elastic_s[0] += time.perf_counter() - t0
        return call

    solids.accelerate = timed(solids.accelerate)
    solids.predict_velocity = timed(solids.predict_velocity)

    warm_ms = []
    for _ in range(warmup):
        t0 = time.perf_counter()
        sim.step()
        warm_ms.append(1e3 * (time.perf_counter() - t0))
    for key in sim.timings:
        sim.timings[key] = 0.0
    elastic_s[0] = 0.0
    t_start = sim.time
    step_ms, iterations, dts = [], [], []
    factorizations = None
    for _ in range(steps):
        t0 = time.perf_counter()
        info = sim.step()
        step_ms.append(1e3 * (time.perf_counter() - t0))
        dts.append(info["dt"])
        if "elastic_iterations" in info:
            iterations.append(info["elastic_iterations"])
        factorizations = info.get("factorizations", factorizations)
    max_speed = float(info["max_speed"])
    seconds = sum(step_ms) / 1e3
    t = sim.timings
    elastic_ms = 1e3 * elastic_s[0] / steps
    return {
        "simulator": "multisph",
        "method": method,
        "particles": int(sim.state.count),
        "clamped": int(np.sum(solids.clamped)),
        "steps": steps,
        "warmup": warmup,
        "dt": float(np.mean(dts)),
        "dt_min": float(np.min(dts)),
        "dt_max": float(np.max(dts)),
        "t_start": t_start,
        "t_end": sim.time,
        "ms_per_step": 1e3 * seconds / steps,
        "median_step_ms": float(np.median(step_ms)),
        "warmup_ms": warm_ms,
        "elastic_iterations_mean": float(np.mean(iterations)) if iterations else None,
        "elastic_iterations_max": int(np.max(iterations)) if iterations else None,
        "elastic_ms": elastic_ms,
        "elastic_ms_per_iteration": (elastic_ms / float(np.mean(iterations))
                                     if iterations and np.mean(iterations) > 0 else None),
        "neighbor_ms": 1e3 * t["neighbors"] / steps,
        "pressure_ms": 1e3 * (t["pressure"] + t["divergence"]) / steps,
        "factorizations": factorizations,
        "tip_m": probe(sim),
        "finite": bool(np.all(np.isfinite(sim.state.position))),
        "max_speed": max_speed,
        "removed": int(sim.removed_count),
        "setup_s": setup_s,
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "numba_threads": _numba_threads(),
        "tolerance": scene.settings["materials"][0]["elastic"]["tolerance"],
        "max_iterations": scene.settings["materials"][0]["elastic"]["max_iterations"],
    }


def _numba_threads() -> int | None:
    try:
        import numba

        return int(numba.get_num_threads())
    except Exception:  # noqa: BLE001
        return None


def _multisph_child(method: str, args) -> dict:
    cmd = [sys.executable, __file__, "--child", method, "--steps", str(args.steps),
           "--warmup", str(args.warmup), "--pressure", args.pressure]
    if args.tolerance is not None:
        cmd += ["--tolerance", repr(args.tolerance)]
    if args.max_iterations is not None:
        cmd += ["--max-iterations", str(args.max_iterations)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=CHILD_TIMEOUT_S,
                          check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"multisph {method} exited with {proc.returncode}:\n"
                           + (proc.stdout + proc.stderr)[-3000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------------- SPlisHSPlasH
def splash_child(scene: str, output_dir: str, result_path: str, warmup: int, steps: int) -> None:
    """Runs inside benchmarks/.venv-splash (stdlib, numpy, pysplishsplash and the timer
    helpers of _splash_child): ``warmup`` + ``steps`` steps of ``scene``, per-step wall times
    (perf_counter between the time-step callbacks, the callbacks' own cost excluded, as in
    _splash_child), the elasticity solver's iterations of each step, SPlisHSPlasH's timers
    after the warm-up and at the end, and the tip deflection."""
    import numpy as np
    import pysplishsplash as sph
    from _splash_child import _counting_totals, _timing_totals

    utilities = sph.Utilities
    base = sph.Exec.SimulatorBase()
    total = warmup + steps
    wall_ms: list[float] = []
    iterations: list[int | None] = []
    dts: list[float] = []
    state: dict = {"last": 0.0}

    def field(fm, name: str, n: int, columns: int) -> np.ndarray:
        values = np.array(fm.getFieldBuffer(name))
        return values.reshape(-1, columns)[:n] if columns > 1 else values.ravel()[:n]

    def on_step() -> None:
        now = time.perf_counter()
        wall_ms.append(1e3 * (now - state["last"]))
        sim = sph.Simulation.getCurrent()
        fm = sim.getFluidModel(0)
        n = int(fm.numActiveParticles())
        elasticity = fm.getElasticityBase()
        count = None
        for attr in ("ITERATIONS", "ITERATIONS_V"):  # Peer 2018; Kugelstadt 2021's volume CG
            param = getattr(elasticity, attr, None) if elasticity is not None else None
            if isinstance(param, int) and param >= 0:
                count = int(elasticity.getValueInt(param))
        iterations.append(count)
        manager = sph.TimeManager.getCurrent()
        dts.append(float(manager.getTimeStepSize()))
        k = len(wall_ms)
        if k == 1:
            # position0 is kept in the initial order (the elasticity classes index it by the
            # particle id); the tip: the particles of largest rest x
            rest = field(fm, "position0", n, 3).astype(np.float64)
            tip = np.flatnonzero(rest[:, 0] > rest[:, 0].max() - 1e-3 * sim.getParticleRadius())
            state["tip_ids"] = tip
            state["tip_rest_y"] = float(rest[tip, 1].mean())
            state["particles"] = n
            state["fixed"] = sum(fm.getParticleState(i) != sph.ParticleState.Active
                                 for i in range(n))
            state["method"] = type(sim.getTimeStep()).__name__
            state["elasticity"] = type(elasticity).__name__ if elasticity is not None else None
        if k == warmup:
            state["t_start"] = float(manager.getTime())
            state["after_warmup"] = {"timing": _timing_totals(utilities),
                                     "counting": _counting_totals(utilities)}
        if k >= total:
            ids = field(fm, "id", n, 1).astype(np.int64)
            x = field(fm, "position", n, 3).astype(np.float64)
            rows = np.flatnonzero(np.isin(ids, state["tip_ids"]))
            state["tip_m"] = float(x[rows, 1].mean() - state["tip_rest_y"])
            state["finite"] = bool(np.all(np.isfinite(x)))
            v = field(fm, "velocity", n, 3).astype(np.float64)
            state["max_speed"] = float(np.max(np.linalg.norm(v, axis=1)))
            state["t_end"] = float(manager.getTime())
            base.setValueFloat(base.STOP_AT, 1e-12)
        state["last"] = time.perf_counter()

    base.init(["SPlisHSPlasH", "--no-gui", "--no-initial-pause", "--stopAt", "1e6",
               "--output-dir", output_dir, scene], "multisph-bench")
    base.setTimeStepCB(on_step)
    state["last"] = time.perf_counter()
    base.run()
    result = {
        "wall_step_ms": wall_ms,
        "iterations": iterations,
        "dts": dts,
        "final": {"timing": _timing_totals(utilities), "counting": _counting_totals(utilities)},
        "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        **{key: value for key, value in state.items() if key not in ("last", "tip_ids")},
    }
    Path(result_path).write_text(json.dumps(result), encoding="utf-8")


def _timer_ms(before: dict, after: dict, name: str, steps: int) -> float | None:
    if name not in after:
        return None
    start = before.get(name, {"total_ms": 0.0, "calls": 0.0})
    if after[name]["calls"] - start["calls"] <= 0:
        return None
    return (after[name]["total_ms"] - start["total_ms"]) / steps


def run_splash(method: str, scene: dict, steps: int, warmup: int) -> dict:
    """One SPlisHSPlasH run of ``scene`` in the wheel's venv (benchmarks/_splishsplash_runner
    sets it up), this file as the child."""
    from _splishsplash_runner import ensure_venv, prepare_scene, splash_env

    python = ensure_venv()
    with tempfile.TemporaryDirectory(prefix="splash-beam-") as tmp:
        work = Path(tmp)
        source = work / "source" / f"ElasticBeam3D_{method}.json"
        source.parent.mkdir()
        source.write_text(json.dumps(scene, indent=1), encoding="utf-8")
        prepared = prepare_scene(source, work)
        result_file = work / "result.json"
        log_file = work / "child.log"
        cmd = [str(python), __file__, "--splash-child", str(prepared), str(work / "output"),
               str(result_file), str(warmup), str(steps)]
        with open(log_file, "w", encoding="utf-8") as log:
            try:
                proc = subprocess.run(cmd, cwd=work, env=splash_env(), stdout=log,
                                      stderr=subprocess.STDOUT, timeout=CHILD_TIMEOUT_S,
                                      check=False)
                code: int | None = proc.returncode
            except subprocess.TimeoutExpired:
                code = None
        text = log_file.read_text(encoding="utf-8", errors="replace")
        if code != 0 or not result_file.exists():
            why = "timed out" if code is None else f"exited with {code}"
            raise RuntimeError(f"SPlisHSPlasH {method} {why}; output tail:\n{text[-3000:]}")
        raw = json.loads(result_file.read_text(encoding="utf-8"))
    timed = raw["wall_step_ms"][warmup:warmup + steps]
    its = [i for i in raw["iterations"][warmup:warmup + steps] if i is not None]
    dts = raw["dts"][warmup:warmup + steps]
    before, after = raw["after_warmup"]["timing"], raw["final"]["timing"]
    timers = {name: _timer_ms(before, after, name, steps) for name in sorted(after)}
    timers = {name: value for name, value in timers.items() if value is not None}
    elastic_ms = timers.get("computeNonPressureForces")
    mean_its = statistics.fmean(its) if its else None
    cg_timer = {"peer2018": "Elasticity - CG solve",
                "kugelstadt2021": "Volume - CG solve"}.get(method)
    cg_ms = timers.get(cg_timer) if cg_timer else None
    version = None
    for line in text.splitlines():
        if line.startswith("SPlisHSPlasH version:"):
            version = line.split(":", 1)[1].strip()
    return {
        "simulator": "SPlisHSPlasH",
        "method": method,
        "particles": raw["particles"],
        "clamped": raw["fixed"],
        "steps": len(timed),
        "warmup": warmup,
        "dt": statistics.fmean(dts),
        "t_start": raw["t_start"],
        "t_end": raw["t_end"],
        "ms_per_step": statistics.fmean(timed),
        "median_step_ms": statistics.median(timed),
        "first_step_ms": raw["wall_step_ms"][0],
        "elastic_iterations_mean": mean_its,
        "elastic_iterations_max": max(its) if its else None,
        # SPlisHSPlasH's timer computeNonPressureForces: the elasticity and the (standard)
        # viscosity of Beam_2D
        "elastic_ms": elastic_ms,
        "elastic_ms_per_iteration": (elastic_ms / mean_its if elastic_ms and mean_its
                                     else None),
        "cg_solve_ms": cg_ms,
        "neighbor_ms": timers.get("neighborhood_search"),
        "tip_m": raw["tip_m"],
        "finite": raw["finite"],
        "max_speed": raw["max_speed"],
        "time_step_class": raw["method"],
        "elasticity_class": raw["elasticity"],
        "timers_ms_per_step": timers,
        "peak_rss_mib": raw["peak_rss_bytes"] / 2**20,
        "version": version,
    }


# ---------------------------------------------------------------------------------- report
SPLASH_LABELS = {"becker2009": "Becker 2009", "peer2018": "Peer 2018",
                 "kugelstadt2021": "Kugelstadt 2021"}


def run_name(simulator: str, method: str) -> str:
    return f"multisph {method}" if simulator == "multisph" else (
        f"SPlisHSPlasH {SPLASH_LABELS[method]}")


def _attempt(wait_s: float, run, *args) -> dict:
    """One run through dam_break_benchmark._round (the other processes' share of the cores);
    a failure becomes ``{"error": ...}`` so the other runs go on."""
    import dam_break_benchmark as bench

    try:
        r = bench._round(wait_s, run, *args)
    except Exception as exc:  # noqa: BLE001 - report and go on
        return {"error": f"{type(exc).__name__}: {exc}"}
    if r.get("dt") and r.get("ms_per_step") is not None:
        r["s_per_simulated_s"] = r["ms_per_step"] / r["dt"] / 1e3
    r["blew_up"] = bool(not r["finite"] or not abs(r["tip_m"]) < BEAM_LENGTH
                        or not r["max_speed"] < BLOW_UP_SPEED)
    return r


def _ratio(a: dict | None, b: dict | None, key: str) -> float | None:
    if not a or not b or a.get(key) is None or not b.get(key):
        return None
    return a[key] / b[key]


def round_ratios(results: dict) -> dict:
    """Per run of one round: ms / step and s per simulated s against the same simulator's
    becker2009 and against SPlisHSPlasH's same method."""
    out = {}
    for name, r in results.items():
        if "error" in r:
            continue
        becker = results.get(run_name(r["simulator"], "becker2009"))
        peer = results.get(run_name("SPlisHSPlasH", r["method"]))
        out[name] = {
            "step_vs_becker": _ratio(r, becker, "ms_per_step"),
            "second_vs_becker": _ratio(r, becker, "s_per_simulated_s"),
            "step_vs_splash": (_ratio(r, peer, "ms_per_step")
                               if r["simulator"] == "multisph" else None),
            "second_vs_splash": (_ratio(r, peer, "s_per_simulated_s")
                                 if r["simulator"] == "multisph" else None),
        }
    return out


def _median(values: list) -> float | None:
    present = [v for v in values if v is not None]
    return float(statistics.median(present)) if present else None


ROWS = [
    ("particles", "particles", "{:,}"),
    ("clamped particles", "clamped", "{:,}"),
    ("dt (s)", "dt", "{:.4g}"),
    ("timed steps", "steps", "{}"),
    ("simulated time at the end (s)", "t_end", "{:.4f}"),
    ("ms / step", "ms_per_step", "{:.1f}"),
    ("wall s per simulated s", "s_per_simulated_s", "{:.1f}"),
    ("CG iterations / step", "elastic_iterations_mean", "{:.1f}"),
    ("elastic ms / step", "elastic_ms", "{:.1f}"),
    ("elastic ms / CG iteration", "elastic_ms_per_iteration", "{:.2f}"),
    ("neighbour search ms / step", "neighbor_ms", "{:.1f}"),
    ("tip deflection after the timed steps (mm)", "tip_mm", "{:.3f}"),
    ("peak memory MiB", "peak_rss_mib", "{:.0f}"),
    ("other processes' share of the cores %", "others_percent", "{:.0f}"),
]
RATIO_ROWS = [
    ("ms / step / becker2009's (same simulator)", "step_vs_becker"),
    ("s per simulated s / becker2009's (same simulator)", "second_vs_becker"),
    ("ms / step / SPlisHSPlasH's same method", "step_vs_splash"),
    ("s per simulated s / SPlisHSPlasH's same method", "second_vs_splash"),
]


def report(rounds: list[dict], names: list[str], args, becker_dt: float, counts: dict) -> dict:
    """Print the table (each run's round of median ms / step, the medians of the per-round
    ratios) and return the summary."""
    chosen, errors = {}, {}
    for name in names:
        good = [r[name] for r in rounds if name in r and "error" not in r[name]]
        if not good:
            errors[name] = next((r[name]["error"] for r in rounds if name in r), "not run")
            continue
        good.sort(key=lambda r: r["ms_per_step"])
        chosen[name] = good[(len(good) - 1) // 2]
        r = chosen[name]
        r["tip_mm"] = 1e3 * r["tip_m"] if r["finite"] and not r["blew_up"] else None
    ratios = [round_ratios(r) for r in rounds]
    median_ratios = {name: {key: _median([rr.get(name, {}).get(key) for rr in ratios])
                            for _, key in RATIO_ROWS} for name in names}
    shown = [n for n in names if n in chosen]
    tolerance = next((r["tolerance"] for r in chosen.values() if "tolerance" in r), None)
    print(f"# Elastic beam 3D, r = 0.02: {counts['multisph']:,} multisph / "
          f"{counts['splash']:,} SPlisHSPlasH particles, {args.steps} timed steps after "
          f"{args.warmup}, pressure {args.pressure}, CG tolerance {tolerance}; {date.today()}, "
          f"{platform.node()}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores; {len(rounds)} round(s), each run's median")
    print("| figure | " + " | ".join(shown) + " |")
    print("|---|" + "---|" * len(shown))
    for label, key, fmt in ROWS:
        cells = []
        for name in shown:
            value = chosen[name].get(key)
            if key == "tip_mm" and value is None:
                cells.append("blew up")
            else:
                cells.append(fmt.format(value) if value is not None else "n/a")
        print(f"| {label} | " + " | ".join(cells) + " |")
    for label, key in RATIO_ROWS:
        cells = [f"{median_ratios[n][key]:.2f}" if median_ratios[n][key] is not None else "-"
                 for n in shown]
        print(f"| {label} | " + " | ".join(cells) + " |")
    print(f"\nbecker2009's explicit step 0.4 d / c_p = {becker_dt:.4g} s (SPlisHSPlasH's "
          "Becker 2009 run takes it as its fixed step)")
    for name in shown:
        r = chosen[name]
        if r["simulator"] == "multisph" and r["method"] == "becker2009":
            print(f"multisph becker2009 ran at dt {r['dt_min']:.4g} .. {r['dt_max']:.4g} s")
        if r["simulator"] == "SPlisHSPlasH":
            print(f"{name}: SPlisHSPlasH {r['version']}, {r['time_step_class']}, "
                  f"{r['elasticity_class']}, first step (with set-up) "
                  f"{r['first_step_ms']:.0f} ms")
        if r["simulator"] == "multisph" and r.get("factorizations") is not None:
            print(f"multisph {r['method']}: {r['factorizations']} factorization(s) in the run")
        if r["blew_up"]:
            print(f"{name} blew up: at t = {r['t_end']:.4g} s its fastest particle moves at "
                  f"{r['max_speed']:.3g} m/s and the tip is {r['tip_m']:.3g} m off (its "
                  f"{r.get('elastic_iterations_max')} CG iterations a step time a diverging "
                  "run; its ratios are not comparable)")
    if len(rounds) > 1:
        for name in shown:
            per = [rr.get(name, {}).get("second_vs_splash") for rr in ratios]
            if any(v is not None for v in per):
                print(f"{name} / SPlisHSPlasH's same method per round: "
                      + ", ".join(f"{v:.2f}" if v is not None else "-" for v in per))
    for name, error in errors.items():
        print(f"\n{name} failed: {error}")
    return {"chosen": chosen, "median_ratios": median_ratios, "errors": errors}


# ---------------------------------------------------------------------------------- main
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100, help="timed steps per run")
    parser.add_argument("--warmup", type=int, default=20,
                        help="untimed steps before them (at least 1: compilation, set-up)")
    parser.add_argument("--rounds", type=int, default=1,
                        help="alternate all runs this many times; each run's median is shown")
    parser.add_argument("--skip-splash", action="store_true")
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS))
    parser.add_argument("--pressure", choices=("wcsph", "dfsph"), default="wcsph",
                        help="wcsph: Beam_2D's WCSPH with stiffness 0 (no pressure; multisph "
                             "1e-6 Pa); dfsph: both simulators with a DFSPH pressure solve")
    parser.add_argument("--tolerance", type=float, default=None,
                        help="CG tolerance of both (default the TOML's, 1e-4, SPlisHSPlasH's "
                             "default)")
    parser.add_argument("--max-iterations", type=int, default=None,
                        help="CG iteration cap of both (default the TOML's, 100)")
    parser.add_argument("--max-neighbors", type=int, default=15,
                        help="SPlisHSPlasH Kugelstadt 2021's maxNeighbors (Beam_2D: 15; "
                             "-1: all in the support, as multisph)")
    parser.add_argument("--splash-peer-dt", type=float, default=None,
                        help="SPlisHSPlasH Peer 2018's fixed step (default the scene's 5 ms, "
                             "where it blows up on this beam; 0.001 runs)")
    parser.add_argument("--wait-quiet", type=float, default=0.0,
                        help="wait up to this many seconds for a quiet machine before each run")
    parser.add_argument("--write-scene", action="store_true",
                        help="write benchmarks/peers/scenes/ElasticBeam3D_r0.02.json from "
                             "the wheel's Beam_2D.json and stop")
    parser.add_argument("--child", choices=METHODS, help=argparse.SUPPRESS)
    parser.add_argument("--splash-child", nargs=5, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.splash_child:
        scene, output_dir, result, warmup, steps = args.splash_child
        splash_child(scene, output_dir, result, int(warmup), int(steps))
        return
    if args.child:
        print(json.dumps(run_multisph(args.child, args.steps, args.warmup, args.pressure,
                                      args.tolerance, args.max_iterations)))
        return
    if args.write_scene:
        print(write_peer_scene())
        return
    if args.steps < 1 or args.warmup < 1 or args.rounds < 1:
        parser.error("--steps, --warmup and --rounds must be at least 1")

    from multisph import Scene, Simulation

    settings = multisph_scene("peer2018", args.pressure, args.tolerance, args.max_iterations)
    tolerance = settings["materials"][0]["elastic"]["tolerance"]
    max_iterations = settings["materials"][0]["elastic"]["max_iterations"]
    counts = {"multisph": Simulation(Scene.from_dict(settings, str(SCENE_TOML))).state.count,
              "splash": 0}
    becker_dt = becker_step(args.pressure)
    fixed_dt = settings["time"]["dt"]
    base = None
    if not args.skip_splash and not PEER_JSON.exists():
        write_peer_scene()
    if PEER_JSON.exists():
        base = json.loads(PEER_JSON.read_text(encoding="utf-8"))
        counts["splash"] = splash_lattice_count(base)
    names = []
    for method in args.methods:
        names.append(run_name("multisph", method))
        if not args.skip_splash:
            names.append(run_name("SPlisHSPlasH", method))
    rounds = []
    for number in range(args.rounds):
        results = {}
        for method in args.methods:
            print(f"round {number + 1}: multisph {method} ...", file=sys.stderr, flush=True)
            results[run_name("multisph", method)] = _attempt(args.wait_quiet, _multisph_child,
                                                             method, args)
            if args.skip_splash:
                continue
            dt = becker_dt if method == "becker2009" else fixed_dt
            if method == "peer2018" and args.splash_peer_dt is not None:
                dt = args.splash_peer_dt
            scene = splash_variant(base, method, dt, args.pressure, tolerance, max_iterations,
                                   args.max_neighbors)
            print(f"round {number + 1}: SPlisHSPlasH {method} ...", file=sys.stderr, flush=True)
            results[run_name("SPlisHSPlasH", method)] = _attempt(
                args.wait_quiet, run_splash, method, scene, args.steps, args.warmup)
        rounds.append(results)
    summary = report(rounds, names, args, becker_dt, counts)
    RESULT_JSON.parent.mkdir(exist_ok=True)
    RESULT_JSON.write_text(json.dumps({
        "date": str(date.today()),
        "machine": {"node": platform.node(),
                    "processor": platform.processor() or platform.machine(),
                    "cpu_count": os.cpu_count()},
        "settings": {"steps": args.steps, "warmup": args.warmup, "rounds": args.rounds,
                     "pressure": args.pressure, "tolerance": tolerance,
                     "max_iterations": max_iterations, "max_neighbors": args.max_neighbors,
                     "splash_peer_dt": args.splash_peer_dt or fixed_dt,
                     "fixed_dt": fixed_dt, "becker_dt": becker_dt,
                     "particles": counts, "methods": args.methods,
                     "skip_splash": args.skip_splash},
        "rounds": rounds,
        "median_ratios": summary["median_ratios"],
        "errors": summary["errors"],
    }, indent=1, default=str) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
