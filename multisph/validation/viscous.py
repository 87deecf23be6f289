"""Implicit viscosity (Weiler, Koschier, Brand & Bender 2018) at high viscosity and long steps.

- Poiseuille flow between no-slip plates (Morris, Fox & Zhu 1997, eq. 23, the series of
  :mod:`multisph.validation.poiseuille`) at nu = 10 m^2/s with time steps 100 and 300 times the
  explicit bound 0.125 h^2 / nu: the start-up and the steady profile, with both Laplacians of
  ``implicit_laplacian``; the projected Laplacian's steady centre speed against the one its own
  shear viscosity on the lattice predicts (:func:`shear_viscosity_ratio`).
- A block 20 x 20 particles on the floor under gravity at the CFL step: at nu = 100 m^2/s it
  keeps its height (within 2 % over 0.5 s); at nu = 1e-3 m^2/s it collapses.
"""

from __future__ import annotations

import numpy as np

from multisph import Scene, Simulation
from multisph.validation.case import CaseResult, Figure, case, subplots
from multisph.validation.poiseuille import channel_scene, poiseuille

NU = 10.0  # m^2/s
WIDTH = 0.1  # m
FORCE = 9.81  # m/s^2
SERIES = {"nu": NU, "width": WIDTH, "force": FORCE}
DECAY = WIDTH**2 / (np.pi**2 * NU)  # s, the slowest start-up mode's decay time


def explicit_bound(rows: int, nu: float = NU, width: float = WIDTH) -> float:
    """The explicit viscous step 0.125 h^2 / nu (Morris et al. 1997, eq. 11), h = spacing."""
    return 0.125 * (width / rows) ** 2 / nu


def viscous_channel(rows: int, ratio: float, laplacian: str = "weiler2018",
                    method: str = "weiler2018", **keys) -> Simulation:
    """The Poiseuille channel of :mod:`multisph.validation.poiseuille` at nu = 10 m^2/s with
    dt = ``ratio`` times the explicit bound."""
    extra = {"implicit_laplacian": laplacian, **keys} if method == "weiler2018" else keys
    return Simulation(channel_scene(viscosity=method, rows=rows, nu=NU, width=WIDTH,
                                    force=FORCE, max_dt=ratio * explicit_bound(rows),
                                    viscosity_keys=extra))


def centre_speed_ratio(sim: Simulation) -> float:
    """Mean x velocity of the middle fifth of the channel over the steady profile's there."""
    y = sim.state.position[:, 1].astype(np.float64)
    middle = np.abs(y - 0.5 * WIDTH) < 0.1 * WIDTH
    steady = poiseuille(y[middle], np.inf, **SERIES)
    return float(np.mean(sim.state.velocity[middle, 0]) / np.mean(steady))


def shear_viscosity_ratio(laplacian: str | None = "weiler2018", dim: int = 2,
                          diagonal: bool = False, cells: int = 16) -> float:
    """The shear viscosity of the implicit model's operator over nu, measured on the lattice:
    A applied to v = sin(k . x) e (e perpendicular to k, k along a lattice axis or, with
    ``diagonal``, along (1, -1, 0)) in a periodic box of ``cells`` spacings, projected on the
    exact nu grad^2 v = -nu k^2 v. ``laplacian`` None: the scene's default."""
    from multisph.viscosity.weiler2018 import Weiler2018

    side = 1.0
    sim = Simulation(Scene.from_dict({
        "simulation": {"dimension": dim, "particle_radius": side / cells / 2.0,
                       "gravity": [0.0] * dim, "periodic": [True] * dim,
                       "domain_min": [0.0] * dim, "domain_max": [side] * dim},
        "viscosity": {"method": "weiler2018",
                      **({} if laplacian is None else {"implicit_laplacian": laplacian})},
        "materials": [{"name": "fluid", "density": 1000.0, "viscosity": 1.0}],
        "fluid_blocks": [{"material": "fluid", "min": [0.0] * dim, "max": [side] * dim}]}))
    sim.prepare()
    model: Weiler2018 = sim.viscosity
    wave = np.zeros(dim)
    direction = np.zeros(dim)
    if diagonal:
        wave[:2] = (1.0, -1.0)
        direction[:2] = (1.0, 1.0)
    else:
        wave[1] = 1.0
        direction[0] = 1.0
    wave *= 2.0 * np.pi / side
    direction /= np.linalg.norm(direction)
    velocity = np.sin(sim.state.position.astype(np.float64) @ wave)[:, None] * direction
    acceleration = model.operator(sim)(velocity)
    exact = -(wave @ wave) * velocity
    return float(np.sum(acceleration * exact) / np.sum(exact * exact))


def block_scene(nu: float, cells: int = 20, wall: str = "free_slip", end_time: float = 0.5,
                laplacian: str = "weiler2018") -> Scene:
    """A square block ``cells`` spacings (1 cm) wide and high standing on the floor of a box
    0.6 m wide, implicit viscosity nu, DFSPH, the CFL step."""
    spacing = 0.01
    size = cells * spacing
    return Scene.from_dict({
        "name": "viscous_block",
        "simulation": {"dimension": 2, "particle_radius": spacing / 2.0, "end_time": end_time},
        "viscosity": {"method": "weiler2018", "boundary": wall,
                      "implicit_laplacian": laplacian},
        "materials": [{"name": "wax", "density": 1000.0, "viscosity": nu}],
        "fluid_blocks": [{"material": "wax", "min": [0.3 - size / 2, 0.0],
                          "max": [0.3 + size / 2, size]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [0.6, 0.4]}],
    })


def run_block(scene: Scene) -> dict:
    """Run the block to its end time: the top row's mean height over its initial one, the
    steps, the mean step and the mean iterations of the viscosity solve."""
    sim = Simulation(scene)
    y = sim.state.position[:, 1]
    top = sim.state.particle_id[y > y.max() - 1e-9]

    def height():
        return float(np.mean(sim.state.position[np.isin(sim.state.particle_id, top), 1]))

    start = height()
    iterations = []
    steps = []
    while sim.time < scene.settings["simulation"]["end_time"] - 1e-12:
        info = sim.step()
        iterations.append(info.get("viscosity_iterations", 0))
        steps.append(info["dt"])
    return {"height": height() / start, "steps": sim.step_count, "dt": float(np.mean(steps)),
            "iterations": float(np.mean(iterations)), "max_iterations": int(max(iterations)),
            "sim": sim}


@case("implicit_viscosity", "Implicit viscosity: Poiseuille at 100-300x the explicit step, "
      "viscous block", "Weiler et al. 2018; Morris, Fox & Zhu 1997, eq. 23",
      expected_seconds=600.0, quick_seconds=5.0)
def run(quick: bool) -> CaseResult:
    rows = 30 if quick else 40
    figures: list[Figure] = []
    fig, (left, right) = subplots(1, 2, figsize=(10.0, 4.2))
    yy = np.linspace(0.0, WIDTH, 200)
    left.plot(poiseuille(yy, np.inf, **SERIES) * 1e3, yy * 1e2, "k-", lw=1.0,
              label="steady (Morris et al. 1997)")
    for laplacian in ("morris1997", "weiler2018"):
        sim = viscous_channel(rows, 100.0, laplacian)
        iterations = []
        for t in (DECAY, 4.0 * DECAY, 10.0 * DECAY):
            while sim.time < t - 1e-15:
                iterations.append(sim.step()["viscosity_iterations"])
            error = float(np.sqrt(np.sum((sim.state.velocity[:, 0] - poiseuille(
                sim.state.position[:, 1], sim.time, **SERIES)) ** 2) / np.sum(poiseuille(
                    sim.state.position[:, 1], sim.time, **SERIES) ** 2)))
            judged = laplacian == "morris1997"
            figures.append(Figure(f"{laplacian} Laplacian, dt = 100x explicit: relative L2 error "
                                  f"at t = {t / DECAY:.0f} decay times", error,
                                  0.05 if judged else None))
        figures.append(Figure(f"{laplacian} Laplacian: CG iterations per step", np.mean(
            iterations), note=f"tolerance 1e-4, dt = {sim.dt:.3g} s, nu = {NU} m^2/s"))
        if laplacian == "weiler2018":
            predicted = 1.0 / shear_viscosity_ratio("weiler2018")
            figures.append(Figure("weiler2018 Laplacian: steady centre speed / the one its "
                                  "lattice shear viscosity predicts - 1",
                                  centre_speed_ratio(sim) * (1.0 / predicted) - 1.0, 0.05,
                                  "abs<", note=f"lattice shear viscosity {1 / predicted:.3f} nu"))
        left.plot(sim.state.velocity[:, 0] * 1e3, sim.state.position[:, 1] * 1e2, ".", ms=3,
                  label=f"{laplacian} Laplacian, t = 10 decay times")
    sim = viscous_channel(rows, 300.0, "morris1997")
    while sim.time < 20.0 * DECAY:
        sim.step()
    figures.append(Figure("morris1997 Laplacian, dt = 300x explicit: relative L2 error of the "
                          "steady profile", float(np.sqrt(np.sum((sim.state.velocity[:, 0] - (
                              steady := poiseuille(sim.state.position[:, 1], np.inf,
                                                   **SERIES))) ** 2) / np.sum(steady**2))),
                          0.05))
    for laplacian in ("weiler2018", "morris1997"):
        ratio = [shear_viscosity_ratio(laplacian, diagonal=d) for d in (False, True)]
        figures.append(Figure(f"{laplacian} Laplacian: lattice shear viscosity / nu, along an "
                              "axis and a diagonal (2D)", ratio[0],
                              note=f"diagonal: {ratio[1]:.3f}"))
    left.set_xlabel("u (mm/s)")
    left.set_ylabel("y (cm)")
    left.set_title(f"Poiseuille, nu = {NU} m^2/s, dt = 100 x 0.125 h^2 / nu")
    left.legend(fontsize=7)

    cells = 12 if quick else 20
    end = 0.5
    for nu, limit, op in ((100.0, 0.02, "abs<"), (1e-3, 0.8, "<")):
        result = run_block(block_scene(nu, cells=cells, end_time=end))
        value = result["height"] - 1.0 if op == "abs<" else result["height"]
        figures.append(Figure(f"block nu = {nu:g} m^2/s: top height at {end} s"
                              + (" / initial - 1" if op == "abs<" else " / initial"), value,
                              limit, op, note=f"{result['steps']} steps, mean dt "
                              f"{result['dt']:.3g} s, {result['iterations']:.0f} CG iterations "
                              f"per step (max {result['max_iterations']}); explicit bound "
                              f"{0.125 * 0.01**2 / nu:.3g} s"))
        s = result["sim"].state
        right.plot(s.position[:, 0], s.position[:, 1], ".", ms=2, label=f"nu = {nu:g} m^2/s")
    right.set_aspect("equal")
    right.set_title(f"{cells} x {cells} block after {end} s (free-slip floor)")
    right.legend(fontsize=7)
    fig.tight_layout()
    setup = (f"channel {rows} rows x 10 periodic columns, nu = {NU} m^2/s, F = {FORCE} m/s^2, "
             f"no-slip walls, DFSPH; block {cells} x {cells}, spacing 1 cm, DFSPH, CFL step")
    return CaseResult(figures, setup, [("profiles and blocks", fig)])
