"""The two-layer tank's check figures for one solver and any density ratios.

    python benchmarks/two_layer_figures.py SOLVER RATIO [RATIO ...]

SOLVER is a key of ``multisph.validation.two_layer.SOLVERS`` (``dfsph``, ``iisph``,
``wcsph_sound_speed``, ``dfsph_hu_adams``, ``wcsph_hu_adams``, ...). Each ratio is settled and
averaged as ``multisph validate two_layer`` does, and one JSON line per ratio gives the figures
its checks compare with their limits (``multisph.validation.two_layer.figures_of``), the steps
and the wall time: a single cell of the validation matrix, or a variant outside it.
"""

from __future__ import annotations

import json
import sys
import time

from multisph.validation.two_layer import SOLVERS, figures_of, settle, two_layer_scene


def figures(solver: str, ratio: float) -> dict:
    start = time.perf_counter()
    result, sim = settle(two_layer_scene(ratio, solver))
    return {"solver": solver, "ratio": ratio, "steps": sim.step_count,
            "seconds": round(time.perf_counter() - start, 1),
            **figures_of(result, sim.support_radius)}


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
