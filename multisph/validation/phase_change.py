"""Phase change with latent heat and temperature-dependent materials (multisph.phase_change).

Held still (``[simulation] flow = false``) on 1D-like strips, as in
:mod:`multisph.validation.diffusion` (``cells`` spacings along x, 4 rows across, periodic):

- ``stefan``: the one-phase Neumann (Stefan) problem. A solid at its melting temperature T_m
  next to a wall held at T_w > T_m melts; the front is at s(t) = 2 lambda sqrt(alpha t), with
  lambda the root of lambda exp(lambda^2) erf(lambda) = St / sqrt(pi), St = c (T_w - T_m) / L,
  alpha = k / (rho c) of the liquid (Neumann 1860s; Carslaw & Jaeger 1959, section 11.2;
  Alexiades & Solomon 1993, section 2.2). The front of the particles is the melted fraction
  sum_i f_i V_i / (cross-section), f_i = (h_i - h_s) / L clipped to [0, 1], from the wall's
  held particle row, where the held temperature acts (diffusion.slab_scene).
- ``latent_plateau``: a block at T_m heated with a constant power P stays at T_m for M L / P,
  then warms at P / (M c).

In flow (2D, DFSPH):

- ``lava_lamp``: a wax blob, neutral at 300 K, on a plate held at 380 K under a lid at 260 K,
  the whole lamp Newton-cooled to 260 K; its rest density follows rho0 (1 - beta (T - T_ref)).
  Figures: the rise of its centroid, its fall after the highest point (cooled below 300 K, it
  sinks), and the centroid without expansion.
- ``melting_block``: a block whose viscosity falls from 100 to 1e-3 m^2/s through 310-330 K
  keeps its height on a plate at 300 K and collapses and spreads on one at 400 K.
- ``boiling``: water over a heater turns into steam (1:10) that rises; the enthalpy rises by
  the heater's P t exactly, no particle is lost.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from multisph.validation.case import CaseResult, Figure, case, subplots

RHO = 1000.0  # kg/m^3
C = 1000.0  # J/(kg K)
K = 1.0  # W/(m K): alpha = 1e-6 m^2/s
T_MELT = 300.0  # K
LATENT = 1.0e5  # J/kg
ACROSS = 4  # rows across the strip (periodic)


def stefan_lambda(stefan: float) -> float:
    """The root of lambda exp(lambda^2) erf(lambda) = St / sqrt(pi) (module docstring)."""
    return brentq(lambda x: x * math.exp(x * x) * math.erf(x) - stefan / math.sqrt(math.pi),
                  1e-9, 10.0, xtol=1e-14)


def strip(spacing: float, length: float, materials: list[dict], blocks: list[dict],
          boundaries=(), dt: float = 1.0, heat: dict | None = None, pad: float = 0.0,
          periodic_x: bool = False):
    """A still strip [0, length] x [0, 4 spacings], periodic across (and along x if
    ``periodic_x``), fixed step ``dt``, with
    [heat] and [phase_change] method = "enthalpy"."""
    from multisph import Scene

    width = ACROSS * spacing
    return Scene.from_dict({
        "name": "phase_change_strip",
        "simulation": {"dimension": 2, "particle_radius": spacing / 2.0, "gravity": [0.0, 0.0],
                       "periodic": [periodic_x, True], "flow": False,
                       "domain_min": [-pad, 0.0], "domain_max": [length + pad, width]},
        "time": {"mode": "fixed", "dt": dt},
        "heat": {"method": "cleary1999", **(heat or {})},
        "phase_change": {"method": "enthalpy"},
        "materials": materials,
        "fluid_blocks": [{**b, "min": [b["min"], 0.0], "max": [b["max"], width]}
                         for b in blocks],
        "boundaries": list(boundaries),
    })


def solid_and_liquid(latent: float = LATENT, hysteresis: float = 0.5) -> list[dict]:
    return [{"name": "solid", "density": RHO, "conductivity": K, "specific_heat": C,
             "temperature": T_MELT, "changes_to": "liquid", "transition_temperature": T_MELT,
             "latent_heat": latent, "hysteresis": hysteresis},
            {"name": "liquid", "density": RHO, "conductivity": K, "specific_heat": C,
             "temperature": T_MELT}]


def melted_fraction(sim, latent: float) -> np.ndarray:
    """f_i = (h_i - h_s) / L in [0, 1] of the solid -> liquid change (1 for liquid rows)."""
    tab = sim.phase_change.tables
    start = tab.base_enthalpy[1] - tab.up_latent[0]
    if latent == 0.0:
        return (sim.state.material == 1).astype(np.float64)
    return np.clip((sim.state.enthalpy - start) / latent, 0.0, 1.0)


def stefan_run(stefan: float, cells: int = 30, front_cells: float = 20.0, steps: int = 40,
               latent_in_model: bool = True):
    """The melting strip of the module docstring until the exact front reaches
    ``front_cells`` spacings; returns (t, s measured, s exact) per step and the simulation.
    ``latent_in_model = False`` runs the same scene with latent heat 0 (the wrong variant: the
    Stefan number of the exact solution keeps L)."""
    from multisph import Simulation

    d = 0.01
    alpha = K / (RHO * C)
    t_wall = T_MELT + stefan * LATENT / C
    lam = stefan_lambda(stefan)
    t_end = (front_cells * d / (2.0 * lam)) ** 2 / alpha
    steps = max(steps, math.ceil(t_end / 900.0))  # [time] dt is at most 1000 s
    wall = 3 * d
    latent = LATENT if latent_in_model else 0.0
    scene = strip(d, cells * d, solid_and_liquid(latent),
                  [{"material": "solid", "min": 0.0, "max": cells * d}],
                  boundaries=[{"type": "box_obstacle", "min": [-wall, 0.0],
                               "max": [0.0, ACROSS * d], "layers": 3, "volume": "lattice",
                               "thermal": "temperature", "temperature": t_wall}],
                  dt=t_end / steps, pad=wall + 2 * d)
    sim = Simulation(scene)
    times, fronts = [], []
    for _ in range(steps):
        sim.step()
        times.append(sim.time)
        # from the held row at x = -d/2, where the wall temperature acts
        fronts.append(0.5 * d + melted_fraction(sim, latent).sum() / ACROSS * d)
    times = np.array(times)
    return times, np.array(fronts), 2.0 * lam * np.sqrt(alpha * times), sim


PLATEAU_POWER = 50.0  # W (per metre of depth): the source's power in all


def plateau_run(cells: int = 8, latent: float = LATENT, steps_per_plateau: int = 200):
    """A periodic block at T_m heated by a source of constant power P: returns (expected
    plateau M L / P, measured time at T_m, warming rate after it / (P / (M c)), simulation).
    M = sum of the thermal masses."""
    from multisph import Simulation

    d = 0.01
    length = cells * d
    mass = RHO * length * ACROSS * d  # kg per metre of depth (lattice volume = d^2 here)
    expected = mass * LATENT / PLATEAU_POWER
    dt = expected / steps_per_plateau
    source = {"min": [-d, -d], "max": [length + d, (ACROSS + 1) * d], "power": PLATEAU_POWER}
    scene = strip(d, length, solid_and_liquid(latent),
                  [{"material": "solid", "min": 0.0, "max": length}], dt=dt,
                  heat={"sources": [source]}, periodic_x=True)
    sim = Simulation(scene)
    mass = float(sim.state.thermal_mass.sum())
    expected = mass * LATENT / PLATEAU_POWER
    left = None
    while sim.time < 1.5 * expected:
        sim.step()
        if left is None and np.any(sim.state.temperature > T_MELT):
            # linear in the step: the first particle warms from T_m
            over = float(np.max(sim.state.temperature) - T_MELT) * mass * C / PLATEAU_POWER
            left = sim.time - min(over, sim.dt)
    t_before = float(np.mean(sim.state.temperature))
    sim.step()
    rate = (float(np.mean(sim.state.temperature)) - t_before) / sim.dt
    return expected, left, rate / (PLATEAU_POWER / (mass * C)), sim


# --------------------------------------------------------------------- lava lamp
LAMP_WIDTH, LAMP_HEIGHT = 0.1, 0.2  # m
LAMP_HOT, LAMP_COLD = 380.0, 260.0  # K, the plate and the lid
LAMP_EXPANSION = 7.0e-4  # 1/K, the wax's beta (liquid paraffin, about 7e-4 1/K)
LAMP_AMBIENT, LAMP_COOLING = 260.0, 0.25  # K and 1/s: Newton cooling of the whole lamp
LAMP_COLUMNS, LAMP_END = 16, 8.0  # the validation case's lattice and duration (s)
LAMP_JITTER, LAMP_SEEDS = 0.05, (1, 2, 3, 4)  # the disordered starts the cycle is judged over


def lava_lamp_data(columns: int = 30, end_time: float = 6.0, expansion: float = LAMP_EXPANSION,
                   max_dt: float = 0.001, lift: float = 0.0,
                   conductivity: float = 1000.0, water_conductivity: float = 10.0,
                   layer: float | None = None, ambient: float = LAMP_AMBIENT,
                   cooling: float = LAMP_COOLING, jitter: float = 0.0, seed: int = 0) -> dict:
    """A closed 2D lamp, W x H = 0.1 x 0.2 m, full of water with a wax blob (a disc of 0.4 W)
    resting on a hot plate held at 380 K under a lid held at 260 K. The wax's rest density is
    1000 (1 - beta (T - 300)) kg/m^3 (beta = 7e-4 1/K), the water's 1000 kg/m^3: heated on the
    plate the wax rises, cooled it sinks. The wax conducts well (alpha = 1e-3 m^2/s) and the
    water poorly (1e-5 m^2/s), so that the blob heats and cools as a whole; the whole lamp
    loses heat to the room by Newton cooling, dT/dt = -lambda (T - T_amb) (``ambient`` T_amb =
    260 K, ``cooling`` lambda = 0.25 1/s), so that the blob cools below its neutral 300 K once
    it has left the plate; nu = 1e-5 m^2/s. ``jitter`` and ``seed``: a disordered start, each
    lattice site displaced by up to ``jitter`` spacings (the cycle is chaotic: its figures are
    taken over seeds)."""
    d = LAMP_WIDTH / columns
    plate = 2 * d
    width, height = LAMP_WIDTH, LAMP_HEIGHT
    wax = ({"shape": "sphere", "min": [0.3 * width, plate + lift],
            "max": [0.7 * width, plate + lift + 0.4 * width]} if layer is None else
           {"min": [0.0, plate], "max": [width, plate + layer]})
    heat = {"specific_heat": 1000.0, "temperature": 300.0, "viscosity": 1.0e-5}
    return {
        "name": "lava_lamp_2d",
        "simulation": {"dimension": 2, "particle_radius": 0.5 * d, "end_time": end_time},
        "time": {"max_dt": max_dt},
        # a closed lamp: pressures of both signs, and the hydrostatic split that lets a small
        # density difference move the wax (multisph.pressure.hydrostatic)
        "pressure": {"solver": "dfsph", "max_density_error": 0.01, "clamp_negative": False},
        "viscosity": {"method": "morris1997", "boundary": "no_slip"},
        "heat": {"method": "cleary1999", "ambient_temperature": ambient,
                 "ambient_coefficient": cooling},
        "phase_change": {"method": "enthalpy"},
        "materials": [
            {"name": "water", "density": 1000.0, "conductivity": water_conductivity,
             "color": [0.2, 0.4, 0.85], **heat},
            {"name": "wax", "density": 1000.0, "conductivity": conductivity,
             "thermal_expansion": expansion,
             "reference_temperature": 300.0, "color": [0.95, 0.35, 0.1], **heat},
        ],
        "fluid_blocks": [
            {"material": "water", "min": [0.0, plate], "max": [width, height - plate],
             **({"jitter": jitter, "seed": seed} if jitter > 0.0 else {})},
            {"material": "wax", "paint": True, **wax},
        ],
        "boundaries": [
            {"type": "box", "min": [0.0, 0.0], "max": [width, height], "layers": 3},
            {"type": "box_obstacle", "min": [0.0, 0.0], "max": [width, plate], "layers": 2,
             "thermal": "temperature", "temperature": LAMP_HOT},
            {"type": "box_obstacle", "min": [0.0, height - plate], "max": [width, height],
             "layers": 2, "thermal": "temperature", "temperature": LAMP_COLD},
        ],
        "output": {"picture_field": "material"},
    }


def wax_centroid(sim) -> float:
    """The mean height of the wax particles (m)."""
    wax = sim.state.material == 1
    return float(sim.state.position[wax, 1].mean())


# ----------------------------------------------------------------------- boiling
POT_WIDTH, POT_DEPTH, POT_HEIGHT = 0.1, 0.06, 0.12  # m
BOIL_POWER = 1.0e5  # W per metre of depth, the heater's power


def boiling_data(columns: int = 20, end_time: float = 1.0, latent_heat: float = 2.26e5,
                 power: float = BOIL_POWER) -> dict:
    """A closed 2D pot, W = 0.1 m, water 0.06 m deep at 372.65 K (0.5 K below boiling), a
    heater of constant power P (a source box, 2 x 4 spacings at the floor's centre). Water
    (1000 kg/m^3, c = 4180 J/(kg K)) changes to steam (100 kg/m^3, 1:10, c = 2000) at 373.15 K
    with a tenth of water's latent heat (2.26e5 J/kg), so that the pot boils in a second.
    The pot is insulated: the enthalpy sum_i M_i h_i rises by P t exactly."""
    d = POT_WIDTH / columns
    width = POT_WIDTH
    heater = {"min": [0.5 * width - 2 * d, 0.0], "max": [0.5 * width + 2 * d, 2 * d],
              "power": power}
    return {
        "name": "boiling_pot_2d",
        "simulation": {"dimension": 2, "particle_radius": 0.5 * d, "end_time": end_time},
        "time": {"max_dt": 0.001},
        "pressure": {"solver": "dfsph", "max_density_error": 0.01},
        "viscosity": {"method": "morris1997", "boundary": "no_slip"},
        "heat": {"method": "cleary1999", "sources": [heater]},
        "phase_change": {"method": "enthalpy"},
        "materials": [
            {"name": "water", "density": 1000.0, "viscosity": 1.0e-5, "conductivity": 0.6,
             "specific_heat": 4180.0, "temperature": 372.65, "changes_to": "steam",
             "transition_temperature": 373.15, "latent_heat": latent_heat,
             "color": [0.2, 0.4, 0.85]},
            {"name": "steam", "density": 100.0, "viscosity": 1.0e-5, "conductivity": 0.6,
             "specific_heat": 2000.0, "temperature": 373.15, "color": [0.9, 0.9, 0.9]},
        ],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [width, POT_DEPTH]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [width, POT_HEIGHT],
                        "layers": 3}],
        "output": {"picture_field": "material"},
    }


# ------------------------------------------------------------------ melting block
BLOCK_SIZE = 0.04  # m
MELT_TABLE = [[310.0, 100.0], [330.0, 1.0e-3]]  # [T, nu]: solid-like below 310 K, liquid above


def melting_block_data(cells: int = 16, end_time: float = 1.0, plate: float = 400.0,
                       table=None) -> dict:
    """A 2D block (0.04 m square, ``cells`` spacings across) of wax whose viscosity falls
    from 100 to 1e-3 m^2/s between 310 and 330 K (``viscosity_table``, Keiser et al. 2005),
    at 300 K on a plate held at ``plate`` (the floor of a 0.2 m wide tank, all of whose walls
    are held there). The implicit viscosity of weiler2018 carries nu = 100 m^2/s at the CFL
    step. At plate = 300 K it keeps its shape; at 400 K it melts from below and spreads."""
    d = BLOCK_SIZE / cells
    width = 5 * BLOCK_SIZE
    x0 = 0.5 * (width - BLOCK_SIZE)
    return {
        "name": "melting_block_2d",
        "simulation": {"dimension": 2, "particle_radius": 0.5 * d, "end_time": end_time},
        "time": {"max_dt": 0.001},
        "pressure": {"solver": "dfsph", "max_density_error": 0.01},
        "viscosity": {"method": "weiler2018", "boundary": "no_slip"},
        "heat": {"method": "cleary1999"},
        "phase_change": {"method": "enthalpy"},
        "materials": [{"name": "wax", "density": 1000.0, "viscosity": 1.0e-3,
                       "viscosity_table": table or MELT_TABLE, "conductivity": 2000.0,
                       "specific_heat": 1000.0, "temperature": 300.0,
                       "color": [0.95, 0.75, 0.2]}],
        "fluid_blocks": [{"material": "wax", "min": [x0, 0.0],
                          "max": [x0 + BLOCK_SIZE, BLOCK_SIZE]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [width, 2.5 * BLOCK_SIZE],
                        "layers": 3, "thermal": "temperature", "temperature": plate}],
        "output": {"picture_field": "speed"},
    }


def block_shape(sim) -> tuple[float, float]:
    """(height, width) of the block: the top and side rows' extent plus one spacing."""
    x = sim.state.position
    d = sim.particle_diameter
    return (float(x[:, 1].max() - x[:, 1].min()) + d, float(x[:, 0].max() - x[:, 0].min()) + d)


# ------------------------------------------------------------------------ cases

@case("stefan", "Melting by the enthalpy method: the Neumann (Stefan) problem",
      "Carslaw & Jaeger 1959, section 11.2; Voller & Prakash 1987 (enthalpy method)",
      expected_seconds=10.0, quick_seconds=5.0)
def run_stefan(quick: bool) -> CaseResult:
    cells, front = (30, 20.0) if quick else (60, 40.0)
    figures = []
    fig, ax = subplots(figsize=(6.0, 4.0))
    for stefan in (0.5, 2.0):
        t, s, exact, sim = stefan_run(stefan, cells=cells, front_cells=front)
        late = t >= 0.25 * t[-1]
        error = float(np.max(np.abs(s[late] / exact[late] - 1.0)))
        slope = np.polyfit(np.sqrt(t), s, 1)[0]
        lam = stefan_lambda(stefan)
        figures.append(Figure(f"St = {stefan:g}: max |s / s_exact - 1|", error, 0.05,
                              note=f"last 3/4 of the run, front to {front:g} spacings"))
        figures.append(Figure(f"St = {stefan:g}: lambda from ds/dsqrt(t)",
                              slope / (2.0 * math.sqrt(K / (RHO * C))), None,
                              note=f"exact {lam:.4f}"))
        _, s0, _, _ = stefan_run(stefan, cells=cells, front_cells=front,
                                 latent_in_model=False)
        figures.append(Figure(f"St = {stefan:g}, latent heat ignored: s / s_exact - 1",
                              float(s0[-1] / exact[-1] - 1.0), None,
                              note="the wrong variant: L = 0 in the model"))
        ax.plot(t / 3600.0, exact * 100, "k-", lw=1.0)
        ax.plot(t / 3600.0, s * 100, "o", ms=3, label=f"St = {stefan:g}")
    ax.set_xlabel("t [h]")
    ax.set_ylabel("front s [cm] (lines: 2 lambda sqrt(alpha t))")
    ax.legend()
    fig.tight_layout()
    setup = (f"still strip of {cells} x {ACROSS} particles (periodic across), wall held at "
             f"T_m + St L / c, alpha = {K / (RHO * C):g} m^2/s, L = {LATENT:g} J/kg")
    return CaseResult(figures, setup, [("front position", fig)])


@case("latent_plateau", "Latent heat plateau under a constant heating power",
      "Alexiades & Solomon 1993, section 4.1 (enthalpy method)",
      expected_seconds=2.0, quick_seconds=5.0)
def run_plateau(quick: bool) -> CaseResult:
    expected, left, rate, sim = plateau_run(cells=8 if quick else 16)
    _, left0, _, _ = plateau_run(cells=8, latent=0.0)
    energy = sim.phase_change.total_energy(sim)
    figures = [
        Figure("time at T_m / (M L / P) - 1", left / expected - 1.0, 0.02, "abs<"),
        Figure("warming rate after it / (P / (M c)) - 1", rate - 1.0, 0.02, "abs<"),
        Figure("sum M h / heat brought - 1", energy / sim.phase_change.energy_in - 1.0, 1e-9,
               "abs<"),
        Figure("latent heat ignored: time at T_m / (M L / P)", left0 / expected, None,
               note="the wrong variant: L = 0"),
    ]
    return CaseResult(figures, f"periodic block, source of {PLATEAU_POWER:g} W/m, "
                      f"M L / P = {expected:.4g} s")


def _lamp_series(columns: int, end: float, expansion: float, jitter: float = 0.0,
                 seed: int = 0):
    from multisph import Scene, Simulation

    sim = Simulation(Scene.from_dict(lava_lamp_data(columns, end, expansion=expansion,
                                                    max_dt=0.002 if columns <= 12 else 0.001,
                                                    jitter=jitter, seed=seed)))
    times, heights = [0.0], [wax_centroid(sim)]
    while sim.time < end - 1e-12:
        sim.step()
        if sim.step_count % 20 == 0:
            times.append(sim.time)
            heights.append(wax_centroid(sim))
    return np.array(times), np.array(heights), sim


def lamp_cycle(heights: np.ndarray) -> tuple[int, float, float]:
    """(index of the highest point, rise to it, fall after it) of a centroid series (m)."""
    peak = int(np.argmax(heights))
    return peak, float(heights[peak] - heights[0]), float(heights[peak] - heights[peak:].min())


@case("lava_lamp", "Lava lamp: wax heated on a plate rises, cools in the lamp and sinks",
      "linear thermal expansion rho0(T) = rho0 (1 - beta (T - T_ref)) (Boussinesq-like); "
      "Newton cooling dT/dt = -lambda (T - T_amb)",
      expected_seconds=70.0, quick_seconds=30.0)
def run_lava_lamp(quick: bool) -> CaseResult:
    columns, end = (12, 6.0) if quick else (LAMP_COLUMNS, LAMP_END)
    t, y, sim = _lamp_series(columns, end, LAMP_EXPANSION)
    t0, y0, _ = _lamp_series(columns, min(end, 4.0), 0.0)
    peak, rise, fall = lamp_cycle(y)
    low = peak + int(np.argmin(y[peak:]))
    figures = [
        Figure("rise of the wax centroid (m)", rise, 0.02, ">",
               note=f"highest at t = {t[peak]:.2f} s"),
        Figure("fall after the highest point (m)", fall, 0.005, ">",
               note=f"lowest after it at t = {t[low]:.2f} s: cooled below 300 K, it sinks"),
        Figure("fall / rise", fall / rise if rise > 0 else 0.0, None),
        Figure("no thermal expansion: largest |centroid change| (m)",
               float(np.max(np.abs(y0 - y0[0]))), 0.005, "<",
               note="the wrong variant: beta = 0"),
    ]
    # the cycle is chaotic: judged over disordered starts as well
    seeded = {seed: _lamp_series(columns, end, LAMP_EXPANSION, LAMP_JITTER, seed)
              for seed in LAMP_SEEDS}
    cycles = {seed: lamp_cycle(y_s) for seed, (_, y_s, _) in seeded.items()}
    rises = [c[1] for c in cycles.values()]
    falls = [c[2] for c in cycles.values()]
    spread = ", ".join(f"{r * 100:.2f}/{f * 100:.2f}" for r, f in zip(rises, falls, strict=True))
    figures += [
        Figure(f"median rise over {len(LAMP_SEEDS)} starts jittered by {LAMP_JITTER:g} d (m)",
               float(np.median(rises)), 0.01, ">", note=f"rise/fall per seed (cm): {spread}"),
        Figure(f"median fall over {len(LAMP_SEEDS)} jittered starts (m)",
               float(np.median(falls)), 0.01, ">"),
        Figure("smallest rise over the jittered starts (m)", float(min(rises)), 0.01, ">"),
    ]
    fig, ax = subplots(figsize=(6.0, 4.0))
    ax.plot(t, y * 100, label=f"beta = {LAMP_EXPANSION:g} 1/K")
    for seed, (t_s, y_s, _) in seeded.items():
        ax.plot(t_s, y_s * 100, lw=0.6, alpha=0.7, label=f"jittered start, seed {seed}")
    ax.plot(t0, y0 * 100, "--", label="beta = 0")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("wax centroid height [cm]")
    ax.legend()
    fig.tight_layout()
    setup = (f"{columns} x {2 * columns} lattice, {sim.state.count} particles, DFSPH, plate "
             f"{LAMP_HOT:g} K, lid {LAMP_COLD:g} K, Newton cooling {LAMP_COOLING:g} 1/s to "
             f"{LAMP_AMBIENT:g} K, to t = {end:g} s")
    return CaseResult(figures, setup, [("wax centroid height", fig)])


@case("melting_block", "A block melts on a hot plate (viscosity of the temperature)",
      "Keiser et al. 2005 (temperature-dependent viscosity); Weiler et al. 2018 (implicit)",
      expected_seconds=30.0, quick_seconds=5.0)
def run_melting_block(quick: bool) -> CaseResult:
    from multisph import Scene, Simulation

    cells, end = (12, 0.3) if quick else (16, 1.0)
    out = {}
    for plate in (300.0, 400.0):
        sim = Simulation(Scene.from_dict(melting_block_data(cells, end, plate)))
        h0, w0 = block_shape(sim)
        sim.run_until(end)
        h, w = block_shape(sim)
        out[plate] = (h / h0, w / w0)
    cold = Simulation(Scene.from_dict(melting_block_data(cells, end, 300.0,
                                                         table=[[300.0, 1e-3],
                                                                [400.0, 1e-3]])))
    h0, _ = block_shape(cold)
    cold.run_until(min(end, 0.3))
    figures = [
        Figure("plate 300 K: |height / initial - 1|", abs(out[300.0][0] - 1.0), 0.02, "<"),
        Figure("plate 400 K: height / initial", out[400.0][0], 0.6, "<"),
        Figure("plate 400 K: width / initial", out[400.0][1], 2.0, ">"),
        Figure("viscosity law off (nu = 1e-3), plate 300 K: height / initial",
               block_shape(cold)[0] / h0, None, note="the wrong variant collapses"),
    ]
    return CaseResult(figures, f"{cells} x {cells} block, weiler2018 viscosity, to t = {end:g} s")


@case("boiling", "A pot boils: steam appears at the heater and rises",
      "enthalpy method with a liquid-gas change (1:10 density)",
      expected_seconds=10.0, quick_seconds=5.0)
def run_boiling(quick: bool) -> CaseResult:
    from multisph import Scene, Simulation

    columns, end = (14, 1.5) if quick else (20, 1.5)
    data = boiling_data(columns, end)
    sim = Simulation(Scene.from_dict(data))
    count, energy = sim.state.count, sim.phase_change.total_energy(sim)
    heights = []
    while sim.time < end - 1e-12:
        sim.step()
        gas = sim.state.material == 1
        if gas.any():
            heights.append(float(sim.state.position[gas, 1].mean()))
    gas = sim.state.material == 1
    x = sim.state.position
    box = data["boundaries"][0]
    inside = bool(np.all((x > np.array(box["min"])) & (x < np.array(box["max"]))))
    got = sim.phase_change.total_energy(sim) - energy
    figures = [
        Figure("steam particles at the end", float(gas.sum()), 0.0, ">"),
        Figure("steam centroid rise (spacings)",
               (heights[-1] - min(heights)) / sim.particle_diameter if heights else 0.0, 2.0,
               ">"),
        Figure("energy: sum M h gained / (P t) - 1", got / (BOIL_POWER * sim.time) - 1.0,
               1e-9, "abs<"),
        Figure("particles lost or outside the pot",
               float(count - sim.state.count + sim.removed_count + (not inside)), 0.5, "<"),
        Figure("most phase switches of one particle", float(sim.state.phase_switches.max()),
               None),
    ]
    return CaseResult(figures, f"{columns} columns, {count} particles, heater {BOIL_POWER:g} W/m"
                      f", to t = {end:g} s")
