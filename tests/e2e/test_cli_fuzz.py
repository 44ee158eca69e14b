"""A CLI-level fuzz: the shipped scenarios, mutated in type, value and structure, written to a
file and run through `auvsim`'s `main()` (`run`, `check`, `check --static --json`).

Whatever the mutation: the exit code is 0, 1, 2 or 3; no exception escapes `main()`; bad
input (2) is one line naming a file, and leaves no output behind (no run directory, no
report, no stray temporary file); a run that went ahead (0, 1, 3) wrote its outputs whole.
An unknown key added to a table is always exit 2 naming that key.

Cost: a run of the shipped 20-60 s scenarios takes seconds, so the scenarios run by `run`
and `check` are cut to their first `SHORT_S` seconds (the later commands and steps dropped,
the paper's statements scaled into them); `check --static` takes them whole. A mutation that
asks for more than `MAX_FUZZ_STEPS` physics steps is checked with `--static` instead of run.
CI runs `EXAMPLES` examples (about 10 s); `AUVSIM_FUZZ_EXAMPLES=5000 python -m pytest
tests/e2e/test_cli_fuzz.py` fuzzes deeper.
"""

from __future__ import annotations

import contextlib
import copy
import datetime as dt
import io
import json
import math
import os
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import hypothesis.strategies as st
import numpy as np
from hypothesis import HealthCheck, event, given, settings

from sim.cli import main
from sim.dynamics.params import VehicleParams
from sim.errors import InputError
from sim.run.scenario import parse_scenario
from sim.run.sections.run import MAX_PHYSICS_STEPS
from sim.tomlfile import dotted, read_toml
from tests.conftest import SCENARIOS, has_key, tree_nodes

SHORT_S = 2.0


MAX_FUZZ_STEPS = 1500


EXAMPLES = int(os.environ.get("AUVSIM_FUZZ_EXAMPLES", "300"))


# The shipped scenarios (a sweep file, schema auvsim.sweep/1, is not one).
SHIPPED = {
    p.stem: data
    for p in sorted(SCENARIOS.glob("*.toml"))
    if (data := read_toml(p)).get("schema") != "auvsim.sweep/1"
}


for _data in SHIPPED.values():
    if "extends" in _data:  # the copy is written elsewhere: make the base path absolute
        _data["extends"] = str(SCENARIOS / _data["extends"])


def _short(data: dict) -> dict:
    """The first SHORT_S seconds of a scenario: what comes later is dropped."""
    data = copy.deepcopy(data)
    duration = data["run"]["duration_s"]
    data["run"]["duration_s"] = min(duration, SHORT_S)
    if "commands" in data:
        data["commands"] = [c for c in data["commands"] if c["t_s"] <= SHORT_S]
    if "open_loop" in data:
        data["open_loop"]["steps"] = [s for s in data["open_loop"]["steps"] if s["t_s"] <= SHORT_S]
    if "checks" in data and data["checks"].get("surface_from_s", 0.0) > SHORT_S:
        data["checks"]["surface_from_s"] = SHORT_S
    # The paper's statements, their times scaled into the short run.
    scale = SHORT_S / duration
    for check in data.get("paper_checks", []):
        for key in ("t_s", "min_duration_s"):
            if key in check:
                check[key] *= scale
        if "window_s" in check:
            check["window_s"] = [t * scale for t in check["window_s"]]
    return data


# `extends` variants keep their base's later commands: they are only checked statically.
SHORT = {k: _short(v) for k, v in SHIPPED.items() if "extends" not in v}


# Values of every kind TOML can hold, and the extremes that broke the CLI before.
scalars = st.one_of(
    st.booleans(),
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1e-300, 1e-9, 0.5, 2.0, 3.0, 9.0, 1e9, 1e300, -1e300]),
    st.text(max_size=10),
    st.sampled_from(["lq", "fixed", "los", "open_water", "table1", "tank_test.toml", "x.xml"]),
    st.dates(),
    st.times(),
)


values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=8,
)


# Scale factors for a number: powers of ten near 1 most often, and the extremes.
factors = st.one_of(
    st.sampled_from([-1.0, 0.0, 0.5, 1.5, 2.0, 1e-300, 1e300]),
    st.integers(-12, 12).map(lambda k: 10.0**k),
)


# Numbers for a data file's entry: ordinary ones, and the extremes a parser must refuse.
numbers = st.one_of(
    st.floats(-1e3, 1e3),
    st.integers(-12, 12).map(lambda k: 10.0**k),
    st.sampled_from([0, -1, 1e-300, -1e-300, 1e300, -1e300, math.inf, math.nan, 2**63 - 1]),
)


# Tables a data file defines, which the scenario only passes on: where coercion hid.
VEHICLE_KEYS = [
    (section, key)
    for section, field in VehicleParams.model_fields.items()
    if section not in ("schema_", "name", "initial_states")
    for key in field.annotation.model_fields
]


# The entries that size the vehicle, drawn more often than the rest.
SIZING = (
    [("constants", k) for k in ("rho", "g", "l")]
    + [("rigid_body", k) for k in ("m", "I_x", "I_y", "x_G", "z_B", "B_over_W")]
    + [("thrust", k) for k in ("u0", "n0", "n_min", "n_max", "u_low", "rotor_tau", "sign_M")]
)


DATA_TABLES = st.one_of(
    st.tuples(st.just(("vehicle", "overrides")), st.sampled_from(SIZING)),
    st.tuples(st.just(("vehicle", "overrides")), st.sampled_from(VEHICLE_KEYS)),
    st.tuples(
        st.just(("controller",)),
        st.sampled_from(
            [("Q", "u"), ("Q", "psi"), ("R", "uT"), ("design", "sample_s"), ("design", "model")]
        ),
    ),
    st.tuples(
        st.just(("surface", "overrides")),
        st.sampled_from([("damping", "time_constant_s"), ("hull", "cap_nodes")]),
    ),
)


def _numeric(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


@st.composite
def mutated(draw, seeds: dict[str, dict]) -> tuple[dict, str | None, bool]:
    """(a mutated seed, the dotted key of an unknown key it holds or None, whether that key
    was the only mutation)."""
    data = copy.deepcopy(seeds[draw(st.sampled_from(sorted(seeds)))])
    added = None
    count = draw(st.integers(1, 4))
    for _ in range(count):
        path, node = draw(st.sampled_from(tree_nodes(data)[1:]))
        parent = data
        for part in path[:-1]:
            parent = parent[part]
        kind = draw(st.sampled_from(["type", "value", "delete", "add", "duplicate", "data"]))
        if kind == "type":  # a value of any type in its place
            parent[path[-1]] = draw(values)
        elif kind == "value" and _numeric(node):  # the same type, a harder value
            new = node * draw(factors)
            parent[path[-1]] = int(new) if isinstance(node, int) and abs(new) < 2**62 else new
        elif kind == "delete":
            del parent[path[-1]]
        elif kind == "add" and isinstance(node, dict):
            key = f"zz_{draw(st.integers(0, 99))}"
            node[key] = draw(values)
            added = added or dotted((*path, key))
        elif kind == "duplicate" and isinstance(node, list) and node:
            node.append(copy.deepcopy(node[-1]))
        elif kind == "data":  # an entry of a data file's table, of any value
            where, (section, key) = draw(DATA_TABLES)
            table = data
            for part in where:
                if not isinstance(table.get(part, {}), dict):
                    break
                table = table.setdefault(part, {})
            else:
                if isinstance(table.get(section, {}), dict):
                    table.setdefault(section, {})[key] = draw(st.one_of(numbers, values))
    if added is not None and not has_key(data, added):
        added = None  # a later mutation deleted it or what holds it
    return data, added, count == 1


def _string(text: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's, but for DEL and astral characters)."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml(value: Any) -> str:
    """`value` as TOML (tomllib reads; the standard library does not write)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, dt.date | dt.time):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return "{" + ", ".join(f"{_string(k)} = {_toml(v)}" for k, v in value.items()) + "}"


def _document(data: dict) -> str:
    return "\n".join(f"{_string(k)} = {_toml(v)}" for k, v in data.items()) + "\n"


def _steps(data: dict, path: Path) -> int:
    """Physics steps of the scenario (0 if it does not parse); what parses can run."""
    try:
        sc = parse_scenario(data, path)
    except InputError:
        return 0
    steps = sc.run.samples * sc.run.substeps
    assert steps <= MAX_PHYSICS_STEPS, f"{steps} physics steps passed the parser"
    return steps


def _main(args: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)  # any exception escaping here fails the test
    return code, out.getvalue(), err.getvalue()


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(st.data())
def test_mutated_scenarios_through_the_cli(draw):
    command = draw.draw(st.sampled_from(["run", "check", "static"]), label="command")
    data, added, alone = draw.draw(mutated(SHIPPED if command == "static" else SHORT))
    with tempfile.TemporaryDirectory() as tmp_dir:
        tmp = Path(tmp_dir)
        scenario = tmp / "fuzzed.toml"
        scenario.write_text(_document(data), encoding="utf-8")
        tomllib.loads(scenario.read_text(encoding="utf-8"))  # it is TOML
        out, report = tmp / "out", tmp / "report.json"
        if command != "static" and _steps(data, scenario) > MAX_FUZZ_STEPS:
            command = "static"
        args = {
            "run": ["run", str(scenario), "--out", str(out), "--no-rrd"],
            "check": ["check", str(scenario), "--json", str(report)],
            "static": ["check", "--static", str(scenario), "--json", str(report)],
        }[command]
        code, _, stderr = _main(args)  # an exception escaping main() fails the test
        event(f"{command}: exit {code}")
        assert code in (0, 1, 2, 3), (code, stderr)
        assert "Traceback" not in stderr
        written = sorted(p.name for p in tmp.iterdir())
        if code != 2:
            assert added is None, f"the unknown key {added} was accepted (exit {code})"
            assert written == sorted(["fuzzed.toml", "out" if command == "run" else "report.json"])
            if command == "run":
                summary = json.loads((out / "summary.json").read_text())
                assert summary["partial"] is (code == 3)
                rows = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, ndmin=2)
                assert rows.shape[0] == summary["rows"] and np.all(np.isfinite(rows))
            else:
                assert json.loads(report.read_text())["passed"] is (code == 0)
            return
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("auvsim: error: "), stderr
        where = lines[0].removeprefix("auvsim: error: ").split(": ")[0]
        assert where.endswith((".toml", ".xml")), lines[0]  # it names the file
        assert written == ["fuzzed.toml"], written  # nothing behind, not even a temp file
        if added is not None and alone:
            assert f": {added}: " in lines[0], lines[0]  # the key added, by its name
