"""The scenario schema: sections, cross-checks naming the key, `extends`, waypoint guidance."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from sim.errors import InputError
from sim.run.guidance import LOSGuidance
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, parse_scenario
from sim.tomlfile import read_toml

from .conftest import SCENARIOS

TANK = SCENARIOS / "tank_test.toml"
WAYPOINTS = SCENARIOS / "tank_waypoints.toml"


def tank_data():
    return copy.deepcopy(read_toml(TANK))


def with_(data, path, value):
    """`data` with the dotted `path` set to `value` (list indices as ints)."""
    node = data
    parts = path.split(".")
    for part in parts[:-1]:
        node = node[int(part)] if part.isdigit() else node.setdefault(part, {})
    last = parts[-1]
    if last.isdigit():
        node[int(last)] = value
    else:
        node[last] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "key", "needle"),
    [
        ("tank.width_m", -3.0, "tank.width_m", "greater than 0"),
        ("tank.depth_m", 3.0, "tank.depth_m", "unknown key"),
        ("tank.kind", "pond", "tank.kind", "'basin' or 'open_water'"),
        ("tank.surface_z_m", "high", "tank.surface_z_m", "valid number"),
        ("surface.emergence", 1, "surface.emergence", "valid boolean"),
        ("surface.ventilation", True, "surface", "set emergence = true"),
        ("surface.spray", True, "surface.spray", "unknown key"),
        ("checks.wall_m", -0.5, "checks.wall_m", "greater than or equal to 0"),
        ("checks.surface_from_s", 99.0, "checks.surface_from_s", "after the run ends"),
        ("checks.surface_m", float("nan"), "checks.surface_m", "finite"),
        ("commands.1.t_s", 0.0, "commands[1].t_s", "must increase"),
        ("commands.1.t_s", 50.0, "commands[1].t_s", "after the run ends"),
        ("commands.1.depth_m", 3.2, "commands[1].depth_m", "below the basin floor"),
        ("commands.1.depth_m", -0.7, "commands[1].depth_m", "above the water surface"),
        ("commands.0.speed_mps", True, "commands[0].speed_mps", "valid number"),
        ("run.duration_s", "45", "run.duration_s", "valid number"),
        ("run.seed", 1.5, "run.seed", "valid integer"),
        ("initial.z_m", float("inf"), "initial.z_m", "finite"),
        ("vehicle.colour", "yellow", "vehicle.colour", "unknown key"),
        ("extends", 3, "extends", "path of a .toml"),
        ("extends", "nowhere.toml", "extends", "not found"),
    ],
)
def test_bad_values_name_their_key(path, value, key, needle):
    with pytest.raises(InputError) as err:
        parse_scenario(with_(tank_data(), path, value), TANK)
    assert err.value.key == key
    assert needle in err.value.detail
    assert str(err.value).startswith(f"{TANK}: {key}: ")
    assert "\n" not in str(err.value)


def test_open_water_has_no_floor_or_walls():
    data = with_(tank_data(), "tank.kind", "open_water")
    data["commands"][1]["depth_m"] = 30.0  # deep: no floor
    sc = parse_scenario(data, TANK)
    assert not sc.basin.is_basin
    with pytest.raises(InputError, match=r"tank\.water_depth_m: open water has no walls"):
        parse_scenario(with_(data, "tank.water_depth_m", 3.0), TANK)


def test_waypoints_are_checked_against_the_basin():
    data = copy.deepcopy(read_toml(WAYPOINTS))
    data["guidance"]["waypoints"][1]["x_m"] = 28.0
    with pytest.raises(InputError) as err:
        parse_scenario(data, WAYPOINTS)
    assert err.value.key == "guidance.waypoints[1].x_m"
    assert "outside the basin (x in [-3, 27] m)" in err.value.detail
    data = copy.deepcopy(read_toml(WAYPOINTS))
    data["guidance"]["waypoints"][2]["depth_m"] = 2.95
    with pytest.raises(InputError, match=r"guidance.waypoints\[2\].depth_m: .* floor"):
        parse_scenario(data, WAYPOINTS)
    data = copy.deepcopy(read_toml(WAYPOINTS))
    data["guidance"]["waypoints"] = []
    with pytest.raises(InputError, match=r"guidance.waypoints: .*at least 1"):
        parse_scenario(data, WAYPOINTS)


def test_guidance_needs_the_controller():
    data = copy.deepcopy(read_toml(SCENARIOS / "open_loop_cruise.toml"))
    data["guidance"] = {"waypoints": [{"x_m": 5.0, "y_m": 5.0}]}
    with pytest.raises(InputError, match=r"guidance: only a \[controller\] follows waypoints"):
        parse_scenario(data, SCENARIOS / "open_loop_cruise.toml")


# --- extends -----------------------------------------------------------------------------
def test_extends_merges_tables_and_replaces_arrays(tmp_path):
    variant = tmp_path / "variant.toml"
    variant.write_text(
        f'extends = "{TANK}"\nname = "variant"\n[surface]\nbuoyancy = true\n'
        "[[commands]]\nt_s = 0.0\nspeed_mps = 0.8\ndepth_m = 1.0\nheading_deg = 45.0\n"
    )
    sc = load_scenario(variant)
    base = load_scenario(TANK)
    assert sc.bases == [str(TANK)]
    assert sc.surface.buoyancy and not sc.surface.emergence
    assert [c.speed_mps for c in sc.commands] == [0.8]  # the array replaced, not merged
    assert sc.vehicle.roll_bias_deg == base.vehicle.roll_bias_deg == 8.4  # the table merged
    assert sc.paper_checks == base.paper_checks
    assert sc.checks == base.checks


def test_extends_resolves_the_base_paths_against_the_base(tmp_path):
    (tmp_path / "a").mkdir()
    base = tmp_path / "a" / "base.toml"
    text = TANK.read_text().replace(
        '[controller]\ntype = "lq"', f'[controller]\ntype = "lq"\nweights = "{_rel_weights(base)}"'
    )
    base.write_text(text)
    child = tmp_path / "child.toml"
    child.write_text('extends = "a/base.toml"\nname = "child"\n')
    sc = load_scenario(child)
    assert Path(sc.controller.weights).resolve() == (SCENARIOS.parent / "models" / "dusauv_lq.toml")


def _rel_weights(base: Path) -> str:
    import os

    return os.path.relpath(SCENARIOS.parent / "models" / "dusauv_lq.toml", base.parent)


def test_extends_cycles_and_missing_names_are_bad_input(tmp_path):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text('extends = "b.toml"\nname = "a"\n')
    b.write_text('extends = "a.toml"\nname = "b"\n')
    with pytest.raises(InputError, match=r"extends: 'a\.toml' extends itself"):
        load_scenario(a)
    c = tmp_path / "c.toml"
    c.write_text(f'extends = "{TANK}"\n')
    with pytest.raises(InputError, match="name: missing: a scenario that extends another"):
        load_scenario(c)
    d = tmp_path / "d.toml"
    d.write_text(f'extends = "{TANK}"\nname = "d"\n[run]\ndt_s = "fast"\n')
    with pytest.raises(InputError, match=r"d.toml: run.dt_s: "):
        load_scenario(d)


# --- waypoint guidance -------------------------------------------------------------------
def test_los_heading_is_the_path_angle_plus_the_lookahead_correction():
    g = LOSGuidance(
        waypoints=[(10.0, 0.0, None)], lookahead_m=5.0, acceptance_radius_m=1.0, from_s=0.0
    )
    psi, _ = g.update(0.0, 0.0, 0.0)
    assert psi == pytest.approx(0.0)  # on the path, pointing at the waypoint (north)
    psi, _ = g.update(0.1, 2.0, 1.0)  # 1 m east of the leg: steer back west
    assert psi == pytest.approx(-math.atan(1.0 / 5.0))
    psi, _ = g.update(0.2, 9.5, 0.0)  # within the acceptance radius: done, heading held
    assert g.finished and psi == pytest.approx(0.0)
    assert [e.index for e in g.events] == [0]


def test_waypoint_run_reaches_every_waypoint_in_order():
    result = run_scenario(load_scenario(WAYPOINTS))
    sc = result.scenario
    reached = [e for e in result.events if e.kind == "waypoint_reached"]
    assert [e.index for e in reached] == [0, 1, 2]
    radius = sc.guidance.acceptance_radius_m
    for e in reached:
        wp = sc.guidance.waypoints[e.index]
        assert math.hypot(e.position[0] - wp.x_m, e.position[1] - wp.y_m) <= radius + 0.1
    # On the way to waypoint 1 the depth command is that waypoint's.
    t = result.column("t")
    leg1 = (t > reached[0].t_s + 0.05) & (t < reached[1].t_s - 0.05)
    np.testing.assert_allclose(result.column("z_cmd")[leg1], sc.guidance.waypoints[1].depth_m)
    assert np.all(np.isfinite(result.column("psi_cmd")))
