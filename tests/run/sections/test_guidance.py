"""`[guidance]` (sim/run/sections/guidance.py): waypoints inside the basin at depths in the
water, from a time within the run."""

from __future__ import annotations

import copy

import pytest

from sim.errors import InputError
from sim.run.scenario import parse_scenario
from sim.tomlfile import read_toml
from tests.conftest import SCENARIOS, scenario_with

WAYPOINTS = SCENARIOS / "tank_waypoints.toml"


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


def test_guidance_starts_within_the_run():
    with pytest.raises(InputError) as err:
        scenario_with(WAYPOINTS, guidance={"from_s": 1e5})
    assert (err.value.key, err.value.detail) == ("guidance.from_s", "is after the run ends")
