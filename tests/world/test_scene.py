"""The complete scene as one MJCF (sim/world/scene.py): the vehicle with the coefficient
file's values in a basin with scenery, written with its coefficients and keyframes at full
precision, and models/scene.xml the generated default."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim.world import plugin
from sim.world.scene import GENERATED, SCENE_XML, default_scene_xml, scene_spec, scene_xml
from sim.world.tank import WORLD_GEOMS, make_tank
from tests.conftest import VEHICLE_XML


def test_models_scene_xml_is_the_generated_scene():
    """models/scene.xml is generated from the vehicle MJCF, the coefficient file and the basin
    file (`python -m sim.world.scene`): the code is the one source of the basin."""
    assert SCENE_XML.read_text(encoding="utf-8") == default_scene_xml()


def test_the_scene_is_the_vehicle_with_its_values_in_the_basin(vehicle):
    params = vehicle.params.replace("rigid_body", m=700.0)
    tank = make_tank({"width_m": 12.0}, source="test")
    spec = scene_spec(VEHICLE_XML, type(vehicle)(params, vehicle.provenance, vehicle.path), tank)
    assert spec.modelname == "dusauv_scene"
    model = spec.compile()
    assert model.body_mass[model.body("dusauv").id] == 700.0
    names = {model.geom(i).name for i in range(model.ngeom)}
    assert set(WORLD_GEOMS) <= names
    north = model.geom("basin_wall_north")
    assert north.pos[0] - north.size[0] == pytest.approx(tank.north_max_m)
    assert {model.camera(i).name for i in range(model.ncam)} >= {"tracking", "overview"}
    assert model.light("sun").id >= 0


def test_the_written_scene_keeps_every_digit(vehicle):
    """A keyframe and the plugin's coefficients with more digits than MuJoCo's writer keeps
    (6): read back, each value is the one written."""
    spec = scene_spec(VEHICLE_XML, vehicle, make_tank({}, source="test"))
    plugin.add_hydrodynamics(spec, vehicle.params)
    qpos = [0.123456789012, -1.0 / 3.0, 0.987654321098, 1.0, 0.0, 0.0, 0.0]
    spec.add_key(name="initial", qpos=qpos, qvel=[1.0 / 7.0, 0, 0, 0, 0, 0], ctrl=[2.0 / 3.0] * 4)
    text = scene_xml(spec, what="A test scene.", origin="Written by a test.")
    assert text.startswith("<!--\n  Written by a test.")
    assert "A test scene." in text.split("-->")[0]
    model = mujoco.MjModel.from_xml_string(text)
    key = model.key("initial")
    np.testing.assert_array_equal(key.qpos, qpos)
    assert key.qvel[0] == 1.0 / 7.0 and key.ctrl[0] == 2.0 / 3.0
    assert model.numeric("auvsim.damping.Z_w").data[0] == vehicle.params.damping.Z_w
    assert "do not edit" in GENERATED
