"""The ``multisph`` command and the runner: errors, outputs, blow-ups and bit-exact resuming.

Tiny 2D scenes (25 particles) keep every run around a second; ``main`` is called in-process.
"""

from __future__ import annotations

import copy
import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import pyvista as pv

from multisph import cli, runner
from multisph.io import PvdIndex, latest_checkpoint, load_checkpoint
from multisph.running import resources
from multisph.scene import Scene

BASE = {
    "name": "tiny",
    "simulation": {"dimension": 2, "particle_radius": 0.02, "end_time": 0.05},
    "pressure": {"solver": "dfsph"},
    "output": {"fps": 100.0, "checkpoint_every": 2, "keep_checkpoints": 2},
    "materials": [{"name": "water", "density": 1000.0}],
    "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [0.2, 0.2]}],
    "boundaries": [{"type": "box", "min": [0.0, 0.0], "max": [0.4, 0.4]}],
}


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return repr(v)


def to_toml(data: dict) -> str:
    """Just enough TOML for scenes: top-level keys, tables and arrays of tables."""
    lines = [f"{k} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict | list)]
    for key, value in data.items():
        if isinstance(value, dict):
            lines += [f"[{key}]"] + [f"{k} = {_value(v)}" for k, v in value.items()]
        elif isinstance(value, list):
            for item in value:
                lines += [f"[[{key}]]"] + [f"{k} = {_value(v)}" for k, v in item.items()]
    return "\n".join(lines) + "\n"


def write_scene(tmp_path: Path, edit=None, name: str = "scene.toml") -> Path:
    data = copy.deepcopy(BASE)
    if edit is not None:
        edit(data)
    path = tmp_path / name
    path.write_text(to_toml(data), encoding="utf-8")
    return path


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_error_line(err: str, *fragments: str) -> None:
    assert err.startswith("multisph: error: ") and err.count("\n") == 1, err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


# ----------------------------------------------------------------------------- bad scenes
def _set(section, key, value):
    def edit(d):
        d[section][key] = value
    return edit


def _mesh(d):
    d["simulation"] = {"dimension": 3, "particle_radius": 0.02}
    d["fluid_blocks"] = [{"material": "water", "min": [0, 0, 0], "max": [0.1, 0.1, 0.1]}]
    d["boundaries"] = [{"type": "mesh", "file": "missing_tank.obj"}]


BAD_SCENES = {
    "unknown key": (_set("simulation", "particle_size", 0.02), "particle_size = 0.02: unknown key"),
    "bad type": (_set("simulation", "particle_radius", "big"),
                 "particle_radius = 'big': must be a finite number"),
    "out of range": (_set("simulation", "support_factor", 20.0),
                     "support_factor = 20.0: must lie in [2.0, 8.0]"),
    "unknown choice": (_set("pressure", "solver", "sph"),
                       "solver = 'sph': allowed values are 'dfsph', 'iisph', 'wcsph'"),
    "unknown material": (lambda d: d["fluid_blocks"][0].update(material="oil"),
                         "[[fluid_blocks]] #1 material = 'oil': allowed values are 'water'"),
    "missing key": (lambda d: d["simulation"].pop("particle_radius"),
                    "[simulation] particle_radius is missing (required)"),
    "no fluid": (lambda d: d["fluid_blocks"][0].update(max=[0.01, 0.01]), "no fluid particles"),
    "mesh missing": (_mesh, "file = 'missing_tank.obj': no such mesh file"),
    "name with a newline": (lambda d: d.update(name="two\nlines"),
                            "name = 'two\\nlines': must not contain control characters"),
    "block without particles": (
        lambda d: d["fluid_blocks"].append({"material": "water", "min": [0.2, 0.0],
                                            "max": [0.21, 0.2]}),
        "[[fluid_blocks]] #2 max = [0.21, 0.2]: the block holds no particle"),
    "sound speed below min_dt": (
        lambda d: d.update(pressure={"solver": "wcsph", "stiffness": 1e14}),
        "[pressure] stiffness = 100000000000000.0: the wcsph sound-speed limit is dt <= "),
    "sound speed that underflows": (
        lambda d: d.update(pressure={"solver": "wcsph", "sound_speed": 1e-170}),
        "[pressure] sound_speed = 1e-170: gives a squared speed of sound of 0"),
    "stiffness that underflows": (
        lambda d: d.update(pressure={"solver": "wcsph", "stiffness": 5e-324}),
        "[pressure] stiffness = 5e-324: gives a squared speed of sound of 0"),
    "too many steps": (
        lambda d: d["simulation"].update(end_time=1e6),
        "[time] max_dt = 0.005: [simulation] end_time = 1e+06 s takes at least 2e+08 steps"),
    "huge sphere": (
        lambda d: d.update(simulation={"dimension": 2, "particle_radius": 0.02,
                                       "precision": "float64"},
                           # beside the fluid (a sphere around it would leave it out)
                           boundaries=[{"type": "sphere", "center": [-1e5, 0.5],
                                        "radius": 9.9e4}]),
        "[[boundaries]] #1 radius = 99000.0: the scene spans so many support radii"),
}


@pytest.mark.parametrize("case", list(BAD_SCENES) + ["invalid toml", "missing file"])
def test_bad_scene_gives_its_own_message(tmp_path, capsys, case):
    if case == "invalid toml":
        scene = tmp_path / "scene.toml"
        scene.write_text("[simulation]\ndimension = = 2\n", encoding="utf-8")
        expected = "not valid TOML"
    elif case == "missing file":
        scene, expected = tmp_path / "nowhere.toml", "cannot read the scene file"
    else:
        edit, expected = BAD_SCENES[case]
        scene = write_scene(tmp_path, edit)
    out_dir = tmp_path / "out"
    code, out, err = run_cli(capsys, "run", scene, "--out", out_dir, "--no-progress")
    assert code == 2
    assert_one_error_line(err, str(scene), expected)
    assert not out_dir.exists()  # refused before anything was written
    code, _, err2 = run_cli(capsys, "info", scene)
    assert code == 2 and err2 == err


@pytest.mark.parametrize("argv", [[], ["run"], ["run", "x.toml", "--until", "-1"], ["fly"]])
def test_bad_arguments_exit_2_with_one_line(capsys, argv):
    code, _, err = run_cli(capsys, *argv)
    assert code == 2
    assert_one_error_line(err)


# ---------------------------------------------------------------------- output directory
def test_unwritable_output_directory_is_refused_before_running(tmp_path, capsys, monkeypatch):
    def no_simulation(*args, **kwargs):
        raise AssertionError("the simulation was built before the output directory was checked")

    monkeypatch.setattr(runner, "Simulation", no_simulation)
    scene = write_scene(tmp_path)
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    for out_dir in (blocker / "out", blocker):
        code, _, err = run_cli(capsys, "run", scene, "--out", out_dir, "--no-progress")
        assert code == 1
        assert_one_error_line(err, "output directory", str(out_dir))


def boundary_count(scene: Path) -> int:
    return runner.build_simulation(Scene.from_toml(scene)).boundary.count


def read_log(out_dir: Path) -> list[dict]:
    with open(out_dir / "log.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_run_writes_frames_index_picture_checkpoints_and_log(tmp_path, capsys):
    scene = write_scene(tmp_path)
    out_dir = tmp_path / "out"
    code, out, err = run_cli(capsys, "run", scene, "--out", out_dir, "--no-progress")
    assert code == 0, err
    assert "finished at t = 0.05 s" in out
    entries = PvdIndex.load(out_dir / "tiny.pvd").entries
    assert [name for _, name in entries] == [f"frames/frame_{i:05d}.vtp" for i in range(6)]
    np.testing.assert_allclose([t for t, _ in entries], np.arange(6) * 0.01, atol=1e-12)
    last = pv.read(out_dir / entries[-1][1])
    assert last.n_points == 25
    for name in ("velocity", "speed", "density", "pressure", "material", "particle_id"):
        assert name in last.point_data
    assert pv.read(out_dir / "boundary.vtp").n_points == boundary_count(scene)
    assert (out_dir / "tiny.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Checkpoints at frames 0, 2, 4 and the end (step 10); the newest two are kept.
    names = sorted(p.name for p in (out_dir / "checkpoints").iterdir())
    assert names == ["checkpoint_00000008.h5", "checkpoint_00000010.h5"]
    arrays, meta = load_checkpoint(out_dir / "checkpoints" / names[-1])
    assert meta["step_count"] == 10 and meta["frame_index"] == 6
    assert meta["scene_settings"]["simulation"]["particle_radius"] == 0.02
    log = read_log(out_dir)
    assert [int(r["frame"]) for r in log] == list(range(6))
    assert all(int(r["particles"]) == 25 and int(r["removed"]) == 0 for r in log)
    assert float(log[-1]["mean_pressure_iterations"]) >= 2

    # A resume with an incompatible scene is refused and leaves the outputs alone.
    other = write_scene(tmp_path, _set("simulation", "particle_radius", 0.025), "other.toml")
    code, _, err = run_cli(capsys, "run", other, "--out", out_dir, "--resume", "--no-progress")
    assert code == 1
    assert_one_error_line(err, "particle_radius", "0.02", "0.025")
    assert PvdIndex.load(out_dir / "tiny.pvd").entries == entries


def test_resume_without_checkpoint_is_refused(tmp_path, capsys):
    code, _, err = run_cli(capsys, "run", write_scene(tmp_path), "--out", tmp_path / "empty",
                           "--resume", "--no-progress")
    assert code == 1
    assert_one_error_line(err, "no valid checkpoint", "empty")


def test_info_prints_counts(tmp_path, capsys):
    def two_materials(d):
        d["materials"].append({"name": "oil", "density": 800.0})
        d["fluid_blocks"].append({"material": "oil", "min": [0.2, 0.0], "max": [0.28, 0.12]})

    scene = write_scene(tmp_path, two_materials)
    code, out, err = run_cli(capsys, "info", scene)
    assert code == 0, err
    assert "fluid particles: 31" in out
    assert "water: 25" in out and "oil: 6" in out
    assert f"boundary particles: {boundary_count(scene)}" in out
    assert "initial time step estimate: 0.005 s" in out
    assert "memory estimate:" in out


def test_python_dash_m_entry_point(tmp_path):
    done = subprocess.run([sys.executable, "-m", "multisph", "info", str(write_scene(tmp_path))],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "fluid particles: 25" in done.stdout


# ------------------------------------------------------------------------------ blow-up
def test_blow_up_exits_3_and_keeps_last_good_outputs(tmp_path, capsys):

    def falling_block(d):  # free fall: 0.245 m/s at t = 0.025 s, 0.294 m/s (> 0.27) at 0.03 s
        d["simulation"]["max_speed"] = 0.27
        d["fluid_blocks"][0].update(min=[0.1, 0.15], max=[0.3, 0.35])

    out_dir = tmp_path / "out"
    code, _, err = run_cli(capsys, "run", write_scene(tmp_path, falling_block), "--out", out_dir,
                           "--no-progress")
    assert code == 3
    entries = PvdIndex.load(out_dir / "tiny.pvd").entries
    assert len(entries) == 3 and entries[-1][0] < 0.03  # frames 0-2; none of the bad state
    assert_one_error_line(err, "blow-up at t = 0.03 s", "max_speed", "last good",
                          entries[-1][1], "checkpoint_00000004.h5")
    for _, name in entries:
        assert pv.read(out_dir / name).n_points == 25
    ckpt = latest_checkpoint(out_dir / "checkpoints")
    assert ckpt is not None and ckpt.name == "checkpoint_00000004.h5"
    arrays, meta = load_checkpoint(ckpt)
    assert np.isfinite(arrays["velocity"]).all()
    assert np.max(np.linalg.norm(arrays["velocity"], axis=1)) <= 0.27
    assert meta["time"] <= entries[-1][0]
    assert not (out_dir / "tiny.png").exists()


def test_unconverged_pressure_solve_is_warned_and_logged(tmp_path, capsys):
    """A tall 2D column (100 rows) at max_dt = 5 ms without the start-up speed ([time]
    startup_speed = 0; the default keeps the first steps short enough to converge) and with
    max_iterations = 20: the fourth step's density solve stops at max_iterations above its
    tolerance (at DFSPH's body-force limit of 2.26 ms it needs 93 iterations), and the run says
    so once, with the step, the error and what to change, and counts it in log.csv. At
    max_dt = 1 ms and 100 iterations it converges and says nothing."""

    def tall_column(max_dt, max_iterations=100):
        def edit(d):
            d["simulation"].update(particle_radius=0.0025, end_time=0.015)
            d["time"] = {"max_dt": max_dt, "startup_speed": 0.0}
            d["pressure"] = {**d.get("pressure", {}), "max_iterations": max_iterations}
            d["viscosity"] = {"method": "xsph", "xsph_factor": 0.01}
            d["fluid_blocks"][0].update(min=[0.0, 0.0], max=[0.25, 0.5])
            d["boundaries"][0].update(min=[0.0, 0.0], max=[1.4, 0.75], layers=2)
        return edit

    out_dir = tmp_path / "out"
    code, _, err = run_cli(capsys, "run", write_scene(tmp_path, tall_column(0.005, 20)), "--out",
                           out_dir, "--no-progress")
    assert code == 0, err
    warnings = [line for line in err.splitlines() if "pressure solve stopped" in line]
    assert len(warnings) == 1, err
    assert "step 4 " in warnings[0] and "max_iterations = 20" in warnings[0], warnings
    assert "max_density_error = 0.05 %" in warnings[0] and "max_dt" in warnings[0], warnings
    # the start-up speed is off here, and the warning points to it
    assert "startup_speed at its default 1" in warnings[0], warnings
    assert sum(int(r["unconverged_solves"]) for r in read_log(out_dir)) >= 1

    out_dir = tmp_path / "out_small_steps"
    code, _, err = run_cli(capsys, "run", write_scene(tmp_path, tall_column(0.001), "small.toml"),
                           "--out", out_dir, "--no-progress")
    assert code == 0, err
    assert "pressure solve stopped" not in err, err
    assert all(int(r["unconverged_solves"]) == 0 for r in read_log(out_dir))


# ------------------------------------------------------------------------------- resume
def _resume_scene(sort_interval: int):
    def edit(d):
        d["time"] = {"cfl_factor": 0.25}  # a CFL-limited step: frame times fall between steps
        d["simulation"]["sort_interval"] = sort_interval  # 1: the resumed step re-sorts
    return edit


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """Output folders of uninterrupted runs to t = 0.1, one per sort interval, made on demand."""
    done: dict[int, Path] = {}

    def get(sort_interval: int) -> Path:
        if sort_interval not in done:
            tmp = tmp_path_factory.mktemp(f"uninterrupted_{sort_interval}")
            scene = Scene.from_toml(write_scene(tmp, _resume_scene(sort_interval)))
            result = runner.run_scene(scene, tmp / "out", until=0.1, progress=True)
            assert result.status == "finished" and result.final_time >= 0.1
            assert result.frames_written == len(PvdIndex.load(tmp / "out" / "tiny.pvd"))
            done[sort_interval] = tmp / "out"
        return done[sort_interval]

    return get


@pytest.mark.parametrize("split, sort_interval", [(0.05, 1), (0.05, 20), (0.053, 20)])
def test_resume_equals_uninterrupted_run(tmp_path, capsys, uninterrupted, split, sort_interval):
    reference = uninterrupted(sort_interval)
    scene = write_scene(tmp_path, _resume_scene(sort_interval))
    out_dir = tmp_path / "out"
    code, _, err = run_cli(capsys, "run", scene, "--out", out_dir, "--until", split,
                           "--no-progress")
    assert code == 0, err
    code, _, err = run_cli(capsys, "run", scene, "--out", out_dir, "--resume", "--until", 0.1,
                           "--no-progress")
    assert code == 0, err
    assert "warning" not in err

    final_a = latest_checkpoint(reference / "checkpoints")
    final_b = latest_checkpoint(out_dir / "checkpoints")
    assert final_a.name == final_b.name
    (arrays_a, meta_a), (arrays_b, meta_b) = load_checkpoint(final_a), load_checkpoint(final_b)
    assert arrays_a.keys() == arrays_b.keys()
    for name in arrays_a:
        assert arrays_a[name].dtype == arrays_b[name].dtype, name
        assert np.array_equal(arrays_a[name], arrays_b[name]), name
    meta_a.pop("scene_source"), meta_b.pop("scene_source")  # the runs' own scene files
    assert meta_a == meta_b
    assert meta_a["step_count"] > 20  # the CFL condition, not max_dt, chose the steps
    entries_a = PvdIndex.load(reference / "tiny.pvd").entries
    assert PvdIndex.load(out_dir / "tiny.pvd").entries == entries_a
    for _, name in entries_a:
        assert (out_dir / name).read_bytes() == (reference / name).read_bytes(), name
    assert sorted(p.name for p in (out_dir / "frames").iterdir()) == \
        sorted(p.name for p in (reference / "frames").iterdir())
    assert read_log(out_dir) == read_log(reference)


def test_scene_beyond_the_memory_limit_is_refused_with_the_estimate(tmp_path, capsys,
                                                                    monkeypatch):
    monkeypatch.setattr(resources, "MEMORY_LIMIT", 16 * 1024.0)  # the scene needs 36 KiB
    scene = write_scene(tmp_path)
    out_dir = tmp_path / "out"
    for argv in (["info", scene], ["run", scene, "--out", out_dir, "--no-progress"]):
        code, _, err = run_cli(capsys, *argv)
        assert code == 2
        assert_one_error_line(err, str(scene), "[[boundaries]] #1 max = [0.4, 0.4]",
                              "~25 fluid and ~96 boundary particles",
                              "of memory, more than the 16 KiB available")
    assert not out_dir.exists()


def test_estimate_needs_no_allocation_for_huge_scenes(tmp_path):
    """The estimate counts a box's wall particles as sampling makes them, from the geometry:
    a 1e7 m tank (a billion wall particles at spacing 0.04 m) costs nothing to estimate."""
    small = runner.estimate(Scene.from_dict(BASE))
    assert (small.fluid, small.boundary) == (25, boundary_count(write_scene(tmp_path)))
    data = copy.deepcopy(BASE)
    data["simulation"]["precision"] = "float64"
    data["boundaries"] = [{"type": "box", "min": [0.0, 0.0], "max": [1e7, 1.5]}]
    estimate = runner.estimate(Scene.from_dict(data))
    assert 0.99e9 < estimate.boundary < 1.01e9 and estimate.fluid == 25
    assert estimate.bytes > 100 * 1024**3


def test_empty_output_path_is_refused(tmp_path, capsys):
    code, _, err = run_cli(capsys, "run", write_scene(tmp_path), "--out", "", "--no-progress")
    assert code == 2
    assert_one_error_line(err, "--out", "an empty path")


def test_refused_resume_creates_no_folders(tmp_path, capsys):
    out_dir = tmp_path / "new"
    code, _, err = run_cli(capsys, "run", write_scene(tmp_path), "--out", out_dir, "--resume",
                           "--no-progress")
    assert code == 1
    assert_one_error_line(err, "no valid checkpoint")
    assert not out_dir.exists()


def test_temporary_files_of_a_killed_write_are_removed(tmp_path, capsys):
    scene = write_scene(tmp_path, _set("simulation", "end_time", 0.02))
    out_dir = tmp_path / "out"
    assert run_cli(capsys, "run", scene, "--out", out_dir, "--no-progress")[0] == 0
    left = [out_dir / "frames" / ".frame_00003.vtp.k2j4.tmp",
            out_dir / "checkpoints" / ".checkpoint_00000006.h5.x9a1.tmp",
            out_dir / ".tiny.pvd.abcd.tmp", out_dir / ".log.csv.q1w2.tmp"]
    kept = out_dir / "frames" / "notes.tmp"
    for path in left + [kept]:
        path.write_bytes(b"partial")
    code, _, err = run_cli(capsys, "run", scene, "--out", out_dir, "--resume", "--until", 0.03,
                           "--no-progress")
    assert code == 0, err
    assert not any(path.exists() for path in left) and kept.exists()


def test_a_full_disk_names_the_file(tmp_path, capsys, monkeypatch):
    import errno

    from multisph.io import _atomic

    def full(path):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(_atomic, "_fsync_path", full)
    out_dir = tmp_path / "out"
    code, _, err = run_cli(capsys, "run", write_scene(tmp_path), "--out", out_dir,
                           "--no-progress")
    assert code == 1
    assert_one_error_line(err, "I/O error", str(out_dir / "frames" / "frame_00000.vtp"),
                          "No space left on device")


# ------------------------------------------------------------------- one run per folder
def test_a_second_run_on_a_locked_folder_is_refused_naming_the_first(tmp_path, capsys):
    """The folder's lock is held (here by a FolderLock of this process, a separate open file
    as another process's would be): the run exits 1 before touching the folder, naming the
    holder's process and scene; once it is released the run goes ahead."""
    import os

    from multisph.io.lock import FolderLock

    out_dir = tmp_path / "out"
    out_dir.mkdir()
    (out_dir / "frames").mkdir()
    keep = out_dir / "frames" / ".frame_00000.vtp.abc.tmp"  # the holder's write in flight
    keep.write_bytes(b"x")
    holder = FolderLock(out_dir, "other scene")
    holder.acquire()
    try:
        code, _, err = run_cli(capsys, "run", write_scene(tmp_path), "--out", out_dir,
                               "--no-progress")
        assert code == 1
        assert_one_error_line(err, f"{out_dir} is in use by another multisph run",
                              f"process {os.getpid()}", "scene 'other scene'", "--out")
        assert keep.exists() and not (out_dir / "tiny.pvd").exists()
    finally:
        holder.release()
    code, _, _ = run_cli(capsys, "run", write_scene(tmp_path), "--out", out_dir,
                         "--no-progress")
    assert code == 0 and (out_dir / "tiny.pvd").exists()


def test_the_lock_of_a_dead_run_is_not_stale(tmp_path, capsys):
    """A lock file left by a killed run (its record names a process that holds no lock) does
    not stop the next run."""
    from multisph.io.lock import LOCK_NAME

    out_dir = tmp_path / "out"
    out_dir.mkdir()
    (out_dir / LOCK_NAME).write_text('{"pid": 999999, "host": "h", "scene": "old"}')
    code, _, _ = run_cli(capsys, "run", write_scene(tmp_path), "--out", out_dir,
                         "--no-progress")
    assert code == 0


def test_another_scene_in_a_used_folder_leaves_no_index_of_the_old_one(tmp_path, capsys):
    """Scene 'tiny' (25 particles) then scene 'other' (35) in one folder: only other.pvd is left,
    and every frame it lists is the new scene's."""
    out_dir = tmp_path / "out"
    assert run_cli(capsys, "run", write_scene(tmp_path), "--out", out_dir, "--no-progress")[0] == 0
    assert (out_dir / "tiny.pvd").exists()

    def other(d):
        d["name"] = "other"
        d["fluid_blocks"][0]["max"] = [0.3, 0.2]

    code, _, err = run_cli(capsys, "run", write_scene(tmp_path, other, "other.toml"), "--out",
                           out_dir, "--no-progress")
    assert code == 0 and "replacing the outputs of an earlier run" in err
    assert sorted(p.name for p in out_dir.glob("*.pvd")) == ["other.pvd"]
    assert not (out_dir / "tiny.png").exists()
    for _, name in PvdIndex.load(out_dir / "other.pvd").entries:
        assert pv.read(out_dir / name).n_points == 35  # 7 x 5; tiny has 25


def test_log_shows_what_the_models_repaired_or_split(tmp_path):
    """log.csv carries the scalar sub-steps (mean per step), the phase switches and, for a
    mixture, the particles whose fractions the clamping and renormalisation repaired and the
    volume it moved: a boiling pot switches phases and sub-steps its heat; the central
    fraction flux of the unmixing column renormalises every particle (its -alpha div v term);
    the upwind one repairs nothing."""
    from multisph.validation import phase_change as P
    from multisph.validation.mixture import unmixing_scene

    def log(scene, name):
        out = tmp_path / name
        runner.run_scene(scene, out, progress=False)
        with open(out / "log.csv", newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        assert set(runner.LOG_COLUMNS) <= set(rows[0])
        return rows

    boil = log(Scene.from_dict(P.boiling_data(12, 0.5, latent_heat=5.0e4)), "boil")
    assert sum(int(r["phase_switches"]) for r in boil) > 0
    assert all(float(r["mean_scalar_substeps"]) >= 1.0 for r in boil[1:])
    assert all(int(r["mixture_repaired_particles"]) == 0 for r in boil)
    central = log(unmixing_scene(0.025, end_time=0.3, fraction_flux="central"), "central")
    assert sum(int(r["mixture_repaired_particles"]) for r in central) > 0
    assert sum(float(r["mixture_repaired_volume"]) for r in central) > 0.0
    upwind = log(unmixing_scene(0.025, end_time=0.3), "upwind")
    assert sum(int(r["mixture_repaired_particles"]) for r in upwind) == 0
    assert all(float(r["mean_scalar_substeps"]) == 0.0 for r in upwind)


def test_set_changes_a_key_checked_like_the_file(tmp_path, capsys):
    """--set KEY=VALUE (dotted keys, array entries counted from 1, bare words as strings)
    changes the scene before it is checked; a wrong value is refused naming the key."""
    scene = write_scene(tmp_path)
    code, out, err = run_cli(capsys, "info", scene, "--set", "simulation.particle_radius=0.01",
                             "--set", "materials.1.density=900")
    assert code == 0, err
    assert "particle radius 0.01 m" in out and "rest density 900 kg/m^3" in out
    code, _, err = run_cli(capsys, "info", scene, "--set", "pressure.solver=fast")
    assert code == 2
    assert_one_error_line(err, "[pressure] solver = 'fast'", "'dfsph'")
    code, _, err = run_cli(capsys, "info", scene, "--set", "boundaries.3.density=1")
    assert code == 2
    assert_one_error_line(err, "--set", "number them 1 to 1")
    code, _, err = run_cli(capsys, "info", scene, "--set", "no_equals_sign")
    assert code == 2
    assert_one_error_line(err, "KEY=VALUE")


def test_max_particles_coarsens_a_scene_to_fit_and_says_so(tmp_path, capsys):
    scene = write_scene(tmp_path, lambda d: d["simulation"].update(particle_radius=0.005))
    code, out, err = run_cli(capsys, "info", scene, "--max-particles", "40")
    assert code == 0, err
    count = int(out.split("fluid particles: ")[1].split()[0])
    assert 0 < count <= 40
    assert "multisph: note: --max-particles 40: particle_radius 0.005 ->" in err


def test_overlapping_fluid_blocks_are_refused_with_both_blocks_and_the_fix(tmp_path, capsys):
    """A block placed inside another without paint = true would put particles on top of each
    other (a blow-up in the first steps): refused, naming both blocks and the fix."""
    def drop(d):
        d["fluid_blocks"].append({"material": "water", "min": [0.02, 0.02],
                                  "max": [0.06, 0.06]})

    code, _, err = run_cli(capsys, "info", write_scene(tmp_path, drop))
    assert code == 2
    assert_one_error_line(err, "[[fluid_blocks]] #2", "overlaps [[fluid_blocks]] #1",
                          "paint = true")

    def painted(d):
        drop(d)
        d["fluid_blocks"][-1]["paint"] = True

    code, _, err = run_cli(capsys, "info", write_scene(tmp_path, painted))
    assert code == 0, err


def test_a_slow_start_says_why_and_a_log_gets_progress_lines(tmp_path, capsys, monkeypatch):
    """Kernels compile on first use without a word; a block still running after the notice's
    delay prints a note. With stderr not a terminal (a log file) the run prints a progress
    line now and then instead of a bar; the fuzzer's contract allows these notes."""
    import time

    from multisph.running.notice import notice_if_slow

    with notice_if_slow("compiling", after=0.01):
        time.sleep(0.2)
    assert "multisph: note: compiling" in capsys.readouterr().err
    with notice_if_slow("quick", after=5.0):
        pass
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(runner, "PLAIN_PROGRESS_S", 0.0)
    runner.run_scene(Scene.from_toml(write_scene(tmp_path)), tmp_path / "out", progress=True)
    lines = [line for line in capsys.readouterr().err.splitlines()
             if line.startswith("multisph: note: t = ")]
    assert lines and "steps/s" in lines[-1] and "s left" in lines[-1]
