"""Volume maps in the solvers (multisph.boundary.maps): the grids' fields against exact
integrals, the virtual boundary particles, and tanks, bodies and walls given by maps."""

import numpy as np
import pytest

from multisph import Scene, Simulation
from multisph.bodies.forces import entry_forces
from multisph.boundary.maps import MIN_THICKNESS, PSI, VOLUME, build_map
from multisph.boundary.volume_map import volume_map_values
from multisph.scene import SceneError
from multisph.validation.maps import sample_map as sample

H = 0.04


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MULTISPH_CACHE", str(tmp_path / "cache"))


@pytest.mark.parametrize("d, fraction", [(0.0, 0.5), (0.25, 0.3164), (0.5, 0.1563),
                                         (0.75, 0.0430)])
def test_a_maps_volume_beside_a_face_is_the_spherical_cap(d, fraction):
    """Between the nodes of a 3D map (h / 3), beside the face of a box: V_B(d) / (4/3 pi h^3)
    = (1 - d/h)^2 (2 + d/h) / 4 within 1e-3 and Psi the half-space's kernel mass."""
    box = {"type": "box_obstacle", "min": [-0.2, -0.2, -0.2], "max": [0.2, 0.2, 0.2]}
    grid = build_map(box, 3, H, 0, 3)
    point = np.array([[0.0123, 0.2 + d * H, -0.0311]])  # off the nodes, far from the edges
    values = sample(grid, point, 3)[0]
    assert abs(values[VOLUME] / (4.0 / 3.0 * np.pi * H**3) - fraction) < 1e-3
    _, psi, _ = volume_map_values(box, point, H, directions=4000)
    assert abs(values[PSI] - psi[0]) < 1e-3


@pytest.mark.parametrize("kind", ["box", "box_obstacle", "sphere"])
def test_a_2d_maps_fields_match_the_ray_integrals_at_corners_and_curves(kind):
    """Psi within 2e-3 and grad Psi within 1 % of its largest value at random points within a
    support of a box's corner (container and obstacle) and around a disc, against 2048
    directions (measured: 6.6e-4 and 0.2 % at a corner). Without the interpolation of the
    whole fields across the corner's kink the residuals jump there (0.1 in grad Psi h)."""
    if kind == "sphere":
        spec = {"type": "sphere", "center": [0.0, 0.0], "radius": 0.1}
    else:
        spec = {"type": kind, "min": [-0.1, -0.1], "max": [0.1, 0.1]}
    grid = build_map(spec, 2, H, 0, 8)
    rng = np.random.default_rng(2)
    points = rng.uniform(0.1 - 1.2 * H, 0.1 + H, (200, 2))
    _, psi, gradient = volume_map_values(spec, points, H, directions=2048)
    values = sample(grid, points, 2)
    assert np.abs(values[:, PSI] - psi).max() < 2e-3
    error = np.abs(values[:, 2:4] - gradient).max()
    assert error < 0.01 * np.abs(gradient).max()


def tank(representation: str, solver: str = "dfsph", depth: float = 0.4,
         width: float = 0.2, radius: float = 0.005, **more) -> Simulation:
    return Simulation(Scene.from_dict({
        "name": "tank", "simulation": {"dimension": 2, "particle_radius": radius},
        "pressure": {"solver": solver},
        "boundary_handling": {"representation": representation, **more},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0, 0], "max": [width, depth]}],
        "boundaries": [{"type": "box", "min": [0, 0], "max": [width, 1.5 * depth]}]}))


def test_each_virtual_particle_gives_the_maps_kernel_mass_and_gradient():
    """V_b W(r) = Psi and V_b grad W_ib = grad Psi for each fluid particle's virtual particle,
    which sits on the line along grad Psi (module docstring)."""
    from multisph.kernels import kernel

    sim = tank("volume_map", depth=0.1, width=0.1)
    sim.prepare()
    b, bl, s = sim.boundary, sim.boundary_neighbors, sim.state
    maps = sim.volume_maps
    assert maps.virtual_count > 0 and b.count == maps.virtual_count
    h = sim.support_radius
    profile = maps.profile
    values = sample(maps.grids[0], s.position, 2, h, profile)
    for i in range(s.count):
        rows = range(bl.start[i], bl.end[i])
        if values[i, PSI] <= 1e-9:
            assert len(rows) == 0
            continue
        (slot,) = rows
        v = bl.index[slot]
        r = np.linalg.norm(s.position[i] - b.position[v])
        w, _ = kernel(np.array([r]), h, dim=2)
        assert b.volume[v] * w[0] == pytest.approx(values[i, PSI], rel=1e-9)
        assert np.allclose(b.volume[v] * bl.gradient[slot], values[i, 2:4], rtol=1e-9,
                           atol=1e-9 * np.abs(values[i, 2:4]).max())
        assert bl.kernel_sum[i] == pytest.approx(values[i, PSI], rel=1e-12)


def test_a_lattice_block_on_a_maps_floor_starts_at_rest_density():
    """The fluid's own sum near a wall is a lattice sum: with the lattice's correction of the
    half-space profile the rows along the floor start at rest density (to 1e-9, as on
    boundary particles that continue the lattice); with the continuous profile alone the
    first row is 3.5 % too dense (2D, h = 2 spacings) and DFSPH kicks it off the floor."""
    sim = tank("volume_map", depth=0.1, width=0.2)
    sim.prepare()
    x = sim.state.position
    floor = (x[:, 1] < 0.05) & (x[:, 0] > 0.03) & (x[:, 0] < 0.17)  # away from the sides
    assert np.abs(sim.state.density[floor] / 1000.0 - 1.0).max() < 1e-9
    sim.volume_maps.profile[:, 2:] = 0.0  # the continuous half-space alone
    sim.state_changed()
    sim.prepare()
    assert sim.state.density[floor].max() / 1000.0 - 1.0 > 0.03


def test_a_mirror_symmetric_tank_stays_symmetric_under_dfsph():
    """The divergence solve skips particles with fewer than 7 neighbours (2D); a map's virtual
    particle counts for the boundary particles it stands for (V_B / V). Counting it once
    puts the wall rows at the threshold, where a neighbour at exactly h flips with round-off
    and the tank loses its symmetry at 6e-6 m in the second step."""
    sim = tank("volume_map", depth=0.2, width=0.2, radius=0.01)
    x0 = sim.state.position.copy()
    key = {(round(p[0], 6), round(p[1], 6)): i for i, p in enumerate(x0)}
    mirror = np.array([key[(round(0.2 - p[0], 6), round(p[1], 6))] for p in x0])
    for _ in range(6):
        sim.step()
    x = sim.state.position[np.argsort(sim.state.particle_id)]
    assert np.abs(x[:, 0] + x[mirror, 0] - 0.2).max() < 1e-12
    assert np.abs(x[:, 1] - x[mirror, 1]).max() < 1e-12


@pytest.mark.parametrize("representation", ["volume_map", "particles"])
def test_a_tank_at_rest_holds_its_weight_on_the_floor(representation):
    """Water 40 particles deep: the floor carries rho g V within 1 % (0.2 s mean to t = 1 s;
    measured 0.2 % with the map, 0.1 % with particles) and no particle is inside a wall."""
    sim = tank(representation)
    forces = []
    while sim.time < 1.0:
        sim.step()
        if sim.time > 0.8:
            forces.append(entry_forces(sim)[0][0])
    weight = 1000.0 * 9.81 * sim.state.count * sim.particle_volume
    floor = -np.mean(forces, axis=0)[1]
    assert abs(floor / weight - 1.0) < 0.01
    x = sim.state.position
    assert x[:, 0].min() > 0.0 and x[:, 0].max() < 0.2 and x[:, 1].min() > 0.0


def scene_with(boundary: dict, **sections) -> dict:
    return {"name": "maps", "simulation": {"dimension": 2, "particle_radius": 0.005},
            **sections,
            "materials": [{"name": "water", "density": 1000.0}],
            "fluid_blocks": [{"material": "water", "min": [0, 0], "max": [0.1, 0.1]}],
            "boundaries": [{"type": "box", "min": [0, 0], "max": [0.4, 0.3]},
                           {"representation": "volume_map", **boundary}]}


@pytest.mark.parametrize("boundary, sections, words", [
    ({"type": "box_obstacle", "min": [0.2, 0.0], "max": [0.215, 0.2]}, {},
     "thinner than a volume map represents"),
    ({"type": "sphere", "center": [0.3, 0.1], "radius": 0.005}, {},
     "thinner than a volume map represents"),
    ({"type": "box_obstacle", "min": [0.2, 0.0], "max": [0.25, 0.2]},
     {"boundary_handling": {"pressure": "adami2012"}}, "pressure = \"akinci2012\""),
    ({"type": "box_obstacle", "min": [0.2, 0.0], "max": [0.25, 0.2]},
     {"simulation": {"dimension": 2, "particle_radius": 0.005, "periodic": [True, False],
                     "domain_min": [0.0, -0.1], "domain_max": [0.4, 0.4]}},
     "periodic"),
])
def test_a_volume_map_it_cannot_represent_is_refused_with_the_reason(boundary, sections,
                                                                      words):
    with pytest.raises(SceneError) as err:
        Scene.from_dict(scene_with(boundary, **sections))
    message = str(err.value)
    assert "[[boundaries]] #2" in message and "representation" in message and words in message


def plate_scene(thick: float) -> Simulation:
    scene = scene_with({"type": "box_obstacle", "min": [0.12, 0.0], "max": [0.12 + thick, 0.3]})
    scene["fluid_blocks"] = [{"material": "water", "min": [0, 0], "max": [0.1, 0.25]}]
    return Simulation(Scene.from_dict(scene))


def test_no_particle_leaks_through_the_thinnest_wall_a_map_takes(monkeypatch):
    """A column of water 0.25 m high collapses onto and presses against a plate MIN_THICKNESS
    support radii thick: after 0.6 s no particle is on the plate's far side (nor inside it).
    A plate a quarter of a support radius thick (let through by lowering the limit) lets
    about a third of the water through (measured 175 of 500 particles; half a support radius
    holds in this scene)."""
    h = 4 * 0.005
    sim = plate_scene(MIN_THICKNESS * h)
    sim.run_until(0.6)
    assert sim.state.position[:, 0].max() < 0.12
    import multisph.boundary.maps as maps

    monkeypatch.setattr(maps, "MIN_THICKNESS", 0.1)
    thin = plate_scene(0.25 * h)
    thin.run_until(0.6)
    assert np.sum(thin.state.position[:, 0] > 0.12 + 0.25 * h) > 50


def test_a_map_comes_from_the_cache_the_second_time_and_a_damaged_file_is_remade(tmp_path):
    from multisph.boundary.maps import cache_directory

    spec = {"type": "sphere", "center": [0.0, 0.0], "radius": 0.1}
    first = build_map(spec, 2, H, 0, 8)
    second = build_map(spec, 2, H, 0, 8)
    assert not first.cached and second.cached
    assert np.array_equal(first.fields, second.fields)
    assert np.array_equal(first.index, second.index)
    (path,) = cache_directory().glob("*.npz")
    path.write_bytes(b"not a map")
    third = build_map(spec, 2, H, 0, 8)
    assert not third.cached and np.array_equal(third.fields, first.fields)
    assert build_map(spec, 2, H, 0, 8).cached


def test_fluid_and_a_map_body_keep_their_momentum_without_gravity_and_walls():
    """A disc body given by a volume map moving through a free blob of water, no gravity, no
    walls: fluid plus body keep their linear momentum to round-off (the body takes the
    opposite of every force of its virtual particles)."""
    from multisph.validation.bodies import total_momentum

    sim = Simulation(Scene.from_dict({
        "name": "blob", "simulation": {"dimension": 2, "particle_radius": 0.005,
                                       "gravity": [0.0, 0.0]},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0, 0], "max": [0.3, 0.3]}],
        "boundaries": [{"type": "sphere", "center": [0.15, 0.15], "radius": 0.05,
                        "motion": "dynamic", "density": 700.0, "velocity": [0.2, 0.1],
                        "representation": "volume_map"}]}))
    start = total_momentum(sim)
    for _ in range(40):
        sim.step()
    body = sim.bodies.bodies[0].rigid
    assert np.linalg.norm(body.velocity[:2]) < np.linalg.norm([0.2, 0.1])  # it pushed fluid
    assert np.abs(total_momentum(sim) - start).max() < 1e-12 * np.abs(start).max()


def test_a_mesh_thinner_than_a_map_represents_is_refused(tmp_path):
    """A closed mesh plate 1 cm thick at h = 4 cm: no part of it is a support radius thick
    (its deepest point on a lattice of h / 3, plus a cell diagonal); refused with the scene,
    naming the entry and the mesh.
    The boat of the examples (7 cm deep, 12 cm wide) passes at its h = 4 cm."""
    import trimesh

    plate = trimesh.creation.box(extents=(0.2, 0.01, 0.2))
    path = tmp_path / "plate.obj"
    plate.export(path)
    with pytest.raises(SceneError) as err:
        Scene.from_dict({
            "name": "plate", "simulation": {"dimension": 3, "particle_radius": 0.01},
            "materials": [{"name": "water", "density": 1000.0}],
            "fluid_blocks": [{"material": "water", "min": [0, 0, 0], "max": [0.1, 0.1, 0.1]}],
            "boundaries": [{"type": "box", "min": [0, 0, 0], "max": [0.5, 0.5, 0.5]},
                           {"type": "mesh", "file": str(path),
                            "translation": [0.3, 0.25, 0.25], "representation": "volume_map"}]})
    message = str(err.value)
    assert "[[boundaries]] #2 representation = 'volume_map'" in message
    assert "plate.obj" in message, message
    assert "nowhere thicker than" in message and "0.04 m" in message, message
