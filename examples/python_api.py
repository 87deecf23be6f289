"""multisph from Python: build a scene as a dict, run it, read fields by name and plot one.

    python examples/python_api.py [--out DIR]

A layer of oil (800 kg/m^3) over water in a small 2D tank, at rest. After 0.5 s the script
plots each particle's pressure against its depth with the hydrostatic pressure of the two
layers, and writes the last state as a VTK file beside the picture.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from multisph import Scene, Simulation


def build() -> Simulation:
    scene = Scene.from_dict({
        "name": "python_api",
        "simulation": {"dimension": 2, "particle_radius": 0.005},
        "pressure": {"solver": "dfsph"},
        "materials": [{"name": "water", "density": 1000.0},
                      {"name": "oil", "density": 800.0}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [0.2, 0.1]},
                         {"material": "oil", "min": [0.0, 0.1], "max": [0.2, 0.2]}],
        "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [0.2, 0.3]}]})
    return Simulation(scene)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs/python_api"))
    parser.add_argument("--until", type=float, default=0.5)
    args = parser.parse_args()
    sim = build()
    print("materials:", sim.scene.material_names, "particles:", sim.state.count)
    sim.run_until(args.until)
    position = sim.field("position")
    pressure = sim.field("pressure")
    oil = sim.field("material") == sim.scene.material_names.index("oil")
    # hydrostatic: oil from the surface down to the interface, then water
    g, top, interface = 9.81, 0.2, 0.1
    depth = np.linspace(0.0, top, 200)
    height = top - depth
    exact = np.where(height >= interface, 800.0 * g * depth,
                     800.0 * g * (top - interface) + 1000.0 * g * (interface - height))
    fig = Figure(figsize=(5.0, 4.0))
    ax = fig.add_subplot()
    ax.plot(pressure[~oil], top - position[~oil, 1], ".", ms=2, label="water particles")
    ax.plot(pressure[oil], top - position[oil, 1], ".", ms=2, label="oil particles")
    ax.plot(exact, depth, "k--", label="hydrostatic")
    ax.invert_yaxis()
    ax.set_xlabel("pressure (Pa)")
    ax.set_ylabel("depth (m)")
    ax.legend()
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out / "pressure.png", dpi=100)
    sim.write_frame(args.out / "last.vtp")
    print(f"wrote {args.out / 'pressure.png'} and {args.out / 'last.vtp'}")


if __name__ == "__main__":
    main()
