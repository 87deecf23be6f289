"""Scene description: loading from TOML or a dict, validation, and building the particles.

Every error names the file, the key, the offending value and what is allowed, e.g.::

    dam.toml: [pressure] solver = 'sph': allowed values are 'dfsph', 'iisph', 'wcsph'
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from multisph.kernels import lattice_volume


class SceneError(ValueError):
    """A scene that cannot be run; the message says where and why."""


# Each key: (kind, default, constraint). kind in: int, float, bool, str, vector, bools, choice.
_REQUIRED = object()

SIMULATION_KEYS = {
    "dimension": ("choice", _REQUIRED, (2, 3)),
    "particle_radius": ("float", _REQUIRED, "positive"),
    "kernel": ("choice", "cubic_spline", ("cubic_spline", "wendland_c2")),
    "support_factor": ("float", 4.0, (2.0, 8.0)),
    "precision": ("choice", "float64", ("float32", "float64")),
    "end_time": ("float", 1.0, "positive"),
    "gravity": ("vector", None, None),
    "domain_min": ("vector", None, None),
    "domain_max": ("vector", None, None),
    "periodic": ("bools", None, None),
    "sort_interval": ("int", 20, (1, 1_000_000)),
    "max_speed": ("float", None, "positive"),
}
TIME_KEYS = {
    "mode": ("choice", "cfl", ("cfl", "fixed")),
    "cfl_factor": ("float", 1.0, "positive"),
    "min_dt": ("float", 1e-6, "positive"),
    "max_dt": ("float", 0.005, "positive"),
    "dt": ("float", None, "positive"),
    # mode cfl: during the first sqrt(2 H / g) the speed of the CFL condition is at least
    # this multiple of 2 sqrt(g H), H the initial fluid's height (Simulation.choose_time_step);
    # 0: off
    "startup_speed": ("float", 1.0, (0.0, 10.0)),
}
PRESSURE_COMMON = {
    "solver": ("choice", "dfsph", ("dfsph", "iisph", "wcsph")),
    "clamp_negative": ("bool", True, None),
}
PRESSURE_KEYS = {
    "dfsph": {
        "min_iterations": ("int", 2, (0, 10_000)),
        "max_iterations": ("int", 100, (1, 10_000)),
        "max_density_error": ("float", 0.05, "positive"),
        "max_divergence_error": ("float", 0.1, "positive"),
        "divergence_solver": ("bool", True, None),
        "warm_start": ("bool", True, None),
        "relaxation": ("float", 1.0, (0.05, 1.0)),
    },
    "iisph": {
        "min_iterations": ("int", 2, (0, 10_000)),
        "max_iterations": ("int", 100, (1, 10_000)),
        "max_density_error": ("float", 0.05, "positive"),  # mean compression, percent
        "warm_start": ("bool", True, None),
        "relaxation": ("float", 0.5, (0.05, 1.0)),  # omega of the relaxed Jacobi iteration
    },
    "wcsph": {
        "stiffness": ("float", None, "positive"),  # default 50000 Pa unless sound_speed is set
        "sound_speed": ("float", None, "positive"),
        "exponent": ("float", 7.0, "positive"),
        "background_pressure": ("float", 0.0, "non-negative"),
    },
}
VISCOSITY_KEYS = {
    "method": ("choice", "none", ("none", "xsph", "morris1997")),
    "boundary": ("choice", "free_slip", ("free_slip", "no_slip")),
    "xsph_factor": ("float", 0.05, (0.0, 1.0)),
}
BOUNDARY_HANDLING_KEYS = {
    "method": ("choice", "akinci2012", ("akinci2012",)),
    # the boundary particles' pressure in the fluid's pressure force: Akinci et al. 2012's
    # term alone (wall rows at about twice the hydrostatic pressure), or with the wall pressure
    # of Adami, Hu & Adams 2012 (eq. 27) mirrored into it (multisph.boundary.adami2012)
    "pressure": ("choice", "akinci2012", ("akinci2012", "adami2012")),
}
SHIFTING_KEYS = {
    "method": ("choice", "none", ("none", "lind2012")),
    "coefficient": ("float", 2.0, "positive"),  # A of D = A h |v| dt (Lind et al. 2012)
    "max_shift": ("float", 0.1, (0.0, 0.5)),  # per step, in particle diameters
    "free_surface_threshold": ("float", 0.95, (0.0, 1.0)),  # rho / rho0 below: not shifted
    "velocity_correction": ("bool", True, None),
}
MULTIPHASE_KEYS = {
    "formulation": ("choice", "density_contrast", ("density_contrast", "standard")),
    # the pair pressure of density contrast: p_i + p_j (Solenthaler & Pajarola 2008, eq. 6) or
    # the density-weighted average of Hu & Adams 2006 (eq. 9)
    "interface_pressure": ("choice", "solenthaler2008", ("solenthaler2008", "hu_adams2006")),
}
OUTPUT_KEYS = {
    "fps": ("float", 25.0, "positive"),
    "checkpoint_every": ("int", 1, (1, 1_000_000)),
    "keep_checkpoints": ("int", 2, (1, 1_000_000)),
    "picture": ("bool", True, None),
    "picture_field": ("choice", "speed", ("speed", "density", "pressure", "material")),
}
MATERIAL_KEYS = {
    "name": ("str", _REQUIRED, None),
    "density": ("float", _REQUIRED, "positive"),
    "viscosity": ("float", 0.0, "non-negative"),
    # tension against empty space, used by [surface_tension] method: for akinci2013 this is
    # the paper's gamma (not calibrated in N/m; its effect depends on the resolution)
    "surface_tension": ("float", 0.0, "non-negative"),
    # adhesion to walls, used by [surface_tension] method = "akinci2013": the paper's beta
    "adhesion": ("float", 0.0, "non-negative"),
    "color": ("color", None, None),  # [r, g, b] in 0..1 for pictures
}
SURFACE_TENSION_KEYS = {"method": ("choice", "none", ("none", "akinci2013"))}
INTERFACIAL_TENSION_KEYS = {"method": ("choice", "none", ("none", "morris2000"))}
INTERFACE_KEYS = {
    "materials": ("names", _REQUIRED, 2),
    "tension": ("float", _REQUIRED, "non-negative"),  # N/m
}
BLOCK_KEYS = {
    "material": ("str", _REQUIRED, None),
    "min": ("vector", _REQUIRED, None),
    "max": ("vector", _REQUIRED, None),
    "velocity": ("vector", None, None),
    "velocity_field": ("choice", "uniform", ("uniform", "taylor_green")),
    "amplitude": ("float", 1.0, None),
    "wavelength": ("float", 1.0, "positive"),
    # the region inside min/max: the whole box, or the sphere (circle) inscribed in it
    "shape": ("choice", "box", ("box", "sphere")),
    # [amplitude, wavelength]: the lower face (axis 1) becomes
    # min[1] + amplitude sin(2 pi (x - min[0]) / wavelength), x along axis 0
    "lower_face_wave": ("pair", None, None),
    # paint: relabel the particles of earlier blocks inside the region instead of adding new
    # ones (a blob or layer inside a filled tank, on the same lattice)
    "paint": ("bool", False, None),
    # random displacement of each lattice site, uniform in [-jitter, jitter] spacings per axis
    # (a disordered start, e.g. for a periodic flow whose strain would align lattice rows);
    # ``seed`` makes it reproducible
    "jitter": ("float", 0.0, (0.0, 0.5)),
    "seed": ("int", 0, (0, 2**31 - 1)),
}
BOUNDARY_KEYS = {
    "box": {"min": ("vector", _REQUIRED, None), "max": ("vector", _REQUIRED, None)},
    "box_obstacle": {"min": ("vector", _REQUIRED, None), "max": ("vector", _REQUIRED, None)},
    "sphere": {"center": ("vector", _REQUIRED, None), "radius": ("float", _REQUIRED, "positive")},
    "mesh": {
        "file": ("str", _REQUIRED, None),
        "scale": ("vector", None, None),
        "translation": ("vector", None, None),
    },
}
EMITTER_KEYS = {
    "material": ("str", _REQUIRED, None),
    "position": ("vector", _REQUIRED, None),  # centre of the emitting rectangle (3D) or line
    "direction": ("vector", None, None),  # default +x; the rows move along it
    "velocity": ("float", _REQUIRED, "positive"),  # speed of the emitted particles, m/s
    "width": ("int", _REQUIRED, (1, 100_000)),  # particles across
    "height": ("int", 1, (1, 100_000)),  # particles across the second axis (3D)
    "start_time": ("float", 0.0, "non-negative"),
    "end_time": ("float", None, "positive"),
    "max_particles": ("int", None, (1, 2**31 - 1)),  # new particles (not the reused ones)
    # "box" (SPlisHSPlasH type 0) or "circle" (type 1: a disc of diameter width, 3D)
    "shape": ("choice", "box", ("box", "circle")),
    # particles of the material outside this box are reused by the emitter (SPlisHSPlasH's
    # emitterReuseParticles with emitterBoxMin / emitterBoxMax)
    "reuse_box_min": ("vector", None, None),
    "reuse_box_max": ("vector", None, None),
    # boundary particles on a cup around the emitter, open in the emit direction
    # (SPlisHSPlasH's EmitterBox.obj / EmitterCylinder.obj)
    "walls": ("bool", False, None),
}
BOUNDARY_COMMON = {
    "type": ("choice", _REQUIRED, ("box", "box_obstacle", "sphere", "mesh")),
    "layers": ("int", None, (1, 8)),  # default: 2 for boxes (lattice walls), 1 otherwise
    "volume": ("choice", "auto", ("auto", "akinci2012", "lattice")),
}
SECTIONS = ("name", "simulation", "time", "pressure", "viscosity", "shifting",
            "boundary_handling",
            "multiphase", "surface_tension", "interfacial_tension", "materials", "interfaces",
            "fluid_blocks", "emitters", "boundaries", "output")


def _fmt(value) -> str:
    return repr(value)


class _Validator:
    def __init__(self, source: str, dim: int | None = None) -> None:
        self.source = source
        self.dim = dim

    def fail(self, where: str, key: str, value, allowed: str):
        raise SceneError(f"{self.source}: {where} {key} = {_fmt(value)}: {allowed}")

    def section(self, where: str, table, keys: dict) -> dict:
        if not isinstance(table, dict):
            raise SceneError(f"{self.source}: {where} must be a table, got {_fmt(table)}")
        for key in table:
            if key not in keys:
                allowed = ", ".join(sorted(keys))
                self.fail(where, key, table[key], f"unknown key; allowed keys are {allowed}")
        out = {}
        for key, (kind, default, constraint) in keys.items():
            if key not in table:
                if default is _REQUIRED:
                    raise SceneError(f"{self.source}: {where} {key} is missing (required)")
                out[key] = copy.deepcopy(default)
                continue
            out[key] = self.value(where, key, table[key], kind, constraint)
        return out

    def value(self, where, key, value, kind, constraint):
        if kind == "choice":
            if value not in constraint or isinstance(value, bool):
                allowed = ", ".join(_fmt(c) for c in constraint)
                self.fail(where, key, value, f"allowed values are {allowed}")
            return value
        if kind == "bool":
            if not isinstance(value, bool):
                self.fail(where, key, value, "must be true or false")
            return value
        if kind == "str":
            if not isinstance(value, str) or not value:
                self.fail(where, key, value, "must be a non-empty string")
            return value
        if kind in ("int", "float"):
            ok = isinstance(value, int) if kind == "int" else isinstance(value, int | float)
            if not ok or isinstance(value, bool) or not math.isfinite(value):
                noun = "integer" if kind == "int" else "number"
                self.fail(where, key, value, f"must be a finite {noun}")
            value = int(value) if kind == "int" else float(value)
            if constraint == "positive" and value <= 0:
                self.fail(where, key, value, "must be greater than 0")
            if constraint == "non-negative" and value < 0:
                self.fail(where, key, value, "must be 0 or greater")
            if isinstance(constraint, tuple) and not constraint[0] <= value <= constraint[1]:
                self.fail(where, key, value, f"must lie in [{constraint[0]}, {constraint[1]}]")
            return value
        if kind == "vector":
            dim = self.dim
            if (not isinstance(value, list) or len(value) != dim or
                    not all(isinstance(v, int | float) and not isinstance(v, bool)
                            and math.isfinite(v) for v in value)):
                self.fail(where, key, value, f"must be a list of {dim} finite numbers")
            return [float(v) for v in value]
        if kind == "pair":
            if (not isinstance(value, list) or len(value) != 2
                    or not all(isinstance(v, int | float) and not isinstance(v, bool)
                               and math.isfinite(v) for v in value) or value[1] <= 0):
                self.fail(where, key, value,
                          "must be [amplitude, wavelength] with a positive wavelength")
            return [float(v) for v in value]
        if kind == "names":
            if (not isinstance(value, list) or len(value) != constraint
                    or not all(isinstance(v, str) and v for v in value)):
                self.fail(where, key, value, f"must be a list of {constraint} material names")
            return list(value)
        if kind == "color":
            if (not isinstance(value, list) or len(value) != 3
                    or not all(isinstance(v, int | float) and not isinstance(v, bool)
                               and 0.0 <= v <= 1.0 for v in value)):
                self.fail(where, key, value, "must be a list of 3 numbers in [0, 1] (r, g, b)")
            return [float(v) for v in value]
        if kind == "bools":
            if (not isinstance(value, list) or len(value) != self.dim or
                    not all(isinstance(v, bool) for v in value)):
                self.fail(where, key, value, f"must be a list of {self.dim} booleans")
            return value
        raise AssertionError(kind)


@dataclass
class Scene:
    """A validated scene. Build with :meth:`from_toml` or :meth:`from_dict`."""

    settings: dict[str, Any]
    source: str = "<dict>"
    base_dir: Path = Path(".")

    @classmethod
    def from_toml(cls, path: str | Path) -> Scene:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise SceneError(f"{path}: cannot read the scene file ({exc.strerror})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{path}: not valid TOML: {exc}") from None
        return cls.from_dict(data, source=str(path), base_dir=path.parent)

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>", base_dir: str | Path = ".") -> Scene:
        return cls(validate(data, source), source, Path(base_dir))

    # Convenience accessors -------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.settings["name"]

    @property
    def dim(self) -> int:
        return self.settings["simulation"]["dimension"]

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

    def fluid_particles(self) -> dict[str, np.ndarray]:
        """Positions, velocities and per-particle material data of every fluid block."""
        return build_fluid(self)

    def warnings(self) -> list[str]:
        """Everything a run should warn about before it starts: :meth:`lattice_warnings` and
        :meth:`unused_warnings`."""
        return self.lattice_warnings() + self.unused_warnings()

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


def block_counts(block: dict, spacing: float) -> np.ndarray:
    extent = np.asarray(block["max"]) - np.asarray(block["min"])
    return np.floor(extent / spacing + 1e-6).astype(np.int64)


def block_region(block: dict, x: np.ndarray) -> np.ndarray:
    """Which of the points ``x`` lie in the block's region (box or inscribed sphere, with an
    optional wavy lower face)."""
    lo, hi = np.asarray(block["min"]), np.asarray(block["max"])
    inside = np.all((x >= lo) & (x <= hi), axis=1)
    if block["shape"] == "sphere":
        centre, radii = 0.5 * (lo + hi), 0.5 * (hi - lo)
        inside &= np.sum(((x - centre) / radii) ** 2, axis=1) <= 1.0
    if block["lower_face_wave"] is not None:
        amplitude, wavelength = block["lower_face_wave"]
        face = lo[1] + amplitude * np.sin(2.0 * math.pi * (x[:, 0] - lo[0]) / wavelength)
        inside &= x[:, 1] >= face
    return inside


def build_fluid(scene: Scene) -> dict[str, np.ndarray]:
    """Fill every fluid block with a regular lattice at the particle spacing.

    Every particle gets the same volume V (the lattice volume, close to spacing^dim), so its mass
    is rho0 V and all phases share one particle volume (buoyancy then follows from the rest
    densities alone). A block with ``paint = true`` adds no particles: it gives the particles
    already inside its region its material (and velocity, if given).
    """
    s = scene.settings
    d = scene.spacing
    dim = scene.dim
    materials = {m["name"]: (i, m) for i, m in enumerate(s["materials"])}
    position = np.zeros((0, dim))
    velocity = np.zeros((0, dim))
    material = np.zeros(0, dtype=np.int32)
    for block in s["fluid_blocks"]:
        index = materials[block["material"]][0]
        if block["paint"]:
            inside = block_region(block, position)
            material[inside] = index
            if block["velocity"] is not None:
                velocity[inside] = block["velocity"]
            continue
        counts = block_counts(block, d)
        lo = np.asarray(block["min"])
        axes = [lo[k] + (np.arange(counts[k]) + 0.5) * d for k in range(dim)]
        x = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
        if block["shape"] != "box" or block["lower_face_wave"] is not None:
            x = x[block_region(block, x)]
        if block["jitter"] > 0.0:
            rng = np.random.default_rng(block["seed"])
            x = x + rng.uniform(-block["jitter"], block["jitter"], x.shape) * d
        v = np.zeros_like(x)
        if block["velocity"] is not None:
            v[:] = block["velocity"]
        if block["velocity_field"] == "taylor_green":
            u0, k = block["amplitude"], 2.0 * math.pi / block["wavelength"]
            v[:, 0] = -u0 * np.cos(k * x[:, 0]) * np.sin(k * x[:, 1])
            v[:, 1] = u0 * np.sin(k * x[:, 0]) * np.cos(k * x[:, 1])
        position = np.concatenate([position, x])
        velocity = np.concatenate([velocity, v])
        material = np.concatenate([material, np.full(x.shape[0], index, dtype=np.int32)])
    rest = np.array([m["density"] for m in s["materials"]])[material]
    nu = np.array([m["viscosity"] for m in s["materials"]])[material]
    return {
        "position": position,
        "velocity": velocity,
        "material": material,
        "rest_density": rest,
        "kinematic_viscosity": nu,
        "mass": rest * scene.particle_volume,
    }


def _whole_spacings(length: float, spacing: float) -> bool:
    cells = length / spacing
    return abs(cells - round(cells)) <= 1e-6 * max(1.0, cells)


def _array_of_tables(data: dict, key: str, source: str) -> list:
    """``[[key]]`` entries of a scene (none: an empty list)."""
    items = data.get(key, [])
    if not isinstance(items, list):
        raise SceneError(f"{source}: [[{key}]] must be an array of tables")
    return items


def validate(data: dict, source: str) -> dict:
    """Check every key of a scene dict and fill defaults; raise :class:`SceneError`."""
    if not isinstance(data, dict):
        raise SceneError(f"{source}: a scene must be a table of sections")
    for key in data:
        if key not in SECTIONS:
            raise SceneError(f"{source}: unknown section {key!r}; allowed sections are "
                             + ", ".join(SECTIONS))
    v = _Validator(source)
    if "simulation" not in data:
        raise SceneError(f"{source}: [simulation] section is missing (required)")
    sim_table = data["simulation"]
    if isinstance(sim_table, dict) and sim_table.get("dimension") in (2, 3):
        v.dim = sim_table["dimension"]
    out: dict[str, Any] = {"name": data.get("name", Path(source).stem)}
    if not isinstance(out["name"], str):
        v.fail("", "name", out["name"], "must be a string")
    sim = out["simulation"] = v.section("[simulation]", sim_table, SIMULATION_KEYS)
    dim = v.dim = sim["dimension"]
    if sim["gravity"] is None:
        sim["gravity"] = [0.0, -9.81] if dim == 2 else [0.0, -9.81, 0.0]
    if sim["periodic"] is None:
        sim["periodic"] = [False] * dim
    if (sim["domain_min"] is None) != (sim["domain_max"] is None):
        v.fail("[simulation]", "domain_min/domain_max", sim["domain_min"] or sim["domain_max"],
               "give both or neither")
    if sim["domain_min"] is not None:
        for k in range(dim):
            if sim["domain_max"][k] <= sim["domain_min"][k]:
                v.fail("[simulation]", "domain_max", sim["domain_max"],
                       f"must exceed domain_min {sim['domain_min']} on every axis")
    if any(sim["periodic"]) and sim["domain_min"] is None:
        v.fail("[simulation]", "periodic", sim["periodic"],
               "periodic axes need domain_min and domain_max (the period)")
    time = out["time"] = v.section("[time]", data.get("time", {}), TIME_KEYS)
    if time["mode"] == "fixed" and time["dt"] is None:
        raise SceneError(f"{source}: [time] dt is missing (required with mode = 'fixed')")
    if time["min_dt"] > time["max_dt"]:
        v.fail("[time]", "min_dt", time["min_dt"], f"must not exceed max_dt = {time['max_dt']}")
    p_table = data.get("pressure", {})
    solver = v.section("[pressure]", {k: p_table[k] for k in PRESSURE_COMMON if k in p_table}
                       if isinstance(p_table, dict) else p_table, PRESSURE_COMMON)["solver"]
    out["pressure"] = v.section("[pressure]", p_table, {**PRESSURE_COMMON,
                                                         **PRESSURE_KEYS[solver]})
    if solver == "wcsph" and None not in (out["pressure"]["stiffness"],
                                          out["pressure"]["sound_speed"]):
        v.fail("[pressure]", "sound_speed", out["pressure"]["sound_speed"],
               "give either stiffness (one Tait B for all phases) or sound_speed, not both")
    out["viscosity"] = v.section("[viscosity]", data.get("viscosity", {}), VISCOSITY_KEYS)
    out["shifting"] = v.section("[shifting]", data.get("shifting", {}), SHIFTING_KEYS)
    out["multiphase"] = v.section("[multiphase]", data.get("multiphase", {}), MULTIPHASE_KEYS)
    if out["multiphase"]["interface_pressure"] == "hu_adams2006":
        if out["multiphase"]["formulation"] != "density_contrast":
            v.fail("[multiphase]", "interface_pressure", "hu_adams2006",
                   "applies to formulation = 'density_contrast' only")
        if solver in ("dfsph", "iisph") and not out["pressure"]["clamp_negative"]:
            v.fail("[multiphase]", "interface_pressure", "hu_adams2006",
                   "needs [pressure] clamp_negative = true: the conjugate-gradient solve of "
                   "clamp_negative = false needs the symmetric pair pressure 'solenthaler2008'")
    out["boundary_handling"] = v.section("[boundary_handling]",
                                         data.get("boundary_handling", {}),
                                         BOUNDARY_HANDLING_KEYS)
    if (out["boundary_handling"]["pressure"] == "adami2012" and solver == "dfsph"
            and not out["pressure"]["clamp_negative"]):
        v.fail("[boundary_handling]", "pressure", "adami2012",
               "needs [pressure] clamp_negative = true with dfsph: its conjugate-gradient solve "
               "of clamp_negative = false takes Akinci's wall term only ('akinci2012')")
    out["output"] = v.section("[output]", data.get("output", {}), OUTPUT_KEYS)

    materials = data.get("materials")
    if not isinstance(materials, list) or not materials:
        raise SceneError(f"{source}: [[materials]] is missing: give at least one material "
                         "with name and density")
    out["materials"] = []
    for i, m in enumerate(materials):
        mat = v.section(f"[[materials]] #{i + 1}", m, MATERIAL_KEYS)
        if any(mat["name"] == other["name"] for other in out["materials"]):
            v.fail(f"[[materials]] #{i + 1}", "name", mat["name"], "must be unique")
        out["materials"].append(mat)
    names = [m["name"] for m in out["materials"]]
    out["surface_tension"] = v.section("[surface_tension]", data.get("surface_tension", {}),
                                       SURFACE_TENSION_KEYS)
    out["interfacial_tension"] = v.section("[interfacial_tension]",
                                           data.get("interfacial_tension", {}),
                                           INTERFACIAL_TENSION_KEYS)
    out["interfaces"] = []
    for i, entry in enumerate(_array_of_tables(data, "interfaces", source)):
        where = f"[[interfaces]] #{i + 1}"
        spec = v.section(where, entry, INTERFACE_KEYS)
        pair = spec["materials"]
        for name in pair:
            if name not in names:
                v.fail(where, "materials", pair,
                       "allowed material names are " + ", ".join(repr(n) for n in names))
        if pair[0] == pair[1]:
            v.fail(where, "materials", pair, "must name two different materials")
        if any(set(pair) == set(other["materials"]) for other in out["interfaces"]):
            v.fail(where, "materials", pair, "this pair already has an [[interfaces]] entry")
        out["interfaces"].append(spec)

    out["fluid_blocks"] = []
    for i, b in enumerate(data.get("fluid_blocks", [])):
        where = f"[[fluid_blocks]] #{i + 1}"
        block = v.section(where, b, BLOCK_KEYS)
        if block["material"] not in names:
            v.fail(where, "material", block["material"],
                   "allowed values are " + ", ".join(repr(n) for n in names))
        for k in range(dim):
            if block["max"][k] <= block["min"][k]:
                v.fail(where, "max", block["max"], f"must exceed min {block['min']} on every axis")
        out["fluid_blocks"].append(block)
    if sum(int(np.prod(block_counts(b, 2.0 * sim["particle_radius"])))
           for b in out["fluid_blocks"] if not b["paint"]) == 0:
        raise SceneError(f"{source}: the scene has no fluid particles: add a [[fluid_blocks]] "
                         "entry at least one particle spacing "
                         f"({2.0 * sim['particle_radius']}) wide on every axis")

    out["emitters"] = []
    for i, e in enumerate(_array_of_tables(data, "emitters", source)):
        where = f"[[emitters]] #{i + 1}"
        spec = v.section(where, e, EMITTER_KEYS)
        if spec["material"] not in names:
            v.fail(where, "material", spec["material"],
                   "allowed values are " + ", ".join(repr(n) for n in names))
        if spec["direction"] is None:
            spec["direction"] = [1.0] + [0.0] * (dim - 1)
        if math.hypot(*spec["direction"]) == 0.0:
            v.fail(where, "direction", spec["direction"], "must not be the zero vector")
        if dim == 2 and spec["height"] != 1:
            v.fail(where, "height", spec["height"], "a 2D emitter is a line: height must be 1")
        if spec["shape"] == "circle" and spec["height"] != 1:
            v.fail(where, "height", spec["height"],
                   "a circle emitter is a disc of diameter width: leave height out")
        if (spec["reuse_box_min"] is None) != (spec["reuse_box_max"] is None):
            given = "reuse_box_min" if spec["reuse_box_max"] is None else "reuse_box_max"
            v.fail(where, given, spec[given], "give reuse_box_min and reuse_box_max together")
        if spec["reuse_box_min"] is not None and any(
                a >= b for a, b in zip(spec["reuse_box_min"], spec["reuse_box_max"], strict=True)):
            v.fail(where, "reuse_box_max", spec["reuse_box_max"],
                   f"must exceed reuse_box_min = {spec['reuse_box_min']} on every axis")
        if spec["end_time"] is not None and spec["end_time"] <= spec["start_time"]:
            v.fail(where, "end_time", spec["end_time"],
                   f"must be later than start_time = {spec['start_time']}")
        out["emitters"].append(spec)

    out["boundaries"] = []
    for i, b in enumerate(data.get("boundaries", [])):
        where = f"[[boundaries]] #{i + 1}"
        if not isinstance(b, dict):
            raise SceneError(f"{source}: {where} must be a table")
        kind = v.section(where, {"type": b.get("type")} if "type" in b else {},
                         {"type": BOUNDARY_COMMON["type"]})["type"]
        if kind == "mesh" and dim != 3:
            v.fail(where, "type", kind, "meshes are supported in 3D scenes only")
        spec = v.section(where, b, {**BOUNDARY_COMMON, **BOUNDARY_KEYS[kind]})
        if spec["layers"] is None:
            # two layers make a box a thick lattice wall (see volume below): fluid blocks that
            # touch it start at rest density. One Akinci layer starts them 7 % too dense.
            spec["layers"] = 2 if kind in ("box", "box_obstacle") else 1
        if kind == "mesh":
            path = Path(spec["file"])
            if not path.is_absolute():
                path = Path(source).parent / path
            if not path.is_file():
                v.fail(where, "file", spec["file"], f"no such mesh file ({path})")
            spec["file"] = str(path)
        spacing = 2.0 * sim["particle_radius"]
        thick_box = kind in ("box", "box_obstacle") and spec["layers"] >= 2
        off_lattice = [k for k in range(dim) if thick_box and not _whole_spacings(
            spec["max"][k] - spec["min"][k], spacing)]
        if spec["volume"] == "auto":
            # a thick box on the fluid lattice continues it exactly: its particles get the
            # fluid's volume, and the fluid next to it starts at rest density. Akinci's
            # 1 / sum W is made for single layers: on the inner layer of a thick wall it misses
            # the fluid half-space and overestimates the volume (3 % too dense a first fluid
            # row, measured), which DFSPH then removes with an impulsive kick.
            spec["volume"] = "lattice" if thick_box and not off_lattice else "akinci2012"
        elif spec["volume"] == "lattice" and not thick_box:
            v.fail(where, "volume", "lattice", "lattice volumes need type 'box' or "
                   "'box_obstacle' with layers >= 2 (a thick wall on the fluid's lattice)")
        elif spec["volume"] == "lattice" and off_lattice:
            k = off_lattice[0]
            cells = (spec["max"][k] - spec["min"][k]) / spacing
            v.fail(where, "max", spec["max"], "with volume = 'lattice' the box must be a whole "
                   f"number of particle spacings ({spacing}) long on every axis (axis {k} is "
                   f"{cells:.4g} spacings)")
        if "min" in spec:
            for k in range(dim):
                if spec["max"][k] <= spec["min"][k]:
                    v.fail(where, "max", spec["max"], f"must exceed min {spec['min']}")
        out["boundaries"].append(spec)
    return out
