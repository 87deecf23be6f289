"""Changes to a scene from the command line: ``--set KEY=VALUE`` and ``--max-particles N``.

``KEY`` is a dotted path into the scene file: ``simulation.particle_radius``,
``pressure.solver``, and for the entries of an array of tables their number as the scene's
messages count them (from 1): ``boundaries.2.density``, ``materials.1.viscosity``. ``VALUE`` is
a TOML value (``0.02``, ``true``, ``[0.0, -9.81]``, ``"iisph"``); a bare word that is not one is
taken as a string, so ``--set pressure.solver=iisph`` works without quotes. The changed scene is
checked like the file, and its errors name the key.
"""

from __future__ import annotations

import contextvars
import copy
import tomllib
from contextlib import contextmanager
from typing import Any

from multisph.scene.validator import SceneError

MAX_COARSENING_ROUNDS = 12
# --set of ``multisph validate``: applied to every scene built from a dict while it is set
_SETTINGS: contextvars.ContextVar[tuple[str, ...]] = contextvars.ContextVar(
    "scene_settings", default=())


@contextmanager
def settings_for_every_scene(assignments):
    """Within the block every scene built (``Scene.from_dict``, so the validation cases'
    scenes too) gets the ``KEY=VALUE`` changes of ``assignments`` before it is checked."""
    token = _SETTINGS.set(tuple(assignments))
    try:
        yield
    finally:
        _SETTINGS.reset(token)


def active_settings() -> tuple[str, ...]:
    """The changes of :func:`settings_for_every_scene` in force (none outside it)."""
    return _SETTINGS.get()


def parse_value(text: str) -> Any:
    """A TOML value, or the text itself where it is not one (a bare word)."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def apply_settings(data: dict, assignments: list[str], source: str) -> dict:
    """``data`` (a scene file's tables) with each ``KEY=VALUE`` of ``assignments`` set."""
    data = copy.deepcopy(data)
    for assignment in assignments:
        key, sep, text = assignment.partition("=")
        key = key.strip()
        if not sep or not key:
            raise SceneError(f"{source}: --set {assignment!r}: write KEY=VALUE, e.g. "
                             "--set simulation.particle_radius=0.02")
        parts = key.split(".")
        node: Any = data
        for depth, part in enumerate(parts[:-1]):
            where = ".".join(parts[:depth + 1])
            if isinstance(node, list):
                node = _entry(node, part, where, assignment, source)
            elif isinstance(node, dict):
                if part not in node:
                    node[part] = [] if parts[depth + 1].isdigit() else {}
                node = node[part]
            else:
                raise SceneError(f"{source}: --set {assignment!r}: {where} is a value, not a "
                                 "table")
        last = parts[-1]
        value = parse_value(text.strip())
        if isinstance(node, list):
            index = _index(node, last, key, assignment, source)
            node[index] = value
        elif isinstance(node, dict):
            node[last] = value
        else:
            raise SceneError(f"{source}: --set {assignment!r}: {'.'.join(parts[:-1])} is a "
                             "value, not a table")
    return data


def _index(items: list, part: str, where: str, assignment: str, source: str) -> int:
    if not part.isdigit() or not 1 <= int(part) <= len(items):
        raise SceneError(f"{source}: --set {assignment!r}: {where}: the scene has "
                         f"{len(items)} entries there; number them 1 to {len(items)}")
    return int(part) - 1


def _entry(items: list, part: str, where: str, assignment: str, source: str) -> dict:
    entry = items[_index(items, part, where, assignment, source)]
    if not isinstance(entry, dict):
        raise SceneError(f"{source}: --set {assignment!r}: {where} is not a table")
    return entry


def coarsen(data: dict, source: str, base_dir, max_particles: int) -> tuple[dict, str | None]:
    """``data`` with its particle radius raised until the fluid (blocks and emitted) has at
    most ``max_particles`` particles, and a note of the change (None if none was needed)."""
    from multisph.runner import estimate
    from multisph.scene.scene import Scene

    if max_particles < 1:
        raise SceneError(f"{source}: --max-particles {max_particles}: give a number of at "
                         "least 1")
    data = copy.deepcopy(data)
    first = None
    for _ in range(MAX_COARSENING_ROUNDS):
        scene = Scene.from_dict(data, source=source, base_dir=base_dir)
        est = estimate(scene)
        count = est.fluid + est.emitted
        radius = float(scene.settings["simulation"]["particle_radius"])
        if first is None:
            first = (count, radius)
        if count <= max_particles:
            if radius == first[1]:
                return data, None
            return data, (f"--max-particles {max_particles}: particle_radius {first[1]:g} -> "
                          f"{radius:.4g} m ({first[0]:.0f} -> {count:.0f} fluid particles)")
        ratio = (count / max_particles) ** (1.0 / scene.dim)
        data.setdefault("simulation", {})["particle_radius"] = radius * max(ratio, 1.01)
    raise SceneError(f"{source}: --max-particles {max_particles}: the scene still has more "
                     f"fluid particles after coarsening to particle_radius {radius:.4g} m")


__all__ = ["active_settings", "apply_settings", "coarsen", "parse_value",
           "settings_for_every_scene"]
