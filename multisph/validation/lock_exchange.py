"""Lock exchange: a full-depth gravity current in a closed 2D tank.

Two fluids of densities rho and rho (1 + delta) fill a closed tank of height H side by side,
separated by a lock at mid-length, at rest. Released, the heavy fluid runs along the floor and
the light one along the lid. For a small contrast (the Boussinesq limit) the fronts run at a
constant speed U with the Froude number Fr = U / sqrt(g' H) = 1/2, g' = g delta (Benjamin
1968, J. Fluid Mech. 31, energy-conserving current; Shin, Dalziel & Linden 2004, J. Fluid Mech.
521); experiments and direct simulations give 0.42-0.48 at Reynolds numbers sqrt(g' H) H / nu
of 10^3-10^4 (Shin et al. 2004; Hartel, Meiburg & Necker 2000, J. Fluid Mech. 418: 0.41-0.45
for no-slip walls, 0.47 for free-slip at Re ~ 4000). The check asks 0.40 <= Fr <= 0.52.

The density difference is made three ways: two materials (the density-contrast formulation),
and through temperature with thermal expansion, both as mass-based expansion and as the
Boussinesq body force (``[heat] buoyancy``). The front is the furthest heavy particle within a
quarter of H from the floor; U is the slope of a line fitted to the front position while it
runs from 0.5 H to 2 H from the lock.
"""

from __future__ import annotations

import itertools
import time as _time

import numpy as np

from multisph.scene import Scene
from multisph.simulation import BlowUpError, Simulation
from multisph.validation.case import CaseResult, Figure, case, subplots

DEPTH = 0.2  # m, H
LENGTH = 6.0  # tank length in H; the lock at the middle
GRAVITY = 9.81
ROWS = 40  # particles over H
QUICK_ROWS = 20
CONTRASTS = (0.1, 0.01, 0.001)
QUICK_CONTRASTS = (0.1,)
FORMS = ("materials", "expansion", "boussinesq")
QUICK_FORMS = ("materials",)
REYNOLDS = 2000.0  # sqrt(g' H) H / nu
FROUDE_LIMITS = (0.40, 0.52)
FIT_FROM, FIT_TO = 0.5, 2.0  # front distance from the lock, in H
T_REF, T_COLD = 300.0, 280.0  # K; the heavy side is colder


def lock_scene(contrast: float, form: str, rows: int, settings: dict | None = None) -> Scene:
    """The tank, ``rows`` particles over H, heavy fluid on the left; ``form``: ``materials``
    (two materials, density contrast), ``expansion`` or ``boussinesq`` (one material, the heavy
    side 20 K colder, beta = contrast / 20 K). ``settings``: extra section keys."""
    radius = DEPTH / rows / 2.0
    g_reduced = GRAVITY * contrast
    nu = np.sqrt(g_reduced * DEPTH) * DEPTH / REYNOLDS
    length = LENGTH * DEPTH
    half = 0.5 * length
    data = {
        "name": f"lock_exchange_{form}_{contrast:g}",
        "simulation": {"dimension": 2, "particle_radius": radius},
        # a closed tank: no free surface, pressures of both signs (and the hydrostatic split)
        "pressure": {"solver": "dfsph", "clamp_negative": False},
        "viscosity": {"method": "morris1997", "boundary": "free_slip"},
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [length, DEPTH]}],
    }
    if form == "materials":
        data["multiphase"] = {"formulation": "density_contrast"}
        data["materials"] = [
            {"name": "heavy", "density": 1000.0 * (1.0 + contrast), "viscosity": nu},
            {"name": "light", "density": 1000.0, "viscosity": nu},
        ]
        data["fluid_blocks"] = [
            {"material": "heavy", "min": [0.0, 0.0], "max": [half, DEPTH]},
            {"material": "light", "min": [half, 0.0], "max": [length, DEPTH]},
        ]
    else:
        beta = contrast / (T_REF - T_COLD)
        data["heat"] = {"method": "cleary1999", "buoyancy": form}
        data["phase_change"] = {"method": "enthalpy"}
        data["materials"] = [{"name": "water", "density": 1000.0, "viscosity": nu,
                              "specific_heat": 4180.0, "conductivity": 0.0,
                              "temperature": T_REF, "thermal_expansion": beta,
                              "reference_temperature": T_REF}]
        data["fluid_blocks"] = [
            {"material": "water", "min": [0.0, 0.0], "max": [half, DEPTH],
             "temperature": T_COLD},
            {"material": "water", "min": [half, 0.0], "max": [length, DEPTH]},
        ]
    for section, keys in (settings or {}).items():
        data.setdefault(section, {}).update(keys)
    return Scene.from_dict(data)


def heavy_mask(sim: Simulation, form: str) -> np.ndarray:
    s = sim.state
    if form == "materials":
        return s.material == 0
    return s.temperature < 0.5 * (T_REF + T_COLD)


def run_lock(contrast: float, form: str, rows: int, settings: dict | None = None) -> dict:
    """Run until the front is 2.2 H from the lock (or 4 times the time a Fr = 0.5 current
    needs); the front series, the fitted speed and Froude number."""
    scene = lock_scene(contrast, form, rows, settings)
    sim = Simulation(scene)
    lock = 0.5 * LENGTH * DEPTH
    speed_scale = np.sqrt(GRAVITY * contrast * DEPTH)
    end = 4.0 * (2.2 * DEPTH) / (0.5 * speed_scale)
    times, fronts = [], []
    result = {"blowup": 0, "error": "", "steps": 0}
    start = _time.perf_counter()
    sample = 0.0
    try:
        while sim.time < end:
            sim.step()
            result["steps"] += 1
            if sim.time >= sample:
                heavy = heavy_mask(sim, form)
                low = sim.state.position[:, 1] < 0.25 * DEPTH
                x = sim.state.position[heavy & low, 0]
                front = float(x.max()) - lock if x.size else 0.0
                times.append(sim.time)
                fronts.append(front)
                sample += end / 400.0
                if front > 2.2 * DEPTH:
                    break
    except BlowUpError as exc:
        result["blowup"] = 1
        result["error"] = str(exc)
    result["wall"] = _time.perf_counter() - start
    t, xf = np.asarray(times), np.asarray(fronts)
    window = (xf >= FIT_FROM * DEPTH) & (xf <= FIT_TO * DEPTH)
    if window.sum() >= 3:
        speed = float(np.polyfit(t[window], xf[window], 1)[0])
    else:  # never ran the fit window: the mean speed over the run
        speed = float(xf[-1] / t[-1]) if t.size else 0.0
    result.update(times=t, fronts=xf, speed=speed, froude=speed / speed_scale,
                  reached=float(xf.max() / DEPTH) if xf.size else 0.0, end=float(t[-1]))
    return result


@case("lock_exchange", "Lock exchange: gravity currents at 10 %, 1 % and 0.1 % contrast",
      reference="Benjamin 1968 (Fr = 1/2); Shin, Dalziel & Linden 2004; Hartel, Meiburg & "
                "Necker 2000 (0.41-0.47)",
      expected_seconds=250.0, quick_seconds=5.0)
def run(quick: bool) -> CaseResult:
    rows = QUICK_ROWS if quick else ROWS
    contrasts = QUICK_CONTRASTS if quick else CONTRASTS
    forms = QUICK_FORMS if quick else FORMS
    figures = []
    fig, ax = subplots(figsize=(6.4, 4.4))
    for contrast, form in itertools.product(contrasts, forms):
        r = run_lock(contrast, form, rows)
        label = f"{100 * contrast:g} %, {form}"
        scale = np.sqrt(GRAVITY * contrast * DEPTH)
        figures.append(Figure(
            f"Froude number, {label}", r["froude"], FROUDE_LIMITS[0], ">=",
            note=f"U = {r['speed']:.4g} m/s; front reached {r['reached']:.2f} H by "
                 f"t = {r['end']:.3g} s; {r['steps']} steps, {r['wall']:.0f} s"
                 + (f"; {r['error']}" if r["error"] else "")))
        figures.append(Figure(f"Froude number (upper), {label}", r["froude"],
                              FROUDE_LIMITS[1], "<="))
        ax.plot(r["times"] * scale / DEPTH, r["fronts"] / DEPTH, lw=1, label=label)
    tt = np.linspace(0.0, 6.0, 20)
    ax.plot(tt, 0.5 * tt, "k--", lw=1, label="Fr = 0.5")
    ax.plot(tt, 0.42 * tt, "k:", lw=1, label="Fr = 0.42")
    ax.set_xlim(0.0, 6.0)
    ax.set_ylim(0.0, 2.4)
    ax.set_xlabel("t sqrt(g' H) / H")
    ax.set_ylabel("front distance from the lock / H")
    ax.legend(fontsize=6, ncol=2)
    ax.grid(alpha=0.3)
    setup = (f"closed 2D tank {LENGTH:g} H long, H = {DEPTH} m, {rows} particles over H, "
             f"DFSPH, Morris viscosity at Re = {REYNOLDS:g}, free-slip walls")
    return CaseResult(figures, setup, [("front position", fig)])
