"""`auvsim export-mjcf` (sim/cli/export.py): the scenario's whole scene as one MJCF that plain
MuJoCo loads, starting from the scenario's initial state; a previous export is replaced, and
a target that is not one is exit 2 with one line, writing nothing."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim.cli import main
from sim.run.scenario import load_scenario
from sim.run.setup import setup
from sim.world import frames
from tests.conftest import SCENARIOS

TANK = SCENARIOS / "tank_test.toml"


def test_the_scene_is_written_and_starts_at_the_initial_state(tmp_path, capsys):
    out = tmp_path / "scene.xml"
    assert main(["export-mjcf", str(TANK), "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    model = mujoco.MjModel.from_xml_path(str(out))  # the plugin's library is loaded (conftest)
    s = setup(load_scenario(TANK))
    key = model.key("initial")
    np.testing.assert_allclose(key.qpos[:7], frames.qpos_from_eta(s.eta0), rtol=0, atol=1e-15)
    assert model.geom("basin_wall_east").id >= 0
    assert model.numeric("auvsim.thrust.n_max").data[0] == s.vehicle.params.thrust.n_max
    first = out.read_bytes()
    assert main(["export-mjcf", str(TANK), "--out", str(out)]) == 0  # its own export: replaced
    assert out.read_bytes() == first


@pytest.mark.parametrize(
    ("target", "needle"),
    [
        ("scene.txt", "--out: must end in .xml"),
        ("mine.xml", "--out: exists and is not a previous exported MJCF"),
        ("folder.xml", "--out: exists and is not a file"),
    ],
)
def test_a_bad_target_is_exit_2_and_writes_nothing(tmp_path, capsys, target, needle):
    (tmp_path / "mine.xml").write_text("<mujoco/>")
    (tmp_path / "folder.xml").mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["export-mjcf", str(TANK), "--out", str(tmp_path / target)]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "mine.xml").read_text() == "<mujoco/>"


def test_a_bad_scenario_is_exit_2(tmp_path, capsys):
    assert main(["export-mjcf", str(tmp_path / "none.toml"), "--out", str(tmp_path / "s.xml")]) == 2
    assert "none.toml: scenario file not found" in capsys.readouterr().err
    assert not (tmp_path / "s.xml").exists()


def test_what_a_run_refuses_the_export_refuses(tmp_path, capsys):
    """An unknown LQ weight is refused only when the controller is loaded: the export refuses
    it as a run does, one line naming the file and the key, nothing written."""
    sc = tmp_path / "s.toml"
    text = f'extends = "{TANK.as_posix()}"\nname = "s"\n[controller.R]\nuT = 1.0\nzz_0 = false\n'
    sc.write_text(text, encoding="utf-8")
    assert main(["export-mjcf", str(sc), "--out", str(tmp_path / "s.xml")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.endswith("s.toml: controller.R.zz_0: unknown key")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
