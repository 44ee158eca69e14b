"""Fuzzing the scenario parser against what must hold:

- an unknown key, in any table of a shipped scenario, is an `InputError` naming exactly that
  key (a parser that ignored unknown keys fails `test_unknown_keys_are_named`);
- a value of the wrong type (a bool, a string, a list or a table where a number belongs, a
  number where a bool or a string belongs) is an `InputError` naming exactly that key, also
  in the tables the data files read (`[vehicle.overrides]`, `[controller.Q]`,
  `[surface.overrides]`): a parser that coerced fails `test_mistyped_values_are_named`;
- a value of the right type either parses to exactly the value written, or is an
  `InputError` naming a key of the input (`test_well_typed_values_parse_as_written`);
- any TOML-like input at all gives a `Scenario` or one clean `InputError` naming the file.
"""

from __future__ import annotations

import copy
import datetime as dt
import math
import string
from typing import Any

import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from pydantic import BaseModel

from controllers.config import LQConfig
from sim.dynamics.params import VehicleParams
from sim.dynamics.surface import SurfaceParams
from sim.errors import InputError, shown_path
from sim.run.control import load_controller_config
from sim.run.scenario import Scenario, parse_scenario
from sim.run.sections.checks import ChecksSection
from sim.run.sections.commands import CommandEntry
from sim.run.sections.controller import ControllerEntry
from sim.run.sections.guidance import GuidanceSection, Waypoint
from sim.run.sections.initial import InitialSection
from sim.run.sections.open_loop import OpenLoopSection, OpenLoopStep
from sim.run.sections.paper_checks import PaperCheck
from sim.run.sections.run import RunSection
from sim.run.sections.sensors import SensorsSection
from sim.run.sections.surface import SurfaceSection
from sim.run.sections.tank import TankSection
from sim.run.sections.tune import ControllerSection, TuneBound
from sim.run.sections.vehicle import VehicleSection
from sim.run.setup import load_surface_for, load_vehicle_for, prepare
from sim.tomlfile import dotted, read_toml
from tests.conftest import SCENARIOS, TEST_SCENARIOS, has_key, tree_nodes

PATH = SCENARIOS / "fuzzed.toml"


SHIPPED = sorted(
    p.stem for p in SCENARIOS.glob("*.toml") if read_toml(p).get("schema") != "auvsim.sweep/1"
)


SEEDS = {name: read_toml(SCENARIOS / f"{name}.toml") for name in SHIPPED}


SEEDS["wall_strike"] = read_toml(TEST_SCENARIOS / "wall_strike.toml")


# The tank test with one entry in each table that a data file reads, at the shipped values:
# the fuzz reaches the loaders' validation too.
SEEDS["tank_test_overrides"] = {
    **copy.deepcopy(SEEDS["tank_test"]),
    "vehicle": {
        "roll_bias_deg": 8.4,
        "overrides": {"rigid_body": {"B_over_W": 1.0, "m": 652.8}, "thrust": {"n_max": 5.2}},
    },
    "surface": {"overrides": {"damping": {"time_constant_s": 0.1}}},
}


SEEDS["tank_test_overrides"]["controller"] = {
    "type": "lq",
    "Q": {"u": 400.0, "psi": 3000.0},
    "R": {"uT": 1.0},
    "design": {"restoring": True, "sample_s": 0.1},
}


# Every key the schema knows, so random tables often hit real fields with wrong values.
KEYS = sorted(
    {"schema", "name", "extends", "steps", "overrides", "rigid_body", "B_over_W"}
    | {
        k
        for model in (
            Scenario,
            VehicleSection,
            TankSection,
            SurfaceSection,
            InitialSection,
            OpenLoopSection,
            ControllerSection,
            CommandEntry,
            GuidanceSection,
            Waypoint,
            ChecksSection,
            PaperCheck,
            RunSection,
        )
        for k in model.model_fields
    }
    - {"schema_", "path", "raw", "bases"}
)


# The pydantic model behind each table of a scenario, by its path with list indices dropped.
MODELS: dict[tuple[str, ...], type[BaseModel]] = {
    (): Scenario,
    ("vehicle",): VehicleSection,
    ("tank",): TankSection,
    ("surface",): SurfaceSection,
    ("initial",): InitialSection,
    ("open_loop",): OpenLoopSection,
    ("open_loop", "steps"): OpenLoopStep,
    ("controller",): ControllerSection,
    ("commands",): CommandEntry,
    ("guidance",): GuidanceSection,
    ("guidance", "waypoints"): Waypoint,
    ("checks",): ChecksSection,
    ("sensors",): SensorsSection,
    ("paper_checks",): PaperCheck,
    ("run",): RunSection,
}


# Tables whose keys a data file defines, read when the scenario is built: (path, schema).
LOADED: dict[tuple[str, ...], type[BaseModel]] = {
    ("vehicle", "overrides"): VehicleParams,
    ("surface", "overrides"): SurfaceParams,
    ("controller", "Q"): LQConfig,
    ("controller", "R"): LQConfig,
    ("controller", "design"): LQConfig,
}


def _shape(path: tuple) -> tuple[str, ...]:
    return tuple(p for p in path if isinstance(p, str))


def _loaded(path: tuple) -> tuple[str, ...] | None:
    """The data-file table `path` lies in (`("vehicle", "overrides")`...), or None."""
    shape = _shape(path)
    return next((t for t in LOADED if shape[: len(t)] == t), None)


def _set(data: dict, path: tuple, value: Any) -> dict:
    data = copy.deepcopy(data)
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return data


def _build(data: dict, path: tuple = ()) -> Scenario:
    """Parse, and when `path` lies in a data-file table, also load that file (its overrides
    are validated there): raises the `InputError` either gives."""
    sc = parse_scenario(data, PATH)
    table = _loaded(path) if path else None
    if table == ("vehicle", "overrides"):
        load_vehicle_for(sc)
    elif table == ("surface", "overrides"):
        load_surface_for(sc)
    elif table is not None:
        load_controller_config(sc)
    return sc


def _parsed(sc: Scenario, path: tuple) -> Any:
    """The value the parsed scenario (or the loaded data file) holds at `path`."""
    table = _loaded(path)
    if table == ("vehicle", "overrides"):
        node: Any = load_vehicle_for(sc).params
        path = path[2:]
    elif table == ("surface", "overrides"):
        node, path = load_surface_for(sc).params, path[2:]
    elif table is not None:
        node, path = load_controller_config(sc).config, path[1:]
    else:
        node = sc
        # a section given under its alias ([[statements]]) is parsed under its key
        aliases = {alias: key for key, alias in sc.given_as.items()}
        path = (aliases.get(path[0], path[0]), *path[1:]) if path else path
    for part in path:
        if isinstance(node, TuneBound) and isinstance(part, int):  # [low, high], short form
            node = (node.low, node.high)[part]
        elif isinstance(node, BaseModel):
            node = getattr(node, "schema_" if part == "schema" else part)
        else:
            node = node[part]
    return node


def _same(parsed: Any, written: Any) -> bool:
    if isinstance(parsed, ControllerEntry):  # a string parsed into its parts: its text
        parsed = str(parsed)
    if isinstance(parsed, TuneBound) and isinstance(written, list):  # [low, high], short form
        parsed = [parsed.low, parsed.high]
    if isinstance(written, list):
        return (
            isinstance(parsed, list | tuple)
            and len(parsed) == len(written)
            and all(_same(p, w) for p, w in zip(parsed, written, strict=True))
        )
    if isinstance(written, bool) or isinstance(parsed, bool):
        return type(parsed) is type(written) and parsed == written
    if isinstance(written, float) and math.isnan(written):
        return isinstance(parsed, float) and math.isnan(parsed)
    return parsed == written


def _leaves(seed: str) -> list[tuple[tuple, Any]]:
    """Every scalar value of a seed and every array of scalars, with its path."""
    out = []
    for path, node in tree_nodes(SEEDS[seed]):
        if not path:
            continue
        if isinstance(node, list) and node and all(not isinstance(x, dict | list) for x in node):
            out.append((path, node))
        elif not isinstance(node, dict | list):
            out.append((path, node))
    return out


def _tables(seed: str) -> list[tuple]:
    """The path of every table of a seed (model tables and data-file tables)."""
    out = []
    for path, node in tree_nodes(SEEDS[seed]):
        if isinstance(node, dict) and (_shape(path) in MODELS or _loaded(path) is not None):
            out.append(path)
    return out


def _known_names(path: tuple) -> set[str]:
    """The keys the table at `path` accepts."""
    shape = _shape(path)
    if shape in MODELS:
        model = MODELS[shape]
        names = set(model.model_fields)
        names |= {f.alias for f in model.model_fields.values() if f.alias}
        return names
    table = _loaded(path)
    assert table is not None
    if len(shape) == len(table) and table[0] == "controller":  # [controller.Q] holds Q's keys
        return set(LQConfig.model_fields[shape[-1]].annotation.model_fields)
    if len(shape) == len(table):  # [vehicle.overrides]: the data file's sections
        return set(LOADED[table].model_fields) | {"schema", "name", "initial_states"}
    section = LOADED[table].model_fields[shape[-1]].annotation
    return set(section.model_fields)


names = st.text(alphabet=string.ascii_letters + string.digits + "_", min_size=1, max_size=12)


def _error(data: dict, path: tuple = ()) -> InputError:
    with pytest.raises(InputError) as info:
        _build(data, path)
    err = info.value
    assert "\n" not in str(err)
    assert str(err).startswith(f"{shown_path(PATH)}: "), str(err)
    return err


# --- unknown keys ------------------------------------------------------------------------------
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(sorted(SEEDS)), st.data(), names)
def test_unknown_keys_are_named(seed, data, name):
    path = data.draw(st.sampled_from(_tables(seed)), label="table")
    node = tree_nodes(SEEDS[seed])
    table = dict(node)[path]
    if name in _known_names(path) or name in table:
        name = f"x_{name}_unknown"
    # [vehicle.overrides] holds tables (one per section of the coefficient file).
    value: Any = {} if _shape(path) in (("vehicle", "overrides"), ("surface", "overrides")) else 1.0
    err = _error(_set(SEEDS[seed], (*path, name), value), (*path, name))
    assert err.key == dotted((*path, name))
    assert err.detail == "unknown key"


@pytest.mark.parametrize("reserved", ["path", "raw", "bases"])
def test_reserved_top_level_names_are_unknown_keys(reserved):
    err = _error({**SEEDS["tank_test"], reserved: "x"})
    assert (err.key, err.detail) == (reserved, "unknown key")


# --- wrong types -------------------------------------------------------------------------------
_WRONG_FOR_NUMBER = [True, False, "1.0", "652.8", [1.0], {"value": 1.0}, dt.date(2005, 1, 1)]


_WRONG_FOR_BOOL = [0, 1, 1.0, "true", [True], {"value": True}]


_WRONG_FOR_STR = [1, 2.5, True, ["lq"], {"value": "lq"}, dt.time(12, 0)]


_WRONG_FOR_ARRAY = [1.0, "[1, 2]", True, {"value": [1.0]}]


def _wrong_types(value: Any) -> list[Any]:
    if isinstance(value, bool):
        return _WRONG_FOR_BOOL
    if isinstance(value, int | float):
        return _WRONG_FOR_NUMBER
    if isinstance(value, str):
        return _WRONG_FOR_STR
    return _WRONG_FOR_ARRAY


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(sorted(SEEDS)), st.data())
def test_mistyped_values_are_named(seed, data):
    # `[controller.params]` is the user's own table, handed to their code as it is: any type.
    typed = [(p, v) for p, v in _leaves(seed) if _shape(p)[:2] != ("controller", "params")]
    path, value = data.draw(st.sampled_from(typed), label="leaf")
    wrong = data.draw(st.sampled_from(_wrong_types(value)), label="wrong")
    err = _error(_set(SEEDS[seed], path, wrong), path)
    assert err.key == _named(path), (str(err), wrong)


def _named(path: tuple) -> str:
    """The key an error names for a value at `path`: its dotted path, except that the short
    form `[low, high]` of `[tune.params]` names its two numbers `low` and `high`."""
    if path[:2] == ("tune", "params") and len(path) == 4 and isinstance(path[3], int):
        return dotted((*path[:3], ("low", "high")[path[3]]))
    return dotted(path)


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("vehicle", "overrides", "rigid_body", "m"), True),  # was a 1 kg vehicle
        (("vehicle", "overrides", "rigid_body", "m"), "652.8"),  # was accepted as 652.8
        (("vehicle", "overrides", "thrust", "n_max"), [5.2]),
        (("controller", "Q", "u"), True),
        (("controller", "R", "uT"), "1"),
        (("controller", "design", "restoring"), 1),
        (("surface", "overrides", "damping", "time_constant_s"), "0.1"),
    ],
)
def test_the_data_file_tables_of_a_scenario_do_not_coerce(path, value):
    err = _error(_set(SEEDS["tank_test_overrides"], path, value), path)
    assert err.key == dotted(path)
    assert "valid" in err.detail  # "Input should be a valid number / boolean"


# --- values of the right type ------------------------------------------------------------------
def _right_types(value: Any) -> st.SearchStrategy:
    if isinstance(value, bool):
        return st.booleans()
    if isinstance(value, int):
        return st.one_of(st.integers(-3, 10**6), st.just(value))
    if isinstance(value, float):
        return st.one_of(
            st.just(value),
            st.floats(-1e3, 1e3, allow_nan=False),
            st.sampled_from([0.0, 0.1, 1.0, 2.0, 0.5 * value, value + 0.1, -value]),
            st.integers(-5, 60),
        )
    if isinstance(value, str):
        return st.one_of(st.just(value), st.sampled_from(["lq", "fixed", "", "x", "los"]))
    return st.lists(
        st.one_of(st.just(value[0]), st.floats(-3.0, 6.0), st.integers(-2, 5)),
        min_size=len(value) - 1,
        max_size=len(value) + 1,
    )


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(sorted(SEEDS)), st.data())
def test_well_typed_values_parse_as_written(seed, data):
    """Either the scenario holds exactly the value written (no coercion, no clipping, no
    default in its place), or the error names a key that the input has."""
    path, value = data.draw(st.sampled_from(_leaves(seed)), label="leaf")
    new = data.draw(_right_types(value), label="value")
    mutated = _set(SEEDS[seed], path, new)
    try:
        sc = _build(mutated, path)
    except InputError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(f"{shown_path(PATH)}: ")
        assert exc.key is not None
        return
    assert _same(_parsed(sc, path), new), (dotted(path), _parsed(sc, path), new)


@pytest.mark.parametrize("seed", sorted(SEEDS))
def test_every_shipped_value_parses_as_written_also_as_a_float(seed):
    """The shipped values themselves, and every whole number written as a float where the
    key is a float: each parses to what was written."""
    sc = _build(SEEDS[seed])
    for path, value in _leaves(seed):
        assert _same(_parsed(sc, path), value), dotted(path)
    for path, value in _leaves(seed):
        if isinstance(value, float) and value.is_integer():
            mutated = _set(SEEDS[seed], path, int(value))
            assert _parsed(_build(mutated, path), path) == value, dotted(path)


# --- any input at all --------------------------------------------------------------------------
scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, 0.01, 0.1, 1.0, 45.0, -0.6, 2.9, 5.2, 1e300, -1e-300]),
    st.text(max_size=12),
    st.sampled_from(["lq", "los", "basin", "open_water", "table1", "max_error", "tank_test.toml"]),
    st.dates(),
    st.datetimes(),
    st.times(),
)


KEYS = sorted({k for model in MODELS.values() for k in model.model_fields} | {"schema"})


keys = st.one_of(st.sampled_from(KEYS), st.text(max_size=8))


values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=5), st.dictionaries(keys, inner, max_size=6)),
    max_leaves=25,
)


def parse_or_clean_error(data: Any) -> Scenario | None:
    try:
        sc = parse_scenario(data, PATH)
    except InputError as exc:
        text = str(exc)
        assert "\n" not in text and text.startswith(shown_path(PATH)), text
        if exc.detail == "unknown key":
            assert has_key(data, exc.key), text  # it names a key that is really there
        return None
    assert isinstance(sc, Scenario)
    if "extends" not in data:
        assert sc.raw == data  # the scenario is what was written, nothing dropped
    return sc


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(keys, values, max_size=10))
def test_random_tables(data):
    parse_or_clean_error(data)


@settings(max_examples=30, deadline=None)
@given(values)
def test_random_values_at_the_top(data):
    if not isinstance(data, dict):
        with pytest.raises(InputError, match="a scenario must be a TOML table"):
            parse_scenario(data, PATH)
    else:
        parse_or_clean_error(data)


def test_deep_nesting_is_refused_naming_the_limit():
    deep: Any = 1.0
    for _ in range(40):
        deep = [deep]
    err = _error({**SEEDS["tank_test"], "description": deep})
    assert err.key is None and "nest deeper than 16 levels" in err.detail


# --- the checks that need the MJCF -------------------------------------------------------------
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.fixed_dictionaries(
        {
            "x_m": st.floats(-10.0, 40.0),
            "y_m": st.floats(-10.0, 60.0),
            "z_m": st.floats(-2.0, 4.0),
            "theta_deg": st.floats(-80.0, 80.0),
            "psi_deg": st.floats(-360.0, 360.0),
        }
    )
)
def test_initial_poses_give_the_pose_written_or_a_clean_error(initial):
    """The checks that need the MJCF (hull against walls and floor) are clean too, and a pose
    that passes them is the vehicle's state, exactly."""
    data = copy.deepcopy(SEEDS["open_loop_cruise"])
    data["initial"] = initial
    sc = parse_or_clean_error(data)
    assert sc is not None
    try:
        prep = prepare(sc)
    except InputError as exc:
        assert exc.key is not None and exc.key.startswith("initial."), str(exc)
        return
    eta = prep.physics.state()[:6]
    want = [initial["x_m"], initial["y_m"], initial["z_m"], 0.0]
    np.testing.assert_allclose(eta[:4], want, atol=1e-9)
    np.testing.assert_allclose(np.degrees(eta[4]), initial["theta_deg"], atol=1e-7)
    wrapped = (initial["psi_deg"] - np.degrees(eta[5]) + 180.0) % 360.0 - 180.0
    assert abs(wrapped) < 1e-7


def test_dates_and_times_are_not_numbers():
    data = _set(SEEDS["tank_test"], ("run", "duration_s"), dt.datetime(2005, 1, 1))
    err = _error(data)
    assert err.key == "run.duration_s"
