"""The scenario schema (sim/run/scenario.py): sections, cross-checks naming the key,
`extends`, the step limit, and the `[current]`, `[sensors]` and estimator keys."""

from __future__ import annotations

import copy
import os
import tomllib
from pathlib import Path

import pytest

from sim.errors import InputError, shown_path
from sim.run.scenario import MAX_PHYSICS_STEPS, load_scenario, parse_scenario
from sim.tomlfile import read_toml
from tests.conftest import SCENARIOS, scenario_with

GOOD = (SCENARIOS / "open_loop_cruise.toml").read_text()


def test_the_step_limit_itself_is_accepted():
    data = tomllib.loads(
        GOOD.replace("duration_s = 30.0", f"duration_s = {MAX_PHYSICS_STEPS * 0.01}")
    )
    assert parse_scenario(data, "s.toml").run.samples * 10 == MAX_PHYSICS_STEPS


MANOEUVRE = SCENARIOS / "open_loop_manoeuvre.toml"


# --- bad input ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("current", "key"),
    [
        ({"speed_mps": -0.1, "direction_deg": 0.0}, "current.speed_mps"),
        ({"speed_mps": 0.1}, "current.direction_deg"),
        ({"speed_mps": 0.1, "direction_deg": 0.0, "north_mps": 0.1}, "current.north_mps"),
        ({}, "current"),
        ({"north_mps": 0.1, "profile": {"kind": "log"}}, "current.profile.kind"),
        (
            {"north_mps": 0.1, "profile": {"kind": "linear", "z_ref_m": 0.0}},
            "current.profile.shear_per_m",
        ),
        (
            {"north_mps": 0.1, "profile": {"kind": "uniform", "factors": [1.0]}},
            "current.profile.factors",
        ),
        (
            {
                "north_mps": 0.1,
                "profile": {"kind": "table", "depths_m": [0.0, 2.0, 1.0], "factors": [1, 1, 1.0]},
            },
            "current.profile.depths_m[2]",
        ),
        (
            {
                "north_mps": 0.1,
                "profile": {"kind": "table", "depths_m": [0.0, 1.0, 1.0], "factors": [1, 1, 1.0]},
            },
            "current.profile.depths_m[2]",
        ),
        (
            {
                "north_mps": 0.1,
                "profile": {"kind": "table", "depths_m": [0.0, 2.0], "factors": [1.0]},
            },
            "current.profile.factors",
        ),
        (
            {"north_mps": 0.1, "variation": {"speed_std_mps": 0.1, "speed_tau_s": 0.0}},
            "current.variation.speed_tau_s",
        ),
        (
            {"north_mps": 0.1, "variation": {"direction_std_deg": 5.0}},
            "current.variation.direction_tau_s",
        ),
        ({"north_mps": 0.1, "variation": {"seed": -1}}, "current.variation.seed"),
        ({"north_mps": "fast"}, "current.north_mps"),
        ({"north_mps": 0.1, "swirl": 1.0}, "current.swirl"),
    ],
    ids=[
        "negative-speed",
        "speed-without-direction",
        "both-forms",
        "empty",
        "unknown-profile",
        "linear-without-shear",
        "key-of-another-kind",
        "depths-not-increasing",
        "depths-repeated",
        "factors-short",
        "zero-time-constant",
        "std-without-time-constant",
        "negative-seed",
        "string",
        "unknown-key",
    ],
)
def test_bad_current_input_names_the_key(current, key):
    with pytest.raises(InputError) as info:
        scenario_with(MANOEUVRE, current=current)
    assert info.value.key == key, str(info.value)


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
        ("checks.surface_from_s", 45.1, "checks.surface_from_s", "after the run ends"),
        ("checks.surface_m", float("nan"), "checks.surface_m", "finite"),
        ("commands.1.t_s", 0.0, "commands[1].t_s", "must increase"),
        ("commands.1.t_s", 50.0, "commands[1].t_s", "after the run ends"),
        ("commands.1.depth_m", 3.2, "commands[1].depth_m", "below the basin floor"),
        ("commands.1.depth_m", 2.8, "commands[1].depth_m", "at or below the basin floor"),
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
    assert str(err.value).startswith(f"{shown_path(TANK)}: {key}: ")
    assert "\n" not in str(err.value)


def test_the_limits_themselves_are_accepted():
    """A surface margin from the run's last instant, and a depth command just above the
    floor (2.8 m in the basin) or just below the surface (-0.7 m), are inside the limits."""
    sc = parse_scenario(with_(tank_data(), "checks.surface_from_s", 45.0), TANK)
    assert sc.checks.surface_from_s == sc.run.duration_s == 45.0
    assert (sc.basin.floor_z_m, sc.basin.surface_z_m) == (2.8, -0.7)
    for depth in (2.79, -0.69):
        sc = parse_scenario(with_(tank_data(), "commands.1.depth_m", depth), TANK)
        assert sc.commands[1].depth_m == depth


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


def _extends_chain(folder: Path, levels: int) -> Path:
    """s0.toml extends s1.toml ... which extends the tank test: `levels` levels of extends."""
    for i in range(levels):
        base = f"s{i + 1}.toml" if i < levels - 1 else str(TANK)
        (folder / f"s{i}.toml").write_text(f'extends = "{base}"\nname = "s{i}"\n')
    return folder / "s0.toml"


def test_extends_may_go_8_levels_deep_and_no_deeper(tmp_path, monkeypatch):
    """8 levels (the limit) load, every base recorded; a 9th is refused naming the file the
    user gave and its `extends`, not the base where the 9th level is."""
    monkeypatch.chdir(tmp_path)
    sc = load_scenario(_extends_chain(tmp_path, 8))
    assert sc.name == "s0" and len(sc.bases) == 8 and Path(sc.bases[-1]) == TANK
    with pytest.raises(InputError) as err:
        load_scenario(_extends_chain(tmp_path, 9))
    assert err.value.file == "s0.toml" and err.value.key == "extends"
    assert err.value.detail == (
        f"more than 8 levels of extends (level 9: s8.toml extends '{TANK}')"
    )


@pytest.mark.parametrize(
    ("base", "change", "key"),
    [
        ("open_loop_cruise", {"sensors": {"grade": "paper"}}, "sensors"),
        ("tank_test", {"controller": {"estimator_grade": "paper"}}, "controller.estimator_grade"),
        ("tank_test", {"controller": {"kalman": {"Z": 0.01}}}, "controller.kalman"),
        ("tank_test", {"controller": {"estimator": "extended"}}, "controller.estimator"),
    ],
)
def test_sensor_and_estimator_keys_that_do_not_fit_are_bad_input(base, change, key):
    path = SCENARIOS / f"{base}.toml"
    data = copy.deepcopy(read_toml(path))
    for table, values in change.items():
        data.setdefault(table, {}).update(values)
    with pytest.raises(InputError) as err:
        parse_scenario(data, path)
    assert err.value.key == key


# --- [controller] type = "pid" -----------------------------------------------------------------
def _controller(change: dict) -> tuple[dict, Path]:
    path = SCENARIOS / "tank_test.toml"
    data = copy.deepcopy(read_toml(path))
    data["controller"] = dict(change)
    return data, path


def test_the_pid_scenario_reads_its_gains_relative_to_itself(tmp_path):
    sc = load_scenario(SCENARIOS / "tank_test_pid.toml")
    assert sc.controller.type == "pid"
    assert (
        sc.resolve(sc.controller.gains).resolve() == SCENARIOS.parent / "models" / "dusauv_pid.toml"
    )
    (tmp_path / "g").mkdir()
    variant = tmp_path / "v.toml"
    variant.write_text(
        f'extends = "{SCENARIOS / "tank_test_pid.toml"}"\nname = "v"\n'
        '[controller]\ngains = "g/mine.toml"\nspeed_reference = "ground"\n'
        'design_vehicle = "perturbed"\n[controller.heading]\nkp = 3.0\n'
    )
    sc = load_scenario(variant)
    assert sc.resolve(sc.controller.gains) == tmp_path / "g" / "mine.toml"
    assert sc.controller.heading == {"kp": 3.0} and sc.controller.speed_reference == "ground"


@pytest.mark.parametrize(
    ("controller", "key", "types"),
    [
        ({"type": "pid", "weights": "w.toml"}, "controller.weights", '"lq"'),
        ({"type": "pid", "Q": {"u": 1.0}}, "controller.Q", '"lq"'),
        ({"type": "pid", "R": {"uT": 1.0}}, "controller.R", '"lq"'),
        ({"type": "pid", "design": {"model": "paper"}}, "controller.design", '"lq"'),
        ({"type": "pid", "estimator": "kalman"}, "controller.estimator", '"lq"'),
        ({"type": "pid", "kalman": {"u": 0.1}}, "controller.kalman", '"lq"'),
        ({"type": "pid", "estimator_grade": "paper"}, "controller.estimator_grade", '"lq"'),
        ({"type": "pid", "reconfigure": True}, "controller.reconfigure", '"lq"'),
        ({"type": "pid", "reconfigured_Q": {"u": 1.0}}, "controller.reconfigured_Q", '"lq"'),
        ({"type": "pid", "entry": "a.py:f"}, "controller.entry", '"python"'),
        ({"type": "pid", "params": {"k": 1.0}}, "controller.params", '"python"'),
        ({"type": "lq", "gains": "g.toml"}, "controller.gains", '"pid"'),
        ({"type": "lq", "heading": {"kp": 1.0}}, "controller.heading", '"pid"'),
        ({"speed": {"kp": 1.0}}, "controller.speed", '"pid"'),  # type defaults to "lq"
        ({"type": "lq", "depth": {"kp": 1.0}}, "controller.depth", '"pid"'),
        ({"type": "lq", "pitch": {"kp": 1.0}}, "controller.pitch", '"pid"'),
        ({"type": "python", "entry": "a.py:f", "pitch": {}}, "controller.pitch", '"pid"'),
        (
            {"type": "python", "entry": "a.py:f", "speed_reference": "water"},
            "controller.speed_reference",
            '"lq" or "pid"',
        ),
    ],
)
def test_a_controller_key_of_another_type_is_an_error_naming_it(controller, key, types):
    data, path = _controller(controller)
    with pytest.raises(InputError) as err:
        parse_scenario(data, path)
    assert err.value.key == key
    assert err.value.detail == f"applies to type = {types} only"


@pytest.mark.parametrize(
    ("controller", "key"),
    [
        ({"type": "pid", "roll": {"kp": 1.0}}, "controller.roll"),
        ({"type": "pid", "heading": 1.0}, "controller.heading"),
        ({"type": "pid", "gains": 3}, "controller.gains"),
        ({"type": "PID"}, "controller.type"),
    ],
)
def test_bad_pid_keys_are_errors_naming_them(controller, key):
    data, path = _controller(controller)
    with pytest.raises(InputError) as err:
        parse_scenario(data, path)
    assert err.value.key == key


@pytest.mark.parametrize(
    ("path", "value", "needle"),
    [
        ("reward.depth", -1.0, "greater than or equal to 0"),
        ("reward.speed", float("nan"), "finite"),
        ("reward.alive", "1", "valid number"),
        ("reward.heading", True, "valid number"),
        ("reward.bonus", 1.0, "unknown key"),
    ],
)
def test_the_reward_table_holds_nonnegative_weights_of_its_terms(path, value, needle):
    """`[reward]` (the environment's weights, sim/envs/reward.py): its defaults, an int is a
    number, and anything else names its key."""
    assert parse_scenario(tank_data(), TANK).reward.model_dump() == {
        "alive": 1.0, "speed": 1.0, "depth": 1.0, "heading": 1.0, "effort": 0.1,
        "contact": 100.0, "margin": 10.0,
    }  # fmt: skip
    assert parse_scenario(with_(tank_data(), "reward.depth", 4), TANK).reward.depth == 4.0
    with pytest.raises(InputError) as err:
        parse_scenario(with_(tank_data(), path, value), TANK)
    assert err.value.key == path and needle in err.value.detail


_BEACON = {"x_m": -2.5, "y_m": -2.5, "z_m": 2.5}


@pytest.mark.parametrize(
    ("navigation", "key", "needle"),
    [
        (
            {"fixes": "lbl", "lbl": {"beacons": [{**_BEACON, "x_m": 30.0}]}},
            "navigation.lbl.beacons[0].x_m",
            "outside the basin",
        ),
        (
            {"fixes": "lbl", "lbl": {"beacons": [{**_BEACON, "z_m": 3.0}]}},
            "navigation.lbl.beacons[0].z_m",
            "outside the basin",
        ),
        (
            {"fixes": "usbl", "usbl": {**_BEACON, "y_m": -4.0}},
            "navigation.usbl.y_m",
            "outside the basin",
        ),
        (
            {"fixes": "lbl", "lbl": {"beacons": [_BEACON], "range_noise_std": -0.1}},
            "navigation.lbl.range_noise_std",
            "greater than or equal",
        ),
        (
            {"fixes": "usbl", "usbl": {**_BEACON, "bearing_noise_std": -1.0}},
            "navigation.usbl.bearing_noise_std",
            "greater than or equal",
        ),
        (
            {"fixes": "lbl", "lbl": {"beacons": [_BEACON], "outlier_probability": 1.5}},
            "navigation.lbl.outlier_probability",
            "less than or equal",
        ),
        ({"fixes": "lbl", "lbl": {"beacons": []}}, "navigation.lbl.beacons", "at least 1"),
        ({"dead_reckoning": False}, "navigation.fixes", "no instrument to navigate with"),
        ({"fixes": "lbl"}, "navigation.lbl", "needs its beacons"),
        ({"fixes": "usbl"}, "navigation.usbl", "needs its transceiver"),
        ({"type": "ideal", "fixes": "none"}, "navigation.fixes", 'type = "ekf" only'),
        ({"initial_sd_m": -1.0}, "navigation.initial_sd_m", "greater than or equal"),
        ({"gate_probability": 1.0}, "navigation.gate_probability", "less than"),
        ({"gate_probability": "0.5"}, "navigation.gate_probability", "valid number"),
        ({"fixes": "gps"}, "navigation.fixes", "'none', 'lbl' or 'usbl'"),
        ({"kalman": True}, "navigation.kalman", "unknown key"),
    ],
)
def test_bad_navigation_names_the_key(navigation, key, needle):
    with pytest.raises(InputError) as err:
        scenario_with(SCENARIOS / "tank_waypoints.toml", navigation=navigation)
    assert err.value.key == key, str(err.value)
    assert needle in str(err.value)


def test_navigation_needs_a_controller_and_keeps_its_tables():
    with pytest.raises(InputError) as err:
        scenario_with(MANOEUVRE, navigation={})
    assert err.value.key == "navigation"
    # A table of the other kind may stay, unused (a sweep switches `fixes` by one key).
    sc = scenario_with(SCENARIOS / "tank_nav.toml", navigation={"fixes": "none"})
    assert sc.navigation.fixes == "none" and sc.navigation.lbl is not None
    assert load_scenario(SCENARIOS / "tank_nav.toml").navigation.fixes == "lbl"
