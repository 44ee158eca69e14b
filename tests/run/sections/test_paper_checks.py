"""`[[paper_checks]]` (sim/run/sections/paper_checks.py): each kind's keys, an ordered window,
and times within the run."""

from __future__ import annotations

import pytest

from sim.errors import InputError
from sim.run.sections.paper_checks import PaperCheck
from tests.conftest import SCENARIOS, scenario_with

TANK = SCENARIOS / "tank_test.toml"  # 45 s
CHECK = {
    "id": "depth_hold",
    "statement": "depth within 0.05 m",
    "kind": "max_error",
    "signal": "depth",
    "window_s": [15.0, 19.9],
    "limit": 0.05,
}


def test_a_statement_parses_to_its_check():
    (chk,) = scenario_with(TANK, paper_checks=[CHECK]).paper_checks
    assert chk == PaperCheck(**{**CHECK, "window_s": (15.0, 19.9)})


@pytest.mark.parametrize(
    ("change", "key", "detail"),
    [
        ({"limit": None}, "paper_checks[0]", "kind 'max_error' needs 'limit'"),
        (
            {"window_s": [19.9, 15.0]},
            "paper_checks[0]",
            "window_s must be [start, end] with start < end",
        ),
        ({"window_s": [40.0, 46.0]}, "paper_checks[0]", "refers to a time after the run ends"),
    ],
)
def test_bad_statements_name_their_entry(change, key, detail):
    chk = {k: v for k, v in {**CHECK, **change}.items() if v is not None}
    with pytest.raises(InputError) as err:
        scenario_with(TANK, paper_checks=[chk])
    assert (err.value.key, err.value.detail) == (key, detail)
