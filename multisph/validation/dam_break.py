"""2D dam break against Martin & Moyce 1952 (Phil. Trans. R. Soc. A 244): the surge front.

A water column of width a and height 2a collapses along the floor of a box. The data give the
surge front Z = x_front / a against T = t sqrt(2 g / a) (``data/dam_break_martin_moyce_1952.csv``,
copied from the project's reference folder). The experiment's release is late (the gate takes
time to lift), so the simulated front leads the data by a constant start delay; the check
compares the front's speed, the least-squares slope dZ/dT over the data points with
1.2 <= T <= 3.0, within 10 % of the data's slope over the same points, and the front itself
against SPlisHSPlasH 2.19.0's on the same scene (within 5 % for 1 <= T <= 3; run now when
``benchmarks/.venv-splash`` is there, else its recorded run). The start delay dT (the data
reach the simulated front dT later) is reported, not judged.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from multisph import Scene, Simulation
from multisph.validation.case import CaseResult, Figure, case

DATA = Path(__file__).resolve().parent / "data" / "dam_break_martin_moyce_1952.csv"
# SPlisHSPlasH 2.19.0's front on the same scene at r = 0.005 (the file says how it was made)
PEER_DATA = Path(__file__).resolve().parent / "data" / "dam_break_splishsplash_r0.005.csv"
A = 0.25  # column width, m
G = 9.81
SLOPE_WINDOW = (1.2, 3.0)  # T range of the slope check
SLOPE_LIMIT = 0.10


def data() -> np.ndarray:
    """The (T, Z) points of Martin & Moyce's square-based column."""
    return np.loadtxt(DATA, delimiter=",", skiprows=1)


def window_points(lo: float = SLOPE_WINDOW[0], hi: float = SLOPE_WINDOW[1]) -> np.ndarray:
    points = data()
    return points[(points[:, 0] >= lo) & (points[:, 0] <= hi)]


def dam_scene(radius: float = 0.005, solver: str = "dfsph", max_dt: float = 0.005) -> Scene:
    """Column x in [0, a], y in [0, 2a] against the back wall of a box 5.6 a x 3 a; DFSPH
    (default tolerances), XSPH 0.01, free-slip walls of two lattice layers."""
    return Scene.from_dict({
        "name": "dam_break_martin_moyce",
        "simulation": {"dimension": 2, "particle_radius": radius},
        "time": {"max_dt": max_dt},
        "pressure": {"solver": solver},
        "viscosity": {"method": "xsph", "xsph_factor": 0.01},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [A, 2 * A]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [5.6 * A, 3 * A],
                        "layers": 2}],
    })


def surge_front(sim) -> float:
    """Front position: the largest x of particles in contact with the floor layer (y below 4
    particle diameters), plus one radius."""
    x, y = sim.state.position[:, 0], sim.state.position[:, 1]
    near_floor = y < 4.0 * sim.particle_diameter
    return float(x[near_floor].max() + sim.particle_radius)


def fronts(sim, times_T: np.ndarray) -> np.ndarray:
    """Z = front / a at each T, interpolated linearly in time between the steps around it (the
    steps do not land on the data's times; taking the step after T would bias Z by up to one
    step's advance)."""
    history_t, history_z = [sim.time], [surge_front(sim) / A]

    def record(s) -> None:
        history_t.append(s.time)
        history_z.append(surge_front(s) / A)

    times = np.asarray(times_T) / np.sqrt(2.0 * G / A)
    sim.run_until(float(times.max()), callback=record)
    return np.interp(times, history_t, history_z)


def slope(T: np.ndarray, Z: np.ndarray) -> float:
    """Least-squares slope dZ/dT."""
    return float(np.polyfit(T, Z, 1)[0])


def start_delays(T: np.ndarray, Z_sim: np.ndarray) -> np.ndarray:
    """dT such that the data reach the simulated front Z_sim(T) at T + dT (the data's Z
    interpolated linearly)."""
    points = data()
    return np.interp(Z_sim, points[:, 1], points[:, 0]) - T


def front_figures(radius: float, max_dt: float, solver: str = "dfsph") -> dict:
    """Run the column to the end of the slope window and measure the figures of the check."""
    points = window_points()
    sim = Simulation(dam_scene(radius, solver, max_dt))
    count = sim.state.count
    Z = fronts(sim, points[:, 0])
    return {"T": points[:, 0], "Z": Z, "Z_data": points[:, 1],
            "slope_error": slope(points[:, 0], Z) / slope(points[:, 0], points[:, 1]) - 1.0,
            "delays": start_delays(points[:, 0], Z), "lead": Z / points[:, 1] - 1.0,
            "removed": sim.removed_count, "count": count, "steps": sim.step_count,
            "x_range": (float(sim.state.position[:, 0].min()),
                        float(sim.state.position[:, 0].max())),
            "y_min": float(sim.state.position[:, 1].min())}


PEER_LIMIT = 0.05
PEER_WINDOW = (1.0, 3.0)


def stored_peer_fronts() -> dict:
    """SPlisHSPlasH's front at r = 0.005 as recorded in ``PEER_DATA``."""
    points = np.loadtxt(PEER_DATA, delimiter=",", comments="#", skiprows=7)
    return {"T": points[:, 0], "Z": points[:, 1]}


def peer_fronts(radius: float = 0.005) -> dict | None:
    """SPlisHSPlasH's front on the same scene (Akinci boundary particles, the same lattice and
    settings), from ``benchmarks/martin_moyce_peer.py`` of a source checkout, interpolated at
    the data's T in [1, 3]. None when the checkout's benchmarks or SPlisHSPlasH's environment
    (``benchmarks/.venv-splash``, made by the benchmark) are not there."""
    import json
    import subprocess
    import sys
    import tempfile

    script = Path(__file__).resolve().parents[2] / "benchmarks" / "martin_moyce_peer.py"
    venv = script.parent / ".venv-splash" / "bin" / "python"
    if not (script.exists() and venv.exists()):
        return None
    with tempfile.TemporaryDirectory(prefix="multisph-peer-") as tmp:
        out = Path(tmp) / "peer.json"
        proc = subprocess.run([sys.executable, str(script), "--radius", repr(radius),
                               "--methods", "akinci", "--skip-multisph", "--json", str(out)],
                              capture_output=True, text=True, timeout=3600, check=False)
        if proc.returncode != 0 or not out.exists():
            raise RuntimeError("benchmarks/martin_moyce_peer.py failed: "
                               + " ".join((proc.stdout + proc.stderr).split())[-300:])
        raw = json.loads(out.read_text(encoding="utf-8"))
    return {"T": np.array(raw["T"]), "Z": np.array(raw["splash akinci"]["interp"]) / A}


def _plot(runs: dict):
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(6.4, 4.2), dpi=100)
    ax = fig.add_subplot()
    points = data()
    ax.plot(points[:, 0], points[:, 1], "ko", label="Martin & Moyce 1952")
    for label, run in runs.items():
        ax.plot(run["T"], run["Z"], "s-", label=label)
    ax.axvspan(*SLOPE_WINDOW, color="0.9", zorder=0, label="slope window")
    ax.set_xlim(0.0, 3.5)
    ax.set_ylim(0.0, 4.5)
    ax.set_xlabel("T = t sqrt(2 g / a)")
    ax.set_ylabel("Z = front / a")
    ax.legend()
    return fig


@case("dam_break", "Dam break against Martin & Moyce 1952",
      "Martin & Moyce 1952, Phil. Trans. R. Soc. A 244 (surge front of a 1 x 2 column)",
      expected_seconds=60.0, quick_seconds=5.0)
def run_case(quick: bool) -> CaseResult:
    # (label, radius, max dt, solver): 25 and 50 particles across; the finer at 1 ms
    setups = [("DFSPH, 25 across", 0.005, 0.005, "dfsph"),
              ("IISPH, 25 across", 0.005, 0.005, "iisph")]
    if not quick:
        setups += [("DFSPH, 50 across", 0.0025, 0.001, "dfsph")]
    runs, figures = {}, []
    for label, radius, max_dt, solver in setups:
        start = time.perf_counter()
        run = runs[label] = front_figures(radius, max_dt, solver)
        figures += [
            Figure(f"{label}: slope dZ/dT against the data's", run["slope_error"],
                   SLOPE_LIMIT, "abs<", note="relative, T in [1.2, 3.0]"),
            Figure(f"{label}: start delay dT (mean)", float(run["delays"].mean()),
                   note=f"spread {np.ptp(run['delays']):.3f}; "
                        f"lead {', '.join(f'{x:+.1%}' for x in run['lead'])}"),
            Figure(f"{label}: particles removed", run["removed"], 0, "<="),
            Figure(f"{label}: run time", time.perf_counter() - start, unit="s"),
        ]
    peer, source = (None if quick else peer_fronts()), "run now"
    if peer is None:  # no SPlisHSPlasH here: its recorded run of the same scene
        peer, source = stored_peer_fronts(), f"recorded in {PEER_DATA.name}"
    ours = runs["DFSPH, 25 across"]
    Z_ours = np.interp(peer["T"], ours["T"], ours["Z"])
    deviation = Z_ours / peer["Z"] - 1.0
    figures.append(Figure("DFSPH, 25 across: front against SPlisHSPlasH's (largest)",
                          float(deviation[np.argmax(np.abs(deviation))]), PEER_LIMIT,
                          "abs<", note="T = " + ", ".join(f"{t:.2f}" for t in peer["T"])
                          + "; " + ", ".join(f"{d:+.1%}" for d in deviation)
                          + f"; SPlisHSPlasH {source}"))
    data_slope = slope(peer["T"], window_points()[:, 1])
    figures.append(Figure("SPlisHSPlasH, 25 across: slope dZ/dT against the data's",
                          slope(peer["T"], peer["Z"]) / data_slope - 1.0,
                          note="the peer's own figure, not judged"))
    runs["SPlisHSPlasH 2.19.0 (Akinci), 25 across"] = peer
    return CaseResult(figures, setup="column 0.25 x 0.5 m in a 1.4 x 0.75 m box, XSPH 0.01, "
                      "default tolerances; " + "; ".join(s[0] for s in setups),
                      plots=[("Surge front Z(T)", _plot(runs))])
