"""Does SPlisHSPlasH lead the Martin & Moyce (1952) dam-break data as multisph does?

Measures the surge front Z = x_front / a at T = t sqrt(2 g / a) = 1.22, 2.00, 2.55 (the data
points of multisph/validation/data/dam_break_martin_moyce_1952.csv with 1 <= T <= 3) for the
2D dam break of multisph.validation.dam_break, in multisph and in SPlisHSPlasH
(``pysplishsplash`` 2.19.0, the C++ reference code, run in
``benchmarks/.venv-splash`` through a child process,
``benchmarks/_splash_front_child.py``), and prints the lead Z_sim / Z_data - 1 of each.

The scene: a water column x in [0, a], y in [0, 2a] (a = 0.25 m) at rest against the back wall of
a box [0, 5.6 a] x [0, 3 a], particle radius r (default 0.005: 25 x 50 particles), DFSPH, XSPH
factor 0.01 and no other viscosity, gravity 9.81, max dt 5 ms (1 ms below r = 0.005, as the
test's fine run). Front: the largest x of the particles with y < 4 particle diameters, plus r,
measured from the back wall's inner face x = 0 in multisph's frame.

SPlisHSPlasH scene ("sim2D": true, cubic spline 2D kernel with support 4 r, DFSPH with min 2 /
max 100 iterations, max density error 0.05 %, max divergence error 0.1 %, CFL method 1 with
factor 1, "xsph": 0.01 and viscosityMethod 0). The fluid block is placed so that SPlisHSPlasH
samples exactly multisph's lattice (centres at r + k 2r). The box is ``UnitBox.obj`` (inverted
wall), for two wall models:

* Akinci et al. 2012 boundary particles (boundaryHandlingMethod 0): in 2D SPlisHSPlasH samples
  the box outline with one row of particles *on* the mesh, 1.75 r apart. The mesh faces are put
  at -r (and 5.6 a + r, 3 a + r), where multisph's first wall row lies, so the fluid's first row
  starts one diameter from the wall particles, as in multisph.
* Bender et al. 2019 volume maps (boundaryHandlingMethod 2): SPlisHSPlasH shifts the map's zero
  level 0.5 r into the fluid and adds a soft layer of width h / 1.75 (2D), so the fluid rests
  about 2.05-2.1 r from the mesh (measured in a closed tank of width a), not r. One run per
  ``--vm-offsets`` value: the mesh faces that many r outside multisph's wall faces. 1.25 r makes
  the wall rows start near rest density (mesh at 0 or 1 r: rows 10-15 % over-dense on
  average, single particles 60-90 %, and a closed tank at rest splashes or blows up); 2 r is
  the placement of SPlisHSPlasH's own DamBreakModel_2D scene (first particle centres 3 r from
  the mesh).

The front is measured from x = 0 for all runs; the wall placement changes Z by about r / a.
The time step of either code does not land on the target times: "step" columns take the first
step at or after t (as the test does for multisph), "interp" columns interpolate the front
linearly in time between the steps around t.

Usage::

    python benchmarks/martin_moyce_peer.py [--radius 0.005] [--vm-offsets 1.25,2] \
        [--max-dt S] [--methods akinci,volume_map] [--skip-multisph] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BENCH_DIR = Path(__file__).resolve().parent
ROOT = BENCH_DIR.parent
sys.path.insert(0, str(BENCH_DIR))
sys.path.insert(1, str(ROOT))  # multisph from this checkout when not installed
from _splishsplash_runner import ensure_venv, splash_env  # noqa: E402

from multisph.validation.dam_break import (  # noqa: E402
    DATA,
    A,
    G,
    dam_scene,
    start_delays,
    surge_front,
)

BOX_MESH = ROOT / "benchmarks" / "peers" / "models" / "UnitBox.obj"
CHILD = BENCH_DIR / "_splash_front_child.py"
BOX = (5.6 * A, 3.0 * A)  # the test's box
METHODS = {"akinci": 0, "volume_map": 2}


def target_points() -> np.ndarray:
    """The (T, Z) data points with 1 <= T <= 3."""
    data = np.loadtxt(DATA, delimiter=",", skiprows=1)
    return data[(data[:, 0] >= 1.0) & (data[:, 0] <= 3.0)]


def default_max_dt(radius: float) -> float:
    """The test's max dt: 5 ms at r = 0.005, 1 ms for finer runs."""
    return 0.005 if radius >= 0.005 - 1e-12 else 0.001


def run_multisph(radius: float, max_dt: float, times: np.ndarray) -> dict:
    """Front (the test's ``surge_front``) at the first step at or after each time, as the test
    takes it, and interpolated in time. The scene is the test's ``dam_scene``."""
    from multisph import Simulation

    sim = Simulation(dam_scene(radius=radius, max_dt=max_dt))
    count = sim.state.count
    history_t, history_f = [0.0], [float("nan")]

    def record(s) -> None:
        history_t.append(s.time)
        history_f.append(surge_front(s))

    t0 = time.perf_counter()
    at_step, step_time = [], []
    for t in times:
        sim.run_until(t, callback=record)
        at_step.append(surge_front(sim))
        step_time.append(sim.time)
    wall = time.perf_counter() - t0
    return {"step": np.array(at_step), "step_time": np.array(step_time),
            "interp": np.interp(times, history_t, history_f), "count": count,
            "count_end": sim.state.count, "removed": sim.removed_count, "wall_s": wall,
            "steps": sim.step_count}


def splash_scene(radius: float, method: str, max_dt: float, vm_offset: float) -> dict:
    """SPlisHSPlasH 2D scene in multisph's frame (see the module docstring)."""
    diam = 2.0 * radius
    offset = radius if method == "akinci" else vm_offset * radius  # mesh faces outside 0
    extent = (BOX[0] + 2 * offset, BOX[1] + 2 * offset)
    nx, ny = round(A / diam), round(2 * A / diam)
    # SPlisHSPlasH fills [start, end] with round((end - start) / 2r) - 1 rows from start + 2r
    start = [radius - diam, radius - diam, -0.5]
    end = [radius + nx * diam, radius + ny * diam, 0.5]
    cell = 4.0 * radius
    body = {
        "geometryFile": str(BOX_MESH),
        "translation": [BOX[0] / 2, BOX[1] / 2, 0.0],
        "rotationAxis": [1, 0, 0],
        "rotationAngle": 0,
        "scale": [extent[0], extent[1], 1.0],
        "isDynamic": False,
        "isWall": True,
        "mapInvert": True,
        "mapThickness": 0.0,
        "mapResolution": [math.ceil(extent[0] / cell), math.ceil(extent[1] / cell), 2],
    }
    return {
        "Configuration": {
            "sim2D": True,
            "particleRadius": radius,
            "simulationMethod": 4,
            "kernel": 0,
            "gradKernel": 0,
            "gravitation": [0, -G, 0],
            "timeStepSize": max_dt,
            "cflMethod": 1,
            "cflFactor": 1,
            "cflMaxTimeStepSize": max_dt,
            "boundaryHandlingMethod": METHODS[method],
            "DFSPH": {"minIterations": 2, "maxIterations": 100, "maxError": 0.05,
                      "maxIterationsV": 100, "maxErrorV": 0.1, "enableDivergenceSolver": True},
        },
        "Materials": [{"id": "Fluid", "density0": 1000, "viscosityMethod": 0,
                       "XSPH": {"xsph": 0.01, "xsphBoundary": 0.0}}],
        "RigidBodies": [body],
        "FluidBlocks": [{"id": "Fluid", "denseMode": 0, "start": start, "end": end}],
    }


def run_splash(scene: dict, stop_at: float, y_cut: float, timeout_s: float = 3600) -> dict:
    """Run a scene in the venv child; return its raw record plus the wall time."""
    python = ensure_venv()
    env = splash_env()
    with tempfile.TemporaryDirectory(prefix="splash-mm-") as tmp:
        work = Path(tmp)
        scene_file = work / "dam_break_2d.json"
        scene_file.write_text(json.dumps(scene, indent=1), encoding="utf-8")
        result = work / "result.json"
        t0 = time.perf_counter()
        proc = subprocess.run([str(python), str(CHILD), str(scene_file), str(work / "out"),
                               str(result), repr(stop_at), repr(y_cut)], cwd=work, env=env,
                              capture_output=True, text=True, timeout=timeout_s, check=False)
        wall = time.perf_counter() - t0
        if proc.returncode != 0 or not result.exists():
            raise RuntimeError(f"SPlisHSPlasH child exited with {proc.returncode}:\n"
                               + (proc.stdout + proc.stderr)[-3000:])
        raw = json.loads(result.read_text(encoding="utf-8"))
    raw["wall_s"] = wall
    return raw


def splash_fronts(raw: dict, times: np.ndarray) -> dict:
    """Front at the first step at or after each time, and interpolated in time."""
    t = np.array(raw["t"])
    f = np.array(raw["front"])
    idx = np.searchsorted(t, times - 1e-9)
    return {"step": f[idx], "step_time": t[idx], "interp": np.interp(times, t, f)}


def summary_lines(name: str, raw: dict) -> list[str]:
    """Facts about one SPlisHSPlasH run: counts, start state, walls, leaks."""
    r = raw["radius"]
    init = np.array(raw["initial_positions"])
    final = np.array(raw["final_positions"])
    bbox = np.array(raw["bbox"])
    count = np.array(raw["count"])
    it = [v for v in raw["iterations"] if v is not None]
    fd = ", ".join(f"{k} {v:.0f}" for k, v in raw["first_density"].items())
    lines = [
        f"{name}: {count[0]} fluid particles (end {count[-1]}), "
        f"boundary particles {raw['boundary_particles']}, sim2D {raw['sim2D']}, "
        f"kernel {raw['kernel']}, support {raw['support_radius']:.4g}, "
        f"mass {raw['mass']:.4g}, viscosityMethod {raw['viscosity_method']}, "
        f"xsph {raw['xsph_fluid']:g} / boundary {raw['xsph_boundary']:g}",
        f"  initial block: x {init[:, 0].min():.4f}..{init[:, 0].max():.4f} "
        f"({len(np.unique(init[:, 0].round(6)))} columns), y {init[:, 1].min():.4f}.."
        f"{init[:, 1].max():.4f} ({len(np.unique(init[:, 1].round(6)))} rows)",
        f"  after step 1 (t = {raw['t'][0]:.4g}): x min {bbox[0, 0]:.4f}, y min "
        f"{bbox[0, 1]:.4f}; {len(raw['t'])} steps to t = {raw['t'][-1]:.4f}, "
        f"mean {np.mean(it):.1f} pressure iterations (first step {it[0]})",
        f"  whole run: x in [{bbox[:, 0].min():.4f}, {bbox[:, 2].max():.4f}], "
        f"y min {bbox[:, 1].min():.4f} (box [0, {BOX[0]:.3f}] x [0, {BOX[1]:.3f}], r = {r}); "
        f"particles outside the box at the end: "
        f"{int(((final[:, 0] < -r) | (final[:, 0] > BOX[0] + r) | (final[:, 1] < -r)).sum())}",
        f"  first-step densities (from the initial positions): {fd}",
        f"  wall {raw['wall_s']:.1f} s (setup incl. first step {raw['setup_s']:.1f} s)",
    ]
    return lines


def main(argv: list[str] | None = None) -> int:
    """Run both codes and print the comparison table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radius", type=float, default=0.005, help="particle radius, m")
    parser.add_argument("--max-dt", type=float, default=None,
                        help="max time step, s (default 5 ms at r >= 0.005, else 1 ms)")
    parser.add_argument("--vm-offsets", default="1.25,2",
                        help="volume-map runs: mesh faces this many r outside the wall faces "
                             "(comma separated, one run each)")
    parser.add_argument("--methods", default="akinci,volume_map",
                        help="SPlisHSPlasH wall models, comma separated")
    parser.add_argument("--skip-multisph", action="store_true")
    parser.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = parser.parse_args(argv)

    radius = args.radius
    max_dt = args.max_dt or default_max_dt(radius)
    points = target_points()
    times = points[:, 0] / math.sqrt(2.0 * G / A)
    z_data = points[:, 1]
    y_cut = 4.0 * 2.0 * radius
    columns: dict[str, dict] = {}
    notes: list[str] = []
    t_all = time.perf_counter()

    if not args.skip_multisph:
        ms = run_multisph(radius, max_dt, times)
        columns["multisph"] = ms
        notes.append(f"multisph: {ms['count']} fluid particles (end {ms['count_end']}, removed "
                     f"{ms['removed']}), {ms['steps']} steps, wall {ms['wall_s']:.1f} s; "
                     f"measured at t = {', '.join(f'{v:.4f}' for v in ms['step_time'])}")
    runs = []
    for method in [m for m in args.methods.split(",") if m]:
        if method == "volume_map":
            runs += [(method, float(v)) for v in args.vm_offsets.split(",") if v]
        else:
            runs.append((method, 1.0))
    for method, offset in runs:
        name = f"splash {method}" + (f" +{offset:g}r" if method == "volume_map" else "")
        scene = splash_scene(radius, method, max_dt, offset)
        try:
            raw = run_splash(scene, float(times[-1]) + 0.01, y_cut)
        except (RuntimeError, subprocess.TimeoutExpired) as exc:
            notes.append(f"{name}: FAILED: {exc}")
            continue
        fr = splash_fronts(raw, times)
        fr["raw"] = raw
        columns[name] = fr
        face = radius if method == "akinci" else offset * radius
        notes.append(f"{name}: box mesh inner faces at x = {-face:.5f}, y = {-face:.5f}, "
                     f"x = {BOX[0] + face:.5f}, y = {BOX[1] + face:.5f}")
        notes.extend(summary_lines(name, raw))
        notes.append(f"  measured at t = {', '.join(f'{v:.4f}' for v in fr['step_time'])}")

    print(f"radius {radius}, max dt {max_dt}, a = {A}, front cut y < {y_cut:g}, "
          f"targets t = {', '.join(f'{v:.4f}' for v in times)} s")
    for kind in ("step", "interp"):
        head = f"{'T':>5} {'Z_data':>7}"
        for name in columns:
            head += f" | {name + ' Z':>20} {'lead %':>7}"
        print(f"\nfront at the {'first step at/after t' if kind == 'step' else 'exact t'}"
              f" ({kind})")
        print(head)
        for i, (T, z) in enumerate(points):
            row = f"{T:5.3f} {z:7.3f}"
            for col in columns.values():
                zs = col[kind][i] / A
                row += f" | {zs:20.3f} {100 * (zs / z - 1):+7.1f}"
            print(row)
    print("\nstart delay dT of the data (from the interpolated fronts, as in the test):")
    for name, col in columns.items():
        delays = start_delays(points[:, 0], col["interp"] / A)
        print(f"  {name}: " + ", ".join(f"{v:.3f}" for v in delays))
    print()
    for line in notes:
        print(line)
    print(f"total wall {time.perf_counter() - t_all:.1f} s")

    if args.json is not None:
        out = {name: {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                      for k, v in col.items() if k != "raw"} for name, col in columns.items()}
        out["T"] = points[:, 0].tolist()
        out["Z_data"] = z_data.tolist()
        args.json.write_text(json.dumps(out, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
