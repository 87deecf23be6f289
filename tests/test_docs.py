"""The generated scene reference: docs/scenes.md is current, and every key is described."""

from __future__ import annotations

import tomllib
from pathlib import Path

from multisph.scene import Scene, methods, reference
from multisph.scene import keys as scene_module

ROOT = Path(__file__).resolve().parents[1]


def test_scenes_md_is_generated():
    committed = (ROOT / "docs" / "scenes.md").read_text(encoding="utf-8")
    assert committed == reference.render(), (
        "docs/scenes.md is stale: run python -m multisph.scene.reference > docs/scenes.md")


def test_every_key_has_a_description():
    assert reference.missing() == [], (
        "describe these keys in multisph/scene/reference.py DESCRIPTIONS")


def test_no_description_without_a_key():
    known = {section: set() for section in reference.sections()}
    for section, parts in reference.sections().items():
        for variant, keys in parts:
            known[section] |= set(keys)
            if variant is not None:
                known[section] |= {f"{variant}.{key}" for key in keys}
    stale = [f"[{section}] {key}" for section, notes in reference.DESCRIPTIONS.items()
             for key in notes if key not in known.get(section, set())]
    assert stale == []


def test_every_key_table_is_read():
    tables = {name for name in dir(scene_module)
              if name.isupper() and name.endswith(("_KEYS", "_COMMON"))}
    listed = {name for _, name in reference.TABLES} | {
        name for _, name, *_ in reference.SUB_TABLES}
    assert tables - listed == set(), "add these tables to multisph/scene/reference.py TABLES"


def test_every_plugin_section_is_read():
    listed = {section for section, name in reference.TABLES if name is None}
    assert listed == set(methods.SECTIONS)


def test_every_section_is_documented():
    documented = set(reference.sections()) | set(reference.TOP_LEVEL)
    assert set(scene_module.SECTIONS) - documented == set()


def test_example_scene_is_valid():
    text = reference.EXAMPLE.removeprefix("```toml\n").removesuffix("```")
    scene = Scene.from_dict(tomllib.loads(text), source="example")
    assert scene.name == "dam_break_2d"
