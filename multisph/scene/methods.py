"""The scene sections that select plug-ins, and what the plug-ins declare for them.

A section such as ``[viscosity]`` names a plug-in by a selector key (``method``); the allowed
values are the names in the plug-in family's registry (``VISCOSITY_MODELS``). Every plug-in
class may declare, as class attributes:

``scene_keys``
    its own keys in the section, ``{key: (kind, default, constraint, description)}`` with the
    kinds and constraints of :mod:`multisph.scene.keys`' key tables, e.g.
    ``{"xsph_factor": ("float", 0.05, (0.0, 1.0), "epsilon of the XSPH smoothing.")}``;
``check(scene) -> list[(section, key, value, reason)]``
    a classmethod that refuses combinations with other sections' choices, given the settings
    validated so far (this section and the ones before it);
``table_keys``
    keys it adds to the arrays of tables when it is selected, ``{table: {key: (kind, default,
    constraint, description)}}`` with ``table`` one of :data:`KEYED_TABLES` (a conductivity
    per ``[[materials]]`` entry, an initial temperature per ``[[fluid_blocks]]`` entry...);
``check_complete(scene) -> list[(where, key, value, reason)]``
    a classmethod that refuses what it finds in the whole validated scene (its table keys, the
    materials they name); ``where`` is printed as given, e.g. ``"[[fluid_blocks]] #2"``;
``entry_material(scene, entry, where) -> (name | None, refusals)``
    a classmethod that gives a ``[[fluid_blocks]]`` or ``[[emitters]]`` entry without
    ``material`` its material (a mixture: the phase of largest fraction);
``particle_fields``
    the per-particle arrays it needs (:class:`multisph.fields.ParticleField`), or a classmethod
    ``scene_fields(settings)`` that returns them for a validated scene (fields whose components
    depend on the scene: one column per phase or per species).

So adding a method is adding its module and registering its class: the validator, the scene
reference and the particle state read it from the registry.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any

from multisph.fields import ParticleField, declared_fields

Key = tuple  # (kind, default, constraint) in the validator's tables, plus a description here
Refusal = tuple[str, str, Any, str]  # (section, key, value, reason)


@dataclass(frozen=True)
class Selector:
    """A key whose values are the names of a registry (``"module:NAME"``, imported on use:
    the plug-in modules import the scene module)."""

    registry: str
    default: str

    def plugins(self) -> dict[str, Any]:
        module, name = self.registry.split(":")
        return getattr(importlib.import_module(module), name)

    def key(self) -> Key:
        return ("choice", self.default, tuple(self.plugins()))


@dataclass(frozen=True)
class MethodSection:
    """One section of plug-in choices.

    ``common``: keys of the section whatever is selected. With ``per_selection`` the section
    takes the keys of the selected plug-in of its (single) selector and refuses the others'
    (``[pressure]``); otherwise it takes every registered plug-in's keys, whichever is selected.
    """

    selectors: dict[str, Selector]
    common: dict[str, Key] = field(default_factory=dict)
    per_selection: bool = False
    # validated after [[materials]] (its plug-ins' checks read the materials); such a section's
    # plug-ins add no table keys
    after_materials: bool = False

    def selector_keys(self) -> dict[str, Key]:
        return {name: selector.key() for name, selector in self.selectors.items()}

    def variants(self) -> dict[str, dict[str, Key]]:
        """Per plug-in name of the (single) selector, its own keys (``per_selection``)."""
        (selector,) = self.selectors.values()
        return {name: _own_keys(cls) for name, cls in selector.plugins().items()}

    def keys(self, selected: str | None = None) -> dict[str, Key]:
        """Every key of the section: with ``per_selection``, for the plug-in ``selected``."""
        keys = {**self.selector_keys(), **self.common}
        if self.per_selection:
            return {**keys, **self.variants()[selected]}
        for selector in self.selectors.values():
            for cls in selector.plugins().values():
                keys.update(_own_keys(cls))
        return keys

    def selected(self, values: dict) -> list[Any]:
        """The plug-ins that the section's validated ``values`` select."""
        return [selector.plugins()[values[name]] for name, selector in self.selectors.items()]


def _own_keys(cls) -> dict[str, Key]:
    return {key: decl[:3] for key, decl in getattr(cls, "scene_keys", {}).items()}


def key_descriptions(cls) -> dict[str, str]:
    """The descriptions a plug-in gives its keys (the fourth entry of ``scene_keys``)."""
    return {key: decl[3] for key, decl in getattr(cls, "scene_keys", {}).items()
            if len(decl) > 3}


WALL_CONDITIONS = ("free_slip", "no_slip")

KEYED_TABLES = ("materials", "fluid_blocks", "emitters", "boundaries")
"""The arrays of tables that plug-ins may add keys to (``table_keys``)."""

SECTIONS: dict[str, MethodSection] = {
    "pressure": MethodSection(
        {"solver": Selector("multisph.pressure:PRESSURE_SOLVERS", "dfsph")},
        {"clamp_negative": ("bool", True, None),
         "hydrostatic_split": ("choice", "auto", ("auto", "off"))},
        per_selection=True),
    "viscosity": MethodSection(
        {"method": Selector("multisph.viscosity:VISCOSITY_MODELS", "none")},
        {"boundary": ("choice", "free_slip", WALL_CONDITIONS)}),
    "shifting": MethodSection({"method": Selector("multisph.shifting:SHIFTING_MODELS", "none")}),
    "multiphase": MethodSection({
        "formulation": Selector("multisph.multiphase:FORMULATIONS", "density_contrast"),
        # the pair pressure of density contrast: p_i + p_j (Solenthaler & Pajarola 2008,
        # eq. 6) or the density-weighted average of Hu & Adams 2006 (eq. 9)
        "interface_pressure": Selector("multisph.multiphase:PAIR_PRESSURES", "solenthaler2008"),
    }),
    "boundary_handling": MethodSection({
        "method": Selector("multisph.boundary:BOUNDARY_METHODS", "akinci2012"),
        # the boundary particles' pressure in the fluid's pressure force: Akinci et al. 2012's
        # term alone (wall rows at about twice the hydrostatic pressure), or with the wall
        # pressure of Adami, Hu & Adams 2012 (eq. 27) mirrored into it
        "pressure": Selector("multisph.boundary.adami2012:WALL_PRESSURES", "akinci2012"),
    }, {
        # how dynamic bodies and the fluid's pressure solve meet (multisph.bodies.layer):
        # strong (the bodies' velocities follow every iteration of DFSPH's and IISPH's Jacobi
        # solve), weak (the body takes the solve's force afterwards), auto: strong where the
        # solver iterates by Jacobi, weak otherwise (WCSPH, conjugate gradients)
        "body_coupling": ("choice", "auto", ("auto", "strong", "weak")),
        # the entries' default representation: boundary particles or volume maps
        # (multisph.boundary.maps), and the maps' grid spacing h / map_cells (0: 8 in 2D, 4 in
        # 3D)
        "representation": ("choice", "particles", ("particles", "volume_map")),
        "map_cells": ("int", 0, (0, 32)),
    }),
    "surface_tension": MethodSection(
        {"method": Selector("multisph.tension:SURFACE_TENSION_MODELS", "none")},
        after_materials=True),
    "interfacial_tension": MethodSection(
        {"method": Selector("multisph.tension:INTERFACIAL_TENSION_MODELS", "none")},
        after_materials=True),
    # temperature and named concentrations carried by the particles (multisph.scalars)
    "heat": MethodSection({"method": Selector("multisph.scalars:HEAT_MODELS", "none")}),
    "concentration": MethodSection(
        {"method": Selector("multisph.scalars:CONCENTRATION_MODELS", "none")}),
    # material laws of the temperature and phase change with latent heat
    # (multisph.phase_change); after [heat], whose temperature it reads
    "phase_change": MethodSection(
        {"method": Selector("multisph.phase_change:PHASE_CHANGE_MODELS", "none")}),
    # volume fractions of the [[materials]] as phases of a mixture (Ren et al. 2014)
    "mixture": MethodSection(
        {"model": Selector("multisph.mixture:MIXTURE_MODELS", "none")}, per_selection=True),
}
"""The plug-in sections of a scene, by section name."""


def refusals(section: str, scene: dict) -> list[Refusal]:
    """What the plug-ins selected in ``section`` refuse of the settings validated so far."""
    out: list[Refusal] = []
    for cls in SECTIONS[section].selected(scene[section]):
        check = getattr(cls, "check", None)
        if check is not None:
            out += check(scene)
    return out


def selected_plugins(scene: dict) -> list[Any]:
    """Every plug-in a (partly) validated scene selects, section by section (the sections
    validated so far), then the elastic solids (multisph.solids) where a material has an
    ``elastic`` table."""
    chosen = [cls for name, section in SECTIONS.items() if name in scene
              for cls in section.selected(scene[name])]
    if any(m.get("elastic") is not None for m in scene.get("materials", [])):
        from multisph.solids import ElasticSolids

        chosen.append(ElasticSolids)
    return chosen


def table_keys(scene: dict, table: str) -> dict[str, Key]:
    """The keys that the plug-ins selected by the sections validated so far add to the array
    of tables ``table`` (``"materials"``, ...), as the validator takes them."""
    keys: dict[str, Key] = {}
    for cls in selected_plugins(scene):
        for key, decl in getattr(cls, "table_keys", {}).get(table, {}).items():
            keys[key] = decl[:3]
    return keys


def table_key_owners(table: str) -> dict[str, list[tuple[str, str, str, Any]]]:
    """Per key that some registered plug-in adds to ``table``: (section, selector, plug-in
    name, plug-in class) of every plug-in that adds it."""
    owners: dict[str, list[tuple[str, str, str, Any]]] = {}
    for section_name, section in SECTIONS.items():
        for selector_name, selector in section.selectors.items():
            for name, cls in selector.plugins().items():
                for key in getattr(cls, "table_keys", {}).get(table, {}):
                    owners.setdefault(key, []).append((section_name, selector_name, name, cls))
    return owners


def complete_refusals(scene: dict) -> list[Refusal]:
    """What the selected plug-ins' ``check_complete`` refuse of a whole validated scene."""
    out: list[Refusal] = []
    for cls in dict.fromkeys(selected_plugins(scene)):
        check = getattr(cls, "check_complete", None)
        if check is not None:
            out += check(scene)
    return out


def particle_fields(scene: dict) -> tuple[ParticleField, ...]:
    """The per-particle fields the plug-ins of a validated scene declare."""
    from multisph.state import ParticleState

    return declared_fields(selected_plugins(scene), reserved=ParticleState.own_fields(),
                           settings=scene)
