"""The clearance check (sim/run/checks.py): `check_scenario` over a run and `static_check`
without one, each margin held for its own geom, and a margin met exactly."""

from __future__ import annotations

import copy

import pytest

from sim.run.checks import check_scenario, static_check
from sim.run.scenario import load_scenario, parse_scenario
from sim.tomlfile import read_toml
from tests.conftest import SCENARIOS, TEST_SCENARIOS

HULL_RADIUS_M, HULL_REACH_M = 0.3, 0.95 + 0.3  # capsule radius; bow tip ahead of the origin


WALL_STRIKE = TEST_SCENARIOS / "wall_strike.toml"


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


def test_a_margin_met_exactly_passes():
    """A waypoint 1.5 m deep in the 2.8 m basin puts the 0.3 m hull radius exactly 1 m off
    the floor (0.9999999999999996 m in floating point): the 1 m floor margin holds."""
    path = SCENARIOS / "tank_waypoints.toml"
    data = copy.deepcopy(read_toml(path))
    data["guidance"]["waypoints"][1]["depth_m"] = 1.5
    report = static_check(parse_scenario(data, path))
    [item] = [
        s
        for s in report.static
        if s.key == "guidance.waypoints[1].depth_m" and s.geom == "basin_floor"
    ]
    assert item.clearance_m == pytest.approx(1.0, abs=1e-12)
    assert item.margin_m == 1.0 and item.ok
    # 1 mm deeper is a violation.
    data["guidance"]["waypoints"][1]["depth_m"] = 1.501
    report = static_check(parse_scenario(data, path))
    assert [(v.key, v.geom) for v in report.violations] == [
        ("guidance.waypoints[1].depth_m", "basin_floor")
    ]


@pytest.mark.parametrize(
    ("path", "tables", "key"),
    [
        (
            "tank_tune.toml",
            {"controller": {"R": {"uT": 100.0, "zz_0": False}}},
            "controller.R.zz_0",
        ),
        ("tank_test_pid.toml", {"controller": {"heading": {"kp": -1.0}}}, "heading.kp"),
        (
            "tank_fault.toml",
            {
                "faults": [
                    {
                        "thruster": 2,
                        "kind": "limited",
                        "t_s": 15.0,
                        "n_min_rps": -3.0,
                        "n_max_rps": 3.0,
                    }
                ]
            },
            "faults[0].n_min_rps",
        ),
        ("tank_test_noisy.toml", {"sensors": {"dvl": {"noise_sd": 0.01}}}, "sensors.dvl.noise_sd"),
    ],
    ids=["lq-weights", "pid-gains", "fault-range", "sensors"],
)
def test_the_static_check_refuses_what_a_run_refuses_before_it_starts(path, tables, key):
    """What a run refuses when it builds its loop (the controller's weights and gains, a
    fault against the vehicle's propeller range, the instruments), the static check refuses
    too, naming the key; the scenario as shipped passes it."""
    from sim.errors import InputError

    def merged(into: dict, tables: dict) -> dict:
        for k, v in tables.items():
            into[k] = merged(into.get(k, {}), v) if isinstance(v, dict) else copy.deepcopy(v)
        return into

    data = merged(copy.deepcopy(read_toml(SCENARIOS / path)), tables)
    with pytest.raises(InputError) as info:
        static_check(parse_scenario(data, SCENARIOS / path))
    assert info.value.key.endswith(key)
    assert static_check(load_scenario(SCENARIOS / path)).passed
