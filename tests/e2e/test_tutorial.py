"""docs/tutorial.md holds: its first scenario runs with no warning and passes its check, what it
says about the limits (the start from rest, the top speed) is what a run gives, and its
cross current makes the course and speed it states."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from sim.cli import main
from sim.outputs.files import read_trajectory
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario
from tests.conftest import ROOT, SCENARIOS


def test_the_cross_current_the_tutorial_describes():
    """docs/tutorial.md, "Currents": scenarios/cross_current.toml holds 90 deg and 1 m/s
    through the water; over the ground it makes 1.044 m/s on a course of 73.3 deg and ends
    18.0 m north of the line it points along."""
    result = run_scenario(load_scenario(SCENARIOS / "cross_current.toml"))
    assert result.status == "ok"
    np.testing.assert_allclose(np.degrees(result.column("psi")), 90.0, atol=1e-3)
    np.testing.assert_allclose(result.column("u_r"), 1.0, atol=1e-3)
    x, y, t = result.column("x"), result.column("y"), result.column("t")
    course = math.degrees(math.atan2(y[-1] - y[0], x[-1] - x[0]))
    speed = math.hypot(x[-1] - x[0], y[-1] - y[0]) / (t[-1] - t[0])
    print(f"measured cross current: course {course:.2f} deg, {speed:.4f} m/s, {x[-1]:.2f} m N")
    assert round(course, 1) == 73.3 and round(speed, 3) == 1.044 and round(x[-1], 1) == 18.0


TUTORIAL = ROOT / "docs" / "tutorial.md"


def _first_scenario() -> str:
    text = TUTORIAL.read_text(encoding="utf-8")
    return re.search(r"```toml\n(.*?)```", text, re.S)[1]


@pytest.fixture
def first(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "first.toml"
    path.write_text(_first_scenario())
    return path


def test_the_first_scenario_runs_cleanly_and_passes_its_check(first, capsys):
    assert main(["run", "first.toml"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1] == "completed with 0 warnings"
    assert lines[0].startswith("first: ok, 301 rows, 3000 steps")
    assert sorted(p.name for p in (first.parent / "out" / "first").iterdir()) == [
        "recording.rrd",
        "summary.json",
        "trajectory.csv",
    ]
    assert main(["check", "first.toml"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "PASS"


def test_from_rest_the_servo_winds_up_and_ends_in_the_corner(first, capsys):
    first.write_text(_first_scenario().replace("u_mps = 0.2", "u_mps = 0.0"))
    assert main(["run", "first.toml", "--no-rrd"]) == 0
    run = first.parent / "out" / "first"
    traj = read_trajectory(run / "trajectory.csv")
    at = {t: k for k, t in enumerate(np.round(traj["t"], 6))}
    assert traj["u"][at[20.0]] == pytest.approx(2.0, abs=0.01)  # the top speed, not 1 m/s
    warnings = json.loads((run / "summary.json").read_text())["warnings"]
    [sat] = [w for w in warnings if w["kind"] == "saturation"]
    assert sat["all_four_frac"] > 0.8
    contact = [w for w in warnings if w["kind"] == "contact"]
    assert contact and set(contact[0]["geoms"]) <= {"basin_wall_north", "basin_wall_east"}
    assert capsys.readouterr().out.strip().splitlines()[-1].startswith("completed with ")


def test_top_speed_is_2_mps_with_all_four_at_n_max(tmp_path):
    path = tmp_path / "top.toml"
    path.write_text(
        'name = "top"\n[tank]\nkind = "open_water"\n[initial]\nz_m = 1.0\n'
        "[open_loop]\nsteps = [{ t_s = 0.0, n_rps = [5.2, 5.2, 5.2, 5.2] }]\n"
        "[run]\nduration_s = 10.0\n"
    )
    assert main(["run", str(path), "--out", str(tmp_path / "top"), "--no-rrd"]) == 0
    u = read_trajectory(tmp_path / "top" / "trajectory.csv")["u"]
    assert u[-1] == pytest.approx(2.0, abs=1e-3)
