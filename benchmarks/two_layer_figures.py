"""The two-layer tank's check figures for any solver and density ratio, as the tests compute them.

    python benchmarks/two_layer_figures.py SOLVER RATIO [RATIO ...]

SOLVER is a key of ``tests/multiphase/layered.py``'s SOLVERS (``dfsph``, ``iisph``,
``wcsph_sound_speed``, ``dfsph_hu_adams``, ``wcsph_hu_adams``, ...). Each ratio is settled and
averaged exactly as ``tests/multiphase/test_two_layer.py`` does (``layered.settle``), and one
JSON line per ratio gives the figures its checks compare with their limits: the largest band
error of the layered hydrostatic profile (5 %), the pressure jump at the interface (5 %), the
interface height's spread in spacings (0.5) and mean offset, the largest interface density
error (1 %), the largest speed (limit given), the steps and the wall time. This is how the
README's two-layer tables were measured, including the cases too slow for the suite
(WCSPH 1:1000 with the coupled step: 522 k steps).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "multiphase"))

from layered import (  # noqa: E402
    GRAVITY,
    LAYER,
    SOLVERS,
    SPACING,
    interface_height,
    profile_errors,
    settle,
    two_layer_scene,
)


def figures(solver: str, ratio: float) -> dict:
    start = time.perf_counter()
    result, sim = settle(two_layer_scene(ratio, solver))
    bands, jump = profile_errors(result, sim.support_radius)
    heights, _, _ = interface_height(result)
    y = result["position"][:, 1]
    near = np.abs(y - heights.mean()) < sim.support_radius
    density = np.abs(result["density"][near] / result["rest_density"][near] - 1.0).max()
    return {
        "solver": solver, "ratio": ratio, "steps": sim.step_count,
        "seconds": round(time.perf_counter() - start, 1),
        "band_error": float(np.abs(bands).max()), "jump": float(jump),
        "flat_std_spacings": float(heights.std() / SPACING),
        "flat_mean_offset_spacings": float((heights.mean() - LAYER) / SPACING),
        "interface_density_error": float(density), "max_speed": result["max_speed"],
        "speed_limit": 0.01 * float(np.sqrt(GRAVITY * 2 * LAYER)),
    }


def main(argv: list[str]) -> int:
    if len(argv) < 3 or argv[1] not in SOLVERS:
        print(__doc__.splitlines()[2].strip(), file=sys.stderr)
        print("solvers: " + ", ".join(sorted(SOLVERS)), file=sys.stderr)
        return 2
    for ratio in argv[2:]:
        print(json.dumps(figures(argv[1], float(ratio))), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
