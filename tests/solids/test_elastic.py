"""Elastic solids (multisph.solids): invariance, momentum, Hooke's law at every particle,
zero-energy modes, clamping, scene checks and resume."""

from __future__ import annotations

import numpy as np
import pytest

from multisph.scene import Scene, SceneError
from multisph.scene.keys import ELASTIC_METHOD_NAMES
from multisph.simulation import Simulation
from multisph.solids import ELASTIC_METHODS
from multisph.solids.base import lame_parameters

E, NU, RHO = 1e6, 0.3, 1000.0


def solid_scene(dim=2, method="peer2018", radius=0.01, size=(0.2, 0.1, 0.1), gravity=0.0,
                zero_energy=0.1, fixed=(), dt=1e-4, **elastic):
    extent = list(size[:dim])
    return {
        "simulation": {"dimension": dim, "particle_radius": radius, "end_time": 1.0,
                       "gravity": [0.0, -gravity] + [0.0] * (dim - 2)},
        "time": {"mode": "fixed", "dt": dt},
        "output": {"picture": False},
        "materials": [{"name": "rubber", "density": RHO, "elastic": {
            "method": method, "youngs_modulus": E, "poisson_ratio": NU,
            "zero_energy": zero_energy, "fixed": list(fixed), **elastic}}],
        "fluid_blocks": [{"material": "rubber", "min": [0.0] * dim, "max": extent}],
    }


def solids_at(sim, position):
    """The solids' forces and stresses with the particles moved to ``position`` (by id)."""
    solids = sim.elastic
    order = np.argsort(sim.state.particle_id)
    sim.state.position[order] = position
    solids.gather(sim)
    solids.compute_forces(sim)
    return solids


def rotation(dim, angle):
    c, s = np.cos(angle), np.sin(angle)
    if dim == 2:
        return np.array([[c, -s], [s, c]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array(
        [[1.0, 0.0, 0.0], [0.0, np.cos(0.3), -np.sin(0.3)], [0.0, np.sin(0.3), np.cos(0.3)]])


def force_scale(sim):
    """E V / d: the force of a unit strain on one particle."""
    return E * sim.particle_volume / sim.particle_diameter


def test_method_names_match_the_registry():
    assert tuple(ELASTIC_METHODS) == ELASTIC_METHOD_NAMES


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("method", ["becker2009", "peer2018"])
def test_rigid_motion_has_no_elastic_force(dim, method):
    size = (0.1, 0.06, 0.06)
    sim = Simulation(Scene.from_dict(solid_scene(dim, method, size=size)))
    rest = sim.elastic.rest
    moved = rest @ rotation(dim, 0.7).T + np.array([0.3, -0.2, 0.1][:dim])
    solids = solids_at(sim, moved)
    assert np.abs(solids.force).max() < 1e-9 * force_scale(sim)
    assert np.abs(solids.stress).max() < 1e-9 * E
    # a stretch of 1 % does give forces of the order of 1 % of the scale
    solids = solids_at(sim, rest * np.array([1.01] + [1.0] * (dim - 1)))
    assert np.abs(solids.force).max() > 1e-3 * force_scale(sim)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("method", ["becker2009", "peer2018"])
def test_elastic_forces_sum_to_zero(dim, method):
    size = (0.1, 0.06, 0.06)
    sim = Simulation(Scene.from_dict(solid_scene(dim, method, size=size)))
    rest = sim.elastic.rest
    rng = np.random.default_rng(1)
    moved = rest @ rotation(dim, 0.4).T + 0.1 * sim.particle_diameter * rng.standard_normal(
        rest.shape)
    solids = solids_at(sim, moved)
    scale = force_scale(sim)
    assert np.abs(solids.force).max() > 1e-2 * scale  # a real deformation
    assert np.abs(solids.force.sum(axis=0)).max() < 1e-10 * scale * len(rest)
    if method == "peer2018":  # an exact energy gradient: no torque either
        lever = moved - moved.mean(axis=0)
        if dim == 2:
            torque = np.sum(lever[:, 0] * solids.force[:, 1] - lever[:, 1] * solids.force[:, 0])
        else:
            torque = np.abs(np.cross(lever, solids.force).sum(axis=0)).max()
        assert abs(torque) < 1e-10 * scale * len(rest) * 0.1


@pytest.mark.parametrize("dim", [2, 3])
def test_uniaxial_stretch_gives_hookes_stress_at_every_particle(dim):
    """x = diag(1 + eps, 1 - nu' eps, ...) X: sigma_xx = E' eps and the other normal stresses
    vanish at every particle, surfaces included (E' = E / (1 - nu^2) and nu' = nu / (1 - nu)
    in 2D, plane strain; E and nu in 3D). Without the kernel-gradient correction the surface
    particles are off by more than 1 %."""
    eps = 1e-3
    size = (0.1, 0.06, 0.06)
    sim = Simulation(Scene.from_dict(solid_scene(dim, "peer2018", size=size)))
    rest = sim.elastic.rest
    if dim == 2:
        modulus, lateral = E / (1.0 - NU**2), NU / (1.0 - NU)
    else:
        modulus, lateral = E, NU
    stretch = np.array([1.0 + eps] + [1.0 - lateral * eps] * (dim - 1))
    solids = solids_at(sim, rest * stretch)
    sxx = solids.stress[:, 0, 0]
    assert np.abs(sxx / (modulus * eps) - 1.0).max() < 0.01
    for a in range(1, dim):
        assert np.abs(solids.stress[:, a, a]).max() < 0.01 * modulus * eps
    # the same without the correction (L = I): the surface rows miss by more than 1 %
    solids.correction[:] = np.eye(dim)
    solids.compute_forces(sim)
    assert np.abs(solids.stress[:, 0, 0] / (modulus * eps) - 1.0).max() > 0.05


def test_lame_parameters():
    mu, lam = lame_parameters(E, NU)
    assert mu == pytest.approx(E / 2.6)
    assert lam == pytest.approx(E * 0.3 / (1.3 * 0.4))
    # E and nu back from mu and lambda
    assert mu * (3 * lam + 2 * mu) / (lam + mu) == pytest.approx(E)
    assert lam / (2 * (lam + mu)) == pytest.approx(NU)


def checkerboard_amplitude(sim, sign, interior):
    order = np.argsort(sim.state.particle_id)
    u = sim.state.position[order] - sim.elastic.rest
    return float(np.mean(sign[interior] * u[interior, 1]))


@pytest.mark.parametrize("method", ["peer2018", "kugelstadt2021"])
def test_checkerboard_mode_decays_with_zero_energy_control_only(method):
    """A checkerboard displacement (0.2 % of a spacing, so that the pressure solve's
    second-order response stays small) of a 20 x 20 block clamped on its outer three rows:
    every interior deformation gradient stays the identity (a zero-energy mode of SPH) and
    the interior's elastic force vanishes. Without the control the mode keeps oscillating at
    more than 30 % of its start over the last third of 60 steps; with it the implicit steps
    remove it (below 5 %)."""
    size = 0.4
    frame = [{"min": [-1.0, -1.0], "max": [0.06, 9.0]}, {"min": [size - 0.06, -1.0],
                                                        "max": [9.0, 9.0]},
             {"min": [-1.0, -1.0], "max": [9.0, 0.06]}, {"min": [-1.0, size - 0.06],
                                                        "max": [9.0, 9.0]}]
    late = {}
    for zero_energy in (0.0, 0.1):
        scene = solid_scene(2, method, size=(size, size), zero_energy=zero_energy, dt=1e-3,
                            fixed=frame)
        sim = Simulation(Scene.from_dict(scene))
        rest = sim.elastic.rest
        cells = np.rint(rest / sim.particle_diameter - 0.5).astype(int)
        sign = np.where((cells[:, 0] + cells[:, 1]) % 2 == 0, 1.0, -1.0)
        sign[sim.elastic.clamped] = 0.0
        interior = np.all(np.abs(rest - 0.5 * size) < 0.05, axis=1)
        delta = 0.002 * sim.particle_diameter
        solids = solids_at(sim, rest + np.stack([0.0 * sign, delta * sign], axis=1))
        assert np.abs(solids.deformation[interior] - np.eye(2)).max() < 1e-12
        if zero_energy == 0.0:
            assert np.abs(solids.force[interior]).max() < 1e-12 * force_scale(sim)
        else:  # the control pushes every interior particle back
            pushed = solids.force[interior, 1] * sign[interior]
            assert np.all(pushed < -1e-3 * zero_energy * force_scale(sim) * 0.002)
        sim.state_changed()
        start = checkerboard_amplitude(sim, sign, interior)
        history = []
        for _ in range(60):
            sim.step()
            history.append(checkerboard_amplitude(sim, sign, interior) / start)
        late[zero_energy] = max(abs(a) for a in history[40:])
    assert late[0.0] > 0.3
    assert late[0.1] < 0.05


@pytest.mark.parametrize("method", ELASTIC_METHOD_NAMES)
def test_clamped_particles_stay_and_the_rest_sags(method):
    """A short beam clamped at x <= 0.02 under gravity: the clamped particles do not move,
    the free end sags."""
    dt = 2e-5 if method == "becker2009" else 2e-4
    scene = solid_scene(2, method, radius=0.005, size=(0.2, 0.04), gravity=9.81, dt=dt,
                        fixed=[{"min": [-1.0, -1.0], "max": [0.02, 1.0]}])
    sim = Simulation(Scene.from_dict(scene))
    start = sim.state.position.copy()[np.argsort(sim.state.particle_id)]
    clamped = sim.elastic.clamped.copy()
    sim.run_until(0.01)
    now = sim.state.position[np.argsort(sim.state.particle_id)]
    assert clamped.sum() == 2 * 4  # two columns of four
    assert np.abs(now[clamped] - start[clamped]).max() == 0.0
    tip = start[:, 0] > 0.18
    assert np.all(now[tip, 1] < start[tip, 1])


def test_explicit_method_limits_the_step():
    scene = solid_scene(2, "becker2009", dt=1.0)
    scene["time"] = {"mode": "cfl", "max_dt": 1.0}
    sim = Simulation(Scene.from_dict(scene))
    sim.step()
    mu, lam = lame_parameters(E, NU)
    speed = np.sqrt((lam + 2 * mu + 2 * 0.1 * E) / RHO)
    assert sim.dt <= 0.4 * sim.particle_diameter / speed * (1 + 1e-12)


def test_frames_carry_displacement_and_stress():
    scene = solid_scene(2, "peer2018", size=(0.1, 0.04), gravity=9.81,
                        fixed=[{"min": [-1.0, -1.0], "max": [0.02, 1.0]}])
    sim = Simulation(Scene.from_dict(scene))
    for _ in range(20):
        sim.step()
    fields = sim.point_fields()
    assert fields["displacement"].shape == (sim.state.count, 2)
    assert np.abs(fields["displacement"]).max() > 0.0
    assert fields["von_mises_stress"].max() > 0.0
    assert fields["equivalent_strain"].max() > 0.0
    free = ~sim.elastic.clamped[sim.elastic.e_of_id[sim.state.particle_id]]
    assert np.abs(fields["displacement"][~free]).max() == 0.0


@pytest.mark.parametrize("change, message", [
    ({"youngs_modulus": -1.0}, "elastic.youngs_modulus = -1.0: must lie in"),
    ({"poisson_ratio": 0.5}, "elastic.poisson_ratio = 0.5: must lie in [0.0, 0.49]"),
    ({"method": "hooke"}, "elastic.method = 'hooke': allowed values are"),
    ({"stiffness": 1.0}, "elastic.stiffness = 1.0: unknown key"),
    ({"fixed": [{"min": [0.0, 0.0], "max": [0.0, 1.0]}]}, "elastic.fixed #1 max = [0.0, 1.0]"),
])
def test_bad_elastic_tables_are_refused(change, message):
    scene = solid_scene()
    scene["materials"][0]["elastic"].update(change)
    with pytest.raises(SceneError) as info:
        Scene.from_dict(scene, source="beam.toml")
    assert "beam.toml: [[materials]] #1" in str(info.value)
    assert message in str(info.value)


def test_elastic_emitters_and_mixtures_are_refused():
    scene = solid_scene()
    scene["emitters"] = [{"material": "rubber", "position": [0.5, 0.5], "velocity": 1.0,
                          "width": 3}]
    with pytest.raises(SceneError, match=r"\[\[emitters\]\] #1 material = 'rubber': is an "
                                         "elastic solid"):
        Scene.from_dict(scene, source="beam.toml")


def test_two_blocks_are_two_bodies():
    scene = solid_scene(size=(0.1, 0.04))
    scene["fluid_blocks"].append({"material": "rubber", "min": [0.1, 0.0], "max": [0.2, 0.04]})
    sim = Simulation(Scene.from_dict(scene))
    solids = sim.elastic
    owner = np.repeat(np.arange(solids.count), np.diff(solids.start))
    left = solids.rest[:, 0] < 0.1
    assert np.all(left[owner] == left[solids.index])  # no bond across the blocks


def test_a_solid_gets_a_surface_mesh_per_frame_that_follows_it(tmp_path):
    """``multisph export --format surface`` gives each elastic material its closed surface per
    frame (the liquid-surface reconstruction per material): a 3D block moving at 0.5 m/s
    without gravity has its volume (within 5 %) and its surface's centroid moves with it."""
    import trimesh

    from multisph import cli
    from multisph.runner import run_scene

    scene = solid_scene(3, "peer2018", radius=0.005, size=(0.1, 0.1, 0.1), dt=1e-3)
    scene["fluid_blocks"][0]["velocity"] = [0.5, 0.0, 0.0]
    scene["simulation"].update(end_time=0.04, domain_min=[-0.1] * 3, domain_max=[0.3] * 3)
    scene["output"] = {"fps": 50, "picture": False}
    run_scene(Scene.from_dict(scene), tmp_path / "run", progress=False)
    assert cli.main(["export", str(tmp_path / "run"), "--format", "surface",
                     "--out", str(tmp_path / "out")]) == 0
    files = sorted((tmp_path / "out" / "surface").glob("*_rubber.obj"))
    assert len(files) == 3
    meshes = [trimesh.load(path, process=True) for path in files]
    sim = Simulation(Scene.from_dict(scene))
    volume = sim.state.count * sim.particle_volume  # 10 x 10 x 10
    for mesh in meshes:
        assert mesh.is_watertight
        assert abs(mesh.volume / volume - 1.0) < 0.05
    moved = meshes[-1].centroid - meshes[0].centroid
    assert moved[0] == pytest.approx(0.5 * 0.04, rel=0.05)
    assert abs(moved[1]) < 1e-3 and abs(moved[2]) < 1e-3
