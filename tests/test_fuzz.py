"""Seeded mutations of the example scenes through the CLI: every one is accepted or refused
cleanly (multisph.validation.fuzz), and the fuzzer itself reports what it should."""

from __future__ import annotations

import tomllib

from multisph.validation import fuzz as fuzzer


def test_mutated_examples_are_accepted_or_refused_cleanly(tmp_path):
    problems = fuzzer.fuzz(seed=20240, count=300, run_count=10, workdir=tmp_path)
    assert problems == [], "\n".join(problems)
    runs = [p for p in tmp_path.glob("case_*/out") if p.is_dir()]
    assert len(runs) == 10  # ten mutations went through 'run' too


def test_the_fuzzer_reports_escaping_errors_and_unnamed_refusals(tmp_path, monkeypatch):
    from multisph import cli

    def broken(args):
        raise IndexError("list index out of range")

    monkeypatch.setitem(cli.__dict__, "_cmd_info", broken)
    problems = fuzzer.fuzz(seed=1, count=3, workdir=tmp_path)
    mutations = [p for p in problems if p.startswith("seed 1 #")]
    assert len(mutations) == 3 and len(problems) > 3  # the warm-up's info failed too
    assert all("IndexError: list index out of range escaped main" in p for p in mutations)
    scene = tmp_path / "scene.toml"
    assert fuzzer._check_answer(2, f"multisph: error: {scene}: it failed\n", scene) \
        .startswith("refusal names no key")
    assert fuzzer._check_answer(2, f"multisph: error: {scene}: [time] dt = 0: no\n", scene) is None
    assert fuzzer._check_answer(1, "Traceback (most recent call last):\n", scene) is not None


def test_the_toml_writer_round_trips_hostile_values():
    data = {"name": "a\x00b\n\"c\\", "x": [float("inf"), -0.0, 2**63 - 1, True],
            "t": {"k y": {"nested": [1, {"a": "é"}]}}, "arr": [{"a": 1}, {"b": [2.5]}]}
    parsed = tomllib.loads(fuzzer.to_toml(data))
    assert parsed == data


def test_every_pair_of_plugins_is_refused_or_runs():
    """Every pair of plug-in choices (multisph.validation.pairs): the scene check refuses it
    with its message, or it runs 3 steps with finite state; the refused pairs are exactly the
    documented ones."""
    from multisph.validation.pairs import check_pairs

    problems, accepted, refused = check_pairs(steps=3)
    assert problems == [], "\n".join(problems)
    assert accepted > 150
    assert refused == 7  # clamp/CG, formulation and mixture + phase change refusals


def test_the_pair_check_reports_a_failing_pair(monkeypatch):
    """A plug-in that raises inside a step is reported with the pair's names."""
    from multisph.validation import pairs
    from multisph.viscosity.xsph import XSPH

    def broken(self, sim):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(XSPH, "correct_velocity", broken)
    problems, _, _ = pairs.check_pairs(steps=1, pairs=[("xsph", "heat")])
    assert problems == ["xsph + heat: ZeroDivisionError: float division by zero"]


def test_the_fuzzers_time_bound_follows_the_machines_load(tmp_path, monkeypatch):
    """On a loaded machine every call is slower: the bound of a mutation is at least
    LOAD_MARGIN times the slowest unmutated scene's info (measured in the warm-up)."""
    bounds = []
    monkeypatch.setattr(fuzzer, "_warm_up", lambda bases, folder, run: ([], 2.0))

    def call(argv, bound):
        bounds.append(bound)
        return 2, "", "", None

    monkeypatch.setattr(fuzzer, "_call", call)
    monkeypatch.setattr(fuzzer, "_check_answer", lambda code, err, scene: None)
    fuzzer.fuzz(seed=1, count=3, workdir=tmp_path, time_bound=30.0)
    assert bounds and min(bounds) == fuzzer.LOAD_MARGIN * 2.0
