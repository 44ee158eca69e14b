"""The basin (sim/world/tank.py): geoms generated from [tank], open water, what collides,
and a contact that holds the hull."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest

from sim.errors import InputError
from sim.run.runner import run_scenario
from sim.run.scenario import parse_scenario
from sim.tomlfile import read_toml
from sim.world.tank import (
    BASIN_GEOMS,
    SURFACE,
    WORLD_GEOMS,
    add_world,
    geom_table,
    make_tank,
    world_geoms,
)
from tests.conftest import MODELS, SCENARIOS, VEHICLE_XML

CRUISE = read_toml(SCENARIOS / "open_loop_cruise.toml")


HULL_RADIUS_M, HULL_HALF_M = 0.3, 0.95  # dusauv.xml's capsule


def scenario(**sections):
    data = copy.deepcopy(CRUISE)
    for key, value in sections.items():
        data[key] = value
    return parse_scenario(data, SCENARIOS / "open_loop_cruise.toml")


def compiled(tank, xml=VEHICLE_XML) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(xml))
    add_world(spec, tank)
    return spec.compile()


def test_default_tank_generates_scene_xml_geometry():
    generated = geom_table(compiled(make_tank({}, source="default")), WORLD_GEOMS)
    scene = geom_table(mujoco.MjModel.from_xml_path(str(MODELS / "scene.xml")), WORLD_GEOMS)
    for name in WORLD_GEOMS:
        for field, value in scene[name].items():
            np.testing.assert_allclose(generated[name][field], value, atol=1e-12, err_msg=name)


def test_inner_faces_are_the_basin_bounds():
    tank = make_tank(
        {"width_m": 10.0, "length_m": 20.0, "water_depth_m": 2.0, "north_min_m": 5.0,
         "east_min_m": -4.0, "surface_z_m": -0.2},
        source="test",
    )  # fmt: skip
    g = {s.name: s for s in world_geoms(tank)}
    # NWU: x north, y = -east, z = -Z.
    assert g["basin_wall_south"].pos[0] + g["basin_wall_south"].size[0] == pytest.approx(5.0)
    assert g["basin_wall_north"].pos[0] - g["basin_wall_north"].size[0] == pytest.approx(15.0)
    assert -(g["basin_wall_west"].pos[1] - g["basin_wall_west"].size[1]) == pytest.approx(-4.0)
    assert -(g["basin_wall_east"].pos[1] + g["basin_wall_east"].size[1]) == pytest.approx(16.0)
    assert -(g["basin_floor"].pos[2] + g["basin_floor"].size[2]) == pytest.approx(1.8)
    assert -g[SURFACE].pos[2] == pytest.approx(-0.2)
    # The walls reach from below the floor to the freeboard above the surface.
    top = g["basin_wall_east"].pos[2] + g["basin_wall_east"].size[2]
    assert top == pytest.approx(0.2 + tank.freeboard_m)


def test_scene_with_a_basin_is_regenerated_not_duplicated(vehicle):
    tank = make_tank({"width_m": 12.0, "north_min_m": -1.0}, source="test")
    m = compiled(tank, MODELS / "scene.xml")
    names = [m.geom(i).name for i in range(m.ngeom)]
    for name in WORLD_GEOMS:
        assert names.count(name) == 1
    south, north = m.geom("basin_wall_south"), m.geom("basin_wall_north")
    assert south.pos[0] + south.size[0] == pytest.approx(-1.0)
    assert north.pos[0] - north.size[0] == pytest.approx(11.0)


def test_open_water_has_only_the_surface():
    m = compiled(make_tank({"kind": "open_water"}, source="test"))
    present = [n for n in WORLD_GEOMS if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) >= 0]
    assert present == [SURFACE]
    with pytest.raises(InputError, match=r"tank.width_m: open water has no walls"):
        make_tank({"kind": "open_water", "width_m": 3.0}, source="test")


def test_basin_collides_with_the_hull_and_the_surface_does_not():
    m = compiled(make_tank({}, source="default"))
    hull = m.geom("hull")
    for name in BASIN_GEOMS:
        g = m.geom(name)
        assert (hull.contype[0] & g.conaffinity[0]) or (g.contype[0] & hull.conaffinity[0])
    s = m.geom(SURFACE)
    assert s.contype[0] == 0 and s.conaffinity[0] == 0


def test_wall_contact_is_an_event_and_the_wall_holds(tmp_path):
    """A heavy vehicle (B = 0.97 W) sinking onto the floor of a 2 m basin: the contact is an
    event at the floor, and the hull comes to rest on it instead of passing through."""
    sc = scenario(
        tank={"water_depth_m": 2.0, "surface_z_m": -0.6},  # floor 0.1 m below the hull
        vehicle={"overrides": {"rigid_body": {"B_over_W": 0.97}}},
        open_loop={"steps": [{"t_s": 0.0, "n_rps": [0.0, 0.0, 0.0, 0.0]}]},
        run={"duration_s": 12.0, "dt_s": 0.01},
    )
    result = run_scenario(sc)
    floor_z = sc.basin.floor_z_m
    hits = [e for e in result.events if e.kind == "contact"]
    assert hits and {e.geom for e in result.events} == {"basin_floor"}
    assert hits[0].position[2] == pytest.approx(floor_z, abs=2e-3)
    assert hits[0].approach_speed_mps > 0.05
    # Contacts and their ends alternate (the capsule may rock from one end onto the other).
    kinds = [e.kind for e in result.events]
    assert kinds[::2] == ["contact"] * len(kinds[::2])
    assert kinds[1::2] == ["contact_end"] * len(kinds[1::2])
    # At rest on the floor: the body origin one hull radius above it (to MuJoCo's soft contact).
    z = result.column("z")
    assert z[-1] == pytest.approx(floor_z - HULL_RADIUS_M, abs=0.01)
    assert abs(result.column("w")[-1]) < 1e-3
    _, d = result.clearance.series("basin_floor")
    assert d.min() > -0.01  # penetration stays within 1 cm
