"""``multisph export``: a run's frames for other tools.

Formats (``--format``):

* ``ply``: one binary little-endian PLY per frame (Blender, Houdini, MeshLab, CloudCompare) with
  x, y, z and every point field as vertex properties (vectors as ``NAME_x``, ``NAME_y``,
  ``NAME_z``).
* ``vtkhdf``: the whole series in one VTKHDF 2 file (PolyData with a ``Steps`` group), which
  ParaView and VTK (9.3 and later) read as a time series; better for large runs than a folder
  of .vtp files.
* ``csv``: ``statistics.csv``, one row per frame: ``log.csv``'s columns plus the kinetic,
  potential and total energy and, per material, the particle count, the volume ``N V`` and the
  mean density error (a mixture's phases by their volume fractions: sum_i alpha_k,i).
* ``surface``: the liquid surface of every material of every frame (3D runs), as OBJ or PLY
  (``multisph.post.surface``).
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from multisph.io import read_vtp
from multisph.io._atomic import atomic_open, atomic_path
from multisph.kernels import lattice_volume
from multisph.post.results import ResultsError, RunFrames, load_run, read_log

__all__ = ["FORMATS", "ExportResult", "export_run", "frame_statistics", "write_ply",
           "write_vtkhdf"]

FORMATS = ("ply", "vtkhdf", "csv", "surface")
SURFACE_FORMATS = ("obj", "ply")

_PLY_TYPES = {
    np.dtype(np.int8): "char", np.dtype(np.uint8): "uchar",
    np.dtype(np.int16): "short", np.dtype(np.uint16): "ushort",
    np.dtype(np.int32): "int", np.dtype(np.uint32): "uint",
    np.dtype(np.float32): "float", np.dtype(np.float64): "double",
}


@dataclass
class ExportResult:
    """What :func:`export_run` wrote."""

    format: str
    files: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


# --------------------------------------------------------------------------------- PLY
def _ply_name(name: str) -> str:
    return re.sub(r"\s+", "_", name.strip()) or "field"


def _ply_column(arr: np.ndarray) -> np.ndarray:
    """A column in a type PLY has: bool as uchar, 64-bit integers as 32-bit (or double)."""
    arr = np.asarray(arr)
    if arr.dtype == np.bool_:
        return arr.astype(np.uint8)
    if arr.dtype.kind in "iu" and arr.dtype.itemsize == 8:
        small = np.int32 if arr.dtype.kind == "i" else np.uint32
        info = np.iinfo(small)
        if not arr.size or (arr.min() >= info.min and arr.max() <= info.max):
            return arr.astype(small)
        return arr.astype(np.float64)
    native = arr.dtype.newbyteorder("=")
    if native not in _PLY_TYPES:
        return arr.astype(np.float64)
    return arr.astype(native, copy=False)


def write_ply(path: str | os.PathLike[str], points: np.ndarray,
              fields: dict[str, np.ndarray] | None = None, faces: np.ndarray | None = None,
              comment: str | None = None) -> None:
    """Write a binary little-endian PLY file (atomically).

    ``points`` (N, 2) or (N, 3) become x, y, z (z = 0 in 2D); every entry of ``fields`` is a
    vertex property, (N, k) vectors as ``NAME_x``/``_y``/``_z`` (``NAME_0``... beyond 3).
    ``faces`` (K, 3) adds a face element with ``vertex_indices``.
    """
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points must have shape (N, 2) or (N, 3), got {pts.shape}")
    n = pts.shape[0]
    coord = pts.dtype if pts.dtype in (np.float32, np.float64) else np.dtype(np.float64)
    columns: list[tuple[str, np.ndarray]] = [
        (axis, pts[:, k].astype(coord) if k < pts.shape[1] else np.zeros(n, coord))
        for k, axis in enumerate("xyz")]
    for name, values in (fields or {}).items():
        arr = np.asarray(values)
        if arr.shape[:1] != (n,) or arr.ndim > 2:
            raise ValueError(f"field {name!r} has shape {arr.shape}; expected ({n},) or ({n}, k)")
        base = _ply_name(name)
        if arr.ndim == 1:
            columns.append((base, _ply_column(arr)))
        else:
            names = "xyz" if arr.shape[1] <= 3 else [str(i) for i in range(arr.shape[1])]
            columns += [(f"{base}_{c}", _ply_column(arr[:, i])) for i, c in enumerate(names)
                        if i < arr.shape[1]]
    vertex_dtype = np.dtype([(name, col.dtype.newbyteorder("<")) for name, col in columns])
    vertices = np.empty(n, dtype=vertex_dtype)
    for name, col in columns:
        vertices[name] = col
    header = ["ply", "format binary_little_endian 1.0"]
    if comment:
        header += [f"comment {line}" for line in comment.splitlines()]
    header.append(f"element vertex {n}")
    header += [f"property {_PLY_TYPES[col.dtype.newbyteorder('=')]} {name}"
               for name, col in columns]
    face_block = b""
    if faces is not None:
        tri = np.asarray(faces, dtype=np.int64)
        if tri.ndim != 2 or tri.shape[1] != 3:
            raise ValueError(f"faces must have shape (K, 3), got {tri.shape}")
        if tri.size and (tri.min() < 0 or tri.max() >= n):
            raise ValueError("face indices out of range")
        face_rows = np.empty(len(tri), dtype=[("n", "u1"), ("idx", "<i4", (3,))])
        face_rows["n"] = 3
        face_rows["idx"] = tri
        face_block = face_rows.tobytes()
        header += [f"element face {len(tri)}", "property list uchar int vertex_indices"]
    header.append("end_header")
    with atomic_open(path) as fh:
        fh.write(("\n".join(header) + "\n").encode("ascii"))
        fh.write(vertices.tobytes())
        fh.write(face_block)


# ------------------------------------------------------------------------------ VTKHDF
def _append(group: h5py.Group, name: str, data: np.ndarray) -> None:
    """Append rows to a resizable dataset (created on first use)."""
    data = np.asarray(data)
    if name not in group:
        group.create_dataset(name, data=data, maxshape=(None, *data.shape[1:]),
                             chunks=(max(min(len(data), 65536), 1024), *data.shape[1:]))
        return
    ds = group[name]
    start = ds.shape[0]
    ds.resize(start + len(data), axis=0)
    ds[start:] = data


def write_vtkhdf(path: str | os.PathLike[str],
                 frames: Iterable[tuple[float, np.ndarray, dict[str, np.ndarray]]]) -> int:
    """Write a time series of particle sets as one VTKHDF 2 PolyData file; returns the steps.

    ``frames`` yields ``(time, points (N, 3), fields)``; each step holds one partition with a
    vertex cell per particle. Every step must have the same field names.
    """
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        root = f.create_group("VTKHDF")
        root.attrs["Version"] = np.array([2, 0], dtype=np.int64)
        root.attrs.create("Type", np.bytes_(b"PolyData"))
        root.create_group("CellData")
        root.create_group("FieldData")
        point_data = root.create_group("PointData")
        topo = {name: root.create_group(name)
                for name in ("Vertices", "Lines", "Polygons", "Strips")}
        steps = root.create_group("Steps")
        names: list[str] | None = None
        count = points_before = 0
        for time, points, fields in frames:
            pts = np.asarray(points)
            n = pts.shape[0]
            if names is None:
                names = list(fields)
            elif list(fields) != names:
                raise ValueError(f"frame at t = {time} has fields {list(fields)}, the first had "
                                 f"{names}")
            _append(root, "Points", pts.reshape(n, 3))
            _append(root, "NumberOfPoints", np.array([n], dtype=np.int64))
            for name, group in topo.items():
                cells = n if name == "Vertices" else 0
                _append(group, "NumberOfCells", np.array([cells], dtype=np.int64))
                _append(group, "NumberOfConnectivityIds", np.array([cells], dtype=np.int64))
                _append(group, "Offsets", np.arange(cells + 1, dtype=np.int64))
                _append(group, "Connectivity", np.arange(cells, dtype=np.int64))
            for name in names:
                _append(point_data, name, np.asarray(fields[name]))
            _append(steps, "Values", np.array([time], dtype=np.float64))
            _append(steps, "PartOffsets", np.array([count], dtype=np.int64))
            _append(steps, "NumberOfParts", np.array([1], dtype=np.int64))
            _append(steps, "PointOffsets", np.array([points_before], dtype=np.int64))
            offsets = np.array([[points_before, 0, 0, 0]], dtype=np.int64)
            _append(steps, "CellOffsets", offsets)
            _append(steps, "ConnectivityIdOffsets", offsets)
            offsets_group = steps.require_group("PointDataOffsets")
            for name in names:
                _append(offsets_group, name, np.array([points_before], dtype=np.int64))
            count += 1
            points_before += n
        steps.attrs["NSteps"] = np.int64(count)
    return count


# -------------------------------------------------------------------------- statistics
def _mass_model(run: RunFrames):
    """(rest densities per material, particle volume, gravity) from the scene, or None."""
    s = run.settings
    try:
        sim = s["simulation"]  # type: ignore[index]
        radius = float(sim["particle_radius"])
        volume = lattice_volume(2.0 * radius, float(sim["support_factor"]) * radius,
                                str(sim["kernel"]), int(sim["dimension"]))
        rest = np.array([float(m["density"]) for m in s["materials"]])  # type: ignore[index]
        gravity = np.asarray(sim["gravity"], dtype=np.float64)
    except (TypeError, KeyError, ValueError):
        return None
    return rest, volume, gravity


def frame_statistics(run: RunFrames) -> tuple[list[str], list[list[float]]]:
    """Per-frame statistics (header, rows): ``log.csv`` joined with energies and phases."""
    log = read_log(run.run_dir)
    by_frame = {}
    if log.get("frame") is not None:
        by_frame = {int(f): i for i, f in enumerate(log["frame"]) if math.isfinite(f)}
    log_columns = [c for c in log if c not in ("frame", "time")]
    model = _mass_model(run)
    names = run.material_names
    header = ["frame", "time", *log_columns]
    if model is not None:
        header += ["kinetic_energy", "potential_energy", "total_energy"]
        for name in names:
            safe = re.sub(r"[^A-Za-z0-9_]+", "_", name)
            header += [f"particles_{safe}", f"volume_{safe}", f"mean_density_error_{safe}"]
    rows = []
    for frame in run.frames:
        row = [float(frame.index), frame.time]
        i = by_frame.get(frame.index)
        row += [float(log[c][i]) if i is not None else math.nan for c in log_columns]
        if model is not None:
            rest, volume, gravity = model
            points, fields = run.read(frame)
            material = np.asarray(fields.get("material", np.zeros(len(points), int)), int)
            mass = rest[np.clip(material, 0, len(rest) - 1)] * volume
            # a mixture's phases by volume (sum_i alpha_k,i V), not by the particles' labels
            # (the phase of largest fraction, which jumps as fractions cross one half)
            fractions = fields.get("volume_fraction")
            if fractions is not None and (np.ndim(fractions) != 2
                                          or np.shape(fractions)[1] != len(names)):
                fractions = None
            if fractions is not None:
                fractions = np.asarray(fractions, np.float64)
                mass = volume * (fractions @ rest)
            velocity = np.asarray(fields.get("velocity", np.zeros_like(points)), np.float64)
            kinetic = 0.5 * float(np.sum(mass * np.sum(velocity**2, axis=1)))
            potential = -float(np.sum(mass * (points.astype(np.float64) @ gravity[:run.dim])))
            row += [kinetic, potential, kinetic + potential]
            density = fields.get("density")
            for code in range(len(names)):
                mine = material == code
                count = float(mine.sum()) if fractions is None else float(
                    np.sum(fractions[:, code]))
                error = math.nan
                if density is not None and mine.any():
                    error = float(np.mean(np.abs(density[mine] / rest[code] - 1.0)))
                row += [count, count * volume, error]
        rows.append(row)
    return header, rows


def _write_csv(path: Path, header: list[str], rows: list[list[float]]) -> None:
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerow(header)
    for row in rows:
        writer.writerow(["" if math.isnan(v) else
                         (str(int(v)) if v.is_integer() and abs(v) < 2**53 else repr(v))
                         for v in row])
    with atomic_open(path) as fh:
        fh.write(buffer.getvalue().encode("utf-8"))


# --------------------------------------------------------------------------------- API
def export_run(run_dir: str | Path, fmt: str, out: str | Path | None = None, *, every: int = 1,
               surface_format: str = "obj") -> ExportResult:
    """Export the run in ``run_dir`` as ``fmt`` (one of :data:`FORMATS`) into ``out``.

    ``out`` defaults to ``<run_dir>/export``. PLY frames go to ``out/ply/frame_NNNNN.ply``,
    surfaces to ``out/surface/frame_NNNNN_<material>.obj|ply``, the VTKHDF series to
    ``out/<name>.vtkhdf`` and the statistics to ``out/statistics.csv``.
    """
    if fmt not in FORMATS:
        raise ResultsError(f"unknown export format {fmt!r}; allowed: {', '.join(FORMATS)}")
    if surface_format not in SURFACE_FORMATS:
        raise ResultsError(f"unknown surface format {surface_format!r}; allowed: "
                           + ", ".join(SURFACE_FORMATS))
    if every < 1:
        raise ResultsError(f"every must be at least 1, got {every}")
    run = load_run(run_dir)
    out = Path(out) if out is not None else run.run_dir / "export"
    frames = run.frames[::every]
    if frames[-1] is not run.frames[-1]:
        frames.append(run.frames[-1])
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultsError(f"cannot create {out}: {exc.strerror or exc}") from None
    result = ExportResult(format=fmt)
    if fmt == "ply":
        (out / "ply").mkdir(exist_ok=True)
        for frame in frames:
            points, fields = run.read(frame)
            path = out / "ply" / f"frame_{frame.index:05d}.ply"
            write_ply(path, points, fields,
                      comment=f"multisph {run.name} frame {frame.index} time {frame.time!r}")
            result.files.append(path)
            moving = run.run_dir / "bodies" / f"boundary_{frame.index:05d}.vtp"
            if moving.is_file():  # scenes with bodies: the boundary particles of the frame
                b_points, b_fields = read_vtp(moving)
                b_path = out / "ply" / f"boundary_{frame.index:05d}.ply"
                write_ply(b_path, b_points, b_fields, comment=f"multisph {run.name} boundary "
                          f"frame {frame.index} time {frame.time!r}")
                result.files.append(b_path)
    elif fmt == "vtkhdf":
        path = out / f"{run.stem}.vtkhdf"

        def series():
            for frame in frames:
                try:
                    points, fields = read_vtp(frame.path)  # 3 components, as ParaView wants
                except (OSError, ValueError) as exc:
                    raise ResultsError(f"cannot read frame {frame.path}: {exc}") from None
                yield frame.time, points, fields

        write_vtkhdf(path, series())
        result.files.append(path)
    elif fmt == "csv":
        header, rows = frame_statistics(run)
        path = out / "statistics.csv"
        _write_csv(path, header, rows)
        result.files.append(path)
        if run.settings is None:
            result.notes.append("no checkpoint records the scene: energies and per-material "
                                "volumes are left out")
    else:
        result.files += _export_surfaces(run, frames, out / "surface", surface_format)
    return result


def _export_surfaces(run: RunFrames, frames, directory: Path, surface_format: str) -> list[Path]:
    from multisph.post.surface import reconstruct_surfaces, write_obj

    if run.dim != 3:
        raise ResultsError("surface reconstruction is for 3D runs; this run is 2D")
    radius = run.particle_radius
    if radius is None:
        raise ResultsError(f"{run.run_dir} has no checkpoint recording the particle radius, "
                           "which the surface reconstruction needs")
    directory.mkdir(exist_ok=True)
    names = run.material_names
    files = []
    for frame in frames:
        points, fields = run.read(frame)
        for code, mesh in reconstruct_surfaces(points, fields.get("material"), radius).items():
            label = names[code] if code < len(names) else f"material{code}"
            label = re.sub(r"[^A-Za-z0-9_.-]+", "_", label)
            path = directory / f"frame_{frame.index:05d}_{label}.{surface_format}"
            if surface_format == "obj":
                write_obj(path, mesh, name=label)
            else:
                normals = {axis: mesh.normals[:, k] for k, axis in enumerate(("nx", "ny", "nz"))}
                write_ply(path, mesh.vertices, normals, faces=mesh.faces,
                          comment=f"multisph {run.name} surface of {label} at t = {frame.time!r}")
            files.append(path)
    return files
