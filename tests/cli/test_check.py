"""`auvsim check` (sim/cli/check.py): exit codes, what it prints (the contact, the violated
margin, PASS/FAIL), `--static`, `--json` and its target checked before the run."""

from __future__ import annotations

import json

import pytest

from sim import api
from sim.cli import main
from sim.run.checks import check_scenario
from sim.run.scenario import load_scenario
from tests.conftest import SCENARIOS, TEST_SCENARIOS, heavy_with_wrong_volume

HULL_RADIUS_M, HULL_REACH_M = 0.3, 0.95 + 0.3  # capsule radius; bow tip ahead of the origin


WALL_STRIKE = TEST_SCENARIOS / "wall_strike.toml"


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


CRUISE = SCENARIOS / "open_loop_cruise.toml"


def test_check_json_target_is_checked_before_the_run(tmp_path, capsys, monkeypatch):
    import sim.cli.check as cli_check

    monkeypatch.setattr(cli_check, "check_scenario", lambda s: pytest.fail("the run started"))
    report = tmp_path / "notes.json"
    report.write_text('{"mine": true}')
    assert main(["check", str(CRUISE), "--json", str(report)]) == 2
    assert "--json: exists and is not a previous check report" in capsys.readouterr().err
    assert report.read_text() == '{"mine": true}'


def test_a_relative_json_is_where_it_was_checked_whatever_the_controller_does(
    tmp_path, monkeypatch, capsys
):
    """`--json` is fixed before any user code runs: a factory's os.chdir does not move the
    report."""
    (tmp_path / "wander.py").write_text(
        "import os\nimport numpy as np\n\ndef make(spec):\n"
        "    os.makedirs('elsewhere', exist_ok=True)\n    os.chdir('elsewhere')\n"
        "    return lambda m, c: np.full((spec.n_vehicles, 4), 3.0)\n",
        encoding="utf-8",
    )
    (tmp_path / "s.toml").write_text(
        f'extends = "{SCENARIOS / "tank_test.toml"}"\nname = "wander"\npaper_checks = []\n'
        '[controller]\ntype = "python"\nentry = "wander.py:make"\n[run]\nduration_s = 1.0\n',
        encoding="utf-8",
    )
    monkeypatch.chdir(tmp_path)
    assert main(["check", "s.toml", "--json", "report.json"]) == 0, capsys.readouterr()
    assert json.loads((tmp_path / "report.json").read_text())["scenario"] == "wander"
    assert not (tmp_path / "elsewhere" / "report.json").exists()


# --- quick variants: --set KEY=VALUE and --duration S -----------------------------------------
def _first_contact_time(out: str) -> float:
    hit = [line for line in out.splitlines() if line.strip().startswith("contact:")]
    assert hit and "east wall" in hit[0], out
    return float(hit[0].split("t = ")[1].split(" s")[0])


def test_a_shorter_run_ends_before_the_wall_and_passes(capsys, tmp_path):
    # The wall margin is broken from 14.75 s, the wall struck at 15.75 s: 10 s stay clear.
    report_file = tmp_path / "report.json"
    assert main(["check", str(WALL_STRIKE), "--duration", "10", "--json", str(report_file)]) == 0
    out = capsys.readouterr().out
    assert "contact:" not in out and out.strip().endswith("PASS")
    assert out.splitlines()[0] == "overrides: --duration 10"
    # At 10 s the bow is 47 - 1.25 - (30 + 10) = 5.75 m from the east wall.
    saved = json.loads(report_file.read_text())
    # The report says what the scenario was given beyond its file, as a run's summary does.
    assert saved["overrides"] == {"run": {"duration_s": 10}}
    east = {c["geom"]: c for c in saved["clearances"]}
    assert east["basin_wall_east"]["min_m"] == pytest.approx(5.75, abs=0.01)
    assert east["basin_wall_east"]["t_s"] == pytest.approx(10.0)
    # The same from Python, as the API's keyword.
    report = api.check_scenario(load_scenario(WALL_STRIKE), overrides={"run": {"duration_s": 10}})
    assert report.passed and report.events == []
    by_api = {c["geom"]: c["min_m"] for c in report.as_dict()["clearances"]}
    assert by_api == {g: c["min_m"] for g, c in east.items()}


def test_a_start_moved_by_set_moves_the_contact_by_as_much(capsys):
    # Four metres nearer the wall: the bow reaches it 4 s sooner, at 11.75 s, and the margin
    # is broken 1 s before.
    assert main(["check", str(WALL_STRIKE), "--set", "initial.y_m=34.0"]) == 1
    out = capsys.readouterr().out
    assert _first_contact_time(out) == pytest.approx(15.75 - 4.0, abs=0.1)
    first = float(out.split("below the margin from t = ")[1].split(" s")[0])
    assert first == pytest.approx(15.75 - 4.0 - 1.0, abs=0.02)


@pytest.mark.parametrize(
    ("given", "needle"),
    [
        (["--set", "checks.wall_m=-1.0"], "--set checks.wall_m: "),
        (["--set", "checks.walls_m=1.0"], "--set checks.walls_m: unknown key"),
        (["--duration", "x y"], "--duration: 'x y' is not a TOML value"),
    ],
)
def test_bad_overrides_exit_2_naming_the_option_and_write_no_report(
    capsys, tmp_path, given, needle
):
    report_file = tmp_path / "report.json"
    assert main(["check", str(WALL_STRIKE), "--static", "--json", str(report_file), *given]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not report_file.exists()


@pytest.mark.parametrize("static", [False, True])
def test_a_hand_edited_vehicle_warns_in_its_check(capsys, tmp_path, static):
    """Issue 28: `auvsim check` (a run's and a static one) prints the vehicle's sanity
    warnings as `auvsim run` does, and its --json report carries them; a shipped vehicle has
    none (its report has no `warnings` key)."""
    folder = heavy_with_wrong_volume(tmp_path)
    scenario = tmp_path / "edited.toml"
    scenario.write_text(
        'schema = "auvsim.scenario/1"\nname = "edited"\n'
        f'[vehicle]\nmodel = "{folder.as_posix()}"\n'
        "[initial]\nx_m = 5.0\ny_m = 5.0\nz_m = 1.0\n"
        "[open_loop]\nsteps = [{ t_s = 0.0, n_rps = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] }]\n"
        '[run]\nduration_s = 0.2\nphysics = "python"\n'
    )
    report_file = tmp_path / "report.json"
    args = ["check", str(scenario), "--json", str(report_file), *(["--static"] if static else [])]
    assert main(args) == 0
    out = capsys.readouterr().out
    warned = [line for line in out.splitlines() if line.strip().startswith("warning:")]
    assert len(warned) == 1 and "rigid_body.volume" in warned[0] and "vehicle.toml" in warned[0]
    (saved,) = json.loads(report_file.read_text())["warnings"]
    assert saved["kind"].startswith("vehicle_") and saved["key"] == "rigid_body.volume"
    shipped = tmp_path / "shipped.toml"
    shipped.write_text(scenario.read_text().replace(f'"{folder.as_posix()}"', '"bluerov2_heavy"'))
    assert main(["check", str(shipped), "--json", str(report_file)]) == 0
    assert "warning:" not in capsys.readouterr().out
    assert "warnings" not in json.loads(report_file.read_text())
