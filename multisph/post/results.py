"""Read the outputs of a ``multisph run`` directory: the frame series, the scene and the log.

The renderers, exporters and the report all start from :func:`load_run`, which needs only the
``.pvd`` index and its frames; the scene's settings come from the newest checkpoint when there
is one (a run still in progress is fine: every file the runner writes is replaced atomically).
"""

from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from multisph.io import PvdIndex, read_vtp
from multisph.io.checkpoint import CHECKPOINT_PATTERN

__all__ = ["Frame", "ResultsError", "RunFrames", "field_values", "load_run", "read_log"]

_FRAME_NAME = re.compile(r"frame_(\d+)\.vtp$")
_COMPONENTS = {"x": 0, "y": 1, "z": 2}


OWN_COMPONENTS = ("volume_fraction",)
"""Fields with one column per material, not vector components: a 2D frame writes 2-column
fields as vectors with a zero z, which reading drops from vectors; these keep as many columns
as the scene has materials (three phases keep their third column, two drop the padding)."""


class ResultsError(RuntimeError):
    """A run directory or a field that cannot be used; ``exit_code`` for the CLI."""

    exit_code = 2


@dataclass(frozen=True)
class Frame:
    """One entry of the frame series."""

    index: int  # the number in frame_NNNNN.vtp
    time: float
    path: Path


@dataclass
class RunFrames:
    """A run directory: its frames, the scene (if a checkpoint records it) and the boundary."""

    run_dir: Path
    name: str  # the scene's name
    stem: str  # the .pvd file's stem (the scene name as a file name)
    frames: list[Frame]
    settings: dict[str, Any] | None = None
    dim: int = 3
    boundary: np.ndarray | None = None
    body_points: np.ndarray | None = None  # the moving bodies' of the frame last read
    body_mask: np.ndarray | None = None  # which of the boundary's points are theirs
    _dim_known: bool = field(default=False, repr=False)

    @property
    def material_names(self) -> list[str]:
        if self.settings and self.settings.get("materials"):
            return [str(m.get("name", i)) for i, m in enumerate(self.settings["materials"])]
        return []

    @property
    def particle_radius(self) -> float | None:
        try:
            return float(self.settings["simulation"]["particle_radius"])  # type: ignore[index]
        except (TypeError, KeyError, ValueError):
            return None

    def use_boundary_of(self, frame: Frame) -> None:
        """Set :attr:`boundary` to the boundary particles of ``frame``: the frame's own file in
        ``bodies/`` where the scene moves bodies (multisph.running.bodies), else the static
        ``boundary.vtp`` read at loading."""
        path = self.run_dir / "bodies" / f"boundary_{frame.index:05d}.vtp"
        if not path.is_file():
            return
        try:
            points, fields = read_vtp(path)
        except (OSError, ValueError) as exc:
            raise ResultsError(f"cannot read {path}: {exc}") from None
        self.boundary = points[:, :self.dim] if self.dim == 2 else points
        specs = (self.settings or {}).get("boundaries") or []
        moving = [k for k, spec in enumerate(specs) if spec.get("motion", "static") != "static"]
        entry = fields.get("entry")
        if entry is not None and moving:
            self.body_mask = np.isin(np.asarray(entry).ravel(), moving)
            self.body_points = self.boundary[self.body_mask]

    def read(self, frame: Frame) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Positions (N, dim) and point fields of a frame (2D vectors lose their zero z)."""
        try:
            points, fields = read_vtp(frame.path)
        except (OSError, ValueError) as exc:
            raise ResultsError(f"cannot read frame {frame.path}: {exc}") from None
        if not self._dim_known:
            self.dim = 3 if points.size and np.any(points[:, 2] != 0.0) else 2
            self._dim_known = True
        if self.dim == 2:
            points = points[:, :2]
            phases = len((self.settings or {}).get("materials") or [])
            fields = {k: (v[:, :phases or v.shape[1]] if v.ndim == 2 and k in OWN_COMPONENTS
                          else v[:, :2] if v.ndim == 2 and v.shape[1] == 3 else v)
                      for k, v in fields.items()}
        return points, fields


def _checkpoint_meta(run_dir: Path) -> dict[str, Any] | None:
    """The metadata of the newest readable checkpoint (without loading its arrays)."""
    ckpt_dir = run_dir / "checkpoints"
    if not ckpt_dir.is_dir():
        return None
    found = sorted(((int(m.group(1)), p) for p in ckpt_dir.iterdir()
                    if (m := CHECKPOINT_PATTERN.match(p.name))), reverse=True)
    for _, path in found:
        try:
            with h5py.File(path, "r") as f:
                raw = f.attrs["meta_json"]
                return json.loads(raw.decode("utf-8") if isinstance(raw, bytes) else str(raw))
        except (OSError, KeyError, ValueError):
            continue
    return None


def load_run(run_dir: str | Path) -> RunFrames:
    """Open a run directory written by ``multisph run`` (finished or still running)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ResultsError(f"{run_dir} is not a directory (expected the --out directory of "
                           "'multisph run')")
    meta = _checkpoint_meta(run_dir)
    pvds = sorted(run_dir.glob("*.pvd"))
    if not pvds:
        raise ResultsError(f"{run_dir} has no .pvd frame index; is it the output directory of "
                           "'multisph run'?")
    pvd = pvds[0]
    if len(pvds) > 1:  # prefer the one the newest checkpoint's scene would write
        name = (meta or {}).get("scene_name")
        stem = re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).strip("._") if name else None
        pvd = next((p for p in pvds if p.stem == stem),
                   max(pvds, key=lambda p: p.stat().st_mtime))
    try:
        index = PvdIndex.load(pvd)
    except Exception as exc:  # ParseError, ValueError, OSError
        raise ResultsError(f"cannot read {pvd}: {exc}") from None
    frames = []
    for i, (time, rel) in enumerate(index.entries):
        m = _FRAME_NAME.search(rel)
        frames.append(Frame(int(m.group(1)) if m else i, float(time), run_dir / rel))
    frames = [f for f in frames if f.path.is_file()]
    if not frames:
        raise ResultsError(f"{pvd} lists no frame that exists on disk")
    settings = (meta or {}).get("scene_settings")
    run = RunFrames(run_dir=run_dir, name=str((meta or {}).get("scene_name", pvd.stem)),
                    stem=pvd.stem, frames=frames, settings=settings)
    if settings and settings.get("simulation", {}).get("dimension") in (2, 3):
        run.dim = int(settings["simulation"]["dimension"])
        run._dim_known = True
    else:
        run.read(frames[0])  # decides the dimension from the data
    boundary = run_dir / "boundary.vtp"
    if boundary.is_file():
        try:
            pts, _ = read_vtp(boundary)
            run.boundary = pts[:, : run.dim]
        except (OSError, ValueError):
            run.boundary = None
    return run


def available_fields(fields: dict[str, np.ndarray]) -> list[str]:
    """Names :func:`field_values` accepts: scalars, vectors (magnitude) and components."""
    names = []
    for name, arr in fields.items():
        names.append(name)
        if arr.ndim == 2:
            names += [f"{name}_{c}" for c in "xyz"[: arr.shape[1]]]
    return names


def field_values(fields: dict[str, np.ndarray], name: str, where: str = "") -> np.ndarray:
    """One scalar per particle for ``name``: a scalar field, a vector's magnitude, or a
    vector component ``NAME_x`` / ``NAME_y`` / ``NAME_z``."""
    arr = fields.get(name)
    if arr is None and "_" in name:
        base, comp = name.rsplit("_", 1)
        vec = fields.get(base)
        if vec is not None and vec.ndim == 2 and comp in _COMPONENTS \
                and _COMPONENTS[comp] < vec.shape[1]:
            return vec[:, _COMPONENTS[comp]].astype(np.float64)
    if arr is None:
        place = f" in {where}" if where else ""
        raise ResultsError(f"no point field {name!r}{place}; available: "
                           + ", ".join(available_fields(fields)))
    if arr.ndim == 2:
        return np.linalg.norm(arr.astype(np.float64), axis=1)
    return arr.astype(np.float64)


def read_log(run_dir: str | Path) -> dict[str, np.ndarray]:
    """``log.csv`` as columns of floats (NaN where a value is missing); {} without a log."""
    path = Path(run_dir) / "log.csv"
    if not path.is_file():
        return {}
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return {}
    header, body = rows[0], [r for r in rows[1:] if len(r) == len(rows[0])]

    def number(text: str) -> float:
        try:
            return float(text)
        except ValueError:
            return math.nan

    return {name: np.array([number(r[i]) for r in body], dtype=np.float64)
            for i, name in enumerate(header)}
