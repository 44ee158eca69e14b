"""`[controller]` (sim/run/sections/controller.py): the keys of each type, the PID's tables, and
a Python controller's `entry`, parsed once."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from sim.errors import InputError
from sim.run.scenario import load_scenario, parse_scenario, standalone_content, with_overrides
from sim.run.sections.controller import ControllerEntry
from sim.tomlfile import read_toml
from tests.conftest import SCENARIOS


def _controller(change: dict) -> tuple[dict, Path]:
    path = SCENARIOS / "tank_test.toml"
    data = copy.deepcopy(read_toml(path))
    data["controller"] = dict(change)
    return data, path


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


def test_a_python_controller_entry_is_parsed_once_and_written_back_as_given(tmp_path):
    """The schema parses `entry` into its parts (split at the last ':'); whatever writes it
    back (the merged content, a dump of the section, a variant's absolute path) writes the
    string given."""
    given = "pilots/v1.2/pilot.py:make"
    data, _ = _controller({"type": "python", "entry": given})
    sc = parse_scenario(data, tmp_path / "s.toml")
    entry = sc.controller.entry
    assert entry == ControllerEntry("pilots/v1.2/pilot.py", "make") and entry.is_file
    assert str(entry) == given == sc.raw["controller"]["entry"]
    assert sc.controller.model_dump(mode="json")["entry"] == given
    assert sc.controller.model_dump()["entry"] == given
    assert (
        standalone_content(sc)["controller"]["entry"] == f"{tmp_path / 'pilots/v1.2/pilot.py'}:make"
    )
    module = ControllerEntry.parse("C:/lib:x/pkg.mod:make")
    assert module == ControllerEntry("C:/lib:x/pkg.mod", "make") and not module.is_file
    data, _ = _controller({"type": "python", "entry": "pkg.mod:make"})
    sc = parse_scenario(data, tmp_path / "s.toml")
    assert standalone_content(sc)["controller"]["entry"] == "pkg.mod:make"  # not a path


@pytest.mark.parametrize("entry", ["replay.py", "replay.py:", ":make", "a.py:1x", "a.py:make-it"])
def test_a_malformed_entry_is_an_error_naming_controller_entry(entry):
    data, path = _controller({"type": "python", "entry": entry})
    with pytest.raises(InputError) as err:
        parse_scenario(data, path)
    assert err.value.key == "controller.entry"
    assert err.value.detail == (
        "must be 'FILE.py:NAME' (a file relative to the scenario) or 'package.module:NAME', "
        f"got {entry!r}"
    )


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


def test_an_entry_is_rebased_once_however_often_the_scenario_is_parsed(monkeypatch):
    """A scenario read by a path relative to the working directory, then varied by
    `with_overrides` (as tune's and sweep's runs are), names the same controller file: the
    entry is made absolute against the scenario's folder once, not joined to it again."""
    monkeypatch.chdir(SCENARIOS.parent)
    sc = load_scenario(Path("scenarios") / "tank_test_autopilot.toml")
    again = with_overrides(with_overrides(sc, {"run": {"duration_s": 5.0}}), {"run": {"seed": 1}})
    where = Path(again.controller.entry.where)
    assert where.is_absolute() and where == SCENARIOS / "autopilot.py"
    assert where.is_file()
