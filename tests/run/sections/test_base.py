"""What the sections share (sim/run/sections/base.py): the strict table, the limits of the
number types, and the checks of control-grid times and depths in the water."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from sim.errors import InputError
from sim.run.scenario import load_scenario
from sim.run.sections.base import (
    MAX_SPEED_MPS,
    TIME_SLACK_S,
    Table,
    Velocity,
    check_in_water,
    check_on_grid,
)
from tests.conftest import SCENARIOS

PATH = Path("s.toml")


class _Speeds(Table):
    u_mps: Velocity = 0.0


def test_a_table_is_strict_frozen_and_bounded():
    assert _Speeds(u_mps=MAX_SPEED_MPS).u_mps == MAX_SPEED_MPS
    assert _Speeds(u_mps=1).u_mps == 1.0  # an int is a number; a bool or a string is not
    for bad in ({"u_mps": True}, {"u_mps": "1.0"}, {"u_mps": float("nan")}, {"v_mps": 1.0}):
        with pytest.raises(ValidationError):
            _Speeds(**bad)
    with pytest.raises(ValidationError, match=r"must be within \[-100, 100\] m/s"):
        _Speeds(u_mps=-100.5)
    with pytest.raises(ValidationError, match="frozen"):
        _Speeds().u_mps = 1.0  # type: ignore[misc]


def test_times_on_the_grid_within_the_slack():
    check_on_grid(0.3, 0.1, PATH, "k", "run.control_dt_s")  # 0.3 / 0.1 is 2.9999999999999996
    check_on_grid(2.0 + 0.5 * TIME_SLACK_S, 0.1, PATH, "k", "run.control_dt_s")
    with pytest.raises(InputError) as err:
        check_on_grid(0.35, 0.1, PATH, "commands[1].t_s", "run.control_dt_s")
    assert err.value.key == "commands[1].t_s"
    assert err.value.detail == "0.35 is not a whole multiple of run.control_dt_s = 0.1"


def test_a_depth_in_the_water_of_the_basin():
    basin = load_scenario(SCENARIOS / "tank_test.toml").basin  # surface -0.7 m, floor 2.8 m
    check_in_water(2.79, basin, PATH, "k")
    check_in_water(-0.69, basin, PATH, "k")
    for depth, detail in (
        (2.8, "2.8 m is at or below the basin floor (Z = 2.8 m)"),
        (-0.7, "-0.7 m is above the water surface (Z = -0.7 m)"),
    ):
        with pytest.raises(InputError) as err:
            check_in_water(depth, basin, PATH, "commands[1].depth_m")
        assert (err.value.key, err.value.detail) == ("commands[1].depth_m", detail)
