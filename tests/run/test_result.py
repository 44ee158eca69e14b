"""What a run hands its readers (sim/run/result.py): the columns and their units, each
column's key in summary.json, and a `RunResult`'s table read by name."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.run.result import (
    BASE_COLUMNS,
    COLUMN_UNITS,
    CURRENT_COLUMNS,
    STATE_COLUMNS,
    SURFACE_COLUMNS,
    UNIT_SUFFIXES,
    key_with_unit,
)
from sim.run.runner import run_scenario
from tests.conftest import short_tank_test


@pytest.fixture(scope="module")
def result():
    return run_scenario(short_tank_test(2.0))


def test_the_columns_are_time_states_and_propellers():
    assert STATE_COLUMNS == ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
    assert BASE_COLUMNS == ("t", *STATE_COLUMNS, "n1", "n2", "n3", "n4")
    assert set(BASE_COLUMNS + SURFACE_COLUMNS + CURRENT_COLUMNS) <= set(COLUMN_UNITS)
    assert set(COLUMN_UNITS.values()) <= set(UNIT_SUFFIXES)


@pytest.mark.parametrize(
    ("column", "key"),
    [
        ("t", "t_s"),
        ("z", "z_m"),
        ("z_cmd", "z_cmd_m"),
        ("psi", "psi_rad"),
        ("u", "u_mps"),
        ("u_r", "u_r_mps"),
        ("q", "q_radps"),
        ("n3", "n3_rps"),
        ("uT1", "uT1"),  # dimensionless: the bare name
        ("B_frac", "B_frac"),
        ("design", "design"),  # a column of no known unit: bare
    ],
)
def test_each_column_names_its_unit_in_summary_json(column, key):
    assert key_with_unit(column) == key


def test_a_column_is_read_by_its_name(result):
    assert result.columns[: len(BASE_COLUMNS)] == BASE_COLUMNS
    assert result.table.shape == (21, len(result.columns))
    for i, name in enumerate(result.columns):
        np.testing.assert_array_equal(result.column(name), result.table[:, i])
    d = result.as_dict()
    assert list(d) == list(result.columns)
    np.testing.assert_array_equal(d["z"], result.column("z"))
    np.testing.assert_allclose(result.column("t"), np.arange(21) * 0.1, atol=1e-12)
    with pytest.raises(ValueError):
        result.column("no_such_column")


def test_a_run_that_stopped_early_is_partial(result):
    assert result.status == "ok" and not result.partial
    for status in ("diverged", "failed"):
        assert dataclasses.replace(result, status=status).partial
