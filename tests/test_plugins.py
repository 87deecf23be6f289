"""A plug-in registered from outside: its scene keys, choice, checks and description come from
its registration alone; the per-particle fields it declares are allocated, carried through
sorting, removal, emission and reuse, checkpointed and restored bit for bit, and written to
frames."""

from __future__ import annotations

import numpy as np
import pytest

from multisph import Scene, SceneError, Simulation
from multisph.fields import ParticleField
from multisph.io import latest_checkpoint, load_checkpoint, read_vtp
from multisph.runner import run_scene
from multisph.scene import reference
from multisph.shifting import SHIFTING_MODELS, ShiftingModel

AMBIENT = 300.0


def _start_temperature(settings: dict, position: np.ndarray, material: np.ndarray):
    return AMBIENT + 10.0 * material


class Tracer(ShiftingModel):
    """Ages each particle (``temperature`` grows by ``heating_rate`` dt) and integrates its
    displacement into ``tracer``, which starts at the position: a field that does not follow
    its particle through sorting, removal, emission or reuse leaves tracer != position."""

    name = "test_tracer"
    scene_keys = {"heating_rate": ("float", 1.0, "non-negative", "Kelvin per second.")}
    particle_fields = (
        ParticleField("temperature", initial=_start_temperature),
        ParticleField("tracer", components=2, initial=lambda settings, x, m: x),
    )

    def correct_positions(self, sim, dt: float) -> None:
        s = sim.state
        s.temperature[:] += self.settings["heating_rate"] * dt
        s.tracer[:] += dt * s.velocity


@pytest.fixture
def tracer(monkeypatch):
    monkeypatch.setitem(SHIFTING_MODELS, Tracer.name, Tracer)
    return Tracer


def scene(**shifting) -> dict:
    """Water spilling over the open right edge of a floor out of the domain, and an emitter
    whose particles are reused once they fall below its reuse box."""
    return {
        "name": "fields",
        "simulation": {"dimension": 2, "particle_radius": 0.01, "end_time": 0.2,
                       "sort_interval": 3, "precision": "float64",
                       "domain_min": [-0.1, -0.3], "domain_max": [0.5, 0.6]},
        "time": {"mode": "fixed", "dt": 0.002},
        "shifting": {"method": "test_tracer", **shifting},
        "output": {"fps": 50.0, "picture": False, "checkpoint_every": 1},
        "materials": [{"name": "water", "density": 1000.0}, {"name": "oil", "density": 800.0}],
        "fluid_blocks": [{"material": "water", "min": [0.2, 0.0], "max": [0.4, 0.1],
                          "velocity": [2.0, 0.0]}],
        "emitters": [{"material": "oil", "position": [0.05, 0.4], "velocity": 1.0, "width": 3,
                      "direction": [0.0, -1.0], "max_particles": 9,
                      "reuse_box_min": [-0.1, 0.25], "reuse_box_max": [0.5, 0.6]}],
        "boundaries": [{"type": "box_obstacle", "min": [-0.1, -0.04], "max": [0.4, 0.0]}],
    }


def test_the_plugin_is_a_choice_with_its_keys_and_description(tracer):
    settings = Scene.from_dict(scene(heating_rate=2.5)).settings["shifting"]
    assert settings["method"] == "test_tracer" and settings["heating_rate"] == 2.5
    with pytest.raises(SceneError, match=r"\[shifting\] method = 'x': allowed values are "
                                         r"'none', 'lind2012', 'test_tracer'"):
        Scene.from_dict(scene(method="x"))
    with pytest.raises(SceneError, match=r"heating_rate = -1.0: must be 0 or greater"):
        Scene.from_dict(scene(heating_rate=-1.0))
    assert reference.missing() == []
    assert "Kelvin per second." in reference.render()


def test_the_plugins_check_refuses_combinations_in_the_validators_words(monkeypatch, tracer):
    def check(cls, scene: dict) -> list:
        if scene["pressure"]["solver"] == "wcsph":
            return [("shifting", "method", cls.name, "needs an incompressible solver")]
        return []

    monkeypatch.setattr(Tracer, "check", classmethod(check), raising=False)
    Scene.from_dict(scene())
    with pytest.raises(SceneError) as error:
        Scene.from_dict({**scene(), "pressure": {"solver": "wcsph"}}, source="t.toml")
    assert str(error.value) == ("t.toml: [shifting] method = 'test_tracer': needs an "
                                "incompressible solver")


def test_fields_are_allocated_and_follow_their_particles(tracer):
    sim = Simulation(Scene.from_dict(scene()))
    s = sim.state
    assert s.extra["temperature"].shape == (s.count,) and s.temperature.dtype == np.float64
    assert s.tracer.shape == (s.count, 2)
    assert np.array_equal(s.tracer, s.position)
    start = s.count
    sim.run_until(0.2)
    s, emitter = sim.state, sim.emitters[0]
    assert sim.removed_count > 0 and sim.emitted_count == 9 and emitter.reused > 0
    assert s.count == start + 9 - sim.removed_count
    assert np.allclose(s.tracer, s.position, rtol=0.0, atol=1e-12)
    water = s.particle_id < start
    assert np.allclose(s.temperature[water], AMBIENT + sim.time, rtol=0.0, atol=1e-9)
    oil = s.temperature[~water]
    assert (oil >= AMBIENT + 10.0).all() and (oil < AMBIENT + 10.0 + sim.time - 0.05).all()


def test_fields_are_checkpointed_resumed_bit_for_bit_and_in_frames(tracer, tmp_path):
    full, split = tmp_path / "full", tmp_path / "split"
    run_scene(Scene.from_dict(scene()), full, until=0.2, progress=False)
    run_scene(Scene.from_dict(scene()), split, until=0.1, progress=False)
    run_scene(Scene.from_dict(scene()), split, until=0.2, resume=True, progress=False)
    (a, _), (b, _) = (load_checkpoint(latest_checkpoint(d / "checkpoints")) for d in (full, split))
    assert {"temperature", "tracer"} <= set(a) and set(a) == set(b)
    for name in a:
        assert np.array_equal(a[name], b[name]), name
    points, fields = read_vtp(sorted((full / "frames").glob("*.vtp"))[-1])
    assert np.array_equal(fields["temperature"], a["temperature"])
    # VTK pads two-component arrays of 2D scenes to three
    assert np.array_equal(fields["tracer"][:, :2], a["tracer"])


def test_a_field_left_out_of_checkpoints_and_frames_restarts_from_its_initial_values(
        monkeypatch, tmp_path):
    class Scratch(Tracer):
        particle_fields = (ParticleField("scratch", dtype="int32", default=7, frame=False,
                                         checkpoint=False),)

    monkeypatch.setitem(SHIFTING_MODELS, Tracer.name, Scratch)
    sim = Simulation(Scene.from_dict(scene()))
    sim.state.scratch[:] = 1
    arrays = sim.state.arrays()
    assert "scratch" not in arrays and "scratch" not in sim.point_fields()
    sim.restore(arrays, sim.checkpoint_meta())
    assert sim.state.scratch.dtype == np.int32 and (sim.state.scratch == 7).all()


def test_scenes_without_such_plugins_carry_no_extra_fields():
    sim = Simulation(Scene.from_dict({**scene(), "shifting": {}}))
    assert sim.state.extra == {} and sim.state.field_specs == ()
    assert set(sim.state.arrays()) == set(sim.state.own_fields())
    assert set(sim.point_fields()) == {"velocity", "speed", "density", "pressure", "material",
                                       "particle_id"}
