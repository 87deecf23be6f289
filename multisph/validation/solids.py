"""Elastic solids (multisph.solids) against beam theory and invariance: a cantilever under its
own weight (Euler-Bernoulli deflection and first frequency), the oscillating plate of Gray,
Monaghan & Swift 2001, the invariance of the elastic forces, and elastic blocks in water."""

from __future__ import annotations

import numpy as np

from multisph.scene import Scene
from multisph.simulation import Simulation
from multisph.validation.case import CaseResult, Figure, case, subplots

# the cantilever of the check: L free, thickness H, rho, E, nu, g
BEAM_LENGTH, BEAM_HEIGHT, BEAM_DENSITY, BEAM_E, BEAM_NU, G = 3.5, 0.4, 1000.0, 5e8, 0.33, 9.81
FIRST_MODE = 1.8751  # beta_1 L of a clamped-free beam
PLATE_LENGTH, PLATE_HEIGHT, PLATE_E, PLATE_NU = 0.2, 0.02, 2e6, 0.3975


def plane_strain_modulus(youngs_modulus: float, poisson_ratio: float, dim: int) -> float:
    """The bending modulus of a beam: E' = E / (1 - nu^2) in 2D (plane strain), E in 3D."""
    return youngs_modulus / (1.0 - poisson_ratio**2) if dim == 2 else youngs_modulus


def cantilever_deflection(modulus: float, length: float = BEAM_LENGTH,
                          height: float = BEAM_HEIGHT, density: float = BEAM_DENSITY,
                          g: float = G) -> float:
    """Euler-Bernoulli tip deflection under the own weight, q L^4 / (8 E I) per unit depth."""
    return density * g * height * length**4 / (8.0 * modulus * height**3 / 12.0)


def cantilever_frequency(modulus: float, length: float = BEAM_LENGTH,
                         height: float = BEAM_HEIGHT, density: float = BEAM_DENSITY) -> float:
    """First natural frequency (1.8751^2 / 2 pi) sqrt(E I / (rho A L^4)) in Hz."""
    return FIRST_MODE**2 / (2.0 * np.pi) * np.sqrt(modulus * height**2 / 12.0
                                                   / (density * length**4))


def beam_scene(method: str, across: int, youngs_modulus: float = BEAM_E, dt: float = 0.01,
               end_time: float = 3.0, length: float = BEAM_LENGTH,
               height: float = BEAM_HEIGHT, poisson_ratio: float = BEAM_NU, g: float = G,
               clamp: float | None = None, time_mode: str = "fixed", **elastic) -> dict:
    """A 2D beam of ``across`` particles through its thickness, clamped over x <= 0 (a clamp
    of ``clamp`` length, default L / 7) and free over 0 < x <= length."""
    spacing = height / across
    clamp = length / 7.0 if clamp is None else clamp
    clamp = spacing * np.ceil(clamp / spacing - 1e-9)
    time = {"mode": "fixed", "dt": dt} if time_mode == "fixed" else {"mode": "cfl",
                                                                      "max_dt": dt}
    return {
        "name": "cantilever",
        "simulation": {"dimension": 2, "particle_radius": 0.5 * spacing, "end_time": end_time,
                       "gravity": [0.0, -g], "domain_min": [-2.0 * clamp, -0.5 * length],
                       "domain_max": [1.5 * length, height + 0.5 * length]},
        "time": time,
        "output": {"picture": False},
        "materials": [{"name": "beam", "density": BEAM_DENSITY, "elastic": {
            "method": method, "youngs_modulus": youngs_modulus,
            "poisson_ratio": poisson_ratio,
            "fixed": [{"min": [-2.0 * clamp, -1.0], "max": [1e-9, 1.0]}], **elastic}}],
        "fluid_blocks": [{"material": "beam", "min": [-clamp, 0.0], "max": [length, height]}],
    }


class TipProbe:
    """The mean vertical displacement of the free end's column of particles."""

    def __init__(self, sim: Simulation) -> None:
        rest = sim.elastic.rest
        self.ids = sim.elastic.ids[rest[:, 0] > rest[:, 0].max() - 1e-9 * sim.particle_diameter]
        self.rest = rest[rest[:, 0] > rest[:, 0].max() - 1e-9 * sim.particle_diameter, 1].mean()

    def __call__(self, sim: Simulation) -> float:
        rows = np.flatnonzero(np.isin(sim.state.particle_id, self.ids))
        return float(sim.state.position[rows, 1].astype(np.float64).mean() - self.rest)


def tip_history(scene: dict) -> tuple[np.ndarray, np.ndarray, Simulation]:
    """Times and tip displacements of every step of the beam ``scene`` to its end time."""
    sim = Simulation(Scene.from_dict(scene))
    probe = TipProbe(sim)
    times, tips = [], []
    end = scene["simulation"]["end_time"]
    while sim.time < end - 1e-12:
        sim.step()
        times.append(sim.time)
        tips.append(probe(sim))
    return np.array(times), np.array(tips), sim


def oscillation(times: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """(period, mean) of an oscillation: twice the mean time between successive crossings of
    its mean (both ways), the mean taken over the half periods between the first and the last
    crossing (found first with the mean of the whole record)."""
    centre = float(values.mean())
    period = float("nan")
    for _ in range(2):
        above = values > centre
        cross = np.flatnonzero(above[:-1] != above[1:])
        if cross.size < 2:
            return float("nan"), centre
        t0, t1 = times[cross], times[cross + 1]
        v0, v1 = values[cross] - centre, values[cross + 1] - centre
        crossings = t0 + (t1 - t0) * (-v0) / (v1 - v0)  # linearly interpolated
        period = 2.0 * float(np.mean(np.diff(crossings)))
        window = (times >= crossings[0]) & (times < crossings[-1])
        if cross.size % 2 == 0:  # an odd number of half periods: drop the last
            window &= times < crossings[-2]
        centre = float(values[window].mean())
    return period, centre


@case("cantilever", "Cantilever under its own weight: deflection and first frequency",
      "Euler-Bernoulli beam theory: q L^4 / (8 E' I) and (1.8751^2 / 2 pi) sqrt(E' I / "
      "(rho A L^4)), E' = E / (1 - nu^2) (2D, plane strain)", 240.0, 150.0)
def run_cantilever(quick: bool) -> CaseResult:
    figures: list[Figure] = []
    fig, (left, right) = subplots(1, 2, figsize=(11.0, 4.2))
    modulus = plane_strain_modulus(BEAM_E, BEAM_NU, 2)
    target = cantilever_deflection(modulus)
    frequency = cantilever_frequency(modulus)
    resolutions = (10,) if quick else (10, 20)
    # peer2018's unpreconditioned CG needs thousands of iterations per 10 ms step at 20 across;
    # kugelstadt2021 reaches the same state (within 0.2 % at 10 across) in about 50
    runs = [("peer2018", 10), *(("kugelstadt2021", across) for across in resolutions)]
    for method, across in runs:
        # dt = 10 ms damps the swing within the 3 s (implicit Euler at omega dt = 0.25):
        # the end is the static deflection
        times, tips, sim = tip_history(beam_scene(method, across, dt=0.01, end_time=3.0,
                                                  max_iterations=5000))
        static = -float(np.mean(tips[times > 2.5]))
        figures.append(Figure(f"{method}, {across} across: static tip deflection / "
                              "Euler-Bernoulli - 1", static / target - 1.0, 0.05, "abs<",
                              note=f"{static * 1e3:.2f} mm against {target * 1e3:.2f} mm; "
                              f"{sim.last_step.get('elastic_iterations', 0)} CG iterations "
                              "in the last step"))
        left.plot(times, -tips * 1e3, label=f"{method}, {across} across, dt 10 ms")
    for method, across in [("peer2018", 10), *(("kugelstadt2021", a) for a in resolutions[1:])]:
        times, tips, _ = tip_history(beam_scene(method, across, dt=1e-3, end_time=0.8))
        period, mean = oscillation(times, -tips)
        figures.append(Figure(f"{method}, {across} across, dt = 1 ms: first frequency / "
                              "Euler-Bernoulli - 1", 1.0 / period / frequency - 1.0, 0.05,
                              "abs<", note=f"{1.0 / period:.3f} Hz against {frequency:.3f} Hz"))
        right.plot(times, -tips * 1e3, label=f"{method}, {across} across, dt 1 ms")
    # becker2009 (explicit) on a softer beam that stays below 2 % of L
    soft = 2e8
    soft_modulus = plane_strain_modulus(soft, BEAM_NU, 2)
    across = 10
    scene = beam_scene("becker2009", across, youngs_modulus=soft, dt=1.0, end_time=0.9,
                       time_mode="cfl")
    times, tips, sim = tip_history(scene)
    period, mean = oscillation(times, -tips)
    soft_target = cantilever_deflection(soft_modulus)
    figures.append(Figure(f"becker2009, E = {soft:.0e} Pa, {across} across: mean tip deflection "
                          "/ Euler-Bernoulli - 1", mean / soft_target - 1.0, 0.05, "abs<",
                          note=f"{mean * 1e3:.2f} mm against {soft_target * 1e3:.2f} mm "
                          f"({soft_target / BEAM_LENGTH:.1%} of L); explicit dt "
                          f"{sim.dt:.3g} s"))
    figures.append(Figure(f"becker2009, E = {soft:.0e} Pa, {across} across: first frequency / "
                          "Euler-Bernoulli - 1", 1.0 / period / cantilever_frequency(soft_modulus)
                          - 1.0, 0.05, "abs<", note=f"{1.0 / period:.3f} Hz"))
    right.plot(times, -tips * 1e3, label=f"becker2009, E = {soft:.0e} Pa, {across} across")
    left.axhline(target * 1e3, color="k", lw=0.8, ls="--", label="Euler-Bernoulli")
    for axis in (left, right):
        axis.set_xlabel("t (s)")
        axis.set_ylabel("tip deflection (mm)")
        axis.legend(fontsize=7)
    left.set_title("static deflection (damped by the 10 ms implicit step)")
    right.set_title("swing")
    fig.tight_layout()
    setup = (f"2D (plane strain), L = {BEAM_LENGTH} m free, H = {BEAM_HEIGHT} m, rho = "
             f"{BEAM_DENSITY:g}, E = {BEAM_E:g} Pa, nu = {BEAM_NU}, clamped over L / 7, "
             "DFSPH, fixed dt")
    return CaseResult(figures, setup, [("tip deflection", fig)])


def plate_shape(x: np.ndarray, length: float = PLATE_LENGTH) -> np.ndarray:
    """The first mode of a clamped-free plate, f(x) / f(L) (Gray et al. 2001, eq. 33)."""
    k = FIRST_MODE / length

    def f(s):
        return ((np.cos(k * s) - np.cosh(k * s)) - (np.cos(k * length) - np.cosh(k * length))
                / (np.sin(k * length) + np.sinh(k * length)) * (np.sin(k * s) - np.sinh(k * s)))
    return f(x) / f(length)


def plate_period(youngs_modulus: float = PLATE_E, poisson_ratio: float = PLATE_NU,
                 height: float = PLATE_HEIGHT, length: float = PLATE_LENGTH,
                 density: float = 1000.0) -> float:
    """2 pi / omega, omega^2 = E H^2 k^4 / (12 rho (1 - nu^2)) (Gray et al. 2001, eq. 32)."""
    k = FIRST_MODE / length
    omega = np.sqrt(youngs_modulus * height**2 * k**4 / (12.0 * density
                                                         * (1.0 - poisson_ratio**2)))
    return float(2.0 * np.pi / omega)


def plate_run(method: str, across: int, dt: float | None, periods: float = 2.2,
              speed: float = 0.01) -> tuple[np.ndarray, np.ndarray, Simulation]:
    """The plate of Gray et al. 2001 with the first mode's velocity v_y = V c_0 f(x) / f(L)
    (V = ``speed``, c_0 the bar's wave speed), clamped over L / 4, no gravity."""
    c0 = float(np.sqrt(PLATE_E / 1000.0))
    scene = beam_scene(method, across, youngs_modulus=PLATE_E, poisson_ratio=PLATE_NU,
                       length=PLATE_LENGTH, height=PLATE_HEIGHT, g=0.0,
                       clamp=PLATE_LENGTH / 4.0, dt=dt or 1.0,
                       end_time=periods * plate_period(),
                       time_mode="fixed" if dt else "cfl")
    sim = Simulation(Scene.from_dict(scene))
    s = sim.state
    x = s.position[:, 0].astype(np.float64)
    s.velocity[:, 1] = np.where(x > 0.0, speed * c0 * plate_shape(np.maximum(x, 0.0)), 0.0)
    probe = TipProbe(sim)
    times, tips = [], []
    while sim.time < scene["simulation"]["end_time"] - 1e-12:
        sim.step()
        times.append(sim.time)
        tips.append(probe(sim))
    return np.array(times), np.array(tips), sim


@case("oscillating_plate", "Oscillating plate (Gray, Monaghan & Swift 2001)",
      "Gray, Monaghan & Swift 2001, CMAME 190: period 2 pi / omega of the first mode, "
      "0.254 s", 300.0, 120.0)
def run_oscillating_plate(quick: bool) -> CaseResult:
    figures: list[Figure] = []
    fig, axis = subplots(figsize=(7.0, 4.0))
    expected = plate_period()
    runs = [("becker2009", 10, None), ("peer2018", 10, 2e-4), ("kugelstadt2021", 10, 2e-4)]
    if not quick:
        runs += [("kugelstadt2021", 20, 2e-4)]
    for method, across, dt in runs:
        times, tips, sim = plate_run(method, across, dt)
        period, _ = oscillation(times, tips)
        figures.append(Figure(f"{method}, {across} across: period / Gray et al. - 1",
                              period / expected - 1.0, 0.05, "abs<",
                              note=f"{period:.4f} s against {expected:.4f} s, dt "
                              f"{sim.dt:.2g} s"))
        axis.plot(times, tips * 1e3, label=f"{method}, {across} across")
    axis.set_xlabel("t (s)")
    axis.set_ylabel("tip displacement (mm)")
    axis.legend(fontsize=7)
    fig.tight_layout()
    setup = (f"2D, L = {PLATE_LENGTH} m, H = {PLATE_HEIGHT} m, E = {PLATE_E:g} Pa, nu = "
             f"{PLATE_NU}, rho 1000, clamped over L / 4, V = 0.01 c0, two periods")
    return CaseResult(figures, setup, [("tip displacement", fig)])


TORQUE_NOTES = {
    "becker2009": ("the moment matrix's rotation is not that of F, so the force is no exact "
                   "energy gradient and angular momentum is not exactly conserved"),
    "kugelstadt2021": "its zero-energy force (isotropic, for a constant matrix) is not central",
}


def block_scene(dim: int, method: str, size: tuple = (0.1, 0.06, 0.06),
                radius: float = 0.005) -> dict:
    """An elastic block at rest, no gravity (the invariance checks)."""
    return {
        "simulation": {"dimension": dim, "particle_radius": radius, "gravity": [0.0] * dim},
        "time": {"mode": "fixed", "dt": 1e-4},
        "output": {"picture": False},
        "materials": [{"name": "rubber", "density": 1000.0, "elastic": {
            "method": method, "youngs_modulus": 1e6, "poisson_ratio": 0.3}}],
        "fluid_blocks": [{"material": "rubber", "min": [0.0] * dim, "max": list(size[:dim])}],
    }


def moved_solids(sim: Simulation, position: np.ndarray):
    """The solids' forces and stresses with their particles moved to ``position`` (rows in
    the solids' numbering)."""
    solids = sim.elastic
    sim.state.position[solids.rows] = position
    solids.gather(sim)
    solids.compute_forces(sim)
    return solids


def rotation_matrix(dim: int, angle: float) -> np.ndarray:
    """A rotation by ``angle`` about z (and by 0.3 rad about x in 3D)."""
    c, s = np.cos(angle), np.sin(angle)
    if dim == 2:
        return np.array([[c, -s], [s, c]])
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(0.3), -np.sin(0.3)],
                     [0.0, np.sin(0.3), np.cos(0.3)]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ tilt


@case("elastic_invariance", "Elastic forces: rigid motion, momentum, Hooke's law",
      "Rigid motions carry no elastic force; pair forces sum to zero; a uniaxial stretch "
      "gives sigma_xx = E eps (3D) or E / (1 - nu^2) eps (2D, plane strain)", 5.0, 5.0)
def run_elastic_invariance(quick: bool) -> CaseResult:
    figures: list[Figure] = []
    radius = 0.005
    for dim in (2, 3):
        for method in ("becker2009", "peer2018", "kugelstadt2021"):
            sim = Simulation(Scene.from_dict(block_scene(dim, method, radius=radius)))
            solids = sim.elastic
            sim.elastic.gather(sim)
            rest = solids.rest
            scale = 1e6 * sim.particle_volume / sim.particle_diameter  # E V / d
            moved = rest @ rotation_matrix(dim, 0.7).T + np.array([0.3, -0.2, 0.1][:dim])
            force = moved_solids(sim, moved).force
            figures.append(Figure(f"{dim}D {method}: max |f| under a rigid motion / (E V / d)",
                                  np.abs(force).max() / scale, 1e-9))
            rng = np.random.default_rng(1)
            moved = rest @ rotation_matrix(dim, 0.4).T + 0.1 * sim.particle_diameter * (
                rng.standard_normal(rest.shape))
            force = moved_solids(sim, moved).force
            figures.append(Figure(f"{dim}D {method}: |sum f| / max |f| (random deformation)",
                                  np.abs(force.sum(axis=0)).max() / np.abs(force).max(), 1e-10))
            lever = moved - moved.mean(axis=0)
            torque = (np.sum(lever[:, 0] * force[:, 1] - lever[:, 1] * force[:, 0]) if dim == 2
                      else np.abs(np.cross(lever, force).sum(axis=0)).max())
            exact = method == "peer2018"
            figures.append(Figure(f"{dim}D {method}: |sum x x f| / (max |f| extent)",
                                  abs(torque) / (np.abs(force).max() * 0.1),
                                  1e-10 if exact else None,
                                  note=TORQUE_NOTES.get(method, "")))
        eps = 1e-3
        nu = 0.3
        modulus, lateral = (1e6 / (1 - nu**2), nu / (1 - nu)) if dim == 2 else (1e6, nu)
        sim = Simulation(Scene.from_dict(block_scene(dim, "peer2018", radius=radius)))
        sim.elastic.gather(sim)
        rest = sim.elastic.rest
        stress = moved_solids(sim, rest * np.array([1 + eps] + [1 - lateral * eps] * (dim - 1)))
        stress = stress.stress
        figures.append(Figure(f"{dim}D uniaxial stretch 1e-3: max |sigma_xx / (E' eps) - 1| "
                              "over all particles", np.abs(stress[:, 0, 0] / (modulus * eps)
                                                           - 1.0).max(), 0.01))
        sim.elastic.correction[:] = np.eye(dim)
        sim.elastic.compute_forces(sim)
        figures.append(Figure(f"{dim}D the same without the kernel-gradient correction",
                              np.abs(sim.elastic.stress[:, 0, 0] / (modulus * eps) - 1.0).max(),
                              note="the free surfaces' stress is wrong without it"))
    setup = f"blocks 0.1 x 0.06 (x 0.06) m, spacing {2 * radius} m, E = 1 MPa, nu = 0.3"
    return CaseResult(figures, setup)


def floating_scene(radius: float, density: float, method: str = "peer2018",
                   end_time: float = 3.0) -> dict:
    """A 2D tank 0.6 m wide, water 0.3 m deep, and an elastic block (E = 1 MPa): of
    ``density`` below 1000 a plate 0.2 m wide and 6 cm (5 cm below 1 cm spacing) high on the
    surface (wide, so that it floats upright); of 1000 a 0.1 m square painted into the water
    at mid-depth."""
    if density < 1000.0:
        height = 0.06 if radius >= 0.01 else 0.05
        block = {"material": "solid", "min": [0.2, 0.3], "max": [0.4, 0.3 + height]}
    else:
        block = {"material": "solid", "min": [0.25, 0.1], "max": [0.35, 0.2], "paint": True}
    return {
        "name": "elastic_floating",
        "simulation": {"dimension": 2, "particle_radius": radius, "end_time": end_time},
        "viscosity": {"method": "xsph", "xsph_factor": 0.01},
        "output": {"picture": False},
        "materials": [{"name": "water", "density": 1000.0},
                      {"name": "solid", "density": density, "elastic": {
                          "method": method, "youngs_modulus": 1e6, "poisson_ratio": 0.3}}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [0.6, 0.3]}, block],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [0.6, 0.6]}],
    }


def floating_run(radius: float, density: float, method: str = "peer2018",
                 end_time: float = 3.0, average: float = 1.0) -> dict:
    """The block's draft (light block: water level far from it minus the block's bottom)
    over its height, or its centroid's drift (neutral block), averaged over the last
    ``average`` seconds; in particle spacings from the target."""
    scene = floating_scene(radius, density, method, end_time)
    sim = Simulation(Scene.from_dict(scene))
    d = sim.particle_diameter
    solid = sim.state.material == 1
    height = float(np.ptp(sim.state.position[solid, 1])) + d
    start = sim.state.position[solid].astype(np.float64).mean(axis=0)
    drafts, drifts, times = [], [], []
    while sim.time < end_time - 1e-12:
        sim.step()
        s = sim.state
        x = s.position.astype(np.float64)
        solid = s.material == 1
        water = (s.material == 0) & ((x[:, 0] < 0.12) | (x[:, 0] > 0.48))
        level = float(np.sort(x[water, 1])[-10:].mean()) + 0.5 * d
        drafts.append(level - (float(x[solid, 1].min()) - 0.5 * d))
        drifts.append(np.linalg.norm(x[solid].mean(axis=0) - start))
        times.append(sim.time)
    times = np.array(times)
    late = times > end_time - average
    return {"draft": float(np.mean(np.array(drafts)[late])), "height": height,
            "drift": float(np.max(np.array(drifts)[late])), "spacing": d, "times": times,
            "drafts": np.array(drafts), "drifts": np.array(drifts), "sim": sim}


@case("elastic_floating", "Elastic blocks in water: a light plate floats, a neutral block "
      "stays", "Archimedes: draft / height = rho_solid / rho_water", 60.0, 20.0)
def run_elastic_floating(quick: bool) -> CaseResult:
    figures: list[Figure] = []
    fig, axis = subplots(figsize=(7.0, 4.0))
    radius = 0.01 if quick else 0.005
    for method in ("peer2018", "kugelstadt2021") if not quick else ("peer2018",):
        light = floating_run(radius, 500.0, method)
        error = (light["draft"] - 0.5 * light["height"]) / light["spacing"]
        figures.append(Figure(f"{method}: plate of 500 kg/m^3, mean draft over the last 1 s - "
                              "H / 2, in spacings", error, 0.5, "abs<",
                              note=f"draft {light['draft'] * 1e3:.1f} mm, H "
                              f"{light['height'] * 1e3:.0f} mm"))
        axis.plot(light["times"], light["drafts"] / light["height"],
                  label=f"{method}, 500 kg/m^3: draft / H")
        neutral = floating_run(radius, 1000.0, method)
        figures.append(Figure(f"{method}: neutral block (1000 kg/m^3), largest centroid drift "
                              "in the last 1 s, in spacings", neutral["drift"]
                              / neutral["spacing"], 0.5, "<"))
    axis.axhline(0.5, color="k", lw=0.8, ls="--")
    axis.set_xlabel("t (s)")
    axis.set_ylabel("draft / height")
    axis.legend(fontsize=7)
    fig.tight_layout()
    setup = (f"2D tank 0.6 m, water 0.3 m deep, spacing {2 * radius} m, E = 1 MPa, nu = 0.3, "
             "DFSPH, density contrast, 3 s")
    return CaseResult(figures, setup, [("draft", fig)])
