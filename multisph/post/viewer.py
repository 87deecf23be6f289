"""``multisph view RUN_DIR``: an interactive viewer of a run in the browser.

A small HTTP server bound to 127.0.0.1 on a free port serves the page
(``viewer_static/index.html`` and ``viewer.js``, drawn with three.js, vendored as its built
file so that the page works offline) and the run's data as JSON:

    /api/run                  name, dimension, frames (index, time), fields, materials and
                              their colours, the particle limit; read again on every call, so
                              the frames of a run still going appear
    /api/frame?i=K&field=F    frame K's positions, the values of field F, the materials and the
                              boundary (every n-th particle beyond the limit, and it says so)
    /api/surface?i=K          frame K's liquid surfaces where ``multisph export --format
                              surface`` wrote them (``RUN_DIR/export/surface``): one triangle
                              mesh per material

The page plays the frames (a slider, play / pause), colours them by any point field with a
colour bar and a range, shows or hides materials and the boundary, sets the particle size, and
rotates, zooms and pans (3D) or pans and zooms (2D) with the mouse.
"""

from __future__ import annotations

import json
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import numpy as np

from multisph.post.results import ResultsError, available_fields, field_values, load_run

STATIC = Path(__file__).resolve().parent / "viewer_static"
MAX_POINTS = 200_000  # particles sent per frame; beyond, every n-th (and the page says so)
_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
          ".txt": "text/plain; charset=utf-8"}


def run_summary(run_dir: Path, max_points: int = MAX_POINTS) -> dict:
    """What /api/run answers (module docstring)."""
    from matplotlib.colors import to_hex

    from multisph.post.picture import category_color
    from multisph.post.render import material_palette

    run = load_run(run_dir)
    frames = [{"index": f.index, "time": f.time} for f in run.frames]
    fields: list[str] = []
    if run.frames:
        _, data = run.read(run.frames[-1])
        fields = available_fields(data)
    names = run.material_names
    palette = material_palette(run)
    surfaces = run_dir / "export" / "surface"
    return {"name": run.name, "dim": run.dim, "frames": frames, "fields": fields,
            "radius": run.particle_radius,
            "surfaces": surfaces.is_dir() and any(surfaces.glob("frame_*")),
            "materials": names,
            "colors": [to_hex(category_color(i, palette)) for i in range(max(len(names), 1))],
            "max_points": max_points}


def frame_data(run_dir: Path, position: int, field_name: str,
               max_points: int = MAX_POINTS) -> dict:
    """What /api/frame answers: the frame at ``position`` in the run's frame list."""
    run = load_run(run_dir)
    if not run.frames:
        raise ResultsError(f"{run_dir}: the run has no frames yet")
    frame = run.frames[min(max(position, 0), len(run.frames) - 1)]
    points, fields = run.read(frame)
    run.use_boundary_of(frame)
    values = field_values(fields, field_name, str(frame.path))
    material = np.asarray(fields.get("material", np.zeros(len(points))), dtype=np.int64)
    count = len(points)
    stride = max(1, -(-count // max_points))  # ceil: at most max_points shown
    take = slice(None, None, stride)
    finite = values[np.isfinite(values)]
    boundary = run.boundary if run.boundary is not None else np.zeros((0, run.dim))
    bodies = np.zeros((0, run.dim))
    if run.body_mask is not None and len(run.body_mask) == len(boundary):
        boundary, bodies = boundary[~run.body_mask], boundary[run.body_mask]
    b_stride = max(1, -(-len(boundary) // max_points))
    return {"index": frame.index, "time": frame.time, "count": count,
            "shown": int(len(points[take])), "stride": stride,
            "positions": np.round(points[take], 6).ravel().tolist(),
            "values": np.nan_to_num(values[take]).astype(float).round(9).tolist(),
            "material": material[take].tolist(),
            "range": [float(finite.min()), float(finite.max())] if finite.size else [0.0, 1.0],
            "boundary": np.round(boundary[::b_stride], 6).ravel().tolist(),
            "bodies": np.round(bodies, 6).ravel().tolist()}


def surface_data(run_dir: Path, position: int) -> dict:
    """What /api/surface answers: the meshes of the frame at ``position`` (none if it has no
    exported surface), each with its material's name as the file names it."""
    import trimesh

    run = load_run(run_dir)
    if not run.frames:
        return {"meshes": []}
    frame = run.frames[min(max(position, 0), len(run.frames) - 1)]
    meshes = []
    prefix = f"frame_{frame.index:05d}_"
    for path in sorted((run_dir / "export" / "surface").glob(prefix + "*")):
        if path.suffix not in (".obj", ".ply"):
            continue
        try:
            mesh = trimesh.load(path, force="mesh", process=False)
        except (OSError, ValueError) as exc:
            raise ResultsError(f"cannot read the surface {path}: {exc}") from None
        meshes.append({"material": path.stem[len(prefix):],
                       "vertices": np.round(np.asarray(mesh.vertices), 6).ravel().tolist(),
                       "faces": np.asarray(mesh.faces, dtype=np.int64).ravel().tolist()})
    return {"index": frame.index, "meshes": meshes}


EMBED_FRAMES = 8  # frames a report's embedded viewer holds
EMBED_POINTS = 20_000  # particles per frame there
EMBED_FIELDS = ("speed", "pressure", "density", "material")


def viewer_page(run_dir: str | Path, field_name: str | None = None, frames: int = EMBED_FRAMES,
                max_points: int = EMBED_POINTS) -> str:
    """The viewer as one self-contained HTML page with some of the run's data inside it (for
    ``multisph report --viewer``): ``frames`` frames spread over the run, ``max_points``
    particles each, the fields ``EMBED_FIELDS`` and ``field_name``; three.js and the page's
    script inline."""
    run_dir = Path(run_dir)
    summary = run_summary(run_dir, max_points)
    count = len(summary["frames"])
    picks = sorted({round(i) for i in np.linspace(0, count - 1, min(frames, count))}) \
        if count else []
    fields = [f for f in dict.fromkeys([field_name, *EMBED_FIELDS]) if f in summary["fields"]]
    embedded = []
    for position in picks:
        entry = None
        for name in fields:
            data = frame_data(run_dir, position, name, max_points)
            if entry is None:
                entry = {k: v for k, v in data.items() if k not in ("values", "range")}
                entry["values"], entry["range"] = {}, {}
            entry["values"][name], entry["range"][name] = data["values"], data["range"]
        embedded.append(entry)
    summary = {**summary, "fields": fields,
               "frames": [summary["frames"][i] for i in picks], "surfaces": False}
    payload = json.dumps({"run": summary, "frames": embedded}).replace("</", "<\\/")
    page = (STATIC / "index.html").read_text(encoding="utf-8")
    three = (STATIC / "three.min.js").read_text(encoding="utf-8")
    script = (STATIC / "viewer.js").read_text(encoding="utf-8")
    page = page.replace('<script src="three.min.js"></script>', f"<script>{three}</script>")
    return page.replace('<script src="viewer.js"></script>',
                        f"<script>window.MULTISPH_STATIC = {payload};</script>\n"
                        f"<script>{script}</script>")


class _Handler(BaseHTTPRequestHandler):
    run_dir: Path
    max_points: int

    def log_message(self, format, *args):  # noqa: A002 - no access log on the terminal
        return

    def _send(self, status: int, body: bytes, content_type: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, payload: dict, status: int = HTTPStatus.OK) -> None:
        self._send(status, json.dumps(payload).encode("utf-8"), "application/json")

    def do_GET(self) -> None:  # noqa: N802 - the http.server API
        url = urlparse(self.path)
        query = parse_qs(url.query)
        try:
            if url.path == "/api/run":
                self._json(run_summary(self.run_dir, self.max_points))
            elif url.path == "/api/frame":
                position = int(query.get("i", ["0"])[0])
                field_name = query.get("field", ["speed"])[0]
                self._json(frame_data(self.run_dir, position, field_name, self.max_points))
            elif url.path == "/api/surface":
                self._json(surface_data(self.run_dir, int(query.get("i", ["0"])[0])))
            else:
                name = "index.html" if url.path in ("/", "/index.html") else url.path.lstrip("/")
                path = (STATIC / name).resolve()
                if path.parent != STATIC or not path.is_file():
                    self._send(HTTPStatus.NOT_FOUND, b"not found", "text/plain")
                    return
                self._send(HTTPStatus.OK, path.read_bytes(),
                           _TYPES.get(path.suffix, "application/octet-stream"))
        except (ResultsError, ValueError) as exc:
            self._json({"error": str(exc)}, HTTPStatus.BAD_REQUEST)
        except (BrokenPipeError, ConnectionResetError):
            pass  # the page went away


def make_server(run_dir: str | Path, port: int = 0,
                max_points: int = MAX_POINTS) -> ThreadingHTTPServer:
    """The viewer's server for ``run_dir`` on 127.0.0.1 (``port`` 0: a free one); the run must
    have its .pvd index."""
    run_dir = Path(run_dir)
    load_run(run_dir)  # a folder that is no run is refused here, with the reason
    handler = type("Handler", (_Handler,), {"run_dir": run_dir, "max_points": max_points})
    server = ThreadingHTTPServer(("127.0.0.1", port), handler)
    server.daemon_threads = True
    return server


def serve_in_background(run_dir: str | Path, **options) -> tuple[ThreadingHTTPServer, str]:
    """(server, address) with the server running in a daemon thread (tests, notebooks)."""
    server = make_server(run_dir, **options)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    host, port = server.server_address[:2]
    return server, f"http://{host}:{port}/"


__all__ = ["MAX_POINTS", "frame_data", "make_server", "run_summary", "serve_in_background",
           "surface_data", "viewer_page"]
