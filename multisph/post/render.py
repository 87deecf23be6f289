"""``multisph render``: PNG frames and an MP4 movie of a run, coloured by any point field.

2D runs, and 3D runs when no OpenGL is available, are drawn with matplotlib's Agg backend
(:func:`multisph.post.picture.picture_figure`; 3D as an x-y projection). 3D runs are drawn
with pyvista off-screen (points as spheres, or the reconstructed liquid surface) after a probe
in a subprocess has shown that it can render: pyvista takes the whole process down when there
is no OpenGL (EGL, OSMesa or a display). Movies are written with imageio-ffmpeg's own ffmpeg.

Every frame of a series uses the same colour scale and the same view, so that a movie does not
flicker. ``material`` is drawn in categorical colours named by the scene's materials.
"""

from __future__ import annotations

import contextlib
import os
import re
import subprocess
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from multisph.io._atomic import atomic_open, atomic_path
from multisph.post.picture import category_color, field_label, picture_figure
from multisph.post.results import Frame, ResultsError, RunFrames, field_values, load_run

__all__ = ["RenderError", "RenderResult", "frame_image", "probe_pyvista", "render_run", "save_png"]

CATEGORICAL_FIELDS = ("material",)
# Fields of per-phase fractions (N x phases): drawn in the phases' colours mixed by fraction.
MIXED_FIELDS = ("volume_fraction",)


def material_palette(run: RunFrames) -> list | None:
    """The materials' ``color`` entries of the run's scene (None where not given)."""
    materials = (run.settings or {}).get("materials") or []
    return [m.get("color") for m in materials] or None


def mixed_colors(fractions: np.ndarray, palette=None) -> np.ndarray:
    """RGB of each particle: the material colours weighted by its (normalised) fractions."""
    from matplotlib.colors import to_rgb

    fractions = np.clip(np.asarray(fractions, dtype=np.float64), 0.0, None)
    if fractions.ndim == 1:
        fractions = fractions[:, None]
    k = fractions.shape[1]
    rgb = np.array([to_rgb(category_color(i, palette)) for i in range(k)])
    total = fractions.sum(axis=1, keepdims=True)
    weights = np.where(total > 0, fractions / np.where(total > 0, total, 1.0), 1.0 / k)
    return weights @ rgb
BACKENDS = ("auto", "matplotlib", "pyvista")
WINDOW = (800, 600)  # pixels, both backends
_PNG_NAME = re.compile(r"^frame_\d+\.png$")
#: Set (to anything) to make the pyvista probe fail, as on a machine without OpenGL.
NO_OPENGL_ENV = "MULTISPH_NO_OPENGL"

_PROBE_CODE = """
import numpy as np
import pyvista as pv
from vtkmodules.vtkCommonCore import vtkLogger
vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)
plotter = pv.Plotter(off_screen=True, window_size=(64, 48))
plotter.set_background("white")
plotter.add_points(np.random.default_rng(0).random((20, 3)), color="red", point_size=8,
                   render_points_as_spheres=True)
image = plotter.screenshot(return_img=True)
plotter.close()
assert image.std() > 0, "pyvista rendered a uniform image"
print("multisph-pyvista-ok")
"""
_probe_cache: tuple[bool, str] | None = None


class RenderError(ResultsError):
    """Rendering cannot be done as asked; the message says why."""

    exit_code = 1


@dataclass
class RenderResult:
    """What :func:`render_run` wrote."""

    field: str
    backend: str  # "matplotlib" or "pyvista"
    frames: list[Path] = field(default_factory=list)  # the PNG files, in time order
    movie: Path | None = None
    value_range: tuple[float, float] = (0.0, 1.0)
    notes: list[str] = field(default_factory=list)  # the warnings printed


def probe_pyvista(timeout: float = 90.0) -> tuple[bool, str]:
    """Whether pyvista can render off-screen here, tried in a subprocess: ``(ok, reason)``.

    The answer is cached for the process. Setting ``MULTISPH_NO_OPENGL`` makes it fail.
    """
    global _probe_cache
    if os.environ.get(NO_OPENGL_ENV):
        return False, f"{NO_OPENGL_ENV} is set"
    if _probe_cache is not None:
        return _probe_cache
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE_CODE], capture_output=True,
                              text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        _probe_cache = (False, f"the pyvista probe did not finish in {timeout:g} s")
        return _probe_cache
    except OSError as exc:
        _probe_cache = (False, f"cannot start the pyvista probe: {exc}")
        return _probe_cache
    if proc.returncode == 0 and "multisph-pyvista-ok" in proc.stdout:
        _probe_cache = (True, "")
    else:
        lines = [ln.strip() for ln in proc.stderr.splitlines() if ln.strip()]
        errors = [ln for ln in lines if "Error" in ln or "error" in ln]
        detail = (errors or lines or ["no message"])[-1]
        how = (f"killed by signal {-proc.returncode}" if proc.returncode < 0
               else f"exit status {proc.returncode}")
        _probe_cache = (False, f"the pyvista probe failed ({how}): {detail[:200]}")
    return _probe_cache


# ----------------------------------------------------------------------------- helpers
def _warn(message: str) -> None:
    print(f"multisph: warning: {' '.join(message.split())}", file=sys.stderr)


def _categories(run: RunFrames, max_code: int) -> list[str]:
    names = run.material_names
    count = max(len(names), max_code + 1, 1)
    return [names[i] if i < len(names) else f"material {i}" for i in range(count)]


def _scan(run: RunFrames, frames: Sequence[Frame], name: str):
    """One pass over the frames: the value range of ``name`` and the bounds of all points."""
    lo = hi = None
    vmin, vmax = np.inf, -np.inf
    for frame in frames:
        points, fields = run.read(frame)
        values = field_values(fields, name, str(frame.path))
        finite = values[np.isfinite(values)]
        if finite.size:
            vmin, vmax = min(vmin, float(finite.min())), max(vmax, float(finite.max()))
        if points.shape[0]:
            p_lo, p_hi = points.min(axis=0), points.max(axis=0)
            lo = p_lo if lo is None else np.minimum(lo, p_lo)
            hi = p_hi if hi is None else np.maximum(hi, p_hi)
    if run.boundary is not None and run.boundary.shape[0]:
        b = run.boundary
        lo = b.min(axis=0) if lo is None else np.minimum(lo, b.min(axis=0))
        hi = b.max(axis=0) if hi is None else np.maximum(hi, b.max(axis=0))
    if lo is None:
        lo, hi = np.zeros(run.dim), np.ones(run.dim)
    if not np.isfinite(vmin):
        vmin, vmax = 0.0, 1.0
    return (float(vmin), float(vmax)), (np.asarray(lo, float), np.asarray(hi, float))


def _padded(lo: np.ndarray, hi: np.ndarray, fraction: float = 0.03):
    width = hi - lo
    pad = np.where(width > 0, fraction * width, 0.5)
    return lo - pad, hi + pad


def _even_rgb(image: np.ndarray) -> np.ndarray:
    """RGB uint8 with even width and height (yuv420p needs them), padded in white."""
    rgb = np.ascontiguousarray(image[..., :3], dtype=np.uint8)
    h, w = rgb.shape[:2]
    if h % 2 or w % 2:
        out = np.full((h + h % 2, w + w % 2, 3), 255, dtype=np.uint8)
        out[:h, :w] = rgb
        rgb = out
    return rgb


def save_png(path: Path, rgb: np.ndarray) -> None:
    from PIL import Image

    with atomic_open(path) as fh:
        Image.fromarray(rgb).save(fh, format="PNG")


def _title(run: RunFrames, time: float) -> str:
    return f"{run.name}   t = {time:.4g} s"


# ---------------------------------------------------------------------------- backends
class _MatplotlibFrames:
    """2D pictures, or the x-y projection of 3D data (optionally the surface mesh)."""

    name = "matplotlib"

    def __init__(self, run: RunFrames, field_name: str, value_range, bounds, categories):
        self.run, self.field_name = run, field_name
        self.value_range, self.categories = value_range, categories
        self.bounds = _padded(*bounds)

    def image(self, points, values, time, meshes=None, colors=None) -> np.ndarray:
        fig = picture_figure(points, values, field_name=self.field_name,
                             title=_title(self.run, time), boundary_points=self.run.boundary,
                             bounds=self.bounds, value_range=self.value_range,
                             categories=self.categories, colors=colors,
                             palette=material_palette(self.run))
        if meshes:
            _draw_meshes_xy(fig.axes[0], meshes, material_palette(self.run))
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def _draw_meshes_xy(ax, meshes, palette=None) -> None:
    """Shaded x-y projection of triangle meshes, far triangles first (painter's order)."""
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import to_rgb

    light = np.array([0.3, 0.5, 0.81])
    light /= np.linalg.norm(light)
    for code, (verts, faces) in meshes:
        if not len(faces):
            continue
        tri = verts[faces]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-30)
        shade = 0.35 + 0.65 * np.clip(normal @ light, 0.0, 1.0)
        base = np.array(to_rgb(category_color(code, palette)))
        colours = np.clip(base[None, :] * shade[:, None], 0.0, 1.0)
        order = np.argsort(tri[:, :, 2].mean(axis=1), kind="stable")
        ax.add_collection(PolyCollection(tri[order][:, :, :2], facecolors=colours[order],
                                         edgecolors=colours[order], linewidths=0.3, zorder=3))


BODY_COLOR = (0.55, 0.35, 0.2)
"""The colour of moving bodies' boundary particles in 3D pictures."""


class _PyvistaFrames:
    """3D pictures with pyvista off-screen: spheres (or surfaces), a colour bar and a title."""

    name = "pyvista"

    def __init__(self, run: RunFrames, field_name: str, value_range, bounds, categories):
        import pyvista as pv
        from vtkmodules.vtkCommonCore import vtkLogger

        # VTK logs a warning each time it falls back from X to EGL/OSMesa: keep stderr quiet.
        vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)
        self.pv = pv
        self.run, self.field_name = run, field_name
        self.value_range, self.categories = value_range, categories
        lo, hi = bounds
        self.bounds = (lo[0], hi[0], lo[1], hi[1], lo[2], hi[2])
        diag = float(np.linalg.norm(hi - lo)) or 1.0
        radius = run.particle_radius
        spacing = 2.0 * radius if radius else diag / 50.0
        self.point_size = float(np.clip(1.5 * spacing / diag * WINDOW[1], 2.0, 30.0))
        self.center = 0.5 * (lo + hi)
        self.direction = np.array([0.55, 0.45, 1.0])  # from the front (+z), right and above

    def image(self, points, values, time, meshes=None, colors=None) -> np.ndarray:
        pv = self.pv
        plotter = pv.Plotter(off_screen=True, window_size=list(WINDOW))
        try:
            plotter.set_background("white")
            palette = material_palette(self.run)
            bar = {"title": field_label(self.field_name), "color": "black", "vertical": True,
                   "position_x": 0.86, "position_y": 0.15, "height": 0.7, "width": 0.06}
            if self.categories is not None:
                k = len(self.categories)
                style = {"cmap": [category_color(i, palette) for i in range(k)],
                         "clim": (-0.5, k - 0.5), "n_colors": k,
                         "annotations": {float(i): c for i, c in enumerate(self.categories)}}
                bar["n_labels"] = 0
            else:
                style = {"cmap": "viridis", "clim": self.value_range}
            b = self.run.boundary
            if b is not None and b.shape[0]:
                plotter.add_points(pv.PolyData(np.asarray(b, dtype=np.float64)), color="grey",
                                   opacity=0.06, point_size=max(self.point_size * 0.5, 1.0))
            moving = self.run.body_points
            if moving is not None and moving.shape[0]:  # the bodies, solid
                plotter.add_points(pv.PolyData(np.asarray(moving, dtype=np.float64)),
                                   color=BODY_COLOR, render_points_as_spheres=True,
                                   point_size=max(self.point_size * 0.8, 1.0))
            plotter.add_mesh(pv.Box(bounds=self.bounds).outline(), color="grey")
            if meshes:
                for code, (verts, faces) in meshes:
                    if not len(faces):
                        continue
                    cells = np.hstack([np.full((len(faces), 1), 3), faces]).ravel()
                    colour = category_color(code, palette)
                    plotter.add_mesh(pv.PolyData(np.asarray(verts, np.float64), cells),
                                     color=colour, smooth_shading=True, specular=0.4)
            elif points.shape[0] and colors is not None:
                cloud = pv.PolyData(np.asarray(points, dtype=np.float64))
                cloud.point_data["rgb"] = np.round(255 * np.clip(colors, 0, 1)).astype(np.uint8)
                plotter.add_mesh(cloud, scalars="rgb", rgb=True, render_points_as_spheres=True,
                                 point_size=self.point_size)
                if self.categories:
                    plotter.add_legend([[c, category_color(i, palette)]
                                        for i, c in enumerate(self.categories)],
                                       bcolor="white", face="circle")
            elif points.shape[0]:
                cloud = pv.PolyData(np.asarray(points, dtype=np.float64))
                cloud.point_data[self.field_name] = values
                plotter.add_mesh(cloud, scalars=self.field_name, render_points_as_spheres=True,
                                 point_size=self.point_size, scalar_bar_args=bar, **style)
            plotter.add_text(_title(self.run, time), position="upper_left", color="black",
                             font_size=12)
            plotter.camera_position = [tuple(self.center + self.direction), tuple(self.center),
                                       (0.0, 1.0, 0.0)]
            plotter.reset_camera(bounds=self.bounds)
            return np.asarray(plotter.screenshot(return_img=True))[..., :3].copy()
        finally:
            plotter.close()


def _choose_backend(run: RunFrames, backend: str, notes: list[str],
                    warn: Callable[[str], None]) -> str:
    if backend not in BACKENDS:
        raise RenderError(f"unknown backend {backend!r}; allowed: {', '.join(BACKENDS)}")
    if run.dim == 2:
        if backend == "pyvista":
            raise RenderError("the pyvista backend draws 3D runs only; this run is 2D")
        return "matplotlib"
    if backend == "matplotlib":
        return backend
    ok, reason = probe_pyvista()
    if ok:
        return "pyvista"
    if backend == "pyvista":
        raise RenderError(f"3D rendering with pyvista needs OpenGL (EGL, OSMesa or a display), "
                          f"which is not available: {reason}; use --backend matplotlib for "
                          "an x-y projection")
    message = (f"3D rendering with pyvista is unavailable ({reason}); drawing the matplotlib "
               "x-y projection instead")
    notes.append(message)
    warn(message)
    return "matplotlib"


# -------------------------------------------------------------------------------- API
def frame_image(run: RunFrames, frame: Frame, field_name: str, *, backend: str = "matplotlib",
                value_range: tuple[float, float] | None = None,
                scale_frames: list[Frame] | None = None) -> np.ndarray:
    """One frame as an RGB array (for the report and the gallery), without writing files.

    ``backend="pyvista"`` runs the probe first and raises :class:`RenderError` if it fails.
    ``scale_frames``: the frames whose values and extent set the colour scale and the view (a
    strip of frames on one scale, as ``render`` draws a run); default the frame alone.
    """
    if backend == "pyvista":
        ok, reason = probe_pyvista()
        if not ok:
            raise RenderError(f"3D rendering with pyvista is unavailable: {reason}")
    points, fields = run.read(frame)
    run.use_boundary_of(frame)
    values = field_values(fields, field_name, str(frame.path))
    categories = None
    if field_name in CATEGORICAL_FIELDS:
        categories = _categories(run, int(values.max()) if values.size else 0)
    colors = None
    if field_name in MIXED_FIELDS:
        colors = mixed_colors(fields[field_name], material_palette(run))
        categories = _categories(run, colors_count(fields[field_name]) - 1)
    vr, bounds = _scan(run, scale_frames or [frame], field_name)
    cls = _PyvistaFrames if backend == "pyvista" else _MatplotlibFrames
    return cls(run, field_name, value_range or vr, bounds, categories).image(
        points, values, frame.time, colors=colors)


def colors_count(fractions: np.ndarray) -> int:
    return int(fractions.shape[1]) if np.ndim(fractions) == 2 else 1


def _surface_meshes(run: RunFrames, points, fields):
    from multisph.post.surface import reconstruct_surfaces

    try:
        surfaces = reconstruct_surfaces(points, fields.get("material"), run.particle_radius or 0.0)
    except ValueError as exc:
        raise RenderError(f"cannot draw the surfaces: {exc}") from None
    return [(code, (m.vertices, m.faces)) for code, m in surfaces.items()]


def render_run(run_dir: str | Path, field_name: str | None = None, out: str | Path | None = None,
               *, fps: float | None = None, movie: bool = True, every: int = 1,
               backend: str = "auto", value_range: tuple[float, float] | None = None,
               surface: bool = False, progress: bool = False,
               warn: Callable[[str], None] = _warn) -> RenderResult:
    """Render the frames of the run in ``run_dir`` to PNG files and (``movie``) an MP4.

    ``out`` is a directory (PNGs and the movie ``<name>_<field>.mp4`` go there) or a ``.mp4``
    file (the PNGs go to ``<movie stem>_frames/`` beside it). The default is
    ``<run_dir>/render/<field>/``. ``field_name`` defaults to the scene's ``picture_field``.
    ``every`` renders every n-th frame; ``surface`` draws the reconstructed liquid surfaces
    instead of the particles (3D runs). Raises :class:`RenderError` / ``ResultsError``.
    """
    run = load_run(run_dir)
    if field_name is None:
        field_name = str(((run.settings or {}).get("output") or {}).get("picture_field", "speed"))
    if every < 1:
        raise RenderError(f"every must be at least 1, got {every}")
    frames = run.frames[::every]
    if frames[-1] is not run.frames[-1]:
        frames.append(run.frames[-1])
    if surface and run.dim != 3:
        raise RenderError("surface rendering is for 3D runs; this run is 2D")

    movie_path: Path | None = None
    stem = f"{run.stem}_{field_name}"
    if out is None:
        frames_dir = run.run_dir / "render" / field_name
        movie_path = frames_dir.parent / f"{stem}.mp4"
    elif str(out).lower().endswith(".mp4"):
        movie_path = Path(out)
        frames_dir = movie_path.parent / f"{movie_path.stem}_frames"
    else:
        frames_dir = Path(out)
        movie_path = frames_dir / f"{stem}.mp4"
    if not movie:
        movie_path = None
    try:
        frames_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RenderError(f"cannot create {frames_dir}: {exc.strerror or exc}") from None

    scanned_range, bounds = _scan(run, frames, field_name)
    categories = None
    if field_name in CATEGORICAL_FIELDS:
        categories = _categories(run, int(round(scanned_range[1])))
    if field_name in MIXED_FIELDS:
        _, first_fields = run.read(frames[0])
        categories = _categories(run, colors_count(first_fields[field_name]) - 1)
    if value_range is None:
        value_range = scanned_range
    notes: list[str] = []
    chosen = _choose_backend(run, backend, notes, warn)
    painter = (_PyvistaFrames if chosen == "pyvista" else _MatplotlibFrames)(
        run, field_name, value_range, bounds, categories)
    if fps is None:
        scene_fps = ((run.settings or {}).get("output") or {}).get("fps")
        fps = float(np.clip(float(scene_fps) / every if scene_fps else 20.0, 1.0, 60.0))
    if fps <= 0:
        raise RenderError(f"the movie frame rate must be > 0, got {fps}")

    for old in frames_dir.iterdir():  # frames of an earlier render of this field
        if _PNG_NAME.match(old.name) and old.is_file():
            old.unlink()
    result = RenderResult(field=field_name, backend=chosen, value_range=tuple(value_range),
                          notes=notes)
    with contextlib.ExitStack() as stack:
        movie_tmp = stack.enter_context(atomic_path(movie_path)) if movie_path else None
        writer = None
        first_shape: tuple[int, ...] = ()
        try:
            for i, frame in enumerate(frames):
                points, fields = run.read(frame)
                run.use_boundary_of(frame)  # moving bodies: this frame's boundary
                values = field_values(fields, field_name, str(frame.path))
                meshes = _surface_meshes(run, points, fields) if surface else None
                colors = (mixed_colors(fields[field_name], material_palette(run))
                          if field_name in MIXED_FIELDS else None)
                rgb = _even_rgb(painter.image(points, values, frame.time, meshes, colors))
                png = frames_dir / f"frame_{frame.index:05d}.png"
                save_png(png, rgb)
                result.frames.append(png)
                if movie_tmp is not None:
                    if writer is None:
                        first_shape = rgb.shape
                        writer = _movie_writer(movie_tmp, first_shape, fps)
                    writer.send(_fit(rgb, first_shape).tobytes())
                if progress:
                    print(f"\rrendered {i + 1}/{len(frames)} frames", end="", file=sys.stderr)
            if progress:
                print(file=sys.stderr)
        finally:
            if writer is not None:
                writer.close()
    result.movie = movie_path
    return result


def _fit(rgb: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """Crop or pad (white) an image to ``shape`` (every movie frame has the first's size)."""
    if rgb.shape == shape:
        return rgb
    out = np.full(shape, 255, dtype=np.uint8)
    h, w = min(shape[0], rgb.shape[0]), min(shape[1], rgb.shape[1])
    out[:h, :w] = rgb[:h, :w]
    return out


def _movie_writer(path: Path, shape: tuple[int, ...], fps: float):
    """An imageio-ffmpeg H.264 writer (yuv420p, plays everywhere), primed for frames."""
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(
        str(path), (shape[1], shape[0]), fps=fps, codec="libx264", quality=7,
        pix_fmt_in="rgb24", pix_fmt_out="yuv420p", macro_block_size=1,
        output_params=["-f", "mp4", "-movflags", "+faststart"], ffmpeg_log_level="error")
    writer.send(None)
    return writer
