"""Fluid at rest under the default time step: tanks of every depth stay at rest and never blow
up, over a sweep of gravity, viscosity, resolution and fill.

A fluid at rest in a closed tank has the hydrostatic pressure p = rho0 g (H - y) and no motion
(Batchelor 1967, sec. 1.4); whatever speed a run shows is the method's. Two cases:

- ``tanks_at_rest``: a 2D tank three times as wide as deep, 20 to 80 rows deep, with each
  solver, ``[time]`` at its defaults, Morris viscosity of water (nu = 1e-6 m^2/s) with free-slip
  and no-slip walls, open (a free surface) and closed (filled): no blow-up, and the largest
  speed after 1 s below 1 % of sqrt(g H).
- ``time_step_sweep``: a 1 m x 1 m closed box, filled or half filled, g in {1, 10, 100} m/s^2,
  nu in {1e-6, 1e-4, 1e-2, 1e-1} m^2/s (Morris, no-slip), 20 and 40 particles across, each
  solver, every other key at its default (clamped solves too) and ``max_dt`` raised to 0.05 s
  so that the controller's own limits choose the step: no blow-up to 2 s.
"""

from __future__ import annotations

import itertools
import time as _time

import numpy as np

from multisph.scene import Scene
from multisph.simulation import BlowUpError, Simulation
from multisph.validation.case import CaseResult, Figure, case, subplots

SOLVERS = ("dfsph", "iisph", "wcsph")
REST_DEPTH = 0.2  # m, the tanks' water depth
REST_ROWS = (20, 40, 80)
QUICK_REST_ROWS = (20,)
REST_END = 3.0  # s
QUICK_REST_END = 1.5
SETTLE = 1.0  # s; the largest speed is taken after this
KINDS = ("open", "closed")  # headroom above a free surface, or a box the water fills
SPEED_LIMIT = 1.0  # percent of sqrt(g H)
SWEEP_GRAVITY = (1.0, 10.0, 100.0)
SWEEP_VISCOSITY = (1e-6, 1e-4, 1e-2, 1e-1)
SWEEP_ACROSS = (20, 40)
SWEEP_FILL = (1.0, 0.5)
SWEEP_END = 2.0
QUICK_SWEEP = (("dfsph", 10.0, 1e-6, 20, 1.0), ("dfsph", 100.0, 1e-6, 20, 0.5),
               ("iisph", 10.0, 1e-2, 20, 0.5), ("wcsph", 1.0, 1e-1, 20, 1.0))


def tank_scene(solver: str, rows: int, depth: float, width: float, height: float,
               gravity: float, viscosity: float, wall: str, max_dt: float | None = None,
               name: str = "tank", clamp: bool | None = None) -> Scene:
    """Water ``depth`` deep in a closed 2D box ``width`` x ``height``, ``rows`` particle rows
    deep, Morris viscosity ``viscosity`` with ``wall`` walls, the solver's and ``[time]``'s
    defaults (``max_dt`` if given). ``clamp``: ``[pressure] clamp_negative``; by default
    false for a box the water fills (no free surface, as such a scene should set it), else
    true."""
    radius = depth / rows / 2.0
    pressure = {"solver": solver}
    if clamp is None:
        clamp = height > depth
    if not clamp:
        pressure["clamp_negative"] = False
    return Scene.from_dict({
        "name": name,
        "simulation": {"dimension": 2, "particle_radius": radius, "gravity": [0.0, -gravity]},
        "time": {} if max_dt is None else {"max_dt": max_dt},
        "pressure": pressure,
        "viscosity": {"method": "morris1997", "boundary": wall},
        "materials": [{"name": "water", "density": 1000.0, "viscosity": viscosity}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [width, depth]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [width, height]}],
    })


def run_at_rest(scene: Scene, end: float, settle: float) -> dict:
    """Step to ``end``: the largest speed after ``settle`` (and its time series every 0.05 s),
    blow-up, unconverged solves, steps and wall time."""
    sim = Simulation(scene)
    result = {"blowup": 0, "error": "", "unconverged": 0, "steps": 0, "late_speed": 0.0,
              "times": [], "speeds": []}
    start = _time.perf_counter()
    sample = 0.0
    try:
        while sim.time < end - 1e-12:
            info = sim.step()
            result["steps"] += 1
            result["unconverged"] += not info.get("converged", True)
            if sim.time >= settle:
                result["late_speed"] = max(result["late_speed"], info["max_speed"])
            if sim.time >= sample:
                result["times"].append(sim.time)
                result["speeds"].append(info["max_speed"])
                sample += 0.05
    except BlowUpError as exc:
        result["blowup"] = 1
        result["error"] = str(exc)
        result["late_speed"] = float("inf")
    result["wall"] = _time.perf_counter() - start
    return result


@case("tanks_at_rest", "Tanks at rest: every solver, 20 to 80 rows deep, default time step",
      reference="hydrostatic rest (Batchelor 1967, sec. 1.4): no motion",
      expected_seconds=1700.0, quick_seconds=5.0)
def run_tanks(quick: bool) -> CaseResult:
    rows_list = QUICK_REST_ROWS if quick else REST_ROWS
    end = QUICK_REST_END if quick else REST_END
    solvers = ("dfsph",) if quick else SOLVERS
    walls = ("free_slip",) if quick else ("free_slip", "no_slip")
    g = 9.81
    scale = float(np.sqrt(g * REST_DEPTH))
    figures, series = [], []
    combos = [(solver, rows, wall, kind)
              for solver, rows, wall, kind in itertools.product(solvers, rows_list, walls, KINDS)
              # no-slip walls for DFSPH only, which every scene uses by default
              if wall == "free_slip" or solver == "dfsph"]
    for solver, rows, wall, kind in combos:
        height = (1.5 if kind == "open" else 1.0) * REST_DEPTH
        scene = tank_scene(solver, rows, REST_DEPTH, 3.0 * REST_DEPTH, height, g,
                           1e-6, wall, name=f"rest_{solver}_{rows}_{wall}_{kind}")
        r = run_at_rest(scene, end, SETTLE)
        label = f"{solver}, {rows} rows, {wall}, {kind}"
        figures += [
            Figure(f"blow-up, {label}", r["blowup"], 0, "<=", note=r["error"]),
            Figure(f"max speed after {SETTLE:g} s, {label}", 100.0 * r["late_speed"] / scale,
                   SPEED_LIMIT, "<", "% of sqrt(gH)",
                   note=f"{r['late_speed']:.4g} m/s; {r['steps']} steps, "
                        f"{r['unconverged']} unconverged solves, {r['wall']:.0f} s"),
        ]
        series.append((label, r["times"], r["speeds"]))
    fig, ax = subplots(figsize=(6.4, 4.4))
    for label, t, v in series:
        ax.semilogy(t, np.asarray(v) / scale, lw=1, label=label)
    ax.axhline(SPEED_LIMIT / 100.0, color="k", ls="--", lw=1, label="limit")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("max speed / sqrt(g H)")
    ax.legend(fontsize=6, ncol=2)
    ax.grid(alpha=0.3)
    setup = (f"2D tank {REST_DEPTH:g} m deep, 3x as wide, {', '.join(map(str, rows_list))} rows, "
             f"{', '.join(solvers)}, Morris nu = 1e-6 ({', '.join(walls)}), defaults, to "
             f"{end:g} s; open: headroom of half the depth above a free surface; closed: "
             "the water fills the box (clamp_negative = false)")
    return CaseResult(figures, setup, [("largest speed at rest", fig)])


@case("time_step_sweep", "Default time step over gravity, viscosity, resolution and fill",
      reference="hydrostatic rest; the run must not blow up",
      expected_seconds=270.0, quick_seconds=5.0)
def run_sweep(quick: bool) -> CaseResult:
    if quick:
        combos = QUICK_SWEEP
    else:
        combos = list(itertools.product(SOLVERS, SWEEP_GRAVITY, SWEEP_VISCOSITY, SWEEP_ACROSS,
                                        SWEEP_FILL))
    end = 0.5 if quick else SWEEP_END
    figures = []
    blowups = 0
    worst = []
    for solver, g, nu, across, fill in combos:
        # `across` particles over the 1 m width; the fill's depth in the same spacing
        rows = int(round(across * fill))
        # every key at its default, clamp_negative too (as the sweep's user would leave it)
        scene = tank_scene(solver, rows, fill, 1.0, 1.0, g, nu, "no_slip", max_dt=0.05,
                           name=f"sweep_{solver}_{g:g}_{nu:g}_{across}_{fill:g}", clamp=True)
        r = run_at_rest(scene, end, 0.0)
        blowups += r["blowup"]
        label = f"{solver}, g {g:g}, nu {nu:g}, {across} across, fill {fill:g}"
        figures.append(Figure(f"blow-up, {label}", r["blowup"], 0, "<=",
                              note=r["error"] or f"max speed {r['late_speed']:.3g} m/s, "
                                                 f"{r['steps']} steps, {r['wall']:.0f} s"))
        worst.append((r["late_speed"] / np.sqrt(g * fill), label))
    figures.insert(0, Figure("runs that blew up", blowups, 0, "<=",
                             note=f"of {len(combos)} runs to {end:g} s"))
    finite = [w for w in worst if np.isfinite(w[0])]
    if finite:
        top = max(finite)
        figures.insert(1, Figure("largest speed / sqrt(g H) of the runs that did not blow up",
                                 top[0], note=top[1]))
    setup = (f"closed 1 m box, filled or half filled, g {SWEEP_GRAVITY}, nu {SWEEP_VISCOSITY}, "
             f"{SWEEP_ACROSS} across, {', '.join(SOLVERS)}, max_dt 0.05 s, to {end:g} s"
             if not quick else f"{len(combos)} combinations to {end:g} s")
    return CaseResult(figures, setup, [])
