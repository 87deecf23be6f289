"""``multisph report``: one self-contained HTML page about a run.

The page holds the run's summary, the picture of the last frame, a strip of frames (or the
movie, when ``multisph render`` made one that is small enough), time-series plots of the
per-frame statistics (``log.csv`` plus energies and per-material volumes, see
:func:`multisph.post.export.frame_statistics`) and the scene's settings. Every image and the
movie are inlined as base64 ``data:`` URLs: the page needs no network and no other file.
"""

from __future__ import annotations

import base64
import csv
import datetime as _dt
import html
import io
import json
import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from multisph import __version__
from multisph.io._atomic import atomic_open
from multisph.post.export import frame_statistics
from multisph.post.render import frame_image
from multisph.post.results import RunFrames, load_run

__all__ = ["write_report"]

MAX_MOVIE_BYTES = 20 * 1024 * 1024
STRIP_FRAMES = 4
_UNITS = {"time": "s", "dt": "s", "max_speed": "m/s", "kinetic_energy": "J",
          "potential_energy": "J", "total_energy": "J", "compression_percent": "%",
          "mean_density_error": "mean |rho / rho0 - 1|"}
_CSS = """
body { font-family: sans-serif; margin: 2em auto; max-width: 1150px; color: #222; }
h1 { margin: 0 0 0.2em 0; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
table.summary td { padding: 0.15em 1em 0.15em 0; }
.strip { display: flex; flex-wrap: wrap; gap: 8px; }
.strip figure { margin: 0; width: 280px; } .strip img { width: 100%; }
figcaption { font-size: 0.85em; color: #555; }
img.main, video { max-width: 100%; }
.top { display: flex; gap: 24px; align-items: flex-start; }
.top figure { margin: 0; width: 480px; } .top img { width: 100%; }
pre { background: #f6f6f6; padding: 1em; overflow-x: auto; font-size: 0.85em; }
.muted { color: #777; }
"""


def _png_data(rgb_or_fig) -> str:
    """A ``data:`` URL for an RGB array or a matplotlib figure."""
    buffer = io.BytesIO()
    if isinstance(rgb_or_fig, Figure):
        rgb_or_fig.savefig(buffer, format="png", metadata={"Software": None})
    else:
        from PIL import Image

        Image.fromarray(np.asarray(rgb_or_fig, dtype=np.uint8)).save(buffer, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def _file_data(path: Path, mime: str) -> str:
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def zero_series(header: list[str], rows: list[list[float]]) -> list[str]:
    """The statistics that are zero in every frame (summarised in one line, not plotted)."""
    if not rows:
        return []
    data = np.array(rows, dtype=np.float64)
    return [n for n in header if n not in ("frame", "time")
            and np.isfinite(data[:, header.index(n)]).any()
            and np.all(np.nan_to_num(data[:, header.index(n)]) == 0.0)]


def _time_series(header: list[str], rows: list[list[float]]) -> str | None:
    """One figure with a panel per statistic against time, as a data URL."""
    if not rows:
        return None
    data = np.array(rows, dtype=np.float64)
    time = data[:, header.index("time")]
    names = [n for n in header if n not in ("frame", "time")
             and np.isfinite(data[:, header.index(n)]).any()
             and n not in zero_series(header, rows)]
    if not names:
        return None
    cols = 3
    nrows = math.ceil(len(names) / cols)
    fig = Figure(figsize=(11.0, 2.3 * nrows + 0.4), dpi=90)
    FigureCanvasAgg(fig)
    for k, name in enumerate(names):
        ax = fig.add_subplot(nrows, cols, k + 1)
        ax.plot(time, data[:, header.index(name)], marker="." if len(time) < 40 else None,
                color="C0", linewidth=1.2)
        unit = _UNITS.get(name) or ("m^3" if name.startswith("volume_") else "")
        ax.set_title(name + (f" [{unit}]" if unit else ""), fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        if k >= len(names) - cols:
            ax.set_xlabel("time [s]", fontsize=8)
    fig.tight_layout()
    return _png_data(fig)


def _body_series(path: Path, dim: int) -> str | None:
    """Panels of each body's height, speed, fluid force and contact force against time from
    bodies.csv (multisph.running.bodies), as a data URL; None without the file."""
    if not path.is_file():
        return None
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return None
    up = "y"  # the scenes' vertical axis
    fig = Figure(figsize=(11.0, 2.8), dpi=90)
    FigureCanvasAgg(fig)
    panels = [(f"centre {up} [m]", lambda r: float(r[up])),
              ("speed [m/s]", lambda r: math.hypot(*(float(r[k]) for k in ("vx", "vy", "vz")))),
              ("fluid force [N]", lambda r: math.hypot(*(float(r[k]) for k in ("fx", "fy",
                                                                                  "fz")))),
              ("contact force [N]", lambda r: math.hypot(*(float(r[k]) for k in (
                  "contact_fx", "contact_fy", "contact_fz"))))]
    entries = sorted({r["entry"] for r in rows}, key=int)
    for k, (title, value) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1)
        for entry in entries:
            mine = [r for r in rows if r["entry"] == entry]
            ax.plot([float(r["time"]) for r in mine], [value(r) for r in mine],
                    label=f"#{entry}")
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("time [s]", fontsize=8)
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7)
    fig.tight_layout()
    return _png_data(fig)


def _summary(run: RunFrames, header: list[str], rows: list[list[float]]) -> list[tuple[str, str]]:
    last = dict(zip(header, rows[-1], strict=True)) if rows else {}
    items = [("scene", run.name), ("run directory", str(run.run_dir)),
             ("dimension", f"{run.dim}D"), ("frames", str(len(run.frames))),
             ("simulated time", f"{run.frames[-1].time:.6g} s")]
    if "step" in last and math.isfinite(last["step"]):
        items.append(("time steps", f"{int(last['step'])}"))
    if "particles" in last and math.isfinite(last["particles"]):
        items.append(("fluid particles (last frame)", f"{int(last['particles'])}"))
    if "removed" in last and math.isfinite(last["removed"]) and last["removed"]:
        items.append(("particles that left the domain", f"{int(last['removed'])}"))
    if run.material_names:
        items.append(("materials", ", ".join(run.material_names)))
    if run.particle_radius:
        items.append(("particle radius", f"{run.particle_radius:g} m"))
    s = run.settings or {}
    if s.get("pressure", {}).get("solver"):
        items.append(("pressure solver", str(s["pressure"]["solver"])))
    return items


def write_report(run_dir: str | Path, out: str | Path | None = None,
                 field_name: str | None = None, viewer: bool = False) -> Path:
    """Write the HTML report of the run in ``run_dir`` (default ``<run_dir>/report.html``);
    with ``viewer``, the interactive viewer of :mod:`multisph.post.viewer` embedded in it with
    some frames of the run (a larger page with scripts; without it the page has none)."""
    run = load_run(run_dir)
    out = Path(out) if out is not None else run.run_dir / "report.html"
    if field_name is None:
        field_name = str(((run.settings or {}).get("output") or {}).get("picture_field", "speed"))
    header, rows = frame_statistics(run)
    last = run.frames[-1]
    picture = run.run_dir / f"{run.stem}.png"
    if picture.is_file() and picture.stat().st_mtime >= last.path.stat().st_mtime - 1.0:
        last_src = _file_data(picture, "image/png")
    else:  # no picture, or one older than the last frame (a run in progress)
        last_src = _png_data(frame_image(run, last, field_name))
    parts = [f"<h1>{html.escape(run.name)}</h1>",
             f'<p class="muted">multisph {html.escape(__version__)} report, written '
             f"{_dt.datetime.now().strftime('%Y-%m-%d %H:%M')}</p>",
             '<div class="top"><figure><img alt="last frame" src="' + last_src + '">'
             f"<figcaption>last frame, t = {last.time:.6g} s</figcaption></figure>",
             '<table class="summary">']
    parts += [f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>"
              for k, v in _summary(run, header, rows)]
    parts.append("</table></div>")

    parts.append('<h2 id="statistics">Statistics</h2>')
    plots = _time_series(header, rows)
    if plots:
        parts.append(f'<img class="main" alt="time series of the statistics" src="{plots}">')
    elif not rows:
        parts.append("<p>No statistics (log.csv is missing or empty).</p>")
    zeros = zero_series(header, rows)
    if zeros:
        parts.append('<p class="muted" id="zero-series">0 in every frame: '
                     + html.escape(", ".join(zeros)) + "</p>")

    bodies = _body_series(run.run_dir / "bodies.csv", run.dim)
    if bodies:
        parts += ['<h2 id="bodies">Bodies</h2>',
                  '<p class="muted">centre of mass, speed, the fluid\'s force and the contact '
                  "force of each moving [[boundaries]] entry (bodies.csv)</p>",
                  f'<img class="main" alt="time series of the bodies" src="{bodies}">']

    movies = sorted((run.run_dir / "render").glob("*.mp4")) if (run.run_dir / "render").is_dir() \
        else []
    movies = [m for m in movies if m.stat().st_size <= MAX_MOVIE_BYTES]
    if movies:
        parts += ["<h2>Movie</h2>", f'<p class="muted">{html.escape(movies[0].name)}</p>',
                  f'<video controls loop muted src="{_file_data(movies[0], "video/mp4")}">'
                  "</video>"]
    parts.append(f"<h2>Frames</h2><p class=\"muted\">coloured by {html.escape(field_name)}</p>"
                 '<div class="strip">')
    picks = sorted({round(i) for i in np.linspace(0, len(run.frames) - 1, STRIP_FRAMES)})
    strip = [run.frames[i] for i in picks]
    for frame in strip:  # one colour scale and view for the strip, as render draws a run
        src = _png_data(frame_image(run, frame, field_name, scale_frames=strip))
        parts.append(f'<figure><img alt="frame {frame.index}" src="{src}"><figcaption>frame '
                     f"{frame.index}, t = {frame.time:.4g} s</figcaption></figure>")
    parts.append("</div>")

    if viewer:
        from multisph.post.viewer import EMBED_FRAMES, EMBED_POINTS, viewer_page

        page = viewer_page(run.run_dir, field_name)
        parts += ['<h2 id="viewer">Viewer</h2>',
                  f'<p class="muted">{EMBED_FRAMES} frames, at most {EMBED_POINTS} particles '
                  "each; <code>multisph view</code> shows every frame</p>",
                  '<iframe title="viewer" style="width:100%;height:640px;border:1px solid #ccc"'
                  f' srcdoc="{html.escape(page, quote=True)}"></iframe>']
    parts.append("<h2>Scene</h2>")
    if run.settings is not None:
        parts.append(f"<pre>{html.escape(json.dumps(run.settings, indent=2))}</pre>")
    else:
        parts.append("<p>No checkpoint records the scene's settings.</p>")
    page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(run.name)} - multisph report</title>"
            f"<style>{_CSS}</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n")
    with atomic_open(out) as fh:
        fh.write(page.encode("utf-8"))
    return out
