"""`auvsim mjview` (sim/cli/mjview.py): without a display it is bad input pointing to what
works without one; with one it opens MuJoCo's viewer on the scenario's scene, at its initial
state."""

from __future__ import annotations

import mujoco
import mujoco.viewer
import numpy as np

from sim.cli import main
from sim.run.scenario import load_scenario
from sim.run.setup import setup
from sim.world import frames
from tests.conftest import SCENARIOS

TANK = SCENARIOS / "tank_test.toml"


def test_without_a_display_it_says_what_to_do_instead(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(
        mujoco.viewer, "launch", lambda *a: (_ for _ in ()).throw(AssertionError("launched"))
    )
    assert main(["mjview", str(TANK)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith("auvsim: error: mjview: no display here")
    assert f"auvsim export-mjcf {TANK} --out scene.xml" in err and "auvsim view --web" in err


def test_with_a_display_the_viewer_opens_at_the_initial_state(monkeypatch):
    monkeypatch.setenv("DISPLAY", ":99")
    opened = []
    monkeypatch.setattr(mujoco.viewer, "launch", lambda model, data: opened.append((model, data)))
    assert main(["mjview", str(TANK)]) == 0
    [(model, data)] = opened
    s = setup(load_scenario(TANK))
    np.testing.assert_allclose(data.qpos[:7], frames.qpos_from_eta(s.eta0), rtol=0, atol=1e-15)
    assert model.geom("basin_floor").id >= 0  # the scenario's basin, with the vehicle in it
    assert model.nplugin == 1  # and the native force law


def test_a_bad_scenario_is_exit_2_before_any_window(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(
        mujoco.viewer, "launch", lambda *a: (_ for _ in ()).throw(AssertionError("launched"))
    )
    assert main(["mjview", str(tmp_path / "none.toml")]) == 2
    assert "none.toml: scenario file not found" in capsys.readouterr().err


def test_a_scenario_a_run_would_refuse_is_refused_first(tmp_path, monkeypatch, capsys):
    """An unknown LQ weight, found when a run loads its controller, is bad input naming the
    key here too, display or not."""
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(
        mujoco.viewer, "launch", lambda *a: (_ for _ in ()).throw(AssertionError("launched"))
    )
    sc = tmp_path / "s.toml"
    text = f'extends = "{TANK.as_posix()}"\nname = "s"\n[controller.R]\nuT = 1.0\nzz_0 = false\n'
    sc.write_text(text, encoding="utf-8")
    assert main(["mjview", str(sc)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.endswith("s.toml: controller.R.zz_0: unknown key")
