"""Scene description: loading from TOML or a dict, validation, and building the particles.

Every error names the file, the key, the offending value and what is allowed, e.g.::

    dam.toml: [pressure] solver = 'sph': allowed values are 'dfsph', 'iisph', 'wcsph'
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from multisph.fields import ParticleField
from multisph.kernels import lattice_volume
from multisph.scene.build import block_counts, block_region, build_fluid, lattice_count
from multisph.scene.keys import MAX_PARTICLES, MAX_SCENE_BYTES
from multisph.scene.methods import particle_fields
from multisph.scene.validate import box_faces, validate
from multisph.scene.validator import SceneError

# the scene's names, also those of its parts (keys, validator, validate, build)
__all__ = ["MAX_PARTICLES", "Scene", "SceneError", "block_region", "box_faces", "build_fluid",
           "lattice_count", "validate"]


@dataclass
class Scene:
    """A validated scene. Build with :meth:`from_toml` or :meth:`from_dict`."""

    settings: dict[str, Any]
    source: str = "<dict>"
    base_dir: Path = Path(".")

    def __post_init__(self) -> None:
        """Refuse a scene whose every fluid particle lies inside solid obstacles (they are left
        out when the fluid is built, so nothing would be left to simulate)."""
        # fluid particles left out inside solid obstacles, per entry (obstacle_warnings)
        self.obstacle_removed: dict[int, int] = {}
        # what the command line changed (Scene.from_toml's max_particles), for the user
        self.notes: list[str] = []
        if not any(b["type"] in ("box_obstacle", "sphere") for b in self.settings["boundaries"]):
            return
        fluid = build_fluid(self)
        self.obstacle_removed = fluid["removed_by_obstacle"]
        if len(fluid["position"]) == 0:
            where = ", ".join(f"[[boundaries]] #{number}"
                              for number in fluid["removed_by_obstacle"])
            raise SceneError(f"{self.source}: the scene has no fluid particles: every particle "
                             f"of the [[fluid_blocks]] lies inside {where} (solid) or within "
                             "half a spacing of it; move the blocks or the obstacles")

    @classmethod
    def from_toml(cls, path: str | Path, settings: list[str] | tuple = (),
                  max_particles: int | None = None) -> Scene:
        """The scene of a TOML file; ``settings``: ``KEY=VALUE`` changes (``--set``) and
        ``max_particles``: coarsened to at most that many fluid particles
        (:mod:`multisph.scene.overrides`; the change is in :attr:`notes`)."""
        data, path = cls._read_toml(path)
        notes = []
        if settings:
            from multisph.scene.overrides import apply_settings

            data = apply_settings(data, list(settings), str(path))
        if max_particles is not None:
            from multisph.scene.overrides import coarsen

            data, note = coarsen(data, str(path), path.parent, max_particles)
            if note:
                notes.append(note)
        scene = cls.from_dict(data, source=str(path), base_dir=path.parent)
        scene.notes = notes
        return scene

    @staticmethod
    def _read_toml(path: str | Path) -> tuple[dict, Path]:
        path = Path(path)
        try:
            with open(path, "rb") as fh:
                raw = fh.read(MAX_SCENE_BYTES + 1)
        except OSError as exc:
            raise SceneError(f"{path}: cannot read the scene file "
                             f"({exc.strerror or exc})") from None
        if len(raw) > MAX_SCENE_BYTES:
            raise SceneError(f"{path}: the scene file is larger than {MAX_SCENE_BYTES >> 20} MiB; "
                             "a scene is a short TOML text file")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            line = raw.count(b"\n", 0, exc.start) + 1
            column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
            raise SceneError(f"{path}: line {line}, column {column}: byte "
                             f"0x{raw[exc.start]:02x} is not UTF-8 text; save the scene file "
                             "as UTF-8") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            where = f"(at the end of the file, line {text.count(chr(10)) + 1})"
            raise SceneError(f"{path}: not valid TOML: "
                             f"{str(exc).replace('(at end of document)', where)}") from None
        return data, path

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>", base_dir: str | Path = ".") -> Scene:
        from multisph.scene.overrides import active_settings, apply_settings

        changes = active_settings()  # multisph validate --set
        if changes:
            data = apply_settings(data, list(changes), source)
        return cls(validate(data, source), source, Path(base_dir))

    # Convenience accessors -------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.settings["name"]

    @property
    def dim(self) -> int:
        return self.settings["simulation"]["dimension"]

    @property
    def material_names(self) -> list[str]:
        """The ``[[materials]]`` names, in the order of the particles' ``material`` ids."""
        return [m["name"] for m in self.settings["materials"]]

    @property
    def dtype(self):
        return np.float32 if self.settings["simulation"]["precision"] == "float32" else np.float64

    @property
    def spacing(self) -> float:
        return 2.0 * self.settings["simulation"]["particle_radius"]

    @property
    def particle_volume(self) -> float:
        """The volume V of every fluid particle (m = rho0 V), see ``lattice_volume``."""
        sim = self.settings["simulation"]
        return lattice_volume(self.spacing, sim["support_factor"] * sim["particle_radius"],
                              sim["kernel"], self.dim)

    def particle_fields(self) -> tuple[ParticleField, ...]:
        """The per-particle arrays the scene's methods add to the particle state."""
        return particle_fields(self.settings)

    def fluid_particles(self) -> dict[str, np.ndarray]:
        """Positions, velocities and per-particle material data of every fluid block."""
        return build_fluid(self)

    def warnings(self) -> list[str]:
        """Everything a run should warn about before it starts: :meth:`lattice_warnings` and
        :meth:`unused_warnings`."""
        return (self.lattice_warnings() + self.unused_warnings() + self.container_warnings()
                + self.obstacle_warnings())

    def obstacle_warnings(self) -> list[str]:
        """Fluid particles of the blocks that lay inside a solid boundary entry (or within
        half a spacing of it) and were left out, per entry."""
        return [f"{self.source}: {count} fluid particles of the blocks lay inside "
                f"[[boundaries]] #{number} ({self.settings['boundaries'][number - 1]['type']}) "
                "or within half a spacing of it and were left out"
                for number, count in self.obstacle_removed.items()]

    def container_warnings(self) -> list[str]:
        """Fluid blocks not inside any box container of the scene: their particles start
        outside the walls and fall away (or through them). Scenes without a box container,
        or with a mesh (whose inside is not checked), get none."""
        kinds = {b["type"] for b in self.settings["boundaries"]}
        if "box" not in kinds or "mesh" in kinds:
            return []
        boxes = [(np.asarray(b["min"]), np.asarray(b["max"]))
                 for b in self.settings["boundaries"] if b["type"] == "box"]
        tol = 1e-9 * max(1.0, *(float(np.max(np.abs(x))) for box in boxes for x in box))
        notes = []
        for i, block in enumerate(self.settings["fluid_blocks"], 1):
            lo, hi = np.asarray(block["min"]), np.asarray(block["max"])
            if not any((lo >= a - tol).all() and (hi <= b + tol).all() for a, b in boxes):
                notes.append(f"{self.source}: [[fluid_blocks]] #{i} (min = {block['min']}, max "
                             f"= {block['max']}) is not inside any [[boundaries]] box "
                             "container: its particles outside the walls leave the tank")
        return notes

    def unused_warnings(self) -> list[str]:
        """Material coefficients that no method of the scene reads: a tension or adhesion
        coefficient while its method is "none", or tension on [[interfaces]] without an
        [interfacial_tension] method. They are accepted (a scene may switch a method off), but
        silently ignoring them would look like a model that does nothing."""
        notes = []
        if self.settings["surface_tension"]["method"] == "none":
            for key in ("surface_tension", "adhesion"):
                used = [m["name"] for m in self.settings["materials"] if m[key] > 0.0]
                if used:
                    notes.append(
                        f"{self.source}: [[materials]] {', '.join(map(repr, used))} set "
                        f"{key!r} > 0, but [surface_tension] method is 'none', so it is not "
                        "used. Set [surface_tension] method = 'akinci2013' to apply it")
        if (self.settings["interfacial_tension"]["method"] == "none"
                and any(e["tension"] > 0.0 for e in self.settings["interfaces"])):
            notes.append(
                f"{self.source}: [[interfaces]] set 'tension' > 0, but [interfacial_tension] "
                "method is 'none', so it is not used. Set [interfacial_tension] method = "
                "'morris2000' to apply it")
        return notes + self._unused_section_keys()

    def _unused_section_keys(self) -> list[str]:
        """Keys set to something other than their default that the selected methods do not
        read: wall conditions without a viscosity that has walls, an ambient temperature
        without an exchange, a mixture held still."""
        s, notes = self.settings, []
        viscosity = s["viscosity"]["method"]
        if viscosity not in ("morris1997", "weiler2018"):
            walls = [f"#{i}" for i, b in enumerate(s["boundaries"], 1)
                     if b.get("wall") == "no_slip"
                     or "no_slip" in (b.get("wall_faces") or {}).values()]
            if walls:
                notes.append(
                    f"{self.source}: [[boundaries]] {', '.join(walls)} set 'wall' or "
                    f"'wall_faces' to 'no_slip', but [viscosity] method is {viscosity!r}, which "
                    "has no wall condition (fluids slip along every wall), so it is not used. "
                    "Set [viscosity] method = 'morris1997' or 'weiler2018' to apply it")
            if s["viscosity"]["boundary"] != "free_slip":
                notes.append(
                    f"{self.source}: [viscosity] boundary = {s['viscosity']['boundary']!r}, but "
                    f"[viscosity] method is {viscosity!r}, which has no wall condition, so it is "
                    "not used. Set method = 'morris1997' or 'weiler2018' to apply it")
        heat = s.get("heat", {})
        from multisph.scalars.cleary1999 import Cleary1999Heat

        ambient_default = Cleary1999Heat.scene_keys["ambient_temperature"][1]
        if (heat.get("method", "none") != "none" and heat.get("ambient_coefficient", 0.0) == 0.0
                and heat.get("ambient_temperature", ambient_default) != ambient_default):
            notes.append(
                f"{self.source}: [heat] ambient_temperature = {heat['ambient_temperature']:g}, "
                "but ambient_coefficient is 0, so there is no ambient exchange and it is not "
                "used. Set ambient_coefficient > 0 (1/s) to apply it")
        mixture = s.get("mixture", {}).get("model", "none")
        if mixture != "none" and not s["simulation"]["flow"]:
            notes.append(
                f"{self.source}: [simulation] flow = false holds the particles still and runs "
                f"only the scalar transport, so [mixture] model = {mixture!r} (its drift and "
                "its fractions' transport) does not run. Set flow = true to apply it")
        return notes

    def lattice_warnings(self) -> list[str]:
        """Blocks that touch face to face but whose lattices do not continue each other.

        A block is filled with whole spacings from its ``min``; if it is not a whole number of
        spacings long, the particle rows either side of a shared face are more (or less) than
        one spacing apart: a gap (or overlap) that starts the fluid off rest density.
        """
        d = self.spacing
        blocks = [(i, b) for i, b in enumerate(self.settings["fluid_blocks"], 1)
                  if not b["paint"]]
        notes = []
        for i, a in blocks:
            counts = block_counts(a, d)
            for j, b in blocks:
                for k in range(self.dim):
                    if abs(a["max"][k] - b["min"][k]) > 1e-9 * max(1.0, abs(a["max"][k])):
                        continue
                    if any(a["max"][m] <= b["min"][m] or b["max"][m] <= a["min"][m]
                           for m in range(self.dim) if m != k):
                        continue
                    last_a = a["min"][k] + (counts[k] - 0.5) * d
                    first_b = b["min"][k] + 0.5 * d
                    rows = (first_b - last_a) / d
                    if abs(rows - 1.0) > 1e-6:
                        length = (a["max"][k] - a["min"][k]) / d
                        notes.append(
                            f"{self.source}: [[fluid_blocks]] #{i} and #{j} meet at axis {k} = "
                            f"{a['max'][k]:g}, but #{i} is {length:.4g} spacings long: their "
                            f"particle rows there are {rows:.3g} spacings apart (1 expected). "
                            "Make block lengths whole spacings, or paint one block into the "
                            "other (paint = true)")
        return notes

    def fluid_count(self) -> int:
        return int(build_fluid(self)["position"].shape[0])
