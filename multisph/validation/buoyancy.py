"""Buoyancy from the rest densities alone: a light blob rises, a heavy blob sinks (2D).

A circular blob (radius 6 spacings) of density 500, 990, 999 or 2000 in a closed box of fluid of
density 1000, kinematic viscosity 0.05 m^2/s in both (Reynolds number about 0.1 and below). Its
terminal speed is compared with a low-Reynolds estimate: buoyancy Delta rho g pi R^2 against
Faxen's drag on a cylinder between two walls (:func:`faxen_terminal_speed`). The estimate is
for a rigid cylinder, so the blob, whose inside also flows, may move somewhat faster: the check
requires the sign and a factor of 3. In the Stokes regime the speed is proportional to the
density difference, so the 1 % and 0.1 % blobs' speeds per estimate must match the 50 % blob's
within 10 % (no 2D analytic speed of a fluid cylinder between walls is at hand to compare each
with directly).
"""

from __future__ import annotations

import time

import numpy as np

from multisph import Scene, Simulation
from multisph.validation.case import CaseResult, Figure, case, subplots

RADIUS = 0.01
WIDTH = 0.4
HEIGHT = 0.6
BLOB_RADIUS = 0.06
BLOB_CENTRE = (0.2, 0.3)
GRAVITY = 9.81
NU = 0.05  # m^2/s: Stokes regime (Re ~ 0.1)
AMBIENT = 1000.0


def blob_simulation(blob_density: float, formulation: str = "density_contrast",
                    clamp_negative: bool = False) -> Simulation:
    """Ambient fluid in a closed box; particles within BLOB_RADIUS of the centre get the blob's
    rest density (mass rho0 V, the shared particle volume). The box has no free surface, so its
    solves take both signs (and the hydrostatic split) unless ``clamp_negative``."""
    scene = Scene.from_dict({
        "name": "blob",
        "simulation": {"dimension": 2, "particle_radius": RADIUS},
        "time": {"max_dt": 0.001},
        "pressure": {"solver": "dfsph", "max_density_error": 0.01,
                     "clamp_negative": clamp_negative},
        "viscosity": {"method": "morris1997", "boundary": "no_slip"},
        "multiphase": {"formulation": formulation},
        "materials": [{"name": "ambient", "density": AMBIENT, "viscosity": NU},
                      {"name": "blob", "density": blob_density, "viscosity": NU}],
        "fluid_blocks": [{"material": "ambient", "min": [0.0, 0.0], "max": [WIDTH, HEIGHT]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [WIDTH, HEIGHT], "layers": 3,
                        "volume": "lattice"}],
    })
    sim = Simulation(scene)
    s = sim.state
    inside = np.hypot(s.position[:, 0] - BLOB_CENTRE[0],
                      s.position[:, 1] - BLOB_CENTRE[1]) < BLOB_RADIUS
    s.material[inside] = 1
    s.rest_density[inside] = blob_density
    s.mass[inside] = blob_density * scene.particle_volume
    return sim


def faxen_terminal_speed(density_difference: float, ambient: float = AMBIENT) -> float:
    """Terminal speed of a cylinder of radius R falling between walls a distance W apart at low
    Reynolds number: buoyancy per length dRho g pi R^2 against Faxen's drag (1946)
    F = 4 pi mu U / (ln(W / 2R) - 0.9157 + 1.7244 (2R / W)^2). Positive: downwards for a heavy
    blob. A rigid cylinder: a fluid blob of equal viscosity meets somewhat less drag."""
    ratio = 2.0 * BLOB_RADIUS / WIDTH
    correction = np.log(1.0 / ratio) - 0.9157 + 1.7244 * ratio**2
    mu = ambient * NU
    return density_difference * GRAVITY * BLOB_RADIUS**2 * correction / (4.0 * mu)


def blob_velocity(sim: Simulation, t0: float, t1: float) -> float:
    """Mean vertical velocity of the blob's centre of mass between t0 and t1 (m/s)."""
    def centre():
        s = sim.state
        return float(s.position[s.material == 1, 1].mean())

    sim.run_until(t0)
    y0 = centre()
    sim.run_until(t1)
    return (centre() - y0) / (sim.time - t0)


@case("buoyancy", "Buoyant blobs (Stokes regime)",
      "Faxen 1946: drag of a cylinder between walls at low Reynolds number",
      expected_seconds=160.0, quick_seconds=10.0)
def run_case(quick: bool) -> CaseResult:
    figures = []
    window = (0.3, 0.8)
    speeds = {}
    for density in (500.0, 2000.0, 990.0, 999.0, AMBIENT):
        start = time.perf_counter()
        sim = blob_simulation(density)
        velocity = speeds[density] = blob_velocity(sim, *window)
        label = f"blob {density:g} in {AMBIENT:g}"
        if density == AMBIENT:
            figures.append(Figure(f"{label}: drift against the 500 blob's estimate",
                                  abs(velocity) / faxen_terminal_speed(500.0), 0.4, "<"))
        else:
            estimate = -faxen_terminal_speed(density - AMBIENT)
            figures.append(Figure(f"{label}: speed / Faxen estimate", velocity / estimate,
                                  1.0 / 3.0, ">", note=f"{velocity * 100:+.2f} cm/s against "
                                  f"{estimate * 100:+.2f}; upper limit 3"))
            figures.append(Figure(f"{label}: speed / Faxen estimate (upper)",
                                  velocity / estimate, 3.0, "<"))
        figures.append(Figure(f"{label}: run time", time.perf_counter() - start, unit="s"))
    # Stokes regime: the speed is proportional to the density difference, so the speed per
    # Faxen estimate of the 1 % and 0.1 % blobs matches the 50 % blob's
    reference = speeds[500.0] / -faxen_terminal_speed(500.0 - AMBIENT)
    for density in (990.0, 999.0):
        ratio = speeds[density] / -faxen_terminal_speed(density - AMBIENT)
        figures.append(Figure(f"blob {density:g}: speed per density difference / the 500 "
                              "blob's - 1", ratio / reference - 1.0, 0.1, "abs<",
                              note="Stokes regime: U proportional to the density difference"))
    fig, ax = subplots(figsize=(6.4, 4.2))
    d = np.logspace(0.0, 3.0, 20)
    ax.loglog(d, [faxen_terminal_speed(x) * 100 for x in d], "k--", label="Faxen estimate")
    ax.fill_between(d, [faxen_terminal_speed(x) * 100 / 3 for x in d],
                    [faxen_terminal_speed(x) * 300 for x in d], color="0.9", label="factor 3")
    moved = [(abs(k - AMBIENT), v) for k, v in speeds.items() if k != AMBIENT]
    ax.loglog([a for a, _ in moved], [abs(v) * 100 for _, v in moved], "o",
              label="multisph (|speed|; light blobs rise, the heavy one sinks)")
    ax.set_xlabel("|blob density - ambient| (kg/m^3)")
    ax.set_ylabel("|speed| (cm/s)")
    ax.legend(fontsize=8)
    return CaseResult(figures, setup="closed box 0.4 x 0.6 m, blob radius 0.06 m, r = 0.01 m, "
                      "DFSPH (clamp_negative = false, hydrostatic split), Morris viscosity "
                      "0.05 m^2/s, no-slip walls; blobs of 1 % to 100 % contrast; mean speed "
                      "0.3-0.8 s",
                      plots=[("Rise speed against the density difference", fig)])
