"""Bodies (multisph.bodies): the rigid-body integrator, Archimedes on a held body, floating
drafts, momentum and added mass of the two-way coupling, and contacts.

The scenes here are shared with the fast tests (tests/bodies), which run them smaller or
shorter.
"""

from __future__ import annotations

import numpy as np

from multisph import Scene, Simulation
from multisph.bodies.forces import entry_forces
from multisph.bodies.rigid import RigidBody
from multisph.simulation import BlowUpError
from multisph.validation.case import CaseResult, Figure, case, subplots

WATER = 1000.0
SQUARE_ADDED_MASS = 1.19  # m_a / (rho a^2) of a square cylinder (Brennen 1982, table 2)
FLOAT_BOX = (0.16, 0.08)  # width, height: upright stable at every density


# --------------------------------------------------------------------------- scenes


def periodic_body(solver: str = "dfsph", coupling: str = "auto", density: float = 700.0,
                  viscosity: str = "none", wall: str = "free_slip") -> Simulation:
    """A fully periodic 0.4 m box of water without gravity (d = 2 cm) and a dynamic square of
    0.1 m started at (0.2, 0.1) m/s and 1 rad/s."""
    return Simulation(Scene.from_dict({
        "name": "periodic_body",
        "simulation": {"dimension": 2, "particle_radius": 0.01, "gravity": [0.0, 0.0],
                       "periodic": [True, True], "domain_min": [0, 0],
                       "domain_max": [0.4, 0.4]},
        "pressure": {"solver": solver},
        "boundary_handling": {"body_coupling": coupling},
        "viscosity": {"method": viscosity},
        "materials": [{"name": "water", "density": WATER, "viscosity": 1e-3}],
        "fluid_blocks": [{"material": "water", "min": [0, 0], "max": [0.4, 0.4]}],
        "boundaries": [{"type": "box_obstacle", "min": [0.14, 0.14], "max": [0.24, 0.24],
                        "motion": "dynamic", "density": density, "velocity": [0.2, 0.1],
                        "angular_velocity": 1.0, "wall": wall}]}))


def total_momentum(sim: Simulation) -> np.ndarray:
    """Fluid plus bodies."""
    total = sim.total_momentum().copy()
    for body in sim.bodies.dynamic:
        total += body.rigid.mass * body.rigid.velocity[:sim.dim]
    return total


def added_mass_ratio(sim: Simulation) -> float:
    """m_a / (1.19 rho a^2) from the body's speed: momentum m U0 = (m + m_a) U."""
    body = sim.bodies.bodies[0].rigid
    ratio = np.linalg.norm(body.velocity[:2]) / np.linalg.norm([0.2, 0.1])
    return float(body.mass * (1.0 / ratio - 1.0) / (SQUARE_ADDED_MASS * WATER * 0.1**2))


def floating_box(relative: float, solver: str = "dfsph", coupling: str = "auto",
                 box=FLOAT_BOX, radius: float = 0.005,
                 representation: str = "particles") -> Simulation:
    """Water 0.2 m deep in a tank 0.6 m wide, a box of ``relative`` times its density placed
    at its draft in the middle; tank and box as boundary particles or volume maps."""
    width, depth = 0.6, 0.2
    b, h = box
    return Simulation(Scene.from_dict({
        "name": "floating_box",
        "simulation": {"dimension": 2, "particle_radius": radius},
        "pressure": {"solver": solver},
        "boundary_handling": {"body_coupling": coupling, "representation": representation},
        "materials": [{"name": "water", "density": WATER}],
        "fluid_blocks": [{"material": "water", "min": [0, 0], "max": [width, depth]}],
        "boundaries": [
            {"type": "box", "min": [0, 0], "max": [width, 0.4]},
            {"type": "box_obstacle", "min": [0.3 - b / 2, depth - relative * h],
             "max": [0.3 + b / 2, depth + (1 - relative) * h], "motion": "dynamic",
             "density": WATER * relative}]}))


def interface_box(solver: str = "dfsph", mixture: str = "none", radius: float = 0.005,
                  pair_pressure: str = "solenthaler2008") -> Simulation:
    """Water 0.15 m deep under oil (800 kg/m^3) 0.15 m deep in a tank 0.6 m wide, a box
    0.16 x 0.08 m of 900 kg/m^3 placed with its lower half in the water: where it is at rest
    (half in each layer, (rho_b - rho_oil) / (rho_water - rho_oil) = 0.5). ``mixture``: the
    layers as phases of a mixture model (ren2014 on wcsph, jiang2020 on dfsph);
    ``pair_pressure``: density contrast's ``[multiphase] interface_pressure``."""
    b, h = FLOAT_BOX
    scene = {
        "name": "interface_box",
        "simulation": {"dimension": 2, "particle_radius": radius},
        "pressure": {"solver": solver},
        "multiphase": {"interface_pressure": pair_pressure},
        "materials": [{"name": "water", "density": WATER, "viscosity": 1e-3},
                      {"name": "oil", "density": 800.0, "viscosity": 1e-3}],
        "fluid_blocks": [{"material": "water", "min": [0, 0], "max": [0.6, 0.15]},
                         {"material": "oil", "min": [0, 0.15], "max": [0.6, 0.3]}],
        "boundaries": [
            {"type": "box", "min": [0, 0], "max": [0.6, 0.45]},
            {"type": "box_obstacle", "min": [0.3 - b / 2, 0.15 - h / 2],
             "max": [0.3 + b / 2, 0.15 + h / 2], "motion": "dynamic", "density": 900.0}]}
    if mixture != "none":
        scene["mixture"] = {"model": mixture}
        scene["multiphase"] = {"formulation": "standard"}
        scene["viscosity"] = {"method": "morris1997"}
        if solver == "wcsph":
            scene["pressure"]["sound_speed"] = 20.0
    return Simulation(Scene.from_dict(scene))


def interface_height(sim: Simulation) -> float:
    """The oil-water interface from the water's volume, which the flow keeps: the water fills
    the tank's width W up to h_w except where the box (width b, lowest face y0) reaches below
    it, so A_w = W h_w - b (h_w - y0) and h_w = (A_w - b y0) / (W - b). A_w is the water
    particles' count times d^2 (the sum of the water fractions in a mixture)."""
    fractions = sim.state.extra.get("volume_fraction")
    if fractions is not None:
        count = float(np.sum(fractions[:, 0]))
    else:
        count = float(np.sum(sim.state.material == 0))
    area = count * sim.particle_diameter**2
    width, (b, h) = 0.6, FLOAT_BOX
    lowest = sim.bodies.bodies[0].rigid.position[1] - 0.5 * h
    return (area - b * lowest) / (width - b)


def draft(sim: Simulation, height: float) -> float:
    """The free surface 0.2 m beside the body minus the body's lowest face."""
    x = sim.state.position
    beside = np.abs(x[:, 0] - 0.1) < 0.05
    surface = float(np.max(x[beside, 1])) + sim.particle_radius
    return surface - (sim.bodies.bodies[0].rigid.position[1] - 0.5 * height)


def tilt(sim: Simulation) -> float:
    """The body's rotation about z (rad)."""
    q = sim.bodies.bodies[0].rigid.orientation
    return float(2.0 * np.arctan2(q[3], q[0]))


def held_disc(across: int, spacing: float = 0.01, motion: str = "kinematic",
              representation: str = "particles") -> Simulation:
    """A disc of ``across`` spacings held still (a kinematic body at rest) in the middle of
    water 0.5 m deep in a tank 0.6 m wide, DFSPH with XSPH 0.05; tank and disc as boundary
    particles or volume maps."""
    radius = across * spacing / 2
    return Simulation(Scene.from_dict({
        "name": "held_disc",
        "simulation": {"dimension": 2, "particle_radius": spacing / 2},
        "boundary_handling": {"representation": representation},
        "viscosity": {"method": "xsph", "xsph_factor": 0.05},
        "materials": [{"name": "water", "density": WATER}],
        "fluid_blocks": [{"material": "water", "min": [0, 0], "max": [0.6, 0.5]}],
        "boundaries": [{"type": "box", "min": [0, 0], "max": [0.6, 0.6]},
                       {"type": "sphere", "center": [0.3, 0.25], "radius": radius,
                        "motion": motion}]}))


def held_disc_forces(across: int, representation: str = "particles") -> tuple[float, ...]:
    """(sideways force, upward force) / rho g V and torque / (rho g V r) on the held disc of
    :func:`held_disc` (d = 1 cm at 20 across, 0.5 cm otherwise), averaged over 0.5-0.7 s."""
    spacing = 0.01 if across == 20 else 0.005
    sim = held_disc(across, spacing, representation=representation)
    sim.run_until(0.5)
    samples = []
    while sim.time < 0.7:
        sim.step()
        force, torque = entry_forces(sim, point=[0.3, 0.25])
        samples.append(np.concatenate([force[1], torque[1]]))
    fx, fy, *_, tz = np.mean(samples, axis=0)
    radius = across * spacing / 2
    buoyancy = WATER * 9.81 * np.pi * radius**2
    return fx / buoyancy, fy / buoyancy, tz / (buoyancy * radius)


def block_scene(gravity=(0.0, -9.81), box=((0.1, 0.02), (0.2, 0.07)), more=(),
                **body) -> Simulation:
    """A dry tank 0.6 m wide (a little water held behind a dam in its far corner) and a
    dynamic block of 2000 kg/m^3 on or above its floor (``more``: further (min, max) blocks
    alike)."""
    blocks = [box, *more]
    return Simulation(Scene.from_dict({
        "name": "block",
        "simulation": {"dimension": 2, "particle_radius": 0.005, "gravity": list(gravity)},
        "materials": [{"name": "water", "density": WATER}],
        "fluid_blocks": [{"material": "water", "min": [0.5, 0], "max": [0.6, 0.03]}],
        "boundaries": [{"type": "box", "min": [0, 0], "max": [0.6, 0.4]},
                       {"type": "box_obstacle", "min": [0.46, 0], "max": [0.48, 0.1]}]
        + [{"type": "box_obstacle", "min": list(lo), "max": list(hi), "motion": "dynamic",
            "density": 2000.0, **body} for lo, hi in blocks]}))


def incline(theta: float, mu: float, settle: float = 0.1,
            until: float = 0.2) -> tuple[float, float]:
    """(acceleration along the slope between ``settle`` and ``until``, speed at ``until``) of
    a block on a floor under gravity tilted by theta."""
    g = 9.81 * np.array([np.sin(theta), -np.cos(theta)])
    sim = block_scene(gravity=g, box=((0.05, 0.005), (0.15, 0.055)), friction=mu)
    sim.run_until(settle)
    v0, t0 = sim.bodies.bodies[0].rigid.velocity[0], sim.time
    sim.run_until(until)
    v = sim.bodies.bodies[0].rigid.velocity
    return float((v[0] - v0) / (sim.time - t0)), float(np.linalg.norm(v))


def pendulum_period(until: float = 3.0) -> tuple[float, float]:
    """(measured, analytic) small-amplitude period of a plank 0.02 x 0.2 m of 2000 kg/m^3
    hinged at its upper end (``pivot``) in a dry tank, nudged at 0.3 rad/s: the physical
    pendulum's T = 2 pi sqrt(I_p / (m g l)), I_p about the pivot, l = 0.1 m."""
    sim = Simulation(Scene.from_dict({
        "name": "pendulum",
        "simulation": {"dimension": 2, "particle_radius": 0.005},
        "materials": [{"name": "water", "density": WATER}],
        "fluid_blocks": [{"material": "water", "min": [0.5, 0], "max": [0.6, 0.03]}],
        "boundaries": [{"type": "box", "min": [0, 0], "max": [0.6, 0.6]},
                       {"type": "box_obstacle", "min": [0.29, 0.3], "max": [0.31, 0.5],
                        "motion": "dynamic", "density": 2000.0, "pivot": [0.3, 0.5],
                        "angular_velocity": 0.3}]}))
    times, angles = [], []
    while sim.time < until:
        sim.step()
        times.append(sim.time)
        angles.append(tilt(sim))
    times, angles = np.array(times), np.array(angles)
    upward = times[1:][(angles[:-1] < 0.0) & (angles[1:] >= 0.0)]
    mass = 2000.0 * 0.02 * 0.2
    inertia = mass * (0.2**2 + 0.02**2) / 12.0 + mass * 0.1**2
    return float(np.mean(np.diff(upward))), float(2 * np.pi * np.sqrt(inertia / (mass * 9.81
                                                                                * 0.1)))


# ---------------------------------------------------------------------------- cases


@case("rigid_integrator", "Rigid bodies without fluid",
      "Euler's equations: conservation of angular momentum and energy of a free top, the "
      "intermediate-axis instability; friction on an incline g (sin - mu cos); the period of a "
      "physical pendulum",
      expected_seconds=20.0, quick_seconds=5.0)
def rigid_integrator(quick: bool) -> CaseResult:
    figures = []
    body = RigidBody(1.0, np.diag([1.0, 2.0, 3.0]), angular_velocity=[0.01, 1.0, 0.0])
    start_l, start_e = body.angular_momentum(), body.kinetic_energy()
    spin = []
    for _ in range(4000):
        body.step(0.01)
        spin.append((body.rotation.T @ body.angular_velocity)[1])  # body frame
        if len(spin) == 1000:
            figures.append(Figure("free top, 1000 steps: |L - L0| / |L0|",
                                  float(np.linalg.norm(body.angular_momentum() - start_l)
                                        / np.linalg.norm(start_l)), 1e-6, "<"))
            figures.append(Figure("free top, 1000 steps: |E - E0| / E0",
                                  abs(body.kinetic_energy() - start_e) / start_e, 1e-6, "<"))
    figures.append(Figure("intermediate axis: smallest omega_y / omega_y0 within 4000 steps",
                          min(spin), -0.5, "<", note="the spin flips (tennis-racket theorem)"))
    theta = np.radians(20.0)
    _, held = incline(theta, 0.5)
    sliding, _ = incline(theta, 0.2)
    expected = 9.81 * (np.sin(theta) - 0.2 * np.cos(theta))
    figures.append(Figure("block on 20 deg, mu = 0.2: acceleration / g (sin - mu cos) - 1",
                          sliding / expected - 1.0, 0.02, "abs<"))
    figures.append(Figure("block on 20 deg, mu = 0.5 (tan < mu): speed at 0.2 s", held,
                          1e-3, "<", unit="m/s"))
    measured, analytic = pendulum_period()
    figures.append(Figure("hinged plank (pivot): period / physical pendulum's - 1",
                          measured / analytic - 1.0, 0.01, "abs<"))
    fig, ax = subplots()
    ax.plot(0.01 * np.arange(1, len(spin) + 1), spin)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("omega_y, body frame (rad/s)")
    return CaseResult(figures, setup="asymmetric top I = diag(1, 2, 3), omega dt = 0.01; "
                      "block 0.1 x 0.05 m of 2000 kg/m^3 on the floor, gravity tilted by 20 deg, "
                      "d = 1 cm; a plank 0.02 x 0.2 m hinged at its end",
                      plots=[("Spin about the intermediate axis", fig)])


@case("archimedes", "Archimedes on a held body",
      "rho g V on a fully submerged body (Archimedes)", expected_seconds=240.0,
      quick_seconds=5.0)
def archimedes(quick: bool) -> CaseResult:
    figures = []
    sizes = (20,) if quick else (20, 40)
    ratios = []
    for across in sizes:
        side, up, turn = held_disc_forces(across)
        ratios.append(up)
        figures.append(Figure(f"disc {across} across: upward force / rho g V - 1",
                              up - 1.0, 0.02, "abs<",
                              note="the fluid stands ~0.2 spacings off the samples: the "
                              "displaced disc is ~0.4 spacings wider"))
        figures.append(Figure(f"disc {across} across: sideways force / rho g V", side,
                              0.01, "abs<"))
        figures.append(Figure(f"disc {across} across: torque / (rho g V r)", turn, 0.01,
                              "abs<"))
    fig, ax = subplots()
    ax.plot(sizes, ratios, "o-", label="multisph")
    ax.axhline(1.0, color="k", ls="--", label="rho g V")
    ax.fill_between([15, 45], 0.98, 1.02, color="0.9", label="2 %")
    ax.set_xlabel("disc diameter (spacings)")
    ax.set_ylabel("upward force / rho g V")
    ax.legend()
    return CaseResult(figures, setup="disc held (kinematic, at rest) at mid-depth of water "
                      "0.5 m deep, tank 0.6 m, DFSPH, XSPH 0.05; force averaged over 0.5-0.7 s",
                      plots=[("Buoyancy against the body's size", fig)])


def floating_runs(runs, figures: list, representation: str = "particles",
                  prefix: str = "") -> dict:
    """Float the box of :func:`floating_box` to 2 s for each (s, solver, coupling) of ``runs``:
    its draft and tilt into ``figures``, and {label: (t, draft / H) rows}."""
    height = FLOAT_BOX[1]
    series = {}
    for relative, solver, coupling in runs:
        sim = floating_box(relative, solver, coupling, representation=representation)
        label = f"{prefix}s = {relative:g}, {solver}" + (
            f", {coupling}" if coupling != "auto" else "")
        heights = []
        try:
            while sim.time < 2.0:
                sim.step()
                heights.append((sim.time, draft(sim, height) / height))
        except BlowUpError as error:
            figures.append(Figure(f"{label}: ran to 2 s", 0.0, 0.5, ">", note=str(error)[:120]))
            continue
        series[label] = np.array(heights)
        error = (draft(sim, height) - relative * height) / sim.particle_diameter
        figures.append(Figure(f"{label}: (draft - s H) / d at 2 s", error, 0.5, "abs<"))
        figures.append(Figure(f"{label}: tilt at 2 s", abs(tilt(sim)), 0.05, "<", unit="rad"))
    return series


@case("floating_draft", "Floating boxes",
      "Archimedes: a body of relative density s floats with s of its height submerged; "
      "the metacentric stability of a floating square", expected_seconds=300.0,
      quick_seconds=35.0)
def floating_draft(quick: bool) -> CaseResult:
    figures = []
    runs = [(s, solver, "auto") for s in (0.25, 0.5, 0.75) for solver in ("dfsph", "wcsph")]
    runs += [(0.05, "dfsph", "strong"), (0.05, "dfsph", "weak")]
    if quick:
        runs = [(0.5, "dfsph", "auto"), (0.05, "dfsph", "strong")]
    series = floating_runs(runs, figures)
    layered = [("dfsph", "none", "hu_adams2006"), ("dfsph", "none", "solenthaler2008"),
               ("iisph", "none", "solenthaler2008")]
    if not quick:
        layered += [("wcsph", "none", "solenthaler2008"), ("wcsph", "ren2014", None),
                    ("dfsph", "jiang2020", None)]
    for solver, mixture, pair in layered:
        label = f"900 box at the oil-water interface, {solver}, " + (
            mixture if mixture != "none" else pair)
        sim = interface_box(solver, mixture, pair_pressure=pair or "solenthaler2008")
        try:
            sim.run_until(2.0)
        except BlowUpError as error:
            figures.append(Figure(f"{label}: ran to 2 s", 0.0, 0.5, ">", note=str(error)[:120]))
            continue
        centre = sim.bodies.bodies[0].rigid.position[1]
        interface = interface_height(sim)
        figures.append(Figure(f"{label}: (centre - interface) / d at 2 s",
                              (centre - interface) / sim.particle_diameter, 0.5, "abs<",
                              note="half in each layer; the interface from the water's volume"))
    if not quick:
        square = floating_box(0.5, box=(0.1, 0.1))
        square.bodies.bodies[0].rigid.angular_velocity[2] = 0.1
        square.run_until(2.0)
        figures.append(Figure("square at s = 0.5 (unstable upright): tilt at 2 s",
                              abs(tilt(square)), 0.3, ">", unit="rad",
                              note="upright is unstable for 0.211 < s < 0.789"))
    fig, ax = subplots(figsize=(6.4, 4.2))
    for label, data in series.items():
        ax.plot(data[:, 0], data[:, 1], label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("draft / box height")
    ax.legend(fontsize=7)
    return CaseResult(figures, setup="box 0.16 x 0.08 m placed at its draft in water 0.2 m deep, "
                      "tank 0.6 m, d = 1 cm; the draft from the free surface 0.2 m beside it",
                      plots=[("Draft against time", fig)])


@case("body_momentum", "Momentum and added mass of the coupling",
      "conservation of linear momentum; the added mass of a square cylinder, 1.19 rho a^2 "
      "(Brennen 1982)", expected_seconds=60.0, quick_seconds=5.0)
def body_momentum(quick: bool) -> CaseResult:
    figures = []
    for solver, viscosity, wall in (("dfsph", "none", "free_slip"),
                                    ("iisph", "morris1997", "no_slip"),
                                    ("wcsph", "none", "free_slip")):
        sim = periodic_body(solver, density=1000.0, viscosity=viscosity, wall=wall)
        start = total_momentum(sim)
        for _ in range(100):
            sim.step()
        change = float(np.abs(total_momentum(sim) - start).max() / np.abs(start).max())
        figures.append(Figure(f"{solver}, {viscosity} {wall}: |P - P0| / |P0| after 100 steps",
                              change, 1e-12, "<"))
    densities = (50.0, 200.0, 700.0)
    ratios = []
    for density in densities:
        sim = periodic_body("dfsph", "strong", density)
        sim.run_until(0.1)
        ratios.append(added_mass_ratio(sim))
        label = f"strong, {density:g} kg/m^3: added mass / 1.19 rho a^2"
        figures.append(Figure(label, ratios[-1], 1.0, ">",
                              note="more than unbounded: the periodic box, the stand-off"))
        figures.append(Figure(label + " (upper)", ratios[-1], 1.4, "<"))
    weak = periodic_body("dfsph", "weak", 50.0)
    try:
        weak.run_until(0.1)
        blown = 0.0
    except BlowUpError:
        blown = 1.0
    figures.append(Figure("weak, 50 kg/m^3: blew up (1 = yes)", blown,
                          note="the added-mass instability of weak coupling"))
    fig, ax = subplots()
    ax.semilogx(densities, ratios, "o-")
    ax.axhline(1.0, color="k", ls="--", label="unbounded square")
    ax.set_xlabel("body density (kg/m^3)")
    ax.set_ylabel("added mass / 1.19 rho a^2")
    ax.legend()
    return CaseResult(figures, setup="periodic 0.4 m box of water without gravity, d = 2 cm, "
                      "square 0.1 m started at 0.22 m/s; added mass from its speed at 0.1 s",
                      plots=[("Added mass against the body's density", fig)])


@case("contacts", "Contacts of bodies",
      "a body at rest on a floor; Coulomb friction", expected_seconds=30.0, quick_seconds=5.0)
def contacts(quick: bool) -> CaseResult:
    figures = []
    sim = block_scene(restitution=0.1)
    sim.run_until(0.5)
    body = sim.bodies.bodies[0]
    lowest = float(np.min(sim.boundary.position[body.index, 1]))
    d = sim.particle_diameter
    figures.append(Figure("box dropped 2 cm, at rest: (lowest sample - d/2) / d",
                          (lowest - 0.5 * d) / d, 0.1, "abs<"))
    figures.append(Figure("box dropped 2 cm: speed at 0.5 s",
                          float(np.linalg.norm(body.rigid.velocity)), 1e-3, "<", unit="m/s"))
    tower = block_scene(box=((0.1, 0.0), (0.2, 0.05)), more=[((0.12, 0.055), (0.18, 0.095))],
                        restitution=0.1)
    tower.run_until(0.3)
    speeds = []
    while tower.time < 0.6:
        tower.step()
        speeds.append(max(np.linalg.norm(b.rigid.velocity) for b in tower.bodies.dynamic))
    top = tower.bodies.bodies[1]
    gap = (float(np.min(tower.boundary.position[top.index, 1]))
           - float(np.max(tower.boundary.position[tower.bodies.bodies[0].index, 1])))
    figures.append(Figure("stack of two boxes: largest speed 0.3-0.6 s", max(speeds), 1e-3,
                          "<", unit="m/s"))
    figures.append(Figure("stack: (sample gap - d) / d between the boxes", gap / d - 1.0, 0.1,
                          "abs<"))
    return CaseResult(figures, setup="boxes of 2000 kg/m^3 in a dry tank, d = 1 cm")
