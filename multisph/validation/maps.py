"""Volume maps (multisph.boundary.maps): the maps' fields against exact integrals, a tank at
rest on map walls, Archimedes on a held disc, floating boxes and a thin plate, with the tank and
the bodies given by maps (the same scenes with boundary particles are the cases archimedes and
floating_draft).
"""

from __future__ import annotations

import numpy as np

from multisph import Scene, Simulation
from multisph.bodies.forces import entry_forces
from multisph.boundary.maps import (
    FIELDS,
    MIN_THICKNESS,
    PSI,
    VOLUME,
    build_map,
    half_space_profile,
    map_sample,
)
from multisph.boundary.volume_map import volume_map_values
from multisph.validation.bodies import (
    WATER,
    floating_runs,
    held_disc_forces,
)
from multisph.validation.case import CaseResult, Figure, case, subplots

H = 0.04  # the support radius of the field checks


def sample_map(grid, points: np.ndarray, dim: int, h: float = H,
               profile: np.ndarray | None = None) -> np.ndarray:
    """The fields of a map at points (n, dim); zero rows where it has nothing of the solid
    (``profile``: the half-space's and the lattice correction's, default the half-space's)."""
    profile = half_space_profile(h, 0, dim) if profile is None else profile
    out = np.zeros((len(points), FIELDS))
    values = np.zeros(FIELDS)
    for k, p in enumerate(points):
        y = np.zeros(3)
        y[:dim] = p
        if map_sample(grid.index, 0, grid.fields, 0, grid.lower, grid.spacing, grid.shape,
                      profile, h, y, dim, values, np.zeros(24)):
            out[k] = values
    return out


def corner_errors(dim: int, cells: int, kind: str = "box") -> tuple[float, float]:
    """(max |Psi error|, max |grad Psi error| / max |grad Psi|) of a map at random points within
    a support of a box's corner, against ray integrals with many directions."""
    spec = {"type": kind, "min": [-0.1] * dim, "max": [0.1] * dim}
    grid = build_map(spec, dim, H, 0, cells)
    points = np.random.default_rng(2).uniform(0.1 - 1.2 * H, 0.1 + H, (300, dim))
    _, psi, gradient = volume_map_values(spec, points, H,
                                         directions=2048 if dim == 2 else 6000)
    values = sample_map(grid, points, dim)
    return (float(np.abs(values[:, PSI] - psi).max()),
            float(np.abs(values[:, 2:2 + dim] - gradient).max() / np.abs(gradient).max()))


def map_tank(representation: str, depth: float = 0.4, width: float = 0.2,
             radius: float = 0.005) -> Simulation:
    """Water ``depth`` deep in a tank ``width`` wide (2D, DFSPH)."""
    return Simulation(Scene.from_dict({
        "name": "tank", "simulation": {"dimension": 2, "particle_radius": radius},
        "boundary_handling": {"representation": representation},
        "materials": [{"name": "water", "density": WATER}],
        "fluid_blocks": [{"material": "water", "min": [0, 0], "max": [width, depth]}],
        "boundaries": [{"type": "box", "min": [0, 0], "max": [width, 1.5 * depth]}]}))


def plate(thick: float, until: float = 0.6) -> int:
    """Particles beyond a map plate ``thick`` m thick after a column of water 0.25 m high
    collapsed onto it (d = 1 cm / 2); a plate thinner than the scene check takes is made with
    the check lowered, to show why it refuses it."""
    import multisph.boundary.maps as maps

    least = maps.MIN_THICKNESS
    maps.MIN_THICKNESS = min(least, 0.5 * thick / 0.02)
    try:
        return _plate(thick, until)
    finally:
        maps.MIN_THICKNESS = least


def _plate(thick: float, until: float) -> int:
    sim = Simulation(Scene.from_dict({
        "name": "plate", "simulation": {"dimension": 2, "particle_radius": 0.005},
        "materials": [{"name": "water", "density": WATER}],
        "fluid_blocks": [{"material": "water", "min": [0, 0], "max": [0.1, 0.25]}],
        "boundaries": [{"type": "box", "min": [0, 0], "max": [0.4, 0.3]},
                       {"type": "box_obstacle", "min": [0.12, 0.0], "max": [0.12 + thick, 0.3],
                        "representation": "volume_map"}]}))
    sim.run_until(until)
    return int(np.sum(sim.state.position[:, 0] > 0.12 + thick))


@case("volume_map", "Volume maps",
      "exact half-space integrals (the spherical cap); rho g V on a tank's floor and a held "
      "disc; Archimedes' draft of floating boxes", expected_seconds=600.0, quick_seconds=25.0)
def volume_map(quick: bool) -> CaseResult:
    figures, plots = [], []
    # the fields beside a face, between the nodes of a 3D map (h / 3)
    box = {"type": "box_obstacle", "min": [-0.2] * 3, "max": [0.2] * 3}
    grid = build_map(box, 3, H, 0, 3)
    distances = np.linspace(-1.0, 1.0, 41)
    points = np.stack([np.full(41, 0.0123), 0.2 + distances * H, np.full(41, -0.0311)], axis=1)
    values = sample_map(grid, points, 3)
    ball = 4.0 / 3.0 * np.pi * H**3
    cap = (1.0 - distances) ** 2 * (2.0 + distances) / 4.0
    for d, exact in ((0.0, 0.5), (0.25, 0.3164), (0.5, 0.1563), (0.75, 0.0430)):
        k = int(np.argmin(np.abs(distances - d)))
        figures.append(Figure(f"V_B / (4/3 pi h^3) beside a face at d = {d:g} h, minus "
                              f"{exact:g}", values[k, VOLUME] / ball - exact, 1e-3, "abs<"))
    fig, ax = subplots()
    ax.plot(distances, cap, "k--", label="spherical cap (exact)")
    ax.plot(distances, values[:, VOLUME] / ball, "o", ms=3, label="map V_B / (4/3 pi h^3)")
    ax.plot(distances, values[:, PSI], "s", ms=3, label="map Psi")
    ax.set_xlabel("distance from the face / h")
    ax.legend()
    plots.append(("Fields beside a face of a 3D map", fig))
    for dim, cells, psi_limit, grad_limit in ((2, 8, 2e-3, 0.01), (3, 3, 0.03, 0.1)):
        psi_error, grad_error = corner_errors(dim, cells)
        figures.append(Figure(f"{dim}D container corner, h / {cells}: max |Psi error|",
                              psi_error, psi_limit, "<",
                              note="against 2048 (2D) / 6000 (3D) ray directions"))
        figures.append(Figure(f"{dim}D container corner, h / {cells}: max |grad Psi error| / "
                              "max |grad Psi|", grad_error, grad_limit, "<"))
    # a tank at rest, 40 particles deep, on map walls and on particle walls
    fig, ax = subplots()
    for representation in ("volume_map", "particles"):
        sim = map_tank(representation)
        weight = WATER * 9.81 * sim.state.count * sim.particle_volume
        series = []
        while sim.time < (1.0 if quick else 2.0):
            sim.step()
            series.append((sim.time, -entry_forces(sim)[0][0][1] / weight))
        data = np.array(series)
        late = data[data[:, 0] > data[-1, 0] - 0.2, 1].mean()
        figures.append(Figure(f"tank 40 deep, {representation}: floor force / rho g V - 1",
                              late - 1.0, 0.01, "abs<", note="mean of the last 0.2 s"))
        x = sim.state.position
        inside = int(np.sum((x[:, 0] <= 0.0) | (x[:, 0] >= 0.2) | (x[:, 1] <= 0.0)))
        figures.append(Figure(f"tank 40 deep, {representation}: particles inside a wall",
                              inside, 1, "<"))
        ax.plot(data[:, 0], data[:, 1], label=representation)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("floor force / rho g V")
    ax.set_ylim(0.8, 1.2)
    ax.legend()
    plots.append(("Floor force of a tank at rest", fig))
    # Archimedes on a held disc given by a map (in a map tank)
    for across in ((20,) if quick else (20, 40)):
        side, up, turn = held_disc_forces(across, "volume_map")
        figures.append(Figure(f"map disc {across} across: upward force / rho g V - 1",
                              up - 1.0, 0.02, "abs<", note="mean over 0.5-0.7 s"))
        figures.append(Figure(f"map disc {across} across: sideways force / rho g V", side,
                              0.01, "abs<"))
        figures.append(Figure(f"map disc {across} across: torque / (rho g V r)", turn, 0.01,
                              "abs<"))
    # floating boxes given by maps
    runs = [(s, solver, "auto") for s in (0.25, 0.5, 0.75) for solver in ("dfsph", "wcsph")]
    runs += [(0.05, "dfsph", "strong")]
    if quick:
        runs = [(0.5, "dfsph", "auto"), (0.05, "dfsph", "strong")]
    fig, ax = subplots(figsize=(6.4, 4.2))
    for label, data in floating_runs(runs, figures, "volume_map", "map box ").items():
        ax.plot(data[:, 0], data[:, 1], label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("draft / box height")
    ax.legend(fontsize=7)
    plots.append(("Draft of map boxes against time", fig))
    # thin walls
    h = 4 * 0.005
    figures.append(Figure(f"plate {MIN_THICKNESS:g} h thick (the thinnest a map takes): "
                          "particles through it after 0.6 s", plate(MIN_THICKNESS * h), 1, "<"))
    figures.append(Figure("plate h / 4 thick (refused by the scene check): particles through it",
                          plate(0.25 * h), None, note="of 500; why thinner walls are refused"))
    return CaseResult(figures, setup="maps at h / 8 (2D) and h / 3 (3D); tank 0.2 m wide with "
                      "water 0.4 m deep, d = 1 cm / 2; held disc in water 0.5 m deep; boxes "
                      "0.16 x 0.08 m placed at their draft in 0.2 m of water, d = 1 cm; a column "
                      "0.25 m high against a plate", plots=plots)
