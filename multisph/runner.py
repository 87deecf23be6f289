"""Run a scene to disk: frames, a ParaView index, checkpoints, a log, a picture and resuming.

Layout of an output directory ``<out>``::

    <out>/<name>.pvd              ParaView time series listing the frames
    <out>/frames/frame_00000.vtp  one file per frame (fluid particles and their fields)
    <out>/boundary.vtp            the static boundary particles, written once
    <out>/checkpoints/            checkpoint_<step>.h5, the newest ``keep_checkpoints``
    <out>/log.csv                 one line of statistics per frame
    <out>/bodies.csv, bodies/     scenes with moving bodies: their states and boundary frames
                                  (multisph.running.bodies)
    <out>/<name>.png              picture of the last frame (``[output] picture``)

Frames are due at the multiples of 1 / fps; a frame is written after the first step that reaches
its time and records the actual simulated time. Checkpoints follow every ``checkpoint_every``
frames (frame 0 included) and at the end. A run stops at the first step that reaches the end
time: the last step is never shortened, so a run split in two and resumed takes exactly the same
steps as an uninterrupted one and ends in bit-identical arrays. The last state always gets a
frame; when it is off the frame schedule, a resumed run drops that extra frame again (and reuses
its number), so that the resumed series equals the uninterrupted one.
"""

from __future__ import annotations

import copy
import csv
import json
import math
import re
import sys
import time as _time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from multisph import __version__
from multisph.io import (
    PvdIndex,
    checkpoint_name,
    latest_checkpoint,
    load_checkpoint,
    save_checkpoint,
    write_vtp,
)
from multisph.io.checkpoint import CHECKPOINT_PATTERN
from multisph.io.lock import FolderBusy, FolderLock
from multisph.post.picture import write_picture
from multisph.post.render import MIXED_FIELDS, mixed_colors
from multisph.running.bodies import BodyOutput, keep_frames
from multisph.running.errors import BlowUpRunError, RunError, RunInterrupted
from multisph.running.notice import note
from multisph.running.outdir import (
    _TEMPORARY,
    _check_writable,
    _make_directories,
    _os_reason,
    file_stem,
)
from multisph.running.resources import (
    MAX_PAIR_TESTS,
    MAX_STEPS,
    Estimate,
    available_memory,
    check_resources,
    estimate,
    format_bytes,
    lattice_neighbors,
)
from multisph.running.setup import build_simulation, check_time_step, unconverged_message
from multisph.scene import Scene, SceneError
from multisph.simulation import BlowUpError, Simulation

# the public names of the run, also those of its parts (multisph.running)
__all__ = ["MAX_PAIR_TESTS", "MAX_STEPS", "BlowUpRunError", "Estimate", "RunError",
           "RunInterrupted", "RunResult", "available_memory", "build_simulation",
           "check_resources", "check_time_step", "estimate", "file_stem", "format_bytes",
           "lattice_neighbors", "run_scene"]

FRAME_PATTERN = re.compile(r"^frame_(\d+)\.vtp$")
PLAIN_PROGRESS_S = 10.0  # a progress line this often when stderr is not a terminal
LOG_COLUMNS = ("frame", "time", "step", "dt", "particles", "removed", "mean_density_error",
               "compression_percent", "max_speed", "mean_pressure_iterations",
               "mean_divergence_iterations", "unconverged_solves", "mean_viscosity_iterations",
               "mean_scalar_substeps", "phase_switches", "mixture_repaired_particles",
               "mixture_repaired_volume", "mean_elastic_iterations", "unconverged_elastic_solves",
               "dissolved_volume", "imbalance_percent")
# figures of the steps that log.csv sums over a frame's steps (the effects' step_figures);
# mean_scalar_substeps and mean_elastic_iterations are their means per step
_SUMMED = ("scalar_substeps", "phase_switches", "mixture_repaired_particles",
           "mixture_repaired_volume", "elastic_iterations", "elastic_unconverged",
           "dissolved_volume")
_VOLUMES = ("mixture_repaired_volume", "dissolved_volume")  # float sums (m^3), others counts
# Settings that a checkpoint's arrays depend on: a resume with other values is refused.
_INCOMPATIBLE = (("simulation", "dimension"), ("simulation", "particle_radius"),
                 ("simulation", "precision"))


@dataclass
class RunResult:
    """What :func:`run_scene` did."""

    status: str  # "finished", or "up-to-date" when a resumed run had nothing left to do
    frames_written: int  # frames written by this call
    steps: int  # time steps taken by this call
    final_time: float  # simulated time of the last state
    removed_count: int  # fluid particles removed for leaving the domain, in the whole run
    wall_time: float  # seconds this call took
    step_count: int = 0  # total time steps of the run (a resumed run counts the earlier ones)
    frame_count: int = 0  # frames listed in the .pvd file
    out_dir: Path = Path(".")
    timings: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value))


def _scene_fingerprint(scene: Scene) -> dict:
    """The scene's settings as JSON, with mesh files absolute (stable across working dirs)."""
    settings = copy.deepcopy(scene.settings)
    for spec in settings.get("boundaries", []):
        if spec.get("type") == "mesh":
            spec["file"] = str(Path(spec["file"]).resolve())
    return _jsonable(settings)


def _differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    """Dotted keys where two JSON-like values differ."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new), key=str):
            out += _differences(old.get(key), new.get(key), f"{prefix}{key}.")
        return out
    return [] if old == new else [prefix.rstrip(".") or "<scene>"]


class _Run:
    """The state of one :func:`run_scene` call."""

    def __init__(self, scene: Scene, out_dir: Path, end_time: float, progress: bool,
                 on_frame: Callable[[Path, int, float], None] | None = None) -> None:
        self.scene = scene
        self.on_frame = on_frame
        self.out = out_dir
        self.end_time = end_time
        self.progress = progress
        output = scene.settings["output"]
        self.fps = float(output["fps"])
        self.frame_period = 1.0 / self.fps
        self.checkpoint_every = int(output["checkpoint_every"])
        self.keep_checkpoints = int(output["keep_checkpoints"])
        self.picture = bool(output["picture"])
        self.picture_field = output["picture_field"]
        self.tol = 1e-9 * self.frame_period  # far below any time step; absorbs rounding only
        stem = file_stem(scene.name)
        self.frames_dir = out_dir / "frames"
        self.checkpoints_dir = out_dir / "checkpoints"
        self.pvd_path = out_dir / f"{stem}.pvd"
        self.picture_path = out_dir / f"{stem}.png"
        self.boundary_path = out_dir / "boundary.vtp"
        self.log_path = out_dir / "log.csv"
        self.warnings: list[str] = []
        self.sim: Simulation | None = None
        self.body_output: BodyOutput | None = None  # bodies.csv and frames (with the sim)
        self.pvd = PvdIndex(self.pvd_path)
        self.frame_index = 0  # number of the next frame
        self.tick = 0  # the next frame is due at tick / fps
        self.last_frame: tuple[int, float, Path] | None = None  # (index, time, path)
        self.last_frame_on_schedule = True
        self.last_checkpoint: tuple[Path, float] | None = None
        self.stats = self._empty_stats()
        self.frames_written = 0
        self.unconverged = 0  # pressure solves of this call that stopped above tolerance
        self.elastic_unconverged = 0  # the same for the elastic solids' solves
        # under MPI (multisph.parallel): the domain, and whether this process writes the
        # outputs (process 0 writes everything, from the particles gathered to it)
        self.domain = None
        self.writer = True

    @contextmanager
    def whole(self):
        """The block sees every particle in ``self.sim.state`` (on the writing process;
        collective under MPI, where the other processes see an empty block's worth)."""
        sim = self.sim
        if self.domain is None:
            yield
            return
        whole = self.domain.gather(sim)
        local, parallel = sim.state, sim.parallel
        if whole is not None:
            sim.state, sim.parallel = whole, None
        try:
            yield
        finally:
            sim.state, sim.parallel = local, parallel

    # ----------------------------------------------------------------- helpers
    @staticmethod
    def _empty_stats() -> dict[str, float]:
        return {"steps": 0, "pressure_iterations": 0, "divergence_iterations": 0,
                "unconverged_solves": 0, "viscosity_iterations": 0,
                **{key: 0 for key in _SUMMED}}

    def warn(self, message: str) -> None:
        self.warnings.append(message)
        if not self.writer:
            return
        tqdm.write(f"multisph: warning: {message}", file=sys.stderr)

    def due_time(self, tick: int) -> float:
        return tick / self.fps

    def frame_relpath(self, index: int) -> str:
        return f"frames/frame_{index:05d}.vtp"

    # ------------------------------------------------------------------ start
    def clean_previous_outputs(self) -> None:
        """A fresh run replaces the outputs of an earlier run in the same directory."""
        # every run's index (.pvd) and picture in the folder: one of another scene would point
        # at this run's frames
        stale = [self.log_path, self.boundary_path, *self.out.glob("*.pvd"),
                 *(p.with_suffix(".png") for p in self.out.glob("*.pvd")), self.picture_path]
        stale = list(dict.fromkeys(stale)) + self.body_output.stale()
        stale += [p for p in self.frames_dir.iterdir() if FRAME_PATTERN.match(p.name)]
        stale += [p for p in self.checkpoints_dir.iterdir() if CHECKPOINT_PATTERN.match(p.name)]
        stale = [p for p in stale if p.is_file()]
        if stale:
            self.warn(f"replacing the outputs of an earlier run in {self.out} "
                      "(use --resume to continue it instead)")
        for path in stale:
            path.unlink()

    def remove_temporary_files(self) -> None:
        """Temporary files of writes that a killed run left behind (never a finished file)."""
        for directory in (self.out, self.frames_dir, self.checkpoints_dir):
            for p in directory.iterdir():
                if _TEMPORARY.match(p.name) and p.is_file():
                    p.unlink(missing_ok=True)

    def start_fresh(self, sim: Simulation) -> None:
        for warning in self.scene.warnings():
            self.warn(warning)
        summary = [f"boundary {line}" for line in sim.volume_maps.summary()]
        summary += [f"body {line}" for line in sim.bodies.summary()]
        for line in summary if self.writer else ():  # on stdout: stderr holds warnings
            tqdm.write(line, file=sys.stdout)
        if self.writer:
            self.clean_previous_outputs()
        sim.prepare()
        if self.writer:
            self.write_log_header()
            self.body_output.start()
        self.write_frame(on_schedule=True)

    def _load_latest(self) -> tuple[Path, dict, dict]:
        ckpt = latest_checkpoint(self.checkpoints_dir)
        if ckpt is None:
            raise RunError(f"cannot resume: no valid checkpoint in {self.checkpoints_dir}; "
                           "run without --resume to start from the beginning")
        try:
            arrays, meta = load_checkpoint(ckpt)
        except (OSError, ValueError) as exc:
            raise RunError(f"cannot resume from {ckpt}: {exc}") from None
        return ckpt, arrays, meta

    def resume(self, sim: Simulation) -> None:
        if self.domain is None:
            ckpt, arrays, meta = self._load_latest()
        else:  # process 0 reads the checkpoint, every process takes its piece of it
            loaded = error = None
            if self.writer:
                try:
                    loaded = self._load_latest()
                except RunError as exc:
                    error = str(exc)
            loaded, error = self.domain.broadcast((loaded, error))
            if error is not None:
                raise RunError(error)
            ckpt, arrays, meta = loaded
        self.check_compatible(ckpt, meta)
        try:
            sim.restore(arrays, meta)
            self.frame_index = int(meta["frame_index"])
            self.tick = int(meta["frame_tick"])
            # checkpoints of earlier releases lack the newer counters
            self.stats = {k: (float if k in _VOLUMES else int)(
                meta["stats"].get(k, 0)) for k in self._empty_stats()}
            on_schedule = bool(meta["last_frame_on_schedule"])
        except (KeyError, TypeError, ValueError) as exc:
            raise RunError(f"cannot resume from {ckpt}: it was not written by 'multisph run' "
                           f"(it lacks {exc})") from None
        sim.prepare()
        self.last_checkpoint = (ckpt, sim.time)
        if self.writer:
            self._resume_outputs(sim, on_schedule)
        if self.domain is not None:
            self.frame_index, self.last_frame = self.domain.broadcast(
                (self.frame_index, self.last_frame))

    def _resume_outputs(self, sim: Simulation, on_schedule: bool) -> None:
        """The frame index, frames, log and body outputs cut back to the checkpoint."""
        if self.pvd_path.is_file():
            try:
                self.pvd = PvdIndex.load(self.pvd_path)
            except Exception as exc:  # ParseError, ValueError, OSError: the file is unusable
                raise RunError(f"cannot resume: {self.pvd_path} is unreadable ({exc}); "
                               "move it away to start a new frame index") from None
        else:
            self.warn(f"{self.pvd_path} is missing; the resumed run starts a new frame index")
        self.pvd.truncate_after(sim.time)
        if not on_schedule:
            # The checkpointed state ended a run off the frame schedule: drop that extra frame
            # so the series continues exactly as an uninterrupted run would have written it.
            self.frame_index -= 1
            self.pvd.truncate_after(float(np.nextafter(sim.time, -np.inf)))
        if self.pvd.entries:
            t, rel = self.pvd.entries[-1]
            self.last_frame = (self.frame_index - 1, t, self.out / rel)
        self.remove_after(self.frame_index, sim.step_count)
        self.truncate_log(self.frame_index)
        self.body_output.resume(self.frame_index)

    def check_compatible(self, ckpt: Path, meta: dict) -> None:
        old = meta.get("scene_settings")
        if old is None:
            self.warn(f"{ckpt} does not record its scene; cannot check that it matches")
            return
        new = _scene_fingerprint(self.scene)
        for section, key in _INCOMPATIBLE:
            if old.get(section, {}).get(key) != new[section][key]:
                raise RunError(
                    f"cannot resume from {ckpt}: it was written with [{section}] {key} = "
                    f"{old.get(section, {}).get(key)!r}, the scene now has {new[section][key]!r}; "
                    "run without --resume (or into another directory) to start anew")
        ignored = {"output", "simulation.end_time"}
        diffs = [d for d in _differences(old, new)
                 if d.split(".")[0] not in ignored and d not in ignored]
        if diffs:
            self.warn(f"the scene differs from the one {ckpt.name} was written with "
                      f"({', '.join(diffs)}); the resumed run uses the new settings")

    def remove_after(self, frame_index: int, step_count: int) -> None:
        """Delete frames numbered ``frame_index`` and later, and later (unusable) checkpoints."""
        for p in self.frames_dir.iterdir():
            m = FRAME_PATTERN.match(p.name)
            if m and int(m.group(1)) >= frame_index and p.is_file():
                p.unlink()
        for p in self.checkpoints_dir.iterdir():
            m = CHECKPOINT_PATTERN.match(p.name)
            if m and int(m.group(1)) > step_count and p.is_file():
                p.unlink()

    # ------------------------------------------------------------------- log
    def write_log_header(self) -> None:
        with open(self.log_path, "w", newline="", encoding="utf-8") as fh:
            csv.writer(fh).writerow(LOG_COLUMNS)

    def truncate_log(self, frame_index: int) -> None:
        """Keep the log lines of the frames before ``frame_index``."""
        keep_frames(self.log_path, LOG_COLUMNS, frame_index)

    def log_row(self, index: int) -> list[str]:
        sim = self.sim
        s = sim.state
        steps = self.stats["steps"]
        if s.count:
            # |rho / rho0 - 1| with the free surface's deficit, and the compression alone that
            # the pressure solve's tolerance ([pressure] max_density_error, %) bounds
            ratio = s.density / s.rest_density - 1.0
            rho_error = float(np.mean(np.abs(ratio)))
            compression = 100.0 * float(np.mean(np.maximum(ratio, 0.0)))
            vmax = float(np.sqrt(np.max(np.sum(s.velocity.astype(np.float64) ** 2, axis=1))))
        else:
            rho_error = compression = vmax = 0.0
        mean = (lambda k: self.stats[k] / steps) if steps else (lambda k: 0.0)
        return [str(index), repr(float(sim.time)), str(sim.step_count), f"{sim.dt:.6g}",
                str(s.count), str(sim.removed_count), f"{rho_error:.6g}",
                f"{compression:.6g}", f"{vmax:.6g}",
                f"{mean('pressure_iterations'):.4g}", f"{mean('divergence_iterations'):.4g}",
                str(self.stats["unconverged_solves"]), f"{mean('viscosity_iterations'):.4g}",
                f"{mean('scalar_substeps'):.4g}", str(self.stats["phase_switches"]),
                str(self.stats["mixture_repaired_particles"]),
                f"{self.stats['mixture_repaired_volume']:.6g}",
                f"{mean('elastic_iterations'):.4g}", str(int(self.stats["elastic_unconverged"])),
                f"{self.stats['dissolved_volume']:.6g}",
                f"{100.0 * (self.domain.imbalance if self.domain is not None else 0.0):.4g}"]

    # ---------------------------------------------------------------- outputs
    def write_boundary(self) -> None:
        b = self.sim.boundary_for_output()
        write_vtp(self.boundary_path, b.position, {"volume": b.volume})

    def write_frame(self, on_schedule: bool) -> None:
        sim = self.sim
        index = self.frame_index
        rel = self.frame_relpath(index)
        path = self.out / rel
        with self.whole():
            if self.writer:
                self._write_frame_files(index, rel, path)
        self.frames_written += 1
        self.frame_index += 1
        self.last_frame = (index, sim.time, path)
        self.last_frame_on_schedule = on_schedule
        if self.on_frame is not None:
            self.on_frame(path, index, sim.time)
        if on_schedule:
            self.stats = self._empty_stats()
            # jump close to the next due tick (a step may pass many frame periods), then step
            # tick by tick as the schedule defines it
            self.tick = max(self.tick,
                            math.floor((sim.time + self.tol) * self.fps * (1.0 - 1e-12)) - 1)
            while self.due_time(self.tick) <= sim.time + self.tol:
                self.tick += 1

    def _write_frame_files(self, index: int, rel: str, path: Path) -> None:
        sim = self.sim
        write_vtp(path, sim.state.position, sim.point_fields())
        self.pvd.add(sim.time, rel)
        self.body_output.write(index, sim.time)
        try:
            with open(self.log_path, "a", newline="", encoding="utf-8") as fh:
                csv.writer(fh).writerow(self.log_row(index))
        except OSError as exc:  # a full disk fails the write or close, which name no file
            exc.filename = exc.filename or str(self.log_path)
            raise

    def write_checkpoint(self) -> None:
        sim = self.sim
        meta = sim.checkpoint_meta()
        meta.update({
            "frame_index": self.frame_index,
            "frame_tick": self.tick,
            "next_frame_time": self.due_time(self.tick),
            "last_frame_on_schedule": self.last_frame_on_schedule,
            # Off-schedule frames keep these running: they hold since the last scheduled frame.
            "stats": dict(self.stats),
            "scene_name": self.scene.name,
            "scene_source": str(self.scene.source),
            "scene_settings": _scene_fingerprint(self.scene),
            "multisph_version": __version__,
        })
        path = self.checkpoints_dir / checkpoint_name(sim.step_count)
        with self.whole():
            if self.writer:
                save_checkpoint(path, sim.state.arrays(), meta)
                self.prune_checkpoints()
        self.last_checkpoint = (path, sim.time)

    def prune_checkpoints(self) -> None:
        found = []
        for p in self.checkpoints_dir.iterdir():
            m = CHECKPOINT_PATTERN.match(p.name)
            if m and p.is_file():
                found.append((int(m.group(1)), p))
        found.sort(reverse=True)
        for _, p in found[self.keep_checkpoints:]:
            p.unlink(missing_ok=True)

    def write_final_picture(self) -> None:
        sim = self.sim
        values = sim.point_fields()[self.picture_field]
        materials = self.scene.settings["materials"]
        palette = [m["color"] for m in materials]
        categorical = self.picture_field == "material"
        colors = None
        if self.picture_field in MIXED_FIELDS:  # fractions per material: mixed colours
            colors, categorical = mixed_colors(values, palette), True
            values = sim.state.material
        write_picture(self.picture_path, sim.state.position, values,
                      field_name=self.picture_field,
                      title=f"{self.scene.name}   t = {sim.time:.4g} s",
                      boundary_points=sim.boundary_for_output().position,
                      categories=[m["name"] for m in materials] if categorical else None,
                      palette=palette, colors=colors)

    # ------------------------------------------------------------------ report
    def last_good(self) -> str:
        if self.last_frame is None:
            frame = "no frame"
        else:
            index, t, path = self.last_frame
            frame = f"frame {index} ({path}, t = {t:.6g} s)"
        if self.last_checkpoint is None:
            ckpt = "no checkpoint"
        else:
            path, t = self.last_checkpoint
            ckpt = f"checkpoint {path} (t = {t:.6g} s)"
        return f"the last good outputs are {frame} and {ckpt}"

    # -------------------------------------------------------------------- loop
    def loop(self, bar: tqdm) -> int:
        sim = self.sim
        steps = 0
        wall_start = _time.perf_counter()
        from multisph.running.notice import notice_if_slow

        plain = self.progress and not sys.stderr.isatty()  # a log file: a line now and then
        last_line = wall_start
        while sim.time < self.end_time - self.tol:
            try:
                if steps == 0:  # the first step compiles the solver's kernels
                    with notice_if_slow():
                        info = sim.step()
                else:
                    info = sim.step()
            except BlowUpError as exc:
                raise BlowUpRunError(f"{exc}; nothing after the last good state was written: "
                                     f"{self.last_good()}") from None
            steps += 1
            self.stats["steps"] += 1
            self.stats["pressure_iterations"] += int(info.get("pressure_iterations", 0))
            self.stats["divergence_iterations"] += int(info.get("divergence_iterations", 0))
            self.stats["viscosity_iterations"] += int(info.get("viscosity_iterations", 0))
            for key in _SUMMED:
                self.stats[key] += info.get(key, 0)
            self.elastic_unconverged += info.get("elastic_unconverged", 0)
            if not info.get("converged", True):
                self.stats["unconverged_solves"] += 1
                self.unconverged += 1
                if self.unconverged == 1:
                    self.warn(unconverged_message(sim, info))
            if sim.time >= self.due_time(self.tick) - self.tol:
                self.write_frame(on_schedule=True)
                if (self.frame_index - 1) % self.checkpoint_every == 0:
                    self.write_checkpoint()
            now = _time.perf_counter()
            rate = steps / max(now - wall_start, 1e-9)
            bar.update(min(sim.time, self.end_time) - bar.n)
            # steps/s first: a narrow terminal cuts the bar's end
            postfix = {"steps/s": f"{rate:.3g}", "step": sim.step_count,
                       "dt": f"{info['dt']:.2e}",
                       "iter p/d": f"{info.get('pressure_iterations', 0)}/"
                                   f"{info.get('divergence_iterations', 0)}",
                       "particles": sim.state.count}
            if self.domain is not None:  # this process's piece, and its ghosts
                postfix["particles"] = f"{sim.owned_count}+{sim.state.count - sim.owned_count}"

            if sim.removed_count:
                postfix["removed"] = sim.removed_count
            bar.set_postfix(postfix, refresh=False)
            if plain and now - last_line >= PLAIN_PROGRESS_S:
                last_line = now
                done = min(sim.time, self.end_time) / self.end_time
                left = (now - wall_start) * (1.0 - done) / max(done, 1e-12)
                note(f"t = {sim.time:.4g} of {self.end_time:.4g} s ({100 * done:.0f} %), step "
                     f"{sim.step_count}, {rate:.3g} steps/s, about {left:.0f} s left")
        return steps

    def finish(self) -> None:
        """The last state on disk: a frame (off schedule if need be), a checkpoint, a picture."""
        sim = self.sim
        if self.last_frame is None or self.last_frame[1] != sim.time:
            self.write_frame(on_schedule=False)
        if self.last_checkpoint is None or self.last_checkpoint[1] != sim.time:
            self.write_checkpoint()
        if self.picture:
            with self.whole():
                if self.writer:
                    self.write_final_picture()


def run_scene(scene: Scene, out_dir: Path, until: float | None = None, resume: bool = False,
              progress: bool = True,
              on_frame: Callable[[Path, int, float], None] | None = None) -> RunResult:
    """Run ``scene`` until ``until`` (default: its end time), writing outputs into ``out_dir``.

    ``on_frame(path, index, time)`` is called after every frame file is written (live
    rendering uses it).

    ``resume`` continues from the newest valid checkpoint in ``out_dir``. Raises
    :class:`RunError` (an unusable output directory, nothing to resume),
    :class:`BlowUpRunError` (the simulation blew up; the outputs written before stay valid)
    and :class:`~multisph.scene.SceneError`.
    """
    wall_start = _time.perf_counter()
    out_dir = Path(out_dir)
    end_time = scene.settings["simulation"]["end_time"] if until is None else until
    try:
        end_time = float(end_time)
    except (TypeError, ValueError):
        raise RunError(f"the end time must be a number, got {until!r}") from None
    if not math.isfinite(end_time) or end_time <= 0.0:
        raise RunError(f"the end time must be a finite number greater than 0, got {end_time!r}")
    from multisph.parallel import world

    comm = world()
    run = _Run(scene, out_dir, end_time, progress, on_frame)
    if comm is not None:
        return _run_parallel(run, comm, until, resume, progress, wall_start)
    check_resources(scene, end_time)
    _check_writable(out_dir, (run.frames_dir, run.checkpoints_dir))
    if resume and latest_checkpoint(run.checkpoints_dir) is None:
        raise RunError(f"cannot resume: no valid checkpoint in {run.checkpoints_dir}; "
                       "run without --resume to start from the beginning")
    sim = run.sim = build_simulation(scene, end_time, until_given=until is not None)
    run.body_output = BodyOutput(out_dir, sim)
    _make_directories((out_dir, run.frames_dir, run.checkpoints_dir))
    lock = FolderLock(out_dir, scene.name)
    try:
        lock.acquire()  # before anything in the folder is touched
    except FolderBusy as exc:
        raise RunError(str(exc)) from None
    except OSError as exc:
        raise RunError(f"cannot lock {out_dir}: {_os_reason(exc)}") from None
    try:
        return _run_locked(run, sim, resume, progress, wall_start)
    finally:
        lock.release()


def _run_parallel(run: _Run, comm, until: float | None, resume: bool, progress: bool,
                  wall_start: float) -> RunResult:
    """:func:`run_scene` on the processes of ``comm`` (:mod:`multisph.parallel`): every
    process builds the scene and keeps its piece; process 0 checks, locks and writes the
    output folder, and its errors reach every process."""
    from multisph.parallel import Domain

    domain = Domain(comm)
    run.domain, run.writer = domain, domain.rank == 0
    scene, out_dir, end_time = run.scene, run.out, run.end_time
    lock = FolderLock(out_dir, scene.name)
    error = None
    try:
        sim = run.sim = build_simulation(scene, end_time, until_given=until is not None)
        domain.pin_threads()
        sim.distribute(domain)
    except Exception as exc:  # SceneError: the same on every process
        error = exc
    if run.writer and error is None:
        try:
            _check_writable(out_dir, (run.frames_dir, run.checkpoints_dir))
            if resume and latest_checkpoint(run.checkpoints_dir) is None:
                raise RunError(f"cannot resume: no valid checkpoint in {run.checkpoints_dir};"
                               " run without --resume to start from the beginning")
            _make_directories((out_dir, run.frames_dir, run.checkpoints_dir))
            try:
                lock.acquire()
            except FolderBusy as exc:
                raise RunError(str(exc)) from None
            except OSError as exc:
                raise RunError(f"cannot lock {out_dir}: {_os_reason(exc)}") from None
        except RunError as exc:
            error = exc
    errors = comm.allgather(None if error is None else (type(error), str(error)))
    first = next((e for e in errors if e is not None), None)
    if first is not None:
        if run.writer and error is None:
            lock.release()
        kind, message = first
        raise (kind if issubclass(kind, (RunError, SceneError)) else RunError)(message)
    run.body_output = BodyOutput(out_dir, sim)
    try:
        if run.writer:
            run.remove_temporary_files()
        return _run_locked(run, sim, resume, progress and run.writer, wall_start)
    finally:
        if run.writer:
            lock.release()


def _run_locked(run: _Run, sim: Simulation, resume: bool, progress: bool,
                wall_start: float) -> RunResult:
    """The body of :func:`run_scene`, with the output folder locked."""
    scene, out_dir, end_time = run.scene, run.out, run.end_time
    if run.domain is None:
        run.remove_temporary_files()

    bar = None
    steps = 0
    try:
        if resume:
            run.resume(sim)
        else:
            run.start_fresh(sim)
        if run.writer:
            run.write_boundary()
        if run.last_checkpoint is None:
            run.write_checkpoint()  # frame 0: a run can always be resumed
        already_done = sim.time >= end_time - run.tol
        if resume and already_done:
            run.warn(f"the checkpoint is at t = {sim.time:.6g} s, not before the end time "
                     f"{end_time:.6g} s: nothing to simulate")
        bar = tqdm(total=end_time, initial=min(sim.time, end_time), unit="s",
                   disable=None if progress else True, file=sys.stderr, dynamic_ncols=True,
                   desc=scene.name,
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.4g}/{total:.4g} s "
                              "[{elapsed}<{remaining}{postfix}]")
        steps = run.loop(bar)
        run.finish()
        if run.unconverged > 1:
            run.warn(f"{run.unconverged} of {steps} pressure solves stopped at max_iterations "
                     "above their tolerance (log.csv: unconverged_solves)")
        if run.elastic_unconverged:
            run.warn(f"{run.elastic_unconverged} of {steps} elastic solves stopped at "
                     "elastic.max_iterations above their tolerance (log.csv: "
                     "unconverged_elastic_solves); raise max_iterations, shorten the step or "
                     "use method = \"kugelstadt2021\", whose iterations do not grow with the "
                     "resolution")
    except KeyboardInterrupt:
        raise RunInterrupted(f"interrupted at t = {sim.time:.6g} s; {run.last_good()}; "
                             "continue with --resume") from None
    except OSError as exc:
        name = getattr(exc, "filename", None)
        where = f" {name}" if name else ""
        raise RunError(f"I/O error{where}: {_os_reason(exc)}; {run.last_good()}") from None
    finally:
        if bar is not None:
            bar.close()
    return RunResult(
        status="up-to-date" if resume and steps == 0 else "finished",
        frames_written=run.frames_written,
        steps=steps,
        final_time=sim.time,
        removed_count=sim.removed_count,
        wall_time=_time.perf_counter() - wall_start,
        step_count=sim.step_count,
        frame_count=len(run.pvd),
        out_dir=out_dir,
        timings=dict(sim.timings),
        warnings=list(run.warnings),
    )
