"""The simulation of a run: built after the scene's time-step limits are checked."""

from __future__ import annotations

import math

from multisph.pressure.dfsph import BODY_FORCE_LIMIT
from multisph.running.resources import MAX_STEPS, check_resources
from multisph.scene import Scene, SceneError
from multisph.simulation import Simulation


def unconverged_message(sim: Simulation, info: dict) -> str:
    """The warning for the first pressure solve that stopped above its tolerance."""
    solver = sim.solver
    return (f"step {sim.step_count} (t = {sim.time:.6g} s): the pressure solve stopped at "
            f"[pressure] max_iterations = {solver.max_iterations} with a mean density error of "
            f"{100.0 * info['density_error']:.3g} % (max_density_error = "
            f"{100.0 * solver.max_density_error:.3g} %); the fluid is compressed there. If "
            "this repeats, reduce [time] max_dt or raise max_iterations"
            + ("" if sim.startup_speed > 0.0 or not sim.gravity.any() else
               " (or leave [time] startup_speed at its default 1: a column released at rest "
               "then starts with short steps)"))


def check_time_step(sim: Simulation, end_time: float, until_given: bool = False) -> None:
    """Refuse (SceneError) a run whose stability limit lies below [time] min_dt, or that would
    take more than MAX_STEPS steps, naming the setting that causes it."""
    scene = sim.scene
    s = scene.settings
    source = scene.source
    limits = [(sim.solver.time_step_limit(sim), "pressure")]
    limits += [(effect.time_step_limit(sim), effect.kind) for effect in sim.effects]
    limit, kind = min(limits, key=lambda item: item[0])
    if not limit > 0.0:
        limit = 0.0
    if kind == "pressure" and s["pressure"]["solver"] != "wcsph":
        where, key, value = "[simulation]", "gravity", s["simulation"]["gravity"]
        what = (f"the {s['pressure']['solver']} body-force limit {BODY_FORCE_LIMIT:g} "
                "sqrt(d / |g|)")
    elif kind == "pressure":
        p = s["pressure"]
        key = next((k for k in ("sound_speed", "stiffness") if p.get(k) is not None),
                   "exponent")
        where, value = "[pressure]", p.get(key)
        what = f"the {p['solver']} sound-speed limit"
        if key == "exponent" and value == 7.0:
            light = min(range(len(s["materials"])), key=lambda i: s["materials"][i]["density"])
            where, key = f"[[materials]] #{light + 1}", "density"
            value = s["materials"][light]["density"]
    elif kind == "viscosity":
        heavy = max(range(len(s["materials"])), key=lambda i: s["materials"][i]["viscosity"])
        where, key, value = f"[[materials]] #{heavy + 1}", "viscosity", \
            s["materials"][heavy]["viscosity"]
        what = "the viscous stability limit"
    else:
        tension = max((e["tension"] for e in s["interfaces"]), default=0.0)
        where, key, value = "[[interfaces]]", "tension", tension
        what = "the capillary stability limit"
    t = s["time"]
    if limit < t["min_dt"] and (t["mode"] == "cfl" or limit < t["dt"]):
        raise SceneError(f"{source}: {where} {key} = {value!r}: {what} is dt <= {limit:.3g} s, "
                         f"below [time] min_dt = {t['min_dt']:g} s; the run would take "
                         "absurdly many steps or blow up")
    step = min(t["dt"] if t["mode"] == "fixed" else t["max_dt"], limit)
    steps = end_time / step if step > 0.0 else math.inf
    if steps > MAX_STEPS:
        if step == limit and limit < (t["dt"] if t["mode"] == "fixed" else t["max_dt"]):
            cause = f"{where} {key} = {value!r} ({what}, {limit:.3g} s)"
        else:
            cause = (f"[time] dt = {t['dt']!r}" if t["mode"] == "fixed"
                     else f"[time] max_dt = {t['max_dt']!r}")
        end = "--until" if until_given else "[simulation] end_time"
        raise SceneError(f"{source}: {cause}: {end} = {end_time:g} s takes at least "
                         f"{steps:.3g} steps of {step:.3g} s, more than {MAX_STEPS}")


def build_simulation(scene: Scene, end_time: float | None = None,
                     until_given: bool = False) -> Simulation:
    """``Simulation(scene)``, with geometry errors (a bad mesh, a short period) as SceneError.

    The scene's particle counts and memory are checked against this machine from its geometry
    first (:func:`check_resources`), its time step after (:func:`check_time_step`), up to
    ``end_time`` (default: the scene's)."""
    end_time = scene.settings["simulation"]["end_time"] if end_time is None else end_time
    check_resources(scene, end_time)
    from multisph.running.notice import notice_if_slow

    try:
        with notice_if_slow():  # the set-up's kernels compile on first use
            sim = Simulation(scene)
    except SceneError:
        raise
    except (ValueError, OSError) as exc:
        raise SceneError(f"{scene.source}: cannot build the simulation: {exc}") from None
    check_time_step(sim, end_time, until_given)
    return sim
