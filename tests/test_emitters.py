"""Emitters (multisph/emitters.py): rows of particles entering through a line (2D) or a
rectangle (3D), as SPlisHSPlasH's box emitter."""

from __future__ import annotations

import numpy as np
import pytest

from multisph import Scene, Simulation
from multisph.io.checkpoint import latest_checkpoint, load_checkpoint
from multisph.runner import run_scene
from multisph.scene import SceneError

RADIUS = 0.01
SPACING = 2.0 * RADIUS


def jet_scene(gravity=(0.0, -9.81), boundaries=True, **emitter) -> dict:
    spec = {"material": "oil", "position": [0.1, 0.5], "velocity": 1.0, "width": 5,
            "end_time": 0.3, **emitter}
    return {
        "name": "jet",
        "simulation": {"dimension": 2, "particle_radius": RADIUS, "gravity": list(gravity),
                       "end_time": 0.2, "domain_min": [-0.2, -0.2], "domain_max": [2.0, 1.2]},
        "output": {"fps": 50.0, "picture": False},
        "materials": [{"name": "water", "density": 1000.0}, {"name": "oil", "density": 500.0}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [1.0, 0.1]}],
        "emitters": [spec],
        "boundaries": ([{"type": "box", "min": [0.0, 0.0], "max": [1.0, 1.0]}]
                       if boundaries else []),
    }


def test_rows_leave_the_emitter_ballistically_at_its_rate():
    """No gravity: the emitted rows fly at the emitter's speed (a single-file strip is below
    rest density, so DFSPH's compression-only pressure leaves it alone). Row k, due at
    t_k = k d / u, is at x = x_e + u (t - t_k); one row of ``width`` particles per d / u."""
    u = 1.0
    sim = Simulation(Scene.from_dict(jet_scene(gravity=(0.0, 0.0), boundaries=False,
                                               position=[1.2, 0.6], velocity=u)))
    water = sim.state.count
    sim.run_until(0.2)
    period = SPACING / u
    rows = int(np.floor(sim.time / period + 1e-9)) + 1
    assert sim.emitted_count == 5 * rows == sim.state.count - water
    oil = sim.state.material == 1
    x = np.sort(np.unique(np.round(sim.state.position[oil, 0], 9)))[::-1]
    expected = 1.2 + u * (sim.time - period * np.arange(rows))
    np.testing.assert_allclose(x, expected, atol=1e-9)
    np.testing.assert_allclose(sim.state.velocity[oil], [[u, 0.0]] * oil.sum(), atol=1e-9)
    y = np.unique(np.round(sim.state.position[oil, 1], 9))
    np.testing.assert_allclose(y, 0.6 + SPACING * (np.arange(5) - 2.0), atol=1e-9)
    # each particle has the scene's volume: m = rho0 V
    np.testing.assert_allclose(sim.state.mass[oil], 500.0 * sim.particle_volume)
    assert len(np.unique(sim.state.particle_id)) == sim.state.count


def test_end_time_and_max_particles_stop_the_emitter():
    sim = Simulation(Scene.from_dict(jet_scene(end_time=0.05)))
    sim.run_until(0.15)
    assert sim.emitted_count == 5 * (int(0.05 / SPACING + 1e-9) + 1)  # rows at 0, 0.02, 0.04
    sim = Simulation(Scene.from_dict(jet_scene(max_particles=12)))
    sim.run_until(0.15)
    assert sim.emitted_count == 10  # whole rows only: a third row would exceed 12


def test_3d_emitter_spans_width_along_z_and_height_along_y():
    """SPlisHSPlasH's convention for an emitter along +x: width along z, height along y."""
    scene = Scene.from_dict({
        "name": "jet3d",
        "simulation": {"dimension": 3, "particle_radius": 0.025, "gravity": [0.0, 0.0, 0.0],
                       "domain_min": [-1.0, -1.0, -1.0], "domain_max": [1.0, 1.0, 1.0]},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0.5, 0.5, 0.5], "max": [0.6, 0.6, 0.6]}],
        "emitters": [{"material": "water", "position": [-0.2, 0.0, 0.0], "velocity": 2.0,
                      "width": 8, "height": 3}],
    })
    sim = Simulation(scene)
    first = sim.state.count
    sim.step()
    new = sim.state.position[first:]
    assert new.shape[0] == 24
    np.testing.assert_allclose(np.ptp(new[:, 2]), 7 * 0.05)
    np.testing.assert_allclose(np.ptp(new[:, 1]), 2 * 0.05)
    np.testing.assert_allclose(new.mean(axis=0)[1:], [0.0, 0.0], atol=1e-12)


def test_circle_emitter_fills_a_disc_of_diameter_width():
    """SPlisHSPlasH's circle emitter (type 1): the points of a width x width row within
    width d / 2 of the centre, in the plane normal to the direction (here +y)."""
    width, d = 8, 0.05
    scene = Scene.from_dict({
        "name": "disc",
        "simulation": {"dimension": 3, "particle_radius": 0.025, "gravity": [0.0, 0.0, 0.0],
                       "domain_min": [-1.0, -1.0, -1.0], "domain_max": [1.0, 1.0, 1.0]},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0.5, 0.5, 0.5], "max": [0.6, 0.6, 0.6]}],
        "emitters": [{"material": "water", "position": [0.1, -0.2, 0.3], "velocity": 2.0,
                      "direction": [0.0, 1.0, 0.0], "width": width, "shape": "circle"}],
    })
    sim = Simulation(scene)
    first = sim.state.count
    sim.step()
    new = sim.state.position[first:].astype(np.float64)
    grid = np.arange(width) - 0.5 * (width - 1)
    inside = (grid[:, None] ** 2 + grid[None, :] ** 2 <= (0.5 * width) ** 2).sum()
    assert new.shape[0] == inside == 52
    offset = new - [0.1, 0.0, 0.3]
    assert np.all(np.hypot(offset[:, 0], offset[:, 2]) <= 0.5 * width * d + 1e-9)
    assert np.ptp(new[:, 1]) < 1e-9  # one plane normal to the direction
    np.testing.assert_allclose(new.mean(axis=0)[[0, 2]], [0.1, 0.3], atol=1e-9)
    np.testing.assert_allclose(sim.state.velocity[first:], [[0.0, 2.0, 0.0]] * inside)


def test_reuse_takes_back_particles_that_leave_the_box():
    """A jet falling out of its reuse box: after max_particles new ones the emitter goes on
    with the particles below the box (lowest id first), so the count stops growing, the ids
    stay unique and the rows keep coming at the emitter's rate while enough particles have
    left the box (with too few, a row waits until it can be made whole)."""
    box = {"reuse_box_min": [-0.2, 0.3], "reuse_box_max": [2.0, 1.2]}
    sim = Simulation(Scene.from_dict(jet_scene(boundaries=False, max_particles=60,
                                               end_time=10.0, **box)))
    sim.run_until(0.6)
    emitter = sim.emitters[0]
    oil = sim.state.material == 1
    # no new particle beyond the cap, and none lost (the water, without walls, has fallen
    # out of the domain and been removed)
    assert emitter.emitted <= 60 and emitter.emitted == oil.sum()
    rows = int(np.floor(sim.time / (SPACING / 1.0) + 1e-9)) + 1
    # every row was placed whole, most of them with particles taken back: a row leaves the
    # box (falls 0.2 m) in 0.2 s, 10 rows' time, and 12 rows of particles keep it supplied
    # (measured: 54 new, 101 reused)
    assert emitter.emitted + emitter.reused == 5 * rows, (emitter.emitted, emitter.reused)
    assert emitter.reused > emitter.emitted
    assert len(np.unique(sim.state.particle_id)) == sim.state.count
    # the newest row sits at the emitter with its velocity, whichever particles make it up
    at_emitter = oil & (np.abs(sim.state.position[:, 0] - 0.1) < 0.5 * SPACING)
    assert at_emitter.sum() >= 5


def test_reuse_progress_survives_a_checkpoint(tmp_path):
    scene = jet_scene(boundaries=False, max_particles=20, end_time=10.0,
                      reuse_box_min=[-0.2, 0.3], reuse_box_max=[2.0, 1.2])
    full, split = tmp_path / "full", tmp_path / "split"
    run_scene(Scene.from_dict(scene), full, until=0.4, progress=False)
    run_scene(Scene.from_dict(scene), split, until=0.21, progress=False)
    run_scene(Scene.from_dict(scene), split, until=0.4, resume=True, progress=False)
    (a, meta_a), (b, meta_b) = (load_checkpoint(latest_checkpoint(d / "checkpoints"))
                                for d in (full, split))
    assert meta_a["emitters"] == meta_b["emitters"] and meta_a["emitters"][0][2] > 0
    for name in a:
        assert np.array_equal(a[name], b[name]), name


def test_resume_with_an_emitter_equals_an_uninterrupted_run(tmp_path):
    full, split = tmp_path / "full", tmp_path / "split"
    run_scene(Scene.from_dict(jet_scene()), full, until=0.2, progress=False)
    run_scene(Scene.from_dict(jet_scene()), split, until=0.09, progress=False)
    run_scene(Scene.from_dict(jet_scene()), split, until=0.2, resume=True, progress=False)
    (a, meta_a), (b, meta_b) = (load_checkpoint(latest_checkpoint(d / "checkpoints"))
                                for d in (full, split))
    assert meta_a["emitters"] == meta_b["emitters"] and meta_a["emitters"][0][1] > 0
    for name in a:
        assert np.array_equal(a[name], b[name]), name


@pytest.mark.parametrize(("change", "expected"), [
    ({"material": "air"}, "[[emitters]] #1 material = 'air': allowed values are 'water', 'oil'"),
    ({"direction": [0.0, 0.0]}, "[[emitters]] #1 direction = [0.0, 0.0]: must not be the zero"),
    ({"height": 3}, "[[emitters]] #1 height = 3: a 2D emitter is a line: height must be 1"),
    ({"start_time": 0.5}, "[[emitters]] #1 end_time = 0.3: must be later than start_time"),
    ({"velocity": 0.0}, "[[emitters]] #1 velocity = 0.0: must be greater than 0"),
    ({"shape": "ring"}, "[[emitters]] #1 shape = 'ring': allowed values are"),
    ({"walls": "yes"}, "[[emitters]] #1 walls = 'yes': "),
    ({"reuse_box_min": [0.0, 0.0]},
     "[[emitters]] #1 reuse_box_min = [0.0, 0.0]: give reuse_box_min and reuse_box_max"),
    ({"reuse_box_min": [0.0, 0.0], "reuse_box_max": [1.0, 0.0]},
     "[[emitters]] #1 reuse_box_max = [1.0, 0.0]: must exceed reuse_box_min"),
])
def test_emitter_scene_errors_name_key_value_and_allowed(change, expected):
    with pytest.raises(SceneError) as error:
        Scene.from_dict(jet_scene(**change), source="jet.toml")
    assert str(error.value).startswith("jet.toml: " + expected), str(error.value)


def test_info_lists_the_emitter_and_its_particles(tmp_path, capsys):
    """``multisph info``: the emitter, and the particles it adds by the end time (jet scene:
    end time 0.2 s, a row of 5 every 0.02 s from t = 0: 11 rows)."""
    from test_cli import to_toml

    from multisph import cli

    scene_toml = tmp_path / "jet.toml"
    scene_toml.write_text(to_toml(jet_scene()), encoding="utf-8")
    assert cli.main(["info", str(scene_toml)]) == 0
    out = capsys.readouterr().out
    assert "emitter: oil, 5 particles every 0.02 s from t = 0 s to t = 0.3 s" in out
    assert "emitted particles by the end time: 55 (305 fluid particles then)" in out
    assert "walls" not in out
    scene_toml.write_text(to_toml(jet_scene(walls=True)), encoding="utf-8")
    assert cli.main(["info", str(scene_toml)]) == 0
    out = capsys.readouterr().out
    walls = Simulation(Scene.from_dict(jet_scene(walls=True))).emitter_walls[0]
    assert f"to t = 0.3 s, walls of {len(walls[0])} boundary particles" in out


def test_total_by_agrees_with_the_emission():
    """The count ``info`` reports is the count the run emits (end time, cap, start time)."""
    for change in ({}, {"end_time": 0.05}, {"max_particles": 12}, {"start_time": 0.1}):
        sim = Simulation(Scene.from_dict(jet_scene(**change)))
        sim.run_until(0.15)
        assert sim.emitted_count == sim.emitters[0].total_by(sim.time), change


# SPlisHSPlasH 2.19.0's emitter boundary in its DoubleDamBreakMultiPhase scene (emitter 8 x 3
# particles at (-0.2, 0.75, 0) along +x, radius 0.025, support 0.1): the extremes of its 1988
# boundary particles, read from the wheel (Simulation.getBoundaryModel(1).getPosition) with the
# box's resources linked. The box is open at x = -0.1.
SPLASH_EMITTER_BOX_MIN = (-0.311547, 0.596623, -0.292811)
SPLASH_EMITTER_BOX_MAX_YZ = (0.903377, 0.292811)


def dam_emitter(**change):
    from multisph.emitters import Emitter

    spec = {"material": "third_fluid", "position": [-0.2, 0.75, 0.0], "direction": [1.0, 0, 0],
            "velocity": 2.0, "width": 8, "height": 3, "start_time": 0.0, "end_time": 2.0,
            "max_particles": 1000, "walls": True, **change}
    return Emitter(spec, 0, 250.0, 0.01, 0.05**3, 0.05, 3)


def test_emitter_walls_match_splishsplash_emitter_box():
    """``walls = true`` puts SPlisHSPlasH's EmitterBox around the emitter: the same outer
    extent as its boundary particles, a back wall 2.2 spacings behind the emitting plane, and
    nothing in front of the opening or in the path of the rows."""
    emitter = dam_emitter()
    points, normals, depths = emitter.wall_samples(0.1)
    np.testing.assert_allclose(points.min(axis=0), SPLASH_EMITTER_BOX_MIN, atol=1e-5)
    np.testing.assert_allclose(points.max(axis=0)[1:], SPLASH_EMITTER_BOX_MAX_YZ, atol=1e-5)
    assert points[:, 0].max() < -0.1  # open at x = -0.2 + one support radius
    # the inside of the cup (inner faces 0.1375 and 0.2625 from the axis) is empty
    inside = ((points[:, 0] > -0.3 + 1e-9) & (np.abs(points[:, 1] - 0.75) < 0.1375 - 1e-9)
              & (np.abs(points[:, 2]) < 0.2625 - 1e-9))
    assert not inside.any()
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)
    assert np.all(depths == 0.0)
    # normals of the inner back wall point along the emit direction, into the cup
    inner_back = np.abs(points[:, 0] + 0.3) < 1e-9
    assert inner_back.sum() > 0 and np.all(normals[inner_back, 0] == 1.0)
    # a circle emitter gets a cylinder of the disc's diameter plus 2.5 spacings
    points, _, _ = dam_emitter(shape="circle", height=1).wall_samples(0.1)
    radius = np.hypot(points[:, 1] - 0.75, points[:, 2])
    np.testing.assert_allclose(radius.max(), 1.2 * 0.5 * (8 + 2.5) * 0.05, rtol=1e-9)
    side = points[:, 0] > -0.29
    np.testing.assert_allclose(np.sort(np.unique(np.round(radius[side], 9))),
                               [0.2625, 0.315], rtol=1e-9)


def test_emitter_walls_stop_fluid_coming_from_behind():
    """A block moving at 0.5 m/s toward the back of an emitter (2D, no gravity) passes it
    without walls and is stopped by the cup's back wall with them (no fluid particle behind the
    outer back face, x = 0.5 - 0.04 * 1.115, within the cup's width)."""
    def run(walls):
        scene = jet_scene(gravity=(0.0, 0.0), boundaries=False, position=[0.5, 0.5],
                          start_time=10.0, end_time=11.0, walls=walls)
        scene["fluid_blocks"] = [{"material": "water", "min": [0.2, 0.46], "max": [0.3, 0.54],
                                  "velocity": [0.5, 0.0]}]
        sim = Simulation(Scene.from_dict(scene))
        walls_added = sim.boundary.position.shape[0]
        sim.run_until(0.4)
        x, y = sim.state.position[:, 0], sim.state.position[:, 1]
        return walls_added, x[np.abs(y - 0.5) < 0.075].max()

    none, front_free = run(False)
    count, front_walled = run(True)
    assert none == 0 and count > 0
    assert front_free > 0.46, front_free  # the block passes where the cup would be
    assert front_walled < 0.5 - 0.04 * 1.11547, front_walled
