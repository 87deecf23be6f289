"""MPI domain decomposition (multisph.parallel): P = 1..4 processes (oversubscribed on two
cores) give the particles of one process without MPI, for WCSPH, DFSPH and IISPH, density
contrast with interfacial tension and surface tension; migration keeps the count; a run
whose fluid starts on one process is re-balanced; without the halo or the refresh of its
densities the particles differ (so the equality can fail); a process killed with SIGKILL is
resumed, on the same and on another number of processes, to the uninterrupted run's state."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from multisph.io.checkpoint import latest_checkpoint, load_checkpoint
from multisph.parallel.domain import REBALANCE

HERE = Path(__file__).parent
DRIVER = HERE / "mpi_driver.py"
STEPS = 100

BASE = """
[simulation]
dimension = 2
particle_radius = 0.01
precision = "float64"
[[materials]]
name = "water"
density = 1000.0
{materials}
[[boundaries]]
type = "box"
min = [0.0, 0.0]
max = [1.2, 0.8]
layers = 2
"""
WATER = """
[[fluid_blocks]]
material = "water"
min = [0.0, 0.0]
max = [0.4, 0.6]
"""
SCENES = {
    # the three solvers on a dam break (600 particles)
    "wcsph": '[pressure]\nsolver = "wcsph"\n[viscosity]\nmethod = "xsph"\nxsph_factor = 0.01\n'
             + BASE.format(materials="") + WATER,
    "dfsph": '[pressure]\nsolver = "dfsph"\n[viscosity]\nmethod = "xsph"\nxsph_factor = 0.01\n'
             + BASE.format(materials="") + WATER,
    "iisph": '[pressure]\nsolver = "iisph"\n[viscosity]\nmethod = "xsph"\nxsph_factor = 0.01\n'
             + BASE.format(materials="") + WATER,
    # two fluids meeting: density contrast, Morris viscosity, CSF interfacial tension
    "contrast": """[time]\nmax_dt = 0.001\n[pressure]\nsolver = "dfsph"
[viscosity]\nmethod = "morris1997"\n[multiphase]\nformulation = "density_contrast"
[interfacial_tension]\nmethod = "morris2000"
[[interfaces]]\nmaterials = ["water", "oil"]\ntension = 0.05
""" + BASE.format(materials='[[materials]]\nname = "oil"\ndensity = 800.0\nviscosity = 1.0e-3\n')
    + """
[[fluid_blocks]]\nmaterial = "water"\nmin = [0.0, 0.0]\nmax = [0.3, 0.5]
[[fluid_blocks]]\nmaterial = "oil"\nmin = [0.9, 0.0]\nmax = [1.2, 0.5]
""",
    # heat from a hot obstacle, a source and a flux wall, and a dye, in sub-steps
    "heat": """[pressure]\nsolver = "dfsph"\n[viscosity]\nmethod = "xsph"\nxsph_factor = 0.01
[heat]\nmethod = "cleary1999"
sources = [{ min = [0.0, 0.0], max = [0.2, 0.2], power = 2000.0 }]
[concentration]\nmethod = "cleary1999"\nspecies = ["dye"]
""" + BASE.format(materials="conductivity = 1.0e6\nspecific_heat = 4180.0\n"
                  "temperature = 290.0\ndiffusivity = { dye = 1e-3 }\n") + """
[[boundaries]]\ntype = "box_obstacle"\nmin = [0.6, 0.0]\nmax = [0.8, 0.08]\nlayers = 2
thermal = "temperature"\ntemperature = 360.0
[[boundaries]]\ntype = "box_obstacle"\nmin = [1.0, 0.0]\nmax = [1.1, 0.3]\nlayers = 2
thermal = "flux"\nheat_flux = 5000.0
[[fluid_blocks]]\nmaterial = "water"\nmin = [0.0, 0.0]\nmax = [0.4, 0.6]
concentration = { dye = 1.0 }
""",
    # Ren et al.'s mixture of two phases settling (WCSPH, Morris viscosity)
    "mixture": """[pressure]\nsolver = "wcsph"\nsound_speed = 20.0\n[viscosity]
method = "morris1997"\n[mixture]\nmodel = "ren2014"\nslip = 5e-5
""" + BASE.format(materials='viscosity = 1e-3\n[[materials]]\nname = "light"\ndensity = 500.0\n'
                  'viscosity = 1e-3\n') + """
[[fluid_blocks]]\nfractions = { water = 0.5, light = 0.5 }\nmin = [0.0, 0.0]\nmax = [0.4, 0.6]
""",
    # the heat scene with the particles held still (only the transport steps)
    "still": None,
    # a block melting on hot walls (enthalpy, expansion, density contrast, Morris viscosity)
    "phase": """[time]\nmax_dt = 0.001\n[pressure]\nsolver = "dfsph"\n[viscosity]
method = "morris1997"\n[multiphase]\nformulation = "density_contrast"
[heat]\nmethod = "cleary1999"\n[phase_change]\nmethod = "enthalpy"
""" + BASE.format(materials="""viscosity = 0.05\nconductivity = 2.0e5\nspecific_heat = 1000.0
temperature = 300.0\nchanges_to = "liquid"\ntransition_temperature = 310.0
latent_heat = 1000.0\nthermal_expansion = 0.001
[[materials]]\nname = "liquid"\ndensity = 950.0\nviscosity = 1.0e-3\nconductivity = 2.0e5
specific_heat = 1000.0\ntemperature = 320.0\nthermal_expansion = 0.001
""").replace('layers = 2\n', 'layers = 2\nthermal = "temperature"\ntemperature = 400.0\n')
    + """[[fluid_blocks]]\nmaterial = "water"\nmin = [0.0, 0.0]\nmax = [0.4, 0.4]\n""",
    # DFSPH's conjugate gradients on unclamped sources: a step of water levelling in a closed box
    "cg": """[pressure]\nsolver = "dfsph"\nclamp_negative = false\n[viscosity]\nmethod = "xsph"
xsph_factor = 0.01
""" + BASE.format(materials="").replace("max = [1.2, 0.8]", "max = [1.0, 0.4]") + """
[[fluid_blocks]]\nmaterial = "water"\nmin = [0.0, 0.0]\nmax = [0.6, 0.4]
[[fluid_blocks]]\nmaterial = "water"\nmin = [0.6, 0.0]\nmax = [1.0, 0.2]
""",
    # a jet from an emitter with walls into a pool; "reuse" takes the pool's particles back
    "emit": """[pressure]\nsolver = "dfsph"\n[viscosity]\nmethod = "xsph"\nxsph_factor = 0.01
""" + BASE.format(materials="") + """
[[fluid_blocks]]\nmaterial = "water"\nmin = [0.0, 0.0]\nmax = [0.4, 0.2]
[[emitters]]\nmaterial = "water"\nposition = [0.1, 0.6]\ndirection = [1.0, 0.0]
velocity = 1.5\nwidth = 6\nwalls = true\nreuse_box_min = [0.0, 0.0]\nreuse_box_max = [1.2, 0.8]
""",
    "reuse": None,
    # two dynamic boxes falling into a tank (DFSPH, strong coupling, no-slip walls) and a
    # kinematic paddle turning; "weak": the boxes under WCSPH (weak coupling)
    "bodies": """[time]\nmax_dt = 0.001\n[pressure]\nsolver = "dfsph"\n[viscosity]
method = "morris1997"\nboundary = "no_slip"
""" + BASE.format(materials="viscosity = 1.0e-3\n") + """
[[fluid_blocks]]\nmaterial = "water"\nmin = [0.0, 0.0]\nmax = [1.2, 0.3]
[[boundaries]]\ntype = "box_obstacle"\nmin = [0.2, 0.32]\nmax = [0.3, 0.42]
motion = "dynamic"\ndensity = 500.0
[[boundaries]]\ntype = "box_obstacle"\nmin = [0.7, 0.32]\nmax = [0.8, 0.42]
motion = "dynamic"\ndensity = 800.0
[[boundaries]]\ntype = "box_obstacle"\nmin = [0.47, 0.1]\nmax = [0.53, 0.2]
motion = "kinematic"\nangular_velocity = 3.0
""",
    "weak": None,
    # Weiler's implicit viscosity (its conjugate gradients with exact dot products)
    "visc": '[pressure]\nsolver = "dfsph"\n[viscosity]\nmethod = "weiler2018"\n'
            + BASE.format(materials="viscosity = 0.05\n") + WATER,
    # a dam break against an obstacle and a floating box given by volume maps
    "maps": """[pressure]\nsolver = "dfsph"\n[viscosity]\nmethod = "xsph"\nxsph_factor = 0.01
[boundary_handling]\nrepresentation = "volume_map"
""" + BASE.format(materials="").replace("max = [1.2, 0.8]\nlayers = 2", "max = [1.6, 0.8]") + """
[[fluid_blocks]]\nmaterial = "water"\nmin = [0.0, 0.0]\nmax = [0.4, 0.5]
[[fluid_blocks]]\nmaterial = "water"\nmin = [0.8, 0.0]\nmax = [1.6, 0.1]
[[boundaries]]\ntype = "box_obstacle"\nmin = [0.6, 0.0]\nmax = [0.7, 0.12]
[[boundaries]]\ntype = "box_obstacle"\nmin = [1.1, 0.105]\nmax = [1.26, 0.165]
motion = "dynamic"\ndensity = 500.0
""",
    # DFSPH with Lind's shifting after XSPH (it reads the corrected velocities)
    "shift": '[pressure]\nsolver = "dfsph"\n[shifting]\nmethod = "lind2012"\n[viscosity]\n'
             'method = "xsph"\nxsph_factor = 0.01\n' + BASE.format(materials="") + WATER,
    # the divergence-free mixture: a miscible pair and an immiscible phase (DFSPH)
    "jiang": """[pressure]\nsolver = "dfsph"\n[viscosity]\nmethod = "morris1997"
[mixture]\nmodel = "jiang2020"\nslip = 5e-5\ngroups = [["water", "light"], ["oil"]]
""" + BASE.format(materials="""viscosity = 1e-3
[[materials]]\nname = "light"\ndensity = 800.0\nviscosity = 1e-3
[[materials]]\nname = "oil"\ndensity = 900.0\nviscosity = 1e-3
""") + """
[[fluid_blocks]]\nfractions = { water = 0.5, light = 0.5 }\nmin = [0.0, 0.0]\nmax = [0.4, 0.6]
[[fluid_blocks]]\nfractions = { oil = 1.0 }\nmin = [0.8, 0.0]\nmax = [1.2, 0.3]
""",
    # Akinci's cohesion, curvature and adhesion: three passes between refreshes
    "tension": """[pressure]\nsolver = "wcsph"\n[viscosity]\nmethod = "xsph"\nxsph_factor = 0.01
[surface_tension]\nmethod = "akinci2013"
""" + BASE.format(materials="surface_tension = 0.5\nadhesion = 0.5\n") + """
[[fluid_blocks]]\nmaterial = "water"\nmin = [0.1, 0.0]\nmax = [0.5, 0.4]
""",
}


def _mpiexec() -> str:
    """The launcher of the MPICH wheel beside this Python (the test extra installs it)."""
    beside = Path(sys.executable).parent / "mpiexec"
    found = str(beside) if beside.exists() else shutil.which("mpiexec")
    assert found, "mpiexec not found: pip install -e '.[test]' installs MPICH's wheel"
    return found


def _environment() -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PMI_", "OMPI_", "PMIX"))}
    env.pop("NUMBA_NUM_THREADS", None)
    return env


# the mixture's solid phases as the examples set them (float32): an elastic, dissolving salt
# layer under stirred water, and a dam break into a porous bank
EXAMPLES = ("salt_layer_2d", "porous_dam_2d")


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("scenes")
    for name, text in SCENES.items():
        (folder / f"{name}.toml").write_text(f'name = "{name}"\n' + text, encoding="utf-8")
    for name in EXAMPLES:
        shutil.copy(HERE.parents[1] / "examples" / f"{name}.toml", folder / f"{name}.toml")
    return folder


@pytest.fixture(scope="module")
def serial(scene_dir, tmp_path_factory) -> Path:
    """Every scene stepped on one process without MPI, in a process of its own after a first
    run that compiled and cached every kernel: so the reference runs the cached code that the
    MPI processes load. (A kernel compiled in the process that runs it can differ from its
    cached copy in the last bit: measured for the divergence-free mixture, whose time step at
    step 66 came out one unit in the last place apart; docs/limitations.md.)"""
    names = [str(scene_dir / f"{name}.toml") for name in (*SCENES, *EXAMPLES)]
    warm, out = tmp_path_factory.mktemp("warm"), tmp_path_factory.mktemp("serial")
    for folder in (warm, out):
        done = subprocess.run([sys.executable, str(DRIVER), str(folder), str(STEPS), *names],
                              capture_output=True, text=True, timeout=900, env=_environment())
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return out


@pytest.fixture(scope="module")
def launched(scene_dir, tmp_path_factory):
    """``launched(P, names, *flags)``: the driver on P processes (each set run once)."""
    done: dict = {}

    def launch(processes: int, names: tuple[str, ...], *flags: str) -> Path:
        key = (processes, names, flags)
        if key not in done:
            out = tmp_path_factory.mktemp(f"p{processes}")
            cmd = [_mpiexec(), "-n", str(processes), sys.executable, str(DRIVER), str(out),
                   str(STEPS), *flags, *(str(scene_dir / f"{n}.toml") for n in names)]
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                                  env=_environment())
            assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
            done[key] = out
        return done[key]

    return launch


def _load(folder: Path, name: str) -> dict:
    with np.load(folder / f"{name}.npz") as data:
        return {k: data[k] for k in data.files}


def _assert_same(one: dict, many: dict, rtol: float) -> None:
    np.testing.assert_array_equal(many["particle_id"], one["particle_id"])
    for field in ("position", "velocity", "density", "pressure"):
        scale = float(np.max(np.abs(one[field]))) or 1.0
        deviation = float(np.max(np.abs(many[field] - one[field])))
        assert deviation <= rtol * scale, (field, deviation / scale)
    np.testing.assert_array_equal(many["pressure_iterations"], one["pressure_iterations"])
    np.testing.assert_array_equal(many["divergence_iterations"], one["divergence_iterations"])
    np.testing.assert_array_equal(many["dt"], one["dt"])


# the process counts of each scene: P = 1..4 for WCSPH, the others on 2 and 3
SCENES["reuse"] = SCENES["emit"].replace("reuse_box_min = [0.0, 0.0]",
                                         "reuse_box_min = [0.0, 0.05]")
SCENES["weak"] = SCENES["bodies"].replace('solver = "dfsph"', 'solver = "wcsph"')
SCENES["still"] = SCENES["heat"].replace("[simulation]\n", "[simulation]\nflow = false\n", 1)

RUNS = {1: ("wcsph",), 2: ("wcsph", "dfsph", "iisph", "contrast", "heat", "mixture", "phase",
            "still", "reuse", "weak", "jiang", "salt_layer_2d", "porous_dam_2d"),
        3: ("wcsph", "dfsph", "contrast", "tension", "heat", "mixture", "phase", "shift", "cg",
            "emit", "bodies", "maps", "visc"),
        4: ("wcsph", "contrast")}


@pytest.mark.parametrize("processes", [1, 2, 3, 4])
def test_wcsph_dam_break_equals_one_process(serial, launched, processes):
    """100 steps of the WCSPH dam break: positions to 1e-12 relative, the count exact."""
    many = _load(launched(processes, RUNS[processes]), "wcsph")
    one = _load(serial, "wcsph")
    _assert_same(one, many, 1e-12)
    assert np.all(many["count"] == one["position"].shape[0])


@pytest.mark.parametrize(("processes", "name"), [(2, "dfsph"), (3, "dfsph"), (2, "iisph"),
                                                 (2, "contrast"), (3, "contrast"),
                                                 (4, "contrast"), (3, "tension"),
                                                 (2, "heat"), (3, "heat"), (2, "mixture"),
                                                 (3, "mixture"), (2, "phase"), (3, "phase"),
                                                 (3, "shift"), (2, "still"), (3, "cg"),
                                                 (3, "emit"), (2, "reuse"), (3, "bodies"),
                                                 (2, "weak"), (3, "maps"), (3, "visc"),
                                                 (2, "jiang"), (2, "salt_layer_2d"),
                                                 (2, "porous_dam_2d")])
def test_models_equal_one_process(serial, launched, processes, name):
    """DFSPH and IISPH (the same iteration counts), density contrast with Morris viscosity
    and CSF tension, Akinci's surface tension, heat with a dye (their sub-steps, the
    temperatures and concentrations too), heat with `flow = false`, a block melting (the
    same phase switches every step), Lind's shifting after XSPH, DFSPH's conjugate gradients
    (exact dot products), an emitter's rows and its reuse of the lowest ids, dynamic bodies
    under strong and weak coupling with a kinematic paddle (the bodies' poses and velocities
    bit for bit), walls and a floating box given by volume maps, Weiler's implicit viscosity
    (the same iterations), Ren's and the divergence-free mixture (the volume fractions
    too) and the mixture's solid phases (an elastic, dissolving layer; a porous bank):
    positions to 1e-10 relative."""
    one = _load(serial, name)
    many = _load(launched(processes, RUNS[processes]), name)
    _assert_same(one, many, 1e-10)
    if name in ("dfsph", "iisph", "contrast", "cg"):
        assert np.all(one["pressure_iterations"] >= 2)  # every solve refreshes the ghosts
    if name in ("heat", "phase", "still"):
        np.testing.assert_array_equal(many["scalar_substeps"], one["scalar_substeps"])
        assert one["scalar_substeps"].max() > 1
        for field in ("temperature", "concentration_dye")[:1 if name == "phase" else 2]:
            scale = float(np.max(np.abs(one[field])))
            assert float(np.max(np.abs(many[field] - one[field]))) <= 1e-10 * scale, field
        start = 300.0 if name == "phase" else 290.0  # the walls and the source heat it
        assert one["temperature"].max() > start + (1e-3 if name == "still" else 1.0)
    if name == "phase":  # the block melts from its walls: the same switches every step
        np.testing.assert_array_equal(many["phase_switches_per_step"],
                                      one["phase_switches_per_step"])
        assert one["phase_switches_per_step"].sum() > 10
    if name == "emit":  # the jet's rows join the pool on every process's side
        assert many["count"][-1] > many["count"][0] + 60
        np.testing.assert_array_equal(many["count"], one["count"])
    if name == "reuse":  # the rows take the pool's lowest ids instead of new particles
        assert np.all(one["count"] == one["count"][0])  # (the same rows grow "emit")
    if name == "visc":  # the viscous solve iterates, the same number of times
        np.testing.assert_array_equal(many["viscosity_iterations"], one["viscosity_iterations"])
        assert one["viscosity_iterations"].min() >= 1
    if name in ("bodies", "weak", "maps"):  # the bodies' poses and velocities: the same bits
        np.testing.assert_array_equal(many["bodies"], one["bodies"])
        moved = 1 if name == "maps" else 2  # the boxes (maps: the floating box) moved
        assert np.all(np.abs(one["bodies"][:moved, 7:10]).max(axis=1) > 1e-3)
    if name in EXAMPLES:  # the solid phases' stress, skeleton and dissolution: the same bits
        for field in ("volume_fraction", "phase_stress", "solid_particle"):
            if field in one:
                np.testing.assert_array_equal(many[field], one[field], err_msg=field)
    if name in ("mixture", "jiang"):
        scale = float(np.max(np.abs(one["volume_fraction"])))
        assert float(np.max(np.abs(many["volume_fraction"] - one["volume_fraction"]))) \
            <= 1e-10 * scale
        assert float(np.ptp(one["volume_fraction"][:, 0])) > 0.01  # the phases separate


def test_particles_migrate_and_the_count_stays_exact(serial, launched):
    """Particles cross the cuts (the dam break's front runs through every piece), and the
    pieces' counts add up to the particles at every step."""
    many = _load(launched(3, RUNS[3]), "dfsph")
    assert int(many["migrated"]) > 50
    assert np.all(many["count"] == 600)


def test_fluid_on_one_process_is_rebalanced(serial, launched):
    """Pieces cut so that process 0 owns every particle are re-cut at the first step: every
    step runs within the 10 % imbalance, and the particles are those of one process."""
    many = _load(launched(2, ("dfsph",), "--skew"), "dfsph")
    assert int(many["recuts"]) >= 2  # the start's cut and the re-cut of the skewed pieces
    assert float(many["imbalance"].max()) <= REBALANCE
    _assert_same(_load(serial, "dfsph"), many, 1e-12)


@pytest.mark.parametrize("flag", ["--depth=0", "--no-field-refresh"])
def test_without_the_halo_or_its_refresh_the_particles_differ(serial, launched, flag):
    """No ghosts at all (measured: a blow-up at step 34), or ghosts whose densities are their
    own incomplete sums instead of their owners' (the refresh after the density pass off),
    change DFSPH's particles: the equality checks above can fail."""
    many = _load(launched(2, ("dfsph",), flag), "dfsph")
    one = _load(serial, "dfsph")
    assert not one["blew_up"]
    assert many["blew_up"] or float(np.max(np.abs(many["position"] - one["position"]))) > 1e-6


# ---------------------------------------------------------------- the command line
def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            children.setdefault(int(stat.rsplit(")", 1)[1].split()[1]), []).append(
                int(entry.name))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


RUN_ARGS = ["--until", "0.4", "--no-progress", "--set", "output.checkpoint_every=1",
            "--set", "output.fps=100"]


def _cli(processes: int, scene: Path, out: Path, *extra: str):
    return subprocess.run([_mpiexec(), "-n", str(processes), sys.executable, "-m", "multisph",
                           "run", str(scene), "--out", str(out), *RUN_ARGS, *extra],
                          capture_output=True, text=True, timeout=600, env=_environment())


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_kill_9_then_resume_on_the_same_and_another_count(scene_dir, tmp_path):
    """`mpiexec -n 2 multisph run` with one process killed by SIGKILL after step 100; the
    run folder resumed with `--resume` on 2 and on 3 processes ends in the checkpoint and the
    frames of the uninterrupted run on one process, bit for bit."""
    from multisph.runner import run_scene
    from multisph.scene import Scene

    scene = scene_dir / "dfsph.toml"
    full = tmp_path / "full"
    run_scene(Scene.from_toml(scene, ["output.checkpoint_every=1", "output.fps=100"]),
              full, until=0.4, progress=False)
    killed = tmp_path / "killed"
    proc = subprocess.Popen([_mpiexec(), "-n", "2", sys.executable, "-m", "multisph", "run",
                             str(scene), "--out", str(killed), *RUN_ARGS],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=_environment())
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline:
            step = max((int(p.stem.split("_")[1])
                        for p in (killed / "checkpoints").glob("checkpoint_*.h5")), default=0) \
                if (killed / "checkpoints").is_dir() else 0
            if step >= 100 or proc.poll() is not None:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the run ended before it could be killed"
        ranks = [p for p in _descendants(proc.pid)
                 if b"multisph" in Path(f"/proc/{p}/cmdline").read_bytes()]
        assert len(ranks) == 2
        os.kill(ranks[-1], signal.SIGKILL)
        assert proc.wait(timeout=120) != 0
    finally:
        if proc.poll() is None:
            proc.kill()
    again = tmp_path / "again"
    shutil.copytree(killed, again)
    # a lock left by the killed run names a dead process: the resumed run takes the folder
    for processes, folder in ((2, killed), (3, again)):
        done = _cli(processes, scene, folder, "--resume")
        assert done.returncode == 0, done.stderr[-2000:]
        a, meta_a = load_checkpoint(latest_checkpoint(full / "checkpoints"))
        b, meta_b = load_checkpoint(latest_checkpoint(folder / "checkpoints"))
        assert meta_b["step_count"] == meta_a["step_count"]
        for name in a:
            np.testing.assert_array_equal(b[name], a[name], err_msg=name)
        frames = sorted(p.name for p in (full / "frames").iterdir())
        assert sorted(p.name for p in (folder / "frames").iterdir()) == frames
        assert (folder / "frames" / frames[-1]).read_bytes() == \
            (full / "frames" / frames[-1]).read_bytes()


def test_unsupported_models_are_refused(tmp_path):
    """A scene with Adami's wall pressure under mpiexec: one error line naming what does not
    run on several processes and its key, exit status 2."""
    scene = tmp_path / "walls.toml"
    scene.write_text('name = "walls"\n' + SCENES["dfsph"].replace(
        '[viscosity]', '[boundary_handling]\npressure = "adami2012"\n[viscosity]', 1),
        encoding="utf-8")
    done = _cli(2, scene, tmp_path / "out")
    assert done.returncode == 2, done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("multisph: error")]
    assert len(errors) == 1 and "Adami's wall pressure" in errors[0], done.stderr
    assert "[boundary_handling] pressure" in errors[0], done.stderr
