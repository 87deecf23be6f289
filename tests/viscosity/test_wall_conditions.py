"""Wall conditions per boundary and per box face (``[[boundaries]] wall``, ``wall_faces``).

The flow check is a periodic channel driven by a body force F with a no-slip floor at y = 0
and a free-slip lid at y = L: the lower half of a Poiseuille channel of width 2L (Morris, Fox
& Zhu 1997, section 4), whose profile from rest is

    u(y, t) = F / (2 nu) y (2L - y)
              - sum_n 16 F L^2 / (nu pi^3 k^3) sin(k pi y / (2L)) exp(-k^2 pi^2 nu t / (4 L^2)),

k = 2n + 1, tending to the half-Poiseuille profile u(y) = F / (2 nu) y (2L - y).
"""

from __future__ import annotations

import numpy as np
import pytest

from multisph import Scene, SceneError, Simulation
from multisph.boundary import sample_boundaries
from multisph.validation.couette import NU, F, L, half_poiseuille

ROWS = 16  # particle rows across the channel
END = 0.6  # s, 1.5 times the decay time 4 L^2 / (pi^2 nu) of the slowest mode


def channel(floor="no_slip", lid="free_slip", rows=ROWS, viscosity_boundary=None,
            box_wall=None) -> dict:
    """The channel as a scene dict: 6 spacings long (periodic), ``rows`` spacings high."""
    spacing = L / rows
    length = 6 * spacing
    layers = 3
    margin = (layers + 1) * spacing
    box = {"type": "box", "min": [0.0, 0.0], "max": [length, L], "layers": layers,
           "volume": "lattice"}
    if floor is not None or lid is not None:
        box["wall_faces"] = {face: value for face, value in (("y_min", floor), ("y_max", lid))
                             if value is not None}
    if box_wall is not None:
        box["wall"] = box_wall
    viscosity = {"method": "morris1997"}
    if viscosity_boundary is not None:
        viscosity["boundary"] = viscosity_boundary
    return {
        "name": "half_poiseuille",
        "simulation": {"dimension": 2, "particle_radius": spacing / 2.0, "gravity": [F, 0.0],
                       "periodic": [True, False], "domain_min": [0.0, -margin],
                       "domain_max": [length, L + margin], "end_time": END},
        "time": {"max_dt": 1.0e-3},
        "viscosity": viscosity,
        "materials": [{"name": "water", "density": 1000.0, "viscosity": NU}],
        "fluid_blocks": [{"material": "water", "min": [0.0, 0.0], "max": [length, L]}],
        "boundaries": [box],
    }


def profile_checks(floor, lid):
    """Run the channel to END; return (relative L2 error against u(y, t), the wall velocity
    at y = 0 over the exact lid velocity, the shear at y = L over the exact floor shear).

    The wall velocity and the lid shear come from parabolas through the three row means
    nearest each wall (exact for the steady profile)."""
    sim = Simulation(Scene.from_dict(channel(floor, lid)))
    sim.run_until(END)
    y = sim.state.position[:, 1].astype(np.float64)
    u = sim.state.velocity[:, 0].astype(np.float64)
    exact, _ = half_poiseuille(y, sim.time)
    error = float(np.sqrt(np.sum((u - exact) ** 2) / np.sum(exact**2)))
    row = np.clip(np.floor(y / (L / ROWS)).astype(int), 0, ROWS - 1)
    y_row = np.array([y[row == r].mean() for r in range(ROWS)])
    u_row = np.array([u[row == r].mean() for r in range(ROWS)])
    near_floor = np.polyfit(y_row[:3], u_row[:3], 2)
    near_lid = np.polyfit(y_row[-3:], u_row[-3:], 2)
    u_lid, _ = half_poiseuille(np.array([L]), sim.time)
    _, shear_floor = half_poiseuille(np.array([0.0]), sim.time)
    wall_velocity = float(np.polyval(near_floor, 0.0) / u_lid[0])
    lid_shear = float(np.polyval(np.polyder(near_lid), L) / shear_floor[0])
    return error, wall_velocity, lid_shear


@pytest.fixture(scope="module")
def mixed():
    return profile_checks("no_slip", "free_slip")


def test_half_poiseuille_profile(mixed):
    """Measured (16 rows, t = 0.6 s): L2 error 0.020, wall velocity 0.02 of the lid's,
    lid shear 0.0004 of the floor's."""
    error, wall_velocity, lid_shear = mixed
    assert error < 0.05, mixed
    assert abs(wall_velocity) < 0.05, mixed
    assert abs(lid_shear) < 0.05, mixed


def test_no_slip_lid_fails_the_profile_check():
    """The check discriminates: a no-slip lid makes the full channel of width L (the lid's
    shear is then of the opposite sign to the floor's and as large)."""
    error, _, lid_shear = profile_checks("no_slip", "no_slip")
    assert error > 0.5
    assert lid_shear < -0.5


def test_free_slip_floor_fails_the_profile_check():
    """The check discriminates: with a free-slip floor nothing holds the fluid back."""
    error, wall_velocity, _ = profile_checks("free_slip", "free_slip")
    assert error > 0.5
    assert wall_velocity > 0.5


def test_default_is_the_viscosity_setting_bit_identically():
    """A scene with ``[viscosity] boundary = "no_slip"`` and no wall keys steps exactly as
    the same walls given per boundary and per face (under the opposite global setting)."""
    scenes = [channel(None, None, rows=8, viscosity_boundary="no_slip"),
              channel(None, None, rows=8, viscosity_boundary="free_slip", box_wall="no_slip"),
              channel("no_slip", "no_slip", rows=8, viscosity_boundary="free_slip")]
    states = []
    for data in scenes:
        sim = Simulation(Scene.from_dict(data))
        assert sim.boundary.no_slip.all()
        for _ in range(30):
            sim.step()
        states.append((sim.state.position.copy(), sim.state.velocity.copy()))
    for position, velocity in states[1:]:
        assert np.array_equal(position, states[0][0])
        assert np.array_equal(velocity, states[0][1])
    assert np.any(states[0][1][:, 0] != 0.0)


def test_flags_follow_the_faces_in_3d():
    data = {"simulation": {"dimension": 3, "particle_radius": 0.025},
            "viscosity": {"method": "morris1997", "boundary": "no_slip"},
            "materials": [{"name": "w", "density": 1000.0}],
            "fluid_blocks": [{"material": "w", "min": [0, 0, 0], "max": [0.2, 0.1, 0.2]}],
            "boundaries": [
                {"type": "box", "min": [0, 0, 0], "max": [0.4, 0.3, 0.2],
                 "wall": "free_slip", "wall_faces": {"y_min": "no_slip", "z_max": "no_slip"}},
                {"type": "sphere", "center": [0.3, 0.2, 0.1], "radius": 0.05},
                {"type": "box_obstacle", "min": [0.1, 0.2, 0.05], "max": [0.15, 0.25, 0.1],
                 "wall": "free_slip"}]}
    scene = Scene.from_dict(data)
    box, sphere, obstacle = scene.settings["boundaries"]
    assert box["wall_faces"] == {"x_min": "free_slip", "x_max": "free_slip",
                                 "y_min": "no_slip", "y_max": "free_slip",
                                 "z_min": "free_slip", "z_max": "no_slip"}
    assert sphere["wall"] == "no_slip"  # the [viscosity] boundary setting
    parts = [sample_boundaries([spec], 0.05, (False,) * 3, 3) for spec in (box, sphere, obstacle)]
    floor_or_back = (parts[0].normal[:, 1] > 0.5) | (parts[0].normal[:, 2] < -0.5)
    assert floor_or_back.any() and (~floor_or_back).any()
    assert np.array_equal(parts[0].no_slip, floor_or_back)
    assert parts[1].no_slip.all() and not parts[2].no_slip.any()
    together = sample_boundaries([box, sphere, obstacle], 0.05, (False,) * 3, 3)
    assert np.array_equal(together.no_slip, np.concatenate([p.no_slip for p in parts]))


def test_emitter_walls_take_the_viscosity_setting():
    base = {"simulation": {"dimension": 2, "particle_radius": 0.01},
            "materials": [{"name": "w", "density": 1000.0}],
            "fluid_blocks": [{"material": "w", "min": [0, 0], "max": [0.1, 0.1]}],
            "emitters": [{"material": "w", "position": [0.3, 0.3], "velocity": 1.0,
                          "width": 4, "walls": True}],
            "boundaries": [{"type": "box", "min": [0, 0], "max": [0.6, 0.6],
                            "wall": "free_slip"}]}
    for setting in ("no_slip", "free_slip"):
        sim = Simulation(Scene.from_dict({**base, "viscosity": {"boundary": setting}}))
        walls = len(sim.emitter_walls[0][0])
        assert walls > 0
        assert np.all(sim.boundary.no_slip[-walls:] == (setting == "no_slip"))
        assert not sim.boundary.no_slip[:-walls].any()


SCENE_2D = {"simulation": {"dimension": 2, "particle_radius": 0.02,
                           "periodic": [True, False], "domain_min": [0, -0.2],
                           "domain_max": [0.4, 0.7]},
            "materials": [{"name": "w", "density": 1000.0}],
            "fluid_blocks": [{"material": "w", "min": [0, 0], "max": [0.4, 0.2]}]}


@pytest.mark.parametrize(("entry", "expected"), [
    ({"type": "box", "wall": "slip"},
     "[[boundaries]] #1 wall = 'slip': allowed values are 'free_slip', 'no_slip'"),
    ({"type": "sphere", "center": [0.2, 0.4], "radius": 0.05, "wall": True},
     "[[boundaries]] #1 wall = True: allowed values are 'free_slip', 'no_slip'"),
    ({"type": "box", "wall_faces": "no_slip"},
     "[[boundaries]] #1 wall_faces = 'no_slip': must be a table"),
    ({"type": "box", "wall_faces": {"bottom": "no_slip"}},
     "[[boundaries]] #1 wall_faces.bottom = 'no_slip': unknown face; a 2D box has faces "
     "x_min, x_max, y_min, y_max"),
    ({"type": "box", "wall_faces": {"z_min": "no_slip"}},
     "[[boundaries]] #1 wall_faces.z_min = 'no_slip': unknown face; a 2D box has faces"),
    ({"type": "box", "wall_faces": {"y_min": "noslip"}},
     "[[boundaries]] #1 wall_faces.y_min = 'noslip': allowed values are 'free_slip', "
     "'no_slip'"),
    ({"type": "box", "wall_faces": {"x_max": "no_slip"}},
     "[[boundaries]] #1 wall_faces.x_max = 'no_slip': axis x is periodic ([simulation] "
     "periodic), so the box has no wall there"),
    ({"type": "box_obstacle", "min": [0.1, 0.3], "max": [0.2, 0.4],
      "wall_faces": {"y_min": "no_slip"}},
     "[[boundaries]] #1 wall_faces = {'y_min': 'no_slip'}: unknown key; allowed keys are"),
])
def test_scene_errors(entry, expected):
    box = {"min": [0.0, 0.0], "max": [0.4, 0.5]} if entry["type"] == "box" else {}
    with pytest.raises(SceneError) as error:
        Scene.from_dict({**SCENE_2D, "boundaries": [{**box, **entry}]}, source="walls.toml")
    assert str(error.value).startswith("walls.toml: " + expected), str(error.value)


def test_wall_defaults_to_the_viscosity_setting():
    box = {"type": "box", "min": [0.0, 0.0], "max": [0.4, 0.5]}
    spec = Scene.from_dict({**SCENE_2D, "boundaries": [box]}).settings["boundaries"][0]
    assert spec["wall"] == "free_slip"
    assert set(spec["wall_faces"].values()) == {"free_slip"}
    spec = Scene.from_dict({**SCENE_2D, "viscosity": {"boundary": "no_slip"},
                            "boundaries": [{**box, "wall_faces": {"y_max": "free_slip"}}]}
                           ).settings["boundaries"][0]
    assert spec["wall"] == "no_slip"
    assert spec["wall_faces"] == {"y_min": "no_slip", "y_max": "free_slip"}  # x is periodic
    again = {**SCENE_2D, "viscosity": {"boundary": "free_slip"}, "boundaries": [spec]}
    assert Scene.from_dict(again).settings["boundaries"][0] == spec


def test_toml_syntax(tmp_path):
    path = tmp_path / "channel.toml"
    path.write_text("""
[simulation]
dimension = 2
particle_radius = 0.02

[viscosity]
method = "morris1997"
boundary = "free_slip"

[[materials]]
name = "water"
density = 1000.0

[[fluid_blocks]]
material = "water"
min = [0.0, 0.0]
max = [0.4, 0.2]

[[boundaries]]
type = "box"
min = [0.0, 0.0]
max = [0.4, 0.4]
wall_faces = { y_min = "no_slip", y_max = "no_slip" }

[[boundaries]]
type = "sphere"
center = [0.2, 0.3]
radius = 0.04
wall = "no_slip"
""", encoding="utf-8")
    box, sphere = Scene.from_toml(path).settings["boundaries"]
    assert box["wall"] == "free_slip"
    assert [face for face, value in box["wall_faces"].items() if value == "no_slip"] == [
        "y_min", "y_max"]
    assert sphere["wall"] == "no_slip"
