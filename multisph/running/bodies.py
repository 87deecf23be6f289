"""What a run writes about its moving bodies (:mod:`multisph.bodies`)::

    <out>/bodies.csv                  one row per body and frame: pose, velocities, forces
    <out>/bodies/boundary.pvd         ParaView time series of the boundary particles
    <out>/bodies/boundary_00000.vtp   the boundary particles of each frame (static and moving;
                                      the surface points of volume-map entries, volume 0)

Written only by scenes with kinematic or dynamic bodies; a resumed run keeps the rows and
files of the frames before the checkpoint's, like the fluid's frames and log.
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

from multisph.bodies.layer import BODY_COLUMNS
from multisph.io._atomic import atomic_open
from multisph.io.vtk import PvdIndex, write_vtp

BOUNDARY_FRAME = re.compile(r"^boundary_(\d+)\.vtp$")
COLUMNS = ["frame", *BODY_COLUMNS]


class BodyOutput:
    """bodies.csv and the boundary frames of one run folder."""

    def __init__(self, out_dir: Path, sim) -> None:
        self.sim = sim
        self.enabled = sim.bodies.moving
        self.csv_path = out_dir / "bodies.csv"
        self.dir = out_dir / "bodies"
        self.pvd = PvdIndex(self.dir / "boundary.pvd")

    def stale(self) -> list[Path]:
        """Files of an earlier run in the folder that a fresh run replaces."""
        found = [self.csv_path, self.pvd.path]
        if self.dir.is_dir():
            found += [p for p in self.dir.iterdir() if BOUNDARY_FRAME.match(p.name)]
        return [p for p in found if p.is_file()]

    def start(self) -> None:
        if not self.enabled:
            return
        self.dir.mkdir(exist_ok=True)
        with open(self.csv_path, "w", newline="", encoding="utf-8") as fh:
            csv.writer(fh).writerow(COLUMNS)

    def write(self, index: int, time: float) -> None:
        """The bodies' rows and the boundary particles of frame ``index``."""
        if not self.enabled:
            return
        sim = self.sim
        b = sim.boundary_for_output()
        name = f"boundary_{index:05d}.vtp"
        write_vtp(self.dir / name, b.position, {"velocity": b.velocity, "entry": b.entry,
                                                "volume": b.volume})
        self.pvd.add(time, name)
        with open(self.csv_path, "a", newline="", encoding="utf-8") as fh:
            csv.writer(fh).writerows([index, *row] for row in sim.bodies.rows(time))

    def resume(self, frame_index: int) -> None:
        """Keep what the frames before ``frame_index`` wrote."""
        if not self.enabled:
            return
        self.dir.mkdir(exist_ok=True)
        if self.pvd.path.is_file():
            try:
                self.pvd = PvdIndex.load(self.pvd.path)
            except Exception:  # an unreadable index: start a new one
                self.pvd = PvdIndex(self.pvd.path)
        self.pvd.retain(lambda rel: bool(m := BOUNDARY_FRAME.match(rel))
                        and int(m.group(1)) < frame_index)
        for p in self.dir.iterdir():
            m = BOUNDARY_FRAME.match(p.name)
            if m and int(m.group(1)) >= frame_index and p.is_file():
                p.unlink()
        keep_frames(self.csv_path, COLUMNS, frame_index)


def keep_frames(path: Path, header: list[str], frame_index: int) -> None:
    """Rewrite the CSV file ``path`` (first column: the frame number) with its rows of the
    frames before ``frame_index`` only (a torn last line of an interrupted write is dropped),
    atomically."""
    rows: list[list[str]] = []
    if path.is_file():
        with open(path, newline="", encoding="utf-8") as fh:
            for row in list(csv.reader(fh))[1:]:
                try:
                    if row and int(row[0]) < frame_index:
                        rows.append(row)
                except ValueError:
                    continue  # a torn line from an interrupted write
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerow(header)
    writer.writerows(rows)
    with atomic_open(path) as fh:
        fh.write(buffer.getvalue().encode("utf-8"))
