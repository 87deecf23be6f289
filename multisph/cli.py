"""The ``multisph`` command: ``run SCENE``, ``info SCENE``, and ``render``, ``export`` and
``report`` of a run directory (multisph.post.render, multisph.post.export and
multisph.post.report).

Exit status: 0 success, 2 a bad scene or bad arguments, 3 a blow-up, 1 any other run error
(130 when interrupted). Every error is one line ``multisph: error: <message>`` on stderr.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from multisph import __version__
from multisph.parallel.domain import abort, is_root
from multisph.post.results import ResultsError
from multisph.runner import (
    RunError,
    build_simulation,
    file_stem,
    format_bytes,
    lattice_neighbors,
    run_scene,
)
from multisph.running.notice import note
from multisph.scene import Scene, SceneError
from multisph.simulation import BlowUpError

EXIT_OK, EXIT_RUN_ERROR, EXIT_USAGE, EXIT_BLOW_UP, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class _UsageError(Exception):
    """Bad command-line arguments (argparse's own errors, made one line)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse would print the usage and exit
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def _positive(what: str):
    """An argparse type: a finite number > 0 (``what`` names it in the message)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value) or value <= 0.0:
            raise argparse.ArgumentTypeError(f"{text!r}: must be a finite {what} > 0")
        return value

    return parse


def _path(text: str) -> Path:
    """An argparse type: a path that is not empty (Path("") would be the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path; name a directory or file")
    return Path(text)


_end_time = _positive("time (s)")
_rate = _positive("number")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="multisph", description="SPH simulation of fluids and fluid mixtures.")
    parser.add_argument("--version", action="version", version=f"multisph {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    run = commands.add_parser("run", help="run a scene and write its outputs",
                              description="Run a scene: VTK frames, a .pvd index, checkpoints, "
                                          "log.csv and a picture of the last frame.")
    run.add_argument("scene", metavar="SCENE", help="scene file (TOML)")
    run.add_argument("--out", metavar="DIR", type=_path,
                     help="output directory (default: runs/<scene name>)")
    run.add_argument("--until", metavar="T", type=_end_time,
                     help="simulate until T seconds (default: the scene's end_time)")
    run.add_argument("--resume", action="store_true",
                     help="continue from the newest checkpoint in the output directory")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    _scene_options(run)
    run.add_argument("--render", action="store_true",
                     help="render each frame while the run goes on (RUN_DIR/render/live/), then "
                          "all frames on one colour scale and a movie (as 'multisph render')")
    info = commands.add_parser("info", help="describe a scene without running it",
                               description="Particle counts, time step and memory estimates.")
    info.add_argument("scene", metavar="SCENE", help="scene file (TOML)")
    _scene_options(info)
    render = commands.add_parser(
        "render", help="render a run's frames to PNGs and an MP4 movie",
        description="PNG frames and an MP4 movie of a finished or running simulation, "
                    "coloured by a point field, with a colour bar, the time and the scene name.")
    render.add_argument("run_dir", metavar="RUN_DIR", type=Path,
                        help="output directory of 'multisph run'")
    render.add_argument("--field", metavar="NAME",
                        help="point field to colour by: material, speed, pressure, density, any "
                             "other field, a vector's magnitude or a component such as velocity_y "
                             "(default: the scene's picture_field)")
    render.add_argument("--out", metavar="FILE.mp4|DIR", type=_path,
                        help="the movie file (PNGs go to <stem>_frames/ beside it) or a directory "
                             "for both (default: RUN_DIR/render/<field>/)")
    render.add_argument("--fps", metavar="F", type=_rate,
                        help="movie frames per second (default: the scene's, at most 60)")
    render.add_argument("--every", metavar="N", type=int, default=1,
                        help="render every N-th frame (and the last)")
    render.add_argument("--range", metavar=("MIN", "MAX"), type=float, nargs=2, dest="value_range",
                        help="colour scale (default: the field's range over the rendered frames)")
    render.add_argument("--backend", choices=("auto", "matplotlib", "pyvista"), default="auto",
                        help="3D: pyvista off-screen if OpenGL works (auto), or the matplotlib x-y "
                             "projection")
    render.add_argument("--surface", action="store_true",
                        help="3D: draw the reconstructed liquid surface instead of the particles")
    render.add_argument("--no-movie", action="store_true", help="PNG frames only")
    export = commands.add_parser(
        "export", help="export a run's frames as PLY, VTKHDF, statistics CSV or surfaces",
        description="ply: binary PLY per frame with every point field; vtkhdf: the series in "
                    "one VTKHDF file; csv: per-frame statistics (log.csv, energies, per-material "
                    "volumes); surface: liquid surface meshes per material and frame (3D).")
    export.add_argument("run_dir", metavar="RUN_DIR", type=Path,
                        help="output directory of 'multisph run'")
    export.add_argument("--format", required=True, choices=("ply", "vtkhdf", "csv", "surface"),
                        dest="fmt")
    export.add_argument("--out", metavar="DIR", type=_path,
                        help="output directory (default: RUN_DIR/export)")
    export.add_argument("--every", metavar="N", type=int, default=1,
                        help="export every N-th frame (and the last)")
    export.add_argument("--surface-format", choices=("obj", "ply"), default="obj",
                        help="mesh file format of --format surface (default: obj)")
    report = commands.add_parser(
        "report", help="write a self-contained HTML report of a run",
        description="One HTML file (no network needed): the last frame, frames or the movie, "
                    "time series of the per-frame statistics and the scene's settings.")
    report.add_argument("run_dir", metavar="RUN_DIR", type=Path,
                        help="output directory of 'multisph run'")
    report.add_argument("--out", metavar="FILE.html", type=_path,
                        help="the report file (default: RUN_DIR/report.html)")
    report.add_argument("--field", metavar="NAME",
                        help="point field of the frame pictures (default: the scene's "
                             "picture_field)")
    report.add_argument("--viewer", action="store_true",
                        help="embed the interactive viewer with some frames (a larger page)")
    view = commands.add_parser(
        "view", help="look at a run in the browser (an interactive 2D/3D viewer)",
        description="Serve an interactive viewer of RUN_DIR on 127.0.0.1 and open it in the "
                    "browser: frames, fields, materials, boundary; new frames of a running "
                    "run appear.")
    view.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="a run's output folder")
    view.add_argument("--port", type=int, default=0, help="port (default: a free one)")
    view.add_argument("--no-browser", action="store_true", help="print the address only")
    view.add_argument("--max-points", metavar="N", type=int, default=200_000,
                      help="particles drawn per frame (every n-th beyond, and the page says so)")
    validate = commands.add_parser(
        "validate", help="run the physics validation cases and write their report",
        description="Every physics case at full size (or coarse with --quick) against its "
                    "analytic solution or published data: report.md with its plots, "
                    "report.html and results.json. Exit status 1 when a figure misses its "
                    "limit.")
    validate.add_argument("cases", metavar="CASE", nargs="*",
                          help="cases to run (default: all; see --list)")
    validate.add_argument("--out", metavar="DIR", type=Path, default=Path("runs/validation"),
                          help="report directory (default: runs/validation)")
    validate.add_argument("--list", action="store_true", dest="list_cases",
                          help="list the cases and their expected run times")
    validate.add_argument("--quick", action="store_true", help="coarse and short runs")
    validate.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                          dest="settings",
                          help="change a key of every scene the cases build, e.g. --set "
                               "simulation.precision=float32 (a case whose scene refuses it "
                               "fails with the reason)")
    _ensemble_options(validate, "cases")
    sweep = commands.add_parser(
        "sweep", help="run a scene over the product of settings, each run in its own folder",
        description="Run SCENE once for every combination of the --set values, each into "
                    "OUT/run_NNN, with OUT/sweep.csv listing the settings, the status and "
                    "summary figures of every run. A blow-up is recorded and the sweep goes "
                    "on; a rerun skips the finished runs and resumes the interrupted ones.")
    sweep.add_argument("scene", metavar="SCENE", help="scene file (TOML)")
    sweep.add_argument("--set", metavar="KEY=V1,V2,...", action="append", default=[],
                       dest="sweep", required=True,
                       help="a scene key and its values (commas inside [...] stay), e.g. "
                            "--set simulation.particle_radius=0.01,0.005; repeat for a "
                            "product")
    sweep.add_argument("--out", metavar="DIR", type=_path, required=True,
                       help="the sweep's folder")
    sweep.add_argument("--until", metavar="T", type=_end_time,
                       help="simulate every run until T seconds (default: the scene's)")
    _ensemble_options(sweep, "runs")
    return parser


def _ensemble_options(command, what: str) -> None:
    command.add_argument("--jobs", metavar="N", type=int, default=1,
                         help=f"{what} at a time on a local process pool (each on cores / N "
                              "Numba threads; default 1)")
    command.add_argument("--scheduler", metavar="ADDRESS",
                         help=f"run the {what} on the Dask cluster at ADDRESS "
                              "(dask.distributed, e.g. tcp://10.0.0.1:8786) instead")


def _scene_options(command) -> None:
    command.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                         dest="settings",
                         help="change a scene key, checked like the file: "
                              "--set simulation.particle_radius=0.02, --set pressure.solver=iisph, "
                              "--set boundaries.2.density=500 (repeatable)")
    command.add_argument("--max-particles", metavar="N", type=int, default=None,
                         help="coarsen the scene (a larger particle radius) to at most N fluid "
                              "particles")


def _load_scene(args) -> Scene:
    scene = Scene.from_toml(args.scene, args.settings, args.max_particles)
    for line in scene.notes:
        note(line)
    return scene


def describe(scene: Scene) -> list[str]:
    """The lines ``multisph info`` prints."""
    sim = build_simulation(scene)
    s = scene.settings
    dim = scene.dim
    n_fluid, n_boundary = sim.state.count, sim.boundary_samples.count
    itemsize = np.dtype(scene.dtype).itemsize
    lines = [
        f"scene: {scene.name} ({scene.source})",
        f"dimension: {dim}, particle radius {s['simulation']['particle_radius']:g} m, "
        f"support radius {sim.support_radius:g} m, precision {s['simulation']['precision']}, "
        f"pressure solver {s['pressure']['solver']}",
        f"fluid particles: {n_fluid}",
    ]
    counts = np.bincount(sim.state.material, minlength=len(s["materials"]))
    for material, count in zip(s["materials"], counts, strict=False):
        lines.append(f"  {material['name']}: {int(count)} "
                     f"(rest density {material['density']:g} kg/m^3)")
    if sim.elastic is not None:
        lines += [f"  {line}" for line in sim.elastic.summary(sim)]
    solids = getattr(sim.mixture, "solids", None)
    if solids is not None and solids(sim) is not None:
        lines += [f"  {line}" for line in solids(sim).summary(sim)]
    lines.append(f"boundary particles: {n_boundary}")
    lines += [f"boundary {line}" for line in sim.volume_maps.summary()]
    lines += [f"body {line}" for line in sim.bodies.summary()]
    if sim.bodies.dynamic:
        lines.append(f"body coupling: {sim.bodies.coupling}")
    for e, walls, spec in zip(sim.emitters, sim.emitter_walls, s["emitters"], strict=True):
        until = "" if spec["end_time"] is None else f" to t = {spec['end_time']:g} s"
        cap = "" if spec["max_particles"] is None else f", at most {spec['max_particles']}"
        reuse = ("" if e.reuse_box is None else
                 f", reusing those outside {spec['reuse_box_min']} - {spec['reuse_box_max']}")
        shape = "circle emitter" if spec["shape"] == "circle" else "emitter"
        walls = "" if walls is None else f", walls of {len(walls[0])} boundary particles"
        lines.append(f"{shape}: {spec['material']}, {e.row.shape[0]} particles every "
                     f"{e.period:.4g} s from t = {spec['start_time']:g} s{until}{cap}{reuse}"
                     f"{walls}")

    # Initial time step: the simulation's own rule, for the initial speed plus one step of
    # gravity (the non-pressure accelerations other than gravity need neighbours).
    limit = min(sim.viscosity.time_step_limit(sim), sim.solver.time_step_limit(sim))
    elastic = sim.elastic.time_step_limit(sim) if sim.elastic is not None else float("inf")
    sim.state.acceleration[:] = sim.gravity
    dt = sim.choose_time_step()
    how = "fixed" if s["time"]["mode"] == "fixed" else "CFL"
    if limit < float("inf") and dt == limit:
        how += f", capped by the {s['pressure']['solver']}/viscosity stability limit"
    elif elastic < float("inf") and dt == elastic:
        how += ", capped by the explicit elastic limit 0.4 d / c_p"
    end_time = s["simulation"]["end_time"]
    lines.append(f"initial time step estimate: {dt:.4g} s ({how}); end time {end_time:g} s "
                 f"(at least {math.ceil(end_time / dt - 1e-9)} steps at this step), "
                 f"{math.floor(end_time * s['output']['fps'] + 1e-9) + 1} frames at "
                 f"{s['output']['fps']:g} fps")

    if sim.reference_density:
        lines.append(f"hydrostatic split: on (a domain without a free surface; the solve works "
                     f"on the deviation from the hydrostatic pressure of "
                     f"{sim.reference_density:g} kg/m^3)")

    # Memory: particle arrays plus CSR neighbour lists (an int32 index and a gradient per pair),
    # for the particles of the blocks and those the emitters add by the end time.
    emitted = sum(e.total_by(end_time) for e in sim.emitters)
    if emitted:
        # with reuse, fewer: rows are then made of particles taken back where they can be
        bound = "at most " if any(e.reuse_box is not None for e in sim.emitters) else ""
        lines.append(f"emitted particles by the end time: {bound}{emitted} "
                     f"({bound}{n_fluid + emitted} fluid particles then)")
    state_bytes = sim.state.nbytes() * (n_fluid + emitted) / max(n_fluid, 1)
    boundary_bytes = sum(a.nbytes for a in vars(sim.boundary_samples).values()
                         if isinstance(a, np.ndarray))
    per_particle = lattice_neighbors(dim, s["simulation"]["support_factor"])
    n_total = n_fluid + emitted
    pairs = n_total * per_particle + n_boundary * per_particle / 2.0  # walls: half-space of fluid
    neighbor_bytes = pairs * (4 + itemsize * dim) + 2 * 8 * (n_total + 1)
    total = state_bytes + boundary_bytes + neighbor_bytes
    size = format_bytes
    lines.append(f"memory estimate: {size(total)} (fluid state {size(state_bytes)}, "
                 f"boundary {size(boundary_bytes)}, neighbour lists {size(neighbor_bytes)} "
                 f"for ~{per_particle:.0f} neighbours per particle, {4 + itemsize * dim} bytes "
                 "per pair)")
    return lines


def _cmd_info(args) -> int:
    scene = _load_scene(args)
    for warning in scene.warnings():
        print(f"multisph: warning: {warning}", file=sys.stderr)
    print("\n".join(describe(scene)))
    return EXIT_OK


def _cmd_run(args) -> int:
    scene = _load_scene(args)
    out = args.out if args.out is not None else Path("runs") / file_stem(scene.name)
    on_frame = _live_renderer(out) if args.render else None
    result = run_scene(scene, out, until=args.until, resume=args.resume,
                       progress=not args.no_progress, on_frame=on_frame)
    if not is_root():  # under MPI, process 0 reports
        return EXIT_OK
    rate = result.steps / result.wall_time if result.wall_time > 0 else 0.0
    removed = f"; {result.removed_count} particles left the domain" if result.removed_count else ""
    print(f"{scene.name}: {result.status} at t = {result.final_time:.6g} s after "
          f"{result.step_count} steps ({result.steps} in this run, {rate:.3g} steps/s, "
          f"{result.wall_time:.1f} s), {result.frame_count} frames in {out}{removed}")
    if args.render:
        _render(out)
    return EXIT_OK


def _live_renderer(run_dir: Path):
    """A frame callback that writes RUN_DIR/render/live/frame_NNNNN.png while the run goes on
    (each with its own colour scale; the render after the run uses one scale for all)."""
    from multisph.post.render import frame_image, save_png
    from multisph.post.results import load_run

    live = run_dir / "render" / "live"

    def on_frame(path: Path, index: int, time: float) -> None:
        run = load_run(run_dir)
        frame = next(f for f in reversed(run.frames) if f.index == index)
        field = str(((run.settings or {}).get("output") or {}).get("picture_field", "speed"))
        live.mkdir(parents=True, exist_ok=True)
        save_png(live / f"frame_{index:05d}.png", frame_image(run, frame, field))

    return on_frame


def _render(run_dir: Path, **options) -> None:
    from multisph.post.render import render_run

    result = render_run(run_dir, **options)
    where = result.frames[0].parent if result.frames else run_dir
    movie = f" and {result.movie}" if result.movie else ""
    print(f"rendered {len(result.frames)} frames of {result.field} ({result.backend}) "
          f"to {where}{movie}")


def _cmd_export(args) -> int:
    from multisph.post.export import export_run

    result = export_run(args.run_dir, args.fmt, args.out, every=args.every,
                        surface_format=args.surface_format)
    for warning in result.notes:
        print(f"multisph: warning: {warning}", file=sys.stderr)
    where = result.files[0].parent if result.files else args.out
    print(f"exported {len(result.files)} {args.fmt} file(s) to {where}")
    return EXIT_OK


def _cmd_report(args) -> int:
    from multisph.post.report import write_report

    path = write_report(args.run_dir, args.out, field_name=args.field, viewer=args.viewer)
    print(f"wrote {path}")
    return EXIT_OK


def _cmd_render(args) -> int:
    _render(args.run_dir, field_name=args.field, out=args.out, fps=args.fps, every=args.every,
            value_range=tuple(args.value_range) if args.value_range else None,
            backend=args.backend, surface=args.surface, movie=not args.no_movie)
    return EXIT_OK


def _cmd_view(args) -> int:
    from multisph.post.viewer import make_server

    if args.max_points < 1:
        raise _UsageError("--max-points: give a number of at least 1")
    server = make_server(args.run_dir, port=args.port, max_points=args.max_points)
    host, port = server.server_address[:2]
    address = f"http://{host}:{port}/"
    print(f"viewer of {args.run_dir} at {address} (Ctrl-C to stop)", flush=True)
    if not args.no_browser:
        import webbrowser

        webbrowser.open(address)
    try:
        server.serve_forever()
    except KeyboardInterrupt:  # the way to stop it
        pass
    finally:
        server.server_close()
    return EXIT_OK


def _cmd_validate(args) -> int:
    from multisph.validation import load_cases, run_validation

    if args.list_cases:
        specs = list(load_cases().values())
        for spec in specs:
            print(f"{spec.name:26s} {spec.title} (full about {spec.expected_seconds / 60:.1f} "
                  f"min, quick {spec.quick_seconds / 60:.1f} min)")
        print(f"{'all':26s} {len(specs)} cases (full about "
              f"{sum(s.expected_seconds for s in specs) / 60:.0f} min, quick about "
              f"{sum(s.quick_seconds for s in specs) / 60:.0f} min)")
        return EXIT_OK
    if str(args.out) in ("", "."):
        raise _UsageError("--out: give a directory for the report")
    if args.jobs < 1:
        raise _UsageError(f"--jobs {args.jobs}: give 1 or more")
    try:
        outcome = run_validation(args.cases, args.out, quick=args.quick,
                                 settings=args.settings, jobs=args.jobs,
                                 scheduler=args.scheduler)
    except KeyError as exc:
        raise _UsageError(str(exc.args[0])) from None
    for kind, path in outcome["paths"].items():
        print(f"wrote {path} ({kind})")
    return EXIT_OK if outcome["passed"] else EXIT_RUN_ERROR


def _cmd_sweep(args) -> int:
    from multisph.ensembles import run_sweep, sweep_settings

    if args.jobs < 1:
        raise _UsageError(f"--jobs {args.jobs}: give 1 or more")
    if not Path(args.scene).is_file():
        raise _UsageError(f"{args.scene}: no such scene file")
    try:
        runs = sweep_settings(args.sweep)
        Scene.from_toml(args.scene, runs[0])  # the first run's scene is checked up front
    except ValueError as exc:
        raise _UsageError(str(exc)) from None
    outcome = run_sweep(args.scene, args.sweep, args.out, jobs=args.jobs,
                        scheduler=args.scheduler, until=args.until)
    statuses = [run["status"] for run in outcome["runs"]]
    print(f"wrote {outcome['table']}: {statuses.count('finished')} of {len(statuses)} runs "
          "finished")
    return EXIT_OK if all(status == "finished" for status in statuses) else EXIT_RUN_ERROR


def _fail(message: str, code: int) -> int:
    one_line = " ".join(str(message).split())
    if is_root():  # under MPI, process 0 reports (every process has the error)
        print(f"multisph: error: {one_line}", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``multisph`` command; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as exc:
        return _fail(str(exc), EXIT_USAGE)
    except SystemExit as exc:  # --help, --version
        return exc.code if isinstance(exc.code, int) else EXIT_OK
    commands = {"run": _cmd_run, "info": _cmd_info, "render": _cmd_render,
                "export": _cmd_export, "report": _cmd_report, "view": _cmd_view,
                "validate": _cmd_validate, "sweep": _cmd_sweep}
    if args.command is None:
        return _fail(f"choose a command: {', '.join(commands)} (see 'multisph --help')",
                     EXIT_USAGE)
    try:
        return commands[args.command](args)
    except _UsageError as exc:
        return _fail(str(exc), EXIT_USAGE)
    except SceneError as exc:
        return _fail(str(exc), EXIT_USAGE)
    except ResultsError as exc:
        return _fail(str(exc), exc.exit_code)
    except RunError as exc:
        return _fail(str(exc), exc.exit_code)
    except BlowUpError as exc:
        return _fail(str(exc), EXIT_BLOW_UP)
    except KeyboardInterrupt:
        return _fail("interrupted", EXIT_INTERRUPTED)
    except OSError as exc:
        name = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        return _fail(f"I/O error{name}: {exc.strerror or exc}", EXIT_RUN_ERROR)


def run_main() -> int:
    """The console script: :func:`main`, then under MPI the end of every process on an
    error (multisph.parallel.domain.abort)."""
    code = main()
    abort(code)
    return code


if __name__ == "__main__":
    sys.exit(run_main())
