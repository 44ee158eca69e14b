"""`auvsim check`: minimum clearances from the hull geometry, margins, contacts, static mode."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from sim.cli import main
from sim.run.checks import check_scenario, static_check
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, parse_scenario
from sim.tomlfile import read_toml
from sim.world.clearance import Margins

from .conftest import SCENARIOS, TEST_SCENARIOS

HULL_RADIUS_M, HULL_REACH_M = 0.3, 0.95 + 0.3  # capsule radius; bow tip ahead of the origin
WALL_STRIKE = TEST_SCENARIOS / "wall_strike.toml"


def test_clearance_along_a_wall_is_the_analytic_distance_minus_the_half_width():
    """Due north at a steady 1 m/s, 3 m from the east wall and 1.2 m deep: at every physics
    step the hull-to-wall clearance is 3 m minus the hull's half-width, to 1 mm."""
    data = copy.deepcopy(read_toml(WALL_STRIKE))
    data["initial"].update(x_m=0.0, y_m=44.0, z_m=1.2, psi_deg=0.0)
    data["commands"] = [{"t_s": 0.0, "speed_mps": 1.0, "depth_m": 1.2, "heading_deg": 0.0}]
    sc = parse_scenario(data, WALL_STRIKE)
    result = run_scenario(sc)
    tank = sc.basin
    t, east = result.clearance.series("basin_wall_east")
    assert t.size == 2001  # every 0.01 s step and t = 0
    np.testing.assert_allclose(east, tank.east_max_m - 44.0 - HULL_RADIUS_M, atol=1e-3)
    _, floor = result.clearance.series("basin_floor")
    np.testing.assert_allclose(floor, tank.floor_z_m - 1.2 - HULL_RADIUS_M, atol=1e-3)
    # It did travel: 20 m north, so the north wall's clearance fell by 20 m.
    _, north = result.clearance.series("basin_wall_north")
    assert north[0] - north[-1] == pytest.approx(20.0, abs=0.01)
    report = check_scenario(sc)
    east_min = report.clearance("basin_wall_east")
    assert east_min.min_m == pytest.approx(2.7, abs=1e-3)
    assert report.passed


def test_wall_strike_fails_naming_the_east_wall_and_the_contact_time(capsys):
    sc = load_scenario(WALL_STRIKE)
    tank, ini = sc.basin, sc.initial
    # Straight at the wall at the steady 1 m/s: the bow reaches it at (47 - 1.25 - 30) / 1.
    t_contact = (tank.east_max_m - HULL_REACH_M - ini.y_m) / ini.u_mps
    assert t_contact == pytest.approx(15.75)
    assert main(["check", str(WALL_STRIKE)]) == 1
    out = capsys.readouterr().out
    hit = [line for line in out.splitlines() if line.strip().startswith("contact:")]
    assert len(hit) == 1 and "east wall (basin_wall_east)" in hit[0]
    t_reported = float(hit[0].split("t = ")[1].split(" s")[0])
    assert t_reported == pytest.approx(t_contact, abs=0.1)
    violated = [line for line in out.splitlines() if "violated:" in line]
    assert len(violated) == 1 and "basin_wall_east" in violated[0]
    # Under the 1 m margin 1 s before the contact, at 1 m/s.
    first = float(violated[0].split("below the margin from t = ")[1].split(" s")[0])
    assert first == pytest.approx(t_contact - 1.0, abs=0.02)
    assert out.strip().endswith("FAIL")
    # The same from Python: the event's time, place and the wall.
    report = check_scenario(sc)
    (contact,) = [e for e in report.events if e.kind == "contact"]
    assert contact.geom == "basin_wall_east"
    assert contact.t_s == pytest.approx(t_contact, abs=0.02)
    assert contact.position[1] == pytest.approx(tank.east_max_m, abs=0.01)
    assert contact.approach_speed_mps == pytest.approx(1.0, abs=0.01)
    assert [v.geom for v in report.violations] == ["basin_wall_east"]


def test_contacts_are_in_summary_json(tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(WALL_STRIKE), "--out", str(out), "--no-rrd"]) in (0,)
    summary = json.loads((out / "summary.json").read_text())
    kinds = [(e["kind"], e["geom"]) for e in summary["events"]]
    assert ("contact", "basin_wall_east") in kinds
    east = {c["geom"]: c for c in summary["clearance"]["clearances"]}["basin_wall_east"]
    assert east["min_m"] < 0.0 and east["ok"] is False


def test_tank_test_passes_its_own_check(capsys, tmp_path):
    report_file = tmp_path / "check.json"
    assert main(["check", str(SCENARIOS / "tank_test.toml"), "--json", str(report_file)]) == 0
    assert capsys.readouterr().out.strip().endswith("PASS")
    report = json.loads(report_file.read_text())
    by_geom = {c["geom"]: c for c in report["clearances"]}
    margins = load_scenario(SCENARIOS / "tank_test.toml").checks
    # Each margin holds with room to spare, and the surface is checked once the dive is done.
    assert by_geom["basin_wall_west"]["min_m"] == pytest.approx(1.784, abs=0.01)
    assert by_geom["basin_wall_west"]["min_m"] > margins.wall_m
    assert by_geom["basin_floor"]["min_m"] > margins.floor_m
    assert by_geom["water_surface"]["window_s"][0] == margins.surface_from_s
    assert by_geom["water_surface"]["min_m"] > margins.surface_m
    assert report["contacts"] == []


def test_static_mode_checks_depths_without_running():
    """A commanded depth 0.4 m above the floor puts the hull 0.1 m off it: the static check
    fails on that command, naming its key, without a run."""
    data = copy.deepcopy(read_toml(SCENARIOS / "tank_test.toml"))
    floor_z = load_scenario(SCENARIOS / "tank_test.toml").basin.floor_z_m
    data["commands"][1]["depth_m"] = floor_z - 0.4
    report = static_check(parse_scenario(data, SCENARIOS / "tank_test.toml"))
    (bad,) = report.violations
    assert bad.key == "commands[1].depth_m" and bad.geom == "basin_floor"
    assert bad.clearance_m == pytest.approx(0.4 - HULL_RADIUS_M, abs=1e-9)
    assert report.mode == "static" and not report.passed
    assert static_check(load_scenario(SCENARIOS / "tank_test.toml")).passed


def test_static_mode_from_the_cli(tmp_path, capsys):
    assert main(["check", "--static", str(SCENARIOS / "tank_test.toml")]) == 0
    assert main(["check", "--static", str(WALL_STRIKE)]) == 0  # the start is fine
    out = capsys.readouterr().out
    assert "initial pose" in out and "commanded depth 1 m" in out


@pytest.mark.parametrize(
    ("initial", "needle"),
    [
        ({"y_m": 46.5}, "initial.y_m: the hull intersects the east wall"),
        ({"y_m": 60.0}, "initial.y_m: the initial position (y = 60 m) is outside the basin"),
        ({"z_m": -1.5}, "initial.z_m: the hull is entirely above the water surface"),
    ],
)
def test_bad_initial_pose_exits_2_naming_the_key(tmp_path, capsys, initial, needle):
    text = WALL_STRIKE.read_text()
    for key, value in initial.items():
        old = next(line for line in text.splitlines() if line.startswith(f"{key} = "))
        text = text.replace(old, f"{key} = {value}")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    out = tmp_path / "out"
    assert main(["check", str(bad)]) == 2
    assert main(["run", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(needle in line for line in err)
    assert not out.exists()


def test_each_margin_is_held_for_its_own_geom():
    """Margins that differ: the walls are judged against wall_m, the floor against floor_m,
    the surface against surface_m from surface_from_s on."""
    m = Margins(wall_m=2.9, floor_m=1.0, surface_m=0.2, surface_from_s=5.0)
    for wall in ("basin_wall_south", "basin_wall_north", "basin_wall_west", "basin_wall_east"):
        assert m.for_geom(wall) == (2.9, 0.0)
    assert m.for_geom("basin_floor") == (1.0, 0.0)
    assert m.for_geom("water_surface") == (0.2, 5.0)


def _alongside_the_east_wall(**checks: float):
    """Due north at 1 m/s for 3 s from x = 5 m, 3 m from the east wall, 1.2 m deep: the hull
    keeps 2.7 m from the wall and 1.3 m from the floor throughout."""
    data = copy.deepcopy(read_toml(WALL_STRIKE))
    data["initial"].update(x_m=5.0, y_m=44.0, z_m=1.2, psi_deg=0.0)
    data["commands"] = [{"t_s": 0.0, "speed_mps": 1.0, "depth_m": 1.2, "heading_deg": 0.0}]
    data["checks"] = checks
    data["run"]["duration_s"] = 3.0
    return parse_scenario(data, WALL_STRIKE)


def test_different_wall_and_floor_margins_through_a_run_and_the_static_check():
    # 2.7 m from the wall is short of a 2.9 m wall margin; 1.3 m above the floor keeps 1 m.
    # Judging the walls by the floor's margin, or the floor by the walls', flips both verdicts.
    sc = _alongside_the_east_wall(wall_m=2.9, floor_m=1.0)
    report = check_scenario(sc)
    by_geom = {c.geom: c for c in report.clearances}
    assert {g: c.margin_m for g, c in by_geom.items() if g != "water_surface"} == {
        "basin_floor": 1.0,
        "basin_wall_south": 2.9,
        "basin_wall_north": 2.9,
        "basin_wall_west": 2.9,
        "basin_wall_east": 2.9,
    }
    assert by_geom["basin_wall_east"].min_m == pytest.approx(2.7, abs=2e-3)
    assert by_geom["basin_floor"].min_m == pytest.approx(1.3, abs=2e-3)
    assert [v.geom for v in report.violations] == ["basin_wall_east"]
    static = static_check(sc)
    assert [(v.key, v.geom) for v in static.violations] == [("initial", "basin_wall_east")]
    # The other way round: the floor margin is violated, the walls are not.
    sc = _alongside_the_east_wall(wall_m=1.0, floor_m=1.5)
    assert [v.geom for v in check_scenario(sc).violations] == ["basin_floor"]
    assert sorted((v.key, v.geom) for v in static_check(sc).violations) == [
        ("commands[0].depth_m", "basin_floor"),
        ("initial", "basin_floor"),
    ]
