"""Every pair of plug-in choices: a scene that selects two of them is refused cleanly by the
scene check, or it runs a few steps without a traceback and with finite state.

Each option is one non-default choice of a scene section (a solver, a formulation, a wall
pressure, a viscosity, a tension, shifting, heat, concentration, phase change, a mixture model,
the kernel, the precision), with the settings it needs to be complete (phase change brings its
heat model, a mixture model its solver). For every pair of options whose settings do not set
one key to two values, a small 2D scene of two fluids in a box takes both; the scene check
may refuse it (with a :class:`~multisph.scene.SceneError`, the documented refusal), or it
must step ``steps`` times and keep positions, velocities, densities, pressures and every
scalar finite.

>>> problems, accepted, refused = check_pairs(steps=3)   # doctest: +SKIP
"""

from __future__ import annotations

import copy
import itertools
import time
import traceback

import numpy as np

from multisph.validation.case import CaseResult, Figure, case

# name: the sections and keys the option sets (section -> {key: value})
OPTIONS: dict[str, dict[str, dict]] = {
    "iisph": {"pressure": {"solver": "iisph"}},
    "wcsph": {"pressure": {"solver": "wcsph"}},
    "unclamped": {"pressure": {"clamp_negative": False}},
    "standard formulation": {"multiphase": {"formulation": "standard"}},
    "hu_adams2006 pairs": {"multiphase": {"interface_pressure": "hu_adams2006"}},
    "adami2012 walls": {"boundary_handling": {"pressure": "adami2012"}},
    "xsph": {"viscosity": {"method": "xsph"}},
    "morris1997": {"viscosity": {"method": "morris1997", "boundary": "no_slip"}},
    "weiler2018": {"viscosity": {"method": "weiler2018"}},
    "shifting": {"shifting": {"method": "lind2012"}},
    "akinci2013 tension": {"surface_tension": {"method": "akinci2013"}},
    "morris2000 interfaces": {"interfacial_tension": {"method": "morris2000"}},
    "heat": {"heat": {"method": "cleary1999", "ambient_coefficient": 0.1}},
    "boussinesq": {"heat": {"method": "cleary1999", "buoyancy": "boussinesq"},
                   "phase_change": {"method": "enthalpy"}},
    "concentration": {"concentration": {"method": "cleary1999", "species": ["dye"]}},
    "phase change": {"heat": {"method": "cleary1999"}, "phase_change": {"method": "enthalpy"}},
    "ren2014 mixture": {"pressure": {"solver": "wcsph"},
                        "mixture": {"model": "ren2014", "slip": 1e-5, "diffusion": 1e-4}},
    "jiang2020 mixture": {"pressure": {"solver": "dfsph"},
                          "mixture": {"model": "jiang2020", "slip": 1e-5, "diffusion": 1e-4}},
    "wendland_c2": {"simulation": {"kernel": "wendland_c2"}},
    "float32": {"simulation": {"precision": "float32"}},
}

# what every option may read from the materials: set on both, as the keys' plug-ins allow
_MATERIAL_KEYS = {
    "heat": {"conductivity": 0.6, "specific_heat": 4180.0, "temperature": 300.0},
    "concentration": {"diffusivity": {"dye": 1e-5}},
    "surface_tension": {"surface_tension": 0.05, "adhesion": 0.01},
    "phase_change": {"thermal_expansion": 2e-4},
}


def _base() -> dict:
    return {
        "name": "pair",
        "simulation": {"dimension": 2, "particle_radius": 0.01},
        "time": {"max_dt": 0.002},
        "materials": [{"name": "water", "density": 1000.0, "viscosity": 1e-3},
                      {"name": "oil", "density": 800.0, "viscosity": 1e-3}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [0.2, 0.1]},
                         {"material": "oil", "min": [0.0, 0.1], "max": [0.2, 0.16]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [0.3, 0.3]}],
    }


def pair_scene(names: tuple[str, ...]) -> dict | None:
    """The scene that takes the options ``names`` (None if two of them set one key to two
    values)."""
    data = _base()
    for name in names:
        for section, keys in OPTIONS[name].items():
            target = data.setdefault(section, {})
            for key, value in keys.items():
                if key in target and target[key] != value:
                    return None
                target[key] = copy.deepcopy(value)
    for section, keys in _MATERIAL_KEYS.items():
        if section in data:
            for material in data["materials"]:
                material.update(copy.deepcopy(keys))
    if "interfacial_tension" in data:
        data["interfaces"] = [{"materials": ["water", "oil"], "tension": 0.02}]
    if "mixture" in data:
        data["fluid_blocks"][1] = {"fractions": {"water": 0.3, "oil": 0.7},
                                   "min": [0.0, 0.1], "max": [0.2, 0.16]}
    if "concentration" in data:
        data["fluid_blocks"][0]["concentration"] = {"dye": 1.0}
    return data


def _finite(sim) -> str | None:
    s = sim.state
    for name in ("position", "velocity", "density", "pressure", "mass"):
        if not np.all(np.isfinite(getattr(s, name))):
            return f"non-finite {name}"
    for name, values in s.extra.items():
        if np.issubdtype(values.dtype, np.floating) and not np.all(np.isfinite(values)):
            if name in ("enthalpy", "mixture_acceleration", "mixture_last_velocity"):
                continue  # NaN marks "not set yet" there
            return f"non-finite {name}"
    return None


def check_pairs(steps: int = 3, pairs=None) -> tuple[list[str], int, int]:
    """(problems, accepted pairs, refused pairs) over every pair of :data:`OPTIONS` (or the
    given ones)."""
    from multisph import Scene, SceneError, Simulation

    problems: list[str] = []
    accepted = refused = 0
    for names in pairs or itertools.combinations(OPTIONS, 2):
        data = pair_scene(tuple(names))
        if data is None:
            continue
        label = " + ".join(names)
        try:
            scene = Scene.from_dict(data)
        except SceneError:
            refused += 1
            continue
        accepted += 1
        try:
            sim = Simulation(scene)
            for _ in range(steps):
                sim.step()
        except Exception as exc:  # noqa: BLE001 - any escape is the finding
            line = traceback.format_exception_only(type(exc), exc)[-1].strip()
            problems.append(f"{label}: {line[:300]}")
            continue
        bad = _finite(sim)
        if bad:
            problems.append(f"{label}: {bad} after {steps} steps")
    return problems, accepted, refused


@case("plugin_pairs", "Every pair of plug-in choices: refused by the scene check, or it runs",
      "the scene reference's promise: a combination the check accepts runs",
      expected_seconds=120.0, quick_seconds=10.0)
def run_case(quick: bool) -> CaseResult:
    start = time.perf_counter()
    problems, accepted, refused = check_pairs(steps=3 if quick else 20)
    return CaseResult(
        [Figure("accepted pairs that fail (traceback or non-finite state)", len(problems), 0,
                "<=", note="; ".join(problems[:3])[:300]),
         Figure("accepted pairs", accepted, None),
         Figure("refused pairs", refused, None),
         Figure("run time", time.perf_counter() - start, unit="s")],
        setup=f"{len(OPTIONS)} options, every pair of them on a 2D two-fluid box of "
              f"{'3' if quick else '20'} steps")
