"""``multisph validate``: the report's files, merging of reruns, pass and fail, the listing."""

from __future__ import annotations

import importlib
import json

import pytest
from matplotlib.figure import Figure as MplFigure

from multisph import cli
from multisph.validation import load_cases
from multisph.validation.case import CaseResult, Figure
from multisph.validation.report import readme_table

case_module = importlib.import_module("multisph.validation.case")


@pytest.fixture
def fake_cases(monkeypatch):
    """Three registered cases that measure nothing: one passes, one misses its limit, one
    raises."""
    registry = {}
    monkeypatch.setattr(case_module, "CASES", registry)
    monkeypatch.setattr("multisph.validation.CASES", registry)
    monkeypatch.setattr("multisph.validation.load_cases", lambda: registry)
    calls = []

    def good(quick):
        calls.append(("good", quick))
        fig = MplFigure()
        fig.add_subplot().plot([0, 1], [0, 1])
        return CaseResult([Figure("error", 0.02, 0.05, "abs<"),
                           Figure("run time", 1.0, unit="s")], setup="tiny",
                          plots=[("line", fig)])

    def bad(quick):
        calls.append(("bad", quick))
        return CaseResult([Figure("speed", 3.0, 2.0, "<", "m/s")], setup="tiny")

    def broken(quick):
        raise RuntimeError("no fluid")

    case_module.case("good", "A good case", "ref A", 10.0, 1.0)(good)
    case_module.case("bad", "A bad case", "ref B", 20.0, 2.0)(bad)
    case_module.case("broken", "A broken case", "ref C", 5.0, 1.0)(broken)
    return calls


def test_report_files_and_exit_status(fake_cases, tmp_path, capsys):
    assert cli.main(["validate", "good", "--quick", "--out", str(tmp_path)]) == 0
    assert fake_cases == [("good", True)]
    for name in ("report.md", "report.html", "results.json", "good_0.png"):
        assert (tmp_path / name).is_file(), name
    md = (tmp_path / "report.md").read_text()
    assert "| good | A good case | 1 / 1 | none |" in md
    assert "| error | 0.02 | abs < 0.05 | pass |" in md
    assert "data:image/png;base64," in (tmp_path / "report.html").read_text()
    # a figure beyond its limit: exit 1, FAIL in the table, the value in the summary
    assert cli.main(["validate", "bad", "--out", str(tmp_path)]) == 1
    md = (tmp_path / "report.md").read_text()
    assert "| speed | 3 m/s | < 2 m/s | FAIL |" in md
    # the rerun kept the first case: both are in the report, in registry order
    cases = json.loads((tmp_path / "results.json").read_text())["cases"]
    assert list(cases) == ["good", "bad"]
    assert cases["good"]["mode"] == "quick" and cases["bad"]["mode"] == "full"
    table = readme_table(tmp_path / "results.json")
    assert "| A bad case | 0 / 1 | speed | 3 m/s | < 2 m/s | FAIL |" in table
    assert "| A good case | 1 / 1 | error | 0.02 | abs < 0.05 | pass |" in table


def test_a_case_that_raises_is_a_failed_case(fake_cases, tmp_path):
    assert cli.main(["validate", "broken", "good", "--out", str(tmp_path)]) == 1
    cases = json.loads((tmp_path / "results.json").read_text())["cases"]
    assert cases["broken"]["figures"][0]["passed"] is False
    assert "RuntimeError: no fluid" in cases["broken"]["figures"][0]["note"]
    assert cases["good"]["figures"][0]["passed"] is True  # the suite went on


def test_unknown_case_and_listing(fake_cases, tmp_path, capsys):
    assert cli.main(["validate", "nonesuch", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("multisph: error: unknown validation case(s) 'nonesuch'")
    assert "good, bad, broken" in err
    assert not (tmp_path / "results.json").exists()
    assert cli.main(["validate", "--list"]) == 0
    out = capsys.readouterr().out
    assert "good" in out and "A bad case (full about 0.3 min, quick 0.0 min)" in out


def test_every_physics_case_is_registered():
    """The cases the README's table summarises, each with a run time for --list."""
    cases = load_cases()
    for name in ("hydrostatic", "poiseuille", "taylor_green", "dam_break", "two_layer",
                 "buoyancy", "laplace", "mixed_walls", "mixture_diffusion", "mixture_unmixing",
                 "mixture_groups", "mixture_rest", "fuzz"):
        assert name in cases, name
        assert cases[name].expected_seconds >= cases[name].quick_seconds > 0


def test_figure_limits():
    assert Figure("x", -0.04, 0.05, "abs<").passed
    assert not Figure("x", -0.06, 0.05, "abs<").passed
    assert not Figure("x", float("nan"), 1.0, "<").passed
    assert Figure("x", 2.0, 1.0, ">").passed
    assert Figure("x", 2.0).passed is None
    with pytest.raises(ValueError):
        Figure("x", 1.0, 1.0, "~")


def test_each_case_gets_its_own_time_stamp(fake_cases, tmp_path, monkeypatch):
    """The cases of one run are stamped when each of them started, not all at the run's
    start (a long run's last case would read hours early)."""
    from multisph import validation
    from multisph.validation import report

    stamps = []
    original = report.write_report

    def recording(entries, out, *, quick, started, order):
        stamps.append(started)
        return original(entries, out, quick=quick, started=started, order=order)

    monkeypatch.setattr(report, "write_report", recording)
    validation.run_validation(["good", "bad"], tmp_path, quick=True)
    assert len(stamps) == 2 and stamps[0] is not stamps[1] and stamps[1] >= stamps[0]


def test_a_quick_run_says_which_misses_pass_at_full_size(fake_cases, tmp_path, monkeypatch):
    from multisph import validation

    full = tmp_path / "full.json"
    full.write_text(json.dumps({"cases": {"bad": {"figures": [
        {"name": "speed", "passed": True}]}}}), encoding="utf-8")
    monkeypatch.setattr(validation, "FULL_RESULTS", full)
    lines = []
    validation.run_validation(["bad"], tmp_path / "out", quick=True, echo=lines.append)
    assert any("failed: speed (quick size only: passes at full size)" in line for line in lines)
    full.write_text(json.dumps({"cases": {"bad": {"figures": [
        {"name": "speed", "passed": False}]}}}), encoding="utf-8")
    lines.clear()
    validation.run_validation(["bad"], tmp_path / "out", quick=True, echo=lines.append)
    assert any("speed (misses at full size too" in line for line in lines)


def test_validate_set_changes_every_scene_the_cases_build(tmp_path, monkeypatch):
    """``validate --set KEY=VALUE``: the scenes the cases build get the change (within the
    run only), and the report's setup names it."""
    from multisph import Scene, validation

    registry = {}
    monkeypatch.setattr(case_module, "CASES", registry)
    monkeypatch.setattr("multisph.validation.load_cases", lambda: registry)
    base = {"simulation": {"dimension": 2, "particle_radius": 0.01},
            "materials": [{"name": "w", "density": 1000.0}],
            "fluid_blocks": [{"material": "w", "min": [0, 0], "max": [0.1, 0.1]}],
            "boundaries": [{"type": "box", "min": [0, 0], "max": [0.2, 0.2]}]}

    def radius(quick):
        scene = Scene.from_dict(base)
        return CaseResult([Figure("radius", scene.settings["simulation"]["particle_radius"],
                                  None)], setup="tiny")

    case_module.case("radius", "Radius", "ref", 1.0, 1.0)(radius)
    validation.run_validation(["radius"], tmp_path, settings=["simulation.particle_radius=0.02"],
                              echo=lambda line: None)
    result = json.loads((tmp_path / "results.json").read_text())["cases"]["radius"]
    assert result["figures"][0]["value"] == 0.02
    assert "--set simulation.particle_radius=0.02" in result["setup"]
    assert Scene.from_dict(base).settings["simulation"]["particle_radius"] == 0.01
